//! Objects and the hand's contact geometry.
//!
//! Objects are upright cylinders. The hand is modelled top-down: two finger pads hang
//! `finger_length` below the palm, the palm is a box above them, and the hand's yaw sets the
//! closing axis. Contacts are resolved horizontally (the object is pushed out of the hand
//! along the contact normal), which is what decides push, topple and grasp.

use glam::{DQuat, DVec2, DVec3};

use crate::scenario::{HandSpec, ObjectSpec};

/// What has become of an object (the `SIM_WORLD` states).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectState {
    Upright,
    Pushed,
    Toppled,
    Grasped,
    Placed,
    Dropped,
}

impl ObjectState {
    /// The value of `sim_world_t.states` (STATE_UPRIGHT = 0 ... STATE_DROPPED = 5).
    pub fn code(self) -> i8 {
        match self {
            ObjectState::Upright => 0,
            ObjectState::Pushed => 1,
            ObjectState::Toppled => 2,
            ObjectState::Grasped => 3,
            ObjectState::Placed => 4,
            ObjectState::Dropped => 5,
        }
    }

    /// Toppled, placed and dropped objects no longer take part in contacts.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            ObjectState::Toppled | ObjectState::Placed | ObjectState::Dropped
        )
    }

    pub fn name(self) -> &'static str {
        match self {
            ObjectState::Upright => "upright",
            ObjectState::Pushed => "pushed",
            ObjectState::Toppled => "toppled",
            ObjectState::Grasped => "grasped",
            ObjectState::Placed => "placed",
            ObjectState::Dropped => "dropped",
        }
    }
}

/// One simulated object.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub spec: ObjectSpec,
    /// Centre of the base.
    pub position: DVec3,
    pub orientation: DQuat,
    pub state: ObjectState,
    /// Touching the hand in the previous step (a new contact is an impact).
    pub(crate) in_contact: bool,
    /// While grasped: pose relative to the hand (position in the hand's frame, orientation).
    pub(crate) grip: Option<(DVec3, DQuat)>,
}

impl Object {
    pub fn new(spec: &ObjectSpec) -> Self {
        Object {
            spec: spec.clone(),
            position: DVec3::from_array(spec.position),
            orientation: DQuat::IDENTITY,
            state: ObjectState::Upright,
            in_contact: false,
            grip: None,
        }
    }

    pub fn radius(&self) -> f64 {
        0.5 * self.spec.diameter
    }

    /// The width the fingers stop at when squeezing this object.
    pub fn grasp_width(&self) -> f64 {
        self.spec.grasp_width()
    }

    /// Angle between the object's axis and vertical.
    pub fn tilt(&self) -> f64 {
        (self.orientation * DVec3::Z).angle_between(DVec3::Z)
    }
}

/// The hand's horizontal frame: origin at the fingertip centre, `u` along the hand's x (across
/// the pads), `v` along its closing axis.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HandFrame {
    pub origin: DVec3,
    pub u: DVec2,
    pub v: DVec2,
}

impl HandFrame {
    pub fn new(position: DVec3, orientation: DQuat) -> Self {
        let ux = orientation * DVec3::X;
        let u = DVec2::new(ux.x, ux.y);
        // A hand pointing straight sideways has no horizontal x axis; keep any valid frame.
        let u = u.try_normalize().unwrap_or(DVec2::X);
        HandFrame {
            origin: position,
            u,
            v: u.perp(),
        }
    }

    pub fn to_local(self, p: DVec3) -> DVec2 {
        let d = DVec2::new(p.x - self.origin.x, p.y - self.origin.y);
        DVec2::new(d.dot(self.u), d.dot(self.v))
    }

    pub fn to_world_dir(self, d: DVec2) -> DVec2 {
        self.u * d.x + self.v * d.y
    }
}

/// An axis-aligned rectangle in the hand frame, with the height band it occupies.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Part {
    pub min: DVec2,
    pub max: DVec2,
    pub z_min: f64,
    pub z_max: f64,
}

/// Finger pads and palm for the current opening `width`.
pub(crate) fn hand_parts(spec: &HandSpec, frame: &HandFrame, width: f64) -> [Part; 3] {
    let z0 = frame.origin.z;
    let z1 = z0 + spec.finger_length;
    let (pd, t) = (0.5 * spec.pad_depth, spec.finger_thickness);
    let h = 0.5 * width;
    [
        Part {
            min: DVec2::new(-pd, h),
            max: DVec2::new(pd, h + t),
            z_min: z0,
            z_max: z1,
        },
        Part {
            min: DVec2::new(-pd, -h - t),
            max: DVec2::new(pd, -h),
            z_min: z0,
            z_max: z1,
        },
        Part {
            min: DVec2::new(-0.5 * spec.palm_depth, -0.5 * spec.palm_width),
            max: DVec2::new(0.5 * spec.palm_depth, 0.5 * spec.palm_width),
            z_min: z1,
            z_max: f64::INFINITY,
        },
    ]
}

/// Penetration of a circle (centre `c`, radius `r`) into a rectangle: (normal out of the
/// rectangle toward the circle, depth), or None when apart.
pub(crate) fn circle_rect(c: DVec2, r: f64, p: &Part) -> Option<(DVec2, f64)> {
    let q = c.clamp(p.min, p.max);
    let d = c - q;
    let dist = d.length();
    if dist > 1e-12 {
        return (dist < r).then(|| (d / dist, r - dist));
    }
    // Centre inside the rectangle: leave through the nearest side.
    let exits = [
        (c.x - p.min.x, DVec2::NEG_X),
        (p.max.x - c.x, DVec2::X),
        (c.y - p.min.y, DVec2::NEG_Y),
        (p.max.y - c.y, DVec2::Y),
    ];
    let (depth, n) = exits
        .into_iter()
        .fold((f64::INFINITY, DVec2::X), |best, e| {
            if e.0 < best.0 { e } else { best }
        });
    Some((n, depth + r))
}

/// Whether the height bands [a0, a1] and [b0, b1] overlap.
pub(crate) fn overlaps(a0: f64, a1: f64, b0: f64, b1: f64) -> bool {
    a0 < b1 && b0 < a1
}
