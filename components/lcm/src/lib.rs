//! Pure-Rust LCM, wire-compatible with lcm-proj/lcm 1.5.
//!
//! - [`codec`]: the LCM binary encoding that generated message types implement.

pub mod codec;

pub use codec::{DecodeError, EncodeError, Message, Reader};
