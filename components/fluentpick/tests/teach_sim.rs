//! Teaching the simulator yourself: the joystick teacher's pad input (here the scripted pad of
//! `config/scripts/demonstrate-grocery.toml`, through the same mapping and core as a real pad)
//! guides the simulated demonstrating hand on SIM_HAND while the attractor records, with every
//! node wired as `fluentpick up` wires them, in lockstep. The demonstration picks the bottle,
//! puts it on the shelf, and becomes the policies.

use fluentpick_lcm::{Lcm, Message};
use fluentpick_msgs::channels as ch;
use fluentpick_msgs::fluentpick::{Episode, FrankaState, SimHand, SimWorld};
use fluentpick_node::Lockstep;
use fluentpick_system::{Configs, NodeKind, System, Timing};
use fluentpick_tests::workspace_root;

/// What a demonstration on the simulator shows on the bus.
#[derive(Debug, Default)]
struct Watch {
    hand_active: usize,
    hand_released: usize,
    ee_max_x: f64,
    grasped: bool,
    placed: bool,
    demonstrations: Vec<Episode>,
}

impl Watch {
    fn see(&mut self, channel: &str, data: &[u8]) {
        match channel {
            n if n == ch::SIM_HAND.name => {
                if SimHand::decode(data).unwrap().active {
                    self.hand_active += 1;
                } else {
                    self.hand_released += 1;
                }
            }
            n if n == ch::FRANKA_STATE.name => {
                let x = FrankaState::decode(data).unwrap().position[0];
                self.ee_max_x = self.ee_max_x.max(x);
            }
            n if n == ch::SIM_WORLD.name => {
                let w = SimWorld::decode(data).unwrap();
                self.grasped |= w.states[0] == SimWorld::STATE_GRASPED;
                self.placed |= w.states[0] == SimWorld::STATE_PLACED;
            }
            n if n == ch::EPISODE.name => {
                let e = Episode::decode(data).unwrap();
                if e.kind == Episode::KIND_DEMONSTRATION {
                    self.demonstrations.push(e);
                }
            }
            _ => {}
        }
    }

    /// The script's demonstration picked the bottle, shelved it, and was learnt into `policies`.
    fn assert_learnt(&self, policies: &std::path::Path) {
        // The hand pulled for the whole recording (about 20 s at the 100 Hz teleop rate) and
        // let go once when it ended.
        assert!(
            self.hand_active > 1500,
            "{} active SIM_HAND messages",
            self.hand_active
        );
        assert_eq!(self.hand_released, 1);
        assert!(
            self.ee_max_x > 0.53,
            "the arm went over the bottle: x reached {:.3}",
            self.ee_max_x
        );
        assert!(self.grasped, "the fingers took the bottle");
        assert!(self.placed, "the bottle was put on the shelf");
        assert_eq!(self.demonstrations.len(), 1, "{:?}", self.demonstrations);
        let d = &self.demonstrations[0];
        assert!(d.duration_s > 15.0, "{d:?}");
        assert!(d.points > 20, "the policies were trained: {d:?}");
        let saved = fluentpick_attractor::store::load_policies(policies).unwrap();
        assert!(
            saved.contains_key("object") && saved.contains_key("goal"),
            "{:?}",
            saved.keys()
        );
    }
}

#[test]
fn the_pad_guides_the_demonstrating_hand_and_the_demonstration_is_learnt() {
    let tmp = tempfile::tempdir().unwrap();
    let mut c = Configs::default();
    c.teacher.source = fluentpick_teacher::SourceKind::Script;
    c.teacher.script = workspace_root().join(SCRIPT);
    c.teacher.sim_hand.enabled = true;
    c.teacher.status_line = false;
    c.attractor.policy_dir = tmp.path().join("policies");
    c.attractor.load_on_start = false;
    let lcm = Lcm::new("memq://").unwrap();
    let sub = lcm.subscribe_with_capacity(".*", 1 << 20).unwrap();
    let mut sys = System::wire(&NodeKind::ALL, &c, &lcm, Timing::Stepped).unwrap();
    let mut ls = Lockstep::new(0, 1000);
    let mut watch = Watch {
        ee_max_x: f64::MIN,
        ..Default::default()
    };
    while ls.now_us() < 26_000_000 {
        ls.tick(&mut sys.nodes()).unwrap();
        while let Some(m) = sub.try_recv() {
            watch.see(&m.channel, &m.data);
        }
    }
    watch.assert_learnt(&c.attractor.policy_dir);
}

const SCRIPT: &str = "config/scripts/demonstrate-grocery.toml";

/// The same scripted pad on a live `fluentpick up` (wall clock, udpm inside a network
/// namespace): what a person at their desk gets.
#[test]
fn a_live_up_learns_a_demonstration_the_pad_gives() {
    const T: &str = "live scripted demonstration";
    const URL: &str = "udpm://239.255.76.97:7697?ttl=0";
    let Some(ns) = fluentpick_tests::netns(T, "teach") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let script = workspace_root().join(SCRIPT);
    let bus = ns.run(|| Lcm::new(URL)).unwrap().unwrap();
    let sub = bus.subscribe_with_capacity(".*", 1 << 20).unwrap();
    let up = fluentpick_tests::ChildGuard::new(
        ns.command(env!("CARGO_BIN_EXE_fluentpick"))
            .args(["up", "--lcm-url", URL, "--script"])
            .arg(&script)
            .current_dir(tmp.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::fs::File::create(tmp.path().join("up.log")).unwrap())
            .spawn()
            .unwrap(),
    );
    let mut watch = Watch {
        ee_max_x: f64::MIN,
        ..Default::default()
    };
    // The script takes about 22 s; then the fit and the save.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(45);
    let mut learnt_at = None;
    while std::time::Instant::now() < deadline {
        if let Some(m) = sub.recv_timeout(std::time::Duration::from_millis(50)) {
            watch.see(&m.channel, &m.data);
        }
        if learnt_at.is_none() && !watch.demonstrations.is_empty() {
            learnt_at = Some(std::time::Instant::now());
        }
        // A second more for the save to land.
        if learnt_at.is_some_and(|t| t.elapsed().as_secs_f64() > 1.0) {
            break;
        }
    }
    let status = up.interrupt_and_wait();
    let log = std::fs::read_to_string(tmp.path().join("up.log")).unwrap_or_default();
    assert!(status.success(), "up: {status}\n{log}");
    assert!(learnt_at.is_some(), "no demonstration ended\n{log}");
    watch.assert_learnt(&tmp.path().join("out/policies"));
}

/// The keyboard pad in a real (pseudo-)terminal: keys start a recording, a held key guides the
/// hand, the demonstration ends and trains, and the terminal is given back as it was.
#[test]
fn the_keyboard_teaches_from_a_terminal_and_gives_it_back() {
    let Some(venv) = fluentpick_tests::Venv::find("keyboard teacher on a pty") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(venv.python())
        .args(["-c", include_str!("support/keyboard_pty.py")])
        .arg(env!("CARGO_BIN_EXE_fluentpick"))
        .arg(tmp.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let phases: Vec<&str> = r["phases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    let at = |p: &str| phases.iter().position(|x| *x == p);
    let (rec, idle) = (at("recording"), phases.iter().rposition(|x| *x == "idle"));
    assert!(rec.is_some() && idle > rec, "{phases:?}");
    assert!(
        r["last"].as_str().unwrap().contains("demonstration"),
        "the status line shows the demonstration: {}",
        r["last"]
    );
    assert_eq!(r["restored"], true, "line buffering and echo are back");
    assert_eq!(r["exit"], 0);
}
