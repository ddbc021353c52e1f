//! Elementary functions in `f32` for hot paths, inlined polynomials with
//! error bounds the tests check against `f64`. They replace libm calls whose
//! cost showed in profiles.
//!
//! [`asin`] is the arcsine of Cephes' `asinf` (S. L. Moshier, Cephes Math
//! Library 2.2): odd minimax polynomial `x + x³·P(x²)` on |x| ≤ 1/2, and
//! `π/2 − 2·asin(√((1 − |x|)/2))` above. Under a huge lamp glibc's `asinf`
//! took 3.5 % of the render time: one call per edge of every cosine-sector
//! decomposition (`projected_triangle`, via
//! [`spherical_triangle::angle_between`](crate::spherical_triangle::angle_between)).
//!
//! [`atan`] and [`atan2`] are Cephes' `atanf`, `atan2` on the magnitudes'
//! quotient in [0, 1]. glibc's `atan2f` (and the `atanf` it calls) took
//! about 3 % of the render time where triangle lamps are sampled by solid
//! angle (Van Oosterom–Strackee's solid angle is an `atan2`).
//!
//! Not here: `sin_cos`. Cephes' `sinf`/`cosf` inlined (within 1.6 ulps)
//! took 20 % more time than glibc's `sincosf` in a loop of independent
//! calls, and 0.5 % more render instructions: glibc picks an FMA build at
//! run time, and lumis's portable build has no FMA.
//!
//! ```
//! use lumis_sampling::math::asin;
//! assert_eq!(asin(0.0), 0.0);
//! assert!((asin(0.5) - std::f32::consts::FRAC_PI_6).abs() < 1e-7);
//! assert!((asin(1.0) - std::f32::consts::FRAC_PI_2).abs() < 1e-7);
//! ```

use glam::Vec4;

/// Arcsine of `x` in [−1, 1], within 2.1·10⁻⁷ relative (under 2 ulps) of
/// the exact value (`asin_is_within_its_bound` checks it against `f64` on a
/// dense grid and near the ends); odd, so `asin(−x) = −asin(x)` exactly.
/// NaN outside [−1, 1] and for NaN.
#[inline]
#[must_use]
pub fn asin(x: f32) -> f32 {
    let a = x.abs();
    // Above 1/2: asin(a) = π/2 − 2·asin(s), s = √((1 − a)/2) ≤ 1/2, where
    // 1 − a is exact (Sterbenz) and the polynomial stays accurate.
    let big = a > 0.5;
    let (s, z) = if big {
        let z = 0.5 * (1.0 - a);
        (z.sqrt(), z)
    } else {
        (a, a * a)
    };
    let p = (((4.216_32e-2 * z + 2.418_131e-2) * z + 4.547_002_5e-2) * z + 7.495_300_5e-2) * z
        + 1.666_675_2e-1;
    let r = s + s * z * p;
    // π/2 − 2r as 2·((π/4)_hi − r + (π/4)_lo): (π/4)_hi − r is exact for
    // r ≥ π/8 (Sterbenz), and the low part restores the bits of π/4 that
    // f32 lacks, so only r's own error is left.
    const FRAC_PI_4_HI: f32 = std::f32::consts::FRAC_PI_4;
    const FRAC_PI_4_LO: f32 = (std::f64::consts::FRAC_PI_4 - FRAC_PI_4_HI as f64) as f32;
    let y = if big {
        2.0 * ((FRAC_PI_4_HI - r) + FRAC_PI_4_LO)
    } else {
        r
    };
    // NaN for |x| > 1 (√ of a negative), as for libm; the sign of x.
    y.copysign(x)
}

/// [`asin`] of four lanes, lane for lane the same bits: the same
/// operations in the same order, the branch at 1/2 taken per lane by a
/// select (both sides are computed; neither can trap).
///
/// ```
/// use glam::Vec4;
/// use lumis_sampling::math::{asin, asin4};
/// let x = Vec4::new(0.0, 0.3, -0.7, 1.0);
/// assert_eq!(asin4(x).to_array(), x.to_array().map(asin));
/// ```
#[inline]
#[must_use]
pub fn asin4(x: Vec4) -> Vec4 {
    let a = x.abs();
    let big = a.cmpgt(Vec4::splat(0.5));
    let z_big = 0.5 * (1.0 - a);
    let z = Vec4::select(big, z_big, a * a);
    let s = Vec4::select(big, z_big.sqrt(), a);
    let p = (((4.216_32e-2 * z + 2.418_131e-2) * z + 4.547_002_5e-2) * z + 7.495_300_5e-2) * z
        + 1.666_675_2e-1;
    let r = s + s * z * p;
    const FRAC_PI_4_HI: f32 = std::f32::consts::FRAC_PI_4;
    const FRAC_PI_4_LO: f32 = (std::f64::consts::FRAC_PI_4 - FRAC_PI_4_HI as f64) as f32;
    let y = Vec4::select(big, 2.0 * ((FRAC_PI_4_HI - r) + FRAC_PI_4_LO), r);
    y.copysign(x)
}

/// π/2 and π as a rounded `f32` plus the rounding's remainder, so that
/// `(HI − r) + LO` keeps the bits of the constant that `f32` lacks.
const FRAC_PI_2_HI: f32 = std::f32::consts::FRAC_PI_2;
const FRAC_PI_2_LO: f32 = (std::f64::consts::FRAC_PI_2 - FRAC_PI_2_HI as f64) as f32;
const PI_HI: f32 = std::f32::consts::PI;
const PI_LO: f32 = (std::f64::consts::PI - PI_HI as f64) as f32;

/// Arctangent of `lo/hi` for magnitudes `0 ≤ lo ≤ hi`, `hi > 0`: Cephes'
/// `atanf` polynomial on [0, tan π/8] and, above, `π/4 + atan((lo − hi)/(lo
/// + hi))`, that quotient taken from the magnitudes themselves (one
/// rounding, not two through `lo/hi`).
#[inline(always)]
fn atan_of_ratio(lo: f32, hi: f32) -> f32 {
    const FRAC_PI_4_HI: f32 = std::f32::consts::FRAC_PI_4;
    const FRAC_PI_4_LO: f32 = (std::f64::consts::FRAC_PI_4 - FRAC_PI_4_HI as f64) as f32;
    const TAN_FRAC_PI_8: f32 = 0.414_213_57;
    let big = lo > TAN_FRAC_PI_8 * hi;
    let x = if big { (lo - hi) / (lo + hi) } else { lo / hi };
    let z = x * x;
    let r =
        (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * x
            + x;
    if big {
        FRAC_PI_4_HI + (r + FRAC_PI_4_LO)
    } else {
        r
    }
}

/// Arctangent of `x`, in (−π/2, π/2): Cephes' `atanf` (the polynomial of
/// `atan_of_ratio`; above 1, `π/2 − atan(1/|x|)`). Within 1.9 ulps
/// (`atan_and_atan2_are_within_their_bounds`); odd; ±π/2 at ±∞, NaN for NaN.
///
/// ```
/// use lumis_sampling::math::atan;
/// assert!((atan(1.0) - std::f32::consts::FRAC_PI_4).abs() < 1e-7);
/// assert_eq!(atan(f32::INFINITY), std::f32::consts::FRAC_PI_2);
/// ```
#[inline]
#[must_use]
pub fn atan(x: f32) -> f32 {
    let a = x.abs();
    let y = if a > 1.0 {
        if a == f32::INFINITY {
            FRAC_PI_2_HI
        } else {
            (FRAC_PI_2_HI - atan_of_ratio(1.0, a)) + FRAC_PI_2_LO
        }
    } else {
        atan_of_ratio(a, 1.0)
    };
    y.copysign(x)
}

/// The angle of `(x, y)` in [−π, π], as libm's `atan2(y, x)` including its
/// signed zeros and infinities: the arctangent of min/max of the magnitudes
/// (a ratio in [0, 1], so it cannot overflow), folded to the octant. Within
/// 1.9 ulps (`atan_and_atan2_are_within_their_bounds`); NaN if either is
/// NaN.
/// glibc's `atan2f` (with the `atanf` it calls) was about 3 % of the
/// render time of a scene of triangle lamps (solid angles by
/// Van Oosterom–Strackee).
///
/// ```
/// use lumis_sampling::math::atan2;
/// use std::f32::consts::{FRAC_PI_2, PI};
/// assert_eq!(atan2(1.0, 0.0), FRAC_PI_2);
/// assert_eq!(atan2(0.0, -1.0), PI);
/// assert_eq!(atan2(-0.0, 1.0).to_bits(), (-0.0f32).to_bits());
/// ```
#[inline]
#[must_use]
pub fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ay > ax { (ax, ay) } else { (ay, ax) };
    // 0/0 and ∞/∞ have no ratio; their angles are 0 and π/4 (those of 0/1
    // and 1/1).
    let (lo, hi) = if hi == 0.0 {
        (0.0, 1.0)
    } else if lo == f32::INFINITY {
        (1.0, 1.0)
    } else {
        (lo, hi)
    };
    let mut r = atan_of_ratio(lo, hi);
    if ay > ax {
        r = (FRAC_PI_2_HI - r) + FRAC_PI_2_LO;
    }
    if x.is_sign_negative() {
        r = (PI_HI - r) + PI_LO;
    }
    if x.is_nan() || y.is_nan() {
        return f32::NAN;
    }
    r.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative error against `f64::asin` of the `f32` argument.
    fn rel_err(x: f32) -> f64 {
        let exact = (x as f64).asin();
        let got = asin(x) as f64;
        if exact == 0.0 {
            got.abs()
        } else {
            ((got - exact) / exact).abs()
        }
    }

    /// Every 2^-22 step over [0, 1] (4 M arguments, both branches and the
    /// switch at 1/2), the 4096 floats on each side of 1/2 and below 1, and
    /// tiny arguments: within 2.1·10⁻⁷ (the worst, 2.04·10⁻⁷, is at
    /// 0.5178). A coefficient wrong in its fourth digit (1.4·10⁻⁶), or a
    /// branch at the wrong place, fails it.
    #[test]
    fn asin_is_within_its_bound() {
        let mut worst = (0.0f64, 0.0f32);
        let mut check = |x: f32| {
            let e = rel_err(x);
            if e > worst.0 {
                worst = (e, x);
            }
        };
        for i in 0..=(1u32 << 22) {
            check(i as f32 / (1u32 << 22) as f32);
        }
        for base in [0.5f32, 1.0] {
            let mut x = base;
            for _ in 0..4096 {
                x = f32::from_bits(x.to_bits() - 1);
                check(x);
            }
        }
        let mut x = 0.5f32;
        for _ in 0..4096 {
            x = f32::from_bits(x.to_bits() + 1);
            check(x);
        }
        for e in -40..-10 {
            check(2f32.powi(e));
            check(1.7 * 2f32.powi(e));
        }
        assert!(
            worst.0 <= 2.1e-7,
            "relative error {:e} at {}",
            worst.0,
            worst.1
        );
    }

    /// `asin4` is `asin` lane for lane, bit for bit: every 2^-20 step over
    /// [−1, 1] (so both branches, the switch at 1/2 and both signs), in
    /// every lane position, and the ends; NaN where `asin` gives NaN.
    #[test]
    fn asin4_is_asin_in_each_lane() {
        let check = |x: [f32; 4]| {
            let got = asin4(Vec4::from_array(x)).to_array();
            for (g, &x) in got.iter().zip(&x) {
                let want = asin(x);
                assert!(
                    g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan()),
                    "asin4 lane of {x}: {g} against {want}"
                );
            }
        };
        let n = 1i32 << 20;
        for i in (-n..=n).step_by(4) {
            let x = |j: i32| ((i + j).clamp(-n, n)) as f32 / n as f32;
            check([x(0), x(1), x(2), x(3)]);
            check([x(3), x(0), x(1), x(2)]);
        }
        check([0.5, f32::from_bits(0.5f32.to_bits() + 1), -1.0, -0.0]);
        check([1.0 + f32::EPSILON, f32::NAN, -1.5, 1e-30]);
    }

    #[test]
    fn asin_is_odd_and_nan_outside_its_domain() {
        for x in [1e-30f32, 0.1, 0.3, 0.5, 0.51, 0.9, 1.0] {
            assert_eq!(asin(-x), -asin(x));
        }
        assert_eq!(asin(-0.0).to_bits(), (-0.0f32).to_bits());
        assert!(asin(1.0 + f32::EPSILON).is_nan());
        assert!(asin(-1.5).is_nan());
        assert!(asin(f32::NAN).is_nan());
    }

    /// Error of `got` in ulps of `exact` (an f32 result's ulp).
    fn ulps(got: f32, exact: f64) -> f64 {
        if exact == 0.0 {
            return if got == 0.0 { 0.0 } else { f64::INFINITY };
        }
        let ulp = 2f64.powi(exact.abs().log2().floor().max(-149.0 + 23.0) as i32 - 23);
        (got as f64 - exact).abs() / ulp
    }

    /// `atan` on every 2^-20 step of [0, 4] (both sides of tan π/8 and of one)
    /// and on a geometric grid up to 10^30, and `atan2` on a grid of 1024
    /// directions per octant at several radii: within 1.9 ulps of `f64` (the
    /// worst: 1.83 for `atan` at 0.4204, 1.80 for `atan2`). A coefficient
    /// wrong in its fourth digit or a wrong octant fails it.
    #[test]
    fn atan_and_atan2_are_within_their_bounds() {
        let mut worst = (0.0f64, 0.0f32);
        for i in 0..=(4u32 << 20) {
            let x = i as f32 / (1u32 << 20) as f32;
            let e = ulps(atan(x), (x as f64).atan());
            if e > worst.0 {
                worst = (e, x);
            }
        }
        let mut x = 1e-30f32;
        while x < 1e30 {
            let e = ulps(atan(x), (x as f64).atan()).max(ulps(atan(-x), (-x as f64).atan()));
            if e > worst.0 {
                worst = (e, x);
            }
            x *= 1.001;
        }
        assert!(worst.0 <= 1.9, "atan: {} ulps at {}", worst.0, worst.1);
        let mut worst = (0.0f64, 0.0f32, 0.0f32);
        for k in 0..8 * 1024 {
            let phi = (k as f64 + 0.37) / (8.0 * 1024.0) * std::f64::consts::TAU;
            for r in [1e-30f64, 1e-3, 1.0, 7.5, 1e30] {
                let (y, x) = ((r * phi.sin()) as f32, (r * phi.cos()) as f32);
                let e = ulps(atan2(y, x), (y as f64).atan2(x as f64));
                if e > worst.0 {
                    worst = (e, y, x);
                }
            }
        }
        assert!(
            worst.0 <= 1.9,
            "atan2: {} ulps at ({}, {})",
            worst.0,
            worst.1,
            worst.2
        );
    }

    /// libm's special values: signed zeros, infinities, NaN.
    #[test]
    fn atan_and_atan2_special_values_are_libms() {
        let v = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            2.5,
            -1e-40,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for &y in &v {
            for &x in &v {
                let (got, want) = (atan2(y, x), y.atan2(x));
                assert!(
                    got.to_bits() == want.to_bits() || (ulps(got, want as f64) <= 1.0),
                    "atan2({y}, {x}) = {got}, libm {want}"
                );
            }
            assert_eq!(atan(y).to_bits(), y.atan().to_bits(), "atan({y})");
        }
        assert!(atan2(f32::NAN, 1.0).is_nan() && atan2(1.0, f32::NAN).is_nan());
        assert!(atan(f32::NAN).is_nan());
    }
}
