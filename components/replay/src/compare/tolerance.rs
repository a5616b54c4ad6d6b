//! The tolerant comparison's settings: the time window, numeric tolerances and per-field
//! rules, parsed from `--tolerance` specs with errors that name the item.

use super::*;

/// Window, tolerances and pass rate of [`Mode::Tolerant`].
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerance {
    /// A replayed message matches a recorded one on the same channel only within this many µs.
    pub window_us: i64,
    /// Default absolute tolerance for numbers (ints and floats).
    pub abs: f64,
    /// Relative tolerance for every number, on top of the absolute one: two numbers also match
    /// when they differ by at most this fraction of the larger magnitude (0: off).
    pub rel: f64,
    /// Per-field overrides, first match wins: pattern -> FieldRule. Patterns are
    /// `CHANNEL.path` where either part may be `*` or end in `*` (prefix), e.g.
    /// `FRANKA_STATE.position` (matches position and position[0..]), `*.utime`, `MUDS_STATUS.*`.
    ///
    /// The pattern splits at its first `.`: channel names must not contain dots. A path without
    /// `*` matches that field and everything under it (`position` matches `position[2]`, not
    /// `position_error`); a prefix (`pos*`) matches any path starting with it.
    pub fields: Vec<(String, FieldRule)>,
    /// Fraction of recorded messages (per channel, and over all) that must match for a pass.
    pub pass_rate: f64,
}

/// How one field (and everything under it) is compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldRule {
    /// Numbers match within this absolute tolerance.
    Abs(f64),
    /// Not compared at all.
    Ignore,
}

/// Default [`Tolerance::window_us`]: 20 ms.
pub const DEFAULT_WINDOW_US: i64 = 20_000;
/// Default [`Tolerance::abs`].
pub const DEFAULT_ABS: f64 = 1e-6;
/// Default [`Tolerance::pass_rate`].
pub const DEFAULT_PASS_RATE: f64 = 0.95;
/// The rule [`Tolerance::parse`] appends last unless the spec has a rule for this pattern:
/// times are matched by the window, not compared as fields.
pub const UTIME_PATTERN: &str = "*.utime";

/// Why a tolerance spec did not parse; every variant names the offending item.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SpecError {
    #[error("tolerance item `{item}`: expected KEY=VALUE")]
    Malformed { item: String },
    #[error(
        "tolerance item `{item}`: unknown key (expected window, abs, rel, pass or CHANNEL.path)"
    )]
    UnknownKey { item: String },
    #[error("tolerance item `{item}`: key given twice")]
    Duplicate { item: String },
    #[error(
        "tolerance item `{item}`: expected a non-negative duration like 20ms, 500us, 0.02s \
         (a bare number is µs)"
    )]
    BadDuration { item: String },
    #[error("tolerance item `{item}`: expected a non-negative number")]
    BadNumber { item: String },
    #[error("tolerance item `{item}`: the pass rate must be a number from 0 to 1")]
    BadPassRate { item: String },
    #[error(
        "tolerance item `{item}`: expected a pattern CHANNEL.path, each part non-empty and \
         `*` only at its end"
    )]
    BadPattern { item: String },
    #[error("tolerance item `{item}`: expected a non-negative tolerance or `ignore`")]
    BadFieldRule { item: String },
}

impl SpecError {
    /// The spec item the error is about.
    pub fn item(&self) -> &str {
        match self {
            SpecError::Malformed { item }
            | SpecError::UnknownKey { item }
            | SpecError::Duplicate { item }
            | SpecError::BadDuration { item }
            | SpecError::BadNumber { item }
            | SpecError::BadPassRate { item }
            | SpecError::BadPattern { item }
            | SpecError::BadFieldRule { item } => item,
        }
    }
}

impl Default for Tolerance {
    /// The defaults of [`Tolerance::parse`]: `window=20ms,abs=1e-6,pass=0.95,*.utime=ignore`.
    fn default() -> Self {
        Tolerance {
            window_us: DEFAULT_WINDOW_US,
            abs: DEFAULT_ABS,
            rel: 0.0,
            fields: vec![(UTIME_PATTERN.to_string(), FieldRule::Ignore)],
            pass_rate: DEFAULT_PASS_RATE,
        }
    }
}

impl Tolerance {
    /// Parses a SPEC like `window=20ms,abs=1e-3,pass=0.95,FRANKA_STATE.position=1e-2,*.utime=ignore`.
    /// Durations accept `us`, `ms`, `s` suffixes (bare number = µs). Defaults when a key is absent:
    /// window 20 ms, abs 1e-6, pass 0.95, and `*.utime=ignore` appended last (times are matched by the window, not compared as fields).
    /// Errors name the offending item (thiserror enum `SpecError`).
    ///
    /// Items are separated by commas, surrounding spaces and empty items are ignored (so `""`
    /// gives the defaults). `window`, `abs` and `pass` may each appear once; field rules keep
    /// their order. [`Tolerance`]'s `Display` writes a spec this parses back to the same value.
    pub fn parse(spec: &str) -> Result<Tolerance, SpecError> {
        let mut window_us = None;
        let mut abs = None;
        let mut rel = None;
        let mut pass_rate = None;
        let mut fields = Vec::new();
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let err_item = || item.to_string();
            let Some((key, value)) = item.split_once('=') else {
                return Err(SpecError::Malformed { item: err_item() });
            };
            let (key, value) = (key.trim(), value.trim());
            if key.is_empty() || value.is_empty() {
                return Err(SpecError::Malformed { item: err_item() });
            }
            let once = |slot_set: bool| {
                if slot_set {
                    Err(SpecError::Duplicate { item: err_item() })
                } else {
                    Ok(())
                }
            };
            match key {
                "window" => {
                    once(window_us.is_some())?;
                    let w = parse_duration_us(value)
                        .ok_or_else(|| SpecError::BadDuration { item: err_item() })?;
                    window_us = Some(w);
                }
                "abs" => {
                    once(abs.is_some())?;
                    let a = parse_non_negative(value)
                        .ok_or_else(|| SpecError::BadNumber { item: err_item() })?;
                    abs = Some(a);
                }
                "rel" => {
                    once(rel.is_some())?;
                    let r = parse_non_negative(value)
                        .ok_or_else(|| SpecError::BadNumber { item: err_item() })?;
                    rel = Some(r);
                }
                "pass" => {
                    once(pass_rate.is_some())?;
                    let p = value
                        .parse::<f64>()
                        .ok()
                        .filter(|p| (0.0..=1.0).contains(p))
                        .ok_or_else(|| SpecError::BadPassRate { item: err_item() })?;
                    pass_rate = Some(p);
                }
                _ if key.contains('.') => {
                    if !valid_pattern(key) {
                        return Err(SpecError::BadPattern { item: err_item() });
                    }
                    let rule = if value.eq_ignore_ascii_case("ignore") {
                        FieldRule::Ignore
                    } else {
                        FieldRule::Abs(
                            parse_non_negative(value)
                                .ok_or_else(|| SpecError::BadFieldRule { item: err_item() })?,
                        )
                    };
                    fields.push((key.to_string(), rule));
                }
                _ => return Err(SpecError::UnknownKey { item: err_item() }),
            }
        }
        if !fields.iter().any(|(p, _)| p == UTIME_PATTERN) {
            fields.push((UTIME_PATTERN.to_string(), FieldRule::Ignore));
        }
        Ok(Tolerance {
            window_us: window_us.unwrap_or(DEFAULT_WINDOW_US),
            abs: abs.unwrap_or(DEFAULT_ABS),
            rel: rel.unwrap_or(0.0),
            fields,
            pass_rate: pass_rate.unwrap_or(DEFAULT_PASS_RATE),
        })
    }
}

impl fmt::Display for Tolerance {
    /// The spec form, e.g. `window=20000us,abs=1e-6,pass=0.95,*.utime=ignore`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "window={}us,abs={:?},pass={:?}",
            self.window_us, self.abs, self.pass_rate
        )?;
        if self.rel > 0.0 {
            write!(f, ",rel={:?}", self.rel)?;
        }
        for (pattern, rule) in &self.fields {
            match rule {
                FieldRule::Abs(a) => write!(f, ",{pattern}={a:?}")?,
                FieldRule::Ignore => write!(f, ",{pattern}=ignore")?,
            }
        }
        Ok(())
    }
}

/// `20ms`, `500us`/`500µs`, `0.02s`, `250` (µs) to whole µs.
pub(super) fn parse_duration_us(s: &str) -> Option<i64> {
    let (number, scale) = if let Some(n) = s.strip_suffix("us").or_else(|| s.strip_suffix("µs")) {
        (n, 1.0)
    } else if let Some(n) = s.strip_suffix("ms") {
        (n, 1e3)
    } else if let Some(n) = s.strip_suffix('s') {
        (n, 1e6)
    } else {
        (s, 1.0)
    };
    let us = parse_non_negative(number.trim())? * scale;
    (us <= i64::MAX as f64).then(|| us.round() as i64)
}

pub(super) fn parse_non_negative(s: &str) -> Option<f64> {
    s.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0)
}

/// `CHANNEL.path`, both parts non-empty, `*` at most as the last character of each.
pub(super) fn valid_pattern(pattern: &str) -> bool {
    let Some((channel, path)) = pattern.split_once('.') else {
        return false;
    };
    [channel, path].iter().all(|part| {
        !part.is_empty()
            && part
                .char_indices()
                .all(|(i, c)| c != '*' || i == part.len() - 1)
    })
}
