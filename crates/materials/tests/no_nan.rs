//! No NaN or infinity from any call, for any unit direction pair, including
//! exactly grazing, exactly normal, wo == wi and wo == −wi (proptest).

use glam::{Vec2, Vec3};
use lumis_materials::{Bsdf, Rgb};
use proptest::prelude::*;

fn unit_dir() -> impl Strategy<Value = Vec3> {
    let general = (-1.0f32..=1.0, 0.0f32..std::f32::consts::TAU).prop_map(|(z, phi)| {
        let s = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(s * phi.cos(), s * phi.sin(), z)
    });
    let grazing =
        (0.0f32..std::f32::consts::TAU).prop_map(|phi| Vec3::new(phi.cos(), phi.sin(), 0.0));
    let near =
        (1e-7f32..1e-3, 0.0f32..std::f32::consts::TAU, any::<bool>()).prop_map(|(z, phi, neg)| {
            let s = (1.0 - z * z).sqrt();
            Vec3::new(s * phi.cos(), s * phi.sin(), if neg { -z } else { z })
        });
    prop_oneof![
        4 => general,
        2 => grazing,
        2 => near,
        1 => Just(Vec3::Z),
        1 => Just(-Vec3::Z),
        1 => Just(Vec3::X),
    ]
}

fn bsdf() -> impl Strategy<Value = Bsdf> {
    let color = (0.0f32..=1.0, 0.0f32..=1.0, 0.0f32..=1.0).prop_map(|(r, g, b)| Rgb::new(r, g, b));
    let alpha = prop_oneof![Just(0.0f32), Just(1e-3), Just(1.0), 0.0f32..=1.0];
    let eta = prop_oneof![Just(1.0f32), 0.2f32..4.0];
    prop_oneof![
        color.clone().prop_map(|albedo| Bsdf::Diffuse { albedo }),
        eta.clone().prop_map(|eta| Bsdf::Dielectric { eta }),
        (color.clone(), alpha.clone()).prop_map(|(f0, alpha)| Bsdf::Conductor { f0, alpha }),
        (color, eta, alpha).prop_map(|(albedo, eta, alpha)| Bsdf::Plastic { albedo, eta, alpha }),
    ]
}

fn check(bsdf: Bsdf, wo: Vec3, wi: Vec3, uc: f32, u: Vec2) -> Result<(), TestCaseError> {
    let f = bsdf.eval(wo, wi);
    prop_assert!(
        f.is_finite() && f.min_element() >= 0.0,
        "eval {bsdf:?} {wo} {wi}: {f}"
    );
    let p = bsdf.pdf(wo, wi);
    prop_assert!(p.is_finite() && p >= 0.0, "pdf {bsdf:?} {wo} {wi}: {p}");
    if let Some(s) = bsdf.sample(wo, uc, u) {
        prop_assert!(
            s.wi.is_finite() && (s.wi.length() - 1.0).abs() < 1e-3,
            "wi {s:?}"
        );
        prop_assert!(
            s.weight.is_finite() && s.weight.min_element() >= 0.0,
            "weight {s:?}"
        );
        prop_assert!(s.pdf.is_finite() && s.pdf > 0.0, "pdf {s:?}");
        prop_assert_eq!(s.is_delta, bsdf.is_delta());
        let f = bsdf.eval(wo, s.wi);
        let p = bsdf.pdf(wo, s.wi);
        prop_assert!(f.is_finite() && p.is_finite());
    }
    Ok(())
}

proptest! {
    // Fixed seed and no failure persistence: the same cases on every run,
    // and nothing written into the source tree (a failure prints its input).
    #![proptest_config(ProptestConfig {
        cases: 4000,
        rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x6e6f_6e61_6e01),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn finite_everywhere(
        b in bsdf(),
        wo in unit_dir(),
        wi in unit_dir(),
        uc in 0.0f32..1.0,
        u in (0.0f32..1.0, 0.0f32..1.0),
    ) {
        let u = Vec2::new(u.0, u.1);
        check(b, wo, wi, uc, u)?;
        check(b, wo, wo, uc, u)?;
        check(b, wo, -wo, uc, u)?;
        check(b, wo, Vec3::new(-wo.x, -wo.y, wo.z), uc, u)?;
        // Extreme uniforms.
        check(b, wo, wi, 0.0, Vec2::ZERO)?;
        check(b, wo, wi, 0.999_999_94, Vec2::splat(0.999_999_94))?;
    }
}
