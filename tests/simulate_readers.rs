//! A recorded `knee_sim simulate` run read by independent readers (Python `mcap` +
//! `mcap-ros2-support`, and `rosbags`): every message decodes, the counts equal what
//! `knee_sim info` reports, and the contact forces and poses agree with what knee_sim
//! reported in its summary and with knee_sim's own reader.
//!
//! The interpreter is `$KNEE_SIM_PYTHON`, default `.venv/bin/python`; without it the
//! test prints a note and passes, unless `CI=true`, where it fails.

use std::path::Path;
use std::process::Command;

mod python_support;

use knee_sim::msgs::geometry_msgs::PoseStamped;
use knee_sim::record::Reader;
use python_support::python;

fn knee_sim(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_knee_sim"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "knee_sim {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn independent_readers_decode_a_simulate_run_and_agree_with_knee_sim() {
    let Some(py) = python() else { return };
    let dir = std::env::temp_dir().join(format!("knee_sim_simreaders_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mcap = dir.join("run.mcap");
    let summary = dir.join("run.json");
    knee_sim(&[
        "simulate",
        "--cycles",
        "1",
        "-q",
        "-p",
        "contact.mesh_size:=0.0006",
        "--out",
        mcap.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    let info: serde_json::Value =
        serde_json::from_str(&knee_sim(&["info", "--json", mcap.to_str().unwrap()])).unwrap();
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let out = Command::new(&py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_simulate.py"))
        .arg(&mcap)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seen: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();

    // knee_sim's own reader: the last pose
    let mut last = None;
    for m in Reader::open(&mcap).unwrap() {
        let m = m.unwrap();
        if m.topic() == "/knee/femur_pose" {
            last = Some(m.decode::<PoseStamped>().unwrap().pose.position);
        }
    }
    let last = last.expect("poses recorded");

    let topics = info["topics"].as_array().expect("info lists topics");
    assert!(topics.len() >= 10, "{info}");
    for reader in ["mcap", "rosbags"] {
        let s = &seen[reader];
        for t in topics {
            let name = t["name"].as_str().unwrap();
            assert_eq!(
                s["counts"][name].as_u64(),
                t["count"].as_u64(),
                "{reader} count of {name}"
            );
        }
        // the recorded contact forces (sampled at pressure_rate) peak at or below the
        // summary's peak over every step, and close to it
        for (i, key) in ["medial_force_n", "lateral_force_n"].iter().enumerate() {
            let rec = s["peak_force"][i].as_f64().unwrap();
            let peak = sum["peak"][key].as_f64().unwrap();
            assert!(
                rec <= peak * (1.0 + 1e-9) && rec > 0.85 * peak,
                "{reader} {key}: {rec} vs {peak}"
            );
        }
        let p = s["last_pose"].as_array().unwrap();
        let p: Vec<f64> = p.iter().map(|v| v.as_f64().unwrap()).collect();
        // exact but for serde_json's last-ulp float parsing
        for (a, b) in p.iter().zip([last.x, last.y, last.z]) {
            assert!(
                (a - b).abs() <= 1e-15 * b.abs().max(1e-3),
                "{reader} last pose {p:?}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
