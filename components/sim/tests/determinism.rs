//! The gripper delay follows its distribution; one seed gives one run, bit for bit.
mod common;

use common::{DT, act, minimal, sweep};
use fluentpick_sim::{DelayDistribution, GripperCommand, Scenario, World, sample_delay};
use glam::DVec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Kolmogorov–Smirnov statistic of `xs` against `cdf`.
fn ks(mut xs: Vec<f64>, cdf: impl Fn(f64) -> f64) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len() as f64;
    xs.iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = cdf(x);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}

fn erf(x: f64) -> f64 {
    // Abramowitz & Stegun 7.1.26, |error| < 1.5e-7.
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let y = 1.0
        - t * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))))
            * (-x * x).exp();
    y.copysign(x)
}

fn phi(x: f64) -> f64 {
    0.5 * (1.0 + erf(x / std::f64::consts::SQRT_2))
}

/// KS critical value at alpha = 0.001.
fn critical(n: usize) -> f64 {
    1.95 / (n as f64).sqrt()
}

#[test]
fn uniform_delay_matches_its_distribution() {
    let d = DelayDistribution::Uniform {
        min_s: 0.56,
        max_s: 1.54,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let xs: Vec<f64> = (0..4000).map(|_| sample_delay(&d, &mut rng)).collect();
    assert!(xs.iter().all(|&x| (0.56..=1.54).contains(&x)));
    let stat = ks(xs, |x| ((x - 0.56) / 0.98).clamp(0.0, 1.0));
    assert!(stat < critical(4000), "KS {stat}");
}

#[test]
fn truncated_normal_delay_matches_its_distribution() {
    let (m, s, lo, hi) = (0.93, 0.25, 0.56, 1.54);
    let d = DelayDistribution::NormalTruncated {
        mean_s: m,
        std_s: s,
        min_s: lo,
        max_s: hi,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let xs: Vec<f64> = (0..4000).map(|_| sample_delay(&d, &mut rng)).collect();
    assert!(xs.iter().all(|&x| (lo..=hi).contains(&x)));
    let (a, b) = (phi((lo - m) / s), phi((hi - m) / s));
    let stat = ks(xs, |x| ((phi((x - m) / s) - a) / (b - a)).clamp(0.0, 1.0));
    assert!(stat < critical(4000), "KS {stat}");
    // And the uniform samples do NOT pass against this truncated normal (the test has power).
    let u = DelayDistribution::Uniform {
        min_s: lo,
        max_s: hi,
    };
    let us: Vec<f64> = (0..4000).map(|_| sample_delay(&u, &mut rng)).collect();
    assert!(ks(us, |x| ((phi((x - m) / s) - a) / (b - a)).clamp(0.0, 1.0)) > critical(4000));
}

#[test]
fn delays_seen_in_the_world_match_the_distribution() {
    // Chi-square over 7 equal bins of the world's measured command-to-motion delays.
    let mut s = common::empty();
    s.gripper_delay = DelayDistribution::Uniform {
        min_s: 0.56,
        max_s: 1.54,
    };
    let mut w = World::new(&s);
    let p = w.ee().position;
    let mut delays = Vec::new();
    for seq in 0..350 {
        let width = if seq % 2 == 0 { 0.0 } else { 0.08 };
        w.gripper_command(seq, GripperCommand::move_to(width, 0.1));
        let sent = w.time_us();
        while w.gripper().motion_start_utime < sent
            || w.gripper().last_sequence != seq
            || w.gripper().busy
        {
            w.step(DT, &act(p, 600.0));
        }
        delays.push((w.gripper().motion_start_utime - sent) as f64 * 1e-6);
    }
    let bins = 7;
    let mut counts = vec![0usize; bins];
    for d in &delays {
        assert!((0.56..=1.541).contains(d), "{d}");
        counts[(((d - 0.56) / 0.98 * bins as f64) as usize).min(bins - 1)] += 1;
    }
    let e = delays.len() as f64 / bins as f64;
    let chi2: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
    // chi-square, 6 degrees of freedom, p = 0.001: 22.46
    assert!(chi2 < 22.46, "chi2 {chi2} counts {counts:?}");
}

fn run(s: &Scenario) -> Vec<String> {
    let mut w = World::new(s);
    let mut trace = Vec::new();
    sweep(&mut w, DVec3::X, 0.2, 0.3, 2000.0);
    w.gripper_command(1, GripperCommand::grasp(0.0, 0.1, 5.0));
    for i in 0..3000 {
        let p = DVec3::new(
            0.46 + 0.2 * (i as f64 * DT).min(0.6),
            -0.30,
            0.10 + 0.05 * (i as f64 * DT),
        );
        w.step(DT, &act(p, 2000.0));
        if i % 10 == 0 {
            trace.push(format!("{:?} {:?} {:?}", w.ee(), w.gripper(), w.snapshot()));
        }
    }
    trace.push(format!("{:?}", w.drain_events()));
    trace
}

#[test]
fn one_seed_one_run() {
    let s = minimal([0.40, -0.30, 0.10]);
    let mut s = s;
    s.gripper_delay = DelayDistribution::Uniform {
        min_s: 0.56,
        max_s: 1.54,
    };
    assert_eq!(run(&s), run(&s));
    let mut other = s.clone();
    other.seed += 1;
    assert_ne!(run(&s), run(&other), "the seed matters");
}
