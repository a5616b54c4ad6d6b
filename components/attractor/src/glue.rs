//! The one place the generator touches the policy core: a MUDS policy per frame, with what the
//! generator needs beside it (the taught path's ends, the trained copy for "reset"). Its files
//! are `store.rs`'s.

use crate::config::{AttractorConfig, CorrectionStyle};
use crate::frame::FramePose;
use crate::recorder::FrameSegment;
use fluentpick_policy::demo::{DemoSample, Demonstration};
use fluentpick_policy::dmp::{Dmp, DmpConfig};
use fluentpick_policy::muds::{AttractorMode, MudsPolicy, col};
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

pub use fluentpick_policy::PolicyError;

/// One control step of a frame's policy, in that frame's coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Query {
    pub position: DVec3,
    pub orientation: DQuat,
    pub stiffness_translational: [f64; 3],
    pub stiffness_rotational: f64,
    pub gripper_width: f64,
    pub gamma: f64,
    pub normalised_variance: f64,
    pub attractor_norm: f64,
    pub arrested: bool,
}

impl Query {
    /// Keeps the target from passing the plane through `end`, where the taught motion came to
    /// rest, across `heading`, the way the motion came in there: a target beyond the plane is
    /// taken to the end itself, at most `bound` (the attractor's) per axis from the robot at `x`.
    /// γ scales the way to the end, not past it: a target held ahead by the bound at raised
    /// stiffness carries the arm on past the end, and the field there swings it back and forth
    /// instead of letting it settle. Says whether it held the target back.
    pub fn hold_at_end(&mut self, x: DVec3, end: DVec3, heading: DVec3, bound: f64) -> bool {
        let beyond = (self.position - end).dot(heading);
        if beyond.is_nan() || beyond <= 0.0 {
            return false;
        }
        self.position = x + (end - x).clamp(DVec3::splat(-bound), DVec3::splat(bound));
        self.attractor_norm = (self.position - x).length();
        true
    }
}

/// What the generator keeps beside a frame's policy. Saved as `<frame>.meta.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameMeta {
    pub version: u32,
    pub frame: String,
    /// The frame's pose when the demonstration was recorded, in the base frame.
    pub frame_position: [f64; 3],
    pub frame_orientation_wxyz: [f64; 4],
    /// Training points that came from the demonstration (the rest were inserted by corrections),
    /// in time order: the first is where the frame's motion began, the last where it ended.
    pub demo_points: usize,
    /// Seconds since the recording began at the frame's first and last sample.
    pub taught_start_s: f64,
    pub taught_end_s: f64,
    /// Where the whole demonstration began (base frame): "go to start" returns here.
    pub recording_start_position: [f64; 3],
    pub recording_start_orientation_wxyz: [f64; 4],
    /// CRC-32 of the `<frame>.policy.json` saved with this file (version 2 on). The two files
    /// are written one after the other; a save cut off between them leaves a pair from two
    /// saves, which the load refuses instead of pairing a policy with another's frame pose.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_crc32: Option<u32>,
    /// The `dmp` style: the path (frame coordinates, at the demonstration's 10 Hz) the frame's
    /// DMP was last learned from, once a corrected round taught it one; absent, the DMP is the
    /// demonstration's (the policy's first `demo_points` inputs). MUDS styles never write it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dmp_path: Option<Vec<[f64; 3]>>,
}

/// 3: saved with a `policies.set.json`, which a load then requires.
pub(crate) const META_VERSION: u32 = 3;

#[derive(Debug, Clone)]
pub struct FramePolicy {
    pub(crate) meta: FrameMeta,
    pub(crate) policy: MudsPolicy,
    pub(crate) trained: MudsPolicy,
    /// The `dmp` style's primitive, learned from `meta.dmp_path` or the demonstration when first
    /// needed (at training in that style, else at the first execution).
    pub(crate) dmp: Option<Dmp>,
    /// `meta.dmp_path` as trained or loaded: what "reset" returns to.
    pub(crate) trained_dmp_path: Option<Vec<[f64; 3]>>,
}

/// The MUDS mode of a style. The DMP style's MUDS policies give orientation and gripper only;
/// γ is never corrected there, so the mode changes nothing they give.
fn mode(style: CorrectionStyle) -> AttractorMode {
    match style {
        CorrectionStyle::GammaBounded | CorrectionStyle::Dmp => AttractorMode::GammaBounded,
        CorrectionStyle::AttractorOnly => AttractorMode::AttractorOnly,
    }
}

/// The rate of every demonstration the policies are trained on (and of a DMP's path).
fn demo_rate_hz() -> f64 {
    fluentpick_policy::demo::ResampleOptions::default().rate_hz
}

/// A saved DMP path a DMP can be learned from.
pub(crate) fn dmp_path_ok(path: &[[f64; 3]]) -> bool {
    path.len() >= 3 && path.iter().flatten().all(|v| v.is_finite())
}

/// The segment as the policy core trains on it (10 Hz, from the first 5 mm of motion).
fn resampled(seg: &FrameSegment) -> Result<Demonstration, PolicyError> {
    let samples: Vec<DemoSample> = seg
        .samples
        .iter()
        .map(|&(t_s, position, orientation, gripper_width)| DemoSample {
            t_s,
            position,
            orientation,
            gripper_width,
        })
        .collect();
    Demonstration::from_samples(&samples)
}

impl FramePolicy {
    /// How many training points `train` will fit from this segment (0 if it cannot train);
    /// resampling is cheap, so this is known before the fit starts.
    pub fn training_points(seg: &FrameSegment) -> usize {
        resampled(seg).map_or(0, |d| d.len())
    }

    /// `start`: where the whole recording began, in the base frame.
    pub fn train(
        seg: &FrameSegment,
        start: (DVec3, DQuat),
        cfg: &AttractorConfig,
        style: CorrectionStyle,
        seed: u64,
    ) -> Result<Self, PolicyError> {
        let demo = resampled(seg)?;
        let mut muds = cfg.muds.clone();
        muds.mode = mode(style);
        let policy = MudsPolicy::train(&demo, &muds, seed)?;
        let meta = FrameMeta {
            version: META_VERSION,
            frame: seg.frame.clone(),
            frame_position: seg.frame_pose.position.to_array(),
            frame_orientation_wxyz: crate::frame::quat_to_wxyz(seg.frame_pose.orientation),
            demo_points: policy.points(),
            taught_start_s: demo.samples.first().map_or(0.0, |s| s.t_s),
            taught_end_s: demo.samples.last().map_or(0.0, |s| s.t_s),
            recording_start_position: start.0.to_array(),
            recording_start_orientation_wxyz: crate::frame::quat_to_wxyz(start.1),
            policy_crc32: None,
            dmp_path: None,
        };
        let mut p = Self {
            meta,
            trained: policy.clone(),
            policy,
            dmp: None,
            trained_dmp_path: None,
        };
        // The DMP style learns its primitive from the same demonstration, as the policy.
        if style == CorrectionStyle::Dmp {
            p.dmp_mut(&cfg.dmp)?;
        }
        Ok(p)
    }

    /// The path the frame's DMP is (or will be) learned from, at [`Self::dmp_rate_hz`]: the one
    /// corrected rounds taught it, or the demonstration.
    pub fn dmp_path(&self) -> Vec<DVec3> {
        match &self.meta.dmp_path {
            Some(p) => p.iter().map(|&x| DVec3::from_array(x)).collect(),
            None => (0..self.meta.demo_points.min(self.policy.points()))
                .map(|i| self.demo_point(i))
                .collect(),
        }
    }

    pub fn dmp_rate_hz(&self) -> f64 {
        demo_rate_hz()
    }

    /// The frame's DMP, learned first from [`Self::dmp_path`] if it has none yet.
    pub fn dmp_mut(&mut self, cfg: &DmpConfig) -> Result<&mut Dmp, PolicyError> {
        if self.dmp.is_none() {
            self.dmp = Some(Dmp::learn_positions(&self.dmp_path(), demo_rate_hz(), cfg)?);
        }
        Ok(self.dmp.as_mut().expect("learned above"))
    }

    /// The frame's DMP, if it has learned one.
    pub fn dmp(&self) -> Option<&Dmp> {
        self.dmp.as_ref()
    }

    /// Teaches the frame's DMP a new path `(seconds, frame coordinates)`, the corrected path of
    /// a round: resampled as a demonstration is, its duration the new nominal τ. On an error
    /// (too short a path) the DMP stays as it was.
    pub fn learn_dmp_path(
        &mut self,
        path: &[(f64, DVec3)],
        cfg: &DmpConfig,
    ) -> Result<(), PolicyError> {
        let samples: Vec<DemoSample> = path
            .iter()
            .map(|&(t_s, position)| DemoSample {
                t_s,
                position,
                orientation: DQuat::IDENTITY,
                gripper_width: 0.0,
            })
            .collect();
        let demo = Demonstration::from_samples(&samples)?;
        let mut points: Vec<DVec3> = demo.samples.iter().map(|s| s.position).collect();
        // The resampling stops at the last whole period: the path's end is its goal.
        if let Some(&(_, end)) = path.last() {
            if points.last() != Some(&end) {
                points.push(end);
            }
        }
        self.dmp = Some(Dmp::learn_positions(&points, demo.rate_hz, cfg)?);
        self.meta.dmp_path = Some(points.iter().map(|p| p.to_array()).collect());
        Ok(())
    }

    pub fn frame(&self) -> &str {
        &self.meta.frame
    }

    /// The frame's pose (base frame) when the demonstration was recorded.
    pub fn frame_pose(&self) -> FramePose {
        FramePose::from_lcm(self.meta.frame_position, self.meta.frame_orientation_wxyz)
            .unwrap_or_default()
    }

    pub fn points(&self) -> usize {
        self.policy.points()
    }

    pub fn alpha(&self) -> f64 {
        self.policy.alpha()
    }

    pub fn policy(&self) -> &MudsPolicy {
        &self.policy
    }

    pub fn taught_start_time(&self) -> f64 {
        self.meta.taught_start_s
    }

    pub fn taught_end_time(&self) -> f64 {
        self.meta.taught_end_s
    }

    fn demo_point(&self, i: usize) -> DVec3 {
        let x = self.policy.gp().input(i);
        DVec3::new(x[0], x[1], x[2])
    }

    /// Where the frame's taught motion ended, in frame coordinates.
    pub fn taught_end_local(&self) -> DVec3 {
        self.demo_point(self.meta.demo_points.saturating_sub(1))
    }

    /// The way the frame's taught motion came in to its end (a unit vector, frame coordinates),
    /// over its last `over` metres; none if it never moved that far.
    pub fn taught_end_heading(&self, over: f64) -> Option<DVec3> {
        let end = self.taught_end_local();
        (0..self.meta.demo_points)
            .rev()
            .map(|i| end - self.demo_point(i))
            .find(|d| d.length() >= over)
            .map(DVec3::normalize)
    }

    /// Where the whole demonstration began, in the base frame.
    pub fn recording_start(&self) -> (DVec3, DQuat) {
        let q = crate::frame::quat_from_wxyz(self.meta.recording_start_orientation_wxyz)
            .unwrap_or(DQuat::IDENTITY);
        (DVec3::from_array(self.meta.recording_start_position), q)
    }

    pub fn query(&mut self, x: DVec3, q: DQuat, style: CorrectionStyle) -> Query {
        self.policy.set_mode(mode(style));
        let c = self.policy.query(x, q);
        Query {
            position: c.position,
            orientation: c.orientation,
            stiffness_translational: c.stiffness.to_array(),
            stiffness_rotational: c.rotational_stiffness,
            gripper_width: c.gripper_width,
            gamma: c.gamma,
            normalised_variance: c.normalized_variance,
            attractor_norm: c.attractor.length(),
            arrested: c.arrested,
        }
    }

    /// Corrections never fail the control loop: an invalid one is logged and ignored.
    pub fn correct_attractor(&mut self, x: DVec3, u: DVec3, style: CorrectionStyle) {
        self.policy.set_mode(mode(style));
        if let Err(e) = self.policy.correct_attractor(x, u) {
            tracing::warn!(error = %e, "attractor correction ignored");
        }
    }

    pub fn correct_gamma(&mut self, x: DVec3, step: i8) {
        if let Err(e) = self.policy.correct_gamma(x, step) {
            tracing::warn!(error = %e, "γ correction ignored");
        }
    }

    pub fn correct_gripper(&mut self, x: DVec3, step: i8) {
        if let Err(e) = self.policy.correct_gripper(x, step) {
            tracing::warn!(error = %e, "gripper correction ignored");
        }
    }

    pub fn reset_to_trained(&mut self) {
        self.policy = self.trained.clone();
        if self.meta.dmp_path != self.trained_dmp_path {
            self.meta.dmp_path = self.trained_dmp_path.clone();
            self.dmp = None;
        }
    }

    /// Distance along the taught path from the sample most like `x` to the first one ahead whose
    /// (corrected) width is below `threshold`: how far the gripper is from its closing point.
    /// 0 when already there, −1 when no closing point lies ahead.
    pub fn closing_distance(&self, x: DVec3, threshold: f64) -> f64 {
        let n = self.meta.demo_points.min(self.policy.points());
        if n == 0 {
            return -1.0;
        }
        let nearest = (0..n)
            .min_by(|&a, &b| {
                self.demo_point(a)
                    .distance_squared(x)
                    .total_cmp(&self.demo_point(b).distance_squared(x))
            })
            .unwrap_or(0);
        let width = |i: usize| self.policy.gp().label(i)[col::WIDTH];
        if width(nearest) < threshold {
            return 0.0;
        }
        let mut along = self.demo_point(nearest).distance(x);
        for i in nearest + 1..n {
            along += self.demo_point(i).distance(self.demo_point(i - 1));
            if width(i) < threshold {
                return along;
            }
        }
        -1.0
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// 3 s along x, gripper closing at 2 s.
    fn segment() -> FrameSegment {
        let samples = (0..=300)
            .map(|i| {
                let t = i as f64 * 0.01;
                let width = if t < 2.0 { 0.08 } else { 0.0 };
                (
                    t,
                    DVec3::new(0.4 + 0.05 * t, 0.0, 0.2),
                    DQuat::IDENTITY,
                    width,
                )
            })
            .collect();
        FrameSegment {
            frame: "object".into(),
            frame_pose: FramePose::IDENTITY,
            samples,
        }
    }

    pub(crate) fn trained() -> FramePolicy {
        let mut cfg = AttractorConfig::default();
        cfg.muds.restarts = 1;
        let start = (DVec3::new(0.4, 0.0, 0.2), DQuat::IDENTITY);
        FramePolicy::train(&segment(), start, &cfg, CorrectionStyle::GammaBounded, 3).unwrap()
    }

    #[test]
    fn a_target_past_the_taught_end_is_taken_to_the_end_within_the_bound() {
        let query = |position: DVec3| Query {
            position,
            orientation: DQuat::IDENTITY,
            stiffness_translational: [600.0; 3],
            stiffness_rotational: 30.0,
            gripper_width: 0.08,
            gamma: 5.0,
            normalised_variance: 0.0,
            attractor_norm: 0.0,
            arrested: false,
        };
        let (end, heading) = (DVec3::new(0.55, 0.0, 0.2), DVec3::X);
        // Short of the end's plane: left alone.
        let mut q = query(DVec3::new(0.54, 0.01, 0.2));
        assert!(!q.hold_at_end(DVec3::new(0.52, 0.0, 0.2), end, heading, 0.04));
        assert_eq!(q.position, DVec3::new(0.54, 0.01, 0.2));
        // Past it: the end itself, ...
        let x = DVec3::new(0.53, 0.01, 0.2);
        let mut q = query(DVec3::new(0.57, 0.02, 0.2));
        assert!(q.hold_at_end(x, end, heading, 0.04));
        assert!(q.position.distance(end) < 1e-12);
        assert!((q.attractor_norm - x.distance(end)).abs() < 1e-12);
        // ... or toward it by the bound per axis when further off (the hand swung past it).
        let x = DVec3::new(0.62, -0.06, 0.2);
        let mut q = query(DVec3::new(0.64, -0.06, 0.2));
        assert!(q.hold_at_end(x, end, heading, 0.04));
        assert!(q.position.distance(DVec3::new(0.58, -0.02, 0.2)) < 1e-12);
        // The taught segment came in to its end along x.
        let heading = trained().taught_end_heading(0.02).expect("it moved");
        assert!(heading.distance(DVec3::X) < 1e-9, "{heading:?}");
    }

    #[test]
    fn closing_distance_runs_along_the_taught_path() {
        let p = trained();
        // 1 s before the closing point at 5 cm/s: about 5 cm to go.
        let d = p.closing_distance(DVec3::new(0.45, 0.0, 0.2), 0.07);
        assert!((d - 0.05).abs() < 0.006, "closing distance {d}");
        assert_eq!(p.closing_distance(DVec3::new(0.54, 0.0, 0.2), 0.07), 0.0);
        assert!((p.taught_end_local() - DVec3::new(0.55, 0.0, 0.2)).length() < 1e-9);
        assert_eq!(p.recording_start().0, DVec3::new(0.4, 0.0, 0.2));
    }
}
