//! Every shipped scenario parses; the built-in default is the grocery file; errors name the key.
use std::path::PathBuf;

use fluentpick_sim::{DelayDistribution, Scenario, ScenarioError};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/scenarios")
}

#[test]
fn every_file_in_config_scenarios_parses() {
    let mut n = 0;
    let mut entries: Vec<_> = std::fs::read_dir(dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
    {
        let s = Scenario::from_file(p).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            Some(s.name.as_str()),
            p.file_stem().and_then(|s| s.to_str()),
            "name = file stem"
        );
        assert!(!s.objects.is_empty());
        let written = s.to_toml_string();
        assert_eq!(
            Scenario::from_toml_str(&written, "written").unwrap_or_else(|e| panic!("{e}")),
            s,
            "{}: the written scenario file reads back equal",
            p.display()
        );
        n += 1;
    }
    assert!(n >= 4, "grocery plus the Table II objects");
}

#[test]
fn built_in_default_is_the_grocery_file() {
    let file = Scenario::from_file(&dir().join("grocery.toml")).unwrap();
    assert_eq!(Scenario::default(), file);
    assert_eq!(
        file.gripper_delay,
        DelayDistribution::Uniform {
            min_s: 0.56,
            max_s: 1.54
        }
    );
    let names: Vec<_> = file.objects.iter().map(|o| o.mass).collect();
    assert_eq!(names, vec![0.25]);
}

#[test]
fn table_ii_objects_are_there() {
    let masses: Vec<f64> = [
        "grocery",
        "table2-rigid-900g",
        "table2-flexible-100g",
        "table2-small-deformable-250g",
    ]
    .iter()
    .map(|n| {
        Scenario::from_file(&dir().join(format!("{n}.toml")))
            .unwrap()
            .objects[0]
            .mass
    })
    .collect();
    assert_eq!(masses, vec![0.25, 0.9, 0.1, 0.25]);
}

fn err(text: &str) -> String {
    Scenario::from_toml_str(text, "x.toml")
        .unwrap_err()
        .to_string()
}

fn grocery_with(from: &str, to: &str) -> String {
    let t = fluentpick_sim::scenario::GROCERY_TOML;
    assert!(t.contains(from), "{from}");
    t.replacen(from, to, 1)
}

#[test]
fn unknown_key_is_named() {
    let e = err(&grocery_with("mass = 0.25", "mass = 0.25\nmas = 1.0"));
    assert!(
        e.contains("x.toml") && e.contains("unknown field `mas`"),
        "{e}"
    );
    let e = err(&grocery_with("[table]", "[table]\nheigth = 1.0"));
    assert!(e.contains("unknown field `heigth`"), "{e}");
    let e = err(&grocery_with("min_s = 0.56", "min_s = 0.56\nmean_s = 1.0"));
    assert!(e.contains("unknown field `mean_s`"), "{e}");
}

#[test]
fn missing_and_mistyped_keys_are_named() {
    let e = err(&grocery_with("seed = 1\n", ""));
    assert!(e.contains("missing field `seed`"), "{e}");
    let e = err(&grocery_with(
        "topple_speed = 0.35",
        "topple_speed = \"fast\"",
    ));
    assert!(e.contains("topple_speed") || e.contains("line"), "{e}");
    let e = err(&grocery_with(
        "distribution = \"uniform\"",
        "distribution = \"gamma\"",
    ));
    assert!(e.contains("gamma"), "{e}");
    let e = err("name = \"x\"\nseed = 1\n[robot\n");
    assert!(e.starts_with("x.toml: ") && e.contains("line 3"), "{e}");
    let e = Scenario::from_file(std::path::Path::new("/nonexistent/s.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("/nonexistent/s.toml: cannot read: "), "{e}");
}

#[test]
fn nonsense_values_are_named_by_their_path() {
    let e = Scenario::from_toml_str(&grocery_with("mass = 0.25", "mass = -0.25"), "x.toml")
        .unwrap_err();
    assert!(
        matches!(&e, ScenarioError::Invalid { key, .. } if key == "objects[0].mass"),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "x.toml: `objects[0].mass`: must be a positive number"
    );
    let e = err(&grocery_with("max_s = 1.54", "max_s = 0.1"));
    assert!(e.contains("`gripper_delay.max_s`"), "{e}");
    let e = err(&grocery_with(
        "start_orientation = [0.0, 1.0, 0.0, 0.0]",
        "start_orientation = [0.0, 2.0, 0.0, 0.0]",
    ));
    assert!(e.contains("`robot.start_orientation`"), "{e}");
    let e = err(&grocery_with(
        "half_extent = [0.10, 0.08, 0.06]",
        "half_extent = [0.10, 0.0, 0.06]",
    ));
    assert!(e.contains("`goal.half_extent`"), "{e}");
}

/// Set-ups that parse but cannot be: each ran before and reported 100 % success.
#[test]
fn an_object_must_rest_on_a_surface_and_the_goal_above_the_table() {
    let object = "position = [0.55, -0.30, 0.0]";
    for (to, key, why) in [
        (
            "position = [0.55, -0.30, 0.2]",
            "objects[0].position",
            "floats",
        ),
        (
            "position = [0.55, -0.30, -0.05]",
            "objects[0].position",
            "inside the table",
        ),
        (
            "position = [1.5, -0.30, 0.0]",
            "objects[0].position",
            "off the table",
        ),
    ] {
        let e = Scenario::from_toml_str(&grocery_with(object, to), "x.toml").unwrap_err();
        assert!(
            matches!(&e, ScenarioError::Invalid { key: k, .. } if k == key)
                && e.to_string().contains(why),
            "{to}: {e}"
        );
    }
    let e = err(&grocery_with(
        "position = [0.50, 0.30, 0.16]",
        "position = [0.50, 0.30, -0.2]",
    ));
    assert!(
        e.contains("`goal.position`") && e.contains("below the table"),
        "{e}"
    );
    let e = err(&grocery_with(
        "start_position = [0.35, -0.30, 0.25]",
        "start_position = [0.35, -0.30, -0.1]",
    ));
    assert!(e.contains("`robot.start_position`"), "{e}");
    // Standing on the goal's board (z = its floor, 0.10 m) is a place an object can start.
    let on_board = grocery_with(object, "position = [0.50, 0.30, 0.10]");
    assert!(Scenario::from_toml_str(&on_board, "x.toml").is_ok());
}
