//! The DMP baseline of the paper's Sec. V-B (a reconstruction of Kastritsi et al. 2018 from the
//! two papers' text, see docs/POLICY.md): per axis τż = α_z(β_z(g − y) − z) + f(s)(g − y₀),
//! τẏ = z, τṡ = −α_s s, f = Σψᵢwᵢs/Σψᵢ, with the temporal coupling τ̇ = −γ_τ (p − p_d)ᵀṗ_d
//! saturated to [τ_min, τ_max]. Driven by the same correction input as MUDS: the attractor is
//! p_d + ε, ε = bound·u (dead-zone), and the robot's lag behind or ahead of p_d adapts τ.
//! A primitive learned from a corrected round's path takes that path's duration as its nominal
//! τ (the attractor generator's `dmp` style, docs/POLICY.md).

use crate::demo::Demonstration;
use crate::error::{Result, invalid};
use crate::muds::{ConfigRangeError, check_scale_range};
use glam::DVec3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DmpConfig {
    pub basis: usize,
    pub alpha_z: f64,
    pub beta_z: f64,
    pub alpha_s: f64,
    /// temporal coupling gain γ_τ, s per (m·m/s)
    pub gamma_tau: f64,
    /// τ range as multiples of the demonstration's duration
    pub tau_range: (f64, f64),
    pub attractor_bound: f64,
    pub dead_zone: f64,
}

impl Default for DmpConfig {
    fn default() -> Self {
        Self {
            basis: 30,
            alpha_z: 25.0,
            beta_z: 25.0 / 4.0,
            alpha_s: 4.0,
            gamma_tau: 500.0,
            tau_range: (0.2, 3.0),
            attractor_bound: 0.04,
            dead_zone: 0.05,
        }
    }
}

impl DmpConfig {
    /// Every value in a range that can be meant, naming the key (as under `[dmp]`).
    pub fn check(&self) -> std::result::Result<(), ConfigRangeError> {
        let err = |key: &'static str, message: String| Err(ConfigRangeError { key, message });
        if !(2..=500).contains(&self.basis) {
            return err("basis", format!("= {}: must be in [2, 500]", self.basis));
        }
        for (key, v, lo, hi) in [
            ("alpha_z", self.alpha_z, 0.0, 1e3),
            ("beta_z", self.beta_z, 0.0, 1e3),
            ("alpha_s", self.alpha_s, 0.0, 1e2),
            ("attractor_bound", self.attractor_bound, 0.0, 0.5),
        ] {
            if !(v.is_finite() && v > lo && v <= hi) {
                return err(key, format!("= {v}: must be in ({lo}, {hi}]"));
            }
        }
        let g = self.gamma_tau;
        if !(g.is_finite() && (0.0..=1e5).contains(&g)) {
            return err("gamma_tau", format!("= {g}: must be in [0, 100000]"));
        }
        check_scale_range("tau_range", self.tau_range, 100.0)?;
        let d = self.dead_zone;
        if !(d.is_finite() && (0.0..1.0).contains(&d)) {
            return err("dead_zone", format!("= {d}: must be in [0, 1)"));
        }
        Ok(())
    }
}

/// One DMP step's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmpCommand {
    /// commanded attractor p_d + ε
    pub attractor: DVec3,
    pub desired: DVec3,
    pub desired_velocity: DVec3,
    pub tau: f64,
    pub phase: f64,
}

#[derive(Debug, Clone)]
pub struct Dmp {
    cfg: DmpConfig,
    centers: Vec<f64>,
    widths: Vec<f64>,
    weights: [Vec<f64>; 3],
    y0: DVec3,
    goal: DVec3,
    amp: DVec3,
    tau0: f64,
    // state
    y: DVec3,
    z: DVec3,
    s: f64,
    tau: f64,
}

impl Dmp {
    /// Learns the forcing terms from a (resampled) demonstration by locally weighted regression.
    pub fn learn(demo: &Demonstration, cfg: &DmpConfig) -> Result<Self> {
        let p: Vec<DVec3> = demo.samples.iter().map(|s| s.position).collect();
        Self::learn_positions(&p, demo.rate_hz, cfg)
    }

    /// Learns from positions sampled at `rate_hz`, the first at the start of the motion.
    pub fn learn_positions(p: &[DVec3], rate_hz: f64, cfg: &DmpConfig) -> Result<Self> {
        cfg.check()
            .map_err(|e| invalid(format!("DMP `{}` {}", e.key, e.message)))?;
        let n = p.len();
        if n < 3 {
            return Err(invalid("a DMP needs at least three samples"));
        }
        if !(rate_hz.is_finite() && rate_hz > 0.0) || p.iter().any(|x| !x.is_finite()) {
            return Err(invalid("a DMP needs finite positions at a positive rate"));
        }
        let dt = 1.0 / rate_hz;
        let tau0 = dt * (n - 1) as f64;
        let vel = |k: usize| {
            if k == 0 || k == n - 1 {
                DVec3::ZERO
            } else {
                (p[k + 1] - p[k - 1]) / (2.0 * dt)
            }
        };
        let v: Vec<DVec3> = (0..n).map(vel).collect();
        let a: Vec<DVec3> = (0..n)
            .map(|k| {
                if k == 0 || k == n - 1 {
                    DVec3::ZERO
                } else {
                    (v[k + 1] - v[k - 1]) / (2.0 * dt)
                }
            })
            .collect();
        let (y0, goal) = (p[0], p[n - 1]);
        // Amplitude g − y₀, or 1 on an axis that barely moves (avoids dividing by ~0).
        let amp = (goal - y0)
            .to_array()
            .map(|d| if d.abs() < 1e-3 { 1.0 } else { d });
        let amp = DVec3::from_array(amp);
        let centers: Vec<f64> = (0..cfg.basis)
            .map(|i| (-cfg.alpha_s * i as f64 / (cfg.basis - 1) as f64).exp())
            .collect();
        let widths: Vec<f64> = (0..cfg.basis)
            .map(|i| {
                let next = if i + 1 < cfg.basis {
                    centers[i + 1]
                } else {
                    centers[i] * 0.5
                };
                1.0 / (centers[i] - next).powi(2).max(1e-12)
            })
            .collect();
        let mut weights: [Vec<f64>; 3] = Default::default();
        for (ax, w) in weights.iter_mut().enumerate() {
            *w = (0..cfg.basis)
                .map(|i| {
                    let (mut num, mut den) = (0.0, 0.0);
                    for k in 0..n {
                        let s = (-cfg.alpha_s * k as f64 * dt / tau0).exp();
                        let ft = (tau0 * tau0 * a[k][ax]
                            - cfg.alpha_z * (cfg.beta_z * (goal[ax] - p[k][ax]) - tau0 * v[k][ax]))
                            / amp[ax];
                        let psi = (-widths[i] * (s - centers[i]).powi(2)).exp();
                        num += psi * s * ft;
                        den += psi * s * s;
                    }
                    if den > 1e-12 { num / den } else { 0.0 }
                })
                .collect();
        }
        Ok(Self {
            cfg: cfg.clone(),
            centers,
            widths,
            weights,
            y0,
            goal,
            amp,
            tau0,
            y: y0,
            z: DVec3::ZERO,
            s: 1.0,
            tau: tau0,
        })
    }

    /// Back to the start of the motion.
    pub fn reset(&mut self) {
        self.y = self.y0;
        self.z = DVec3::ZERO;
        self.s = 1.0;
        self.tau = self.tau0;
    }

    /// The motion starts over (phase 1, nominal τ) from where the robot is, moving at
    /// `velocity`: p_d starts at the robot, so the first command does not jump.
    pub fn start_at(&mut self, position: DVec3, velocity: DVec3) {
        self.reset();
        if position.is_finite() {
            self.y = position;
        }
        if velocity.is_finite() {
            self.z = velocity * self.tau;
        }
    }

    pub fn tau(&self) -> f64 {
        self.tau
    }
    pub fn nominal_tau(&self) -> f64 {
        self.tau0
    }
    /// Where the motion ends (the last learned sample).
    pub fn goal(&self) -> DVec3 {
        self.goal
    }
    pub fn config(&self) -> &DmpConfig {
        &self.cfg
    }

    fn forcing(&self, ax: usize) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..self.centers.len() {
            let psi = (-self.widths[i] * (self.s - self.centers[i]).powi(2)).exp();
            num += psi * self.weights[ax][i];
            den += psi;
        }
        if den > 1e-300 {
            num / den * self.s
        } else {
            0.0
        }
    }

    /// Advances by `dt` seconds given the measured position and the correction stick u ∈ [−1,1]³.
    pub fn step(&mut self, dt: f64, measured: DVec3, u: DVec3) -> DmpCommand {
        let c = &self.cfg;
        let v_d = self.z / self.tau;
        // Temporal coupling: error along the desired velocity speeds the phase up (τ shrinks).
        if measured.is_finite() && dt.is_finite() && dt > 0.0 {
            let tau_dot = -c.gamma_tau * (measured - self.y).dot(v_d);
            self.tau = (self.tau + tau_dot * dt)
                .clamp(c.tau_range.0 * self.tau0, c.tau_range.1 * self.tau0);
            let mut zdot = DVec3::ZERO;
            for ax in 0..3 {
                zdot[ax] = (c.alpha_z * (c.beta_z * (self.goal[ax] - self.y[ax]) - self.z[ax])
                    + self.forcing(ax) * self.amp[ax])
                    / self.tau;
            }
            self.y += self.z / self.tau * dt;
            self.z += zdot * dt;
            self.s += -c.alpha_s * self.s / self.tau * dt;
        }
        let u = if u.is_finite() {
            u.clamp(DVec3::splat(-1.0), DVec3::splat(1.0))
        } else {
            DVec3::ZERO
        };
        let eps = DVec3::from_array(u.to_array().map(|v| {
            if v.abs() < c.dead_zone {
                0.0
            } else {
                c.attractor_bound * v
            }
        }));
        DmpCommand {
            attractor: self.y + eps,
            desired: self.y,
            desired_velocity: self.z / self.tau,
            tau: self.tau,
            phase: self.s,
        }
    }
}
