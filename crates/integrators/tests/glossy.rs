//! Analytic integrator tests past diffuse and glass: a glossy GGX conductor
//! (coloured F0 < 1) and a plastic plane under a large square emitter of
//! uniform radiance L, seen at a fixed angle θo through a tiny field of
//! view, so every pixel estimates the same number,
//!
//!   L_o = L · ∫_emitter f(wo, wi) cosθi · cosθ_l / d² dA,
//!
//! which the test computes by f64 quadrature from the textbook formulas
//! (GGX D, height-correlated Smith G2, Schlick; written again here from
//! `crates/materials/tests/reference.rs`, not taken from the crate). Paths
//! have exactly two segments (depth 2). Each estimator must agree with it
//! (z-test of the image mean, pixels i.i.d.), and the same samples with a
//! 2 % scaling of the light-sample or of the BSDF-hit contribution must be
//! rejected. Fixed seeds; the critical |z| is Šidák-corrected over the
//! checks that must pass (family α = 1e-4).
//!
//! The conductor is seen at θo = 1.2 rad, where Schlick's term at v·h and
//! at n·h differ by a few percent (a Fresnel evaluated at n·h gives
//! |z| ≈ 8 with BSDF sampling alone); the plastic at 0.7 rad (dropping its
//! (1 − F) diffuse factor gives |z| ≈ 30).

mod common;

use common::*;
use glam::{DVec3, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_integrators::{Bias, IntegratorKind};
use lumis_materials::{Bsdf, Material, Rgb};
use lumis_scene::{Camera, Scene};
use statrs::distribution::{ContinuousCDF, Normal};
use std::f64::consts::PI;

/// Checks that must pass: 2 materials × 3 estimators.
const PASSING: usize = 6;
const FAMILY_ALPHA: f64 = 1e-4;
/// Emitter half-side and height above the plane, radiance.
const HALF: f32 = 4.0;
const H: f32 = 1.0;
const L: f32 = 1.5;

fn z_crit() -> f64 {
    let a = 1.0 - (1.0 - FAMILY_ALPHA).powf(1.0 / PASSING as f64);
    Normal::standard().inverse_cdf(1.0 - a / 2.0)
}

// ---------- the reference, in f64 (local frame: z = the normal) ----------

fn d_ggx(h: DVec3, a: f64) -> f64 {
    if h.z <= 0.0 {
        return 0.0;
    }
    let a2 = a * a;
    let t = (a2 - 1.0) * h.z * h.z + 1.0;
    a2 / (PI * t * t)
}

fn lambda(w: DVec3, a: f64) -> f64 {
    let c2 = w.z * w.z;
    0.5 * ((1.0 + a * a * (1.0 - c2).max(0.0) / c2).sqrt() - 1.0)
}

fn schlick(f0: f64, c: f64) -> f64 {
    f0 + (1.0 - f0) * (1.0 - c.abs()).powi(5)
}

/// f(wo, wi) per channel for the two reflecting models.
fn f_ref(bsdf: &Bsdf, wo: DVec3, wi: DVec3) -> DVec3 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return DVec3::ZERO;
    }
    let h = (wo + wi).normalize();
    let spec = |a: f64| d_ggx(h, a) / (1.0 + lambda(wo, a) + lambda(wi, a)) / (4.0 * wo.z * wi.z);
    match *bsdf {
        Bsdf::Conductor { f0, alpha } => {
            let f0 = f0.as_dvec3();
            let vh = wo.dot(h);
            DVec3::new(schlick(f0.x, vh), schlick(f0.y, vh), schlick(f0.z, vh)) * spec(alpha as f64)
        }
        Bsdf::Plastic { albedo, eta, alpha } => {
            let eta = eta as f64;
            let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
            let f = schlick(f0, wo.dot(h));
            (1.0 - f) * albedo.as_dvec3() / PI + DVec3::splat(f * spec((alpha as f64).max(1e-3)))
        }
        _ => unreachable!("conductor and plastic only"),
    }
}

/// L · ∫ f cosθi cosθ_l / d² dA over the emitter, seen from the origin with
/// `wo = (0, cos θo, sin θo)` (world, y up; local frame (x, z, y)): midpoint
/// rule in u, v with x = H tan u, z = H tan v (dx = H sec²u du), which
/// spreads the nodes evenly in angle.
fn expected(bsdf: &Bsdf, theta_o: f64, n: usize) -> f64 {
    let h = H as f64;
    let umax = (HALF as f64 / h).atan();
    let du = 2.0 * umax / n as f64;
    let wo = DVec3::new(0.0, theta_o.sin(), theta_o.cos()); // local (x, z, y)
    let mut sum = DVec3::ZERO;
    for i in 0..n {
        let u = -umax + (i as f64 + 0.5) * du;
        let (x, jx) = (h * u.tan(), h / u.cos().powi(2));
        for j in 0..n {
            let v = -umax + (j as f64 + 0.5) * du;
            let (z, jz) = (h * v.tan(), h / v.cos().powi(2));
            let q = DVec3::new(x, h, z);
            let d2 = q.length_squared();
            let wi = q / d2.sqrt();
            let wi_local = DVec3::new(wi.x, wi.z, wi.y);
            // cosθi = cosθ_l = wi.y (the emitter faces −y).
            sum += f_ref(bsdf, wo, wi_local) * (wi.y * wi.y / d2 * jx * jz * du * du);
        }
    }
    L as f64 * (sum.x + sum.y + sum.z) / 3.0
}

/// The plane y = 0 with `bsdf`, the emitter above it, the camera at angle
/// `theta_o` from the normal looking at the origin with a 1e-4 rad fov.
fn scene(bsdf: Bsdf, theta_o: f32) -> Scene {
    let mut mesh = TriangleMesh::new();
    quad(
        &mut mesh,
        Vec3::ZERO,
        Vec3::Z * 20.0,
        Vec3::X * 20.0,
        0,
        "plane",
    );
    quad(
        &mut mesh,
        Vec3::new(0.0, H, 0.0),
        Vec3::X * HALF,
        Vec3::Z * HALF,
        1,
        "light",
    );
    let materials = vec![
        Material::new("plane", bsdf),
        emitter("light", Rgb::splat(L)),
    ];
    let eye = Vec3::new(0.0, theta_o.cos(), theta_o.sin()) * 0.5;
    let mut camera = Camera::look_at(eye, Vec3::ZERO, Vec3::Y, 1.0);
    camera.yfov = 1e-4;
    Scene::new(mesh, materials, vec![], camera).unwrap()
}

fn z_of(scene: &Scene, kind: IntegratorKind, bias: Bias, spp: u32, seed: u64, exact: f64) -> f64 {
    let img = render_with(scene, settings(kind, 64, 2, seed), spp, |r| {
        r.set_bias(bias)
    });
    assert_finite(&img, "glossy");
    let (m, se) = mean_se(&img);
    let z = (m - exact) / se;
    println!(
        "{kind} {bias:?}: mean {m:.6} ± {se:.6} ({:.2} %), exact {exact:.6}, z = {z:.2}",
        100.0 * se / m
    );
    z
}

fn check(name: &str, bsdf: Bsdf, theta_o: f32, spp: impl Fn(IntegratorKind) -> u32) {
    let exact = expected(&bsdf, theta_o as f64, 1200);
    // The quadrature has converged (a tenth of the 2 % the test must see).
    let coarse = expected(&bsdf, theta_o as f64, 600);
    assert!(
        (coarse - exact).abs() < 1e-4 * exact,
        "{name}: quadrature {coarse} vs {exact}"
    );
    let scene = scene(bsdf, theta_o);
    let zc = z_crit();
    for (k, kind) in IntegratorKind::ALL.into_iter().enumerate() {
        let seed = 300 + k as u64;
        let n = spp(kind);
        let z = z_of(&scene, kind, Bias::None, n, seed, exact);
        assert!(
            z.abs() <= zc,
            "{name}, {kind}: the correct estimator is rejected, |z| = {z:.2} > {zc:.2}"
        );
        let variants: &[Bias] = match kind {
            IntegratorKind::Nee => &[Bias::ScaleLightSample { permille: 20 }],
            IntegratorKind::Bsdf => &[Bias::ScaleBsdfHit { permille: 20 }],
            IntegratorKind::Mis => &[
                Bias::ScaleLightSample { permille: 20 },
                Bias::ScaleBsdfHit { permille: 20 },
            ],
        };
        for &bias in variants {
            let zb = z_of(&scene, kind, bias, n, seed, exact);
            assert!(
                zb.abs() > zc,
                "{name}, {kind} {bias:?}: not rejected, |z| = {zb:.2} ≤ {zc:.2}"
            );
        }
    }
}

#[test]
fn glossy_conductor_under_a_large_emitter() {
    let bsdf = Bsdf::conductor(Rgb::new(0.95, 0.64, 0.54), 0.3).unwrap();
    check("conductor α 0.3", bsdf, 1.2, |k| match k {
        IntegratorKind::Bsdf => 8,
        IntegratorKind::Nee => 64,
        IntegratorKind::Mis => 32,
    });
}

#[test]
fn plastic_under_a_large_emitter() {
    let bsdf = Bsdf::plastic(Rgb::new(0.7, 0.2, 0.1), 1.5, 0.2).unwrap();
    check("plastic α 0.2", bsdf, 0.7, |k| match k {
        IntegratorKind::Bsdf => 8,
        IntegratorKind::Nee => 64,
        IntegratorKind::Mis => 32,
    });
}
