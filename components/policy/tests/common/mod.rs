//! Shared helpers for the integration tests: finding the reference venv and running the script.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// The venv's python, or None (after printing the skip line) when missing and not required.
pub fn reference_python() -> Option<PathBuf> {
    let venv = std::env::var_os("FLUENTPICK_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join(".venv"));
    let py = venv.join("bin/python");
    if py.exists() {
        return Some(py);
    }
    if std::env::var("FLUENTPICK_REQUIRE_REFERENCE").as_deref() == Ok("1") {
        panic!(
            "reference tools missing at {} (FLUENTPICK_REQUIRE_REFERENCE=1): run scripts/venv.sh",
            venv.display()
        );
    }
    println!("skipped: reference tools missing, run scripts/venv.sh");
    None
}

/// Runs scripts/gp_reference.py fixtures into a fresh temp dir.
pub fn fixtures() -> Option<tempfile::TempDir> {
    let py = reference_python()?;
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(py)
        .arg(workspace_root().join("scripts/gp_reference.py"))
        .arg("fixtures")
        .arg(dir.path())
        .output()
        .expect("run gp_reference.py");
    assert!(
        out.status.success(),
        "gp_reference.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(dir)
}
