//! Reading a log: every event as a line or as JSON, and the pick analysis.

use anyhow::Context;
use fluentpick_lcm::log::{LogEvent, LogReader, LogRecord};
use std::io::Write;
use std::path::Path;

/// Prints every event of `file` to `out`; returns a one-line summary (events, damage).
pub fn dump(file: &Path, json: bool, out: &mut impl Write) -> anyhow::Result<String> {
    let mut r = LogReader::open(file).with_context(|| format!("opening {}", file.display()))?;
    let mut events = 0u64;
    while let Some(rec) = r
        .next_record()
        .with_context(|| format!("reading {}", file.display()))?
    {
        match rec {
            LogRecord::Event(e) => {
                events += 1;
                if json {
                    writeln!(out, "{}", event_json(&e))?;
                } else {
                    writeln!(out, "{}", event_line(&e))?;
                }
            }
            LogRecord::Damage(d) => tracing::warn!(log = %file.display(), "{d}"),
        }
    }
    let skipped: u64 = r.damage().iter().map(|d| d.skipped).sum();
    Ok(if r.damage().is_empty() {
        format!("{events} events")
    } else {
        format!(
            "{events} events; {} damaged stretches ({skipped} bytes) skipped",
            r.damage().len()
        )
    })
}

/// Prints the pick analysis of `file` (see `fluentpick_demo::picks`): one row per episode in
/// the order they ended, then the executions' summary. With `json`, one object per line, each
/// tagged `"type": "episode"` or `"type": "summary"`.
pub fn picks(file: &Path, json: bool, out: &mut impl Write) -> anyhow::Result<()> {
    use fluentpick_demo::picks::{STILL_SPEED, picks_in_log};
    use fluentpick_msgs::fluentpick::Episode;
    let read = picks_in_log(file, Default::default())?;
    let a = &read.analysis;
    let kind = |k: i8| match k {
        Episode::KIND_DEMONSTRATION => "demonstration".to_string(),
        Episode::KIND_CORRECTION_ROUND => "round".to_string(),
        Episode::KIND_EXECUTION => "execution (hands-off)".to_string(),
        other => format!("kind {other}"),
    };
    let s = a.executions();
    if json {
        for e in a.episodes() {
            let mut v = serde_json::to_value(e)?;
            v["type"] = "episode".into();
            writeln!(out, "{v}")?;
        }
        let mut v = serde_json::to_value(s)?;
        v["type"] = "summary".into();
        v["whole_log"] = read.whole().into();
        v["damaged_bytes"] = read.damaged_bytes.into();
        v["undecodable"] = read.undecodable.into();
        writeln!(out, "{v}")?;
    } else {
        writeln!(
            out,
            "| round | kind                   | closing at [s] | grasp at [s] | speed at grasp [m/s] | slowest while closing [m/s] | on the move |"
        )?;
        writeln!(
            out,
            "|------:|:-----------------------|---------------:|-------------:|---------------------:|----------------------------:|:-----------:|"
        )?;
        for e in a.episodes() {
            match e.grasp {
                Some(g) => writeln!(
                    out,
                    "| {:>5} | {:<22} | {:>14.2} | {:>12.2} | {:>20.3} | {:>27.3} | {:^11} |",
                    e.round,
                    kind(e.kind),
                    g.closing_start_s,
                    g.grasp_s,
                    g.speed_at_grasp,
                    g.min_speed_while_closing,
                    if g.on_the_move() { "yes" } else { "no" }
                )?,
                None => writeln!(
                    out,
                    "| {:>5} | {:<22} | {:>14} | {:>12} | {:>20} | {:>27} | {:^11} |",
                    e.round,
                    kind(e.kind),
                    e.closing
                        .map_or(String::new(), |c| format!("{:.2}", c.closing_s)),
                    "no grasp",
                    "",
                    "",
                    ""
                )?,
            }
        }
        writeln!(
            out,
            "hands-off executions after the last corrected round: {} of {} grasped, {} on the \
             move (never slower than {STILL_SPEED} m/s while the fingers closed); {}",
            s.grasped,
            s.executions,
            s.on_the_move,
            s.mean_speed_text()
        )?;
        if let Some(t) = s.missed.text() {
            writeln!(out, "of those that did not grasp, {t}")?;
        }
    }
    if let Some(loss) = read.loss_text() {
        if !json {
            writeln!(out, "incomplete: {loss}")?;
        }
        eprintln!("warning: {}: {loss}", file.display());
    }
    Ok(())
}

fn fingerprint_of(data: &[u8]) -> Option<u64> {
    data.get(..8)
        .map(|b| u64::from_be_bytes(b.try_into().expect("8 bytes")))
}

/// `event timestamp channel size type`, one line.
fn event_line(e: &LogEvent) -> String {
    let ty = match fingerprint_of(&e.data) {
        Some(fp) => match fluentpick_msgs::registry::type_by_fingerprint(fp) {
            Some(t) => t.name.to_string(),
            None => format!("unknown fingerprint {fp:016x}"),
        },
        None => "no fingerprint".to_string(),
    };
    format!(
        "{:>8} {} {:<24} {:>9} bytes  {ty}",
        e.event_number,
        e.timestamp,
        printable(&e.channel),
        e.data.len()
    )
}

/// A channel name as it can go to a terminal: control characters (escape sequences, bells,
/// carriage returns from a hostile or damaged log) written as `\u{..}` escapes.
fn printable(name: &str) -> std::borrow::Cow<'_, str> {
    if name.chars().any(char::is_control) {
        name.chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_unicode().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect::<String>()
            .into()
    } else {
        name.into()
    }
}

/// One JSON object, keys in the documented order.
pub fn event_json(e: &LogEvent) -> String {
    let channel = serde_json::Value::String(e.channel.clone());
    let head = format!(
        "{{\"event\": {}, \"timestamp\": {}, \"channel\": {channel}",
        e.event_number, e.timestamp
    );
    let Some(fp) = fingerprint_of(&e.data) else {
        return format!("{head}, \"type\": null, \"fingerprint\": null}}");
    };
    match fluentpick_msgs::registry::type_by_fingerprint(fp) {
        None => format!("{head}, \"type\": null, \"fingerprint\": \"{fp:016x}\"}}"),
        Some(t) => {
            let name = serde_json::Value::String(t.name.to_string());
            match (t.decode_json)(&e.data) {
                Ok(msg) => format!("{head}, \"type\": {name}, \"message\": {msg}}}"),
                Err(err) => {
                    let err = serde_json::Value::String(err.to_string());
                    format!("{head}, \"type\": {name}, \"message\": null, \"error\": {err}}}")
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fluentpick_lcm::Message;
    use fluentpick_lcm::log::LogWriter;
    use std::path::PathBuf;

    fn sample_log(dir: &Path) -> PathBuf {
        let path = dir.join("a.lcm");
        let mut w = LogWriter::create(&path).unwrap();
        let info = fluentpick_msgs::registry::all_types()[0];
        let teleop = fluentpick_msgs::fluentpick::Teleop::default();
        w.write(10, "TELEOP", &teleop.encode().unwrap()).unwrap();
        w.write(20, "RAW", &0xdead_beef_0000_0001u64.to_be_bytes())
            .unwrap();
        w.write(30, "SHORT", b"abc").unwrap();
        w.write(40, "BAD", &info.fingerprint.to_be_bytes()).unwrap();
        w.sync().unwrap();
        path
    }

    #[test]
    fn dump_json_lines() {
        let dir = tempfile::tempdir().unwrap();
        let path = sample_log(dir.path());
        let mut out = Vec::new();
        let summary = dump(&path, true, &mut out).unwrap();
        assert_eq!(summary, "4 events");
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].starts_with(
            "{\"event\": 0, \"timestamp\": 10, \"channel\": \"TELEOP\", \"type\": \"fluentpick.teleop_t\", \"message\": {"
        ), "{}", lines[0]);
        let v: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
        assert_eq!(v["message"]["utime"], 0);
        assert_eq!(
            lines[1],
            "{\"event\": 1, \"timestamp\": 20, \"channel\": \"RAW\", \"type\": null, \"fingerprint\": \"deadbeef00000001\"}"
        );
        assert_eq!(
            lines[2],
            "{\"event\": 2, \"timestamp\": 30, \"channel\": \"SHORT\", \"type\": null, \"fingerprint\": null}"
        );
        let bad: serde_json::Value = serde_json::from_str(lines[3]).unwrap();
        assert!(
            bad["type"].is_string() && bad["message"].is_null() && bad["error"].is_string(),
            "{bad}"
        );
    }

    #[test]
    fn picks_tells_each_episode_and_sums_up_the_executions() {
        use fluentpick_msgs::fluentpick::{Episode, FrankaState, GripperState};
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.lcm");
        let mut w = LogWriter::create(&path).unwrap();
        // Round 1 corrected, stopping while the fingers close; round 2 hands-off, on the move;
        // round 3 hands-off, the fingers never hold.
        for (round, kind, stops, holds) in [
            (1, Episode::KIND_CORRECTION_ROUND, true, true),
            (2, Episode::KIND_EXECUTION, false, true),
            (3, Episode::KIND_EXECUTION, false, false),
        ] {
            let t0 = round as i64 * 1_000_000;
            for i in 0..50i64 {
                let t = t0 + i * 10_000;
                let speed = if stops && i == 15 { 0.0 } else { 0.1 };
                let robot = FrankaState {
                    utime: t,
                    linear_velocity: [speed, 0.0, 0.0],
                    ..Default::default()
                };
                let hand = GripperState {
                    utime: t,
                    moving: (10..20).contains(&i),
                    is_grasped: holds && i >= 20,
                    motion_start_utime: if i >= 10 { t0 + 100_000 } else { 0 },
                    ..Default::default()
                };
                w.write(t, "FRANKA_STATE", &robot.encode().unwrap())
                    .unwrap();
                w.write(t, "FRANKA_GRIPPER_STATE", &hand.encode().unwrap())
                    .unwrap();
            }
            let e = Episode {
                round,
                kind,
                start_utime: t0,
                end_utime: t0 + 500_000,
                ..Default::default()
            };
            w.write(t0 + 500_000, "EPISODE", &e.encode().unwrap())
                .unwrap();
            let open = GripperState {
                utime: t0 + 600_000,
                ..Default::default()
            };
            w.write(
                t0 + 600_000,
                "FRANKA_GRIPPER_STATE",
                &open.encode().unwrap(),
            )
            .unwrap();
        }
        w.sync().unwrap();
        let mut out = Vec::new();
        picks(&path, false, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 6, "{text}");
        fn cells(l: &str) -> Vec<&str> {
            l.split('|').map(str::trim).collect()
        }
        // Every row has the header's seven cells.
        for l in &lines[..5] {
            assert_eq!(cells(l).len(), 9, "{l}");
        }
        assert_eq!(
            cells(lines[2]),
            ["", "1", "round", "0.10", "0.20", "0.100", "0.000", "no", ""]
        );
        assert_eq!(
            cells(lines[3]),
            [
                "",
                "2",
                "execution (hands-off)",
                "0.10",
                "0.20",
                "0.100",
                "0.100",
                "yes",
                ""
            ]
        );
        assert_eq!(
            cells(lines[4]),
            [
                "",
                "3",
                "execution (hands-off)",
                "",
                "no grasp",
                "",
                "",
                "",
                ""
            ]
        );
        assert!(
            lines[5].starts_with(
                "hands-off executions after the last corrected round: 1 of 2 grasped, 1 on the move"
            ),
            "{text}"
        );
        let mut out = Vec::new();
        picks(&path, true, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let v: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(v.len(), 4);
        assert_eq!(v[0]["type"], "episode");
        assert_eq!(v[0]["round"], 1);
        assert_eq!(v[1]["min_speed_while_closing"], 0.1);
        assert!(v[2].get("grasp_s").is_none(), "{}", v[2]);
        assert_eq!(v[3]["type"], "summary");
        assert_eq!(v[3]["executions"], 2);
        assert_eq!(v[3]["on_the_move"], 1);
    }

    #[test]
    fn dump_reports_damage_and_keeps_going() {
        let dir = tempfile::tempdir().unwrap();
        let path = sample_log(dir.path());
        let mut bytes = std::fs::read(&path).unwrap();
        bytes.truncate(bytes.len() - 2);
        std::fs::write(&path, bytes).unwrap();
        let mut out = Vec::new();
        let summary = dump(&path, false, &mut out).unwrap();
        assert!(
            summary.starts_with("3 events; 1 damaged stretches"),
            "{summary}"
        );
        assert_eq!(String::from_utf8(out).unwrap().lines().count(), 3);
    }

    #[test]
    fn a_channel_name_with_control_bytes_prints_escaped() {
        assert_eq!(printable("FRANKA_STATE"), "FRANKA_STATE");
        let hostile = "X\u{1b}[2J\rY\u{7}";
        let shown = printable(hostile);
        assert!(!shown.chars().any(char::is_control), "{shown:?}");
        assert_eq!(shown, "X\\u{1b}[2J\\u{d}Y\\u{7}");
    }
}
