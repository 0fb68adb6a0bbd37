//! `knee_sim replay` into a third-party subscriber (Cyclone DDS Python): counts, stamps,
//! timing at --rate 2, raw forwarding of a type knee_sim does not know, remapping,
//! --clock, --topics. Run inside the loopback-only namespace.

mod support;

use std::io::BufRead;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use knee_io::msgs::builtin_interfaces::Time;
use knee_io::msgs::geometry_msgs::PoseStamped;
use knee_io::msgs::std_msgs::Header;
use knee_io::qos::Qos;
use knee_io::record::{RecordOptions, Recorder};
use knee_ros::netns;
use knee_ros::replay::{replay, ReplayOptions};
use support::node::*;

const T0: u64 = 1_700_000_000_000_000_000;

fn write_bag(path: &std::path::Path) {
    let rec = Recorder::create(path, RecordOptions::default()).unwrap();
    let pose = rec
        .channel::<PoseStamped>("/knee/femur_pose", Qos::ros_default())
        .unwrap();
    let raw = rec
        .raw_channel(
            "/custom/raw",
            "foo_msgs/msg/Bar",
            "uint32 n\nstring s\n",
            Qos::ros_default(),
        )
        .unwrap();
    for i in 0..100u64 {
        let ns = T0 + i * 10_000_000;
        let mut p = PoseStamped {
            header: Header::new(Time::from_nanos(ns as i64), "tibia"),
            ..Default::default()
        };
        p.pose.position.x = i as f64 * 1e-3;
        assert!(rec.write(&pose, ns, &p).unwrap());
        if i % 10 == 0 {
            // A type knee_sim has no struct for: uint32 n, string s (CDR by hand).
            let s = format!("bar {i}");
            let mut cdr = vec![0, 1, 0, 0];
            cdr.extend_from_slice(&((i / 10) as u32).to_le_bytes());
            cdr.extend_from_slice(&((s.len() + 1) as u32).to_le_bytes());
            cdr.extend_from_slice(s.as_bytes());
            cdr.push(0);
            assert!(rec.write_raw(&raw, ns, ns, cdr).unwrap());
        }
    }
    rec.close().unwrap();
}

#[test]
fn replay_reaches_a_cyclone_subscriber_with_recorded_timing() {
    if !netns::test_guard("replay_reaches_a_cyclone_subscriber_with_recorded_timing") {
        return;
    }
    let Some(py) = python_with("cyclonedds") else {
        return;
    };
    let dir = support::scratch("replay", "cyclone");
    let bag = dir.join("in.mcap");
    write_bag(&bag);

    let script = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python/node_replay_peer.py");
    let mut child = std::process::Command::new(&py)
        .arg(&script)
        .args(["65", "30", "100", "10"])
        .current_dir(script.parent().unwrap())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "ready");

    let opts = ReplayOptions {
        rate: 2.0,
        clock_hz: Some(50.0),
        delay: 0.5,
        wait_for_subscribers: Some(20.0),
        domain_id: 65,
        remaps: vec![("/custom/raw".into(), "/custom/renamed".into())],
        stop: Arc::new(AtomicBool::new(false)),
        ..ReplayOptions::default()
    };
    let s = replay(&bag, &opts).expect("replay");
    // waited for the Cyclone reader instead of guessing a discovery delay (a fixed 2 s
    // lost the first pose once in CI)
    assert!(
        s.unsubscribed.is_empty(),
        "no subscriber on {:?}",
        s.unsubscribed
    );
    assert_eq!(s.published["/knee/femur_pose"], 100);
    assert_eq!(s.published["/custom/renamed"], 10);
    assert_eq!(s.passes, 1);
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut out, &mut rest).unwrap();
    assert!(child.wait().unwrap().success());
    let v: serde_json::Value = serde_json::from_str(rest.trim()).unwrap();

    let poses = v["pose"].as_array().unwrap();
    assert_eq!(poses.len(), 100, "every pose arrives");
    for (i, p) in poses.iter().enumerate() {
        let stamp = p[1].as_f64().unwrap();
        assert!(
            (stamp - (T0 as f64 * 1e-9 + i as f64 * 0.01)).abs() < 1e-6,
            "stamp {i}"
        );
        assert_eq!(p[2], "tibia");
        assert!((p[3].as_f64().unwrap() - i as f64 * 1e-3).abs() < 1e-12);
    }
    // Samples 20…99 span 0.79 s of bag: 0.395 s of arrivals at rate 2.
    let span = poses[99][0].as_f64().unwrap() - poses[20][0].as_f64().unwrap();
    assert!((span - 0.395).abs() < 0.08, "arrival span {span} s");
    let bars = v["bar"].as_array().unwrap();
    assert_eq!(bars.len(), 10);
    for (i, b) in bars.iter().enumerate() {
        assert_eq!(b[1].as_u64().unwrap(), i as u64);
        assert_eq!(b[2].as_str().unwrap(), format!("bar {}", i * 10));
    }
    // /clock: bag time, increasing, covering the bag.
    let clock: Vec<f64> = v["clock"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c[1].as_f64().unwrap())
        .collect();
    assert!(clock.len() >= 20, "clock messages {}", clock.len());
    assert!(clock.windows(2).all(|w| w[1] >= w[0]));
    assert!((clock[0] - T0 as f64 * 1e-9).abs() < 0.05);
    assert!((clock.last().unwrap() - (T0 as f64 * 1e-9 + 0.99)).abs() < 0.05);

    // --topics and --start-offset select what is published.
    let opts = ReplayOptions {
        rate: 10.0,
        topics: vec!["/custom/raw".into()],
        start_offset: 0.5,
        domain_id: 65,
        ..ReplayOptions::default()
    };
    let s = replay(&bag, &opts).expect("replay");
    assert_eq!(s.published.len(), 1);
    assert_eq!(s.published["/custom/raw"], 5);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = Duration::ZERO;
}

#[test]
fn a_start_offset_past_the_bag_is_refused_before_anything_is_published() {
    // it played nothing and exited 0 before; now the offset is checked against the
    // messages' span before a participant exists (the guard: in case it did not)
    if !netns::test_guard("a_start_offset_past_the_bag_is_refused_before_anything_is_published") {
        return;
    }
    let dir = support::scratch("replay", "offset");
    let bag = dir.join("in.mcap");
    write_bag(&bag);
    let b = bag.to_str().unwrap();
    for offset in ["1000", "-1"] {
        let arg = format!("--start-offset={offset}");
        let (code, _, err) = support::knee_sim_status(&["replay", b, &arg]);
        assert_eq!(code, 2, "--start-offset {offset}: {err}");
        assert!(
            err.contains(&format!("--start-offset {offset} s: allowed 0 to")),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
