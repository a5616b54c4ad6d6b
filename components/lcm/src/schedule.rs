//! Deadline pacing of a node's periodic publications on injected time: the one rule every
//! node's core uses for its rates.

/// Fires once per period. The next deadline is the last one plus a period (not "now plus a
/// period"), so ticks that arrive a little late do not stretch the rate, and a tick a little
/// early (1/20 of a period, at most [`MAX_SLACK_US`]) counts as on time: a live loop that ticks
/// at exactly the period wakes microseconds early or late, and with "now plus a period" every
/// early tick was skipped (65 Hz instead of 100). Lockstep ticks (1 ms apart, on the deadlines)
/// never fire early, because the slack is below their spacing.
#[derive(Debug, Clone)]
pub struct Schedule {
    period_us: i64,
    next_us: Option<i64>,
}

/// Periods are kept in [1 µs, 1 h]: an unvalidated rate (0, NaN, negative) must not overflow.
const MAX_PERIOD_US: i64 = 3_600_000_000;

/// The most a tick may come before its deadline and still fire, µs: half the 1 ms step of the
/// nodes' loops, so a 10 Hz output in lockstep fires on its deadline, not a step before it.
pub const MAX_SLACK_US: i64 = 500;

impl Schedule {
    pub fn new(rate_hz: f64) -> Self {
        let period = 1e6 / rate_hz;
        let period_us = if period.is_finite() && period > 0.0 {
            (period.round() as i64).clamp(1, MAX_PERIOD_US)
        } else {
            MAX_PERIOD_US
        };
        Self {
            period_us,
            next_us: None,
        }
    }

    /// Deadlines `period_us` apart (kept in [1 µs, 1 h]).
    pub fn every_us(period_us: i64) -> Self {
        Self {
            period_us: period_us.clamp(1, MAX_PERIOD_US),
            next_us: None,
        }
    }

    /// The first deadline at `first_us` instead of the first tick: to put a schedule on a phase
    /// (a live runner's nodes step at multiples of their periods, as lockstep steps them).
    pub fn first_at(mut self, first_us: i64) -> Self {
        self.next_us = Some(first_us);
        self
    }

    /// The first multiple of the period at or after `now_us`.
    pub fn next_multiple(&self, now_us: i64) -> i64 {
        let p = self.period_us;
        now_us
            .div_euclid(p)
            .saturating_add((now_us.rem_euclid(p) != 0) as i64)
            .saturating_mul(p)
    }

    pub fn period_us(&self) -> i64 {
        self.period_us
    }

    /// The next deadline (`None` before the first tick, which always fires).
    pub fn next_us(&self) -> Option<i64> {
        self.next_us
    }

    /// Whether the output is due at `now_us`; if so, the next deadline is set. The first call fires.
    pub fn due(&mut self, now_us: i64) -> bool {
        let p = self.period_us;
        let slack = (p / 20).min(MAX_SLACK_US);
        let deadline = self.next_us.unwrap_or(now_us);
        let early = deadline.saturating_sub(now_us);
        if early > slack && early <= p + slack {
            return false;
        }
        let following = deadline.saturating_add(p);
        // A whole period behind (a stall): re-anchor to now rather than fire a burst to catch
        // up. Far ahead of the deadline, the clock went back: re-anchor rather than go silent.
        self.next_us = Some(if following <= now_us || early > p + slack {
            now_us.saturating_add(p)
        } else {
            following
        });
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fired(s: &mut Schedule, ticks: impl IntoIterator<Item = i64>) -> Vec<i64> {
        ticks.into_iter().filter(|&t| s.due(t)).collect()
    }

    #[test]
    fn lockstep_ticks_fire_on_the_deadlines() {
        let mut s = Schedule::new(100.0);
        let got = fired(&mut s, (0..=50).map(|ms| 1_000_000 + ms * 1000));
        let want: Vec<i64> = (0..=5).map(|k| 1_000_000 + k * 10_000).collect();
        assert_eq!(got, want);
    }

    #[test]
    fn ticks_a_little_early_are_on_time() {
        // Every tick 5 µs early: the old "now + period" rule fired every other one.
        let mut s = Schedule::new(100.0);
        let got = fired(&mut s, (0..100).map(|k| k * 10_000 - 5 * (k % 2)));
        assert_eq!(got.len(), 100);
    }

    #[test]
    fn slow_rates_in_lockstep_fire_on_their_deadlines() {
        for rate in [10.0, 20.0, 50.0] {
            let mut s = Schedule::new(rate);
            let got = fired(&mut s, (0..=300).map(|ms| ms * 1000));
            let period = (1e6 / rate) as i64;
            let want: Vec<i64> = (0..=300_000 / period).map(|k| k * period).collect();
            assert_eq!(got, want, "{rate} Hz");
        }
    }

    #[test]
    fn a_schedule_put_on_the_multiples_of_its_period_keeps_them() {
        let s = Schedule::every_us(10_000);
        assert_eq!(s.next_multiple(1_234_567), 1_240_000);
        assert_eq!(s.next_multiple(1_240_000), 1_240_000);
        assert_eq!(s.next_multiple(-5), 0);
        let mut s = s.first_at(1_240_000);
        assert!(!s.due(1_234_567), "before the first deadline");
        let got = fired(&mut s, (1_235..1_275).map(|ms| ms * 1000 + 37));
        assert_eq!(got, [1_240_037, 1_250_037, 1_260_037, 1_270_037]);
    }

    #[test]
    fn a_late_tick_keeps_the_phase() {
        let mut s = Schedule::new(100.0);
        assert!(s.due(0));
        assert!(s.due(13_000), "3 ms late");
        assert!(!s.due(19_000));
        assert!(s.due(20_000), "the next deadline is 20 ms, not 23");
    }

    #[test]
    fn a_stall_re_anchors_instead_of_bursting() {
        let mut s = Schedule::new(100.0);
        assert!(s.due(0));
        // 95 ms without a tick, then 1 ms ticks: one command, the next a period later.
        let got = fired(&mut s, (95..=120).map(|ms| ms * 1000));
        assert_eq!(got, [95_000, 105_000, 115_000]);
    }

    #[test]
    fn a_clock_that_jumps_back_keeps_firing() {
        let mut s = Schedule::new(100.0);
        assert!(s.due(10_000_000));
        assert!(s.due(5_000_000), "1 s back: fire and re-anchor");
        assert!(!s.due(5_005_000));
        assert!(s.due(5_010_000));
    }

    #[test]
    fn bad_rates_do_not_overflow() {
        for rate in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e12] {
            let mut s = Schedule::new(rate);
            assert!(s.due(i64::MAX - 1));
            s.due(i64::MAX);
            assert!(s.due(i64::MIN), "{rate}");
            s.due(0);
        }
    }
}
