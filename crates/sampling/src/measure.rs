//! Conversions between densities with respect to surface area and solid
//! angle.
//!
//! A point `y` sampled on a surface with area density `p_A(y)`, seen from
//! `x` at distance `d = |y − x|` where the surface normal makes angle `θ_y`
//! with the direction towards `x`, has solid-angle density at `x`
//!
//! `p_ω = p_A · d² / |cos θ_y|`,
//!
//! because `dω = |cos θ_y| dA / d²` (Veach 1997, §8.2.2; pbrt-v4 §4.2.3).
//!
//! Degenerate configurations (grazing `cos θ_y = 0`, zero distance,
//! non-finite inputs or an overflowing result) return density 0, which
//! callers must treat as a failed sample; this never produces NaN or ∞.

/// Converts an area density to a solid-angle density:
/// `pdf_area · dist_sq / abs_cos_at_surface`, where `abs_cos_at_surface` is
/// `|cos θ|` between the sampled surface's normal and the connecting
/// direction. Returns 0 if the result would be infinite or NaN.
///
/// ```
/// use lumis_sampling::measure::pdf_area_to_solid_angle;
/// assert_eq!(pdf_area_to_solid_angle(0.5, 4.0, 0.5), 4.0);
/// assert_eq!(pdf_area_to_solid_angle(0.5, 4.0, 0.0), 0.0); // grazing
/// ```
#[inline]
#[must_use]
pub fn pdf_area_to_solid_angle(pdf_area: f32, dist_sq: f32, abs_cos_at_surface: f32) -> f32 {
    let pdf = pdf_area * dist_sq / abs_cos_at_surface.abs();
    if pdf.is_finite() && pdf > 0.0 {
        pdf
    } else {
        0.0
    }
}

/// Converts a solid-angle density to an area density:
/// `pdf_solid_angle · abs_cos_at_surface / dist_sq` (the inverse of
/// [`pdf_area_to_solid_angle`]). Returns 0 if the result would be
/// infinite or NaN (e.g. `dist_sq == 0`).
///
/// ```
/// use lumis_sampling::measure::pdf_solid_angle_to_area;
/// assert_eq!(pdf_solid_angle_to_area(4.0, 4.0, 0.5), 0.5);
/// ```
#[inline]
#[must_use]
pub fn pdf_solid_angle_to_area(pdf_solid_angle: f32, dist_sq: f32, abs_cos_at_surface: f32) -> f32 {
    let pdf = pdf_solid_angle * abs_cos_at_surface.abs() / dist_sq;
    if pdf.is_finite() && pdf > 0.0 {
        pdf
    } else {
        0.0
    }
}

/// The geometry term between two surface points,
/// `G = |cos θ_x| · |cos θ_y| / d²` (Veach 1997, eq. 8.3, without
/// visibility); 0 if degenerate.
///
/// ```
/// use lumis_sampling::measure::geometry_term;
/// assert_eq!(geometry_term(4.0, 1.0, 0.5), 0.125);
/// ```
#[inline]
#[must_use]
pub fn geometry_term(dist_sq: f32, abs_cos_x: f32, abs_cos_y: f32) -> f32 {
    let g = abs_cos_x.abs() * abs_cos_y.abs() / dist_sq;
    if g.is_finite() && g > 0.0 { g } else { 0.0 }
}
