//! Direction warps: chi-square against their pdfs over the sphere, pdfs
//! integrate to 1, inverses, and wrong variants that must be rejected.

use glam::{Vec2, Vec3};
use lumis_sampling::chi2::{SphereChi2, integrate_sphere, sidak_alpha, sphere_chi2};
use lumis_sampling::warp::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed, TestRunner};

const FAMILY_ALPHA: f64 = 0.01;
/// Passing sphere_chi2 tests in this file.
const PASSING_TESTS: usize = 4;

fn alpha() -> f64 {
    sidak_alpha(FAMILY_ALPHA, PASSING_TESTS)
}

fn params(seed: u64) -> SphereChi2 {
    SphereChi2 {
        res_cos: 16,
        res_phi: 32,
        samples: 500_000,
        seed,
    }
}

fn cos_pdf(w: Vec3) -> f64 {
    f64::from(cosine_hemisphere_pdf(w.z))
}
fn hemi_pdf(w: Vec3) -> f64 {
    if w.z > 0.0 {
        f64::from(uniform_hemisphere_pdf())
    } else {
        0.0
    }
}
fn sphere_pdf(_w: Vec3) -> f64 {
    f64::from(uniform_sphere_pdf())
}

#[test]
fn pdfs_integrate_to_one() {
    for (name, pdf) in [
        ("cos", cos_pdf as fn(Vec3) -> f64),
        ("hemi", hemi_pdf),
        ("sphere", sphere_pdf),
    ] {
        let total = integrate_sphere(&pdf, 16, 32);
        assert!((total - 1.0).abs() < 1e-6, "{name}: {total}");
    }
}

#[test]
fn cosine_hemisphere_matches_pdf() {
    let out = sphere_chi2(
        params(1),
        |r| Some(square_to_cosine_hemisphere(r.next_2d())),
        cos_pdf,
    );
    assert!(out.passes(alpha()), "{out}");
}

#[test]
fn uniform_hemisphere_matches_pdf() {
    let out = sphere_chi2(
        params(2),
        |r| Some(square_to_uniform_hemisphere(r.next_2d())),
        hemi_pdf,
    );
    assert!(out.passes(alpha()), "{out}");
}

#[test]
fn uniform_sphere_matches_pdf() {
    let out = sphere_chi2(
        params(3),
        |r| Some(square_to_uniform_sphere(r.next_2d())),
        sphere_pdf,
    );
    assert!(out.passes(alpha()), "{out}");
}

/// The concentric map is uniform on the disk: on a grid uniform in
/// (r², φ) every cell has the same area, so the same expected count.
#[test]
fn concentric_disk_is_uniform() {
    use lumis_sampling::chi2::chi2_test;
    let (nr, nphi, samples) = (16usize, 32usize, 500_000usize);
    let mut observed = vec![0.0; nr * nphi];
    let mut rng = lumis_sampling::rng::Pcg32::new(4, 0);
    for _ in 0..samples {
        let d = square_to_uniform_disk_concentric(rng.next_2d());
        let r2 = f64::from(d.length_squared());
        assert!(r2 <= 1.0 + 1e-6);
        let mut phi = f64::from(d.y).atan2(f64::from(d.x));
        if phi < 0.0 {
            phi += std::f64::consts::TAU;
        }
        let i = ((r2 * nr as f64) as usize).min(nr - 1);
        let j = ((phi / std::f64::consts::TAU * nphi as f64) as usize).min(nphi - 1);
        observed[i * nphi + j] += 1.0;
    }
    let expected = vec![samples as f64 / (nr * nphi) as f64; nr * nphi];
    let out = chi2_test(&observed, &expected, 5.0);
    assert!(out.passes(alpha()), "{out}");
}

#[test]
fn wrong_warps_are_rejected() {
    // Right sampler, wrong pdf.
    let out = sphere_chi2(
        params(11),
        |r| Some(square_to_cosine_hemisphere(r.next_2d())),
        hemi_pdf,
    );
    assert!(!out.passes(alpha()), "cosine vs uniform pdf: {out}");
    // Sampler with z = u0 (uniform) claimed cosine-distributed.
    let out = sphere_chi2(
        params(12),
        |r| Some(square_to_uniform_hemisphere(r.next_2d())),
        cos_pdf,
    );
    assert!(!out.passes(alpha()), "uniform vs cosine pdf: {out}");
    // The classic wrong sphere: uniform θ instead of uniform cos θ.
    let out = sphere_chi2(
        params(13),
        |r| {
            let u = r.next_2d();
            let theta = std::f32::consts::PI * u.x;
            let phi = std::f32::consts::TAU * u.y;
            Some(Vec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            ))
        },
        sphere_pdf,
    );
    assert!(!out.passes(alpha()), "uniform theta: {out}");
    // A pdf off by 2% in one hemisphere half (not normalised).
    let out = sphere_chi2(
        params(14),
        |r| Some(square_to_uniform_sphere(r.next_2d())),
        |w| sphere_pdf(w) * if w.x > 0.0 { 1.02 } else { 0.98 },
    );
    assert!(!out.passes(alpha()), "2% pdf bias: {out}");
}

fn runner(seed: u64) -> TestRunner {
    TestRunner::new(Config {
        cases: 512,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    })
}

/// Distance on `[0,1)²` treating the second (azimuthal) coordinate as
/// periodic: φ = 0 and φ → 2π are the same direction.
fn periodic_dist(a: Vec2, b: Vec2) -> f32 {
    let dy = (a.y - b.y).abs();
    (a.x - b.x).abs().max(dy.min(1.0 - dy))
}

#[test]
fn inverses_round_trip() {
    runner(0x1a)
        .run(&(0.0f32..1.0, 0.0f32..1.0), |(a, b)| {
            let u = Vec2::new(a, b);
            let w = square_to_cosine_hemisphere(u);
            prop_assert!((w.length() - 1.0).abs() < 1e-5 && w.z >= 0.0);
            let back = cosine_hemisphere_to_square(w);
            prop_assert!((back - u).abs().max_element() < 2e-4, "cos {u} -> {back}");
            let d = square_to_uniform_disk_concentric(u);
            let back = uniform_disk_concentric_to_square(d);
            prop_assert!((back - u).abs().max_element() < 2e-4, "disk {u} -> {back}");

            let w = square_to_uniform_hemisphere(u);
            prop_assert!((w.length() - 1.0).abs() < 1e-5 && w.z >= 0.0);
            let back = uniform_hemisphere_to_square(w);
            prop_assert!(periodic_dist(back, u) < 2e-4, "hemi {u} -> {back}");
            prop_assert!(back.cmpge(Vec2::ZERO).all() && back.cmplt(Vec2::ONE).all());

            let w = square_to_uniform_sphere(u);
            prop_assert!((w.length() - 1.0).abs() < 1e-5);
            let back = uniform_sphere_to_square(w);
            prop_assert!(periodic_dist(back, u) < 2e-4, "sphere {u} -> {back}");
            Ok(())
        })
        .unwrap();
}

#[test]
fn warp_edges_are_finite() {
    let edge = 1.0 - 2f32.powi(-24);
    for &a in &[0.0, 0.5, edge] {
        for &b in &[0.0, 0.5, edge] {
            let u = Vec2::new(a, b);
            for w in [
                square_to_cosine_hemisphere(u),
                square_to_uniform_hemisphere(u),
                square_to_uniform_sphere(u),
            ] {
                assert!(
                    w.is_finite() && (w.length() - 1.0).abs() < 1e-5,
                    "{u} -> {w}"
                );
            }
            assert!(square_to_uniform_disk_concentric(u).length() <= 1.0 + 1e-6);
        }
    }
    assert_eq!(cosine_hemisphere_pdf(-0.5), 0.0);
    assert_eq!(cosine_hemisphere_pdf(f32::NAN), 0.0);
    assert_eq!(
        uniform_disk_concentric_to_square(Vec2::ZERO),
        Vec2::splat(0.5)
    );
}
