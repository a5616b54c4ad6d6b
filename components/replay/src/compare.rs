//! Comparing what a replayed node published with what the log recorded.
//!
//! Both streams are lists of [`Event`]s; [`compare`] groups them by channel and pairs them up,
//! either byte for byte ([`Mode::Exact`]) or field by field within a time window and numeric
//! tolerances ([`Mode::Tolerant`]), and returns a [`Report`]: per-channel counts, the first
//! divergence and a verdict.
//!
//! Payloads are decoded to JSON through [`fluentpick_msgs::registry`] (by the fingerprint in
//! their first 8 bytes) to name the first differing field. **Field order**: the workspace's
//! `serde_json` is built without its `preserve_order` feature, so decoded objects keep their
//! keys sorted by name, not in `.lcm` declaration order; "the first differing field" is
//! therefore the first in alphabetical order of the keys (array elements in index order). That
//! order is deterministic; should `preserve_order` ever be enabled, the walk follows
//! declaration order instead, with no change here.

use std::collections::BTreeMap;
use std::fmt;

use fluentpick_msgs::registry;
use serde::Serialize;
use serde_json::Value;

/// One LCM event: log time (µs), channel, encoded payload (fingerprint first).
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub time_us: i64,
    pub channel: String,
    pub data: Vec<u8>,
}

/// How two streams are compared.
#[derive(Debug, Clone, PartialEq)]
pub enum Mode {
    /// Per channel, the i-th recorded message pairs with the i-th replayed one; a pair matches
    /// when bytes and times are equal.
    Exact,
    /// Messages match by nearest time within a window and by fields within tolerances.
    Tolerant(Tolerance),
}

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
fn parse_duration_us(s: &str) -> Option<i64> {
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

fn parse_non_negative(s: &str) -> Option<f64> {
    s.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0)
}

/// `CHANNEL.path`, both parts non-empty, `*` at most as the last character of each.
fn valid_pattern(pattern: &str) -> bool {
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

/// One half of a field pattern.
#[derive(Debug, Clone, PartialEq)]
enum Part {
    Any,
    Prefix(String),
    Exact(String),
}

impl Part {
    fn new(s: &str) -> Part {
        if s == "*" {
            Part::Any
        } else if let Some(prefix) = s.strip_suffix('*') {
            Part::Prefix(prefix.to_string())
        } else {
            Part::Exact(s.to_string())
        }
    }

    fn matches_channel(&self, channel: &str) -> bool {
        match self {
            Part::Any => true,
            Part::Prefix(p) => channel.starts_with(p.as_str()),
            Part::Exact(e) => channel == e,
        }
    }

    /// An exact path also matches everything under it: `position` matches `position[2]` and
    /// `position.x`, not `position_error`.
    fn matches_path(&self, path: &str) -> bool {
        match self {
            Part::Any => true,
            Part::Prefix(p) => path.starts_with(p.as_str()),
            Part::Exact(e) => {
                path.starts_with(e.as_str())
                    && matches!(path.as_bytes().get(e.len()), None | Some(b'[' | b'.'))
            }
        }
    }
}

/// The field rules that apply on one channel, in order, and the default tolerance.
#[derive(Debug)]
struct FieldCtx {
    rules: Vec<(Part, FieldRule)>,
    abs: f64,
    rel: f64,
}

impl FieldCtx {
    /// Exact mode: every number must be equal, nothing ignored.
    fn exact() -> FieldCtx {
        FieldCtx {
            rules: Vec::new(),
            abs: 0.0,
            rel: 0.0,
        }
    }

    fn new(tol: &Tolerance, channel: &str) -> FieldCtx {
        let rules = tol
            .fields
            .iter()
            .filter_map(|(pattern, rule)| {
                // a pattern without a dot (not accepted by `parse`) applies to a whole channel
                let (c, p) = pattern.split_once('.').unwrap_or((pattern, "*"));
                Part::new(c)
                    .matches_channel(channel)
                    .then(|| (Part::new(p), *rule))
            })
            .collect();
        FieldCtx {
            rules,
            abs: tol.abs.max(0.0),
            rel: tol.rel.max(0.0),
        }
    }

    fn rule(&self, path: &str) -> Option<FieldRule> {
        self.rules
            .iter()
            .find(|(part, _)| part.matches_path(path))
            .map(|(_, rule)| *rule)
    }

    fn ignored(&self, path: &str) -> bool {
        self.rule(path) == Some(FieldRule::Ignore)
    }
}

/// The first field out of tolerance: its path (`None` when no field can be named) and both
/// values as JSON text or a short description.
#[derive(Debug, Clone, PartialEq)]
struct FieldDiff {
    field: Option<String>,
    recorded: String,
    replayed: String,
}

impl FieldDiff {
    fn at(path: &str, recorded: String, replayed: String) -> FieldDiff {
        FieldDiff {
            field: (!path.is_empty()).then(|| path.to_string()),
            recorded,
            replayed,
        }
    }
}

/// The first field of `rec` and `rep` (decoded messages) out of tolerance.
fn first_field_diff(rec: &Value, rep: &Value, ctx: &FieldCtx) -> Option<FieldDiff> {
    let mut path = String::new();
    walk(rec, rep, ctx, &mut path)
}

fn walk(a: &Value, b: &Value, ctx: &FieldCtx, path: &mut String) -> Option<FieldDiff> {
    let mut abs = ctx.abs;
    if !path.is_empty() {
        match ctx.rule(path) {
            Some(FieldRule::Ignore) => return None,
            Some(FieldRule::Abs(x)) => abs = x,
            None => {}
        }
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (key, va) in x {
                let len = path.len();
                if len > 0 {
                    path.push('.');
                }
                path.push_str(key);
                let diff = match y.get(key) {
                    Some(vb) => walk(va, vb, ctx, path),
                    None if ctx.ignored(path) => None,
                    None => Some(FieldDiff::at(path, json_text(va), "(absent)".into())),
                };
                path.truncate(len);
                if diff.is_some() {
                    return diff;
                }
            }
            for (key, vb) in y.iter().filter(|(k, _)| !x.contains_key(*k)) {
                let len = path.len();
                if len > 0 {
                    path.push('.');
                }
                path.push_str(key);
                let diff = (!ctx.ignored(path))
                    .then(|| FieldDiff::at(path, "(absent)".into(), json_text(vb)));
                path.truncate(len);
                if diff.is_some() {
                    return diff;
                }
            }
            None
        }
        (Value::Array(x), Value::Array(y)) => {
            if x.len() != y.len() {
                return Some(FieldDiff::at(
                    path,
                    format!("{} elements", x.len()),
                    format!("{} elements", y.len()),
                ));
            }
            for (i, (va, vb)) in x.iter().zip(y).enumerate() {
                let len = path.len();
                path.push('[');
                path.push_str(&i.to_string());
                path.push(']');
                let diff = walk(va, vb, ctx, path);
                path.truncate(len);
                if diff.is_some() {
                    return diff;
                }
            }
            None
        }
        _ => {
            let same = match (number(a), number(b)) {
                (Some(x), Some(y)) => numbers_close(x, y, abs, ctx.rel),
                _ => a == b,
            };
            (!same).then(|| FieldDiff::at(path, json_text(a), json_text(b)))
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Num {
    Int(i128),
    Float(f64),
}

/// A JSON number, or one of the strings the registry writes for non-finite floats.
fn number(v: &Value) -> Option<Num> {
    match v {
        Value::Number(n) => n
            .as_i64()
            .map(|i| Num::Int(i128::from(i)))
            .or_else(|| n.as_u64().map(|u| Num::Int(i128::from(u))))
            .or_else(|| n.as_f64().map(Num::Float)),
        Value::String(s) => match s.as_str() {
            "NaN" => Some(Num::Float(f64::NAN)),
            "inf" => Some(Num::Float(f64::INFINITY)),
            "-inf" => Some(Num::Float(f64::NEG_INFINITY)),
            _ => None,
        },
        _ => None,
    }
}

/// |a − b| ≤ abs or ≤ rel·max(|a|, |b|); NaN equals NaN, an infinity equals only itself.
fn numbers_close(a: Num, b: Num, abs: f64, rel: f64) -> bool {
    let float = |n: Num| match n {
        Num::Int(i) => i as f64,
        Num::Float(f) => f,
    };
    match (a, b) {
        (Num::Int(x), Num::Int(y)) => {
            let d = (x - y).unsigned_abs() as f64;
            d <= abs || d <= rel * (x.unsigned_abs().max(y.unsigned_abs()) as f64)
        }
        _ => {
            let (x, y) = (float(a), float(b));
            if x.is_nan() || y.is_nan() {
                x.is_nan() && y.is_nan()
            } else if x.is_infinite() || y.is_infinite() {
                x == y
            } else {
                let d = (x - y).abs();
                d <= abs || d <= rel * x.abs().max(y.abs())
            }
        }
    }
}

const MAX_TEXT: usize = 160;

fn json_text(v: &Value) -> String {
    shorten(serde_json::to_string(v).unwrap_or_else(|_| "?".into()))
}

fn shorten(mut s: String) -> String {
    if s.len() > MAX_TEXT {
        let mut cut = MAX_TEXT;
        while !s.is_char_boundary(cut) {
            cut -= 1;
        }
        s.truncate(cut);
        s.push('…');
    }
    s
}

/// A payload decoded to JSON, or why it could not be.
#[derive(Debug)]
enum Decoded {
    Json {
        type_name: &'static str,
        value: Value,
    },
    Raw {
        why: String,
    },
}

fn fingerprint(data: &[u8]) -> Option<u64> {
    let head: [u8; 8] = data.get(..8)?.try_into().ok()?;
    Some(u64::from_be_bytes(head))
}

fn decode(data: &[u8]) -> Decoded {
    let Some(fp) = fingerprint(data) else {
        return Decoded::Raw {
            why: "too short for a fingerprint".into(),
        };
    };
    let Some(info) = registry::type_by_fingerprint(fp) else {
        return Decoded::Raw {
            why: format!("unknown fingerprint {fp:#018x}"),
        };
    };
    match (info.decode_json)(data) {
        Ok(value) => Decoded::Json {
            type_name: info.name,
            value,
        },
        Err(e) => Decoded::Raw {
            why: format!("{} does not decode: {e}", info.name),
        },
    }
}

/// Type name (when the fingerprint is known) and size, for missing and extra messages.
fn describe_message(data: &[u8]) -> String {
    match fingerprint(data).and_then(registry::type_by_fingerprint) {
        Some(info) => format!("{} ({} bytes)", info.name, data.len()),
        None => format!("unknown type ({} bytes)", data.len()),
    }
}

/// Why two payloads with different bytes differ, or `None` when they are within tolerance.
/// A payload that does not decode matches only byte for byte.
fn payload_diff(
    rec_data: &[u8],
    rec: &Decoded,
    rep_data: &[u8],
    rep: &Decoded,
    ctx: &FieldCtx,
) -> Option<FieldDiff> {
    match (rec, rep) {
        (
            Decoded::Json {
                type_name: ta,
                value: va,
            },
            Decoded::Json {
                type_name: tb,
                value: vb,
            },
        ) => {
            if ta != tb {
                Some(FieldDiff {
                    field: None,
                    recorded: format!("a {ta}"),
                    replayed: format!("a {tb}"),
                })
            } else {
                first_field_diff(va, vb, ctx)
            }
        }
        _ => Some(bytes_diff(rec_data, rec, rep_data, rep)),
    }
}

/// Sizes and hex at the first differing byte, after why a payload does not decode.
fn bytes_diff(rec_data: &[u8], rec: &Decoded, rep_data: &[u8], rep: &Decoded) -> FieldDiff {
    let offset = rec_data
        .iter()
        .zip(rep_data)
        .position(|(a, b)| a != b)
        .unwrap_or(rec_data.len().min(rep_data.len()));
    let describe = |data: &[u8], decoded: &Decoded| {
        let why = match decoded {
            Decoded::Raw { why } => format!("{why}; "),
            Decoded::Json { .. } => String::new(),
        };
        let end = (offset + 8).min(data.len());
        let hex: Vec<String> = data
            .get(offset..end)
            .unwrap_or_default()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let hex = if hex.is_empty() {
            "(end)".to_string()
        } else {
            hex.join(" ")
        };
        format!("{why}{} bytes, at byte {offset}: {hex}", data.len())
    };
    FieldDiff {
        field: None,
        recorded: describe(rec_data, rec),
        replayed: describe(rep_data, rep),
    }
}

/// The outcome of [`compare`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// `"exact"` or `"tolerant"`.
    pub mode: String,
    /// Sorted by channel name; every channel seen in either stream.
    pub channels: Vec<ChannelSummary>,
    /// The earliest (by recorded time, then replayed time) problem.
    pub first_divergence: Option<Divergence>,
    pub passed: bool,
}

/// Counts for one channel. `matched + differing + missing` is the number of recorded messages.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelSummary {
    pub channel: String,
    pub matched: u64,
    pub differing: u64,
    pub missing: u64,
    pub extra: u64,
}

/// One problem, with enough detail to find it in the log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Divergence {
    pub channel: String,
    /// The recorded message's log time (the replayed one's when extra).
    pub time_us: i64,
    pub kind: DivergenceKind,
    /// Path of the first differing field, e.g. `position[2]`, `names[0]`, `attractor.x`; `None`
    /// for missing/extra messages, payloads that do not decode and messages of different types.
    pub field: Option<String>,
    /// The field's value (JSON text), or a short description.
    pub recorded: Option<String>,
    pub replayed: Option<String>,
}

/// What kind of problem a [`Divergence`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DivergenceKind {
    /// The payloads differ (out of tolerance).
    Differs,
    /// A recorded message has no replayed counterpart.
    Missing,
    /// A replayed message has no recorded counterpart.
    Extra,
    /// Exact mode: the same bytes at another time.
    TimeDiffers,
}

impl Report {
    /// Human text: the first divergence line, then a per-channel table (channel, matched, differing, missing, extra), then PASS/FAIL.
    pub fn to_text(&self) -> String {
        let mut out = match &self.first_divergence {
            None => "first divergence: none".to_string(),
            Some(d) => {
                let what = match d.kind {
                    DivergenceKind::Differs => "differs",
                    DivergenceKind::Missing => "missing from the replay",
                    DivergenceKind::Extra => "extra in the replay",
                    DivergenceKind::TimeDiffers => "same payload at another time",
                };
                let mut line = format!(
                    "first divergence: {} at {} us: {what}",
                    d.channel, d.time_us
                );
                if let Some(field) = &d.field {
                    line.push_str(&format!(" at {field}"));
                }
                match (&d.recorded, &d.replayed) {
                    (Some(r), Some(p)) => line.push_str(&format!(": recorded {r}, replayed {p}")),
                    (Some(r), None) => line.push_str(&format!(": recorded {r}")),
                    (None, Some(p)) => line.push_str(&format!(": replayed {p}")),
                    (None, None) => {}
                }
                line
            }
        };
        out.push('\n');
        let width = self
            .channels
            .iter()
            .map(|c| c.channel.chars().count())
            .chain(["channel".len()])
            .max()
            .unwrap_or(0);
        out.push_str(&format!(
            "{:<width$}  {:>9}  {:>9}  {:>9}  {:>9}\n",
            "channel", "matched", "differing", "missing", "extra"
        ));
        for c in &self.channels {
            out.push_str(&format!(
                "{:<width$}  {:>9}  {:>9}  {:>9}  {:>9}\n",
                c.channel, c.matched, c.differing, c.missing, c.extra
            ));
        }
        out.push_str(if self.passed { "PASS\n" } else { "FAIL\n" });
        out
    }
}

/// Keeps the earliest divergence; builds it only when it would be kept.
#[derive(Debug, Default)]
struct First {
    best: Option<((i64, i64), Divergence)>,
}

impl First {
    /// `key`: (recorded time, replayed time), the replayed one `i64::MAX` when missing;
    /// (replayed time, replayed time) when extra. Ties keep the earlier offer.
    fn offer(&mut self, key: (i64, i64), make: impl FnOnce() -> Divergence) {
        if self.best.as_ref().is_none_or(|(k, _)| key < *k) {
            self.best = Some((key, make()));
        }
    }
}

fn missing(channel: &str, e: &Event) -> Divergence {
    Divergence {
        channel: channel.to_string(),
        time_us: e.time_us,
        kind: DivergenceKind::Missing,
        field: None,
        recorded: Some(describe_message(&e.data)),
        replayed: None,
    }
}

fn extra(channel: &str, e: &Event) -> Divergence {
    Divergence {
        channel: channel.to_string(),
        time_us: e.time_us,
        kind: DivergenceKind::Extra,
        field: None,
        recorded: None,
        replayed: Some(describe_message(&e.data)),
    }
}

fn differs(channel: &str, time_us: i64, d: FieldDiff) -> Divergence {
    Divergence {
        channel: channel.to_string(),
        time_us,
        kind: DivergenceKind::Differs,
        field: d.field,
        recorded: Some(d.recorded),
        replayed: Some(d.replayed),
    }
}

fn summary(channel: &str) -> ChannelSummary {
    ChannelSummary {
        channel: channel.to_string(),
        matched: 0,
        differing: 0,
        missing: 0,
        extra: 0,
    }
}

/// Compares the replayed stream with the recorded one; see [`Mode`] for how.
///
/// Exact: per channel, the i-th recorded message (in slice order) pairs with the i-th replayed
/// one; equal bytes at another time are [`DivergenceKind::TimeDiffers`] (counted as differing);
/// passes when nothing differs, is missing or extra.
///
/// Tolerant: per channel, recorded messages in time order each take the unmatched replayed
/// message within the window that is nearest in time among those within tolerance. When there
/// are candidates in the window but none is within tolerance the recorded message is differing
/// (the divergence names the field of the nearest candidate), with none in the window missing.
/// A replayed message never matched is extra, except that each differing recorded message
/// afterwards claims the nearest still unclaimed replayed message in its window as its
/// counterpart, so one changed message counts once (as differing), not also as extra. Passes
/// when, for every channel with recorded messages and over all, matched/recorded ≥ pass rate,
/// and no channel has more than (1 − pass rate)·recorded extras. Matching is O(n·k), k the
/// messages in a window; payloads are decoded only when their bytes differ, each at most once.
pub fn compare(recorded: &[Event], replayed: &[Event], mode: &Mode) -> Report {
    let mut by_channel: BTreeMap<&str, (Vec<&Event>, Vec<&Event>)> = BTreeMap::new();
    for e in recorded {
        by_channel.entry(&e.channel).or_default().0.push(e);
    }
    for e in replayed {
        by_channel.entry(&e.channel).or_default().1.push(e);
    }
    let mut first = First::default();
    let channels: Vec<ChannelSummary> = by_channel
        .into_iter()
        .map(|(channel, (mut rec, mut rep))| match mode {
            Mode::Exact => compare_exact(channel, &rec, &rep, &mut first),
            Mode::Tolerant(tol) => compare_tolerant(channel, &mut rec, &mut rep, tol, &mut first),
        })
        .collect();
    let passed = match mode {
        Mode::Exact => channels
            .iter()
            .all(|c| c.differing == 0 && c.missing == 0 && c.extra == 0),
        Mode::Tolerant(tol) => tolerant_passed(&channels, tol.pass_rate),
    };
    Report {
        mode: match mode {
            Mode::Exact => "exact",
            Mode::Tolerant(_) => "tolerant",
        }
        .to_string(),
        channels,
        first_divergence: first.best.map(|(_, d)| d),
        passed,
    }
}

fn compare_exact(
    channel: &str,
    rec: &[&Event],
    rep: &[&Event],
    first: &mut First,
) -> ChannelSummary {
    let mut s = summary(channel);
    for (r, p) in rec.iter().zip(rep) {
        if r.data == p.data {
            if r.time_us == p.time_us {
                s.matched += 1;
                continue;
            }
            s.differing += 1;
            first.offer((r.time_us, p.time_us), || Divergence {
                channel: channel.to_string(),
                time_us: r.time_us,
                kind: DivergenceKind::TimeDiffers,
                field: None,
                recorded: Some(format!("at {} us", r.time_us)),
                replayed: Some(format!("at {} us", p.time_us)),
            });
        } else {
            s.differing += 1;
            first.offer((r.time_us, p.time_us), || {
                let (rd, pd) = (decode(&r.data), decode(&p.data));
                let ctx = FieldCtx::exact();
                // equal JSON with different bytes (e.g. -0.0 and 0.0, NaN payloads): the bytes
                let diff = payload_diff(&r.data, &rd, &p.data, &pd, &ctx)
                    .unwrap_or_else(|| bytes_diff(&r.data, &rd, &p.data, &pd));
                differs(channel, r.time_us, diff)
            });
        }
    }
    for r in rec.iter().skip(rep.len()) {
        s.missing += 1;
        first.offer((r.time_us, i64::MAX), || missing(channel, r));
    }
    for p in rep.iter().skip(rec.len()) {
        s.extra += 1;
        first.offer((p.time_us, p.time_us), || extra(channel, p));
    }
    s
}

fn compare_tolerant(
    channel: &str,
    rec: &mut [&Event],
    rep: &mut [&Event],
    tol: &Tolerance,
    first: &mut First,
) -> ChannelSummary {
    rec.sort_by_key(|e| e.time_us);
    rep.sort_by_key(|e| e.time_us);
    let ctx = FieldCtx::new(tol, channel);
    let w = tol.window_us.max(0);
    let n = rep.len();
    let mut s = summary(channel);
    let mut matched = vec![false; n];
    // decoded replayed payloads, dropped once they leave the window or are matched
    let mut cache: Vec<Option<Decoded>> = (0..n).map(|_| None).collect();
    let mut lo = 0;
    let mut candidates: Vec<usize> = Vec::new();
    let mut differing: Vec<usize> = Vec::new();
    for (ri, r) in rec.iter().enumerate() {
        let (from, to) = (r.time_us.saturating_sub(w), r.time_us.saturating_add(w));
        while lo < n && rep[lo].time_us < from {
            cache[lo] = None;
            lo += 1;
        }
        candidates.clear();
        candidates.extend(
            (lo..n)
                .take_while(|&j| rep[j].time_us <= to)
                .filter(|&j| !matched[j]),
        );
        if candidates.is_empty() {
            s.missing += 1;
            first.offer((r.time_us, i64::MAX), || missing(channel, r));
            continue;
        }
        candidates.sort_by_key(|&j| (rep[j].time_us.abs_diff(r.time_us), j));
        let mut rec_decoded: Option<Decoded> = None;
        let mut nearest_diff: Option<FieldDiff> = None;
        let mut hit = None;
        for &j in &candidates {
            let p = rep[j];
            if p.data == r.data {
                hit = Some(j);
                break;
            }
            let rd = rec_decoded.get_or_insert_with(|| decode(&r.data));
            let pd = cache[j].get_or_insert_with(|| decode(&p.data));
            match payload_diff(&r.data, rd, &p.data, pd, &ctx) {
                None => {
                    hit = Some(j);
                    break;
                }
                Some(d) => {
                    nearest_diff.get_or_insert(d);
                }
            }
        }
        match hit {
            Some(j) => {
                matched[j] = true;
                cache[j] = None;
                s.matched += 1;
            }
            None => {
                s.differing += 1;
                differing.push(ri);
                let nearest = rep[candidates[0]].time_us;
                if let Some(d) = nearest_diff {
                    first.offer((r.time_us, nearest), || differs(channel, r.time_us, d));
                }
            }
        }
    }
    // the counterpart of a differing message is not also extra
    let mut claimed = matched;
    for &ri in &differing {
        let t = rec[ri].time_us;
        let (from, to) = (t.saturating_sub(w), t.saturating_add(w));
        let start = rep.partition_point(|p| p.time_us < from);
        let nearest = (start..n)
            .take_while(|&j| rep[j].time_us <= to)
            .filter(|&j| !claimed[j])
            .min_by_key(|&j| (rep[j].time_us.abs_diff(t), j));
        if let Some(j) = nearest {
            claimed[j] = true;
        }
    }
    for (p, _) in rep.iter().zip(&claimed).filter(|(_, c)| !**c) {
        s.extra += 1;
        first.offer((p.time_us, p.time_us), || extra(channel, p));
    }
    s
}

fn tolerant_passed(channels: &[ChannelSummary], pass_rate: f64) -> bool {
    // counts are exact; the slack only absorbs rounding in pass_rate · recorded
    const SLACK: f64 = 1e-9;
    let p = if pass_rate.is_nan() {
        1.0
    } else {
        pass_rate.clamp(0.0, 1.0)
    };
    let (mut total_recorded, mut total_matched) = (0u64, 0u64);
    for c in channels {
        let recorded = c.matched + c.differing + c.missing;
        total_recorded += recorded;
        total_matched += c.matched;
        if recorded > 0 && (c.matched as f64) < p * recorded as f64 - SLACK {
            return false;
        }
        if c.extra as f64 > (1.0 - p) * recorded as f64 + SLACK {
            return false;
        }
    }
    total_recorded == 0 || total_matched as f64 >= p * total_recorded as f64 - SLACK
}

#[cfg(test)]
mod tests {
    use super::*;
    use fluentpick_msgs::Message;
    use fluentpick_msgs::fluentpick::{FrankaState, MudsStatus, NamedPose};
    use serde_json::json;

    const FS: &str = "FRANKA_STATE";

    fn ev(time_us: i64, channel: &str, data: Vec<u8>) -> Event {
        Event {
            time_us,
            channel: channel.to_string(),
            data,
        }
    }

    fn state(utime: i64, position: [f64; 3]) -> Vec<u8> {
        FrankaState {
            utime,
            position,
            ..Default::default()
        }
        .encode()
        .unwrap()
    }

    fn position(i: usize) -> [f64; 3] {
        [0.1 + 0.001 * i as f64, 0.2, 0.3]
    }

    /// `n` FRANKA_STATE messages at 1 kHz, utime = log time.
    fn states(n: usize) -> Vec<Event> {
        (0..n)
            .map(|i| {
                let t = 1_000_000 + 1000 * i as i64;
                ev(t, FS, state(t, position(i)))
            })
            .collect()
    }

    fn muds(utime: i64, frame: &str) -> Event {
        let m = MudsStatus {
            utime,
            frame: frame.to_string(),
            round: 2,
            ..Default::default()
        };
        ev(utime, "MUDS_STATUS", m.encode().unwrap())
    }

    fn tolerant(spec: &str) -> Mode {
        Mode::Tolerant(Tolerance::parse(spec).unwrap())
    }

    fn channel<'a>(r: &'a Report, name: &str) -> &'a ChannelSummary {
        r.channels.iter().find(|c| c.channel == name).unwrap()
    }

    #[test]
    fn exact_identical_streams_pass() {
        let mut log = states(5);
        log.push(muds(1_000_500, "object"));
        log.push(muds(1_100_500, "goal"));
        let r = compare(&log, &log.clone(), &Mode::Exact);
        assert!(r.passed, "{}", r.to_text());
        assert_eq!(r.mode, "exact");
        assert_eq!(r.first_divergence, None);
        let names: Vec<_> = r.channels.iter().map(|c| c.channel.as_str()).collect();
        assert_eq!(names, [FS, "MUDS_STATUS"]);
        assert_eq!(
            *channel(&r, FS),
            ChannelSummary {
                channel: FS.into(),
                matched: 5,
                differing: 0,
                missing: 0,
                extra: 0
            }
        );
        assert_eq!(channel(&r, "MUDS_STATUS").matched, 2);
        assert!(r.to_text().ends_with("PASS\n"));
    }

    #[test]
    fn exact_reports_changed_position_2() {
        let log = states(4);
        let mut replay = log.clone();
        let mut p = position(2);
        p[2] = 0.35;
        replay[2].data = state(replay[2].time_us, p);
        let r = compare(&log, &replay, &Mode::Exact);
        assert!(!r.passed);
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.kind, DivergenceKind::Differs);
        assert_eq!(d.channel, FS);
        assert_eq!(d.time_us, log[2].time_us);
        assert_eq!(d.field.as_deref(), Some("position[2]"));
        assert_eq!(d.recorded.as_deref(), Some("0.3"));
        assert_eq!(d.replayed.as_deref(), Some("0.35"));
        let c = channel(&r, FS);
        assert_eq!((c.matched, c.differing, c.missing, c.extra), (3, 1, 0, 0));
        let text = r.to_text();
        assert!(
            text.starts_with(
                "first divergence: FRANKA_STATE at 1002000 us: differs at position[2]: \
                 recorded 0.3, replayed 0.35\n"
            ),
            "{text}"
        );
        assert!(text.ends_with("FAIL\n"), "{text}");
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["first_divergence"]["kind"], "Differs");
        assert_eq!(json["channels"][0]["differing"], 1);
    }

    #[test]
    fn exact_reports_a_changed_string() {
        let pose = |name: &str| {
            NamedPose {
                utime: 5,
                name: name.into(),
                valid: true,
                ..Default::default()
            }
            .encode()
            .unwrap()
        };
        let r = compare(
            &[ev(5, "OBJECT_FRAME", pose("cup"))],
            &[ev(5, "OBJECT_FRAME", pose("mug"))],
            &Mode::Exact,
        );
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.field.as_deref(), Some("name"));
        assert_eq!(d.recorded.as_deref(), Some("\"cup\""));
        assert_eq!(d.replayed.as_deref(), Some("\"mug\""));
    }

    #[test]
    fn exact_missing_last_message() {
        let log = states(4);
        let r = compare(&log, &log[..3], &Mode::Exact);
        assert!(!r.passed);
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.kind, DivergenceKind::Missing);
        assert_eq!(d.time_us, log[3].time_us);
        assert_eq!(d.field, None);
        assert!(d.recorded.unwrap().contains("fluentpick.franka_state_t"));
        let c = channel(&r, FS);
        assert_eq!((c.matched, c.missing, c.extra), (3, 1, 0));
    }

    #[test]
    fn exact_extra_message_and_channel() {
        let log = states(3);
        let mut replay = states(4);
        replay.push(muds(2_000_000, "goal"));
        let r = compare(&log, &replay, &Mode::Exact);
        assert!(!r.passed);
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.kind, DivergenceKind::Extra);
        assert_eq!(d.channel, FS);
        assert_eq!(d.time_us, replay[3].time_us);
        assert_eq!(d.recorded, None);
        assert_eq!(channel(&r, FS).extra, 1);
        // a channel only the replay has is listed too
        assert_eq!(
            *channel(&r, "MUDS_STATUS"),
            ChannelSummary {
                channel: "MUDS_STATUS".into(),
                matched: 0,
                differing: 0,
                missing: 0,
                extra: 1
            }
        );
    }

    #[test]
    fn exact_same_bytes_at_another_time() {
        let log = states(3);
        let mut replay = log.clone();
        replay[1].time_us += 7;
        let r = compare(&log, &replay, &Mode::Exact);
        assert!(!r.passed);
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.kind, DivergenceKind::TimeDiffers);
        assert_eq!(d.time_us, log[1].time_us);
        assert_eq!(d.recorded, Some(format!("at {} us", log[1].time_us)));
        assert_eq!(d.replayed, Some(format!("at {} us", log[1].time_us + 7)));
        let c = channel(&r, FS);
        assert_eq!((c.matched, c.differing), (2, 1));
    }

    #[test]
    fn exact_first_divergence_is_earliest_over_channels() {
        let log = vec![muds(10, "a"), ev(20, FS, state(20, position(0)))];
        let replay = vec![muds(10, "b"), ev(20, FS, state(20, position(1)))];
        let r = compare(&log, &replay, &Mode::Exact);
        let d = r.first_divergence.clone().unwrap();
        assert_eq!((d.channel.as_str(), d.time_us), ("MUDS_STATUS", 10));
        assert_eq!(d.field.as_deref(), Some("frame"));
    }

    #[test]
    fn undecodable_payloads_are_described() {
        let r = compare(
            &[ev(1, "RAW", vec![1, 2, 3])],
            &[ev(1, "RAW", vec![1, 2, 4, 5])],
            &Mode::Exact,
        );
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.kind, DivergenceKind::Differs);
        assert_eq!(d.field, None);
        let (rec, rep) = (d.recorded.unwrap(), d.replayed.unwrap());
        assert!(rec.contains("3 bytes, at byte 2: 03"), "{rec}");
        assert!(rep.contains("4 bytes, at byte 2: 04 05"), "{rep}");
        // in tolerant mode an undecodable payload matches byte for byte only
        let same = compare(
            &[ev(1, "RAW", vec![1, 2, 3])],
            &[ev(2, "RAW", vec![1, 2, 3])],
            &tolerant(""),
        );
        assert!(same.passed);
    }

    #[test]
    fn tolerant_passes_jitter_and_noise() {
        let log = states(200);
        let replay: Vec<Event> = log
            .iter()
            .enumerate()
            .map(|(i, e)| {
                // alternating ±3 ms: replayed messages even change order
                let t = e.time_us + if i % 2 == 0 { 3000 } else { -3000 };
                let mut p = position(i);
                p[0] += 1e-9;
                p[2] -= 1e-9;
                ev(t, FS, state(t, p))
            })
            .collect();
        let r = compare(&log, &replay, &tolerant("window=20ms,abs=1e-6"));
        assert!(r.passed, "{}", r.to_text());
        assert_eq!(r.mode, "tolerant");
        let c = channel(&r, FS);
        assert_eq!((c.matched, c.differing, c.missing, c.extra), (200, 0, 0, 0));
        assert_eq!(r.first_divergence, None);
        // exact mode sees every message differ
        let exact = compare(&log, &replay, &Mode::Exact);
        assert_eq!(channel(&exact, FS).differing, 200);
    }

    fn with_error_at(log: &[Event], i: usize, err: f64) -> Vec<Event> {
        let mut replay = log.to_vec();
        let mut p = position(i);
        p[1] += err;
        replay[i].data = state(replay[i].time_us + 1, p);
        replay
    }

    #[test]
    fn tolerant_names_a_field_out_of_tolerance() {
        let log = states(5);
        let replay = with_error_at(&log, 3, 1e-2);
        let r = compare(&log, &replay, &tolerant("window=20ms,abs=1e-6"));
        assert!(!r.passed, "{}", r.to_text());
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.kind, DivergenceKind::Differs);
        assert_eq!(d.time_us, log[3].time_us);
        assert_eq!(d.field.as_deref(), Some("position[1]"));
        assert_eq!(d.recorded.as_deref(), Some("0.2"));
        let replayed: f64 = d.replayed.unwrap().parse().unwrap();
        assert!((replayed - 0.21).abs() < 1e-12);
        // the changed message counts once, not also as extra
        let c = channel(&r, FS);
        assert_eq!((c.matched, c.differing, c.missing, c.extra), (4, 1, 0, 0));
    }

    #[test]
    fn tolerant_field_rules() {
        let log = states(5);
        let replay = with_error_at(&log, 3, 1e-2);
        for spec in [
            "FRANKA_STATE.position=ignore",
            "FRANKA_STATE.pos*=ignore",
            "*.position=2e-2",
            "FRANKA_STATE.position[1]=0.02",
            "pass=0.8",
        ] {
            let r = compare(&log, &replay, &tolerant(spec));
            assert!(r.passed, "{spec}: {}", r.to_text());
        }
        for spec in [
            "MUDS_STATUS.position=ignore",
            "FRANKA_STATE.position[0]=ignore",
            "FRANKA_STATE.position=1e-3",
            // first match wins
            "FRANKA_STATE.position=1e-3,FRANKA_STATE.position=ignore",
        ] {
            let r = compare(&log, &replay, &tolerant(spec));
            assert!(!r.passed, "{spec}: {}", r.to_text());
        }
        // utime is ignored by default, compared when asked
        let log = states(3);
        let mut replay = log.clone();
        replay[1].data = state(log[1].time_us + 500, position(1));
        assert!(compare(&log, &replay, &tolerant("")).passed);
        let r = compare(&log, &replay, &tolerant("*.utime=100"));
        assert_eq!(r.first_divergence.unwrap().field.as_deref(), Some("utime"));
    }

    #[test]
    fn tolerant_pass_rate() {
        let log = states(2);
        let replay = log[..1].to_vec();
        let half = compare(&log, &replay, &tolerant("pass=0.5"));
        assert!(half.passed, "{}", half.to_text());
        let c = channel(&half, FS);
        assert_eq!((c.matched, c.missing), (1, 1));
        assert_eq!(half.first_divergence.unwrap().kind, DivergenceKind::Missing);
        assert!(!compare(&log, &replay, &tolerant("")).passed);
        // extras beyond (1 - pass) · recorded fail
        let mut more = log.clone();
        more.push(ev(5_000_000, FS, state(5_000_000, position(9))));
        assert!(compare(&log, &more, &tolerant("pass=0.5")).passed);
        more.push(ev(6_000_000, FS, state(6_000_000, position(9))));
        assert!(!compare(&log, &more, &tolerant("pass=0.5")).passed);
        // a channel the log does not have
        let mut other = log.clone();
        other.push(muds(1_000_000, "goal"));
        assert!(!compare(&log, &other, &tolerant("pass=0.5")).passed);
    }

    #[test]
    fn tolerant_window_and_nearest_match() {
        // outside the window: missing and extra
        let log = states(1);
        let mut late = log.clone();
        late[0].time_us += 20_001;
        let r = compare(&log, &late, &tolerant("window=20ms"));
        let c = channel(&r, FS);
        assert_eq!((c.matched, c.missing, c.extra), (0, 1, 1));
        late[0].time_us -= 1;
        assert!(compare(&log, &late, &tolerant("window=20ms")).passed);
        // the nearest candidate within tolerance wins over a nearer one out of tolerance
        let log = vec![ev(0, FS, state(0, [1.0, 0.0, 0.0]))];
        let replay = vec![
            ev(1000, FS, state(1000, [2.0, 0.0, 0.0])),
            ev(5000, FS, state(5000, [1.0, 0.0, 0.0])),
            ev(-7000, FS, state(-7000, [1.0, 0.0, 0.0])),
        ];
        let r = compare(&log, &replay, &tolerant("pass=0"));
        let c = channel(&r, FS);
        assert_eq!((c.matched, c.extra), (1, 2));
        let d = r.first_divergence.clone().unwrap();
        assert_eq!((d.kind, d.time_us), (DivergenceKind::Extra, -7000));
        // no candidate in tolerance: differing, reported against the nearest one
        let replay = vec![
            ev(4000, FS, state(4000, [3.0, 0.0, 0.0])),
            ev(1000, FS, state(1000, [2.0, 0.0, 0.0])),
        ];
        let r = compare(&log, &replay, &tolerant(""));
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.field.as_deref(), Some("position[0]"));
        assert_eq!(d.replayed.as_deref(), Some("2.0"));
        let c = channel(&r, FS);
        assert_eq!((c.differing, c.extra), (1, 1));
    }

    #[test]
    fn tolerant_non_finite_floats() {
        let nan = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let log = vec![ev(0, FS, state(0, nan))];
        let same = vec![ev(10, FS, state(10, nan))];
        assert!(compare(&log, &same, &tolerant("")).passed);
        let flipped = vec![ev(10, FS, state(10, [f64::NAN, f64::NEG_INFINITY, 0.0]))];
        let r = compare(&log, &flipped, &tolerant("abs=1e300"));
        let d = r.first_divergence.clone().unwrap();
        assert_eq!(d.field.as_deref(), Some("position[1]"));
        assert_eq!(d.recorded.as_deref(), Some("\"inf\""));
        assert_eq!(d.replayed.as_deref(), Some("\"-inf\""));
    }

    #[test]
    fn tolerant_many_messages_quickly() {
        // 1 kHz for 20 s; every payload differs in utime so all are decoded
        let log = states(20_000);
        let replay: Vec<Event> = log
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let t = e.time_us + (i % 7) as i64 * 300;
                ev(t, FS, state(t, position(i)))
            })
            .collect();
        let start = std::time::Instant::now();
        let r = compare(&log, &replay, &tolerant(""));
        assert!(r.passed, "{}", r.to_text());
        assert_eq!(channel(&r, FS).matched, 20_000);
        assert!(start.elapsed().as_secs() < 20, "{:?}", start.elapsed());
    }

    #[test]
    fn walk_paths_and_rules() {
        let ctx = FieldCtx::exact();
        let a = json!({"attractor": {"x": 1.0, "y": 2}, "names": ["a", "b"], "n": 3});
        let b = json!({"attractor": {"x": 1.5, "y": 2}, "names": ["c", "b"], "n": 3});
        let d = first_field_diff(&a, &b, &ctx).unwrap();
        assert_eq!(d.field.as_deref(), Some("attractor.x"));
        assert_eq!((d.recorded.as_str(), d.replayed.as_str()), ("1.0", "1.5"));
        let b = json!({"attractor": {"x": 1.0, "y": 2}, "names": ["c", "b"], "n": 3});
        let d = first_field_diff(&a, &b, &ctx).unwrap();
        assert_eq!(d.field.as_deref(), Some("names[0]"));
        let b = json!({"attractor": {"x": 1.0, "y": 2}, "names": ["a"], "n": 3});
        let d = first_field_diff(&a, &b, &ctx).unwrap();
        assert_eq!(d.field.as_deref(), Some("names"));
        assert_eq!(d.recorded, "2 elements");
        let b = json!({"attractor": {"x": 1.0}, "names": ["a", "b"], "n": 3});
        let d = first_field_diff(&a, &b, &ctx).unwrap();
        assert_eq!(
            (d.field.as_deref(), d.replayed.as_str()),
            (Some("attractor.y"), "(absent)")
        );
        assert_eq!(first_field_diff(&a, &a, &ctx), None);
        // ints compare exactly, even past f64 precision
        let big = |v: i64| json!({ "utime": v });
        assert!(first_field_diff(&big(i64::MAX), &big(i64::MAX - 1), &ctx).is_some());

        let tol = Tolerance::parse("abs=0.1,X.attractor=ignore,X.n=2").unwrap();
        let ctx = FieldCtx::new(&tol, "X");
        let b = json!({"attractor": {"z": 9}, "names": ["a", "b"], "n": 5});
        assert_eq!(first_field_diff(&a, &b, &ctx), None);
        let b = json!({"attractor": {}, "names": ["a", "b"], "n": 6});
        assert_eq!(
            first_field_diff(&a, &b, &ctx).unwrap().field.as_deref(),
            Some("n")
        );
        // the same rules do not apply on another channel
        let ctx = FieldCtx::new(&tol, "Y");
        let b = json!({"attractor": {"x": 1.05, "y": 2}, "names": ["a", "b"], "n": 3});
        assert_eq!(first_field_diff(&a, &b, &ctx), None);
        let b = json!({"attractor": {"x": 1.2, "y": 2}, "names": ["a", "b"], "n": 3});
        assert!(first_field_diff(&a, &b, &ctx).is_some());
    }

    #[test]
    fn pattern_parts() {
        let exact = Part::new("position");
        assert!(exact.matches_path("position"));
        assert!(exact.matches_path("position[0]"));
        assert!(exact.matches_path("position.x"));
        assert!(!exact.matches_path("position_error"));
        assert!(!exact.matches_path("pos"));
        assert!(Part::new("pos*").matches_path("position_error"));
        assert!(Part::new("*").matches_path("anything[3]"));
        assert!(Part::new("FRANKA*").matches_channel("FRANKA_STATE"));
        assert!(!Part::new("FRANKA").matches_channel("FRANKA_STATE"));
        assert!(valid_pattern("*.utime"));
        assert!(valid_pattern("MUDS_STATUS.*"));
        assert!(!valid_pattern("A*B.c"));
        assert!(!valid_pattern(".c"));
        assert!(!valid_pattern("A."));
    }

    #[test]
    fn parse_every_key_and_round_trip() {
        let t = Tolerance::parse(
            " window=5ms, abs=1e-3,rel=1e-4,pass=0.9,FRANKA_STATE.position=1e-2,MUDS_STATUS.*=ignore,",
        )
        .unwrap();
        assert_eq!(
            t,
            Tolerance {
                window_us: 5000,
                abs: 1e-3,
                rel: 1e-4,
                fields: vec![
                    ("FRANKA_STATE.position".into(), FieldRule::Abs(1e-2)),
                    ("MUDS_STATUS.*".into(), FieldRule::Ignore),
                    ("*.utime".into(), FieldRule::Ignore),
                ],
                pass_rate: 0.9,
            }
        );
        assert_eq!(
            t.to_string(),
            "window=5000us,abs=0.001,pass=0.9,rel=0.0001,FRANKA_STATE.position=0.01,\
             MUDS_STATUS.*=ignore,*.utime=ignore"
        );
        assert_eq!(Tolerance::parse(&t.to_string()).unwrap(), t);
        for (spec, us) in [
            ("window=250", 250),
            ("window=250us", 250),
            ("window=250µs", 250),
            ("window=1.5ms", 1500),
            ("window=0.5s", 500_000),
            ("window=0", 0),
        ] {
            assert_eq!(Tolerance::parse(spec).unwrap().window_us, us, "{spec}");
        }
        // an explicit utime rule replaces the default one
        let t = Tolerance::parse("*.utime=5").unwrap();
        assert_eq!(t.fields, vec![("*.utime".into(), FieldRule::Abs(5.0))]);
    }

    #[test]
    fn a_relative_tolerance_scales_with_the_magnitude() {
        let (big, near, far) = (6943.14, 6943.13, 6942.0);
        assert!(!numbers_close(Num::Float(big), Num::Float(near), 1e-6, 0.0));
        assert!(numbers_close(Num::Float(big), Num::Float(near), 1e-6, 1e-5));
        assert!(!numbers_close(Num::Float(big), Num::Float(far), 1e-6, 1e-5));
        // Near zero the absolute tolerance decides.
        assert!(!numbers_close(
            Num::Float(1e-9),
            Num::Float(-1e-9),
            0.0,
            0.5
        ));
        assert!(numbers_close(
            Num::Float(1e-9),
            Num::Float(-1e-9),
            1e-8,
            0.5
        ));
        assert!(numbers_close(
            Num::Int(1_000_000),
            Num::Int(1_000_050),
            0.0,
            1e-4
        ));
        assert!(!numbers_close(Num::Int(1_000), Num::Int(1_050), 0.0, 1e-4));
    }

    #[test]
    fn parse_defaults() {
        let t = Tolerance::parse("").unwrap();
        assert_eq!(t, Tolerance::default());
        assert_eq!(t.window_us, 20_000);
        assert_eq!(t.abs, 1e-6);
        assert_eq!(t.pass_rate, 0.95);
        assert_eq!(t.fields, vec![("*.utime".into(), FieldRule::Ignore)]);
        let t = Tolerance::parse("X.a=ignore").unwrap();
        assert_eq!(t.fields.last().unwrap().0, "*.utime");
        assert_eq!(t.window_us, 20_000);
    }

    #[test]
    fn parse_errors_name_the_item() {
        for (spec, item, kind) in [
            ("window=abc", "window=abc", "BadDuration"),
            ("abs=1e-3,foo", "foo", "Malformed"),
            ("pass=2", "pass=2", "BadPassRate"),
            ("window=-1ms", "window=-1ms", "BadDuration"),
            ("abs=-1", "abs=-1", "BadNumber"),
            ("abs=nan", "abs=nan", "BadNumber"),
            ("bar=1", "bar=1", "UnknownKey"),
            ("X.y=maybe", "X.y=maybe", "BadFieldRule"),
            ("A*B.c=1", "A*B.c=1", "BadPattern"),
            ("pass=0.5,pass=0.6", "pass=0.6", "Duplicate"),
            ("window=", "window=", "Malformed"),
        ] {
            let e = Tolerance::parse(spec).unwrap_err();
            assert!(format!("{e:?}").starts_with(kind), "{spec}: {e:?}");
            assert_eq!(e.item(), item);
            assert!(e.to_string().contains(&format!("`{item}`")), "{e}");
        }
    }
}
