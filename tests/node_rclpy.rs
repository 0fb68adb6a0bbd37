//! Real ROS 2 in the loop: rclpy on rmw_fastrtps_cpp (ROS 2's default middleware, the
//! PyPI wheels that `launch_scripts/setup_ros_venv.sh` installs into `.venv-ros`) drives
//! the real `knee_sim node` and reads it (`tests/python/rclpy_peer.py`): it publishes
//! the gait, receives pose, twist, the pressure cloud, friction, diagnostics and the
//! implant surfaces, and calls all six parameter services through rclpy's own
//! `AsyncParameterClient`. Further tests: the colcon-built message types, fresh
//! clients' first parameter replies, and rclpy as the `/clock` of a namespaced,
//! remapped node on sim time. The checks on content, rates, latency and replies are in
//! the scripts; these tests run them in the loopback-only namespace and report what the
//! scripts measured.
//!
//! The interpreter is `$KNEE_SIM_ROS_PYTHON`, default `.venv-ros/bin/python`; without
//! it the test says so and passes, unless `CI=true`, where it fails.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

mod support;
use knee_io::record::Reader;
use knee_ros::netns;
use support::node::{finish, lines_until, spawn_node, stderr_lines};

fn ros_python() -> Option<PathBuf> {
    support::interpreter(
        "KNEE_SIM_ROS_PYTHON",
        ".venv-ros",
        "rclpy",
        "launch_scripts/setup_ros_venv.sh",
    )
}

/// The JSON report a peer script printed on stdout (panics with its output if none).
fn report_of(o: &std::process::Output, what: &str) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&o.stdout);
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "{what} printed no report ({e}): {stdout}\n{}",
            String::from_utf8_lossy(&o.stderr)
        )
    })
}

/// Stop the node with SIGINT and wait for it: whether it ended cleanly, and its whole
/// log (`head`, what was read before, then the rest).
fn stop_node(
    child: std::process::Child,
    lines: std::sync::mpsc::Receiver<String>,
    head: &[String],
) -> (bool, String) {
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let (ok, rest) = finish(child, lines, Duration::from_secs(60));
    (ok, format!("{}\n{rest}", head.join("\n")))
}

#[test]
fn rclpy_on_fastrtps_drives_the_node_reads_every_output_and_sets_parameters() {
    if !netns::test_guard(
        "rclpy_on_fastrtps_drives_the_node_reads_every_output_and_sets_parameters",
    ) {
        return;
    }
    let Some(py) = ros_python() else { return };
    let domain = "74";
    let mut child = spawn_node(domain, &["--ros-args", "-p", "contact.mesh_size:=0.0015"]);
    let lines = stderr_lines(&mut child);
    // the node is up once it has logged its start line
    let log = lines_until(&lines, "parameters declared", Duration::from_secs(120));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python");
    let o = Command::new(&py)
        .arg(dir.join("rclpy_peer.py"))
        .arg("12")
        .env("ROS_DOMAIN_ID", domain)
        .env("PYTHONPATH", &dir)
        .output()
        .expect("run the rclpy peer");
    // the README's example script, against the same node
    let example = Command::new(&py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("launch_scripts/rclpy_drive.py"))
        .args(["--seconds", "5"])
        .env("ROS_DOMAIN_ID", domain)
        .output()
        .expect("run launch_scripts/rclpy_drive.py");
    let (ok, log) = stop_node(child, lines, &log);
    let report = report_of(&o, "rclpy peer");
    eprintln!("rclpy peer: {report}");
    assert!(ok, "knee_sim node:\n{log}");
    assert_eq!(
        report["failures"],
        serde_json::json!([]),
        "{report}\nnode log:\n{log}"
    );
    assert!(o.status.success(), "{report}");
    // the peer set friction.mu_c: the node logged it as applied
    assert!(
        log.contains("parameter friction.mu_c := 0.08 applied"),
        "{log}"
    );
    let ex = String::from_utf8_lossy(&example.stdout);
    assert!(
        example.status.success() && ex.contains("femur origin") && ex.contains("requested"),
        "rclpy_drive.py: {ex}\n{}",
        String::from_utf8_lossy(&example.stderr)
    );
    assert!(
        log.contains("parameter friction.mu_c := 0.1 applied"),
        "{log}"
    );
}

/// The built interface package (`launch_scripts/build_msgs.sh`): `env.sh` of its install
/// space, or `None` (a failure under `CI=true`).
fn built_msgs() -> Option<PathBuf> {
    let env = std::env::var_os("KNEE_SIM_MSGS_ENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("target/knee_sim_msgs/env.sh")
        });
    if env.exists() {
        return Some(env);
    }
    let msg = format!(
        "no colcon-built knee_sim_msgs at {} (run launch_scripts/build_msgs.sh)",
        env.display()
    );
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{msg}");
    }
    eprintln!("SKIPPED: {msg}");
    None
}

/// The variables `env.sh` exports (it sets each to a value followed by the old one).
fn env_sh(path: &Path) -> Vec<(String, String)> {
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "source '{}' && printf '%s\\n%s\\n%s\\n' \"$AMENT_PREFIX_PATH\" \"$PYTHONPATH\" \"$LD_LIBRARY_PATH\"",
            path.display()
        ))
        .output()
        .expect("bash");
    let text = String::from_utf8_lossy(&o.stdout);
    let mut v = text.lines().map(String::from);
    ["AMENT_PREFIX_PATH", "PYTHONPATH", "LD_LIBRARY_PATH"]
        .iter()
        .map(|k| (k.to_string(), v.next().unwrap_or_default()))
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

/// msg/ built with colcon from the ament/rosidl wheels: rclpy subscribes to `/knee/contact`
/// and `/knee/wear` with the generated `knee_sim_msgs` types, and to `/tf` with a
/// `tf2_msgs/TFMessage` generated from its .msg (no wheel of tf2_msgs exists), and every
/// message it decodes equals, field by field, the one the node recorded with the same
/// stamp. The transient-local `/knee/wear_map` cloud it receives is the recorded one,
/// byte for byte.
#[test]
fn rclpy_decodes_contact_and_wear_with_the_colcon_built_knee_sim_msgs() {
    if !netns::test_guard("rclpy_decodes_contact_and_wear_with_the_colcon_built_knee_sim_msgs") {
        return;
    }
    let Some(py) = ros_python() else { return };
    let Some(env) = built_msgs() else { return };
    use knee_io::msgs::knee_sim_msgs::{CondyleContact, ContactState, WearEstimate, WearState};
    let dir = support::scratch("rclpy", "msgs");
    let rec = dir.join("run.mcap");
    let domain = "75";
    // the bag is one 5.5 s stretch of five cycles: the node completes its first gait
    // cycle, and publishes /knee/wear, at 5.5 s of its time; the peer listens 7 s and on
    // until a wear state has come (a busy machine runs the node behind real time), then
    // the node is stopped
    let rec_arg = rec.display().to_string();
    let mut child = spawn_node(
        domain,
        &[
            "--gait",
            "bags/walking.mcap",
            "--record",
            &rec_arg,
            "--ros-args",
            "-p",
            "contact.mesh_size:=0.0015",
        ],
    );
    let lines = stderr_lines(&mut child);
    let log = lines_until(&lines, "parameters declared", Duration::from_secs(120));
    let o = Command::new(&py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/rclpy_msgs_peer.py"))
        .args(["7", "60"])
        .envs(env_sh(&env))
        .env("ROS_DOMAIN_ID", domain)
        .output()
        .expect("run the rclpy msgs peer");
    let (ok, log) = stop_node(child, lines, &log);
    assert!(ok, "knee_sim node:\n{log}");
    let got = report_of(&o, "the rclpy msgs peer");
    assert_eq!(
        got["types"],
        serde_json::json!([
            "knee_sim_msgs/msg/ContactState",
            "knee_sim_msgs/msg/WearState",
            "tf2_msgs/msg/TFMessage"
        ])
    );
    let recorded = Reader::open(&rec)
        .unwrap()
        .collect::<knee_io::Result<Vec<_>>>()
        .unwrap();
    let stamp = |h: &knee_io::msgs::std_msgs::Header| (h.stamp.sec as i64, h.stamp.nanosec as i64);
    let json_stamp = |v: &serde_json::Value| {
        let s = &v["header"]["stamp"];
        (s[0].as_i64().unwrap(), s[1].as_i64().unwrap())
    };
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let vec3 = |v: &serde_json::Value, x: [f64; 3]| (0..3).all(|k| close(f(&v[k]), x[k]));
    let condyle = |v: &serde_json::Value, c: &CondyleContact| {
        vec3(&v["force"], [c.force.x, c.force.y, c.force.z])
            && vec3(&v["moment"], [c.moment.x, c.moment.y, c.moment.z])
            && close(f(&v["area"]), c.area)
            && close(f(&v["max_pressure"]), c.max_pressure)
            && vec3(
                &v["centre_of_pressure"],
                [
                    c.centre_of_pressure.x,
                    c.centre_of_pressure.y,
                    c.centre_of_pressure.z,
                ],
            )
            && v["node_count"].as_u64() == Some(c.node_count as u64)
    };
    let estimate = |v: &serde_json::Value, e: &WearEstimate| {
        close(f(&v["max_linear_wear_medial"]), e.max_linear_wear_medial)
            && close(f(&v["max_linear_wear_lateral"]), e.max_linear_wear_lateral)
            && close(f(&v["volumetric_wear"]), e.volumetric_wear)
            && close(f(&v["max_creep"]), e.max_creep)
    };
    // /knee/contact: every message rclpy decoded is the recorded one of its stamp
    let contacts: std::collections::HashMap<_, ContactState> = recorded
        .iter()
        .filter(|m| m.topic() == "/knee/contact")
        .map(|m| m.decode::<ContactState>().unwrap())
        .map(|c| (stamp(&c.header), c))
        .collect();
    let rc = got["contact"].as_array().unwrap();
    eprintln!(
        "rclpy decoded {} contact and {} wear states ({} and {} recorded)",
        rc.len(),
        got["wear"].as_array().map_or(0, Vec::len),
        contacts.len(),
        recorded
            .iter()
            .filter(|m| m.topic() == "/knee/wear")
            .count()
    );
    assert!(
        rc.len() >= 50,
        "rclpy decoded only {} contact states\n{log}",
        rc.len()
    );
    let mut loaded = 0;
    for v in rc {
        let c = contacts
            .get(&json_stamp(v))
            .unwrap_or_else(|| panic!("no recorded /knee/contact at {:?}", json_stamp(v)));
        assert_eq!(v["header"]["frame_id"], "tibia");
        assert!(condyle(&v["medial"], &c.medial), "{v}\n{c:?}");
        assert!(condyle(&v["lateral"], &c.lateral), "{v}\n{c:?}");
        if c.medial.node_count > 0 {
            loaded += 1;
        }
    }
    assert!(
        loaded > rc.len() / 2,
        "{loaded} of {} with medial contact",
        rc.len()
    );
    // /knee/wear: likewise, and the estimates are a real damage state
    let wears: std::collections::HashMap<_, WearState> = recorded
        .iter()
        .filter(|m| m.topic() == "/knee/wear")
        .map(|m| m.decode::<WearState>().unwrap())
        .map(|w| (stamp(&w.header), w))
        .collect();
    let rw = got["wear"].as_array().unwrap();
    assert!(!rw.is_empty(), "rclpy decoded no wear state\n{log}");
    for v in rw {
        let w = wears
            .get(&json_stamp(v))
            .unwrap_or_else(|| panic!("no recorded /knee/wear at {:?}", json_stamp(v)));
        assert_eq!(v["header"]["frame_id"], "tibia");
        assert!(close(f(&v["cycles"]), w.cycles));
        assert!(estimate(&v["method_i"], &w.method_i), "{v}\n{w:?}");
        assert!(estimate(&v["method_ii"], &w.method_ii), "{v}\n{w:?}");
        assert!(estimate(&v["method_iii"], &w.method_iii), "{v}\n{w:?}");
        assert!(w.method_i.volumetric_wear > 0.0, "{w:?}");
    }
    // /tf: tibia → femur, the recorded transform of each stamp
    use knee_io::msgs::tf2_msgs::TFMessage;
    let tfs: std::collections::HashMap<_, _> = recorded
        .iter()
        .filter(|m| m.topic() == "/tf")
        .flat_map(|m| m.decode::<TFMessage>().unwrap().transforms)
        .map(|t| (stamp(&t.header), t))
        .collect();
    let rt = got["tf"].as_array().unwrap();
    assert!(
        rt.len() >= 50,
        "rclpy decoded only {} transforms\n{log}",
        rt.len()
    );
    for v in rt {
        let t = tfs
            .get(&json_stamp(v))
            .unwrap_or_else(|| panic!("no recorded /tf at {:?}", json_stamp(v)));
        assert_eq!(v["header"]["frame_id"], t.header.frame_id.as_str());
        assert_eq!(v["child_frame_id"], t.child_frame_id.as_str());
        let (p, q) = (&t.transform.translation, &t.transform.rotation);
        assert!(vec3(&v["translation"], [p.x, p.y, p.z]), "{v}");
        assert!(
            (0..4).all(|k| close(f(&v["rotation"][k]), [q.x, q.y, q.z, q.w][k])),
            "{v}"
        );
    }
    // /knee/wear_map: the recorded cloud of its stamp, byte for byte (FNV-1a of the data)
    use knee_io::msgs::sensor_msgs::PointCloud2;
    let fnv1a = |d: &[u8]| {
        d.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        })
    };
    let maps: std::collections::HashMap<_, PointCloud2> = recorded
        .iter()
        .filter(|m| m.topic() == "/knee/wear_map")
        .map(|m| m.decode::<PointCloud2>().unwrap())
        .map(|c| (stamp(&c.header), c))
        .collect();
    let rm = got["wear_map"].as_array().unwrap();
    assert!(!rm.is_empty(), "rclpy received no wear map\n{log}");
    for v in rm {
        let c = maps
            .get(&json_stamp(v))
            .unwrap_or_else(|| panic!("no recorded /knee/wear_map at {:?}", json_stamp(v)));
        let names: Vec<&str> = c.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(v["fields"], serde_json::json!(names), "{v}");
        assert_eq!(v["width"].as_u64(), Some(c.width as u64), "{v}");
        assert_eq!(v["point_step"].as_u64(), Some(c.point_step as u64), "{v}");
        assert_eq!(v["bytes"].as_u64(), Some(c.data.len() as u64), "{v}");
        assert_eq!(v["fnv1a"].as_u64(), Some(fnv1a(&c.data)), "{v}");
        assert!(c.width > 0, "an empty wear map");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fresh rclpy client (new process, new participant, new parameter client) gets its
/// first parameter reply within 1 s, in 20 of 20 tries, with the Fast DDS client
/// profile the README gives (`launch_scripts/fastdds_client_profile.xml`). Without it
/// the first request of a client that finds the services at once can be dropped by the
/// node's DDS stack and comes again at Fast DDS's 3 s heartbeat (here 11 of 50 such
/// tries): those 20 tries are measured and printed, not asserted, so that a DDS stack
/// that fixes it does not fail the test.
#[test]
fn twenty_fresh_rclpy_clients_each_get_their_first_parameter_reply_within_a_second() {
    if !netns::test_guard(
        "twenty_fresh_rclpy_clients_each_get_their_first_parameter_reply_within_a_second",
    ) {
        return;
    }
    let Some(py) = ros_python() else { return };
    let domain = "76";
    let mut child = spawn_node(domain, &["--ros-args", "-p", "contact.mesh_size:=0.0015"]);
    let lines = stderr_lines(&mut child);
    let log = lines_until(&lines, "parameters declared", Duration::from_secs(120));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("tests/python");
    let profile = root.join("launch_scripts/fastdds_client_profile.xml");
    let fresh = |profile: Option<&Path>| -> Vec<f64> {
        (0..20)
            .map(|i| {
                // 20–80 ms between the client's node and its parameter client: the
                // window in which a first request most often races the server's
                // discovery of the new request writer
                let settle = format!("{:.2}", 0.02 + 0.01 * (i % 7) as f64);
                let mut cmd = Command::new(&py);
                cmd.arg(dir.join("rclpy_param_fresh.py"))
                    .args(["knee_sim", "10", &settle])
                    .env("ROS_DOMAIN_ID", domain)
                    .env("PYTHONPATH", &dir)
                    .env_remove("FASTDDS_DEFAULT_PROFILES_FILE");
                if let Some(p) = profile {
                    cmd.env("FASTDDS_DEFAULT_PROFILES_FILE", p);
                }
                let o = cmd.output().expect("run the fresh rclpy client");
                let r = report_of(&o, "fresh client");
                assert_eq!(r["found"], true, "services not found: {r}");
                assert_eq!(r["value"], 200.0, "{r}");
                r["reply_s"].as_f64().unwrap_or(f64::INFINITY)
            })
            .collect()
    };
    let with = fresh(Some(&profile));
    let without = fresh(None);
    let (ok, log) = stop_node(child, lines, &log);
    assert!(ok, "knee_sim node:\n{log}");
    let summary = |r: &[f64]| {
        let mut s = r.to_vec();
        s.sort_by(f64::total_cmp);
        let late = r.iter().filter(|&&x| x > 1.0).count();
        format!(
            "median {:.1} ms, max {:.1} ms, {late} of 20 after 1 s",
            s[10] * 1e3,
            s[19] * 1e3
        )
    };
    eprintln!(
        "first replies with the client profile: {}; without: {}",
        summary(&with),
        summary(&without)
    );
    let late: Vec<f64> = with.iter().copied().filter(|&s| s > 1.0).collect();
    assert!(
        late.is_empty(),
        "first replies later than 1 s with the profile: {late:?} (all: {with:?})"
    );
}

/// rclpy is the time source (`/clock`) of a node started with `use_sim_time:=true`, a
/// namespace and a remapped load topic (relative, as rcl matches it), and drives and
/// reads it under those names (`tests/python/rclpy_sim_peer.py`): poses stamped in the
/// published sim time and following the flexion at their stamp, the remapped
/// subscription, `/clock` read as `rosgraph_msgs/msg/Clock` only, and the namespaced
/// parameter services.
#[test]
fn rclpy_clock_drives_a_namespaced_remapped_node_on_sim_time() {
    if !netns::test_guard("rclpy_clock_drives_a_namespaced_remapped_node_on_sim_time") {
        return;
    }
    let Some(py) = ros_python() else { return };
    let domain = "80";
    let mut child = spawn_node(
        domain,
        &[
            "--ros-args",
            "-r",
            "__ns:=/left",
            "-r",
            "knee/femur_load:=/gait/load",
            "-p",
            "use_sim_time:=true",
            "-p",
            "contact.mesh_size:=0.0015",
        ],
    );
    let lines = stderr_lines(&mut child);
    let log = lines_until(&lines, "parameters declared", Duration::from_secs(120));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python");
    let o = Command::new(&py)
        .arg(dir.join("rclpy_sim_peer.py"))
        .args(["8", "/left", "/gait/load"])
        .env("ROS_DOMAIN_ID", domain)
        .env("PYTHONPATH", &dir)
        .output()
        .expect("run the rclpy sim-time peer");
    let (ok, log) = stop_node(child, lines, &log);
    let report = report_of(&o, "rclpy sim peer");
    eprintln!("rclpy sim peer: {report}");
    assert!(ok, "knee_sim node:\n{log}");
    assert_eq!(
        report["failures"],
        serde_json::json!([]),
        "{report}\nnode log:\n{log}"
    );
}
