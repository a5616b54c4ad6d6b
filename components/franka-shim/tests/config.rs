//! The shipped config is the default; errors name the key.
use std::path::PathBuf;

use fluentpick_shim::{ConfigError, ShimConfig};

fn file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/franka-shim.toml")
}

#[test]
fn default_equals_the_shipped_file() {
    assert_eq!(
        ShimConfig::from_file(&file()).unwrap(),
        ShimConfig::default()
    );
    assert_eq!(
        ShimConfig::from_toml_str("", "empty.toml").unwrap(),
        ShimConfig::default()
    );
}

/// The error for the shipped file with one line changed.
fn shipped_file_error(line: &str, replacement: &str) -> String {
    let text = std::fs::read_to_string(file())
        .unwrap()
        .replace(line, replacement);
    ShimConfig::from_toml_str(&text, "c.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn errors_name_the_key() {
    let e = ShimConfig::from_toml_str("[envelope]\nmax_forse = 3.0\n", "c.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.toml") && e.contains("unknown field `max_forse`"),
        "{e}"
    );
    let e = ShimConfig::from_toml_str("backend = \"ros\"\n", "c.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("ros"), "{e}");
    let e = ShimConfig::from_toml_str("[envelope]\nmax_force = -1.0\n", "c.toml").unwrap_err();
    assert!(
        matches!(&e, ConfigError::Invalid { key, .. } if key == "envelope.max_force"),
        "{e}"
    );
    assert_eq!(
        shipped_file_error("max_velocity = 1.7", "max_velocity = 9.0"),
        "c.toml: `limits.max_velocity`: must be within (0, 1.7] (Franka's limit, acceleration ×10)"
    );
    assert_eq!(
        shipped_file_error("max_acceleration = 1.0", "max_acceleration = 14.0"),
        "c.toml: `go_to_limits.max_acceleration`: must be within (0, 13] (Franka's limit)"
    );
    let e = ShimConfig::from_toml_str("[rates]\nobject_frame_hz = -1.0\n", "c.toml").unwrap_err();
    assert!(
        matches!(&e, ConfigError::Invalid { key, .. } if key == "rates.object_frame_hz"),
        "{e}"
    );
    let e = ShimConfig::from_toml_str(
        "[envelope]\nmax_force = 150.0\nmax_torque = = 3\n",
        "c.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("c.toml: ") && e.contains("line 3"), "{e}");
    let e = ShimConfig::from_file(std::path::Path::new("/nonexistent/shim.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("/nonexistent/shim.toml: cannot read: "),
        "{e}"
    );
    let e = ShimConfig::from_toml_str("[envelope]\nworkspace_min = [0.0, 0.0, 1.0]\n", "c.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`envelope.workspace_max`"), "{e}");
}

/// Every bound has a ceiling: an envelope that accepts `max_force = 1e308` bounds nothing.
#[test]
fn envelope_values_beyond_what_the_robot_can_mean_are_refused() {
    for (table, key, value) in [
        ("envelope", "max_force", "1e308"),
        ("envelope", "max_torque", "1e9"),
        ("envelope", "max_stiffness_translational", "1e9"),
        ("envelope", "max_stiffness_rotational", "inf"),
        ("envelope", "max_attractor_distance", "100.0"),
        ("envelope", "command_timeout_ms", "1e12"),
        ("envelope", "workspace_max", "[100.0, 0.6, 0.7]"),
        ("rates", "sim_world_hz", "1e9"),
    ] {
        let text = format!("[{table}]\n{key} = {value}\n");
        let e = ShimConfig::from_toml_str(&text, "c.toml").unwrap_err();
        let want = format!("{table}.{key}");
        assert!(
            matches!(&e, ConfigError::Invalid { key, .. } if *key == want),
            "{want} = {value}: {e}"
        );
    }
    assert!(ShimConfig::from_toml_str("[envelope]\nmax_force = 200.0\n", "c.toml").is_ok());
}
