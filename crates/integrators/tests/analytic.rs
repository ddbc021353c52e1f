//! Closed-form cases, for all three integrators.
//!
//! Each pixel of these images is an independent estimate of the same value,
//! so the image mean has standard error sd(pixels)/√N; the tolerance is
//! `Z` standard errors (Z = 5: two-sided p ≈ 6e-7 per check, < 1e-4 for the
//! file's ~60 checks by Bonferroni) plus a small slack stated per test where
//! the scene itself deviates from the formula.

mod common;

use common::*;
use glam::{Mat4, Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_integrators::{
    DEFAULT_RR_DEPTH, DEFAULT_RR_THRESHOLD, Image, IntegratorKind, RenderSettings, UNBOUNDED_DEPTH,
};
use lumis_materials::{Bsdf, Material, Rgb};
use lumis_scene::{Camera, Scene};

const Z: f64 = 5.0;

fn check(what: &str, image: &Image, expected: f64, slack: f64) {
    assert_finite(image, what);
    let (m, se) = mean_se(image);
    let tol = Z * se + slack;
    println!("{what}: mean {m:.5} ± {se:.5}, expected {expected:.5}");
    assert!(
        (m - expected).abs() <= tol,
        "{what}: mean {m} differs from {expected} by more than {tol} (se {se})"
    );
}

/// A sphere of radius 1 at the origin whose inside is an emitting diffuse wall.
fn furnace_sphere(albedo: f32, le: f32, inward: bool, shading_normals: bool, subdiv: u32) -> Scene {
    let s = lumis_geometry::test_util::icosphere(subdiv);
    let mut mesh = TriangleMesh::new();
    let object = mesh.add_object("sphere");
    let tris: Vec<[u32; 3]> = if inward {
        s.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect()
    } else {
        s.triangles.clone()
    };
    let normals: Vec<Vec3> = if !shading_normals {
        vec![]
    } else if inward {
        s.normals.iter().map(|&n| -n).collect()
    } else {
        s.normals.clone()
    };
    mesh.append(&s.positions, &normals, &[], &tris, 0, object)
        .unwrap();
    let mut m = Material::new("wall", Bsdf::diffuse(Rgb::splat(albedo)).unwrap());
    m.emission = Rgb::splat(le);
    let camera = Camera::look_at(
        Vec3::new(0.1, -0.2, 0.05),
        Vec3::new(0.3, 0.1, -1.0),
        Vec3::Y,
        100.0,
    );
    Scene::new(mesh, vec![m], vec![], camera).unwrap()
}

/// Furnace: inside a closed diffuse enclosure of albedo ρ whose walls all
/// emit L_e, the radiance is L_e·Σρᵏ = L_e/(1 − ρ) in every direction
/// (unbounded depth, Russian roulette), wherever roulette starts and
/// whatever throughput it spares: the classic rule from the first hit
/// (`rr_depth` 1, threshold 1, where every path is at stake and a wrong
/// survival weight shows at once), the default (from the third vertex below
/// throughput ½), and from the sixth vertex below 0.3.
#[test]
fn furnace_radiance_is_le_over_one_minus_albedo() {
    let (rho, le) = (0.6f32, 0.8f32);
    let expected = le as f64 / (1.0 - rho as f64);
    let scenes = [
        (
            "flat sphere, outward winding",
            furnace_sphere(rho, le, false, false, 2),
        ),
        (
            "flat sphere, inward winding",
            furnace_sphere(rho, le, true, false, 2),
        ),
        ("box", furnace_box(rho, le)),
    ];
    for (name, scene) in &scenes {
        for kind in IntegratorKind::ALL {
            for (rr_depth, rr_threshold) in
                [(1, 1.0), (DEFAULT_RR_DEPTH, DEFAULT_RR_THRESHOLD), (6, 0.3)]
            {
                let s = RenderSettings {
                    rr_depth,
                    rr_threshold,
                    ..settings(kind, 32, UNBOUNDED_DEPTH, 11)
                };
                let img = render_spp(scene, s, 16);
                check(
                    &format!("furnace {name} {kind} rr_depth {rr_depth} threshold {rr_threshold}"),
                    &img,
                    expected,
                    1e-4,
                );
            }
        }
    }
}

/// With interpolated shading normals the rejection rule (a direction whose
/// sides w.r.t. ng and ns differ carries no light) loses the energy of the
/// thin wedge between the two tangent planes, so the furnace is only
/// approximately conserved: allow 1 %.
#[test]
fn furnace_with_shading_normals_is_close() {
    let (rho, le) = (0.5f32, 1.0f32);
    let expected = le as f64 / (1.0 - rho as f64);
    for inward in [false, true] {
        let scene = furnace_sphere(rho, le, inward, true, 3);
        for kind in IntegratorKind::ALL {
            let img = render_spp(&scene, settings(kind, 32, UNBOUNDED_DEPTH, 5), 16);
            check(
                &format!("furnace shading normals inward={inward} {kind}"),
                &img,
                expected,
                0.01 * expected,
            );
        }
    }
}

/// A diffuse floor (albedo ρ) under a parallel square emitter of side `a`
/// (radiance L) centred at height `h`: at the point below the centre,
/// E = π·L·F with F = 4·F_corner(a/2, a/2, h), and L_out = ρ/π·E = ρ·L·F.
/// The camera looks straight down at that point with a tiny field of view.
/// Only paths of exactly 2 segments exist, so D = 2 is the full answer and
/// D = 1 is black.
#[test]
fn floor_under_square_light_matches_form_factor() {
    let (scene, expected) = square_light_floor(1.0, 0.8, 3.0, 0.7, 1e-3);
    for kind in IntegratorKind::ALL {
        let img = render_spp(&scene, settings(kind, 8, 2, 3), 256);
        check(&format!("form factor {kind}"), &img, expected, 1e-4);
        let img = render_spp(&scene, settings(kind, 8, 1, 3), 4);
        check(&format!("form factor D=1 {kind}"), &img, 0.0, 0.0);
        let img = render_spp(&scene, settings(kind, 8, 0, 3), 1);
        check(&format!("form factor D=0 {kind}"), &img, 0.0, 0.0);
    }
}

/// A glass slab (IOR η) seen at normal incidence in front of a large emitter
/// of radiance L. Each interface reflects R = ((η−1)/(η+1))² and transmits
/// 1 − R; summing the incoherent internal reflections,
/// T = (1−R)²·Σₖ R²ᵏ = (1−R)²/(1−R²) = (1−R)/(1+R).
/// Entering scales radiance by 1/η², leaving by η²: they cancel, so the
/// pixel sees T·L. Path lengths: camera→front (1), front→back (2),
/// back→emitter (3); each internal round trip adds 2, so D = 3 gives
/// (1−R)²·L and D = 5 gives (1−R)²(1+R²)·L.
#[test]
fn glass_slab_transmits_fresnel_fraction() {
    let eta = 2.4f32;
    let l = 2.0f64;
    let mut mesh = TriangleMesh::new();
    cuboid(
        &mut mesh,
        Mat4::from_scale(Vec3::new(3.0, 3.0, 0.1)),
        0,
        "slab",
    );
    quad(
        &mut mesh,
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::X * 8.0,
        Vec3::Y * 8.0,
        1,
        "light",
    );
    let materials = vec![
        Material::new("glass", Bsdf::dielectric(eta).unwrap()),
        emitter("light", Rgb::splat(l as f32)),
    ];
    let mut camera = Camera::look_at(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, Vec3::Y, 1.0);
    camera.yfov = 1e-3;
    let scene = Scene::new(mesh, materials, vec![], camera).unwrap();
    let r = ((eta as f64 - 1.0) / (eta as f64 + 1.0)).powi(2);
    let t = (1.0 - r) / (1.0 + r);
    for kind in IntegratorKind::ALL {
        let img = render_spp(&scene, settings(kind, 16, 64, 9), 512);
        check(&format!("slab {kind}"), &img, t * l, 1e-4);
        let img = render_spp(&scene, settings(kind, 16, 3, 9), 256);
        check(
            &format!("slab D=3 {kind}"),
            &img,
            (1.0 - r).powi(2) * l,
            1e-4,
        );
        let img = render_spp(&scene, settings(kind, 16, 5, 9), 256);
        check(
            &format!("slab D=5 {kind}"),
            &img,
            (1.0 - r).powi(2) * (1.0 + r * r) * l,
            1e-4,
        );
        let img = render_spp(&scene, settings(kind, 8, 2, 9), 4);
        check(&format!("slab D=2 {kind}"), &img, 0.0, 0.0);
    }
}

/// A scene without emitters renders black, without error; so does a scene
/// whose only emitter has zero area.
#[test]
fn no_emitters_is_black() {
    let mut mesh = TriangleMesh::new();
    quad(&mut mesh, Vec3::ZERO, Vec3::X, Vec3::Y, 0, "wall");
    let object = mesh.add_object("degenerate light");
    mesh.append(
        &[
            Vec3::new(0.0, 0.0, 0.5),
            Vec3::new(0.1, 0.0, 0.5),
            Vec3::new(0.2, 0.0, 0.5),
        ],
        &[],
        &[Vec2::ZERO; 3],
        &[[0, 1, 2]],
        1,
        object,
    )
    .unwrap();
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 40.0);
    let scene = Scene::new(
        mesh,
        vec![diffuse("wall", 0.8), emitter("zero-area", Rgb::ONE)],
        vec![],
        camera,
    )
    .unwrap();
    for kind in IntegratorKind::ALL {
        let img = render_spp(&scene, settings(kind, 16, 8, 1), 2);
        assert!(
            img.pixels.iter().all(|p| *p == Vec3::ZERO),
            "{kind}: not black"
        );
    }
}

/// `docs/SCENES.md`: an emitter radiates L_e from both sides of each
/// triangle, and vertex normals are shading normals only. So a coarse
/// emitting sphere over a floor renders the same image, bit for bit, with
/// its smooth normals, with none, and with them turned inwards: for every
/// integrator, at depth 1 (the emitter seen directly, silhouettes included)
/// and at depth 3 (light samples and BSDF hits on it too). Mitsuba 3 counts
/// an area emitter's radiance only where the shading normal faces the
/// viewer, which darkens such silhouettes; this test fails if lumis ever
/// does the same (session 27 found the difference beside Mitsuba).
#[test]
fn emission_ignores_the_emitters_shading_normals() {
    let s = lumis_geometry::test_util::icosphere(1);
    let variants: [(&str, Vec<Vec3>); 3] = [
        ("smooth", s.normals.clone()),
        ("none", vec![]),
        ("inward", s.normals.iter().map(|&n| -n).collect()),
    ];
    let scenes: Vec<(&str, Scene)> = variants
        .into_iter()
        .map(|(name, normals)| {
            let mut mesh = TriangleMesh::new();
            quad(
                &mut mesh,
                Vec3::ZERO,
                Vec3::Z * 2.0,
                Vec3::X * 2.0,
                0,
                "floor",
            );
            let object = mesh.add_object("lamp");
            mesh.append_transformed(
                &s.positions,
                &normals,
                &[],
                &s.triangles,
                1,
                object,
                Mat4::from_scale_rotation_translation(
                    Vec3::splat(0.3),
                    glam::Quat::IDENTITY,
                    Vec3::new(0.0, 0.5, 0.0),
                ),
            )
            .unwrap();
            let materials = vec![diffuse("floor", 0.5), emitter("lamp", Rgb::splat(4.0))];
            // Close enough that the lamp's facets span several pixels.
            let camera = Camera::look_at(
                Vec3::new(0.0, 0.6, 1.4),
                Vec3::new(0.0, 0.4, 0.0),
                Vec3::Y,
                40.0,
            );
            (name, Scene::new(mesh, materials, vec![], camera).unwrap())
        })
        .collect();
    for kind in IntegratorKind::ALL {
        for depth in [1, 3] {
            let images: Vec<Image> = scenes
                .iter()
                .map(|(_, scene)| render_spp(scene, settings(kind, 48, depth, 3), 4))
                .collect();
            let lit = images[0]
                .pixels
                .iter()
                .filter(|p| p.max_element() > 0.0)
                .count();
            assert!(
                lit > 48 * 48 / 10,
                "{kind} depth {depth}: the lamp lights {lit} pixels"
            );
            for ((name, _), image) in scenes.iter().zip(&images).skip(1) {
                assert!(
                    image.pixels == images[0].pixels,
                    "{kind} depth {depth}: the lamp with {name} normals renders differently"
                );
            }
        }
    }
}
