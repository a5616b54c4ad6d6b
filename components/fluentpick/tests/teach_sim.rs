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

#[test]
fn the_pad_guides_the_demonstrating_hand_and_the_demonstration_is_learnt() {
    let tmp = tempfile::tempdir().unwrap();
    let mut c = Configs::default();
    c.teacher.source = fluentpick_teacher::SourceKind::Script;
    c.teacher.script = workspace_root().join("config/scripts/demonstrate-grocery.toml");
    c.teacher.sim_hand.enabled = true;
    c.teacher.status_line = false;
    c.attractor.policy_dir = tmp.path().join("policies");
    c.attractor.load_on_start = false;
    let lcm = Lcm::new("memq://").unwrap();
    let sub = lcm.subscribe_with_capacity(".*", 1 << 20).unwrap();
    let mut sys = System::wire(&NodeKind::ALL, &c, &lcm, Timing::Stepped).unwrap();
    let mut ls = Lockstep::new(0, 1000);
    let (mut hand_active, mut hand_released) = (0, 0);
    let mut ee_max_x = f64::MIN;
    let (mut grasped, mut placed) = (false, false);
    let mut demonstrations = Vec::new();
    while ls.now_us() < 26_000_000 {
        ls.tick(&mut sys.nodes()).unwrap();
        while let Some(m) = sub.try_recv() {
            match &*m.channel {
                n if n == ch::SIM_HAND.name => {
                    let h = SimHand::decode(&m.data).unwrap();
                    if h.active {
                        hand_active += 1;
                    } else {
                        hand_released += 1;
                    }
                }
                n if n == ch::FRANKA_STATE.name => {
                    ee_max_x = ee_max_x.max(FrankaState::decode(&m.data).unwrap().position[0]);
                }
                n if n == ch::SIM_WORLD.name => {
                    let w = SimWorld::decode(&m.data).unwrap();
                    grasped |= w.states[0] == SimWorld::STATE_GRASPED;
                    placed |= w.states[0] == SimWorld::STATE_PLACED;
                }
                n if n == ch::EPISODE.name => {
                    let e = Episode::decode(&m.data).unwrap();
                    if e.kind == Episode::KIND_DEMONSTRATION {
                        demonstrations.push(e);
                    }
                }
                _ => {}
            }
        }
    }
    // The hand pulled for the whole recording (about 20 s at the 100 Hz teleop rate) and
    // let go once when it ended.
    assert!(hand_active > 1500, "{hand_active} active SIM_HAND messages");
    assert_eq!(hand_released, 1);
    assert!(
        ee_max_x > 0.53,
        "the arm went over the bottle: x reached {ee_max_x:.3}"
    );
    assert!(grasped, "the fingers took the bottle");
    assert!(placed, "the bottle was put on the shelf");
    assert_eq!(demonstrations.len(), 1, "{demonstrations:?}");
    let d = &demonstrations[0];
    assert!(d.duration_s > 15.0, "{d:?}");
    assert!(d.points > 20, "the policies were trained: {d:?}");
    let saved = fluentpick_attractor::store::load_policies(&c.attractor.policy_dir).unwrap();
    assert!(
        saved.contains_key("object") && saved.contains_key("goal"),
        "{:?}",
        saved.keys()
    );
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
