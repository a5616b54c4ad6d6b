//! What to run: the experiments chosen and how big each is.

use fluentpick_demo::flow::DemoOptions;
use serde::Serialize;
use std::path::PathBuf;

/// An experiment of Sec. V (E1–E6) or the held-out set (H).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum ExperimentId {
    E1,
    E1b,
    E2,
    E3,
    E4,
    E5,
    E6,
    H,
}

impl ExperimentId {
    pub const BUILT: [ExperimentId; 8] = [
        ExperimentId::E1,
        ExperimentId::E1b,
        ExperimentId::E2,
        ExperimentId::E3,
        ExperimentId::E4,
        ExperimentId::E5,
        ExperimentId::E6,
        ExperimentId::H,
    ];

    pub fn parse(name: &str) -> Result<ExperimentId, String> {
        match name.trim().to_ascii_uppercase().as_str() {
            "E1" => Ok(ExperimentId::E1),
            "E1B" => Ok(ExperimentId::E1b),
            "E2" => Ok(ExperimentId::E2),
            "E3" => Ok(ExperimentId::E3),
            "E4" => Ok(ExperimentId::E4),
            "E5" => Ok(ExperimentId::E5),
            "E6" => Ok(ExperimentId::E6),
            "H" => Ok(ExperimentId::H),
            n => Err(format!(
                "{n}: no such experiment (E1, E1b, E2, E3, E4, E5, E6, H)"
            )),
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    pub only: Vec<ExperimentId>,
    /// Teachings per set-up (default 5, as Table I; quick 2).
    pub reps: Option<usize>,
    /// The first seed; teaching k of a set-up uses seed + k.
    pub seed: u64,
    /// A reduced version of every experiment (fewer teachings, executions and set-ups).
    pub quick: bool,
    pub out: PathBuf,
    pub workers: usize,
    pub keep_logs: bool,
    /// The held-out set's seed (default [`HELD_OUT_SEED`]).
    pub held_out_seed: Option<u64>,
    /// Draw the held-out starts anywhere around the object
    /// ([`HeldOutRange::wide_starts`](crate::scenarios::HeldOutRange::wide_starts)), not 20 cm
    /// from it at the grocery start's height.
    pub held_out_wide_starts: bool,
    /// The teacher model of every teaching; E5's participants vary it.
    pub teacher: fluentpick_demo::person::Temperament,
}

/// The held-out set reported by default. The teacher's corrections were developed on other
/// sets (seed 1 000 001 among them); this one was drawn after, and is kept out of tuning.
pub const HELD_OUT_SEED: u64 = 2_000_001;

impl Options {
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Options {
            only: ExperimentId::BUILT.to_vec(),
            reps: None,
            seed: 1,
            quick: false,
            out: out.into(),
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
            keep_logs: false,
            held_out_seed: None,
            held_out_wide_starts: false,
            teacher: fluentpick_demo::person::Temperament::default(),
        }
    }

    pub(crate) fn reps(&self) -> usize {
        self.reps.unwrap_or(if self.quick { 2 } else { 5 })
    }

    pub(crate) fn executions(&self) -> usize {
        if self.quick { 3 } else { 10 }
    }

    pub(crate) fn held_out(&self) -> usize {
        if self.quick { 2 } else { 20 }
    }

    pub(crate) fn positions(&self) -> usize {
        if self.quick { 3 } else { 20 }
    }

    /// E5's participants, and the simulated time each may teach for (s; the paper's 10 min).
    pub(crate) fn participants(&self) -> usize {
        if self.quick { 2 } else { 10 }
    }

    pub(crate) fn study_budget_s(&self) -> f64 {
        if self.quick { 120.0 } else { 600.0 }
    }

    /// E1b's executions of each policy, unperturbed and perturbed (the paper's 20).
    pub(crate) fn ablation_executions(&self) -> usize {
        if self.quick { 3 } else { 20 }
    }

    pub(crate) fn demo(&self, scenario: fluentpick_sim::Scenario, seed: u64) -> DemoOptions {
        let mut d = DemoOptions::new(scenario, "");
        d.seed = Some(seed);
        d.autonomous_runs = self.executions();
        d.temperament = self.teacher.clone();
        d
    }
}
