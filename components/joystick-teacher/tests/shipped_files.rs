//! Every shipped teacher file parses: the config, the gamepad mappings and the example scripts.

use fluentpick_teacher::{Config, Mapping, parse_script};
use std::path::PathBuf;

fn config_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config")
}

#[test]
fn teacher_config_parses_and_is_the_default() {
    let path = config_dir().join("joystick-teacher.toml");
    assert_eq!(Config::load(&path).unwrap(), Config::default());
}

#[test]
fn every_gamepad_mapping_parses() {
    let mut n = 0;
    for entry in std::fs::read_dir(config_dir().join("gamepad")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Mapping::load(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 1);
}

#[test]
fn every_example_script_parses() {
    let mut n = 0;
    for entry in std::fs::read_dir(config_dir().join("scripts")).unwrap() {
        let path = entry.unwrap().path();
        let Some(ext) = path.extension().and_then(|e| e.to_str()) else {
            continue;
        };
        if ext == "toml" || ext == "csv" {
            let text = std::fs::read_to_string(&path).unwrap();
            let events =
                parse_script(&text, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"));
            assert!(!events.is_empty(), "{}", path.display());
            n += 1;
        }
    }
    assert!(n >= 2);
}
