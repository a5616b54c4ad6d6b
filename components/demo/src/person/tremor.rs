//! The hand's tremor on the stick: what a person pushing the stick adds to the push they mean.

use glam::DVec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Coloured noise on each axis of the stick: a first-order low-pass of white noise with time
/// constant `tau_s` and stationary standard deviation `sigma` (of full deflection), so the
/// shake is smooth over a tenth of a second, as a hand's is, not new every message. Seeded:
/// the same person shakes the same way in every run.
#[derive(Debug, Clone)]
pub(super) struct Tremor {
    rng: ChaCha8Rng,
    state: DVec3,
    last_us: Option<i64>,
}

impl Tremor {
    pub(super) fn new(seed: u64) -> Self {
        Tremor {
            rng: ChaCha8Rng::seed_from_u64(seed),
            state: DVec3::ZERO,
            last_us: None,
        }
    }

    /// The stick at `now_us` for a push `u`: `u` plus the shake, within the stick's [-1, 1].
    /// A stick let go (`u` zero) does not shake; `sigma` 0 never draws.
    pub(super) fn shake(&mut self, now_us: i64, u: DVec3, sigma: f64, tau_s: f64) -> DVec3 {
        if sigma <= 0.0 || u == DVec3::ZERO {
            return u;
        }
        let dt = self
            .last_us
            .map_or(f64::INFINITY, |t| (now_us - t).max(0) as f64 * 1e-6);
        self.last_us = Some(now_us);
        let keep = (-dt / tau_s).exp();
        let fresh = (1.0 - keep * keep).sqrt() * sigma;
        let mut draw = || StandardNormal.sample(&mut self.rng);
        let white = DVec3::new(draw(), draw(), draw());
        self.state = self.state * keep + white * fresh;
        (u + self.state).clamp(DVec3::splat(-1.0), DVec3::splat(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shake_has_the_asked_spread_is_smooth_and_repeats_for_a_seed() {
        let (sigma, tau) = (0.05, 0.1);
        let push = DVec3::new(0.35, 0.0, 0.0);
        let run = |seed| {
            let mut t = Tremor::new(seed);
            (0..20_000)
                .map(|k| t.shake(k * 10_000, push, sigma, tau) - push)
                .collect::<Vec<_>>()
        };
        let a = run(7);
        assert_eq!(a, run(7));
        assert_ne!(a, run(8));
        let sd = (a.iter().map(|d| d.y * d.y).sum::<f64>() / a.len() as f64).sqrt();
        assert!((sd - sigma).abs() < 0.1 * sigma, "{sd}");
        // Successive messages 10 ms apart: correlated by exp(-0.1), not independent.
        let lag: f64 = a.windows(2).map(|w| w[0].y * w[1].y).sum::<f64>() / a.len() as f64;
        let r = lag / (sd * sd);
        assert!((r - (-0.01_f64 / tau).exp()).abs() < 0.05, "{r}");
        // Let go, or a steady hand: the stick is exactly what is meant.
        let mut t = Tremor::new(7);
        assert_eq!(t.shake(0, DVec3::ZERO, sigma, tau), DVec3::ZERO);
        assert_eq!(t.shake(0, push, 0.0, tau), push);
        // Never past the stick's travel.
        let full = DVec3::ONE;
        assert!((0..100).all(|k| t.shake(k * 10_000, full, 0.5, tau).max_element() <= 1.0));
    }
}
