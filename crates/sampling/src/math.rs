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
}
