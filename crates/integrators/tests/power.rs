//! Power against realistic small bugs: a 2 % scaling of the light-sample
//! (NEE) contribution, or of the emission found by BSDF-sampled rays, must
//! be rejected, while the correct estimators pass.
//!
//! The scene has a closed-form answer (a diffuse floor under a square
//! emitter, E = π·L·F with Howell's form factor), paths of exactly two
//! segments, and a camera with a tiny field of view looking at the one
//! point below the emitter's centre: every pixel sample is an independent,
//! identically distributed estimate of the same number, so the image mean
//! is a z-test against the exact value with as much power per CPU second as
//! a path tracer allows. Fixed seeds; the critical |z| is Šidák-corrected
//! over every check of this file that must pass (family α = 1e-4), so the
//! file cannot flake, and each biased variant is required to exceed it.

mod common;

use common::*;
use lumis_integrators::{Bias, IntegratorKind};
use lumis_scene::Scene;
use statrs::distribution::{ContinuousCDF, Normal};

/// Checks of this file that must pass (one per integrator).
const PASSING: usize = 3;
const FAMILY_ALPHA: f64 = 1e-4;

fn z_crit() -> f64 {
    // Šidák: per-check level 1 − (1 − α)^(1/k).
    let a = 1.0 - (1.0 - FAMILY_ALPHA).powf(1.0 / PASSING as f64);
    Normal::standard().inverse_cdf(1.0 - a / 2.0)
}

const A: f32 = 1.0; // emitter side
const H: f32 = 0.6; // its height
const L: f32 = 2.0; // its radiance
const RHO: f32 = 0.7; // floor albedo

/// z statistic of the image mean against `expected`.
fn z_of(
    scene: &Scene,
    kind: IntegratorKind,
    bias: Bias,
    spp: u32,
    seed: u64,
    expected: f64,
) -> f64 {
    // 64×64 pixels, every one an i.i.d. estimate of the same value.
    let img = render_with(scene, settings(kind, 64, 2, seed), spp, |r| {
        r.set_bias(bias)
    });
    assert_finite(&img, "power");
    let (m, se) = mean_se(&img);
    let z = (m - expected) / se;
    println!("{kind} {bias:?}: mean {m:.6} ± {se:.6} (exact {expected:.6}), z = {z:.2}");
    z
}

/// Samples per pixel giving each estimator enough power (measured: the
/// relative standard deviation of one sample is about 0.45 for NEE, 0.9
/// for MIS and 1.3 for BSDF sampling on this scene).
fn spp(kind: IntegratorKind) -> u32 {
    match kind {
        IntegratorKind::Nee => 8,
        IntegratorKind::Mis => 24,
        IntegratorKind::Bsdf => 48,
    }
}

#[test]
fn two_percent_scalings_are_rejected_on_a_diffuse_floor() {
    let (scene, expected) = square_light_floor(A, H, L, RHO, 1e-4);
    let zc = z_crit();
    for (k, kind) in IntegratorKind::ALL.into_iter().enumerate() {
        let seed = 100 + k as u64;
        let z = z_of(&scene, kind, Bias::None, spp(kind), seed, expected);
        assert!(
            z.abs() <= zc,
            "{kind}: correct estimator rejected, |z| = {z:.2} > {zc:.2}"
        );
        // The same samples (same seed) with the contribution scaled by 1.02.
        let variants: &[Bias] = match kind {
            IntegratorKind::Nee => &[Bias::ScaleLightSample { permille: 20 }],
            IntegratorKind::Bsdf => &[Bias::ScaleBsdfHit { permille: 20 }],
            IntegratorKind::Mis => &[
                Bias::ScaleLightSample { permille: 20 },
                Bias::ScaleBsdfHit { permille: 20 },
            ],
        };
        for &bias in variants {
            let zb = z_of(&scene, kind, bias, spp(kind), seed, expected);
            assert!(
                zb.abs() > zc,
                "{kind} {bias:?} not rejected: |z| = {zb:.2} ≤ {zc:.2}"
            );
        }
    }
}
