//! The comparison's tests: exact and tolerant pairing, field walks, specs.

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
