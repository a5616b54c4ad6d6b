//! Random valid values of generated types, for property and reference tests. Not part of the
//! message API.

/// Implemented by every generated type: a random value whose length members match its arrays.
pub trait Sample {
    fn sample(g: &mut Sampler) -> Self;
}

/// A seeded stream of values biased towards edge cases (extremes, zero, negative numbers,
/// subnormals, multi-byte UTF-8). Array lengths come from a per-value budget, so recursive
/// types stay finite.
#[derive(Debug, Clone)]
pub struct Sampler {
    state: u64,
    budget: usize,
}

impl Sampler {
    /// Total elements all variable-length arrays of one sampled value may have.
    pub const LENGTH_BUDGET: usize = 24;

    pub fn new(seed: u64) -> Self {
        Self {
            state: seed ^ 0x9e37_79b9_7f4a_7c15,
            budget: Self::LENGTH_BUDGET,
        }
    }

    /// splitmix64
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    fn int(&mut self, min: i64, max: i64) -> i64 {
        match self.below(8) {
            0 => [0, -1, 1, min, max][self.below(5) as usize],
            1 => self.below(200) as i64 - 100,
            _ => {
                let bits = (max as u64).count_ones() + 1;
                let raw = self.next_u64();
                // sign-extend the low `bits` bits
                ((raw << (64 - bits)) as i64) >> (64 - bits)
            }
        }
    }

    pub fn i8(&mut self) -> i8 {
        self.int(i8::MIN as i64, i8::MAX as i64) as i8
    }
    pub fn i16(&mut self) -> i16 {
        self.int(i16::MIN as i64, i16::MAX as i64) as i16
    }
    pub fn i32(&mut self) -> i32 {
        self.int(i32::MIN as i64, i32::MAX as i64) as i32
    }
    pub fn i64(&mut self) -> i64 {
        self.int(i64::MIN, i64::MAX)
    }
    pub fn u8(&mut self) -> u8 {
        self.next_u64() as u8
    }
    pub fn boolean(&mut self) -> bool {
        self.next_u64() & 1 == 1
    }

    /// Finite doubles: simple decimals, specials and arbitrary bit patterns.
    pub fn f64(&mut self) -> f64 {
        match self.below(4) {
            0 => [
                0.0,
                -0.0,
                0.1,
                -1.5,
                1e-310,
                f64::MIN_POSITIVE,
                f64::MAX,
                f64::MIN,
            ][self.below(8) as usize],
            1 => (self.below(2_000_001) as f64 - 1e6) / 10f64.powi(self.below(7) as i32),
            _ => loop {
                let v = f64::from_bits(self.next_u64());
                if v.is_finite() {
                    break v;
                }
            },
        }
    }

    /// Finite floats, as for [`Self::f64`].
    pub fn f32(&mut self) -> f32 {
        match self.below(4) {
            0 => [
                0.0,
                -0.0,
                0.1,
                -1.5,
                1e-40,
                f32::MIN_POSITIVE,
                f32::MAX,
                f32::MIN,
            ][self.below(8) as usize],
            1 => (self.below(2_000_001) as f32 - 1e6) / 10f32.powi(self.below(7) as i32),
            _ => loop {
                let v = f32::from_bits(self.next_u64() as u32);
                if v.is_finite() {
                    break v;
                }
            },
        }
    }

    /// Up to 8 characters, never NUL: ASCII, Latin-1, CJK, emoji, quotes and backslashes.
    pub fn string(&mut self) -> String {
        const CHARS: &[char] = &[
            'a', 'Z', '0', ' ', '"', '\\', '/', '\n', '\t', 'é', 'ß', '日', '本', '😀', '\u{7f}',
            '\u{1}',
        ];
        let n = self.below(9) as usize;
        (0..n)
            .map(|_| CHARS[self.below(CHARS.len() as u64) as usize])
            .collect()
    }

    /// A variable array length: 0 to 3, drawn from the remaining budget.
    pub fn array_len(&mut self) -> usize {
        let n = (self.below(4) as usize).min(self.budget);
        self.budget -= n;
        n
    }
}
