//! Both samplers give unbiased estimates of the same image.
//!
//! The other test files render with the default sampler (Sobol); this one
//! repeats the key checks with `Independent` and compares the two samplers
//! with each other: block tests (Welch t over independent replicas, Šidák
//! over the file's comparisons), the analytic furnace and form factor, and
//! the independence of replicas rendered with different seeds.

mod common;

use common::*;
use lumis_integrators::{Bias, Image, IntegratorKind, RenderSettings, SamplerKind};
use lumis_scene::Scene;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

const SIZE: u32 = 32;
const BLOCK: u32 = 8;
const RUNS: u64 = 16;
const SPP: u32 = 16;
const MAX_DEPTH: u32 = 6;
/// Family-wise level of the block comparisons of this file.
const ALPHA: f64 = 1e-3;
/// 2 scenes × (3 integrator pairs with Independent + 3 Sobol-vs-Independent)
/// × 16 blocks × 3 channels, plus the bias-rejection comparison (16 × 3).
const FAMILY: usize = 2 * 6 * 16 * 3 + 16 * 3;
/// Standard errors allowed by the analytic checks (two-sided p ≈ 6e-7 each).
const Z: f64 = 5.0;

fn critical_t() -> f64 {
    let per_test = 1.0 - (1.0 - ALPHA).powf(1.0 / FAMILY as f64);
    StudentsT::new(0.0, 1.0, (RUNS - 1) as f64)
        .unwrap()
        .inverse_cdf(1.0 - per_test / 2.0)
}

fn with(sampler: SamplerKind, s: RenderSettings) -> RenderSettings {
    RenderSettings { sampler, ..s }
}

fn runs(
    scene: &Scene,
    kind: IntegratorKind,
    sampler: SamplerKind,
    bias: Bias,
) -> Vec<Vec<[f64; 3]>> {
    (1..=RUNS)
        .map(|seed| {
            // Different seeds per sampler too: the two samplers' replicas
            // must not share anything.
            let seed = seed * 7919 + kind as u64 + 1000 * sampler as u64;
            let s = with(sampler, settings(kind, SIZE, MAX_DEPTH, seed));
            let img = render_with(scene, s, SPP, |r| r.set_bias(bias));
            assert_finite(&img, "sampler render");
            block_means(&img, BLOCK)
        })
        .collect()
}

fn check_scene(name: &str, scene: &Scene) -> Vec<Vec<Vec<[f64; 3]>>> {
    let crit = critical_t();
    let ind: Vec<_> = IntegratorKind::ALL
        .iter()
        .map(|&k| runs(scene, k, SamplerKind::Independent, Bias::None))
        .collect();
    let sob: Vec<_> = IntegratorKind::ALL
        .iter()
        .map(|&k| runs(scene, k, SamplerKind::Sobol, Bias::None))
        .collect();
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let t = max_block_t(&block_stats(&ind[i]), &block_stats(&ind[j]), 1.0).0;
        let (a, b) = (IntegratorKind::ALL[i], IntegratorKind::ALL[j]);
        println!("{name}: independent {a} vs {b}: max |t| = {t:.2} (critical {crit:.2})");
        assert!(
            t < crit,
            "{name}: independent {a} and {b} disagree (|t| = {t:.2})"
        );
    }
    for (i, k) in IntegratorKind::ALL.iter().enumerate() {
        let t = max_block_t(&block_stats(&sob[i]), &block_stats(&ind[i]), 1.0).0;
        println!("{name}: {k} sobol vs independent: max |t| = {t:.2} (critical {crit:.2})");
        assert!(
            t < crit,
            "{name}: {k}: sobol and independent disagree (|t| = {t:.2})"
        );
    }
    ind
}

#[test]
fn small_light_both_samplers_agree_and_bias_is_rejected() {
    let scene = cornell(Cornell::SmallLight { half: 0.25 });
    let ind = check_scene("small light", &scene);
    // The same comparison rejects a wrong estimator under Independent.
    let wrong = runs(
        &scene,
        IntegratorKind::Nee,
        SamplerKind::Independent,
        Bias::NeeForgetLightPdf,
    );
    let t = max_block_t(&block_stats(&ind[1]), &block_stats(&wrong), 1.0).0;
    let crit = critical_t();
    assert!(
        t >= crit,
        "NeeForgetLightPdf not detected (|t| = {t:.2} < {crit:.2})"
    );
}

#[test]
fn large_light_both_samplers_agree() {
    check_scene("huge dim light", &huge_dim_light());
}

fn check(what: &str, image: &Image, expected: f64, slack: f64) {
    assert_finite(image, what);
    let (m, se) = mean_se(image);
    let tol = Z * se + slack;
    println!("{what}: mean {m:.5} ± {se:.5}, expected {expected:.5}");
    assert!(
        (m - expected).abs() <= tol,
        "{what}: mean {m} vs {expected} (tol {tol})"
    );
}

#[test]
fn furnace_with_both_samplers() {
    let (rho, le) = (0.6f32, 0.8f32);
    let scene = furnace_box(rho, le);
    for sampler in SamplerKind::ALL {
        for kind in IntegratorKind::ALL {
            // Unbounded (Russian roulette) and a bounded depth.
            let img = render_spp(
                &scene,
                with(
                    sampler,
                    settings(kind, 32, lumis_integrators::UNBOUNDED_DEPTH, 11),
                ),
                13,
            );
            let expected = le as f64 / (1.0 - rho as f64);
            check(&format!("furnace {sampler} {kind}"), &img, expected, 1e-4);
            let img = render_spp(&scene, with(sampler, settings(kind, 32, 4, 12)), 13);
            let expected = le as f64 * (1.0 - (rho as f64).powi(4)) / (1.0 - rho as f64);
            check(
                &format!("furnace D=4 {sampler} {kind}"),
                &img,
                expected,
                1e-4,
            );
        }
    }
}

#[test]
fn form_factor_with_both_samplers() {
    let (scene, expected) = square_light_floor(1.0, 0.8, 3.0, 0.7, 1e-3);
    for sampler in SamplerKind::ALL {
        for kind in IntegratorKind::ALL {
            // 100 spp: not a power of two.
            let img = render_spp(&scene, with(sampler, settings(kind, 8, 2, 3)), 100);
            check(
                &format!("form factor {sampler} {kind}"),
                &img,
                expected,
                1e-4,
            );
        }
    }
}

/// Renders with different seeds are independent randomisations: in the
/// form-factor scene (the same expected value in every pixel) the pixel values of two
/// replicas are uncorrelated (Pearson's r ~ N(0, 1/n); Šidák-corrected
/// bound), and they are not identical. The lamp is higher than in
/// `form_factor_with_both_samplers`: at 0.8 it fills enough of the floor
/// point's sky to be cosine-sampled as one quad, which makes NEE exact
/// there (every sample is Φ·ρ·L/π), and pixel values that differ only by
/// rounding are not independent randomisations.
#[test]
fn replicas_with_different_seeds_are_independent() {
    let (scene, _) = square_light_floor(1.0, 1.5, 3.0, 0.7, 1e-3);
    let pairs = [(1u64, 2u64), (7, 8), (100, 1100)];
    let tests = pairs.len() * SamplerKind::ALL.len() * IntegratorKind::ALL.len();
    let z = Normal::standard()
        .inverse_cdf(1.0 - (1.0 - (1.0 - 0.01f64).powf(1.0 / tests as f64)) / 2.0);
    for sampler in SamplerKind::ALL {
        for kind in IntegratorKind::ALL {
            for (sa, sb) in pairs {
                let a = render_spp(&scene, with(sampler, settings(kind, 32, 2, sa)), 3);
                let b = render_spp(&scene, with(sampler, settings(kind, 32, 2, sb)), 3);
                let x: Vec<f64> = a.pixels.iter().map(|p| p.x as f64).collect();
                let y: Vec<f64> = b.pixels.iter().map(|p| p.x as f64).collect();
                let n = x.len() as f64;
                let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
                let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
                for (u, v) in x.iter().zip(&y) {
                    sxy += (u - mx) * (v - my);
                    sxx += (u - mx) * (u - mx);
                    syy += (v - my) * (v - my);
                }
                let r = sxy / (sxx * syy).sqrt();
                let bound = z / n.sqrt();
                assert!(
                    r.abs() < bound,
                    "{sampler} {kind}: seeds {sa}, {sb}: r = {r:.3} (bound {bound:.3})"
                );
                assert_ne!(
                    a, b,
                    "{sampler} {kind}: seeds {sa} and {sb} give the same image"
                );
            }
        }
    }
}
