//! Directions towards a triangle distributed by the receiver's cosine, for
//! triangles too large for the bilinear warp of spherical-triangle sampling
//! to follow the cosine (a lamp filling most of the sky of the point under
//! it): cosine-weighted hemisphere directions about the normal, the first of
//! at most `tries` that passes through the triangle.
//!
//! Densities (solid angle, for a triangle wholly above the receiver's plane):
//! - [`projected_solid_angle`]: Φ = ∫_T cos θ dω = ½ Σ_i θ_i (n · γ_i)
//!   (Lambert's formula for a polygon, Arvo 1995 "Applications of irradiance
//!   tensors to the simulation of non-Lambertian phenomena", eq. 4), with θ_i
//!   the angle between vertex directions i and i+1 and γ_i the unit normal of
//!   the great circle through them. One try hits the triangle with
//!   probability F = Φ/π.
//! - [`sample_cosine_in_triangle`]: a try succeeds with probability F, so the
//!   returned direction has density
//!   p(ω) = (cos θ/π) Σ_{k<tries} (1 − F)^k = cos θ · (1 − (1 − F)^tries) / Φ,
//!   and with probability (1 − F)^tries there is no sample (the caller counts
//!   it as zero). [`cosine_in_triangle_pdf`] is that density.

use glam::{Vec2, Vec3};

use crate::frame::Frame;
use crate::warp::square_to_cosine_hemisphere;

/// Angle between two unit vectors, accurate for nearly (anti)parallel ones
/// (pbrt-v4 `AngleBetween`).
#[inline]
fn angle_between(a: Vec3, b: Vec3) -> f32 {
    if a.dot(b) < 0.0 {
        std::f32::consts::PI - 2.0 * ((a + b).length() / 2.0).min(1.0).asin()
    } else {
        2.0 * ((b - a).length() / 2.0).min(1.0).asin()
    }
}

/// Projected solid angle Φ = ∫ cos θ dω of triangle `v` seen from `p` about
/// the unit normal `n` (module docs), for a triangle wholly on the side `n`
/// points to; in [0, π]. The winding does not matter.
///
/// ```
/// use glam::Vec3;
/// use lumis_sampling::projected_triangle::projected_solid_angle;
/// // Half of an infinite plane at height 1: Φ → π/2.
/// let v = [Vec3::new(-1e4, -1e4, 1.0), Vec3::new(1e4, -1e4, 1.0), Vec3::new(1e4, 1e4, 1.0)];
/// let phi = projected_solid_angle(v, Vec3::ZERO, Vec3::Z);
/// assert!((phi - std::f32::consts::FRAC_PI_2).abs() < 1e-3);
/// ```
#[inline]
#[must_use]
pub fn projected_solid_angle(v: [Vec3; 3], p: Vec3, n: Vec3) -> f32 {
    let d = v.map(|x| (x - p).normalize_or_zero());
    let mut sum = 0.0f32;
    for i in 0..3 {
        let (a, b) = (d[i], d[(i + 1) % 3]);
        let g = a.cross(b).normalize_or_zero();
        sum += angle_between(a, b) * n.dot(g);
    }
    (0.5 * sum.abs()).min(std::f32::consts::PI)
}

/// Whether every vertex of `v` is above the plane through `p` with normal
/// `n`, by at least `margin` × its distance: the condition under which
/// [`projected_solid_angle`] is the triangle's whole projected solid angle
/// (no clipping at the horizon).
#[inline]
#[must_use]
pub fn triangle_above_plane(v: [Vec3; 3], p: Vec3, n: Vec3, margin: f32) -> bool {
    v.iter().all(|&x| {
        let d = x - p;
        n.dot(d) > margin * d.length()
    })
}

/// Where the ray `p + t·w` crosses triangle `v`: barycentrics `(b0, b1, b2)`
/// and `t > 0` (Möller–Trumbore), or `None`.
#[inline]
fn ray_triangle(v: [Vec3; 3], p: Vec3, w: Vec3) -> Option<(Vec3, f32)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let q = w.cross(e2);
    let det = e1.dot(q);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = p - v[0];
    let b1 = s.dot(q) * inv;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let r = s.cross(e1);
    let b2 = w.dot(r) * inv;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = e2.dot(r) * inv;
    if !(t > 0.0 && t.is_finite()) {
        return None;
    }
    Some((Vec3::new((1.0 - b1 - b2).max(0.0), b1, b2), t))
}

/// A cosine-distributed direction about `n` through triangle `v` from `p`
/// (module docs): the first of `tries` cosine-hemisphere directions that
/// passes through the triangle, the first from `u` (so stratified numbers
/// stay stratified where the triangle covers most of the hemisphere), the
/// others from `next`. Returns the direction, the barycentrics of the point
/// it reaches and the distance to it; `None` when every try missed.
/// Density: [`cosine_in_triangle_pdf`].
#[inline]
pub fn sample_cosine_in_triangle(
    v: [Vec3; 3],
    p: Vec3,
    n: Vec3,
    u: Vec2,
    tries: u32,
    mut next: impl FnMut() -> Vec2,
) -> Option<(Vec3, Vec3, f32)> {
    let frame = Frame::from_normal(n);
    let mut u = u;
    for k in 0..tries {
        if k > 0 {
            u = next();
        }
        let w = frame.to_world(square_to_cosine_hemisphere(u)).normalize();
        if let Some((bary, t)) = ray_triangle(v, p, w) {
            return Some((w, bary, t));
        }
    }
    None
}

/// Solid-angle density of [`sample_cosine_in_triangle`] for a direction
/// through the triangle with cosine `cos_theta` to the normal, given the
/// triangle's projected solid angle `phi`: cos θ · (1 − (1 − Φ/π)^tries) / Φ.
#[inline]
#[must_use]
pub fn cosine_in_triangle_pdf(cos_theta: f32, phi: f32, tries: u32) -> f32 {
    if !(cos_theta > 0.0 && phi > 0.0) {
        return 0.0;
    }
    let miss = (1.0 - phi * std::f32::consts::FRAC_1_PI).clamp(0.0, 1.0);
    cos_theta * (1.0 - miss.powi(tries as i32)) / phi
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Φ against a Monte Carlo estimate of ∫ cos over the triangle.
    #[test]
    fn projected_solid_angle_matches_quadrature() {
        let mut rng = crate::rng::Pcg32::new(5, 1);
        for v in [
            [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(2.0, -0.5, 0.7),
                Vec3::new(0.0, 1.5, 1.2),
            ],
            [
                Vec3::new(-8.0, -8.0, 0.6),
                Vec3::new(8.0, -8.0, 0.6),
                Vec3::new(8.0, 8.0, 0.6),
            ],
            [
                Vec3::new(0.1, 0.0, 3.0),
                Vec3::new(0.2, 0.0, 3.0),
                Vec3::new(0.1, 0.1, 3.0),
            ],
        ] {
            let phi = projected_solid_angle(v, Vec3::ZERO, Vec3::Z);
            let n = 400_000;
            let mut hits = 0u32;
            for _ in 0..n {
                let w = square_to_cosine_hemisphere(rng.next_2d());
                if ray_triangle(v, Vec3::ZERO, w).is_some() {
                    hits += 1;
                }
            }
            // P(hit) = Φ/π; binomial standard error.
            let f = hits as f64 / n as f64;
            let se = (f * (1.0 - f) / n as f64).sqrt().max(1e-6);
            let z = (f - phi as f64 / std::f64::consts::PI) / se;
            assert!(
                z.abs() < 5.0,
                "{v:?}: Φ/π = {}, MC {f}, z = {z}",
                phi / std::f32::consts::PI
            );
        }
    }
}
