//! Directions towards a triangle distributed by the receiver's cosine, for
//! triangles too large for the bilinear warp of spherical-triangle sampling
//! to follow the cosine (a lamp filling most of the sky of the point under
//! it).
//!
//! Densities (solid angle, for a triangle wholly above the receiver's plane):
//! - [`projected_solid_angle`]: Φ = ∫_T cos θ dω = ½ Σ_i θ_i (n · γ_i)
//!   (Lambert's formula for a polygon, Arvo 1995 "Applications of irradiance
//!   tensors to the simulation of non-Lambertian phenomena", eq. 4), with θ_i
//!   the angle between vertex directions i and i+1 and γ_i the unit normal of
//!   the great circle through them.
//! - [`CosineSectors`]: cosine-weighted directions are uniform points of the
//!   unit disk (Malley), where the triangle is the region the orthographic
//!   projection of its spherical triangle covers, of area Φ. Each term of
//!   Lambert's sum is the signed area of the disk sector between the centre
//!   and one projected edge, and that area grows linearly with the edge's
//!   arc length t: the edge's points are ω(t) = a cos t + e sin t, and
//!   ½ n·(ω × ω′) = ½ n·γ. So a point uniform over the edges' positive
//!   sectors (area A⁺ ≥ Φ) is an edge chosen by area, t uniform on its arc
//!   and a radius √u: a continuous, stratification-keeping map of the unit
//!   square. Every meridian through the zenith meets a convex spherical
//!   polygon in one arc, whose far end is on a positive edge: the positive
//!   sectors cover the region once, and the negative ones (edges facing the
//!   zenith, when it is outside the triangle) hold what lies between the
//!   zenith and the triangle. With the zenith inside the triangle, A⁺ = Φ.
//! - [`sample_cosine_in_triangle`]: the first of at most `tries` such
//!   directions that passes through the triangle. A try succeeds with
//!   probability q = Φ/A⁺ (1 when the zenith is inside), so the returned
//!   direction has density
//!   p(ω) = (cos θ/A⁺) Σ_{k<tries} (1 − q)^k = cos θ · (1 − (1 − q)^tries) / Φ,
//!   and with probability (1 − q)^tries there is no sample (the caller
//!   counts it as zero). [`cosine_in_triangle_pdf`] is that density.

use glam::{Vec2, Vec3};

use crate::lanes::Vec3x4;
use crate::spherical_triangle::{angle_between, angle_between4, directions_in_lanes};

/// Projected solid angle Φ = ∫ cos θ dω of triangle `v` seen from `p` about
/// the unit normal `n` (module docs), for a triangle wholly on the side `n`
/// points to; in [0, π]. The winding does not matter.
///
/// ```
/// use glam::Vec3;
/// use lumis_sampling::projected_triangle::projected_solid_angle;
/// // Half of an infinite plane at height 1: Φ → π/2.
/// let v = [Vec3::new(-1e4, -1e4, 1.0), Vec3::new(1e4, -1e4, 1.0), Vec3::new(1e4, 1e4, 1.0)];
/// let phi = projected_solid_angle(v, Vec3::ZERO, Vec3::Z);
/// assert!((phi - std::f32::consts::FRAC_PI_2).abs() < 1e-3);
/// ```
#[inline]
#[must_use]
pub fn projected_solid_angle(v: [Vec3; 3], p: Vec3, n: Vec3) -> f32 {
    // The fourth lane is spare.
    let edges = triangle_lambert_edges(directions_in_lanes(v, p), n);
    let mut sum = 0.0f32;
    for &(theta, n_dot_gamma) in &edges[..3] {
        sum += theta * n_dot_gamma;
    }
    (0.5 * sum.abs()).min(std::f32::consts::PI)
}

/// One edge of Lambert's formula (module docs), between the unit vertex
/// directions `a` and `b`: its arc length θ and n·γ, γ the unit normal of
/// its great circle.
#[inline]
fn lambert_edge(a: Vec3, b: Vec3, n: Vec3) -> (f32, f32) {
    (angle_between(a, b), n.dot(a.cross(b).normalize_or_zero()))
}

/// [`lambert_edge`] of the four edges `a[i]` → `b[i]`, lane for lane the
/// same bits: each lane does the scalar form's operations in its order
/// (`angle_between`'s branch and `normalize_or_zero`'s fallback become
/// selects, `asin` is [`asin4`](crate::math::asin4); see
/// [`lanes`](crate::lanes)). A quad's four edges were four scalar chains
/// of two square roots, a division and an arcsine each, 7 % of the render
/// under a lamp larger than the scene.
#[inline]
fn lambert_edges4(a: [Vec3; 4], b: [Vec3; 4], n: Vec3) -> [(f32, f32); 4] {
    lambert_edges_lanes(Vec3x4::from_array(a), Vec3x4::from_array(b), n)
}

/// [`lambert_edges4`] of a triangle's edges `a → b`, `b → c`, `c → a`
/// from its unit vertex directions in lanes `(a, b, c, a)`
/// ([`directions_in_lanes`]); the fourth lane is spare. In lanes from the
/// start: directions made one by one were stored as 12-byte vectors and
/// read back into lanes, which the CPU does not forward from those stores.
#[inline]
fn triangle_lambert_edges(d: Vec3x4, n: Vec3) -> [(f32, f32); 4] {
    lambert_edges_lanes(d, d.next_in_triangle(), n)
}

/// [`lambert_edges4`] of edges already in lanes.
#[inline]
fn lambert_edges_lanes(a: Vec3x4, b: Vec3x4, n: Vec3) -> [(f32, f32); 4] {
    let theta = angle_between4(a, b).to_array();
    let n_dot_gamma = Vec3x4::splat(n)
        .dot(a.cross(b).normalize_or_zero())
        .to_array();
    std::array::from_fn(|i| (theta[i], n_dot_gamma[i]))
}

/// Whether every vertex of `v` is above the plane through `p` with normal
/// `n`, by at least `margin` × its distance: the condition under which
/// [`projected_solid_angle`] is the triangle's whole projected solid angle
/// (no clipping at the horizon).
#[inline]
#[must_use]
pub fn triangle_above_plane(v: [Vec3; 3], p: Vec3, n: Vec3, margin: f32) -> bool {
    points_above_plane(&v, p, n, margin)
}

/// [`triangle_above_plane`] of any polygon's vertices `v` (a quad lamp's
/// corners).
#[inline]
#[must_use]
pub fn points_above_plane(v: &[Vec3], p: Vec3, n: Vec3, margin: f32) -> bool {
    // Four points at a time in the lanes of a `Vec3x4` (a short chunk
    // repeats its last point): n·d > margin·|d| for d = x − p.
    v.chunks(4).all(|c| {
        let d = Vec3x4::from_array(std::array::from_fn(|i| c[i.min(c.len() - 1)] - p));
        Vec3x4::splat(n).dot(d).cmpgt(margin * d.length()).all()
    })
}

/// The part of the convex polygon `d` (vertices relative to the receiver)
/// on the side of the plane ⟂ `n` through the origin that `n` points to,
/// and its number of vertices (Sutherland–Hodgman: a vertex on or above
/// the plane is kept, each crossing edge adds its crossing, projected onto
/// the plane so that an edge between two crossings lies on the horizon's
/// great circle). A convex polygon of `N` vertices keeps at most `N + 1`.
#[inline]
fn clip_at_plane<const N: usize>(d: [Vec3; N], n: Vec3) -> ([Vec3; MAX_EDGES], usize) {
    debug_assert!(N < MAX_EDGES);
    let h = d.map(|x| n.dot(x));
    let mut poly = [Vec3::ZERO; MAX_EDGES];
    let mut k = 0;
    for i in 0..N {
        let j = (i + 1) % N;
        if h[i] >= 0.0 && k < MAX_EDGES {
            poly[k] = d[i];
            k += 1;
        }
        if (h[i] >= 0.0) != (h[j] >= 0.0) && k < MAX_EDGES {
            let t = h[i] / (h[i] - h[j]);
            let x = d[i] + (d[j] - d[i]) * t;
            poly[k] = x - n * n.dot(x);
            k += 1;
        }
    }
    (poly, k)
}

/// Where the ray `p + t·w` crosses triangle `v`: barycentrics `(b0, b1, b2)`
/// and `t > 0` (Möller–Trumbore), or `None`.
#[inline]
fn ray_triangle(v: [Vec3; 3], p: Vec3, w: Vec3) -> Option<(Vec3, f32)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let q = w.cross(e2);
    let det = e1.dot(q);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = p - v[0];
    let b1 = s.dot(q) * inv;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let r = s.cross(e1);
    let b2 = w.dot(r) * inv;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = e2.dot(r) * inv;
    if !(t > 0.0 && t.is_finite()) {
        return None;
    }
    Some((Vec3::new((1.0 - b1 - b2).max(0.0), b1, b2), t))
}

/// The most edges of a [`CosineSectors`] polygon: a quad clipped at the
/// receiver's horizon.
const MAX_EDGES: usize = 5;

/// The disk sectors of a triangle above a receiver's plane, or of the part
/// of it above the plane (module docs): per edge of the (clipped) spherical
/// polygon its start direction, its arc length and its sector's area if
/// positive (else 0); the polygon's Φ and A⁺, the positive sectors' total
/// area. The unit tangent along an edge's great circle is made by
/// [`CosineSectors::sample`] for the one edge a try picks: the light BVH
/// builds the sectors of both triangles of a quad lamp for their Φ, and
/// only one of them is sampled (tangents built for every edge were 6
/// normalisations per light sample under huge-lamp's lamp, of which at most
/// 2 were used).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CosineSectors {
    start: [Vec3; MAX_EDGES],
    arc: [f32; MAX_EDGES],
    area: [f32; MAX_EDGES],
    /// Number of edges, 3 to 5.
    edges: usize,
    /// Projected solid angle Φ of the triangle (the same as
    /// [`projected_solid_angle`]).
    pub phi: f32,
    /// Total area of the positive sectors, in [Φ, π]: a try hits the
    /// triangle with probability Φ/A⁺.
    pub a_plus: f32,
}

impl CosineSectors {
    /// The sectors of triangle `v` seen from `p` about the unit normal `n`,
    /// for a triangle wholly on the side `n` points to; `None` when Φ is 0
    /// or not finite.
    #[inline]
    #[must_use]
    pub fn new(v: [Vec3; 3], p: Vec3, n: Vec3) -> Option<CosineSectors> {
        // `of_polygon` of the three unit directions, bit for bit, in lanes
        // (see `triangle_lambert_edges`).
        let d = directions_in_lanes(v, p);
        let e = triangle_lambert_edges(d, n);
        let [a, b, c, _] = d.to_array();
        let none = (0.0, 0.0);
        Self::of_edges(
            [a, b, c, Vec3::ZERO, Vec3::ZERO],
            3,
            [e[0], e[1], e[2], none, none],
        )
    }

    /// The sectors of the convex planar quadrilateral `q` (vertices in
    /// order around it) seen from `p` about the unit normal `n`, for a quad
    /// wholly on the side `n` points to; `None` when Φ is 0 or not finite.
    /// A quad lamp sampled whole: its four sectors cover it once (module
    /// docs: a convex spherical polygon), so one 2D sample spreads over the
    /// whole quad, and with the zenith inside it A⁺ = Φ and the first try
    /// always hits, where its two triangles sampled apart each take a share
    /// of the strata and the one without the zenith misses some tries.
    ///
    /// ```
    /// use glam::Vec3;
    /// use lumis_sampling::projected_triangle::{projected_solid_angle, CosineSectors};
    /// let q = [Vec3::new(-2.0, -2.0, 1.0), Vec3::new(2.0, -2.0, 1.0),
    ///          Vec3::new(2.0, 2.0, 1.0), Vec3::new(-2.0, 2.0, 1.0)];
    /// let s = CosineSectors::new_quad(q, Vec3::ZERO, Vec3::Z).unwrap();
    /// let halves = projected_solid_angle([q[0], q[1], q[2]], Vec3::ZERO, Vec3::Z)
    ///     + projected_solid_angle([q[0], q[2], q[3]], Vec3::ZERO, Vec3::Z);
    /// assert!((s.phi - halves).abs() < 1e-5);
    /// assert_eq!(s.a_plus, s.phi); // the zenith is inside
    /// ```
    #[inline]
    #[must_use]
    pub fn new_quad(q: [Vec3; 4], p: Vec3, n: Vec3) -> Option<CosineSectors> {
        // `of_polygon` of the four unit directions, bit for bit, with the
        // directions made in lanes and the edges' ends as a lane rotation:
        // made one by one, the directions were stored as 12-byte vectors
        // and read back into lanes, which the CPU does not forward from
        // those stores (1.5 % of the huge lamp's profile).
        let a = (Vec3x4::from_array(q) - Vec3x4::splat(p)).normalize_or_zero();
        let edges4 = lambert_edges_lanes(a, a.next_lanes(), n);
        let d = a.to_array();
        let mut edges = [(0.0, 0.0); MAX_EDGES];
        edges[..4].copy_from_slice(&edges4);
        Self::of_edges([d[0], d[1], d[2], d[3], Vec3::ZERO], 4, edges)
    }

    /// [`CosineSectors::new_clipped`] of the convex planar quadrilateral `q`
    /// (vertices in order around it): the sectors of its part above the
    /// plane through `p` with unit normal `n`, at most five edges; `None`
    /// when nothing of Φ is left.
    #[inline]
    #[must_use]
    pub fn new_clipped_quad(q: [Vec3; 4], p: Vec3, n: Vec3) -> Option<CosineSectors> {
        let (poly, k) = clip_at_plane(q.map(|x| x - p), n);
        (k >= 3).then_some(())?;
        Self::of_polygon(poly.map(|x| x.normalize_or_zero()), k, n)
    }

    /// The sectors of the part of triangle `v` above the plane through `p`
    /// with unit normal `n` (the triangle clipped at the receiver's horizon:
    /// Sutherland–Hodgman, at most 4 vertices, those on the plane projected
    /// onto it, so that an edge between two lies on the horizon's great
    /// circle); `None` when nothing of Φ is left.
    #[inline]
    #[must_use]
    pub fn new_clipped(v: [Vec3; 3], p: Vec3, n: Vec3) -> Option<CosineSectors> {
        let (poly, k) = clip_at_plane(v.map(|x| x - p), n);
        (k >= 3).then_some(())?;
        Self::of_polygon(poly.map(|x| x.normalize_or_zero()), k, n)
    }

    /// The sectors of the convex spherical polygon `d[..k]` (unit vertex
    /// directions, none below the plane ⟂ n).
    #[inline]
    fn of_polygon(d: [Vec3; MAX_EDGES], k: usize, n: Vec3) -> Option<CosineSectors> {
        debug_assert!((3..=MAX_EDGES).contains(&k));
        // The first four edges in one `lambert_edges4` (a triangle's fourth
        // lane is spare), a clipped quad's fifth on its own.
        let next = |i: usize| d[(i + 1) % k];
        let four = lambert_edges4(
            [d[0], d[1], d[2], d[3 % k]],
            [next(0), next(1), next(2), next(3 % k)],
            n,
        );
        let mut edges = [(0.0, 0.0); MAX_EDGES];
        edges[..k.min(4)].copy_from_slice(&four[..k.min(4)]);
        if k == MAX_EDGES {
            edges[4] = lambert_edge(d[4], d[0], n);
        }
        Self::of_edges(d, k, edges)
    }

    /// The sectors of the polygon `d[..k]` from the Lambert terms (θ, n·γ)
    /// of its edges.
    #[inline]
    fn of_edges(
        d: [Vec3; MAX_EDGES],
        k: usize,
        edges: [(f32, f32); MAX_EDGES],
    ) -> Option<CosineSectors> {
        let mut s = CosineSectors {
            start: d,
            arc: [0.0; MAX_EDGES],
            area: [0.0; MAX_EDGES],
            edges: k,
            phi: 0.0,
            a_plus: 0.0,
        };
        let mut signed = [0.0f32; MAX_EDGES];
        for i in 0..k {
            let (theta, n_dot_gamma) = edges[i];
            s.arc[i] = theta;
            signed[i] = 0.5 * theta * n_dot_gamma;
        }
        let total: f32 = signed.iter().sum();
        let sign = if total >= 0.0 { 1.0 } else { -1.0 };
        for (area, &signed) in s.area.iter_mut().zip(&signed).take(k) {
            *area = (sign * signed).max(0.0);
        }
        s.phi = (sign * total).min(std::f32::consts::PI);
        s.a_plus = s.area.iter().sum::<f32>().max(s.phi);
        (s.phi > 0.0 && s.phi.is_finite() && s.a_plus.is_finite()).then_some(s)
    }

    /// A direction uniform over the positive sectors in the disk (density
    /// cos θ / A⁺ over them), for the unit normal `n` the sectors were made
    /// with: `u.x` picks the edge by area and the point along its arc, `u.y`
    /// the radius.
    #[inline]
    #[must_use]
    pub fn sample(&self, n: Vec3, u: Vec2) -> Vec3 {
        // The edge whose share of A⁺ holds u.x; the last positive one takes
        // what rounding leaves above the sum.
        let last = (0..self.edges)
            .rev()
            .find(|&i| self.area[i] > 0.0)
            .unwrap_or(0);
        let mut x = u.x * self.a_plus;
        let mut i = 0;
        while i < last && (self.area[i] == 0.0 || x >= self.area[i]) {
            x -= self.area[i];
            i += 1;
        }
        let f = (x / self.area[i]).clamp(0.0, 1.0);
        let (sin_t, cos_t) = (f * self.arc[i]).sin_cos();
        // The unit tangent of edge i's great circle at its start.
        let (a, b) = (self.start[i], self.start[(i + 1) % self.edges]);
        let tangent = (b - a * a.dot(b)).normalize_or_zero();
        let w = a * cos_t + tangent * sin_t;
        let q = (w - n * n.dot(w)) * u.y.sqrt();
        let z = (1.0 - q.length_squared()).max(0.0).sqrt();
        (q + n * z).normalize_or_zero()
    }
}

/// A cosine-distributed direction about `n` through triangle `v` from `p`
/// (module docs): the first of `tries` directions uniform over the
/// triangle's positive disk sectors (`sectors`, made with the same `v`, `p`
/// and `n`) that passes through the triangle, the first from `u` (so
/// stratified numbers stay stratified: with the zenith inside the triangle
/// the first always does), the others from `next`. Returns the direction,
/// the barycentrics of the point it reaches and the distance to it; `None`
/// when every try missed. Density: [`cosine_in_triangle_pdf`].
#[inline]
pub fn sample_cosine_in_triangle(
    v: [Vec3; 3],
    p: Vec3,
    n: Vec3,
    sectors: &CosineSectors,
    u: Vec2,
    tries: u32,
    mut next: impl FnMut() -> Vec2,
) -> Option<(Vec3, Vec3, f32)> {
    let mut u = u;
    for k in 0..tries {
        if k > 0 {
            u = next();
        }
        let w = sectors.sample(n, u);
        if let Some((bary, t)) = ray_triangle(v, p, w) {
            return Some((w, bary, t));
        }
    }
    None
}

/// [`sample_cosine_in_triangle`] for a convex quad made of the triangles
/// `halves` (sharing a diagonal), `sectors` those of the whole quad
/// ([`CosineSectors::new_quad`] with the same `p` and `n`): a try passes if
/// it crosses either half. Returns which half, the direction, the
/// barycentrics of the point in that half and the distance to it; `None`
/// when every try missed (a direction through the shared diagonal that f32
/// rounding lets through both halves counts as a miss: a set of measure
/// zero). Density: [`cosine_in_triangle_pdf`] with the quad's Φ and A⁺.
#[inline]
pub fn sample_cosine_in_quad(
    halves: [[Vec3; 3]; 2],
    p: Vec3,
    n: Vec3,
    sectors: &CosineSectors,
    u: Vec2,
    tries: u32,
    mut next: impl FnMut() -> Vec2,
) -> Option<(usize, Vec3, Vec3, f32)> {
    let mut u = u;
    for k in 0..tries {
        if k > 0 {
            u = next();
        }
        let w = sectors.sample(n, u);
        for (half, &v) in halves.iter().enumerate() {
            if let Some((bary, t)) = ray_triangle(v, p, w) {
                return Some((half, w, bary, t));
            }
        }
    }
    None
}

/// Solid-angle density of [`sample_cosine_in_triangle`] for a direction
/// through the triangle with cosine `cos_theta` to the normal, given the
/// triangle's projected solid angle Φ and its sectors' area A⁺
/// ([`CosineSectors`]): cos θ · (1 − (1 − Φ/A⁺)^tries) / Φ.
#[inline]
#[must_use]
pub fn cosine_in_triangle_pdf(cos_theta: f32, phi: f32, a_plus: f32, tries: u32) -> f32 {
    if !(cos_theta > 0.0 && phi > 0.0 && a_plus > 0.0) {
        return 0.0;
    }
    let miss = (1.0 - phi / a_plus).clamp(0.0, 1.0);
    cos_theta * (1.0 - miss.powi(tries as i32)) / phi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::warp::square_to_cosine_hemisphere;

    /// The sectors' claims: Φ equals Lambert's formula; a proposal hits the
    /// triangle with probability Φ/A⁺ (binomial z-test), always when the
    /// zenith is inside it (then A⁺ = Φ); and its hits are uniform over the
    /// projected triangle, i.e. cosine-distributed: the mean of ω over them
    /// is the vector irradiance over Φ (exact, Lambert/Arvo).
    #[test]
    fn cosine_sectors_sample_the_projected_triangle() {
        let mut rng = crate::rng::Pcg32::new(11, 5);
        let cases = [
            // Zenith inside.
            [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(2.0, -0.5, 0.7),
                Vec3::new(0.0, 1.5, 1.2),
            ],
            // Zenith outside, large.
            [
                Vec3::new(-8.0, 0.5, 0.6),
                Vec3::new(8.0, 0.5, 0.6),
                Vec3::new(8.0, 8.0, 0.6),
            ],
            // Zenith outside, small and low.
            [
                Vec3::new(2.0, 0.0, 0.5),
                Vec3::new(2.5, 0.5, 0.4),
                Vec3::new(2.2, -0.4, 0.9),
            ],
        ];
        // Triangles crossing the plane, for `new_clipped`: one and two
        // vertices below it, a huge lamp from a tilted receiver, a vertex on
        // it.
        let crossing = [
            [
                Vec3::new(-1.0, -1.0, -0.5),
                Vec3::new(2.0, -0.5, 0.7),
                Vec3::new(0.0, 1.5, 1.2),
            ],
            [
                Vec3::new(-1.0, -1.0, -0.5),
                Vec3::new(2.0, -0.5, -0.2),
                Vec3::new(0.0, 1.5, 1.2),
            ],
            [
                Vec3::new(-8.0, -8.0, 0.6),
                Vec3::new(8.0, -8.0, -0.6),
                Vec3::new(8.0, 8.0, 0.6),
            ],
            [
                Vec3::new(-1.0, 1.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 2.0),
            ],
        ];
        let all = cases
            .iter()
            .map(|&v| (v, false))
            .chain(crossing.iter().map(|&v| (v, true)));
        for (c, (v, clipped)) in all.enumerate() {
            let s = if clipped {
                CosineSectors::new_clipped(v, Vec3::ZERO, Vec3::Z)
            } else {
                CosineSectors::new(v, Vec3::ZERO, Vec3::Z)
            }
            .expect("sectors");
            if !clipped {
                let phi = projected_solid_angle(v, Vec3::ZERO, Vec3::Z);
                assert!(
                    (s.phi - phi).abs() < 1e-6 * phi.max(1.0),
                    "{c}: {} vs {phi}",
                    s.phi
                );
                assert_eq!(CosineSectors::new_clipped(v, Vec3::ZERO, Vec3::Z), Some(s));
            }
            let through = |w: Vec3| ray_triangle(v, Vec3::ZERO, w).is_some();
            let try_once = |u: Vec2| {
                let w = s.sample(Vec3::Z, u);
                assert!(w.z >= 0.0 && (w.length() - 1.0).abs() < 1e-4, "{w}");
                through(w).then_some(w)
            };
            assert_sectors_sample_their_polygon(c, &s, clipped, through, try_once, &mut rng);
        }
    }

    /// What every polygon's sectors `s` claim (case `c`; `through` tells the
    /// directions through the polygon, `clipped` at the plane z = 0 or
    /// not): clipped, Φ/π is the probability that a cosine direction hits
    /// it (binomial z-test); with the zenith inside, A⁺ = Φ, else a try can
    /// miss; a try (`try_once`, the direction if it hits) hits with
    /// probability Φ/A⁺, and its hits are uniform over the projected
    /// polygon, i.e. cosine-distributed: the mean of ω over them is the
    /// vector irradiance over Φ (Lambert/Arvo), against plain cosine
    /// sampling restricted to the polygon.
    fn assert_sectors_sample_their_polygon(
        c: usize,
        s: &CosineSectors,
        clipped: bool,
        through: impl Fn(Vec3) -> bool,
        mut try_once: impl FnMut(Vec2) -> Option<Vec3>,
        rng: &mut crate::rng::Pcg32,
    ) {
        let q = (s.phi / s.a_plus) as f64;
        if clipped {
            let n = 400_000;
            let hits = (0..n)
                .filter(|_| through(square_to_cosine_hemisphere(rng.next_2d())))
                .count();
            let f = hits as f64 / n as f64;
            let se = (f * (1.0 - f) / n as f64).sqrt().max(1e-6);
            let z = (f - s.phi as f64 / std::f64::consts::PI) / se;
            assert!(
                z.abs() < 5.0,
                "{c}: Φ/π = {}, MC {f}",
                s.phi / std::f32::consts::PI
            );
        }
        if through(Vec3::Z) {
            assert!((s.a_plus - s.phi).abs() < 1e-5, "{c}: {s:?}");
        } else {
            assert!(q < 0.999, "{c}: the zenith is outside, q = {q}");
        }
        let n = 200_000;
        let (mut hits, mut mean) = (0u32, Vec3::ZERO);
        for _ in 0..n {
            if let Some(w) = try_once(rng.next_2d()) {
                hits += 1;
                mean += w;
            }
        }
        let f = hits as f64 / n as f64;
        let se = (q * (1.0 - q) / n as f64).sqrt().max(1e-7);
        assert!(((f - q) / se).abs() < 5.0, "{c}: hit rate {f}, Φ/A⁺ = {q}");
        mean /= hits as f32;
        let (mut h2, mut mean2) = (0u32, Vec3::ZERO);
        for _ in 0..4 * n {
            let w = square_to_cosine_hemisphere(rng.next_2d());
            if through(w) {
                h2 += 1;
                mean2 += w;
            }
        }
        mean2 /= h2 as f32;
        assert!(
            (mean - mean2).length() < 0.01,
            "{c}: mean direction {mean} against cosine sampling's {mean2}"
        );
    }

    /// A quad's sectors: Φ is the sum of its halves' (Lambert); with the
    /// zenith inside, A⁺ = Φ; a try of `sample_cosine_in_quad` hits with
    /// probability Φ/A⁺ (binomial z-test) and its hits are cosine
    /// distributed over the quad (their mean direction against plain cosine
    /// sampling's), for a lamp over the receiver, one beside it, and a
    /// skewed (non-parallelogram) convex quad; and the same of quads
    /// crossing the receiver's plane, clipped at it (Φ/π against the hit
    /// rate of cosine directions).
    #[test]
    fn quad_sectors_sample_the_projected_quad() {
        let mut rng = crate::rng::Pcg32::new(17, 3);
        let quads = [
            [
                Vec3::new(-4.0, -4.0, 0.6),
                Vec3::new(4.0, -4.0, 0.6),
                Vec3::new(4.0, 4.0, 0.6),
                Vec3::new(-4.0, 4.0, 0.6),
            ],
            [
                Vec3::new(1.0, -1.0, 0.8),
                Vec3::new(5.0, -1.0, 0.8),
                Vec3::new(5.0, 2.0, 0.8),
                Vec3::new(1.0, 2.0, 0.8),
            ],
            [
                Vec3::new(-1.0, -0.5, 1.0),
                Vec3::new(2.0, -1.0, 0.6),
                Vec3::new(1.5, 1.5, 0.9),
                Vec3::new(-0.5, 1.0, 1.2),
            ],
        ];
        // Quads crossing the receiver's plane, for `new_clipped_quad`: one
        // corner below it (five edges after clipping), two below (four), and
        // a huge lamp from a tilted receiver.
        let crossing = [
            [
                Vec3::new(-1.0, -1.0, -0.4),
                Vec3::new(2.0, -1.0, 0.8),
                Vec3::new(2.0, 1.5, 1.0),
                Vec3::new(-1.0, 1.5, 0.9),
            ],
            [
                Vec3::new(-1.0, -1.0, -0.4),
                Vec3::new(2.0, -1.0, -0.2),
                Vec3::new(2.0, 1.5, 1.0),
                Vec3::new(-1.0, 1.5, 0.9),
            ],
            [
                Vec3::new(-8.0, -8.0, -0.8),
                Vec3::new(8.0, -8.0, 0.4),
                Vec3::new(8.0, 8.0, 1.6),
                Vec3::new(-8.0, 8.0, 0.4),
            ],
        ];
        let all = quads
            .iter()
            .map(|&q| (q, false))
            .chain(crossing.iter().map(|&q| (q, true)));
        for (c, (q, clipped)) in all.enumerate() {
            let halves = [[q[0], q[1], q[2]], [q[0], q[2], q[3]]];
            let through = |w: Vec3| {
                halves
                    .iter()
                    .any(|&h| ray_triangle(h, Vec3::ZERO, w).is_some())
            };
            let s = if clipped {
                CosineSectors::new_clipped_quad(q, Vec3::ZERO, Vec3::Z)
            } else {
                CosineSectors::new_quad(q, Vec3::ZERO, Vec3::Z)
            }
            .expect("sectors");
            if !clipped {
                let phi_halves: f32 = halves
                    .iter()
                    .map(|&h| projected_solid_angle(h, Vec3::ZERO, Vec3::Z))
                    .sum();
                assert!(
                    (s.phi - phi_halves).abs() < 1e-5,
                    "{c}: {} vs {phi_halves}",
                    s.phi
                );
                assert_eq!(
                    CosineSectors::new_clipped_quad(q, Vec3::ZERO, Vec3::Z),
                    Some(s)
                );
            }
            let try_once = |u: Vec2| {
                let (half, w, bary, t) = sample_cosine_in_quad(
                    halves,
                    Vec3::ZERO,
                    Vec3::Z,
                    &s,
                    u,
                    1,
                    || unreachable!(),
                )?;
                let v = halves[half];
                let x = v[0] * bary.x + v[1] * bary.y + v[2] * bary.z;
                assert!((x - w * t).length() < 1e-4 * t, "{c}: {x} vs {}", w * t);
                Some(w)
            };
            assert_sectors_sample_their_polygon(c, &s, clipped, through, try_once, &mut rng);
        }
    }

    /// `points_above_plane` in lanes agrees with its scalar definition for
    /// 1 to 9 points (short and several chunks), on random points around
    /// the plane, and for points on it (n·d = 0, never above at margin 0).
    #[test]
    fn points_above_plane_is_its_scalar_definition() {
        let scalar = |v: &[Vec3], p: Vec3, n: Vec3, margin: f32| {
            v.iter().all(|&x| {
                let d = x - p;
                n.dot(d) > margin * d.length()
            })
        };
        let mut rng = crate::rng::Pcg32::new(5, 2);
        let (mut above, mut below) = (0, 0);
        for k in 1..=9 {
            for _ in 0..5000 {
                let n = (rng.next_3d() - Vec3::splat(0.5)).normalize_or_zero();
                let p = rng.next_3d();
                let v: Vec<Vec3> = (0..k)
                    .map(|_| p + n * 0.6 + (rng.next_3d() - Vec3::splat(0.5)) * 1.6)
                    .collect();
                let margin = rng.next_f32() * 0.3;
                let want = scalar(&v, p, n, margin);
                assert_eq!(
                    points_above_plane(&v, p, n, margin),
                    want,
                    "{v:?} {p} {n} {margin}"
                );
                if want { above += 1 } else { below += 1 }
            }
        }
        assert!(above > 1000 && below > 1000, "{above} above, {below} below");
        let on = [Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        assert!(!points_above_plane(&on, Vec3::ZERO, Vec3::Z, 0.0));
        assert!(points_above_plane(&on, -Vec3::Z, Vec3::Z, 0.0));
    }

    /// `lambert_edges4` is `lambert_edge` lane for lane, bit for bit, on
    /// random unit directions (acute and obtuse pairs, both branches of the
    /// arcsine) and on the degenerate ones the polygons produce: equal,
    /// opposite and zero directions, where a × b has no direction.
    #[test]
    fn lambert_edges4_is_lambert_edge_in_each_lane() {
        let mut rng = crate::rng::Pcg32::new(11, 4);
        let mut unit = || (rng.next_3d() - Vec3::splat(0.5)).normalize_or_zero();
        let same = |x: (f32, f32), y: (f32, f32)| {
            x.0.to_bits() == y.0.to_bits() && x.1.to_bits() == y.1.to_bits()
        };
        let check = |a: [Vec3; 4], b: [Vec3; 4], n: Vec3| {
            let got = lambert_edges4(a, b, n);
            for i in 0..4 {
                let want = lambert_edge(a[i], b[i], n);
                assert!(
                    same(got[i], want),
                    "lane {i} of {a:?} -> {b:?}: {:?} against {want:?}",
                    got[i]
                );
            }
        };
        for _ in 0..20_000 {
            let a = [unit(), unit(), unit(), unit()];
            let b = [unit(), unit(), unit(), unit()];
            check(a, b, unit());
            // Nearly parallel and nearly opposite pairs.
            let near = |x: Vec3, e: Vec3| (x + e * 1e-3).normalize_or_zero();
            let c = [near(a[0], b[0]), -near(a[1], b[1]), a[2], -a[3]];
            check(a, c, unit());
        }
        let z = Vec3::ZERO;
        check([z, Vec3::X, z, Vec3::Y], [Vec3::X, z, z, Vec3::Y], Vec3::Z);
    }

    /// The lane forms `new` and `new_quad` give, bit for bit, what the
    /// polygon form gives from directions normalised one by one (the form
    /// they replaced), for triangles and quads from random receivers
    /// above them.
    #[test]
    fn lane_forms_are_the_polygon_form() {
        let mut rng = crate::rng::Pcg32::new(3, 9);
        let mut v3 = |s: f32| (rng.next_3d() - Vec3::splat(0.5)) * s;
        let dirs = |v: &[Vec3], p: Vec3| -> [Vec3; MAX_EDGES] {
            std::array::from_fn(|i| {
                v.get(i)
                    .map_or(Vec3::ZERO, |&x| (x - p).normalize_or_zero())
            })
        };
        let mut nonempty = 0;
        for _ in 0..4000 {
            let h = Vec3::new(0.0, 0.0, 0.3 + v3(1.0).x.abs());
            let q = [v3(8.0) + h, v3(8.0) + h, v3(8.0) + h, v3(8.0) + h];
            let p = v3(3.0) * Vec3::new(1.0, 1.0, 0.1);
            let n = Vec3::Z;
            let tri = [q[0], q[1], q[2]];
            let got = CosineSectors::new(tri, p, n);
            let d = dirs(&tri, p);
            let want = CosineSectors::of_polygon(d, 3, n);
            // Bits, not ==: a NaN or a signed zero would pass or fail ==.
            assert_eq!(format!("{got:?}"), format!("{want:?}"));
            nonempty += got.is_some() as u32;
            let edges = lambert_edges4([d[0], d[1], d[2], d[0]], [d[1], d[2], d[0], d[1]], n);
            let sum: f32 = edges[..3].iter().fold(0.0, |s, &(t, g)| s + t * g);
            let phi = (0.5 * sum.abs()).min(std::f32::consts::PI);
            assert_eq!(projected_solid_angle(tri, p, n).to_bits(), phi.to_bits());
            // A convex quad: the triangle and a point past its long side.
            let quad = [q[0], q[1], q[2], q[0] + q[2] - q[1]];
            let got = CosineSectors::new_quad(quad, p, n);
            let want = CosineSectors::of_polygon(dirs(&quad, p), 4, n);
            assert_eq!(format!("{got:?}"), format!("{want:?}"));
            nonempty += got.is_some() as u32;
        }
        assert!(nonempty > 6000, "{nonempty}");
    }

    /// Φ against a Monte Carlo estimate of ∫ cos over the triangle.
    #[test]
    fn projected_solid_angle_matches_quadrature() {
        let mut rng = crate::rng::Pcg32::new(5, 1);
        for v in [
            [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(2.0, -0.5, 0.7),
                Vec3::new(0.0, 1.5, 1.2),
            ],
            [
                Vec3::new(-8.0, -8.0, 0.6),
                Vec3::new(8.0, -8.0, 0.6),
                Vec3::new(8.0, 8.0, 0.6),
            ],
            [
                Vec3::new(0.1, 0.0, 3.0),
                Vec3::new(0.2, 0.0, 3.0),
                Vec3::new(0.1, 0.1, 3.0),
            ],
        ] {
            let phi = projected_solid_angle(v, Vec3::ZERO, Vec3::Z);
            let n = 400_000;
            let mut hits = 0u32;
            for _ in 0..n {
                let w = square_to_cosine_hemisphere(rng.next_2d());
                if ray_triangle(v, Vec3::ZERO, w).is_some() {
                    hits += 1;
                }
            }
            // P(hit) = Φ/π; binomial standard error.
            let f = hits as f64 / n as f64;
            let se = (f * (1.0 - f) / n as f64).sqrt().max(1e-6);
            let z = (f - phi as f64 / std::f64::consts::PI) / se;
            assert!(
                z.abs() < 5.0,
                "{v:?}: Φ/π = {}, MC {f}, z = {z}",
                phi / std::f32::consts::PI
            );
        }
    }
}
