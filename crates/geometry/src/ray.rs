//! Rays.

use glam::{Vec3, Vec3A};

/// A ray `o + t·d` for `t ∈ (0, t_max)`.
///
/// `dir` need not be unit length; `t` is measured in units of `dir`
/// (so a shadow ray from `p` to `q` can use `dir = q − p` and `t_max ≈ 1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub origin: Vec3,
    /// Direction (any non-zero length).
    pub dir: Vec3,
    /// Hits with `t >= t_max` are ignored. `f32::INFINITY` for an unbounded ray.
    pub t_max: f32,
}

impl Ray {
    /// An unbounded ray (`t_max = ∞`).
    #[inline]
    pub const fn new(origin: Vec3, dir: Vec3) -> Self {
        Self {
            origin,
            dir,
            t_max: f32::INFINITY,
        }
    }

    /// A ray segment with the given `t_max`.
    #[inline]
    pub const fn with_t_max(origin: Vec3, dir: Vec3, t_max: f32) -> Self {
        Self { origin, dir, t_max }
    }

    /// The point `o + t·d`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }

    /// True when origin and direction are finite, the direction is non-zero and
    /// `t_max > 0` (false for any NaN). [`crate::Accel`] returns no hit for
    /// rays that are not valid.
    #[inline]
    pub fn is_valid(&self) -> bool {
        // In SIMD lanes (`Vec3A`): four vector compares, the traversal's
        // first test of every ray.
        let (o, d) = (Vec3A::from(self.origin), Vec3A::from(self.dir));
        o.is_finite() && d.is_finite() && d != Vec3A::ZERO && self.t_max > 0.0
    }
}
