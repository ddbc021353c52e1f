//! Statistical tests of the light sampler: sampled triangles follow Φ, the
//! reported area densities match the sampling frequencies, zero-power
//! triangles are never chosen, and a scene without emitters gives no sample.

use glam::{Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_materials::{Bsdf, Material};
use lumis_sampling::chi2::{chi2_test, sidak_alpha};
use lumis_sampling::rng::Pcg32;
use lumis_scene::{Camera, Scene};

/// Overall significance; three chi-square tests must pass (the wrong variant
/// must fail at the same corrected level).
const ALPHA: f64 = 0.01;
const TESTS: usize = 3;

fn push_tri(m: &mut TriangleMesh, p: [Vec3; 3], material: u32, object: u32) {
    let base = m.positions.len() as u32;
    m.positions.extend(p);
    m.normals.extend([Vec3::ZERO; 3]);
    m.uvs.extend([Vec2::ZERO; 3]);
    m.triangles.push([base, base + 1, base + 2]);
    m.material.push(material);
    m.object.push(object);
}

/// Three emissive objects of very different power, a zero-area and a black
/// triangle inside emissive objects, and a non-emissive object.
fn scene() -> Scene {
    let mut m = TriangleMesh {
        object_names: vec![
            "floor".into(),
            "lamp A".into(),
            "lamp B".into(),
            "lamp C".into(),
        ],
        ..Default::default()
    };
    let mut rng = Pcg32::new(1, 2);
    let mut tri = |scale: f32| {
        let o = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 4.0;
        [
            o,
            o + Vec3::new(scale * (0.5 + rng.next_f32()), 0.0, 0.0),
            o + Vec3::new(0.0, scale * (0.5 + rng.next_f32()), 0.1),
        ]
    };
    for _ in 0..4 {
        push_tri(&mut m, tri(1.0), 0, 0);
    }
    for _ in 0..6 {
        push_tri(&mut m, tri(0.5), 1, 1);
    }
    push_tri(&mut m, [Vec3::ONE, Vec3::ONE, Vec3::ONE], 1, 1); // zero area
    for _ in 0..5 {
        push_tri(&mut m, tri(0.2), 2, 2);
    }
    push_tri(&mut m, tri(1.0), 4, 2); // black "emitter" material in an emissive object
    for _ in 0..3 {
        push_tri(&mut m, tri(2.0), 3, 3);
    }
    let diffuse = Bsdf::Diffuse {
        albedo: Vec3::splat(0.5),
    };
    let emitter = |name: &str, le: Vec3| Material {
        emission: le,
        ..Material::new(name, diffuse)
    };
    let materials = vec![
        Material::new("floor", diffuse),
        emitter("a", Vec3::new(10.0, 5.0, 1.0)),
        emitter("b", Vec3::splat(100.0)),
        emitter("c", Vec3::new(0.0, 0.0, 0.3)),
        emitter("black", Vec3::ZERO),
    ];
    Scene::new(m, materials, Vec::new(), Camera::default()).unwrap()
}

fn power(s: &Scene, prim: u32) -> f64 {
    lumis_scene::lights::triangle_power(s.mesh.area(prim), s.emission_of(prim))
}

/// Histogram of sampled triangles, checking each sample's geometry on the way.
fn histogram(s: &Scene, n: usize, seed: u64) -> Vec<f64> {
    let mut counts = vec![0.0; s.mesh.len()];
    let mut rng = Pcg32::new(seed, 0);
    for _ in 0..n {
        let ls = s
            .lights
            .sample_area(&s.mesh, rng.next_2d(), rng.next_2d())
            .expect("scene has emitters");
        counts[ls.prim as usize] += 1.0;
        assert_eq!(ls.pdf_area, s.lights.pdf_area(ls.prim));
        assert!(ls.pdf_area > 0.0 && ls.pdf_area.is_finite());
        assert!((ls.n.length() - 1.0).abs() < 1e-4);
        // The point lies in the triangle's plane.
        let [p0, p1, p2] = s.mesh.vertices(ls.prim);
        assert!((ls.p - p0).dot((p1 - p0).cross(p2 - p0).normalize()).abs() < 1e-4);
    }
    counts
}

#[test]
fn sampled_triangles_follow_power() {
    let s = scene();
    assert_eq!(s.lights.num_objects(), 3);
    assert_eq!(s.lights.num_emissive_triangles(), 6 + 5 + 3);
    let total: f64 = (0..s.mesh.len() as u32).map(|p| power(&s, p)).sum();
    assert!((s.lights.total_power() - total).abs() < 1e-9 * total);
    let n = 200_000;
    let counts = histogram(&s, n, 7);
    let expected: Vec<f64> = (0..s.mesh.len() as u32)
        .map(|p| n as f64 * power(&s, p) / total)
        .collect();
    let out = chi2_test(&counts, &expected, 5.0);
    println!("power chi2: {out:?}");
    assert!(out.p_value > sidak_alpha(ALPHA, TESTS), "{out:?}");

    // The same counts against the densities the sampler reports: p_A · A per triangle.
    let from_pdf: Vec<f64> = (0..s.mesh.len() as u32)
        .map(|p| n as f64 * s.lights.pdf_area(p) as f64 * s.mesh.area(p) as f64)
        .collect();
    let mass: f64 = from_pdf.iter().sum::<f64>() / n as f64;
    assert!((mass - 1.0).abs() < 1e-5, "Σ p_A·A = {mass}");
    let out = chi2_test(&counts, &from_pdf, 5.0);
    println!("pdf_area chi2: {out:?}");
    assert!(out.p_value > sidak_alpha(ALPHA, TESTS), "{out:?}");

    // Deliberately wrong: triangles uniform within the objects' power shares.
    // The test must reject it.
    let mut wrong = vec![0.0; s.mesh.len()];
    for (obj, p_obj, ntri) in s.lights.objects() {
        for (prim, w) in wrong.iter_mut().enumerate() {
            if s.mesh.object[prim] == obj && power(&s, prim as u32) > 0.0 {
                *w = n as f64 * p_obj / total / ntri as f64;
            }
        }
    }
    let out = chi2_test(&counts, &wrong, 5.0);
    println!("wrong-variant chi2: {out:?}");
    assert!(
        out.p_value < sidak_alpha(ALPHA, TESTS),
        "wrong variant not rejected: {out:?}"
    );
}

#[test]
fn zero_power_triangles_never_selected() {
    let s = scene();
    let counts = histogram(&s, 50_000, 11);
    for prim in 0..s.mesh.len() as u32 {
        if power(&s, prim) == 0.0 {
            assert_eq!(counts[prim as usize], 0.0, "triangle {prim} has Φ = 0");
            assert_eq!(s.lights.pdf_area(prim), 0.0);
        } else {
            assert!(s.lights.pdf_area(prim) > 0.0);
        }
    }
    assert_eq!(s.lights.pdf_area(u32::MAX), 0.0);
    // Extreme uniforms stay valid.
    for u in [0.0, 0.999_999_94] {
        let ls = s
            .lights
            .sample_area(&s.mesh, Vec2::splat(u), Vec2::splat(u))
            .unwrap();
        assert!(power(&s, ls.prim) > 0.0);
    }
}

#[test]
fn pdf_area_formula() {
    // p_A = p_obj · p_tri / A = 2π·lum(Le) / Φ_total, independent of the area.
    let s = scene();
    for prim in 0..s.mesh.len() as u32 {
        if power(&s, prim) > 0.0 {
            let le = s.emission_of(prim);
            let lum = 0.2126 * le.x as f64 + 0.7152 * le.y as f64 + 0.0722 * le.z as f64;
            let expect = 2.0 * std::f64::consts::PI * lum / s.lights.total_power();
            assert!((s.lights.pdf_area(prim) as f64 - expect).abs() < 1e-4 * expect);
        }
    }
}

#[test]
fn no_emitter_no_sample() {
    let mut m = TriangleMesh {
        object_names: vec!["t".into()],
        ..Default::default()
    };
    push_tri(&mut m, [Vec3::ZERO, Vec3::X, Vec3::Y], 0, 0);
    let s = Scene::new(
        m,
        vec![Material::new("d", Bsdf::Diffuse { albedo: Vec3::ONE })],
        vec![],
        Camera::default(),
    )
    .unwrap();
    assert!(s.lights.is_empty());
    assert_eq!(s.lights.num_objects(), 0);
    assert_eq!(s.lights.total_power(), 0.0);
    assert!(
        s.lights
            .sample_area(&s.mesh, Vec2::splat(0.5), Vec2::splat(0.5))
            .is_none()
    );
    assert_eq!(s.lights.pdf_area(0), 0.0);
}

/// The top-level choice among triangles, punctual lights and the
/// environment: under BVH selection its frequencies at a shading point
/// follow the probabilities it reports there (chi-square), the
/// probabilities sum to 1 and never fall below ε × the power share; under
/// power selection they are the power shares everywhere.
#[test]
fn top_level_selection_follows_its_probabilities() {
    use lumis_scene::lights::{LightOptions, LightSelection, ShadingPoint};
    use lumis_scene::punctual_light::{DirectionalLight, PointLight, SpotLight};
    use lumis_scene::{Environment, LightEntry, PunctualLight};
    let mut s = scene();
    s.punctual = vec![
        PunctualLight::Point(PointLight {
            position: Vec3::new(1.0, 5.0, 1.0),
            intensity: Vec3::splat(3.0),
        }),
        PunctualLight::Spot(SpotLight {
            position: Vec3::new(2.0, 6.0, 2.0),
            direction: Vec3::NEG_Y,
            intensity: Vec3::splat(40.0),
            cos_inner: 10f32.to_radians().cos(),
            cos_outer: 20f32.to_radians().cos(),
        }),
        PunctualLight::Directional(DirectionalLight {
            direction: Vec3::new(0.3, -1.0, 0.1).normalize(),
            irradiance: Vec3::splat(0.5),
        }),
    ];
    s.set_environment(Some(Environment::constant(Vec3::splat(0.05))));
    let entries: Vec<LightEntry> = s.light_selector.entries().map(|(e, _, _)| e).collect();
    assert_eq!(entries.len(), 5);
    let total: f64 = s.light_selector.entries().map(|(_, p, _)| p).sum();
    let bvh = LightOptions::default();
    assert_eq!(bvh.selection, LightSelection::Bvh);
    let power = LightOptions {
        selection: LightSelection::Power,
        ..bvh
    };
    // Under the spot, beside the point light, far away, and with no normal.
    let points = [
        ShadingPoint {
            n: Vec3::Y,
            ns: Vec3::Y,
            ..ShadingPoint::at(Vec3::new(2.2, 0.0, 1.9))
        },
        ShadingPoint {
            n: Vec3::X,
            ns: Vec3::X,
            ..ShadingPoint::at(Vec3::new(0.8, 4.9, 1.1))
        },
        ShadingPoint {
            n: Vec3::Z,
            ns: Vec3::Z,
            ..ShadingPoint::at(Vec3::new(-30.0, 1.0, 25.0))
        },
        ShadingPoint::at(Vec3::new(3.0, 2.0, 3.0)),
    ];
    let alpha = sidak_alpha(ALPHA, points.len());
    let n = 40_000;
    let mut spot_under = 0.0;
    for (k, sp) in points.iter().enumerate() {
        let probs: Vec<f32> = entries
            .iter()
            .map(|&e| s.light_selector.probability(bvh, sp, e))
            .collect();
        let sum: f32 = probs.iter().sum();
        assert!(
            (sum - 1.0).abs() < 1e-5,
            "point {k}: probabilities sum to {sum}"
        );
        for (i, (_, pw, p_power)) in s.light_selector.entries().enumerate() {
            let floor = lumis_scene::POWER_SHARE as f64 * pw / total;
            assert!(
                probs[i] as f64 >= floor * (1.0 - 1e-5),
                "point {k}, entry {i}: {probs:?}"
            );
            assert_eq!(s.light_selector.probability(power, sp, entries[i]), p_power);
        }
        if k == 0 {
            spot_under = probs[entries
                .iter()
                .position(|&e| e == LightEntry::Punctual(1))
                .unwrap()];
        }
        let mut rng = Pcg32::new(7, k as u64);
        let mut counts = vec![0.0; entries.len()];
        for _ in 0..n {
            let u1 = Vec2::new(rng.next_f32(), rng.next_f32());
            let u2 = Vec2::new(rng.next_f32(), rng.next_f32());
            let (e, p) = s.light_selector.select(bvh, sp, u1, u2).unwrap();
            let i = entries.iter().position(|&x| x == e).unwrap();
            assert_eq!(p, probs[i], "point {k}: reported probability of entry {i}");
            counts[i] += 1.0;
        }
        let expected: Vec<f64> = probs.iter().map(|&p| p as f64 * n as f64).collect();
        let out = chi2_test(&counts, &expected, 5.0);
        assert!(
            out.p_value > alpha,
            "point {k}: frequencies {counts:?} against {expected:?} (p = {})",
            out.p_value
        );
    }
    // The spot gets far more than its 5 % power share where it shines (0.41).
    let share = s.light_selector.entries().nth(2).unwrap().2;
    println!("spot under its cone: {spot_under:.3}, power share {share:.4}");
    assert!(spot_under > 5.0 * share, "{spot_under} vs {share}");
}
