//! Punctual lights and the environment in the path loop: closed-form cases
//! and the agreement of BSDF sampling, NEE and MIS under an environment map.
//!
//! Tolerances: Z = 5 standard errors per check (two-sided p ≈ 6e-7; the
//! file makes < 60 checks, so a false failure has probability < 1e-4),
//! plus a stated slack where the scene deviates from the formula.

mod common;

use common::*;
use glam::Vec3;
use lumis_geometry::TriangleMesh;
use lumis_integrators::{Image, IntegratorKind, UNBOUNDED_DEPTH};
use lumis_materials::{Bsdf, Material, Rgb};
use lumis_scene::punctual_light::{DirectionalLight, PointLight, SpotLight};
use lumis_scene::{Camera, Environment, PunctualLight, Scene};

const Z: f64 = 5.0;
const PI: f64 = std::f64::consts::PI;

fn check(what: &str, image: &Image, expected: f64, rel_slack: f64) {
    assert_finite(image, what);
    let (m, se) = mean_se(image);
    let tol = Z * se + rel_slack * expected.abs() + 1e-9;
    println!("{what}: mean {m:.6} ± {se:.6}, expected {expected:.6}");
    assert!(
        (m - expected).abs() <= tol,
        "{what}: mean {m} differs from {expected} by more than {tol} (se {se})"
    );
}

/// A horizontal Lambertian square of albedo `albedo`, half side 20, at y = 0, facing +Y,
/// with extra quads `extra` (center, u, v) of the same material; camera at
/// `target + (0, 0.5, 0)` looking down at `target` with a 0.2° field of view.
fn plane_scene(albedo: f32, target: Vec3, extra: &[(Vec3, Vec3, Vec3)]) -> Scene {
    let mut mesh = TriangleMesh::new();
    quad(
        &mut mesh,
        Vec3::ZERO,
        Vec3::Z * 20.0,
        Vec3::X * 20.0,
        0,
        "floor",
    );
    for (i, &(c, u, v)) in extra.iter().enumerate() {
        quad(&mut mesh, c, u, v, 0, &format!("occluder {i}"));
    }
    let materials = vec![Material::new(
        "white",
        Bsdf::diffuse(Rgb::splat(albedo)).unwrap(),
    )];
    let camera = Camera::look_at(target + Vec3::new(0.0, 0.5, 0.0), target, Vec3::Z, 0.2);
    Scene::new(mesh, materials, vec![], camera).unwrap()
}

fn with_lights(mut scene: Scene, lights: Vec<PunctualLight>) -> Scene {
    scene.punctual = lights;
    scene.rebuild_light_selector();
    scene
}

/// E = I cos θ / d² on a Lambertian plane: L = a/π · E (NEE and MIS); BSDF sampling
/// never sees the point light.
#[test]
fn point_light_on_a_lambertian_plane() {
    let (a, i) = (0.7f32, 2.0f32);
    let target = Vec3::new(0.6, 0.0, 0.0);
    let light = Vec3::new(0.0, 1.0, 0.0);
    let scene = with_lights(
        plane_scene(a, target, &[]),
        vec![PunctualLight::Point(PointLight {
            position: light,
            intensity: Rgb::splat(i),
        })],
    );
    let d = light - target;
    let e = i as f64 * (d.y / d.length()) as f64 / d.length_squared() as f64;
    for kind in [IntegratorKind::Nee, IntegratorKind::Mis] {
        let img = render_spp(&scene, settings(kind, 8, 2, 1), 4);
        check(
            &format!("point light, {kind}"),
            &img,
            a as f64 / PI * e,
            2e-3,
        );
    }
    let img = render_spp(&scene, settings(IntegratorKind::Bsdf, 8, 2, 1), 4);
    check("point light, bsdf", &img, 0.0, 0.0);
}

/// The spot's falloff t² across its cone, at points at angle α from the axis:
/// E = I t(α)² cos³α for a spot at height 1 pointing straight down.
#[test]
fn spot_falloff_across_the_cone() {
    let (a, i) = (0.5f32, 3.0f32);
    let (inner, outer) = (20f32.to_radians(), 30f32.to_radians());
    for alpha_deg in [0.0f32, 10.0, 22.0, 25.0, 28.0, 33.0] {
        let alpha = alpha_deg.to_radians();
        let target = Vec3::new(alpha.tan(), 0.0, 0.0);
        let scene = with_lights(
            plane_scene(a, target, &[]),
            vec![PunctualLight::Spot(SpotLight {
                position: Vec3::Y,
                direction: -Vec3::Y,
                intensity: Rgb::splat(i),
                cos_inner: inner.cos(),
                cos_outer: outer.cos(),
            })],
        );
        let t = ((alpha.cos() - outer.cos()) / (inner.cos() - outer.cos())).clamp(0.0, 1.0) as f64;
        let e = i as f64 * t * t * (alpha.cos() as f64).powi(3);
        let img = render_spp(&scene, settings(IntegratorKind::Mis, 8, 2, 2), 4);
        // The 0.2° view spans ±0.002 in x: the falloff's slope (up to ~8 per unit) moves the mean by < 1 %.
        check(
            &format!("spot at {alpha_deg}°"),
            &img,
            a as f64 / PI * e,
            1e-2,
        );
    }
}

/// A directional light at 45° casts the shadow of a horizontal half-plane at
/// height 1 (x < 0) onto x < 1: dark at x = 0.9, a/π · E cos 45° at x = 1.1.
#[test]
fn directional_shadow_edge() {
    let (a, e) = (0.8f32, 1.5f32);
    let occluder = (Vec3::new(-5.0, 1.0, 0.0), Vec3::Z * 5.0, Vec3::X * 5.0);
    let dir = Vec3::new(1.0, -1.0, 0.0).normalize();
    let light = PunctualLight::Directional(DirectionalLight {
        direction: dir,
        irradiance: Rgb::splat(e),
    });
    for (x, lit) in [(0.9f32, false), (1.1, true), (-3.0, false), (4.0, true)] {
        let target = Vec3::new(x, 0.0, 0.0);
        let scene = with_lights(plane_scene(a, target, &[occluder]), vec![light]);
        let expected = if lit {
            a as f64 / PI * e as f64 * 0.5f64.sqrt()
        } else {
            0.0
        };
        let img = render_spp(&scene, settings(IntegratorKind::Nee, 8, 2, 3), 2);
        check(&format!("directional at x = {x}"), &img, expected, 1e-3);
    }
}

/// A Lambertian plane of albedo a under a constant environment L: radiance
/// a·L at depth 2 (the plane sees only the sky), for all three estimators.
#[test]
fn lambertian_plane_under_constant_environment() {
    let (a, l) = (0.6f32, 0.9f32);
    let mut scene = plane_scene(a, Vec3::ZERO, &[]);
    scene.set_environment(Some(Environment::constant(Rgb::splat(l))));
    for kind in IntegratorKind::ALL {
        let img = render_spp(&scene, settings(kind, 16, 2, 4), 16);
        check(
            &format!("plane under sky, {kind}"),
            &img,
            (a * l) as f64,
            1e-4,
        );
    }
}

/// Furnace: a Lambertian sphere of albedo 1 under a constant environment L is
/// invisible — radiance L everywhere — at every depth from 2 on.
#[test]
fn white_sphere_furnace_under_constant_environment() {
    let l = 0.7f32;
    let mut mesh = TriangleMesh::new();
    sphere(&mut mesh, Vec3::ZERO, 1.0, 3, 0, "ball");
    let materials = vec![Material::new("white", Bsdf::diffuse(Rgb::ONE).unwrap())];
    let camera = Camera::look_at(Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO, Vec3::Y, 30.0);
    let mut scene = Scene::new(mesh, materials, vec![], camera).unwrap();
    scene.set_environment(Some(Environment::constant(Rgb::splat(l))));
    for depth in [2u32, 3, 5, UNBOUNDED_DEPTH] {
        for kind in IntegratorKind::ALL {
            let img = render_spp(&scene, settings(kind, 16, depth, 5), 16);
            // Depth 2 on a convex sphere: the sky seen after one bounce is the
            // whole upper hemisphere: exactly L. Deeper paths add the sphere's
            // own (zero-measure for a convex body… but tessellation) light: a
            // polygonal sphere is not quite convex at its shading normals, slack 1 %.
            check(
                &format!("furnace depth {depth}, {kind}"),
                &img,
                l as f64,
                1e-2,
            );
        }
    }
}

/// A map with a small sun over a dim sky, a floor, a glossy and a matte sphere.
fn sun_scene() -> Scene {
    let mut mesh = TriangleMesh::new();
    quad(
        &mut mesh,
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::Z * 3.0,
        Vec3::X * 3.0,
        0,
        "floor",
    );
    sphere(&mut mesh, Vec3::new(-0.5, -0.4, 0.0), 0.6, 2, 1, "glossy");
    sphere(&mut mesh, Vec3::new(0.7, -0.5, 0.3), 0.5, 2, 0, "matte");
    let materials = vec![
        Material::new("matte", Bsdf::diffuse(Rgb::splat(0.6)).unwrap()),
        Material::new(
            "glossy",
            Bsdf::Conductor {
                f0: Rgb::new(0.9, 0.7, 0.4),
                alpha: 0.15,
            },
        ),
    ];
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.8, 4.0),
        Vec3::new(0.0, -0.5, 0.0),
        Vec3::Y,
        40.0,
    );
    let mut scene = Scene::new(mesh, materials, vec![], camera).unwrap();
    let (w, h) = (64, 32);
    let mut px = vec![Vec3::ZERO; w * h];
    for j in 0..h {
        for i in 0..w {
            px[j * w + i] = if j < h / 2 {
                Vec3::new(0.1, 0.15, 0.3)
            } else {
                Vec3::splat(0.02)
            };
        }
    }
    for (i, j) in [(40, 6), (41, 6), (40, 7), (41, 7)] {
        px[j * w + i] = Vec3::new(300.0, 280.0, 250.0);
    }
    let (env, _) = Environment::from_map(w, h, px).unwrap();
    scene.set_environment(Some(env.with_rotation_degrees(15.0)));
    scene
}

fn runs(scene: &Scene, kind: IntegratorKind, seeds: u64, spp: u32) -> Vec<Vec<[f64; 3]>> {
    (0..seeds)
        .map(|s| block_means(&render_spp(scene, settings(kind, 32, 4, 100 + s), spp), 8))
        .collect()
}

/// NEE, MIS and BSDF sampling converge to the same image under an environment
/// map with a small sun (block test), and MIS has lower variance than either.
#[test]
fn estimators_agree_under_an_environment_map_and_mis_wins() {
    let scene = sun_scene();
    let seeds = 12;
    let stats: Vec<_> = [
        IntegratorKind::Bsdf,
        IntegratorKind::Nee,
        IntegratorKind::Mis,
    ]
    .iter()
    .map(|&k| block_stats(&runs(&scene, k, seeds, 16)))
    .collect();
    let (bsdf, nee, mis) = (&stats[0], &stats[1], &stats[2]);
    // 16 blocks × 3 channels × 2 comparisons: Šidák over 96 Welch t's, and
    // with 12 runs each a t beyond 6 is far outside any plausible tail.
    for (name, other) in [("bsdf", bsdf), ("nee", nee)] {
        let (t, b, c) = max_block_t(mis, other, 1.0);
        println!("mis vs {name}: max |t| = {t:.2} (block {b}, channel {c})");
        assert!(t < 6.0, "mis vs {name}: |t| = {t} at block {b} channel {c}");
    }
    // The same test rejects an environment 5 % too bright.
    let (t, _, _) = max_block_t(mis, nee, 1.05);
    assert!(t > 6.0, "a 5 % bias went unnoticed (|t| = {t})");
    let var = |s: &[([f64; 3], [f64; 3])]| {
        s.iter()
            .map(|(_, se)| se.iter().map(|x| x * x).sum::<f64>())
            .sum::<f64>()
    };
    let (vb, vn, vm) = (var(bsdf), var(nee), var(mis));
    println!("variance of block means: bsdf {vb:.3e}, nee {vn:.3e}, mis {vm:.3e}");
    assert!(
        vm < vb && vm < vn,
        "MIS should beat both: bsdf {vb}, nee {vn}, mis {vm}"
    );
}

/// Every kind of light at once: an emissive quad, a point light, a spot, a
/// sun (directional) and an environment map, over a floor with two spheres.
fn every_light_scene() -> Scene {
    let mut scene = sun_scene();
    let mut mesh = scene.mesh.clone();
    quad(
        &mut mesh,
        Vec3::new(-1.2, 0.9, -0.5),
        Vec3::X * 0.2,
        Vec3::Z * 0.2,
        2,
        "lamp",
    );
    let mut materials = scene.materials.clone();
    let mut lamp_material = Material::new("lamp", Bsdf::diffuse(Rgb::splat(0.0)).unwrap());
    lamp_material.emission = Rgb::new(6.0, 5.0, 4.0);
    materials.push(lamp_material);
    let camera = scene.camera;
    let environment = scene.environment.take();
    scene = Scene::new(mesh, materials, vec![], camera).unwrap();
    scene.environment = environment;
    with_lights(
        scene,
        vec![
            PunctualLight::Point(PointLight {
                position: Vec3::new(1.0, 0.8, 1.0),
                intensity: Rgb::splat(0.6),
            }),
            PunctualLight::Spot(SpotLight {
                position: Vec3::new(0.3, 1.5, 0.8),
                direction: Vec3::new(0.0, -1.0, -0.3).normalize(),
                intensity: Rgb::new(4.0, 3.0, 2.0),
                cos_inner: 15f32.to_radians().cos(),
                cos_outer: 25f32.to_radians().cos(),
            }),
            PunctualLight::Directional(DirectionalLight {
                direction: Vec3::new(0.4, -1.0, 0.2).normalize(),
                irradiance: Rgb::splat(0.3),
            }),
        ],
    )
}

/// The top-level choice weighs lights by what they deliver to the point
/// under `--light-selection bvh` and by power alone under `power` (the
/// seed's): both must give one image, for NEE and MIS, and the same test
/// rejects a 3 % bias. The spatial weights must also pay: NEE's variance
/// with them below NEE's with power selection.
#[test]
fn spatial_top_level_selection_agrees_with_power_selection() {
    use lumis_scene::lights::{LightOptions, LightSelection};
    let scene = every_light_scene();
    let seeds = 12;
    // Each configuration has its own seeds: runs sharing seeds share
    // numbers, their images are correlated and the Welch t loses power.
    let runs_with = |kind: IntegratorKind, selection: LightSelection, seed: u64| {
        (0..seeds)
            .map(|s| {
                let mut st = settings(kind, 32, 4, seed + s);
                st.light = LightOptions {
                    selection,
                    ..st.light
                };
                block_means(&render_spp(&scene, st, 16), 8)
            })
            .collect::<Vec<_>>()
    };
    let power_mis = block_stats(&runs_with(IntegratorKind::Mis, LightSelection::Power, 300));
    let bvh_mis = block_stats(&runs_with(IntegratorKind::Mis, LightSelection::Bvh, 400));
    let power_nee = block_stats(&runs_with(IntegratorKind::Nee, LightSelection::Power, 500));
    let bvh_nee = block_stats(&runs_with(IntegratorKind::Nee, LightSelection::Bvh, 600));
    // 16 blocks × 3 channels × 3 comparisons: with 12 runs each, a Welch t
    // beyond 6 is far outside any plausible tail (as above).
    for (name, a, b) in [
        ("bvh mis vs power mis", &bvh_mis, &power_mis),
        ("bvh nee vs power mis", &bvh_nee, &power_mis),
        ("power nee vs power mis", &power_nee, &power_mis),
    ] {
        let (t, blk, c) = max_block_t(a, b, 1.0);
        println!("{name}: max |t| = {t:.2} (block {blk}, channel {c})");
        assert!(t < 6.0, "{name}: |t| = {t} at block {blk} channel {c}");
    }
    let (t, _, _) = max_block_t(&bvh_nee, &power_mis, 1.03);
    assert!(t > 6.0, "a 3 % bias went unnoticed (|t| = {t})");
    let var = |s: &[([f64; 3], [f64; 3])]| {
        s.iter()
            .map(|(_, se)| se.iter().map(|x| x * x).sum::<f64>())
            .sum::<f64>()
    };
    let (vp, vb) = (var(&power_nee), var(&bvh_nee));
    println!("variance of block means, nee: power {vp:.3e}, bvh {vb:.3e}");
    assert!(vb < vp, "spatial weights should pay: power {vp}, bvh {vb}");
}
