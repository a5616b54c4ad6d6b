//! The `fluentpick` binary's node commands: default configurations and configuration errors.

use std::process::Command;

fn fluentpick(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fluentpick"))
        .args(args)
        .output()
        .expect("running fluentpick")
}

fn workspace_file(rel: &str) -> String {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    std::fs::read_to_string(root.join(rel)).unwrap()
}

#[test]
fn every_node_prints_its_shipped_default_config() {
    for node in [
        "franka-shim",
        "attractor",
        "frame-switcher",
        "gripper-scheduler",
        "joystick-teacher",
    ] {
        let out = fluentpick(&["run", node, "--print-default-config"]);
        assert!(
            out.status.success(),
            "{node}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8(out.stdout).unwrap(),
            workspace_file(&format!("config/{node}.toml")),
            "{node}"
        );
    }
}

#[test]
fn a_bad_config_is_refused_before_anything_runs_and_names_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("attractor.toml");
    std::fs::write(&path, "command_rate_hz = 100.0\ngoal_tolerance_m = -1.0\n").unwrap();
    let out = fluentpick(&[
        "run",
        "attractor",
        "--config",
        path.to_str().unwrap(),
        "--lcm-url",
        "memq://",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("goal_tolerance_m") && err.contains("attractor.toml"),
        "{err}"
    );
}

#[test]
fn up_runs_every_node_until_sigterm() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fluentpick"))
        .args(["up", "--lcm-url", "memq://"])
        .env("RUST_LOG", "info")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "still running");
    // SAFETY: the pid is our own child's, still running.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("all nodes up"), "{err}");
    assert!(!err.contains("node stopped"), "{err}");
}
