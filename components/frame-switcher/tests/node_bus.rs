//! The switcher node over memq in simulated time.

use fluentpick_frame_switcher::{Config, FrameSwitcherNode};
use fluentpick_lcm::{Lcm, TypedSubscription};
use fluentpick_msgs::fluentpick::{
    ActiveFrame, FrankaState, GripperState, MudsStatus, NamedPose, Teleop,
};
use glam::DVec3;

struct Bus {
    lcm: Lcm,
    out: TypedSubscription<ActiveFrame>,
}

impl Bus {
    fn new() -> Self {
        let lcm = Lcm::new("memq://").unwrap();
        let out = lcm.subscribe_typed("ACTIVE_FRAME").unwrap();
        Self { lcm, out }
    }
    fn drain(&self) -> Vec<ActiveFrame> {
        std::iter::from_fn(|| self.out.try_recv().map(|(_, m)| m)).collect()
    }
    fn world(&self, now: i64, grasped: bool) {
        let g = GripperState {
            utime: now,
            is_grasped: grasped,
            // Open, or closed on the bottle (fingers at zero holding nothing would be a miss).
            width: if grasped { 0.065 } else { 0.08 },
            max_width: 0.08,
            last_sequence: -1,
            ..Default::default()
        };
        self.lcm.publish("FRANKA_GRIPPER_STATE", &g).unwrap();
        let s = FrankaState {
            utime: now,
            position: [0.5, 0.28, 0.1],
            orientation: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        self.lcm.publish("FRANKA_STATE", &s).unwrap();
    }
}

/// One gamepad press, as the teacher node sends it.
fn press(command: i8, command_sequence: i32) -> Teleop {
    Teleop {
        command,
        command_sequence,
        connected: true,
        ..Default::default()
    }
}

fn run(
    bus: &Bus,
    node: &mut FrameSwitcherNode,
    t0: i64,
    t1: i64,
    grasped: bool,
    status: Option<(&str, f64)>,
) -> Vec<ActiveFrame> {
    let mut t = t0;
    while t < t1 {
        bus.world(t, grasped);
        if let Some((frame, nv)) = status {
            if t % 100_000 == 0 {
                let s = MudsStatus {
                    utime: t,
                    phase: MudsStatus::PHASE_EXECUTING,
                    frame: frame.into(),
                    normalised_variance: nv,
                    ..Default::default()
                };
                bus.lcm.publish("MUDS_STATUS", &s).unwrap();
            }
        }
        node.step(t).unwrap();
        t += 10_000;
    }
    bus.drain()
}

#[test]
fn switch_on_grasp_with_goal_pose_from_perception() {
    let bus = Bus::new();
    let mut node = FrameSwitcherNode::new(Config::default(), &bus.lcm).unwrap();
    let goal = NamedPose {
        name: "goal".into(),
        valid: true,
        position: [0.6, 0.3, 0.0],
        orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    bus.lcm.publish("GOAL_FRAME", &goal).unwrap();
    let before = run(&bus, &mut node, 0, 500_000, false, None);
    assert_eq!(before.len(), 5, "10 Hz");
    assert!(before.iter().all(|m| m.frame == "object" && !m.arrest));
    assert_eq!(
        before[0].position,
        [0.5, 0.0, 0.05],
        "object pose from config"
    );
    // The policy reports the goal frame confidently after the switch.
    let after = run(
        &bus,
        &mut node,
        500_000,
        1_500_000,
        true,
        Some(("goal", 0.2)),
    );
    let first = after.iter().find(|m| m.frame == "goal").expect("switched");
    assert_eq!(first.position, [0.6, 0.3, 0.0], "goal pose from GOAL_FRAME");
    assert_eq!(first.switches, 1);
    assert!(after.iter().all(|m| !m.arrest));
    assert!(
        after.last().unwrap().reason.contains("confident"),
        "{}",
        after.last().unwrap().reason
    );
}

#[test]
fn unconfident_status_after_the_switch_arrests() {
    let bus = Bus::new();
    let mut node = FrameSwitcherNode::new(Config::default(), &bus.lcm).unwrap();
    run(&bus, &mut node, 0, 200_000, false, Some(("object", 0.1)));
    let after = run(
        &bus,
        &mut node,
        200_000,
        1_000_000,
        true,
        Some(("goal", 0.95)),
    );
    let arrest = after.iter().find(|m| m.arrest).expect("arrested");
    assert_eq!(arrest.frame, "goal");
    assert!(
        arrest.reason.contains("not confident") && arrest.reason.contains("0.95"),
        "{}",
        arrest.reason
    );
    // A go-to-start press clears it and returns to the object frame; a repeated datagram of the
    // same press does nothing more.
    let press = press(Teleop::CMD_GO_TO_START, 7);
    bus.lcm.publish("TELEOP", &press).unwrap();
    let msgs = run(&bus, &mut node, 1_000_000, 1_100_000, true, None);
    assert_eq!((msgs[0].frame.as_str(), msgs[0].arrest), ("object", false));
    let switches = msgs[0].switches;
    bus.lcm.publish("TELEOP", &press).unwrap();
    let msgs = run(&bus, &mut node, 1_100_000, 1_500_000, true, None);
    assert!(
        msgs.iter()
            .all(|m| m.frame == "object" && m.switches == switches)
    );
}

#[test]
fn in_process_confidence_is_asked_at_the_switch() {
    let bus = Bus::new();
    let probe = |frame: &str, p: DVec3| {
        (frame == "goal").then_some(if p.y.abs() < 0.1 { 0.1 } else { 0.99 })
    };
    let mut node =
        FrameSwitcherNode::with_confidence(Config::default(), &bus.lcm, Box::new(probe)).unwrap();
    // EE at y = 0.28, goal at y = 0.3: close to the goal in its frame, so confident.
    let msgs = run(&bus, &mut node, 0, 300_000, true, None);
    let m = msgs.iter().find(|m| m.frame == "goal").unwrap();
    assert!(!m.arrest && m.reason.contains("0.10"), "{}", m.reason);
    // The same policy with the goal moved 0.5 m away: arrest at the switch.
    let bus = Bus::new();
    let mut node =
        FrameSwitcherNode::with_confidence(Config::default(), &bus.lcm, Box::new(probe)).unwrap();
    let far = NamedPose {
        valid: true,
        position: [0.5, 0.8, 0.05],
        orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    bus.lcm.publish("GOAL_FRAME", &far).unwrap();
    let msgs = run(&bus, &mut node, 0, 300_000, true, None);
    let m = msgs.iter().find(|m| m.frame == "goal").unwrap();
    assert!(m.arrest, "{m:?}");
}

#[test]
fn the_check_at_the_switch_sees_the_newest_robot_state_even_one_left_undecoded() {
    let bus = Bus::new();
    let asked = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let log = asked.clone();
    let probe = move |frame: &str, p: DVec3| {
        log.lock().unwrap().push(p);
        (frame == "goal").then_some(0.1)
    };
    let mut node =
        FrameSwitcherNode::with_confidence(Config::default(), &bus.lcm, Box::new(probe)).unwrap();
    run(&bus, &mut node, 0, 100_000, false, None);
    // The robot moves on while the hand is open (the switcher has no use for it then) ...
    let moved = FrankaState {
        utime: 100_000,
        position: [0.5, -0.2, 0.1],
        orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    bus.lcm.publish("FRANKA_STATE", &moved).unwrap();
    node.step(100_000).unwrap();
    // ... then the grasp is reported, with no newer state: the switch asks where it went.
    let grasp = GripperState {
        utime: 110_000,
        is_grasped: true,
        width: 0.065,
        max_width: 0.08,
        last_sequence: -1,
        ..Default::default()
    };
    for t in (110_000..300_000).step_by(10_000) {
        bus.lcm.publish("FRANKA_GRIPPER_STATE", &grasp).unwrap();
        node.step(t).unwrap();
    }
    assert_eq!(node.core().frame().name(), "goal");
    let asked = asked.lock().unwrap();
    // In the goal frame (at y = 0.3): the moved end effector is 0.5 m short of it.
    assert!(
        asked.first().is_some_and(|p| (p.y + 0.5).abs() < 1e-9),
        "{asked:?}"
    );
}

#[test]
fn a_status_from_before_the_switch_does_not_answer() {
    let bus = Bus::new();
    let mut node = FrameSwitcherNode::new(Config::default(), &bus.lcm).unwrap();
    // A (stale) confident goal status arrives just before the grasp is accepted...
    run(&bus, &mut node, 0, 100_000, false, None);
    let s = MudsStatus {
        phase: MudsStatus::PHASE_EXECUTING,
        frame: "goal".into(),
        normalised_variance: 0.1,
        ..Default::default()
    };
    bus.lcm.publish("MUDS_STATUS", &s).unwrap();
    // ... then the real one after the switch is not confident: that one decides.
    let mut msgs = run(&bus, &mut node, 100_000, 160_000, true, None);
    assert!(node.core().awaiting_confidence(), "{msgs:?}");
    let s = MudsStatus {
        normalised_variance: 0.97,
        ..s
    };
    bus.lcm.publish("MUDS_STATUS", &s).unwrap();
    msgs.extend(run(&bus, &mut node, 160_000, 300_000, true, None));
    assert!(msgs.iter().any(|m| m.arrest), "{msgs:?}");
}

#[test]
fn a_tracked_object_pushed_far_in_an_execution_arrests_over_the_bus() {
    let bus = Bus::new();
    let mut node = FrameSwitcherNode::new(Config::default(), &bus.lcm).unwrap();
    let seen = |x: f64| NamedPose {
        name: "bottle".into(),
        valid: true,
        position: [x, -0.3, 0.0],
        orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    // The attractor executes (MUDS_STATUS); the tracker sees the bottle where it stands.
    run(&bus, &mut node, 0, 100_000, false, Some(("object", 0.1)));
    bus.lcm.publish("OBJECT_FRAME", &seen(0.55)).unwrap();
    run(
        &bus,
        &mut node,
        100_000,
        200_000,
        false,
        Some(("object", 0.1)),
    );
    // Followed as it is pushed ...
    bus.lcm.publish("OBJECT_FRAME", &seen(0.65)).unwrap();
    let msgs = run(
        &bus,
        &mut node,
        200_000,
        210_000,
        false,
        Some(("object", 0.1)),
    );
    assert_eq!(msgs.len(), 1, "a new pose goes out at once");
    assert_eq!((msgs[0].position[0], msgs[0].arrest), (0.65, false));
    // ... until it has gone 25 cm without being held.
    bus.lcm.publish("OBJECT_FRAME", &seen(0.80)).unwrap();
    let msgs = run(
        &bus,
        &mut node,
        210_000,
        220_000,
        false,
        Some(("object", 0.1)),
    );
    assert!(
        msgs[0].arrest && msgs[0].reason.contains("pushed 0.25 m"),
        "{:?}",
        msgs[0]
    );
}

#[test]
fn fingers_closed_on_air_arrest_over_the_bus() {
    let bus = Bus::new();
    let mut node = FrameSwitcherNode::new(Config::default(), &bus.lcm).unwrap();
    run(&bus, &mut node, 0, 100_000, false, None);
    // The Franka Hand reports a grasp on air as a grasp: fingers at 1 mm, not busy.
    let on_air = GripperState {
        utime: 100_000,
        is_grasped: true,
        width: 0.001,
        max_width: 0.08,
        ..Default::default()
    };
    // Held for longer than the 50 ms grasp debounce: it would have switched, were it a grasp.
    for t in (100_000..200_000).step_by(10_000) {
        bus.lcm.publish("FRANKA_GRIPPER_STATE", &on_air).unwrap();
        node.step(t).unwrap();
    }
    let msgs = bus.drain();
    let m = msgs.last().expect("published at once");
    assert_eq!(m.frame, "object", "no switch to the goal frame");
    assert!(m.arrest && m.reason.contains("closed on nothing"), "{m:?}");
}
