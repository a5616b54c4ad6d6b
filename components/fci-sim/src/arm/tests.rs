use super::*;

const DT: f64 = 1e-3;

fn arm() -> Arm {
    Arm::new(&SimRobotConfig::default())
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn zero_torque_holds_the_pose() {
    let mut arm = arm();
    let q0 = arm.q;
    for _ in 0..2000 {
        arm.step(&[0.0; 7], &[0.0; 3], DT);
    }
    let drift: Vec<f64> = (0..7).map(|i| arm.q[i] - q0[i]).collect();
    assert!(max_abs(&drift) < 1e-9, "drift {drift:?}");
    assert!(max_abs(&arm.dq) < 1e-9);
}

#[test]
fn damping_drains_the_energy_of_a_moving_arm() {
    let mut arm = arm();
    arm.dq = [0.3, -0.2, 0.3, 0.2, -0.4, 0.3, 0.5];
    let mut energy = arm.kinetic_energy();
    let start = energy;
    for _ in 0..3000 {
        arm.step(&[0.0; 7], &[0.0; 3], DT);
        let now = arm.kinetic_energy();
        assert!(
            now <= energy * (1.0 + 1e-6),
            "energy rose: {energy} -> {now}"
        );
        energy = now;
    }
    assert!(energy < 0.25 * start, "{start} -> {energy}");
}

#[test]
fn a_torque_moves_its_own_joint_most() {
    for joint in 0..7 {
        let mut arm = arm();
        let q0 = arm.q;
        let mut tau = [0.0; 7];
        tau[joint] = 0.5;
        for _ in 0..50 {
            arm.step(&tau, &[0.0; 3], DT);
        }
        let moved: Vec<f64> = (0..7).map(|i| arm.q[i] - q0[i]).collect();
        assert!(moved[joint] > 0.0, "joint {joint}: {moved:?}");
        let largest = (0..7)
            .max_by(|&a, &b| moved[a].abs().total_cmp(&moved[b].abs()))
            .unwrap();
        assert_eq!(largest, joint, "joint {joint}: {moved:?}");
    }
}

#[test]
fn a_push_up_lifts_the_end_effector() {
    let mut arm = arm();
    let z0 = arm.kinematics().pose[14];
    for _ in 0..100 {
        arm.step(&[0.0; 7], &[0.0, 0.0, 10.0], DT);
    }
    assert!(arm.kinematics().pose[14] > z0 + 1e-3);
}

#[test]
fn joints_stop_at_their_limits() {
    let mut arm = arm();
    let mut tau = [0.0; 7];
    tau[3] = 20.0; // joint 4's upper limit is -0.0698
    for _ in 0..3000 {
        arm.step(&tau, &[0.0; 3], DT);
    }
    assert_eq!(arm.q[3], JOINT_POSITION_LIMITS.1[3]);
    assert!(arm.dq[3] <= 0.0);
}

/// A stiff Cartesian impedance closed through the client's one-tick delay (the command
/// computed from state k acts from tick k+1) settles instead of ringing up.
#[test]
fn a_stiff_cartesian_impedance_with_one_tick_delay_settles() {
    let mut arm = arm();
    let goal = arm.kinematics().pose;
    let (k_t, k_r) = (4000.0, 200.0);
    let (d_t, d_r) = (2.0 * f64::sqrt(k_t), 2.0 * f64::sqrt(k_r));
    // start 2 cm off in x and y
    let mut tau = [0.0; 7];
    for _ in 0..20 {
        arm.step(&[0.0; 7], &[40.0, -40.0, 0.0], DT);
    }
    let mut worst_late = 0.0f64;
    for tick in 0..1500 {
        let kin = arm.kinematics();
        arm.step(&tau, &[0.0; 3], DT);
        let twist: Vec<f64> = (0..6)
            .map(|r| (0..7).map(|c| kin.jacobian[c * 6 + r] * arm.dq[c]).sum())
            .collect();
        let mut wrench = [0.0; 6];
        for r in 0..3 {
            wrench[r] = k_t * (goal[12 + r] - kin.pose[12 + r]) - d_t * twist[r];
        }
        let err = rotation_error(&goal, &kin.pose);
        for r in 0..3 {
            wrench[3 + r] = k_r * err[r] - d_r * twist[3 + r];
        }
        for (c, t) in tau.iter_mut().enumerate() {
            *t = (0..6).map(|r| kin.jacobian[c * 6 + r] * wrench[r]).sum();
        }
        if tick > 1000 {
            let e: Vec<f64> = (0..3).map(|r| goal[12 + r] - kin.pose[12 + r]).collect();
            worst_late = worst_late.max(max_abs(&e));
        }
    }
    assert!(worst_late < 1e-3, "still {worst_late} m off after 1 s");
    assert!(max_abs(&arm.dq) < 1e-2, "{:?}", arm.dq);
}

/// Small-angle rotation error `goal * pose^T` as an axis-angle vector, base frame.
fn rotation_error(goal: &[f64; 16], pose: &[f64; 16]) -> [f64; 3] {
    let r = |m: &[f64; 16], i: usize, j: usize| m[j * 4 + i];
    let mut e = [[0.0; 3]; 3];
    for (i, row) in e.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| r(goal, i, k) * r(pose, j, k)).sum();
        }
    }
    [
        0.5 * (e[2][1] - e[1][2]),
        0.5 * (e[0][2] - e[2][0]),
        0.5 * (e[1][0] - e[0][1]),
    ]
}

#[test]
fn a_load_makes_the_arm_heavier() {
    let mut light = arm();
    let mut heavy = arm();
    heavy.set_load(Load {
        mass: 2.0,
        f_x_cload: [0.0, 0.0, 0.1],
        inertia: [0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
    });
    let mut tau = [0.0; 7];
    tau[0] = 1.0;
    for _ in 0..50 {
        light.step(&tau, &[0.0; 3], DT);
        heavy.step(&tau, &[0.0; 3], DT);
    }
    assert!(heavy.dq[0] < light.dq[0]);
    assert!(heavy.kinematics().gravity[1].abs() > light.kinematics().gravity[1].abs());
}
