//! The equilibrium's motion: a 6-DoF Ruckig (3 translation + 3 rotation-vector coordinates
//! around a reference orientation), so the attractor the controller uses never jumps and stays
//! within velocity, acceleration and jerk limits.

use glam::{DQuat, DVec3};
use ruckig::{ControlInterface, InputParameter, Ruckig, Trajectory};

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
    /// One trajectory per target, sampled every cycle (as Ruckig's online update would, without
    /// re-sending its whole input through the C++ boundary each millisecond).
    trajectory: Trajectory,
    time: f64,
    duration: f64,
    /// Rotation coordinates are the rotation vector of q · ref⁻¹.
    reference: DQuat,
    /// The target in the current coordinates.
    target: [f64; 6],
    /// The velocity to pass the target with (streamed attractors move); zero for go-to.
    target_velocity: [f64; 6],
    acceleration: [f64; 6],
    pub eq: Equilibrium,
    /// Ruckig reported an error on the last calculation (the equilibrium then stays put).
    pub failed: bool,
    pub finished: bool,
    replan: bool,
    /// Limits asked for while moving faster than they allow: the equilibrium first brakes to
    /// rest under the limits it was moving with, then these apply.
    pending: Option<AxisLimits>,
}

/// Ruckig's per-axis limits: velocity, acceleration, jerk for x, y, z and the rotation vector.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AxisLimits {
    velocity: [f64; 6],
    acceleration: [f64; 6],
    jerk: [f64; 6],
}

impl AxisLimits {
    fn of(l: &Limits) -> Self {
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
        AxisLimits {
            velocity: [v, v, v, w, w, w],
            acceleration: [a, a, a, b, b, b],
            jerk: [j, j, j, k, k, k],
        }
    }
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
            // intermediate positions (they call a cloud service): direct, one target at a time.
            ruckig: Ruckig::new_direct(6, DT),
            input: InputParameter::new(6),
            target_velocity: [0.0; 6],
            trajectory: Trajectory::new_direct(6),
            time: 0.0,
            duration: 0.0,
            reference: orientation,
            target: [0.0; 6],
            acceleration: [0.0; 6],
            eq: Equilibrium {
                position,
                orientation,
                velocity: DVec3::ZERO,
                angular_velocity: DVec3::ZERO,
            },
            failed: false,
            finished: true,
            replan: false,
            pending: None,
        };
        m.set_limits(&Limits::FRANKA);
        m.reset(position, orientation);
        m
    }

    /// New limits (a change of mode). If the equilibrium moves faster or accelerates harder
    /// than they allow, it first brakes to rest under the limits it was moving with: slowed at
    /// the new ones, a go-to asked for during fast tracking would run on for tens of centimetres
    /// before turning back.
    pub fn set_limits(&mut self, l: &Limits) {
        let new = AxisLimits::of(l);
        if !self.finished && self.beyond(&new) {
            self.pending = Some(new);
        } else {
            self.pending = None;
            self.apply_limits(&new);
        }
        if !self.finished {
            self.replan = true;
        }
    }

    fn apply_limits(&mut self, l: &AxisLimits) {
        self.input.max_velocity = l.velocity.to_vec();
        self.input.max_acceleration = l.acceleration.to_vec();
        self.input.max_jerk = l.jerk.to_vec();
    }

    /// Whether the current motion exceeds `l` on any axis.
    fn beyond(&self, l: &AxisLimits) -> bool {
        let (v, w) = (self.eq.velocity, self.eq.angular_velocity);
        let velocity = [v.x, v.y, v.z, w.x, w.y, w.z];
        (0..6).any(|i| {
            velocity[i].abs() > l.velocity[i] || self.acceleration[i].abs() > l.acceleration[i]
        })
    }

    /// Braking to rest before limits that the motion exceeds apply.
    pub fn braking(&self) -> bool {
        self.pending.is_some()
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
        self.acceleration = [0.0; 6];
        self.finished = true;
        self.replan = false;
        // At rest: nothing to brake from.
        if let Some(l) = self.pending.take() {
            self.apply_limits(&l);
        }
    }

    /// A new target pose (reached at rest). The current equilibrium orientation becomes the
    /// origin of the rotation coordinates, so they stay small; rates carry over (exact for a
    /// rotation about a fixed axis).
    pub fn set_target(&mut self, position: DVec3, orientation: DQuat) {
        self.reference = self.eq.orientation;
        let mut q = orientation * self.reference.inverse();
        if q.w < 0.0 {
            q = -q;
        }
        let r = q.to_scaled_axis();
        self.target = [position.x, position.y, position.z, r.x, r.y, r.z];
        self.target_velocity = [0.0; 6];
        self.finished = false;
        self.replan = true;
    }

    /// A target of a stream of moving setpoints: reached with `velocity` (the stream's own
    /// rate, limited to 90 % of the per-axis velocity limit), so the equilibrium follows a moving
    /// attractor instead of braking to rest at every setpoint. If the stream stops, the
    /// trajectory brakes to rest after the target (see `step`).
    pub fn set_streaming_target(&mut self, position: DVec3, orientation: DQuat, velocity: DVec3) {
        self.set_target(position, orientation);
        let vmax = 0.9 * self.input.max_velocity.first().copied().unwrap_or(0.0);
        let v = if velocity.is_finite() {
            velocity.clamp(DVec3::splat(-vmax), DVec3::splat(vmax))
        } else {
            DVec3::ZERO
        };
        self.target_velocity = [v.x, v.y, v.z, 0.0, 0.0, 0.0];
    }

    /// Plans from the current equilibrium state (position, velocity, acceleration) to the target.
    fn plan(&mut self) {
        let (p, v, w) = (self.eq.position, self.eq.velocity, self.eq.angular_velocity);
        // Rotation coordinates around `reference`: the current orientation's.
        let mut d = self.eq.orientation * self.reference.inverse();
        if d.w < 0.0 {
            d = -d;
        }
        let r = d.to_scaled_axis();
        self.input.current_position = vec![p.x, p.y, p.z, r.x, r.y, r.z];
        self.input.current_velocity = vec![v.x, v.y, v.z, w.x, w.y, w.z];
        self.input.current_acceleration = self.acceleration.to_vec();
        self.input.target_position = self.target.to_vec();
        self.input.target_velocity = self.target_velocity.to_vec();
        self.input.target_acceleration = vec![0.0; 6];
        // Braking: to rest wherever that is, as fast as the current limits allow.
        self.input.control_interface = if self.braking() {
            self.input.target_velocity = vec![0.0; 6];
            ControlInterface::Velocity
        } else {
            ControlInterface::Position
        };
        let mut res = self.ruckig.calculate(&mut self.input, &mut self.trajectory);
        if res == ruckig::Result::ErrorSynchronizationCalculation {
            // Seen when a target is re-sent within a fraction of a millimetre of the moving
            // equilibrium: time synchronisation of the axes fails numerically. Unsynchronised,
            // each axis still arrives time-optimally within the limits.
            self.input.synchronization = ruckig::Synchronization::None;
            res = self.ruckig.calculate(&mut self.input, &mut self.trajectory);
            self.input.synchronization = ruckig::Synchronization::Time;
        }
        self.replan = false;
        if matches!(res, ruckig::Result::Working | ruckig::Result::Finished) {
            self.failed = false;
            self.time = 0.0;
            self.duration = self.trajectory.get_duration();
            if !self.duration.is_finite() {
                self.fail();
            }
        } else {
            self.fail();
        }
    }

    fn fail(&mut self) {
        self.failed = true;
        let (p, q) = (self.eq.position, self.eq.orientation);
        self.reset(p, q);
    }

    /// One control period along the trajectory.
    pub fn step(&mut self) -> Equilibrium {
        if self.replan && !self.finished {
            self.plan();
        }
        if self.finished {
            return self.eq;
        }
        self.time += DT;
        let moving_end = self.target_velocity.iter().any(|v| *v != 0.0);
        let (p, v, a) = if self.time >= self.duration && self.braking() {
            // At rest: the new limits apply, and the next cycle plans to the target under them.
            let end = self.trajectory.at_time(self.duration);
            if let Some(l) = self.pending.take() {
                self.apply_limits(&l);
            }
            self.replan = true;
            (end.0, vec![0.0; 6], vec![0.0; 6])
        } else if self.time >= self.duration && moving_end {
            // The stream stopped at a moving target: brake to rest from where the trajectory
            // ends, within the same limits (never a velocity step).
            let end = self.trajectory.at_time(self.duration);
            // The part of this cycle left after the old trajectory's end.
            let rest = self.time - self.duration;
            self.set_end_state(&end);
            self.target_velocity = [0.0; 6];
            let mut d = self.eq.orientation * self.reference.inverse();
            if d.w < 0.0 {
                d = -d;
            }
            let r = d.to_scaled_axis();
            let ep = self.eq.position;
            let stop =
                |x: f64, v: f64| x + v * v.abs() / (2.0 * self.input.max_acceleration[0].max(1e-9));
            self.target = [
                stop(ep.x, end.1[0]),
                stop(ep.y, end.1[1]),
                stop(ep.z, end.1[2]),
                r.x,
                r.y,
                r.z,
            ];
            self.plan();
            if self.failed {
                return self.eq;
            }
            self.time = rest;
            self.trajectory.at_time(self.time.min(self.duration))
        } else if self.time >= self.duration {
            self.finished = true;
            (self.target.to_vec(), vec![0.0; 6], vec![0.0; 6])
        } else {
            self.trajectory.at_time(self.time)
        };
        let pos = DVec3::new(p[0], p[1], p[2]);
        let r = DVec3::new(p[3], p[4], p[5]);
        let q = (DQuat::from_scaled_axis(r) * self.reference).normalize();
        let vel = DVec3::new(v[0], v[1], v[2]);
        let w = DVec3::new(v[3], v[4], v[5]);
        if pos.is_finite()
            && q.is_finite()
            && vel.is_finite()
            && w.is_finite()
            && a.iter().all(|x| x.is_finite())
        {
            self.eq = Equilibrium {
                position: pos,
                orientation: q,
                velocity: vel,
                angular_velocity: w,
            };
            self.acceleration.copy_from_slice(&a);
        } else {
            self.fail();
        }
        self.eq
    }

    /// Takes a sampled trajectory state as the current equilibrium (for replanning from it).
    fn set_end_state(&mut self, (p, v, a): &(Vec<f64>, Vec<f64>, Vec<f64>)) {
        let pos = DVec3::new(p[0], p[1], p[2]);
        let q =
            (DQuat::from_scaled_axis(DVec3::new(p[3], p[4], p[5])) * self.reference).normalize();
        if pos.is_finite() && q.is_finite() && v.iter().chain(a).all(|x| x.is_finite()) {
            self.eq = Equilibrium {
                position: pos,
                orientation: q,
                velocity: DVec3::new(v[0], v[1], v[2]),
                angular_velocity: DVec3::new(v[3], v[4], v[5]),
            };
            self.acceleration.copy_from_slice(a);
        }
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
                self.eq.velocity[i] = 0.0;
                self.acceleration[i] = 0.0;
            }
        }
        self.eq.position = c;
        if !self.finished {
            self.replan = true;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A go-to target re-sent while the equilibrium is within a fraction of a millimetre of it,
    /// still moving: the state the demo logged when Ruckig's time synchronisation failed.
    #[test]
    fn a_target_a_fraction_of_a_millimetre_away_is_still_reached() {
        let q = DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0);
        let mut m = Motion::new(
            DVec3::new(0.350120041021812, -0.29999965825719044, 0.24987995897816553),
            q,
        );
        m.set_limits(&Limits::GO_TO);
        m.eq.velocity = DVec3::new(
            -0.007207263790756283,
            -6.957264697551182e-6,
            0.007207263790133255,
        );
        m.acceleration = [
            0.28848277906432473,
            0.0,
            -0.28848277905185604,
            0.0,
            0.0,
            0.0,
        ];
        let target = DVec3::new(0.35, -0.3, 0.25);
        m.set_target(target, q);
        for _ in 0..2000 {
            m.step();
            assert!(!m.failed, "trajectory generation failed");
            if m.finished {
                break;
            }
        }
        assert!(m.finished);
        assert!(m.eq.position.distance(target) < 1e-9, "{:?}", m.eq.position);
    }
}
