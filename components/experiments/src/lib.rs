//! The paper's experiments (Sec. V of Mészáros, Franzese and Kober, RA-L 2022) in lockstep
//! simulation, side by side with its figures, and a held-out set of scenarios the scripted
//! teacher was never tuned on. Each teaching is a whole `fluentpick demo` flow: the nodes
//! through their one wiring, the teacher acting only through the bus.
//!
//! Built: E1 (Table I, Fig. 2's correction time per round), E1b (the ablation of the
//! uncertainty-minimising term, with perturbed starts and the distance to the demonstration),
//! E2 (the baseline comparison: the object moved across one demonstration, the DMP baseline
//! with τ adaptation, MUDS V1 and V2), E3 (Table II, new demonstrations and the source policy
//! adapted), E4 (new object positions for policies taught once, with the person guiding back),
//! E6 (the gripper scheduler's anticipation under the paper's and wider delays), E5 (a
//! simulated user study) and H (held out). The report's pictures (`pictures`): Fig. 2 by
//! aspect, E4's positions and the first E1 teaching's paths round by round.

pub mod experiments;
pub mod options;
pub mod paths;
pub mod pictures;
pub mod plan;
pub mod report;
pub mod runner;
pub mod scenarios;
pub mod stats;
pub mod tables;
pub mod teachers;
pub mod teachings;

pub use experiments::run;
pub use options::{ExperimentId, Options};
pub use tables::Report;
