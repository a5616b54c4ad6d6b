//! The node over memq in lockstep (rates, determinism, SIM_HAND / SIM_RESET) and live over
//! udpm inside a private network namespace.
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use fluentpick_lcm::{Lcm, Message};
use fluentpick_msgs::fluentpick as msg;
mod support;

use fluentpick_node::run_live;
use fluentpick_shim::{Mode, ShimConfig};
use fluentpick_sim::{DelayDistribution, ObjectState, Scenario};
use support::sim_node;

fn command(utime: i64, p: [f64; 3], kind: i8) -> msg::FrankaCommand {
    msg::FrankaCommand {
        utime,
        state_utime: utime,
        kind,
        deadman: true,
        attractor_position: p,
        attractor_orientation: [0.0, 1.0, 0.0, 0.0],
        stiffness_translational: [2000.0; 3],
        stiffness_rotational: [30.0; 3],
    }
}

/// A scripted pick: sweep into the bottle, close, lift. Returns every message on the bus, in
/// order, as (channel, bytes).
fn scripted_run(scenario: &Scenario, ms: i64) -> Vec<(String, Vec<u8>)> {
    scripted_run_with(&ShimConfig::default(), scenario, ms)
}

fn scripted_run_with(cfg: &ShimConfig, scenario: &Scenario, ms: i64) -> Vec<(String, Vec<u8>)> {
    let lcm = Lcm::new("memq://").unwrap();
    let all = lcm.subscribe_with_capacity(".*", 1 << 20).unwrap();
    let mut node = sim_node(cfg, scenario, &lcm);
    let mut out = Vec::new();
    for t in 0..ms {
        let now = t * 1000;
        if t % 10 == 0 {
            let s = (t as f64 * 1e-3).min(1.2);
            let p = [
                0.40 + 0.2 * s,
                -0.30,
                0.10 + if t > 1300 { 0.1 } else { 0.0 },
            ];
            lcm.publish("FRANKA_COMMAND", &command(now, p, 0)).unwrap();
        }
        if t == 600 {
            let g = msg::GripperCommand {
                utime: now,
                sequence: 1,
                action: 1,
                width: 0.0,
                speed: 0.1,
                force: 5.0,
                ..Default::default()
            };
            lcm.publish("FRANKA_GRIPPER_COMMAND", &g).unwrap();
        }
        node.step(now).unwrap();
        while let Some(m) = all.try_recv() {
            out.push((m.channel.to_string(), m.data.to_vec()));
        }
    }
    out
}

fn random_delay() -> Scenario {
    let mut s = Scenario::grocery();
    s.robot.start_position = [0.40, -0.30, 0.10];
    s.gripper_delay = DelayDistribution::Uniform {
        min_s: 0.1,
        max_s: 0.5,
    };
    s
}

#[test]
fn lockstep_runs_with_one_seed_are_identical() {
    let s = random_delay();
    let a = scripted_run(&s, 2500);
    let b = scripted_run(&s, 2500);
    assert!(a.len() > 2500);
    assert!(a == b, "two runs, one seed, identical bus traffic");
    let mut other = s.clone();
    other.seed = 99;
    assert!(
        scripted_run(&other, 2500) != a,
        "another seed draws other gripper delays"
    );
    // And the script did pick the bottle.
    let last_world = a.iter().rev().find(|(c, _)| c == "SIM_WORLD").unwrap();
    let w = msg::SimWorld::decode(&last_world.1).unwrap();
    assert_eq!(w.states[0], msg::SimWorld::STATE_GRASPED, "{w:?}");
}

#[test]
fn publishes_at_its_rates() {
    let msgs = scripted_run(&random_delay(), 1000);
    let count = |ch: &str| msgs.iter().filter(|(c, _)| c == ch).count();
    assert_eq!(count("FRANKA_STATE"), 1000);
    assert_eq!(count("FRANKA_GRIPPER_STATE"), 50);
    assert_eq!(count("SIM_WORLD"), 100);
    assert_eq!(count("OBJECT_FRAME"), 30);
    let states: Vec<msg::FrankaState> = msgs
        .iter()
        .filter(|(c, _)| c == "FRANKA_STATE")
        .map(|(_, d)| msg::FrankaState::decode(d).unwrap())
        .collect();
    assert!(states.windows(2).all(|w| w[1].utime - w[0].utime == 1000));
    let last = states.last().unwrap();
    assert_eq!(last.mode, msg::FrankaState::MODE_IMPEDANCE);
    assert_eq!(last.commands_accepted, 100);
}

#[test]
fn tracks_the_object_to_pick_until_it_is_held() {
    let msgs = scripted_run(&random_delay(), 2500);
    let mut world: Option<msg::SimWorld> = None;
    let (mut pushed_seen, mut paired, mut valid_after_grasp, mut invalid) = (false, 0, 0, 0);
    for (c, d) in &msgs {
        match c.as_str() {
            "SIM_WORLD" => world = Some(msg::SimWorld::decode(d).unwrap()),
            "OBJECT_FRAME" => {
                let f = msg::NamedPose::decode(d).unwrap();
                let w = world.as_ref().expect("SIM_WORLD comes first");
                assert_eq!(f.name, "bottle");
                // Where the 30 Hz and 100 Hz outputs fall in one step, the two agree exactly.
                if w.utime == f.utime {
                    paired += 1;
                    let free = w.states[0] == msg::SimWorld::STATE_UPRIGHT
                        || w.states[0] == msg::SimWorld::STATE_PUSHED;
                    assert_eq!(f.valid, free, "{f:?} {w:?}");
                    if free {
                        assert_eq!(f.position, w.positions[0], "the base centre");
                    }
                }
                if f.valid {
                    let dx = f.position[0] - w.positions[0][0];
                    assert!(dx.abs() < 0.005, "follows the bottle: {f:?} {w:?}");
                    pushed_seen |= f.position[0] > 0.551;
                } else {
                    invalid += 1;
                }
                if w.states[0] == msg::SimWorld::STATE_GRASPED && w.utime < f.utime && f.valid {
                    valid_after_grasp += 1;
                }
            }
            _ => {}
        }
    }
    assert!(paired >= 5, "{paired}");
    assert!(
        pushed_seen,
        "the pose followed the bottle as the hand pushed it"
    );
    assert!(invalid > 0, "a held bottle is no longer reported");
    assert_eq!(valid_after_grasp, 0);

    let mut off = ShimConfig::default();
    off.rates.object_frame_hz = 0.0;
    let msgs = scripted_run_with(&off, &random_delay(), 500);
    assert!(!msgs.iter().any(|(c, _)| c == "OBJECT_FRAME"), "0 Hz: off");
}

/// The goal region's marker: where the scenario puts the goal (the goal policy's frame), so a
/// live system on any scenario carries the object to that goal, not to a config's fallback.
#[test]
fn marks_the_scenarios_goal_on_goal_frame() {
    let mut s = random_delay();
    s.goal.position = [0.45, 0.25, 0.12];
    let msgs = scripted_run(&s, 2500);
    let marks: Vec<msg::NamedPose> = msgs
        .iter()
        .filter(|(c, _)| c == "GOAL_FRAME")
        .map(|(_, d)| msg::NamedPose::decode(d).unwrap())
        .collect();
    assert_eq!(marks.len(), 3, "1 Hz over 2.5 s");
    for m in &marks {
        assert!(m.valid && m.name == "goal", "{m:?}");
        assert_eq!(m.position, [0.45, 0.25, 0.12]);
        assert_eq!(m.orientation, [1.0, 0.0, 0.0, 0.0]);
    }
    let mut off = ShimConfig::default();
    off.rates.goal_frame_hz = 0.0;
    let msgs = scripted_run_with(&off, &s, 1500);
    assert!(!msgs.iter().any(|(c, _)| c == "GOAL_FRAME"), "0 Hz: off");
}

#[test]
fn sim_hand_guides_and_sim_reset_restores() {
    let lcm = Lcm::new("memq://").unwrap();
    let mut s = Scenario::grocery();
    s.robot.start_position = [0.40, -0.30, 0.10];
    let world = lcm.subscribe_typed::<msg::SimWorld>("SIM_WORLD").unwrap();
    let mut node = sim_node(&ShimConfig::default(), &s, &lcm);
    let hand = msg::SimHand {
        utime: 0,
        active: true,
        target_position: [0.62, -0.30, 0.10],
        stiffness: 8.0,
        max_force: 20.0,
        ..Default::default()
    };
    for t in 0..2000i64 {
        if t % 10 == 0 {
            lcm.publish("FRANKA_COMMAND", &command(t * 1000, [0.4, -0.3, 0.1], 2))
                .unwrap();
            lcm.publish("SIM_HAND", &hand).unwrap();
        }
        node.step(t * 1000).unwrap();
    }
    assert_eq!(node.core().mode(), Mode::Compliant);
    let w = world.latest().unwrap().1;
    assert_eq!(
        w.states[0],
        ObjectState::Pushed.code(),
        "the guided hand pushed the bottle"
    );
    let moved = w.positions[0];
    // The hand lets go; the robot lifts away; the person puts the bottle back (once per sequence).
    lcm.publish(
        "SIM_HAND",
        &msg::SimHand {
            active: false,
            ..hand
        },
    )
    .unwrap();
    for t in 2000..3000i64 {
        if t % 10 == 0 {
            lcm.publish("FRANKA_COMMAND", &command(t * 1000, [0.45, -0.30, 0.30], 0))
                .unwrap();
        }
        node.step(t * 1000).unwrap();
    }
    for (i, seq) in [4, 4].into_iter().enumerate() {
        lcm.publish(
            "SIM_RESET",
            &msg::SimReset {
                utime: 0,
                sequence: seq,
            },
        )
        .unwrap();
        node.step(3_000_000 + i as i64 * 1000).unwrap();
    }
    // SIM_WORLD goes out at 100 Hz: the next one shows the reset.
    for t in 0..10 {
        node.step(3_002_000 + t * 1000).unwrap();
    }
    let w = world.latest().unwrap().1;
    assert_eq!(w.states[0], ObjectState::Upright.code());
    assert_ne!(w.positions[0], moved);
}

#[test]
fn live_mode_over_memq_paces_to_wall_time() {
    let lcm = Lcm::new("memq://").unwrap();
    let states = lcm
        .subscribe_typed::<msg::FrankaState>("FRANKA_STATE")
        .unwrap();
    let mut node = sim_node(&ShimConfig::default(), &Scenario::grocery(), &lcm);
    let stop = AtomicBool::new(false);
    let stats = run_live(&mut [&mut node], &stop, Some(Duration::from_millis(300)))
        .unwrap()
        .remove(0);
    // Paced: never more cycles than wall milliseconds (a loaded machine loses some).
    assert!((150..=301).contains(&stats.steps), "{stats:?}");
    let mut n = 0;
    while states.try_recv().is_some() {
        n += 1;
    }
    assert_eq!(n as u64, stats.steps);
    assert!(stats.lateness_max_us >= stats.lateness_p99_us);
}

#[test]
fn live_mode_over_udpm_in_a_private_namespace() {
    use fluentpick_lcm::netns::NetNs;
    if let Some(why) = NetNs::unavailable_reason() {
        if std::env::var("FLUENTPICK_REQUIRE_REFERENCE").as_deref() == Ok("1") {
            panic!("network namespaces unavailable: {why}");
        }
        println!("skipped: {why}");
        return;
    }
    let ns = NetNs::create("shim").unwrap();
    let got = ns
        .run(|| {
            let url = "udpm://239.255.76.67:7667?ttl=0";
            let lcm = Lcm::new(url).unwrap();
            let peer = Lcm::new(url).unwrap();
            let states = peer
                .subscribe_typed::<msg::FrankaState>("FRANKA_STATE")
                .unwrap();
            let mut node = sim_node(&ShimConfig::default(), &Scenario::grocery(), &lcm);
            // A command from the peer, then 200 ms of live cycles.
            peer.publish("FRANKA_COMMAND", &command(0, [0.35, -0.30, 0.25], 0))
                .unwrap();
            std::thread::sleep(Duration::from_millis(20));
            let stop = AtomicBool::new(false);
            let stats = run_live(&mut [&mut node], &stop, Some(Duration::from_millis(200)))
                .unwrap()
                .remove(0);
            std::thread::sleep(Duration::from_millis(50));
            let mut n = 0;
            let mut accepted = 0;
            while let Some((_, s)) = states.try_recv() {
                n += 1;
                accepted = s.commands_accepted;
            }
            (stats.steps, n, accepted)
        })
        .unwrap();
    assert!(got.0 > 150, "{got:?}");
    assert!(
        got.1 as u64 > got.0 * 9 / 10,
        "states over multicast: {got:?}"
    );
    assert_eq!(got.2, 1, "the command arrived over udpm");
}
