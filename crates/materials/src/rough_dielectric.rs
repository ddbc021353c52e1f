//! Rough dielectric interface: GGX microfacet reflection and transmission
//! with exact Fresnel (Walter et al. 2007, "Microfacet Models for Refraction
//! through Rough Surfaces"; pbrt-v4 `DielectricBxDF`, §9.7), sampled through
//! the visible normals (Heitz 2018).
//!
//! Every function here takes `wo.z > 0` (the caller mirrors the frame, and
//! replaces η by 1/η, when `wo` is below the surface) and the relative IOR
//! η = IOR on the far side (z < 0) / IOR on `wo`'s side.
//!
//! With the generalised half vector wm = ±normalize(η′ wi + wo) (η′ = 1 for
//! reflection, η for transmission), faced to z > 0, and F = Fr(wo·wm, η):
//! * reflection: f = F D(wm) G2(wo, wi) / (4 cosθo cosθi);
//!   p = F · D_wo(wm) / (4 |wo·wm|);
//! * transmission: f = (1 − F) D G2 |wi·wm| |wo·wm| / (cosθo |cosθi| (wi·wm + wo·wm/η)²) / η²
//!   (the 1/η² is the radiance scaling of the camera path, pbrt-v4
//!   `TransportMode::Radiance`); p = (1 − F) · D_wo(wm) |wi·wm| / (wi·wm + wo·wm/η)²
//!   (Walter et al. eq. 17: the Jacobian of refraction dωm/dωi).
//!
//! Microfacets that face away from either direction contribute nothing.

use glam::{Vec2, Vec3};

use crate::{Rgb, fresnel_dielectric, microfacet, reflect, refract};

/// The generalised half vector of (wo, wi) faced to z > 0 and the η′ used,
/// or `None` where it is degenerate or back-facing.
#[inline]
fn half_vector(wo: Vec3, wi: Vec3, eta: f32) -> Option<(Vec3, f32)> {
    let reflect = wi.z > 0.0;
    let etap = if reflect { 1.0 } else { eta };
    let h = wi * etap + wo;
    let len2 = h.length_squared();
    if !(len2 > 1e-12) || wi.z == 0.0 {
        return None;
    }
    let mut wm = h / len2.sqrt();
    if wm.z < 0.0 {
        wm = -wm;
    }
    // Discard back-facing microfacets.
    if !(wm.dot(wi) * wi.z > 0.0) || !(wm.dot(wo) > 0.0) {
        return None;
    }
    Some((wm, etap))
}

/// f(wo, wi) (no cosine) of the rough interface; `wo.z > 0`.
#[inline]
pub fn eval(wo: Vec3, wi: Vec3, eta: f32, alpha: f32) -> f32 {
    if !(wo.z > 0.0) {
        return 0.0;
    }
    let Some((wm, etap)) = half_vector(wo, wi, eta) else {
        return 0.0;
    };
    let f = fresnel_dielectric(wo.dot(wm), eta);
    if wi.z > 0.0 {
        return f * microfacet::specular_no_fresnel(wo, wi, wm, alpha);
    }
    let (dwi, dwo) = (wi.dot(wm), wo.dot(wm));
    let denom = dwi + dwo / etap;
    let denom2 = denom * denom * wo.z * wi.z.abs();
    if !(denom2 > 0.0) {
        return 0.0;
    }
    let t = (1.0 - f)
        * microfacet::d(wm, alpha)
        * microfacet::g2(wo, wi, alpha)
        * (dwi * dwo / denom2).abs()
        / (etap * etap);
    if t.is_finite() { t } else { 0.0 }
}

/// Solid-angle density of [`sample`]; `wo.z > 0`.
#[inline]
pub fn pdf(wo: Vec3, wi: Vec3, eta: f32, alpha: f32) -> f32 {
    if !(wo.z > 0.0) {
        return 0.0;
    }
    let Some((wm, etap)) = half_vector(wo, wi, eta) else {
        return 0.0;
    };
    let f = fresnel_dielectric(wo.dot(wm), eta);
    let vn = microfacet::visible_normal_pdf(wo, wm, alpha);
    let p = if wi.z > 0.0 {
        f * vn / (4.0 * wo.dot(wm))
    } else {
        let dwi = wi.dot(wm);
        let denom = dwi + wo.dot(wm) / etap;
        (1.0 - f) * vn * dwi.abs() / (denom * denom)
    };
    if p.is_finite() { p.max(0.0) } else { 0.0 }
}

/// Samples a direction: a visible normal wm from `u`, then reflection with
/// probability F = Fr(wo·wm, η) (chosen by `uc`), refraction otherwise.
/// Returns (wi, f, pdf) with f and pdf those of [`eval`] and [`pdf`] at wi,
/// or `None` for the (rare) samples that leave the required hemisphere.
#[inline]
pub fn sample(wo: Vec3, eta: f32, alpha: f32, uc: f32, u: Vec2) -> Option<(Vec3, f32, f32)> {
    if !(wo.z > 0.0) {
        return None;
    }
    let wm = microfacet::sample_visible_normal(wo, alpha, u)?;
    let f = fresnel_dielectric(wo.dot(wm), eta);
    let wi = if uc < f {
        let wi = reflect(wo, wm);
        if !(wi.z > 0.0) {
            return None;
        }
        wi
    } else {
        let wi = refract(wo, wm, eta)?;
        if !(wi.z < 0.0) {
            return None;
        }
        wi.normalize_or_zero()
    };
    let p = pdf(wo, wi, eta, alpha);
    if !(p > 0.0) {
        return None;
    }
    Some((wi, eval(wo, wi, eta, alpha), p))
}

/// [`eval`] as a colour (the interface is colourless).
#[inline]
pub fn eval_rgb(wo: Vec3, wi: Vec3, eta: f32, alpha: f32) -> Rgb {
    Rgb::splat(eval(wo, wi, eta, alpha))
}
