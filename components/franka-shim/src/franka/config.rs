//! The `[franka]` table of `config/franka-shim.toml`: what the backend sets on the robot at
//! connect, what it expects of it, and how its threads run.

use serde::Deserialize;

use fluentpick_config::ConfigError;

/// How the real-time requirements are met.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RealtimeMode {
    /// A PREEMPT_RT kernel and SCHED_FIFO for the control and node threads, or no start.
    Enforce,
    /// Whatever the kernel gives, every thread at normal priority (tests, a desk machine).
    Ignore,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrankaConfig {
    /// The robot's FCI address (`host` or `host:port`).
    pub address: String,
    /// The Franka Hand's address; empty: the robot's host, on the hand's port.
    pub gripper_address: String,
    pub realtime: RealtimeMode,
    /// SCHED_FIFO priorities with `realtime = "enforce"`: the 1 kHz torque callback above the
    /// shim's node thread; the gripper's threads stay at normal priority below both.
    pub control_priority: i32,
    pub node_priority: i32,
    /// D = 2 ζ √K per axis (the authors' controllers: ζ = 1).
    pub damping_ratio: f64,
    /// Pulls the elbow toward the joint angles of the start (N m/rad) in the task's nullspace.
    pub nullspace_stiffness: f64,
    /// libfranka's low-pass filter on the commanded torques, Hz (1000: off).
    pub cutoff_frequency: f64,
    /// No new robot state for this long: the link is lost (a fault the shim reports), ms.
    pub link_timeout_ms: f64,
    /// The shim has not handed over an equilibrium for this long: the torque callback holds
    /// where the arm is, ms.
    pub node_timeout_ms: f64,
    pub collision: Collision,
    pub load: Load,
    pub end_effector: EndEffector,
}

/// libfranka's collision behaviour: above `lower` the state flags a contact, above `upper`
/// the robot stops with a reflex. The same thresholds hold while accelerating and at rest.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Collision {
    /// N m per joint.
    pub lower_torque: [f64; 7],
    pub upper_torque: [f64; 7],
    /// N along x, y, z and N m about them, at the end effector.
    pub lower_force: [f64; 6],
    pub upper_force: [f64; 6],
}

/// A payload beyond the hand (the hand itself is set in Desk).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Load {
    /// kg
    pub mass: f64,
    /// m, in the flange frame.
    pub center_of_mass: [f64; 3],
    /// kg m², about the centre of mass, column-major.
    pub inertia: [f64; 9],
}

/// The flange-to-fingertip transform the policies assume, checked against the robot's F_T_EE
/// at connect: with another end effector set in Desk, O_T_EE is not where the fingers are.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EndEffector {
    /// m, in the flange frame.
    pub translation: [f64; 3],
    /// Rotation about the flange's z axis, degrees.
    pub yaw_deg: f64,
    pub tolerance_m: f64,
    pub tolerance_deg: f64,
}

impl Default for FrankaConfig {
    fn default() -> Self {
        FrankaConfig {
            address: "172.16.0.2".into(),
            gripper_address: String::new(),
            realtime: RealtimeMode::Enforce,
            control_priority: 90,
            node_priority: 80,
            damping_ratio: 1.0,
            nullspace_stiffness: 0.5,
            cutoff_frequency: 100.0,
            link_timeout_ms: 50.0,
            node_timeout_ms: 20.0,
            collision: Collision::default(),
            load: Load::default(),
            end_effector: EndEffector::default(),
        }
    }
}

impl Default for Collision {
    fn default() -> Self {
        // libfranka's example thresholds for contact, and room above them for a person guiding
        // the arm and for the envelope's 150 N spring before a reflex.
        Collision {
            lower_torque: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0],
            upper_torque: [80.0, 80.0, 72.0, 72.0, 64.0, 56.0, 48.0],
            lower_force: [20.0, 20.0, 20.0, 25.0, 25.0, 25.0],
            upper_force: [160.0, 160.0, 160.0, 45.0, 45.0, 45.0],
        }
    }
}

impl Default for Load {
    fn default() -> Self {
        Load {
            mass: 0.0,
            center_of_mass: [0.0; 3],
            inertia: [0.0; 9],
        }
    }
}

impl Default for EndEffector {
    fn default() -> Self {
        // The Franka Hand's fingertip frame.
        EndEffector {
            translation: [0.0, 0.0, 0.1034],
            yaw_deg: -45.0,
            tolerance_m: 0.002,
            tolerance_deg: 1.0,
        }
    }
}

impl FrankaConfig {
    /// Every value within what the robot accepts, naming the key.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |key: &'static str, why: String| Err(ConfigError::invalid(file, key, why));
        for (key, p) in [
            ("franka.control_priority", self.control_priority),
            ("franka.node_priority", self.node_priority),
        ] {
            if !(1..=99).contains(&p) {
                return bad(
                    key,
                    format!("= {p}: must be a SCHED_FIFO priority in [1, 99]"),
                );
            }
        }
        if self.control_priority <= self.node_priority {
            return bad(
                "franka.control_priority",
                "must be above franka.node_priority (the torque callback may not wait for the node)"
                    .into(),
            );
        }
        for (key, v, lo, hi) in [
            ("franka.damping_ratio", self.damping_ratio, 0.1, 3.0),
            (
                "franka.nullspace_stiffness",
                self.nullspace_stiffness,
                0.0,
                100.0,
            ),
            (
                "franka.cutoff_frequency",
                self.cutoff_frequency,
                10.0,
                1000.0,
            ),
            // Below 20 ms a late packet or two (libfranka rides them out) would be a fault.
            ("franka.link_timeout_ms", self.link_timeout_ms, 20.0, 1000.0),
            ("franka.node_timeout_ms", self.node_timeout_ms, 2.0, 1000.0),
            ("franka.load.mass", self.load.mass, 0.0, 3.0),
            (
                "franka.end_effector.tolerance_m",
                self.end_effector.tolerance_m,
                1e-4,
                0.05,
            ),
            (
                "franka.end_effector.tolerance_deg",
                self.end_effector.tolerance_deg,
                0.01,
                20.0,
            ),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return bad(key, format!("= {v}: must be in [{lo}, {hi}]"));
            }
        }
        let c = &self.collision;
        for (key, lower, upper) in [
            (
                "franka.collision.upper_torque",
                &c.lower_torque[..],
                &c.upper_torque[..],
            ),
            (
                "franka.collision.upper_force",
                &c.lower_force[..],
                &c.upper_force[..],
            ),
        ] {
            let ok = lower
                .iter()
                .zip(upper)
                .all(|(l, u)| l.is_finite() && u.is_finite() && *l > 0.0 && l <= u);
            if !ok {
                return bad(
                    key,
                    "every threshold must be positive and at least the lower one".into(),
                );
            }
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.load.center_of_mass) || !finite(&self.load.inertia) {
            return bad("franka.load", "must be finite".into());
        }
        let e = &self.end_effector;
        if !finite(&e.translation) || !e.yaw_deg.is_finite() {
            return bad("franka.end_effector", "must be finite".into());
        }
        Ok(())
    }
}
