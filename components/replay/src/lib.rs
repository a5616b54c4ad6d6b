//! Log-playback regression: replay a node against an LCM log and compare what it publishes
//! with what the log recorded.

pub mod compare;
pub mod playback;
