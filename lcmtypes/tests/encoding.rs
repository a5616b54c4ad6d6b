//! The encoding itself: the LCM tutorial's example_t vector, length checks, hostile input.

use fluentpick_lcm::{DecodeError, EncodeError, Message};
use fluentpick_msgs::conformance::{self, sub};
use fluentpick_msgs::fluentpick;

fn example() -> conformance::Example {
    conformance::Example {
        timestamp: 1234567890123456,
        position: [1.0, 2.0, 3.0],
        orientation: [1.0, 0.0, 0.0, 0.0],
        num_ranges: 3,
        ranges: vec![-1, 0, 258],
        name: "hi".into(),
        enabled: true,
    }
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[test]
fn example_t_matches_the_reference_vector() {
    assert_eq!(conformance::Example::FINGERPRINT, 0x37553c5361f75516);
    let bytes = example().encode().unwrap();
    assert_eq!(bytes.len(), 90);
    let h = hex(&bytes);
    assert!(
        h.starts_with("37553c5361f75516000462d53c8abac03ff0000000000000"),
        "{h}"
    );
    assert!(h.ends_with("00000003ffff000001020000000368690001"), "{h}");
    assert_eq!(conformance::Example::decode(&bytes).unwrap(), example());
}

#[test]
fn reference_vectors_for_nested_types() {
    assert_eq!(conformance::Point::FINGERPRINT, 0xae7e5fba5eeca11e);
    assert_eq!(conformance::Empty::FINGERPRINT, 0x2468acf0);
    assert_eq!(
        conformance::Empty::default().encode().unwrap(),
        0x2468acf0u64.to_be_bytes()
    );
}

#[test]
fn naming_contract() {
    assert_eq!(
        fluentpick::FrankaState::TYPE_NAME,
        "fluentpick.franka_state_t"
    );
    assert_eq!(fluentpick::FrankaState::MODE_IDLE, 0i8);
    let s = fluentpick::SimWorld::default();
    let _: &Vec<[f64; 3]> = &s.positions;
    let _: &Vec<String> = &s.names;
    assert_eq!(conformance::Arrays::N, 3i32);
    assert_eq!(conformance::Arrays::M, 2i32);
    assert_eq!(conformance::Arrays::NEG, -16i64);
    assert_eq!(conformance::Arrays::MIN64, i64::MIN);
    assert_eq!(conformance::Arrays::SMALL, -128i8);
    assert_eq!(conformance::Arrays::I16, i16::MIN);
    assert_eq!(conformance::Arrays::HALF, 0.5f64);
    assert_eq!(conformance::Arrays::BIG, -1500.0f64);
    assert_eq!(conformance::Arrays::TENTH, 0.1f32);
    let a = conformance::Arrays::default();
    let _: [f64; 3] = a.fixed;
    let _: [[f32; 2]; 2] = a.fixed2;
    let _: [Vec<f64>; 3] = a.fixed_var.clone();
    let _: [Vec<[i32; 2]>; 2] = a.mixed.clone();
    let _: Vec<[String; 2]> = a.strings2.clone();
    assert_eq!(a.wide.len(), 8);
    assert_eq!(a.big.len(), 40);
    let k = sub::Keywords::default();
    let _: (i32, f64, bool, &String, i8, i16) =
        (k.r#type, k.r#match, k.r#loop, &k.r#fn, k.self_, k.r#struct);
    let json = k.to_json();
    for name in [
        "type", "match", "loop", "fn", "self", "struct", "mod", "buf",
    ] {
        assert!(json.get(name).is_some(), "{name} missing from {json}");
    }
}

#[test]
fn encode_rejects_length_mismatch_and_nul() {
    let mut e = example();
    e.num_ranges = 2;
    assert_eq!(
        e.encode(),
        Err(EncodeError::LengthMismatch {
            field: "ranges",
            declared: 2,
            actual: 3
        })
    );
    e.num_ranges = -1;
    assert!(matches!(
        e.encode(),
        Err(EncodeError::LengthMismatch { declared: -1, .. })
    ));
    let mut e = example();
    e.name = "a\0b".into();
    assert_eq!(e.encode(), Err(EncodeError::NulInString { field: "name" }));

    // nested: the inner dimension of a [3][n] array is checked too; the buffer is left as it was
    let mut a = conformance::Arrays {
        n: 1,
        ..Default::default()
    };
    a.var = vec![7];
    a.names = vec!["x".into()];
    a.var_var = vec![vec![]];
    a.var_fixed = vec![[0.0; 3]];
    a.fixed_var = [vec![1.0], vec![2.0], vec![]];
    a.mixed = [vec![[0; 2]], vec![[0; 2]]];
    let mut buf = vec![1, 2, 3];
    let err = a.encode_body(&mut buf).unwrap_err();
    assert_eq!(
        err,
        EncodeError::LengthMismatch {
            field: "fixed_var",
            declared: 1,
            actual: 0
        }
    );
    assert_eq!(buf, [1, 2, 3]);
    a.fixed_var[2] = vec![3.0];
    a.encode().unwrap();
}

#[test]
fn decode_rejects_wrong_fingerprint_and_truncation() {
    let bytes = example().encode().unwrap();
    assert!(matches!(
        conformance::Point::decode(&bytes),
        Err(DecodeError::Fingerprint {
            expected: 0xae7e5fba5eeca11e,
            got: 0x37553c5361f75516
        })
    ));
    for cut in 0..bytes.len() {
        assert!(
            conformance::Example::decode(&bytes[..cut]).is_err(),
            "cut {cut}"
        );
    }
    // trailing bytes are ignored, as in LCM
    let mut long = bytes.clone();
    long.extend_from_slice(&[9, 9]);
    assert_eq!(conformance::Example::decode(&long).unwrap(), example());
}

#[test]
fn hostile_counts_fail_before_allocating() {
    // example_t with num_ranges = i32::MAX and nothing behind it
    let mut bytes = example().encode().unwrap();
    let at = 8 + 8 + 24 + 32;
    bytes[at..at + 4].copy_from_slice(&i32::MAX.to_be_bytes());
    assert!(matches!(
        conformance::Example::decode(&bytes),
        Err(DecodeError::InvalidLength {
            field: "ranges",
            len: 2147483647
        })
    ));
    bytes[at..at + 4].copy_from_slice(&(-5i32).to_be_bytes());
    assert!(matches!(
        conformance::Example::decode(&bytes),
        Err(DecodeError::InvalidLength { len: -5, .. })
    ));

    // zero-byte elements (empty structs) draw on a bounded budget instead of the input size
    let n = conformance::Nested::default();
    let mut bytes = n.encode().unwrap();
    let count_at = 8 + 24 + 48;
    bytes[count_at..count_at + 2].copy_from_slice(&i16::MAX.to_be_bytes());
    assert!(conformance::Nested::decode(&bytes).is_err());

    // a string length past the end
    let mut p = conformance::Primitives::default().encode().unwrap();
    let s_at = 8 + 1 + 2 + 4 + 8 + 1 + 4 + 8;
    p[s_at..s_at + 4].copy_from_slice(&i32::MAX.to_be_bytes());
    assert!(matches!(
        conformance::Primitives::decode(&p),
        Err(DecodeError::Truncated { .. })
    ));
    p[s_at..s_at + 4].copy_from_slice(&0i32.to_be_bytes());
    assert!(matches!(
        conformance::Primitives::decode(&p),
        Err(DecodeError::InvalidString { .. })
    ));
}

#[test]
fn json_form() {
    let mut p = conformance::Primitives {
        f: 0.1,
        d: 0.1,
        s: "é\"".into(),
        flag: true,
        i64: i64::MIN,
        b: 255,
        ..Default::default()
    };
    let j = p.to_json();
    assert_eq!(
        j.to_string(),
        r#"{"b":255,"d":0.1,"f":0.1,"flag":true,"i16":0,"i32":0,"i64":-9223372036854775808,"i8":0,"s":"é\""}"#
    );
    p.f = f32::NAN;
    p.d = f64::NEG_INFINITY;
    let j = p.to_json();
    assert_eq!(j["f"], "NaN");
    assert_eq!(j["d"], "-inf");
    p.d = f64::INFINITY;
    assert_eq!(p.to_json()["d"], "inf");
    let e = example().to_json();
    assert_eq!(e["ranges"], serde_json::json!([-1, 0, 258]));
    assert_eq!(e["orientation"], serde_json::json!([1.0, 0.0, 0.0, 0.0]));
    let n = conformance::Nested::default().to_json();
    assert_eq!(
        n["origin"],
        serde_json::json!({"x": 0.0, "y": 0.0, "z": 0.0})
    );
    assert_eq!(
        n["pose"]["orientation"],
        serde_json::json!([0.0, 0.0, 0.0, 0.0])
    );
}

#[test]
fn min_encoded_size_is_the_fixed_part() {
    use fluentpick_msgs::fluentpick::{FrankaState, SimWorld};
    // FrankaState: everything fixed but one string, whose empty form is its length and a NUL.
    let state = FrankaState::default().encode().unwrap();
    assert_eq!(state.len(), 8 + FrankaState::MIN_ENCODED_SIZE + 1);
    // Variable-length parts count as empty, so an encoding is never shorter.
    let world = SimWorld::default().encode().unwrap();
    assert!(world.len() >= 8 + SimWorld::MIN_ENCODED_SIZE);
    const { assert!(FrankaState::MIN_ENCODED_SIZE > 250) };
}
