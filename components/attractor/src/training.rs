//! A stopped recording's fit as a value: taken out of the core, run anywhere (in the control
//! loop in lockstep, on its own thread live), and handed back. The fit is the only step whose
//! time grows with the demonstration (80 ms at 300 points, 1.5 s at 1000, docs/BENCHMARKS.md);
//! live, the loop keeps holding the robot and publishing while it runs.

use crate::config::{AttractorConfig, CorrectionStyle};
use crate::glue::{FramePolicy, PolicyError};
use crate::recorder::FrameSegment;
use glam::{DQuat, DVec3};
use std::collections::BTreeMap;

/// Everything the fit needs.
#[derive(Debug, Clone)]
pub struct TrainingJob {
    pub(crate) segments: Vec<FrameSegment>,
    pub(crate) start: (DVec3, DQuat),
    pub(crate) cfg: AttractorConfig,
    pub(crate) style: CorrectionStyle,
}

/// What the fit produced: a policy per frame that trained, and the last error if any did not.
#[derive(Debug)]
pub struct TrainingOutcome {
    pub(crate) trained: BTreeMap<String, FramePolicy>,
    pub(crate) error: Option<String>,
    /// Where the demonstration began, and the frame of its last segment (execution ends there).
    pub(crate) start: (DVec3, DQuat),
    pub(crate) final_frame: Option<String>,
}

impl TrainingJob {
    pub fn run(self) -> TrainingOutcome {
        let mut trained = BTreeMap::new();
        let mut error: Option<PolicyError> = None;
        for seg in &self.segments {
            match FramePolicy::train(seg, self.start, &self.cfg, self.style, self.cfg.seed) {
                Ok(p) => {
                    trained.insert(seg.frame.clone(), p);
                }
                Err(e) => {
                    tracing::warn!(frame = %seg.frame, error = %e, "attractor: frame not trained");
                    error = Some(e);
                }
            }
        }
        TrainingOutcome {
            trained,
            error: error.map(|e| e.to_string()),
            start: self.start,
            final_frame: self.segments.last().map(|s| s.frame.clone()),
        }
    }
}

impl TrainingOutcome {
    /// A fit that never came back (its thread ended without an answer).
    pub fn lost(why: &str) -> Self {
        Self {
            trained: BTreeMap::new(),
            error: Some(why.to_string()),
            start: (DVec3::ZERO, DQuat::IDENTITY),
            final_frame: None,
        }
    }

    /// The episode note: which frames trained, or why none did.
    pub(crate) fn note(&self) -> String {
        match (&self.error, self.trained.is_empty()) {
            (e, true) => format!("training failed: {}", e.as_deref().unwrap_or("no samples")),
            (Some(e), false) => format!("trained {} frame(s); {e}", self.trained.len()),
            (None, false) => format!(
                "trained {} frame(s): {}",
                self.trained.len(),
                self.trained.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        }
    }
}
