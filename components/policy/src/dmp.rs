//! The DMP baseline of the paper's Sec. V-B (Kastritsi et al. 2018, reconstructed from its text;
//! a reconstruction of Kastritsi et al. 2018, see docs/POLICY.md): per axis τż = α_z(β_z(g − y) − z) + f(s)(g − y₀), τẏ = z,
//! τṡ = −α_s s, f = Σψᵢwᵢs/Σψᵢ, with the temporal coupling τ̇ = −γ_τ (p − p_d)ᵀṗ_d saturated
//! to [τ_min, τ_max]. Driven by the same correction input as MUDS: the attractor is p_d + ε,
//! ε = bound·u (dead-zone), and the robot's lag behind or ahead of p_d adapts τ.

use crate::demo::Demonstration;
use crate::error::{Result, invalid};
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
        let n = demo.len();
        if n < 3 || cfg.basis < 2 {
            return Err(invalid(
                "a DMP needs at least three samples and two basis functions",
            ));
        }
        let dt = 1.0 / demo.rate_hz;
        let tau0 = dt * (n - 1) as f64;
        let p: Vec<DVec3> = demo.samples.iter().map(|s| s.position).collect();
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

    pub fn tau(&self) -> f64 {
        self.tau
    }
    pub fn nominal_tau(&self) -> f64 {
        self.tau0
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
