//! MUDS behaviour: α rule, bounded/unbounded modes, arrest, MU inference, wrap-around,
//! corrections, frames.

#![allow(clippy::needless_range_loop)]

use fluentpick_policy::muds::col;
use fluentpick_policy::{
    AttractorMode, Correction, DemoSample, Demonstration, FramedPolicy, MudsConfig, MudsPolicy,
};
use glam::{DAffine3, DQuat, DVec3, EulerRot};

/// A straight demo along ±y at 0.1 m/s (Δx label 2 cm), EE pointing down (roll ≈ π, wrapping
/// across ±π), gripper closing halfway.
fn samples(sign: f64) -> Vec<DemoSample> {
    (0..800)
        .map(|i| {
            let t = i as f64 * 0.01;
            let y = if t < 0.2 {
                0.0
            } else {
                sign * (0.1 * (t - 0.2) + 5e-5)
            };
            let roll = std::f64::consts::PI + 0.05 * (3.0 * t).sin();
            DemoSample {
                t_s: t,
                position: DVec3::new(0.5, y, 0.3),
                orientation: DQuat::from_euler(EulerRot::XYZ, roll, 0.0, 0.2 * t),
                gripper_width: if t < 4.0 { 0.08 } else { 0.0 },
            }
        })
        .collect()
}

fn config() -> MudsConfig {
    MudsConfig {
        restarts: 2,
        ..MudsConfig::default()
    }
}

fn policy(sign: f64, cfg: &MudsConfig) -> MudsPolicy {
    MudsPolicy::train(
        &Demonstration::from_samples(&samples(sign)).unwrap(),
        cfg,
        3,
    )
    .unwrap()
}

#[test]
fn follows_the_demonstration_on_data() {
    let mut p = policy(1.0, &config());
    assert!(p.points() > 70);
    let h = p.hyper().clone();
    let b = p.config().bounds;
    assert!(h.sigma_f2 >= b.sigma_f2.0 && h.sigma_f2 <= b.sigma_f2.1);
    let x = DVec3::new(0.5, 0.3, 0.3);
    let c = p.query(x, DQuat::IDENTITY);
    assert!(!c.arrested && c.normalized_variance < 0.5);
    assert!((c.gamma - 1.0).abs() < 1e-12, "γ starts at 1");
    assert!((c.attractor.y - 0.02).abs() < 2e-3, "{:?}", c.attractor);
    assert!(c.attractor.x.abs() < 2e-3 && c.attractor.z.abs() < 2e-3);
    assert_eq!(c.stiffness, DVec3::splat(600.0));
    assert!((c.position - (x + c.attractor)).length() < 1e-15);
}

#[test]
fn alpha_caps_the_stabilising_force_at_f_max() {
    let mut p = policy(1.0, &config());
    let l = p.hyper().lengthscales.clone();
    let mut max_force: f64 = 0.0;
    for i in 0..p.points() {
        let xi = p.gp().input(i).to_vec();
        let probe = DVec3::new(xi[0] + l[0], xi[1] + l[1], xi[2] + l[2]);
        max_force = max_force.max(p.query(probe, DQuat::IDENTITY).stabilizing_force.length());
    }
    assert!(
        (max_force - p.config().f_max).abs() < 1e-9 * p.config().f_max,
        "{max_force}"
    );
    // The force points back towards the data.
    let off = DVec3::new(0.5 + l[0], 0.3, 0.3);
    let c = p.query(off, DQuat::IDENTITY);
    assert!(c.stabilizing_force.x < 0.0);
    p.set_stabilize(false);
    let c2 = p.query(off, DQuat::IDENTITY);
    assert_eq!(c2.stabilizing_force, DVec3::ZERO);
    assert!((c2.attractor - c.attractor).x > 0.0);
}

#[test]
fn the_stabilising_force_never_exceeds_f_max_beside_the_data() {
    let mut p = policy(1.0, &config());
    let f_max = p.config().f_max;
    let l = p.hyper().lengthscales.clone();
    // Beside the demonstration (along ±y at x 0.5, z 0.3), off it across every axis by up to
    // three length-scales: the probe rule alone lets the force peak between its probes.
    let mut peak: f64 = 0.0;
    for i in 0..=30 {
        for (ax, az) in [(1.0, 0.0), (0.0, 1.0), (0.7, 0.7), (-1.0, 0.0)] {
            let s = i as f64 * 0.1;
            let x = DVec3::new(0.5 + ax * s * l[0], 0.3, 0.3 + az * s * l[2]);
            let f = p.query(x, DQuat::IDENTITY).stabilizing_force.length();
            assert!(f <= f_max * (1.0 + 1e-12), "{f} N at {x}");
            peak = peak.max(f);
        }
    }
    assert!(
        peak > 0.99 * f_max,
        "the cap is reached beside the data: {peak} N"
    );
}

#[test]
fn a_held_correction_moves_the_attractor_over_beside_the_data() {
    // As the stick is held across the motion a few centimetres beside the demonstration, the
    // correction's pull (at most K·bound) must outgrow the stabilising force back (at most
    // F_max), or the motion cannot be reshaped sideways.
    let mut p = policy(1.0, &config());
    // Half a length-scale off, where the probe rule alone lets the force back reach twice
    // F_max (there the held stick moved the attractor over by 1.4 mm, not 19).
    let x = DVec3::new(0.5 + 0.5 * p.hyper().lengthscales[0], 0.3, 0.3);
    for _ in 0..100 {
        p.correct_attractor(x, DVec3::new(1.0, 0.0, 0.0)).unwrap();
    }
    let c = p.query(x, DQuat::IDENTITY);
    assert!(c.attractor.x > 0.01, "{:?}", c.attractor);
}

fn check_bound_rule(c: &fluentpick_policy::MudsCommand, cfg: &MudsConfig, mu_times_gamma: DVec3) {
    for a in 0..3 {
        let f = cfg.stiffness * mu_times_gamma[a] + c.stabilizing_force[a];
        if f.abs() > cfg.stiffness * cfg.attractor_bound {
            assert_eq!(c.attractor[a], cfg.attractor_bound.copysign(f));
            assert!(
                (c.stiffness[a] - (f.abs() / cfg.attractor_bound).min(cfg.stiffness_max)).abs()
                    < 1e-9
            );
        } else {
            assert!((c.attractor[a] - f / cfg.stiffness).abs() < 1e-12);
        }
    }
}

#[test]
fn gamma_bounded_holds_the_bound_on_both_sides_and_attractor_only_does_not_clamp() {
    for sign in [1.0, -1.0] {
        let cfg = MudsConfig {
            stabilize: false,
            ..config()
        };
        let mut p = policy(sign, &cfg);
        let x = DVec3::new(0.5, sign * 0.3, 0.3);
        let before = p.query(x, DQuat::IDENTITY);
        for _ in 0..40 {
            assert_eq!(p.correct_gamma(x, 1).unwrap(), Correction::Spread);
        }
        let c = p.query(x, DQuat::IDENTITY);
        assert!(c.gamma > 2.5, "γ raised: {}", c.gamma);
        let mu = before.attractor; // γ was 1 and no stabilising term
        check_bound_rule(&c, &cfg, mu * c.gamma);
        assert_eq!(c.attractor.y, sign * 0.04, "held at the bound");
        assert!(c.stiffness.y > 600.0, "stiffness raised instead");
        p.set_mode(AttractorMode::AttractorOnly);
        let c = p.query(x, DQuat::IDENTITY);
        assert_eq!(c.gamma, 1.0);
        assert!((c.attractor - mu).length() < 1e-12);
        assert_eq!(p.correct_gamma(x, 1).unwrap(), Correction::Ignored);
    }
    // Unclamped: a large stabilising force passes through in attractor-only mode.
    let cfg = MudsConfig {
        f_max: 60.0,
        ..config()
    };
    let mut p = policy(1.0, &cfg);
    let l = p.hyper().lengthscales.clone();
    let mut seen = false;
    for i in 0..p.points() {
        let xi = p.gp().input(i).to_vec();
        let probe = DVec3::new(xi[0] + l[0], xi[1] + l[1], xi[2] + l[2]);
        p.set_mode(AttractorMode::GammaBounded);
        let cb = p.query(probe, DQuat::IDENTITY);
        p.set_mode(AttractorMode::AttractorOnly);
        let cu = p.query(probe, DQuat::IDENTITY);
        let dx = cu.attractor - cb.stabilizing_force / cfg.stiffness; // μ (γ = 1)
        check_bound_rule(&cb, &cfg, dx);
        if cu.attractor.abs().max_element() > cfg.attractor_bound + 1e-6 {
            seen = true;
            assert!(cb.attractor.abs().max_element() <= cfg.attractor_bound + 1e-15);
        }
    }
    assert!(seen, "some probe needs more than the bound");
}

#[test]
fn arrests_by_ramping_stiffness_where_uncertain() {
    let cfg = MudsConfig {
        stabilize: false,
        ..config()
    };
    let mut p = policy(1.0, &cfg);
    let far = p.query(DVec3::new(2.0, 2.0, 2.0), DQuat::IDENTITY);
    assert!(far.arrested);
    assert!(far.stiffness.length() < 1e-9 && far.rotational_stiffness < 1e-9);
    let mut ramp = false;
    for k in 0..400 {
        let x = DVec3::new(0.5 + k as f64 * 0.001, 0.3, 0.3);
        let c = p.query(x, DQuat::IDENTITY);
        let r = c.normalized_variance;
        if r > 0.99 && r < 0.9999 {
            let s = (1.0 - r) / 0.01;
            assert!(c.arrested);
            assert!(
                (c.stiffness.x - 600.0 * s).abs() < 1e-9
                    && (c.rotational_stiffness - 30.0 * s).abs() < 1e-9
            );
            ramp = true;
        } else if r <= 0.99 {
            assert!(!c.arrested && c.stiffness.x == 600.0);
        }
    }
    assert!(ramp, "walked through the ramp");
}

#[test]
fn minimum_uncertainty_inference_uses_the_most_correlated_sample() {
    let cfg = MudsConfig {
        max_rotation_step: std::f64::consts::PI, // no rotation is larger: no limit
        ..config()
    };
    let mut p = policy(1.0, &cfg);
    let demo = Demonstration::from_samples(&samples(1.0)).unwrap();
    // Far to the side of the closed-gripper end: width stays the taught 0, not the prior mean.
    for (x, want_w) in [
        (DVec3::new(0.9, 0.7, 0.3), 0.0),
        (DVec3::new(0.9, -0.2, 0.3), 0.08),
    ] {
        let c = p.query(x, DQuat::IDENTITY);
        let j = c.most_correlated;
        assert!((c.gripper_width - p.gp().label(j)[col::WIDTH].clamp(0.0, 0.08)).abs() < 1e-15);
        assert!(
            (c.gripper_width - want_w).abs() < 1e-2,
            "{x}: {}",
            c.gripper_width
        );
        // Orientation: the demonstrated one there (roll ≈ π, wrapping), not the identity.
        let taught = demo.samples[j].orientation;
        assert!(
            c.orientation.angle_between(taught) < 0.03,
            "{}",
            c.orientation.angle_between(taught)
        );
    }
}

#[test]
fn the_width_is_the_taught_label_even_where_the_data_ends() {
    let mut p = policy(1.0, &config());
    // At the start of the demonstration the GP's prediction shrinks towards its zero prior; the
    // command must still be the taught open width, or the hand would close at the start.
    let start = DVec3::new(0.5, 0.0, 0.3);
    let c = p.query(start, DQuat::IDENTITY);
    let j = c.most_correlated;
    assert_eq!(c.gripper_width, 0.08);
    assert!(
        p.gp().mean_at_sample(j, col::WIDTH) < 0.08 - 1e-4,
        "the smoothed prediction differs there: {}",
        p.gp().mean_at_sample(j, col::WIDTH)
    );
}

#[test]
fn orientation_is_step_limited_per_command() {
    let mut p = policy(1.0, &config());
    let c = p.query(DVec3::new(0.5, 0.3, 0.3), DQuat::IDENTITY);
    assert!((c.orientation.angle_between(DQuat::IDENTITY) - 18f64.to_radians()).abs() < 1e-7);
}

#[test]
fn attractor_corrections_spread_insert_and_respect_the_dead_zone() {
    let mut p = policy(1.0, &config());
    let x = DVec3::new(0.5, 0.3, 0.3);
    let labels: Vec<f64> = (0..p.points()).map(|i| p.gp().label(i)[0]).collect();
    assert_eq!(
        p.correct_attractor(x, DVec3::new(0.04, -0.04, 0.0))
            .unwrap(),
        Correction::Ignored
    );
    assert_eq!(
        labels,
        (0..p.points())
            .map(|i| p.gp().label(i)[0])
            .collect::<Vec<_>>()
    );
    let before = p.query(x, DQuat::IDENTITY).attractor;
    assert_eq!(
        p.correct_attractor(x, DVec3::new(0.5, 0.0, 0.0)).unwrap(),
        Correction::Spread
    );
    let h = p.hyper().clone();
    for i in 0..p.points() {
        let k = h.k(p.gp().input(i), &x.to_array()) / h.max_variance();
        assert!((p.gp().label(i)[0] - (labels[i] + 0.02 * k).clamp(-0.04, 0.04)).abs() < 1e-15);
    }
    assert!(p.query(x, DQuat::IDENTITY).attractor.x > before.x + 0.01);
    // Uncertain region: a new point instead, its label the prediction plus ε, clipped.
    let n = p.points();
    let far = DVec3::new(0.8, 0.3, 0.3);
    assert_eq!(
        p.correct_attractor(far, DVec3::new(0.0, 0.0, 1.0)).unwrap(),
        Correction::Inserted
    );
    assert_eq!(p.points(), n + 1);
    let l = p.gp().label(n);
    assert!(l[2] > 0.039 && l[2] <= 0.04);
    assert!(
        p.query(far, DQuat::IDENTITY).normalized_variance < 0.5,
        "now known"
    );
    // γ and width corrections.
    let g0 = p.query(x, DQuat::IDENTITY).gamma;
    p.correct_gamma(x, -2).unwrap();
    assert!(p.query(x, DQuat::IDENTITY).gamma < g0 - 0.1);
    let xw = DVec3::new(0.5, 0.1, 0.3);
    let w0 = p.query(xw, DQuat::IDENTITY).gripper_width;
    p.correct_gripper(xw, -1).unwrap();
    assert!(p.query(xw, DQuat::IDENTITY).gripper_width < w0 - 0.005);
    assert!(
        p.correct_attractor(x, DVec3::new(f64::NAN, 0.0, 0.0))
            .is_err()
    );
}

#[test]
fn framed_policy_matches_the_local_one() {
    let frame = DAffine3::from_rotation_translation(
        DQuat::from_rotation_z(0.8),
        DVec3::new(0.2, -0.1, 0.05),
    );
    let world: Vec<DemoSample> = samples(1.0)
        .iter()
        .map(|s| DemoSample {
            position: frame.transform_point3(s.position),
            orientation: DQuat::from_rotation_z(0.8) * s.orientation,
            ..*s
        })
        .collect();
    let cfg = config();
    let mut fp = FramedPolicy::train("object", frame, &[world], &cfg, 3).unwrap();
    let mut local = policy(1.0, &cfg);
    let xl = DVec3::new(0.52, 0.25, 0.3);
    let cl = local.query(xl, DQuat::IDENTITY);
    let cw = fp.query_world(
        frame,
        frame.transform_point3(xl),
        DQuat::from_rotation_z(0.8),
    );
    let d = (cw.position - frame.transform_point3(cl.position)).length();
    assert!(d < 1e-9, "{d} {:?} {:?}", fp.policy.hyper(), local.hyper());
    assert!(
        cw.orientation
            .angle_between(DQuat::from_rotation_z(0.8) * cl.orientation)
            < 1e-9
    );
    let r = DQuat::from_rotation_z(0.8);
    assert!((cw.stiffness * (r * DVec3::X)).abs_diff_eq(
        DQuat::from_rotation_z(0.8) * (DVec3::X * cl.stiffness.x),
        1e-9
    ));
    assert_eq!(fp.frame, "object");
}

/// Inputs that size memory have a stated bound and fail before allocating: a million points
/// (8 TB of kernel matrix) and a hundred million restarts (7 GB of start points) are refused.
#[test]
fn a_fit_too_large_for_memory_is_refused_up_front() {
    use fluentpick_policy::gp::MAX_POINTS;
    use fluentpick_policy::muds::MAX_RESTARTS;
    use fluentpick_policy::{Bounds, FitOptions, Gp, Hyper, fit};
    use nalgebra::DMatrix;
    let n = 1_000_000;
    let x = DMatrix::from_fn(n, 1, |i, _| i as f64);
    let y = DMatrix::from_fn(n, 1, |i, _| (i as f64).sin());
    let hyper = Hyper {
        sigma_f2: 1.0,
        lengthscales: vec![1.0],
        noise: 1e-3,
    };
    let opts = |restarts| FitOptions {
        init: hyper.clone(),
        bounds: Bounds::default(),
        restarts,
        seed: 0,
    };
    let msg = fit(&x, &y, &opts(0)).unwrap_err().to_string();
    assert!(msg.contains(&format!("at most {MAX_POINTS}")), "{msg}");
    let msg = Gp::new(&x, &y, hyper.clone()).unwrap_err().to_string();
    assert!(msg.contains(&format!("at most {MAX_POINTS}")), "{msg}");
    let small = DMatrix::from_fn(10, 1, |i, _| i as f64);
    let msg = fit(&small, &small, &opts(100_000_000))
        .unwrap_err()
        .to_string();
    assert!(msg.contains(&format!("at most {MAX_RESTARTS}")), "{msg}");
    // At the bounds, a fit runs.
    assert!(fit(&small, &small, &opts(MAX_RESTARTS.min(30))).is_ok());
}
