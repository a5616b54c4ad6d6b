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

mod fields;
mod tolerance;
use fields::*;
pub use tolerance::*;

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
mod tests;
