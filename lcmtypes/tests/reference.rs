//! THE reference test: the official lcm-gen (PyPI lcm 1.5.3, in the workspace's .venv) makes
//! Python classes from every .lcm file; for every generated type, the class's fingerprint must
//! equal ours, and for random values of every field kind the reference must encode exactly
//! our bytes and decode our bytes to exactly our value. One Python process for all cases.

use fluentpick_msgs::registry::test_types;
use fluentpick_msgs::sample::Sampler;
use serde_json::Value;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const CASES_PER_TYPE: u64 = 24;

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The venv with the reference tools, or `None` (after saying why) when the test may skip.
fn venv() -> Option<PathBuf> {
    let dir = std::env::var_os("FLUENTPICK_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest_dir().join("../.venv"));
    if dir.join("bin/lcm-gen").exists() && dir.join("bin/python").exists() {
        return Some(dir);
    }
    if std::env::var("FLUENTPICK_REQUIRE_REFERENCE").as_deref() == Ok("1") {
        panic!(
            "reference tools missing at {} (FLUENTPICK_REQUIRE_REFERENCE=1): run scripts/venv.sh",
            dir.display()
        );
    }
    eprintln!("skipped: reference tools missing, run scripts/venv.sh");
    None
}

fn lcm_files() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in ["fluentpick", "conformance"] {
        out.extend(lcm_codegen::lcm_files(&manifest_dir().join(dir)).unwrap());
    }
    out
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn lcm_gen_python(venv: &Path, out: &Path) {
    let status = Command::new(venv.join("bin/lcm-gen"))
        .arg("-p")
        .arg("--ppath")
        .arg(out)
        .args(lcm_files())
        .status()
        .expect("run lcm-gen");
    assert!(status.success(), "lcm-gen -p failed");
}

#[test]
fn fingerprints_and_bytes_match_the_reference_lcm_gen() {
    let Some(venv) = venv() else { return };
    let tmp = tempfile::tempdir().unwrap();
    lcm_gen_python(&venv, tmp.path());

    // cases: every type, CASES_PER_TYPE random values each
    let mut cases = Vec::new();
    let mut input = String::new();
    for t in test_types() {
        for seed in 0..CASES_PER_TYPE {
            let mut g = Sampler::new(seed * 7919 + t.info.fingerprint);
            let (bytes, json) = (t.sample)(&mut g).unwrap();
            let line = serde_json::json!({"type": t.info.name, "json": json, "hex": hex(&bytes)});
            input.push_str(&line.to_string());
            input.push('\n');
            cases.push((t, bytes, json));
        }
    }

    let mut child = Command::new(venv.join("bin/python"))
        .arg(manifest_dir().join("reference_check.py"))
        .arg(tmp.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python");
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let output = child.wait_with_output().unwrap();
    let written = writer.join().unwrap();
    assert!(
        output.status.success(),
        "reference_check.py failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    written.unwrap();
    let answers: Vec<Value> = String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(answers.len(), cases.len());

    let mut failures = Vec::new();
    let mut fingerprints_checked = std::collections::BTreeSet::new();
    for ((t, bytes, json), a) in cases.iter().zip(&answers) {
        let name = t.info.name;
        assert_eq!(a["type"], name);
        let ours = format!("{:016x}", t.info.fingerprint);
        if a["fp"] != ours.as_str() {
            failures.push(format!("{name}: fingerprint {ours}, reference {}", a["fp"]));
            continue;
        }
        fingerprints_checked.insert(name);
        if a["enc"] != hex(bytes).as_str() {
            failures.push(format!(
                "{name}: reference encodes {json}\n  as {} {}\n  we  {}",
                a["enc"],
                a["enc_error"],
                hex(bytes)
            ));
        }
        if a["dec"] != *json {
            failures.push(format!(
                "{name}: reference decodes our bytes to {} {}\n  we had {json}",
                a["dec"], a["dec_error"]
            ));
        }
        if a["reenc"] != hex(bytes).as_str() {
            failures.push(format!(
                "{name}: reference re-encodes our bytes as {}",
                a["reenc"]
            ));
        }
        // the reference's bytes decode to the same value here, too
        if let Some(theirs) = a["enc"].as_str() {
            let theirs: Vec<u8> = (0..theirs.len())
                .step_by(2)
                .map(|i| u8::from_str_radix(&theirs[i..i + 2], 16).unwrap())
                .collect();
            match (t.decode)(&theirs) {
                Ok((again, j)) if again == *bytes && j == *json => {}
                other => failures.push(format!(
                    "{name}: decoding the reference's bytes gave {other:?}"
                )),
            }
        }
    }
    let shown: Vec<_> = failures.iter().take(6).cloned().collect();
    assert!(
        failures.is_empty(),
        "{} mismatches, the first:\n{}",
        failures.len(),
        shown.join("\n")
    );
    assert_eq!(fingerprints_checked.len(), test_types().len());
    // every fluentpick type is among them
    for t in fluentpick_msgs::registry::all_types() {
        assert!(fingerprints_checked.contains(t.name), "{}", t.name);
    }
}
