//! lcmtypes/spy.sh: builds the Java type jar lcm-spy loads (and the Python types) with the
//! official lcm-gen. The GUI itself is not started here (no display).

use fluentpick_lcm::Message;
use std::path::{Path, PathBuf};
use std::process::Command;

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn venv() -> Option<PathBuf> {
    let dir = std::env::var_os("FLUENTPICK_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest_dir().join("../.venv"));
    if dir.join("bin/lcm-gen").exists() {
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

fn has(tool: &str) -> bool {
    Command::new(tool)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

fn type_names() -> Vec<String> {
    fluentpick_msgs::registry::all_types()
        .iter()
        .map(|t| t.name.trim_start_matches("fluentpick.").to_string())
        .collect()
}

fn spy(venv: &Path, args: &[&str]) -> std::process::Output {
    let out = Command::new(manifest_dir().join("spy.sh"))
        .args(args)
        .env("FLUENTPICK_VENV", venv)
        .output()
        .expect("run spy.sh");
    assert!(
        out.status.success(),
        "spy.sh {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn build_only_makes_a_jar_with_every_type_that_decodes_our_bytes() {
    let Some(venv) = venv() else { return };
    if !has("javac") || !has("java") {
        eprintln!("skipped: no JDK (javac) on this machine");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let jar = tmp.path().join("types.jar");
    spy(&venv, &["--build-only", "--jar", jar.to_str().unwrap()]);
    let listing = Command::new("jar").arg("tf").arg(&jar).output().unwrap();
    let listing = String::from_utf8(listing.stdout).unwrap();
    for name in type_names() {
        assert!(
            listing
                .lines()
                .any(|l| l == format!("fluentpick/{name}.class")),
            "{name} missing:\n{listing}"
        );
    }

    // the compiled reference classes decode bytes fluentpick encoded
    let lcm_jar = find(&venv.join("lib"), "lcm.jar").expect("lcm.jar in the wheel");
    let check = tmp.path().join("Check.java");
    std::fs::write(
        &check,
        "public class Check { public static void main(String[] a) throws Exception {\n\
         byte[] b = java.util.HexFormat.of().parseHex(a[0]);\n\
         fluentpick.franka_state_t s = new fluentpick.franka_state_t(b);\n\
         System.out.println(s.utime + \" \" + s.mode + \" \" + s.position[2] + \" \" + s.last_rejection); } }\n",
    )
    .unwrap();
    let msg = fluentpick_msgs::fluentpick::FrankaState {
        utime: 1234567,
        mode: fluentpick_msgs::fluentpick::FrankaState::MODE_HALTED,
        position: [0.0, 0.0, 0.25],
        last_rejection: "stale".into(),
        ..Default::default()
    };
    let hex: String = msg
        .encode()
        .unwrap()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let cp = format!("{}:{}", jar.display(), lcm_jar.display());
    let out = Command::new("java")
        .args(["-XX:TieredStopAtLevel=1", "-cp", &cp])
        .arg(&check)
        .arg(hex)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8(out.stdout).unwrap().trim(),
        "1234567 5 0.25 stale"
    );
}

#[test]
fn python_option_generates_every_type() {
    let Some(venv) = venv() else { return };
    let tmp = tempfile::tempdir().unwrap();
    spy(&venv, &["--python", tmp.path().to_str().unwrap()]);
    for name in type_names() {
        assert!(
            tmp.path()
                .join("fluentpick")
                .join(format!("{name}.py"))
                .exists(),
            "{name}.py"
        );
    }
}

#[test]
fn bad_arguments_are_refused() {
    let out = Command::new(manifest_dir().join("spy.sh"))
        .arg("--bogus")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown argument '--bogus'"));
}

fn find(dir: &Path, file: &str) -> Option<PathBuf> {
    for e in std::fs::read_dir(dir).ok()? {
        let p = e.ok()?.path();
        if p.is_dir() {
            if let Some(f) = find(&p, file) {
                return Some(f);
            }
        } else if p.file_name().is_some_and(|n| n == file)
            && p.to_string_lossy().contains("share/java")
        {
            return Some(p);
        }
    }
    None
}
