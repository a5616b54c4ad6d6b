//! Helpers shared by the robot tests.
#![allow(dead_code)]

use fluentpick_fci_sim::{SimRobot, SimRobotConfig, WireEventKind};
use franka::{RealtimeConfig, Robot, RobotState, Torques, motion_finished};

pub fn start() -> SimRobot {
    SimRobot::start(SimRobotConfig::default()).expect("start the simulated robot")
}

pub fn connect(sim: &SimRobot) -> Robot {
    Robot::new(&sim.address(), RealtimeConfig::Ignore).expect("connect to the simulated robot")
}

pub fn kinds(sim: &SimRobot) -> Vec<WireEventKind> {
    sim.events().into_iter().map(|e| e.kind).collect()
}

/// Index of the first event matching `pred`, panicking with the event list if there is none.
pub fn position(kinds: &[WireEventKind], pred: impl Fn(&WireEventKind) -> bool) -> usize {
    kinds
        .iter()
        .position(pred)
        .unwrap_or_else(|| panic!("missing event in {kinds:?}"))
}

pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Zero torques until `ms` of robot time have passed, then finish.
pub fn zero_for(ms: u64) -> impl FnMut(&RobotState, franka::Duration) -> Torques {
    let mut start = None;
    move |s, _| {
        let t0 = *start.get_or_insert(s.time.as_millis());
        let t = Torques::new([0.0; 7]);
        if s.time.as_millis() - t0 >= ms {
            motion_finished(t)
        } else {
            t
        }
    }
}

/// Waits up to a second for an event the server records on its own thread.
pub fn wait_for(sim: &SimRobot, pred: impl Fn(&WireEventKind) -> bool) -> Vec<WireEventKind> {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(1);
    loop {
        let kinds = kinds(sim);
        if kinds.iter().any(&pred) || std::time::Instant::now() > deadline {
            return kinds;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}
