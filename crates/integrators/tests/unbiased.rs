//! The three estimators converge to the same image.
//!
//! Method: for each integrator, `RUNS` independent renders (seeds 1..=RUNS)
//! of a 32×32 image; every 8×8 block and colour channel gives one value per
//! run. For each pair of integrators and each block/channel,
//! t = (m₁ − m₂)/√(se₁² + se₂²) with the standard errors estimated from the
//! runs. Under "both unbiased" t is approximately Student-t with at least
//! RUNS − 1 degrees of freedom (Welch–Satterthwaite never gives fewer), so the
//! t quantile with RUNS − 1 dof is conservative. The level α = 1e-3 is for the
//! whole test file's family, Šidák-corrected over all comparisons
//! (pairs × blocks × channels × scenes). Seeds are fixed: the test never
//! flakes, yet a biased estimator (the hidden `Bias` knob) is rejected by the
//! very same comparison.

mod common;

use common::*;
use lumis_integrators::{Bias, IntegratorKind, RenderSettings};
use lumis_scene::Scene;
use statrs::distribution::{ContinuousCDF, StudentsT};

const SIZE: u32 = 32;
const BLOCK: u32 = 8;
const RUNS: u64 = 16;
const SPP: u32 = 16;
const MAX_DEPTH: u32 = 6;
/// Family-wise significance level of the whole file.
const ALPHA: f64 = 1e-3;
/// Comparisons in the family: 6 scenes (3 built here, 3 generated glTF
/// files) × 3 pairs × 16 blocks × 3 channels, plus the bias-rejection
/// comparisons (3 variants × 16 blocks × 3 channels).
const FAMILY: usize = 6 * 3 * 16 * 3 + 3 * 16 * 3;

fn critical_t() -> f64 {
    let per_test = 1.0 - (1.0 - ALPHA).powf(1.0 / FAMILY as f64);
    let t = StudentsT::new(0.0, 1.0, (RUNS - 1) as f64).unwrap();
    t.inverse_cdf(1.0 - per_test / 2.0)
}

fn runs(scene: &Scene, kind: IntegratorKind, bias: Bias) -> Vec<Vec<[f64; 3]>> {
    (1..=RUNS)
        .map(|seed| {
            let s = RenderSettings {
                threads: 0,
                ..settings(kind, SIZE, MAX_DEPTH, seed * 7919 + kind as u64)
            };
            let img = render_with(scene, s, SPP, |r| r.set_bias(bias));
            assert_finite(&img, "unbiasedness render");
            block_means(&img, BLOCK)
        })
        .collect()
}

fn check_scene(name: &str, scene: &Scene) -> [Vec<Vec<[f64; 3]>>; 3] {
    let crit = critical_t();
    let all = IntegratorKind::ALL.map(|k| runs(scene, k, Bias::None));
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let t = max_block_t(&block_stats(&all[i]), &block_stats(&all[j]), 1.0).0;
        println!(
            "{name}: {} vs {}: max |t| = {t:.2} (critical {crit:.2})",
            IntegratorKind::ALL[i],
            IntegratorKind::ALL[j]
        );
        assert!(
            t < crit,
            "{name}: {} and {} disagree (max |t| = {t:.2} ≥ {crit:.2})",
            IntegratorKind::ALL[i],
            IntegratorKind::ALL[j]
        );
    }
    all
}

#[test]
fn small_light_bsdf_nee_mis_agree_and_bias_is_rejected() {
    let scene = cornell(Cornell::SmallLight { half: 0.25 });
    let all = check_scene("small light", &scene);
    let crit = critical_t();
    // The same test must reject deliberately wrong estimators.
    for (kind, bias) in [
        (IntegratorKind::Nee, Bias::NeeDoubleCountEmission),
        (IntegratorKind::Nee, Bias::NeeForgetLightPdf),
        (IntegratorKind::Mis, Bias::MisUnweightedEmitterHit),
    ] {
        let wrong = runs(&scene, kind, bias);
        // Compare with the correct NEE estimator (the least noisy here).
        let t = max_block_t(&block_stats(&all[1]), &block_stats(&wrong), 1.0).0;
        println!("small light: nee vs {kind} with {bias:?}: max |t| = {t:.2}");
        assert!(
            t >= crit,
            "{bias:?} was not detected (max |t| = {t:.2} < {crit:.2})"
        );
    }
}

#[test]
fn glass_bsdf_nee_mis_agree() {
    check_scene("glass", &cornell(Cornell::Glass));
}

#[test]
fn large_light_bsdf_nee_mis_agree() {
    check_scene("huge dim light", &huge_dim_light());
}

/// The generated glTF versions of the seed's scenes (`cargo xtask scenes`),
/// when present.
#[test]
fn generated_gltf_scenes_agree() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for name in ["cornell-small-light", "cornell-glass", "large-light"] {
        let path = dir.join(format!("{name}.gltf"));
        if !path.exists() {
            println!("note: {} is absent, skipped", path.display());
            continue;
        }
        let scene = lumis_scene::load(&path, &lumis_scene::LoadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        check_scene(name, &scene);
    }
}
