//! The one live runner: steps a set of nodes on wall time, each when its [`Schedule`] says, in
//! one thread, until told to stop. `fluentpick run NODE` runs one node with it and `fluentpick
//! up` all of them.

use crate::{Node, StepFailure};
use fluentpick_lcm::{Schedule, now_utime};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How a node's live steps kept to time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LiveStats {
    pub node: String,
    pub steps: u64,
    /// µs past the step's deadline, p50 / p99 / max.
    pub lateness_p50_us: f64,
    pub lateness_p99_us: f64,
    pub lateness_max_us: f64,
    /// Steps that started a whole period late or more (the schedule then re-anchors).
    pub overruns: u64,
}

/// Before a precise node's deadline the runner sleeps to this much short of it and spins the
/// rest: a sleep alone wakes up to ~100 µs late, too coarse for a 1 kHz loop.
const SPIN: Duration = Duration::from_micros(150);
/// Lateness samples kept per node for the percentiles (about an hour at 1 kHz).
const MAX_SAMPLES: usize = 1 << 22;

struct Paced<'a> {
    node: &'a mut dyn Node,
    schedule: Schedule,
    late_us: Vec<f64>,
    stats: LiveStats,
}

/// Steps `nodes` on wall time until `stop` is set or `max` has passed, then calls every node's
/// [`Node::finish`]. A node's step runs when its period is due; between steps the thread
/// sleeps to the earliest deadline (spinning its last [`SPIN`] when that node needs precise
/// timing). A step that fails stops the run and is returned with the node's name.
pub fn run_live(
    nodes: &mut [&mut dyn Node],
    stop: &AtomicBool,
    max: Option<Duration>,
) -> Result<Vec<LiveStats>, StepFailure> {
    let begin = Instant::now();
    let start_us = now_utime();
    let mut paced: Vec<Paced> = nodes
        .iter_mut()
        .map(|n| Paced {
            // On the multiples of the period, as lockstep and replay step it
            // (`lockstep::due`): a live log replays with the node stepped when it was.
            schedule: {
                let s = Schedule::every_us(n.period_us());
                let first = s.next_multiple(start_us);
                s.first_at(first)
            },
            stats: LiveStats {
                node: n.name().to_string(),
                ..LiveStats::default()
            },
            late_us: Vec::new(),
            node: &mut **n,
        })
        .collect();
    while !stop.load(Ordering::Relaxed) && max.is_none_or(|m| begin.elapsed() < m) {
        for p in paced.iter_mut() {
            let now = now_utime();
            let deadline = p.schedule.next_us().unwrap_or(now);
            if !p.schedule.due(now) {
                continue;
            }
            let late = now.saturating_sub(deadline).max(0);
            if p.late_us.len() < MAX_SAMPLES {
                p.late_us.push(late as f64);
            }
            if late >= p.schedule.period_us() {
                p.stats.overruns += 1;
            }
            p.node
                .step(now)
                .map_err(|e| StepFailure::new(&*p.node, now, e))?;
            p.stats.steps += 1;
        }
        wait_for_next(&paced);
    }
    let now = now_utime();
    for p in paced.iter_mut() {
        p.node
            .finish(now)
            .map_err(|e| StepFailure::new(&*p.node, now, e))?;
    }
    Ok(paced.into_iter().map(finish_stats).collect())
}

/// Sleeps until the earliest deadline of any node (spinning the end for a precise one).
fn wait_for_next(paced: &[Paced]) {
    let Some((next, precise)) = paced
        .iter()
        .filter_map(|p| {
            p.schedule
                .next_us()
                .map(|t| (t, p.node.needs_precise_timing()))
        })
        .min_by_key(|&(t, _)| t)
    else {
        return;
    };
    let wait_us = next.saturating_sub(now_utime());
    if wait_us <= 0 {
        return;
    }
    // Never sleep past a second: a clock that jumped is caught at the next check.
    let wait = Duration::from_micros(wait_us.min(1_000_000) as u64);
    if !precise {
        std::thread::sleep(wait);
        return;
    }
    let until = Instant::now() + wait;
    if wait > SPIN + Duration::from_micros(50) {
        std::thread::sleep(wait - SPIN);
    }
    while Instant::now() < until {
        std::hint::spin_loop();
    }
}

fn finish_stats(mut p: Paced) -> LiveStats {
    p.late_us.sort_by(f64::total_cmp);
    if let Some(&max) = p.late_us.last() {
        let q = |f: f64| p.late_us[((p.late_us.len() - 1) as f64 * f).round() as usize];
        p.stats.lateness_p50_us = q(0.5);
        p.stats.lateness_p99_us = q(0.99);
        p.stats.lateness_max_us = max;
    }
    p.stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NodeError, Ports};

    struct Counting {
        name: &'static str,
        period_us: i64,
        steps: Vec<i64>,
        finished: bool,
        fail_after: usize,
    }

    impl Counting {
        fn new(name: &'static str, period_us: i64) -> Self {
            Self {
                name,
                period_us,
                steps: Vec::new(),
                finished: false,
                fail_after: usize::MAX,
            }
        }
    }

    impl Node for Counting {
        fn name(&self) -> &str {
            self.name
        }
        fn ports(&self) -> Ports {
            Ports::default()
        }
        fn period_us(&self) -> i64 {
            self.period_us
        }
        fn needs_precise_timing(&self) -> bool {
            self.period_us <= 1000
        }
        fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
            if self.steps.len() >= self.fail_after {
                return Err("gave up".into());
            }
            self.steps.push(now_us);
            Ok(())
        }
        fn finish(&mut self, _now_us: i64) -> Result<(), NodeError> {
            self.finished = true;
            Ok(())
        }
    }

    #[test]
    fn each_node_steps_at_its_own_rate_and_finishes() {
        let mut fast = Counting::new("fast", 1000);
        let mut slow = Counting::new("slow", 20_000);
        let stop = AtomicBool::new(false);
        let stats = run_live(
            &mut [&mut fast, &mut slow],
            &stop,
            Some(Duration::from_millis(300)),
        )
        .unwrap();
        assert!(fast.finished && slow.finished);
        // 300 steps and 15 at the nominal rates; a loaded machine loses some, never gains.
        assert!(
            (150..=302).contains(&fast.steps.len()),
            "{}",
            fast.steps.len()
        );
        assert!(
            (10..=17).contains(&slow.steps.len()),
            "{}",
            slow.steps.len()
        );
        // A late step is followed by one on its own deadline (a shorter gap), never by a burst
        // that catches up.
        let gaps: Vec<i64> = slow.steps.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(gaps.iter().all(|&g| g >= 20_000 / 2), "{gaps:?}");
        // On the multiples of the period (as lockstep and replay step it), give or take the
        // wake-up lateness: most steps within 3 ms after one, or within the schedule's slack
        // (a twentieth of the period) before it.
        let on_phase = slow
            .steps
            .iter()
            .filter(|t| {
                let r = t.rem_euclid(20_000);
                r < 3000 || 20_000 - r <= 20_000 / 20
            })
            .count();
        assert!(on_phase * 2 > slow.steps.len(), "{:?}", slow.steps);
        assert_eq!(stats[0].node, "fast");
        assert_eq!(stats[0].steps, fast.steps.len() as u64);
        assert!(stats[0].lateness_p50_us <= stats[0].lateness_max_us);
    }

    #[test]
    fn a_set_stop_flag_runs_nothing_but_finish() {
        let mut n = Counting::new("n", 1000);
        let stop = AtomicBool::new(true);
        run_live(&mut [&mut n], &stop, None).unwrap();
        assert!(n.steps.is_empty() && n.finished);
    }

    #[test]
    fn a_failing_step_ends_the_run_with_the_node_named() {
        let mut n = Counting::new("picky", 1000);
        n.fail_after = 3;
        let stop = AtomicBool::new(false);
        let err = run_live(&mut [&mut n], &stop, Some(Duration::from_secs(5))).unwrap_err();
        assert_eq!(err.node, "picky");
        assert!(err.to_string().contains("gave up"));
        assert_eq!(n.steps.len(), 3);
    }
}
