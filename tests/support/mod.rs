//! Helpers shared by the integration tests (each test file is its own crate and
//! includes this module with `mod support;`):
//!
//! * here: running the `knee_sim` binary, scratch folders, the reference data, the
//!   Python interpreter of the independent readers and peers;
//! * [`node`]: a node running in the test process, its configs, Python DDS peers;
//! * [`mock_physics`]: the node's clearly-labelled test double;
//! * [`messages`]: a sample of every message type with known values.

#![allow(dead_code)]

pub mod messages;
pub mod mock_physics;
pub mod node;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Run the `knee_sim` binary with `args`.
pub fn knee_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_knee_sim"))
        .args(args)
        .output()
        .expect("run knee_sim")
}

/// Run the `knee_sim` binary with `args`, which must succeed (else the test fails with
/// its stderr).
pub fn knee_sim_ok(args: &[&str]) -> Output {
    let o = knee_sim(args);
    assert!(
        o.status.success(),
        "knee_sim {}: {}\n{}",
        args.join(" "),
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Run `knee_sim` with `args`: (exit code, −1 if killed; stdout; stderr).
pub fn knee_sim_status(args: &[&str]) -> (i32, String, String) {
    let o = knee_sim(args);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A fresh, empty scratch directory `<prefix>_<name>_<pid>` under the target's temp dir.
pub fn scratch(prefix: &str, name: &str) -> PathBuf {
    let base = option_env!("CARGO_TARGET_TMPDIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("knee_sim_tests"));
    let d = base.join(format!("{prefix}_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// RFC 4180 fields of one CSV line (quoted fields may hold commas and doubled quotes).
pub fn csv_fields(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                out.last_mut().unwrap().push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(String::new()),
            (c, _) => out.last_mut().unwrap().push(c),
        }
    }
    out
}

/// Every CSV table of a study report folder (file name, text), sorted by name; `runs.csv`
/// without its `wall_time_s` column (the one column that differs between two runs of the
/// same study), as field lists.
pub fn report_tables(dir: &Path) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let mut t = std::fs::read_to_string(&p).unwrap();
            if name == "runs.csv" {
                let rows: Vec<Vec<String>> = t.lines().map(csv_fields).collect();
                let k = rows[0].iter().position(|h| h == "wall_time_s").unwrap();
                t = rows
                    .into_iter()
                    .map(|mut r| {
                        r.remove(k);
                        format!("{r:?}\n")
                    })
                    .collect();
            }
            (name, t)
        })
        .collect();
    v.sort();
    v
}

/// `../shared/reference/gc6_dm` (the 6th Grand Challenge implant), if present; with
/// `CI=true` its absence is a failure, otherwise a printed note and `None`.
pub fn gc6_dir() -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for base in [root.join("../shared"), root.join("../../shared")] {
        let d = base.join("reference/gc6_dm");
        if d.join("Femoral_Component_contact.stl").exists() {
            return Some(d);
        }
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but ../shared/reference/gc6_dm is missing");
    }
    eprintln!("note: ../shared/reference/gc6_dm not found; skipping the GC6 checks");
    None
}

/// The Python interpreter of the independent-reader tests: `$KNEE_SIM_PYTHON`, default
/// `<repo>/.venv/bin/python` (made by `launch_scripts/setup_venv.sh`). Missing: a printed
/// note and `None`, unless `CI=true`, where it panics.
pub fn python() -> Option<PathBuf> {
    interpreter(
        "KNEE_SIM_PYTHON",
        ".venv",
        "Python reader",
        "launch_scripts/setup_venv.sh",
    )
}

/// A peer's Python interpreter: `$<var>`, default `<repo>/<venv>/bin/python` (made by
/// the `setup` script). Missing: a printed note naming `what` and `None`, unless
/// `CI=true`, where it panics.
pub fn interpreter(var: &str, venv: &str, what: &str, setup: &str) -> Option<PathBuf> {
    let py = std::env::var_os(var).map(PathBuf::from).unwrap_or_else(|| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(venv)
            .join("bin/python")
    });
    if py.exists() {
        return Some(py);
    }
    let msg = format!(
        "no {what} interpreter at {} (set {var}, or run {setup})",
        py.display()
    );
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{msg}");
    }
    // Straight to stderr, past the test harness's capture, so the note is seen.
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "SKIPPED: {msg}");
    None
}
