//! Property tests: every generated type (fluentpick and conformance) survives
//! encode -> decode -> encode unchanged, and arbitrary bytes never make a decoder panic.

use fluentpick_msgs::registry::test_types;
use fluentpick_msgs::sample::Sampler;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn every_type_round_trips(seed in any::<u64>()) {
        for t in test_types() {
            let mut g = Sampler::new(seed);
            if let Err(e) = (t.round_trip)(&mut g) {
                return Err(TestCaseError::fail(format!("{}: {e}", t.info.name)));
            }
        }
    }

    #[test]
    fn decoding_garbage_never_panics(body in proptest::collection::vec(any::<u8>(), 0..256), flips in proptest::collection::vec(any::<(usize, u8)>(), 0..4)) {
        for t in test_types() {
            // right fingerprint, random body
            let mut bytes = t.info.fingerprint.to_be_bytes().to_vec();
            bytes.extend_from_slice(&body);
            let _ = (t.info.decode_json)(&bytes);
            // a valid message with a few bytes changed
            let mut g = Sampler::new(body.len() as u64);
            let (mut valid, _) = (t.sample)(&mut g).unwrap();
            let n = valid.len();
            for (at, x) in flips.iter().filter(|_| n > 8) {
                valid[8 + at % (n - 8)] ^= x | 1;
            }
            let _ = (t.decode)(&valid);
        }
    }
}

#[test]
fn registry_lists_every_fluentpick_type() {
    use fluentpick_msgs::registry::{all_types, type_by_fingerprint, type_by_name};
    let names: Vec<_> = all_types().iter().map(|t| t.name).collect();
    for want in [
        "fluentpick.franka_state_t",
        "fluentpick.teleop_t",
        "fluentpick.sim_world_t",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    assert!(
        names.iter().all(|n| n.starts_with("fluentpick.")),
        "{names:?}"
    );
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fluentpick");
    assert_eq!(names.len(), lcm_files(&dir), "one entry per .lcm type");
    // fingerprints ignore type names: two types with the same layout would be ambiguous
    let mut fps: Vec<u64> = all_types().iter().map(|t| t.fingerprint).collect();
    fps.sort_unstable();
    fps.dedup();
    assert_eq!(
        fps.len(),
        all_types().len(),
        "two fluentpick types share a fingerprint"
    );
    for t in all_types() {
        assert_eq!(type_by_fingerprint(t.fingerprint).unwrap().name, t.name);
        assert_eq!(type_by_name(t.name).unwrap().fingerprint, t.fingerprint);
    }
    assert!(type_by_fingerprint(0x1234).is_none());
    use fluentpick_lcm::Message;
    let state = fluentpick_msgs::fluentpick::FrankaState {
        utime: 7,
        ..Default::default()
    };
    let info = type_by_fingerprint(fluentpick_msgs::fluentpick::FrankaState::FINGERPRINT).unwrap();
    let json = (info.decode_json)(&state.encode().unwrap()).unwrap();
    assert_eq!(json["utime"], 7);
    assert_eq!(json["position"], serde_json::json!([0.0, 0.0, 0.0]));
    assert!((info.decode_json)(&[1, 2, 3]).is_err());
}

/// Number of `struct` definitions in the .lcm files of `dir`.
fn lcm_files(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "lcm"))
        .map(|p| {
            std::fs::read_to_string(p)
                .unwrap()
                .matches("struct ")
                .count()
        })
        .sum()
}
