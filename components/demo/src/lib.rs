//! The end-to-end teaching demo in lockstep simulation.

pub mod figures;
pub mod flow;
pub mod lockstep;
pub mod person;
pub mod picks;
pub mod plot;
