//! Uniform sampling of the spherical triangle a planar triangle subtends from
//! a point (Arvo 1995, "Stratified sampling of spherical triangles"; pbrt-v4
//! §6.5.4 `SampleSphericalTriangle` / `InvertSphericalTriangleSample`), and
//! pbrt-v4's bilinear warp of the unit square (§A.4.4 `SampleBilinear`,
//! `BilinearPDF`, `InvertBilinearSample`), used to approximate the
//! receiver's cosine factor over the triangle.
//!
//! Densities:
//! - [`sample_spherical_triangle`]: uniform in solid angle, p(ω) = 1/Ω with
//!   Ω the solid angle of the triangle ([`spherical_triangle_area`]).
//! - [`sample_bilinear`]: on \[0,1\]², p(x, y) = 4·bilerp(w; x, y) / Σw.
//! - Composed (warp first, then the spherical map), p(ω) =
//!   bilinear_pdf(u) / Ω with u = [`invert_spherical_triangle_sample`]\(ω\):
//!   the spherical map has constant Jacobian Ω from the square.
//!
//! The spherical routines exist in f32 (here) and in f64 ([`in_f64`], for
//! receivers near the triangle's plane, where f32 loses the sliver the
//! triangle becomes); the bilinear warp is f32 only.
//!
//! ```
//! use glam::Vec3;
//! use lumis_sampling::spherical_triangle::angle_between;
//! assert!((angle_between(Vec3::X, Vec3::Y) - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
//! assert!((angle_between(Vec3::X, -Vec3::X) - std::f32::consts::PI).abs() < 1e-6);
//! ```

use glam::{Vec2, Vec3, Vec4, Vec4Swizzles};

use crate::lanes::Vec3x4;

/// Largest f32 below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// The spherical-triangle routines for one precision (`$f` with vectors
/// `$V2`, `$V3`): expanded here for f32 and in [`in_f64`] for f64.
///
/// `$refine(v, p, b, u_x, c′)` may polish Arvo's vertex c′ on arc a–c
/// (identity in f32, Newton's method in f64); `$asin` is the arcsine
/// (`crate::math::asin` in f32, within 2.1·10⁻⁷ and inlined, where libm's
/// call showed in profiles; `f64::asin` in f64); `$atan2` likewise
/// (`crate::math::atan2` in f32, libm's in f64); `$unit_dirs`,
/// `$dirs_checked` and `$dirs_angles` are `unit_directions`,
/// `directions_checked` and `directions_and_angles` or forms of them with
/// the same results (in f32 the lanes forms, `*_lanes`).
macro_rules! spherical_triangle_routines {
    (
        $f:ident,
        $V2:ident,
        $V3:ident,
        $refine:path,
        $asin:path,
        $atan2:path,
        $unit_dirs:path,
        $dirs_checked:path,
        $dirs_angles:path
    ) => {
        /// Angle between two unit vectors, accurate for nearly (anti)parallel ones
        /// (pbrt-v4 `AngleBetween`: 2·asin(|a − b|/2), or π − 2·asin(|a + b|/2)
        /// past a right angle), where acos(a·b) loses half its digits.
        #[inline(always)]
        pub fn angle_between(a: $V3, b: $V3) -> $f {
            if a.dot(b) < 0.0 {
                core::$f::consts::PI - 2.0 * $asin(((a + b).length() / 2.0).min(1.0))
            } else {
                2.0 * $asin(((b - a).length() / 2.0).min(1.0))
            }
        }

        /// `a·b − c·d` with one rounding less (Kahan's algorithm via FMA).
        #[inline]
        fn difference_of_products(a: $f, b: $f, c: $f, d: $f) -> $f {
            let cd = c * d;
            let err = (-c).mul_add(d, cd);
            let dop = a.mul_add(b, -cd);
            dop + err
        }

        /// `a·b + c·d` with one rounding less.
        #[inline]
        fn sum_of_products(a: $f, b: $f, c: $f, d: $f) -> $f {
            let cd = c * d;
            let err = c.mul_add(d, -cd);
            let sop = a.mul_add(b, cd);
            sop + err
        }

        /// The component of `v` orthogonal to unit `w`, normalised (zero if parallel).
        #[inline]
        fn gram_schmidt(v: $V3, w: $V3) -> $V3 {
            (v - v.dot(w) * w).normalize_or_zero()
        }

        /// Solid angle (sr) of the spherical triangle with unit vertices `a`, `b`,
        /// `c`: Ω = |2·atan2(a·(b×c), 1 + a·b + a·c + b·c)| (Van Oosterom & Strackee
        /// 1983), accurate down to tiny triangles.
        #[inline]
        pub fn spherical_triangle_area(a: $V3, b: $V3, c: $V3) -> $f {
            (2.0 * $atan2(a.dot(b.cross(c)), 1.0 + a.dot(b) + a.dot(c) + b.dot(c))).abs()
        }

        /// Solid angle (sr) that triangle `v` subtends from point `p`.
        #[inline]
        pub fn triangle_solid_angle(v: [$V3; 3], p: $V3) -> $f {
            let [a, b, c] = $unit_dirs(v, p);
            spherical_triangle_area(a, b, c)
        }

        /// The unit directions from `p` to the vertices of `v` (zero for a
        /// vertex at `p`). In f32 the routines use its lanes form, and this
        /// one is what the tests hold that to; likewise for
        /// `directions_checked` and `directions_and_angles`.
        #[inline(always)]
        #[allow(dead_code)]
        fn unit_directions(v: [$V3; 3], p: $V3) -> [$V3; 3] {
            v.map(|x| (x - p).normalize_or_zero())
        }

        /// The unit directions (a, b, c) from `p` to the vertices of `v` and
        /// the unit normals of the great circles a–b, b–c, c–a, or `None` when
        /// two directions are parallel (a degenerate spherical triangle).
        #[inline(always)]
        #[allow(dead_code)]
        fn directions_and_normals(v: [$V3; 3], p: $V3) -> Option<([$V3; 3], [$V3; 3])> {
            let [a, b, c] = unit_directions(v, p);
            let n = [a.cross(b), b.cross(c), c.cross(a)];
            if n.iter().any(|n| n.length_squared() == 0.0) {
                return None;
            }
            Some(([a, b, c], n.map(|n| n.normalize())))
        }

        /// The directions of [`directions_and_normals`], `None` where it
        /// gives `None`.
        #[inline(always)]
        #[allow(dead_code)]
        fn directions_checked(v: [$V3; 3], p: $V3) -> Option<[$V3; 3]> {
            directions_and_normals(v, p).map(|(d, _)| d)
        }

        /// The unit directions (a, b, c) of [`directions_and_normals`] and
        /// the spherical triangle's angles at a, b, c (between the great
        /// circles' planes), or `None` for a degenerate triangle.
        #[inline(always)]
        #[allow(dead_code)]
        fn directions_and_angles(v: [$V3; 3], p: $V3) -> Option<([$V3; 3], [$f; 3])> {
            let (d, [n_ab, n_bc, n_ca]) = directions_and_normals(v, p)?;
            Some((
                d,
                [
                    angle_between(n_ab, -n_ca),
                    angle_between(n_bc, -n_ab),
                    angle_between(n_ca, -n_bc),
                ],
            ))
        }

        /// Sample a direction uniformly over the solid angle triangle `v` subtends
        /// from `p` (Arvo 1995; pbrt-v4 `SampleSphericalTriangle`): `u.x` chooses the
        /// sub-triangle area A′ = u.x·Ω, `u.y` the point along the arc from vertex 1.
        ///
        /// Returns the barycentrics `(b0, b1, b2)` of the point the direction hits on
        /// the triangle, and 1/Ω with Ω from the vertex angles (α + β + γ − π; use
        /// [`triangle_solid_angle`] for a density that agrees with the inverse), or
        /// `None` for a degenerate triangle (collinear directions).
        pub fn sample_spherical_triangle(v: [$V3; 3], p: $V3, u: $V2) -> Option<($V3, $f)> {
            let ([a, b, c], [alpha, beta, gamma]) = $dirs_angles(v, p)?;
            // A′ + π, uniform between π and A + π (Arvo's Â, offset by π).
            let a_pi = alpha + beta + gamma;
            let ap_pi = core::$f::consts::PI + u.x * (a_pi - core::$f::consts::PI);
            let area = a_pi - core::$f::consts::PI;
            let inv_area = if area > 0.0 { 1.0 / area } else { 0.0 };
            // cos β′ of the vertex c′ on arc a–c that closes the sub-triangle (a, b, c′)
            // of area A′ (Arvo's s, t with φ = A′ + π − α).
            let (sin_alpha, cos_alpha) = alpha.sin_cos();
            let (sin_ap, cos_ap) = ap_pi.sin_cos();
            let sin_phi = sin_ap * cos_alpha - cos_ap * sin_alpha;
            let cos_phi = cos_ap * cos_alpha + sin_ap * sin_alpha;
            let k1 = cos_phi + cos_alpha;
            let k2 = sin_phi - sin_alpha * a.dot(b);
            let cos_bp = (k2 + difference_of_products(k2, cos_phi, k1, sin_phi) * cos_alpha)
                / (sum_of_products(k2, sin_phi, k1, cos_phi) * sin_alpha);
            // NaN (a triangle that fills nearly a hemisphere) becomes -1 here; the
            // caller avoids that range by its solid-angle threshold.
            let cos_bp = if cos_bp.is_nan() {
                -1.0
            } else {
                cos_bp.clamp(-1.0, 1.0)
            };
            let sin_bp = (1.0 - cos_bp * cos_bp).max(0.0).sqrt();
            let cp = cos_bp * a + sin_bp * gram_schmidt(c, a);
            let cp = $refine(v, p, b, u.x, cp);
            // A direction on the arc b–c′, uniform in 1 − cos θ from b.
            // 1 − cos θ = u.y (1 − c′·b), with 1 − x·y = |x − y|²/2 for unit vectors
            // (no cancellation for small triangles), and sin θ = √(x(2 − x)).
            let one_minus_cos = u.y * 0.5 * (cp - b).length_squared();
            let cos_theta = 1.0 - one_minus_cos;
            let sin_theta = (one_minus_cos * (2.0 - one_minus_cos)).max(0.0).sqrt();
            let w = cos_theta * b + sin_theta * gram_schmidt(cp, b);
            // Barycentrics of the ray p + t·w on the triangle (Möller–Trumbore).
            let e1 = v[1] - v[0];
            let e2 = v[2] - v[0];
            let s1 = w.cross(e2);
            let divisor = s1.dot(e1);
            if divisor == 0.0 || !divisor.is_finite() {
                return Some(($V3::splat(1.0 / 3.0), inv_area));
            }
            let inv = 1.0 / divisor;
            let s = p - v[0];
            let mut b1 = (s.dot(s1) * inv).clamp(0.0, 1.0);
            let mut b2 = (w.dot(s.cross(e1)) * inv).clamp(0.0, 1.0);
            if !(b1.is_finite() && b2.is_finite()) {
                return Some(($V3::splat(1.0 / 3.0), inv_area));
            }
            if b1 + b2 > 1.0 {
                let sum = b1 + b2;
                b1 /= sum;
                b2 /= sum;
            }
            Some(($V3::new((1.0 - b1 - b2).max(0.0), b1, b2), inv_area))
        }

        /// The sample `u` for which [`sample_spherical_triangle`] returns the
        /// direction `w` (unit, towards a point of triangle `v` from `p`); pbrt-v4
        /// `InvertSphericalTriangleSample`. Clamped to \[0,1\]²; (0.5, 0.5) for
        /// degenerate configurations.
        pub fn invert_spherical_triangle_sample(v: [$V3; 3], p: $V3, w: $V3) -> $V2 {
            let Some([a, b, c]) = $dirs_checked(v, p) else {
                return $V2::splat(0.5);
            };
            // c′: where the great circle through b and w meets arc a–c.
            let mut cp = b.cross(w).cross(c.cross(a)).normalize_or_zero();
            if cp.dot(a + c) < 0.0 {
                cp = -cp;
            }
            // u0 = A′/A, the sub-triangle (a, b, c′) over the whole, both by the
            // atan2 formula, which stays accurate for tiny triangles (pbrt-v4 uses
            // the vertex angles here and snaps u0 to 0 within 0.1° of a instead).
            let u0 = spherical_triangle_area(a, b, cp) / spherical_triangle_area(a, b, c);
            let u1 = (w - b).length_squared() / (cp - b).length_squared();
            let clamp01 = |x: $f| if x.is_nan() { 0.5 } else { x.clamp(0.0, 1.0) };
            $V2::new(clamp01(u0), clamp01(u1))
        }
    };
}

spherical_triangle_routines!(
    f32,
    Vec2,
    Vec3,
    keep_arc_vertex,
    crate::math::asin,
    crate::math::atan2,
    unit_directions_lanes,
    directions_checked_lanes,
    directions_and_angles_lanes
);

/// The unit directions from `p` to the vertices of `v` in lanes 0 to 2 (3
/// repeats 0), as `unit_directions` computes them.
#[inline(always)]
pub(crate) fn directions_in_lanes(v: [Vec3; 3], p: Vec3) -> Vec3x4 {
    Vec3x4::from_array([v[0] - p, v[1] - p, v[2] - p, v[0] - p]).normalize_or_zero()
}

/// The (unnormalised) great-circle normals a × b, b × c, c × a of the
/// directions `d` of [`directions_in_lanes`], lane 3 repeating lane 0;
/// `None` when one is zero, as `directions_and_normals` decides.
#[inline(always)]
fn great_circle_normals_in_lanes(d: Vec3x4) -> Option<Vec3x4> {
    let n = d.cross(d.next_in_triangle());
    (!n.length_squared().cmpeq(Vec4::ZERO).any()).then_some(n)
}

/// The first three lanes.
#[inline(always)]
fn first_three(v: Vec3x4) -> [Vec3; 3] {
    let [a, b, c, _] = v.to_array();
    [a, b, c]
}

/// `unit_directions` in f32, bit for bit, in lanes.
#[inline(always)]
fn unit_directions_lanes(v: [Vec3; 3], p: Vec3) -> [Vec3; 3] {
    first_three(directions_in_lanes(v, p))
}

/// `directions_checked` in f32, bit for bit, in lanes.
#[inline(always)]
fn directions_checked_lanes(v: [Vec3; 3], p: Vec3) -> Option<[Vec3; 3]> {
    let d = directions_in_lanes(v, p);
    great_circle_normals_in_lanes(d)?;
    Some(first_three(d))
}

/// `directions_and_angles` in f32, bit for bit, with the three directions,
/// the three great-circle normals and the three angles each in the lanes
/// of one [`Vec3x4`] (the fourth lane repeats the first).
#[inline(always)]
fn directions_and_angles_lanes(v: [Vec3; 3], p: Vec3) -> Option<([Vec3; 3], [f32; 3])> {
    let d = directions_in_lanes(v, p);
    let n = great_circle_normals_in_lanes(d)?.normalize();
    // The angle at a is between n_ab and −n_ca, at b between n_bc and
    // −n_ab, at c between n_ca and −n_bc: −n rotated to (n_ca, n_ab, n_bc).
    let previous = Vec3x4 {
        x: n.x.zxyz(),
        y: n.y.zxyz(),
        z: n.z.zxyz(),
    };
    let angles = angle_between4(n, -previous).to_array();
    Some((first_three(d), [angles[0], angles[1], angles[2]]))
}

/// [`angle_between`] of four pairs of unit vectors, lane for lane the same
/// bits (its branch at a right angle becomes a select).
#[inline]
#[must_use]
pub fn angle_between4(a: Vec3x4, b: Vec3x4) -> Vec4 {
    let obtuse = a.dot(b).cmplt(Vec4::ZERO);
    let half_chord =
        Vec4::select(obtuse, (a + b).length() / 2.0, (b - a).length() / 2.0).min(Vec4::ONE);
    let arcsine = crate::math::asin4(half_chord);
    Vec4::select(obtuse, std::f32::consts::PI - 2.0 * arcsine, 2.0 * arcsine)
}

/// The f32 construction keeps Arvo's c′ as it is (the baseline's numbers).
#[inline(always)]
fn keep_arc_vertex(_v: [Vec3; 3], _p: Vec3, _b: Vec3, _u_x: f32, cp: Vec3) -> Vec3 {
    cp
}

/// The same routines in f64 (glam's `DVec2`, `DVec3`), for receivers close
/// to the plane of the triangle. Seen from there the spherical triangle is a
/// sliver along a great circle: the great-circle normals `a×b`, `b×c`, `c×a`
/// are nearly parallel, two vertex angles are nearly 0 and one nearly π, and
/// their f32 rounding (about 1e-7 absolute) is a relative error of about
/// 1e-7/(h/d) in the construction (h the height above the plane, d the
/// distance), then amplified by Arvo's quotient by sin α. In f64, with Arvo's
/// c′ polished by Newton's method (`refine_arc_vertex`), the samples follow
/// their density down to 1e-7 of an edge from the plane (chi-square) and the
/// sample/inverse round trip holds to 1e-9 (lumis-sampling's tests
/// `spherical_triangle.rs`; in f32 the samples are rejected at 1e-5). The
/// inputs are f32 positions widened exactly, so both precisions see the
/// same triangle.
///
/// ```
/// use glam::{DVec2, DVec3};
/// use lumis_sampling::spherical_triangle::in_f64;
/// // A receiver 1e-5 above the plane z = 0 of a unit triangle beside it.
/// let v = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0), DVec3::new(1.5, 1.0, 0.0)];
/// let p = DVec3::new(0.0, 0.0, 1e-5);
/// let (b, inv_omega) = in_f64::sample_spherical_triangle(v, p, DVec2::new(0.3, 0.6)).unwrap();
/// assert!((b.x + b.y + b.z - 1.0).abs() < 1e-12);
/// let omega = in_f64::triangle_solid_angle(v, p);
/// assert!((inv_omega * omega - 1.0).abs() < 1e-6, "{}", inv_omega * omega);
/// ```
pub mod in_f64 {
    use glam::{DVec2, DVec3};

    spherical_triangle_routines!(
        f64,
        DVec2,
        DVec3,
        refine_arc_vertex,
        f64::asin,
        f64::atan2,
        unit_directions,
        directions_checked,
        directions_and_angles
    );

    /// Newton's method on Arvo's vertex c′ (unit, on arc a–c): the point
    /// q(t) = v0 + t·(v2 − v0) of the triangle's edge whose sub-triangle
    /// (v0, v1, q) subtends `u_x`·Ω, both solid angles by the atan2 formula
    /// the inverse uses. Arvo's closed form gives cos β′ as a quotient by
    /// sin α, and near the plane α → 0: at 1e-5 of an edge from the plane
    /// its c′ was off by 1.3e-5 in u.x even in f64, and at 1e-6 the samples
    /// no longer followed their density (chi-square). Started from it,
    /// Newton converges in one or two steps.
    ///
    /// Ω(t) grows monotonically from 0 to Ω; moving q along the edge adds
    /// the thin triangle (v1, q, q + dq), so with q̂ the unit direction of q
    /// from p and e = v2 − v0,
    /// dΩ/dt = |b·(q̂ × e)| / (|q − p|·(1 + b·q̂))
    /// (the atan2 formula of a triangle with two coincident vertices). Each
    /// step is kept inside the bracket of t known so far, bisecting when
    /// Newton would leave it.
    fn refine_arc_vertex(v: [DVec3; 3], p: DVec3, b: DVec3, u_x: f64, cp: DVec3) -> DVec3 {
        let o = v[0] - p;
        let e = v[2] - v[0];
        let a = o.normalize_or_zero();
        let target = u_x * spherical_triangle_area(a, b, (v[2] - p).normalize_or_zero());
        // Arvo's c′ as an edge parameter: the t with (o + t·e) ∥ c′.
        let m = e.cross(cp);
        let m2 = m.length_squared();
        let mut t = if m2 > 0.0 {
            (-o.cross(cp).dot(m) / m2).clamp(0.0, 1.0)
        } else {
            u_x
        };
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..8 {
            let q = o + t * e;
            let dist = q.length();
            let q_hat = q / dist;
            let f = spherical_triangle_area(a, b, q_hat) - target;
            if f == 0.0 {
                break;
            }
            if f < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let slope = b.dot(q_hat.cross(e)).abs() / (dist * (1.0 + b.dot(q_hat)));
            let mut next = t - f / slope;
            if !(next >= lo && next <= hi) {
                next = 0.5 * (lo + hi);
            }
            let step = (next - t).abs();
            t = next;
            if step <= 1e-15 {
                break;
            }
        }
        let q = (o + t * e).normalize_or_zero();
        if q == DVec3::ZERO { cp } else { q }
    }
}

/// Sample x ∈ [0,1) with density ∝ (1 − x)·a + x·b (a, b ≥ 0, not both 0):
/// p(x) = 2·lerp(x, a, b)/(a + b) (pbrt-v4 `SampleLinear`).
#[inline]
pub fn sample_linear(u: f32, a: f32, b: f32) -> f32 {
    if u == 0.0 && a == 0.0 {
        return 0.0;
    }
    let x = u * (a + b) / (a + ((1.0 - u) * a * a + u * b * b).sqrt());
    x.min(ONE_MINUS_EPSILON)
}

/// Density of [`sample_linear`]: 2·lerp(x, a, b)/(a + b) on \[0,1\], 0 outside.
#[inline]
pub fn linear_pdf(x: f32, a: f32, b: f32) -> f32 {
    if !(0.0..=1.0).contains(&x) {
        return 0.0;
    }
    2.0 * ((1.0 - x) * a + x * b) / (a + b)
}

/// Inverse of [`sample_linear`]: the CDF x·(a·(2 − x) + b·x)/(a + b).
#[inline]
pub fn invert_linear_sample(x: f32, a: f32, b: f32) -> f32 {
    x * (a * (2.0 - x) + b * x) / (a + b)
}

/// Sample [0,1)² with density ∝ the bilinear interpolation of the corner
/// weights `w = [w(0,0), w(1,0), w(0,1), w(1,1)]` (pbrt-v4 `SampleBilinear`):
/// y from its marginal, then x from its conditional, both linear.
#[inline]
pub fn sample_bilinear(u: Vec2, w: [f32; 4]) -> Vec2 {
    let y = sample_linear(u.y, w[0] + w[1], w[2] + w[3]);
    let x = sample_linear(
        u.x,
        (1.0 - y) * w[0] + y * w[2],
        (1.0 - y) * w[1] + y * w[3],
    );
    Vec2::new(x, y)
}

/// Density of [`sample_bilinear`]: 4·bilerp(w; p)/Σw on \[0,1\]², 0 outside
/// (1 for all-zero weights: then the warp is the identity).
#[inline]
pub fn bilinear_pdf(p: Vec2, w: [f32; 4]) -> f32 {
    if !(0.0..=1.0).contains(&p.x) || !(0.0..=1.0).contains(&p.y) {
        return 0.0;
    }
    let sum = w[0] + w[1] + w[2] + w[3];
    if sum == 0.0 {
        return 1.0;
    }
    4.0 * ((1.0 - p.x) * (1.0 - p.y) * w[0]
        + p.x * (1.0 - p.y) * w[1]
        + (1.0 - p.x) * p.y * w[2]
        + p.x * p.y * w[3])
        / sum
}

/// Inverse of [`sample_bilinear`].
#[inline]
pub fn invert_bilinear_sample(p: Vec2, w: [f32; 4]) -> Vec2 {
    Vec2::new(
        invert_linear_sample(
            p.x,
            (1.0 - p.y) * w[0] + p.y * w[2],
            (1.0 - p.y) * w[1] + p.y * w[3],
        ),
        invert_linear_sample(p.y, w[0] + w[1], w[2] + w[3]),
    )
}

/// Corner weights of the cosine warp for triangle `v` seen from `p` with
/// (unit) normal `n`: |n·ω_i| at the square's corners — (0,0) and (1,0) map
/// to vertex 1, (0,1) to vertex 0, (1,1) to vertex 2 — floored at 0.01 so
/// that no direction of the triangle gets zero density (pbrt-v4).
#[inline]
pub fn cosine_warp_weights(v: [Vec3; 3], p: Vec3, n: Vec3) -> [f32; 4] {
    let c = |q: Vec3| n.dot((q - p).normalize_or_zero()).abs().max(0.01);
    let w1 = c(v[1]);
    [w1, w1, c(v[0]), c(v[2])]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes forms of `directions_and_angles`, `directions_checked` and
    /// `unit_directions` give their bits: on random
    /// triangles seen from random points (large and tiny, acute and obtuse
    /// angles), on slivers seen from near their plane, and on degenerate
    /// ones (two vertices in one direction), where both give `None`.
    #[test]
    fn direction_lanes_are_the_scalar_forms() {
        let mut rng = crate::rng::Pcg32::new(21, 3);
        let mut v3 = |s: f32| (rng.next_3d() - Vec3::splat(0.5)) * s;
        let bits = |x: Option<([Vec3; 3], [f32; 3])>| {
            x.map(|(d, a)| {
                (
                    d.map(|d| d.to_array().map(f32::to_bits)),
                    a.map(f32::to_bits),
                )
            })
        };
        let (mut some, mut none) = (0, 0);
        for i in 0..20_000 {
            let s = [1.0, 10.0, 1e-3][i % 3];
            let v = [v3(s), v3(s), v3(s)];
            let p = match i % 4 {
                0 => v3(4.0),
                // Near the triangle's plane.
                1 => (v[0] + v[1] + v[2]) / 3.0 + (v[1] - v[0]).cross(v[2] - v[0]) * 1e-4,
                // In line with two vertices.
                2 => v[0] + (v[0] - v[1]) * 2.0,
                _ => v3(0.1),
            };
            let want = directions_and_angles(v, p);
            assert_eq!(
                bits(directions_and_angles_lanes(v, p)),
                bits(want),
                "{v:?} from {p}"
            );
            let dirs = |d: Option<[Vec3; 3]>| d.map(|d| d.map(|d| d.to_array().map(f32::to_bits)));
            assert_eq!(
                dirs(directions_checked_lanes(v, p)),
                dirs(directions_checked(v, p))
            );
            assert_eq!(
                dirs(Some(unit_directions_lanes(v, p))),
                dirs(Some(unit_directions(v, p)))
            );
            if want.is_some() { some += 1 } else { none += 1 }
        }
        assert!(
            some > 10_000 && none > 100,
            "{some} triangles, {none} degenerate"
        );
    }
}
