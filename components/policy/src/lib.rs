//! The MUDS policy core: Gaussian processes, minimum-uncertainty inference, corrections and the
//! DMP baseline; pure math, no I/O (except [`persist`]'s file read and atomic write).
//!
//! See docs/POLICY.md for the method as implemented and where it departs from the paper.

// Index loops read best in the numeric kernels (several arrays share one index).
#![allow(clippy::needless_range_loop)]

pub mod demo;
pub mod error;
pub mod fit;
pub mod gp;
pub mod kernel;
mod linalg;
pub mod optimize;
pub mod table;

pub use error::{PolicyError, Result};
pub use fit::{FitOptions, FitResult, fit, lml_and_grad};
pub use gp::{Gp, GpWorkspace, QueryStats};
pub use kernel::{Bounds, Hyper, JITTER};
pub mod bench_data;
pub mod dmp;
pub mod frames;
pub mod muds;
pub mod orientation;
pub mod persist;

pub use demo::{DemoSample, Demonstration, ResampleOptions};
pub use dmp::{Dmp, DmpCommand, DmpConfig};
pub use frames::{FramedPolicy, WorldCommand, convert};
pub use muds::{AttractorMode, Correction, MudsCommand, MudsConfig, MudsPolicy};

/// The pose and linear-algebra crates of the public API, re-exported so callers use the same versions.
pub use glam;
pub use nalgebra;
