//! Recordings checked by independent readers: the Python `mcap` + `mcap-ros2-support`
//! packages (decoding from the schemas embedded in the file) and `rosbags` (typestore
//! from the embedded schemas; its own serializer re-encodes every message), run as the
//! scripts in `tests/python/`.
//!
//! The interpreter is `$KNEE_SIM_PYTHON`, default `.venv/bin/python` at the repository
//! root (made by `launch_scripts/setup_venv.sh`). Without it the tests print a note and
//! pass, unless `CI=true`, where they fail.

mod support;

use std::path::Path;
use std::process::Command;

use knee_io::msgs::std_msgs::Float64;
use knee_io::qos::Qos;
use knee_io::record::{self, RecordOptions, Recorder};
use support::messages::*;
use support::python;

/// Run `tests/python/<script>` with `args`; panics with its output unless it succeeds.
fn run(py: &Path, script: &str, args: &[&Path]) -> String {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python");
    let out = Command::new(py)
        .arg(dir.join(script))
        .args(args)
        .current_dir(&dir)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", py.display()));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{script} failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    println!("{stdout}");
    stdout
}

fn write_expected(path: &Path, exp: &[Expected]) {
    std::fs::write(path, serde_json::to_string(exp).unwrap()).unwrap();
}

#[test]
fn mcap_ros2_support_decodes_every_type() {
    let Some(py) = python() else { return };
    let dir = record_scratch("py-mcap");
    let file = dir.join("all.mcap");
    let exp = record_every_type(&file, false, 3);
    let json = dir.join("expected.json");
    write_expected(&json, &exp);
    let out = run(&py, "check_mcap_ros2.py", &[&file, &json]);
    assert!(
        out.contains(&format!("{} messages of {TYPE_COUNT} types", exp.len())),
        "{out}"
    );
}

#[test]
fn rosbags_decodes_and_reencodes_every_type() {
    let Some(py) = python() else { return };
    let dir = record_scratch("py-rosbags");
    let file = dir.join("all.mcap");
    let exp = record_every_type(&file, false, 3);
    let json = dir.join("expected.json");
    write_expected(&json, &exp);
    let out = run(&py, "check_rosbags.py", &[&file, &json]);
    assert!(
        out.contains(&format!("{} re-encoded to identical bytes", exp.len())),
        "{out}"
    );
}

#[test]
fn rosbags_reads_the_bag_folder() {
    let Some(py) = python() else { return };
    let dir = record_scratch("py-bagdir");
    let bag = dir.join("walking");
    let exp = record_every_type(&bag, true, 2);
    let json = dir.join("expected.json");
    write_expected(&json, &exp);
    // A folder path makes rosbags read metadata.yaml, then the .mcap it names.
    let out = run(&py, "check_rosbags.py", &[&bag, &json]);
    assert!(out.contains(&format!("{} messages", exp.len())), "{out}");
}

fn record_flexion(path: &Path, n: u64) {
    let rec = Recorder::create(path, RecordOptions::default()).unwrap();
    let ch = rec
        .channel::<Float64>("/knee/flexion_angle", Qos::ros_default())
        .unwrap();
    for i in 0..n {
        rec.write(&ch, i * 10_000_000, &Float64 { data: i as f64 })
            .unwrap();
    }
    rec.close().unwrap();
}

#[test]
fn recovered_files_are_read_by_independent_readers() {
    let Some(py) = python() else { return };
    let dir = record_scratch("py-recover");
    let good = dir.join("good.mcap");
    let n = 500;
    record_flexion(&good, n);
    run(
        &py,
        "check_sequence.py",
        &[&good, Path::new(&n.to_string())],
    );
    let bytes = std::fs::read(&good).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let data: Vec<_> = summary
        .chunk_indexes
        .iter()
        .filter(|c| !c.message_index_offsets.is_empty())
        .collect();
    let count = |c: &mcap::records::ChunkIndex| -> u64 {
        summary
            .read_message_indexes(&bytes, c)
            .unwrap()
            .values()
            .map(|v| v.len() as u64)
            .sum()
    };

    // Truncated in the 3rd data chunk: both readers refuse the file; the recovered file
    // has exactly the messages of the first two data chunks.
    let c = data[2];
    let cut = dir.join("cut.mcap");
    std::fs::write(
        &cut,
        &bytes[..(c.chunk_start_offset + c.chunk_length / 2) as usize],
    )
    .unwrap();
    run(&py, "check_sequence.py", &[&cut, Path::new("--unreadable")]);
    let fixed = dir.join("cut.recovered.mcap");
    let report = record::recover(&cut, &fixed).unwrap();
    let kept = count(data[0]) + count(data[1]);
    assert_eq!(report.messages_kept, kept);
    run(
        &py,
        "check_sequence.py",
        &[&fixed, Path::new(&kept.to_string())],
    );

    // A corrupted chunk (the first data chunk, so that the values still count 0..):
    // rosbags and the CRC-checking mcap reader refuse it; the recovery keeps the rest.
    let first = data[0];
    let mut flipped = bytes.clone();
    let mid = (first.chunk_start_offset + first.chunk_length * 2 / 3) as usize;
    for b in &mut flipped[mid..mid + 8] {
        *b ^= 0xa5;
    }
    let bad = dir.join("flipped.mcap");
    std::fs::write(&bad, &flipped).unwrap();
    run(&py, "check_sequence.py", &[&bad, Path::new("--unreadable")]);
    let fixed = dir.join("flipped.recovered.mcap");
    let report = record::recover(&bad, &fixed).unwrap();
    assert_eq!(report.dropped[0].messages, Some(count(first)));
    assert_eq!(report.messages_kept, n - count(first));
    // The survivors start at the first message of the second data chunk.
    let out = run(&py, "check_mcap_first.py", &[&fixed]);
    assert!(
        out.contains(&format!(
            "first {} count {}",
            count(first),
            n - count(first)
        )),
        "{out}"
    );

    // Not MCAP: our reader and both independent readers refuse it.
    let text = dir.join("gait.mcap");
    std::fs::write(&text, "time,flexion,fx,fy,fz,mx,my,mz\n0,0,0,0,0,0,0,0\n").unwrap();
    run(
        &py,
        "check_sequence.py",
        &[&text, Path::new("--unreadable")],
    );
    assert!(record::recover(&text, dir.join("x.mcap")).is_err());
    assert!(record::info(&text).is_err());
}

/// A file as another writer makes it (rosbag2 writes a `rosbag2` metadata record), with
/// a data chunk corrupted: the recovered file keeps every metadata record, and the Python
/// `mcap` reader reads them back as written.
#[test]
fn recovery_keeps_metadata_records() {
    let Some(py) = python() else { return };
    let dir = record_scratch("py-recover-metadata");
    let good = dir.join("foreign.mcap");
    let meta = [
        (
            "origin",
            vec![("tool", "a foreign writer"), ("units", "SI")],
        ),
        (
            "rosbag2",
            vec![("serialized_metadata", "rosbag2_bagfile_information: {}")],
        ),
    ];
    let as_record = |(name, pairs): &(&str, Vec<(&str, &str)>)| mcap::records::Metadata {
        name: name.to_string(),
        metadata: pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
    };
    let n = 300u64;
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&good).unwrap());
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .chunk_size(Some(1024))
            .create(f)
            .unwrap();
        let schema = w
            .add_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
            .unwrap();
        let ch = w
            .add_channel(schema, "/knee/flexion_angle", "cdr", &Default::default())
            .unwrap();
        w.write_metadata(&as_record(&meta[0])).unwrap();
        for i in 0..n {
            let mut cdr = vec![0u8, 1, 0, 0];
            cdr.extend_from_slice(&(i as f64).to_le_bytes());
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: i * 10_000_000,
                publish_time: i * 10_000_000,
            };
            w.write_to_known_channel(&header, &cdr).unwrap();
        }
        w.write_metadata(&as_record(&meta[1])).unwrap();
        w.finish().unwrap();
    }
    let bytes = std::fs::read(&good).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let chunk = &summary.chunk_indexes[summary.chunk_indexes.len() / 2];
    let mut flipped = bytes.clone();
    let mid = (chunk.chunk_start_offset + chunk.chunk_length * 2 / 3) as usize;
    for b in &mut flipped[mid..mid + 8] {
        *b ^= 0xa5;
    }
    let bad = dir.join("flipped.mcap");
    std::fs::write(&bad, &flipped).unwrap();
    let fixed = dir.join("flipped.recovered.mcap");
    let report = record::recover(&bad, &fixed).unwrap();
    assert_eq!((report.metadata_kept, report.metadata_dropped), (2, 0));
    assert!(
        report.messages_kept < n && report.messages_kept > n / 2,
        "{report:?}"
    );
    let out = run(&py, "check_metadata.py", &[&fixed]);
    let got: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let want: Vec<serde_json::Value> = meta
        .iter()
        .map(|(name, pairs)| {
            let map: serde_json::Map<_, _> = pairs
                .iter()
                .map(|(k, v)| (k.to_string(), serde_json::Value::from(*v)))
                .collect();
            serde_json::json!([name, map])
        })
        .collect();
    assert_eq!(got["metadata"], serde_json::Value::from(want), "{out}");
    assert_eq!(got["messages"], report.messages_kept, "{out}");
}

/// A rosbag2 version-9 folder as rosbags 0.11 writes it (`offered_qos_profiles: []`, a
/// YAML list rather than text) is read by `info` and by `simulate --gait`.
#[test]
fn a_rosbags_version_9_folder_is_read() {
    let Some(py) = python() else { return };
    let dir = record_scratch("py-v9");
    let bag = dir.join("gait_v9");
    run(&py, "write_rosbags_v9.py", &[&bag]);
    let meta = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    assert!(meta.contains("version: 9") && meta.contains("offered_qos_profiles: []"));
    let info = record::info(&bag).unwrap();
    assert_eq!(info.message_count, 400);
    let names: Vec<&str> = info.topics.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["/knee/femur_load", "/knee/flexion_angle"]);
    let flex: Vec<f64> = record::Reader::open(&bag)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.is::<Float64>())
        .map(|m| m.decode::<Float64>().unwrap().data)
        .collect();
    assert_eq!(flex.len(), 200);
    assert!((flex[25] - (0.35 + 0.3 * (2.0 * std::f64::consts::PI * 0.25).sin())).abs() < 1e-12);
    let summary = dir.join("run.json");
    let (code, _, err) = support::knee_sim_status(&[
        "simulate",
        "-q",
        "--gait",
        bag.to_str().unwrap(),
        "--cycles",
        "1",
        "-p",
        "contact.mesh_size:=0.001",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert!(s["sim_time_s"].as_f64().unwrap() > 1.9, "{s}");
    // The load reached the contact: the peak condyle forces carry the 1.2 kN peak.
    let peak = s["peak"]["medial_force_n"].as_f64().unwrap()
        + s["peak"]["lateral_force_n"].as_f64().unwrap();
    assert!(peak > 1000.0, "{s}");
}
