//! Two machines on one robot network: two network namespaces joined by a veth pair, multicast
//! routed over it. The "robot PC" runs the shim (on the simulator) and the attractor with a
//! saved policy; the "desk PC" runs the frame switcher, the gripper scheduler, the joystick
//! teacher on a script and a reference Python LCM node. With ttl=1 the scripted execution picks
//! the object and puts it in the goal across the two; with ttl=0 nothing crosses.
//!
//! Skipped (printing why) without root or the reference venv, unless
//! FLUENTPICK_REQUIRE_REFERENCE=1.

mod support;

use fluentpick_lcm::Lcm;
use fluentpick_lcm::netns::NetNs;
use fluentpick_msgs::channels as ch;
use fluentpick_tests::{ChildGuard, Venv, netns, workspace_root};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use support::{placed_in_goal, python_watcher, watch_executions};

const GROUP: &str = "udpm://239.255.76.100:7700";

fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "ip {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Joins `a` and `b` with a veth pair (10.77.0.1 and .2) and routes multicast over it.
fn link(a: &NetNs, b: &NetNs) {
    let tag = std::process::id() % 100_000;
    let (va, vb) = (format!("fpa{tag}"), format!("fpb{tag}"));
    ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb]);
    for (ns, v, addr) in [(a, &va, "10.77.0.1/24"), (b, &vb, "10.77.0.2/24")] {
        ip(&["link", "set", v, "netns", ns.name()]);
        ip(&["-n", ns.name(), "addr", "add", addr, "dev", v]);
        ip(&["-n", ns.name(), "link", "set", v, "up"]);
        ip(&["-n", ns.name(), "route", "replace", "224.0.0.0/4", "dev", v]);
    }
}

/// `fluentpick run NODE` in `ns` on `url`, with `--set` overrides.
fn node(ns: &NetNs, url: &str, name: &str, sets: &[String]) -> ChildGuard {
    let root = workspace_root();
    let mut c = ns.command(env!("CARGO_BIN_EXE_fluentpick"));
    c.args(["run", name, "--lcm-url", url])
        .arg("--config")
        .arg(root.join(format!("config/{name}.toml")))
        .current_dir(&root)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null());
    for s in sets {
        c.args(["--set", s]);
    }
    ChildGuard::new(c.spawn().unwrap())
}

fn counts(w: ChildGuard) -> BTreeMap<String, (u64, f64, f64)> {
    let out = w.wait();
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.lines().last().expect("the watcher's counts")).unwrap()
}

/// The nodes of each host, on `url`.
fn hosts(robot: &NetNs, desk: &NetNs, url: &str, policies: &Path) -> Vec<ChildGuard> {
    let q = |s: &str| format!("\"{s}\"");
    vec![
        node(robot, url, "franka-shim", &[]),
        node(
            robot,
            url,
            "attractor",
            &[format!("policy_dir={}", q(&policies.display().to_string()))],
        ),
        node(desk, url, "frame-switcher", &[]),
        node(desk, url, "gripper-scheduler", &[]),
        node(
            desk,
            url,
            "joystick-teacher",
            &[
                "source=script".into(),
                format!("script={}", q("config/scripts/execute-saved.toml")),
                "status_line=false".into(),
            ],
        ),
    ]
}

#[test]
fn two_hosts_execute_a_saved_policy_with_ttl_1_and_nothing_crosses_with_ttl_0() {
    const T: &str = "two_hosts_execute_a_saved_policy";
    let Some(venv) = Venv::find(T) else { return };
    let Some(robot) = netns(T, "robotpc") else {
        return;
    };
    let Some(desk) = netns(T, "deskpc") else {
        return;
    };
    link(&robot, &desk);
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo");
    let out = Command::new(env!("CARGO_BIN_EXE_fluentpick"))
        .args(["demo", "--out"])
        .arg(&demo)
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // ttl=1: the robot network carries everything; one execution, watched from the desk.
    let url = format!("{GROUP}?ttl=1");
    let watcher = python_watcher(&venv, &desk, &url, 15.0, (3.0, 14.0));
    let started = Instant::now();
    let nodes = hosts(&robot, &desk, &url, &demo.join("policies"));
    let seen = desk.run(|| {
        let lcm = Lcm::new(&url).map_err(|e| e.to_string())?;
        watch_executions(&lcm, 1, started + Duration::from_secs(20))
    });
    drop(nodes);
    let seen = seen.unwrap().expect("the execution ended");
    let (episode, world) = &seen.executions[0];
    assert_eq!(episode.note, "goal reached", "{episode:?}");
    assert!(placed_in_goal(world), "{world:?}");
    let from_desk = counts(watcher);
    // The robot PC's state reached the reference node on the desk at about its rate. The
    // reference receiver is a Python loop sharing two cores with both hosts' nodes: when it is
    // not scheduled for a while its socket buffer (a fraction of a second of this stream)
    // overflows, and it has counted 800-840 Hz in 1 run of 4 on an otherwise idle machine, and
    // 688 Hz once in the full suite. The bound asks that the stream crosses, at most 40 % short
    // of its rate and never above it.
    let (n, first, last) = from_desk[ch::FRANKA_STATE.name];
    let hz = (n - 1) as f64 / (last - first);
    assert!(
        (600.0..=1100.0).contains(&hz),
        "FRANKA_STATE on the desk: {hz:.0} Hz"
    );
    for c in [
        ch::FRANKA_COMMAND.name,
        ch::ACTIVE_FRAME.name,
        ch::TELEOP.name,
    ] {
        assert!(from_desk.contains_key(c), "{c}: {from_desk:?}");
    }

    // ttl=0: each host hears only itself.
    let url = format!("{GROUP}?ttl=0");
    let on_desk = python_watcher(&venv, &desk, &url, 4.0, (1.0, 4.0));
    let on_robot = python_watcher(&venv, &robot, &url, 4.0, (1.0, 4.0));
    let nodes = hosts(&robot, &desk, &url, &demo.join("policies"));
    let (on_desk, on_robot) = (counts(on_desk), counts(on_robot));
    drop(nodes);
    let robot_channels = [
        ch::FRANKA_STATE.name,
        ch::SIM_WORLD.name,
        ch::FRANKA_COMMAND.name,
    ];
    let desk_channels = [ch::ACTIVE_FRAME.name, ch::TELEOP.name];
    for c in robot_channels {
        assert!(
            on_robot.contains_key(c),
            "{c} on its own host: {on_robot:?}"
        );
        assert!(
            !on_desk.contains_key(c),
            "{c} crossed with ttl=0: {on_desk:?}"
        );
    }
    for c in desk_channels {
        assert!(on_desk.contains_key(c), "{c} on its own host: {on_desk:?}");
        assert!(
            !on_robot.contains_key(c),
            "{c} crossed with ttl=0: {on_robot:?}"
        );
    }
}
