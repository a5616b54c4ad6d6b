//! fluentpick's LCM message types, generated at build time from the `.lcm` files in
//! `lcmtypes/fluentpick/` by `lcm-codegen`.
//!
//! One module per LCM package: `fluentpick.franka_state_t` is [`fluentpick::FrankaState`].
//! Fields keep their `.lcm` names (Rust keywords as raw identifiers), consts are associated
//! consts, fixed dimensions are arrays and variable ones `Vec`s. Every type implements
//! [`fluentpick_lcm::Message`]; [`registry`] finds a type by fingerprint for tools, and
//! [`channels`] is the table of the data flow's channels and their types.

include!(concat!(env!("OUT_DIR"), "/messages.rs"));

pub mod channels;
pub mod registry;
#[doc(hidden)]
pub mod sample;

pub use fluentpick_lcm::Message;
