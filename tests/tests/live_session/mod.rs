//! The scripted person of the live-session tests, shared (not copied) by them.

use fluentpick_lcm::{Lcm, TypedSubscription};
use fluentpick_msgs::channels;
use fluentpick_msgs::fluentpick::{FrankaState, MudsStatus, SimHand, Teleop};
use std::cell::Cell;
use std::time::{Duration, Instant};

/// The person's pad on the bus at 100 Hz, with the dead-man held.
pub struct Pad<'a> {
    lcm: &'a Lcm,
    seq: Cell<i32>,
    /// The press being held: repeated under its sequence for 200 ms, as the pad teacher does,
    /// so a lost datagram does not lose it.
    held: Cell<(i8, Instant)>,
}

impl<'a> Pad<'a> {
    pub fn new(lcm: &'a Lcm) -> Self {
        Pad {
            lcm,
            seq: Cell::new(0),
            held: Cell::new((Teleop::CMD_NONE, Instant::now())),
        }
    }

    /// One pad message: a command press, and the gripper button (-1 closes one width step).
    pub fn send(&self, command: i8, gripper_step: i8) -> Result<(), String> {
        if command != Teleop::CMD_NONE {
            self.seq.set(self.seq.get() + 1);
            self.held.set((command, Instant::now()));
        }
        let (h, since) = self.held.get();
        let command = if since.elapsed() < Duration::from_millis(200) {
            h
        } else {
            Teleop::CMD_NONE
        };
        let t = Teleop {
            utime: fluentpick_lcm::now_utime(),
            connected: true,
            deadman: true,
            command,
            command_sequence: self.seq.get(),
            gripper_step,
            ..Teleop::default()
        };
        self.lcm
            .publish(channels::TELEOP.name, &t)
            .map_err(|e| e.to_string())
    }

    /// For `secs`, at 100 Hz: `each` is told the fraction of the time gone and says what the
    /// gripper button does.
    pub fn during(
        &self,
        secs: f64,
        each: &dyn Fn(f64) -> Result<i8, String>,
    ) -> Result<(), String> {
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < secs {
            let gripper = each(t0.elapsed().as_secs_f64() / secs)?;
            self.send(Teleop::CMD_NONE, gripper)?;
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }

    /// Idle presses for `secs`.
    pub fn idle(&self, secs: f64) -> Result<(), String> {
        self.during(secs, &|_| Ok(0))
    }

    /// Sends the robot to the start, lets it execute for `execute_s` and stops it; returns the
    /// bus time of the execute press.
    pub fn go_to_start_and_execute(&self, execute_s: f64) -> Result<i64, String> {
        self.send(Teleop::CMD_GO_TO_START, 0)?;
        self.idle(2.0)?;
        let pressed = fluentpick_lcm::now_utime();
        self.send(Teleop::CMD_EXECUTE, 0)?;
        self.idle(execute_s)?;
        self.send(Teleop::CMD_STOP, 0)?;
        self.idle(0.3)?;
        Ok(pressed)
    }
}

fn first_state(lcm: &Lcm) -> Result<FrankaState, String> {
    let state: TypedSubscription<FrankaState> = lcm
        .subscribe_typed(channels::FRANKA_STATE.name)
        .map_err(|e| e.to_string())?;
    state
        .recv_timeout(Duration::from_secs(10))
        .map(|(_, s)| s)
        .ok_or_else(|| "no FRANKA_STATE from the shim".to_string())
}

/// The person: waits for the robot, demonstrates a 12 cm reach with the hand while recording
/// (closing the gripper on the way, as on an object), waits for the fit, sends the robot to the
/// start and lets it execute. Returns the bus time of the execute press.
pub fn teach(lcm: &Lcm) -> Result<i64, String> {
    let status: TypedSubscription<MudsStatus> = lcm
        .subscribe_typed(channels::MUDS_STATUS.name)
        .map_err(|e| e.to_string())?;
    let start = first_state(lcm)?.position;
    let pad = Pad::new(lcm);
    let hand = |active: bool, s: f64| -> Result<(), String> {
        let h = SimHand {
            utime: fluentpick_lcm::now_utime(),
            active,
            target_position: [
                start[0] + 0.12 * s,
                start[1] + 0.04 * s,
                start[2] - 0.05 * s,
            ],
            stiffness: 400.0,
            max_force: 40.0,
            ..Default::default()
        };
        lcm.publish(channels::SIM_HAND.name, &h)
            .map_err(|e| e.to_string())
    };
    pad.idle(0.3)?;
    pad.send(Teleop::CMD_RECORD_START, 0)?;
    // Three presses of "close" from 70 % of the way: 8 cm to 5 cm, past the scheduler's 7 cm.
    let presses = Cell::new(0);
    pad.during(2.0, &|s| {
        hand(true, (s * 1.2).min(1.0))?;
        let press = s >= 0.7 && presses.get() < 3;
        presses.set(presses.get() + i32::from(press));
        Ok(if press { -1 } else { 0 })
    })?;
    pad.send(Teleop::CMD_RECORD_STOP, 0)?;
    hand(false, 1.0)?;
    // The fit runs on a thread: wait until the attractor is idle again.
    let t0 = Instant::now();
    loop {
        pad.send(Teleop::CMD_NONE, 0)?;
        // Letting go is repeated too: one lost release would leave the hand pulling.
        hand(false, 1.0)?;
        std::thread::sleep(Duration::from_millis(10));
        let phase = status.latest().map(|(_, s)| s.phase);
        if phase == Some(MudsStatus::PHASE_IDLE) && t0.elapsed() > Duration::from_millis(300) {
            break;
        }
        if t0.elapsed() > Duration::from_secs(20) {
            return Err(format!("the fit never ended (phase {phase:?})"));
        }
    }
    pad.go_to_start_and_execute(2.5)
}

/// The person on a robot taught before: waits for it, sends it to the start and lets it execute
/// the saved policies. Returns the bus time of the execute press.
#[allow(dead_code)] // not every test binary that shares this module executes saved policies
pub fn execute_saved(lcm: &Lcm, execute_s: f64) -> Result<i64, String> {
    first_state(lcm)?;
    let pad = Pad::new(lcm);
    pad.idle(0.5)?;
    pad.go_to_start_and_execute(execute_s)
}
