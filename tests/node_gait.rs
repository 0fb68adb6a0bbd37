//! `node --gait ... --record ...` in-process (the CLI's path with the spring-mass TEST
//! DOUBLE physics instead of the simulation): the node runs from a gait file with no
//! other ROS software and records every input and output; the recording is read back
//! by the crate's reader and by an independent one (Python mcap + mcap-ros2-support).
//! Opens a DDS participant: run inside the loopback-only namespace.

mod common;

use std::time::Duration;

use common::*;
use knee_sim::msgs::geometry_msgs::{PoseStamped, WrenchStamped};
use knee_sim::msgs::std_msgs::Float64;
use knee_sim::msgs::{from_cdr, to_cdr, RosMessage};
use knee_sim::node::bag::{read_bag, McapSink, RecordSink};
use knee_sim::node::gait_feed::load_gait;
use knee_sim::node::netns;

fn write_gait_csv(dir: &std::path::Path) -> std::path::PathBuf {
    let mut s = String::from("time,flexion,fx,fy,fz,mx,my,mz\n");
    for i in 0..100 {
        let t = i as f64 * 0.01;
        s += &format!(
            "{t},{},0,-700,0,0,0,0\n",
            0.3 + 0.2 * (std::f64::consts::PI * t).sin()
        );
    }
    let p = dir.join("gait.csv");
    std::fs::write(&p, s).unwrap();
    p
}

#[test]
fn gait_bag_and_csv_give_the_same_feed() {
    let dir = std::env::temp_dir().join(format!("knee_sim_gait_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = load_gait(
        &write_gait_csv(&dir),
        "/knee/flexion_angle",
        "/knee/femur_load",
    )
    .unwrap();
    // The same samples as a bag (log time = sample time).
    let bag = dir.join("gait.mcap");
    let mut sink = McapSink::create(&bag).unwrap();
    let q = "- history: 1\n  depth: 10\n";
    for (t, f) in &csv.flexion {
        let ns = 1_000_000_000 + (t * 1e9).round() as u64;
        let cdr = to_cdr(&Float64 { data: *f }).unwrap();
        sink.write(
            "/knee/flexion_angle",
            &Float64::type_name(),
            &Float64::full_definition(),
            q,
            ns,
            &cdr,
        )
        .unwrap();
        let mut w = WrenchStamped::default();
        w.wrench.force.y = -700.0;
        let cdr = to_cdr(&w).unwrap();
        sink.write(
            "/knee/femur_load",
            &WrenchStamped::type_name(),
            &WrenchStamped::full_definition(),
            q,
            ns,
            &cdr,
        )
        .unwrap();
    }
    sink.finish().unwrap();
    let from_bag = load_gait(&bag, "/knee/flexion_angle", "/knee/femur_load").unwrap();
    assert_eq!(from_bag.flexion.len(), 100);
    for (a, b) in from_bag.flexion.iter().zip(&csv.flexion) {
        assert!((a.0 - b.0).abs() < 1e-9 && a.1 == b.1);
    }
    assert!(
        (from_bag.period - 1.0).abs() < 1e-9,
        "period {}",
        from_bag.period
    );
    assert_eq!(from_bag.load[5].1.y, -700.0);
    // Topics absent under the asked names are found by type.
    let by_type = load_gait(&bag, "/other/flexion", "/other/load").unwrap();
    assert_eq!(by_type.flexion.len(), 100);
}

#[test]
fn node_runs_from_a_gait_and_records_a_readable_mcap() {
    if !netns::test_guard("node_runs_from_a_gait_and_records_a_readable_mcap") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("knee_sim_node_gait_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out.mcap");
    let mut cfg = config(64, &[]);
    cfg.gait = Some(
        load_gait(
            &write_gait_csv(&dir),
            "/knee/flexion_angle",
            "/knee/femur_load",
        )
        .unwrap(),
    );
    cfg.record = Some(Box::new(McapSink::create(&out).unwrap()));
    cfg.duration = Some(2.5);
    let summary = knee_sim::node::run(cfg, Box::new(MockPhysics::new())).expect("node run");
    assert!(summary.sim_time > 2.0, "{summary:?}");

    let msgs = read_bag(&out).unwrap();
    let count = |topic: &str| msgs.iter().filter(|m| m.topic == topic).count();
    // 2.5 s of node clock; the physics starts at the first gait sample.
    let poses = count("/knee/femur_pose");
    assert!((400..=510).contains(&poses), "poses {poses}");
    assert_eq!(count("/tf"), poses);
    let contacts = count("/knee/contact");
    assert!((100..=128).contains(&contacts), "contacts {contacts}");
    assert!(count("/knee/flexion_angle") >= 240, "inputs recorded");
    assert!(count("/knee/femur_load") >= 240);
    assert_eq!(count("/knee/surfaces"), 1);
    assert!(count("/knee/wear") >= 2);
    assert!(count("/diagnostics") >= 2);
    // The femur settles at y0 + Fy/k under the gait's -700 N.
    let last: PoseStamped = from_cdr(
        &msgs
            .iter()
            .rev()
            .find(|m| m.topic == "/knee/femur_pose")
            .unwrap()
            .data,
    )
    .unwrap();
    assert!(
        (last.pose.position.y - (0.02 - 700.0 / 1e6)).abs() < 1e-5,
        "{:?}",
        last.pose.position
    );
    assert_eq!(last.header.frame_id, "tibia");
    assert_eq!(summary.published["/knee/femur_pose"] as usize, poses);

    // Independent reader.
    let Some(py) = python_with("mcap_ros2") else {
        return;
    };
    let script = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python/node_check_mcap.py");
    let o = std::process::Command::new(&py)
        .arg(script)
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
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
    let _ = Duration::ZERO;
}
