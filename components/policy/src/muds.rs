//! The MUDS policy: x_des = x + γ(x)Δx(x) − α∇σ²(x), minimum-uncertainty inference of the
//! gripper width and orientation, the force-to-impedance rule, arrest on uncertainty, and the
//! interactive corrections.
//!
//! All GPs of a policy share one input set and one kernel (fitted on Δx), so they are one
//! multi-output [`Gp`] with the columns below: a single kernel vector and one forward
//! substitution per control step serve every output.

use crate::demo::Demonstration;
use crate::error::{Result, invalid};
use crate::fit::{FitOptions, fit};
use crate::gp::{Gp, GpWorkspace};
use crate::kernel::{Bounds, Hyper};
use crate::orientation;
use glam::{DQuat, DVec3};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Output columns of the policy's GP.
pub mod col {
    pub const DX: usize = 0; // 0..3: attractor distance Δx
    pub const GAMMA: usize = 3; // γ − 1 (γ = 1 + this GP)
    pub const WIDTH: usize = 4; // gripper width
    pub const SIN: usize = 5; // 5..8: sin of the Euler angles
    pub const COS: usize = 8; // 8..11: cos of the Euler angles
    pub const COUNT: usize = 11;
}

/// How γ and the attractor bound act (the paper's V1 and V2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AttractorMode {
    /// V1: Δ = γΔx, held within the bound per axis by raising the stiffness instead.
    GammaBounded,
    /// V2: Δ = Δx (γ is 1 and γ corrections are ignored); the attractor is not clamped.
    AttractorOnly,
}

/// Every parameter of training and control. Defaults are the authors' figures (docs/POLICY.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MudsConfig {
    pub bounds: Bounds,
    /// random restarts of the likelihood fit (after the start at the authors' initial values)
    pub restarts: usize,
    /// Δx label horizon in samples (2 at 10 Hz = 0.2 s)
    pub lookahead: usize,
    /// force threshold of the stabilising term, N
    pub f_max: f64,
    /// translational stiffness (N/m) and its range
    pub stiffness: f64,
    pub stiffness_max: f64,
    /// rotational stiffness, N·m/rad
    pub rotational_stiffness: f64,
    /// per-axis bound of the attractor distance and of the Δx labels, m
    pub attractor_bound: f64,
    pub mode: AttractorMode,
    /// the stabilising term −α∇σ² (off for the ablation)
    pub stabilize: bool,
    /// stiffness ramps to zero when σ²/(σf²+σn²) exceeds this
    pub arrest_threshold: f64,
    /// a correction where (σ²−σn²)/σf² exceeds this inserts a point instead of spreading
    pub insert_threshold: f64,
    /// correction stick dead-zone
    pub dead_zone: f64,
    /// γ change per discrete step, and γ's range
    pub gamma_step: f64,
    pub gamma_range: (f64, f64),
    /// width change per discrete step (m), and the width range
    pub width_step: f64,
    pub width_range: (f64, f64),
    /// largest rotation per command, rad (about 18°)
    pub max_rotation_step: f64,
}

impl Default for MudsConfig {
    fn default() -> Self {
        Self {
            bounds: Bounds::default(),
            restarts: 20,
            lookahead: 2,
            f_max: 10.0,
            stiffness: 600.0,
            stiffness_max: 2000.0,
            rotational_stiffness: 30.0,
            attractor_bound: 0.04,
            mode: AttractorMode::GammaBounded,
            stabilize: true,
            arrest_threshold: 0.99,
            insert_threshold: 0.4,
            dead_zone: 0.05,
            gamma_step: 0.1,
            gamma_range: (0.1, 5.0),
            width_step: 0.01,
            width_range: (0.0, 0.08),
            max_rotation_step: 18f64.to_radians(),
        }
    }
}

pub use crate::fit::MAX_RESTARTS;

/// Upper bounds of the impedance the policy may ask for: the authors' controller clips the
/// stiffness at 4000 N/m and 50 N·m/rad; the attractor stays within the shim's 10 cm envelope.
pub const MAX_STIFFNESS: f64 = 4000.0;
pub const MAX_ROTATIONAL_STIFFNESS: f64 = 50.0;
pub const MAX_ATTRACTOR_BOUND: f64 = 0.1;
/// The stabilising force's threshold, N (the authors use 10, later 20).
pub const MAX_F_MAX: f64 = 100.0;

/// Which setting is out of range, and its range.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigRangeError {
    /// The key as the TOML names it under `[muds]` (`stiffness`, `gamma_range`).
    pub key: &'static str,
    pub message: String,
}

/// A range of scale factors around 1 (γ's, the DMP's τ): `0 < low ≤ 1 ≤ high ≤ max`, finite.
pub(crate) fn check_scale_range(
    key: &'static str,
    (low, high): (f64, f64),
    max: f64,
) -> std::result::Result<(), ConfigRangeError> {
    if low.is_finite() && high.is_finite() && low > 0.0 && low <= 1.0 && (1.0..=max).contains(&high)
    {
        return Ok(());
    }
    Err(ConfigRangeError {
        key,
        message: format!("= [{low}, {high}]: need 0 < low ≤ 1 ≤ high ≤ {max}"),
    })
}

impl MudsConfig {
    /// Every value within its stated range. A policy file carries its configuration, so this is
    /// also what a loaded policy must pass: it cannot ask for what the configuration refuses.
    pub fn validate(&self) -> Result<()> {
        self.check()
            .map_err(|e| invalid(format!("MUDS configuration: `{}` {}", e.key, e.message)))
    }

    /// As [`validate`](Self::validate), naming the key.
    pub fn check(&self) -> std::result::Result<(), ConfigRangeError> {
        let err = |key: &'static str, message: String| Err(ConfigRangeError { key, message });
        // (lo, hi] or [lo, hi], finite.
        let within = |key: &'static str, v: f64, lo: f64, lo_open: bool, hi: f64, unit: &str| {
            let above = if lo_open { v > lo } else { v >= lo };
            if v.is_finite() && above && v <= hi {
                Ok(())
            } else {
                let open = if lo_open { "(" } else { "[" };
                err(key, format!("= {v}: must be in {open}{lo}, {hi}]{unit}"))
            }
        };
        if !self.bounds.is_valid() {
            return err(
                "bounds",
                "hyper-parameter bounds must be 0 < lo ≤ hi, finite".into(),
            );
        }
        if self.restarts > MAX_RESTARTS {
            return err(
                "restarts",
                format!("= {}: at most {MAX_RESTARTS}", self.restarts),
            );
        }
        if !(1..=100).contains(&self.lookahead) {
            return err(
                "lookahead",
                format!("= {}: must be in [1, 100] samples", self.lookahead),
            );
        }
        within("f_max", self.f_max, 0.0, true, MAX_F_MAX, " N")?;
        within(
            "stiffness",
            self.stiffness,
            0.0,
            true,
            MAX_STIFFNESS,
            " N/m",
        )?;
        within(
            "stiffness_max",
            self.stiffness_max,
            self.stiffness,
            false,
            MAX_STIFFNESS,
            " N/m (from `stiffness`)",
        )?;
        within(
            "rotational_stiffness",
            self.rotational_stiffness,
            0.0,
            false,
            MAX_ROTATIONAL_STIFFNESS,
            " N·m/rad",
        )?;
        within(
            "attractor_bound",
            self.attractor_bound,
            0.0,
            true,
            MAX_ATTRACTOR_BOUND,
            " m",
        )?;
        if !(self.arrest_threshold > 0.0 && self.arrest_threshold < 1.0) {
            return err(
                "arrest_threshold",
                format!("= {}: must be in (0, 1)", self.arrest_threshold),
            );
        }
        within(
            "insert_threshold",
            self.insert_threshold,
            0.0,
            false,
            1.0,
            "",
        )?;
        if !(0.0..1.0).contains(&self.dead_zone) {
            return err(
                "dead_zone",
                format!("= {}: must be in [0, 1)", self.dead_zone),
            );
        }
        within("gamma_step", self.gamma_step, 0.0, true, 1.0, "")?;
        check_scale_range("gamma_range", self.gamma_range, 20.0)?;
        within("width_step", self.width_step, 0.0, true, 0.08, " m")?;
        let (w0, w1) = self.width_range;
        if !(w0.is_finite() && w1.is_finite() && 0.0 <= w0 && w0 <= w1 && w1 <= 0.08) {
            return err(
                "width_range",
                format!("= [{w0}, {w1}]: need 0 ≤ low ≤ high ≤ 0.08 m"),
            );
        }
        within(
            "max_rotation_step",
            self.max_rotation_step,
            0.0,
            true,
            std::f64::consts::PI,
            " rad",
        )
    }
}

/// One control step's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MudsCommand {
    /// desired (attractor) position x_des
    pub position: DVec3,
    /// desired orientation (step-limited from the current one)
    pub orientation: DQuat,
    /// translational stiffness per axis, N/m (after the bound rule and arrest)
    pub stiffness: DVec3,
    /// rotational stiffness, N·m/rad (after arrest)
    pub rotational_stiffness: f64,
    pub gripper_width: f64,
    pub gamma: f64,
    /// σ²/(σf²+σn²) ∈ [0,1]
    pub normalized_variance: f64,
    /// stiffness is being ramped down: the policy is outside what it was taught
    pub arrested: bool,
    /// the attractor distance x_des − x
    pub attractor: DVec3,
    /// the stabilising force −α∇σ² (zero when switched off), N
    pub stabilizing_force: DVec3,
    /// training sample used for minimum-uncertainty inference
    pub most_correlated: usize,
}

/// What a correction did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Correction {
    /// input inside the dead-zone, zero step, or not applicable in this mode
    Ignored,
    /// spread onto the existing labels
    Spread,
    /// appended as a new training point (uncertain region)
    Inserted,
}

/// A trained (and possibly corrected) MUDS policy.
#[derive(Debug, Clone)]
pub struct MudsPolicy {
    config: MudsConfig,
    gp: Gp,
    alpha: f64,
    ws: GpWorkspace,
}

impl MudsPolicy {
    /// Trains from one demonstration (see [`MudsPolicy::train_many`]).
    pub fn train(demo: &Demonstration, config: &MudsConfig, seed: u64) -> Result<Self> {
        Self::train_many(std::slice::from_ref(demo), config, seed)
    }

    /// Trains from demonstrations already resampled (and expressed in the policy's frame):
    /// Δx labels x(t+h) − x(t) per demonstration, γ = 1, width and orientation labels; the
    /// kernel is fitted on Δx by bounded maximum likelihood; α is then computed once.
    pub fn train_many(demos: &[Demonstration], config: &MudsConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let mut x = Vec::new();
        let mut y = Vec::new();
        for d in demos {
            for (s, dx) in d.samples.iter().zip(d.delta_labels(config.lookahead)) {
                x.extend_from_slice(&s.position.to_array());
                let b = config.attractor_bound;
                y.extend_from_slice(&dx.clamp(DVec3::splat(-b), DVec3::splat(b)).to_array());
                y.push(0.0);
                y.push(s.gripper_width);
                y.extend_from_slice(&orientation::to_sincos(s.orientation));
            }
        }
        let n = x.len() / 3;
        if n < 2 {
            return Err(invalid("training needs at least two resampled samples"));
        }
        let xm = DMatrix::from_row_slice(n, 3, &x);
        let dxm = DMatrix::from_fn(n, 3, |i, j| y[i * col::COUNT + j]);
        let b = &config.bounds;
        let init = Hyper {
            sigma_f2: 0.01f64.clamp(b.sigma_f2.0, b.sigma_f2.1),
            lengthscales: vec![0.1f64.clamp(b.lengthscale.0, b.lengthscale.1); 3],
            noise: 2.5e-4f64.clamp(b.noise.0, b.noise.1),
        };
        let fitted = fit(
            &xm,
            &dxm,
            &FitOptions {
                bounds: *b,
                restarts: config.restarts,
                seed,
                init,
            },
        )?;
        let gp = Gp::from_rows(x, y, 3, col::COUNT, fitted.hyper)?;
        let mut p = Self {
            config: config.clone(),
            ws: gp.workspace(),
            gp,
            alpha: 0.0,
        };
        p.alpha = p.compute_alpha();
        Ok(p)
    }

    /// Rebuilds a policy from saved parts (see `persist`).
    pub fn from_parts(
        config: MudsConfig,
        hyper: Hyper,
        inputs: Vec<f64>,
        labels: Vec<f64>,
        alpha: f64,
    ) -> Result<Self> {
        config.validate()?;
        if !(alpha.is_finite() && alpha >= 0.0) {
            return Err(invalid("α must be finite and non-negative"));
        }
        let gp = Gp::from_rows(inputs, labels, 3, col::COUNT, hyper)?;
        Ok(Self {
            config,
            ws: gp.workspace(),
            gp,
            alpha,
        })
    }

    /// α = min over training points of F_max / ‖∇σ²(xᵢ + l)‖ (probe shifted one length-scale
    /// per axis), so the stabilising force never exceeds F_max there.
    fn compute_alpha(&mut self) -> f64 {
        let l = self.gp.hyper().lengthscales.clone();
        let mut best = f64::INFINITY;
        for i in 0..self.gp.n() {
            let xi = self.gp.input(i);
            let p = [xi[0] + l[0], xi[1] + l[1], xi[2] + l[2]];
            self.gp.query(&p, &mut self.ws);
            let g = self.ws.grad_variance();
            let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
            if norm > 1e-300 {
                best = best.min(self.config.f_max / norm);
            }
        }
        if best.is_finite() { best } else { 0.0 }
    }

    pub fn config(&self) -> &MudsConfig {
        &self.config
    }
    /// The stabilisation gain α (force per unit of ∇σ²).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    pub fn gp(&self) -> &Gp {
        &self.gp
    }
    pub fn hyper(&self) -> &Hyper {
        self.gp.hyper()
    }
    pub fn points(&self) -> usize {
        self.gp.n()
    }
    /// Switches the stabilising term (for the ablation) without retraining.
    pub fn set_stabilize(&mut self, on: bool) {
        self.config.stabilize = on;
    }
    pub fn set_mode(&mut self, mode: AttractorMode) {
        self.config.mode = mode;
    }

    /// One control step at the current pose. Allocation-free.
    pub fn query(&mut self, position: DVec3, orientation: DQuat) -> MudsCommand {
        let c = &self.config;
        let p = position.to_array();
        let s = self.gp.query(&p, &mut self.ws);
        let m = self.ws.mean();
        let dx = DVec3::new(m[col::DX], m[col::DX + 1], m[col::DX + 2]);
        let gamma = match c.mode {
            AttractorMode::GammaBounded => {
                (1.0 + m[col::GAMMA]).clamp(c.gamma_range.0, c.gamma_range.1)
            }
            AttractorMode::AttractorOnly => 1.0,
        };
        let g = self.ws.grad_variance();
        // Capped at F_max everywhere, as the paper states it ("never higher than a set
        // threshold"): α's probes alone let it reach 2.6 F_max a few cm beside the data, more
        // than the largest correction (K·bound) can oppose, so no stick could reshape there.
        let force = if c.stabilize {
            (-self.alpha * DVec3::new(g[0], g[1], g[2])).clamp_length_max(c.f_max)
        } else {
            DVec3::ZERO
        };
        // Force-to-impedance: the spring force K·Δ + f_s; beyond the bound, hold Δ at the
        // bound and raise the stiffness to deliver the same force (both signs).
        let want = c.stiffness * gamma * dx + force;
        let mut attractor = DVec3::ZERO;
        let mut stiffness = DVec3::ZERO;
        for a in 0..3 {
            let f = want[a];
            let (d, k) = if c.mode == AttractorMode::GammaBounded
                && f.abs() > c.stiffness * c.attractor_bound
            {
                (
                    c.attractor_bound.copysign(f),
                    (f.abs() / c.attractor_bound).min(c.stiffness_max),
                )
            } else {
                (f / c.stiffness, c.stiffness)
            };
            attractor[a] = d;
            stiffness[a] = k;
        }
        // Arrest: beyond the threshold ramp all stiffness linearly to zero at σ² = max.
        let r = s.normalized_variance;
        let arrested = r > c.arrest_threshold;
        let scale = if arrested {
            ((1.0 - r) / (1.0 - c.arrest_threshold)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        // Minimum-uncertainty inference at the most correlated sample: its width label (as the
        // authors' code; the GP's smoothing towards its zero prior would shade the open width
        // towards closed where the data ends, at the start of the motion) and its orientation.
        let j = s.most_correlated;
        let width = self.gp.label(j)[col::WIDTH].clamp(c.width_range.0, c.width_range.1);
        let mut sc = [0.0; 6];
        for (k, v) in sc.iter_mut().enumerate() {
            *v = self.gp.mean_at_sample(j, col::SIN + k);
        }
        let target = orientation::from_sincos(&sc);
        MudsCommand {
            position: position + attractor,
            orientation: orientation::step_limited(orientation, target, c.max_rotation_step),
            stiffness: stiffness * scale,
            rotational_stiffness: c.rotational_stiffness * scale,
            gripper_width: width,
            gamma,
            normalized_variance: r,
            arrested,
            attractor,
            stabilizing_force: force,
            most_correlated: j,
        }
    }

    /// Labels for a point inserted at x: the current predictions (MU for width and orientation).
    fn labels_at(&mut self, p: &[f64; 3]) -> ([f64; col::COUNT], f64) {
        let s = self.gp.query(p, &mut self.ws);
        let mut l = [0.0; col::COUNT];
        l[..col::WIDTH].copy_from_slice(&self.ws.mean()[..col::WIDTH]);
        l[col::WIDTH] = self.gp.label(s.most_correlated)[col::WIDTH];
        for (c, v) in l.iter_mut().enumerate().skip(col::WIDTH + 1) {
            *v = self.gp.mean_at_sample(s.most_correlated, c);
        }
        (l, s.epistemic)
    }

    /// Applies a correction `eps` to the given columns at x: spread where the policy is certain,
    /// inserted as a new point where it is not.
    fn apply(
        &mut self,
        p: [f64; 3],
        cols: &[(usize, f64)],
        clip: (f64, f64),
    ) -> Result<Correction> {
        let (mut labels, epistemic) = self.labels_at(&p);
        if epistemic > self.config.insert_threshold {
            for &(c, e) in cols {
                labels[c] = (labels[c] + e).clamp(clip.0, clip.1);
            }
            self.gp.insert(&p, &labels)?;
            self.ws = self.gp.workspace();
            return Ok(Correction::Inserted);
        }
        for &(c, e) in cols {
            if e != 0.0 {
                self.gp.spread(&p, c, e, clip);
            }
        }
        Ok(Correction::Spread)
    }

    /// Attractor correction u ∈ [−1,1]³ (dead-zone per axis; ε = bound·u).
    pub fn correct_attractor(&mut self, position: DVec3, u: DVec3) -> Result<Correction> {
        if !position.is_finite() || !u.is_finite() {
            return Err(invalid("correction input must be finite"));
        }
        let b = self.config.attractor_bound;
        let dz = self.config.dead_zone;
        let u = u.clamp(DVec3::splat(-1.0), DVec3::splat(1.0));
        let eps: Vec<(usize, f64)> = (0..3)
            .map(|a| (col::DX + a, if u[a].abs() < dz { 0.0 } else { b * u[a] }))
            .collect();
        if eps.iter().all(|e| e.1 == 0.0) {
            return Ok(Correction::Ignored);
        }
        self.apply(position.to_array(), &eps, (-b, b))
    }

    /// γ correction by `step` discrete steps (ignored in attractor-only mode).
    pub fn correct_gamma(&mut self, position: DVec3, step: i8) -> Result<Correction> {
        if !position.is_finite() {
            return Err(invalid("correction position must be finite"));
        }
        if step == 0 || self.config.mode == AttractorMode::AttractorOnly {
            return Ok(Correction::Ignored);
        }
        let (lo, hi) = self.config.gamma_range;
        self.apply(
            position.to_array(),
            &[(col::GAMMA, step as f64 * self.config.gamma_step)],
            (lo - 1.0, hi - 1.0),
        )
    }

    /// Gripper width correction by `step` discrete steps.
    pub fn correct_gripper(&mut self, position: DVec3, step: i8) -> Result<Correction> {
        if !position.is_finite() {
            return Err(invalid("correction position must be finite"));
        }
        if step == 0 {
            return Ok(Correction::Ignored);
        }
        self.apply(
            position.to_array(),
            &[(col::WIDTH, step as f64 * self.config.width_step)],
            self.config.width_range,
        )
    }
}
