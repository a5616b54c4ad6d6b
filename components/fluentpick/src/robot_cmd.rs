//! `fluentpick robot`: what a person does to the robot itself, through the shim.

use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use fluentpick_msgs::fluentpick as msg;

#[derive(Debug, clap::Subcommand)]
pub enum RobotCommand {
    /// After a reflex or a lost link (FRANKA_STATE mode FAULT, its reason in last_rejection):
    /// ask the shim to recover the robot. It then holds where the arm is.
    Recover(RecoverArgs),
}

#[derive(Debug, clap::Args)]
pub struct RecoverArgs {
    /// LCM URL; default `LCM_DEFAULT_URL` or udpm://239.255.76.67:7667?ttl=0.
    #[arg(long, default_value = "")]
    pub lcm_url: String,
    #[arg(long, default_value = "FRANKA_STATE")]
    pub state_channel: String,
    #[arg(long, default_value = "FRANKA_COMMAND")]
    pub command_channel: String,
    /// How long to wait for the state and then for the fault to clear, s.
    #[arg(long, default_value_t = 5.0)]
    pub timeout: f64,
}

pub fn run(cmd: RobotCommand) -> anyhow::Result<()> {
    match cmd {
        RobotCommand::Recover(a) => recover(&a),
    }
}

fn recover(a: &RecoverArgs) -> anyhow::Result<()> {
    let lcm = fluentpick_lcm::Lcm::new(&a.lcm_url)
        .with_context(|| format!("opening bus `{}`", a.lcm_url))?;
    println!("{}", recover_on(&lcm, a)?);
    Ok(())
}

/// Sends RECOVER when the shim reports a fault and waits for the fault to clear; says what
/// happened.
fn recover_on(lcm: &fluentpick_lcm::Lcm, a: &RecoverArgs) -> anyhow::Result<String> {
    let states = lcm
        .subscribe_typed::<msg::FrankaState>(&fluentpick_lcm::literal_channel(&a.state_channel))?;
    let deadline = Instant::now() + Duration::from_secs_f64(a.timeout.max(0.0));
    let next_state = || {
        let left = deadline.saturating_duration_since(Instant::now());
        states.recv_timeout(left).map(|(_, s)| s)
    };
    let Some(state) = next_state() else {
        bail!(
            "no {} within {} s: is the shim running?",
            a.state_channel,
            a.timeout
        );
    };
    if state.mode != msg::FrankaState::MODE_FAULT {
        return Ok(format!(
            "the robot is not in a fault (mode {}): nothing to recover",
            state.mode
        ));
    }
    let fault = state.last_rejection.clone();
    let command = msg::FrankaCommand {
        utime: fluentpick_lcm::now_utime(),
        state_utime: state.utime,
        kind: msg::FrankaCommand::KIND_RECOVER,
        deadman: true,
        attractor_position: state.position,
        attractor_orientation: state.orientation,
        stiffness_translational: [0.0; 3],
        stiffness_rotational: [0.0; 3],
    };
    lcm.publish(&a.command_channel, &command)?;
    while let Some(s) = next_state() {
        if s.mode != msg::FrankaState::MODE_FAULT {
            return Ok(format!("{fault}\nrecovered: holding (mode {})", s.mode));
        }
    }
    bail!("still in a fault after {} s: {fault}", a.timeout)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> RecoverArgs {
        RecoverArgs {
            lcm_url: "memq://".into(),
            state_channel: "FRANKA_STATE".into(),
            command_channel: "FRANKA_COMMAND".into(),
            timeout: 5.0,
        }
    }

    /// A shim in a fault until a RECOVER arrives.
    fn faulted_shim(lcm: &fluentpick_lcm::Lcm, stop: &std::sync::atomic::AtomicBool) -> i32 {
        let commands = lcm
            .subscribe_typed::<msg::FrankaCommand>("FRANKA_COMMAND")
            .unwrap();
        let mut recovers = 0;
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            while let Some((_, c)) = commands.try_recv() {
                recovers += i32::from(c.kind == msg::FrankaCommand::KIND_RECOVER);
            }
            let state = msg::FrankaState {
                mode: if recovers > 0 {
                    msg::FrankaState::MODE_HOLD
                } else {
                    msg::FrankaState::MODE_FAULT
                },
                last_rejection: "robot fault: reflex cartesian_reflex".into(),
                ..msg::FrankaState::default()
            };
            lcm.publish("FRANKA_STATE", &state).unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
        recovers
    }

    #[test]
    fn recover_sends_one_recover_and_waits_for_the_fault_to_clear() {
        let lcm = fluentpick_lcm::Lcm::new("memq://").unwrap();
        let stop = std::sync::atomic::AtomicBool::new(false);
        let (said, recovers) = std::thread::scope(|s| {
            let shim = s.spawn(|| faulted_shim(&lcm, &stop));
            let said = recover_on(&lcm, &args());
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
            (said, shim.join().unwrap())
        });
        let said = said.unwrap();
        assert!(
            said.contains("cartesian_reflex") && said.contains("recovered"),
            "{said}"
        );
        assert_eq!(recovers, 1);
    }

    #[test]
    fn recover_without_a_shim_says_so() {
        let lcm = fluentpick_lcm::Lcm::new("memq://").unwrap();
        let a = RecoverArgs {
            timeout: 0.2,
            ..args()
        };
        let why = recover_on(&lcm, &a).unwrap_err().to_string();
        assert!(why.contains("is the shim running"), "{why}");
    }
}
