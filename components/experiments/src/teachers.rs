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
}

/// How much faster a participant demonstrates when asked for a fast demonstration (T2).
pub const FAST_DEMO: f64 = 2.0;

/// `n` participants from `seed`, around the teacher model `base`. What differs between people, as far as the teacher model has
/// it: how fast they move their hand in the demonstration, how quickly they press again
/// (reaction), how hard they push the stick, how early they close and how fast they let the
/// hand meet the object. (Stick noise is not modelled: the model's presses are exact.)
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
            Participant {
                name: format!("P{}", i + 1),
                temperament: t,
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
        }
    }
}
