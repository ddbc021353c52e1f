//! Light samples of triangles that fill most of a receiver's sky, drawn by
//! the receiver's cosine (`MIN_COSINE_FORM_FACTOR`): the whole light
//! sampler's direction density — selection, the cosine tries and their
//! misses — against the pdf it reports for the same directions
//! (`pdf_triangle_hit`, what MIS uses), by chi-square over the sphere, for a
//! lamp far larger than its height above the receiver, on both sides, from
//! a tilted receiver whose plane it crosses and from a vertical one (where
//! the part above the receiver's plane is sampled,
//! `MIN_CLIPPED_COSINE_FORM_FACTOR`); and the sample's reported pdf equals
//! the hit pdf. The lamp is a square, whose two halves are sampled as one
//! quad where it fills the receiver's sky (`LightBvh`, "Whole quads"), and
//! then its first half alone, a triangle lamp sampled as one triangle. Then receivers near the lamp's plane, where it is sampled
//! as a spherical triangle in f64: unbiased, and with bounded variance.

use glam::{Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_lights::{LightMemo, LightOptions, LightSampler, ShadingPoint};
use lumis_materials::{Bsdf, Material};

const ALPHA: f64 = 0.01;

/// A square lamp of half-size `half` at height `h` (two triangles).
fn lamp(half: f32, h: f32) -> (TriangleMesh, Vec<Material>) {
    let mut m = TriangleMesh::default();
    let c = [
        Vec3::new(-half, h, -half),
        Vec3::new(half, h, -half),
        Vec3::new(half, h, half),
        Vec3::new(-half, h, half),
    ];
    m.positions.extend(c);
    m.normals.extend([Vec3::ZERO; 4]);
    m.uvs.extend([Vec2::ZERO; 4]);
    m.triangles.push([0, 1, 2]);
    m.triangles.push([0, 2, 3]);
    m.material.extend([0, 0]);
    m.object.extend([0, 0]);
    let mat = Material {
        emission: Vec3::splat(2.0),
        ..Material::new(
            "lamp",
            Bsdf::Diffuse {
                albedo: Vec3::splat(0.5),
            },
        )
    };
    (m, vec![mat])
}

/// Lambert/Arvo: ∫_T w dω = ½ Σ θ_i γ_i over the triangle's edges (the
/// vector irradiance of a unit-radiance polygon), oriented towards `a`'s side
/// by the caller. Exact f64 reference for the test functions below.
fn vector_irradiance(v: [Vec3; 3], p: Vec3) -> [f64; 3] {
    let d: Vec<[f64; 3]> = v
        .iter()
        .map(|x| {
            let e = *x - p;
            let l = (e.x as f64).hypot(e.y as f64).hypot(e.z as f64);
            [e.x as f64 / l, e.y as f64 / l, e.z as f64 / l]
        })
        .collect();
    let mut s = [0.0f64; 3];
    for i in 0..3 {
        let (a, b) = (d[i], d[(i + 1) % 3]);
        let c = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        let cl = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let theta = cl.atan2(dot);
        for k in 0..3 {
            s[k] += 0.5 * theta * c[k] / cl;
        }
    }
    s
}

/// Solid angle of triangle `v` from `p` (Van Oosterom–Strackee), f64.
fn solid_angle(v: [Vec3; 3], p: Vec3) -> f64 {
    let d: Vec<[f64; 3]> = v
        .iter()
        .map(|x| {
            let e = *x - p;
            [e.x as f64, e.y as f64, e.z as f64]
        })
        .collect();
    let len = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (a, b, c) = (d[0], d[1], d[2]);
    let bc = [
        b[1] * c[2] - b[2] * c[1],
        b[2] * c[0] - b[0] * c[2],
        b[0] * c[1] - b[1] * c[0],
    ];
    let num = dot(a, bc).abs();
    let (la, lb, lc) = (len(a), len(b), len(c));
    let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    2.0 * num.atan2(den)
}

/// What light sampling covers of triangle `v` from the receiver (`p`,
/// normal `n`): the whole triangle when it is wholly on one side of the
/// receiver's plane or too little of it is on `n`'s side for cosine sampling
/// (spherical sampling then covers all of it), else its part on `n`'s side
/// (light counts there only: `ShadingPoint::ns`), fanned into triangles
/// (Sutherland–Hodgman).
fn clipped_fan(v: [Vec3; 3], p: Vec3, n: Vec3) -> Vec<[Vec3; 3]> {
    let h = v.map(|x| n.dot(x - p));
    if h.iter().all(|&h| h >= 0.0) || h.iter().all(|&h| h <= 0.0) {
        return vec![v];
    }
    let phi = lumis_sampling::projected_triangle::CosineSectors::new_clipped(v, p, n)
        .map_or(0.0, |s| s.phi);
    if phi < lumis_lights::MIN_CLIPPED_COSINE_FORM_FACTOR * std::f32::consts::PI {
        return vec![v];
    }
    fan_above(v, p, n)
}

/// What light sampling covers of a square lamp of two triangles `tris`
/// (corners `quad` in order) from the receiver (`p`, normal `n`): where the
/// quad crosses the receiver's plane and its part on `n`'s side is large
/// enough to be cosine-sampled whole (`MIN_CLIPPED_COSINE_FORM_FACTOR`),
/// that part of both triangles; else each triangle as [`clipped_fan`] has it.
fn lamp_coverage(tris: &[[Vec3; 3]], quad: [Vec3; 4], p: Vec3, n: Vec3) -> Vec<[Vec3; 3]> {
    let h = quad.map(|x| n.dot(x - p));
    let crosses = h.iter().any(|&h| h < 0.0) && h.iter().any(|&h| h > 0.0);
    let phi = lumis_sampling::projected_triangle::CosineSectors::new_clipped_quad(quad, p, n)
        .map_or(0.0, |s| s.phi);
    if tris.len() == 2
        && crosses
        && phi >= lumis_lights::MIN_CLIPPED_COSINE_FORM_FACTOR * std::f32::consts::PI
    {
        return tris.iter().flat_map(|&t| fan_above(t, p, n)).collect();
    }
    tris.iter().flat_map(|&t| clipped_fan(t, p, n)).collect()
}

/// The part of triangle `v` on `n`'s side of the plane through `p`, fanned
/// into triangles (Sutherland–Hodgman).
fn fan_above(v: [Vec3; 3], p: Vec3, n: Vec3) -> Vec<[Vec3; 3]> {
    let h = v.map(|x| n.dot(x - p));
    let mut poly = Vec::new();
    for i in 0..3 {
        let j = (i + 1) % 3;
        if h[i] >= 0.0 {
            poly.push(v[i]);
        }
        if (h[i] >= 0.0) != (h[j] >= 0.0) {
            poly.push(v[i] + (v[j] - v[i]) * (h[i] / (h[i] - h[j])));
        }
    }
    (1..poly.len().saturating_sub(1))
        .map(|i| [poly[0], poly[i], poly[i + 1]])
        .collect()
}

fn receivers() -> Vec<(Vec3, Vec3)> {
    vec![
        (Vec3::ZERO, Vec3::Y),
        (Vec3::new(2.5, 0.0, -1.0), Vec3::Y),
        // Normal facing away from the lamp (cosine about −ns).
        (Vec3::new(-1.0, 0.0, 0.5), -Vec3::Y),
        // Tilted receiver: the lamp crosses its plane (its far corner at
        // x = z = −4 is below it), so the light sampled is the part above.
        (
            Vec3::new(0.5, 0.2, 0.0),
            Vec3::new(0.15, 1.0, 0.1).normalize(),
        ),
        // A vertical receiver under the lamp (the side of a sphere).
        (Vec3::new(0.3, 0.15, -0.2), Vec3::X),
    ]
}

fn shading_point(p: Vec3, ns: Vec3) -> ShadingPoint {
    ShadingPoint {
        p,
        p_error: Vec3::ZERO,
        n: ns,
        ns,
        cos_warp: true,
    }
}

/// The two-sided normal quantile of `ALPHA` Šidák-corrected for `tests`
/// z-tests.
fn z_critical(tests: usize) -> f64 {
    let a = 1.0 - (1.0 - ALPHA).powf(1.0 / tests as f64);
    statrs::distribution::ContinuousCDF::inverse_cdf(
        &statrs::distribution::Normal::new(0.0, 1.0).unwrap(),
        1.0 - a / 2.0,
    )
}

/// z-tests of the first `exact.len()` means of [`light_sample_moments`]
/// against their exact values. The standard error is floored at 1e-6 of the
/// value (the nearly zero-variance estimates, g = cos θ under cosine
/// sampling, differ from f64 by f32 rounding only) and at `abs_floor`.
fn assert_means_match<const K: usize>(
    k: usize,
    sums: &[f64; K],
    sq: &[f64; K],
    n: usize,
    exact: &[f64],
    z_crit: f64,
    abs_floor: f64,
) {
    for (j, &want) in exact.iter().enumerate() {
        let mean = sums[j] / n as f64;
        let var = (sq[j] / n as f64 - mean * mean).max(0.0);
        let se = (var / n as f64)
            .sqrt()
            .max(1e-6 * want.abs())
            .max(abs_floor);
        let z = (mean - want) / se;
        println!("receiver {k}, g{j}: {mean:.6e} vs {want:.6e} (z = {z:.2})");
        assert!(
            z.abs() < z_crit,
            "receiver {k}, g{j}: {mean} vs {want} (z = {z})"
        );
    }
}

/// `n` light samples from `sp`: for each test function g_j (of the sampled
/// direction) the sum and the sum of squares of g_j(ω)/p(ω) (a failed
/// sample counts as 0), and the largest relative difference between a
/// sample's pdf and the hit pdf of its point.
#[allow(clippy::too_many_arguments)]
fn light_sample_moments<const K: usize>(
    ls: &LightSampler,
    opts: LightOptions,
    mesh: &TriangleMesh,
    sp: &ShadingPoint,
    rng: &mut lumis_sampling::rng::Pcg32,
    n: usize,
    g: impl Fn(Vec3) -> [f64; K],
) -> ([f64; K], [f64; K], f32) {
    let mut sums = [0.0f64; K];
    let mut sq = [0.0f64; K];
    let mut worst = 0.0f32;
    for _ in 0..n {
        let Some(s) = ls.sample(
            opts,
            mesh,
            sp,
            rng.next_2d(),
            rng.next_2d(),
            &mut LightMemo::new(),
        ) else {
            continue;
        };
        let h = ls.pdf_triangle_hit(opts, mesh, sp, s.prim, s.p, &mut LightMemo::new());
        worst = worst.max((h - s.pdf).abs() / s.pdf);
        let gs = g(s.wi);
        for j in 0..K {
            let x = gs[j] / s.pdf as f64;
            sums[j] += x;
            sq[j] += x * x;
        }
    }
    (sums, sq, worst)
}

/// E[g(ω)/p(ω)] = ∫_lamp g dω for g = 1 (the solid angle) and g = ω·a for
/// three axes a (the vector irradiance): exact values, z-tests with Šidák
/// correction. A density off by a constant (a wrong miss correction) or in
/// shape (cos² for cos) fails one of them. And the sample's pdf equals the
/// hit pdf for the same point.
#[test]
fn cosine_sampled_lamp_integrates_exactly() {
    let rs = receivers();
    let z_crit = z_critical(2 * rs.len() * 4);
    let mut rng = lumis_sampling::rng::Pcg32::new(99, 1);
    // The square lamp, whose halves are sampled as one quad where it fills
    // the receiver's sky, and its first half alone, a triangle lamp.
    for halves in [2, 1] {
        let (mut mesh, materials) = lamp(4.0, 0.6);
        mesh.triangles.truncate(halves);
        mesh.material.truncate(halves);
        mesh.object.truncate(halves);
        let quad = [0, 1, 2, 3].map(|i| mesh.positions[i]);
        let tris: Vec<[Vec3; 3]> = (0..halves as u32).map(|i| mesh.vertices(i)).collect();
        let ls = LightSampler::build(&mesh, &materials);
        cosine_lamp_integrals(&ls, &mesh, &tris, quad, &rs, z_crit, &mut rng);
    }
}

/// The body of [`cosine_sampled_lamp_integrates_exactly`] for one lamp.
fn cosine_lamp_integrals(
    ls: &LightSampler,
    mesh: &TriangleMesh,
    tris: &[[Vec3; 3]],
    quad: [Vec3; 4],
    rs: &[(Vec3, Vec3)],
    z_crit: f64,
    rng: &mut lumis_sampling::rng::Pcg32,
) {
    let opts = LightOptions::default();
    for (k, &(p, ns)) in rs.iter().enumerate() {
        let sp = shading_point(p, ns);
        // Exact integrals over what the sampler covers: the lamp, clipped at
        // the receiver's plane where it crosses it.
        let parts = lamp_coverage(tris, quad, p, ns);
        let omega: f64 = parts.iter().map(|&t| solid_angle(t, p)).sum();
        let mut vec_irr = [0.0f64; 3];
        for &t in &parts {
            let s = vector_irradiance(t, p);
            // Orient each triangle's contribution towards the lamp (+y side).
            let sign = if s[1] >= 0.0 { 1.0 } else { -1.0 };
            for j in 0..3 {
                vec_irr[j] += sign * s[j];
            }
        }
        let n = 200_000;
        let (sums, sq, worst) = light_sample_moments(ls, opts, mesh, &sp, rng, n, |w| {
            [1.0, w.x as f64, w.y as f64, w.z as f64]
        });
        assert!(worst < 1e-3, "receiver {k}: sample pdf vs hit pdf {worst}");
        let exact = [omega, vec_irr[0], vec_irr[1], vec_irr[2]];
        assert_means_match(k, &sums, &sq, n, &exact, z_crit, 1e-9);
    }
}

#[test]
#[ignore]
fn print_pmf_vs_phi() {
    let (mesh, materials) = lamp(4.0, 0.6);
    let ls = LightSampler::build(&mesh, &materials);
    let opts = LightOptions::default();
    for x in [0.0f32, 1.0, 2.0, 3.0, 3.9, 5.0] {
        let sp = shading_point(Vec3::new(x, 0.0, 0.3 * x), Vec3::Y);
        let phis: Vec<f32> = (0..2)
            .map(|i| {
                lumis_sampling::projected_triangle::projected_solid_angle(
                    mesh.vertices(i),
                    sp.p,
                    Vec3::Y,
                )
            })
            .collect();
        let pm: Vec<f32> = (0..2)
            .map(|l| ls.pmf(opts, &sp, l, &mut LightMemo::new()))
            .collect();
        let tot: f32 = phis.iter().sum();
        let rv: f32 = (0..2).map(|i| (phis[i] / tot).powi(2) / pm[i]).sum::<f32>() - 1.0;
        println!(
            "x {x}: pmf {pm:?} phi share {:?} rel var {rv:.3}",
            phis.iter().map(|p| p / tot).collect::<Vec<_>>()
        );
    }
}

/// Receivers beside a lamp (half-size 1 at height 0.6, edge 2√2) and within
/// `MIN_PLANE_DISTANCE` of its plane, from 3.5e-3 to 1.1e-6 of an edge (just
/// above `MIN_PLANE_DISTANCE_F64`): a ceiling just below it facing up, a
/// wall beside it facing it (its normal in the lamp's plane), and a
/// receiver just above it facing its back. Each sees the lamp as a sliver
/// along its horizon, sampled as a spherical triangle in f64 (before: by
/// area).
fn near_plane_receivers() -> Vec<(Vec3, Vec3)> {
    let mut r = Vec::new();
    for dy in [1e-2f32, 1e-3, 1e-5, 3e-6] {
        r.push((Vec3::new(1.5, 0.6 - dy, 0.3), Vec3::Y));
        r.push((Vec3::new(1.5, 0.6 - dy, 0.3), -Vec3::X));
        r.push((Vec3::new(-1.3, 0.6 + dy, -0.2), -Vec3::Y));
        // Beside the lamp's edge x = 1, as far from it as from its plane:
        // a corner where a wall meets an emitting one.
        r.push((Vec3::new(1.0 + dy, 0.6 - dy, 0.3), -Vec3::X));
        r.push((Vec3::new(1.0 + dy, 0.6 - dy, 0.3), Vec3::Y));
    }
    r
}

/// Near the lamp's plane the light sample is unbiased, E[g/p] = ∫ g dω for
/// g = 1 and g = ω·a (exact, z-tests with Šidák correction), its pdf is
/// the hit pdf, and its irradiance estimate g = ω·n_s has a relative
/// standard deviation below 2.5 (measured: 0.6 to 1.9). Area sampling,
/// used there before, weighs a sample by cos θ_x cos θ_y / d², up to ~1/h²:
/// measured with it, 1.7 to 3.6 away from the lamp's edge and 76 to 295
/// beside it, where at 1e-5 of the plane the mean of 100 000 samples was
/// 600 standard errors low (its heavy tail not sampled at all).
#[test]
fn near_plane_light_samples_are_unbiased_and_tame() {
    let (mesh, materials) = lamp(1.0, 0.6);
    let ls = LightSampler::build(&mesh, &materials);
    let tris: Vec<[Vec3; 3]> = (0..2).map(|i| mesh.vertices(i)).collect();
    let rs = near_plane_receivers();
    // Power selection (½ per triangle): the point sampling is under test.
    // The light BVH gives the far triangle, whose light reaches these
    // receivers at grazing angles only, a pmf down to 4e-6, so that g = 1
    // would be heavy-tailed through the selection.
    let opts = LightOptions {
        selection: lumis_lights::LightSelection::Power,
        ..LightOptions::default()
    };
    let z_crit = z_critical(rs.len() * 4);
    let mut rng = lumis_sampling::rng::Pcg32::new(123, 4);
    for (k, &(p, ns)) in rs.iter().enumerate() {
        let sp = shading_point(p, ns);
        let omega: f64 = tris.iter().map(|&t| solid_angle(t, p)).sum();
        let mut vec_irr = [0.0f64; 3];
        for &t in &tris {
            let s = vector_irradiance(t, p);
            // ∫ ω dω points towards the triangle.
            let c = (t[0] + t[1] + t[2]) / 3.0 - p;
            let sign = if s[0] * c.x as f64 + s[1] * c.y as f64 + s[2] * c.z as f64 >= 0.0 {
                1.0
            } else {
                -1.0
            };
            for j in 0..3 {
                vec_irr[j] += sign * s[j];
            }
        }
        let n = 100_000;
        let (sums, sq, worst) = light_sample_moments(&ls, opts, &mesh, &sp, &mut rng, n, |w| {
            [
                1.0,
                w.x as f64,
                w.y as f64,
                w.z as f64,
                w.dot(ns).max(0.0) as f64,
            ]
        });
        assert!(worst < 1e-3, "receiver {k}: sample pdf vs hit pdf {worst}");
        let exact = [omega, vec_irr[0], vec_irr[1], vec_irr[2]];
        assert_means_match(k, &sums, &sq, n, &exact, z_crit, 1e-12);
        let mean = sums[4] / n as f64;
        let rel_sd = ((sq[4] / n as f64 - mean * mean).max(0.0)).sqrt() / mean;
        println!("receiver {k} ({p}, n {ns}): irradiance relative sd {rel_sd:.3}");
        assert!(rel_sd < 2.5, "receiver {k}: relative sd {rel_sd}");
    }
}
