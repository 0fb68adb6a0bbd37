//! The Python interpreter of the independent-reader tests: `$KNEE_SIM_PYTHON`, default
//! `<repo>/.venv/bin/python` (made by `launch_scripts/setup_venv.sh`). Missing: a printed
//! note and `None`, unless `CI=true`, where it panics.

use std::path::{Path, PathBuf};

pub fn python() -> Option<PathBuf> {
    let py = std::env::var_os("KNEE_SIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    if py.exists() {
        return Some(py);
    }
    let msg = format!(
        "no Python reader interpreter at {} (set KNEE_SIM_PYTHON, or run \
         launch_scripts/setup_venv.sh)",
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
