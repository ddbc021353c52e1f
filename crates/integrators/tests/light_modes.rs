//! Every light mode — sampling area/solid-angle × selection power/bvh — and
//! estimator nee/mis converges to the same image as BSDF sampling, on the
//! generated scenes (block t-tests as in `unbiased.rs`: fixed seeds,
//! Šidák-corrected family level), and a deliberately wrong light density is
//! rejected by the same comparison in the new default mode.

mod common;

use common::*;
use lumis_integrators::{
    Bias, IntegratorKind, LightOptions, LightSampling, LightSelection, RenderSettings,
};
use lumis_scene::Scene;
use statrs::distribution::{ContinuousCDF, StudentsT};

const SIZE: u32 = 16;
const BLOCK: u32 = 8;
const RUNS: u64 = 20;
const SPP: u32 = 16;
const MAX_DEPTH: u32 = 4;
const ALPHA: f64 = 1e-3;
/// Scenes (up to 4) × 8 mode/estimator combinations × 4 blocks × 3
/// channels, plus the bias rejection (4 × 3).
const FAMILY: usize = 4 * 8 * 4 * 3 + 4 * 3;

fn critical_t() -> f64 {
    let per_test = 1.0 - (1.0 - ALPHA).powf(1.0 / FAMILY as f64);
    let t = StudentsT::new(0.0, 1.0, (RUNS - 1) as f64).unwrap();
    t.inverse_cdf(1.0 - per_test / 2.0)
}

fn runs(scene: &Scene, kind: IntegratorKind, light: LightOptions, bias: Bias) -> BlockStatsOf {
    let r: Vec<Vec<[f64; 3]>> = (1..=RUNS)
        .map(|seed| {
            let s = RenderSettings {
                light,
                ..settings(kind, SIZE, MAX_DEPTH, seed * 104_729 + kind as u64)
            };
            let img = render_with(scene, s, SPP, |r| r.set_bias(bias));
            assert_finite(&img, "light-mode render");
            block_means(&img, BLOCK)
        })
        .collect();
    block_stats(&r)
}

type BlockStatsOf = Vec<([f64; 3], [f64; 3])>;

fn all_modes() -> Vec<LightOptions> {
    let mut v = Vec::new();
    for sampling in LightSampling::ALL {
        for selection in LightSelection::ALL {
            v.push(LightOptions {
                sampling,
                selection,
            });
        }
    }
    v
}

/// `kinds`: the estimators compared with BSDF sampling. NEE alone on
/// veach-mis (tiny lights seen in near-specular plates) is heavy-tailed: a
/// run that misses its rare large light samples has both a low mean and a
/// low spread, and the t statistic of a few runs then reaches the critical
/// value without any bias (measured: |t| = 12 at 10 runs × 8 spp; 1.6 at
/// 80 × 32 spp, same code). MIS, whose weights take those paths from BSDF
/// sampling, is compared there instead.
fn check(name: &str, scene: &Scene, kinds: &[IntegratorKind]) {
    let crit = critical_t();
    // BSDF sampling does not use the light options: one reference.
    let reference = runs(
        scene,
        IntegratorKind::Bsdf,
        LightOptions::default(),
        Bias::None,
    );
    for light in all_modes() {
        for &kind in kinds {
            let st = runs(scene, kind, light, Bias::None);
            let t = max_block_t(&reference, &st, 1.0).0;
            println!(
                "{name}: bsdf vs {kind} {}/{}: max |t| = {t:.2} (critical {crit:.2})",
                light.sampling, light.selection
            );
            assert!(
                t < crit,
                "{name}: {kind} with {}/{} disagrees with bsdf (|t| = {t:.2})",
                light.sampling,
                light.selection
            );
        }
    }
}

#[test]
fn every_light_mode_agrees_with_bsdf() {
    let both = [IntegratorKind::Nee, IntegratorKind::Mis];
    check(
        "small light",
        &cornell(Cornell::SmallLight { half: 0.25 }),
        &both,
    );
    check("huge dim light", &huge_dim_light(), &both);
    if let Some(scene) = load_generated("many-lights") {
        check("many-lights", &scene, &both);
    }
    if let Some(scene) = load_generated("veach-mis") {
        check("veach-mis", &scene, &[IntegratorKind::Mis]);
    }
}

/// NEE that forgets the light density, in the default mode (solid-angle
/// sampling, BVH selection), is rejected.
#[test]
fn wrong_light_pdf_is_rejected() {
    let crit = critical_t();
    let scene = cornell(Cornell::SmallLight { half: 0.25 });
    let light = LightOptions::default();
    let reference = runs(&scene, IntegratorKind::Nee, light, Bias::None);
    let wrong = runs(&scene, IntegratorKind::Nee, light, Bias::NeeForgetLightPdf);
    let t = max_block_t(&reference, &wrong, 1.0).0;
    println!("wrong pdf: max |t| = {t:.2} (critical {crit:.2})");
    assert!(
        t >= crit,
        "a wrong light pdf was not detected (|t| = {t:.2})"
    );
}
