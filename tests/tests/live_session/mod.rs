//! The scripted person of the live-session tests, shared (not copied) by them.

use fluentpick_lcm::{Lcm, TypedSubscription};
use fluentpick_msgs::channels;
use fluentpick_msgs::fluentpick::{FrankaState, MudsStatus, SimHand, Teleop};
use std::cell::Cell;
use std::time::{Duration, Instant};

/// The person: waits for the robot, demonstrates a 12 cm reach with the hand while recording
/// (closing the gripper on the way, as on an object), waits for the fit, sends the robot to the
/// start and lets it execute.
pub fn teach(lcm: &Lcm) -> Result<(), String> {
    let state: TypedSubscription<FrankaState> = lcm
        .subscribe_typed(channels::FRANKA_STATE.name)
        .map_err(|e| e.to_string())?;
    let status: TypedSubscription<MudsStatus> = lcm
        .subscribe_typed(channels::MUDS_STATUS.name)
        .map_err(|e| e.to_string())?;
    let start = state
        .recv_timeout(Duration::from_secs(10))
        .ok_or("no FRANKA_STATE from the shim")?
        .1
        .position;
    let seq = Cell::new(0);
    // The press being held: repeated under its sequence for 200 ms, as the pad teacher does, so
    // a lost datagram does not lose it.
    let held = Cell::new((Teleop::CMD_NONE, Instant::now()));
    // One pad message: a command press, and the gripper button (-1 closes one width step).
    let teleop = |command: i8, gripper_step: i8| -> Result<(), String> {
        if command != Teleop::CMD_NONE {
            seq.set(seq.get() + 1);
            held.set((command, Instant::now()));
        }
        let (h, since) = held.get();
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
            command_sequence: seq.get(),
            gripper_step,
            ..Teleop::default()
        };
        lcm.publish(channels::TELEOP.name, &t)
            .map_err(|e| e.to_string())
    };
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
        };
        lcm.publish(channels::SIM_HAND.name, &h)
            .map_err(|e| e.to_string())
    };
    // At 100 Hz, as a pad: for `secs`, `each` is told the fraction of the time gone and says
    // what the gripper button does.
    let during = |secs: f64, each: &dyn Fn(f64) -> Result<i8, String>| -> Result<(), String> {
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < secs {
            let gripper = each(t0.elapsed().as_secs_f64() / secs)?;
            teleop(Teleop::CMD_NONE, gripper)?;
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    };
    let idle = |_: f64| Ok(0);
    during(0.3, &idle)?;
    teleop(Teleop::CMD_RECORD_START, 0)?;
    // Three presses of "close" from 70 % of the way: 8 cm to 5 cm, past the scheduler's 7 cm.
    let presses = Cell::new(0);
    during(2.0, &|s| {
        hand(true, (s * 1.2).min(1.0))?;
        let press = s >= 0.7 && presses.get() < 3;
        presses.set(presses.get() + i32::from(press));
        Ok(if press { -1 } else { 0 })
    })?;
    teleop(Teleop::CMD_RECORD_STOP, 0)?;
    hand(false, 1.0)?;
    // The fit runs on a thread: wait until the attractor is idle again.
    let t0 = Instant::now();
    loop {
        teleop(Teleop::CMD_NONE, 0)?;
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
    teleop(Teleop::CMD_GO_TO_START, 0)?;
    during(2.0, &idle)?;
    teleop(Teleop::CMD_EXECUTE, 0)?;
    during(2.5, &idle)?;
    teleop(Teleop::CMD_STOP, 0)?;
    during(0.3, &idle)
}
