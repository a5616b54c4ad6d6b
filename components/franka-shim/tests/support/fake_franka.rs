//! A Franka double at the [`FrankaIo`] boundary, shared by the shim's tests.

use fluentpick_shim::franka::{ArmSample, Equilibrium, FrankaIo, RawGripper, compose};
use fluentpick_sim::{Actuation, GripperCommand};
use glam::{DQuat, DVec3};

/// A Franka double at the [`FrankaIo`] boundary: a simulated world behind franka-rs's
/// conventions (libfranka's wrench sign included), so the contract tests exercise every
/// conversion of [`FrankaBackend`](fluentpick_shim::franka::FrankaBackend).
#[derive(Debug)]
pub struct FakeFrankaIo {
    pub world: fluentpick_sim::World,
    pub eq: Option<Equilibrium>,
    robot_time_ms: u64,
    pub fault: Option<String>,
    pub recoveries: usize,
    pub shutdowns: usize,
    pub node_thread_calls: usize,
    pub loop_started_ms: u64,
    /// The hand cannot be read (a lost hand).
    pub hand_lost: bool,
}

impl FakeFrankaIo {
    pub fn new(scenario: &fluentpick_sim::Scenario) -> Self {
        FakeFrankaIo {
            world: fluentpick_sim::World::new(scenario),
            eq: None,
            robot_time_ms: 0,
            fault: None,
            recoveries: 0,
            shutdowns: 0,
            node_thread_calls: 0,
            loop_started_ms: 0,
            hand_lost: false,
        }
    }
    /// The robot side of one millisecond (on a real Franka, the torque callback).
    pub fn run_robot(&mut self, dt_s: f64) {
        self.robot_time_ms += 1;
        let Some(eq) = self.eq else {
            return;
        };
        let (p, q) = (eq.position, eq.orientation_xyzw);
        let a = Actuation {
            attractor_position: DVec3::from_array(p),
            attractor_orientation: DQuat::from_xyzw(q[0], q[1], q[2], q[3]),
            stiffness_translational: DVec3::from_array(eq.stiffness_translational),
            stiffness_rotational: DVec3::from_array(eq.stiffness_rotational),
        };
        self.world.step(dt_s, &a);
    }
}

impl FrankaIo for FakeFrankaIo {
    fn on_node_thread(&mut self) -> Result<(), String> {
        self.node_thread_calls += 1;
        Ok(())
    }
    fn sample(&mut self) -> ArmSample {
        let e = self.world.ee();
        let (f, t) = (e.external_force, e.external_torque);
        let (v, w) = (e.linear_velocity, e.angular_velocity);
        ArmSample {
            robot_time_ms: self.robot_time_ms,
            o_t_ee: compose(e.position, e.orientation),
            twist: [v.x, v.y, v.z, w.x, w.y, w.z],
            // libfranka reports what the robot exerts: the opposite of what acts on it.
            o_f_ext_hat_k: [-f.x, -f.y, -f.z, -t.x, -t.y, -t.z],
        }
    }
    fn set_equilibrium(&mut self, eq: &Equilibrium) {
        self.eq = Some(*eq);
    }
    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }
    fn recover(&mut self) {
        self.recoveries += 1;
        self.fault = None;
    }
    fn loop_started_ms(&self) -> u64 {
        self.loop_started_ms
    }
    fn shutdown(&mut self) -> Result<(), String> {
        self.shutdowns += 1;
        Ok(())
    }
    fn gripper(&mut self, cmd: &GripperCommand) -> Result<(), String> {
        let seq = self.world.gripper().last_sequence + 1;
        self.world.gripper_command(seq, *cmd);
        Ok(())
    }
    fn gripper_state(&mut self) -> Result<RawGripper, String> {
        if self.hand_lost {
            return Err("UDP receive: Timeout".into());
        }
        let g = self.world.gripper();
        Ok(RawGripper {
            width: g.width,
            max_width: g.max_width,
            is_grasped: g.is_grasped,
            busy: g.busy,
        })
    }
}
