//! A fixed-rate tick on absolute deadlines.
//!
//! Deadlines are `origin + n * period`, so sleep overshoot does not accumulate into drift and a
//! configured clock skew is exact over a long run. After a long stall (the host was busy) the
//! grid restarts from now instead of bursting through the missed ticks.

use std::time::{Duration, Instant};

/// Ticks behind schedule after which the grid restarts rather than catching up.
const MAX_BEHIND: f64 = 20.0;

#[derive(Debug)]
pub(crate) struct Ticker {
    origin: Instant,
    period: f64,
    n: u64,
}

impl Ticker {
    /// A ticker with `period` seconds between ticks; the first tick is due at once.
    pub(crate) fn new(period: f64) -> Ticker {
        Ticker {
            origin: Instant::now(),
            period,
            n: 0,
        }
    }

    /// Sleeps until the next tick is due.
    pub(crate) fn wait(&mut self) {
        self.n += 1;
        let deadline = self.origin + Duration::from_secs_f64(self.period * self.n as f64);
        let now = Instant::now();
        if deadline > now {
            std::thread::sleep(deadline - now);
        } else if (now - deadline).as_secs_f64() > MAX_BEHIND * self.period {
            self.origin = now;
            self.n = 0;
        }
    }
}
