//! Rays.

use glam::{Vec3, Vec3A};

/// A ray `o + t·d` for `t ∈ (0, t_max)`.
///
/// `dir` need not be unit length; `t` is measured in units of `dir`
/// (so a shadow ray from `p` to `q` can use `dir = q − p` and `t_max ≈ 1`).
///
/// Origin and direction are `Vec3A` (16-byte SIMD lanes), so that whoever
/// makes a ray writes each as one 16-byte vector and the traversal reads it
/// back the same way. With `Vec3` fields LLVM wrote them in 8- and 4-byte
/// pieces and the traversal's first 16-byte read of the path ray could not
/// be forwarded from those stores: 0.6–1.4 % of every render's profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub origin: Vec3A,
    /// Direction (any non-zero length).
    pub dir: Vec3A,
    /// Hits with `t >= t_max` are ignored. `f32::INFINITY` for an unbounded ray.
    pub t_max: f32,
}

impl Ray {
    /// An unbounded ray (`t_max = ∞`).
    #[inline]
    pub fn new(origin: impl Into<Vec3A>, dir: impl Into<Vec3A>) -> Self {
        Self::with_t_max(origin, dir, f32::INFINITY)
    }

    /// A ray segment with the given `t_max`.
    #[inline]
    pub fn with_t_max(origin: impl Into<Vec3A>, dir: impl Into<Vec3A>, t_max: f32) -> Self {
        Self {
            origin: origin.into(),
            dir: dir.into(),
            t_max,
        }
    }

    /// The point `o + t·d`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        (self.origin + t * self.dir).into()
    }

    /// True when origin and direction are finite, the direction is non-zero and
    /// `t_max > 0` (false for any NaN). [`crate::Accel`] returns no hit for
    /// rays that are not valid.
    #[inline]
    pub fn is_valid(&self) -> bool {
        // In SIMD lanes: four vector compares, the traversal's first test
        // of every ray.
        let (o, d) = (self.origin, self.dir);
        o.is_finite() && d.is_finite() && d != Vec3A::ZERO && self.t_max > 0.0
    }
}
