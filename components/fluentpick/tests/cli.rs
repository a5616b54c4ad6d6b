//! The `fluentpick` binary's commands: the demo's options and outputs, nodes with default and
//! given configurations, configuration errors.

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

const NODES: [&str; 5] = [
    "franka-shim",
    "attractor",
    "frame-switcher",
    "gripper-scheduler",
    "joystick-teacher",
];

#[test]
fn every_node_prints_its_shipped_default_config() {
    for node in NODES {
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
    assert!(
        err.contains(
            "nodes up; Ctrl-C stops them url=\"memq://\" nodes=[FrankaShim, FrameSwitcher, \
             Attractor, GripperScheduler, JoystickTeacher]"
        ),
        "{err}"
    );
    assert!(!err.contains("node stopped"), "{err}");
}

/// Runs `fluentpick` until it has run `for_ms`, then stops it with SIGTERM; its output.
fn run_then_stop(args: &[&str], for_ms: u64) -> std::process::Output {
    let child = Command::new(env!("CARGO_BIN_EXE_fluentpick"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(for_ms));
    // SAFETY: the pid is our own child's.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    child.wait_with_output().unwrap()
}

#[test]
fn every_node_runs_with_a_given_config_until_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    for node in NODES {
        let mut text = workspace_file(&format!("config/{node}.toml"));
        if node == "joystick-teacher" {
            // No pad here (and maybe no `gamepad` feature): run it without one.
            text = text.replace("source = \"gamepad\"", "source = \"none\"");
        }
        let path = dir.path().join(format!("{node}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = run_then_stop(
            &[
                "run",
                node,
                "--config",
                path.to_str().unwrap(),
                "--lcm-url",
                "memq://",
            ],
            700,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{node}: {err}");
        assert!(
            err.contains(node) && err.contains("memq://"),
            "{node}: {err}"
        );
    }
}

/// The shipped scenario under another name, so the run shows it read the file.
fn renamed_scenario(dir: &std::path::Path) -> std::path::PathBuf {
    let text = workspace_file("config/scenarios/grocery.toml").replacen(
        "name = \"grocery\"",
        "name = \"grocery-from-a-file\"",
        1,
    );
    assert!(text.contains("grocery-from-a-file"));
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn demo_json_has_exactly_the_table_fields_and_the_outputs_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = renamed_scenario(dir.path());
    let out_dir = dir.path().join("out");
    // One round and no fresh start at the limit: a short run.
    let teacher = dir.path().join("teacher.toml");
    std::fs::write(&teacher, "restarts = 0\n").unwrap();
    let out = fluentpick(&[
        "demo",
        "--scenario",
        scenario.to_str().unwrap(),
        "--seed",
        "3",
        "--max-rounds",
        "1",
        "--teacher-model",
        teacher.to_str().unwrap(),
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("scenario grocery-from-a-file"), "{err}");
    let executions = err
        .lines()
        .filter(|l| l.trim_start().starts_with("execution"))
        .count();
    assert_eq!(executions, 10, "{err}");
    // A clean run warns of nothing but the round limit it was given (no start-up noise).
    let warnings: Vec<_> = err
        .lines()
        .filter(|l| l.contains("WARN") || l.contains("ERROR"))
        .collect();
    assert!(
        warnings.iter().all(|l| l.contains("round limit reached")),
        "{warnings:#?}"
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let mut keys: Vec<_> = json.as_object().unwrap().keys().cloned().collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "demo_time_s",
            "demonstrations",
            "exec_time_s",
            "feedback_time_s",
            "rounds",
            "speedup",
            "success_rate",
            "training_time_s"
        ]
    );
    assert_eq!(json["rounds"], 1, "--max-rounds");
    assert_eq!(json["demonstrations"], 1, "restarts = 0");
    for file in [
        "demo.lcmlog",
        "policies/object.policy.json",
        "policies/goal.policy.json",
        "field_object.png",
        "field_object.svg",
        "field_goal.png",
        "field_goal.svg",
    ] {
        let meta = std::fs::metadata(out_dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(meta.len() > 0, "{file} is empty");
    }
}

#[test]
fn demo_table_reports_the_run_and_a_seed_reproduces_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, seed: &str| {
        let out = fluentpick(&[
            "demo",
            "--seed",
            seed,
            "--max-rounds",
            "1",
            "--anticipate",
            "--lcm-url",
            "memq://",
            "--out",
            dir.path().join(name).to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let (a, b, c) = (run("a", "5"), run("b", "5"), run("c", "6"));
    assert!(
        a.contains("| demo [s] | rounds |") && a.contains("picks:"),
        "{a}"
    );
    // One round per demonstration: the teacher started over once at the limit.
    assert!(
        a.contains("started over at the round limit: 2 demonstrations"),
        "{a}"
    );
    let table = |s: &str| s.lines().take(3).collect::<Vec<_>>().join("\n");
    assert_eq!(table(&a), table(&b), "one seed, one result");
    assert_ne!(table(&a), table(&c), "another seed, another run");
}

#[test]
fn demo_adapts_taught_policies_to_another_object_with_corrections_alone() {
    let dir = tempfile::tempdir().unwrap();
    let (source, adapted) = (dir.path().join("source"), dir.path().join("adapted"));
    let run = |args: &[&str]| {
        let out = fluentpick(args);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{err}");
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let taught = run(&[
        "demo",
        "--max-rounds",
        "2",
        "--executions",
        "1",
        "--json",
        "--out",
        source.to_str().unwrap(),
    ]);
    let policies = source.join("policies");
    let flexible = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config/scenarios/table2-flexible-100g.toml");
    let adapt = run(&[
        "demo",
        "--scenario",
        flexible.to_str().unwrap(),
        "--taught",
        policies.to_str().unwrap(),
        "--adapt",
        "--max-rounds",
        "3",
        "--executions",
        "1",
        "--json",
        "--out",
        adapted.to_str().unwrap(),
    ]);
    // Teaching rounds on the taught policies, against the source demonstration's targets
    // (its duration from the policies' taught times, to the 0.1 s of the training rate).
    let rounds = adapt["rounds"].as_u64().unwrap();
    assert!((1..=3).contains(&rounds), "{adapt}");
    let demo_s = |v: &serde_json::Value| v["demo_time_s"].as_f64().unwrap();
    assert!(
        (demo_s(&adapt) - demo_s(&taught)).abs() <= 0.1,
        "{adapt} {taught}"
    );
    assert!(adapted.join("policies/object.policy.json").exists());
    // Without taught policies there is nothing to adapt: refused before anything runs.
    let out = fluentpick(&["demo", "--adapt", "--out", adapted.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--taught"));
    // Adapting what is not a policy directory fails with a clear error, not a panic.
    let refused = |taught: &std::path::Path| {
        let out = fluentpick(&[
            "demo",
            "--taught",
            taught.to_str().unwrap(),
            "--adapt",
            "--out",
            adapted.to_str().unwrap(),
        ]);
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let err = refused(dir.path());
    assert!(err.contains("holds no taught policies"), "{err}");
    // One that is not there: the io error, said once.
    let err = refused(&dir.path().join("missing"));
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

#[test]
fn demo_takes_a_teacher_model_file_and_refuses_a_bad_one_by_key_or_at_odds_with_the_attractor() {
    let dir = tempfile::tempdir().unwrap();
    let demo_time = |model: Option<&std::path::Path>| {
        let out_dir = dir.path().join("out");
        let mut args = vec![
            "demo",
            "--max-rounds",
            "1",
            "--executions",
            "0",
            "--json",
            "--out",
            out_dir.to_str().unwrap(),
        ];
        if let Some(m) = model {
            args.extend(["--teacher-model", m.to_str().unwrap()]);
        }
        let out = fluentpick(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        json["demo_time_s"].as_f64().unwrap()
    };
    // The shipped model is the default person; a quicker hand demonstrates in less time.
    let shipped = dir.path().join("teacher-model.toml");
    std::fs::write(&shipped, workspace_file("config/teacher-model.toml")).unwrap();
    let quick = dir.path().join("quick.toml");
    std::fs::write(&quick, "demo_speed = 0.24\n").unwrap();
    let (default, as_shipped, quicker) = (
        demo_time(None),
        demo_time(Some(&shipped)),
        demo_time(Some(&quick)),
    );
    assert_eq!(default, as_shipped);
    assert!(quicker < 0.8 * default, "{quicker} s against {default} s");

    let bad = dir.path().join("bad-teacher.toml");
    std::fs::write(&bad, "pause_s = 0.5\ndemo_sped = 0.1\n").unwrap();
    let out = fluentpick(&["demo", "--teacher-model", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad-teacher.toml") && err.contains("demo_sped"),
        "{err}"
    );
    // A model valid alone but at odds with the attractor is refused by both commands, before
    // anything runs.
    let far = dir.path().join("far-short.toml");
    std::fs::write(&far, "short_of_end = 0.05\n").unwrap();
    for command in ["demo", "experiments"] {
        let out = fluentpick(&[
            command,
            "--teacher-model",
            far.to_str().unwrap(),
            "--out",
            dir.path().join("far-out").to_str().unwrap(),
        ]);
        assert!(!out.status.success(), "{command}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("far-short.toml") && err.contains("short_of_end"),
            "{command}: {err}"
        );
    }
}

#[test]
fn demo_refuses_a_bad_scenario_with_its_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    // The demo's error on the grocery scenario with `from` replaced by `to`, in a file `name`.
    let refused = |name: &str, edits: &[(&str, &str)]| {
        let mut text = workspace_file("config/scenarios/grocery.toml");
        for (from, to) in edits {
            text = text.replacen(from, to, 1);
        }
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let out = fluentpick(&[
            "demo",
            "--scenario",
            path.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
        ]);
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    // ... refused naming each of `needles`, before the teaching is said to start.
    let refused_naming = |name: &str, edits: &[(&str, &str)], needles: &[&str]| {
        let err = refused(name, edits);
        for needle in needles {
            assert!(err.contains(needle), "{name}: no {needle:?} in: {err}");
        }
        assert!(!err.contains("teaching"), "{name}: {err}");
    };
    refused_naming(
        "bad.toml",
        &[("mass = 0.25", "mass = -0.25")],
        &["bad.toml", "mass"],
    );
    // Valid alone, but a hand too narrow to be seen open by the nodes.
    refused_naming(
        "narrow.toml",
        &[
            ("max_width = 0.08", "max_width = 0.07"),
            ("start_width = 0.08", "start_width = 0.07"),
        ],
        &["max_width", "open_above_m"],
    );
    // An object the grasp's force cannot hold up (2·μ·5 N < m·g), or too wide for the open
    // hand: refused, not taught to the round limit.
    refused_naming(
        "heavy.toml",
        &[("mass = 0.25", "mass = 1.5")],
        &["heavy.toml", "objects[0]", "force_n"],
    );
    refused_naming(
        "wide.toml",
        &[("diameter = 0.065", "diameter = 0.085")],
        &["wide.toml", "objects[0]", "max_width"],
    );
    // A goal the safety envelope never lets the arm reach, a start inside the object.
    refused_naming(
        "far-goal.toml",
        &[(
            "position = [0.50, 0.30, 0.16]",
            "position = [0.50, 0.30, 0.75]",
        )],
        &["far-goal.toml", "goal.position", "workspace_max"],
    );
    refused_naming(
        "inside.toml",
        &[(
            "start_position = [0.35, -0.30, 0.25]",
            "start_position = [0.55, -0.30, 0.1]",
        )],
        &["robot.start_position", "inside objects[0]"],
    );
}

#[test]
fn log_play_refuses_a_speed_it_cannot_keep_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("a.lcm");
    std::fs::write(&log, b"").unwrap();
    let log = log.to_str().unwrap();
    for speed in ["1e-23", "-1", "NaN", "inf", "1e9"] {
        let speed = format!("--speed={speed}");
        let out = fluentpick(&["log", "play", "--lcm-url", "memq://", &speed, log]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "--speed {speed}: {err}");
        assert!(err.contains("--speed must be"), "--speed {speed}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// A configuration directory that is not there is an error, not the shipped defaults.
#[test]
fn up_refuses_a_missing_config_dir() {
    let out = fluentpick(&["up", "--config-dir", "/nonexistent", "--lcm-url", "memq://"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("/nonexistent/franka-shim.toml"), "{err}");
}

/// Inputs that size memory are refused up front: a hundred million restarts grew to 7 GB.
#[test]
fn gp_fit_refuses_restarts_beyond_its_bound_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("d.csv");
    std::fs::write(&csv, "x0,y0\n0.0,0.0\n0.5,0.4\n1.0,0.8\n").unwrap();
    let started = std::time::Instant::now();
    let out = fluentpick(&[
        "gp",
        "fit",
        "--data",
        csv.to_str().unwrap(),
        "--restarts",
        "100000000",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("at most 1000"), "{err}");
    assert!(started.elapsed() < std::time::Duration::from_secs(5));
}

/// `log record` killed with SIGKILL (no chance to flush): the log loses at most its flush
/// interval (100 ms) of what it had received, and reads back without error up to there.
/// Over udpm in a private network namespace (skipped without one, unless
/// FLUENTPICK_REQUIRE_REFERENCE=1).
#[test]
fn a_killed_log_record_loses_at_most_its_flush_interval() {
    use fluentpick_lcm::Lcm;
    use fluentpick_lcm::log::LogReader;
    use fluentpick_lcm::netns::NetNs;
    use std::time::{Duration, Instant};
    if let Some(why) = NetNs::unavailable_reason() {
        assert!(
            std::env::var_os("FLUENTPICK_REQUIRE_REFERENCE").is_none(),
            "no network namespace: {why}"
        );
        eprintln!("skipped: no network namespace: {why}");
        return;
    }
    const URL: &str = "udpm://239.255.76.95:7695?ttl=0";
    let ns = NetNs::create("logkill").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("session.lcm");
    let mut recorder = ns
        .command(env!("CARGO_BIN_EXE_fluentpick"))
        .args(["log", "record", "--lcm-url", URL])
        .arg(&log)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let (sent, killed_at) = ns
        .run(|| {
            let lcm = Lcm::new(URL).unwrap();
            // Until the recorder has written something, it may not be listening yet.
            let deadline = Instant::now() + Duration::from_secs(10);
            while std::fs::metadata(&log).map(|m| m.len()).unwrap_or(0) == 0 {
                assert!(Instant::now() < deadline, "the recorder never recorded");
                lcm.publish_raw("PROBE", b"probe").unwrap();
                std::thread::sleep(Duration::from_millis(20));
            }
            let start = Instant::now();
            let mut sent = Vec::new();
            for i in 0u32..1000 {
                lcm.publish_raw("SEQ", &i.to_be_bytes()).unwrap();
                sent.push(start.elapsed());
                std::thread::sleep(Duration::from_millis(1));
            }
            let killed_at = start.elapsed();
            recorder.kill().unwrap(); // SIGKILL: nothing is flushed on the way out
            recorder.wait().unwrap();
            (sent, killed_at)
        })
        .unwrap();
    let mut r = LogReader::open(&log).unwrap();
    let mut got = Vec::new();
    while let Some(e) = r.next_event().unwrap() {
        if e.channel == "SEQ" {
            got.push(u32::from_be_bytes(e.data[..4].try_into().unwrap()));
        }
    }
    // What it has is a prefix of what was sent, in order, with nothing missing.
    assert!(
        got.iter().enumerate().all(|(i, &s)| s == i as u32),
        "{got:?}"
    );
    let kept = got.len();
    let lost_ms = killed_at
        .saturating_sub(sent[kept.saturating_sub(1)])
        .as_millis();
    eprintln!(
        "killed after {} messages; the log kept {kept}, the last {lost_ms} ms before the kill lost",
        sent.len()
    );
    // The flush interval (100 ms), and as much again for a loaded machine's scheduling.
    assert!(lost_ms <= 200, "lost {lost_ms} ms");
}
