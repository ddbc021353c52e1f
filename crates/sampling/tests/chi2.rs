//! The chi-square harness itself: pooling, degrees of freedom, missing
//! mass, and rejection of impossible observations.

use glam::Vec3;
use lumis_sampling::chi2::{
    Chi2Outcome, SphereChi2, chi2_test, integrate_sphere, sidak_alpha, sphere_cell_masses,
    sphere_chi2,
};
use lumis_sampling::warp::{square_to_uniform_sphere, uniform_sphere_pdf};

const FAMILY_ALPHA: f64 = 0.01;
const PASSING_TESTS: usize = 2;

fn alpha() -> f64 {
    sidak_alpha(FAMILY_ALPHA, PASSING_TESTS)
}

#[test]
fn sidak_values() {
    assert!((sidak_alpha(0.05, 1) - 0.05).abs() < 1e-15);
    let a = sidak_alpha(0.01, 100);
    assert!((1.0 - (1.0 - a).powi(100) - 0.01).abs() < 1e-12);
    assert_eq!(sidak_alpha(0.01, 0), sidak_alpha(0.01, 1));
}

#[test]
fn pooling_and_dof() {
    // Two small bins (2 + 2 < 5) fold into the smallest big bin.
    let out = chi2_test(&[100.0, 100.0, 1.0, 3.0], &[100.0, 100.0, 2.0, 2.0], 5.0);
    assert_eq!(out.dof, 1);
    // Three small bins (2+2+2 ≥ 5) form a bin of their own.
    let out = chi2_test(
        &[100.0, 100.0, 1.0, 3.0, 2.0],
        &[100.0, 100.0, 2.0, 2.0, 2.0],
        5.0,
    );
    assert_eq!(out.dof, 2);
    assert!(out.statistic.abs() < 1e-12 && out.p_value > 0.999);
    // Nothing to test.
    let out = chi2_test(&[10.0], &[10.0], 5.0);
    assert_eq!(
        out,
        Chi2Outcome {
            statistic: 0.0,
            dof: 0,
            p_value: 1.0
        }
    );
    // Observations where none are expected are impossible.
    let out = chi2_test(&[100.0, 1.0], &[101.0, 0.0], 5.0);
    assert_eq!(out.p_value, 0.0);
    assert!(!out.passes(1e-300));
    let out = chi2_test(&[100.0, f64::NAN], &[100.0, 1.0], 5.0);
    assert_eq!(out.p_value, 0.0);
}

#[test]
fn statistic_matches_hand_computation() {
    let out = chi2_test(&[90.0, 110.0, 100.0], &[100.0, 100.0, 100.0], 5.0);
    assert!((out.statistic - 2.0).abs() < 1e-12);
    assert_eq!(out.dof, 2);
    // χ²(2) upper tail is exp(−x/2).
    assert!((out.p_value - (-1.0f64).exp()).abs() < 1e-9);
}

#[test]
fn cell_masses_cover_the_sphere() {
    let pdf = |_w: Vec3| f64::from(uniform_sphere_pdf());
    let masses = sphere_cell_masses(&pdf, 4, 8);
    assert_eq!(masses.len(), 32);
    for m in &masses {
        assert!((m - 1.0 / 32.0).abs() < 1e-7);
    }
    // A smooth, non-polynomial lobe: (n+1)/(2π) cosⁿθ on the upper hemisphere.
    let phong = |w: Vec3| {
        if w.z > 0.0 {
            21.0 / std::f64::consts::TAU * f64::from(w.z).powi(20)
        } else {
            0.0
        }
    };
    assert!((integrate_sphere(&phong, 16, 32) - 1.0).abs() < 1e-4);
    // Negative or NaN densities poison the integral.
    assert!(integrate_sphere(&|_w: Vec3| -1.0, 2, 2).is_nan());
}

/// Half of all samples absorbed, the rest uniform: passes when the pdf says
/// so (missing mass 1/2), fails when the pdf claims a lossless sampler.
#[test]
fn missing_mass_bin() {
    let params = SphereChi2 {
        res_cos: 8,
        res_phi: 16,
        samples: 200_000,
        seed: 5,
    };
    let lossy = |r: &mut lumis_sampling::rng::Pcg32| {
        if r.next_f32() < 0.5 {
            None
        } else {
            Some(square_to_uniform_sphere(r.next_2d()))
        }
    };
    let half = |_w: Vec3| 0.5 * f64::from(uniform_sphere_pdf());
    let out = sphere_chi2(params, lossy, half);
    assert!(out.passes(alpha()), "{out}");
    let full = |_w: Vec3| f64::from(uniform_sphere_pdf());
    let out = sphere_chi2(params, lossy, full);
    assert!(!out.passes(alpha()), "{out}");
    // A lossless sampler against a lossless pdf.
    let out = sphere_chi2(
        params,
        |r| Some(square_to_uniform_sphere(r.next_2d())),
        full,
    );
    assert!(out.passes(alpha()), "{out}");
}

#[test]
fn invalid_directions_fail() {
    let params = SphereChi2 {
        samples: 1000,
        ..SphereChi2::default()
    };
    let pdf = |_w: Vec3| f64::from(uniform_sphere_pdf());
    let out = sphere_chi2(params, |_r| Some(Vec3::NAN), pdf);
    assert_eq!(out.p_value, 0.0);
    let out = sphere_chi2(params, |_r| Some(Vec3::new(2.0, 0.0, 0.0)), pdf);
    assert_eq!(out.p_value, 0.0);
    // Samples on the lower hemisphere where the pdf is zero.
    let upper = |w: Vec3| {
        if w.z > 0.0 {
            0.5 / std::f64::consts::PI
        } else {
            0.0
        }
    };
    let out = sphere_chi2(
        params,
        |r| Some(square_to_uniform_sphere(r.next_2d())),
        upper,
    );
    assert_eq!(out.p_value, 0.0);
}
