//! Numerically hard scenes: no NaN, no infinity, no negative pixel, no panic
//! with any of the three estimators, and convergence where a reference
//! exists (an analytic value, the unscaled scene, the other estimators).
//!
//! Statistics: `RUNS` independent renders per configuration (disjoint seed
//! ranges); per 4×4-pixel block and channel, t = (m₁ − m₂)/√(se₁² + se₂²)
//! (or against an exact value, (m − v)/se). The critical value is the
//! Student-t quantile with RUNS − 1 dof (conservative for Welch's test) at
//! the Šidák-corrected level for all comparisons in this file (`FAMILY`), so
//! the fixed-seed tests never flake; `wrong_expectations_are_rejected`
//! shows that the same comparisons do reject a 25 % error.
//!
//! Scenes are built in code (small, and no files to keep in sync).

mod common;

use common::*;
use glam::{Mat4, Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_integrators::{Image, IntegratorKind};
use lumis_materials::{Bsdf, Material, Rgb};
use lumis_scene::{Camera, Scene};
use statrs::distribution::{ContinuousCDF, StudentsT};

const SIZE: u32 = 16;
const BLOCK: u32 = 4;
const RUNS: u64 = 32;
/// Family-wise level of the whole file.
const ALPHA: f64 = 1e-3;
/// Comparisons (rounded up, which only makes the test more conservative):
/// 2 scaled scenes + 3 integrator pairs + 2 exact-value checks +
/// 2 wrong expectations, each over 16 blocks × 3 channels.
const FAMILY: usize = (2 + 4 + 2 + 2) * 16 * 3;

fn critical_t() -> f64 {
    let per_test = 1.0 - (1.0 - ALPHA).powf(1.0 / FAMILY as f64);
    StudentsT::new(0.0, 1.0, (RUNS - 1) as f64)
        .unwrap()
        .inverse_cdf(1.0 - per_test / 2.0)
}

/// Block statistics over `RUNS` renders with seeds `seed0 + 1 ..= seed0 + RUNS`.
fn stats(
    scene: &Scene,
    kind: IntegratorKind,
    spp: u32,
    depth: u32,
    seed0: u64,
) -> Vec<([f64; 3], [f64; 3])> {
    let runs: Vec<_> = (1..=RUNS)
        .map(|i| {
            let img = render_spp(scene, settings(kind, SIZE, depth, seed0 + i), spp);
            assert_finite(&img, &format!("{kind} seed {}", seed0 + i));
            block_means(&img, BLOCK)
        })
        .collect();
    block_stats(&runs)
}

/// Largest |t| of block means against an exact value per block and channel.
fn max_t_exact(a: &[([f64; 3], [f64; 3])], exact: &[[f64; 3]]) -> f64 {
    let zero: Vec<_> = exact.iter().map(|e| (*e, [0.0; 3])).collect();
    max_block_t(a, &zero, 1.0).0
}

fn all_kinds_finite(scene: &Scene, what: &str, spp: u32) {
    for kind in IntegratorKind::ALL {
        for depth in [1, 2, 8] {
            let img = render_spp(scene, settings(kind, SIZE, depth, 7), spp);
            assert_finite(&img, &format!("{what}, {kind}, depth {depth}"));
        }
    }
}

fn floor_and_camera(mesh: &mut TriangleMesh) -> Camera {
    quad(mesh, -Vec3::Y, Vec3::Z, Vec3::X, 0, "floor");
    Camera::look_at(
        Vec3::new(0.0, 0.5, 3.0),
        Vec3::new(0.0, -0.5, 0.0),
        Vec3::Y,
        45.0,
    )
}

fn white() -> Material {
    diffuse("white", 0.75)
}

/// A square emitter of half-size `half` at height `y` over a floor.
fn emitter_over_floor(half: f32, y: f32, le: f32) -> Scene {
    let mut mesh = TriangleMesh::new();
    let cam = floor_and_camera(&mut mesh);
    quad(
        &mut mesh,
        Vec3::new(0.0, y, 0.0),
        Vec3::X * half,
        Vec3::Z * half,
        1,
        "light",
    );
    Scene::new(
        mesh,
        vec![white(), emitter("light", Rgb::splat(le))],
        vec![],
        cam,
    )
    .unwrap()
}

#[test]
fn tiny_and_huge_emitters() {
    // Scene area ~8; emitter area 4e-6·... : half-size 1e-3 → area 4e-6 (≈ 1e-6 of the scene's), huge radiance.
    let tiny = emitter_over_floor(1e-3, 0.5, 1e6);
    assert_eq!(tiny.lights.num_emissive_triangles(), 2);
    all_kinds_finite(&tiny, "tiny emitter", 4);
    // The seed's "100 times larger and dimmer" taken to 10^4 in area, same power.
    let huge = emitter_over_floor(100.0, 0.98, 1e-4 * 0.25);
    all_kinds_finite(&huge, "huge emitter", 4);
    // The tiny emitter's direct light on the floor below it is still found by NEE.
    let img = render_spp(&tiny, settings(IntegratorKind::Nee, SIZE, 2, 1), 4);
    assert!(
        img.mean().max_element() > 0.0,
        "NEE finds no light from the tiny emitter"
    );
}

/// A big emitter at height `h` over the floor, the camera between them
/// looking straight down at the floor. Direct light only (depth 2): the
/// floor radiance is ρ·L·F with F the form factor of the emitter from the
/// point, F = 1 − O(h / half) ≈ 1.
fn hairs_breadth(h: f32) -> Scene {
    let mut mesh = TriangleMesh::new();
    quad(
        &mut mesh,
        -Vec3::Y,
        Vec3::Z * 2.0,
        Vec3::X * 2.0,
        0,
        "floor",
    );
    quad(
        &mut mesh,
        Vec3::new(0.0, -1.0 + h, 0.0),
        Vec3::X,
        Vec3::Z,
        1,
        "light",
    );
    let cam = Camera::look_at(
        Vec3::new(0.0, -1.0 + 0.5 * h, 0.0),
        Vec3::new(0.0, -2.0, 0.0),
        Vec3::Z,
        10.0,
    );
    Scene::new(
        mesh,
        vec![white(), emitter("light", Rgb::splat(2.0))],
        vec![],
        cam,
    )
    .unwrap()
}

#[test]
fn receiver_a_hairs_breadth_from_an_emitter() {
    // Scene size 2: 1e-5 of it.
    let scene = hairs_breadth(2e-5);
    all_kinds_finite(&scene, "hair's breadth", 4);
    let exact = vec![[0.75 * 2.0; 3]; (SIZE / BLOCK * SIZE / BLOCK) as usize];
    let crit = critical_t();
    // BSDF sampling (and MIS, dominated by it here) see the emitter over the
    // whole hemisphere: low variance, so a tight check of the robust offsets
    // (a self-intersection or a missed emitter would show at once).
    for kind in [IntegratorKind::Bsdf, IntegratorKind::Mis] {
        let s = stats(&scene, kind, 4, 2, 0);
        let t = max_t_exact(&s, &exact);
        // F = 1 − O(1e-5): the exact value is known to far better than the noise.
        assert!(
            t < crit,
            "{kind}: max |t| {t} ≥ {crit} against ρL = 1.5: {:?}",
            s[0]
        );
        let m = s[5].0[0];
        assert!((m - 1.5).abs() < 0.02, "{kind}: {m}");
    }
}

#[test]
fn grazing_and_edge_on_emitters() {
    // Emitter nearly coplanar with the floor (tilted by 1e-4 rad, cosines ~1e-4),
    // beside the region the camera looks at.
    let mut mesh = TriangleMesh::new();
    let cam = floor_and_camera(&mut mesh);
    let tilt = Mat4::from_translation(Vec3::new(0.0, -1.0 + 1e-4, -1.5))
        * Mat4::from_rotation_x(1e-4)
        * Mat4::from_scale(Vec3::new(1.0, 1e-6, 0.4));
    cuboid(&mut mesh, tilt, 1, "grazing light");
    let scene = Scene::new(
        mesh,
        vec![white(), emitter("l", Rgb::splat(5.0))],
        vec![],
        cam,
    )
    .unwrap();
    all_kinds_finite(&scene, "nearly coplanar emitter", 4);

    // An emitter seen exactly edge-on: a quad in the plane x = 0, which
    // contains the camera; a second one in the plane y = 0.5 (the camera's height).
    let mut mesh = TriangleMesh::new();
    let cam = floor_and_camera(&mut mesh);
    quad(
        &mut mesh,
        Vec3::new(0.0, 0.0, -0.5),
        Vec3::Y * 0.5,
        Vec3::Z * 0.5,
        1,
        "edge-on x",
    );
    quad(
        &mut mesh,
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::Z * 0.3,
        Vec3::X * 0.3,
        1,
        "edge-on y",
    );
    let scene = Scene::new(
        mesh,
        vec![white(), emitter("l", Rgb::splat(3.0))],
        vec![],
        cam,
    )
    .unwrap();
    all_kinds_finite(&scene, "edge-on emitter", 4);
}

#[test]
fn glass_slabs_spheres_and_total_internal_reflection() {
    // A glass slab 1e-4 thick over the floor, lit from above.
    let mut mesh = TriangleMesh::new();
    let cam = floor_and_camera(&mut mesh);
    cuboid(
        &mut mesh,
        Mat4::from_translation(Vec3::new(0.0, -0.5, 0.0))
            * Mat4::from_scale(Vec3::new(0.8, 1e-4, 0.8)),
        2,
        "slab",
    );
    quad(
        &mut mesh,
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::X * 0.5,
        Vec3::Z * 0.5,
        1,
        "light",
    );
    let glass = Material::new("glass", Bsdf::dielectric(1.5).unwrap());
    let materials = vec![white(), emitter("l", Rgb::splat(4.0)), glass.clone()];
    let slab = Scene::new(mesh.clone(), materials.clone(), vec![], cam).unwrap();
    all_kinds_finite(&slab, "thin slab", 4);
    // Seen at grazing incidence from beside the slab (total internal reflection inside it).
    let mut grazing = Scene::new(mesh, materials, vec![], Camera::default()).unwrap();
    grazing.camera = Camera::look_at(
        Vec3::new(0.0, -0.5 + 2e-4, 2.0),
        Vec3::new(0.0, -0.5, 0.0),
        Vec3::Y,
        20.0,
    );
    all_kinds_finite(&grazing, "grazing slab", 4);

    // The glass sphere of the Cornell box seen from its centre.
    let mut inside = cornell(Cornell::Glass);
    inside.camera = Camera::look_at(
        Vec3::new(0.3, -0.55, 0.2),
        Vec3::new(0.0, 0.5, -1.0),
        Vec3::Y,
        60.0,
    );
    all_kinds_finite(&inside, "inside a glass sphere", 4);
}

/// Coincident faces (z-fighting: an emitter and a diffuse quad in the same
/// plane, a duplicated emitter), a back-facing emitter, and sliver / zero-area
/// emitting triangles.
fn awkward_emitters() -> Scene {
    awkward_emitters_with(true, true, true)
}

fn awkward_emitters_with(duplicate: bool, coincident_white: bool, slivers: bool) -> Scene {
    let mut mesh = TriangleMesh::new();
    let cam = floor_and_camera(&mut mesh);
    // Ceiling light facing away from the floor (winding normal +y), duplicated,
    // with a coincident diffuse quad.
    quad(
        &mut mesh,
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::Z * 0.7,
        Vec3::X * 0.7,
        1,
        "back-facing light",
    );
    if duplicate {
        quad(
            &mut mesh,
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Z * 0.7,
            Vec3::X * 0.7,
            1,
            "duplicate light",
        );
    }
    if coincident_white {
        quad(
            &mut mesh,
            Vec3::new(0.3, 1.0, 0.0),
            Vec3::X * 0.4,
            Vec3::Z * 0.4,
            0,
            "coincident white",
        );
    }
    // Floor patch coincident with the floor.
    quad(
        &mut mesh,
        Vec3::new(0.2, -1.0, 0.2),
        Vec3::Z * 0.3,
        Vec3::X * 0.3,
        0,
        "floor patch",
    );
    // Sliver and zero-area emitters.
    if !slivers {
        return Scene::new(
            mesh,
            vec![white(), emitter("l", Rgb::new(3.0, 2.0, 1.0))],
            vec![],
            cam,
        )
        .unwrap();
    }
    let o = mesh.add_object("slivers");
    let z = [Vec3::ZERO; 3];
    let uv = [Vec2::ZERO; 3];
    let a = Vec3::new(-0.5, 0.0, 0.0);
    mesh.push_triangle([a, a + Vec3::X, a + Vec3::X * 2.0], z, uv, 1, o)
        .unwrap(); // collinear
    mesh.push_triangle([a, a, a], z, uv, 1, o).unwrap(); // a point
    mesh.push_triangle([a, a + Vec3::X, a + Vec3::new(0.5, 1e-7, 0.0)], z, uv, 1, o)
        .unwrap(); // sliver
    mesh.push_triangle([a, a + Vec3::Z * 1e-30, a + Vec3::X * 1e-30], z, uv, 1, o)
        .unwrap(); // underflowing area
    Scene::new(
        mesh,
        vec![white(), emitter("l", Rgb::new(3.0, 2.0, 1.0))],
        vec![],
        cam,
    )
    .unwrap()
}

/// 10^4 emitting triangles under the ceiling with powers spanning 12 orders
/// of magnitude (radiance 10^-6 … 10^6, log-uniform).
fn many_lights() -> Scene {
    let mut mesh = TriangleMesh::new();
    let cam = floor_and_camera(&mut mesh);
    let n = 100;
    let cell = 2.0 / n as f32;
    let o = mesh.add_object("lights");
    let z = [Vec3::ZERO; 3];
    let uv = [Vec2::ZERO; 3];
    let mut materials = vec![white()];
    for k in 0..13 {
        materials.push(emitter(
            &format!("1e{}", k - 6),
            Rgb::splat(10f32.powi(k - 6)),
        ));
    }
    for i in 0..n {
        for j in 0..n {
            let p = Vec3::new(-1.0 + i as f32 * cell, 1.0, -1.0 + j as f32 * cell);
            // A deterministic scramble of the 13 radiance levels.
            let m = 1 + ((i * 7 + j * 13 + i * j) % 13) as u32;
            mesh.push_triangle([p, p + Vec3::X * cell, p + Vec3::Z * cell], z, uv, m, o)
                .unwrap();
        }
    }
    let s = Scene::new(mesh, materials, vec![], cam).unwrap();
    assert_eq!(s.lights.num_emissive_triangles(), n * n);
    s
}

#[test]
fn awkward_emitters_no_nan_and_estimators_agree() {
    let crit = critical_t();
    // With coincident faces (a duplicated emitter, a white quad in the
    // emitter's plane) the scene is ill-defined: the BVH reports either face
    // to a BSDF ray, while a shadow ray towards a sampled point on either copy
    // is unoccluded, so NEE counts both copies of the light (2x its
    // radiance) and ignores the coincident white quad. pbrt and Mitsuba
    // behave alike; only finiteness is required there.
    all_kinds_finite(&awkward_emitters(), "coincident faces", 4);
    // Back-facing emitter, coincident floor patch (same material as the
    // floor), sliver and zero-area emitters: well-defined, so all three agree.
    let scene = awkward_emitters_with(false, false, true);
    all_kinds_finite(&scene, "awkward emitters", 4);
    let mis = stats(&scene, IntegratorKind::Mis, 8, 4, 0);
    for kind in [IntegratorKind::Bsdf, IntegratorKind::Nee] {
        let other = stats(&scene, kind, 8, 4, 100);
        let t = max_block_t(&other, &mis, 1.0).0;
        assert!(
            t < crit,
            "awkward emitters: {kind} vs MIS: max |t| {t} ≥ {crit}"
        );
    }
}

#[test]
fn many_lights_twelve_orders() {
    let crit = critical_t();
    let scene = many_lights();
    all_kinds_finite(&scene, "10^4 emitters", 2);
    // BSDF sampling has enormous variance here (the brightest triangles carry
    // all the power): compare NEE with MIS, both power-proportional.
    let mis = stats(&scene, IntegratorKind::Mis, 8, 3, 0);
    let nee = stats(&scene, IntegratorKind::Nee, 8, 3, 100);
    let t = max_block_t(&nee, &mis, 1.0).0;
    assert!(t < crit, "many lights: NEE vs MIS: max |t| {t} ≥ {crit}");
}

/// `scene` with every position and the camera position multiplied by `s`
/// (a uniform scale of the whole scene; the camera's orientation and field
/// of view are unchanged).
fn scaled(scene: &Scene, s: f32) -> Scene {
    let mut mesh = scene.mesh.clone();
    for p in &mut mesh.positions {
        *p *= s;
    }
    let mut cam = scene.camera.clone();
    cam.position *= s;
    Scene::new(mesh, scene.materials.clone(), scene.textures.clone(), cam).unwrap()
}

#[test]
fn scaled_scenes_match_the_unscaled_one() {
    let crit = critical_t();
    let base = cornell(Cornell::SmallLight { half: 0.2 });
    let reference = stats(&base, IntegratorKind::Mis, 8, 5, 0);
    for (i, s) in [1e-3f32, 1e5].into_iter().enumerate() {
        let sc = scaled(&base, s);
        let st = stats(&sc, IntegratorKind::Mis, 8, 5, 100 * (i as u64 + 1));
        let t = max_block_t(&st, &reference, 1.0).0;
        assert!(t < crit, "scale {s}: max |t| {t} ≥ {crit}");
        // Every estimator renders the scaled scenes without NaN.
        all_kinds_finite(&sc, &format!("Cornell ×{s}"), 2);
    }
}

#[test]
fn wrong_expectations_are_rejected() {
    let crit = critical_t();
    // 1. The scaled-scene comparison rejects a 25 % brighter reference.
    let base = cornell(Cornell::SmallLight { half: 0.2 });
    let reference = stats(&base, IntegratorKind::Mis, 8, 5, 0);
    let sc = stats(&scaled(&base, 1e5), IntegratorKind::Mis, 8, 5, 100);
    let t = max_block_t(&sc, &reference, 1.25).0;
    assert!(
        t >= crit,
        "a 25 % error was not rejected: max |t| {t} < {crit}"
    );
    // 2. The hair's-breadth exact value rejects ρL × 1.25 (hence also a
    //    self-intersecting floor, which would darken it).
    let scene = hairs_breadth(2e-5);
    let s = stats(&scene, IntegratorKind::Mis, 4, 2, 0);
    let wrong = vec![[0.75 * 2.0 * 1.25; 3]; s.len()];
    let t = max_t_exact(&s, &wrong);
    assert!(
        t >= crit,
        "a wrong exact value was not rejected: max |t| {t} < {crit}"
    );
}

#[test]
fn extreme_radiance_and_tiny_geometry_stay_finite() {
    // Radiance near the loaders' cap, a receiver 1e-5 from it, 1e-30-sized
    // scene: products must not overflow to infinity or underflow to NaN.
    for (le, size) in [(1e20f32, 1.0f32), (1e6, 1e-30), (1e-30, 1e15)] {
        let scene = scaled(&emitter_over_floor(0.5, 0.0, le), size);
        for kind in IntegratorKind::ALL {
            let img: Image = render_spp(&scene, settings(kind, 8, 4, 3), 2);
            for (i, p) in img.pixels.iter().enumerate() {
                assert!(
                    p.is_finite() && p.min_element() >= 0.0,
                    "Le {le}, size {size}, {kind}: pixel {i} = {p:?}"
                );
            }
        }
    }
}
