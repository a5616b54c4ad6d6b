//! Scenario files: the robot's start, the table, the Franka Hand, the objects, the goal and the
//! gripper's start-up delay, as TOML (`config/scenarios/*.toml`).
//!
//! Every table denies unknown keys, so a typo is an error that names the key and its line.
//! Values that parse but make no physical sense (a negative mass, `min_s > max_s`) are rejected
//! by [`Scenario::validate`] with the dotted path of the offending key.

use std::path::Path;

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// The built-in default: the paper's grocery re-shelving set-up (Fig. 3).
pub const GROCERY_TOML: &str = include_str!("../../../config/scenarios/grocery.toml");

/// Why a scenario could not be loaded: the shared configuration error. Syntax errors, unknown,
/// missing and mistyped keys name the file, the line and the key; a nonsense value names the
/// file and its dotted path (`objects[0].mass`).
pub type ScenarioError = fluentpick_config::ConfigError;

/// How far from a surface an object's base may be given and still count as standing on it, m.
pub const SURFACE_TOLERANCE_M: f64 = 1e-3;

/// A complete simulated set-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Seeds every random stream of the world (ChaCha8).
    pub seed: u64,
    pub robot: RobotSpec,
    pub table: TableSpec,
    #[serde(default)]
    pub hand: HandSpec,
    #[serde(default)]
    pub gripper_delay: DelayDistribution,
    pub goal: GoalSpec,
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
}

/// The end effector: start pose and the apparent dynamics of the impedance-controlled arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// m, base frame; the point between the fingertips.
    pub start_position: [f64; 3],
    /// Unit quaternion (w, x, y, z); [0, 1, 0, 0] points the hand down.
    #[serde(default = "down")]
    pub start_orientation: [f64; 4],
    /// kg, apparent translational mass. 1 kg with ζ = 1 gives D = 2√K, the authors' damping.
    #[serde(default = "one")]
    pub mass: f64,
    /// kg·m², apparent rotational inertia (same convention: D_rot = 2√K_rot).
    #[serde(default = "one")]
    pub inertia: f64,
    #[serde(default = "one")]
    pub damping_ratio: f64,
    #[serde(default = "one")]
    pub rotational_damping_ratio: f64,
    /// Whether a grasped object's weight pulls on the end effector (it sags by m·g/K).
    #[serde(default = "yes")]
    pub payload_gravity: bool,
}

/// The table top: a horizontal rectangle at `height`, the support for objects and a floor the
/// fingertips cannot pass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    pub height: f64,
    pub x: [f64; 2],
    pub y: [f64; 2],
    /// Where objects that fall off the table end up.
    #[serde(default = "floor")]
    pub floor_height: f64,
}

impl TableSpec {
    /// `p` (x, y) is over the table top.
    pub fn covers(&self, p: DVec3) -> bool {
        p.x >= self.x[0] && p.x <= self.x[1] && p.y >= self.y[0] && p.y <= self.y[1]
    }
}

/// The Franka Hand's geometry and limits. Contact uses a top-down model: fingers hang below the
/// palm, and the hand's yaw sets the closing axis (the hand's local y).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandSpec {
    pub max_width: f64,
    pub max_speed: f64,
    pub start_width: f64,
    /// m, from the fingertips up to the palm.
    pub finger_length: f64,
    /// m, pad thickness along the closing axis.
    pub finger_thickness: f64,
    /// m, pad extent across the closing axis (along the hand's x).
    pub pad_depth: f64,
    /// m, the palm's footprint (x, y) above the fingers. An object taller than the fingers
    /// rests against the palm while pushed.
    pub palm_depth: f64,
    pub palm_width: f64,
    /// m: the fingers catch an object whose footprint reaches within this of the pads along
    /// the hand's x (so an object pushed by the palm is caught when they close).
    pub catch_margin: f64,
}

impl Default for HandSpec {
    fn default() -> Self {
        HandSpec {
            max_width: 0.08,
            max_speed: 0.1,
            start_width: 0.08,
            finger_length: 0.054,
            finger_thickness: 0.012,
            pad_depth: 0.02,
            palm_depth: 0.02,
            palm_width: 0.2,
            catch_margin: 0.005,
        }
    }
}

/// How long a gripper command waits before the fingers start moving.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "distribution", rename_all = "snake_case", deny_unknown_fields)]
pub enum DelayDistribution {
    Fixed {
        delay_s: f64,
    },
    Uniform {
        min_s: f64,
        max_s: f64,
    },
    /// A normal distribution truncated to [min_s, max_s] (resampled until inside).
    NormalTruncated {
        mean_s: f64,
        std_s: f64,
        min_s: f64,
        max_s: f64,
    },
}

impl Default for DelayDistribution {
    /// The paper's measurement: 0.56–1.54 s over 20 rollouts.
    fn default() -> Self {
        DelayDistribution::Uniform {
            min_s: 0.56,
            max_s: 1.54,
        }
    }
}

/// The goal region: an axis-aligned box centred at `position`. Its bottom face is the support
/// (shelf board, bag bottom) a released object comes to rest on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    pub position: [f64; 3],
    pub half_extent: [f64; 3],
    /// Degrees from vertical an object may lean when released and still count as upright.
    #[serde(default = "tilt")]
    pub max_tilt_deg: f64,
}

impl GoalSpec {
    /// The height of the region's floor (the shelf board's top).
    pub fn floor(&self) -> f64 {
        self.position[2] - self.half_extent[2]
    }

    /// `p` (x, y) is over the region's floor.
    pub fn covers(&self, p: DVec3) -> bool {
        (p.x - self.position[0]).abs() <= self.half_extent[0]
            && (p.y - self.position[1]).abs() <= self.half_extent[1]
    }
}

/// One object: an upright cylinder standing on its base.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    pub name: String,
    /// Free text (e.g. "rigid", "flexible", "deformable"); physics uses the numbers below.
    #[serde(default)]
    pub kind: String,
    /// m, centre of the base.
    pub position: [f64; 3],
    pub diameter: f64,
    pub height: f64,
    /// kg
    pub mass: f64,
    /// Object–table friction coefficient: the drag it puts on the hand while pushed.
    pub friction: f64,
    /// Finger-pad friction coefficient: held if 2·μ·F ≥ m·g.
    #[serde(default = "one")]
    pub finger_friction: f64,
    /// m/s: struck faster than this, the object falls over.
    pub topple_speed: f64,
    /// Fraction of the diameter the fingers squeeze away when grasping (0 rigid, >0 deformable).
    #[serde(default)]
    pub squeeze: f64,
}

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.81;

impl ObjectSpec {
    /// How wide closed fingers hold it: its diameter less what they squeeze away.
    pub fn grasp_width(&self) -> f64 {
        self.diameter * (1.0 - self.squeeze)
    }

    /// Whether fingers squeezing it with `force_n` (N) hold it up: 2·μ·F ≥ m·g.
    pub fn held_with(&self, force_n: f64) -> bool {
        self.mass <= self.max_mass_held(force_n)
    }

    /// The heaviest such an object that fingers squeezing with `force_n` (N) hold up, kg.
    pub fn max_mass_held(&self, force_n: f64) -> f64 {
        2.0 * self.finger_friction * force_n / GRAVITY
    }
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn floor() -> f64 {
    -0.75
}
fn tilt() -> f64 {
    15.0
}
fn down() -> [f64; 4] {
    [0.0, 1.0, 0.0, 0.0]
}

/// (w, x, y, z) array to a glam quaternion.
pub fn quat_wxyz(q: [f64; 4]) -> DQuat {
    DQuat::from_xyzw(q[1], q[2], q[3], q[0])
}

/// A glam quaternion to (w, x, y, z).
pub fn wxyz(q: DQuat) -> [f64; 4] {
    [q.w, q.x, q.y, q.z]
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario::grocery()
    }
}

impl Scenario {
    /// The built-in grocery scenario (the text of `config/scenarios/grocery.toml`).
    pub fn grocery() -> Scenario {
        // The file is compiled in and covered by a test, so this cannot fail in a release.
        Scenario::from_toml_str(GROCERY_TOML, "config/scenarios/grocery.toml")
            .expect("built-in grocery scenario is valid")
    }

    /// Parses and validates; `file` only labels errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        fluentpick_config::from_toml_str(text, file)
    }

    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        fluentpick_config::load(path)
    }

    /// The scenario as a scenario file: [`Scenario::from_toml_str`] reads it back equal, so a
    /// run's set-up (a generated one too) can be run again with `fluentpick demo --scenario`.
    pub fn to_toml_string(&self) -> String {
        // Every field is a number, a string, a bool, an array or a table of them: nothing
        // the TOML serialiser refuses.
        toml::to_string(self).expect("a scenario is plain TOML")
    }

    /// Physical sanity of every value, naming the key that is wrong.
    pub fn validate(&self, file: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, why: &str| Err(ScenarioError::invalid(file, key.to_string(), why));
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let r = &self.robot;
        if !finite(&r.start_position) {
            return bad("robot.start_position", "must be finite");
        }
        let q = r.start_orientation;
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !finite(&q) || (n - 1.0).abs() > 1e-3 {
            return bad(
                "robot.start_orientation",
                "must be a unit quaternion (w, x, y, z)",
            );
        }
        for (key, v) in [
            ("robot.mass", r.mass),
            ("robot.inertia", r.inertia),
            ("robot.damping_ratio", r.damping_ratio),
            ("robot.rotational_damping_ratio", r.rotational_damping_ratio),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, "must be a positive number");
            }
        }
        let t = &self.table;
        if !finite(&[t.height, t.floor_height]) || t.floor_height > t.height {
            return bad(
                "table.floor_height",
                "must be finite and below table.height",
            );
        }
        if !(finite(&t.x) && t.x[0] < t.x[1]) {
            return bad("table.x", "must be [min, max] with min < max");
        }
        if !(finite(&t.y) && t.y[0] < t.y[1]) {
            return bad("table.y", "must be [min, max] with min < max");
        }
        let h = &self.hand;
        for (key, v) in [
            ("hand.max_width", h.max_width),
            ("hand.max_speed", h.max_speed),
            ("hand.finger_length", h.finger_length),
            ("hand.finger_thickness", h.finger_thickness),
            ("hand.pad_depth", h.pad_depth),
            ("hand.palm_depth", h.palm_depth),
            ("hand.palm_width", h.palm_width),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, "must be a positive number");
            }
        }
        if !(h.catch_margin.is_finite() && h.catch_margin >= 0.0) {
            return bad("hand.catch_margin", "must be a non-negative number");
        }
        if !(h.start_width >= 0.0 && h.start_width <= h.max_width) {
            return bad("hand.start_width", "must be within [0, hand.max_width]");
        }
        match self.gripper_delay {
            DelayDistribution::Fixed { delay_s } => {
                if !(delay_s.is_finite() && delay_s >= 0.0) {
                    return bad("gripper_delay.delay_s", "must be a non-negative number");
                }
            }
            DelayDistribution::Uniform { min_s, max_s } => {
                if !(min_s.is_finite() && min_s >= 0.0) {
                    return bad("gripper_delay.min_s", "must be a non-negative number");
                }
                if !(max_s.is_finite() && max_s >= min_s) {
                    return bad(
                        "gripper_delay.max_s",
                        "must be a number >= gripper_delay.min_s",
                    );
                }
            }
            DelayDistribution::NormalTruncated {
                mean_s,
                std_s,
                min_s,
                max_s,
            } => {
                if !(min_s.is_finite() && min_s >= 0.0) {
                    return bad("gripper_delay.min_s", "must be a non-negative number");
                }
                if !(max_s.is_finite() && max_s > min_s) {
                    return bad(
                        "gripper_delay.max_s",
                        "must be a number > gripper_delay.min_s",
                    );
                }
                if !(std_s.is_finite() && std_s > 0.0) {
                    return bad("gripper_delay.std_s", "must be a positive number");
                }
                if !(mean_s.is_finite() && mean_s >= min_s && mean_s <= max_s) {
                    return bad("gripper_delay.mean_s", "must lie within [min_s, max_s]");
                }
            }
        }
        let g = &self.goal;
        if !finite(&g.position) {
            return bad("goal.position", "must be finite");
        }
        if !(finite(&g.half_extent) && g.half_extent.iter().all(|&x| x > 0.0)) {
            return bad("goal.half_extent", "must be three positive numbers");
        }
        if !(g.max_tilt_deg.is_finite() && g.max_tilt_deg >= 0.0 && g.max_tilt_deg < 90.0) {
            return bad("goal.max_tilt_deg", "must be within [0, 90)");
        }
        // Where things are must make sense together: a goal board below the table top, an
        // object inside the table or floating above it would run and report success.
        let t = &self.table;
        if g.floor() < t.height - SURFACE_TOLERANCE_M {
            return bad(
                "goal.position",
                &format!(
                    "the goal's board (z = position.z - half_extent.z = {:.3} m) is below the table \
                     top (table.height = {} m)",
                    g.floor(),
                    t.height
                ),
            );
        }
        let start = self.start_position();
        if t.covers(start) && start.z < t.height {
            return bad(
                "robot.start_position",
                &format!(
                    "z = {} m is inside the table (table.height = {} m)",
                    start.z, t.height
                ),
            );
        }
        for (i, o) in self.objects.iter().enumerate() {
            let key = |k: &str| format!("objects[{i}].{k}");
            if o.name.is_empty() || o.name.contains('\0') {
                return bad(&key("name"), "must be a non-empty string without NUL");
            }
            if self.objects[..i].iter().any(|p| p.name == o.name) {
                return bad(&key("name"), "is used by an earlier object");
            }
            if !finite(&o.position) {
                return bad(&key("position"), "must be finite");
            }
            for (k, v) in [
                ("diameter", o.diameter),
                ("height", o.height),
                ("mass", o.mass),
                ("topple_speed", o.topple_speed),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return bad(&key(k), "must be a positive number");
                }
            }
            for (k, v) in [
                ("friction", o.friction),
                ("finger_friction", o.finger_friction),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return bad(&key(k), "must be a non-negative number");
                }
            }
            if !(o.squeeze.is_finite() && (0.0..0.5).contains(&o.squeeze)) {
                return bad(&key("squeeze"), "must be within [0, 0.5)");
            }
            // The base centre rests on the table top or on the goal's board.
            let p = DVec3::from_array(o.position);
            let on = |surface: f64| (p.z - surface).abs() <= SURFACE_TOLERANCE_M;
            if !((t.covers(p) && on(t.height)) || (g.covers(p) && on(g.floor()))) {
                let where_ = if !t.covers(p) && !g.covers(p) {
                    format!(
                        "is off the table (x in [{}, {}], y in [{}, {}])",
                        t.x[0], t.x[1], t.y[0], t.y[1]
                    )
                } else if p.z < t.height {
                    format!("is inside the table (its top at z = {} m)", t.height)
                } else {
                    format!(
                        "floats: the base centre must rest on the table top (z = {} m) or on \
                         the goal's board (z = {:.3} m)",
                        t.height,
                        g.floor()
                    )
                };
                return bad(&key("position"), &format!("{:?} {where_}", o.position));
            }
            // The fingertips start clear of it: started inside, the hand never leaves it. (The
            // held-out generator keeps a wider berth: it draws starts a person would take.)
            let across = (start - p).truncate().length();
            if across < 0.5 * o.diameter && (p.z..=p.z + o.height).contains(&start.z) {
                return bad(
                    "robot.start_position",
                    &format!("{:?} is inside objects[{i}] ({})", r.start_position, o.name),
                );
            }
        }
        Ok(())
    }

    pub fn start_position(&self) -> DVec3 {
        DVec3::from_array(self.robot.start_position)
    }

    pub fn start_orientation(&self) -> DQuat {
        quat_wxyz(self.robot.start_orientation).normalize()
    }
}

impl fluentpick_config::NodeConfig for Scenario {
    type Error = ScenarioError;
    fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        Scenario::validate(self, origin)
    }
}
