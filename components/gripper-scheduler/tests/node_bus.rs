//! The scheduler node over memq in simulated time: a stand-in hand answers its commands with a
//! fixed delay, and the node measures that delay and anticipates the close with it.

use fluentpick_gripper_scheduler::{Config, GripperSchedulerNode};
use fluentpick_lcm::Lcm;
use fluentpick_msgs::fluentpick::{FrankaState, GripperCommand, GripperState, GripperTarget};

const TICK_US: i64 = 1_000;

struct World {
    lcm: Lcm,
    commands: fluentpick_lcm::TypedSubscription<GripperCommand>,
    hand: GripperState,
    motion_at: Option<i64>,
    delay_us: i64,
}

impl World {
    fn new(delay_us: i64) -> Self {
        let lcm = Lcm::new("memq://").unwrap();
        let commands = lcm.subscribe_typed("FRANKA_GRIPPER_COMMAND").unwrap();
        let hand = GripperState {
            width: 0.08,
            max_width: 0.08,
            last_sequence: -1,
            ..Default::default()
        };
        Self {
            lcm,
            commands,
            hand,
            motion_at: None,
            delay_us,
        }
    }

    /// Hand and robot publish; returns the commands the node sent since the last tick.
    fn tick(&mut self, now: i64, target: &GripperTarget, ee_speed: f64) -> Vec<GripperCommand> {
        let mut got = Vec::new();
        while let Some((_, c)) = self.commands.try_recv() {
            self.hand.last_sequence = c.sequence;
            self.hand.last_command_utime = now;
            self.hand.motion_start_utime = 0;
            self.motion_at = Some(c.utime + self.delay_us); // the delay counts from sending
            got.push(c);
        }
        if self.motion_at.is_some_and(|t| now >= t) {
            self.hand.motion_start_utime = self.motion_at.take().unwrap();
        }
        if now % 20_000 == 0 {
            self.hand.utime = now;
            self.lcm
                .publish("FRANKA_GRIPPER_STATE", &self.hand)
                .unwrap();
        }
        if now % 10_000 == 0 {
            let t = GripperTarget {
                utime: now,
                ..target.clone()
            };
            self.lcm.publish("GRIPPER_TARGET", &t).unwrap();
        }
        let s = FrankaState {
            utime: now,
            linear_velocity: [0.0, ee_speed, 0.0],
            ..Default::default()
        };
        self.lcm.publish("FRANKA_STATE", &s).unwrap();
        got
    }
}

fn target(width: f64, closing_distance: f64) -> GripperTarget {
    GripperTarget {
        active: true,
        width,
        confidence: 1.0,
        closing_distance,
        speed: 0.0,
        ..Default::default()
    }
}

#[test]
fn node_measures_the_delay_then_anticipates_with_it() {
    let delay_us = 700_000;
    let mut world = World::new(delay_us);
    let mut cfg = Config::default();
    cfg.anticipation.enabled = true;
    let mut node = GripperSchedulerNode::new(cfg, &world.lcm).unwrap();
    let mut sent = Vec::new();
    let mut now = 0;
    // Three close/open cycles with the robot standing still: the delay gets measured.
    for cycle in 0..6 {
        let width = if cycle % 2 == 0 { 0.0 } else { 0.08 };
        for _ in 0..2000 {
            now += TICK_US;
            sent.extend(world.tick(now, &target(width, -1.0), 0.0));
            node.step(now).unwrap();
        }
    }
    let est = node.delay_estimate();
    assert_eq!(est.close.count(), 3);
    assert!((est.close.mean().unwrap() - 0.7).abs() < 1e-9, "{est:?}");
    assert_eq!(sent.len(), 6);
    assert!(
        sent.windows(2)
            .all(|w| w[0].action != w[1].action && w[1].sequence == w[0].sequence + 1)
    );
    assert_eq!(sent[0].action, GripperCommand::ACTION_GRASP);
    assert_eq!(
        (sent[0].width, sent[0].speed, sent[0].force),
        (0.0, 0.1, 5.0)
    );
    // Now approach the closing point at 0.3 m/s from 0.6 m: it is reached 2 s in; the close
    // must go out 0.7 s before, and the fingers start moving just as the EE arrives.
    let start = now;
    let mut close_at = None;
    for _ in 0..3000 {
        now += TICK_US;
        let d = 0.6 - 0.3 * (now - start) as f64 / 1e6;
        let t = target(if d > 0.0 { 0.08 } else { 0.0 }, d.max(0.0));
        for c in world.tick(now, &t, 0.3) {
            if c.action == GripperCommand::ACTION_GRASP {
                close_at.get_or_insert(now);
            }
        }
        node.step(now).unwrap();
    }
    let close_at = close_at.expect("closed");
    // Seen by the stand-in one tick after the node sent it; targets come at 100 Hz.
    let expected = start + 2_000_000 - delay_us;
    assert!(
        (close_at - expected).abs() <= 11_000,
        "close at {close_at}, expected {expected}"
    );
    assert_eq!(node.commands_sent(), 7);
}

#[test]
fn defaults_reproduce_the_paper_no_early_close() {
    let mut world = World::new(900_000);
    let mut node = GripperSchedulerNode::new(Config::default(), &world.lcm).unwrap();
    let mut close_at = None;
    for i in 1..3000 {
        let now = i * TICK_US;
        let d = 0.6 - 0.3 * now as f64 / 1e6;
        let t = target(if d > 0.0 { 0.08 } else { 0.0 }, d.max(0.0));
        for c in world.tick(now, &t, 0.3) {
            assert_eq!(
                c.action,
                GripperCommand::ACTION_GRASP,
                "no command besides the close"
            );
            close_at.get_or_insert(now);
        }
        node.step(now).unwrap();
    }
    let close_at = close_at.expect("closed");
    assert!((2_000_000..=2_012_000).contains(&close_at), "{close_at}");
}
