//! The JSON Schemas the code generator writes, checked by the reference `jsonschema` package:
//! each is a valid draft 2020-12 schema, and random valid messages of every generated type (the
//! conformance types too: byte arrays, nested and self-referential types, multi-dimensional
//! and const-sized arrays) validate against their type's schema in the form the MCAP export and
//! the bridge write. The vendored Foxglove schemas are valid too.
//!
//! Skipped (printing why) without the reference venv, unless FLUENTPICK_REQUIRE_REFERENCE=1.

use fluentpick_foxglove::{JsonConverter, SceneSchema};
use fluentpick_msgs::sample::Sampler;
use fluentpick_tests::{Venv, run_python};
use serde_json::{Value, json};

const SAMPLES: usize = 25;

const CHECK: &str = r#"
import json, sys
from jsonschema import Draft202012Validator
cases = json.load(open(sys.argv[1]))
bad = []
for c in cases:
    for key in ("strict", "relaxed"):
        Draft202012Validator.check_schema(c[key])
    v = Draft202012Validator(c["strict"])
    r = Draft202012Validator(c["relaxed"])
    for i, m in enumerate(c["values"]):
        for name, val in (("strict", v), ("relaxed", r)):
            e = next(iter(val.iter_errors(m)), None)
            if e is not None:
                bad.append(f'{c["name"]} #{i} ({name}): {e.message} at {list(e.path)}')
    for i, m in enumerate(c.get("invalid", [])):
        if v.is_valid(m):
            bad.append(f'{c["name"]}: invalid value #{i} accepted')
print(json.dumps({"types": len(cases), "bad": bad[:10]}))
"#;

#[test]
fn generated_schemas_are_valid_and_describe_every_type_s_json() {
    let Some(venv) = Venv::find("generated JSON Schemas") else {
        return;
    };
    let mut converter = JsonConverter::new();
    let mut sampler = Sampler::new(7);
    let mut cases = Vec::new();
    for t in fluentpick_msgs::registry::test_types() {
        let info = &t.info;
        let values: Vec<Value> = (0..SAMPLES)
            .map(|_| {
                let (bytes, _) = (t.sample)(&mut sampler).unwrap();
                let m = converter.convert_as(info, &bytes).unwrap();
                assert!(
                    !m.non_finite,
                    "{}: the sampler draws finite floats",
                    info.name
                );
                m.value
            })
            .collect();
        // A value with a member missing must not validate.
        let invalid: Vec<Value> = values
            .first()
            .and_then(|v| v.as_object())
            .filter(|o| !o.is_empty())
            .map(|o| {
                let mut o = o.clone();
                let k = o.keys().next().unwrap().clone();
                o.remove(&k);
                vec![Value::Object(o)]
            })
            .unwrap_or_default();
        cases.push(json!({
            "name": info.name,
            "strict": serde_json::from_str::<Value>(info.json_schema).unwrap(),
            "relaxed": serde_json::from_str::<Value>(info.json_schema_relaxed).unwrap(),
            "values": values,
            "invalid": invalid,
        }));
    }
    for s in SceneSchema::ALL {
        let schema: Value = serde_json::from_str(s.json_schema()).unwrap();
        cases.push(json!({"name": s.name(), "strict": schema, "relaxed": schema, "values": []}));
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cases.json");
    std::fs::write(&file, serde_json::to_vec(&cases).unwrap()).unwrap();
    let out: Value =
        serde_json::from_str(&run_python(&venv, None, CHECK, &[file.to_str().unwrap()])).unwrap();
    assert_eq!(out["types"], cases.len());
    assert_eq!(out["bad"], json!([]), "{}", out["bad"]);
    assert!(cases.len() > 20, "the conformance types are included");
}
