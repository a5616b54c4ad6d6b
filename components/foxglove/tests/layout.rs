//! The shipped Foxglove layout (`config/foxglove/fluentpick.json`) refers only to what the
//! export and the bridge publish: each panel's topics exist, each plotted field exists in its
//! type's JSON Schema (array indices within the array's size), and the panel tree and the panel
//! configurations name the same panels.

use fluentpick_foxglove::scene::TOPICS;
use fluentpick_msgs::channels::ALL;
use fluentpick_msgs::registry::type_by_name;
use serde_json::Value;
use std::collections::BTreeSet;

fn layout() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/foxglove/fluentpick.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Checks `TOPIC.field[i].field` against the topic's type schema.
fn check_path(path: &str) -> Result<(), String> {
    let (topic, fields) = path.split_once('.').unwrap_or((path, ""));
    let channel = ALL
        .iter()
        .find(|c| c.name == topic)
        .ok_or(format!("{path}: no LCM channel {topic}"))?;
    let info = type_by_name(channel.type_name).unwrap();
    let mut schema: Value = serde_json::from_str(info.json_schema).unwrap();
    for part in fields.split('.').filter(|p| !p.is_empty()) {
        let (name, index) = match part.split_once('[') {
            Some((n, i)) => (n, Some(i.trim_end_matches(']').parse::<u64>().unwrap())),
            None => (part, None),
        };
        schema = schema["properties"][name].clone();
        if schema.is_null() {
            return Err(format!("{path}: {} has no field {name}", info.name));
        }
        if let Some(i) = index {
            let max = schema["maxItems"].as_u64().unwrap_or(u64::MAX);
            if schema["type"] != "array" || i >= max {
                return Err(format!("{path}: {name}[{i}] is out of its array"));
            }
            schema = schema["items"].clone();
        }
    }
    Ok(())
}

fn panels_in(tree: &Value, out: &mut BTreeSet<String>) {
    match tree {
        Value::String(id) => {
            out.insert(id.clone());
        }
        Value::Object(o) => {
            panels_in(&o["first"], out);
            panels_in(&o["second"], out);
        }
        _ => panic!("unexpected layout node {tree}"),
    }
}

#[test]
fn the_layout_shows_only_what_is_published() {
    let l = layout();
    let configs = l["configById"].as_object().unwrap();
    let mut tree = BTreeSet::new();
    panels_in(&l["layout"], &mut tree);
    let ids: BTreeSet<String> = configs.keys().cloned().collect();
    assert_eq!(tree, ids);
    let scene: BTreeSet<&str> = TOPICS.iter().map(|(t, _)| *t).collect();
    let mut plotted = 0;
    for (id, c) in configs {
        if id.starts_with("3D!") {
            for topic in c["topics"].as_object().unwrap().keys() {
                assert!(
                    scene.contains(topic.as_str()),
                    "{id}: {topic} is not a scene topic"
                );
            }
            assert_eq!(c["followTf"], "world");
        }
        for p in c["paths"].as_array().into_iter().flatten() {
            check_path(p["value"].as_str().unwrap()).unwrap();
            plotted += 1;
        }
        if let Some(t) = c["topicPath"].as_str() {
            check_path(t).unwrap();
        }
    }
    assert!(plotted >= 6);
}

#[test]
fn a_wrong_path_is_caught() {
    assert!(check_path("MUDS_STATUS.gamma").is_ok());
    assert!(
        check_path("MUDS_STATUS.gama")
            .unwrap_err()
            .contains("no field gama")
    );
    assert!(
        check_path("FRANKA_STATE.linear_velocity[3]")
            .unwrap_err()
            .contains("out of its array")
    );
    assert!(check_path("NOT_A_CHANNEL.x").is_err());
}
