//! MIS heuristics, measure conversions and orthonormal frames.

use glam::Vec3;
use lumis_sampling::frame::Frame;
use lumis_sampling::measure::{geometry_term, pdf_area_to_solid_angle, pdf_solid_angle_to_area};
use lumis_sampling::mis::{balance_heuristic, power_heuristic};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed, TestRunner};

fn runner(seed: u64) -> TestRunner {
    TestRunner::new(Config {
        cases: 1024,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    })
}

/// A pdf spanning zero, tiny, ordinary, huge and infinite values.
fn pdf_strategy() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0f32),
        Just(f32::INFINITY),
        Just(f32::MAX),
        Just(f32::MIN_POSITIVE),
        (-30.0f32..30.0).prop_map(|e| 10f32.powf(e)),
    ]
}

#[test]
fn heuristics_partition_unity() {
    runner(1)
        .run(
            &(1u32..5, pdf_strategy(), 1u32..5, pdf_strategy()),
            |(nf, f, ng, g)| {
                for h in [balance_heuristic, power_heuristic] {
                    let (wf, wg) = (h(nf, f, ng, g), h(ng, g, nf, f));
                    prop_assert!(wf.is_finite() && (0.0..=1.0).contains(&wf), "{wf}");
                    if f > 0.0 || g > 0.0 {
                        prop_assert!((wf + wg - 1.0).abs() < 1e-5, "{wf} + {wg} for {f}, {g}");
                    } else {
                        prop_assert_eq!(wf + wg, 0.0);
                    }
                }
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn heuristic_values_and_edge_cases() {
    assert_eq!(balance_heuristic(1, 1.0, 1, 1.0), 0.5);
    assert_eq!(balance_heuristic(2, 1.0, 1, 2.0), 0.5);
    assert!((power_heuristic(1, 2.0, 1, 1.0) - 0.8).abs() < 1e-6);
    assert!((power_heuristic(4, 1.0, 1, 2.0) - 0.8).abs() < 1e-6);
    for h in [balance_heuristic, power_heuristic] {
        assert_eq!(h(1, 0.0, 1, 0.0), 0.0);
        assert_eq!(h(1, 0.0, 1, 3.0), 0.0);
        assert_eq!(h(1, 3.0, 1, 0.0), 1.0);
        assert_eq!(h(1, f32::INFINITY, 1, 3.0), 1.0);
        assert_eq!(h(1, 3.0, 1, f32::INFINITY), 0.0);
        assert_eq!(h(1, f32::INFINITY, 1, f32::INFINITY), 0.5);
        assert_eq!(h(1, f32::NAN, 1, 1.0), 0.0);
        assert_eq!(h(1, 1.0, 1, f32::NAN), 1.0);
        assert_eq!(h(1, -1.0, 1, 1.0), 0.0);
        assert_eq!(h(0, 1.0, 1, 1.0), 0.0);
        assert_eq!(h(1, f32::MAX, 1, f32::MAX), 0.5);
        assert!((h(1, 1e30, 1, 1e30) - 0.5).abs() < 1e-6);
    }
}

#[test]
fn measure_round_trip() {
    runner(2)
        .run(
            &(1e-3f32..1e3, 1e-3f32..1e3, 1e-3f32..1.0),
            |(pdf, d2, c)| {
                let w = pdf_area_to_solid_angle(pdf, d2, c);
                prop_assert!((w - pdf * d2 / c).abs() <= 1e-6 * w);
                let back = pdf_solid_angle_to_area(w, d2, c);
                prop_assert!((back - pdf).abs() <= 1e-5 * pdf);
                // Sign of the cosine does not matter.
                prop_assert_eq!(pdf_area_to_solid_angle(pdf, d2, -c), w);
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn measure_degenerate_cases_are_zero() {
    assert_eq!(pdf_area_to_solid_angle(1.0, 1.0, 0.0), 0.0);
    assert_eq!(pdf_area_to_solid_angle(1.0, 1e30, 1e-30), 0.0); // overflow
    assert_eq!(pdf_area_to_solid_angle(f32::NAN, 1.0, 1.0), 0.0);
    assert_eq!(pdf_solid_angle_to_area(1.0, 0.0, 1.0), 0.0);
    assert_eq!(pdf_solid_angle_to_area(1.0, 0.0, 0.0), 0.0);
    assert_eq!(geometry_term(0.0, 1.0, 1.0), 0.0);
    assert_eq!(geometry_term(2.0, -1.0, 0.5), 0.25);
}

/// Unit normals, including the poles and near-poles where naive methods
/// lose precision (Duff et al. fix the singularity of Frisvad's at −z).
fn normal_strategy() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        Just(Vec3::Z),
        Just(-Vec3::Z),
        Just(Vec3::X),
        Just(-Vec3::Y),
        Just(Vec3::new(1e-4, 0.0, -1.0).normalize()),
        Just(Vec3::new(0.0, 1e-7, -1.0).normalize()),
        Just(Vec3::new(0.0, 0.0, -0.0) + Vec3::new(1e-30, 0.0, -1.0)),
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
            .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 1e-4)
            .prop_map(|(x, y, z)| Vec3::new(x, y, z).normalize()),
    ]
}

#[test]
fn frames_are_orthonormal_and_right_handed() {
    runner(3)
        .run(
            &(normal_strategy(), -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
            |(n, x, y, z)| {
                let f = Frame::from_normal(n);
                prop_assert_eq!(f.n, n);
                for v in [f.s, f.t] {
                    prop_assert!((v.length() - 1.0).abs() < 1e-5, "{v}");
                    prop_assert!(v.dot(n).abs() < 1e-5);
                }
                prop_assert!(f.s.dot(f.t).abs() < 1e-5);
                prop_assert!((f.s.cross(f.t) - n).length() < 1e-5, "left-handed");
                let v = Vec3::new(x, y, z);
                prop_assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
                prop_assert!((f.to_local(f.to_world(v)) - v).length() < 1e-5);
                prop_assert!((f.to_world(Vec3::Z) - n).length() < 1e-6);
                Ok(())
            },
        )
        .unwrap();
}
