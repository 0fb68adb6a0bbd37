//! Helpers shared by the integration tests that run the binary or read the reference
//! data (each test file is its own crate and includes this module).

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Run the `knee_sim` binary with `args`.
pub fn knee_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_knee_sim"))
        .args(args)
        .output()
        .expect("run knee_sim")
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
