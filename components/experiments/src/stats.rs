//! Max / mean / min over runs, as the paper's tables give them.

use serde::Serialize;

/// The spread of one quantity over runs (NaN-free inputs; NaN when there were none).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub min: f64,
    pub mean: f64,
    pub max: f64,
}

impl Spread {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Spread {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Spread {
                min: f64::NAN,
                mean: f64::NAN,
                max: f64::NAN,
            };
        }
        Spread {
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            mean: v.iter().sum::<f64>() / v.len() as f64,
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// `mean (min–max)` with `decimals`.
    pub fn text(&self, decimals: usize) -> String {
        if self.mean.is_nan() {
            return "–".into();
        }
        format!(
            "{:.d$} ({:.d$}–{:.d$})",
            self.mean,
            self.min,
            self.max,
            d = decimals
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreads_finite_values_and_says_when_there_are_none() {
        let s = Spread::of([3.0, 1.0, f64::NAN, 2.0]);
        assert_eq!((s.min, s.mean, s.max), (1.0, 2.0, 3.0));
        assert_eq!(s.text(1), "2.0 (1.0–3.0)");
        assert!(Spread::of([]).mean.is_nan());
        assert_eq!(Spread::of([f64::NAN]).text(2), "–");
    }
}
