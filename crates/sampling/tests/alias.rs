//! Alias table: statistical (chi-square, proptest) and exact structural
//! checks, edge cases and error handling.

use lumis_sampling::alias::{AliasError, AliasTable};
use lumis_sampling::chi2::{chi2_test, sidak_alpha};
use lumis_sampling::rng::Pcg32;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed, TestRunner};

/// Family-wise significance of every chi-square test in this file.
const FAMILY_ALPHA: f64 = 0.01;
const PROPTEST_CASES: u32 = 32;
/// Chi-square tests of correct samplers in this file: two variants per
/// proptest case, plus the fixed-weight tests below.
const PASSING_TESTS: usize = 2 * PROPTEST_CASES as usize + 3;
const SAMPLES: usize = 200_000;

fn alpha() -> f64 {
    sidak_alpha(FAMILY_ALPHA, PASSING_TESTS)
}

fn runner(seed: u64) -> TestRunner {
    let config = Config {
        cases: PROPTEST_CASES,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new(config)
}

/// Weight vectors mixing zeros, ordinary values and a wide dynamic range.
fn weights_strategy() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec((0u8..5, -6.0f64..6.0), 1..=48).prop_map(|v| {
        let mut w: Vec<f64> = v
            .into_iter()
            .map(|(kind, e)| if kind == 0 { 0.0 } else { 10f64.powf(e) })
            .collect();
        if w.iter().all(|&x| x == 0.0) {
            w[0] = 1.0;
        }
        w
    })
}

#[derive(Clone, Copy)]
enum Variant {
    TwoUniform,
    OneUniform,
}

fn histogram(
    n: usize,
    samples: usize,
    seed: u64,
    mut draw: impl FnMut(&mut Pcg32) -> usize,
) -> Vec<f64> {
    let mut rng = Pcg32::new(seed, 17);
    let mut counts = vec![0.0; n];
    for _ in 0..samples {
        counts[draw(&mut rng)] += 1.0;
    }
    counts
}

fn expected(table: &AliasTable, samples: usize) -> Vec<f64> {
    (0..table.len())
        .map(|i| table.pdf_f64(i) * samples as f64)
        .collect()
}

fn chi2_of(table: &AliasTable, variant: Variant, seed: u64) -> lumis_sampling::chi2::Chi2Outcome {
    let counts = histogram(table.len(), SAMPLES, seed, |rng| match variant {
        Variant::TwoUniform => table.sample(rng.next_f32(), rng.next_f32()),
        Variant::OneUniform => table.sample_one(rng.next_f32()),
    });
    chi2_test(&counts, &expected(table, SAMPLES), 5.0)
}

#[test]
fn frequencies_match_pdf_for_random_weights() {
    let case = std::cell::Cell::new(0u64);
    runner(0x5eed_a11a)
        .run(&weights_strategy(), |w| {
            case.set(case.get() + 1);
            let table = AliasTable::new(&w).expect("valid weights");
            let sum: f64 = (0..table.len()).map(|i| table.pdf_f64(i)).sum();
            prop_assert!((sum - 1.0).abs() < 1e-12, "pdf sums to {sum}");
            for variant in [Variant::TwoUniform, Variant::OneUniform] {
                let out = chi2_of(&table, variant, case.get());
                prop_assert!(out.passes(alpha()), "{out} for weights {w:?}");
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn fixed_weights_pass() {
    let w: Vec<f64> = (1..=16).map(f64::from).collect();
    let table = AliasTable::new(&w).unwrap();
    for (k, variant) in [Variant::TwoUniform, Variant::OneUniform]
        .into_iter()
        .enumerate()
    {
        let out = chi2_of(&table, variant, 1000 + k as u64);
        assert!(out.passes(alpha()), "{out}");
    }
}

/// The same test must reject samplers that are slightly or subtly wrong,
/// or it proves nothing.
#[test]
fn biased_samplers_are_rejected() {
    let w: Vec<f64> = (1..=16).map(f64::from).collect();
    let table = AliasTable::new(&w).unwrap();
    let samples = 1_000_000;
    let exp = expected(&table, samples);

    // (a) A table whose weights are perturbed by ±2%.
    let perturbed: Vec<f64> = w
        .iter()
        .enumerate()
        .map(|(i, &x)| x * if i % 2 == 0 { 1.02 } else { 0.98 })
        .collect();
    let biased = AliasTable::new(&perturbed).unwrap();
    let counts = histogram(16, samples, 1, |rng| {
        biased.sample(rng.next_f32(), rng.next_f32())
    });
    let out = chi2_test(&counts, &exp, 5.0);
    assert!(!out.passes(alpha()), "2% perturbation not rejected: {out}");

    // (b) The coin compared the wrong way round.
    let counts = histogram(16, samples, 2, |rng| {
        table.sample(rng.next_f32(), 1.0 - rng.next_f32())
    });
    let mirrored = chi2_test(&counts, &exp, 5.0);
    // 1 − u has the same law as u (up to the 2^-24 grid), so mirroring the
    // coin alone is harmless; inverting the decision it makes is not.
    assert!(mirrored.passes(alpha()), "{mirrored}");
    let counts = histogram(16, samples, 3, |rng| {
        let (a, b) = (rng.next_f32(), rng.next_f32());
        let i = table.sample(a, b);
        let col = ((a * 16.0) as usize).min(15);
        let alias = table.sample(a, 1.0 - 2f32.powi(-24));
        // Keep the column when the coin says alias and vice versa.
        if i == col { alias } else { col }
    });
    let out = chi2_test(&counts, &exp, 5.0);
    assert!(!out.passes(alpha()), "swapped coin not rejected: {out}");

    // (c) Uniform column selection that misses the last column.
    let counts = histogram(16, samples, 4, |rng| {
        let u = rng.next_f32() * 15.0 / 16.0;
        table.sample(u, rng.next_f32())
    });
    let out = chi2_test(&counts, &exp, 5.0);
    assert!(!out.passes(alpha()), "column bias not rejected: {out}");
}

/// Reconstructs the exact distribution the table implements, by locating
/// each column's threshold on the 2^-24 grid of `f32` coins with bisection,
/// and compares it with `pdf`. Deterministic, and far more precise than a
/// chi-square test.
fn implied_distribution(table: &AliasTable) -> Vec<f64> {
    let n = table.len();
    let cols = table.columns();
    let grid = 1u32 << 24;
    let coin = |k: u32| k as f32 / grid as f32;
    let mut p = vec![0.0f64; cols];
    for c in 0..cols {
        let u_col = ((c as f64 + 0.5) / cols as f64) as f32;
        // Smallest k with sample != c (grid if none).
        let (mut lo, mut hi) = (0u32, grid);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if table.sample(u_col, coin(mid)) == c {
                lo = mid + 1
            } else {
                hi = mid
            }
        }
        let keep = f64::from(lo) / f64::from(grid);
        p[c] += keep / cols as f64;
        if lo < grid {
            let alias = table.sample(u_col, coin(grid - 1));
            assert_ne!(alias, c);
            // Monotone: once the coin passes the threshold it stays aliased.
            assert_eq!(table.sample(u_col, coin(lo)), alias);
            p[alias] += (1.0 - keep) / cols as f64;
        }
    }
    // Padding columns (n..N) are never returned.
    assert!(p[n..].iter().all(|&x| x == 0.0));
    p.truncate(n);
    p
}

#[test]
fn implied_distribution_equals_pdf() {
    runner(0x1b_0b)
        .run(&weights_strategy(), |w| {
            let table = AliasTable::new(&w).unwrap();
            let p = implied_distribution(&table);
            for (i, &pi) in p.iter().enumerate() {
                let want = table.pdf_f64(i);
                prop_assert!((pi - want).abs() < 1e-6, "i={i}: implied {pi}, pdf {want}");
                if w[i] == 0.0 {
                    prop_assert_eq!(pi, 0.0);
                }
            }
            Ok(())
        })
        .unwrap();
}

/// Uniforms chosen to hit column boundaries and the ends of `[0, 1)`.
fn adversarial_uniforms(n: usize) -> Vec<f32> {
    let mut u = vec![
        0.0,
        0.5,
        1.0 - 2f32.powi(-24),
        0.999_999_94,
        f32::MIN_POSITIVE,
        1e-30,
    ];
    for k in 0..=n.min(4096) {
        let b = (k as f64 / n as f64) as f32;
        u.push(b);
        u.push(f32::from_bits(b.to_bits().saturating_add(1)));
        if b > 0.0 {
            u.push(f32::from_bits(b.to_bits() - 1));
        }
    }
    u.retain(|x| (0.0..1.0).contains(x));
    u
}

fn assert_never_zero(w: &[f64]) {
    let table = AliasTable::new(w).unwrap();
    let us = adversarial_uniforms(w.len());
    for &a in &us {
        for &b in &us {
            let i = table.sample(a, b);
            assert!(w[i] > 0.0, "sample({a}, {b}) = {i} has zero weight");
        }
        let i = table.sample_one(a);
        assert!(w[i] > 0.0, "sample_one({a}) = {i} has zero weight");
    }
    let mut rng = Pcg32::new(99, 1);
    for _ in 0..200_000 {
        let i = table.sample(rng.next_f32(), rng.next_f32());
        assert!(w[i] > 0.0 && table.pdf(i) > 0.0);
        let j = table.sample_one(rng.next_f32());
        assert!(w[j] > 0.0 && table.pdf(j) > 0.0);
    }
}

#[test]
fn zero_weights_are_never_returned() {
    assert_never_zero(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1e-30, 0.0]);
    assert_never_zero(&[0.0, 1.0]);
    // Negative zero is a zero weight (and must not sort as a huge key).
    assert_never_zero(&[1.0, -0.0, 2.0, -0.0, 0.5]);
    assert_eq!(AliasTable::new(&[1.0, -0.0]).unwrap().pdf(1), 0.0);
    assert_never_zero(&[1.0, 0.0]);
    assert_never_zero(&[0.0, 1e30, 0.0, 1e-30, 0.0, 1.0, 0.0]);
    // Many zeros around a few positive entries of very different sizes.
    let mut w = vec![0.0; 1000];
    w[0] = 1e-300;
    w[500] = 1.0;
    w[999] = 1e300;
    assert_never_zero(&w);
    // One-third / two-thirds splits that do not round exactly.
    let w: Vec<f64> = (0..300)
        .map(|i| if i % 3 == 0 { 0.0 } else { 1.0 / 3.0 })
        .collect();
    assert_never_zero(&w);
}

#[test]
fn zero_weights_are_never_returned_random() {
    runner(0x2e_20)
        .run(&weights_strategy(), |w| {
            assert_never_zero(&w);
            Ok(())
        })
        .unwrap();
}

#[test]
fn single_entry() {
    let table = AliasTable::new(&[3.5]).unwrap();
    assert_eq!(table.len(), 1);
    assert_eq!(table.pdf(0), 1.0);
    assert_eq!(table.total(), 3.5);
    for u in [0.0, 0.5, 0.999_999_94, 1.0, -1.0, f32::NAN, f32::INFINITY] {
        assert_eq!(table.sample(u, u), 0);
        assert_eq!(table.sample_one(u), 0);
    }
}

#[test]
fn out_of_range_uniforms_stay_in_range() {
    let table = AliasTable::new(&[1.0, 2.0, 0.0, 4.0]).unwrap();
    for u in [-0.5, 1.0, 1.5, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for v in [-0.5, 0.0, 0.5, 1.0, f32::NAN] {
            let i = table.sample(u, v);
            assert!(i < 4 && i != 2);
        }
        let i = table.sample_one(u);
        assert!(i < 4 && i != 2);
    }
    assert_eq!(table.pdf(7), 0.0);
}

#[test]
fn large_table() {
    let n = 1_000_000;
    let mut rng = Pcg32::new(5, 5);
    let w: Vec<f64> = (0..n)
        .map(|i| {
            if i % 7 == 0 {
                0.0
            } else {
                f64::from(rng.next_f32()) * 10f64.powi(i as i32 % 13 - 6)
            }
        })
        .collect();
    let table = AliasTable::new(&w).unwrap();
    assert_eq!(table.len(), n);
    let sum: f64 = (0..n).map(|i| table.pdf_f64(i)).sum();
    assert!((sum - 1.0).abs() < 1e-9);
    for u in [0.0, 0.5, 1.0 - 2f32.powi(-24), 0.999_999_94] {
        for v in [0.0, 0.5, 1.0 - 2f32.powi(-24)] {
            let i = table.sample(u, v);
            assert!(i < n && w[i] > 0.0);
        }
        let i = table.sample_one(u);
        assert!(i < n && w[i] > 0.0);
    }
    for _ in 0..100_000 {
        let i = table.sample(rng.next_f32(), rng.next_f32());
        assert!(w[i] > 0.0);
    }
}

#[test]
fn extreme_dynamic_range() {
    let w = [1e-30, 1e30, 1.0, 1e-10, 0.0, 1e30, 5e-324];
    let table = AliasTable::new(&w).unwrap();
    let sum: f64 = (0..w.len()).map(|i| table.pdf_f64(i)).sum();
    assert!((sum - 1.0).abs() < 1e-15);
    assert!((table.pdf(1) - 0.5).abs() < 1e-7 && (table.pdf(5) - 0.5).abs() < 1e-7);
    assert!((table.total() / 2e30 - 1.0).abs() < 1e-15);
    let p = implied_distribution(&table);
    assert!((p[1] - 0.5).abs() < 1e-6 && (p[5] - 0.5).abs() < 1e-6);
    assert_never_zero(&w);

    // Sums beyond f64::MAX: probabilities stay exact, total is +inf.
    let table = AliasTable::new(&[f64::MAX, f64::MAX, 0.0]).unwrap();
    assert_eq!(table.pdf(0), 0.5);
    assert!(table.total().is_infinite());
    // Subnormal weights only.
    let table = AliasTable::new(&[5e-324, 1e-323]).unwrap();
    assert!((table.pdf_f64(1) - 2.0 / 3.0).abs() < 0.2);
    assert!(table.total() > 0.0);
}

#[test]
fn bad_input_is_a_typed_error() {
    assert_eq!(AliasTable::new(&[]), Err(AliasError::Empty));
    assert_eq!(AliasTable::new(&[0.0, 0.0, -0.0]), Err(AliasError::AllZero));
    assert_eq!(
        AliasTable::new(&[1.0, -2.0]),
        Err(AliasError::Negative {
            index: 1,
            weight: -2.0
        })
    );
    assert!(matches!(
        AliasTable::new(&[1.0, f64::NAN]),
        Err(AliasError::NotFinite { index: 1, .. })
    ));
    assert_eq!(
        AliasTable::new(&[f64::INFINITY]),
        Err(AliasError::NotFinite {
            index: 0,
            weight: f64::INFINITY
        })
    );
    assert_eq!(
        AliasTable::new(&[f64::NEG_INFINITY]),
        Err(AliasError::NotFinite {
            index: 0,
            weight: f64::NEG_INFINITY
        })
    );
    // Errors are std errors with a readable message.
    let e: Box<dyn std::error::Error> = Box::new(AliasTable::new(&[1.0, -2.0]).unwrap_err());
    assert!(e.to_string().contains("negative"));
}

#[test]
fn sample_with_pdf_agrees() {
    let table = AliasTable::new(&[1.0, 0.0, 2.0, 5.0]).unwrap();
    let mut rng = Pcg32::new(1, 2);
    for _ in 0..1000 {
        let (a, b) = (rng.next_f32(), rng.next_f32());
        let (i, p) = table.sample_with_pdf(a, b);
        assert_eq!(i, table.sample(a, b));
        assert_eq!(p, table.pdf(i));
        assert!(p > 0.0);
    }
}
