//! End-effector paths read back from a run's log, and the paper's average distance error (ADE)
//! of an executed path to the demonstrated one.

use fluentpick_lcm::Message;
use fluentpick_lcm::log::{LogReader, LogRecord};
use fluentpick_msgs::channels as ch;
use fluentpick_msgs::fluentpick::{Episode, FrankaState};
use std::path::Path;

/// Path samples are taken this far apart (µs): the 1 kHz state thinned to 100 Hz.
const SAMPLE_US: i64 = 10_000;

/// The end-effector path of each episode of `kind` in the log (base frame, 100 Hz), in order.
pub fn episode_paths(log: &Path, kind: i8) -> std::io::Result<Vec<Vec<[f64; 3]>>> {
    let mut reader = LogReader::open(log)?;
    let mut samples: Vec<(i64, [f64; 3])> = Vec::new();
    let mut windows = Vec::new();
    while let Some(record) = reader.next_record()? {
        let LogRecord::Event(e) = record else {
            continue;
        };
        if e.channel == ch::FRANKA_STATE.name {
            if let Ok(s) = FrankaState::decode(&e.data) {
                if samples.last().is_none_or(|(t, _)| s.utime - t >= SAMPLE_US) {
                    samples.push((s.utime, s.position));
                }
            }
        } else if e.channel == ch::EPISODE.name {
            if let Ok(ep) = Episode::decode(&e.data) {
                if ep.kind == kind {
                    windows.push((ep.start_utime, ep.end_utime));
                }
            }
        }
    }
    Ok(windows
        .into_iter()
        .map(|(from, to)| {
            samples
                .iter()
                .filter(|(t, _)| (from..=to).contains(t))
                .map(|(_, p)| *p)
                .collect()
        })
        .collect())
}

/// The mean over `path`'s samples of the distance to the nearest sample of `reference` (m);
/// NaN when either is empty.
pub fn average_distance_error(path: &[[f64; 3]], reference: &[[f64; 3]]) -> f64 {
    if path.is_empty() || reference.is_empty() {
        return f64::NAN;
    }
    let d2 = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>();
    path.iter()
        .map(|p| {
            reference
                .iter()
                .map(|r| d2(p, r))
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum::<f64>()
        / path.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_distance_error_is_the_mean_nearest_distance() {
        let reference = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let path = [[0.0, 0.1, 0.0], [1.0, 0.3, 0.0], [0.5, 0.0, 0.0]];
        let ade = average_distance_error(&path, &reference);
        assert!((ade - (0.1 + 0.3 + 0.5) / 3.0).abs() < 1e-12);
        assert!(average_distance_error(&[], &reference).is_nan());
        assert_eq!(average_distance_error(&reference, &reference), 0.0);
    }
}
