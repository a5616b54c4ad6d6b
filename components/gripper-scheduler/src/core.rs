//! The pure scheduler: desired width in, Franka Hand commands out. Time is injected (µs).

use crate::config::Config;
use crate::stats::RunningStats;
use std::collections::VecDeque;

const US_PER_S: f64 = 1e6;
/// Commands kept waiting for their motion start; older ones are superseded anyway.
const PENDING_CAP: usize = 8;

/// The desired width, as the attractor publishes it on GRIPPER_TARGET.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub utime: i64,
    pub active: bool,
    pub width: f64,
    pub confidence: f64,
    /// Distance along the path to where the taught width closes; negative: unknown.
    pub closing_distance: f64,
    pub speed: f64,
}

/// The hand's state, as the shim publishes it on FRANKA_GRIPPER_STATE.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HandState {
    pub utime: i64,
    pub width: f64,
    pub is_grasped: bool,
    pub busy: bool,
    pub moving: bool,
    pub last_sequence: i32,
    pub last_command_utime: i64,
    pub motion_start_utime: i64,
}

/// What arrived since the last step; `None`: nothing new.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Inputs {
    pub target: Option<Target>,
    pub hand: Option<HandState>,
    /// End-effector speed (m/s) from FRANKA_STATE.
    pub ee_speed: Option<f64>,
}

/// Franka Hand action, with the gripper_command_t codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Move = 0,
    Grasp = 1,
}

/// Why a command was sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    /// The desired width crossed the hysteresis band.
    Threshold,
    /// Close sent early by the estimated delay.
    Anticipated,
    /// An early close the policy did not confirm in time: reopened.
    Withdrawn,
}

/// One command for FRANKA_GRIPPER_COMMAND.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub utime: i64,
    pub sequence: i32,
    pub action: Action,
    pub width: f64,
    pub speed: f64,
    pub force: f64,
    pub epsilon_inner: f64,
    pub epsilon_outer: f64,
    pub reason: Reason,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Grip {
    Open,
    Closed,
}

/// The measured command-to-motion delays so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayEstimate {
    /// Grasp commands, seconds.
    pub close: RunningStats,
    /// Move (open) commands, seconds.
    pub open: RunningStats,
    /// Measurements outside [0, max_plausible_s].
    pub rejected: u64,
    /// The lead the anticipation would use now, seconds.
    pub lead_s: f64,
}

#[derive(Debug, Clone, Copy)]
struct Sent {
    sequence: i32,
    utime: i64,
    action: Action,
}

/// The gripper scheduler core.
#[derive(Debug, Clone)]
pub struct GripperScheduler {
    cfg: Config,
    commanded: Option<Grip>,
    next_sequence: i32,
    pending: VecDeque<Sent>,
    close_delay: RunningStats,
    open_delay: RunningStats,
    rejected: u64,
    target: Option<(Target, i64)>,
    ee_speed: Option<(f64, i64)>,
    hand: Option<HandState>,
    /// When an early close was sent and not yet confirmed by the target width.
    anticipated_at: Option<i64>,
    /// Anticipation may fire only after the closing point was seen farther than the lead.
    armed: bool,
    /// The last command sent, when it was (last) sent and how often it was sent again.
    last_sent: Option<(Command, i64, u32)>,
    resends: u64,
}

impl GripperScheduler {
    pub fn new(cfg: Config) -> Self {
        Self {
            cfg,
            commanded: None,
            next_sequence: 1,
            pending: VecDeque::new(),
            close_delay: RunningStats::default(),
            open_delay: RunningStats::default(),
            rejected: 0,
            target: None,
            ee_speed: None,
            hand: None,
            anticipated_at: None,
            armed: true,
            last_sent: None,
            resends: 0,
        }
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }

    pub fn delay_estimate(&self) -> DelayEstimate {
        DelayEstimate {
            close: self.close_delay,
            open: self.open_delay,
            rejected: self.rejected,
            lead_s: self.lead_s(),
        }
    }

    /// The anticipation lead: measured close delay (mean + margin·σ) once enough samples exist.
    pub fn lead_s(&self) -> f64 {
        let d = &self.cfg.delay;
        match self.close_delay.mean() {
            Some(mean) if self.close_delay.count() >= u64::from(d.min_samples.max(1)) => {
                mean + self.cfg.anticipation.sigma_margin
                    * self.close_delay.std_dev().unwrap_or(0.0)
            }
            _ => d.prior_s,
        }
    }

    /// Feed what arrived; returns the command to send, if any (at most one per step).
    pub fn step(&mut self, now_us: i64, inputs: &Inputs) -> Option<Command> {
        if let Some(hand) = inputs.hand {
            self.observe_hand(hand);
        }
        if let Some(t) = inputs.target {
            self.target = Some((t, now_us));
        }
        if let Some(v) = inputs.ee_speed.filter(|v| v.is_finite()) {
            self.ee_speed = Some((v.abs(), now_us));
        }
        let Some((desired, reason)) = self.desired(now_us) else {
            return self.resend(now_us);
        };
        if Some(desired) == self.commanded {
            return self.resend(now_us);
        }
        // Before the hand has reported, an open request may well be for an already open hand.
        if self.commanded.is_none() && self.hand.is_none() && desired == Grip::Open {
            return None;
        }
        Some(self.emit(now_us, desired, reason))
    }

    /// The last command again (same sequence), if the hand reported `resend_after_s` after it
    /// was sent and still does not know it. (Without reports from the hand, nothing is known to
    /// be lost, and nothing is sent again.)
    fn resend(&mut self, now_us: i64) -> Option<Command> {
        let (cmd, at, n) = self.last_sent.as_mut()?;
        let after_us = (self.cfg.resend_after_s * US_PER_S) as i64;
        let lost = self
            .hand
            .is_some_and(|h| h.last_sequence != cmd.sequence && h.utime >= *at + after_us);
        if !lost || *n >= self.cfg.max_resends {
            return None;
        }
        *at = now_us;
        *n += 1;
        cmd.utime = now_us;
        let cmd = *cmd;
        self.resends += 1;
        // The delay is measured from the copy that got through, most likely this one.
        if let Some(p) = self.pending.iter_mut().find(|p| p.sequence == cmd.sequence) {
            p.utime = now_us;
        }
        tracing::debug!(
            sequence = cmd.sequence,
            resends = self.resends,
            "gripper command sent again"
        );
        Some(cmd)
    }

    /// Commands sent again because the hand did not report taking them.
    pub fn resends(&self) -> u64 {
        self.resends
    }

    fn observe_hand(&mut self, hand: HandState) {
        if self.hand.is_none() && self.next_sequence == 1 {
            let cfg = &self.cfg;
            self.commanded = if hand.is_grasped || hand.width < cfg.close_below_m {
                Some(Grip::Closed)
            } else if hand.width > cfg.open_above_m {
                Some(Grip::Open)
            } else {
                None
            };
        }
        self.hand = Some(hand);
        if hand.motion_start_utime <= 0 {
            return;
        }
        let Some(idx) = self
            .pending
            .iter()
            .position(|s| s.sequence == hand.last_sequence)
        else {
            return;
        };
        let sent = self.pending[idx];
        // This one is measured, and everything before it was superseded.
        self.pending.drain(..=idx);
        let delay_s = (hand.motion_start_utime - sent.utime) as f64 / US_PER_S;
        if !(0.0..=self.cfg.delay.max_plausible_s).contains(&delay_s) {
            self.rejected += 1;
            tracing::warn!(
                sequence = sent.sequence,
                delay_s,
                rejected = self.rejected,
                "implausible gripper delay measurement dropped"
            );
            return;
        }
        match sent.action {
            Action::Grasp => self.close_delay.push(delay_s),
            Action::Move => self.open_delay.push(delay_s),
        }
        tracing::debug!(
            sequence = sent.sequence,
            delay_s,
            "gripper command-to-motion delay"
        );
    }

    fn desired(&mut self, now_us: i64) -> Option<(Grip, Reason)> {
        let timeout_us = (self.cfg.target_timeout_s * US_PER_S) as i64;
        let (t, seen) = self.target?;
        if !t.active || now_us - seen > timeout_us || !t.width.is_finite() {
            return None;
        }
        let band = if t.width < self.cfg.close_below_m {
            Some(Grip::Closed)
        } else if t.width > self.cfg.open_above_m {
            Some(Grip::Open)
        } else {
            None
        };
        if band == Some(Grip::Closed) {
            self.anticipated_at = None;
            return Some((Grip::Closed, Reason::Threshold));
        }
        if self.cfg.anticipation.enabled {
            if let Some(early) = self.anticipate(now_us, &t) {
                return Some(early);
            }
        }
        band.or(self.commanded).map(|g| (g, Reason::Threshold))
    }

    /// The anticipation decision while the taught width still says open.
    fn anticipate(&mut self, now_us: i64, t: &Target) -> Option<(Grip, Reason)> {
        let a = &self.cfg.anticipation;
        let lead_s = self.lead_s();
        if let Some(at) = self.anticipated_at {
            let grasped = self.hand.is_some_and(|h| h.is_grasped);
            let expired = (now_us - at) as f64 / US_PER_S > lead_s + a.confirm_timeout_s;
            if grasped || !expired {
                return Some((Grip::Closed, Reason::Anticipated));
            }
            self.anticipated_at = None;
            self.armed = false;
            return Some((Grip::Open, Reason::Withdrawn));
        }
        let fresh_us = (a.ee_speed_timeout_s * US_PER_S) as i64;
        let speed = match self.ee_speed {
            Some((v, seen)) if now_us - seen <= fresh_us => v,
            _ => t.speed.abs(),
        };
        if !(t.closing_distance >= 0.0 && speed >= a.min_speed_mps && speed.is_finite()) {
            return None;
        }
        let time_to_close = t.closing_distance / speed;
        if time_to_close > lead_s {
            self.armed = true;
            return None;
        }
        if self.armed && self.commanded != Some(Grip::Closed) {
            self.armed = false;
            self.anticipated_at = Some(now_us);
            tracing::info!(
                time_to_close,
                lead_s,
                "closing early by the estimated gripper delay"
            );
            return Some((Grip::Closed, Reason::Anticipated));
        }
        None
    }

    fn emit(&mut self, now_us: i64, grip: Grip, reason: Reason) -> Command {
        let sequence = self.next_sequence;
        self.next_sequence = self.next_sequence.wrapping_add(1).max(1);
        self.commanded = Some(grip);
        let cmd = match grip {
            Grip::Closed => Command {
                utime: now_us,
                sequence,
                action: Action::Grasp,
                width: self.cfg.grasp.width_m,
                speed: self.cfg.grasp.speed_mps,
                force: self.cfg.grasp.force_n,
                epsilon_inner: self.cfg.grasp.epsilon_inner_m,
                epsilon_outer: self.cfg.grasp.epsilon_outer_m,
                reason,
            },
            Grip::Open => Command {
                utime: now_us,
                sequence,
                action: Action::Move,
                width: self.cfg.open.width_m,
                speed: self.cfg.open.speed_mps,
                force: 0.0,
                epsilon_inner: 0.0,
                epsilon_outer: 0.0,
                reason,
            },
        };
        if self.pending.len() == PENDING_CAP {
            self.pending.pop_front();
        }
        self.pending.push_back(Sent {
            sequence,
            utime: now_us,
            action: cmd.action,
        });
        self.last_sent = Some((cmd, now_us, 0));
        cmd
    }
}

#[cfg(test)]
#[path = "core_tests.rs"]
mod tests;
