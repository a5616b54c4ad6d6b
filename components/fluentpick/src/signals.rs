//! SIGINT/SIGTERM as a stop flag, the one way every long-running command stops.

use anyhow::Context;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// A flag set by SIGINT/SIGTERM; a second signal while it is set exits at once (for tools such
/// as the recorder or the bridge, where a stuck shutdown should not keep the terminal).
pub fn stop_on_signals() -> anyhow::Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 130, stop.clone())?;
        signal_hook::flag::register(sig, stop.clone())?;
    }
    Ok(stop)
}

/// A flag set by SIGINT/SIGTERM, every signal only asking to stop: the nodes always stop
/// cleanly (the shim holds the robot, the attractor finishes its save).
pub fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).context("installing the signal handler")?;
    }
    Ok(stop)
}
