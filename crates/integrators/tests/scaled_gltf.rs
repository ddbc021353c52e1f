//! A whole glTF scene scaled by 1e-3 and by 1e5 renders the same image as the
//! unscaled one ("hard cases": self-intersection avoidance must not depend on
//! a fixed epsilon, and a camera node's scale must not change the view).
//!
//! The scaled scenes go through the real loader: `scenes/cornell-small-light.gltf`
//! is read as JSON, a new root node with `"scale": [s, s, s]` is given every old
//! root (the camera node included) as children, and the result is written to a
//! temporary file and loaded with [`lumis_scene::load`]. Radiance does not
//! depend on the scene's size, so the expected image is the unscaled one.
//!
//! Statistics: `RUNS` independent MIS renders per scene (disjoint seed
//! ranges); per `BLOCK`×`BLOCK`-pixel block and channel, Welch's
//! t = (m₁ − m₂)/√(se₁² + se₂²) on the per-seed block means. The critical
//! value is the Student-t quantile with RUNS − 1 degrees of freedom (the
//! smallest Welch–Satterthwaite dof possible, so conservative) at the
//! Šidák-corrected level for every comparison in this file (`FAMILY`): the
//! fixed-seed test never flakes, and `wrong_expectations_are_rejected` shows
//! that the same comparison rejects a 20 % error and a doubled emitter.

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::*;
use lumis_integrators::IntegratorKind;
use lumis_scene::{LoadOptions, Scene};
use serde_json::Value;
use statrs::distribution::{ContinuousCDF, StudentsT};

const SIZE: u32 = 24;
const BLOCK: u32 = 6;
const SPP: u32 = 16;
const DEPTH: u32 = 5;
const RUNS: u64 = 32;
const BLOCKS: usize = ((SIZE / BLOCK) * (SIZE / BLOCK)) as usize;
/// Family-wise level of the whole file.
const ALPHA: f64 = 1e-3;
/// Comparisons: 2 scaled scenes + 2 wrong expectations, each over every
/// block and channel.
const FAMILY: usize = (2 + 2) * BLOCKS * 3;
/// The two scales of the issue.
const SCALES: [f64; 2] = [1e-3, 1e5];

type Stats = Vec<([f64; 3], [f64; 3])>;

fn critical_t() -> f64 {
    let per_test = 1.0 - (1.0 - ALPHA).powf(1.0 / FAMILY as f64);
    StudentsT::new(0.0, 1.0, (RUNS - 1) as f64)
        .unwrap()
        .inverse_cdf(1.0 - per_test / 2.0)
}

fn source() -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/cornell-small-light.gltf");
    if path.exists() {
        Some(path)
    } else {
        println!("note: {} is absent, skipped", path.display());
        None
    }
}

/// The document with a new root node scaling the whole scene by `s`, and the
/// emissive strength of every emissive material multiplied by `emission`.
/// The new node is appended last, so every old node keeps its index (the
/// loader picks the camera of the lowest-index node).
fn rewrite(doc: &Value, s: f64, emission: f64) -> Value {
    let mut doc = doc.clone();
    let scene = doc["scene"].as_u64().unwrap_or(0) as usize;
    let roots = doc["scenes"][scene]["nodes"].clone();
    assert!(
        roots.as_array().is_some_and(|r| !r.is_empty()),
        "scene has no roots"
    );
    let nodes = doc["nodes"].as_array_mut().expect("nodes");
    let new_root = nodes.len();
    nodes.push(serde_json::json!({
        "name": "uniform scale",
        "scale": [s, s, s],
        "children": roots,
    }));
    doc["scenes"][scene]["nodes"] = serde_json::json!([new_root]);
    if emission != 1.0 {
        let mut changed = 0;
        for m in doc["materials"].as_array_mut().expect("materials") {
            // `pointer_mut`, not `IndexMut`: indexing would insert nulls
            // into the materials without the extension.
            let strength =
                m.pointer_mut("/extensions/KHR_materials_emissive_strength/emissiveStrength");
            if let Some(strength) = strength {
                let v = strength.as_f64().expect("emissiveStrength is a number");
                *strength = serde_json::json!(v * emission);
                changed += 1;
            }
        }
        assert!(changed > 0, "no emissive strength to change");
    }
    doc
}

/// Writes `doc` to a uniquely named temporary file, loads it, removes the file.
fn load_json(doc: &Value, tag: &str) -> Scene {
    let path = std::env::temp_dir().join(format!(
        "lumis-scaled-gltf-{}-{tag}.gltf",
        std::process::id()
    ));
    std::fs::write(&path, serde_json::to_vec(doc).unwrap()).expect("write temp glTF");
    let scene = lumis_scene::load(&path, &LoadOptions::default());
    let _ = std::fs::remove_file(&path);
    scene.unwrap_or_else(|e| panic!("{tag}: {e}"))
}

/// Block statistics over `RUNS` MIS renders with seeds `seed0 + 1 ..= seed0 + RUNS`.
fn stats(scene: &Scene, seed0: u64, what: &str) -> Stats {
    let runs: Vec<_> = (1..=RUNS)
        .map(|i| {
            let s = settings(IntegratorKind::Mis, SIZE, DEPTH, seed0 + i);
            let img = render_spp(scene, s, SPP);
            assert_finite(&img, &format!("{what} seed {}", seed0 + i));
            block_means(&img, BLOCK)
        })
        .collect();
    block_stats(&runs)
}

/// The source document, its unscaled scene and that scene's statistics,
/// shared by both tests (computed once).
fn reference() -> Option<&'static (Value, Scene, Stats)> {
    static REF: OnceLock<Option<(Value, Scene, Stats)>> = OnceLock::new();
    REF.get_or_init(|| {
        let path = source()?;
        let text = std::fs::read_to_string(&path).expect("read glTF");
        let doc: Value = serde_json::from_str(&text).expect("glTF is JSON");
        let scene =
            lumis_scene::load(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let st = stats(&scene, 0, "unscaled");
        Some((doc, scene, st))
    })
    .as_ref()
}

#[test]
fn scaled_scenes_match_unscaled() {
    let Some((doc, base, base_stats)) = reference() else {
        return;
    };
    let crit = critical_t();
    for (k, &s) in SCALES.iter().enumerate() {
        let scene = load_json(&rewrite(doc, s, 1.0), &format!("s{s:e}"));

        // The camera node's scale moves its position but not the view.
        let (c0, c) = (&base.camera, &scene.camera);
        let expected = c0.position * s as f32;
        let tol = 1e-5 * expected.length().max(s as f32);
        assert!(
            (c.position - expected).length() <= tol,
            "s = {s:e}: camera at {:?}, expected {expected:?}",
            c.position
        );
        assert!(
            c.forward.dot(c0.forward) > 1.0 - 1e-6 && c.up.dot(c0.up) > 1.0 - 1e-6,
            "s = {s:e}: camera turned: forward {:?} up {:?} vs {:?} {:?}",
            c.forward,
            c.up,
            c0.forward,
            c0.up
        );
        assert!(
            (c.yfov - c0.yfov).abs() <= 1e-6 * c0.yfov,
            "s = {s:e}: yfov {} vs {}",
            c.yfov,
            c0.yfov
        );
        assert_eq!(c.aspect, c0.aspect, "s = {s:e}: aspect");

        let st = stats(&scene, 1000 * (k as u64 + 1), &format!("s = {s:e}"));
        let t = max_block_t(&st, base_stats, 1.0).0;
        println!("s = {s:e}: max |t| = {t:.3} (critical {crit:.3})");
        assert!(
            t < crit,
            "s = {s:e}: image differs from the unscaled one, max |t| = {t} ≥ {crit}"
        );
    }
}

/// The comparison can fail: it rejects the unscaled image × 1.2 as the
/// expectation of the 1e-3 scene, and a 1e5 scene whose emitter is twice as
/// strong (edited in the JSON) against the unscaled image.
#[test]
fn wrong_expectations_are_rejected() {
    let Some((doc, _, base_stats)) = reference() else {
        return;
    };
    let crit = critical_t();

    let small = load_json(&rewrite(doc, SCALES[0], 1.0), "wrong-expectation");
    // Seeds disjoint from every other render in this file.
    let st = stats(&small, 10_000, "s = 1e-3 (wrong expectation)");
    let t = max_block_t(&st, base_stats, 1.2).0;
    println!("1e-3 vs 1.2 × unscaled: max |t| = {t:.3} (critical {crit:.3})");
    assert!(t > crit, "1.2 × unscaled not rejected: max |t| = {t}");

    let bright = load_json(&rewrite(doc, SCALES[1], 2.0), "doubled-emitter");
    let st = stats(&bright, 20_000, "s = 1e5, doubled emitter");
    let t = max_block_t(&st, base_stats, 1.0).0;
    println!("1e5 with doubled emitter vs unscaled: max |t| = {t:.3} (critical {crit:.3})");
    assert!(t > crit, "doubled emitter not rejected: max |t| = {t}");
}

/// Through the loader, a scene scaled beyond the reliable range carries a
/// warning (the CLI prints it) instead of rendering a silent black image,
/// and one inside it carries none.
#[test]
fn loaded_scenes_outside_the_reliable_range_get_a_warning() {
    let Some(path) = source() else { return };
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    for (s, warned) in [(1e-14, true), (1e-6, false), (1e8, false), (1e14, true)] {
        let scene = load_json(&rewrite(&doc, s, 1.0), &format!("warn{s:e}"));
        let has = scene
            .warnings
            .iter()
            .any(|w| w.contains("f32 ray intersection"));
        assert_eq!(has, warned, "scale {s}: {:?}", scene.warnings);
    }
}
