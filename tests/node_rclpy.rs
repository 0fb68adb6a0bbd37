//! Real ROS 2 in the loop: rclpy on rmw_fastrtps_cpp (ROS 2's default middleware, the
//! PyPI wheels that `launch_scripts/setup_ros_venv.sh` installs into `.venv-ros`) drives
//! the real `knee_sim node` and reads it (`tests/python/rclpy_peer.py`): it publishes
//! the gait, receives pose, twist, the pressure cloud, friction, diagnostics and the
//! implant surfaces, and calls the parameter services through rclpy's own
//! `AsyncParameterClient` (list, get, set, a refused set). The checks on content,
//! rates, latency and replies are in the script; this test runs both in the
//! loopback-only namespace and reports what the script measured.
//!
//! The interpreter is `$KNEE_SIM_ROS_PYTHON`, default `.venv-ros/bin/python`; without
//! it the test says so and passes, unless `CI=true`, where it fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

mod support;
use knee_ros::netns;
use support::node::{finish, lines_until, stderr_lines};

fn ros_python() -> Option<PathBuf> {
    let py = std::env::var_os("KNEE_SIM_ROS_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv-ros/bin/python"));
    if py.exists() {
        return Some(py);
    }
    let msg = format!(
        "no rclpy interpreter at {} (run launch_scripts/setup_ros_venv.sh or set \
         KNEE_SIM_ROS_PYTHON)",
        py.display()
    );
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{msg}");
    }
    eprintln!("SKIPPED: {msg}");
    None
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
    let mut child = Command::new(env!("CARGO_BIN_EXE_knee_sim"))
        .args(["node", "--ros-args", "-p", "contact.mesh_size:=0.0015"])
        .env("ROS_DOMAIN_ID", domain)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn knee_sim node");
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
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let (ok, rest) = finish(child, lines, Duration::from_secs(60));
    let log = format!("{}\n{rest}", log.join("\n"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "rclpy peer printed no report ({e}): {stdout}\n{}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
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
