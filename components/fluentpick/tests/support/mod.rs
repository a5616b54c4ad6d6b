//! What the lab tests share: the reference LCM watcher and the person who watches the
//! simulated executions and puts the objects back.

// Each test binary uses a part of it.
#![allow(dead_code)]

use fluentpick_lcm::Lcm;
use fluentpick_lcm::Message;
use fluentpick_lcm::netns::NetNs;
use fluentpick_msgs::channels as ch;
use fluentpick_msgs::fluentpick::{self as msg, Episode, SimReset, SimWorld};
use fluentpick_tests::{ChildGuard, Venv};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Counts every channel's messages in the rate window; prints {channel: [count, first, last]}.
pub const WATCHER: &str = r#"
import json, sys, time, lcm
url, watch, lo, hi = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
lc = lcm.LCM(url)
seen = {}
t0 = time.monotonic()
def on(channel, data):
    t = time.monotonic() - t0
    if lo <= t <= hi:
        c = seen.setdefault(channel, [0, t, t])
        c[0] += 1
        c[2] = t
lc.subscribe(".*", on)
print("ready", flush=True)
while time.monotonic() - t0 < watch:
    lc.handle_timeout(50)
print(json.dumps(seen))
"#;

/// What the person watching the simulator saw: each execution's episode and the world a moment
/// after it ended.
pub struct Seen {
    pub executions: Vec<(Episode, SimWorld)>,
}

/// Watches EPISODE; after each execution, notes the world and puts the objects back.
pub fn watch_executions(lcm: &Lcm, want: usize, deadline: Instant) -> Result<Seen, String> {
    let episodes = lcm
        .subscribe_typed::<Episode>(ch::EPISODE.name)
        .map_err(|e| e.to_string())?;
    let worlds = lcm
        .subscribe_typed::<SimWorld>(ch::SIM_WORLD.name)
        .map_err(|e| e.to_string())?;
    // The newest world, kept current (a full queue would hold only old ones).
    let mut world = None;
    let newest = |world: &mut Option<SimWorld>| {
        if let Some((_, w)) = worlds.latest() {
            *world = Some(w);
        }
    };
    let mut seen = Seen {
        executions: Vec::new(),
    };
    while seen.executions.len() < want {
        if Instant::now() > deadline {
            return Err(format!(
                "{} of {want} executions ended in time",
                seen.executions.len()
            ));
        }
        newest(&mut world);
        let Some((_, e)) = episodes.recv_timeout(Duration::from_millis(50)) else {
            continue;
        };
        if e.kind != Episode::KIND_EXECUTION {
            continue;
        }
        // The hand opens (the gripper's delay) and the object settles: the world then is the
        // outcome.
        let settled = Instant::now() + Duration::from_secs(2);
        while Instant::now() < settled {
            newest(&mut world);
            std::thread::sleep(Duration::from_millis(50));
        }
        seen.executions
            .push((e, world.clone().ok_or("no SIM_WORLD")?));
        let reset = SimReset {
            utime: fluentpick_lcm::now_utime(),
            sequence: seen.executions.len() as i32,
        };
        lcm.publish(ch::SIM_RESET.name, &reset)
            .map_err(|e| e.to_string())?;
    }
    Ok(seen)
}

/// An object placed upright inside the goal region (x and y within its half extents).
pub fn placed_in_goal(w: &SimWorld) -> bool {
    w.positions.iter().zip(&w.states).any(|(p, &s)| {
        s == SimWorld::STATE_PLACED
            && (0..2).all(|i| (p[i] - w.goal_position[i]).abs() <= w.goal_half_extent[i])
    })
}

/// Waits for the watcher's "ready" line (it has subscribed).
pub fn wait_for_ready(watcher: &mut ChildGuard) {
    use std::io::BufRead;
    let out = watcher.stdout().expect("the watcher's stdout");
    let mut line = String::new();
    std::io::BufReader::new(out).read_line(&mut line).unwrap();
    assert_eq!(
        line.trim(),
        "ready",
        "the reference LCM watcher did not start"
    );
}

/// chown -R, for the directories a container's user writes.
pub fn chown_tree(path: &Path, uid: u32) {
    std::os::unix::fs::lchown(path, Some(uid), Some(uid)).unwrap();
    if path.is_dir() {
        for e in std::fs::read_dir(path).unwrap() {
            chown_tree(&e.unwrap().path(), uid);
        }
    }
}

/// The reference Python LCM node running [`WATCHER`] in `ns`, once it has subscribed.
pub fn python_watcher(
    venv: &Venv,
    ns: &NetNs,
    url: &str,
    watch: f64,
    window: (f64, f64),
) -> ChildGuard {
    let mut w = ChildGuard::new(
        ns.command(venv.python())
            .args(["-c", WATCHER, url])
            .args([watch, window.0, window.1].map(|v| v.to_string()))
            .stdout(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    wait_for_ready(&mut w);
    w
}

/// The rate `fluentpick up` publishes each channel at while no one teaches: the shipped node
/// configurations' rates (the shim's 1 kHz cycle is fixed).
pub fn published_rates() -> BTreeMap<&'static str, f64> {
    let c = fluentpick_system::Configs::default();
    BTreeMap::from([
        (ch::FRANKA_STATE.name, 1.0 / fluentpick_shim::motion::DT),
        (ch::FRANKA_COMMAND.name, c.attractor.command_rate_hz),
        (ch::GRIPPER_TARGET.name, c.attractor.command_rate_hz),
        (ch::MUDS_STATUS.name, c.attractor.status_rate_hz),
        (ch::FRANKA_GRIPPER_STATE.name, c.shim.rates.gripper_state_hz),
        (ch::SIM_WORLD.name, c.shim.rates.sim_world_hz),
        (ch::OBJECT_FRAME.name, c.shim.rates.object_frame_hz),
        (ch::GOAL_FRAME.name, c.shim.rates.goal_frame_hz),
        (ch::ACTIVE_FRAME.name, c.frame_switcher.publish_rate_hz),
        (ch::TELEOP.name, c.teacher.publish_rate_hz),
    ])
}

/// The channels that stay silent without a teacher, with a message fluentpick encodes for each.
pub fn silent_channels() -> Vec<(&'static str, Vec<u8>)> {
    fn enc(m: impl Message) -> Vec<u8> {
        m.encode().unwrap()
    }
    vec![
        (
            ch::FRANKA_GRIPPER_COMMAND.name,
            enc(msg::GripperCommand::default()),
        ),
        (ch::EPISODE.name, enc(msg::Episode::default())),
        (ch::SIM_HAND.name, enc(msg::SimHand::default())),
        (ch::SIM_RESET.name, enc(msg::SimReset::default())),
    ]
}
