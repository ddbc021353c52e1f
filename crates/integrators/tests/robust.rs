//! Random scenes (random triangles, every material model with random
//! parameters, random emitters and camera) never put NaN, infinity or a
//! negative value on the film, for every integrator.

mod common;

use common::*;
use glam::{Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_integrators::{IntegratorKind, UNBOUNDED_DEPTH};
use lumis_materials::{Bsdf, Material, Rgb};
use lumis_scene::{Camera, Scene};
use proptest::prelude::*;

fn material(kind: u8, a: f32, b: f32, emit: f32) -> Material {
    let bsdf = match kind % 4 {
        0 => Bsdf::diffuse(Rgb::new(a, b, 0.5)).unwrap(),
        1 => Bsdf::dielectric(0.3 + 3.0 * a).unwrap(),
        2 => Bsdf::conductor(Rgb::splat(a), b * b).unwrap(),
        _ => Bsdf::plastic(Rgb::splat(a), 1.0 + b, b * 0.5).unwrap(),
    };
    let mut m = Material::new("m", bsdf);
    if emit > 0.5 {
        m.emission = Rgb::new(emit, 0.3 * emit, 0.0) * 5.0;
    }
    m
}

proptest! {
    // Fixed seed and no failure persistence: the same cases on every run,
    // and nothing written into the source tree (a failure prints its input).
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x726f_6275_7374),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_scenes_render_finite(
        tris in prop::collection::vec((prop::array::uniform9(-2.0f32..2.0), 0u32..4, any::<bool>()), 1..24),
        mats in prop::collection::vec((0u8..4, 0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), 4),
        eye in prop::array::uniform3(-3.0f32..3.0),
        seed in 0u64..1000,
    ) {
        let mut mesh = TriangleMesh::new();
        let object = mesh.add_object("random");
        for (p, m, smooth) in &tris {
            let v = [Vec3::new(p[0], p[1], p[2]), Vec3::new(p[3], p[4], p[5]), Vec3::new(p[6], p[7], p[8])];
            // Shading normals that may disagree wildly with the winding.
            let n = if *smooth { [v[0].normalize_or_zero(), -v[1].normalize_or_zero(), v[2].normalize_or_zero()] } else { [Vec3::ZERO; 3] };
            mesh.push_triangle(v, n, [Vec2::ZERO; 3], *m, object).unwrap();
        }
        let materials: Vec<Material> = mats.iter().map(|&(k, a, b, e)| material(k, a, b, e)).collect();
        let camera = Camera::look_at(Vec3::from(eye) * 2.0, Vec3::ZERO, Vec3::Y, 60.0);
        let Ok(scene) = Scene::new(mesh, materials, vec![], camera) else {
            return Ok(()); // e.g. invalid input: the scene crate returns a typed error
        };
        for kind in IntegratorKind::ALL {
            let img = render_spp(&scene, settings(kind, 12, UNBOUNDED_DEPTH, seed), 4);
            assert_finite(&img, &format!("{kind}"));
        }
    }
}
