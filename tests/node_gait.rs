//! `node --gait ... --record ...`: the node runs from a gait file with no other ROS
//! software and records every input and output; the recording is read back by the
//! crate's reader and by an independent one (Python mcap + mcap-ros2-support). In
//! process with the spring-mass TEST DOUBLE physics (exact figures), and as the real
//! binary with the real physics (SIGINT/SIGTERM and --duration both close the file).
//! Opens DDS participants: run inside the loopback-only namespace.

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use knee_core::gait::opensim::StoMapping;
use knee_core::gait::{Extension, Gait, GaitOptions};
use knee_io::gait_source::{gait_topics, read_file};
use knee_io::msgs::geometry_msgs::{PoseStamped, WrenchStamped};
use knee_io::msgs::knee_sim_msgs::ContactState;
use knee_io::msgs::std_msgs::Float64;
use knee_io::qos::Qos;
use knee_io::record::{self, RawMessage, Reader, RecordOptions, Recorder};
use knee_ros::gait_feed::GaitFeed;
use knee_ros::netns;
use support::node::*;

const FLEXION: &str = "/knee/flexion_angle";
const LOAD: &str = "/knee/femur_load";

/// φ(t) = 0.3 + 0.2·sin(πt) [rad] at t = 0, 0.01, …, 0.99 s, load (0, −700, 0) N.
fn flexion_at(t: f64) -> f64 {
    0.3 + 0.2 * (std::f64::consts::PI * t).sin()
}

fn write_gait_csv(dir: &Path) -> PathBuf {
    let mut s = String::from("time,flexion,fx,fy,fz,mx,my,mz\n");
    for i in 0..100 {
        let t = i as f64 * 0.01;
        s += &format!("{t},{},0,-700,0,0,0,0\n", flexion_at(t));
    }
    let p = dir.join("gait.csv");
    std::fs::write(&p, s).unwrap();
    p
}

/// The CSV's samples as a gait bag on `flexion`/`load`, log time = 1 s + sample time.
fn write_gait_bag(path: &Path, opts: RecordOptions, flexion: &str, load: &str) {
    let rec = Recorder::create(path, opts).unwrap();
    let f = rec.channel::<Float64>(flexion, Qos::ros_default()).unwrap();
    let l = rec
        .channel::<WrenchStamped>(load, Qos::ros_default())
        .unwrap();
    for i in 0..100 {
        let t = i as f64 * 0.01;
        let ns = 1_000_000_000 + (t * 1e9).round() as u64;
        rec.write(
            &f,
            ns,
            &Float64 {
                data: flexion_at(t),
            },
        )
        .unwrap();
        let mut w = WrenchStamped::default();
        w.wrench.force.y = -700.0;
        rec.write(&l, ns, &w).unwrap();
    }
    rec.close().unwrap();
}

/// A gait file through the one loader, with exact options.
fn read_gait(
    path: &std::path::Path,
    opts: &GaitOptions,
    flexion: &str,
    load: &str,
) -> knee_io::Result<Gait> {
    read_file(path, &StoMapping::default(), opts, flexion, load)
}

#[test]
fn gait_bag_and_csv_give_the_same_feed() {
    let dir = support::scratch("node", "gait_feed");
    let exact = GaitOptions::exact(Extension::Cyclic);
    let csv = read_gait(&write_gait_csv(&dir), &exact, FLEXION, LOAD).unwrap();
    let bag = dir.join("gait.mcap");
    write_gait_bag(&bag, RecordOptions::default(), FLEXION, LOAD);
    let from_bag = read_gait(&bag, &exact, FLEXION, LOAD).unwrap();

    // Cyclic: one lap is the 99 samples before the closing one, period 0.99 s.
    let a = GaitFeed::new(&csv, true);
    let b = GaitFeed::new(&from_bag, true);
    assert_eq!(a.samples.len(), 99);
    assert!((a.period - 0.99).abs() < 1e-9, "period {}", a.period);
    assert!((b.period - 0.99).abs() < 1e-9, "period {}", b.period);
    assert_eq!(b.samples.len(), 99);
    for (i, (x, y)) in a.samples.iter().zip(&b.samples).enumerate() {
        let t = i as f64 * 0.01;
        assert!((x.t - t).abs() < 1e-9 && (y.t - t).abs() < 1e-9, "t {i}");
        assert!((x.flexion - flexion_at(t)).abs() < 1e-12, "csv flexion {i}");
        assert!((y.flexion - flexion_at(t)).abs() < 1e-12, "bag flexion {i}");
        assert_eq!(x.force.y, -700.0);
        assert_eq!(y.force.y, -700.0);
    }
    // Held: every sample, period = span + the sample interval.
    let held = GaitOptions::exact(Extension::Hold);
    let h = GaitFeed::new(&read_gait(&bag, &held, FLEXION, LOAD).unwrap(), true);
    assert_eq!(h.samples.len(), 100);
    assert!((h.period - 1.0).abs() < 1e-9, "period {}", h.period);

    // A bag recorded under another namespace: its only topic of each type is used.
    let other = dir.join("left.mcap");
    write_gait_bag(
        &other,
        RecordOptions::default(),
        "/left/knee/flexion_angle",
        "/left/knee/femur_load",
    );
    assert_eq!(
        gait_topics(&other, FLEXION, LOAD).unwrap(),
        (
            "/left/knee/flexion_angle".to_string(),
            "/left/knee/femur_load".to_string()
        )
    );
    let by_type = GaitFeed::new(&read_gait(&other, &exact, FLEXION, LOAD).unwrap(), true);
    assert_eq!(by_type.samples, b.samples);
    // The asked topics win when present; a rosbag2 folder reads like a file.
    let folder = dir.join("gait_bag");
    write_gait_bag(
        &folder,
        RecordOptions::default().bag_dir(true),
        FLEXION,
        LOAD,
    );
    assert_eq!(
        gait_topics(&folder, FLEXION, LOAD).unwrap(),
        (FLEXION.to_string(), LOAD.to_string())
    );
    let from_folder = GaitFeed::new(&read_gait(&folder, &exact, FLEXION, LOAD).unwrap(), true);
    assert_eq!(from_folder.samples, b.samples);
    // Not a bag, or a bag without gait inputs: the errors say so.
    let not_mcap = dir.join("text.mcap");
    std::fs::copy(dir.join("gait.csv"), &not_mcap).unwrap();
    let e = read_gait(&not_mcap, &exact, FLEXION, LOAD)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not an MCAP file"), "{e}");
    let poses = dir.join("poses.mcap");
    let rec = Recorder::create(&poses, RecordOptions::default()).unwrap();
    let ch = rec
        .channel::<PoseStamped>("/knee/femur_pose", Qos::ros_default())
        .unwrap();
    rec.write(&ch, 1, &PoseStamped::default()).unwrap();
    rec.close().unwrap();
    let e = read_gait(&poses, &exact, FLEXION, LOAD)
        .unwrap_err()
        .to_string();
    assert!(e.contains("holds 0 messages on /knee/flexion_angle"), "{e}");
    // flexion without load is refused (it ran with zero load, silently, before)
    let flex_only = dir.join("flexion_only.mcap");
    let rec = Recorder::create(&flex_only, RecordOptions::default()).unwrap();
    let ch = rec.channel::<Float64>(FLEXION, Qos::ros_default()).unwrap();
    for k in 0..10u64 {
        rec.write(
            &ch,
            k * 10_000_000,
            &Float64 {
                data: 0.1 * k as f64,
            },
        )
        .unwrap();
    }
    rec.close().unwrap();
    let e = read_gait(&flex_only, &exact, FLEXION, LOAD)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no load messages on /knee/femur_load") && e.contains("10 flexion messages"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn messages(path: &Path) -> Vec<RawMessage> {
    Reader::open(path)
        .unwrap()
        .collect::<knee_io::Result<Vec<_>>>()
        .unwrap()
}

fn check_with_python(out: &Path) -> Option<serde_json::Value> {
    let py = python_with("mcap_ros2")?;
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python/node_check_mcap.py");
    let o = Command::new(&py).arg(script).arg(out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    Some(serde_json::from_slice(&o.stdout).unwrap())
}

#[test]
fn node_runs_from_a_gait_and_records_a_readable_mcap() {
    if !netns::test_guard("node_runs_from_a_gait_and_records_a_readable_mcap") {
        return;
    }
    let dir = support::scratch("node", "node_gait");
    let out = dir.join("out.mcap");
    let mut cfg = config(64, &[]);
    let exact = GaitOptions::exact(Extension::Cyclic);
    cfg.gait = Some(read_gait(&write_gait_csv(&dir), &exact, FLEXION, LOAD).unwrap());
    cfg.record = Some(Recorder::create(&out, RecordOptions::default()).unwrap());
    cfg.duration = Some(2.5);
    let summary = knee_ros::run(cfg, Box::new(MockPhysics::new())).expect("node run");
    assert!(summary.sim_time > 2.0, "{summary:?}");

    let msgs = messages(&out);
    let count = |topic: &str| msgs.iter().filter(|m| m.topic() == topic).count();
    // 2.5 s of node clock at 200 Hz; the physics starts at the first gait sample, and
    // the last publishing period before shutdown may run on (up to ~0.2 s on a busy
    // machine), so allow 400..=560.
    let poses = count("/knee/femur_pose");
    assert!((400..=560).contains(&poses), "poses {poses}");
    assert_eq!(count("/tf"), poses);
    let contacts = count("/knee/contact");
    assert!((100..=140).contains(&contacts), "contacts {contacts}");
    // 100 Hz inputs for 2.5 s, laps of 99 samples every 0.99 s.
    assert!(count(FLEXION) >= 240, "inputs recorded");
    assert!(count(LOAD) >= 240);
    assert_eq!(count("/knee/surfaces"), 1);
    assert!(count("/knee/wear") >= 2);
    assert!(count("/diagnostics") >= 2);
    // Every message has its log time; the outputs' publish time is their stamp.
    let last_msg = msgs
        .iter()
        .rev()
        .find(|m| m.topic() == "/knee/femur_pose")
        .unwrap();
    // The femur settles at y0 + Fy/k under the gait's -700 N.
    let last: PoseStamped = last_msg.decode().unwrap();
    assert!(
        (last.pose.position.y - (0.02 - 700.0 / 1e6)).abs() < 1e-5,
        "{:?}",
        last.pose.position
    );
    assert_eq!(last.header.frame_id, "tibia");
    assert_eq!(last_msg.log_time as i64, last.header.stamp.as_nanos());
    assert_eq!(last_msg.publish_time, last_msg.log_time);
    assert_eq!(summary.published["/knee/femur_pose"] as usize, poses);
    // Flexion values of the first lap, in order (the feeder starts at sample 0).
    let flex: Vec<f64> = msgs
        .iter()
        .filter(|m| m.topic() == FLEXION)
        .map(|m| m.decode::<Float64>().unwrap().data)
        .collect();
    for (i, v) in flex.iter().take(99).enumerate() {
        assert!(
            (v - flexion_at(i as f64 * 0.01)).abs() < 1e-12,
            "flexion {i}"
        );
    }
    assert!((flex[99] - flexion_at(0.0)).abs() < 1e-12, "second lap");
    // The file as rosbag2 writes it: zstd chunks, QoS of each publisher.
    let info = record::info(&out).unwrap();
    assert_eq!(info.compression, ["zstd"]);
    assert_eq!(info.profile, "ros2");
    let qos = |topic: &str| {
        let t = info.topics.iter().find(|t| t.name == topic).unwrap();
        Qos::parse_offered(&t.offered_qos_profiles).unwrap()
    };
    assert_eq!(qos("/knee/femur_pose"), Qos::ros_default());
    assert_eq!(qos(FLEXION), Qos::ros_default());
    assert_eq!(
        qos("/knee/surfaces"),
        Qos::ros_default().transient_local().keep_last(1)
    );

    // Independent reader.
    let Some(v) = check_with_python(&out) else {
        return;
    };
    assert_eq!(v["_profile"], "ros2");
    let pose = &v["/knee/femur_pose"];
    assert_eq!(pose["count"].as_u64().unwrap() as usize, poses);
    assert_eq!(pose["schema"], "geometry_msgs/msg/PoseStamped");
    assert_eq!(pose["encoding"], "ros2msg");
    assert_eq!(pose["message_encoding"], "cdr");
    assert_eq!(pose["frame_id"], "tibia");
    assert!((pose["last_y"].as_f64().unwrap() - 0.0193).abs() < 1e-5);
    assert_eq!(pose["qos"][0]["reliability"], 1);
    assert_eq!(pose["qos"][0]["depth"], 10);
    assert_eq!(v["/knee/surfaces"]["qos"][0]["durability"], 1);
    assert_eq!(
        v["/knee/contact"]["schema"],
        "knee_sim_msgs/msg/ContactState"
    );
    assert_eq!(v["/knee/wear"]["schema"], "knee_sim_msgs/msg/WearState");
    assert_eq!(
        v["/knee/contact_pressure"]["fields"],
        serde_json::json!(["x", "y", "z", "pressure", "condyle"])
    );
    assert!((v["/knee/flexion_angle"]["first_data"].as_f64().unwrap() - 0.3).abs() < 1e-12);
    let _ = std::fs::remove_dir_all(&dir);
}

/// What a recording of the real node must hold: poses (frame tibia) and contact
/// states, the gait inputs, read by the crate's reader and by Python.
fn check_real_recording(out: &Path, log: &str) {
    let msgs = messages(out);
    let count = |topic: &str| msgs.iter().filter(|m| m.topic() == topic).count();
    assert!(count("/knee/femur_pose") > 0, "no pose recorded\n{log}");
    assert!(count("/knee/contact") > 0, "no contact recorded\n{log}");
    assert!(count(FLEXION) > 0 && count(LOAD) > 0, "inputs\n{log}");
    let pose: PoseStamped = msgs
        .iter()
        .find(|m| m.topic() == "/knee/femur_pose")
        .unwrap()
        .decode()
        .unwrap();
    assert_eq!(pose.header.frame_id, "tibia");
    let q = pose.pose.orientation;
    let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    assert!((norm - 1.0).abs() < 1e-9, "unit quaternion: {q:?}");
    let contact: ContactState = msgs
        .iter()
        .rev()
        .find(|m| m.topic() == "/knee/contact")
        .unwrap()
        .decode()
        .unwrap();
    assert_eq!(contact.header.frame_id, "tibia");
    // Time stamps: log times in order of the node clock, within the run.
    for m in &msgs {
        assert!(m.log_time > 0 && m.publish_time > 0, "{}", m.topic());
    }
    let info = record::info(out).unwrap();
    assert_eq!(info.compression, ["zstd"], "{info:?}");
    for t in &info.topics {
        assert!(
            Qos::parse_offered(&t.offered_qos_profiles).is_some(),
            "{}: offered_qos_profiles {:?}",
            t.name,
            t.offered_qos_profiles
        );
    }
    let file = if out.is_dir() {
        record::bag_files(out).unwrap().remove(0)
    } else {
        out.to_path_buf()
    };
    if let Some(v) = check_with_python(&file) {
        assert_eq!(v["_profile"], "ros2");
        assert_eq!(
            v["/knee/femur_pose"]["count"].as_u64().unwrap() as usize,
            count("/knee/femur_pose")
        );
        assert_eq!(v["/knee/femur_pose"]["frame_id"], "tibia");
        assert_eq!(
            v["/knee/contact"]["count"].as_u64().unwrap() as usize,
            count("/knee/contact")
        );
        assert_eq!(
            v["/knee/contact"]["schema"],
            "knee_sim_msgs/msg/ContactState"
        );
        assert_eq!(v["/knee/femur_pose"]["qos"][0]["reliability"], 1);
    }
}

#[test]
fn real_node_records_the_walking_bag_and_closes_on_duration_and_signals() {
    if !netns::test_guard("real_node_records_the_walking_bag_and_closes_on_duration_and_signals") {
        return;
    }
    let dir = support::scratch("node", "real_node");
    // --duration 2: the node stops by itself and closes the file.
    let out = dir.join("run.mcap");
    let out_s = out.to_str().unwrap();
    let mut child = spawn_node(
        "66",
        &[
            "--gait",
            "bags/walking.mcap",
            "--record",
            out_s,
            "--duration",
            "2",
        ],
    );
    let lines = stderr_lines(&mut child);
    let (ok, log) = finish(child, lines, Duration::from_secs(120));
    assert!(ok, "knee_sim node failed:\n{log}");
    assert!(log.contains("recorded "), "{log}");
    assert!(!log.contains("DROPPED"), "{log}");
    check_real_recording(&out, &log);

    // SIGINT and SIGTERM while running (no --duration), into a rosbag2 folder and a
    // file: a clean stop, a complete file.
    for (sig, name, bag_dir) in [
        (libc::SIGINT, "int_bag", true),
        (libc::SIGTERM, "term.mcap", false),
    ] {
        let out = dir.join(name);
        let mut args = vec![
            "--gait",
            "bags/walking.mcap",
            "--record",
            out.to_str().unwrap(),
        ];
        if bag_dir {
            args.push("--bag-dir");
        }
        let mut child = spawn_node("66", &args);
        let lines = stderr_lines(&mut child);
        // Signal once the physics has run for a while.
        let start = Instant::now();
        let mut log = Vec::new();
        let mut started = None;
        while start.elapsed() < Duration::from_secs(60) {
            match lines.recv_timeout(Duration::from_millis(100)) {
                Ok(l) => {
                    if l.contains("first inputs received") {
                        started = Some(Instant::now());
                    }
                    log.push(l);
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                Err(_) => break,
            }
            if started.is_some_and(|t| t.elapsed() > Duration::from_millis(1500)) {
                break;
            }
        }
        assert!(
            started.is_some(),
            "the node never started:\n{}",
            log.join("\n")
        );
        // SAFETY: kill(2) on our own child's pid.
        assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
        let (ok, rest) = finish(child, lines, Duration::from_secs(60));
        let log = format!("{}\n{rest}", log.join("\n"));
        assert!(ok, "knee_sim node after signal {sig}:\n{log}");
        assert!(log.contains("stop requested"), "{log}");
        check_real_recording(&out, &log);
        if bag_dir {
            let meta = record::read_metadata(&out).unwrap();
            assert_eq!(meta.storage_identifier, "mcap");
            assert_eq!(meta.relative_file_paths, ["int_bag_0.mcap"]);
            assert_eq!(meta.message_count as usize, messages(&out).len());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// With `ROS_SECURITY_ENABLE=true` the node never runs silently unsecured: under
/// `Enforce` it refuses to start (exit 2, before any DDS participant); under
/// `Permissive` it runs and says UNSECURED. `--enclave` is understood.
#[test]
fn ros_security_enforce_refuses_and_permissive_says_unsecured() {
    if !netns::test_guard("ros_security_enforce_refuses_and_permissive_says_unsecured") {
        return;
    }
    let run = |strategy: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_knee_sim"))
            .args(["node", "--gait", "bags/walking.mcap", "--duration", "0.5"])
            .args(["--ros-args", "--enclave", "/knee_sim", "--"])
            .env("ROS_DOMAIN_ID", "61")
            .env("ROS_SECURITY_ENABLE", "true")
            .env("ROS_SECURITY_STRATEGY", strategy)
            .env("ROS_SECURITY_KEYSTORE", "/nonexistent/keystore")
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("run knee_sim node");
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, err) = run("Enforce");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("refusing to start unsecured"), "{err}");
    assert!(
        err.contains("/knee_sim") && err.contains("/nonexistent/keystore"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let (code, err) = run("Permissive");
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("runs UNSECURED"), "{err}");
}

/// `--physics-cpu N`: refused with the reason when the process may not run on N; on a
/// machine with two CPUs or more, the node says its physics thread has N alone.
#[test]
fn physics_cpu_is_refused_when_impossible_and_taken_otherwise() {
    if !netns::test_guard("physics_cpu_is_refused_when_impossible_and_taken_otherwise") {
        return;
    }
    let run_with = |extra: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_knee_sim"))
            .args(["node", "--gait", "bags/walking.mcap", "--duration", "0.5"])
            .args(["-p", "contact.mesh_size:=0.0015"])
            .args(extra)
            .env("ROS_DOMAIN_ID", "78")
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("run knee_sim node");
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let run = |cpu: &str| run_with(&["--physics-cpu", cpu]);
    let (code, err) = run("4095");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("physics CPU 4095 is not one this process may run on"),
        "{err}"
    );
    if std::thread::available_parallelism().map_or(1, |n| n.get()) >= 2 {
        let (code, err) = run("1");
        assert_eq!(code, 0, "{err}");
        assert!(err.contains("physics thread on CPU 1 alone"), "{err}");
        // a second physics thread beside the isolated one
        let (code, err) = run_with(&["--physics-cpu", "1", "--physics-threads", "2"]);
        assert_eq!(code, 0, "{err}");
        assert!(err.contains("h = 1.5 mm on 2 threads"), "{err}");
    }
    // by default the second thread only when three CPUs are there for it
    let (code, err) = run_with(&[]);
    assert_eq!(code, 0, "{err}");
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let want = if cpus >= 3 {
        "on 2 threads"
    } else {
        "on 1 thread"
    };
    assert!(err.contains(want), "{cpus} CPUs: {err}");
    let (code, err) = run_with(&["--physics-threads", "3"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn a_node_recording_that_dropped_messages_fails_and_says_how_many() {
    if !netns::test_guard("a_node_recording_that_dropped_messages_fails_and_says_how_many") {
        return;
    }
    let dir = support::scratch("node", "dropped");
    let out = dir.join("run.mcap");
    // a one-message queue cannot hold the bursts of one publish instant
    let mut child = spawn_node(
        "67",
        &[
            "--gait",
            "bags/walking.mcap",
            "--record",
            out.to_str().unwrap(),
            "--duration",
            "1",
            "--ros-args",
            "-p",
            "record.queue_capacity:=1",
            "-p",
            "contact.mesh_size:=0.001",
        ],
    );
    let lines = stderr_lines(&mut child);
    let (ok, log) = finish(child, lines, Duration::from_secs(120));
    assert!(!ok, "a recording with drops must not exit 0:\n{log}");
    assert!(log.contains("DROPPED"), "{log}");
    let err = log
        .lines()
        .find(|l| l.contains("incomplete:"))
        .unwrap_or_else(|| panic!("{log}"));
    assert!(
        err.contains("were dropped") && err.contains("record.queue_capacity"),
        "{err}"
    );
    // what reached the writer is a complete, readable file
    assert!(!messages(&out).is_empty(), "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `localhost_only: true` (the default): every UDP socket of the node is restricted to
/// the loopback device, as `ss` (iproute2, sock_diag) sees them — the DDS stack binds
/// 0.0.0.0, so the device binding is what keeps datagrams of other interfaces out.
/// With `localhost_only: false` they are not (documented: a firewall or a namespace).
#[test]
fn localhost_only_restricts_every_udp_socket_to_the_loopback_device() {
    if !netns::test_guard("localhost_only_restricts_every_udp_socket_to_the_loopback_device") {
        return;
    }
    for (only, domain) in [(true, "68"), (false, "69")] {
        let mut child = spawn_node(
            domain,
            &[
                "--gait",
                "bags/walking.mcap",
                "--ros-args",
                "-p",
                &format!("localhost_only:={only}"),
                "-p",
                "contact.mesh_size:=0.001",
            ],
        );
        let lines = stderr_lines(&mut child);
        // the node is up once it has logged its start line
        let log = lines_until(&lines, "parameters declared", Duration::from_secs(90));
        let ss = Command::new("ss")
            .args(["-uanp"])
            .output()
            .expect("ss (iproute2)");
        let text = String::from_utf8_lossy(&ss.stdout).into_owned();
        let pid = format!("pid={},", child.id());
        let mine: Vec<&str> = text.lines().filter(|l| l.contains(&pid)).collect();
        // SAFETY: kill(2) on our own child's pid.
        assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
        let (ok, rest) = finish(child, lines, Duration::from_secs(60));
        let log = format!("{}\n{rest}", log.join("\n"));
        assert!(ok, "knee_sim node:\n{log}");
        assert!(
            mine.len() >= 4,
            "the node's UDP sockets (discovery and traffic):\n{text}\n{log}"
        );
        for l in &mine {
            assert_eq!(
                l.contains("%lo:"),
                only,
                "localhost_only {only}: {l}\n{text}\n{log}"
            );
        }
        if only {
            assert!(log.contains("restricted to the loopback device"), "{log}");
        }
    }
}

/// The real node's implant surfaces reach a late-joining subscriber (Cyclone DDS, as
/// RViz subscribes: reliable, transient-local) for both bundled implants: two
/// TRIANGLE_LIST markers of at most `DISPLAY_TRIANGLES` triangles each, in their frames.
/// (The full GC6 meshes, 40 MB, never arrived.)
#[test]
fn the_real_implant_surfaces_reach_a_late_joining_subscriber() {
    if !netns::test_guard("the_real_implant_surfaces_reach_a_late_joining_subscriber") {
        return;
    }
    let Some(py) = support::python() else { return };
    let max = knee_core::geometry::DISPLAY_TRIANGLES;
    for (implant, domain) in [("builtin", "70"), ("gc6_dm", "72")] {
        let mut child = spawn_node(
            domain,
            &[
                "--gait",
                "bags/walking.mcap",
                "--ros-args",
                "-p",
                &format!("geometry.implant:={implant}"),
                "-p",
                "contact.mesh_size:=0.001",
            ],
        );
        let lines = stderr_lines(&mut child);
        // the node is up once it has logged its start line
        let log = lines_until(&lines, "parameters declared", Duration::from_secs(120));
        // joins after the node published the surfaces (late, as RViz usually is)
        std::thread::sleep(Duration::from_secs(2));
        let o = Command::new(&py)
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/node_surfaces_peer.py"))
            .args([domain, "30"])
            .env(
                "PYTHONPATH",
                Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python"),
            )
            .output()
            .expect("run the Python peer");
        // SAFETY: kill(2) on our own child's pid.
        assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
        let (ok, rest) = finish(child, lines, Duration::from_secs(60));
        let log = format!("{}\n{rest}", log.join("\n"));
        assert!(ok, "knee_sim node:\n{log}");
        assert!(
            o.status.success(),
            "peer: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(
            j["arrived_after_s"].as_f64().is_some(),
            "{implant}: no surfaces within 30 s: {j}\n{log}"
        );
        let m = j["markers"].as_array().unwrap();
        let frames: Vec<&str> = m.iter().map(|x| x["frame"].as_str().unwrap()).collect();
        assert_eq!(frames, ["femur", "tibia"], "{implant}: {j}");
        for x in m {
            assert_eq!(x["type"], 11, "TRIANGLE_LIST: {j}");
            let n = x["points"].as_u64().unwrap() as usize;
            assert!(
                n.is_multiple_of(3) && n / 3 <= max && n / 3 >= max / 4,
                "{implant}: {j}"
            );
        }
        eprintln!(
            "{implant}: surfaces arrived after {} s",
            j["arrived_after_s"]
        );
    }
}

/// The node on an evolved insert (`geometry.insert_wear_map`, issue 17): a depth map
/// taking 0.25 mm off the whole bearing surface; every contact point it publishes on
/// `/knee/contact_pressure` stands on the worn surface, the insert's own grid node lowered
/// by d/n_Y (n the node's normal), as the library's worn grid predicts.
#[test]
fn the_node_loads_an_evolved_insert_and_publishes_its_pressures() {
    if !netns::test_guard("the_node_loads_an_evolved_insert_and_publishes_its_pressures") {
        return;
    }
    use knee_core::contact::ContactModel;
    use knee_core::geometry::DepthMap;
    use knee_io::msgs::sensor_msgs::PointCloud2;
    let dir = support::scratch("node", "evolved");
    let params = knee_io::Params::default();
    let sim = &params.sim;
    let pristine = ContactModel::new(&sim.contact, &sim.geometry, sim.body.side).unwrap();
    let grid = pristine.grid();
    let depth = 2.5e-4;
    let map = DepthMap::from_grid(grid, &vec![depth; grid.nodes.len()]);
    let map_path = dir.join("insert_depth.csv");
    map.write(&map_path, &[]).unwrap();
    let out = dir.join("run.mcap");
    let map_arg = format!("geometry.insert_wear_map:={}", map_path.display());
    let child = spawn_node(
        "73",
        &[
            "--gait",
            "bags/walking.mcap",
            "--record",
            out.to_str().unwrap(),
            "--duration",
            "1.5",
            "-p",
            &map_arg,
        ],
    );
    let mut child = child;
    let lines = stderr_lines(&mut child);
    let (ok, log) = finish(child, lines, Duration::from_secs(120));
    assert!(ok, "knee_sim node failed:\n{log}");
    let by_column: std::collections::HashMap<(i64, i64), (f64, f64)> = grid
        .nodes
        .iter()
        .map(|n| {
            let key = (
                (n.position.x * 1e7).round() as i64,
                (n.position.z * 1e7).round() as i64,
            );
            (key, (n.position.y, n.normal.y))
        })
        .collect();
    let mut checked = 0;
    for m in messages(&out)
        .iter()
        .filter(|m| m.topic() == "/knee/contact_pressure")
    {
        let cloud: PointCloud2 = m.decode().unwrap();
        let xs = cloud.field_values("x").unwrap();
        let ys = cloud.field_values("y").unwrap();
        let zs = cloud.field_values("z").unwrap();
        let ps = cloud.field_values("pressure").unwrap();
        for i in 0..xs.len() {
            assert!(ps[i] > 0.0);
            // the cloud carries f32 coordinates: match the column to 0.1 µm
            let key = ((xs[i] * 1e7).round() as i64, (zs[i] * 1e7).round() as i64);
            let Some(&(y0, ny)) = by_column.get(&key) else {
                panic!("({}, {}) is no grid column of the insert", xs[i], zs[i]);
            };
            let expect = y0 - depth / ny;
            assert!(
                (ys[i] - expect).abs() < 1e-6,
                "contact at Y = {} m, worn surface {expect} m (as made {y0} m)",
                ys[i]
            );
            checked += 1;
        }
    }
    assert!(
        checked > 100,
        "only {checked} contact points recorded\n{log}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 20: the ISO 14243-1 bag replays through the real node with the standard's
/// restraint springs in place of the ligaments; the femur stays on the insert, held
/// within the springs' reach of its neutral position.
#[test]
fn the_iso14243_1_bag_replays_through_the_node_against_its_springs() {
    if !netns::test_guard("the_iso14243_1_bag_replays_through_the_node_against_its_springs") {
        return;
    }
    let dir = support::scratch("node", "iso14243_1");
    let out = dir.join("iso1.mcap");
    let mut child = spawn_node(
        "82",
        &[
            "--gait",
            "bags/iso14243_1.mcap",
            "--params-file",
            "params/iso14243_1.yaml",
            "-p",
            "contact.mesh_size:=0.001",
            "--record",
            out.to_str().unwrap(),
            "--duration",
            "2.5",
        ],
    );
    let lines = stderr_lines(&mut child);
    let (ok, log) = finish(child, lines, Duration::from_secs(120));
    assert!(ok, "knee_sim node failed:\n{log}");
    assert!(!log.contains("diverged"), "{log}");
    let msgs = messages(&out);
    let xs: Vec<f64> = msgs
        .iter()
        .filter(|m| m.topic() == "/knee/femur_pose")
        .map(|m| m.decode::<PoseStamped>().unwrap().pose.position.x)
        .collect();
    assert!(xs.len() > 200, "{} poses", xs.len());
    let (lo, hi) = xs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    // ±2.5 mm free play, then 9.3 N/mm against at most 265 N: 31 mm would be the
    // springs alone; the dishes hold it much closer
    assert!(lo > -0.015 && hi < 0.015, "AP excursion {lo} … {hi} m");
    assert!(
        hi - lo > 1e-3,
        "the femur moves under the AP force: {lo} … {hi} m"
    );
}

/// The femur of a displacement-controlled run follows the prescription the node
/// received: in the recording, every pose's X minus the prescribed AP and its ψ minus
/// the prescribed IE (the recorded samples, linearly interpolated at the pose's stamp)
/// stay at one neutral offset. The tolerance is the linear interpolation's own error
/// bound, h²·max|ẍ|/8 ≈ max|Δ²x|/8 from the samples' second differences, doubled, plus
/// the integrator's 1 µm (1e-5 rad): the node's C² curve between samples is closer to
/// the motion than the line is. Poses before the fourth sample are left out (the
/// curve's start-up, from fewer samples).
///
/// A headerless sample (`Float64`) replayed under `/clock` takes the tick that stood
/// when it was written; on a busy machine the clock publisher's and the sample's
/// messages can reach the node in the other order, and a sample then takes the
/// neighbouring tick and collides with its neighbour's stamp (the node keeps one of
/// the two; the recording holds both). Such slips are found in the recording (two
/// consecutive stamps of an input not one sample period apart), at most
/// [`MAX_STAMP_SLIPS`] of the samples may have one, and the poses within four periods
/// after and two before each (the node's causal curve reaches four samples back) are
/// left out of the check. Returns the neutral offsets, the poses checked and the
/// slipped stamps [s].
fn femur_follows_recorded_prescription(out: &Path) -> ([f64; 2], usize, Vec<f64>) {
    let msgs = messages(out);
    let samples = |topic: &str| -> Vec<(f64, f64)> {
        msgs.iter()
            .filter(|m| m.topic() == topic)
            .map(|m| {
                let v = m.decode::<Float64>().unwrap().data;
                (m.publish_time as f64 * 1e-9, v)
            })
            .collect()
    };
    let (ap, ie) = (
        samples("/knee/prescribed_ap"),
        samples("/knee/prescribed_ie"),
    );
    assert!(
        ap.len() > 100 && ie.len() > 100,
        "{} AP and {} IE samples recorded",
        ap.len(),
        ie.len()
    );
    let amplitude = |s: &[(f64, f64)]| {
        let (lo, hi) = s
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &(_, v)| (a.min(v), b.max(v)));
        hi - lo
    };
    // the ISO 14243-3 motion: 5.2 mm of AP travel and 7.6° of rotation
    assert!(amplitude(&ap) > 4e-3, "AP travel {} m", amplitude(&ap));
    assert!(amplitude(&ie) > 0.1, "IE range {} rad", amplitude(&ie));
    // stamps that slipped a tick, in any headerless input
    let period = {
        let mut d: Vec<f64> = ap.windows(2).map(|w| w[1].0 - w[0].0).collect();
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    };
    let flexion = samples("/knee/flexion_angle");
    let mut slips: Vec<f64> = [&ap, &ie, &flexion]
        .iter()
        .flat_map(|s| {
            s.windows(2)
                .filter(|w| ((w[1].0 - w[0].0) - period).abs() > 0.25 * period)
                .map(|w| w[0].0)
                .collect::<Vec<_>>()
        })
        .collect();
    slips.sort_by(f64::total_cmp);
    slips.dedup();
    assert!(
        (slips.len() as f64) <= MAX_STAMP_SLIPS * ap.len() as f64,
        "{} stamp slips in {} samples: {slips:?}",
        slips.len(),
        ap.len()
    );
    let near_slip = |t: f64| {
        slips
            .iter()
            .any(|&s| t > s - 2.0 * period && t < s + 5.0 * period)
    };
    // the samples' own error bound, away from the slips (a slipped sample is a kink)
    let bound = |s: &[(f64, f64)]| {
        s.windows(3)
            .filter(|w| w.iter().all(|p| !near_slip(p.0)))
            .map(|w| (w[2].1 - 2.0 * w[1].1 + w[0].1).abs())
            .fold(0.0, f64::max)
            / 8.0
    };
    let (tol_ap, tol_ie) = (2.0 * bound(&ap) + 1e-6, 2.0 * bound(&ie) + 1e-5);
    let lerp = |s: &[(f64, f64)], t: f64| -> Option<f64> {
        let i = s.partition_point(|p| p.0 <= t);
        if i == 0 || i == s.len() {
            return None;
        }
        let (a, b) = (s[i - 1], s[i]);
        Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0))
    };
    let mut offsets = Vec::new();
    for m in msgs.iter().filter(|m| m.topic() == "/knee/femur_pose") {
        let p = m.decode::<PoseStamped>().unwrap();
        let t = p.header.stamp.as_nanos() as f64 * 1e-9;
        // from the fourth sample on: the node's knot derivatives are those of the cubic
        // through four samples (before, of fewer: rougher)
        if t < ap[3].0 || near_slip(t) {
            continue;
        }
        let (Some(a), Some(i)) = (lerp(&ap, t), lerp(&ie, t)) else {
            continue;
        };
        let o = p.pose.orientation;
        let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            o.w, o.x, o.y, o.z,
        ))
        .to_rotation_matrix();
        // R = R_z(φ)·R_x(θ)·R_y(ψ): R₃₁ = −cos θ sin ψ, R₃₃ = cos θ cos ψ
        let psi = (-r[(2, 0)]).atan2(r[(2, 2)]);
        offsets.push((t, p.pose.position.x - a, psi - i));
    }
    assert!(
        offsets.len() > 100,
        "{} poses inside the samples",
        offsets.len()
    );
    let median = |k: usize| {
        let mut v: Vec<f64> = offsets
            .iter()
            .map(|o| if k == 0 { o.1 } else { o.2 })
            .collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let neutral = [median(0), median(1)];
    let worst = offsets.iter().fold((0.0f64, 0.0f64), |(a, b), o| {
        (
            a.max((o.1 - neutral[0]).abs()),
            b.max((o.2 - neutral[1]).abs()),
        )
    });
    println!(
        "{} poses ({} stamp slips left out): X − AP = {:.4} mm ± {:.2e} m (tolerance {:.2e}), ψ − IE = {:.4}° ± {:.2e} rad (tolerance {:.2e})",
        offsets.len(),
        slips.len(),
        neutral[0] * 1e3,
        worst.0,
        tol_ap,
        neutral[1].to_degrees(),
        worst.1,
        tol_ie
    );
    assert!(worst.0 < tol_ap, "AP off its prescription by {} m", worst.0);
    assert!(
        worst.1 < tol_ie,
        "IE off its prescription by {} rad",
        worst.1
    );
    (neutral, offsets.len(), slips)
}

/// Largest share of a replayed input's samples whose stamp may slip a tick (see
/// [`femur_follows_recorded_prescription`]): one in fifty. Seen: none on an idle
/// machine, 1–4 of 251 with the cores oversubscribed.
const MAX_STAMP_SLIPS: f64 = 0.02;

/// Issue 20: the ISO 14243-3 bag replayed with `knee_sim replay --clock` into the real
/// node (its prescribed AP and IE topics taken like the flexion), and the same bag fed
/// by `--gait`: the femur follows the prescription, from the same neutral position.
#[test]
fn the_iso14243_3_bag_drives_the_node_and_the_femur_follows_its_prescribed_motion() {
    if !netns::test_guard(
        "the_iso14243_3_bag_drives_the_node_and_the_femur_follows_its_prescribed_motion",
    ) {
        return;
    }
    const DOMAIN: &str = "83";
    let dir = support::scratch("node", "iso14243_3");
    let replayed = dir.join("replayed.mcap");
    let common = [
        "--params-file",
        "params/iso14243_3.yaml",
        "-p",
        "contact.mesh_size:=0.002",
        "--duration",
        "2.5",
    ];
    let mut args: Vec<&str> = common.to_vec();
    args.extend([
        "--record",
        replayed.to_str().unwrap(),
        "-p",
        "use_sim_time:=true",
    ]);
    let mut node = spawn_node(DOMAIN, &args);
    let lines = stderr_lines(&mut node);
    let mut replay = Command::new(env!("CARGO_BIN_EXE_knee_sim"))
        .env("ROS_DOMAIN_ID", DOMAIN)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["replay", "bags/iso14243_3.mcap", "--clock"])
        .args(["--wait-for-subscribers", "20"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn knee_sim replay");
    let (ok, log) = finish(node, lines, Duration::from_secs(120));
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(replay.id() as i32, libc::SIGINT) };
    let _ = replay.wait();
    assert!(ok, "knee_sim node failed:\n{log}");
    assert!(
        log.contains("with the prescribed motion (ISO 14243-3) on /knee/prescribed_ap and /knee/prescribed_ie"),
        "{log}"
    );
    assert!(!log.contains("diverged"), "{log}");
    let (n_replayed, poses, slips) = femur_follows_recorded_prescription(&replayed);
    assert!(poses > 150, "{poses} poses");
    // each headerless sample took the /clock time it was written at: its stamp is the
    // bag's time of that very value, to the replay clock's nanosecond rounding, but for
    // the few that slipped a tick (found above, at most MAX_STAMP_SLIPS of them), which
    // are a tick (10 ms) off it
    let mut bag: std::collections::HashMap<u64, Vec<u64>> = Default::default();
    for m in messages(&Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/iso14243_3.mcap"))
        .iter()
        .filter(|m| m.topic() == "/knee/prescribed_ap")
    {
        let v = m.decode::<Float64>().unwrap().data.to_bits();
        bag.entry(v).or_default().push(m.log_time);
    }
    let got: Vec<(u64, u64)> = messages(&replayed)
        .iter()
        .filter(|m| m.topic() == "/knee/prescribed_ap")
        .map(|m| {
            (
                m.publish_time,
                m.decode::<Float64>().unwrap().data.to_bits(),
            )
        })
        .collect();
    let within = |t: u64, v: u64, ns: u64| {
        bag.get(&v)
            .is_some_and(|ts| ts.iter().any(|b| b.abs_diff(t) <= ns))
    };
    let off: Vec<&(u64, u64)> = got.iter().filter(|(t, v)| !within(*t, *v, 1_000)).collect();
    let at_slip = |t: u64| slips.iter().any(|&s| (t as f64 * 1e-9 - s).abs() < 0.025);
    assert!(
        got.len() > 200
            && off
                .iter()
                .all(|(t, v)| at_slip(*t) && within(*t, *v, 10_001_000)),
        "{} of {} prescribed AP samples off the bag's time (stamp, value bits): {off:?} (slips at {slips:?})",
        off.len(),
        got.len()
    );

    // the same bag through the gait feeder, its flexion samples unsmoothed (as the
    // subscriptions take them): the same inputs
    let fed = dir.join("fed.mcap");
    let mut args: Vec<&str> = common.to_vec();
    args.extend([
        "--record",
        fed.to_str().unwrap(),
        "--gait",
        "bags/iso14243_3.mcap",
    ]);
    args.extend(["-p", "gait.smoothing_cutoff:=0"]);
    let mut node = spawn_node(DOMAIN, &args);
    let lines = stderr_lines(&mut node);
    let (ok, log) = finish(node, lines, Duration::from_secs(120));
    assert!(ok, "knee_sim node --gait failed:\n{log}");
    let (n_fed, _, fed_slips) = femur_follows_recorded_prescription(&fed);
    // the feeder stamps each sample itself: nothing can slip
    assert!(fed_slips.is_empty(), "{fed_slips:?}");
    // one neutral position: the static equilibrium under the first inputs (with the
    // feeder's default 12 Hz flexion smoothing the first flexion is 0.3° and the
    // neutral 0.02 mm away)
    assert!(
        (n_replayed[0] - n_fed[0]).abs() < 1e-6 && (n_replayed[1] - n_fed[1]).abs() < 1e-5,
        "neutral {n_replayed:?} replayed, {n_fed:?} fed"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Under `use_sim_time` a `Float64` sample takes the `/clock` tick that stood when it was
/// written, also when that tick reaches the node after the sample: each flexion sample
/// here is written with a DDS source timestamp 1 ms after its tick's, but sent before
/// the tick (raw rustdds writers with explicit source timestamps, as a clock
/// publisher and a sample publisher in two processes can arrive). A node that stamped
/// the sample on arrival, or from the newest tick it had then, gives it the tick before.
#[test]
fn a_headerless_sample_takes_its_tick_even_when_the_tick_arrives_after_it() {
    use knee_io::msgs::builtin_interfaces::Time;
    use knee_io::msgs::rosgraph_msgs::Clock;
    use ros2_client::dds::rustdds::{
        policy, CDRSerializerAdapter, QosPolicyBuilder, Timestamp, TopicKind,
    };
    if !netns::test_guard("a_headerless_sample_takes_its_tick_even_when_the_tick_arrives_after_it")
    {
        return;
    }
    const DOMAIN: u16 = 85;
    let dir = support::scratch("node", "tick_after_sample");
    let out = dir.join("inputs.mcap");
    let mut node = spawn_node(
        &DOMAIN.to_string(),
        &[
            "--record",
            out.to_str().unwrap(),
            "--duration",
            "0.4",
            "-p",
            "use_sim_time:=true",
            "-p",
            "contact.mesh_size:=0.002",
        ],
    );
    let lines = stderr_lines(&mut node);
    let log = lines_until(&lines, "parameters declared", Duration::from_secs(120));
    let ctx =
        ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(DOMAIN))
            .unwrap();
    let dp = ctx.domain_participant();
    let qos = QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: ros2_client::dds::rustdds::Duration::from_millis(100),
        })
        .history(policy::History::KeepLast { depth: 100 })
        .build();
    let topic = |name: &str, ty: &str| {
        dp.create_topic(name.into(), ty.into(), &qos, TopicKind::NoKey)
            .unwrap()
    };
    let clock_t = topic("rt/clock", "rosgraph_msgs::msg::dds_::Clock_");
    let flex_t = topic("rt/knee/flexion_angle", "std_msgs::msg::dds_::Float64_");
    let publisher = dp.create_publisher(&qos).unwrap();
    let clock = publisher
        .create_datawriter_no_key::<Clock, CDRSerializerAdapter<Clock>>(&clock_t, None)
        .unwrap();
    let flexion = publisher
        .create_datawriter_no_key::<Float64, CDRSerializerAdapter<Float64>>(&flex_t, None)
        .unwrap();
    let known = |t: &str| {
        dp.discovered_readers()
            .iter()
            .any(|r| r.subscription_topic_data.topic_name == t)
    };
    let t0 = Instant::now();
    while !(known("rt/clock") && known("rt/knee/flexion_angle")) {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "node's readers not found\n{}",
            log.join("\n")
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(500));
    let tick = |k: u64| 1_000_000_000 + k * 10_000_000;
    let ms = ros2_client::dds::rustdds::Duration::from_millis(1);
    clock
        .write(
            Clock {
                clock: Time::from_nanos(tick(0) as i64),
            },
            Some(Timestamp::now()),
        )
        .unwrap();
    std::thread::sleep(Duration::from_millis(20));
    let value = |k: u64| 0.1 + 0.001 * k as f64;
    for k in 1..60u64 {
        let base = Timestamp::now();
        // the sample, written 1 ms after its tick by the source timestamps, is sent
        // first; the tick follows
        flexion
            .write(Float64 { data: value(k) }, Some(base))
            .unwrap();
        // long enough for the node to take the sample before the tick arrives
        std::thread::sleep(Duration::from_millis(3));
        clock
            .write(
                Clock {
                    clock: Time::from_nanos(tick(k) as i64),
                },
                Some(base - ms),
            )
            .unwrap();
        std::thread::sleep(Duration::from_millis(7));
    }
    let (ok, log) = finish(node, lines, Duration::from_secs(60));
    assert!(ok, "knee_sim node failed:\n{log}");
    let got: Vec<(u64, f64)> = messages(&out)
        .iter()
        .filter(|m| m.topic() == "/knee/flexion_angle")
        .map(|m| (m.publish_time, m.decode::<Float64>().unwrap().data))
        .collect();
    assert!(
        got.len() > 30,
        "{} flexion samples recorded\n{log}",
        got.len()
    );
    let off: Vec<(u64, f64)> = got
        .iter()
        .copied()
        .filter(|&(t, v)| {
            let k = ((v - 0.1) / 0.001).round() as u64;
            t != tick(k)
        })
        .collect();
    assert!(
        off.is_empty(),
        "{} of {} samples not stamped with their tick (stamp, value): {off:?}",
        off.len(),
        got.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
