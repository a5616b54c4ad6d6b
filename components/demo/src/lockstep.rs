//! Lockstep: every node of the system stepped in one thread in simulated time, 1 ms per tick,
//! as fast as the CPU allows. Nodes talk over one memq bus, which delivers at publish time, and
//! step in a fixed order, so a run is a pure function of its seed.

/// A node that can be driven by simulated time. Each paces itself (the shim acts every tick, the
/// attractor every 10 ms); stepping a node that has nothing to do must be cheap.
pub trait Stepped {
    fn name(&self) -> &str;
    fn step(&mut self, now_us: i64) -> anyhow::Result<()>;
}

pub struct Lockstep {
    now_us: i64,
    tick_us: i64,
    nodes: Vec<Box<dyn Stepped>>,
}

impl std::fmt::Debug for Lockstep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = self.nodes.iter().map(|n| n.name()).collect();
        f.debug_struct("Lockstep")
            .field("now_us", &self.now_us)
            .field("nodes", &names)
            .finish()
    }
}

impl Lockstep {
    /// `tick_us`: the finest rate any node needs (the shim's 1 kHz: 1000 µs).
    pub fn new(start_us: i64, tick_us: i64) -> Self {
        Self {
            now_us: start_us,
            tick_us: tick_us.max(1),
            nodes: Vec::new(),
        }
    }

    /// Nodes step in the order they were added, every tick.
    pub fn add(&mut self, node: Box<dyn Stepped>) {
        self.nodes.push(node);
    }

    pub fn now_us(&self) -> i64 {
        self.now_us
    }

    /// One tick: every node steps at the current time, then time advances.
    pub fn tick(&mut self) -> anyhow::Result<()> {
        for node in &mut self.nodes {
            node.step(self.now_us)
                .map_err(|e| e.context(format!("node {} at t={} µs", node.name(), self.now_us)))?;
        }
        self.now_us += self.tick_us;
        Ok(())
    }

    /// Ticks until `done` says so or `limit_us` of simulated time has passed; true if `done`.
    pub fn run_until(
        &mut self,
        limit_us: i64,
        mut done: impl FnMut(i64) -> bool,
    ) -> anyhow::Result<bool> {
        let end = self.now_us.saturating_add(limit_us);
        while self.now_us < end {
            self.tick()?;
            if done(self.now_us) {
                return Ok(true);
            }
        }
        Ok(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;
    use std::rc::Rc;

    struct Probe {
        name: String,
        seen: Rc<RefCell<Vec<(String, i64)>>>,
    }

    impl Stepped for Probe {
        fn name(&self) -> &str {
            &self.name
        }
        fn step(&mut self, now_us: i64) -> anyhow::Result<()> {
            self.seen.borrow_mut().push((self.name.clone(), now_us));
            Ok(())
        }
    }

    #[test]
    fn steps_every_node_in_order_each_tick() {
        let seen = Rc::new(RefCell::new(Vec::new()));
        let mut ls = Lockstep::new(0, 1000);
        for name in ["shim", "attractor"] {
            ls.add(Box::new(Probe {
                name: name.into(),
                seen: seen.clone(),
            }));
        }
        let done = ls.run_until(10_000, |now| now >= 3000).unwrap();
        assert!(done);
        let got = seen.borrow().clone();
        let want: Vec<(String, i64)> = [0, 1000, 2000]
            .iter()
            .flat_map(|&t| [("shim".to_string(), t), ("attractor".to_string(), t)])
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn run_until_stops_at_the_limit_and_reports_errors() {
        struct Failing;
        impl Stepped for Failing {
            fn name(&self) -> &str {
                "failing"
            }
            fn step(&mut self, now_us: i64) -> anyhow::Result<()> {
                anyhow::ensure!(now_us < 2000, "broke");
                Ok(())
            }
        }
        let mut ls = Lockstep::new(0, 1000);
        assert!(!ls.run_until(1500, |_| false).unwrap());
        assert_eq!(ls.now_us(), 2000);
        ls.add(Box::new(Failing));
        let err = ls.tick().unwrap_err();
        assert!(format!("{err:#}").contains("node failing at t=2000"));
    }
}
