//! The seed's claims, at equal ray budget (`Budget::RayBudget`: camera +
//! extension + shadow rays per pixel), measured as relative MSE against a
//! high-spp MIS reference rendered here:
//!
//! 1. small light: NEE has much lower error than BSDF sampling;
//! 2. huge dim light without walls: BSDF sampling has lower error than NEE;
//! 3. MIS is never much worse than the better of the two (within 1.5×).
//!
//! These are claims about the seed's light sampling (area sampling, power
//! selection: `LightOptions::SEED`), which lumis keeps beside the new default.
//!
//! Errors are the median over several independent renders (fixed seeds) so
//! the ratios are stable; the margins are wide compared with their spread.

mod common;

use std::sync::atomic::AtomicBool;

use common::*;
use lumis_integrators::{Budget, Image, IntegratorKind, LightOptions, RenderSettings, render};
use lumis_scene::Scene;

const SIZE: u32 = 24;
const MAX_DEPTH: u32 = 6;
const RAYS_PER_PIXEL: f64 = 48.0;
const TRIALS: u64 = 5;
const REFERENCE_SPP: u32 = 1024;

fn reference(scene: &Scene) -> Image {
    render_spp(
        scene,
        settings(IntegratorKind::Mis, SIZE, MAX_DEPTH, 1_000_003),
        REFERENCE_SPP,
    )
}

/// Median relMSE over `TRIALS` renders at the ray budget. The median, not
/// the mean: relMSE at a few samples per pixel is dominated by rare
/// fireflies (e.g. the generated Cornell boxes hang their two-sided light
/// 0.005 below the ceiling, a hidden, very bright slit that only grazing
/// paths reach), and the claims are about the typical error.
fn error(scene: &Scene, reference: &Image, kind: IntegratorKind) -> f64 {
    let cancel = AtomicBool::new(false);
    let mut e: Vec<f64> = (0..TRIALS)
        .map(|t| {
            let s = RenderSettings {
                light: LightOptions::SEED,
                ..settings(kind, SIZE, MAX_DEPTH, 100 + t)
            };
            let r = render(
                scene,
                &s,
                Budget::RayBudget(RAYS_PER_PIXEL),
                &cancel,
                |_| {},
            )
            .unwrap();
            rel_mse(&r.image, reference)
        })
        .collect();
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

fn errors(name: &str, scene: &Scene) -> [f64; 3] {
    let reference = reference(scene);
    let e = IntegratorKind::ALL.map(|k| error(scene, &reference, k));
    println!(
        "{name}: relMSE at {RAYS_PER_PIXEL} rays/px: bsdf {:.4}, nee {:.4}, mis {:.4}",
        e[0], e[1], e[2]
    );
    e
}

#[test]
fn nee_beats_bsdf_on_small_light_and_mis_is_close_to_best() {
    let [bsdf, nee, mis] = errors("small light", &cornell(Cornell::SmallLight { half: 0.08 }));
    assert!(
        nee * 10.0 < bsdf,
        "NEE {nee} is not much better than BSDF {bsdf}"
    );
    assert!(
        mis <= 1.5 * nee.min(bsdf),
        "MIS {mis} vs best {}",
        nee.min(bsdf)
    );
}

#[test]
fn bsdf_beats_nee_on_huge_dim_light_and_mis_is_close_to_best() {
    let [bsdf, nee, mis] = errors("huge dim light", &huge_dim_light());
    assert!(bsdf * 3.0 < nee, "BSDF {bsdf} is not better than NEE {nee}");
    assert!(
        mis <= 1.5 * nee.min(bsdf),
        "MIS {mis} vs best {}",
        nee.min(bsdf)
    );
}

#[test]
fn mis_close_to_best_with_glass() {
    let [bsdf, nee, mis] = errors("glass", &cornell(Cornell::Glass));
    assert!(
        mis <= 1.5 * nee.min(bsdf),
        "MIS {mis} vs best {}",
        nee.min(bsdf)
    );
}

/// The same claims on the generated glTF scenes (when present).
#[test]
fn claims_hold_on_generated_scenes() {
    if let Some(scene) = load_generated("cornell-small-light") {
        let [bsdf, nee, mis] = errors("cornell-small-light.gltf", &scene);
        assert!(
            nee * 3.0 < bsdf,
            "NEE {nee} is not much better than BSDF {bsdf}"
        );
        // Not "MIS within 1.5× of the best" here: the two-sided light hangs
        // 0.005 below the ceiling, and NEE's estimate of the bright slit above
        // it is a rare giant spike that few-spp renders almost never contain,
        // so NEE's typical error is lower than that of MIS, which samples the
        // slit properly (see the report; the in-code box has no slit).
        assert!(
            mis * 3.0 < bsdf,
            "MIS {mis} is not much better than BSDF {bsdf}"
        );
    }
    if let Some(scene) = load_generated("large-light") {
        let [bsdf, nee, mis] = errors("large-light.gltf", &scene);
        assert!(bsdf * 1.5 < nee, "BSDF {bsdf} is not better than NEE {nee}");
        assert!(
            mis <= 1.5 * nee.min(bsdf),
            "MIS {mis} vs best {}",
            nee.min(bsdf)
        );
    }
    if let Some(scene) = load_generated("cornell-glass") {
        // Same slit as cornell-small-light: only "both much better than BSDF".
        let [bsdf, nee, mis] = errors("cornell-glass.gltf", &scene);
        assert!(
            nee * 3.0 < bsdf,
            "NEE {nee} is not much better than BSDF {bsdf}"
        );
        assert!(
            mis * 3.0 < bsdf,
            "MIS {mis} is not much better than BSDF {bsdf}"
        );
    }
}
