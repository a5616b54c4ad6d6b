//! A Franka double at the [`FrankaIo`] boundary, shared by the shim's tests.

use fluentpick_shim::franka::{FrankaIo, RawGripper, RawState, compose};
use fluentpick_sim::{Actuation, GripperCommand};
use glam::{DQuat, DVec3};

/// A Franka double at the [`FrankaIo`] boundary: a simulated world behind franka-rs's
/// conventions, so the contract tests exercise every conversion of [`FrankaBackend`].
#[derive(Debug)]
pub struct FakeFrankaIo {
    pub world: fluentpick_sim::World,
    target: ([f64; 3], [f64; 4]),
    stiffness: ([f64; 3], [f64; 3]),
    /// Calls of `set_stiffness`, to check retunes happen only on change.
    pub stiffness_calls: usize,
}

impl FakeFrankaIo {
    pub fn new(scenario: &fluentpick_sim::Scenario) -> Self {
        let world = fluentpick_sim::World::new(scenario);
        let e = *world.ee();
        FakeFrankaIo {
            target: (
                e.position.to_array(),
                [
                    e.orientation.x,
                    e.orientation.y,
                    e.orientation.z,
                    e.orientation.w,
                ],
            ),
            stiffness: ([0.0; 3], [0.0; 3]),
            world,
            stiffness_calls: 0,
        }
    }
    /// The robot side of one millisecond (on a real Franka, the arm's own controller).
    pub fn run_robot(&mut self, dt_s: f64) {
        let (p, q) = self.target;
        let a = Actuation {
            attractor_position: DVec3::from_array(p),
            attractor_orientation: DQuat::from_xyzw(q[0], q[1], q[2], q[3]),
            stiffness_translational: DVec3::from_array(self.stiffness.0),
            stiffness_rotational: DVec3::from_array(self.stiffness.1),
        };
        self.world.step(dt_s, &a);
    }
}

impl FrankaIo for FakeFrankaIo {
    fn state(&mut self) -> Result<RawState, String> {
        let e = self.world.ee();
        let (f, t) = (e.external_force, e.external_torque);
        Ok(RawState {
            o_t_ee: compose(e.position, e.orientation),
            o_f_ext_hat_k: [f.x, f.y, f.z, t.x, t.y, t.z],
        })
    }
    fn set_target(&mut self, position: [f64; 3], orientation_xyzw: [f64; 4]) -> Result<(), String> {
        if !position
            .iter()
            .chain(orientation_xyzw.iter())
            .all(|x| x.is_finite())
        {
            return Err("target is not finite".into());
        }
        self.target = (position, orientation_xyzw);
        Ok(())
    }
    fn set_stiffness(
        &mut self,
        translational: [f64; 3],
        rotational: [f64; 3],
    ) -> Result<(), String> {
        self.stiffness = (translational, rotational);
        self.stiffness_calls += 1;
        Ok(())
    }
    fn gripper(&mut self, cmd: &GripperCommand) -> Result<(), String> {
        let seq = self.world.gripper().last_sequence + 1;
        self.world.gripper_command(seq, *cmd);
        Ok(())
    }
    fn gripper_state(&mut self) -> Result<RawGripper, String> {
        let g = self.world.gripper();
        Ok(RawGripper {
            width: g.width,
            max_width: g.max_width,
            is_grasped: g.is_grasped,
            busy: g.busy,
        })
    }
}
