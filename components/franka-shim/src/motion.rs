//! The equilibrium's motion: a 6-DoF Ruckig (3 translation + 3 rotation-vector coordinates
//! around a reference orientation), so the attractor the controller uses never jumps and stays
//! within velocity, acceleration and jerk limits.

use glam::{DQuat, DVec3};
use ruckig::{InputParameter, OutputParameter, Ruckig};

use crate::config::Limits;

/// Control period, s.
pub const DT: f64 = 0.001;

/// Ruckig limits are per axis; dividing by √3 keeps the norm within the Cartesian limit.
const PER_AXIS: f64 = 0.577_350_269_189_625_8;

/// The equilibrium pose and its derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    pub position: DVec3,
    pub orientation: DQuat,
    pub velocity: DVec3,
    pub angular_velocity: DVec3,
}

pub struct Motion {
    ruckig: Ruckig,
    input: InputParameter,
    output: OutputParameter,
    /// Rotation coordinates are the rotation vector of q · ref⁻¹.
    reference: DQuat,
    pub eq: Equilibrium,
    /// Ruckig reported an error on the last update (the equilibrium then stays put).
    pub failed: bool,
    pub finished: bool,
}

impl std::fmt::Debug for Motion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Motion")
            .field("eq", &self.eq)
            .field("finished", &self.finished)
            .finish()
    }
}

impl Motion {
    pub fn new(position: DVec3, orientation: DQuat) -> Self {
        let mut m = Motion {
            // Never `new_offline` (it takes the waypoint count as the cycle time) and never any
            // intermediate positions (they call a cloud service): direct, online, one target.
            ruckig: Ruckig::new_direct(6, DT),
            input: InputParameter::new(6),
            output: OutputParameter::new_direct(6),
            reference: orientation,
            eq: Equilibrium {
                position,
                orientation,
                velocity: DVec3::ZERO,
                angular_velocity: DVec3::ZERO,
            },
            failed: false,
            finished: true,
        };
        m.set_limits(&Limits::FRANKA);
        m.reset(position, orientation);
        m
    }

    pub fn set_limits(&mut self, l: &Limits) {
        let (v, a, j) = (
            l.max_velocity * PER_AXIS,
            l.max_acceleration * PER_AXIS,
            l.max_jerk * PER_AXIS,
        );
        let (w, b, k) = (
            l.max_rotational_velocity * PER_AXIS,
            l.max_rotational_acceleration * PER_AXIS,
            l.max_rotational_jerk * PER_AXIS,
        );
        self.input.max_velocity = vec![v, v, v, w, w, w];
        self.input.max_acceleration = vec![a, a, a, b, b, b];
        self.input.max_jerk = vec![j, j, j, k, k, k];
    }

    /// Puts the equilibrium at a pose, at rest (hold, halt, compliance).
    pub fn reset(&mut self, position: DVec3, orientation: DQuat) {
        self.reference = orientation;
        self.eq = Equilibrium {
            position,
            orientation,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
        };
        self.input.current_position = vec![position.x, position.y, position.z, 0.0, 0.0, 0.0];
        self.input.current_velocity = vec![0.0; 6];
        self.input.current_acceleration = vec![0.0; 6];
        self.input.target_position = self.input.current_position.clone();
        self.input.target_velocity = vec![0.0; 6];
        self.input.target_acceleration = vec![0.0; 6];
        self.finished = true;
    }

    /// A new target pose (reached at rest). Re-expresses the rotation coordinates around the
    /// current equilibrium orientation so they stay small.
    pub fn set_target(&mut self, position: DVec3, orientation: DQuat) {
        // The current orientation becomes the origin of the rotation coordinates; their rates
        // and accelerations carry over (exact for rotation about a fixed axis).
        self.reference = self.eq.orientation;
        self.input.current_position[3..].copy_from_slice(&[0.0, 0.0, 0.0]);
        let mut q = orientation * self.reference.inverse();
        if q.w < 0.0 {
            q = -q;
        }
        let r = q.to_scaled_axis();
        self.input.target_position = vec![position.x, position.y, position.z, r.x, r.y, r.z];
        self.finished = false;
    }

    /// One control period along the trajectory.
    pub fn step(&mut self) -> Equilibrium {
        if self.finished {
            return self.eq;
        }
        let res = self.ruckig.update(&mut self.input, &mut self.output);
        match res {
            ruckig::Result::Working | ruckig::Result::Finished => {
                self.failed = false;
                self.finished = res == ruckig::Result::Finished;
                let p = &self.output.new_position;
                let v = &self.output.new_velocity;
                let pos = DVec3::new(p[0], p[1], p[2]);
                let r = DVec3::new(p[3], p[4], p[5]);
                let q = (DQuat::from_scaled_axis(r) * self.reference).normalize();
                let vel = DVec3::new(v[0], v[1], v[2]);
                let w = DVec3::new(v[3], v[4], v[5]);
                if pos.is_finite() && q.is_finite() && vel.is_finite() && w.is_finite() {
                    self.eq = Equilibrium {
                        position: pos,
                        orientation: q,
                        velocity: vel,
                        angular_velocity: w,
                    };
                    self.output.pass_to_input(&mut self.input);
                } else {
                    self.failed = true;
                    let (p, q) = (self.eq.position, self.eq.orientation);
                    self.reset(p, q);
                }
            }
            _ => {
                self.failed = true;
                let (p, q) = (self.eq.position, self.eq.orientation);
                self.reset(p, q);
            }
        }
        self.eq
    }

    /// Moves the equilibrium's position into the box [lo, hi], stopping the clamped axes.
    /// Returns whether it had to. (Projection onto a box never increases the step length, so the
    /// velocity limit still holds.)
    pub fn confine(&mut self, lo: DVec3, hi: DVec3) -> bool {
        let p = self.eq.position;
        let c = p.clamp(lo, hi);
        if c == p {
            return false;
        }
        for i in 0..3 {
            if c[i] != p[i] {
                self.input.current_position[i] = c[i];
                self.input.current_velocity[i] = 0.0;
                self.input.current_acceleration[i] = 0.0;
                self.eq.velocity[i] = 0.0;
            }
        }
        self.eq.position = c;
        true
    }
}
