//! fluentpick in Foxglove, checked by independent readers:
//!
//! - `fluentpick log mcap` on a golden demo log, read back by the PyPI `mcap` package: every
//!   message validates against its channel's JSON Schema (`jsonschema`) and equals
//!   `fluentpick log dump --json` field by field, with log and publish times from the event and
//!   its `utime`; the scene has its frames, the policies' fields and the paths.
//! - A hostile log (a NaN, an unknown type, a truncated message) loses nothing.
//! - `fluentpick bridge foxglove` on a running `fluentpick up` inside a network namespace: a
//!   WebSocket viewer (`websockets`) receives typed, schema-valid messages on every channel of
//!   the table and the scene's, the state stream capped at 100 Hz.
//!
//! Skipped (printing why) without the reference venv (scripts/venv.sh) or, for the bridge, a
//! network namespace, unless FLUENTPICK_REQUIRE_REFERENCE=1.

use fluentpick_lcm::Message;
use fluentpick_lcm::log::LogWriter;
use fluentpick_msgs::channels::{self as ch, ALL};
use fluentpick_msgs::fluentpick as msg;
use fluentpick_tests::{ChildGuard, Venv, netns, workspace_root};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

mod support;
use support::{published_rates, silent_channels};

const READ_MCAP: &str = include_str!("support/read_mcap.py");
const CLIENT: &str = include_str!("support/foxglove_client.py");

fn fluentpick(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_fluentpick"))
        .args(args)
        .current_dir(workspace_root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "fluentpick {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The reader's summary, and the LCM messages it wrote (one JSON object per line).
fn read_back(venv: &Venv, mcap: &Path, dir: &Path) -> (Value, Vec<Value>) {
    let lines = dir.join("lines.jsonl");
    let out = Command::new(venv.python())
        .args(["-c", READ_MCAP, path(mcap), path(&lines)])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "read_mcap.py: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let lines = std::fs::read_to_string(&lines).unwrap();
    let lines = lines
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (summary, lines)
}

fn dump(log: &Path) -> Vec<Value> {
    let out = fluentpick(&["log", "dump", "--json", path(log)]);
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn mcap_of_a_demo_log_reads_back_with_the_reference_reader_message_for_message() {
    let Some(venv) = Venv::find("foxglove mcap export") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    // The golden log of the grocery demo (a demonstration, a corrected round, an execution).
    let (events, _) = fluentpick_replay::playback::read_log(
        &workspace_root().join("tests/golden/grocery.lcmlog.gz"),
    )
    .unwrap();
    let log = tmp.path().join("grocery.lcmlog");
    fluentpick_replay::playback::write_log(&log, &events).unwrap();
    let scenario = workspace_root().join("config/scenarios/grocery.toml");
    let mcap = tmp.path().join("grocery.mcap");
    let out = fluentpick(&[
        "log",
        "mcap",
        path(&log),
        path(&mcap),
        "--scenario",
        path(&scenario),
        "--json",
    ]);
    let export: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(export["events"], events.len());
    assert_eq!(export["raw"], 0);

    let (summary, lines) = read_back(&venv, &mcap, tmp.path());
    assert_eq!(summary["invalid"], 0, "{}", summary["first_invalid"]);
    assert_eq!(summary["library"], "fluentpick 0.1.0");

    // Every event, in order, equal to `log dump --json` field by field.
    let dumped = dump(&log);
    assert_eq!(lines.len(), dumped.len());
    for (i, (m, d)) in lines.iter().zip(&dumped).enumerate() {
        assert_eq!(m["topic"], d["channel"], "event {i}");
        assert_eq!(m["type"], d["type"], "event {i}");
        assert_eq!(
            m["log_time"].as_i64().unwrap(),
            d["timestamp"].as_i64().unwrap() * 1000,
            "event {i}"
        );
        assert_eq!(
            m["publish_time"].as_i64().unwrap(),
            d["message"]["utime"].as_i64().unwrap() * 1000,
            "event {i}: publish time from utime"
        );
        assert_eq!(m["message"], d["message"], "event {i} ({})", d["channel"]);
    }

    // Each LCM channel on its topic with its type's schema.
    let topics = summary["topics"].as_object().unwrap();
    for (name, t) in topics.iter().filter(|(n, _)| !n.starts_with('/')) {
        let info = ALL.iter().find(|c| c.name == name).unwrap();
        assert_eq!(t["schema"], info.type_name, "{name}");
        assert_eq!(t["lcm_type"], info.type_name, "{name}");
        assert_eq!(
            (t["encoding"].as_str(), t["schema_encoding"].as_str()),
            (Some("json"), Some("jsonschema"))
        );
    }

    // The scene: the frames, the gripper in the fingertip frame, each policy's field in its
    // own frame with all its training points, and both paths.
    let tf = &summary["tf_children"];
    for frame in ["ee", "object", "goal"] {
        assert!(
            tf[frame].as_u64().unwrap_or(0) >= 1,
            "no transform to {frame}: {tf}"
        );
    }
    let state_events = events
        .iter()
        .filter(|e| e.channel == ch::FRANKA_STATE.name)
        .count() as u64;
    let ee = tf["ee"].as_u64().unwrap();
    assert!(
        ee * 10 <= state_events + 10 && ee * 10 + 20 >= state_events,
        "ee at 100 Hz: {ee} of {state_events}"
    );
    assert_eq!(topics["/tf"]["schema"], "foxglove.FrameTransform");
    assert_eq!(topics["/scene/field"]["schema"], "foxglove.SceneUpdate");
    assert_eq!(
        topics["/paths/execution"]["schema"],
        "foxglove.PosesInFrame"
    );
    assert!(
        summary["frame_ids"]["/scene/robot"]
            .as_array()
            .unwrap()
            .contains(&"ee".into())
    );
    // The field is the attractor's refitted from the log: drawn at each of its saves (the
    // demonstration's fit, the corrected round) with that save's training points.
    let configs = fluentpick_demo::flow::demo_configs(&fluentpick_demo::flow::DemoOptions::new(
        fluentpick_sim::Scenario::from_file(&scenario).unwrap(),
        "",
    ))
    .unwrap();
    let saves =
        fluentpick_replay::playback::policy_saves(&events, &configs, &Default::default()).unwrap();
    assert!(saves.len() >= 2, "{} saves", saves.len());
    assert_eq!(export["fields"], saves.len());
    let fields = summary["fields"].as_array().unwrap();
    assert_eq!(fields.len(), saves.len());
    for (field, save) in fields.iter().zip(&saves) {
        let at = field["log_time"].as_i64().unwrap() / 1000;
        assert!(
            (save.time_us..=save.time_us + 1000).contains(&at),
            "field at {at} µs for the save at {}",
            save.time_us
        );
        for (frame, policy) in &save.policies {
            assert_eq!(
                field["points"][frame],
                policy.points(),
                "{frame} at {at} µs"
            );
        }
    }
    for frame in saves[0].policies.keys() {
        let f = &summary["field_entities"][format!("field/{frame}")];
        assert_eq!(f["frame_id"], frame.as_str());
        assert!(f["arrows"].as_u64().unwrap() >= 100, "{frame}: {f}");
    }
    for p in ["/paths/demonstration", "/paths/execution"] {
        assert!(
            summary["longest_path"][p].as_u64().unwrap() >= 10,
            "{p}: {}",
            summary["longest_path"]
        );
    }
}

#[test]
fn a_hostile_log_loses_nothing_and_every_message_validates() {
    let Some(venv) = Venv::find("foxglove mcap of a hostile log") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("hostile.lcmlog");
    let nan = msg::FrankaState {
        utime: 5,
        position: [f64::NAN, f64::INFINITY, f64::NEG_INFINITY],
        orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    let fine = msg::FrankaState {
        utime: 6,
        orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    let unknown = [0xde, 0xad, 0xbe, 0xef, 0, 0, 0, 1, 42, 43];
    let mut truncated = fine.encode().unwrap();
    truncated.truncate(30);
    {
        let mut w = LogWriter::create(&log).unwrap();
        w.write(10, "FRANKA_STATE", &nan.encode().unwrap()).unwrap();
        w.write(20, "FRANKA_STATE", &fine.encode().unwrap())
            .unwrap();
        w.write(30, "ODD", &unknown).unwrap();
        w.write(40, "FRANKA_STATE", &truncated).unwrap();
        w.write(50, "TELEOP", &msg::Teleop::default().encode().unwrap())
            .unwrap();
        w.flush().unwrap();
    }
    let mcap = tmp.path().join("hostile.mcap");
    let out = fluentpick(&["log", "mcap", path(&log), path(&mcap), "--json"]);
    let export: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (
            export["events"].as_u64(),
            export["raw"].as_u64(),
            export["non_finite"].as_u64()
        ),
        (Some(5), Some(2), Some(1))
    );

    let (summary, lines) = read_back(&venv, &mcap, tmp.path());
    assert_eq!(summary["invalid"], 0, "{}", summary["first_invalid"]);
    assert_eq!(lines.len(), 5, "every event is in the file");
    assert_eq!(
        lines[0]["message"]["position"],
        serde_json::json!(["NaN", "inf", "-inf"])
    );
    assert_eq!(lines[1]["message"]["utime"], 6);
    let b64 = |b: &[u8]| data_encoding::BASE64.encode(b);
    assert_eq!(lines[2]["raw"], b64(&unknown));
    assert_eq!(lines[3]["raw"], b64(&truncated));
    assert_eq!(lines[4]["topic"], "TELEOP");

    // The channel filter keeps the scene (it reads every channel) and drops the rest.
    let only = tmp.path().join("only.mcap");
    let out = fluentpick(&[
        "log",
        "mcap",
        path(&log),
        path(&only),
        "--channel",
        "TELE.*",
        "--json",
    ]);
    let export: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(export["filtered"], 4);
    let (summary, lines) = read_back(&venv, &only, tmp.path());
    assert_eq!(lines.len(), 1);
    assert_eq!(
        summary["tf_children"]["ee"], 1,
        "the scene still saw the state"
    );
}

/// Waits until `log` holds the line the bridge prints once it listens, then a second more.
fn wait_for_bridge(log: &Path, what: &str) {
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while !std::fs::read_to_string(log)
        .unwrap_or_default()
        .contains("Foxglove bridge on ws://")
    {
        assert!(
            std::time::Instant::now() < deadline,
            "{what} did not start the bridge"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_secs(1));
}

/// A viewer in `ns` on the bridge at `PORT` for `seconds`: its summary (foxglove_client.py).
fn view(venv: &Venv, ns: &fluentpick_tests::NetNs, protocol: &str, seconds: f64) -> Value {
    let out = ns
        .command(venv.python())
        .args(["-c", CLIENT, &format!("ws://127.0.0.1:{PORT}"), protocol])
        .args([seconds.to_string(), "200".to_string()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "client: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

const URL: &str = "udpm://239.255.76.98:7698?ttl=0";
const PORT: &str = "8765";
const WATCH_S: f64 = 6.0;

#[test]
fn the_live_bridge_serves_every_channel_typed_with_the_state_capped() {
    let Some(venv) = Venv::find("foxglove bridge") else {
        return;
    };
    let Some(ns) = netns("foxglove bridge", "fxb") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let spawn = |args: &[&str], log: &str| {
        ChildGuard::new(
            ns.command(env!("CARGO_BIN_EXE_fluentpick"))
                .args(args)
                .current_dir(workspace_root())
                .stdout(Stdio::null())
                .stderr(std::fs::File::create(tmp.path().join(log)).unwrap())
                .spawn()
                .unwrap(),
        )
    };
    let _up = spawn(&["up", "--lcm-url", URL], "up.log");
    let _bridge = spawn(
        &["bridge", "foxglove", "--lcm-url", URL, "--port", PORT],
        "bridge.log",
    );
    // The channels nothing publishes while no one teaches, from the test.
    let stop = Arc::new(AtomicBool::new(false));
    let injector = {
        let bus = ns.run(|| fluentpick_lcm::Lcm::new(URL)).unwrap().unwrap();
        let stop = stop.clone();
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                for (name, data) in silent_channels() {
                    bus.publish_raw(name, &data).unwrap();
                }
                std::thread::sleep(Duration::from_millis(200));
            }
        })
    };
    wait_for_bridge(&tmp.path().join("bridge.log"), "bridge foxglove");
    let seen = view(&venv, &ns, "foxglove.sdk.v1", WATCH_S);
    // The older subprotocol name is served too.
    let old = view(&venv, &ns, "foxglove.websocket.v1", 1.5);
    stop.store(true, Ordering::Relaxed);
    injector.join().unwrap();

    assert_eq!(seen["protocol"], "foxglove.sdk.v1");
    assert_eq!(old["protocol"], "foxglove.websocket.v1");
    assert_eq!(seen["server"], "fluentpick");
    assert_eq!(seen["invalid"], 0, "{}", seen["first_invalid"]);
    assert_eq!(seen["unknown_subscription"], 0);
    let topics = &seen["topics"];
    let mut expected: BTreeMap<&str, f64> = published_rates();
    for (name, _) in silent_channels() {
        expected.insert(name, 5.0);
    }
    for c in ALL {
        let t = &topics[c.name];
        assert_eq!(t["schemas"][0], c.type_name, "{}: {topics}", c.name);
        let rate = expected[c.name];
        if rate <= 0.0 {
            continue;
        }
        assert!(
            t["count"].as_u64().unwrap_or(0) >= 1,
            "{}: nothing received",
            c.name
        );
    }
    // FRANKA_STATE arrives at the 100 Hz cap, not 1 kHz.
    let s = &topics[ch::FRANKA_STATE.name];
    let span = s["last_s"].as_f64().unwrap() - s["first_s"].as_f64().unwrap();
    let hz = (s["count"].as_f64().unwrap() - 1.0) / span;
    assert!((80.0..=110.0).contains(&hz), "FRANKA_STATE at {hz:.1} Hz");
    for (topic, schema) in [
        ("/tf", "foxglove.FrameTransform"),
        ("/scene/robot", "foxglove.SceneUpdate"),
        ("/scene/world", "foxglove.SceneUpdate"),
        ("/scene/attractor", "foxglove.SceneUpdate"),
    ] {
        assert_eq!(topics[topic]["schemas"][0], schema, "{topic}: {topics}");
        assert!(topics[topic]["count"].as_u64().unwrap() >= 3, "{topic}");
    }
}

#[test]
fn up_serves_foxglove_itself_on_memq_and_leaves_out_the_nodes_it_is_told() {
    let Some(venv) = Venv::find("up --foxglove") else {
        return;
    };
    let Some(ns) = netns("up --foxglove", "fxu") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("up.log");
    let _up = ChildGuard::new(
        ns.command(env!("CARGO_BIN_EXE_fluentpick"))
            .args(["up", "--foxglove", PORT, "--without", "joystick-teacher"])
            .current_dir(workspace_root())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    wait_for_bridge(&log, "up --foxglove");
    let seen = view(&venv, &ns, "foxglove.sdk.v1", 3.0);
    assert_eq!(seen["invalid"], 0, "{}", seen["first_invalid"]);
    let topics = seen["topics"].as_object().unwrap();
    for name in [
        ch::FRANKA_STATE.name,
        ch::MUDS_STATUS.name,
        ch::SIM_WORLD.name,
    ] {
        assert!(topics[name]["count"].as_u64().unwrap() > 0, "{name}");
    }
    assert!(
        !topics.contains_key(ch::TELEOP.name),
        "the teacher was left out: {topics:?}"
    );
    assert!(topics["/tf"]["count"].as_u64().unwrap() > 0);
}

#[test]
fn the_keyboard_teacher_needs_a_terminal_and_says_so() {
    let out = Command::new(env!("CARGO_BIN_EXE_fluentpick"))
        .args(["up", "--teacher", "keyboard", "--only", "joystick-teacher"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("reads keys from a terminal, and stdin is not one"),
        "{err}"
    );
}
