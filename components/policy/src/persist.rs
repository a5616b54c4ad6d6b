//! Saving and loading policies: JSON with a format name and version (documented in
//! docs/POLICY.md), written atomically (temp file in the same directory, fsync, rename).
//! The factor is not stored: loading refactorises from data, labels and hyper-parameters, which
//! reproduces the saved GP (an incremental insert equals a refactorisation to 1e-9).

use crate::error::{PolicyError, Result};
use crate::frames::FramedPolicy;
use crate::kernel::Hyper;
use crate::muds::{MudsConfig, MudsPolicy, col};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

pub const FORMAT: &str = "fluentpick-muds-policy";
pub const VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicyFile {
    format: String,
    version: u32,
    /// name of the reference frame the policy lives in (None: not framed)
    frame: Option<String>,
    config: MudsConfig,
    hyper: Hyper,
    alpha: f64,
    /// training inputs [x, y, z]
    inputs: Vec<[f64; 3]>,
    /// per point: Δx (3), γ−1, width, sin θ (3), cos θ (3)
    labels: Vec<[f64; col::COUNT]>,
}

fn file_err(path: &Path, message: impl Into<String>) -> PolicyError {
    PolicyError::File {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn to_file(p: &MudsPolicy, frame: Option<&str>) -> PolicyFile {
    let gp = p.gp();
    PolicyFile {
        format: FORMAT.into(),
        version: VERSION,
        frame: frame.map(str::to_string),
        config: p.config().clone(),
        hyper: gp.hyper().clone(),
        alpha: p.alpha(),
        inputs: (0..gp.n())
            .map(|i| gp.input(i).try_into().unwrap())
            .collect(),
        labels: (0..gp.n())
            .map(|i| gp.label(i).try_into().unwrap())
            .collect(),
    }
}

/// Writes `bytes` to `path` atomically: a sibling temp file, fsync, rename over the target,
/// fsync of the directory (so renames reach the disk in the order they were made).
/// On any error the previous file (if any) is untouched and the temp file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |error| PolicyError::Io {
        path: path.to_path_buf(),
        error,
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| file_err(path, "not a file path"))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // A directory opens read-only for its fsync on Unix; elsewhere this is a no-op error.
        #[cfg(unix)]
        std::fs::File::open(dir)?.sync_all()?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

fn save(p: &MudsPolicy, frame: Option<&str>, path: &Path) -> Result<()> {
    let json =
        serde_json::to_vec_pretty(&to_file(p, frame)).map_err(|e| file_err(path, e.to_string()))?;
    write_atomic(path, &json)
}

/// The largest policy file read, bytes: at the bound of points a policy is about 2 MB.
pub const MAX_POLICY_BYTES: u64 = 64 << 20;

fn load(path: &Path) -> Result<(MudsPolicy, Option<String>)> {
    let bytes = fluentpick_config::read_limited(path, MAX_POLICY_BYTES).map_err(|error| {
        PolicyError::Io {
            path: path.to_path_buf(),
            error,
        }
    })?;
    parse(&bytes, path)
}

/// A policy file's contents, read already; `path` names it in errors.
fn parse(bytes: &[u8], path: &Path) -> Result<(MudsPolicy, Option<String>)> {
    // Read the header first, so a newer version is reported as such rather than as a field error.
    let v: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| {
        let what = if e.is_eof() { "truncated" } else { "corrupt" };
        file_err(
            path,
            format!(
                "{what} policy file (line {}, column {}): {e}",
                e.line(),
                e.column()
            ),
        )
    })?;
    match v.get("format").and_then(|f| f.as_str()) {
        Some(FORMAT) => {}
        other => {
            return Err(file_err(
                path,
                format!("not a {FORMAT} file (format {other:?})"),
            ));
        }
    }
    let version = v
        .get("version")
        .and_then(|v| v.as_u64())
        .ok_or_else(|| file_err(path, "missing format version"))?;
    if version > VERSION as u64 {
        return Err(file_err(
            path,
            format!("format version {version} is newer than this build supports ({VERSION})"),
        ));
    }
    let f: PolicyFile = serde_json::from_value(v)
        .map_err(|e| file_err(path, format!("invalid policy file: {e}")))?;
    if f.inputs.len() != f.labels.len() || f.inputs.is_empty() {
        return Err(file_err(
            path,
            "inputs and labels must be non-empty and of equal length",
        ));
    }
    let inputs = f.inputs.iter().flatten().copied().collect();
    let labels = f.labels.iter().flatten().copied().collect();
    let p = MudsPolicy::from_parts(f.config, f.hyper, inputs, labels, f.alpha)
        .map_err(|e| file_err(path, e.to_string()))?;
    Ok((p, f.frame))
}

impl MudsPolicy {
    /// A policy from a policy file's contents, read already; `origin` names it in errors.
    pub fn from_json(bytes: &[u8], origin: &Path) -> Result<Self> {
        parse(bytes, origin).map(|(p, _)| p)
    }

    /// Saves the policy (data, labels, hyper-parameters, α, configuration) atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        save(self, None, path.as_ref())
    }

    /// Loads a policy saved by [`MudsPolicy::save`] or [`FramedPolicy::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        load(path.as_ref()).map(|r| r.0)
    }

    /// Parses the contents of a policy file read by the caller (who may have checked them);
    /// `path` names the file in errors.
    pub fn from_file_bytes(bytes: &[u8], path: impl AsRef<Path>) -> Result<Self> {
        parse(bytes, path.as_ref()).map(|r| r.0)
    }
}

impl FramedPolicy {
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        save(&self.policy, Some(&self.frame), path.as_ref())
    }

    /// Loads a framed policy; a file without a frame name is an error.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let (policy, frame) = load(path)?;
        let frame = frame.ok_or_else(|| file_err(path, "policy file has no frame name"))?;
        Ok(Self { frame, policy })
    }
}
