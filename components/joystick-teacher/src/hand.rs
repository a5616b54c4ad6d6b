//! The demonstrating hand in the simulator, driven from the pad: while the attractor records,
//! the stick moves a target the simulated hand pulls the end effector toward (SIM_HAND), as a
//! person's hand guides the compliant robot on the real one. The same corrections that steer
//! an execution (u ∈ [−1, 1]³, only while the dead-man is held) steer the demonstration.
//!
//! Pure: the phase, the end effector's position and the teleop out, a SIM_HAND out.

use serde::{Deserialize, Serialize};

/// `[sim_hand]` in the teacher's config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HandConfig {
    /// Drive SIM_HAND while recording. Only the simulator listens; `fluentpick up` turns it
    /// on when the shim runs the simulator.
    pub enabled: bool,
    /// Hand speed at full stick, m/s: a comfortable kinesthetic demonstration (the paper's
    /// demonstrations took 10–20 s for about half a metre).
    pub speed_m_s: f64,
    /// How far the hand's target may lead the end effector, m: where the arm is held (a
    /// table, the object), the target waits instead of running away.
    pub max_lead_m: f64,
    /// The spring the hand pulls with (N/m) and the most it pushes (N): a firm human grip.
    pub stiffness: f64,
    pub max_force: f64,
    /// Channels: the hand's, and the state it reads the end effector from.
    pub channel: String,
    pub franka_state: String,
}

impl Default for HandConfig {
    fn default() -> Self {
        use fluentpick_msgs::channels as ch;
        HandConfig {
            enabled: false,
            speed_m_s: 0.1,
            max_lead_m: 0.03,
            stiffness: 400.0,
            max_force: 30.0,
            channel: ch::SIM_HAND.default_name(),
            franka_state: ch::FRANKA_STATE.default_name(),
        }
    }
}

impl HandConfig {
    /// The first key whose value is out of range, with why.
    pub fn invalid(&self) -> Option<(&'static str, String)> {
        for (key, v, hi) in [
            ("sim_hand.speed_m_s", self.speed_m_s, 1.0),
            ("sim_hand.max_lead_m", self.max_lead_m, 0.2),
            ("sim_hand.stiffness", self.stiffness, 5000.0),
            ("sim_hand.max_force", self.max_force, 150.0),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= hi) {
                return Some((key, format!("{v} must be in (0, {hi}]")));
            }
        }
        for (key, v) in [
            ("sim_hand.channel", &self.channel),
            ("sim_hand.franka_state", &self.franka_state),
        ] {
            if v.is_empty() || v.len() > 63 {
                return Some((key, format!("channel name {v:?} must be 1..=63 bytes")));
            }
        }
        None
    }
}

/// What the hand publishes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandCommand {
    pub active: bool,
    pub target: [f64; 3],
    pub stiffness: f64,
    pub max_force: f64,
}

/// The hand between steps.
#[derive(Debug, Clone)]
pub struct HandDriver {
    cfg: HandConfig,
    target: Option<[f64; 3]>,
    last_us: Option<i64>,
}

impl HandDriver {
    pub fn new(cfg: HandConfig) -> Self {
        HandDriver {
            cfg,
            target: None,
            last_us: None,
        }
    }

    /// One step: `recording` from MUDS_STATUS, `ee` from FRANKA_STATE (None before the first),
    /// `u` the teleop's correction. Holding while recording; one "let go" when it ends.
    pub fn step(
        &mut self,
        now_us: i64,
        recording: bool,
        ee: Option<[f64; 3]>,
        u: [f64; 3],
    ) -> Option<HandCommand> {
        let dt = self
            .last_us
            .map_or(0.0, |l| ((now_us - l) as f64 * 1e-6).clamp(0.0, 0.1));
        self.last_us = Some(now_us);
        let command = |active, target| HandCommand {
            active,
            target,
            stiffness: self.cfg.stiffness,
            max_force: self.cfg.max_force,
        };
        if !recording {
            // Let go once, then stay silent.
            return self.target.take().map(|t| command(false, t));
        }
        let ee = ee.filter(|p| p.iter().all(|x| x.is_finite()))?;
        let mut target = self.target.unwrap_or(ee);
        for i in 0..3 {
            let ui = if u[i].is_finite() {
                u[i].clamp(-1.0, 1.0)
            } else {
                0.0
            };
            target[i] += ui * self.cfg.speed_m_s * dt;
        }
        // Keep the target within reach of the end effector.
        let d: Vec<f64> = (0..3).map(|i| target[i] - ee[i]).collect();
        let lead = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        if lead > self.cfg.max_lead_m {
            let k = self.cfg.max_lead_m / lead;
            for i in 0..3 {
                target[i] = ee[i] + d[i] * k;
            }
        }
        self.target = Some(target);
        Some(command(true, target))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn driver() -> HandDriver {
        HandDriver::new(HandConfig {
            enabled: true,
            ..HandConfig::default()
        })
    }

    #[test]
    fn moves_at_the_configured_speed_while_recording_and_lets_go_once() {
        let mut h = driver();
        assert_eq!(
            h.step(0, false, Some([0.4, 0.0, 0.3]), [1.0, 0.0, 0.0]),
            None
        );
        let first = h.step(0, true, Some([0.4, 0.0, 0.3]), [0.0; 3]).unwrap();
        assert!(first.active);
        assert_eq!(
            first.target,
            [0.4, 0.0, 0.3],
            "starts where the hand holds the arm"
        );
        // 0.2 s at full stick along +y, the arm following: 2 cm at 0.1 m/s.
        let mut ee = [0.4, 0.0, 0.3];
        let mut last = first;
        for i in 1..=20 {
            last = h.step(i * 10_000, true, Some(ee), [0.0, 1.0, 0.0]).unwrap();
            ee = last.target;
        }
        assert!((last.target[1] - 0.02).abs() < 1e-12, "{:?}", last.target);
        let gone = h.step(210_000, false, Some(ee), [0.0, 1.0, 0.0]).unwrap();
        assert!(!gone.active);
        assert_eq!(h.step(220_000, false, Some(ee), [0.0; 3]), None);
    }

    #[test]
    fn waits_for_an_arm_that_is_held_back() {
        let mut h = driver();
        h.step(0, true, Some([0.4, 0.0, 0.3]), [0.0; 3]);
        let mut last = None;
        for i in 1..=200 {
            // The arm does not move (it is pressed on the table).
            last = h.step(i * 10_000, true, Some([0.4, 0.0, 0.3]), [0.0, 0.0, -1.0]);
        }
        let t = last.unwrap().target;
        assert!((t[2] - (0.3 - 0.03)).abs() < 1e-12, "{t:?}");
    }

    #[test]
    fn ignores_non_finite_input() {
        let mut h = driver();
        assert_eq!(h.step(0, true, Some([f64::NAN, 0.0, 0.0]), [0.0; 3]), None);
        h.step(0, true, Some([0.4, 0.0, 0.3]), [0.0; 3]);
        let c = h
            .step(10_000, true, Some([0.4, 0.0, 0.3]), [f64::NAN, 1.0, 0.0])
            .unwrap();
        assert_eq!(c.target[0], 0.4);
        assert!(c.target.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn refuses_values_out_of_range() {
        let bad = HandConfig {
            speed_m_s: 0.0,
            ..HandConfig::default()
        };
        assert_eq!(bad.invalid().unwrap().0, "sim_hand.speed_m_s");
        assert!(HandConfig::default().invalid().is_none());
    }
}
