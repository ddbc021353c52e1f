//! [`Vec3x4`]: four `Vec3`s in structure-of-arrays lanes (one `Vec4` per
//! coordinate), for the routines that repeat one small vector computation
//! over a polygon's three to five edges or vertices.
//!
//! Every operation does, lane by lane, exactly the `f32` operations of the
//! glam `Vec3` operation it is named after, in the same order (glam's
//! scalar `Vec3`: `dot` is `(x·x′ + y·y′) + z·z′`, `cross` takes the
//! products in the same pairs, `length` is the square root of `dot`, the
//! normalisations multiply by `1 / length`). Vector arithmetic rounds like
//! scalar arithmetic (IEEE 754, no fused multiply-add), so a lane's result
//! has the bits the scalar form gives; the tests of the routines built on
//! it compare them bit for bit.
//!
//! ```
//! use glam::Vec3;
//! use lumis_sampling::lanes::Vec3x4;
//! let a = [Vec3::X, Vec3::Y, Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO];
//! let b = [Vec3::Y, Vec3::Z, Vec3::new(-2.0, 0.5, 1.0), Vec3::X];
//! let c = Vec3x4::from_array(a).cross(Vec3x4::from_array(b)).to_array();
//! for i in 0..4 {
//!     assert_eq!(c[i], a[i].cross(b[i]));
//! }
//! ```

use glam::{BVec4A, Vec3, Vec4, Vec4Swizzles};

/// Four `Vec3`s, lane `i` of `x`, `y`, `z` holding the coordinates of the
/// `i`-th.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3x4 {
    /// The four x coordinates.
    pub x: Vec4,
    /// The four y coordinates.
    pub y: Vec4,
    /// The four z coordinates.
    pub z: Vec4,
}

impl Vec3x4 {
    /// All four lanes `v`.
    #[inline]
    #[must_use]
    pub fn splat(v: Vec3) -> Self {
        Self {
            x: Vec4::splat(v.x),
            y: Vec4::splat(v.y),
            z: Vec4::splat(v.z),
        }
    }

    /// The four vectors `v` in lanes 0 to 3.
    #[inline]
    #[must_use]
    pub fn from_array(v: [Vec3; 4]) -> Self {
        Self {
            x: Vec4::new(v[0].x, v[1].x, v[2].x, v[3].x),
            y: Vec4::new(v[0].y, v[1].y, v[2].y, v[3].y),
            z: Vec4::new(v[0].z, v[1].z, v[2].z, v[3].z),
        }
    }

    /// The four lanes as vectors.
    #[inline]
    #[must_use]
    pub fn to_array(self) -> [Vec3; 4] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        std::array::from_fn(|i| Vec3::new(x[i], y[i], z[i]))
    }

    /// Lane `i` takes lane `i + 1`'s vector, lane 3 lane 0's: the ends of
    /// the edges of a polygon whose vertices are in the lanes.
    #[inline]
    #[must_use]
    pub fn next_lanes(self) -> Self {
        Self {
            x: self.x.yzwx(),
            y: self.y.yzwx(),
            z: self.z.yzwx(),
        }
    }

    /// The ends of a triangle's edges from its vertices in lanes
    /// `(a, b, c, a)`: `(b, c, a, b)`.
    #[inline]
    #[must_use]
    pub fn next_in_triangle(self) -> Self {
        Self {
            x: self.x.yzxy(),
            y: self.y.yzxy(),
            z: self.z.yzxy(),
        }
    }

    /// `Vec3::dot` per lane.
    #[inline]
    #[must_use]
    pub fn dot(self, rhs: Self) -> Vec4 {
        self.x * rhs.x + self.y * rhs.y + self.z * rhs.z
    }

    /// `Vec3::cross` per lane.
    #[inline]
    #[must_use]
    pub fn cross(self, rhs: Self) -> Self {
        Self {
            x: self.y * rhs.z - rhs.y * self.z,
            y: self.z * rhs.x - rhs.z * self.x,
            z: self.x * rhs.y - rhs.x * self.y,
        }
    }

    /// `Vec3::length_squared` per lane.
    #[inline]
    #[must_use]
    pub fn length_squared(self) -> Vec4 {
        self.dot(self)
    }

    /// `Vec3::length` per lane.
    #[inline]
    #[must_use]
    pub fn length(self) -> Vec4 {
        self.dot(self).sqrt()
    }

    /// `Vec3::normalize` per lane: `self · (1 / length)`, unchecked (a zero
    /// or non-finite lane gives non-finite coordinates).
    #[inline]
    #[must_use]
    pub fn normalize(self) -> Self {
        self * (1.0 / self.length())
    }

    /// `Vec3::normalize_or_zero` per lane: zero where `1 / length` is not
    /// finite and positive.
    #[inline]
    #[must_use]
    pub fn normalize_or_zero(self) -> Self {
        let rcp = 1.0 / self.length();
        let unit = rcp.is_finite_mask() & rcp.cmpgt(Vec4::ZERO);
        Self::select(unit, self * rcp, Self::splat(Vec3::ZERO))
    }

    /// Per lane, `if_true`'s vector where `mask` is set, else `if_false`'s.
    #[inline]
    #[must_use]
    pub fn select(mask: BVec4A, if_true: Self, if_false: Self) -> Self {
        Self {
            x: Vec4::select(mask, if_true.x, if_false.x),
            y: Vec4::select(mask, if_true.y, if_false.y),
            z: Vec4::select(mask, if_true.z, if_false.z),
        }
    }
}

impl std::ops::Add for Vec3x4 {
    type Output = Self;
    #[inline]
    fn add(self, rhs: Self) -> Self {
        Self {
            x: self.x + rhs.x,
            y: self.y + rhs.y,
            z: self.z + rhs.z,
        }
    }
}

impl std::ops::Sub for Vec3x4 {
    type Output = Self;
    #[inline]
    fn sub(self, rhs: Self) -> Self {
        Self {
            x: self.x - rhs.x,
            y: self.y - rhs.y,
            z: self.z - rhs.z,
        }
    }
}

impl std::ops::Neg for Vec3x4 {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// Lane `i` scaled by lane `i` of the factor (`Vec3 * f32` per lane).
impl std::ops::Mul<Vec4> for Vec3x4 {
    type Output = Self;
    #[inline]
    fn mul(self, rhs: Vec4) -> Self {
        Self {
            x: self.x * rhs,
            y: self.y * rhs,
            z: self.z * rhs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same_bits(a: Vec3, b: Vec3) -> bool {
        a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)
    }

    /// Every operation is its `Vec3` namesake lane for lane, bit for bit, on
    /// random vectors of mixed scales and on zero and huge ones (where the
    /// normalisations fall back or overflow).
    #[test]
    fn each_lane_is_the_vec3_operation() {
        let mut rng = crate::rng::Pcg32::new(8, 1);
        let mut v = |s: f32| (rng.next_3d() - Vec3::splat(0.5)) * s;
        let mut cases: Vec<[Vec3; 4]> = (0..5000)
            .map(|_| [v(1.0), v(1e3), v(1e-3), v(7.0)])
            .collect();
        cases.push([Vec3::ZERO, Vec3::splat(1e30), Vec3::splat(1e-30), -Vec3::Y]);
        for w in cases.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (la, lb) = (Vec3x4::from_array(a), Vec3x4::from_array(b));
            let dot = la.dot(lb).to_array();
            let len = la.length().to_array();
            let lsq = la.length_squared().to_array();
            let (cross, sum, diff, neg) = (
                la.cross(lb).to_array(),
                (la + lb).to_array(),
                (la - lb).to_array(),
                (-la).to_array(),
            );
            let (unit, unit_or_zero) =
                (la.normalize().to_array(), la.normalize_or_zero().to_array());
            for i in 0..4 {
                assert_eq!(dot[i].to_bits(), a[i].dot(b[i]).to_bits());
                assert_eq!(len[i].to_bits(), a[i].length().to_bits());
                assert_eq!(lsq[i].to_bits(), a[i].length_squared().to_bits());
                assert!(same_bits(cross[i], a[i].cross(b[i])));
                assert!(same_bits(sum[i], a[i] + b[i]));
                assert!(same_bits(diff[i], a[i] - b[i]));
                assert!(same_bits(neg[i], -a[i]));
                assert!(same_bits(unit_or_zero[i], a[i].normalize_or_zero()));
                let scalar_unit = a[i] * (1.0 / a[i].length());
                assert!(same_bits(unit[i], scalar_unit) || !scalar_unit.is_finite());
            }
        }
    }
}
