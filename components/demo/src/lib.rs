//! The end-to-end teaching demo in lockstep simulation: every node of `fluentpick-system`
//! and the scripted teacher (`person`), stepped by `fluentpick_node::Lockstep` over one memq bus.

pub mod figures;
pub mod flow;
pub mod person;
pub mod picks;
pub mod plot;
