//! Scale invariance with images: the Cornell box scaled by 10⁻¹¹ … 10¹¹
//! (mesh positions and camera position; radiance is per area and solid angle,
//! so the image must not change) renders the same image as the unscaled box,
//! with each of the three estimators; outside the reliable range
//! (`lumis_scene::MIN_RELIABLE_SIZE`, `MAX_RELIABLE_COORDINATE`) the scene
//! carries a warning instead of rendering a silent black image.
//!
//! Statistics: `RUNS` independent renders per configuration (disjoint seed
//! ranges); per 4×4-pixel block, and for the whole image, and per channel,
//! Welch's t = (m₁ − m₂)/√(se₁² + se₂²); critical value: Student t with
//! RUNS − 1 dof (conservative for Welch) at the Šidák-corrected level of the
//! whole file (`FAMILY`), so the fixed-seed tests never flake.
//! `a_5_percent_error_is_rejected` shows the same comparison rejects a 5 %
//! brighter image.
//!
//! What it caught: shadow rays (direction = the difference of the two
//! points, |d| ∝ scale) were rejected by the watertight test's `t > δt`
//! check below scale ~10⁻⁷ (δt used the 1/d_z-scaled z, i.e. assumed
//! |d| ≈ 1): light leaked through the blocks, +5.6 % at 10⁻⁶; the f32
//! triangle area |e₁ × e₂| overflowed beyond ~10¹¹ and underflowed below
//! ~10⁻¹¹ (|n|² leaves f32's range), so NEE lost all its light.

mod common;

use common::*;
use lumis_integrators::IntegratorKind;
use lumis_scene::Scene;
use statrs::distribution::{ContinuousCDF, StudentsT};

const SIZE: u32 = 16;
const BLOCK: u32 = 4;
const RUNS: u64 = 24;
const SPP: u32 = 16;
const DEPTH: u32 = 5;
/// Family-wise level of the whole file.
const ALPHA: f64 = 1e-3;
/// The scales compared with the unscaled box.
const SCALES: [f32; 7] = [1e-11, 1e-6, 1e-3, 1e3, 1e5, 1e8, 1e11];
/// Comparisons: 3 estimators × 7 scales + 1 wrong expectation, each over
/// 16 blocks + the whole image, × 3 channels.
const FAMILY: usize = (3 * SCALES.len() + 1) * 17 * 3;

fn critical_t() -> f64 {
    let per_test = 1.0 - (1.0 - ALPHA).powf(1.0 / FAMILY as f64);
    StudentsT::new(0.0, 1.0, (RUNS - 1) as f64)
        .unwrap()
        .inverse_cdf(1.0 - per_test / 2.0)
}

/// `scene` with mesh and camera positions multiplied by `s`.
fn scaled(scene: &Scene, s: f32) -> Scene {
    let mut mesh = scene.mesh.clone();
    for p in &mut mesh.positions {
        *p *= s;
    }
    let mut cam = scene.camera.clone();
    cam.position *= s;
    Scene::new(mesh, scene.materials.clone(), scene.textures.clone(), cam).unwrap()
}

/// Block statistics (16 blocks, then the whole image) over `RUNS` renders
/// with seeds `seed0 + 1 ..= seed0 + RUNS`.
fn stats(scene: &Scene, kind: IntegratorKind, seed0: u64) -> Vec<([f64; 3], [f64; 3])> {
    let runs: Vec<_> = (1..=RUNS)
        .map(|i| {
            let img = render_spp(scene, settings(kind, SIZE, DEPTH, seed0 + i), SPP);
            assert_finite(&img, &format!("{kind} seed {}", seed0 + i));
            let mut b = block_means(&img, BLOCK);
            b.extend(block_means(&img, SIZE));
            b
        })
        .collect();
    block_stats(&runs)
}

fn base() -> Scene {
    cornell(Cornell::SmallLight { half: 0.2 })
}

#[test]
fn scaled_images_equal_the_unscaled_one() {
    let crit = critical_t();
    let base = base();
    assert!(base.warnings.is_empty(), "{:?}", base.warnings);
    let mut failures = Vec::new();
    for (k, kind) in IntegratorKind::ALL.into_iter().enumerate() {
        let reference = stats(&base, kind, 1000 * k as u64);
        for (i, s) in SCALES.into_iter().enumerate() {
            let sc = scaled(&base, s);
            assert!(sc.warnings.is_empty(), "scale {s}: {:?}", sc.warnings);
            let st = stats(&sc, kind, 1000 * k as u64 + 100 * (i as u64 + 1));
            let (t, block, c) = max_block_t(&st, &reference, 1.0);
            println!("{kind} ×{s:e}: max |t| {t:.2} (block {block}, channel {c})");
            if t >= crit {
                let (m, r) = (st[block].0[c], reference[block].0[c]);
                failures.push(format!(
                    "{kind} ×{s:e}: block {block} channel {c}: {m} vs {r} (|t| {t:.1} ≥ {crit:.1})"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn a_5_percent_error_is_rejected() {
    let crit = critical_t();
    let base = base();
    let kind = IntegratorKind::Nee;
    let reference = stats(&base, kind, 5000);
    let st = stats(&scaled(&base, 1e5), kind, 5100);
    let t = max_block_t(&st, &reference, 1.05).0;
    println!("5 % brighter: max |t| {t:.2} (critical {crit:.2})");
    assert!(t >= crit, "a 5 % error was not rejected: |t| {t} < {crit}");
}

#[test]
fn scenes_outside_the_reliable_range_get_a_warning() {
    let base = base();
    // The Cornell box is ~3.5 across, its camera 3.6 from the centre.
    for s in [1e-14f32, 1e-30, 1e14, 1e17] {
        let sc = scaled(&base, s);
        assert!(
            sc.warnings
                .iter()
                .any(|w| w.contains("f32 ray intersection")),
            "scale {s}: no warning in {:?}",
            sc.warnings
        );
    }
    // A small scene far from the origin in range, a camera far away is not.
    let mut cam = base.camera.clone();
    cam.position.z = 1e13;
    let far = Scene::new(base.mesh.clone(), base.materials.clone(), vec![], cam).unwrap();
    assert_eq!(far.warnings.len(), 1, "{:?}", far.warnings);
    // Within the range: no warning (checked for SCALES above too).
    for s in [1.5e-11f32, 2e11] {
        assert!(scaled(&base, s).warnings.is_empty(), "scale {s}");
    }
}
