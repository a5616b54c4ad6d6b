//! The LCM marshalling format: big-endian primitives, strings with a length that counts the NUL,
//! arrays without counts, nested structs inline, an 8-byte fingerprint first.
//!
//! Generated message types (crate `fluentpick-msgs`) implement [`Message`] on top of the
//! primitive helpers here. Decoding never panics: every read is bounds-checked.

use thiserror::Error;

/// Why bytes could not be decoded into a message.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    #[error("message truncated: needed {needed} bytes at offset {offset}, {available} left")]
    Truncated {
        offset: usize,
        needed: usize,
        available: usize,
    },
    #[error("fingerprint mismatch: expected {expected:#018x}, got {got:#018x}")]
    Fingerprint { expected: u64, got: u64 },
    #[error("invalid string at offset {offset}: {why}")]
    InvalidString { offset: usize, why: &'static str },
    #[error("invalid array length {len} for `{field}`")]
    InvalidLength { field: &'static str, len: i64 },
}

/// Why a message could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum EncodeError {
    #[error("`{field}` has {actual} elements but its length member says {declared}")]
    LengthMismatch {
        field: &'static str,
        declared: i64,
        actual: usize,
    },
    #[error("string `{field}` contains a NUL byte")]
    NulInString { field: &'static str },
    #[error("`{field}` is too long to encode ({len} bytes)")]
    TooLong { field: &'static str, len: usize },
}

/// A type with an LCM encoding: generated from a `.lcm` file.
/// Values are plain data: cloned out of a payload several subscribers share, sent across threads.
pub trait Message: Sized + Clone + Send + Sync + 'static {
    /// The fingerprint written at the start of every encoded message (lcm-gen's hash).
    const FINGERPRINT: u64;
    /// Fully qualified LCM name, e.g. `fluentpick.franka_state_t`.
    const TYPE_NAME: &'static str;
    /// The fewest bytes the members can encode to (variable-length parts empty): `encode`
    /// reserves it, so a message without long arrays or strings is written in one allocation.
    const MIN_ENCODED_SIZE: usize = 0;

    /// Appends the members (no fingerprint) to `buf`.
    fn encode_body(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError>;
    /// Reads the members (no fingerprint) from `r`.
    fn decode_body(r: &mut Reader<'_>) -> Result<Self, DecodeError>;
    /// Every member by its `.lcm` name, for `log dump --json` and tools.
    fn to_json(&self) -> serde_json::Value;

    /// Fingerprint followed by the members.
    fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        // Room for short strings and arrays too before the buffer has to grow.
        let mut buf = Vec::with_capacity(8 + Self::MIN_ENCODED_SIZE.min(1 << 16) + 64);
        buf.extend_from_slice(&Self::FINGERPRINT.to_be_bytes());
        self.encode_body(&mut buf)?;
        Ok(buf)
    }

    /// Checks the fingerprint, then decodes the members. Trailing bytes are ignored, as in LCM.
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::new(bytes);
        let got = r.u64()?;
        if got != Self::FINGERPRINT {
            return Err(DecodeError::Fingerprint {
                expected: Self::FINGERPRINT,
                got,
            });
        }
        Self::decode_body(&mut r)
    }
}

/// A bounds-checked big-endian cursor over an encoded message.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    offset: usize,
    /// Array elements that encode to zero bytes (empty structs, empty inner arrays) cost no
    /// input, so their count is capped per message instead: a hostile count cannot allocate.
    zero_size_budget: usize,
}

/// How many zero-byte array elements one message may claim in total.
pub const ZERO_SIZE_ELEMENT_BUDGET: usize = 1 << 16;

macro_rules! read_be {
    ($($name:ident: $t:ty),* $(,)?) => {$(
        #[doc = concat!("Reads one big-endian `", stringify!($t), "`.")]
        #[inline]
        pub fn $name(&mut self) -> Result<$t, DecodeError> {
            let raw = self.take(std::mem::size_of::<$t>())?;
            let mut arr = [0u8; std::mem::size_of::<$t>()];
            arr.copy_from_slice(raw);
            Ok(<$t>::from_be_bytes(arr))
        }
    )*};
}

/// Reading a fixed-size array of one primitive: one bounds check for the whole array (the
/// 1 kHz robot state is mostly such arrays), the same values as element by element.
macro_rules! read_be_array {
    ($($name:ident: $t:ty),* $(,)?) => {$(
        #[doc = concat!("Fills `out` with big-endian `", stringify!($t), "`s.")]
        #[inline]
        pub fn $name(&mut self, out: &mut [$t]) -> Result<(), DecodeError> {
            const SIZE: usize = std::mem::size_of::<$t>();
            let n = out.len();
            let raw = self.take(SIZE.saturating_mul(n))?;
            // Exactly n elements long: lets the loop run without a check per element.
            let raw = &raw[..SIZE * n];
            for (i, o) in out.iter_mut().enumerate() {
                let mut arr = [0u8; SIZE];
                arr.copy_from_slice(&raw[i * SIZE..(i + 1) * SIZE]);
                *o = <$t>::from_be_bytes(arr);
            }
            Ok(())
        }
    )*};
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            offset: 0,
            zero_size_budget: ZERO_SIZE_ELEMENT_BUDGET,
        }
    }

    /// Bytes consumed so far.
    pub fn offset(&self) -> usize {
        self.offset
    }

    /// Bytes not yet consumed.
    #[inline]
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.offset
    }

    /// Takes the next `n` bytes.
    #[inline]
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if n > self.remaining() {
            return Err(DecodeError::Truncated {
                offset: self.offset,
                needed: n,
                available: self.remaining(),
            });
        }
        let out = &self.bytes[self.offset..self.offset + n];
        self.offset += n;
        Ok(out)
    }

    read_be!(u8: u8, i8: i8, i16: i16, i32: i32, i64: i64, u64: u64, f32: f32, f64: f64);
    read_be_array!(i8s: i8, i16s: i16, i32s: i32, i64s: i64, f32s: f32, f64s: f64);

    /// LCM `boolean`: one byte, non-zero is true.
    pub fn boolean(&mut self) -> Result<bool, DecodeError> {
        Ok(self.u8()? != 0)
    }

    /// LCM `byte`.
    pub fn byte(&mut self) -> Result<u8, DecodeError> {
        self.u8()
    }

    /// LCM `string`: i32 length including the NUL, the bytes, the NUL. Invalid UTF-8 is
    /// replaced rather than rejected, as other LCM implementations pass bytes through.
    pub fn string(&mut self) -> Result<String, DecodeError> {
        let at = self.offset;
        let len = self.i32()?;
        if len < 1 {
            return Err(DecodeError::InvalidString {
                offset: at,
                why: "length below 1",
            });
        }
        let raw = self.take(len as usize)?;
        let (body, nul) = raw.split_at(raw.len() - 1);
        if nul[0] != 0 {
            return Err(DecodeError::InvalidString {
                offset: at,
                why: "missing NUL terminator",
            });
        }
        Ok(String::from_utf8_lossy(body).into_owned())
    }

    /// A length member used as an array dimension: must be non-negative and, since every element
    /// takes at least one byte, no larger than what is left (so a hostile count cannot allocate).
    pub fn array_len(&self, field: &'static str, len: i64) -> Result<usize, DecodeError> {
        if len < 0 || len as u64 > self.remaining() as u64 {
            return Err(DecodeError::InvalidLength { field, len });
        }
        Ok(len as usize)
    }

    /// A length member used as an array dimension whose elements each encode to at least
    /// `min_element_bytes` bytes: the count must be non-negative and the elements must fit in
    /// what is left. Elements of zero bytes draw on a per-message budget instead.
    pub fn array_len_sized(
        &mut self,
        field: &'static str,
        len: i64,
        min_element_bytes: usize,
    ) -> Result<usize, DecodeError> {
        if len < 0 {
            return Err(DecodeError::InvalidLength { field, len });
        }
        let n = len as u64;
        if min_element_bytes > 0 {
            if n.saturating_mul(min_element_bytes as u64) > self.remaining() as u64 {
                return Err(DecodeError::InvalidLength { field, len });
            }
        } else if n > self.zero_size_budget as u64 {
            return Err(DecodeError::InvalidLength { field, len });
        } else {
            self.zero_size_budget -= n as usize;
        }
        Ok(n as usize)
    }
}

/// JSON for floats: shortest round-trip form; NaN and infinities as the strings `"NaN"`,
/// `"inf"`, `"-inf"` (JSON has no literals for them).
pub mod json {
    use serde_json::Value;

    fn non_finite(v: f64) -> Value {
        Value::from(if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "inf"
        } else {
            "-inf"
        })
    }

    /// An `f32` as the double nearest its shortest decimal form, so it prints as e.g. `0.1`
    /// rather than `0.10000000149011612`.
    pub fn f32(v: f32) -> Value {
        if !v.is_finite() {
            return non_finite(v as f64);
        }
        let shortest: f64 = v.to_string().parse().unwrap_or(v as f64);
        Value::from(shortest)
    }

    pub fn f64(v: f64) -> Value {
        if !v.is_finite() {
            return non_finite(v);
        }
        Value::from(v)
    }
}

/// Appending big-endian primitives; the encoding half of [`Reader`].
pub mod put {
    use super::EncodeError;

    #[inline]
    pub fn u8(buf: &mut Vec<u8>, v: u8) {
        buf.push(v);
    }
    #[inline]
    pub fn i8(buf: &mut Vec<u8>, v: i8) {
        buf.extend_from_slice(&v.to_be_bytes());
    }
    #[inline]
    pub fn i16(buf: &mut Vec<u8>, v: i16) {
        buf.extend_from_slice(&v.to_be_bytes());
    }
    #[inline]
    pub fn i32(buf: &mut Vec<u8>, v: i32) {
        buf.extend_from_slice(&v.to_be_bytes());
    }
    #[inline]
    pub fn i64(buf: &mut Vec<u8>, v: i64) {
        buf.extend_from_slice(&v.to_be_bytes());
    }
    #[inline]
    pub fn f32(buf: &mut Vec<u8>, v: f32) {
        buf.extend_from_slice(&v.to_be_bytes());
    }
    #[inline]
    pub fn f64(buf: &mut Vec<u8>, v: f64) {
        buf.extend_from_slice(&v.to_be_bytes());
    }
    #[inline]
    pub fn boolean(buf: &mut Vec<u8>, v: bool) {
        buf.push(u8::from(v));
    }
    /// A variable-length array must have as many elements as its length member says.
    pub fn check_len(field: &'static str, declared: i64, actual: usize) -> Result<(), EncodeError> {
        if declared < 0 || declared as u64 != actual as u64 {
            return Err(EncodeError::LengthMismatch {
                field,
                declared,
                actual,
            });
        }
        Ok(())
    }
    pub fn string(buf: &mut Vec<u8>, field: &'static str, v: &str) -> Result<(), EncodeError> {
        if v.as_bytes().contains(&0) {
            return Err(EncodeError::NulInString { field });
        }
        let len = i32::try_from(v.len() + 1).map_err(|_| EncodeError::TooLong {
            field,
            len: v.len(),
        })?;
        i32(buf, len);
        buf.extend_from_slice(v.as_bytes());
        buf.push(0);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_array_read_at_once_equals_one_by_one_and_a_short_one_is_refused() {
        let values = [1.5f64, -0.0, f64::MAX, 3e-300];
        let mut buf = Vec::new();
        for v in values {
            put::f64(&mut buf, v);
        }
        put::i32(&mut buf, -7);
        let mut r = Reader::new(&buf);
        let mut out = [0.0f64; 4];
        r.f64s(&mut out).unwrap();
        assert_eq!(out.map(f64::to_bits), values.map(f64::to_bits));
        let mut ints = [0i32; 1];
        r.i32s(&mut ints).unwrap();
        assert_eq!(ints, [-7]);
        assert_eq!(r.remaining(), 0);
        // One byte short: refused whole, nothing consumed.
        let mut r = Reader::new(&buf[..31]);
        let mut out = [0.0f64; 4];
        assert!(matches!(
            r.f64s(&mut out),
            Err(DecodeError::Truncated { needed: 32, .. })
        ));
        assert_eq!(r.offset(), 0);
    }
}
