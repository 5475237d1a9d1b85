//! Deterministic random numbers for the tests, examples and benchmarks: no dependency, and
//! the same sequence on every machine, so that errors, instruction counts and timings of
//! different runs are of the same samples. Included by `#[path]` where needed.

#![allow(dead_code)]

/// xorshift64 (shifts 13, 7, 17): the benchmarks' and the unit tests' noise.
pub struct Xorshift(pub u64);

impl Xorshift {
    fn step(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in [−1, 1).
    pub fn signed(&mut self) -> f64 {
        (self.step() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.step() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        box_muller(self.uniform(), self.uniform())
    }
}

/// xorshift64* (shifts 12, 25, 27, then a multiply): the statistical tests' noise.
pub struct XorshiftStar(pub u64);

impl XorshiftStar {
    /// A generator from any seed (zero included).
    pub fn new(seed: u64) -> Self {
        XorshiftStar(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        box_muller(self.uniform(), self.uniform())
    }
}

fn box_muller(u: f64, v: f64) -> f64 {
    (-2.0 * u.ln()).sqrt() * (core::f64::consts::TAU * v).cos()
}

/// splitmix64: the convergence tests' uniform numbers.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn new(seed: u64) -> Self {
        SplitMix(seed)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Three uniform in [−half, half).
    pub fn triple(&mut self, half: f64) -> [f64; 3] {
        [0; 3].map(|_| self.range(-half, half))
    }
}
