//! Fresnel reflectance and the reflection / refraction directions.
//!
//! All functions work in a local frame (or take the normal explicitly), accept
//! any sign of `cos`, and never return NaN or infinity for finite input.

use glam::Vec3;

use crate::Rgb;

/// Exact unpolarised Fresnel reflectance of a smooth dielectric interface.
///
/// `cos_i` is the cosine between the incident direction and the normal on the
/// *outside* (the side with IOR 1 relative to `eta`); `eta` = η_inside / η_outside.
/// A negative `cos_i` means the direction lies inside, so the interface is seen
/// with the relative IOR `1/eta` (pbrt-v4 `FrDielectric`).
///
/// With η = η_t/η_i, sin²θ_t = (1 − cos²θ_i)/η² (Snell); if sin²θ_t ≥ 1 the
/// reflection is total and the result is 1. Otherwise
/// r∥ = (η cosθ_i − cosθ_t)/(η cosθ_i + cosθ_t), r⊥ = (cosθ_i − η cosθ_t)/(cosθ_i + η cosθ_t),
/// F = (r∥² + r⊥²)/2 (Born & Wolf; pbrt-v4 §9.3.3). Transmittance is `1 − F`.
///
/// ```
/// use lumis_materials::fresnel_dielectric;
/// let f0 = fresnel_dielectric(1.0, 1.5);
/// assert!((f0 - 0.04).abs() < 1e-6);           // ((η−1)/(η+1))²
/// assert_eq!(fresnel_dielectric(-0.1, 1.5), 1.0); // total internal reflection
/// ```
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let mut cos_i = cos_i.clamp(-1.0, 1.0);
    // `max` also maps a NaN eta to a (harmless) tiny positive value.
    let mut eta = eta.max(1e-4);
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
    }
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    // Both denominators are > 0 here: cos_t > 0 because sin2_t < 1.
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (0.5 * (r_parl * r_parl + r_perp * r_perp)).clamp(0.0, 1.0)
}

/// Reflectance at normal incidence of a dielectric with relative IOR `eta`:
/// F0 = ((η − 1)/(η + 1))² (equal to `fresnel_dielectric(1, η)`, and to the glTF
/// form ((1 − ior)/(1 + ior))²).
#[inline]
pub fn f0_from_ior(eta: f32) -> f32 {
    let eta = eta.max(1e-4);
    let r = (eta - 1.0) / (eta + 1.0);
    r * r
}

/// Schlick's approximation, per channel: F = F0 + (1 − F0)(1 − |cos|)⁵
/// (Schlick 1994; glTF 2.0 Appendix B).
#[inline]
pub fn fresnel_schlick(f0: Rgb, cos: f32) -> Rgb {
    let m = schlick_weight(cos);
    f0 + (Vec3::ONE - f0) * m
}

/// Scalar Schlick: F = F0 + (1 − F0)(1 − |cos|)⁵.
#[inline]
pub fn fresnel_schlick_scalar(f0: f32, cos: f32) -> f32 {
    f0 + (1.0 - f0) * schlick_weight(cos)
}

/// (1 − |cos|)⁵, with |cos| clamped to [0, 1].
#[inline]
fn schlick_weight(cos: f32) -> f32 {
    let m = (1.0 - cos.abs().min(1.0)).max(0.0);
    let m2 = m * m;
    m2 * m2 * m
}

/// Mirror reflection of `wo` about the unit normal `n`: 2(wo·n)n − wo.
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * wo.dot(n) * n - wo
}

/// Refraction of `wo` through an interface with unit normal `n` (pointing to
/// `wo`'s side) and relative IOR `etap` = η_(far side)/η_(wo's side).
///
/// Returns the refracted direction (unit, on the far side), or `None` for total
/// internal reflection or `wo·n ≤ 0`. Snell: sin θ_t = sin θ_i / η′ and
/// wt = −wo/η′ + (cosθ_i/η′ − cosθ_t) n (pbrt-v4 `Refract`).
///
/// ```
/// use glam::Vec3;
/// use lumis_materials::refract;
/// let wt = refract(Vec3::Z, Vec3::Z, 1.5).unwrap();
/// assert!((wt - -Vec3::Z).length() < 1e-6);
/// ```
#[inline]
pub fn refract(wo: Vec3, n: Vec3, etap: f32) -> Option<Vec3> {
    let cos_i = wo.dot(n);
    if !(cos_i > 0.0) || !(etap > 0.0) {
        return None;
    }
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (etap * etap);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(-wo / etap + (cos_i / etap - cos_t) * n)
}
