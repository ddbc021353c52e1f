//! An independent reference for every BSDF: the textbook formulas written
//! again here in `f64`, compared with `eval` and `pdf` at many angles and
//! parameters, and directional albedos by `f64` quadrature compared with the
//! sampled estimate (the mean of `weight`), with coloured F0 < 1.
//!
//! Unlike `properties.rs` (which checks `weight = eval·cos/pdf`, a relation
//! that a wrong `eval` satisfies too), nothing here reuses the crate's code:
//! a Fresnel term evaluated at n·h instead of v·h, or an uncorrelated Smith
//! G = G1·G1 instead of the height-correlated G2 the crate documents, fails.
//!
//! Sources: Walter et al. 2007 (GGX D); Heitz 2014 eq. 72 (Λ) and eq. 99
//! (height-correlated G2 = 1/(1 + Λo + Λi)); Heitz 2018 (visible-normal
//! density, reflected: G1(wo)·D(h)/(4 cosθo)); Schlick 1994; Born & Wolf
//! (exact dielectric Fresnel); glTF 2.0 Appendix B (`fresnel_mix`).

use glam::{DVec3, Vec2, Vec3};
use lumis_materials::{Bsdf, Rgb};
use std::f64::consts::PI;

// ---------- the reference, in f64 ----------

fn d_ggx(h: DVec3, a: f64) -> f64 {
    if h.z <= 0.0 {
        return 0.0;
    }
    let a2 = a * a;
    let c2 = h.z * h.z;
    let t = (a2 - 1.0) * c2 + 1.0;
    a2 / (PI * t * t)
}

/// Λ(w) = (√(1 + α² tan²θ) − 1)/2.
fn lambda(w: DVec3, a: f64) -> f64 {
    let c2 = w.z * w.z;
    let tan2 = (1.0 - c2).max(0.0) / c2;
    0.5 * ((1.0 + a * a * tan2).sqrt() - 1.0)
}

fn g1(w: DVec3, a: f64) -> f64 {
    1.0 / (1.0 + lambda(w, a))
}

fn g2_correlated(wo: DVec3, wi: DVec3, a: f64) -> f64 {
    1.0 / (1.0 + lambda(wo, a) + lambda(wi, a))
}

fn schlick(f0: f64, c: f64) -> f64 {
    f0 + (1.0 - f0) * (1.0 - c.abs()).powi(5)
}

fn fresnel_exact(cos_i: f64, eta: f64) -> f64 {
    let (c, eta) = if cos_i < 0.0 {
        (-cos_i, 1.0 / eta)
    } else {
        (cos_i, eta)
    };
    let s2t = (1.0 - c * c) / (eta * eta);
    if s2t >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - s2t).sqrt();
    let rp = (eta * c - ct) / (eta * c + ct);
    let rs = (c - eta * ct) / (c + eta * ct);
    0.5 * (rp * rp + rs * rs)
}

fn lum(c: DVec3) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Reference f(wo, wi) and pdf(wo, wi) for the reflecting models, with
/// `wo.z > 0` (upper side).
fn reference(bsdf: &Bsdf, wo: DVec3, wi: DVec3) -> (DVec3, f64) {
    if wi.z <= 0.0 {
        return (DVec3::ZERO, 0.0);
    }
    let h = (wo + wi).normalize();
    let spec = |a: f64| d_ggx(h, a) * g2_correlated(wo, wi, a) / (4.0 * wo.z * wi.z);
    let spec_pdf = |a: f64| g1(wo, a) * d_ggx(h, a) / (4.0 * wo.z);
    match *bsdf {
        Bsdf::Diffuse { albedo } => (albedo.as_dvec3() / PI, wi.z / PI),
        Bsdf::Conductor { f0, alpha } => {
            let a = alpha as f64;
            let f0 = f0.as_dvec3();
            let vh = wo.dot(h);
            let f = DVec3::new(schlick(f0.x, vh), schlick(f0.y, vh), schlick(f0.z, vh));
            (f * spec(a), spec_pdf(a))
        }
        Bsdf::Plastic { albedo, eta, alpha } => {
            let a = (alpha as f64).max(1e-3);
            let eta = eta as f64;
            let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
            let rho = albedo.as_dvec3();
            let f = schlick(f0, wo.dot(h));
            let val = (1.0 - f) * rho / PI + DVec3::splat(f * spec(a));
            let fs = schlick(f0, wo.z);
            let p_spec = fs / (fs + (1.0 - fs) * lum(rho));
            (val, p_spec * spec_pdf(a) + (1.0 - p_spec) * wi.z / PI)
        }
        Bsdf::Dielectric { .. } => (DVec3::ZERO, 0.0),
        // Its own f64 reference lives in `gltf_bsdf.rs`.
        Bsdf::MetallicRoughness(_) => unreachable!("not one of the four models"),
    }
}

fn dir(theta: f64, phi: f64) -> DVec3 {
    DVec3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

fn materials() -> Vec<Bsdf> {
    let mut v = vec![Bsdf::diffuse(Rgb::new(0.8, 0.5, 0.2)).unwrap()];
    for alpha in [0.02f32, 0.1, 0.3, 0.6, 1.0] {
        v.push(Bsdf::conductor(Rgb::new(0.95, 0.64, 0.54), alpha).unwrap());
        v.push(Bsdf::conductor(Rgb::new(0.2, 0.5, 0.9), alpha).unwrap());
        v.push(Bsdf::plastic(Rgb::new(0.7, 0.2, 0.1), 1.5, alpha).unwrap());
        v.push(Bsdf::plastic(Rgb::new(0.1, 0.6, 0.3), 2.2, alpha).unwrap());
    }
    v
}

fn rel_close(got: f64, want: f64, rel: f64, abs: f64) -> bool {
    (got - want).abs() <= rel * want.abs() + abs
}

/// `eval` and `pdf` against the reference at 12 × 12 × 8 direction pairs
/// per material, both sides of the surface, to 2e-4 relative (f32 round-off
/// of near-peak D grows like 1/α²).
#[test]
fn eval_and_pdf_match_the_f64_reference() {
    let mut checked = 0;
    for bsdf in materials() {
        for io in 0..12 {
            let theta_o = (io as f64 + 0.5) / 12.0 * 0.49 * PI;
            for ii in 0..12 {
                let theta_i = (ii as f64 + 0.3) / 12.0 * 0.49 * PI;
                for ip in 0..8 {
                    let phi = ip as f64 / 8.0 * 2.0 * PI + 0.1;
                    let wo = dir(theta_o, 0.3);
                    let wi = dir(theta_i, phi);
                    let (f_ref, pdf_ref) = reference(&bsdf, wo, wi);
                    for flip in [false, true] {
                        let s = if flip { -1.0 } else { 1.0 };
                        let fo = Vec3::new(wo.x as f32, wo.y as f32, (s * wo.z) as f32);
                        let fi = Vec3::new(wi.x as f32, wi.y as f32, (s * wi.z) as f32);
                        let f = bsdf.eval(fo, fi).as_dvec3();
                        let pdf = bsdf.pdf(fo, fi) as f64;
                        let scale = f_ref.max_element().max(1e-3);
                        // f32 round-off of D near its peak grows like 1/α².
                        let rel = match bsdf {
                            Bsdf::Conductor { alpha, .. } | Bsdf::Plastic { alpha, .. }
                                if alpha < 0.05 =>
                            {
                                2e-3
                            }
                            _ => 2e-4,
                        };
                        for c in 0..3 {
                            assert!(
                                rel_close(f[c], f_ref[c], rel, 1e-6 * scale),
                                "{bsdf:?} eval θo={theta_o:.3} θi={theta_i:.3} φ={phi:.3} flip={flip}: {f:?} vs reference {f_ref:?}"
                            );
                        }
                        assert!(
                            rel_close(pdf, pdf_ref, rel, 1e-6 * pdf_ref.max(1e-3)),
                            "{bsdf:?} pdf θo={theta_o:.3} θi={theta_i:.3} φ={phi:.3}: {pdf} vs reference {pdf_ref}"
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 20_000);
}

/// Directional albedo ∫ f·cosθi dωi by f64 quadrature of the *reference*,
/// against the mean of `weight` over a stratified grid of sample inputs
/// (which integrates the crate's own sampler and eval). Coloured F0 < 1.
#[test]
fn directional_albedo_quadrature_matches_sampled_estimate() {
    let n_theta = 400;
    let n_phi = 400;
    let grid = 200u32; // sample inputs per dimension (plus 8 lobe strata)
    // Lobes the 400 × 400 quadrature resolves (α ≥ 0.3); sharper ones are
    // covered by the pointwise test above.
    let resolved = materials().into_iter().filter(|b| match *b {
        Bsdf::Conductor { alpha, .. } | Bsdf::Plastic { alpha, .. } => alpha >= 0.3,
        _ => true,
    });
    for bsdf in resolved {
        for cos_o in [0.95f64, 0.6, 0.25] {
            let wo = DVec3::new((1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o);
            // Midpoint rule in (cos θ, φ): dω = d(cosθ) dφ.
            let mut quad = DVec3::ZERO;
            for it in 0..n_theta {
                let ct = (it as f64 + 0.5) / n_theta as f64;
                let st = (1.0 - ct * ct).sqrt();
                for ip in 0..n_phi {
                    let phi = (ip as f64 + 0.5) / n_phi as f64 * 2.0 * PI;
                    let wi = DVec3::new(st * phi.cos(), st * phi.sin(), ct);
                    quad += reference(&bsdf, wo, wi).0 * ct;
                }
            }
            quad *= 2.0 * PI / (n_theta * n_phi) as f64;
            let fwo = wo.as_vec3();
            let mut est = DVec3::ZERO;
            let strata = 8u32;
            for s in 0..strata {
                for a in 0..grid {
                    for b in 0..grid {
                        // Lobe choice equidistributed (golden-ratio sequence):
                        // 8 fixed strata would pick the coat with a frequency
                        // quantised to 1/8 instead of p_spec.
                        let rank = ((s * grid + a) * grid + b) as f64;
                        let uc = (rank * 0.618_033_988_749_894_9).fract() as f32;
                        let u = Vec2::new(
                            (a as f32 + 0.5) / grid as f32,
                            (b as f32 + 0.5) / grid as f32,
                        );
                        if let Some(smp) = bsdf.sample(fwo, uc, u) {
                            est += smp.weight.as_dvec3();
                        }
                    }
                }
            }
            est /= (strata * grid * grid) as f64;
            let tol = 0.005;
            for c in 0..3 {
                assert!(
                    (est[c] - quad[c]).abs() <= tol * quad[c].max(0.05),
                    "{bsdf:?} cosθo={cos_o}: sampled albedo {est:?} vs quadrature {quad:?}"
                );
                // No model with F0 < 1 and albedo < 1 gains energy at these angles,
                // except the plastic's documented fresnel_mix excess (≤ 1.3).
                assert!(quad[c] < 1.3, "{bsdf:?}: albedo {quad:?}");
            }
        }
    }
}

/// Conductor furnace with coloured F0 < 1: at normal incidence and α small,
/// the albedo tends to F0 per channel (Schlick at v·h = 1), and it never
/// exceeds the Fresnel-weighted maximum.
#[test]
fn coloured_conductor_albedo_tends_to_f0() {
    let f0 = Rgb::new(0.9, 0.5, 0.1);
    let bsdf = Bsdf::conductor(f0, 0.05).unwrap();
    let wo = Vec3::Z;
    let grid = 300u32;
    let mut est = DVec3::ZERO;
    for a in 0..grid {
        for b in 0..grid {
            let u = Vec2::new(
                (a as f32 + 0.5) / grid as f32,
                (b as f32 + 0.5) / grid as f32,
            );
            if let Some(s) = bsdf.sample(wo, 0.5, u) {
                est += s.weight.as_dvec3();
            }
        }
    }
    est /= (grid * grid) as f64;
    for c in 0..3 {
        // G2 < 1 and Fresnel rises slightly off the peak: within 2 % of F0.
        assert!(
            (est[c] - f0[c] as f64).abs() < 0.02 * f0[c] as f64 + 0.003,
            "{est:?} vs {f0:?}"
        );
    }
}

/// The smooth dielectric: reflection probability = exact Fresnel (f64),
/// refraction along Snell's law with weight 1/η′², on both sides.
#[test]
fn dielectric_matches_exact_fresnel_and_snell() {
    for eta in [1.33f32, 1.5, 2.4] {
        for k in 0..40 {
            let cos_o = 0.02 + 0.98 * k as f64 / 39.0;
            for side in [1.0f64, -1.0] {
                let wo = DVec3::new((1.0 - cos_o * cos_o).sqrt(), 0.0, side * cos_o);
                let bsdf = Bsdf::dielectric(eta).unwrap();
                let fr = fresnel_exact(side * cos_o, eta as f64);
                let r = bsdf.sample(wo.as_vec3(), 0.0, Vec2::ZERO).unwrap();
                assert!(
                    r.is_delta && (r.pdf as f64 - fr).abs() < 2e-5,
                    "η={eta} cos={cos_o} side={side}: R {} vs {fr}",
                    r.pdf
                );
                assert!((r.wi.as_dvec3() - DVec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-5);
                if fr < 1.0 - 1e-4 {
                    let t = bsdf.sample(wo.as_vec3(), 0.999_99, Vec2::ZERO).unwrap();
                    let etap = if side > 0.0 {
                        eta as f64
                    } else {
                        1.0 / eta as f64
                    };
                    assert!((t.pdf as f64 - (1.0 - fr)).abs() < 2e-5);
                    // Snell: sinθt = sinθo/η′, on the far side.
                    let sin_t = (1.0 - cos_o * cos_o).sqrt() / etap;
                    let wt = t.wi.as_dvec3();
                    assert!(
                        (wt.x + sin_t).abs() < 1e-5 && wt.z * side < 0.0,
                        "{wt:?} vs sinθt {sin_t}"
                    );
                    let w = t.weight.x as f64;
                    assert!((w - 1.0 / (etap * etap)).abs() < 1e-5 * w.max(1.0));
                }
            }
        }
    }
}
