//! The live status line the teacher shows on its terminal.

/// What the line shows from MUDS_STATUS.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StatusView {
    /// muds_status_t PHASE_* code.
    pub phase: i8,
    pub round: i32,
    pub gamma: f64,
    pub normalised_variance: f64,
    pub arrested: bool,
    pub frame: String,
    /// muds_status_t STYLE_* code.
    pub correction_style: i8,
    /// MUDS_STATUS's counters, and whether the newest of the saves they count failed.
    pub saves: i32,
    pub save_failures: i32,
    pub last_save_failed: bool,
}

impl StatusView {
    /// Sets `last_save_failed` from this view's counters and the view before it: a failure
    /// counted since then means the last save failed; a success since then, that it worked.
    /// Counters that went down (the attractor restarted) start afresh.
    pub fn follow_saves(&mut self, before: Option<&StatusView>) {
        let before =
            before.filter(|b| b.saves <= self.saves && b.save_failures <= self.save_failures);
        let (saves, failures) = before.map_or((0, 0), |b| (b.saves, b.save_failures));
        self.last_save_failed = if self.save_failures > failures {
            true
        } else if self.saves > saves {
            false
        } else {
            before.is_some_and(|b| b.last_save_failed)
        };
    }
}

/// What the line shows from the last EPISODE.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EpisodeView {
    /// episode_t KIND_* code.
    pub kind: i8,
    /// episode_t OUTCOME_* code.
    pub outcome: i8,
    pub round: i32,
    pub duration_s: f64,
}

pub fn phase_name(phase: i8) -> &'static str {
    match phase {
        0 => "idle",
        1 => "recording",
        2 => "training",
        3 => "executing",
        4 => "going to start",
        _ => "unknown phase",
    }
}

pub fn outcome_name(outcome: i8) -> &'static str {
    match outcome {
        0 => "not judged",
        1 => "success",
        2 => "toppled",
        3 => "dropped",
        4 => "missed",
        5 => "arrested",
        6 => "aborted",
        _ => "unknown outcome",
    }
}

fn kind_name(kind: i8) -> &'static str {
    match kind {
        0 => "demonstration",
        1 => "round",
        2 => "execution",
        _ => "episode",
    }
}

/// One line: phase, round, γ, normalised variance, last execution time and outcome.
/// `None` before the first MUDS_STATUS.
pub fn status_line(status: Option<&StatusView>, last: Option<&EpisodeView>) -> String {
    let mut line = match status {
        None => "waiting for MUDS_STATUS".to_string(),
        Some(s) => {
            let style = if s.correction_style == 1 {
                "attractor"
            } else {
                "γ"
            };
            let mut l = format!(
                "{} | round {} | γ {:.2} | var {:.2} | {} frame | {} style",
                phase_name(s.phase),
                s.round,
                s.gamma,
                s.normalised_variance,
                if s.frame.is_empty() { "?" } else { &s.frame },
                style
            );
            if s.arrested {
                l.push_str(" | ARRESTED");
            }
            if s.last_save_failed {
                l.push_str(&format!(" | SAVE FAILED ×{}", s.save_failures));
            }
            l
        }
    };
    match last {
        None => line.push_str(" | last: none"),
        Some(e) => line.push_str(&format!(
            " | last: {} {} {:.2} s {}",
            kind_name(e.kind),
            e.round,
            e.duration_s,
            outcome_name(e.outcome)
        )),
    }
    line
}

/// The line as printed on a terminal: carriage return, the line, clear to the end.
pub fn tty_frame(line: &str) -> String {
    format!("\r{line}\x1b[K")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shows_phase_round_gamma_variance_and_last_outcome() {
        let s = StatusView {
            phase: 3,
            round: 4,
            gamma: 1.5,
            normalised_variance: 0.123,
            arrested: false,
            frame: "goal".into(),
            correction_style: 0,
            ..Default::default()
        };
        let e = EpisodeView {
            kind: 2,
            outcome: 1,
            round: 4,
            duration_s: 2.844,
        };
        assert_eq!(
            status_line(Some(&s), Some(&e)),
            "executing | round 4 | γ 1.50 | var 0.12 | goal frame | γ style | last: execution 4 2.84 s success"
        );
        let s = StatusView {
            phase: 0,
            arrested: true,
            correction_style: 1,
            ..s
        };
        let line = status_line(Some(&s), None);
        assert!(line.starts_with("idle | round 4"), "{line}");
        assert!(
            line.contains("attractor style | ARRESTED | last: none"),
            "{line}"
        );
        // Two saves fail, then one works: the line warns only while the newest failed.
        let mut failed = StatusView {
            saves: 3,
            save_failures: 2,
            ..s.clone()
        };
        failed.follow_saves(Some(&StatusView {
            saves: 3,
            ..s.clone()
        }));
        let line = status_line(Some(&failed), None);
        assert!(line.contains("ARRESTED | SAVE FAILED ×2 | last"), "{line}");
        let mut still = failed.clone();
        still.follow_saves(Some(&failed));
        assert!(still.last_save_failed, "no new save: the warning stays");
        let mut saved = StatusView {
            saves: 4,
            ..failed.clone()
        };
        saved.follow_saves(Some(&failed));
        assert!(!status_line(Some(&saved), None).contains("SAVE FAILED"));
        // The attractor restarted (counters from zero) and its first save worked.
        let mut restarted = StatusView {
            saves: 1,
            save_failures: 0,
            ..failed.clone()
        };
        restarted.follow_saves(Some(&failed));
        assert!(!restarted.last_save_failed);
        assert_eq!(
            status_line(None, None),
            "waiting for MUDS_STATUS | last: none"
        );
        assert_eq!(tty_frame("x"), "\rx\x1b[K");
    }
}
