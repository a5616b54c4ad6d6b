//! Decoding payloads and walking two messages' fields to the first that differs.

use super::*;

/// One half of a field pattern.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Part {
    Any,
    Prefix(String),
    Exact(String),
}

impl Part {
    pub(super) fn new(s: &str) -> Part {
        if s == "*" {
            Part::Any
        } else if let Some(prefix) = s.strip_suffix('*') {
            Part::Prefix(prefix.to_string())
        } else {
            Part::Exact(s.to_string())
        }
    }

    pub(super) fn matches_channel(&self, channel: &str) -> bool {
        match self {
            Part::Any => true,
            Part::Prefix(p) => channel.starts_with(p.as_str()),
            Part::Exact(e) => channel == e,
        }
    }

    /// An exact path also matches everything under it: `position` matches `position[2]` and
    /// `position.x`, not `position_error`.
    pub(super) fn matches_path(&self, path: &str) -> bool {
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
pub(super) struct FieldCtx {
    pub(super) rules: Vec<(Part, FieldRule)>,
    pub(super) abs: f64,
    pub(super) rel: f64,
}

impl FieldCtx {
    /// Exact mode: every number must be equal, nothing ignored.
    pub(super) fn exact() -> FieldCtx {
        FieldCtx {
            rules: Vec::new(),
            abs: 0.0,
            rel: 0.0,
        }
    }

    pub(super) fn new(tol: &Tolerance, channel: &str) -> FieldCtx {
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

    pub(super) fn rule(&self, path: &str) -> Option<FieldRule> {
        self.rules
            .iter()
            .find(|(part, _)| part.matches_path(path))
            .map(|(_, rule)| *rule)
    }

    pub(super) fn ignored(&self, path: &str) -> bool {
        self.rule(path) == Some(FieldRule::Ignore)
    }
}

/// The first field out of tolerance: its path (`None` when no field can be named) and both
/// values as JSON text or a short description.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct FieldDiff {
    pub(super) field: Option<String>,
    pub(super) recorded: String,
    pub(super) replayed: String,
}

impl FieldDiff {
    pub(super) fn at(path: &str, recorded: String, replayed: String) -> FieldDiff {
        FieldDiff {
            field: (!path.is_empty()).then(|| path.to_string()),
            recorded,
            replayed,
        }
    }
}

/// The first field of `rec` and `rep` (decoded messages) out of tolerance.
pub(super) fn first_field_diff(rec: &Value, rep: &Value, ctx: &FieldCtx) -> Option<FieldDiff> {
    let mut path = String::new();
    walk(rec, rep, ctx, &mut path)
}

pub(super) fn walk(a: &Value, b: &Value, ctx: &FieldCtx, path: &mut String) -> Option<FieldDiff> {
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
pub(super) enum Num {
    Int(i128),
    Float(f64),
}

/// A JSON number, or one of the strings the registry writes for non-finite floats.
pub(super) fn number(v: &Value) -> Option<Num> {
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
pub(super) fn numbers_close(a: Num, b: Num, abs: f64, rel: f64) -> bool {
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

pub(super) const MAX_TEXT: usize = 160;

pub(super) fn json_text(v: &Value) -> String {
    shorten(serde_json::to_string(v).unwrap_or_else(|_| "?".into()))
}

pub(super) fn shorten(mut s: String) -> String {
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
pub(super) enum Decoded {
    Json {
        type_name: &'static str,
        value: Value,
    },
    Raw {
        why: String,
    },
}

pub(super) fn fingerprint(data: &[u8]) -> Option<u64> {
    let head: [u8; 8] = data.get(..8)?.try_into().ok()?;
    Some(u64::from_be_bytes(head))
}

pub(super) fn decode(data: &[u8]) -> Decoded {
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
pub(super) fn describe_message(data: &[u8]) -> String {
    match fingerprint(data).and_then(registry::type_by_fingerprint) {
        Some(info) => format!("{} ({} bytes)", info.name, data.len()),
        None => format!("unknown type ({} bytes)", data.len()),
    }
}

/// Why two payloads with different bytes differ, or `None` when they are within tolerance.
/// A payload that does not decode matches only byte for byte.
pub(super) fn payload_diff(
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
pub(super) fn bytes_diff(
    rec_data: &[u8],
    rec: &Decoded,
    rep_data: &[u8],
    rep: &Decoded,
) -> FieldDiff {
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
