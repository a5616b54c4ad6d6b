//! Lockstep: every node of a system stepped in one thread on simulated time, one tick at a time,
//! as fast as the CPU allows. Over a memq bus, which delivers at publish time, with the nodes in
//! a fixed order, a run is a pure function of its inputs and seeds.

use crate::{Node, StepFailure};

/// Whether a node with period `period_us` steps in the tick at `now_us`: when the tick
/// `(now - tick, now]` reaches a multiple of its period, as the live runner steps it at its own
/// rate. The phase is absolute, so a replay that starts anywhere steps a node when the run did.
/// A node whose period is not longer than the tick steps every tick.
pub fn due(now_us: i64, tick_us: i64, period_us: i64) -> bool {
    period_us <= tick_us || now_us.div_euclid(period_us) != (now_us - tick_us).div_euclid(period_us)
}

/// Simulated time and its tick. The nodes are passed to each [`tick`](Self::tick), so the
/// caller keeps them (and can look at them between ticks).
#[derive(Debug, Clone)]
pub struct Lockstep {
    now_us: i64,
    tick_us: i64,
}

impl Lockstep {
    /// `tick_us`: the finest rate any node needs (the shim's 1 kHz: 1000 µs).
    pub fn new(start_us: i64, tick_us: i64) -> Self {
        Self {
            now_us: start_us,
            tick_us: tick_us.max(1),
        }
    }

    pub fn now_us(&self) -> i64 {
        self.now_us
    }

    pub fn tick_us(&self) -> i64 {
        self.tick_us
    }

    /// One tick: every node that is [`due`] steps at the current time, in the order given, then
    /// time advances.
    pub fn tick(&mut self, nodes: &mut [&mut dyn Node]) -> Result<(), StepFailure> {
        for node in nodes.iter_mut() {
            if !due(self.now_us, self.tick_us, node.period_us()) {
                continue;
            }
            node.step(self.now_us)
                .map_err(|e| StepFailure::new(&**node, self.now_us, e))?;
        }
        self.now_us += self.tick_us;
        Ok(())
    }

    /// Tells every node the run is over (in order), at the current time.
    pub fn finish(&mut self, nodes: &mut [&mut dyn Node]) -> Result<(), StepFailure> {
        for node in nodes.iter_mut() {
            node.finish(self.now_us)
                .map_err(|e| StepFailure::new(&**node, self.now_us, e))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NodeError, Ports};
    use std::cell::RefCell;
    use std::rc::Rc;

    struct Probe {
        name: &'static str,
        seen: Rc<RefCell<Vec<(&'static str, i64)>>>,
        fail_from_us: i64,
        period_us: i64,
    }

    impl Node for Probe {
        fn name(&self) -> &str {
            self.name
        }
        fn ports(&self) -> Ports {
            Ports::default()
        }
        fn period_us(&self) -> i64 {
            self.period_us
        }
        fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
            if now_us >= self.fail_from_us {
                return Err("broke".into());
            }
            self.seen.borrow_mut().push((self.name, now_us));
            Ok(())
        }
    }

    fn probe(name: &'static str, seen: &Rc<RefCell<Vec<(&'static str, i64)>>>) -> Probe {
        Probe {
            name,
            seen: seen.clone(),
            fail_from_us: i64::MAX,
            period_us: 1000,
        }
    }

    #[test]
    fn a_slower_node_steps_in_the_ticks_that_reach_its_period() {
        let seen = Rc::new(RefCell::new(Vec::new()));
        let (mut fast, mut slow) = (probe("shim", &seen), probe("attractor", &seen));
        slow.period_us = 10_000;
        // Started off the period's phase: the phase is absolute, not the start's.
        let mut ls = Lockstep::new(3000, 1000);
        for _ in 0..25 {
            ls.tick(&mut [&mut fast, &mut slow]).unwrap();
        }
        let slow_at: Vec<i64> = seen
            .borrow()
            .iter()
            .filter(|(n, _)| *n == "attractor")
            .map(|&(_, t)| t)
            .collect();
        assert_eq!(slow_at, [10_000, 20_000]);
        assert_eq!(seen.borrow().len(), 25 + 2);
    }

    #[test]
    fn due_is_every_tick_that_reaches_a_multiple_of_the_period() {
        let ticks = |tick: i64, period: i64| -> Vec<i64> {
            (0..40)
                .map(|k| -5000 + k * tick)
                .filter(|&t| due(t, tick, period))
                .collect()
        };
        assert_eq!(ticks(1000, 10_000), [0, 10_000, 20_000, 30_000]);
        // A period that is not a multiple of the tick: the tick that passes its multiple.
        assert_eq!(ticks(1000, 2500)[..4], [-5000, -2000, 0, 3000]);
        // Periods up to the tick, zero and negative included, step every tick.
        for p in [-1, 0, 1, 1000] {
            assert_eq!(ticks(1000, p).len(), 40);
        }
    }

    #[test]
    fn steps_every_node_in_order_each_tick() {
        let seen = Rc::new(RefCell::new(Vec::new()));
        let (mut a, mut b) = (probe("shim", &seen), probe("attractor", &seen));
        let mut ls = Lockstep::new(0, 1000);
        for _ in 0..3 {
            ls.tick(&mut [&mut a, &mut b]).unwrap();
        }
        let want: Vec<(&str, i64)> = [0, 1000, 2000]
            .iter()
            .flat_map(|&t| [("shim", t), ("attractor", t)])
            .collect();
        assert_eq!(*seen.borrow(), want);
        assert_eq!(ls.now_us(), 3000);
    }

    #[test]
    fn a_failing_step_names_the_node_and_the_time_and_stops_the_tick() {
        let seen = Rc::new(RefCell::new(Vec::new()));
        let mut failing = probe("failing", &seen);
        failing.fail_from_us = 2000;
        let mut after = probe("after", &seen);
        let mut ls = Lockstep::new(0, 1000);
        ls.tick(&mut [&mut failing, &mut after]).unwrap();
        ls.tick(&mut [&mut failing, &mut after]).unwrap();
        let err = ls.tick(&mut [&mut failing, &mut after]).unwrap_err();
        assert_eq!(err.to_string(), "node failing at t=2000 µs: broke");
        assert_eq!(seen.borrow().last(), Some(&("after", 1000)));
        assert_eq!(ls.now_us(), 2000, "a failed tick does not advance time");
    }
}
