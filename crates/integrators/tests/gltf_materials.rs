//! The path loop on glTF material inputs (SCENES.md, Materials).
//!
//! 1. Alpha: a checker-masked plane (MASK, a 2×2 checker alpha, bilinear:
//!    exactly half of it is cut out, by symmetry) and a BLEND plane (alpha
//!    0.3) between a diffuse floor and a constant environment pass exactly
//!    the transparent fraction of the light: the floor seen straight down
//!    over a whole number of checker periods averages ρ·L·(f + (1 − f)·ε),
//!    ε the environment's part outside the finite plane (≈ 1e-4), for the
//!    NEE, BSDF and MIS estimators alike.
//! 2. Bias: one scene using every new input — the layered metallic-roughness
//!    BSDF with COLOR_0 and a metallic-roughness texture on TEXCOORD_1
//!    through KHR_texture_transform, a normal-mapped metal with MikkTSpace
//!    tangents, a MASK cut-out, a BLEND sheet, rough glass, an emissive
//!    texture — rendered by bsdf, nee and mis: the three converge to one
//!    image (block t-test, Šidák-corrected as in `unbiased.rs`), and the same
//!    test rejects NEE with a deliberately wrong light pdf.
//!
//! 3. An emissive texture is radiance per texel for light samples and BSDF
//!    hits alike (a floor just under one white texel of a black light).
//!
//! Every statistic has a fixed seed; the family-wise level is 1e-3.

mod common;
#[path = "../../scene/tests/common/gltf_build.rs"]
mod gltf_build;

use common::*;
use gltf_build::{gltf_nodes, png_rgba, quad};
use lumis_integrators::{Bias, IntegratorKind};
use lumis_scene::{Environment, LoadOptions, Scene};
use statrs::distribution::{ContinuousCDF, StudentsT};

const ALPHA: f64 = 1e-3;
const RUNS: u64 = 16;
const SIZE: u32 = 32;
const BLOCK: u32 = 8;
/// Comparisons: 2 alpha scenes × 3 estimators; 3 pairs on the emissive
/// texture; 3 pairs + 1 rejection, each over 16 blocks × 3 channels.
const FAMILY: usize = 2 * 3 + 3 + 4 * 16 * 3;

fn critical_t() -> f64 {
    let per_test = 1.0 - (1.0 - ALPHA).powf(1.0 / FAMILY as f64);
    let t = StudentsT::new(0.0, 1.0, (RUNS - 1) as f64).unwrap();
    t.inverse_cdf(1.0 - per_test / 2.0)
}

fn load_json(name: &str, json: &str) -> Scene {
    let dir = std::env::temp_dir().join(format!("lumis-int-gltfmat-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.gltf"));
    std::fs::write(&p, json).unwrap();
    lumis_scene::load(&p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// A camera node at `t` with rotation quaternion `q` (camera 0).
fn camera_node(t: [f32; 3], q: [f32; 4]) -> String {
    format!(r#"{{"name": "cam", "camera": 0, "translation": {t:?}, "rotation": {q:?}}}"#)
}

fn cameras(yfov: f32) -> String {
    format!(
        r#""cameras": [{{"type": "perspective", "perspective": {{"yfov": {yfov}, "aspectRatio": 1.0, "znear": 0.001}}}}],"#
    )
}

/// Floor (y = 0, ρ = 0.5), a plane at y = 1 of material `plane`, a
/// constant environment of radiance 1; the camera at y = 0.5 looks straight
/// down and sees the floor square [−1, 1]², 8 × 8 checker periods.
fn alpha_scene(plane: &str) -> Scene {
    let mats = format!(
        r#"{{"name": "floor", "pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0}},
            "extensions": {{"KHR_materials_specular": {{"specularFactor": 0}}}}}},
        {plane}"#
    );
    let floor = quad([0.0; 3], [0.0, 0.0, 50.0], [50.0, 0.0, 0.0], 1.0, 0);
    // Half-size 100, checker period 0.25: uv spans 800 periods.
    let sheet = quad(
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 100.0],
        [100.0, 0.0, 0.0],
        800.0,
        1,
    );
    let checker = png_rgba(
        2,
        2,
        &[
            [128, 128, 128, 0],
            [128, 128, 128, 255],
            [128, 128, 128, 255],
            [128, 128, 128, 0],
        ],
    );
    let top = format!(
        r#""extensionsUsed": ["KHR_materials_specular"], {}"#,
        cameras(2.0 * 2f32.atan())
    );
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let cam = camera_node([0.0, 0.5, 0.0], [-h, 0.0, 0.0, h]);
    let json = gltf_nodes(&[floor, sheet], &mats, &[checker], &[], &top, &[&cam]);
    let mut s = load_json("alpha", &json);
    s.set_environment(Some(Environment::constant(glam::Vec3::ONE)));
    s
}

/// Mean over the image and its standard error over `RUNS` seeds.
fn mean_over_runs(scene: &Scene, kind: IntegratorKind, spp: u32, depth: u32) -> (f64, f64) {
    let means: Vec<f64> = (1..=RUNS)
        .map(|seed| {
            let img = render_spp(
                scene,
                settings(kind, SIZE, depth, seed * 104729 + kind as u64),
                spp,
            );
            assert_finite(&img, "alpha render");
            mean_se(&img).0
        })
        .collect();
    let n = means.len() as f64;
    let m = means.iter().sum::<f64>() / n;
    let var = means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

#[test]
fn masked_and_blended_planes_pass_the_transparent_fraction() {
    let crit = critical_t();
    let eps = 1.0 / (1.0 + 100.0f64 * 100.0);
    for (plane, f) in [
        (
            r#"{"name": "mask", "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": true,
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}}"#,
            0.5,
        ),
        (
            r#"{"name": "blend", "alphaMode": "BLEND",
                "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 0.3], "metallicFactor": 0}}"#,
            0.7,
        ),
    ] {
        let s = alpha_scene(plane);
        let want = 0.5 * (f + (1.0 - f) * eps);
        for kind in IntegratorKind::ALL {
            let (m, se) = mean_over_runs(&s, kind, 4, 2);
            let t = (m - want) / se;
            println!("{plane:.30}… {kind}: {m:.5} ± {se:.5}, want {want:.5}, t = {t:.2}");
            assert!(
                t.abs() < crit,
                "{kind}: {m} ± {se}, expected {want} (|t| = {:.2} ≥ {crit:.2})",
                t.abs()
            );
            assert!(se < 0.01 * want, "{kind}: too noisy to tell ({se})");
        }
    }
}

/// An emissive texture is radiance per texel for light samples and BSDF
/// hits alike (black texels included): a diffuse floor 0.05 below a light
/// quad whose texture is white in one texel and black elsewhere, seen just
/// under the white texel, where nearly the whole hemisphere is that texel.
/// A light sample that used the texture's mean (0.25) would be 4× too dark.
#[test]
fn emissive_texture_is_per_texel_for_every_estimator() {
    let mats = r#"{"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0}}},
        {"name": "light", "emissiveFactor": [1, 1, 1], "emissiveTexture": {"index": 0},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0}},
            "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}}"#;
    let floor = quad([0.0; 3], [0.0, 0.0, 2.0], [2.0, 0.0, 0.0], 1.0, 0);
    // uv = ((1 + z)/2, (1 − x)/2): (x, z) = (0.5, 0.5) is texel (1, 0).
    let light = quad([0.0, 0.05, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 1.0, 1);
    let tex = png_rgba(
        2,
        2,
        &[
            [0, 0, 0, 255],
            [255, 255, 255, 255],
            [0, 0, 0, 255],
            [0, 0, 0, 255],
        ],
    );
    let top = format!(
        r#""extensionsUsed": ["KHR_materials_specular"], {}"#,
        cameras(2.0 * 2f32.atan())
    );
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let cam = camera_node([0.5, 0.025, 0.5], [-h, 0.0, 0.0, h]);
    let s = load_json(
        "emtex",
        &gltf_nodes(&[floor, light], mats, &[tex], &[], &top, &[&cam]),
    );
    let crit = critical_t();
    let m = IntegratorKind::ALL.map(|k| mean_over_runs(&s, k, 4, 2));
    println!("emissive texture: bsdf/nee/mis {m:?}");
    // Nearly the whole hemisphere is the white texel: ρ·L·(most of 1).
    assert!(m[0].0 > 0.4, "{m:?}");
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let t = (m[i].0 - m[j].0).abs() / (m[i].1.powi(2) + m[j].1.powi(2)).sqrt();
        assert!(
            t < crit,
            "{} vs {}: {m:?} (|t| = {t:.2} ≥ {crit:.2})",
            IntegratorKind::ALL[i],
            IntegratorKind::ALL[j]
        );
    }
}

/// The scene with every new input (see the module docs).
fn everything_scene(light_y: f32, drop: &[usize]) -> Scene {
    let mats = r#"{"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0.3,
            "roughnessFactor": 1.0,
            "metallicRoughnessTexture": {"index": 0, "extensions": {"KHR_texture_transform": {"offset": [0.1, 0.2], "rotation": 0.5, "scale": [3, 2], "texCoord": 1}}}}},
        {"name": "bumpy metal", "normalTexture": {"index": 1, "scale": 0.8},
            "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.7, 0.4, 1], "metallicFactor": 1, "roughnessFactor": 0.4}},
        {"name": "leaf", "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": true,
            "pbrMetallicRoughness": {"baseColorTexture": {"index": 2}, "metallicFactor": 0, "roughnessFactor": 0.7}},
        {"name": "veil", "alphaMode": "BLEND", "doubleSided": true,
            "pbrMetallicRoughness": {"baseColorFactor": [0.3, 0.6, 0.9, 0.5], "metallicFactor": 0, "roughnessFactor": 0.5}},
        {"name": "rough glass", "pbrMetallicRoughness": {"metallicFactor": 0, "roughnessFactor": 0.3},
            "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1.5}}},
        {"name": "light", "emissiveFactor": [1, 1, 1], "emissiveTexture": {"index": 3},
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4}, "KHR_materials_specular": {"specularFactor": 0}},
            "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}}"#;
    // Metallic (B) and roughness (G) vary per texel.
    let mr = png_rgba(
        2,
        2,
        &[
            [0, 60, 255, 255],
            [0, 200, 40, 255],
            [0, 120, 0, 255],
            [0, 255, 160, 255],
        ],
    );
    // Tilted normals, a different one per texel.
    let nm = png_rgba(
        2,
        2,
        &[
            [170, 128, 230, 255],
            [100, 150, 240, 255],
            [128, 90, 235, 255],
            [150, 160, 220, 255],
        ],
    );
    let leaf = png_rgba(
        2,
        2,
        &[
            [40, 200, 60, 0],
            [40, 200, 60, 255],
            [200, 180, 40, 255],
            [40, 200, 60, 0],
        ],
    );
    // Emissive texture with a black texel.
    let glow = png_rgba(
        2,
        2,
        &[
            [255, 255, 255, 255],
            [0, 0, 0, 255],
            [255, 180, 90, 255],
            [90, 140, 255, 255],
        ],
    );
    let mut floor = quad([0.0; 3], [0.0, 0.0, 2.0], [2.0, 0.0, 0.0], 1.0, 0);
    floor.colors = vec![
        [1.0, 0.6, 0.6, 1.0],
        [0.6, 1.0, 0.6, 1.0],
        [0.6, 0.6, 1.0, 1.0],
        [1.0, 1.0, 1.0, 1.0],
    ];
    floor.uv1 = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let wall = quad([0.0, 1.0, -1.0], [1.5, 0.0, 0.0], [0.0, 1.0, 0.0], 2.0, 1);
    let leaf_q = quad([-0.5, 0.5, 0.2], [0.4, 0.0, 0.0], [0.0, 0.4, 0.0], 3.0, 2);
    let veil = quad([0.4, 0.6, 0.4], [0.3, 0.0, 0.0], [0.0, 0.5, 0.0], 1.0, 3);
    let glass = quad([0.0, 0.3, 0.8], [0.3, 0.0, 0.0], [0.0, 0.2, -0.1], 1.0, 4);
    // The light above the wall's top (y = 2): see `emitter_back_beside_metal`.
    let light = quad(
        [0.0, light_y, 0.0],
        [0.5, 0.0, 0.0],
        [0.0, 0.0, 0.5],
        1.0,
        5,
    );
    let top = format!(
        r#""extensionsUsed": ["KHR_materials_specular", "KHR_texture_transform", "KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_emissive_strength"], {}"#,
        cameras(1.0)
    );
    let cam = camera_node([0.0, 0.9, 2.6], [0.0, 0.0, 0.0, 1.0]);
    let prims: Vec<_> = [floor, wall, leaf_q, veil, glass, light]
        .into_iter()
        .enumerate()
        .filter(|(i, _)| !drop.contains(i))
        .map(|(_, p)| p)
        .collect();
    let json = gltf_nodes(&prims, mats, &[mr, nm, leaf, glow], &[], &top, &[&cam]);
    let s = load_json("everything", &json);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert!(!s.mesh.attributes.tangents.is_empty() || drop.contains(&1));
    s
}

fn runs(scene: &Scene, kind: IntegratorKind, bias: Bias, spp: u32) -> Runs {
    (1..=RUNS)
        .map(|seed| {
            let s = settings(kind, SIZE, 5, seed * 7919 + kind as u64);
            let img = render_with(scene, s, spp, |r| r.set_bias(bias));
            assert_finite(&img, "gltf materials render");
            block_means(&img, BLOCK)
        })
        .collect()
}

/// The three estimators on `scene`: the largest block |t| of each pair.
/// Block means of each run.
type Runs = Vec<Vec<[f64; 3]>>;

fn pair_t(scene: &Scene, spp: u32) -> ([f64; 3], [Runs; 3]) {
    let all = IntegratorKind::ALL.map(|k| runs(scene, k, Bias::None, spp));
    let mut ts = [0.0; 3];
    for (n, (i, j)) in [(0, 1), (0, 2), (1, 2)].into_iter().enumerate() {
        let (t, b, c) = max_block_t(&block_stats(&all[i]), &block_stats(&all[j]), 1.0);
        println!(
            "{} vs {}: max |t| = {t:.2} at block {b} channel {c}",
            IntegratorKind::ALL[i],
            IntegratorKind::ALL[j]
        );
        ts[n] = t;
    }
    (ts, all)
}

#[test]
fn every_new_input_bsdf_nee_mis_agree_and_a_wrong_estimate_is_rejected() {
    let scene = everything_scene(2.5, &[]);
    let crit = critical_t();
    let (ts, all) = pair_t(&scene, 8);
    assert!(
        ts.iter().all(|&t| t < crit),
        "estimators disagree: {ts:?} (critical {crit:.2})"
    );
    // NEE whose light samples are 25 % too bright (a light pdf 20 % too low).
    let wrong = runs(
        &scene,
        IntegratorKind::Nee,
        Bias::ScaleLightSample { permille: 250 },
        8,
    );
    let t = max_block_t(&block_stats(&all[1]), &block_stats(&wrong), 1.0).0;
    println!("nee vs nee with light samples 25 % too bright: max |t| = {t:.2}");
    assert!(
        t >= crit,
        "the wrong estimate was not detected ({t:.2} < {crit:.2})"
    );
}

/// Found while writing the test above (not a material input): a rough
/// metal wall whose top rises beside and above a two-sided emitter quad
/// (points that see the emitter's back) makes bsdf and nee disagree
/// (max |t| ≈ 61 at 32 spp with only the wall and the light; the same with
/// the seed's area sampling and power selection). Ignored.
///
/// Diagnosis (lead, after the merge): not a bias but the block t-test's blind
/// spot. In the worst block BSDF sampling scored exactly 0 in all 16 × 32
/// samples per pixel, and NEE a mean of 1.9e-5 with a standard error of
/// 1e-7: the light's top is seen edge-on from the wall above it, which BSDF
/// sampling almost never reaches, so its runs have no spread and the t
/// statistic divides NEE's own tiny error into its tiny mean. The
/// contribution is 2e-5 of the brightest block's. NEE and MIS agree there
/// (|t| 1.7). A test of this configuration needs a floor under the zero-
/// variance side (as `cargo xtask render` floors by the reference's
/// variance), not more samples.
#[test]
#[ignore]
fn emitter_back_beside_metal() {
    let scene = everything_scene(1.9, &[0, 2, 3, 4]);
    let (ts, _) = pair_t(&scene, 32);
    let crit = critical_t();
    assert!(
        ts.iter().all(|&t| t < crit),
        "estimators disagree: {ts:?} (critical {crit:.2})"
    );
}
