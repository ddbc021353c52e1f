//! A small, fast, seedable pseudo-random generator: PCG32 (O'Neill 2014,
//! "PCG: A Family of Simple Fast Space-Efficient Statistically Good
//! Algorithms for Random Number Generation", variant XSH-RR 64/32).
//!
//! Renderers need reproducible images that do not depend on how work is
//! scheduled over threads. [`Pcg32::for_sample`] therefore derives a
//! generator for every `(seed, pixel, sample_index)` triple by hashing the
//! triple (a splitmix64 / murmur3-style finaliser), instead of handing out
//! numbers from a shared generator in whatever order threads ask.

use glam::{Vec2, Vec3};

/// PCG32 multiplier (Knuth's MMIX LCG constant, as in O'Neill's reference).
const PCG_MULT: u64 = 0x5851_f42d_4c95_7f2d;
/// Default stream of the reference implementation.
const PCG_DEFAULT_STREAM: u64 = 0xda3e_39cb_94b9_5bdb;

/// 2^-24: maps the top 24 bits of a `u32` onto `[0, 1)` exactly in `f32`.
const F32_FROM_24_BITS: f32 = 1.0 / (1u32 << 24) as f32;
/// 2^-53: maps 53 bits onto `[0, 1)` exactly in `f64`.
const F64_FROM_53_BITS: f64 = 1.0 / (1u64 << 53) as f64;

/// The splitmix64 finaliser (Steele, Lea & Flood 2014; constants from
/// Stafford's "Mix13"): a bijective 64-bit avalanche hash. Changing any
/// input bit flips each output bit with probability about 1/2.
///
/// ```
/// use lumis_sampling::rng::mix64;
/// assert_ne!(mix64(1), mix64(2));
/// assert_eq!(mix64(0), 0); // a bijection fixing zero; callers add offsets
/// ```
#[inline]
#[must_use]
pub const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Maps a uniform `u32` onto `[0, 1)`: its top 24 bits times 2^-24. Every
/// result is an exact `f32`, so the largest is `1 − 2^-24 < 1` (multiplying
/// all 32 bits by 2^-32 would round values near `u32::MAX` up to 1.0).
///
/// ```
/// use lumis_sampling::rng::u32_to_unit_f32;
/// assert!(u32_to_unit_f32(u32::MAX) < 1.0);
/// assert_eq!(u32_to_unit_f32(0), 0.0);
/// ```
#[inline]
#[must_use]
pub fn u32_to_unit_f32(x: u32) -> f32 {
    (x >> 8) as f32 * F32_FROM_24_BITS
}

/// PCG32 generator: 64-bit LCG state, 32-bit output via a xorshift and a
/// random rotation (XSH-RR). Period 2^64 per stream, 2^63 streams.
///
/// Each draw is uniform over `u32`; [`next_f32`](Self::next_f32) is uniform
/// over the 2^24 values `k·2^-24`, `k = 0..2^24`, i.e. density 1 on `[0, 1)`.
///
/// ```
/// use lumis_sampling::rng::Pcg32;
/// let mut a = Pcg32::new(42, 54);
/// let mut b = Pcg32::new(42, 54);
/// assert_eq!(a.next_u32(), b.next_u32()); // deterministic
/// let x = a.next_f32();
/// assert!((0.0..1.0).contains(&x));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Pcg32 {
    state: u64,
    /// Stream selector; always odd.
    inc: u64,
}

impl Default for Pcg32 {
    /// The reference implementation's `PCG32_INITIALIZER` state and stream.
    fn default() -> Self {
        Self {
            state: 0x853c_49e6_748f_ea9b,
            inc: PCG_DEFAULT_STREAM,
        }
    }
}

impl Pcg32 {
    /// Seeds a generator as O'Neill's `pcg32_srandom_r(seed, stream)`:
    /// `stream` selects one of 2^63 independent sequences (its top bit is
    /// discarded), `seed` the starting point within it.
    #[inline]
    #[must_use]
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = Self {
            state: 0,
            inc: (stream << 1) | 1,
        };
        rng.step();
        rng.state = rng.state.wrapping_add(seed);
        rng.step();
        rng
    }

    /// A generator for one sample of one pixel, independent of any other
    /// `(seed, pixel, sample_index)` triple and of thread scheduling.
    ///
    /// The triple is hashed with chained [`mix64`] finalisers (each input is
    /// offset by a distinct odd constant before mixing so that zeros and
    /// permutations of the triple do not collide); one hash picks the
    /// starting state, a second, differently salted one picks the stream.
    ///
    /// ```
    /// use lumis_sampling::rng::Pcg32;
    /// let mut a = Pcg32::for_sample(1, 10, 0);
    /// let mut b = Pcg32::for_sample(1, 10, 1);
    /// assert_ne!(a.next_u32(), b.next_u32());
    /// assert_eq!(Pcg32::for_sample(1, 10, 0), Pcg32::for_sample(1, 10, 0));
    /// ```
    #[inline]
    #[must_use]
    pub fn for_sample(seed: u64, pixel: u64, sample_index: u64) -> Self {
        const K0: u64 = 0x9e37_79b9_7f4a_7c15; // 2^64 / golden ratio
        const K1: u64 = 0xc2b2_ae3d_27d4_eb4f;
        const K2: u64 = 0x1656_67b1_9e37_79f9;
        let h = mix64(seed.wrapping_add(K0));
        let h = mix64(h ^ pixel.wrapping_add(K1));
        let h = mix64(h ^ sample_index.wrapping_add(K2));
        let stream = mix64(h ^ K0);
        Self::new(h, stream)
    }

    #[inline]
    fn step(&mut self) {
        self.state = self.state.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
    }

    /// Next uniform `u32` (all 2^32 values equally likely).
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.step();
        // XSH-RR output permutation.
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Next uniform `u64`, from two consecutive [`next_u32`](Self::next_u32).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let hi = u64::from(self.next_u32());
        let lo = u64::from(self.next_u32());
        (hi << 32) | lo
    }

    /// Next uniform `f32` in `[0, 1)`, strictly below 1: the top 24 bits
    /// times 2^-24 (every value is exactly representable, so no rounding can
    /// reach 1.0). Density 1 on `[0, 1)`.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        u32_to_unit_f32(self.next_u32())
    }

    /// Next uniform `f64` in `[0, 1)`: 53 random bits times 2^-53.
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * F64_FROM_53_BITS
    }

    /// Two independent [`next_f32`](Self::next_f32) values: a uniform point
    /// in `[0, 1)²` (density 1).
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        let x = self.next_f32();
        let y = self.next_f32();
        Vec2::new(x, y)
    }

    /// Three independent [`next_f32`](Self::next_f32) values, x first: a
    /// uniform point in `[0, 1)³` (density 1).
    #[inline]
    pub fn next_3d(&mut self) -> Vec3 {
        let x = self.next_f32();
        let y = self.next_f32();
        let z = self.next_f32();
        Vec3::new(x, y, z)
    }

    /// Uniform integer in `[0, bound)` without modulo bias (Lemire 2019,
    /// "Fast Random Integer Generation in an Interval"). Returns 0 when
    /// `bound == 0`.
    #[inline]
    pub fn next_bounded(&mut self, bound: u32) -> u32 {
        if bound == 0 {
            return 0;
        }
        let mut m = u64::from(self.next_u32()) * u64::from(bound);
        if (m as u32) < bound {
            let threshold = bound.wrapping_neg() % bound;
            while (m as u32) < threshold {
                m = u64::from(self.next_u32()) * u64::from(bound);
            }
        }
        (m >> 32) as u32
    }

    /// Skips `delta` draws in O(log delta) (Brown 1994, "Random Number
    /// Generation with Arbitrary Strides"), so a generator can jump to a
    /// sample dimension without drawing the ones before it.
    ///
    /// ```
    /// use lumis_sampling::rng::Pcg32;
    /// let mut a = Pcg32::new(3, 4);
    /// let mut b = a;
    /// for _ in 0..10 { a.next_u32(); }
    /// b.advance(10);
    /// assert_eq!(a, b);
    /// ```
    pub fn advance(&mut self, mut delta: u64) {
        let (mut cur_mult, mut cur_plus) = (PCG_MULT, self.inc);
        let (mut acc_mult, mut acc_plus) = (1u64, 0u64);
        while delta > 0 {
            if delta & 1 == 1 {
                acc_mult = acc_mult.wrapping_mul(cur_mult);
                acc_plus = acc_plus.wrapping_mul(cur_mult).wrapping_add(cur_plus);
            }
            cur_plus = cur_mult.wrapping_add(1).wrapping_mul(cur_plus);
            cur_mult = cur_mult.wrapping_mul(cur_mult);
            delta >>= 1;
        }
        self.state = acc_mult.wrapping_mul(self.state).wrapping_add(acc_plus);
    }
}
