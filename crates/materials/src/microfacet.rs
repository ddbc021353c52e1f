//! The isotropic GGX / Trowbridge–Reitz microfacet distribution, its
//! height-correlated Smith masking–shadowing term, and sampling of the
//! distribution of visible normals with its exact density.
//!
//! Everything is in the local frame (z = macro-surface normal) and for
//! directions on the upper side (`w.z > 0`); callers flip to that side first.
//! `alpha` is the GGX roughness α (= glTF roughness², passed in directly) and
//! must already lie in [[`MIN_ALPHA`], 1] (see [`clamp_alpha`]).
//!
//! Sources: Walter et al. 2007 (GGX); Heitz 2014, "Understanding the
//! Masking-Shadowing Function in Microfacet-Based BRDFs" (Λ, G1, height-correlated
//! G2); Heitz 2018, "Sampling the GGX Distribution of Visible Normals" (D_wo);
//! Dupuy & Benyoub 2023, "Sampling Visible GGX Normals with Spherical Caps"
//! (the sampler used here).

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};

/// Smallest α used by the rough models. Below it the conductor is a perfect
/// mirror (`crate::MIRROR_ALPHA`), and the plastic coat is clamped to it.
pub const MIN_ALPHA: f32 = 1e-3;

/// Clamps α into [`MIN_ALPHA`, 1]; a NaN α becomes `MIN_ALPHA`.
#[inline]
pub fn clamp_alpha(alpha: f32) -> f32 {
    // f32::max returns the non-NaN operand, so NaN -> MIN_ALPHA.
    alpha.max(MIN_ALPHA).min(1.0)
}

/// The GGX normal distribution D(wm) = α² / (π ((α² − 1) cos²θm + 1)²) for
/// wm.z > 0, zero otherwise. Normalised so that ∫ D(wm) cosθm dωm = 1.
///
/// The denominator is ≥ π α⁴ > 0 for every unit wm, so D is always finite.
#[inline]
pub fn d(wm: Vec3, alpha: f32) -> f32 {
    if wm.z <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let c2 = wm.z * wm.z;
    let t = (a2 - 1.0) * c2 + 1.0;
    a2 / (PI * t * t)
}

/// √(α² + (1 − α²) cos²θ) = |cosθ|·√(1 + α² tan²θ): the common factor of Λ, G1 and G2,
/// written without tanθ so it stays finite at grazing angles.
#[inline]
fn lambda_root(cos: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    (a2 + (1.0 - a2) * cos * cos).max(0.0).sqrt()
}

/// Smith's Λ for GGX: Λ(w) = (√(1 + α² tan²θ) − 1)/2 (Heitz 2014, eq. 72).
/// Infinite at exact grazing (cosθ = 0); the G functions below avoid it.
#[inline]
pub fn lambda(w: Vec3, alpha: f32) -> f32 {
    let c = w.z.abs();
    if c == 0.0 {
        return f32::INFINITY;
    }
    0.5 * (lambda_root(c, alpha) / c - 1.0)
}

/// Smith masking G1(w) = 1/(1 + Λ(w)) = 2|cosθ| / (|cosθ| + √(α² + (1 − α²)cos²θ)).
/// Zero at grazing, 1 at normal incidence.
#[inline]
pub fn g1(w: Vec3, alpha: f32) -> f32 {
    let c = w.z.abs();
    let den = c + lambda_root(c, alpha);
    if den <= 0.0 { 0.0 } else { 2.0 * c / den }
}

/// Height-correlated Smith masking–shadowing G2(wo, wi) = 1/(1 + Λ(wo) + Λ(wi))
/// (Heitz 2014, eq. 99), in the division-free form
/// G2 = 2|cosθo||cosθi| / (|cosθo|·√(α²+(1−α²)cos²θi) + |cosθi|·√(α²+(1−α²)cos²θo)).
#[inline]
pub fn g2(wo: Vec3, wi: Vec3, alpha: f32) -> f32 {
    let co = wo.z.abs();
    let ci = wi.z.abs();
    let den = co * lambda_root(ci, alpha) + ci * lambda_root(co, alpha);
    if den <= 0.0 { 0.0 } else { 2.0 * co * ci / den }
}

/// The microfacet specular BRDF without Fresnel,
/// D(wm) G2(wo, wi) / (4 |cosθo| |cosθi|) with wm = normalize(wo + wi),
/// written as D / (2 (|cosθo| Λ′ᵢ + |cosθi| Λ′ₒ)) (the cosines cancel against G2),
/// so it is finite wherever one of the cosines is non-zero. Zero unless both
/// directions are strictly above the surface.
#[inline]
pub fn specular_no_fresnel(wo: Vec3, wi: Vec3, wm: Vec3, alpha: f32) -> f32 {
    let co = wo.z;
    let ci = wi.z;
    if co <= 0.0 || ci <= 0.0 {
        return 0.0;
    }
    let den = co * lambda_root(ci, alpha) + ci * lambda_root(co, alpha);
    if den <= 0.0 {
        return 0.0;
    }
    d(wm, alpha) / (2.0 * den)
}

/// Half vector normalize(wo + wi) for reflection, or `None` when wo = −wi (or
/// the sum is otherwise degenerate). Flipped to the upper side.
#[inline]
pub fn half_vector(wo: Vec3, wi: Vec3) -> Option<Vec3> {
    let h = wo + wi;
    let len2 = h.length_squared();
    if !(len2 > 1e-12) {
        return None;
    }
    let h = h / len2.sqrt();
    Some(if h.z < 0.0 { -h } else { h })
}

/// Samples a visible normal wm from D_wo(wm) = G1(wo) max(0, wo·wm) D(wm) / cosθo
/// (Heitz 2018, eq. 1), with the spherical-cap method of Dupuy & Benyoub 2023:
/// in the configuration stretched to α = 1 the visible normals are distributed
/// as h = c + wo′ with c uniform on the spherical cap z ≥ −wo′.z.
///
/// `wo.z` must be > 0. Returns `None` for the measure-zero degenerate sample
/// where the stretched sum vanishes.
#[inline]
pub fn sample_visible_normal(wo: Vec3, alpha: f32, u: Vec2) -> Option<Vec3> {
    // Stretch wo to the α = 1 configuration.
    let wo_std = Vec3::new(alpha * wo.x, alpha * wo.y, wo.z).normalize_or_zero();
    if wo_std == Vec3::ZERO {
        return None;
    }
    // Uniform point on the spherical cap z ∈ (−wo_std.z, 1].
    let phi = TAU * u.x;
    let z = (1.0 - u.y) * (1.0 + wo_std.z) - wo_std.z;
    let sin_theta = (1.0 - z * z).clamp(0.0, 1.0).sqrt();
    let (s, c) = phi.sin_cos();
    let cap = Vec3::new(sin_theta * c, sin_theta * s, z);
    let h_std = cap + wo_std;
    // Unstretch (the inverse transpose of the stretch, for normals).
    let wm = Vec3::new(alpha * h_std.x, alpha * h_std.y, h_std.z.max(0.0)).normalize_or_zero();
    if wm == Vec3::ZERO || wm.z <= 0.0 {
        return None;
    }
    Some(wm)
}

/// Density of [`sample_visible_normal`] w.r.t. solid angle of wm:
/// D_wo(wm) = G1(wo) max(0, wo·wm) D(wm) / cosθo (zero for `wo.z ≤ 0`).
#[inline]
pub fn visible_normal_pdf(wo: Vec3, wm: Vec3, alpha: f32) -> f32 {
    let co = wo.z;
    if co <= 0.0 {
        return 0.0;
    }
    let dot = wo.dot(wm).max(0.0);
    g1(wo, alpha) * dot * d(wm, alpha) / co
}

/// Density, w.r.t. solid angle of wi, of reflecting `wo` about a visible normal
/// sampled by [`sample_visible_normal`]: D_wo(wm) / (4 |wo·wm|) with
/// wm = normalize(wo + wi), which simplifies to G1(wo) D(wm) / (4 cosθo).
///
/// This is the density over the *whole* sphere of wi: it integrates to 1 over
/// it, and to 1 minus the probability that the reflected direction falls below
/// the surface (those samples are discarded) over the upper hemisphere.
#[inline]
pub fn reflection_pdf(wo: Vec3, wi: Vec3, alpha: f32) -> f32 {
    let co = wo.z;
    if co <= 0.0 {
        return 0.0;
    }
    let Some(wm) = half_vector(wo, wi) else {
        return 0.0;
    };
    if wo.dot(wm) <= 0.0 {
        return 0.0;
    }
    g1(wo, alpha) * d(wm, alpha) / (4.0 * co)
}
