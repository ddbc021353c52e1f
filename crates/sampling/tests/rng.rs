//! PCG32: reference outputs, range of floats, stream independence.

use lumis_sampling::chi2::{chi2_test, sidak_alpha};
use lumis_sampling::rng::{Pcg32, mix64, u32_to_unit_f32};
use std::collections::HashSet;

const FAMILY_ALPHA: f64 = 0.01;
const PASSING_TESTS: usize = 4;

fn alpha() -> f64 {
    sidak_alpha(FAMILY_ALPHA, PASSING_TESTS)
}

/// First outputs of O'Neill's `pcg32-demo` (`pcg32_srandom_r(&rng, 42, 54)`).
#[test]
fn matches_reference_implementation() {
    let mut rng = Pcg32::new(42, 54);
    let want = [
        0xa15c_02b7u32,
        0x7b47_f409,
        0xba1d_3330,
        0x83d2_f293,
        0xbfa4_784b,
        0xcbed_606e,
    ];
    for w in want {
        assert_eq!(rng.next_u32(), w);
    }
}

#[test]
fn floats_are_in_unit_interval() {
    assert!(u32_to_unit_f32(u32::MAX) < 1.0);
    assert_eq!(u32_to_unit_f32(u32::MAX), 1.0 - 2f32.powi(-24));
    let mut rng = Pcg32::new(1, 1);
    for _ in 0..1_000_000 {
        let x = rng.next_f32();
        assert!((0.0..1.0).contains(&x));
        let y = rng.next_f64();
        assert!((0.0..1.0).contains(&y));
    }
    let v = rng.next_2d();
    assert!(v.cmpge(glam::Vec2::ZERO).all() && v.cmplt(glam::Vec2::ONE).all());
}

fn uniform_chi2(
    bins: usize,
    samples: usize,
    mut draw: impl FnMut(usize) -> f32,
) -> lumis_sampling::chi2::Chi2Outcome {
    let mut observed = vec![0.0; bins];
    for k in 0..samples {
        let x = draw(k);
        observed[((x * bins as f32) as usize).min(bins - 1)] += 1.0;
    }
    chi2_test(&observed, &vec![samples as f64 / bins as f64; bins], 5.0)
}

#[test]
fn next_f32_is_uniform() {
    let mut rng = Pcg32::new(7, 0);
    let out = uniform_chi2(256, 500_000, |_| rng.next_f32());
    assert!(out.passes(alpha()), "{out}");
}

/// The first draw of each per-sample stream, across neighbouring pixels and
/// sample indices, is uniform (no structure from the hash), and streams of
/// neighbouring samples are uncorrelated.
#[test]
fn for_sample_streams_are_independent() {
    let out = uniform_chi2(256, 400_000, |k| {
        Pcg32::for_sample(3, (k / 64) as u64, (k % 64) as u64).next_f32()
    });
    assert!(out.passes(alpha()), "first draws: {out}");
    // Second draws of adjacent pixels: product mean 1/4, uniform pairs in
    // a 16 × 16 grid.
    let mut observed = vec![0.0; 256];
    let n = 200_000;
    for p in 0..n as u64 {
        let a = Pcg32::for_sample(9, p, 0).next_f32();
        let b = Pcg32::for_sample(9, p + 1, 0).next_f32();
        observed[((a * 16.0) as usize) * 16 + (b * 16.0) as usize] += 1.0;
    }
    let out = chi2_test(&observed, &vec![n as f64 / 256.0; 256], 5.0);
    assert!(out.passes(alpha()), "adjacent pixels: {out}");
    // No two of many (seed, pixel, sample) triples share a generator.
    let mut seen = HashSet::new();
    for seed in 0..4u64 {
        for pixel in 0..256u64 {
            for s in 0..16u64 {
                let mut r = Pcg32::for_sample(seed, pixel, s);
                assert!(seen.insert(r.next_u64()), "collision at {seed} {pixel} {s}");
            }
        }
    }
    // Permuting the triple changes the stream.
    assert_ne!(Pcg32::for_sample(1, 2, 3), Pcg32::for_sample(3, 2, 1));
    assert_ne!(Pcg32::for_sample(0, 0, 0), Pcg32::for_sample(0, 0, 1));
    assert_eq!(Pcg32::for_sample(5, 6, 7), Pcg32::for_sample(5, 6, 7));
}

#[test]
fn bounded_is_uniform_and_in_range() {
    let mut rng = Pcg32::new(11, 2);
    let mut observed = vec![0.0; 6];
    for _ in 0..120_000 {
        let x = rng.next_bounded(6);
        observed[x as usize] += 1.0;
    }
    let out = chi2_test(&observed, &[20_000.0; 6], 5.0);
    assert!(out.passes(alpha()), "{out}");
    assert_eq!(rng.next_bounded(0), 0);
    assert_eq!(rng.next_bounded(1), 0);
}

#[test]
fn advance_skips_draws() {
    let mut a = Pcg32::new(123, 456);
    let mut b = a;
    for _ in 0..1000 {
        a.next_u32();
    }
    b.advance(1000);
    assert_eq!(a, b);
    b.advance(0);
    assert_eq!(a, b);
    // Advancing by 2^64 − 1 steps goes back one step.
    let mut c = a;
    let x = a.next_u32();
    c.advance(1);
    c.advance(u64::MAX);
    assert_eq!(c.next_u32(), x);
}

#[test]
fn mix64_is_avalanching() {
    // Flipping one input bit flips about half the output bits.
    let mut total = 0u32;
    for i in 0..64 {
        total +=
            (mix64(0x1234_5678_9abc_def0) ^ mix64(0x1234_5678_9abc_def0 ^ (1 << i))).count_ones();
    }
    let mean = f64::from(total) / 64.0;
    assert!((mean - 32.0).abs() < 3.0, "{mean}");
}
