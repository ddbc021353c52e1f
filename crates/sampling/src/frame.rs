//! Orthonormal shading frames.

use glam::Vec3;

/// A right-handed orthonormal basis `{s, t, n}` (`s × t = n`): `n` is the
/// normal (local `z`), `s` and `t` the tangents (local `x`, `y`).
///
/// ```
/// use lumis_sampling::frame::Frame;
/// use glam::Vec3;
/// let f = Frame::from_normal(Vec3::new(0.0, 0.6, 0.8));
/// let v = Vec3::new(0.3, -0.2, 0.9);
/// assert!((f.to_world(f.to_local(v)) - v).length() < 1e-6);
/// assert!((f.to_local(f.n) - Vec3::Z).length() < 1e-6);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// First tangent (local `x`).
    pub s: Vec3,
    /// Second tangent (local `y`).
    pub t: Vec3,
    /// Normal (local `z`).
    pub n: Vec3,
}

impl Frame {
    /// A frame from three orthonormal vectors (not checked).
    #[inline]
    #[must_use]
    pub const fn new(s: Vec3, t: Vec3, n: Vec3) -> Self {
        Self { s, t, n }
    }

    /// Builds tangents for a **unit** normal `n` without branches on the
    /// normal's direction other than its z sign and without the singularity
    /// of Frisvad's method at `n.z = −1` (Duff, Burgess, Christensen, Hery,
    /// Kensler, Liani & Villemin 2017, "Building an Orthonormal Basis,
    /// Revisited", JCGT 6(1), Listing 3). Orthonormality error is ~1e-7.
    #[inline]
    #[must_use]
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Self { s, t, n }
    }

    /// World vector `v` in local coordinates `(v·s, v·t, v·n)`.
    #[inline]
    #[must_use]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local vector `v` in world coordinates `v.x·s + v.y·t + v.z·n`.
    #[inline]
    #[must_use]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        v.x * self.s + v.y * self.t + v.z * self.n
    }
}
