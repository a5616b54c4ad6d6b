//! A directory of frame policies: per frame `<frame>.policy.json` (the policy core's format)
//! and `<frame>.meta.json` (the generator's), and `policies.set.json`, which names the frames
//! of the last save with their policy files' CRC-32s. The save before the last is kept beside
//! them as `*.prev.json` (hard links), so a save cut off half way leaves a whole one to load.

use crate::glue::{FrameMeta, FramePolicy, META_VERSION, PolicyError};
use fluentpick_policy::muds::MudsPolicy;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn file_name_ok(frame: &str) -> bool {
    !frame.is_empty()
        && frame
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Which save's files: the last, or the one before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Generation {
    Last,
    BeforeLast,
}

impl Generation {
    fn file(self, dir: &Path, stem: &str) -> PathBuf {
        dir.join(match self {
            Generation::Last => format!("{stem}.json"),
            Generation::BeforeLast => format!("{stem}.prev.json"),
        })
    }
}

fn paths(dir: &Path, frame: &str, g: Generation) -> (PathBuf, PathBuf) {
    (
        g.file(dir, &format!("{frame}.policy")),
        g.file(dir, &format!("{frame}.meta")),
    )
}

/// Copies every policy file of `from` into `to` (created if missing; files there of the same
/// names are replaced): another run's policies to start from, without writing to them.
pub fn copy_policy_files(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        if entry.file_type()?.is_file() {
            std::fs::copy(entry.path(), to.join(entry.file_name()))?;
        }
    }
    Ok(())
}

/// The file naming the frames of the last save in `dir`: it changes with every save, so a
/// viewer watching the policies watches it.
pub fn set_file(dir: &Path) -> PathBuf {
    set_path(dir, Generation::Last)
}

fn set_path(dir: &Path, g: Generation) -> PathBuf {
    g.file(dir, "policies.set")
}

/// Before a save overwrites the last one: if the last is whole, keep it as the one before
/// (hard links, so nothing is copied; its set file last, as in a save). A last save that is not
/// whole leaves the kept one as it is.
fn keep_last_save(dir: &Path) -> Result<(), PolicyError> {
    let Ok(Some(set)) = read_set(dir, Generation::Last) else {
        return Ok(());
    };
    if load_generation(dir, Generation::Last).is_err() {
        return Ok(());
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |error| PolicyError::Io { path, error }
    };
    for entry in std::fs::read_dir(dir).map_err(io(dir))?.flatten() {
        let path = entry.path();
        if path.to_string_lossy().ends_with(".prev.json") {
            std::fs::remove_file(&path).map_err(io(&path))?;
        }
    }
    let link = |from: PathBuf, to: PathBuf| {
        std::fs::hard_link(&from, &to)
            .or_else(|_| std::fs::copy(&from, &to).map(|_| ()))
            .map_err(io(&to))
    };
    for frame in set.frames.keys() {
        let (policy, meta) = paths(dir, frame, Generation::Last);
        let (kept_policy, kept_meta) = paths(dir, frame, Generation::BeforeLast);
        link(policy, kept_policy)?;
        link(meta, kept_meta)?;
    }
    link(
        set_path(dir, Generation::Last),
        set_path(dir, Generation::BeforeLast),
    )?;
    // The kept files reach the disk before the save overwrites the last ones.
    #[cfg(unix)]
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(io(dir))?;
    Ok(())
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
    std::fs::create_dir_all(dir).map_err(|error| PolicyError::Io {
        path: dir.to_path_buf(),
        error,
    })?;
    keep_last_save(dir)?;
    let mut set = PolicySet {
        version: SET_VERSION,
        frames: BTreeMap::new(),
    };
    for (frame, p) in policies {
        let (policy_path, meta_path) = paths(dir, frame, Generation::Last);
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
    fluentpick_policy::persist::write_atomic(&set_path(dir, Generation::Last), &set)?;
    Ok(policies.len())
}

/// `policies.set.json`: the frames of the last save, each with its policy file's CRC-32.
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicySet {
    version: u32,
    frames: BTreeMap<String, u32>,
}

#[cfg(test)]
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
fn read_set(dir: &Path, g: Generation) -> Result<Option<PolicySet>, PolicyError> {
    let path = set_path(dir, g);
    match std::fs::metadata(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(error) => return Err(PolicyError::Io { path, error }),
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
    let max = fluentpick_policy::persist::MAX_POLICY_BYTES;
    fluentpick_config::read_limited(path, max).map_err(|error| PolicyError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// Loads the policies of the last save in `dir`: the frames its `policies.set.json` names, or,
/// in a directory saved before that file existed, every `<frame>.meta.json`. If the last save
/// is not whole (cut off half way), the save before it is loaded instead, with a warning. Any
/// bad file fails the whole load, so a half-loaded set never replaces the policies in memory.
pub fn load_policies(dir: &Path) -> Result<BTreeMap<String, FramePolicy>, PolicyError> {
    match load_generation(dir, Generation::Last) {
        Ok(p) => Ok(p),
        Err(last) => match load_generation(dir, Generation::BeforeLast) {
            Ok(p) if !p.is_empty() => {
                tracing::warn!(error = %last, "attractor: the last save is not whole; loaded the one before it");
                Ok(p)
            }
            _ => Err(last),
        },
    }
}

fn load_generation(
    dir: &Path,
    g: Generation,
) -> Result<BTreeMap<String, FramePolicy>, PolicyError> {
    let io = |error| PolicyError::Io {
        path: dir.to_path_buf(),
        error,
    };
    let mut metas: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".meta.json"))
        .collect();
    metas.sort();
    let set = read_set(dir, g)?;
    if set.is_none() && g == Generation::BeforeLast {
        // A kept save is whole only with its set file, which is kept last.
        return Ok(BTreeMap::new());
    }
    if let Some(set) = &set {
        let listed: Vec<PathBuf> = set.frames.keys().map(|f| paths(dir, f, g).1).collect();
        for stale in metas.iter().filter(|m| !listed.contains(m)) {
            tracing::warn!(file = %stale.display(), "attractor: not in the last save's set; ignored");
        }
        metas = listed;
    }
    let set_required = set.is_none();
    let mut out = BTreeMap::new();
    for meta_path in metas {
        let p = load_frame(dir, &meta_path, g)?;
        if set_required && p.meta.version >= 3 {
            // Its save ended by writing the set: without it, the save was cut off.
            return Err(PolicyError::Invalid(format!(
                "{} was saved with a {} that is missing: the save was cut off, and the frames \
                 may come from different saves",
                meta_path.display(),
                set_path(dir, g).display()
            )));
        }
        if let Some(set) = &set {
            let frame = &p.meta.frame;
            if set.frames.get(frame) != p.meta.policy_crc32.as_ref() {
                return Err(PolicyError::Invalid(format!(
                    "{} is not the {frame} policy that {} lists: the frames come from different \
                     saves, perhaps one cut off between them",
                    meta_path.display(),
                    set_path(dir, g).display()
                )));
            }
        }
        out.insert(p.meta.frame.clone(), p);
    }
    Ok(out)
}

/// One `<frame>.meta.json` and the policy file it was saved with.
fn load_frame(dir: &Path, meta_path: &Path, g: Generation) -> Result<FramePolicy, PolicyError> {
    let meta: FrameMeta = parse_json(meta_path)?;
    check_version(meta_path, meta.version, META_VERSION)?;
    let (policy_path, own_meta_path) = paths(dir, &meta.frame, g);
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
    if let Some(path) = &meta.dmp_path {
        if !crate::glue::dmp_path_ok(path) {
            return Err(PolicyError::Invalid(format!(
                "{}: dmp_path needs at least three finite points",
                meta_path.display()
            )));
        }
    }
    Ok(FramePolicy {
        trained_dmp_path: meta.dmp_path.clone(),
        meta,
        trained: policy.clone(),
        policy,
        dmp: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::CorrectionStyle;
    use crate::glue::tests::trained;
    use glam::{DQuat, DVec3};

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
        // The last save is not whole: the one before it (the world frame alone) loads.
        let err = load_generation(dir.path(), Generation::Last)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("object.meta.json")
                && err.contains(SET_FILE)
                && err.contains("different saves"),
            "{err}"
        );
        let loaded = load_policies(dir.path()).unwrap();
        assert_eq!(loaded.keys().collect::<Vec<_>>(), ["world"]);
        // Without a whole save before it, the last one's error is the answer.
        std::fs::remove_file(set_path(dir.path(), Generation::BeforeLast)).unwrap();
        let err = load_policies(dir.path()).unwrap_err().to_string();
        assert!(err.contains("different saves"), "{err}");
    }

    #[test]
    fn a_save_after_a_cut_off_one_keeps_the_last_whole_save() {
        let dir = tempfile::tempdir().unwrap();
        let p = trained();
        let mut q = p.clone();
        q.correct_gamma(DVec3::new(0.45, 0.0, 0.2), 1);
        let one = |p: &FramePolicy| BTreeMap::from([("object".to_string(), p.clone())]);
        save_policies(dir.path(), &one(&p)).unwrap();
        save_policies(dir.path(), &one(&q)).unwrap();
        let kept = paths(dir.path(), "object", Generation::BeforeLast).0;
        let first = std::fs::read(&kept).unwrap();
        // A save cut off after its policy file: the last save is not whole ...
        let (policy, _) = paths(dir.path(), "object", Generation::Last);
        let mut r = q.clone();
        r.correct_gamma(DVec3::new(0.45, 0.0, 0.2), 1);
        r.policy.save(&policy).unwrap();
        // ... so the next save keeps the whole one before it instead of the broken one.
        save_policies(dir.path(), &one(&r)).unwrap();
        assert_eq!(std::fs::read(&kept).unwrap(), first);
        assert_eq!(load_policies(dir.path()).unwrap().len(), 1);
        // And a whole last save is kept by the next one.
        save_policies(dir.path(), &one(&p)).unwrap();
        assert_ne!(std::fs::read(&kept).unwrap(), first);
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
