//! The replay → node → record round trip, with the real binaries: `knee_sim gait`
//! writes a one-cycle gait bag, `knee_sim replay --clock` publishes it while
//! `knee_sim node --record` (with `use_sim_time`, so it follows the replay's /clock)
//! subscribes to the inputs and records every input and output topic. The node
//! records its inputs (/knee/flexion_angle, /knee/femur_load) as it receives them, so
//! the recording must hold every replayed input message: the same count, the loads
//! with the same header stamps (and the same CDR bytes), the flexion values in order,
//! logged at times of the replayed clock.
//!
//! Why `--start-offset 0.005`: a `use_sim_time` node has no time before the first
//! /clock and drops (does not record) an input that arrives earlier. The replay sends
//! its first /clock when it starts; with the offset the first input is due 5 ms later,
//! so none may arrive before it. The sample at bag time 0 is not replayed and not
//! expected. Every other replayed message must be recorded: no loss is allowed.
//!
//! Opens DDS participants: run inside the loopback-only namespace
//! (`launch_scripts/netns.sh cargo test --test record_roundtrip`).

mod support;

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::mpsc::RecvTimeoutError;
use std::time::{Duration, Instant};

use knee_io::msgs::geometry_msgs::{PoseStamped, WrenchStamped};
use knee_io::msgs::std_msgs::Float64;
use knee_io::record::{RawMessage, Reader};
use knee_ros::netns;
use support::node::{finish, stderr_lines};

const FLEXION: &str = "/knee/flexion_angle";
const LOAD: &str = "/knee/femur_load";
const DOMAIN: &str = "67";
/// Bag time skipped by the replay [ns] (see the module docs).
const OFFSET_NS: u64 = 5_000_000;

fn knee_sim() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_knee_sim"));
    c.env("ROS_DOMAIN_ID", DOMAIN)
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn messages(path: &Path) -> Vec<RawMessage> {
    Reader::open(path)
        .unwrap()
        .collect::<knee_io::Result<Vec<_>>>()
        .unwrap()
}

#[test]
fn replayed_gait_is_recorded_by_the_node_with_counts_and_stamps_preserved() {
    if !netns::test_guard("replayed_gait_is_recorded_by_the_node_with_counts_and_stamps_preserved")
    {
        return;
    }
    let dir = support::scratch("roundtrip", "replay");
    let bag = dir.join("in.mcap");
    let out = dir.join("out.mcap");

    // The input bag: one 1.1 s cycle of the built-in walking profile at 100 Hz.
    let o = knee_sim()
        .args(["gait", "--cycles", "1", "--out", bag.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let input = messages(&bag);
    let replayed = |topic: &str| -> Vec<&RawMessage> {
        input
            .iter()
            .filter(|m| m.topic() == topic && m.log_time >= OFFSET_NS)
            .collect()
    };
    let (bag_flex, bag_load) = (replayed(FLEXION), replayed(LOAD));
    assert_eq!(
        bag_flex.len(),
        110,
        "a 1.1 s cycle at 100 Hz, less the first sample"
    );
    assert_eq!(bag_load.len(), 110);
    let first_ns = OFFSET_NS;
    let last_ns = input.iter().map(|m| m.log_time).max().unwrap();

    // The node, following /clock, recording.
    let mut node = knee_sim()
        .args(["node", "--record", out.to_str().unwrap()])
        .args(["--ros-args", "-p", "use_sim_time:=true"])
        .args(["-p", "contact.mesh_size:=0.001"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn knee_sim node");
    let node_lines = stderr_lines(&mut node);
    let mut node_log = Vec::new();
    let start = Instant::now();
    while !node_log
        .iter()
        .any(|l: &String| l.contains("on ROS_DOMAIN_ID"))
    {
        match node_lines.recv_timeout(Duration::from_millis(100)) {
            Ok(l) => node_log.push(l),
            Err(RecvTimeoutError::Timeout) if start.elapsed() < Duration::from_secs(60) => {}
            Err(e) => panic!("the node did not start ({e:?}):\n{}", node_log.join("\n")),
        }
    }

    // The replay: --delay lets both participants discover each other first. Samples
    // published before the node's reader has matched the replay's writer are lost
    // (volatile durability, as with `ros2 bag play`); with a 2 s delay that cost the
    // first sample of both inputs once in some 25 runs on a busy machine.
    let mut replay = knee_sim()
        .args(["replay", bag.to_str().unwrap(), "--clock", "--delay", "4"])
        .args(["--start-offset", &format!("{}", OFFSET_NS as f64 * 1e-9)])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn knee_sim replay");
    let replay_lines = stderr_lines(&mut replay);
    let (ok, replay_log) = finish(replay, replay_lines, Duration::from_secs(60));
    assert!(ok, "knee_sim replay failed:\n{replay_log}");
    assert!(
        replay_log.contains("220 messages on 2 topics"),
        "{replay_log}"
    );

    // The replay waited for the node's acknowledgements. Let the physics start (its
    // first reset can take a second of wall time on a busy machine) and publish a few
    // poses at the last /clock time, then stop the node.
    let start = Instant::now();
    while !node_log.iter().any(|l| l.contains("first inputs received"))
        && start.elapsed() < Duration::from_secs(30)
    {
        if let Ok(l) = node_lines.recv_timeout(Duration::from_millis(100)) {
            node_log.push(l);
        }
    }
    std::thread::sleep(Duration::from_millis(1500));
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(node.id() as i32, libc::SIGINT) }, 0);
    let (ok, rest) = finish(node, node_lines, Duration::from_secs(60));
    let node_log = format!("{}\n{rest}", node_log.join("\n"));
    assert!(ok, "knee_sim node failed:\n{node_log}");
    assert!(!node_log.contains("DROPPED"), "{node_log}");
    assert!(!node_log.contains("before the first /clock"), "{node_log}");

    let rec = messages(&out);
    let recorded =
        |topic: &str| -> Vec<&RawMessage> { rec.iter().filter(|m| m.topic() == topic).collect() };
    let (rec_flex, rec_load) = (recorded(FLEXION), recorded(LOAD));
    // Load stamps: the same set (and, one reliable writer, the same order) ...
    let stamp = |m: &RawMessage| m.decode::<WrenchStamped>().unwrap().header.stamp.as_nanos();
    let bag_stamps: Vec<i64> = bag_load.iter().map(|m| stamp(m)).collect();
    let rec_stamps: Vec<i64> = rec_load.iter().map(|m| stamp(m)).collect();
    let (bag_set, rec_set): (BTreeSet<i64>, BTreeSet<i64>) = (
        bag_stamps.iter().copied().collect(),
        rec_stamps.iter().copied().collect(),
    );
    assert_eq!(
        rec_set,
        bag_set,
        "load stamps: missing {:?}, extra {:?}\n{node_log}\nreplay:\n{replay_log}",
        bag_set.difference(&rec_set).collect::<Vec<_>>(),
        rec_set.difference(&bag_set).collect::<Vec<_>>()
    );
    // Counts: every replayed input, exactly.
    assert_eq!(rec_load.len(), bag_load.len(), "load messages\n{node_log}");
    assert_eq!(rec_stamps, bag_stamps, "load order");
    // Flexion has no header: its values, in order.
    let value = |m: &RawMessage| m.decode::<Float64>().unwrap().data;
    let bag_values: Vec<f64> = bag_flex.iter().map(|m| value(m)).collect();
    let rec_values: Vec<f64> = rec_flex.iter().map(|m| value(m)).collect();
    let missing: Vec<usize> = (0..bag_values.len())
        .filter(|&i| !rec_values.contains(&bag_values[i]))
        .collect();
    assert_eq!(
        rec_flex.len(),
        bag_flex.len(),
        "flexion messages; samples missing: {missing:?}\n{node_log}"
    );
    assert_eq!(rec_values, bag_values, "flexion values");
    // ... and the whole message, byte for byte (frame id, force, moment).
    for (i, (r, b)) in rec_load.iter().zip(&bag_load).enumerate() {
        assert_eq!(r.data, b.data, "load {i} bytes");
    }
    // Logged at the replayed clock's time (bag time), not at wall time: every input's
    // log time lies in the replayed span, in order of arrival.
    for m in rec_flex.iter().chain(&rec_load) {
        assert!(
            (first_ns..=last_ns).contains(&m.log_time),
            "{} logged at {} ns, outside the replayed clock {first_ns}..={last_ns}",
            m.topic(),
            m.log_time
        );
    }
    assert!(rec_load.windows(2).all(|w| w[0].log_time <= w[1].log_time));
    // The node's own outputs are stamped with the replayed clock too.
    let poses = recorded("/knee/femur_pose");
    assert!(!poses.is_empty(), "no pose recorded\n{node_log}");
    for p in &poses {
        let s = p.decode::<PoseStamped>().unwrap().header.stamp.as_nanos();
        assert!(
            (first_ns as i64..=last_ns as i64).contains(&s),
            "pose stamped {s} ns, outside the replayed clock"
        );
    }
    // For the record: how far the logged (node clock) times trail the bag's.
    let lag = |r: &[&RawMessage], b: &[&RawMessage]| {
        r.iter()
            .zip(b)
            .map(|(r, b)| r.log_time as i64 - b.log_time as i64)
            .fold((i64::MAX, i64::MIN), |(lo, hi), d| (lo.min(d), hi.max(d)))
    };
    println!(
        "round trip: {} flexion + {} loads recorded of {} + {}; log time − bag time: \
         flexion {:?} ns, load {:?} ns; {} poses",
        rec_flex.len(),
        rec_load.len(),
        bag_flex.len(),
        bag_load.len(),
        lag(&rec_flex, &bag_flex),
        lag(&rec_load, &bag_load),
        poses.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A looping replay's /clock jumps back at every pass. `--duration` is node-clock time
/// that passed, so the node stops on its own in the second pass (it used to wait
/// forever: the clock never got `duration` past its start again), and the inputs of the
/// new pass are taken, not dropped as older than those of the pass before.
#[test]
fn a_looping_replay_restarts_the_node_and_its_duration_still_ends_it() {
    if !netns::test_guard("a_looping_replay_restarts_the_node_and_its_duration_still_ends_it") {
        return;
    }
    const LOOP_DOMAIN: &str = "68";
    // The bundled bag is 5.5 s long; at rate 1, 7 s of bag time take 7 s of wall time.
    // Rate 1 and a 2 mm mesh keep the physics ahead of the clock with margin (about
    // 2.5× real time in the test build on one core; at rate 2 and 1 mm it fell behind
    // on a busy machine, and this test is about the clock, not about speed).
    let mut node = knee_sim()
        .env("ROS_DOMAIN_ID", LOOP_DOMAIN)
        .args(["node", "--duration", "7"])
        .args(["--ros-args", "-p", "use_sim_time:=true"])
        .args(["-p", "contact.mesh_size:=0.002", "--"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn knee_sim node");
    let node_lines = stderr_lines(&mut node);
    let replay = knee_sim()
        .env("ROS_DOMAIN_ID", LOOP_DOMAIN)
        .args([
            "replay",
            "bags/walking.mcap",
            "--clock",
            "--loop",
            "--rate",
            "1",
        ])
        .args(["--wait-for-subscribers", "20"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn knee_sim replay");
    let (ok, log) = finish(node, node_lines, Duration::from_secs(90));
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(replay.id() as i32, libc::SIGINT) };
    let mut replay = replay;
    let _ = replay.wait();
    assert!(ok, "knee_sim node failed or did not stop:\n{log}");
    assert!(log.contains("duration of 7 s reached"), "{log}");
    assert!(log.contains("/clock jumped back"), "{log}");
    // The summary: about 7 s integrated over both passes; at most a few samples lost at the
    // seam (a sample of the new pass handled before the jump of /clock is older than
    // the newest of the old pass), not the ~100 per second of a pass.
    let summary = log
        .lines()
        .find(|l| l.starts_with("knee_sim node:"))
        .unwrap_or_else(|| panic!("no summary line:\n{log}"));
    let simulated: f64 = summary
        .trim_start_matches("knee_sim node: ")
        .split(' ')
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{summary}"));
    // More than the first pass's 5.5 s (the physics may lag the clock a little at
    // the stop), never more than the duration.
    assert!((5.6..7.2).contains(&simulated), "{summary}");
    let dropped: u64 = summary
        .split(", ")
        .find(|p| p.contains(" inputs dropped"))
        .and_then(|p| p.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{summary}"));
    assert!(dropped <= 6, "{dropped} inputs dropped: {summary}\n{log}");
    println!("{summary}");
}
