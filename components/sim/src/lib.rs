//! The simulated pick-and-place world: impedance-controlled end effector, Franka Hand, objects; deterministic, stepped in simulated time.
//!
//! - [`scenario`]: the TOML scenario files (`config/scenarios/*.toml`).
//! - [`World`]: the pure core; `World::new(&scenario)`, then `world.step(dt_s, &actuation)`.
//! - [`gripper`]: the Franka Hand with its stochastic command delay.
//! - [`object`]: objects, their states and the hand's contact geometry.
//! - [`backend::SimBackend`]: the world as the shim's robot, with the simulator's own channels.

pub mod backend;
pub mod gripper;
pub mod object;
pub mod scenario;
mod world;

pub use backend::{SimBackend, SimChannels};
pub use fluentpick_robot::{BackendError, RobotBackend};
pub use gripper::{GripperAction, GripperCommand, GripperStatus, sample_delay};
pub use object::{Object, ObjectState};
pub use scenario::{DelayDistribution, GRAVITY, Scenario, ScenarioError};
pub use world::{
    Actuation, EeState, HandSpring, HandTwist, MAX_WRIST_STIFFNESS, MAX_WRIST_TORQUE, World,
    WorldEvent, WorldSnapshot,
};
