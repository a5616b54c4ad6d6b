//! E5's simulated participants: teacher models that differ as people do, drawn from a seed.

use fluentpick_demo::person::Temperament;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One simulated participant.
#[derive(Debug, Clone, PartialEq)]
pub struct Participant {
    pub name: String,
    /// Their comfortable demonstration (T1); T2 asks them for one [`FAST_DEMO`] times faster.
    pub temperament: Temperament,
    /// The trial whose way of correcting they prefer, "T1" or "T2" (the paper's participants
    /// had clear personal preferences and, as a group, none).
    pub prefers: &'static str,
}

impl Participant {
    /// How they teach in `trial`: as themselves in the one they prefer; in the other, less at
    /// ease (slower to press again, shakier on the stick, by [`ILL_AT_EASE`]).
    pub fn in_trial(&self, trial: &str) -> Temperament {
        let mut t = self.temperament.clone();
        if trial != self.prefers {
            t.gamma_press_period_s *= ILL_AT_EASE;
            t.stick_noise *= ILL_AT_EASE;
        }
        t
    }
}

/// How much slower to press again and shakier a participant is in the trial they do not prefer. The
/// paper measured preferences, not what they cost; this is the model's assumption, and the
/// report says so.
pub const ILL_AT_EASE: f64 = 1.5;

/// How much faster a participant demonstrates when asked for a fast demonstration (T2).
pub const FAST_DEMO: f64 = 2.0;

/// The most a participant's hand shakes the stick beyond the given model's (standard deviation
/// per axis, of full deflection): such a tremor crosses the attractor's 0.05 dead zone now and
/// then.
pub const MAX_STICK_NOISE: f64 = 0.08;

/// `n` participants from `seed`, around the teacher model `base`. What differs between
/// people: how fast they move their hand in the demonstration, how quickly they press again,
/// how hard they push the stick, how early they close, how fast they let the hand meet the
/// object, how soon they react once a round is under way, how much their hand shakes the
/// stick, and which trial's way of correcting they prefer.
pub fn participants(n: usize, seed: u64, base: &Temperament) -> Vec<Participant> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let mut t = base.clone();
            let mut scale = |v: &mut f64, lo: f64, hi: f64| *v *= rng.gen_range(lo..=hi);
            scale(&mut t.demo_speed, 0.7, 1.3);
            scale(&mut t.gamma_press_period_s, 1.0, 3.0);
            scale(&mut t.push_strength, 0.7, 1.3);
            scale(&mut t.close_lead_s, 0.8, 1.2);
            scale(&mut t.contact_speed, 0.8, 1.2);
            scale(&mut t.reaction_s, 0.8, 1.3);
            t.stick_noise += rng.gen_range(0.0..=MAX_STICK_NOISE);
            let prefers = if rng.gen_bool(0.5) { "T1" } else { "T2" };
            Participant {
                name: format!("P{}", i + 1),
                temperament: t,
                prefers,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn participants_differ_and_are_reproducible() {
        let base = Temperament::default();
        let a = participants(4, 3, &base);
        assert_eq!(a, participants(4, 3, &base));
        assert_ne!(a[0].temperament, a[1].temperament);
        for p in &a {
            let s = p.temperament.demo_speed / base.demo_speed;
            assert!((0.7..=1.3).contains(&s), "{s}");
            let shake = p.temperament.stick_noise - base.stick_noise;
            assert!((0.0..=MAX_STICK_NOISE).contains(&shake));
            let r = p.temperament.reaction_s / base.reaction_s;
            assert!((0.8..=1.3).contains(&r), "{r}");
            // As themselves in the trial they prefer, less at ease in the other.
            let other = if p.prefers == "T1" { "T2" } else { "T1" };
            assert_eq!(p.in_trial(p.prefers), p.temperament);
            let ill = p.in_trial(other);
            let period = p.temperament.gamma_press_period_s * ILL_AT_EASE;
            assert_eq!(ill.gamma_press_period_s, period);
            assert_eq!(ill.stick_noise, p.temperament.stick_noise * ILL_AT_EASE);
        }
        let many = participants(40, 3, &base);
        let t1 = many.iter().filter(|p| p.prefers == "T1").count();
        assert!((10..=30).contains(&t1), "{t1} of 40 prefer T1");
    }
}
