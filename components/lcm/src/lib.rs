//! Pure-Rust LCM, wire-compatible with lcm-proj/lcm 1.5.
//!
//! - [`Lcm`]: a bus chosen by URL: `udpm://` (UDP multicast), `memq://` (in-process, delivered
//!   synchronously at publish time), `file://` (play or write an event log).
//! - [`codec`]: the LCM binary encoding that generated message types implement.
//! - [`log`]: the event-log format, reader (resynchronising after damage) and writer.
//! - [`udpm::wire`] and [`udpm::reassembly`]: the datagram formats and the pure fragment
//!   reassembler, public for tools and tests.
//! - [`Schedule`]: the deadline pacing of every node's periodic publications.
//! - [`netns`]: private network namespaces for multicast tests and benchmarks (Linux, root).

pub mod codec;
pub mod faults;
pub mod log;
#[cfg(target_os = "linux")]
pub mod netns;
pub mod udpm;

mod bus;
mod clock;
mod dispatch;
mod error;
mod file;
mod ratelimit;
mod schedule;
mod url;

pub use bus::{
    DEFAULT_QUEUE_CAPACITY, Lcm, Subscription, TypedSubscription, channel_regex, literal_channel,
};
pub use clock::now_utime;
pub use codec::{DecodeError, EncodeError, Message, Reader};
pub use dispatch::{BusStats, Payload, ReceivedMessage};
pub use error::LcmError;
pub use faults::Faults;
pub use ratelimit::RateLimit;
pub use schedule::{MAX_SLACK_US, Schedule};
pub use url::{DEFAULT_URL, FileMode, FileParams, UdpmParams, Url};
