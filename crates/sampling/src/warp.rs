//! Warps from the unit square `[0, 1)²` to the disk, hemisphere and sphere,
//! each beside its density and its inverse (`*_to_square`).
//!
//! Directions are unit vectors in a local frame whose `+z` axis is the
//! normal (see [`Frame`](crate::frame::Frame)); densities are with respect
//! to solid angle (or area, for the disk). Formulas follow pbrt-v4 §A.5
//! and Shirley & Chiu 1997, "A Low Distortion Map Between Disk and Square".

use crate::math::{atan, atan2};
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, FRAC_PI_4, PI};

const INV_2PI: f32 = 0.5 * FRAC_1_PI;
const INV_4PI: f32 = 0.25 * FRAC_1_PI;
const TAU: f32 = 2.0 * PI;

/// Largest `f32` below 1, so that inverses stay inside `[0, 1)`.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Maps `u ∈ [0,1]` to the circle angle `2πu` and back must land in
/// `[0, 1)`: `atan2` yields `(−π, π]`, shift negatives up by one turn.
#[inline]
fn angle_to_unit(x: f32, y: f32) -> f32 {
    let mut phi = atan2(y, x) * INV_2PI;
    if phi < 0.0 {
        phi += 1.0;
    }
    phi.clamp(0.0, ONE_MINUS_EPSILON)
}

/// Shirley–Chiu concentric map from `u ∈ [0, 1)²` to the unit disk:
/// concentric squares go to concentric circles, so strata keep their shape
/// and adjacency. Area-preserving up to the constant: density `1/π` with
/// respect to disk area ([`uniform_disk_pdf`]).
///
/// ```
/// use lumis_sampling::warp::{square_to_uniform_disk_concentric, uniform_disk_concentric_to_square};
/// use glam::Vec2;
/// let u = Vec2::new(0.2, 0.7);
/// let d = square_to_uniform_disk_concentric(u);
/// assert!(d.length() <= 1.0);
/// assert!((uniform_disk_concentric_to_square(d) - u).length() < 1e-5);
/// ```
#[inline]
#[must_use]
pub fn square_to_uniform_disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, FRAC_PI_2 - FRAC_PI_4 * (o.x / o.y))
    };
    let (sin, cos) = theta.sin_cos();
    r * Vec2::new(cos, sin)
}

/// Inverse of [`square_to_uniform_disk_concentric`]: a point of the unit
/// disk back to `[0, 1]²` (points outside the disk map outside the square).
#[inline]
#[must_use]
pub fn uniform_disk_concentric_to_square(p: Vec2) -> Vec2 {
    let len = p.length();
    if len == 0.0 {
        return Vec2::splat(0.5);
    }
    // In the region where |x| dominates, the forward map used r = o.x (signed)
    // and θ = π/4 · o.y/o.x ∈ [−π/4, π/4]; θ = atan(y/x) recovers it for
    // either sign of x. Symmetrically with the roles of x and y swapped.
    let o = if p.x.abs() > p.y.abs() {
        let r = len.copysign(p.x);
        Vec2::new(r, r * atan(p.y / p.x) / FRAC_PI_4)
    } else {
        let r = len.copysign(p.y);
        Vec2::new(r * atan(p.x / p.y) / FRAC_PI_4, r)
    };
    ((o + Vec2::ONE) * 0.5).clamp(Vec2::ZERO, Vec2::ONE)
}

/// Area density of [`square_to_uniform_disk_concentric`] on the unit disk:
/// `1/π`.
#[inline]
#[must_use]
pub const fn uniform_disk_pdf() -> f32 {
    FRAC_1_PI
}

/// Cosine-weighted direction on the `+z` hemisphere (Malley's method:
/// project a uniform point of the disk, from the concentric map, up onto the
/// hemisphere). Density [`cosine_hemisphere_pdf`] `= cos θ / π`.
///
/// ```
/// use lumis_sampling::warp::*;
/// use glam::Vec2;
/// let u = Vec2::new(0.3, 0.6);
/// let w = square_to_cosine_hemisphere(u);
/// assert!((w.length() - 1.0).abs() < 1e-6 && w.z >= 0.0);
/// assert!((cosine_hemisphere_to_square(w) - u).length() < 1e-5);
/// ```
#[inline]
#[must_use]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_uniform_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Solid-angle density of [`square_to_cosine_hemisphere`]: `cos θ / π` for
/// `cos θ > 0`, else 0.
#[inline]
#[must_use]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    if cos_theta > 0.0 {
        cos_theta * FRAC_1_PI
    } else {
        0.0
    }
}

/// Inverse of [`square_to_cosine_hemisphere`]: a unit direction (with
/// `z ≥ 0`) back to `[0, 1]²`, by inverting the concentric map on `(x, y)`.
#[inline]
#[must_use]
pub fn cosine_hemisphere_to_square(w: Vec3) -> Vec2 {
    uniform_disk_concentric_to_square(Vec2::new(w.x, w.y))
}

/// Uniform direction on the `+z` hemisphere: `z = u0`, `φ = 2π u1`
/// (Archimedes: `z` is uniform on the sphere). Density
/// [`uniform_hemisphere_pdf`] `= 1/(2π)`.
///
/// ```
/// use lumis_sampling::warp::*;
/// use glam::Vec2;
/// let u = Vec2::new(0.3, 0.6);
/// let w = square_to_uniform_hemisphere(u);
/// assert!((w.length() - 1.0).abs() < 1e-6 && w.z >= 0.0);
/// assert!((uniform_hemisphere_to_square(w) - u).length() < 1e-5);
/// ```
#[inline]
#[must_use]
pub fn square_to_uniform_hemisphere(u: Vec2) -> Vec3 {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (sin, cos) = (TAU * u.y).sin_cos();
    Vec3::new(r * cos, r * sin, z)
}

/// Solid-angle density of [`square_to_uniform_hemisphere`]: `1/(2π)` (on
/// the `+z` hemisphere; callers test the side).
#[inline]
#[must_use]
pub const fn uniform_hemisphere_pdf() -> f32 {
    INV_2PI
}

/// Inverse of [`square_to_uniform_hemisphere`]: `(z, φ/(2π))`.
#[inline]
#[must_use]
pub fn uniform_hemisphere_to_square(w: Vec3) -> Vec2 {
    Vec2::new(w.z.clamp(0.0, 1.0), angle_to_unit(w.x, w.y))
}

/// Uniform direction on the unit sphere: `z = 1 − 2u0`, `φ = 2π u1`.
/// Density [`uniform_sphere_pdf`] `= 1/(4π)`.
///
/// ```
/// use lumis_sampling::warp::*;
/// use glam::Vec2;
/// let u = Vec2::new(0.8, 0.1);
/// let w = square_to_uniform_sphere(u);
/// assert!((w.length() - 1.0).abs() < 1e-6);
/// assert!((uniform_sphere_to_square(w) - u).length() < 1e-5);
/// ```
#[inline]
#[must_use]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (sin, cos) = (TAU * u.y).sin_cos();
    Vec3::new(r * cos, r * sin, z)
}

/// Solid-angle density of [`square_to_uniform_sphere`]: `1/(4π)`.
#[inline]
#[must_use]
pub const fn uniform_sphere_pdf() -> f32 {
    INV_4PI
}

/// Inverse of [`square_to_uniform_sphere`]: `((1 − z)/2, φ/(2π))`.
#[inline]
#[must_use]
pub fn uniform_sphere_to_square(w: Vec3) -> Vec2 {
    Vec2::new(((1.0 - w.z) * 0.5).clamp(0.0, 1.0), angle_to_unit(w.x, w.y))
}
