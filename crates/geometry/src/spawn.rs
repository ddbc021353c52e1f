//! Robust ray spawning with floating-point error bounds (pbrt-v4 §6.8).
//!
//! A hit point computed in floating point lies within a small box `p ± p_error`
//! around the true surface point. Spawning a new ray from the computed point
//! may therefore start it on the wrong side of the surface and re-hit the
//! surface it is leaving ("shadow acne"). Instead of a fixed epsilon, which
//! fails at some scene scale, the origin is pushed along the geometric normal
//! just far enough to leave the error box, towards the side the new ray
//! leaves into, and then rounded one more ulp away from the surface.
//! See Pharr, Jakob, Humphreys, *Physically Based Rendering* 4th ed., §6.8.6.

use crate::ray::Ray;
use glam::Vec3;

/// Half the distance between 1 and the next float: the unit roundoff `u` of
/// IEEE single precision (pbrt's `MachineEpsilon`).
pub const MACHINE_EPSILON: f32 = f32::EPSILON * 0.5;

/// Fraction of the segment left out at the far end of [`spawn_ray_to`] rays, so
/// that the target surface itself is not reported as an occluder
/// (pbrt-v4's `ShadowEpsilon`).
pub const SHADOW_EPSILON: f32 = 0.0001;

/// The classic bound `γ(n) = n·u / (1 − n·u)` on the relative error of `n`
/// consecutive floating-point operations (Higham 2002; pbrt-v4 eq. 6.35).
#[inline]
pub const fn gamma(n: i32) -> f32 {
    let nu = n as f32 * MACHINE_EPSILON;
    nu / (1.0 - nu)
}

/// The smallest float greater than `v` (`+∞` and NaN are returned unchanged;
/// `−0` steps to the smallest positive subnormal like `+0`).
#[inline]
pub fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    f32::from_bits(bits)
}

/// The largest float smaller than `v` (`−∞` and NaN are returned unchanged).
#[inline]
pub fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    f32::from_bits(bits)
}

/// Offsets a surface point so that a ray leaving it in direction `w` cannot
/// re-intersect the surface it starts on (pbrt-v4 `OffsetRayOrigin`).
///
/// `p_error` bounds the absolute error of each coordinate of `p`; `n` is the
/// geometric normal (any length, any orientation). The point moves along `n`
/// by `d = (|n|·p_error)` — the distance to the plane through the far corner of
/// the error box — to the side of `w`, then each moved coordinate is rounded one
/// more float away from `p` to absorb the rounding of the addition itself.
///
/// ```
/// use glam::Vec3;
/// use lumis_geometry::offset_ray_origin;
/// let p = Vec3::new(1.0, 2.0, 3.0);
/// let o = offset_ray_origin(p, Vec3::splat(1e-6), Vec3::Z, -Vec3::Z);
/// assert!(o.z < p.z && o.x == p.x);
/// ```
// `inline(always)` here and on the `spawn_ray*` functions: left to the
// compiler they were not inlined into the path loop (three calls a vertex),
// their `Vec3` arguments went through memory, and a third of
// `offset_ray_origin`'s profile samples waited on the load of `w` just
// stored by the caller. Inlined, a Cornell-box render (small light, MIS,
// one thread) takes 0.966 of the CPU time (9 interleaved pairs).
#[inline(always)]
pub fn offset_ray_origin(p: Vec3, p_error: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(p_error);
    let mut offset = d * n;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}

/// A ray leaving the surface point `p` (error bound `p_error`, geometric normal
/// `n`) in direction `dir`, unbounded (pbrt-v4 `SpawnRay`).
#[inline(always)]
pub fn spawn_ray(p: Vec3, p_error: Vec3, n: Vec3, dir: Vec3) -> Ray {
    Ray::new(offset_ray_origin(p, p_error, n, dir), dir)
}

/// A shadow ray from a surface point towards an arbitrary point `p_to` that is
/// not on a surface (e.g. a point light): offset at the origin only, with
/// `dir = p_to − origin` and `t_max = 1 − SHADOW_EPSILON` (pbrt-v4
/// `SpawnRayTo(pi, n, time, p)`).
#[inline(always)]
pub fn spawn_ray_to_point(p_from: Vec3, err_from: Vec3, n_from: Vec3, p_to: Vec3) -> Ray {
    let origin = offset_ray_origin(p_from, err_from, n_from, p_to - p_from);
    Ray::with_t_max(origin, p_to - origin, 1.0 - SHADOW_EPSILON)
}

/// A shadow ray between two surface points, offset at both ends so that
/// neither endpoint's surface is reported as an occluder (pbrt-v4
/// `SpawnRayTo(Interaction, Interaction)`).
///
/// The direction is the unnormalised difference of the offset endpoints and
/// `t_max = 1 − SHADOW_EPSILON`, so [`crate::Accel::occluded`] answers whether
/// anything lies strictly between the two points.
///
/// ```
/// use glam::Vec3;
/// use lumis_geometry::spawn_ray_to;
/// let e = Vec3::splat(1e-7);
/// let r = spawn_ray_to(Vec3::ZERO, e, Vec3::Z, Vec3::new(0.0, 0.0, 2.0), e, -Vec3::Z);
/// assert!(r.origin.z > 0.0 && r.at(r.t_max).z < 2.0);
/// ```
#[inline(always)]
pub fn spawn_ray_to(
    p_from: Vec3,
    err_from: Vec3,
    n_from: Vec3,
    p_to: Vec3,
    err_to: Vec3,
    n_to: Vec3,
) -> Ray {
    let pf = offset_ray_origin(p_from, err_from, n_from, p_to - p_from);
    let pt = offset_ray_origin(p_to, err_to, n_to, pf - p_to);
    Ray::with_t_max(pf, pt - pf, 1.0 - SHADOW_EPSILON)
}
