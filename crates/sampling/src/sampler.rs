//! Per-sample streams of uniform numbers for the path loop: independent
//! PCG32 numbers, or Owen-scrambled Sobol points (the default).
//!
//! A [`PixelSampler`] is a deterministic function of
//! `(kind, seed, pixel, sample_index)` and of the order of the draws, so an
//! image does not depend on how pixels are scheduled over threads; the sample
//! index is the pass number.
//!
//! # Dimension layout
//! Draws are grouped in fixed groups of four dimensions; a group is never
//! shared by two consumers' 2D pairs (a 2D pair never straddles two groups).
//!
//! | group | slots `[0, 1, 2, 3]` |
//! |---|---|
//! | 0: camera | pixel jitter 2D, 2 spare |
//! | per vertex, A: light | light selection 2D, light point 2D |
//! | per vertex, B: BSDF | BSDF lobe 1D, BSDF direction 2D, roulette 1D |
//!
//! The path loop takes a group with [`PixelSampler::next_4d`], which first
//! skips what is left of the current group (the camera's spare slots).
//! [`next_1d`](PixelSampler::next_1d) and [`next_2d`](PixelSampler::next_2d)
//! read the current group slot by slot (`next_2d` on the last slot skips it).
//! New consumers take their numbers from these slots; a truly new number goes
//! in a third group C at the end of the vertex.
//!
//! # Sobol
//! Every group is the first four dimensions of the Sobol sequence (Joe–Kuo
//! direction numbers), Owen-scrambled and index-shuffled by Burley's
//! hash-based method (Burley 2020, "Practical Hash-based Owen Scrambling",
//! JCGT 9(4); the `sobol_burley` crate), with a seed hashed from
//! `(seed, pixel, group)`: Burley's *padding*, as in Cycles. Within a group the
//! four numbers are jointly stratified; different groups and different pixels
//! are independent randomisations. Dimensions 0 and 1 form a (0,2)-sequence,
//! so the first 2^k samples of a pixel fall exactly one in each elementary
//! interval of area 2^-k; the slots are mapped onto Sobol dimensions so that
//! the pair that matters most in each group gets them:
//!
//! | group | slot → Sobol dimension |
//! |---|---|
//! | camera | jitter → (0, 1), spare → 2, 3 |
//! | A | selection → (2, 3), light point → (0, 1) |
//! | B | lobe → 2, direction → (0, 1), roulette → 3 |
//!
//! Every 1D projection is a (0,1)-sequence. The pair (2, 3) has t-value ≤ 2
//! for the first 2^16 points (intervals of area 2^(2−k) hold exactly 4 points).
//! Owen scrambling makes every point uniform on [0,1)^4, so any prefix — any
//! spp, power of two or not — gives an unbiased estimate.
//!
//! `sobol_burley` supports 2^16 samples per sequence: sample index `i` uses
//! point `i mod 2^16` of a sequence whose scramble seed also hashes
//! `i / 2^16` (each block of 2^16 passes is a fresh randomisation). Groups
//! past [`SOBOL_GROUPS`] (a path of more than 127 vertices) fall back to
//! hashed independent numbers.
//!
//! # Independent
//! One [`Pcg32::for_sample`] stream per `(seed, pixel, sample_index)`, drawn
//! in order; skipping the rest of a group draws nothing, so the camera's
//! two spare slots cost no numbers and the stream is exactly the one lumis
//! drew before samplers existed (camera 2, then per vertex 4 + 4).

use std::fmt;
use std::str::FromStr;

use std::sync::OnceLock;

use glam::Vec2;
use sobol_burley::parts::{hash, owen_scramble_rev, u32_to_f32_norm};

use crate::rng::{Pcg32, mix64};

/// Groups of four dimensions served from the Sobol sequence; later groups
/// are hashed independent numbers (the crate's 1024 dimensions / 4).
pub const SOBOL_GROUPS: u32 = sobol_burley::NUM_DIMENSION_SETS_4D;

/// Number of samples in one scrambled Sobol sequence (`sobol_burley`'s limit).
const SOBOL_LEN: u64 = 1 << 16;

/// The unscrambled first four Sobol dimensions as two byte tables: the
/// points are linear over GF(2) in the index bits, so the point of a
/// (bit-reversed, 16-bit) index is `HIGH[top byte] ^ LOW[next byte]`.
struct SobolBytes {
    high: [[u32; 4]; 256],
    low: [[u32; 4]; 256],
}

/// 8 KiB, built once from `sobol_burley`'s own direction numbers.
fn sobol_bytes() -> &'static SobolBytes {
    static TABLE: OnceLock<Box<SobolBytes>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = Box::new(SobolBytes {
            high: [[0; 4]; 256],
            low: [[0; 4]; 256],
        });
        for b in 0..256u32 {
            t.high[b as usize] = sobol_burley::parts::sobol_int4_rev(b << 24, 0).into();
            t.low[b as usize] = sobol_burley::parts::sobol_int4_rev(b << 16, 0).into();
        }
        t
    })
}

/// `sobol_burley::sample_4d(index, 0, seed)`, bit for bit, in about half its
/// time (`cargo bench -p lumis-sampling --bench sampler`: 29 ns against 51
/// per group, each seed waiting on the last result). The steps are the
/// crate's, from its `parts` module: Owen-shuffle the index, take the Sobol
/// point, Owen-scramble each lane with its own hashed seed (Burley 2020,
/// §3–4). Two things differ:
/// - the unscrambled point comes from two byte tables instead of one XOR
///   per set index bit (that loop was about half of the sampler's time in a
///   profile of the path loop);
/// - the four lanes are scrambled as four scalar chains: without SSE4.1 the
///   crate's vector multiplies are emulated in several instructions each,
///   and the scalar lanes ran 25 % faster than the crate's vector code fed
///   from the same tables.
///
/// The constants are the crate's; `sobol_4d_first_set_matches_the_crate`
/// checks all 2^16 indices.
#[inline]
pub fn sobol_4d_first_set(index: u32, seed: u32) -> [f32; 4] {
    debug_assert!(index < (1 << 16));
    let t = sobol_bytes();
    let rev = owen_scramble_rev(index.reverse_bits(), hash(seed ^ 0x79c6_8e4a));
    let (hi, lo) = (
        &t.high[(rev >> 24) as usize],
        &t.low[((rev >> 16) & 0xff) as usize],
    );
    let seed = seed.wrapping_mul(0x9c8f_2d3b);
    let lanes = [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8];
    std::array::from_fn(|i| {
        let scrambled = owen_scramble_rev(hi[i] ^ lo[i], hash(seed ^ lanes[i]));
        u32_to_f32_norm(scrambled.reverse_bits())
    })
}

/// [`sobol_4d_first_set`] of one index under four seeds (four groups of one
/// sample), bit for bit.
///
/// On x86-64 CPUs with AVX2 (detected at run time) the four index shuffles
/// run in the four lanes of one vector and the sixteen output lanes in two
/// (24 scalar multiplies a group become 6 vector ones for all four, and
/// `reverse_bits`, a dozen instructions a lane without a bit-reverse
/// instruction, three byte shuffles a vector): about 55 instructions a
/// group, against about 110 two at a time with scalar shuffles and seeds.
/// (The pixel sampler's window also has a GFNI form, about 31 instructions
/// a group with its seeds.) Elsewhere it is four calls of
/// [`sobol_4d_first_set`]. `sobol_4d_first_set_quad_is_four_first_sets`
/// checks it against them.
#[inline]
pub fn sobol_4d_first_set_quad(index: u32, seeds: [u32; 4]) -> [[f32; 4]; 4] {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2.
        return unsafe { sobol_4d_first_set_quad_avx2(index, seeds) };
    }
    seeds.map(|seed| sobol_4d_first_set(index, seed))
}

/// [`sobol_4d_first_set_quad`] in AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sobol_4d_first_set_quad_avx2(index: u32, seeds: [u32; 4]) -> [[f32; 4]; 4] {
    use std::arch::x86_64::_mm_loadu_si128;
    // SAFETY: `seeds` holds four u32.
    let (f01, f23) =
        sobol_quad_lanes_avx2(index, unsafe { _mm_loadu_si128(seeds.as_ptr().cast()) });
    let mut out = [[0.0f32; 4]; 4];
    // SAFETY: `out` holds 16 floats.
    unsafe {
        use std::arch::x86_64::_mm256_storeu_ps;
        _mm256_storeu_ps(out.as_mut_ptr().cast(), f01);
        _mm256_storeu_ps(out.as_mut_ptr().add(2).cast(), f23);
    }
    out
}

/// The four groups of [`sobol_4d_first_set_quad`] (its four seeds in the
/// lanes of `s`) in two vectors: groups 0 and 1, then 2 and 3, four lanes
/// each in dimension order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn sobol_quad_lanes_avx2(
    index: u32,
    s: std::arch::x86_64::__m128i,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let p = sobol_quad_points(index, s);
    let (seeds01, seeds23) = lane_seeds(s);
    (
        scramble_lanes_avx2(_mm256_set_m128i(p[1], p[0]), seeds01),
        scramble_lanes_avx2(_mm256_set_m128i(p[3], p[2]), seeds23),
    )
}

/// The lane seeds seed · 0x9c8f2d3b of the four groups' seeds `s`, each
/// over its group's four lanes: groups 0 and 1, then 2 and 3.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn lane_seeds(
    s: std::arch::x86_64::__m128i,
) -> (std::arch::x86_64::__m256i, std::arch::x86_64::__m256i) {
    use std::arch::x86_64::*;
    let sm = _mm256_castsi128_si256(_mm_mullo_epi32(s, _mm_set1_epi32(0x9c8f_2d3b_u32 as i32)));
    let spread =
        |a: i32, b: i32| _mm256_permutevar8x32_epi32(sm, _mm256_setr_epi32(a, a, a, a, b, b, b, b));
    (spread(0, 1), spread(2, 3))
}

/// The unscrambled Sobol points of the four groups of
/// [`sobol_4d_first_set_quad`] (its four seeds in the lanes of `s`): the
/// four index shuffles, owen_scramble_rev(index_rev, hash(seed ^
/// 0x79c68e4a)) lane by lane as in the scalar form, then each group's
/// point from the two byte tables.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn sobol_quad_points(index: u32, s: std::arch::x86_64::__m128i) -> [std::arch::x86_64::__m128i; 4] {
    use std::arch::x86_64::*;
    let t = sobol_bytes();
    let n = shuffled_indices(index, s);
    // SAFETY (loads, stores): `rev` holds what is written; each table row
    // is 16 bytes.
    let mut rev = [0u32; 4];
    unsafe { _mm_storeu_si128(rev.as_mut_ptr().cast(), n) };
    let point = |rev: u32| unsafe {
        _mm_xor_si128(
            _mm_loadu_si128(t.high[(rev >> 24) as usize].as_ptr().cast()),
            _mm_loadu_si128(t.low[((rev >> 16) & 0xff) as usize].as_ptr().cast()),
        )
    };
    rev.map(point)
}

/// The four groups' shuffled, bit-reversed indices of
/// [`sobol_quad_points`]: owen_scramble_rev(index_rev, hash(seed ^
/// 0x79c68e4a)) in the lanes of the seeds `s`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn shuffled_indices(index: u32, s: std::arch::x86_64::__m128i) -> std::arch::x86_64::__m128i {
    use std::arch::x86_64::*;
    debug_assert!(index < (1 << 16));
    let c = |x: u32| _mm_set1_epi32(x as i32);
    let mul = |a: __m128i, k: u32| _mm_mullo_epi32(a, c(k));
    let xor = _mm_xor_si128;
    let mut h = xor(s, c(0x79c6_8e4a ^ 0xe6fe_3beb));
    h = xor(h, _mm_srli_epi32::<16>(h));
    h = mul(h, 0x7feb_352d);
    h = xor(h, _mm_srli_epi32::<15>(h));
    h = mul(h, 0x846c_a68b);
    h = xor(h, _mm_srli_epi32::<16>(h));
    let index_rev = c(index.reverse_bits());
    let mut n = xor(index_rev, mul(index_rev, 0x3d20_adea));
    n = _mm_add_epi32(n, h);
    n = _mm_mullo_epi32(n, _mm_or_si128(_mm_srli_epi32::<16>(h), c(1)));
    n = xor(n, mul(n, 0x0552_6c56));
    xor(n, mul(n, 0x53a2_2864))
}

/// [`SobolBytes`] as the bit matrices of GFNI's `gf2p8affineqb`, which
/// multiplies every byte of a vector by the 8 × 8 matrix over GF(2) of its
/// 64-bit lane. The tables are linear in the index bits (`HIGH[b]` is the
/// XOR of `HIGH[1 << i]` over the bits `i` of `b`), so byte `k` of
/// dimension `d` of a point is `H(d, k)·(top byte) ^ L(d, k)·(next byte)`.
/// Row `r`, lane `q` holds the matrix of combination `c = 8·(r % 2) + q`,
/// `d = c / 4`, `k = c % 4`, of `HIGH` (rows 0, 1) or `LOW` (rows 2, 3);
/// a matrix's byte `7 − b` holds output bit `b`'s row (`gf2p8affineqb`'s
/// order: bit `i` of that byte multiplies input bit `i`).
#[cfg(target_arch = "x86_64")]
#[repr(C, align(64))]
struct SobolMatrices([[u64; 8]; 4]);

/// 256 bytes, derived once from [`sobol_bytes`].
#[cfg(target_arch = "x86_64")]
fn sobol_matrices() -> &'static SobolMatrices {
    static MATRICES: OnceLock<SobolMatrices> = OnceLock::new();
    MATRICES.get_or_init(|| {
        let t = sobol_bytes();
        let mut m = [[0u64; 8]; 4];
        for (part, table) in [&t.high, &t.low].into_iter().enumerate() {
            for c in 0..16 {
                let (d, k) = (c / 4, c % 4);
                let mut matrix = 0u64;
                for out_bit in 0..8 {
                    let mut row = 0u64;
                    for in_bit in 0..8 {
                        let byte = table[1 << in_bit][d] >> (8 * k);
                        row |= u64::from((byte >> out_bit) & 1) << in_bit;
                    }
                    matrix |= row << (8 * (7 - out_bit));
                }
                m[2 * part + c / 8][c % 8] = matrix;
            }
        }
        SobolMatrices(m)
    })
}

/// For `_mm512_permutexvar_epi8`: every 64-bit lane takes the top bytes of
/// the four shuffled indices, then their second bytes.
#[cfg(target_arch = "x86_64")]
const INDEX_BYTES: [u8; 64] = {
    let mut t = [0u8; 64];
    let mut j = 0;
    while j < 64 {
        let q = j % 8;
        t[j] = if q < 4 {
            4 * q as u8 + 3
        } else {
            4 * (q as u8 - 4) + 2
        };
        j += 1;
    }
    t
};

/// For `_mm512_permutex2var_epi8`: byte `16·g + 4·d + k` of the points (group
/// `g`, dimension `d`, byte `k`) is byte `g` of lane `4·(d % 2) + k` of the
/// products of dimensions 0 and 1 (`d < 2`) or 2 and 3.
#[cfg(target_arch = "x86_64")]
const POINT_BYTES: [u8; 64] = {
    let mut t = [0u8; 64];
    let mut j = 0;
    while j < 64 {
        let (g, d, k) = (j / 16, (j / 4) % 4, j % 4);
        t[j] = (8 * (4 * (d % 2) + k) + g + if d >= 2 { 64 } else { 0 }) as u8;
        j += 1;
    }
    t
};

/// [`sobol_quad_points`] by GFNI, bit for bit: the four groups' points
/// (group `g` in 128-bit lane `g`) as bit-matrix products of the indices'
/// bytes ([`SobolMatrices`]) instead of eight table reads. One byte
/// permutation spreads the indices' bytes, four `gf2p8affineqb` multiply
/// them, two shifts and XORs add the two bytes' parts, and one two-source
/// byte permutation puts the points in place: 9 instructions on registers
/// against about 40 (scalar extracts, shifts, loads and inserts), and no
/// memory on the chain to the point.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi,gfni")]
#[inline]
fn sobol_quad_points_gfni(index: u32, s: std::arch::x86_64::__m128i) -> std::arch::x86_64::__m512i {
    use std::arch::x86_64::*;
    let m = sobol_matrices();
    let n = shuffled_indices(index, s);
    // SAFETY: the constants are 64 bytes each, the matrices' rows too.
    unsafe {
        let load = |p: *const u8| _mm512_loadu_si512(p.cast());
        let x = _mm512_permutexvar_epi8(load(INDEX_BYTES.as_ptr()), _mm512_castsi128_si512(n));
        let product =
            |row: &[u64; 8]| _mm512_gf2p8affine_epi64_epi8::<0>(x, load(row.as_ptr().cast()));
        // Bytes 0..4 of each lane: the top bytes' part, plus the second
        // bytes' part shifted down from bytes 4..8.
        let d01 = _mm512_xor_si512(product(&m.0[0]), _mm512_srli_epi64::<32>(product(&m.0[2])));
        let d23 = _mm512_xor_si512(product(&m.0[1]), _mm512_srli_epi64::<32>(product(&m.0[3])));
        _mm512_permutex2var_epi8(d01, load(POINT_BYTES.as_ptr()), d23)
    }
}

/// [`sobol_quad_lanes_avx2`] with the points of [`sobol_quad_points_gfni`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi,gfni,avx2")]
#[inline]
fn sobol_quad_lanes_gfni(
    index: u32,
    s: std::arch::x86_64::__m128i,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let p = sobol_quad_points_gfni(index, s);
    let (p01, p23) = (_mm512_castsi512_si256(p), _mm512_extracti64x4_epi64::<1>(p));
    let (seeds01, seeds23) = lane_seeds(s);
    (
        scramble_lanes_gfni(p01, seeds01),
        scramble_lanes_gfni(p23, seeds23),
    )
}

/// The bits of 0..16 reversed in four bits (a byte shuffle's lookup table).
#[cfg(target_arch = "x86_64")]
const REV_NIBBLE: [u8; 16] = [
    0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xf,
];

/// The byte shuffle that reverses the bytes of each 32-bit lane.
#[cfg(target_arch = "x86_64")]
const BYTES_REVERSED: [u8; 16] = [3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12];

/// The per-lane end of [`sobol_4d_first_set`] on eight lanes (two groups):
/// Owen-scramble each unscrambled point `points` with hash(lane seed ^ the
/// crate's lane constant), `seeds` holding seed · 0x9c8f2d3b per lane, then
/// reverse the bits and map to [0, 1) (`sobol_burley::parts`' `hash`,
/// `owen_scramble_rev`, `reverse_bits`, `u32_to_f32_norm`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn scramble_lanes_avx2(
    points: std::arch::x86_64::__m256i,
    seeds: std::arch::x86_64::__m256i,
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let n = owen_scramble_lanes_avx2(points, seeds);
    // reverse_bits: each byte's bits by nibble lookups, then the bytes of
    // each lane in reverse order. `_mm256_shuffle_epi8` looks bytes up in
    // each 128-bit half, so each table fills both halves.
    let rev_nibble_low = both_halves(REV_NIBBLE);
    let rev_nibble_high = both_halves(REV_NIBBLE.map(|r| r << 4));
    let nibble = _mm256_set1_epi8(0x0f);
    let low = _mm256_and_si256(n, nibble);
    let high = _mm256_and_si256(_mm256_srli_epi16::<4>(n), nibble);
    let bytes = _mm256_or_si256(
        _mm256_shuffle_epi8(rev_nibble_high, low),
        _mm256_shuffle_epi8(rev_nibble_low, high),
    );
    unit_floats_avx2(_mm256_shuffle_epi8(bytes, both_halves(BYTES_REVERSED)))
}

/// [`scramble_lanes_avx2`] with each byte's bits reversed by one GFNI
/// bit-matrix product (the matrix that sends bit `i` to bit `7 − i`)
/// instead of two nibble lookups.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,gfni")]
#[inline]
fn scramble_lanes_gfni(
    points: std::arch::x86_64::__m256i,
    seeds: std::arch::x86_64::__m256i,
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    const REVERSE_BITS_OF_BYTES: u64 = 0x8040_2010_0804_0201;
    let n = owen_scramble_lanes_avx2(points, seeds);
    let bytes =
        _mm256_gf2p8affine_epi64_epi8::<0>(n, _mm256_set1_epi64x(REVERSE_BITS_OF_BYTES as i64));
    unit_floats_avx2(_mm256_shuffle_epi8(bytes, both_halves(BYTES_REVERSED)))
}

/// A 16-byte table in both 128-bit halves (`_mm256_shuffle_epi8` looks bytes
/// up in each half).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn both_halves(t: [u8; 16]) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    // SAFETY: `t` holds the 16 bytes read.
    _mm256_broadcastsi128_si256(unsafe { _mm_loadu_si128(t.as_ptr().cast()) })
}

/// `u32_to_f32_norm` of eight lanes: the top 23 bits as a float in [1, 2),
/// minus one.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn unit_floats_avx2(bits: std::arch::x86_64::__m256i) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    _mm256_sub_ps(
        _mm256_castsi256_ps(_mm256_or_si256(
            _mm256_srli_epi32::<9>(bits),
            _mm256_set1_epi32(0x3f80_0000),
        )),
        _mm256_set1_ps(1.0),
    )
}

/// The Owen scramble of [`scramble_lanes_avx2`] (before the bit reversal).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn owen_scramble_lanes_avx2(
    points: std::arch::x86_64::__m256i,
    seeds: std::arch::x86_64::__m256i,
) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let c = |x: u32| _mm256_set1_epi32(x as i32);
    let mul = |a: __m256i, k: u32| _mm256_mullo_epi32(a, c(k));
    let xor = |a: __m256i, b: __m256i| _mm256_xor_si256(a, b);
    let lanes = [0x912f_69ba_u32, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8].map(|l| l as i32);
    let mut h = xor(
        seeds,
        _mm256_setr_epi32(
            lanes[0], lanes[1], lanes[2], lanes[3], lanes[0], lanes[1], lanes[2], lanes[3],
        ),
    );
    // hash
    h = xor(h, c(0xe6fe_3beb));
    h = xor(h, _mm256_srli_epi32::<16>(h));
    h = mul(h, 0x7feb_352d);
    h = xor(h, _mm256_srli_epi32::<15>(h));
    h = mul(h, 0x846c_a68b);
    h = xor(h, _mm256_srli_epi32::<16>(h));
    // owen_scramble_rev(points, h)
    let mut n = xor(points, mul(points, 0x3d20_adea));
    n = _mm256_add_epi32(n, h);
    n = _mm256_mullo_epi32(n, _mm256_or_si256(_mm256_srli_epi32::<16>(h), c(1)));
    n = xor(n, mul(n, 0x0552_6c56));
    xor(n, mul(n, 0x53a2_2864))
}

/// Which numbers a [`PixelSampler`] hands out.
///
/// ```
/// use lumis_sampling::sampler::SamplerKind;
/// let k: SamplerKind = "Independent".parse().unwrap();
/// assert_eq!(k.to_string(), "independent");
/// assert_eq!(SamplerKind::default(), SamplerKind::Sobol);
/// assert!("halton".parse::<SamplerKind>().is_err());
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// Independent PCG32 numbers (one stream per pixel and sample).
    Independent,
    /// Owen-scrambled Sobol points (Burley 2020), padded per 4D group.
    #[default]
    Sobol,
}

impl SamplerKind {
    /// Both kinds, in the order independent, sobol.
    pub const ALL: [SamplerKind; 2] = [SamplerKind::Independent, SamplerKind::Sobol];

    /// Lower-case name, as accepted by [`FromStr`] and printed by [`fmt::Display`].
    pub const fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Sobol => "sobol",
        }
    }
}

impl fmt::Display for SamplerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A sampler name that is not `independent` or `sobol`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseSamplerError(pub String);

impl fmt::Display for ParseSamplerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown sampler {:?} (expected \"sobol\" or \"independent\")",
            self.0
        )
    }
}

impl std::error::Error for ParseSamplerError {}

impl FromStr for SamplerKind {
    type Err = ParseSamplerError;

    /// Case-insensitive, surrounding white space ignored.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        SamplerKind::ALL
            .into_iter()
            .find(|k| t.eq_ignore_ascii_case(k.name()))
            .ok_or_else(|| ParseSamplerError(s.to_owned()))
    }
}

/// The uniform numbers of one sample of one pixel, in the documented layout
/// (module docs). Plain data (`Copy`), no allocation.
///
/// ```
/// use lumis_sampling::sampler::{PixelSampler, SamplerKind};
/// let mut s = PixelSampler::new(SamplerKind::Sobol, 0, 17, 3);
/// let jitter = s.next_2d();          // camera group
/// let [sel_x, sel_y, pt_x, pt_y] = s.next_4d(); // group A of the first vertex
/// assert!((0.0..1.0).contains(&jitter.x) && (0.0..1.0).contains(&pt_y));
/// # let _ = (sel_x, sel_y, pt_x);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelSampler {
    kind: SamplerKind,
    /// Sobol: point index within the current 2^16-sequence.
    index: u32,
    /// Sobol: hash of (seed, pixel, sample_index / 2^16), keys every scramble.
    key: u64,
    /// Next dimension (group = dim / 4, slot = dim % 4).
    dim: u32,
    /// Sobol: the current group's values in slot order (valid when dim % 4 != 0).
    group: [f32; 4],
    /// Sobol: the values of groups `ahead_first` .. `ahead_first + 4` in
    /// slot order, computed together before they are drawn, group g at
    /// `g − ahead_first` (`NO_GROUP`: none).
    ahead: [[f32; 4]; 4],
    ahead_first: u32,
    /// Independent: the stream. Sobol: unused.
    rng: Pcg32,
}

/// Which Sobol dimension (of the 4D set) each slot reads, per group kind.
const SLOTS_CAMERA: [usize; 4] = [0, 1, 2, 3];
const SLOTS_LIGHT: [usize; 4] = [2, 3, 0, 1];
const SLOTS_BSDF: [usize; 4] = [2, 0, 1, 3];

/// The in-lane indices that put groups `g` .. `g + 4`, each in dimension
/// order in its own 128-bit lane, in their slot orders
/// ([`PixelSampler::slots`]).
#[cfg(target_arch = "x86_64")]
const fn window_order(g: u32) -> [i32; 16] {
    let mut order = [0; 16];
    let mut i = 0;
    while i < 16 {
        order[i] = PixelSampler::slots(g + (i / 4) as u32)[i % 4] as i32;
        i += 1;
    }
    order
}

/// [`window_order`] of a window that starts at the camera group, at a light
/// group and at a BSDF group: past the camera the kinds alternate, so these
/// are all there are.
#[cfg(target_arch = "x86_64")]
const WINDOW_ORDER_FROM_CAMERA: [i32; 16] = window_order(0);
#[cfg(target_arch = "x86_64")]
const WINDOW_ORDER_FROM_LIGHT: [i32; 16] = window_order(1);
#[cfg(target_arch = "x86_64")]
const WINDOW_ORDER_FROM_BSDF: [i32; 16] = window_order(2);

/// [`window_order`]`(g)`, from the three there are.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn window_order_at(g: u32) -> &'static [i32; 16] {
    match g {
        0 => &WINDOW_ORDER_FROM_CAMERA,
        _ if g % 2 == 1 => &WINDOW_ORDER_FROM_LIGHT,
        _ => &WINDOW_ORDER_FROM_BSDF,
    }
}

/// Whether the CPU has what [`PixelSampler::compute_ahead_avx512`] uses
/// (AVX-512 F, DQ, BW, VL and VBMI, and GFNI).
#[cfg(target_arch = "x86_64")]
fn has_avx512_window() -> bool {
    std::is_x86_feature_detected!("avx512f")
        && std::is_x86_feature_detected!("avx512dq")
        && std::is_x86_feature_detected!("avx512bw")
        && std::is_x86_feature_detected!("avx512vl")
        && std::is_x86_feature_detected!("avx512vbmi")
        && std::is_x86_feature_detected!("gfni")
}

/// The form of the Sobol window a CPU runs.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
enum WindowIsa {
    /// Group by group (`PixelSampler::compute_ahead_portable`).
    Portable = 1,
    /// `PixelSampler::compute_ahead_avx2`.
    Avx2 = 2,
    /// `PixelSampler::compute_ahead_avx512` (with GFNI and VBMI).
    Avx512 = 3,
}

/// This CPU's [`WindowIsa`], detected at the first call and kept in one
/// byte. Asked at every window, the feature tests (six on an AVX-512 CPU:
/// `is_x86_feature_detected!` caches its answers, but each is a load and
/// two branches) and the call around them were about 35 instructions a
/// window.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn window_isa() -> WindowIsa {
    use std::sync::atomic::{AtomicU8, Ordering::Relaxed};
    /// 0 until detected, then a `WindowIsa`.
    static ISA: AtomicU8 = AtomicU8::new(0);
    #[cold]
    fn detect() -> WindowIsa {
        let isa = if has_avx512_window() {
            WindowIsa::Avx512
        } else if std::is_x86_feature_detected!("avx2") {
            WindowIsa::Avx2
        } else {
            WindowIsa::Portable
        };
        ISA.store(isa as u8, Relaxed);
        isa
    }
    match ISA.load(Relaxed) {
        3 => WindowIsa::Avx512,
        2 => WindowIsa::Avx2,
        1 => WindowIsa::Portable,
        _ => detect(),
    }
}

/// The odd constant by which a group's index is spread over 64 bits before
/// it is mixed into the sample's key (`PixelSampler::group_seed`).
const GROUP_KEY_STEP: u64 = 0xa076_1d64_78bd_642f;

/// `PixelSampler::ahead_first` when no groups are computed ahead.
const NO_GROUP: u32 = u32::MAX;

impl PixelSampler {
    /// The sampler of sample `sample_index` (the pass number) of `pixel`.
    #[inline]
    #[must_use]
    pub fn new(kind: SamplerKind, seed: u64, pixel: u64, sample_index: u64) -> Self {
        match kind {
            SamplerKind::Independent => Self {
                kind,
                index: 0,
                key: 0,
                dim: 0,
                group: [0.0; 4],
                ahead: [[0.0; 4]; 4],
                ahead_first: NO_GROUP,
                rng: Pcg32::for_sample(seed, pixel, sample_index),
            },
            SamplerKind::Sobol => {
                const K0: u64 = 0x2545_f491_4f6c_dd1d;
                const K1: u64 = 0x9e37_79b9_7f4a_7c15;
                const K2: u64 = 0xd6e8_feb8_6659_fd93;
                let h = mix64(seed ^ K0);
                let h = mix64(h ^ pixel.wrapping_add(K1));
                let key = mix64(h ^ (sample_index / SOBOL_LEN).wrapping_add(K2));
                Self {
                    kind,
                    index: (sample_index % SOBOL_LEN) as u32,
                    key,
                    dim: 0,
                    group: [0.0; 4],
                    ahead: [[0.0; 4]; 4],
                    ahead_first: NO_GROUP,
                    rng: Pcg32::default(),
                }
            }
        }
    }

    /// The sampler kind.
    #[inline]
    pub fn kind(&self) -> SamplerKind {
        self.kind
    }

    /// Makes sure the next two groups (a vertex's light and BSDF groups)
    /// are computed, for a caller about to do something long before it
    /// draws the second, such as a vertex's light sample: the groups'
    /// chains of dependent multiplies then run beside that work instead of
    /// stalling the draw. Groups come four at a time (the window `ahead`):
    /// the camera's four bring the first vertex's two and the second
    /// vertex's light group, and from then on one computation serves two
    /// vertices. The numbers drawn afterwards are the same with or without
    /// this call. Independent: nothing to do.
    #[inline]
    pub fn precompute_next_groups(&mut self) {
        if self.kind != SamplerKind::Sobol {
            return;
        }
        let g = self.dim.div_ceil(4);
        if self.ahead_slot(g).is_none() || self.ahead_slot(g + 1).is_none() {
            self.compute_ahead::<false>(g);
        }
    }

    /// Group `g`'s place in the window `ahead` (0 for `ahead_first`), if
    /// it is there.
    #[inline(always)]
    fn ahead_slot(&self, g: u32) -> Option<u32> {
        if self.ahead_first == NO_GROUP {
            return None;
        }
        let k = g.wrapping_sub(self.ahead_first);
        (k < 4).then_some(k)
    }

    /// Sets `self.group` to Sobol group `g` (slot order), from `ahead` when
    /// it is there.
    ///
    /// A group is one long chain of dependent multiplies (about 23 ns), and
    /// four independent chains run side by side in little more than the
    /// time of one: so a group not computed yet comes with the next three
    /// (see `precompute_next_groups`). What a path does not use (groups past
    /// its last vertex, a delta vertex's light group) costs instructions but
    /// no waiting.
    #[inline(always)]
    fn fill_group(&mut self, g: u32) {
        match self.ahead_slot(g) {
            Some(k) => self.group = self.ahead[k as usize],
            None => self.compute_ahead::<true>(g),
        }
    }

    /// Computes groups `g` .. `g + 4` into `ahead`, and with `FILL` group
    /// `g` into `group` too: in AVX-512 or AVX2 where the CPU has them
    /// (detected at run time; the forms give the same bits, as the tests
    /// check), else group by group.
    ///
    /// `FILL` stores `group` from the vector register itself. Copied back
    /// from `ahead` instead, the 16-byte read of a 64-byte store was not
    /// forwarded and waited for the store to reach the cache: the camera
    /// ray, which waits on the first group, lost about 0.4 % of the render
    /// time under the huge lamp.
    #[inline]
    fn compute_ahead<const FILL: bool>(&mut self, g: u32) {
        self.ahead_first = g;
        #[cfg(target_arch = "x86_64")]
        if g + 3 < SOBOL_GROUPS {
            match window_isa() {
                WindowIsa::Avx512 => {
                    // SAFETY: the CPU has the AVX-512 subsets and GFNI the
                    // window uses.
                    unsafe { self.compute_ahead_avx512::<FILL>(g) };
                    return;
                }
                WindowIsa::Avx2 => {
                    // SAFETY: the CPU has AVX2.
                    unsafe { self.compute_ahead_avx2::<FILL>(g) };
                    return;
                }
                WindowIsa::Portable => {}
            }
        }
        self.compute_ahead_portable::<FILL>(g);
    }

    /// [`PixelSampler::compute_ahead`] group by group (no vector form, or
    /// the window reaches past the sequence). Kept out of line so that the
    /// vector forms' dispatch needs no stack frame.
    #[inline(never)]
    fn compute_ahead_portable<const FILL: bool>(&mut self, g: u32) {
        self.ahead = std::array::from_fn(|k| self.sobol_group(g + k as u32));
        if FILL {
            self.group = self.ahead[0];
        }
    }

    /// [`PixelSampler::compute_ahead_avx2`] in AVX-512 with GFNI and VBMI,
    /// bit for bit: the group seeds' 64-bit products are single multiplies
    /// (AVX512DQ); the points are bit-matrix products instead of table
    /// reads ([`sobol_quad_points_gfni`]) and each byte's bits are reversed
    /// by one more ([`scramble_lanes_gfni`]); the two vectors of groups go
    /// into one 16-lane vector, put in slot order by one permutation and
    /// stored at once (the compiler then runs the scramble in 512-bit lanes
    /// too). About 125 instructions against the AVX2 form's 223 (174 with
    /// the table reads, session 21 of wave 3), and no memory on the chain.
    /// CPUs with AVX-512 but without GFNI or VBMI (before Ice Lake and Zen
    /// 4) take the AVX2 form.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512vl,avx512vbmi,gfni")]
    unsafe fn compute_ahead_avx512<const FILL: bool>(&mut self, g: u32) {
        use std::arch::x86_64::*;
        // SAFETY: the CPU has AVX2 (implied by AVX-512F); `order` holds 16
        // i32, `ahead` 16 floats.
        unsafe {
            let (f01, f23) = self.window_groups(
                g,
                |a, k| _mm256_mullo_epi64(a, _mm256_set1_epi64x(k as i64)),
                |index, seeds| sobol_quad_lanes_gfni(index, seeds),
            );
            let f = _mm512_insertf32x8::<1>(_mm512_castps256_ps512(f01), f23);
            let order = _mm512_loadu_si512(window_order_at(g).as_ptr().cast());
            let window = _mm512_permutevar_ps(f, order);
            _mm512_storeu_ps(self.ahead.as_mut_ptr().cast::<f32>(), window);
            if FILL {
                _mm_storeu_ps(self.group.as_mut_ptr(), _mm512_castps512_ps128(window));
            }
        }
    }

    /// [`PixelSampler::compute_ahead`]'s Sobol groups in AVX2, which
    /// multiplies 32 × 32 → 64 bits: a group seed's 64-bit product is
    /// lo·lo + ((hi·lo + lo·hi) << 32), exact modulo 2^64. Each pair of
    /// groups is put in slot order by one lane permutation and stored
    /// straight into `ahead`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn compute_ahead_avx2<const FILL: bool>(&mut self, g: u32) {
        use std::arch::x86_64::*;
        let mul64 = |a: __m256i, k: u64| {
            let b = _mm256_set1_epi64x(k as i64);
            let cross = _mm256_add_epi64(
                _mm256_mul_epu32(_mm256_srli_epi64::<32>(a), b),
                _mm256_mul_epu32(a, _mm256_srli_epi64::<32>(b)),
            );
            _mm256_add_epi64(_mm256_mul_epu32(a, b), _mm256_slli_epi64::<32>(cross))
        };
        // SAFETY: the CPU has AVX2; `order` holds 16 i32, `ahead` 16 floats.
        unsafe {
            let (f01, f23) =
                self.window_groups(g, mul64, |index, seeds| sobol_quad_lanes_avx2(index, seeds));
            let order = window_order_at(g);
            let (first, second) = (
                _mm256_loadu_si256(order.as_ptr().cast()),
                _mm256_loadu_si256(order.as_ptr().add(8).cast()),
            );
            let out = self.ahead.as_mut_ptr().cast::<f32>();
            let window01 = _mm256_permutevar_ps(f01, first);
            _mm256_storeu_ps(out, window01);
            _mm256_storeu_ps(out.add(8), _mm256_permutevar_ps(f23, second));
            if FILL {
                _mm_storeu_ps(self.group.as_mut_ptr(), _mm256_castps256_ps128(window01));
            }
        }
    }

    /// Groups `g` .. `g + 4` in dimension order, two to a vector: the four
    /// scramble seeds (`group_seed`) in four 64-bit lanes, with `mul(a, k)`
    /// their products by `k` modulo 2^64, then the four groups' sixteen
    /// lanes from `lanes(index, seeds)` ([`sobol_quad_lanes_avx2`] or
    /// [`sobol_quad_lanes_gfni`]).
    ///
    /// # Safety
    /// The CPU must have AVX2. Inlined into its callers, whose target
    /// features then compile it and `mul`.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn window_groups(
        &self,
        g: u32,
        mul: impl Fn(std::arch::x86_64::__m256i, u64) -> std::arch::x86_64::__m256i,
        lanes: impl Fn(
            u32,
            std::arch::x86_64::__m128i,
        ) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256),
    ) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
        use std::arch::x86_64::*;
        const K: u64 = GROUP_KEY_STEP;
        // SAFETY: the caller guarantees AVX2.
        unsafe {
            // `group_seed` of g + k, k = 0 .. 4: SplitMix64's finaliser
            // (`mix64`) of key ^ (g + k)·K.
            let steps = _mm256_setr_epi64x(
                0,
                K as i64,
                K.wrapping_mul(2) as i64,
                K.wrapping_mul(3) as i64,
            );
            let gk = _mm256_add_epi64(
                _mm256_set1_epi64x(u64::from(g).wrapping_mul(K) as i64),
                steps,
            );
            let mut z = _mm256_xor_si256(_mm256_set1_epi64x(self.key as i64), gk);
            z = mul(
                _mm256_xor_si256(z, _mm256_srli_epi64::<30>(z)),
                0xbf58_476d_1ce4_e5b9,
            );
            z = mul(
                _mm256_xor_si256(z, _mm256_srli_epi64::<27>(z)),
                0x94d0_49bb_1331_11eb,
            );
            z = _mm256_xor_si256(z, _mm256_srli_epi64::<31>(z));
            // The high halves, as `group_seed(g) >> 32` does.
            let seeds = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
                z,
                _mm256_setr_epi32(1, 3, 5, 7, 1, 3, 5, 7),
            ));
            lanes(self.index, seeds)
        }
    }

    /// The hashed key of group `g` of this sample's pixel: its scramble seed
    /// (high half) or, past the sequence, its independent stream.
    #[inline]
    fn group_seed(&self, g: u32) -> u64 {
        mix64(self.key ^ u64::from(g).wrapping_mul(GROUP_KEY_STEP))
    }

    /// The Sobol dimension each slot of group `g` reads (the layout: the
    /// camera, then light and BSDF groups in turn).
    #[inline(always)]
    const fn slots(g: u32) -> [usize; 4] {
        match g {
            0 => SLOTS_CAMERA,
            _ if g % 2 == 1 => SLOTS_LIGHT,
            _ => SLOTS_BSDF,
        }
    }

    /// A Sobol point of group `g` in the group's slot order.
    #[inline]
    fn in_slots(g: u32, p: [f32; 4]) -> [f32; 4] {
        Self::slots(g).map(|d| p[d])
    }

    /// Sobol group `g` in slot order. The crate's values are k·2^-23, exact
    /// in f32 and below 1.
    #[inline]
    fn sobol_group(&self, g: u32) -> [f32; 4] {
        let gseed = self.group_seed(g);
        if g < SOBOL_GROUPS {
            // Padding (Burley 2020 §5): always the first four Sobol
            // dimensions, an independent scramble and shuffle per group.
            Self::in_slots(g, sobol_4d_first_set(self.index, (gseed >> 32) as u32))
        } else {
            // Past the sequence's dimensions: hashed independent numbers.
            let mut r = Pcg32::new(gseed, u64::from(self.index));
            std::array::from_fn(|_| r.next_f32())
        }
    }

    /// Next number of the current group, in [0, 1).
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        match self.kind {
            SamplerKind::Independent => self.rng.next_f32(),
            SamplerKind::Sobol => {
                let slot = self.dim % 4;
                if slot == 0 {
                    self.fill_group(self.dim / 4);
                }
                self.dim += 1;
                self.group[slot as usize]
            }
        }
    }

    /// Next pair of the current group, in [0, 1)²; a pair never straddles
    /// two groups (on a group's last slot it starts the next group).
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        match self.kind {
            SamplerKind::Independent => self.rng.next_2d(),
            SamplerKind::Sobol => {
                if self.dim % 4 == 3 {
                    self.dim += 1;
                }
                let x = self.next_1d();
                let y = self.next_1d();
                Vec2::new(x, y)
            }
        }
    }

    /// Skips to the start of the next group (unless at one already) and
    /// returns its four numbers in slot order (see the layout).
    #[inline(always)]
    pub fn next_4d(&mut self) -> [f32; 4] {
        match self.kind {
            SamplerKind::Independent => {
                let a = self.rng.next_f32();
                let b = self.rng.next_f32();
                let c = self.rng.next_f32();
                let d = self.rng.next_f32();
                [a, b, c, d]
            }
            SamplerKind::Sobol => {
                self.dim = self.dim.next_multiple_of(4);
                self.fill_group(self.dim / 4);
                self.dim += 4;
                self.group
            }
        }
    }

    /// Move past one 4D group without computing it, for a vertex that does
    /// not use it: every number drawn afterwards is the same as after
    /// [`PixelSampler::next_4d`] (the independent stream still advances by
    /// four numbers, so it stays today's PCG32 stream).
    #[inline]
    pub fn skip_4d(&mut self) {
        match self.kind {
            SamplerKind::Independent => {
                for _ in 0..4 {
                    self.rng.next_u32();
                }
            }
            SamplerKind::Sobol => self.dim = self.dim.next_multiple_of(4) + 4,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector windows (vector seeds, four groups, lane permutations)
    /// hold what the portable form computes group by group, bit for bit,
    /// for every window start of the sequence and many samples; `fills`:
    /// the form also puts the first group in `group`, else leaves it.
    #[cfg(target_arch = "x86_64")]
    fn check_window(compute: unsafe fn(&mut PixelSampler, u32), fills: bool) {
        for (seed, pixel, sample) in [(0, 0, 0), (7, 12345, 3), (u64::MAX, 1 << 40, 70_000)] {
            for step in 0..64u64 {
                let mut s = PixelSampler::new(SamplerKind::Sobol, seed, pixel, sample + step * 977);
                for g in 0..SOBOL_GROUPS - 3 {
                    let before = [f32::NAN; 4];
                    s.group = before;
                    // SAFETY: the callers check the CPU's features.
                    unsafe { compute(&mut s, g) };
                    let want: [[f32; 4]; 4] = std::array::from_fn(|k| s.sobol_group(g + k as u32));
                    assert_eq!(
                        s.ahead.map(|q| q.map(f32::to_bits)),
                        want.map(|q| q.map(f32::to_bits)),
                        "seed {seed}, pixel {pixel}, sample {}, groups from {g}",
                        sample + step * 977
                    );
                    let group = if fills { want[0] } else { before };
                    assert_eq!(s.group.map(f32::to_bits), group.map(f32::to_bits));
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_window_is_the_portable_groups() {
        if std::is_x86_feature_detected!("avx2") {
            check_window(PixelSampler::compute_ahead_avx2::<false>, false);
            check_window(PixelSampler::compute_ahead_avx2::<true>, true);
        }
    }

    /// The GFNI points are the byte tables' for every index of the
    /// sequence, under seeds that vary with it.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn gfni_points_are_the_tables() {
        use std::arch::x86_64::*;
        if !has_avx512_window() {
            return;
        }
        for index in 0..1u32 << 16 {
            let seeds = [
                index,
                index.wrapping_mul(0x9e37_79b9),
                !index,
                0x5bd1_e995 ^ index,
            ];
            // SAFETY: the CPU has the features (checked above); `seeds`
            // holds four u32 and `got` sixteen.
            let (want, got) = unsafe {
                let s = _mm_loadu_si128(seeds.as_ptr().cast());
                let want = sobol_quad_points(index, s).map(|p| {
                    let mut v = [0u32; 4];
                    _mm_storeu_si128(v.as_mut_ptr().cast(), p);
                    v
                });
                let mut got = [[0u32; 4]; 4];
                _mm512_storeu_si512(got.as_mut_ptr().cast(), sobol_quad_points_gfni(index, s));
                (want, got)
            };
            assert_eq!(got, want, "index {index}");
        }
    }

    /// On a CPU without AVX-512, GFNI and VBMI this checks nothing; CI's
    /// machines have them.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx512_window_is_the_portable_groups() {
        if has_avx512_window() {
            check_window(PixelSampler::compute_ahead_avx512::<false>, false);
            check_window(PixelSampler::compute_ahead_avx512::<true>, true);
        }
    }
}
