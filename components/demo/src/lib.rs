//! The end-to-end teaching demo in lockstep simulation.

pub mod lockstep;
pub mod plot;
