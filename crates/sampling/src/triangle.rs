//! Uniform point picking on triangles by the parallelogram method.
//!
//! Two uniforms pick a point of the parallelogram spanned by the edges
//! `p1 − p0` and `p2 − p0`; points in the far half (`u0 + u1 > 1`) are
//! reflected through the diagonal's midpoint (`u → 1 − u`), a measure-
//! preserving map onto the triangle. The result is uniform over the
//! triangle: density `1 / area` with respect to area (and `2` with respect
//! to the barycentric coordinates `(b1, b2)`). Samples exactly on an edge
//! (a measure-zero set) can occur and are valid.

use glam::{Vec2, Vec3};

/// Barycentric coordinates `(b0, b1, b2)` of a uniform point on a triangle,
/// from `u ∈ [0, 1)²` (parallelogram method; `b1 = u0`, `b2 = u1` after
/// folding). All components lie in `[0, 1]` and sum to 1 up to rounding.
/// Density 2 on the barycentric simplex `{b1, b2 ≥ 0, b1 + b2 ≤ 1}`,
/// i.e. `1 / area` on the triangle.
///
/// ```
/// use lumis_sampling::triangle::sample_triangle_barycentric;
/// use glam::Vec2;
/// let b = sample_triangle_barycentric(Vec2::new(0.9, 0.8)); // folded
/// assert!(b.min_element() >= 0.0);
/// assert!((b.x + b.y + b.z - 1.0).abs() < 1e-6);
/// ```
#[inline]
#[must_use]
pub fn sample_triangle_barycentric(u: Vec2) -> Vec3 {
    let (mut b1, mut b2) = (u.x, u.y);
    if b1 + b2 > 1.0 {
        b1 = 1.0 - b1;
        b2 = 1.0 - b2;
    }
    // The fold test is done in f32, so b1 + b2 may exceed 1 by an ulp:
    // clamp rather than return a (tiny) negative weight.
    let b0 = ((1.0 - b1) - b2).max(0.0);
    Vec3::new(b0, b1, b2)
}

/// Barycentric coordinates `(b0, b1, b2)` of a uniform point on a triangle,
/// from `u ∈ [0, 1)²`, by Heitz's low-distortion map (Heitz 2019, "A
/// Low-Distortion Map Between Triangle and Square"; pbrt-v4
/// `SampleUniformTriangle`): for u0 < u1, b0 = u0/2 and b1 = u1 − b0, else
/// b1 = u1/2 and b0 = u0 − b1. Density 2 on the barycentric simplex, i.e.
/// `1 / area`, like the parallelogram method; unlike it the map is a
/// continuous bijection (no fold), so a stratified set of `u` stays
/// stratified on the triangle: the parallelogram method lays the square's
/// far half over its near half, and two strata land on one place.
/// Inverse: [`invert_triangle_low_distortion`].
///
/// ```
/// use lumis_sampling::triangle::{invert_triangle_low_distortion, sample_triangle_low_distortion};
/// use glam::Vec2;
/// let u = Vec2::new(0.9, 0.8);
/// let b = sample_triangle_low_distortion(u);
/// assert!(b.min_element() >= 0.0 && (b.x + b.y + b.z - 1.0).abs() < 1e-6);
/// assert!((invert_triangle_low_distortion(b) - u).abs().max_element() < 1e-6);
/// ```
#[inline]
#[must_use]
pub fn sample_triangle_low_distortion(u: Vec2) -> Vec3 {
    let (b0, b1) = if u.x < u.y {
        let b0 = 0.5 * u.x;
        (b0, u.y - b0)
    } else {
        let b1 = 0.5 * u.y;
        (u.x - b1, b1)
    };
    // b0 + b1 ≤ max(u) < 1 in exact arithmetic; clamp the rounding.
    let b2 = ((1.0 - b0) - b1).max(0.0);
    Vec3::new(b0, b1, b2)
}

/// The `u` that [`sample_triangle_low_distortion`] maps to barycentric
/// coordinates `b` (pbrt-v4 `InvertUniformTriangleSample`).
#[inline]
#[must_use]
pub fn invert_triangle_low_distortion(b: Vec3) -> Vec2 {
    if b.x > b.y {
        Vec2::new(b.x + b.y, 2.0 * b.y)
    } else {
        Vec2::new(2.0 * b.x, b.x + b.y)
    }
}

/// A uniform point on triangle `(p0, p1, p2)` and its barycentric
/// coordinates `(b0, b1, b2)` (`point = b0·p0 + b1·p1 + b2·p2`), from
/// `u ∈ [0, 1)²`. Density `1 /` [`triangle_area`] with respect to area; see
/// [`uniform_triangle_pdf`].
///
/// ```
/// use lumis_sampling::triangle::{sample_triangle, triangle_area};
/// use glam::{Vec2, Vec3};
/// let (p0, p1, p2) = (Vec3::ZERO, Vec3::X, Vec3::Y);
/// let (p, b) = sample_triangle(p0, p1, p2, Vec2::new(0.25, 0.5));
/// assert_eq!(p, Vec3::new(0.25, 0.5, 0.0));
/// assert_eq!(b, Vec3::new(0.25, 0.25, 0.5));
/// assert_eq!(triangle_area(p0, p1, p2), 0.5);
/// ```
#[inline]
#[must_use]
pub fn sample_triangle(p0: Vec3, p1: Vec3, p2: Vec3, u: Vec2) -> (Vec3, Vec3) {
    let b = sample_triangle_barycentric(u);
    (b.x * p0 + b.y * p1 + b.z * p2, b)
}

/// Area of triangle `(p0, p1, p2)`: `|(p1 − p0) × (p2 − p0)| / 2`.
#[inline]
#[must_use]
pub fn triangle_area(p0: Vec3, p1: Vec3, p2: Vec3) -> f32 {
    0.5 * (p1 - p0).cross(p2 - p0).length()
}

/// Area density of [`sample_triangle`]: `1 / area`, or 0 for a degenerate
/// (zero-area or non-finite) triangle, which cannot be sampled meaningfully.
///
/// ```
/// use lumis_sampling::triangle::uniform_triangle_pdf;
/// use glam::Vec3;
/// assert_eq!(uniform_triangle_pdf(Vec3::ZERO, Vec3::X, Vec3::Y), 2.0);
/// assert_eq!(uniform_triangle_pdf(Vec3::ZERO, Vec3::X, Vec3::X), 0.0);
/// ```
#[inline]
#[must_use]
pub fn uniform_triangle_pdf(p0: Vec3, p1: Vec3, p2: Vec3) -> f32 {
    let area = triangle_area(p0, p1, p2);
    if area > 0.0 && area.is_finite() {
        let pdf = 1.0 / area;
        if pdf.is_finite() { pdf } else { 0.0 }
    } else {
        0.0
    }
}
