//! Persistence round trip and every corrupt-file case; the DMP baseline's τ behaviour.

use fluentpick_policy::{
    DemoSample, Demonstration, Dmp, DmpConfig, FramedPolicy, MudsConfig, MudsPolicy, PolicyError,
};
use glam::{DQuat, DVec3};

fn samples() -> Vec<DemoSample> {
    (0..600)
        .map(|i| {
            let t = i as f64 * 0.01;
            let s = (t / 6.0).min(1.0);
            // smooth start and stop, 0.3 m along y and 0.1 m down
            let e = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
            DemoSample {
                t_s: t,
                position: DVec3::new(0.5, 0.3 * e, 0.3 - 0.1 * e),
                orientation: DQuat::from_rotation_x(std::f64::consts::PI),
                gripper_width: 0.08,
            }
        })
        .collect()
}

fn trained() -> MudsPolicy {
    let cfg = MudsConfig {
        restarts: 2,
        ..MudsConfig::default()
    };
    MudsPolicy::train(&Demonstration::from_samples(&samples()).unwrap(), &cfg, 9).unwrap()
}

#[test]
fn round_trip_keeps_corrections_and_insertions() {
    let mut p = trained();
    p.correct_attractor(DVec3::new(0.5, 0.15, 0.25), DVec3::new(0.6, 0.0, 0.0))
        .unwrap();
    p.correct_attractor(DVec3::new(0.7, 0.15, 0.25), DVec3::new(0.0, 0.0, 1.0))
        .unwrap(); // inserts
    p.correct_gamma(DVec3::new(0.5, 0.1, 0.27), 2).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.json");
    p.save(&path).unwrap();
    let mut q = MudsPolicy::load(&path).unwrap();
    assert_eq!(q.points(), p.points());
    assert_eq!(q.alpha(), p.alpha());
    assert_eq!(q.config(), p.config());
    for x in [
        DVec3::new(0.5, 0.15, 0.25),
        DVec3::new(0.7, 0.15, 0.25),
        DVec3::new(0.6, 0.0, 0.3),
    ] {
        let (a, b) = (p.query(x, DQuat::IDENTITY), q.query(x, DQuat::IDENTITY));
        assert!((a.position - b.position).length() < 1e-9 && (a.gamma - b.gamma).abs() < 1e-9);
        assert!((a.normalized_variance - b.normalized_variance).abs() < 1e-9);
    }
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "no temp files left: {names:?}");
    // Framed variant keeps its frame name; a plain file is not a framed policy.
    let fp = FramedPolicy {
        frame: "goal".into(),
        policy: q,
    };
    let fpath = dir.path().join("framed.json");
    fp.save(&fpath).unwrap();
    assert_eq!(FramedPolicy::load(&fpath).unwrap().frame, "goal");
    assert!(FramedPolicy::load(&path).is_err());
}

#[test]
fn bad_files_get_clear_errors_and_stay_untouched() {
    let p = trained();
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    p.save(&good).unwrap();
    let text = std::fs::read_to_string(&good).unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        ("truncated", text[..text.len() / 2].to_string(), "truncated"),
        (
            "corrupt",
            text.replacen("\"alpha\"", "\"alpha\" x", 1),
            "corrupt",
        ),
        ("garbage", "\u{1}\u{2}binary".into(), "corrupt"),
        (
            "newer",
            text.replacen("\"version\": 1", "\"version\": 2", 1),
            "newer than this build supports",
        ),
        (
            "format",
            text.replacen("fluentpick-muds-policy", "something-else", 1),
            "not a fluentpick-muds-policy file",
        ),
        (
            "field",
            text.replacen("\"alpha\"", "\"alpha_typo\"", 1),
            "invalid policy file",
        ),
        (
            "nan",
            text.replacen("\"restarts\": 2", "\"restarts\": -2", 1),
            "invalid policy file",
        ),
        ("empty", String::new(), "truncated"),
    ];
    for (name, content, want) in cases {
        let path = dir.path().join(format!("{name}.json"));
        std::fs::write(&path, &content).unwrap();
        let err = MudsPolicy::load(&path).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, PolicyError::File { .. }), "{name}: {err:?}");
        assert!(
            msg.contains(want) && msg.contains(&format!("{name}.json")),
            "{name}: {msg}"
        );
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            content,
            "{name}: file untouched"
        );
    }
    assert!(matches!(
        MudsPolicy::load(dir.path().join("missing.json")),
        Err(PolicyError::Io { .. })
    ));
    // A failing save (missing directory) leaves nothing behind and the old file intact.
    assert!(p.save(dir.path().join("no/such/dir/p.json")).is_err());
    p.save(&good).unwrap();
    assert_eq!(std::fs::read_to_string(&good).unwrap(), text);
}

fn dmp() -> (Dmp, Demonstration) {
    let d = Demonstration::from_samples(&samples()).unwrap();
    (Dmp::learn(&d, &DmpConfig::default()).unwrap(), d)
}

#[test]
fn dmp_reproduces_the_demonstration() {
    let (mut m, d) = dmp();
    let mut last = m.step(0.0, d.samples[0].position, DVec3::ZERO);
    let mut worst: f64 = 0.0;
    let steps = (m.nominal_tau() / 0.001) as usize;
    for k in 1..=steps {
        last = m.step(0.001, last.desired, DVec3::ZERO);
        let t = k as f64 * 0.001;
        let i = ((t * d.rate_hz).round() as usize).min(d.len() - 1);
        worst = worst.max((last.desired - d.samples[i].position).length());
    }
    assert!(worst < 0.01, "tracks the demo within 1 cm: {worst}");
    assert!(
        (m.tau() - m.nominal_tau()).abs() < 1e-12,
        "no error, no τ change"
    );
    assert!((last.desired - d.samples.last().unwrap().position).length() < 0.01);
}

#[test]
fn dmp_tau_follows_the_sign_of_error_along_velocity() {
    let (mut m, d) = dmp();
    let mut c = m.step(0.0, d.samples[0].position, DVec3::ZERO);
    for _ in 0..2000 {
        c = m.step(0.001, c.desired, DVec3::ZERO);
    }
    let v = c.desired_velocity.normalize();
    let perp = v.cross(DVec3::X).normalize();
    let tau0 = m.tau();
    let probe = |offset: DVec3| {
        let mut mm = m.clone();
        let c2 = mm.step(0.001, c.desired + offset, DVec3::ZERO);
        c2.tau - tau0
    };
    assert!(probe(0.01 * v) < 0.0, "pushed ahead: τ shrinks, faster");
    assert!(probe(-0.01 * v) > 0.0, "held back: τ grows, slower");
    assert!(probe(0.01 * perp).abs() < 1e-9, "sideways: no change");
    // Saturation, and the correction input shifts the attractor by bound·u (dead-zone).
    let mut mm = m.clone();
    let mut held = c;
    for _ in 0..20000 {
        held = mm.step(0.001, held.desired - 0.05 * v, DVec3::ZERO);
    }
    assert!(mm.tau() <= 3.0 * m.nominal_tau() + 1e-12);
    let e = m.clone().step(0.001, c.desired, DVec3::new(0.5, 0.01, 0.0));
    assert!((e.attractor - e.desired - DVec3::new(0.02, 0.0, 0.0)).length() < 1e-12);
}

/// A policy file carries its configuration: one edited to ask for more than the configuration
/// allows (the robot then peaked at 1.21 m/s instead of 0.74) is refused, naming the key.
#[test]
fn a_policy_file_cannot_ask_for_what_the_configuration_refuses() {
    let p = trained();
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    p.save(&good).unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    for (key, value) in [
        ("stiffness", serde_json::json!(1e9)),
        ("stiffness_max", serde_json::json!(1e9)),
        ("f_max", serde_json::json!(1e9)),
        ("attractor_bound", serde_json::json!(100.0)),
        ("rotational_stiffness", serde_json::json!(1e6)),
        ("restarts", serde_json::json!(100_000_000u64)),
        ("gamma_range", serde_json::json!([0.1, 1e6])),
        ("width_range", serde_json::json!([0.0, 5.0])),
    ] {
        let mut edited = v.clone();
        edited["config"][key] = value;
        let path = dir.path().join(format!("{key}.json"));
        std::fs::write(&path, serde_json::to_string(&edited).unwrap()).unwrap();
        let msg = MudsPolicy::load(&path).unwrap_err().to_string();
        assert!(
            msg.contains(&format!("`{key}`")) && msg.contains(&format!("{key}.json")),
            "{key}: {msg}"
        );
    }
}
