//! The simulated robot's fixed parameters, shared by its arm and its server.

/// cos 45° as Desk reports it in the hand's `F_T_EE`, rounded to four places.
#[allow(clippy::approx_constant)]
const C45: f64 = 0.7071;

/// The simulated robot's fixed parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRobotConfig {
    /// Joint angles at start (rad).
    pub q0: [f64; 7],
    /// Flange to end effector as Desk reports it, column-major.
    pub f_t_ee: [f64; 16],
    /// End-effector mass (kg).
    pub m_ee: f64,
    /// End-effector centre of mass in the flange frame (m).
    pub f_x_cee: [f64; 3],
    /// End-effector inertia about its centre of mass, column-major 3x3 (kg m^2).
    pub i_ee: [f64; 9],
    /// Viscous joint friction (N m s/rad).
    pub joint_damping: [f64; 7],
    /// Rotor inertia seen at each joint (kg m^2), added to the mass matrix. The URDF has none;
    /// without it the wrist (3e-3 kg m^2) cannot take the damping gains used on real arms
    /// through the loop's one-cycle delay.
    pub armature: [f64; 7],
    /// The 1 kHz tick runs this many ppm fast (+) or slow (-).
    pub clock_skew_ppm: f64,
    /// Largest change (Nm) between a command and the torque the state it answers reported,
    /// above which the robot stops with `controller_torque_discontinuity`.
    pub torque_rate_limit: f64,
    /// States a running motion may go without a command before the robot stops with
    /// `communication_constraints_violation`.
    pub max_command_lag: u64,
}

impl Default for SimRobotConfig {
    /// A ready pose with the Franka Hand as Desk configures it.
    fn default() -> SimRobotConfig {
        SimRobotConfig {
            q0: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
            f_t_ee: [
                C45, -C45, 0.0, 0.0, C45, C45, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.1034, 1.0,
            ],
            m_ee: 0.73,
            f_x_cee: [-0.01, 0.0, 0.03],
            i_ee: [0.001, 0.0, 0.0, 0.0, 0.0025, 0.0, 0.0, 0.0, 0.0017],
            joint_damping: [0.5; 7],
            armature: [0.1; 7],
            clock_skew_ppm: 0.0,
            torque_rate_limit: 1.0 + 1e-6,
            max_command_lag: 20,
        }
    }
}
