//! Triangle point picking: inside, uniform (chi-square over 4^k congruent
//! sub-triangles from midpoint subdivision), and the 3-D mapping.

use glam::{Vec2, Vec3};
use lumis_sampling::chi2::{chi2_test, sidak_alpha};
use lumis_sampling::rng::Pcg32;
use lumis_sampling::sampler::sobol_4d_first_set;
use lumis_sampling::triangle::{
    invert_triangle_low_distortion, sample_triangle, sample_triangle_barycentric,
    sample_triangle_low_distortion, triangle_area, uniform_triangle_pdf,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed, TestRunner};

const FAMILY_ALPHA: f64 = 0.01;
/// Passing chi-square tests in this file.
const PASSING_TESTS: usize = 2;

/// Index of the sub-triangle, among the 4^k = m² congruent ones obtained by
/// `k` midpoint subdivisions of the barycentric simplex `{b1, b2 ≥ 0,
/// b1 + b2 ≤ 1}`, containing `(b1, b2)`. The simplex splits into grid
/// squares `(i, j)` of side 1/m with `i + j ≤ m − 1`, each cut by its
/// anti-diagonal into a lower and (if `i + j ≤ m − 2`) an upper triangle.
/// Points on the hypotenuse (measure zero) go to a neighbouring cell.
fn subtriangle(b1: f32, b2: f32, m: usize) -> usize {
    let (x, y) = (f64::from(b1) * m as f64, f64::from(b2) * m as f64);
    let (mut i, mut j) = ((x as usize).min(m - 1), (y as usize).min(m - 1));
    let mut upper = (x - i as f64) + (y - j as f64) > 1.0;
    while i + j > m - 1 {
        if i > j {
            i -= 1
        } else {
            j -= 1
        }
        upper = true;
    }
    if i + j == m - 1 {
        upper = false;
    }
    (i * m + j) * 2 + usize::from(upper)
}

fn triangle_chi2(
    k: u32,
    samples: usize,
    seed: u64,
    sample: impl Fn(Vec2) -> Vec3,
) -> lumis_sampling::chi2::Chi2Outcome {
    let m = 1usize << k;
    let mut observed = vec![0.0; 2 * m * m];
    let mut expected = vec![0.0; 2 * m * m];
    for i in 0..m {
        for j in 0..m - i {
            expected[(i * m + j) * 2] = samples as f64 / (m * m) as f64;
            if i + j + 2 <= m {
                expected[(i * m + j) * 2 + 1] = samples as f64 / (m * m) as f64;
            }
        }
    }
    let mut rng = Pcg32::new(seed, 3);
    for _ in 0..samples {
        let b = sample(rng.next_2d());
        observed[subtriangle(b.y, b.z, m)] += 1.0;
    }
    chi2_test(&observed, &expected, 5.0)
}

#[test]
fn barycentric_sampling_is_uniform() {
    let alpha = sidak_alpha(FAMILY_ALPHA, PASSING_TESTS);
    let out = triangle_chi2(4, 1_000_000, 1, sample_triangle_barycentric);
    assert_eq!(out.dof, 255);
    assert!(out.passes(alpha), "{out}");
}

#[test]
fn low_distortion_sampling_is_uniform() {
    let alpha = sidak_alpha(FAMILY_ALPHA, PASSING_TESTS);
    let out = triangle_chi2(4, 1_000_000, 4, sample_triangle_low_distortion);
    assert_eq!(out.dof, 255);
    assert!(out.passes(alpha), "{out}");
}

/// Heitz's map is a bijection of the square onto the triangle: the inverse
/// gives back every `u` (the parallelogram method's fold cannot: its two
/// halves land on one triangle).
#[test]
fn low_distortion_map_inverts() {
    let n = 97;
    for i in 0..n {
        for j in 0..n {
            let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            let b = sample_triangle_low_distortion(u);
            assert!(
                b.min_element() >= 0.0 && (b.element_sum() - 1.0).abs() < 1e-6,
                "{b}"
            );
            let back = invert_triangle_low_distortion(b);
            assert!(
                (back - u).abs().max_element() < 2e-6,
                "{u} -> {b} -> {back}"
            );
        }
    }
    let folded = Vec2::new(0.9, 0.8);
    let back = invert_triangle_low_distortion(sample_triangle_barycentric(folded));
    assert!((back - folded).abs().max_element() > 0.1);
}

/// Stratification kept: 256 points of an Owen-scrambled (0,2)-net estimate
/// the mean of b1 over the triangle (1/3) with an RMS error over 64
/// scrambles at most half the parallelogram method's, whose fold cuts the
/// integrand along the diagonal (measured: 1.9e-4 against 5.0e-3).
#[test]
fn low_distortion_map_keeps_the_nets_strata() {
    let rms = |map: fn(Vec2) -> Vec3| {
        let mut sq = 0.0f64;
        for seed in 0..64u32 {
            let mean = (0..256u32)
                .map(|i| {
                    let p = sobol_4d_first_set(i, 0x9e37_79b9 ^ seed.wrapping_mul(0x85eb_ca6b));
                    f64::from(map(Vec2::new(p[0], p[1])).y)
                })
                .sum::<f64>()
                / 256.0;
            sq += (mean - 1.0 / 3.0).powi(2);
        }
        (sq / 64.0).sqrt()
    };
    let (heitz, fold) = (
        rms(sample_triangle_low_distortion),
        rms(sample_triangle_barycentric),
    );
    println!("RMS error, 256 net points: Heitz {heitz:.3e}, parallelogram {fold:.3e}");
    assert!(
        heitz < 0.5 * fold,
        "Heitz {heitz} against parallelogram {fold}"
    );
}

#[test]
fn wrong_triangle_samplers_are_rejected() {
    let alpha = sidak_alpha(FAMILY_ALPHA, PASSING_TESTS);
    // Classic mistake: b1 = u0, b2 = (1 − u0)·u1 crowds the b1 → 1 corner.
    let out = triangle_chi2(4, 1_000_000, 2, |u| {
        let (b1, b2) = (u.x, (1.0 - u.x) * u.y);
        Vec3::new(1.0 - b1 - b2, b1, b2)
    });
    assert!(!out.passes(alpha), "{out}");
    // Rejection-free but non-uniform: normalising three uniforms.
    let out = triangle_chi2(4, 1_000_000, 3, |u| {
        let v = Vec3::new(u.x, u.y, 0.5);
        v / (v.x + v.y + v.z)
    });
    assert!(!out.passes(alpha), "{out}");
}

#[test]
fn subtriangle_index_is_sane() {
    // m = 2: four sub-triangles; corner points map to their corner cells.
    assert_eq!(subtriangle(0.1, 0.1, 2), 0);
    assert_eq!(subtriangle(0.4, 0.4, 2), 1);
    assert_eq!(subtriangle(0.6, 0.1, 2), 4);
    assert_eq!(subtriangle(0.1, 0.6, 2), 2);
    // On the hypotenuse: assigned to a lower (always existing) cell.
    assert_eq!(subtriangle(0.5, 0.5, 2), 4);
    assert_eq!(subtriangle(1.0, 0.0, 2), 4);
    assert_eq!(subtriangle(0.0, 1.0, 2), 2);
}

fn runner() -> TestRunner {
    TestRunner::new(Config {
        cases: 256,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(0x7e1),
        failure_persistence: None,
        ..Config::default()
    })
}

#[test]
fn samples_are_inside() {
    let edge = 1.0 - 2f32.powi(-24);
    let special = [0.0, 0.5, edge, 2f32.powi(-24), 0.25, 0.75];
    for &a in &special {
        for &b in &special {
            let bc = sample_triangle_barycentric(Vec2::new(a, b));
            assert!(bc.min_element() >= 0.0 && bc.max_element() <= 1.0, "{bc}");
            assert!(
                (bc.x + bc.y + bc.z - 1.0).abs() <= 2.0 * f32::EPSILON,
                "{bc}"
            );
        }
    }
    runner()
        .run(&(0.0f32..1.0, 0.0f32..1.0), |(a, b)| {
            let bc = sample_triangle_barycentric(Vec2::new(a, b));
            prop_assert!(bc.min_element() >= 0.0 && bc.max_element() <= 1.0);
            prop_assert!((bc.x + bc.y + bc.z - 1.0).abs() <= 2.0 * f32::EPSILON);
            Ok(())
        })
        .unwrap();
}

#[test]
fn point_is_barycentric_combination() {
    let (p0, p1, p2) = (
        Vec3::new(1.0, 2.0, 3.0),
        Vec3::new(-2.0, 0.5, 1.0),
        Vec3::new(0.0, -1.0, 4.0),
    );
    let n = (p1 - p0).cross(p2 - p0).normalize();
    runner()
        .run(&(0.0f32..1.0, 0.0f32..1.0), |(a, b)| {
            let (p, bc) = sample_triangle(p0, p1, p2, Vec2::new(a, b));
            let q = bc.x * p0 + bc.y * p1 + bc.z * p2;
            prop_assert!((p - q).length() < 1e-5);
            prop_assert!((p - p0).dot(n).abs() < 1e-5, "off the plane");
            Ok(())
        })
        .unwrap();
}

#[test]
fn area_and_pdf() {
    let (p0, p1, p2) = (
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 3.0, 0.0),
    );
    assert_eq!(triangle_area(p0, p1, p2), 3.0);
    assert_eq!(uniform_triangle_pdf(p0, p1, p2), 1.0 / 3.0);
    assert_eq!(uniform_triangle_pdf(p0, p1, p1), 0.0);
    assert_eq!(uniform_triangle_pdf(p0, Vec3::splat(f32::NAN), p2), 0.0);
    // Tiny (but non-zero) area whose reciprocal overflows: 0, never inf.
    let tiny = Vec3::new(1e-30, 0.0, 0.0);
    let pdf = uniform_triangle_pdf(p0, tiny, Vec3::new(0.0, 1e-30, 0.0));
    assert!(pdf.is_finite());
}
