//! Shared helpers of the node's integration tests.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use knee_io::Params;
use knee_ros::{NodeConfig, NodeError, RunSummary};

pub use super::mock_physics::{MockLog, MockPhysics};

/// A node running in this process (its own DDS participant) with the test double.
pub struct RunningNode {
    pub stop: Arc<AtomicBool>,
    pub handle: Option<JoinHandle<Result<RunSummary, NodeError>>>,
    pub log: Arc<std::sync::Mutex<MockLog>>,
}

impl RunningNode {
    pub fn start(config: NodeConfig, physics: MockPhysics) -> RunningNode {
        let stop = config.stop.clone();
        let log = physics.log.clone();
        let handle = std::thread::spawn(move || knee_ros::run(config, Box::new(physics)));
        RunningNode {
            stop,
            handle: Some(handle),
            log,
        }
    }

    /// Stop and return the run summary (panics if the node failed).
    pub fn finish(mut self) -> RunSummary {
        self.stop.store(true, Ordering::SeqCst);
        self.handle
            .take()
            .unwrap()
            .join()
            .expect("node thread panicked")
            .expect("node failed")
    }
}

impl Drop for RunningNode {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// A node config on `domain` with parameter overrides (`NAME:=VALUE`).
pub fn config(domain: u16, overrides: &[&str]) -> NodeConfig {
    let ov: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let params: Params =
        knee_io::params::ros::load(&[] as &[PathBuf], &ov, "knee_sim").expect("params");
    let mut c = NodeConfig::new(params);
    c.domain_id = domain;
    c
}

/// The Python interpreter of the interop tests, when it has Cyclone DDS.
pub fn python_with(module: &str) -> Option<PathBuf> {
    let py = std::env::var_os("KNEE_SIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    let ok = std::process::Command::new(&py)
        .args(["-c", &format!("import {module}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if ok {
        Some(py)
    } else if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "{} cannot import {module}; run launch_scripts/setup_venv.sh",
            py.display()
        );
    } else {
        eprintln!(
            "SKIPPED: {} cannot import {module} (run launch_scripts/setup_venv.sh)",
            py.display()
        );
        None
    }
}

/// Run a Python script from tests/python with a deadline; (status ok, stdout+stderr).
pub fn run_python(py: &PathBuf, script: &str, args: &[&str], deadline: Duration) -> (bool, String) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python");
    let mut child = std::process::Command::new(py)
        .arg(dir.join(script))
        .args(args)
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn python");
    let start = std::time::Instant::now();
    loop {
        if let Some(_status) = child.try_wait().expect("wait") {
            break;
        }
        if start.elapsed() > deadline {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

/// The child's stderr lines, as they come (read on a thread of their own).
pub fn stderr_lines(child: &mut std::process::Child) -> std::sync::mpsc::Receiver<String> {
    use std::io::BufRead;
    let err = child.stderr.take().expect("stderr piped");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for l in std::io::BufReader::new(err).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    rx
}

/// Read `lines` until one contains `needle`, the child's stderr ends or `timeout`
/// passes: every line read (the last one holds `needle` when it came).
pub fn lines_until(
    lines: &std::sync::mpsc::Receiver<String>,
    needle: &str,
    timeout: Duration,
) -> Vec<String> {
    use std::sync::mpsc::RecvTimeoutError;
    let mut log = Vec::new();
    let start = std::time::Instant::now();
    while start.elapsed() < timeout {
        match lines.recv_timeout(Duration::from_secs(1)) {
            Ok(l) => {
                let found = l.contains(needle);
                log.push(l);
                if found {
                    break;
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
    log
}

/// Wait until the child exits (killed after `deadline`): whether it succeeded, and
/// every line of its stderr up to the end.
pub fn finish(
    mut child: std::process::Child,
    lines: std::sync::mpsc::Receiver<String>,
    deadline: Duration,
) -> (bool, String) {
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("child status") {
            break Some(s);
        }
        if start.elapsed() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let text: Vec<String> = lines.iter().collect();
    (status.is_some_and(|s| s.success()), text.join("\n"))
}

/// `knee_sim node ARGS` (the real binary, real physics) on ROS_DOMAIN_ID `domain`, run in
/// the repository root, stderr piped (read it with [`stderr_lines`]).
pub fn spawn_node(domain: &str, args: &[&str]) -> std::process::Child {
    std::process::Command::new(env!("CARGO_BIN_EXE_knee_sim"))
        .arg("node")
        .args(args)
        .env("ROS_DOMAIN_ID", domain)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn knee_sim node")
}
