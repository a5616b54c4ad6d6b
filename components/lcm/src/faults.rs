//! Injected delivery faults, for trying a system under a lossy network: each subscriber's copy
//! of a message may be dropped, duplicated or held back behind the next message to that
//! subscriber (reordered), independently and from a seeded random stream, as each receiver of a
//! multicast loses and reorders on its own.
//!
//! Asked for on the bus URL of any provider: `memq://?fault_drop=0.05&fault_dup=0.01&
//! fault_reorder=0.02&fault_seed=7`, and `fault_delay=0.05&fault_delay_ms=20` to deliver a copy
//! that much later on the wall clock (for live buses: lockstep's simulated time does not pass
//! while it waits). Off unless asked for; lcm-proj/lcm has no such options, so a URL that asks
//! for them is fluentpick's own.

use crate::LcmError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Probabilities per delivered copy, in [0, 1], and the seed of their random stream.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Faults {
    pub drop: f64,
    pub duplicate: f64,
    pub reorder: f64,
    /// Probability that a copy is delivered `delay_ms` later (wall clock).
    pub delay: f64,
    pub delay_ms: f64,
    pub seed: u64,
}

/// What happens to one copy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Fate {
    Deliver,
    Drop,
    Duplicate,
    HoldBack,
    Delay,
}

impl Faults {
    /// Whether any fault is asked for.
    pub fn any(&self) -> bool {
        self.drop > 0.0 || self.duplicate > 0.0 || self.reorder > 0.0 || self.delay > 0.0
    }

    /// Takes the `fault_*` options out of a URL's `key=value` pairs; the rest stay for the
    /// provider. `bad` makes the error for a value out of range.
    pub(crate) fn take_from(
        opts: &mut Vec<(&str, &str)>,
        bad: impl Fn(&str) -> LcmError,
    ) -> Result<Faults, LcmError> {
        let mut f = Faults::default();
        let mut rest = Vec::new();
        for (k, v) in opts.drain(..) {
            let p = || -> Result<f64, LcmError> {
                v.parse::<f64>()
                    .ok()
                    .filter(|p| (0.0..=1.0).contains(p))
                    .ok_or_else(|| bad(&format!("`{k}` must be a probability in [0, 1]")))
            };
            match k {
                "fault_drop" => f.drop = p()?,
                "fault_dup" => f.duplicate = p()?,
                "fault_reorder" => f.reorder = p()?,
                "fault_delay" => f.delay = p()?,
                "fault_delay_ms" => {
                    f.delay_ms = v
                        .parse::<f64>()
                        .ok()
                        .filter(|d| (0.0..=10_000.0).contains(d))
                        .ok_or_else(|| bad("`fault_delay_ms` must be from 0 to 10000"))?
                }
                "fault_seed" => {
                    f.seed = v
                        .parse()
                        .map_err(|_| bad("`fault_seed` must be an unsigned integer"))?
                }
                _ => rest.push((k, v)),
            }
        }
        if f.drop + f.duplicate + f.reorder + f.delay > 1.0 {
            return Err(bad("fault probabilities must sum to at most 1"));
        }
        *opts = rest;
        Ok(f)
    }
}

/// The random stream that decides each copy's fate.
#[derive(Debug)]
pub(crate) struct FaultDice {
    faults: Faults,
    rng: ChaCha8Rng,
}

impl FaultDice {
    pub fn new(faults: Faults) -> Self {
        FaultDice {
            faults,
            rng: ChaCha8Rng::seed_from_u64(faults.seed),
        }
    }

    pub fn delay_ms(&self) -> f64 {
        self.faults.delay_ms
    }

    pub fn roll(&mut self) -> Fate {
        let f = &self.faults;
        let x: f64 = self.rng.r#gen();
        if x < f.drop {
            Fate::Drop
        } else if x < f.drop + f.duplicate {
            Fate::Duplicate
        } else if x < f.drop + f.duplicate + f.reorder {
            Fate::HoldBack
        } else if x < f.drop + f.duplicate + f.reorder + f.delay {
            Fate::Delay
        } else {
            Fate::Deliver
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fates_come_in_their_proportions_from_a_seeded_stream() {
        let faults = Faults {
            drop: 0.2,
            duplicate: 0.1,
            reorder: 0.05,
            delay: 0.05,
            delay_ms: 1.0,
            seed: 3,
        };
        let roll = |n| {
            let mut d = FaultDice::new(faults);
            (0..n).map(|_| d.roll()).collect::<Vec<_>>()
        };
        let fates = roll(100_000);
        assert_eq!(fates, roll(100_000), "the same seed, the same fates");
        let share = |f| fates.iter().filter(|&&x| x == f).count() as f64 / 1e5;
        assert!((share(Fate::Drop) - 0.2).abs() < 0.01);
        assert!((share(Fate::Duplicate) - 0.1).abs() < 0.01);
        assert!((share(Fate::HoldBack) - 0.05).abs() < 0.01);
        assert!((share(Fate::Delay) - 0.05).abs() < 0.01);
    }
}
