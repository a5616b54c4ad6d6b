//! Every generated type by name and fingerprint, for tools that meet messages of any type
//! (`fluentpick log dump --json`).

use crate::sample::{Sample, Sampler};
use fluentpick_lcm::{DecodeError, EncodeError, Message};

/// One message type.
#[derive(Debug, Clone, Copy)]
pub struct TypeInfo {
    /// Full LCM name, e.g. `"fluentpick.franka_state_t"`.
    pub name: &'static str,
    pub fingerprint: u64,
    /// Decodes a whole encoded message (fingerprint first) to JSON: every field by its `.lcm`
    /// name, nested structs as objects, arrays as arrays, floats in shortest round-trip form,
    /// NaN and infinities as the strings `"NaN"`, `"inf"`, `"-inf"`.
    pub decode_json: fn(&[u8]) -> Result<serde_json::Value, DecodeError>,
    /// JSON Schema (draft 2020-12) of that JSON with finite floats only: the form Foxglove
    /// reads (`lcm_codegen::emit::jsonschema`).
    pub json_schema: &'static str,
    /// The same schema, also allowing `"NaN"`, `"inf"` and `"-inf"` for floats.
    pub json_schema_relaxed: &'static str,
}

include!(concat!(env!("OUT_DIR"), "/registry.rs"));

/// The fluentpick message types.
pub fn all_types() -> &'static [TypeInfo] {
    TYPES
}

/// The type whose encoded messages start with `fingerprint`.
pub fn type_by_fingerprint(fingerprint: u64) -> Option<&'static TypeInfo> {
    TYPES.iter().find(|t| t.fingerprint == fingerprint)
}

/// The type with the full LCM name `name` (`"fluentpick.teleop_t"`).
pub fn type_by_name(name: &str) -> Option<&'static TypeInfo> {
    TYPES.iter().find(|t| t.name == name)
}

fn decode_json<T: Message>(bytes: &[u8]) -> Result<serde_json::Value, DecodeError> {
    T::decode(bytes).map(|m| m.to_json())
}

/// An encoded message and its JSON.
#[doc(hidden)]
pub type Encoded = (Vec<u8>, serde_json::Value);

/// Test support: every generated type (the conformance types too) with type-erased helpers.
#[doc(hidden)]
#[derive(Debug, Clone, Copy)]
pub struct TestType {
    pub info: TypeInfo,
    /// A random valid value: its encoding and its JSON.
    pub sample: fn(&mut Sampler) -> Result<Encoded, EncodeError>,
    /// Decodes, then returns the re-encoding and the JSON.
    pub decode: fn(&[u8]) -> Result<Encoded, String>,
    /// Samples, encodes, decodes: `Err` describes the first difference.
    pub round_trip: fn(&mut Sampler) -> Result<(), String>,
}

#[doc(hidden)]
pub fn test_types() -> &'static [TestType] {
    TEST_TYPES
}

fn sample_case<T: Message + Sample>(g: &mut Sampler) -> Result<Encoded, EncodeError> {
    let v = T::sample(g);
    Ok((v.encode()?, v.to_json()))
}

fn decode_case<T: Message>(bytes: &[u8]) -> Result<Encoded, String> {
    let v = T::decode(bytes).map_err(|e| e.to_string())?;
    Ok((v.encode().map_err(|e| e.to_string())?, v.to_json()))
}

fn round_trip<T: Message + Sample + PartialEq + std::fmt::Debug>(
    g: &mut Sampler,
) -> Result<(), String> {
    let v = T::sample(g);
    let bytes = v.encode().map_err(|e| format!("encode {v:?}: {e}"))?;
    let back = T::decode(&bytes).map_err(|e| format!("decode {v:?}: {e}"))?;
    if back != v {
        return Err(format!("decoded {back:?}\n  != sampled {v:?}"));
    }
    let again = back.encode().map_err(|e| e.to_string())?;
    if again != bytes {
        return Err(format!("re-encoding differs for {v:?}"));
    }
    // decoding reads exactly the encoding, so every strict prefix must fail (and not panic)
    for cut in 0..bytes.len() {
        if T::decode(&bytes[..cut]).is_ok() {
            return Err(format!(
                "prefix of {cut}/{} bytes decoded for {v:?}",
                bytes.len()
            ));
        }
    }
    Ok(())
}
