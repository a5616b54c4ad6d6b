//! Robot backends: the simulator (default) and a real Franka (feature `franka`).

use fluentpick_sim::{
    Actuation, EeState, GripperCommand, GripperStatus, HandSpring, Scenario, World, WorldEvent,
    WorldSnapshot,
};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum BackendError {
    #[error("robot: {0}")]
    Robot(String),
    #[error("gripper: {0}")]
    Gripper(String),
}

/// What the shim needs of a robot. One call of each per 1 kHz cycle, in this order:
/// `read_state`, `apply`, `advance`.
pub trait RobotBackend {
    /// The measured end-effector state.
    fn read_state(&mut self) -> Result<EeState, BackendError>;
    /// The impedance setpoint for this cycle (already inside the safety envelope).
    fn apply(&mut self, setpoint: &Actuation) -> Result<(), BackendError>;
    /// Lets `dt_s` pass: the simulator steps its physics; a real robot runs on its own.
    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError>;
    /// Sends a gripper command (returns at once; the hand carries it out on its own time).
    fn gripper_command(&mut self, sequence: i32, cmd: &GripperCommand) -> Result<(), BackendError>;
    fn gripper_state(&mut self) -> Result<GripperStatus, BackendError>;
    /// The simulated world (None on a real robot).
    fn world(&self) -> Option<WorldSnapshot> {
        None
    }
    /// Simulation only: the simulated person's hand.
    fn set_hand(&mut self, _spring: Option<HandSpring>) {}
    /// Simulation only: objects back to their scenario poses.
    fn reset_objects(&mut self) {}
    /// Simulation only: what happened to objects since the last call.
    fn drain_events(&mut self) -> Vec<(i64, WorldEvent)> {
        Vec::new()
    }
}

/// The simulator as a robot.
#[derive(Debug)]
pub struct SimBackend {
    world: World,
    setpoint: Actuation,
}

impl SimBackend {
    pub fn new(scenario: &Scenario) -> Self {
        let world = World::new(scenario);
        let e = *world.ee();
        SimBackend {
            setpoint: Actuation::compliant(e.position, e.orientation),
            world,
        }
    }
    pub fn world_ref(&self) -> &World {
        &self.world
    }
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }
}

impl RobotBackend for SimBackend {
    fn read_state(&mut self) -> Result<EeState, BackendError> {
        Ok(*self.world.ee())
    }
    fn apply(&mut self, setpoint: &Actuation) -> Result<(), BackendError> {
        self.setpoint = *setpoint;
        Ok(())
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        self.world.step(dt_s, &self.setpoint);
        Ok(())
    }
    fn gripper_command(&mut self, sequence: i32, cmd: &GripperCommand) -> Result<(), BackendError> {
        self.world.gripper_command(sequence, *cmd);
        Ok(())
    }
    fn gripper_state(&mut self) -> Result<GripperStatus, BackendError> {
        Ok(self.world.gripper())
    }
    fn world(&self) -> Option<WorldSnapshot> {
        Some(self.world.snapshot())
    }
    fn set_hand(&mut self, spring: Option<HandSpring>) {
        self.world.set_hand_spring(spring);
    }
    fn reset_objects(&mut self) {
        self.world.reset_objects();
    }
    fn drain_events(&mut self) -> Vec<(i64, WorldEvent)> {
        self.world.drain_events()
    }
}
