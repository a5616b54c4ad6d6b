//! The node contract: what every fluentpick node is to the code that runs it.
//!
//! A node reads some LCM channels and writes others ([`Ports`]), and does one step of work at an
//! injected time ([`Node::step`]). Nothing else about it matters to a runner, so the same node
//! runs
//!
//! - live on wall time, on its own or with others in one thread ([`live::run_live`]),
//! - in lockstep on simulated time, every node once per tick in a fixed order
//!   ([`lockstep::Lockstep`]), and
//! - in log replay, fed a recorded log's messages on the log's clock.
//!
//! The crate holds only the contract and the two runners, so every node can depend on it.

pub mod commander;
pub mod live;
pub mod lockstep;

pub use live::{LiveStats, run_live};
pub use lockstep::Lockstep;

/// Any error a node's step can end with; the runner stops and reports it with the node's name.
pub type NodeError = Box<dyn std::error::Error + Send + Sync>;

/// The channels a node reads and writes, by their names on the bus (from its configuration).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Ports {
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
}

impl Ports {
    pub fn new<I: Into<String>, O: Into<String>>(
        inputs: impl IntoIterator<Item = I>,
        outputs: impl IntoIterator<Item = O>,
    ) -> Self {
        Self {
            inputs: inputs.into_iter().map(Into::into).collect(),
            outputs: outputs.into_iter().map(Into::into).collect(),
        }
    }
}

/// A node: reads its input channels, steps its pure core at `now_us`, publishes what it returns.
pub trait Node {
    /// The node's name (`franka-shim`, `attractor`, ...), in logs and errors.
    fn name(&self) -> &str;

    /// The channels it reads and writes.
    fn ports(&self) -> Ports;

    /// How often a runner steps it, µs: live on the wall clock, in lockstep and replay on the
    /// simulated one ([`lockstep::due`]).
    fn period_us(&self) -> i64;

    /// Whether a live runner must wake it on time to the microsecond (a 1 kHz control loop)
    /// rather than to the scheduler's usual precision.
    fn needs_precise_timing(&self) -> bool {
        false
    }

    /// One step at `now_us` (wall or simulated time, µs).
    fn step(&mut self, now_us: i64) -> Result<(), NodeError>;

    /// Called once when a runner stops: finish what must not be lost (a fit still running).
    fn finish(&mut self, _now_us: i64) -> Result<(), NodeError> {
        Ok(())
    }
}

impl<N: Node + ?Sized> Node for Box<N> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn ports(&self) -> Ports {
        (**self).ports()
    }
    fn period_us(&self) -> i64 {
        (**self).period_us()
    }
    fn needs_precise_timing(&self) -> bool {
        (**self).needs_precise_timing()
    }
    fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
        (**self).step(now_us)
    }
    fn finish(&mut self, now_us: i64) -> Result<(), NodeError> {
        (**self).finish(now_us)
    }
}

/// A node's step failed: which node, when, and why.
#[derive(Debug)]
pub struct StepFailure {
    pub node: String,
    pub now_us: i64,
    pub error: NodeError,
}

impl std::fmt::Display for StepFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "node {} at t={} µs: {}",
            self.node, self.now_us, self.error
        )
    }
}

impl std::error::Error for StepFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(self.error.as_ref())
    }
}

impl StepFailure {
    fn new(node: &dyn Node, now_us: i64, error: NodeError) -> Self {
        Self {
            node: node.name().to_string(),
            now_us,
            error,
        }
    }
}
