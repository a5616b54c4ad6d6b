//! The channels of fluentpick's data flow and the message type each carries: the one table every
//! node configuration takes its default channel names from (docs/ARCHITECTURE.md, "Data flow").
//!
//! A [`Channel`] is typed by its message, so a node that subscribes to [`FRANKA_STATE`] with
//! another type does not compile; [`ALL`] lists every channel with its LCM type name for tools
//! (replay, lcm-spy, bridges).

use crate::fluentpick as msg;
use fluentpick_lcm::Message;
use std::marker::PhantomData;

/// A channel's default name and the type of its messages.
#[derive(Debug)]
pub struct Channel<M> {
    pub name: &'static str,
    _type: PhantomData<fn() -> M>,
}

impl<M> Clone for Channel<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Channel<M> {}

impl<M: Message> Channel<M> {
    const fn new(name: &'static str) -> Self {
        Self {
            name,
            _type: PhantomData,
        }
    }

    /// The default name as an owned string (the form configurations hold).
    pub fn default_name(&self) -> String {
        self.name.to_string()
    }

    /// This row of [`ALL`].
    pub const fn info(&self) -> ChannelInfo {
        ChannelInfo {
            name: self.name,
            type_name: M::TYPE_NAME,
        }
    }
}

/// One row of the table: a channel and its full LCM type name (`fluentpick.franka_state_t`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelInfo {
    pub name: &'static str,
    pub type_name: &'static str,
}

/// Robot state, shim -> all, 1 kHz.
pub const FRANKA_STATE: Channel<msg::FrankaState> = Channel::new("FRANKA_STATE");
/// Impedance command, attractor -> shim, 100 Hz.
pub const FRANKA_COMMAND: Channel<msg::FrankaCommand> = Channel::new("FRANKA_COMMAND");
/// Franka Hand command, gripper scheduler -> shim, on change.
pub const FRANKA_GRIPPER_COMMAND: Channel<msg::GripperCommand> =
    Channel::new("FRANKA_GRIPPER_COMMAND");
/// Franka Hand state, shim -> all, 50 Hz.
pub const FRANKA_GRIPPER_STATE: Channel<msg::GripperState> = Channel::new("FRANKA_GRIPPER_STATE");
/// Desired width from the width GP, attractor -> gripper scheduler, 100 Hz.
pub const GRIPPER_TARGET: Channel<msg::GripperTarget> = Channel::new("GRIPPER_TARGET");
/// The gamepad's corrections and commands, teacher -> attractor, frame switcher, 100 Hz.
pub const TELEOP: Channel<msg::Teleop> = Channel::new("TELEOP");
/// Pose of the object to pick, perception (on the simulator: the shim) -> frame switcher.
pub const OBJECT_FRAME: Channel<msg::NamedPose> = Channel::new("OBJECT_FRAME");
/// Pose of the goal, perception or config -> frame switcher.
pub const GOAL_FRAME: Channel<msg::NamedPose> = Channel::new("GOAL_FRAME");
/// The policy frame in use, frame switcher -> attractor, on change + 10 Hz.
pub const ACTIVE_FRAME: Channel<msg::ActiveFrame> = Channel::new("ACTIVE_FRAME");
/// The attractor's phase, round, confidence, attractor -> all, 10 Hz.
pub const MUDS_STATUS: Channel<msg::MudsStatus> = Channel::new("MUDS_STATUS");
/// One demonstration, round or execution, attractor -> all.
pub const EPISODE: Channel<msg::Episode> = Channel::new("EPISODE");
/// The simulated world, shim (simulator backend) -> all, 100 Hz.
pub const SIM_WORLD: Channel<msg::SimWorld> = Channel::new("SIM_WORLD");
/// The simulated person's hand, scripted or keyboard teacher -> shim (simulator backend).
pub const SIM_HAND: Channel<msg::SimHand> = Channel::new("SIM_HAND");
/// Objects back to their places, teacher -> shim (simulator backend), per round.
pub const SIM_RESET: Channel<msg::SimReset> = Channel::new("SIM_RESET");

/// Every channel of the data flow.
pub const ALL: &[ChannelInfo] = &[
    FRANKA_STATE.info(),
    FRANKA_COMMAND.info(),
    FRANKA_GRIPPER_COMMAND.info(),
    FRANKA_GRIPPER_STATE.info(),
    GRIPPER_TARGET.info(),
    TELEOP.info(),
    OBJECT_FRAME.info(),
    GOAL_FRAME.info(),
    ACTIVE_FRAME.info(),
    MUDS_STATUS.info(),
    EPISODE.info(),
    SIM_WORLD.info(),
    SIM_HAND.info(),
    SIM_RESET.info(),
];

/// The table's row for a default channel name.
pub fn by_name(name: &str) -> Option<&'static ChannelInfo> {
    ALL.iter().find(|c| c.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_channel_is_listed_once_with_a_generated_type() {
        let mut names: Vec<&str> = ALL.iter().map(|c| c.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), ALL.len(), "a channel is listed twice");
        for c in ALL {
            assert!(
                crate::registry::type_by_name(c.type_name).is_some(),
                "{}: {} is not a generated type",
                c.name,
                c.type_name
            );
        }
        assert_eq!(
            by_name("FRANKA_STATE").map(|c| c.type_name),
            Some("fluentpick.franka_state_t")
        );
        assert_eq!(by_name("NOT_A_CHANNEL"), None);
    }

    #[test]
    fn the_architecture_doc_lists_every_channel_of_the_table() {
        let doc = include_str!("../../docs/ARCHITECTURE.md");
        for c in ALL {
            assert!(
                doc.contains(&format!("`{}`", c.name)),
                "docs/ARCHITECTURE.md does not list {}",
                c.name
            );
        }
    }
}
