//! The Franka Hand: two coupled fingers, 0..max_width, moving at up to max_speed, whose commands
//! start only after a random delay (the paper measured 0.56-1.54 s between "close" and the
//! fingers closing). Commands start in the order they were sent.

use std::collections::VecDeque;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::scenario::{DelayDistribution, HandSpec};
pub use fluentpick_robot::{GripperAction, GripperCommand, GripperStatus};

/// Draws one delay, in seconds.
pub fn sample_delay(d: &DelayDistribution, rng: &mut ChaCha8Rng) -> f64 {
    match *d {
        DelayDistribution::Fixed { delay_s } => delay_s,
        DelayDistribution::Uniform { min_s, max_s } => {
            if max_s > min_s {
                rng.gen_range(min_s..max_s)
            } else {
                min_s
            }
        }
        DelayDistribution::NormalTruncated {
            mean_s,
            std_s,
            min_s,
            max_s,
        } => {
            // Validated: std_s > 0 and min_s < max_s. Rejection sampling is exact; the cap only
            // guards against a window far out in the tail.
            let normal =
                Normal::new(mean_s, std_s).unwrap_or_else(|_| Normal::new(0.0, 1.0).unwrap());
            for _ in 0..10_000 {
                let x = normal.sample(rng);
                if (min_s..=max_s).contains(&x) {
                    return x;
                }
            }
            mean_s.clamp(min_s, max_s)
        }
    }
}

#[derive(Debug, Clone)]
struct Pending {
    start_us: i64,
    sequence: i32,
    cmd: GripperCommand,
}

/// Finger kinematics and the command queue; contact with objects is decided by the world,
/// which passes in the width the fingers cannot close past.
#[derive(Debug, Clone)]
pub struct Hand {
    pub spec: HandSpec,
    pub width: f64,
    target: f64,
    speed: f64,
    pub active: Option<GripperCommand>,
    pending: VecDeque<Pending>,
    moving: bool,
    blocked: bool,
    last_sequence: i32,
    last_command_us: i64,
    motion_start_us: i64,
    /// Sequence of the command whose motion started at `motion_start_us`.
    started_sequence: i32,
}

impl Hand {
    pub fn new(spec: &HandSpec) -> Self {
        Hand {
            spec: spec.clone(),
            width: spec.start_width,
            target: spec.start_width,
            speed: 0.0,
            active: None,
            pending: VecDeque::new(),
            moving: false,
            blocked: false,
            last_sequence: -1,
            last_command_us: 0,
            motion_start_us: 0,
            started_sequence: -1,
        }
    }

    /// Queues a command received at `now_us` to start `delay_s` later (never before an earlier one).
    pub fn command(&mut self, now_us: i64, sequence: i32, cmd: GripperCommand, delay_s: f64) {
        let mut start_us = now_us + (delay_s * 1e6).round() as i64;
        if let Some(last) = self.pending.back() {
            start_us = start_us.max(last.start_us);
        }
        self.pending.push_back(Pending {
            start_us,
            sequence,
            cmd,
        });
        self.last_sequence = sequence;
        self.last_command_us = now_us;
    }

    /// Starts due commands, then moves the fingers for `dt_s`. `stop_at` is the width an object
    /// between the closing fingers blocks them at (None: nothing in the way).
    pub fn step(&mut self, now_us: i64, dt_s: f64, stop_at: Option<f64>) {
        while self.pending.front().is_some_and(|p| p.start_us <= now_us) {
            let p = self.pending.pop_front().expect("front exists");
            self.started_sequence = p.sequence;
            self.start(now_us, p.cmd);
        }
        let before = self.width;
        if self.active.is_some() {
            let step = self.speed * dt_s;
            let mut w = if self.target > self.width {
                (self.width + step).min(self.target)
            } else {
                (self.width - step).max(self.target)
            };
            self.blocked = false;
            if let Some(block) = stop_at {
                if w < block && self.width >= block - 1e-9 {
                    w = block.min(self.width);
                    self.blocked = true;
                }
            }
            self.width = w.clamp(0.0, self.spec.max_width);
        }
        self.moving = (self.width - before).abs() > 1e-12;
    }

    fn start(&mut self, now_us: i64, cmd: GripperCommand) {
        let max = self.spec.max_width;
        let speed = if cmd.speed.is_finite() {
            cmd.speed.clamp(0.0, self.spec.max_speed)
        } else {
            0.0
        };
        let width = if cmd.width.is_finite() {
            cmd.width.clamp(0.0, max)
        } else {
            self.width
        };
        self.motion_start_us = now_us;
        match cmd.action {
            GripperAction::Move | GripperAction::Grasp => {
                self.target = width;
                self.speed = speed;
            }
            GripperAction::Homing => {
                self.target = max;
                self.speed = self.spec.max_speed;
            }
            GripperAction::Stop => {
                self.target = self.width;
                self.speed = 0.0;
            }
        }
        self.active = Some(cmd);
    }

    /// The fingers are pressing on something with a grasp command.
    pub fn holding_force(&self) -> Option<f64> {
        match self.active {
            Some(c) if c.action == GripperAction::Grasp && self.blocked => {
                Some(if c.force.is_finite() {
                    c.force.clamp(0.0, 140.0)
                } else {
                    0.0
                })
            }
            _ => None,
        }
    }

    /// The fingers are closing (the active command's target is narrower than the width).
    pub fn closing(&self) -> bool {
        self.active.is_some() && self.target < self.width - 1e-12
    }

    pub fn opening(&self) -> bool {
        self.active.is_some() && self.target > self.width + 1e-12
    }

    pub fn status(&self, is_grasped: bool) -> GripperStatus {
        let done = (self.width - self.target).abs() < 1e-9 || self.blocked;
        GripperStatus {
            width: self.width,
            max_width: self.spec.max_width,
            is_grasped,
            busy: !self.pending.is_empty() || (self.active.is_some() && !done),
            moving: self.moving,
            last_sequence: self.last_sequence,
            last_command_utime: self.last_command_us,
            // The start belongs to the last received command only once that one has started;
            // a receiver pairs the two to measure the delay.
            motion_start_utime: if self.started_sequence == self.last_sequence {
                self.motion_start_us
            } else {
                0
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(hand: &mut Hand, from_us: i64, to_us: i64) {
        for t in (from_us..=to_us).step_by(1000) {
            hand.step(t, 0.001, None);
        }
    }

    #[test]
    fn motion_start_is_reported_for_the_last_received_command_only() {
        let mut hand = Hand::new(&HandSpec::default());
        hand.command(0, 1, GripperCommand::grasp(0.0, 0.1, 5.0), 0.5);
        run(&mut hand, 0, 400_000);
        assert_eq!(
            hand.status(false).motion_start_utime,
            0,
            "still in its delay"
        );
        run(&mut hand, 401_000, 600_000);
        let s = hand.status(false);
        assert_eq!((s.last_sequence, s.motion_start_utime), (1, 500_000));
        // A new command: the old start is not its start.
        hand.command(700_000, 2, GripperCommand::move_to(0.08, 0.1), 0.8);
        run(&mut hand, 700_000, 1_400_000);
        let s = hand.status(false);
        assert_eq!((s.last_sequence, s.motion_start_utime), (2, 0));
        run(&mut hand, 1_401_000, 1_600_000);
        assert_eq!(hand.status(false).motion_start_utime, 1_500_000);
    }
}
