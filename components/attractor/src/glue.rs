//! The one place the generator touches the policy core: a MUDS policy per frame, with what the
//! generator needs beside it (the taught path's ends, the trained copy for "reset"), and its
//! persistence as two files per frame: `<frame>.policy.json` (the policy core's format) and
//! `<frame>.meta.json` (this module's).

use crate::config::{AttractorConfig, CorrectionStyle};
use crate::frame::FramePose;
use crate::recorder::FrameSegment;
use fluentpick_policy::demo::{DemoSample, Demonstration};
use fluentpick_policy::muds::{AttractorMode, MudsPolicy, col};
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
}

/// 3: saved with a `policies.set.json`, which a load then requires.
const META_VERSION: u32 = 3;

#[derive(Debug, Clone)]
pub struct FramePolicy {
    meta: FrameMeta,
    policy: MudsPolicy,
    trained: MudsPolicy,
}

fn mode(style: CorrectionStyle) -> AttractorMode {
    match style {
        CorrectionStyle::GammaBounded => AttractorMode::GammaBounded,
        CorrectionStyle::AttractorOnly => AttractorMode::AttractorOnly,
    }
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
        };
        Ok(Self {
            meta,
            trained: policy.clone(),
            policy,
        })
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

fn file_name_ok(frame: &str) -> bool {
    !frame.is_empty()
        && frame
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

fn paths(dir: &Path, frame: &str) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("{frame}.policy.json")),
        dir.join(format!("{frame}.meta.json")),
    )
}

/// Saves every frame's policy (each file written atomically); returns how many. Nothing is
/// written unless every frame can be: a bad name or an empty set is refused first.
pub fn save_policies(
    dir: &Path,
    policies: &BTreeMap<String, FramePolicy>,
) -> Result<usize, PolicyError> {
    if policies.is_empty() {
        return Err(PolicyError::Invalid(
            "no policies to save (the last save stays as it is)".into(),
        ));
    }
    if let Some(frame) = policies.keys().find(|f| !file_name_ok(f)) {
        return Err(PolicyError::Invalid(format!(
            "frame name {frame:?} cannot be a file name (letters, digits, '_' and '-' only); \
             nothing saved"
        )));
    }
    std::fs::create_dir_all(dir).map_err(|source| PolicyError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut set = PolicySet {
        version: SET_VERSION,
        frames: BTreeMap::new(),
    };
    for (frame, p) in policies {
        let (policy_path, meta_path) = paths(dir, frame);
        p.policy.save(&policy_path)?;
        let meta = FrameMeta {
            version: META_VERSION,
            // The file name and the content name the same frame.
            frame: frame.clone(),
            policy_crc32: Some(crc32fast::hash(&read(&policy_path)?)),
            ..p.meta.clone()
        };
        set.frames
            .insert(frame.clone(), meta.policy_crc32.unwrap_or_default());
        let meta =
            serde_json::to_vec_pretty(&meta).map_err(|e| PolicyError::Invalid(e.to_string()))?;
        fluentpick_policy::persist::write_atomic(&meta_path, &meta)?;
    }
    // Last: the set names the frames of this save, so a later load skips frames of older
    // demonstrations and notices a save cut off between two frames.
    let set = serde_json::to_vec_pretty(&set).map_err(|e| PolicyError::Invalid(e.to_string()))?;
    fluentpick_policy::persist::write_atomic(&dir.join(SET_FILE), &set)?;
    Ok(policies.len())
}

/// `policies.set.json`: the frames of the last save, each with its policy file's CRC-32.
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicySet {
    version: u32,
    frames: BTreeMap<String, u32>,
}

const SET_FILE: &str = "policies.set.json";
const SET_VERSION: u32 = 1;

/// A JSON file of ours, with the line and column of what is wrong in it.
fn parse_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, PolicyError> {
    serde_json::from_slice(&read(path)?).map_err(|e| {
        PolicyError::Invalid(format!(
            "{}: line {}, column {}: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })
}

fn check_version(path: &Path, version: u32, supported: u32) -> Result<(), PolicyError> {
    if version > supported {
        return Err(PolicyError::Invalid(format!(
            "{}: version {version} is newer than this build supports ({supported})",
            path.display()
        )));
    }
    Ok(())
}

/// The set file of `dir`, if one was written (directories saved before it had none).
fn read_set(dir: &Path) -> Result<Option<PolicySet>, PolicyError> {
    let path = dir.join(SET_FILE);
    match std::fs::metadata(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(PolicyError::Io { path, source }),
        Ok(_) => {}
    }
    let set: PolicySet = parse_json(&path)?;
    check_version(&path, set.version, SET_VERSION)?;
    if let Some(frame) = set.frames.keys().find(|f| !file_name_ok(f)) {
        return Err(PolicyError::Invalid(format!(
            "{}: frame name {frame:?} cannot be a file name",
            path.display()
        )));
    }
    Ok(Some(set))
}

fn read(path: &Path) -> Result<Vec<u8>, PolicyError> {
    std::fs::read(path).map_err(|source| PolicyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Loads the policies of the last save in `dir`: the frames its `policies.set.json` names, or,
/// in a directory saved before that file existed, every `<frame>.meta.json`. Any bad file fails
/// the whole load, so a half-loaded set never replaces the policies in memory.
pub fn load_policies(dir: &Path) -> Result<BTreeMap<String, FramePolicy>, PolicyError> {
    let io = |source| PolicyError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut metas: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".meta.json"))
        .collect();
    metas.sort();
    let set = read_set(dir)?;
    if let Some(set) = &set {
        let listed: Vec<PathBuf> = set.frames.keys().map(|f| paths(dir, f).1).collect();
        for stale in metas.iter().filter(|m| !listed.contains(m)) {
            tracing::warn!(file = %stale.display(), "attractor: not in the last save's set; ignored");
        }
        metas = listed;
    }
    let set_required = set.is_none();
    let mut out = BTreeMap::new();
    for meta_path in metas {
        let p = load_frame(dir, &meta_path)?;
        if set_required && p.meta.version >= 3 {
            // Its save ended by writing the set: without it, the save was cut off.
            return Err(PolicyError::Invalid(format!(
                "{} was saved with a {} that is missing: the save was cut off, and the frames \
                 may come from different saves",
                meta_path.display(),
                dir.join(SET_FILE).display()
            )));
        }
        if let Some(set) = &set {
            let frame = &p.meta.frame;
            if set.frames.get(frame) != p.meta.policy_crc32.as_ref() {
                return Err(PolicyError::Invalid(format!(
                    "{} is not the {frame} policy that {} lists: the frames come from different \
                     saves, perhaps one cut off between them",
                    meta_path.display(),
                    dir.join(SET_FILE).display()
                )));
            }
        }
        out.insert(p.meta.frame.clone(), p);
    }
    Ok(out)
}

/// One `<frame>.meta.json` and the policy file it was saved with.
fn load_frame(dir: &Path, meta_path: &Path) -> Result<FramePolicy, PolicyError> {
    let meta: FrameMeta = parse_json(meta_path)?;
    check_version(meta_path, meta.version, META_VERSION)?;
    let (policy_path, own_meta_path) = paths(dir, &meta.frame);
    if own_meta_path != meta_path {
        return Err(PolicyError::Invalid(format!(
            "{}: frame {:?} belongs in {}",
            meta_path.display(),
            meta.frame,
            own_meta_path.display()
        )));
    }
    if meta.version >= 2 && meta.policy_crc32.is_none() {
        return Err(PolicyError::Invalid(format!(
            "{}: version {} needs policy_crc32",
            meta_path.display(),
            meta.version
        )));
    }
    let policy_bytes = read(&policy_path)?;
    if let Some(crc) = meta.policy_crc32 {
        let found = crc32fast::hash(&policy_bytes);
        if found != crc {
            return Err(PolicyError::Invalid(format!(
                "{} is not the policy {} was saved with (CRC-32 {found:08x}, expected \
                 {crc:08x}): the two files come from different saves, perhaps one cut off \
                 between them",
                policy_path.display(),
                meta_path.display()
            )));
        }
    }
    let policy = MudsPolicy::from_file_bytes(&policy_bytes, &policy_path)?;
    if meta.demo_points == 0 || meta.demo_points > policy.points() {
        return Err(PolicyError::Invalid(format!(
            "{}: demo_points {} does not fit a policy of {} points",
            meta_path.display(),
            meta.demo_points,
            policy.points()
        )));
    }
    Ok(FramePolicy {
        meta,
        trained: policy.clone(),
        policy,
    })
}

#[cfg(test)]
mod tests {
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

    fn trained() -> FramePolicy {
        let mut cfg = AttractorConfig::default();
        cfg.muds.restarts = 1;
        let start = (DVec3::new(0.4, 0.0, 0.2), DQuat::IDENTITY);
        FramePolicy::train(&segment(), start, &cfg, CorrectionStyle::GammaBounded, 3).unwrap()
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

    #[test]
    fn save_and_load_round_trip_and_a_bad_file_fails_the_whole_load() {
        let dir = tempfile::tempdir().unwrap();
        let mut p = trained();
        p.correct_gamma(DVec3::new(0.45, 0.0, 0.2), 1);
        let mut set = BTreeMap::new();
        set.insert("object".to_string(), p.clone());
        assert_eq!(save_policies(dir.path(), &set).unwrap(), 1);
        let mut loaded = load_policies(dir.path()).unwrap();
        let l = loaded.get_mut("object").unwrap();
        let x = DVec3::new(0.47, 0.01, 0.2);
        let a = p.query(x, DQuat::IDENTITY, CorrectionStyle::GammaBounded);
        let b = l.query(x, DQuat::IDENTITY, CorrectionStyle::GammaBounded);
        assert_eq!(a, b, "a loaded policy acts exactly like the saved one");
        assert!(l.meta.policy_crc32.is_some());
        assert_eq!(
            FrameMeta {
                policy_crc32: None,
                ..l.meta.clone()
            },
            p.meta
        );

        std::fs::write(dir.path().join("object.meta.json"), "{\"version\": 99").unwrap();
        let err = load_policies(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("object.meta.json") && err.contains("line 1"),
            "{err}"
        );
        assert!(save_policies(dir.path(), &BTreeMap::from([("../x".to_string(), p)])).is_err());
    }

    #[test]
    fn a_policy_from_another_save_is_refused_and_a_version_1_meta_still_loads() {
        let (old, new) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let mut p = trained();
        save_policies(
            old.path(),
            &BTreeMap::from([("object".to_string(), p.clone())]),
        )
        .unwrap();
        p.correct_gamma(DVec3::new(0.45, 0.0, 0.2), 1);
        save_policies(new.path(), &BTreeMap::from([("object".to_string(), p)])).unwrap();
        // A save cut off after the policy file: the next round's policy beside the old meta.
        let policy = "object.policy.json";
        std::fs::copy(new.path().join(policy), old.path().join(policy)).unwrap();
        let err = load_policies(old.path()).unwrap_err().to_string();
        assert!(
            err.contains(policy)
                && err.contains("object.meta.json")
                && err.contains("different saves"),
            "{err}"
        );
        // Meta files written before the check (version 1, no CRC, no set file) load as before.
        std::fs::remove_file(old.path().join(SET_FILE)).unwrap();
        let meta_path = old.path().join("object.meta.json");
        let mut meta: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&meta_path).unwrap()).unwrap();
        let m = meta.as_object_mut().unwrap();
        m.remove("policy_crc32").unwrap();
        m.insert("version".into(), 1.into());
        std::fs::write(&meta_path, serde_json::to_vec(&meta).unwrap()).unwrap();
        assert!(
            load_policies(old.path()).unwrap()["object"]
                .meta
                .policy_crc32
                .is_none()
        );
        // A version-2 file must carry it.
        meta["version"] = 2.into();
        std::fs::write(&meta_path, serde_json::to_vec(&meta).unwrap()).unwrap();
        let err = load_policies(old.path()).unwrap_err().to_string();
        assert!(err.contains("needs policy_crc32"), "{err}");
    }

    #[test]
    fn a_load_takes_the_frames_of_the_last_save_and_refuses_a_save_cut_between_frames() {
        let dir = tempfile::tempdir().unwrap();
        let p = trained();
        let two = BTreeMap::from([
            ("goal".to_string(), p.clone()),
            ("object".to_string(), p.clone()),
        ]);
        save_policies(dir.path(), &two).unwrap();
        // A later demonstration in the world frame only: the object and goal files stay on
        // disk, but they are not what was saved last.
        save_policies(
            dir.path(),
            &BTreeMap::from([("world".to_string(), p.clone())]),
        )
        .unwrap();
        let loaded = load_policies(dir.path()).unwrap();
        assert_eq!(loaded.keys().collect::<Vec<_>>(), ["world"]);

        // Both frames saved, then a second save that got as far as the object frame only.
        save_policies(dir.path(), &two).unwrap();
        let mut corrected = p.clone();
        corrected.correct_gamma(DVec3::new(0.45, 0.0, 0.2), 1);
        let other = tempfile::tempdir().unwrap();
        save_policies(
            other.path(),
            &BTreeMap::from([("object".to_string(), corrected)]),
        )
        .unwrap();
        for f in ["object.policy.json", "object.meta.json"] {
            std::fs::copy(other.path().join(f), dir.path().join(f)).unwrap();
        }
        let err = load_policies(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("object.meta.json")
                && err.contains(SET_FILE)
                && err.contains("different saves"),
            "{err}"
        );
    }

    #[test]
    fn a_save_that_cannot_be_whole_writes_nothing_and_a_missing_set_file_is_noticed() {
        let dir = tempfile::tempdir().unwrap();
        let p = trained();
        save_policies(
            dir.path(),
            &BTreeMap::from([("object".to_string(), p.clone())]),
        )
        .unwrap();
        let before = std::fs::read(dir.path().join("object.policy.json")).unwrap();
        let mut corrected = p.clone();
        corrected.correct_gamma(DVec3::new(0.45, 0.0, 0.2), 1);
        // "object" sorts before the bad name: it must not be overwritten either.
        let bad = BTreeMap::from([
            ("object".to_string(), corrected),
            ("shelf.top".to_string(), p.clone()),
        ]);
        let err = save_policies(dir.path(), &bad).unwrap_err().to_string();
        assert!(
            err.contains("shelf.top") && err.contains("nothing saved"),
            "{err}"
        );
        assert!(save_policies(dir.path(), &BTreeMap::new()).is_err());
        assert_eq!(
            std::fs::read(dir.path().join("object.policy.json")).unwrap(),
            before
        );
        assert_eq!(
            load_policies(dir.path()).unwrap().len(),
            1,
            "the last save still loads"
        );
        // A save cut off before its set file, in a directory that had none before.
        std::fs::remove_file(dir.path().join(SET_FILE)).unwrap();
        let err = load_policies(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("is missing") && err.contains(SET_FILE),
            "{err}"
        );
    }
}
