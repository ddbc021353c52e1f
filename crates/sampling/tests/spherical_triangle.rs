//! Spherical-triangle sampling (Arvo 1995 / pbrt-v4) with and without the
//! bilinear cosine warp: chi-square of the sampled points against the
//! claimed solid-angle density, over triangles from tiny (Ω ≈ 1e-3 sr) to
//! nearly hemisphere-filling (Ω ≈ 5.9 sr); the sample/inverse round trip;
//! and a deliberately wrong density that must be rejected.
//!
//! The histogram lives on the triangle itself: a point with barycentrics
//! (b0, b1, b2) goes to cell (s, t) = ((1 − b0)², b2/(1 − b0)) of a square
//! grid (the inverse of the uniform-area map), and the expected mass of a
//! cell is ∫ p(ω(x)) |cos θ_x| / d² dA by Gauss–Legendre quadrature, in
//! which p(ω) is the density the sampler claims.

use glam::{DVec3, Vec2, Vec3};
use lumis_sampling::chi2::{Chi2Outcome, chi2_test, sidak_alpha};
use lumis_sampling::rng::Pcg32;
use lumis_sampling::spherical_triangle::*;

const FAMILY_ALPHA: f64 = 0.01;
const RES: usize = 16;
const SAMPLES: usize = 200_000;
/// Sub-cells per cell side for the quadrature of the expected counts.
const SUB: usize = 4;

/// Triangles seen from the origin with normal n for the warp: (vertices, n).
fn cases() -> Vec<([Vec3; 3], Vec3)> {
    let tri = |h: f32, tilt: f32| {
        let r = Vec3::new(0.0, tilt.sin(), tilt.cos());
        let base = [
            Vec3::new(-1.0, -0.8, 0.0),
            Vec3::new(1.1, -0.6, 0.0),
            Vec3::new(0.1, 1.0, 0.0),
        ];
        base.map(|v| {
            // Rotate about x by `tilt`, lift by h along z.
            Vec3::new(v.x, v.y * r.z - v.z * r.y, v.y * r.y + v.z * r.z) + Vec3::new(0.0, 0.0, h)
        })
    };
    let n1 = Vec3::new(0.3, -0.2, 0.93).normalize();
    let n2 = Vec3::new(0.9, 0.1, 0.2).normalize();
    vec![
        (tri(40.0, 0.3), n1), // ~1e-3 sr
        (tri(5.0, 0.5), n2),  // ~0.07 sr
        (tri(1.0, 0.2), n1),  // ~1.3 sr
        (tri(0.3, 0.0), n2),  // ~3.9 sr
        (tri(0.06, 0.0), n1), // ~5.9 sr
        (tri(0.5, 1.2), n2),  // oblique
    ]
}

/// Point of the triangle for cell coordinates (s, t) ∈ [0,1]².
fn point(v: [Vec3; 3], s: f64, t: f64) -> DVec3 {
    let r = s.sqrt();
    let (b0, b1, b2) = (1.0 - r, r * (1.0 - t), r * t);
    v[0].as_dvec3() * b0 + v[1].as_dvec3() * b1 + v[2].as_dvec3() * b2
}

fn cell(b: DVec3) -> usize {
    let b0 = b.x;
    let s = (1.0 - b0) * (1.0 - b0);
    let t = if b0 < 1.0 { b.z / (1.0 - b0) } else { 0.0 };
    let i = ((s * RES as f64) as usize).min(RES - 1);
    let j = ((t * RES as f64) as usize).min(RES - 1);
    i * RES + j
}

/// A sampler under test: the unit square to barycentrics on the triangle.
type Sampler<'a> = &'a dyn Fn(Vec2) -> Option<DVec3>;

/// The f32 sampler from the origin, optionally warped by `warp` weights.
fn f32_sampler(v: [Vec3; 3], warp: Option<Vec3>) -> impl Fn(Vec2) -> Option<DVec3> {
    move |u| {
        let u = match warp {
            Some(n) => sample_bilinear(u, cosine_warp_weights(v, Vec3::ZERO, n)),
            None => u,
        };
        sample_spherical_triangle(v, Vec3::ZERO, u).map(|(b, _)| b.as_dvec3())
    }
}

/// Chi-square of the sampler (optionally warped by `warp` weights) against
/// the solid-angle density `pdf(ω)`.
fn run(v: [Vec3; 3], warp: Option<Vec3>, pdf: &dyn Fn(Vec3) -> f64, seed: u64) -> Chi2Outcome {
    run_sampler(v, &f32_sampler(v, warp), &|w| pdf(w.as_vec3()), seed)
}

/// Chi-square of `sample` against the solid-angle density `pdf(ω)` (ω seen
/// from the origin).
fn run_sampler(
    v: [Vec3; 3],
    sample: Sampler,
    pdf: &dyn Fn(DVec3) -> f64,
    seed: u64,
) -> Chi2Outcome {
    let mut observed = vec![0.0; RES * RES + 1];
    let mut rng = Pcg32::new(seed, 77);
    for _ in 0..SAMPLES {
        match sample(rng.next_2d()) {
            Some(b) => observed[cell(b)] += 1.0,
            None => observed[RES * RES] += 1.0,
        }
    }
    // Expected masses: 3-point Gauss–Legendre per axis per cell.
    let gx = [
        (-(0.6f64).sqrt(), 5.0 / 9.0),
        (0.0, 8.0 / 9.0),
        ((0.6f64).sqrt(), 5.0 / 9.0),
    ];
    let (e1, e2) = ((v[1] - v[0]).as_dvec3(), (v[2] - v[0]).as_dvec3());
    let ng = e1.cross(e2);
    let area = 0.5 * ng.length();
    let ng = ng.normalize();
    let h = 1.0 / RES as f64;
    let mut expected = Vec::with_capacity(RES * RES + 1);
    for i in 0..RES {
        for j in 0..RES {
            let mut m = 0.0;
            let hs = h / SUB as f64;
            for si in 0..SUB {
                for sj in 0..SUB {
                    for &(xs, ws) in &gx {
                        for &(xt, wt) in &gx {
                            let s = h * i as f64 + hs * (si as f64 + 0.5 + 0.5 * xs);
                            let t = h * j as f64 + hs * (sj as f64 + 0.5 + 0.5 * xt);
                            let x = point(v, s, t);
                            let d2 = x.length_squared();
                            let w = x / d2.sqrt();
                            let jac = w.dot(ng).abs() / d2 * area; // dω / (ds dt)
                            m += ws * wt * 0.25 * hs * hs * jac * pdf(w);
                        }
                    }
                }
            }
            expected.push(m * SAMPLES as f64);
        }
    }
    let total: f64 = expected.iter().sum::<f64>() / SAMPLES as f64;
    expected.push((1.0 - total).max(0.0) * SAMPLES as f64);
    chi2_test(&observed, &expected, 5.0)
}

fn uniform_pdf(v: [Vec3; 3]) -> impl Fn(Vec3) -> f64 {
    move |_w| 1.0 / f64::from(triangle_solid_angle(v, Vec3::ZERO))
}

fn warped_pdf(v: [Vec3; 3], n: Vec3) -> impl Fn(Vec3) -> f64 {
    move |w| {
        let u = invert_spherical_triangle_sample(v, Vec3::ZERO, w);
        let wts = cosine_warp_weights(v, Vec3::ZERO, n);
        f64::from(bilinear_pdf(u, wts)) / f64::from(triangle_solid_angle(v, Vec3::ZERO))
    }
}

#[test]
fn uniform_and_warped_match_their_density() {
    let cases = cases();
    let alpha = sidak_alpha(FAMILY_ALPHA, 2 * cases.len());
    for (k, &(v, n)) in cases.iter().enumerate() {
        let omega = triangle_solid_angle(v, Vec3::ZERO);
        let o = run(v, None, &uniform_pdf(v), k as u64);
        println!("case {k} Ω = {omega:.4e} uniform: {o:?}");
        assert!(o.passes(alpha), "uniform, case {k}, Ω {omega}: {o:?}");
        let o = run(v, Some(n), &warped_pdf(v, n), 100 + k as u64);
        println!("case {k} Ω = {omega:.4e} warped: {o:?}");
        assert!(o.passes(alpha), "warped, case {k}, Ω {omega}: {o:?}");
    }
}

/// The warped sampler tested against the unwarped density fails: the test
/// can tell a wrong pdf.
#[test]
fn wrong_density_is_rejected() {
    let (v, _) = cases()[2];
    let n = Vec3::new(0.95, 0.0, 0.3).normalize();
    let o = run(v, Some(n), &uniform_pdf(v), 9);
    assert!(!o.passes(sidak_alpha(FAMILY_ALPHA, 1)), "{o:?}");
}

#[test]
fn inverse_round_trips() {
    let mut rng = Pcg32::new(3, 4);
    for (v, n) in cases() {
        if triangle_solid_angle(v, Vec3::ZERO) < 0.05 {
            continue; // the inverse snaps u.x to 0 within 0.1° of vertex 0
        }
        let wts = cosine_warp_weights(v, Vec3::ZERO, n);
        for _ in 0..2000 {
            let u = Vec2::new(rng.next_f32(), rng.next_f32()) * 0.98 + Vec2::splat(0.01);
            let (b, _) = sample_spherical_triangle(v, Vec3::ZERO, u).unwrap();
            let x = v[0] * b.x + v[1] * b.y + v[2] * b.z;
            let back = invert_spherical_triangle_sample(v, Vec3::ZERO, x.normalize());
            assert!((back - u).abs().max_element() < 1e-2, "{u} -> {back}");
            let p = sample_bilinear(u, wts);
            let q = invert_bilinear_sample(p, wts);
            assert!((q - u).abs().max_element() < 1e-4, "{u} -> {p} -> {q}");
            assert!(bilinear_pdf(p, wts) > 0.0);
        }
    }
}

#[test]
fn degenerate_triangles_give_none() {
    let v = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(0.0, 0.0, 3.0),
    ];
    assert!(sample_spherical_triangle(v, Vec3::ZERO, Vec2::splat(0.5)).is_none());
    assert_eq!(triangle_solid_angle(v, Vec3::ZERO), 0.0);
}

/// Threshold sweep (run with `--ignored --nocapture`): p-values of the
/// uniform sampler for shrinking and growing solid angles.
#[test]
#[ignore]
fn threshold_sweep() {
    for h in [
        3000.0f32, 1000.0, 300.0, 200.0, 100.0, 30.0, 0.1, 0.05, 0.03, 0.02, 0.01, 0.005,
    ] {
        let v = [
            Vec3::new(-1.0, -0.8, h),
            Vec3::new(1.1, -0.6, h),
            Vec3::new(0.1, 1.0, h),
        ];
        let o = run(v, None, &uniform_pdf(v), 5);
        println!(
            "h {h} Ω {:.3e}: p = {:.3e} stat {:.1} dof {}",
            triangle_solid_angle(v, Vec3::ZERO),
            o.p_value,
            o.statistic,
            o.dof
        );
    }
}

/// Triangles whose plane passes at height `h` from the origin, beside it
/// (the nearest edge about 0.6 away): from the origin each is a sliver
/// along the horizon, Ω ≈ 1.3·h. With a receiver normal for the warp: in
/// the triangle's plane (a wall beside an emitter) and along it (a ceiling
/// around a lamp just below it).
fn near_plane_cases(h: f32) -> Vec<([Vec3; 3], Vec3)> {
    let base = [
        Vec3::new(0.4, -0.8, h),
        Vec3::new(2.1, -0.5, h),
        Vec3::new(1.0, 1.1, h),
    ];
    vec![
        (base, Vec3::new(0.9, 0.1, 0.1).normalize()),
        (base.map(|p| Vec3::new(p.z, p.x, p.y)), Vec3::X),
    ]
}

/// The f64 sampler of `in_f64`, from the origin, behind the f32 warp.
fn f64_sampler(v: [Vec3; 3], warp: Option<Vec3>) -> impl Fn(Vec2) -> Option<DVec3> {
    move |u| {
        let u = match warp {
            Some(n) => sample_bilinear(u, cosine_warp_weights(v, Vec3::ZERO, n)),
            None => u,
        };
        in_f64::sample_spherical_triangle(v.map(Vec3::as_dvec3), DVec3::ZERO, u.as_dvec2())
            .map(|(b, _)| b)
    }
}

/// The density of [`f64_sampler`]: bilinear_pdf(u)/Ω with u and Ω in f64.
fn f64_pdf(v: [Vec3; 3], warp: Option<Vec3>) -> impl Fn(DVec3) -> f64 {
    let vd = v.map(Vec3::as_dvec3);
    let omega = in_f64::triangle_solid_angle(vd, DVec3::ZERO);
    move |w| {
        let warp_pdf = match warp {
            Some(n) => {
                let u = in_f64::invert_spherical_triangle_sample(vd, DVec3::ZERO, w);
                f64::from(bilinear_pdf(
                    u.as_vec2(),
                    cosine_warp_weights(v, Vec3::ZERO, n),
                ))
            }
            None => 1.0,
        };
        warp_pdf / omega
    }
}

/// Heights of [`near_plane_cases`]: 1e-2 is where area sampling took over
/// before the f64 routines; 1e-7 is the f32 rounding of the coordinates.
const NEAR_PLANE_HEIGHTS: [f32; 6] = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7];

/// Near a triangle's plane the f64 sampler, uniform and warped, follows the
/// f64 density (chi-square, Šidák-corrected over every case).
#[test]
fn f64_sampler_matches_its_density_near_the_plane() {
    let tests = 2 * 2 * NEAR_PLANE_HEIGHTS.len();
    let alpha = sidak_alpha(FAMILY_ALPHA, tests);
    let mut seed = 500;
    for h in NEAR_PLANE_HEIGHTS {
        for (k, (v, n)) in near_plane_cases(h).into_iter().enumerate() {
            for warp in [None, Some(n)] {
                seed += 1;
                let o = run_sampler(v, &f64_sampler(v, warp), &f64_pdf(v, warp), seed);
                println!("h {h:e} case {k} warp {}: {o:?}", warp.is_some());
                assert!(o.passes(alpha), "h {h:e} case {k} warp {warp:?}: {o:?}");
            }
        }
    }
}

/// Why the f64 routines exist: at 1e-5 of the way to the plane the f32
/// construction no longer follows its density (its sliver is off by a
/// fraction of its own width), and this harness tells.
#[test]
fn f32_sampler_fails_near_the_plane() {
    let (v, _) = near_plane_cases(1e-5)[0];
    let o = run_sampler(v, &f32_sampler(v, None), &f64_pdf(v, None), 9);
    println!("{o:?}");
    assert!(!o.passes(sidak_alpha(FAMILY_ALPHA, 1)), "{o:?}");
}

/// The f64 sample/inverse round trip near the plane.
#[test]
fn f64_inverse_round_trips_near_the_plane() {
    let mut rng = Pcg32::new(8, 9);
    for h in NEAR_PLANE_HEIGHTS {
        for (v, _) in near_plane_cases(h) {
            let vd = v.map(Vec3::as_dvec3);
            for _ in 0..2000 {
                let u = (rng.next_2d() * 0.98 + Vec2::splat(0.01)).as_dvec2();
                let (b, _) = in_f64::sample_spherical_triangle(vd, DVec3::ZERO, u).unwrap();
                let x = vd[0] * b.x + vd[1] * b.y + vd[2] * b.z;
                let back = in_f64::invert_spherical_triangle_sample(vd, DVec3::ZERO, x.normalize());
                assert!(
                    (back - u).abs().max_element() < 1e-9,
                    "h {h:e}: {u} -> {back}"
                );
            }
        }
    }
}
