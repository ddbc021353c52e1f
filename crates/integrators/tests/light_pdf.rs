//! The light pdf that MIS computes at an emitter hit must equal the pdf of
//! the light sample for the same point and direction. For today's area
//! sampling: a point drawn by `LightSampler::sample`, then found again by a
//! ray from the shading point towards it, must give the same area density
//! (`pdf_area(hit.prim)` = the sample's `pdf_area`) and the same solid-angle
//! density p_A·d²/|cosθ_y| whether d and cosθ_y come from the sample or
//! from the hit (t and the hit triangle's geometric normal). Further
//! light-sampling modes (solid angle, spherical triangles) add their cases
//! here.

mod common;

use common::*;
use glam::{Mat4, Vec2, Vec3};
use lumis_geometry::{Ray, TriangleMesh};
use lumis_materials::Rgb;
use lumis_sampling::rng::Pcg32;
use lumis_scene::{Camera, Scene};

/// Three emitters of different power and orientation (one tilted, one
/// small and bright) around a diffuse box.
fn scene() -> Scene {
    let mut mesh = TriangleMesh::new();
    cuboid(&mut mesh, Mat4::from_scale(Vec3::splat(0.3)), 0, "box");
    quad(
        &mut mesh,
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::X * 0.8,
        Vec3::Z * 0.5,
        1,
        "top",
    );
    quad(
        &mut mesh,
        Vec3::new(2.0, 0.5, 0.3),
        Vec3::new(0.0, 0.4, 0.3),
        Vec3::new(0.1, -0.2, 0.6),
        2,
        "tilted",
    );
    quad(
        &mut mesh,
        Vec3::new(-1.5, 0.2, -1.0),
        Vec3::X * 0.05,
        Vec3::Y * 0.05,
        3,
        "small",
    );
    let materials = vec![
        diffuse("box", 0.5),
        emitter("top", Rgb::splat(1.0)),
        emitter("tilted", Rgb::new(3.0, 1.0, 0.5)),
        emitter("small", Rgb::splat(200.0)),
    ];
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 40.0);
    Scene::new(mesh, materials, vec![], camera).unwrap()
}

#[test]
fn emitter_hit_pdf_equals_light_sample_pdf_area_mode() {
    let scene = scene();
    let mut rng = Pcg32::new(17, 3);
    let mut compared = 0;
    for k in 0..4000 {
        // Shading points outside the box, in front of every emitter.
        let p = Vec3::new(
            rng.next_f32() * 1.6 - 0.8,
            rng.next_f32() * 1.2 - 0.6 + if k % 2 == 0 { 0.9 } else { -0.9 },
            rng.next_f32() * 1.6 - 0.8,
        );
        let Some(ls) = scene
            .lights
            .sample_area(&scene.mesh, rng.next_2d(), rng.next_2d())
        else {
            panic!("scene has emitters")
        };
        assert!(ls.pdf_area > 0.0);
        assert_eq!(ls.pdf_area, scene.lights.pdf_area(ls.prim));
        let d = ls.p - p;
        let dist_sq = d.length_squared();
        let wi = d / dist_sq.sqrt();
        let cos_y = wi.dot(ls.n).abs();
        if cos_y < 1e-3 {
            continue;
        }
        let light_pdf_sample = ls.pdf_area * dist_sq / cos_y;
        // Find the point again by tracing, as a BSDF-sampled ray would.
        let Some(hit) = scene.accel.intersect(&Ray::new(p, wi)) else {
            continue;
        };
        if hit.prim != ls.prim {
            continue; // occluded by the box or another emitter
        }
        let ng = scene.mesh.interaction_at(hit.prim, hit.barycentrics()).ng;
        let cos_hit = wi.dot(ng).abs();
        let light_pdf_hit = scene.lights.pdf_area(hit.prim) * hit.t * hit.t / cos_hit;
        let rel = (light_pdf_hit - light_pdf_sample).abs() / light_pdf_sample;
        assert!(
            rel < 1e-4,
            "p={p:?} prim {}: hit pdf {light_pdf_hit} vs sample pdf {light_pdf_sample}",
            hit.prim
        );
        compared += 1;
    }
    assert!(compared > 1000, "{compared}");
}

/// The light sampler's selection: Σ pdf_area·A over the emitters is 1, and
/// each emitter's share is its power fraction (SCENES.md: Φ = π·A·2·lum(L_e)).
#[test]
fn area_pdf_integrates_to_one_and_follows_power() {
    let scene = scene();
    let mut total = 0.0f64;
    let mut power = Vec::new();
    for prim in 0..scene.mesh.triangles.len() as u32 {
        let pa = scene.lights.pdf_area(prim) as f64;
        let area = scene.mesh.area(prim) as f64;
        total += pa * area;
        let le = scene.emission_of(prim);
        let lum = 0.2126 * le.x as f64 + 0.7152 * le.y as f64 + 0.0722 * le.z as f64;
        power.push((pa * area, std::f64::consts::PI * area * 2.0 * lum));
    }
    assert!((total - 1.0).abs() < 1e-6, "{total}");
    let phi: f64 = power.iter().map(|p| p.1).sum();
    for (sel, pw) in power {
        assert!((sel - pw / phi).abs() < 1e-6, "{sel} vs {}", pw / phi);
    }
    let _ = Vec2::ZERO;
}
