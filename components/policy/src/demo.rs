//! Demonstrations: a time-stamped stream of pose and gripper width, resampled to a fixed rate
//! (10 Hz) from any rate, starting once the end effector has moved a threshold (5 mm).

use crate::error::{Result, invalid};
use glam::{DQuat, DVec3};

/// One recorded sample, at any rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoSample {
    /// time in seconds (any origin), strictly increasing
    pub t_s: f64,
    pub position: DVec3,
    pub orientation: DQuat,
    /// gripper opening in metres
    pub gripper_width: f64,
}

/// Resampling options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResampleOptions {
    pub rate_hz: f64,
    /// recording starts once ‖x − x₀‖ reaches this (metres)
    pub start_motion: f64,
}

impl Default for ResampleOptions {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            start_motion: 0.005,
        }
    }
}

/// A demonstration resampled to a fixed rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    pub rate_hz: f64,
    pub samples: Vec<DemoSample>,
}

impl Demonstration {
    /// Resamples with the default options (10 Hz, 5 mm start).
    pub fn from_samples(samples: &[DemoSample]) -> Result<Self> {
        Self::from_samples_with(samples, ResampleOptions::default())
    }

    /// Resamples: validates the stream, finds the first sample that has moved `start_motion`
    /// from the first one, and interpolates (linearly; slerp for orientation) at `rate_hz` from
    /// there to the last sample.
    pub fn from_samples_with(samples: &[DemoSample], opts: ResampleOptions) -> Result<Self> {
        if !(opts.rate_hz.is_finite() && opts.rate_hz > 0.0) {
            return Err(invalid("resampling rate must be positive"));
        }
        if samples.len() < 2 {
            return Err(invalid("a demonstration needs at least two samples"));
        }
        for (i, s) in samples.iter().enumerate() {
            let finite = s.t_s.is_finite()
                && s.position.is_finite()
                && s.orientation.is_finite()
                && s.gripper_width.is_finite();
            if !finite || s.orientation.length() < 1e-9 {
                return Err(invalid(format!("demonstration sample {i} is not finite")));
            }
            if i > 0 && s.t_s <= samples[i - 1].t_s {
                return Err(invalid(format!(
                    "demonstration sample {i}: time does not increase"
                )));
            }
        }
        let x0 = samples[0].position;
        let Some(start) = samples
            .iter()
            .position(|s| s.position.distance(x0) >= opts.start_motion)
        else {
            return Err(invalid(
                "the end effector never moved enough to start recording",
            ));
        };
        // Start at the sample that crossed the threshold (the authors' recorder does the same).
        let t0 = samples[start].t_s;
        let t_end = samples[samples.len() - 1].t_s;
        let dt = 1.0 / opts.rate_hz;
        let count = ((t_end - t0) / dt + 1e-9).floor() as usize + 1;
        let mut out = Vec::with_capacity(count);
        let mut seg = start;
        for k in 0..count {
            let t = t0 + k as f64 * dt;
            while seg + 1 < samples.len() - 1 && samples[seg + 1].t_s <= t {
                seg += 1;
            }
            let (a, b) = (&samples[seg], &samples[(seg + 1).min(samples.len() - 1)]);
            let u = if b.t_s > a.t_s {
                ((t - a.t_s) / (b.t_s - a.t_s)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qa, mut qb) = (a.orientation.normalize(), b.orientation.normalize());
            if qa.dot(qb) < 0.0 {
                qb = -qb;
            }
            out.push(DemoSample {
                t_s: t,
                position: a.position.lerp(b.position, u),
                orientation: qa.slerp(qb, u).normalize(),
                gripper_width: a.gripper_width + u * (b.gripper_width - a.gripper_width),
            });
        }
        Ok(Self {
            rate_hz: opts.rate_hz,
            samples: out,
        })
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Δx labels: x(t+h) − x(t), h = `lookahead` samples; the tail points at the last sample.
    pub fn delta_labels(&self, lookahead: usize) -> Vec<DVec3> {
        let n = self.samples.len();
        (0..n)
            .map(|i| self.samples[(i + lookahead).min(n - 1)].position - self.samples[i].position)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stream(rate: f64, secs: f64) -> Vec<DemoSample> {
        let n = (secs * rate) as usize + 1;
        (0..n)
            .map(|i| {
                let t = i as f64 / rate;
                // still for 0.5 s, then 0.1 m/s along x
                let x = if t < 0.5 { 0.0 } else { 0.1 * (t - 0.5) };
                DemoSample {
                    t_s: 100.0 + t,
                    position: DVec3::new(x, 0.0, 0.3),
                    orientation: DQuat::from_rotation_z(t * 0.1),
                    gripper_width: 0.08 - 0.01 * t,
                }
            })
            .collect()
    }

    #[test]
    fn resamples_any_rate_to_10hz_from_5mm() {
        for rate in [1000.0, 333.0, 30.0] {
            let d = Demonstration::from_samples(&stream(rate, 3.0)).unwrap();
            // 5 mm at 0.1 m/s is 0.05 s after motion starts at 0.5 s
            let first = d.samples[0];
            assert!(
                (first.position.x - 0.005).abs() < 0.1 / rate + 1e-9,
                "{rate}: {first:?}"
            );
            for w in d.samples.windows(2) {
                assert!((w[1].t_s - w[0].t_s - 0.1).abs() < 1e-9);
                assert!((w[1].position.x - w[0].position.x - 0.01).abs() < 1e-9);
            }
            assert!(d.samples.last().unwrap().t_s <= 103.0 + 1e-9);
            assert!(d.len() >= 24 && d.len() <= 25, "{rate}: {}", d.len());
        }
    }

    #[test]
    fn labels_look_two_ahead_with_tail_at_last() {
        let d = Demonstration::from_samples(&stream(100.0, 2.0)).unwrap();
        let l = d.delta_labels(2);
        assert!((l[0].x - 0.02).abs() < 1e-9);
        let n = l.len();
        assert!((l[n - 2].x - 0.01).abs() < 1e-9);
        assert_eq!(l[n - 1], DVec3::ZERO);
    }

    #[test]
    fn rejects_bad_streams() {
        let mut s = stream(100.0, 2.0);
        s[5].t_s = s[4].t_s;
        assert!(Demonstration::from_samples(&s).is_err());
        let mut s = stream(100.0, 2.0);
        s[7].position.y = f64::NAN;
        assert!(Demonstration::from_samples(&s).is_err());
        let still: Vec<_> = stream(100.0, 0.4);
        assert!(Demonstration::from_samples(&still).is_err());
        assert!(Demonstration::from_samples(&[]).is_err());
    }
}
