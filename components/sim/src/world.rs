//! The world: end effector under Cartesian impedance, the hand, the objects, one step at a time.

use glam::{DQuat, DVec2, DVec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::gripper::{GripperAction, GripperCommand, GripperStatus, Hand, sample_delay};
use crate::object::{HandFrame, Object, ObjectState, circle_rect, hand_parts, overlaps};
use crate::scenario::{GRAVITY, Scenario};
use fluentpick_robot::rotation_error;
pub use fluentpick_robot::{Actuation, EeState};

/// How far below a surface's top an object's base may be and still be on it, m: a base set
/// down on the shelf board sits there only up to rounding.
const SURFACE_TOLERANCE: f64 = 1e-6;

/// A person's hand on the end effector, as a spring toward where they want it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandSpring {
    pub target: DVec3,
    /// N/m
    pub stiffness: f64,
    /// N·s/m
    pub damping: f64,
    /// N: the most the hand pushes with.
    pub max_force: f64,
    /// The hand's wrist: it turns the end effector toward an orientation too.
    pub twist: Option<HandTwist>,
}

/// A person's wrist on the end effector, as a rotational spring toward the orientation they
/// want (the same law as the arm's: the rotation vector to the target, damped critically).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandTwist {
    pub target: DQuat,
    /// N·m/rad
    pub stiffness: f64,
    /// N·m·s/rad
    pub damping: f64,
    /// N·m: the most the wrist twists with.
    pub max_torque: f64,
}

impl HandTwist {
    /// A wrist that turns with `stiffness` and damps like a critically damped spring on
    /// `inertia`. `None` for an orientation that is no rotation (not finite, or zero) or a
    /// stiffness that turns nothing. Stiffness and torque are held to what a hand on the
    /// flange can give ([`MAX_WRIST_STIFFNESS`], [`MAX_WRIST_TORQUE`]): SIM_HAND comes off
    /// the bus, and a stiffer spring would only make the millisecond step ring.
    pub fn new(target: DQuat, stiffness: f64, max_torque: f64, inertia: f64) -> Option<Self> {
        let n = target.length();
        if !(n.is_finite() && n > 1e-6) {
            return None;
        }
        let target = target / n;
        let stiffness = finite_non_negative(stiffness).min(MAX_WRIST_STIFFNESS);
        (stiffness > 0.0).then(|| HandTwist {
            target,
            stiffness,
            damping: 2.0 * (stiffness * inertia.max(0.0)).sqrt(),
            max_torque: finite_non_negative(max_torque).min(MAX_WRIST_TORQUE),
        })
    }

    /// The torque the wrist applies to an end effector at `orientation`, turning at `angular`.
    fn torque(&self, orientation: DQuat, angular: DVec3) -> DVec3 {
        (self.stiffness * rotation_error(self.target, orientation) - self.damping * angular)
            .clamp_length_max(self.max_torque)
    }
}

/// The stiffest a person's wrist turns the end effector with, N·m/rad, and the most torque, N·m.
pub const MAX_WRIST_STIFFNESS: f64 = 200.0;
pub const MAX_WRIST_TORQUE: f64 = 30.0;

/// `v` if finite and positive, else 0: a hand with a bad setting does nothing.
fn finite_non_negative(v: f64) -> f64 {
    if v.is_finite() { v.max(0.0) } else { 0.0 }
}

impl HandSpring {
    /// A hand that pulls with `stiffness` and damps like a critically damped spring on `mass`.
    pub fn new(target: DVec3, stiffness: f64, max_force: f64, mass: f64) -> Self {
        let stiffness = finite_non_negative(stiffness);
        HandSpring {
            target,
            stiffness,
            damping: 2.0 * (stiffness * mass.max(0.0)).sqrt(),
            max_force: finite_non_negative(max_force),
            twist: None,
        }
    }

    /// The same hand, turning the end effector with `twist` as well.
    pub fn with_twist(mut self, twist: Option<HandTwist>) -> Self {
        self.twist = twist;
        self
    }
}

/// Something that happened to an object or the gripper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WorldEvent {
    Pushed {
        object: usize,
    },
    Toppled {
        object: usize,
        impact_speed: f64,
    },
    Grasped {
        object: usize,
    },
    Placed {
        object: usize,
    },
    Dropped {
        object: usize,
    },
    /// A grasp closed completely on nothing.
    GraspMissed,
}

/// The simulated world. Deterministic: the same scenario and the same inputs give the same
/// states bit for bit (ChaCha8 from the scenario seed, no unordered containers).
#[derive(Debug, Clone)]
pub struct World {
    scenario: Scenario,
    rng: ChaCha8Rng,
    time_us: i64,
    ee: EeState,
    hand: Hand,
    objects: Vec<Object>,
    hand_force: DVec3,
    hand_spring: Option<HandSpring>,
    perturbation: Option<(DVec3, i64)>,
    /// Drag of pushed objects on the hand, from the last contact pass.
    contact_force: DVec3,
    /// Start time of the grasp command already judged a miss.
    missed_for: i64,
    events: Vec<(i64, WorldEvent)>,
}

impl World {
    pub fn new(scenario: &Scenario) -> Self {
        let q = scenario.start_orientation();
        World {
            scenario: scenario.clone(),
            rng: ChaCha8Rng::seed_from_u64(scenario.seed),
            time_us: 0,
            ee: EeState {
                position: scenario.start_position(),
                orientation: q,
                linear_velocity: DVec3::ZERO,
                angular_velocity: DVec3::ZERO,
                external_force: DVec3::ZERO,
                external_torque: DVec3::ZERO,
            },
            hand: Hand::new(&scenario.hand),
            objects: scenario.objects.iter().map(Object::new).collect(),
            hand_force: DVec3::ZERO,
            hand_spring: None,
            perturbation: None,
            contact_force: DVec3::ZERO,
            missed_for: -1,
            events: Vec::new(),
        }
    }

    /// Puts the objects back where the scenario has them (the arm, hand and clock stay; the
    /// random stream goes on, so repeated episodes see different gripper delays).
    pub fn reset_objects(&mut self) {
        self.objects = self.scenario.objects.iter().map(Object::new).collect();
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    pub fn time_us(&self) -> i64 {
        self.time_us
    }
    pub fn ee(&self) -> &EeState {
        &self.ee
    }
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }
    /// Events since the last call, with their utime.
    pub fn drain_events(&mut self) -> Vec<(i64, WorldEvent)> {
        std::mem::take(&mut self.events)
    }

    /// A constant force on the end effector (a hand, a push), until changed.
    pub fn set_hand_force(&mut self, f: DVec3) {
        self.hand_force = if f.is_finite() { f } else { DVec3::ZERO };
    }
    /// A person guiding the end effector toward a target (None: let go).
    pub fn set_hand_spring(&mut self, spring: Option<HandSpring>) {
        self.hand_spring = spring;
    }
    /// A force for `duration_s` from now (tests, disturbances).
    pub fn perturb(&mut self, f: DVec3, duration_s: f64) {
        let until = self.time_us + (duration_s.max(0.0) * 1e6).round() as i64;
        self.perturbation = f.is_finite().then_some((f, until));
    }
    /// Teleports the end effector (start-up, resets), at rest.
    pub fn set_ee_pose(&mut self, position: DVec3, orientation: DQuat) {
        if position.is_finite() && orientation.is_finite() {
            self.ee.position = position;
            self.ee.orientation = orientation.normalize();
            self.ee.linear_velocity = DVec3::ZERO;
            self.ee.angular_velocity = DVec3::ZERO;
        }
    }

    /// Sends a gripper command now; it takes effect after a delay drawn from the scenario's
    /// distribution.
    pub fn gripper_command(&mut self, sequence: i32, cmd: GripperCommand) {
        let delay = sample_delay(&self.scenario.gripper_delay, &mut self.rng);
        self.hand.command(self.time_us, sequence, cmd, delay);
    }

    pub fn gripper(&self) -> GripperStatus {
        let held = self.objects.iter().any(|o| o.state == ObjectState::Grasped);
        self.hand.status(held)
    }

    /// Sets the simulated clock to the clock that steps the world, so that what the world
    /// reports (the gripper's command and motion times, events) is on the bus's time base: live,
    /// epoch µs; in lockstep, the simulated time, which the world's own clock already keeps.
    pub fn follow_clock(&mut self, now_us: i64) {
        self.time_us = now_us;
    }

    /// Advances by `dt_s` (normally 0.001) under `act`.
    pub fn step(&mut self, dt_s: f64, act: &Actuation) {
        let dt = if dt_s.is_finite() && dt_s > 0.0 {
            dt_s.min(0.01)
        } else {
            return;
        };
        let act = self.sanitise(act);
        self.step_gripper(dt);
        self.step_arm(dt, &act);
        self.step_objects();
        self.time_us += (dt * 1e6).round() as i64;
    }

    /// Non-finite or negative inputs become "hold with no force" rather than NaN physics.
    fn sanitise(&self, a: &Actuation) -> Actuation {
        let pos = if a.attractor_position.is_finite() {
            a.attractor_position
        } else {
            self.ee.position
        };
        let q = a.attractor_orientation;
        let q = if q.is_finite() && q.length() > 0.5 {
            q.normalize()
        } else {
            self.ee.orientation
        };
        let k = |v: DVec3| {
            if v.is_finite() {
                v.max(DVec3::ZERO)
            } else {
                DVec3::ZERO
            }
        };
        Actuation {
            attractor_position: pos,
            attractor_orientation: q,
            stiffness_translational: k(a.stiffness_translational),
            stiffness_rotational: k(a.stiffness_rotational),
        }
    }

    fn frame(&self) -> HandFrame {
        HandFrame::new(self.ee.position, self.ee.orientation)
    }

    /// Index of the free object whose centre sits between the fingers, and how far it is from
    /// the closing axis.
    fn object_in_jaws(&self, frame: &HandFrame, width: f64) -> Option<usize> {
        let h = &self.scenario.hand;
        let (z0, z1) = (frame.origin.z, frame.origin.z + h.finger_length);
        let mut best: Option<(usize, f64)> = None;
        for (i, o) in self.objects.iter().enumerate() {
            if o.state.is_final() || o.state == ObjectState::Grasped {
                continue;
            }
            let c = frame.to_local(o.position);
            let inside = overlaps(o.position.z, o.position.z + o.spec.height, z0, z1)
                && c.x.abs() <= 0.5 * h.pad_depth + o.radius() + h.catch_margin
                && c.y.abs() < 0.5 * width;
            if inside && best.is_none_or(|(_, w)| o.grasp_width() > w) {
                best = Some((i, o.grasp_width()));
            }
        }
        best.map(|(i, _)| i)
    }

    fn step_gripper(&mut self, dt: f64) {
        let frame = self.frame();
        let jaws = self.object_in_jaws(&frame, self.hand.width);
        // What the fingers close on: the object they hold, or the one between them.
        let held = self
            .objects
            .iter()
            .find(|o| o.state == ObjectState::Grasped);
        let stop_at = held
            .or(jaws.map(|i| &self.objects[i]))
            .map(Object::grasp_width);
        self.hand.step(self.time_us, dt, stop_at);
        let width = self.hand.width;

        if let Some(i) = jaws {
            // The coupled fingers centre what they close on.
            let o = &mut self.objects[i];
            let r_eff = o.radius().min(0.5 * width);
            let c = frame.to_local(o.position);
            let lim = (0.5 * width - r_eff).max(0.0);
            if c.y.abs() > lim {
                let cy = c.y.clamp(-lim, lim);
                let d = frame.to_world_dir(DVec2::new(0.0, cy - c.y));
                o.position += DVec3::new(d.x, d.y, 0.0);
            }
            if let Some(force) = self.hand.holding_force() {
                let held = o.spec.held_with(force);
                if held && (width - o.grasp_width()).abs() < 1e-6 {
                    let inv = self.ee.orientation.inverse();
                    o.grip = Some((inv * (o.position - self.ee.position), inv * o.orientation));
                    o.state = ObjectState::Grasped;
                    o.in_contact = false;
                    self.events
                        .push((self.time_us, WorldEvent::Grasped { object: i }));
                }
            }
        }

        // Release on opening.
        for i in 0..self.objects.len() {
            let o = &self.objects[i];
            if o.state == ObjectState::Grasped
                && self.hand.opening()
                && width > o.grasp_width() + 0.002
            {
                self.release(i);
            }
        }

        // A grasp that closed all the way found nothing.
        if let Some(c) = self.hand.active {
            let status = self.hand.status(false);
            if c.action == GripperAction::Grasp
                && !status.busy
                && self.hand.holding_force().is_none()
                && self.missed_for != status.motion_start_utime
                && !self.objects.iter().any(|o| o.state == ObjectState::Grasped)
            {
                self.missed_for = status.motion_start_utime;
                self.events.push((self.time_us, WorldEvent::GraspMissed));
            }
        }
    }

    fn release(&mut self, i: usize) {
        let u = self.frame().u;
        let max_tilt = self.scenario.goal.max_tilt_deg.to_radians();
        let (p, upright) = {
            let o = &self.objects[i];
            (o.position, o.tilt() <= max_tilt)
        };
        let support = self.surface_below(p, p.z);
        let placed = upright && self.in_goal(p);
        let o = &mut self.objects[i];
        o.grip = None;
        if placed {
            o.position.z = self.scenario.goal.floor();
            o.state = ObjectState::Placed;
            self.events
                .push((self.time_us, WorldEvent::Placed { object: i }));
        } else {
            let fall = o.position.z - support;
            o.position.z = support;
            if !(upright && fall.abs() <= 0.02) {
                // Lands on its side.
                let axis = DVec3::new(-u.y, u.x, 0.0);
                o.orientation = DQuat::from_axis_angle(axis, std::f64::consts::FRAC_PI_2);
            }
            o.state = ObjectState::Dropped;
            self.events
                .push((self.time_us, WorldEvent::Dropped { object: i }));
        }
    }

    /// An object's base at `p` is inside the goal region: over the board, and from the board's
    /// top (within a micrometre: set down on the board, it rests exactly there up to rounding)
    /// to the region's top.
    fn in_goal(&self, p: DVec3) -> bool {
        let g = &self.scenario.goal;
        g.covers(p)
            && p.z >= g.floor() - SURFACE_TOLERANCE
            && p.z <= g.position[2] + g.half_extent[2]
    }

    /// The height of the surface under a point at `p` (x, y) that was at height `was_z`: the
    /// shelf board if it was above it, else the table top, else the floor. An object below
    /// the board passes under it (the shelf's sides and front are not modelled).
    fn surface_below(&self, p: DVec3, was_z: f64) -> f64 {
        let (g, t) = (&self.scenario.goal, &self.scenario.table);
        if g.covers(p) && was_z >= g.floor() - SURFACE_TOLERANCE {
            g.floor()
        } else if t.covers(p) {
            t.height
        } else {
            t.floor_height
        }
    }

    fn step_arm(&mut self, dt: f64, a: &Actuation) {
        let r = &self.scenario.robot;
        let (m, inertia) = (r.mass, r.inertia);
        let e = self.ee;

        // External forces: the teacher's hand, perturbations, payload, pushed objects' drag.
        let mut f_ext = self.hand_force + self.contact_force;
        let mut tau_ext = DVec3::ZERO;
        if let Some(s) = self.hand_spring {
            let f = s.stiffness * (s.target - e.position) - s.damping * e.linear_velocity;
            f_ext += f.clamp_length_max(s.max_force);
            if let Some(t) = s.twist {
                tau_ext += t.torque(e.orientation, e.angular_velocity);
            }
        }
        if let Some((f, until)) = self.perturbation {
            if self.time_us < until {
                f_ext += f;
            } else {
                self.perturbation = None;
            }
        }
        if r.payload_gravity {
            for o in self
                .objects
                .iter()
                .filter(|o| o.state == ObjectState::Grasped)
            {
                f_ext.z -= o.spec.mass * GRAVITY;
            }
        }
        if !f_ext.is_finite() {
            f_ext = DVec3::ZERO;
        }
        if !tau_ext.is_finite() {
            tau_ext = DVec3::ZERO;
        }

        let k = a.stiffness_translational;
        let d = 2.0 * r.damping_ratio * (k * m).map(f64::sqrt);
        let f_ctrl = k * (a.attractor_position - e.position) - d * e.linear_velocity;
        let mut v = e.linear_velocity + (f_ctrl + f_ext) / m * dt;
        let mut x = e.position + v * dt;

        // Rotation: the same law on the rotation vector from the current to the attractor pose.
        let kr = a.stiffness_rotational;
        let dr = 2.0 * r.rotational_damping_ratio * (kr * inertia).map(f64::sqrt);
        let tau =
            kr * rotation_error(a.attractor_orientation, e.orientation) - dr * e.angular_velocity;
        let w = e.angular_velocity + (tau + tau_ext) / inertia * dt;
        let q = (DQuat::from_scaled_axis(w * dt) * e.orientation).normalize();

        // The table top is a floor for the fingertips, and whatever a held object is lowered
        // onto (the shelf board, the table) is a floor for it: the surface then carries its
        // weight instead of the arm.
        let t = &self.scenario.table;
        let mut floor = if t.covers(x) {
            t.height
        } else {
            f64::NEG_INFINITY
        };
        for o in &self.objects {
            if let (ObjectState::Grasped, Some((rp, _))) = (o.state, o.grip) {
                // Where the base will be with this step's orientation, and where it was.
                let base = q * rp;
                floor = floor.max(self.surface_below(x + base, o.position.z) - base.z);
            }
        }
        let mut f_table = DVec3::ZERO;
        if x.z < floor {
            x.z = floor;
            if v.z < 0.0 {
                v.z = 0.0;
            }
            f_table.z = (-(f_ctrl.z + f_ext.z)).max(0.0);
        }

        if x.is_finite() && v.is_finite() && w.is_finite() && q.is_finite() {
            self.ee = EeState {
                position: x,
                orientation: q,
                linear_velocity: v,
                angular_velocity: w,
                external_force: f_ext + f_table,
                external_torque: tau_ext,
            };
        }
        // Carried objects follow the hand.
        let (p, q) = (self.ee.position, self.ee.orientation);
        for o in self.objects.iter_mut() {
            if let (ObjectState::Grasped, Some((rp, rq))) = (o.state, o.grip) {
                o.position = p + q * rp;
                o.orientation = q * rq;
            }
        }
    }

    fn step_objects(&mut self) {
        let frame = self.frame();
        let spec = self.scenario.hand.clone();
        let parts = hand_parts(&spec, &frame, self.hand.width);
        let jaws = self.object_in_jaws(&frame, self.hand.width);
        let v_local = {
            let v = self.ee.linear_velocity;
            DVec2::new(v.x, v.y).dot(frame.u) * DVec2::X
                + DVec2::new(v.x, v.y).dot(frame.v) * DVec2::Y
        };
        let table = self.scenario.table.clone();
        self.contact_force = DVec3::ZERO;
        for i in 0..self.objects.len() {
            let o = &self.objects[i];
            if o.state.is_final() || o.state == ObjectState::Grasped {
                continue;
            }
            let (r, z0, z1) = (o.radius(), o.position.z, o.position.z + o.spec.height);
            let mut c = frame.to_local(o.position);
            let start = c;
            for (j, part) in parts.iter().enumerate() {
                // Pads do not push what sits between them; the jaws logic handles it.
                if j < 2 && jaws == Some(i) {
                    continue;
                }
                if !overlaps(z0, z1, part.z_min, part.z_max) {
                    continue;
                }
                if let Some((n, depth)) = circle_rect(c, r, part) {
                    c += n * depth;
                }
            }
            let moved = c - start;
            let o = &mut self.objects[i];
            if moved.length() < 1e-12 {
                o.in_contact = false;
                continue;
            }
            let n = moved.normalize();
            let n_world = frame.to_world_dir(n);
            let shift = frame.to_world_dir(moved);
            let approach = v_local.dot(n);
            if !o.in_contact && approach > o.spec.topple_speed {
                // Struck too fast: it falls over in the direction it was hit.
                o.position += DVec3::new(shift.x + n_world.x * r, shift.y + n_world.y * r, r);
                let axis = DVec3::new(-n_world.y, n_world.x, 0.0);
                o.orientation = DQuat::from_axis_angle(axis, std::f64::consts::FRAC_PI_2);
                o.state = ObjectState::Toppled;
                o.in_contact = false;
                self.events.push((
                    self.time_us,
                    WorldEvent::Toppled {
                        object: i,
                        impact_speed: approach,
                    },
                ));
                continue;
            }
            o.position += DVec3::new(shift.x, shift.y, 0.0);
            o.in_contact = true;
            if o.state == ObjectState::Upright {
                o.state = ObjectState::Pushed;
                self.events
                    .push((self.time_us, WorldEvent::Pushed { object: i }));
            }
            if approach > 0.0 {
                let drag = o.spec.friction * o.spec.mass * GRAVITY;
                self.contact_force -= DVec3::new(n_world.x, n_world.y, 0.0) * drag;
            }
            // Pushed off the table edge: it falls to the floor.
            let p = o.position;
            if !table.covers(p) {
                o.position.z = table.floor_height;
                o.orientation = DQuat::from_axis_angle(
                    DVec3::new(-n_world.y, n_world.x, 0.0),
                    std::f64::consts::FRAC_PI_2,
                );
                o.state = ObjectState::Dropped;
                o.in_contact = false;
                self.events
                    .push((self.time_us, WorldEvent::Dropped { object: i }));
            }
        }
    }

    /// A snapshot of every object (for `SIM_WORLD`).
    pub fn snapshot(&self) -> WorldSnapshot {
        let g = &self.scenario.goal;
        WorldSnapshot {
            utime: self.time_us,
            names: self.objects.iter().map(|o| o.spec.name.clone()).collect(),
            positions: self.objects.iter().map(|o| o.position.to_array()).collect(),
            orientations: self
                .objects
                .iter()
                .map(|o| crate::scenario::wxyz(o.orientation))
                .collect(),
            states: self.objects.iter().map(|o| o.state).collect(),
            goal_position: g.position,
            goal_half_extent: g.half_extent,
            gripper_width: self.hand.width,
        }
    }
}

/// Every object's pose and state at one instant, in `sim_world_t`'s layout.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldSnapshot {
    pub utime: i64,
    pub names: Vec<String>,
    pub positions: Vec<[f64; 3]>,
    pub orientations: Vec<[f64; 4]>,
    pub states: Vec<ObjectState>,
    pub goal_position: [f64; 3],
    pub goal_half_extent: [f64; 3],
    pub gripper_width: f64,
}

#[cfg(test)]
mod tests;
