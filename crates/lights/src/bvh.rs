//! Light BVH (Conty Estevez & Kulla 2018, "Importance sampling of many lights
//! with adaptive tree splitting"; pbrt-v4 §12.6.3 `BVHLightSampler`,
//! `LightBounds`): a binary tree over the lights' [`LightBounds`] (position
//! box, normal cone, emission spread, power), descended stochastically from
//! the root with probabilities proportional to each child's
//! [`LightBounds::importance`] for the shading point.
//!
//! # Density
//! The probability of a light is the product of the branch probabilities on
//! its root-to-leaf path (a four-way decision, below, is one branch over
//! two levels). Every light stores that path as a bit trail (bit k
//! = 1: right child at depth k), so [`LightBvh::pmf`] recomputes it for any
//! light and point (for MIS) in O(depth), with exactly the arithmetic of
//! [`LightBvh::sample`].
//!
//! # Random numbers (exact selection, PLAN "Exact light selection")
//! The first branch is decided by `u.x` directly. Rescaling the leftover
//! fraction for the following branches would lose one bit per level, so
//! every further branch takes a fresh 24-bit uniform from a SplitMix64
//! stream seeded by the bits of both `u.x` and `u.y`: each branch is then
//! taken with its reported probability to f32 rounding at any depth.
//!
//! # Far subtrees (truncated descent)
//! Where a subtree's bounding sphere looks small from the receiver ((r/d)² <
//! [`TRUNCATE_ANGULAR_SIZE`]), its children's importances differ by little
//! more than their power: the descent stops there and picks one of the
//! subtree's lights in proportion to its power Φ, by a binary search in
//! prefix sums of Φ over the leaves (in f64, with a 53-bit uniform from the
//! stream, so even a subtree of 2^20 lights is chosen from exactly;
//! `sample_reusing` takes the point's coordinate instead, and rescales it).
//! It does so only below the first decision where the path's probability or
//! the decision's smaller side is under [`TRUNCATE_BELOW_PROBABILITY`]
//! (1/16), which until session 7 was where `sample_reusing` stopped reusing
//! (truncating the reused decisions, then drawn from the stream, raised
//! Veach's relMSE by 58 %): all three descents track the same condition,
//! which depends only on the path's probabilities. The
//! probability of a light is then the product of the branch probabilities
//! down to that subtree times Φ_light/Φ_subtree; `pmf` stops at the same
//! subtree by the same test. A small emissive sphere of hundreds of
//! triangles took a dozen levels of two importances each: at (r/d)² < 0.0025
//! (r/d < 0.05) this cuts the path loop's instructions by 21 % on Veach's
//! scene and on many-lights, for 8 % more relMSE at equal samples (inside a
//! sphere the normal cones still tell lit faces from edge-on ones; power
//! does not). At 0.01: −24 %, +9 % and +12 %.
//!
//! # Quad halves
//! Most area lights are quads: two triangles in one plane with one radiance,
//! sibling leaves of the tree. Where both halves' bounding spheres look small
//! from the receiver ((r/d)² < [`TWIN_POWER_ANGULAR_SIZE`], r/d < ½), the
//! choice between them is by power: their orientations are the same, so
//! their importances differ only by their distances and the receiver-side
//! cosines, by little. The two bounds' importances, and the refinement by
//! the triangles' projected solid angles ([`LightBvh::child_importances`]),
//! were 13–16 % of an MIS render's instructions on the small-light Cornell
//! box and the default scene, whose only light is such a quad. Measured
//! (128², 64 spp, depth 8, seeds 41–43; instructions by callgrind at 48²,
//! 16 spp): the path loop's instructions −11 % (small light) and −16 %
//! (default scene), the relMSE at equal samples unchanged to 0.1 % on those
//! two, under the huge lamp, on the large light, on the glass box and on
//! the 300 lights (instructions +0.2–0.4 % under the huge lamp and on the
//! 300 lights: the test's cost). Other thresholds: at (r/d)² < 1 the large
//! light's relMSE rose 7 %; at 0.04 the default scene gained less time
//! (one-thread medians ×0.94 against ×0.92 at 0.25).
//! The rule is a function of the receiver and the node, so `pmf` takes the
//! same branch as the descent, and every half keeps a positive probability.
//!
//! # Whole quads
//! Where a quad lamp fills the receiver's sky, its two halves are not
//! chosen between at all: [`LightBvh::sample_reusing_whole`] stops at the
//! node above them and the light sampler draws one cosine-distributed
//! direction through the whole quad
//! (`lumis_sampling::projected_triangle::CosineSectors::new_quad`, or
//! `new_clipped_quad` for its part above the receiver's horizon), whose
//! density is the node's probability times cos θ (1 − (1 − Φ/A⁺)^k)/Φ with
//! the quad's Φ and A⁺; [`LightBvh::pmf_whole`] stops at the same node by
//! the same test ([`LightBvh::whole_quad`]: the rules by which one triangle
//! is cosine-sampled, applied to the quad) for the density of a hit.
//!
//! Choosing a half first (in proportion to its Φ) and cosine-sampling it
//! gives each direction nearly the same density, but splits the point's 2D
//! strata between the halves, and the half without the receiver's zenith
//! misses some of its tries, which then take unstratified numbers; with the
//! quad whole and the zenith inside it every first try hits (A⁺ = Φ). Where
//! the quad crosses the receiver's plane, a half too small to be
//! cosine-sampled on its own was sampled as a spherical triangle, below the
//! horizon too, where its samples carry nothing. And one set of four or
//! five sectors costs less than two triangles' five edges, their
//! importances and their decision.
//!
//! Measured (session 16 of wave 3): relMSE at 128², 64 spp, depth 8, seeds
//! 21–36, huge-lamp 9.42e-5 → 8.29e-5 (sobol, −12 %) and 4.52e-4 → 4.24e-4
//! (independent, −6 %), large-light 1.92e-4 → 1.83e-4 (−5 %) and 6.48e-4 →
//! 6.37e-4 (−2 %); time at 256², 64 spp, 2 threads: see the note of that
//! session (huge-lamp ×0.86, large-light ×0.87; the quad test costs the
//! small-light box and the default scene, whose quads are small, about
//! 1.5 %).
//!
//! # Four-way decisions
//! Where both children of a node are interior and neither has two leaves
//! below it ([`Node::four`], from the tree's shape alone), the descent
//! skips the children and decides among the node's four grandchildren at
//! once, grandchild k with probability I_k / (I_0 + I_1 + I_2 + I_3), I
//! its bounds' importance: one 4-wide evaluation
//! ([`PairQuery::importances_with`], over the two children's pairs) for two
//! levels, where the two-way decisions spent one per level with half its
//! lanes repeating the other half. A decision just above two leaves stays
//! two-way: it is where quad halves, triangles refined by their projected
//! solid angles and whole quads are decided. `pmf_whole` reads two bits of
//! the trail there. The descent may truncate below a four-way decision
//! where the two two-way decisions it stands for would have let it
//! (`FourWay::opens_truncation`, down the chosen child), so truncation
//! happens as deep as before; the reuse of the point's coordinate takes
//! the smallest positive of the four probabilities as the decision's
//! smaller side.
//!
//! The grandchildren's bounds are tighter than their parent's union, so
//! the decision is also closer to each light's share. Measured (session
//! 17 of wave 3; 128², 64 spp, depth 8): relMSE on many-lights 2.75e-2 →
//! 2.43e-2 (sobol, −11.5 %, seeds 21–28) and 3.38e-2 → 3.00e-2
//! (independent, −11.2 %), on veach-mis 3.73e-3 → 3.66e-3 (sobol, −1.9 %,
//! seeds 21–36) and 9.77e-3 → 9.65e-3 (independent); the render's
//! instructions (callgrind, 48², 16 spp, loading excluded) −11 % and −9 %.
//! Scenes whose lights are single quads have no four-way node and render
//! bit for bit as before.
//!
//! # Two-sided emitters
//! Triangles emit on both sides, so their normal cone is a cone of lines:
//! when bounds are merged the axis of a two-sided operand may be flipped to
//! the side that gives the smaller cone, and importance uses |cos θ_w|.

use crate::memo::LightMemo;
use glam::{BVec4A, Quat, Vec2, Vec3, Vec4};
use lumis_sampling::projected_triangle::{
    CosineSectors, points_above_plane, projected_solid_angle, triangle_above_plane,
};
use lumis_sampling::spherical_triangle::{angle_between, triangle_solid_angle};
use std::f32::consts::PI;

/// Bounds of the light a subtree emits (pbrt-v4 `LightBounds`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBounds {
    /// Position box, minimum corner.
    pub lo: Vec3,
    /// Position box, maximum corner.
    pub hi: Vec3,
    /// Unit axis of the normal cone.
    pub w: Vec3,
    /// Total power Φ (W), as f32.
    pub phi: f32,
    /// cos of the normal cone's half-angle θ_o (−1: every direction).
    pub cos_theta_o: f32,
    /// cos of the emission spread θ_e beyond the normal (0 for area lights).
    pub cos_theta_e: f32,
    /// Emits on both sides of its normal(s).
    pub two_sided: bool,
}

#[inline]
fn safe_acos(x: f32) -> f32 {
    x.clamp(-1.0, 1.0).acos()
}

#[inline]
fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// cos(max(0, θ_a − θ_b)) from sines and cosines (pbrt-v4 `cosSubClamped`).
#[inline]
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// sin(max(0, θ_a − θ_b)) (pbrt-v4 `sinSubClamped`).
#[inline]
fn sin_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

impl LightBounds {
    /// A two-sided emitting triangle of power `phi` with unit normal `n`.
    pub fn triangle(v: [Vec3; 3], n: Vec3, phi: f32) -> LightBounds {
        LightBounds {
            lo: v[0].min(v[1]).min(v[2]),
            hi: v[0].max(v[1]).max(v[2]),
            w: if n.is_finite() && n != Vec3::ZERO {
                n
            } else {
                Vec3::Z
            },
            phi,
            cos_theta_o: if n.is_finite() && n != Vec3::ZERO {
                1.0
            } else {
                -1.0
            },
            cos_theta_e: 0.0, // cos(π/2): Lambertian
            two_sided: true,
        }
    }

    /// An isotropic point light of power `phi` at `p`.
    pub fn point(p: Vec3, phi: f32) -> LightBounds {
        LightBounds {
            lo: p,
            hi: p,
            w: Vec3::Z,
            phi,
            cos_theta_o: -1.0,
            cos_theta_e: 0.0,
            two_sided: false,
        }
    }

    /// A spot light at `p` along unit `dir`, full intensity inside the cone
    /// of cosine `cos_inner`, none outside `cos_outer` (pbrt-v4 `SpotLight::Bounds`).
    /// The spread θ_e = θ_outer − θ_inner is kept at least 1e-3 rad: a
    /// hard-edged spot (inner = outer) would otherwise get θ_e = 0, and
    /// `importance` (0 where cos θ′ ≤ cos θ_e) would be 0 inside its cone too.
    pub fn spot(p: Vec3, dir: Vec3, phi: f32, cos_inner: f32, cos_outer: f32) -> LightBounds {
        LightBounds {
            lo: p,
            hi: p,
            w: dir,
            phi,
            cos_theta_o: cos_inner,
            cos_theta_e: (safe_acos(cos_outer) - safe_acos(cos_inner))
                .max(1e-3)
                .cos(),
            two_sided: false,
        }
    }

    /// Centroid of the position box.
    #[inline]
    pub fn centroid(&self) -> Vec3 {
        0.5 * (self.lo + self.hi)
    }

    /// The smallest bounds (in pbrt-v4's cone-union sense) containing both.
    pub fn union(&self, other: &LightBounds) -> LightBounds {
        if self.phi <= 0.0 {
            return *other;
        }
        if other.phi <= 0.0 {
            return *self;
        }
        let (mut wa, mut wb) = (self.w, other.w);
        if wa.dot(wb) < 0.0 {
            // A two-sided operand's cone is a cone of lines: take the closer axis.
            if other.two_sided {
                wb = -wb;
            } else if self.two_sided {
                wa = -wa;
            }
        }
        let (w, cos_theta_o) = cone_union(wa, self.cos_theta_o, wb, other.cos_theta_o);
        LightBounds {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
            w,
            phi: self.phi + other.phi,
            cos_theta_o,
            cos_theta_e: self.cos_theta_e.min(other.cos_theta_e),
            two_sided: self.two_sided || other.two_sided,
        }
    }

    /// Importance of these bounds for a receiver at `p` with unit normal `n`
    /// (`Vec3::ZERO`: no surface): Φ · cos θ′ / d² · cos θ′_i, where θ′
    /// bounds the angle between emission and the direction to `p` and θ′_i
    /// the receiver's incidence angle over the box (pbrt-v4
    /// `LightBounds::Importance`). Conservative: positive wherever a light in
    /// the bounds can illuminate `p`.
    #[inline]
    pub fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        let pc = self.centroid();
        let diag = self.hi - self.lo;
        // Clamped squared distance: at least the squared radius of the box's
        // bounding sphere. (pbrt-v4 clamps by half the diagonal's *length*,
        // which is not scale-invariant: in a scene 1e-3 across it hides the
        // distance and NEE's variance on many-lights grew by 19 %.)
        let d2 = p.distance_squared(pc).max(0.25 * diag.length_squared());
        let wi = (p - pc).normalize_or_zero();
        let mut cos_w = self.w.dot(wi);
        if self.two_sided {
            cos_w = cos_w.abs();
        }
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        // Bounding angle θ_b of the box seen from p (its bounding sphere).
        let r2 = 0.25 * diag.length_squared();
        let dc2 = p.distance_squared(pc);
        let cos_b = if dc2 <= r2 || wi == Vec3::ZERO {
            -1.0
        } else {
            safe_sqrt(1.0 - r2 / dc2)
        };
        let sin_b = safe_sqrt(1.0 - cos_b * cos_b);
        // cos θ′ = cos(max(0, θ_w − θ_o − θ_b)).
        let sin_o = safe_sqrt(1.0 - self.cos_theta_o * self.cos_theta_o);
        let cos_x = cos_sub_clamped(sin_w, cos_w, sin_o, self.cos_theta_o);
        let sin_x = sin_sub_clamped(sin_w, cos_w, sin_o, self.cos_theta_o);
        let cos_p = cos_sub_clamped(sin_x, cos_x, sin_b, cos_b);
        if cos_p <= self.cos_theta_e {
            return 0.0;
        }
        let mut importance = self.phi * cos_p / d2;
        if n != Vec3::ZERO {
            let cos_i = wi.dot(n).abs();
            let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
            importance *= cos_sub_clamped(sin_i, cos_i, sin_b, cos_b);
        }
        if importance.is_finite() {
            importance.max(0.0)
        } else {
            0.0
        }
    }

    /// pbrt-v4's orientation measure M_Ω of the cone (θ_o, θ_e), used in the
    /// surface-area-orientation build cost.
    fn m_omega(&self) -> f32 {
        let theta_o = safe_acos(self.cos_theta_o);
        let theta_e = safe_acos(self.cos_theta_e);
        let theta_w = (theta_o + theta_e).min(PI);
        let sin_o = safe_sqrt(1.0 - self.cos_theta_o * self.cos_theta_o);
        2.0 * PI * (1.0 - self.cos_theta_o)
            + PI / 2.0
                * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o
                    + self.cos_theta_o)
    }

    fn surface_area(&self) -> f32 {
        let d = (self.hi - self.lo).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
}

/// [`LightBounds`] in the form the descent reads it, with what does not
/// depend on the receiver precomputed: the centroid, the squared radius of
/// the bounding sphere (also the floor of the squared distance) and the
/// cone's sine.
/// [`QueryBounds::importance`] is [`LightBounds::importance`] with two square
/// roots and two divisions fewer (the descent evaluates it twice per level,
/// for sampling and again for the MIS pmf of an emitter hit: a third of a
/// render's time on veach-mis before this).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QueryBounds {
    centroid: Vec3,
    w: Vec3,
    phi: f32,
    /// Squared radius of the box's bounding sphere, |diag|²/4.
    r2: f32,
    /// Floor under the squared distance, |diag|²/4 (see `LightBounds::importance`).
    d2_min: f32,
    cos_theta_o: f32,
    sin_theta_o: f32,
    cos_theta_e: f32,
    two_sided: bool,
}

impl QueryBounds {
    /// The query form of `b`.
    pub fn new(b: &LightBounds) -> QueryBounds {
        let diag = b.hi - b.lo;
        QueryBounds {
            centroid: b.centroid(),
            w: b.w,
            phi: b.phi,
            r2: 0.25 * diag.length_squared(),
            d2_min: 0.25 * diag.length_squared(),
            cos_theta_o: b.cos_theta_o,
            sin_theta_o: safe_sqrt(1.0 - b.cos_theta_o * b.cos_theta_o),
            cos_theta_e: b.cos_theta_e,
            two_sided: b.two_sided,
        }
    }

    /// [`LightBounds::importance`] of the bounds at the receiver (`p`, unit
    /// normal `n` or ZERO), to rounding: Φ cos θ′ / d² · cos θ′_i with the
    /// same clamps. The direction to `p` and the sine of the bounding angle
    /// share one reciprocal square root: sin θ_b = r/|p − c|.
    #[inline]
    pub fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        let v = p - self.centroid;
        let dc2 = v.length_squared();
        let d2 = dc2.max(self.d2_min);
        let inv = dc2.sqrt().recip();
        let (wi, cos_b, sin_b) = if dc2 > self.r2 && inv.is_finite() {
            let s2 = self.r2 * inv * inv;
            (v * inv, safe_sqrt(1.0 - s2), safe_sqrt(s2))
        } else {
            // Inside the bounding sphere (or at its centre): every direction.
            (v.normalize_or_zero(), -1.0, 0.0)
        };
        let mut cos_w = self.w.dot(wi);
        if self.two_sided {
            cos_w = cos_w.abs();
        }
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        // cos θ′ = cos(max(0, θ_w − θ_o − θ_b)).
        let cos_x = cos_sub_clamped(sin_w, cos_w, self.sin_theta_o, self.cos_theta_o);
        let sin_x = sin_sub_clamped(sin_w, cos_w, self.sin_theta_o, self.cos_theta_o);
        let cos_p = cos_sub_clamped(sin_x, cos_x, sin_b, cos_b);
        if cos_p <= self.cos_theta_e {
            return 0.0;
        }
        let mut importance = self.phi * cos_p / d2;
        if n != Vec3::ZERO {
            let cos_i = wi.dot(n).abs();
            let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
            importance *= cos_sub_clamped(sin_i, cos_i, sin_b, cos_b);
        }
        if importance.is_finite() {
            importance.max(0.0)
        } else {
            0.0
        }
    }
}

impl QueryBounds {
    /// Bounds of one triangle: two-sided, one normal (cos θ_o = 1).
    #[inline]
    fn is_one_triangle(&self) -> bool {
        self.two_sided && self.cos_theta_o == 1.0 && self.sin_theta_o == 0.0
    }

    /// [`QueryBounds::importance`] (and each lane of
    /// [`QueryBounds::importance_pair`]) bit for bit, when the receiver is
    /// inside the bounding sphere of a triangle's bounds (two-sided, one
    /// normal: cos θ_o = 1), else `None`. There θ_b covers every direction:
    /// cos θ_b = −1, and cos θ′ = cos θ′_i = 1 whatever the directions (both
    /// angles being differences clamped at 0 from cosines > −1), so what is
    /// left is Φ/d² with the same clamps: no square root and one division.
    /// Under huge-lamp's lamp every receiver is inside both triangles'
    /// spheres, where the pair of the last decision cost two of each.
    #[inline]
    pub fn importance_inside(&self, p: Vec3, n: Vec3) -> Option<f32> {
        if !self.is_one_triangle() {
            return None;
        }
        if !(p.is_finite() && n.is_finite()) {
            return None;
        }
        let v = p - self.centroid;
        let dc2 = v.x * v.x + v.y * v.y + v.z * v.z;
        if !dc2.is_finite() || dc2 > self.r2 {
            return None;
        }
        let cos_p = 1.0f32;
        if cos_p <= self.cos_theta_e {
            return Some(0.0);
        }
        // Times cos θ′_i = 1 when there is a normal.
        let importance = self.phi * cos_p / dc2.max(self.d2_min);
        Some(if importance.is_finite() {
            importance.max(0.0)
        } else {
            0.0
        })
    }

    /// [`QueryBounds::importance`] of two bounds at once (see [`PairQuery`]).
    /// The lanes run the scalar function's operations in its order, so each
    /// result equals it (`importance_pair_is_importance`).
    #[inline]
    pub fn importance_pair(a: &QueryBounds, b: &QueryBounds, p: Vec3, n: Vec3) -> (f32, f32) {
        PairQuery::new(a, b).importances(p, n)
    }
}

/// Two siblings' [`QueryBounds`] field by field, each field a `[left,
/// right]` pair: the descent's every decision weighs two siblings, and
/// [`PairQuery::importances`] evaluates both in the lanes of one 4-wide
/// vector (left, right, left, right). Kept per internal node, so that a
/// decision loads each field's pair with one 8-byte load instead of
/// gathering it from two 48-byte records (a sixth of the decision's
/// instructions on veach-mis). Same size as the two records: 100 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairQuery {
    cx: [f32; 2],
    cy: [f32; 2],
    cz: [f32; 2],
    d2_min: [f32; 2],
    r2: [f32; 2],
    wx: [f32; 2],
    wy: [f32; 2],
    wz: [f32; 2],
    sin_theta_o: [f32; 2],
    cos_theta_o: [f32; 2],
    cos_theta_e: [f32; 2],
    phi: [f32; 2],
    two_sided: [bool; 2],
    /// Both siblings are bounds of one triangle (two-sided, one normal),
    /// for which [`QueryBounds::importance_inside`] may answer.
    both_triangles: bool,
}

impl PairQuery {
    /// The pair (`a` left, `b` right).
    pub fn new(a: &QueryBounds, b: &QueryBounds) -> PairQuery {
        let f = |g: fn(&QueryBounds) -> f32| [g(a), g(b)];
        PairQuery {
            cx: f(|q| q.centroid.x),
            cy: f(|q| q.centroid.y),
            cz: f(|q| q.centroid.z),
            d2_min: f(|q| q.d2_min),
            r2: f(|q| q.r2),
            wx: f(|q| q.w.x),
            wy: f(|q| q.w.y),
            wz: f(|q| q.w.z),
            sin_theta_o: f(|q| q.sin_theta_o),
            cos_theta_o: f(|q| q.cos_theta_o),
            cos_theta_e: f(|q| q.cos_theta_e),
            phi: f(|q| q.phi),
            two_sided: [a.two_sided, b.two_sided],
            both_triangles: a.is_one_triangle() && b.is_one_triangle(),
        }
    }

    /// [`QueryBounds::importance`] of both siblings at the receiver (`p`,
    /// unit normal `n` or ZERO), in the lanes (left, right, left, right):
    /// their five square roots and two divisions each were a quarter of an
    /// MIS render of veach-mis and many-lights when evaluated one by one.
    #[inline]
    pub fn importances(&self, p: Vec3, n: Vec3) -> (f32, f32) {
        let v = QueryLanes::new(self, self).importances(p, n);
        (v.x, v.y)
    }

    /// [`QueryBounds::importance`] of this pair's two siblings and then
    /// `other`'s, in one 4-wide evaluation: the four grandchildren of a node
    /// whose children's pairs these are, for its four-way decision
    /// ([`LightBvh`] module docs, "Four-way decisions"). Each lane is
    /// [`PairQuery::importances`]'s, bit for bit.
    #[inline]
    pub fn importances_with(&self, other: &PairQuery, p: Vec3, n: Vec3) -> Vec4 {
        QueryLanes::new(self, other).importances(p, n)
    }
}

/// Four bounds' query fields, one bound per lane: `a`'s pair in lanes 0
/// and 1, `b`'s in lanes 2 and 3 (see [`PairQuery::importances_with`]).
struct QueryLanes {
    cx: Vec4,
    cy: Vec4,
    cz: Vec4,
    d2_min: Vec4,
    r2: Vec4,
    wx: Vec4,
    wy: Vec4,
    wz: Vec4,
    sin_theta_o: Vec4,
    cos_theta_o: Vec4,
    cos_theta_e: Vec4,
    phi: Vec4,
    two_sided: BVec4A,
}

impl QueryLanes {
    #[inline(always)]
    fn new(a: &PairQuery, b: &PairQuery) -> QueryLanes {
        let lanes = |x: [f32; 2], y: [f32; 2]| Vec4::new(x[0], x[1], y[0], y[1]);
        QueryLanes {
            cx: lanes(a.cx, b.cx),
            cy: lanes(a.cy, b.cy),
            cz: lanes(a.cz, b.cz),
            d2_min: lanes(a.d2_min, b.d2_min),
            r2: lanes(a.r2, b.r2),
            wx: lanes(a.wx, b.wx),
            wy: lanes(a.wy, b.wy),
            wz: lanes(a.wz, b.wz),
            sin_theta_o: lanes(a.sin_theta_o, b.sin_theta_o),
            cos_theta_o: lanes(a.cos_theta_o, b.cos_theta_o),
            cos_theta_e: lanes(a.cos_theta_e, b.cos_theta_e),
            phi: lanes(a.phi, b.phi),
            two_sided: BVec4A::new(
                a.two_sided[0],
                a.two_sided[1],
                b.two_sided[0],
                b.two_sided[1],
            ),
        }
    }

    /// [`QueryBounds::importance`] of each lane's bounds at the receiver
    /// (`p`, unit normal `n` or ZERO). The lanes run the scalar function's
    /// operations in its order, so each result equals it.
    #[inline(always)]
    fn importances(&self, p: Vec3, n: Vec3) -> Vec4 {
        let zero = Vec4::ZERO;
        let one = Vec4::ONE;
        let safe_sqrt = |x: Vec4| x.max(zero).sqrt();
        // cos(max(0, θ_a − θ_b)) and sin(…) from sines and cosines.
        let cos_sub = |sin_a: Vec4, cos_a: Vec4, sin_b: Vec4, cos_b: Vec4| {
            Vec4::select(cos_a.cmpgt(cos_b), one, cos_a * cos_b + sin_a * sin_b)
        };
        let sin_sub = |sin_a: Vec4, cos_a: Vec4, sin_b: Vec4, cos_b: Vec4| {
            Vec4::select(cos_a.cmpgt(cos_b), zero, sin_a * cos_b - cos_a * sin_b)
        };
        let vx = Vec4::splat(p.x) - self.cx;
        let vy = Vec4::splat(p.y) - self.cy;
        let vz = Vec4::splat(p.z) - self.cz;
        let dc2 = vx * vx + vy * vy + vz * vz;
        let d2 = dc2.max(self.d2_min);
        let inv = one / dc2.sqrt();
        let r2 = self.r2;
        // `v.normalize_or_zero()` is v·inv where inv is finite and positive.
        let finite = inv.is_finite_mask();
        let unit = finite & inv.cmpgt(zero);
        let (wx, wy, wz) = (
            Vec4::select(unit, vx * inv, zero),
            Vec4::select(unit, vy * inv, zero),
            Vec4::select(unit, vz * inv, zero),
        );
        let outside = dc2.cmpgt(r2) & finite;
        let s2 = r2 * inv * inv;
        let cos_b = Vec4::select(outside, safe_sqrt(one - s2), Vec4::splat(-1.0));
        let sin_b = Vec4::select(outside, safe_sqrt(s2), zero);
        let mut cos_w = self.wx * wx + self.wy * wy + self.wz * wz;
        cos_w = Vec4::select(self.two_sided, cos_w.abs(), cos_w);
        let sin_w = safe_sqrt(one - cos_w * cos_w);
        let (sin_o, cos_o) = (self.sin_theta_o, self.cos_theta_o);
        let cos_x = cos_sub(sin_w, cos_w, sin_o, cos_o);
        let sin_x = sin_sub(sin_w, cos_w, sin_o, cos_o);
        let cos_p = cos_sub(sin_x, cos_x, sin_b, cos_b);
        let lit = cos_p.cmpgt(self.cos_theta_e);
        let mut importance = self.phi * cos_p / d2;
        if n != Vec3::ZERO {
            let cos_i = (wx * n.x + wy * n.y + wz * n.z).abs();
            let sin_i = safe_sqrt(one - cos_i * cos_i);
            importance *= cos_sub(sin_i, cos_i, sin_b, cos_b);
        }
        Vec4::select(
            lit & importance.is_finite_mask(),
            importance.max(zero),
            zero,
        )
    }
}

/// Union of the direction cones (a, cos θ_a) and (b, cos θ_b) (pbrt-v4
/// `DirectionCone Union`): the axis rotated from a towards b.
fn cone_union(a: Vec3, cos_a: f32, b: Vec3, cos_b: f32) -> (Vec3, f32) {
    let theta_a = safe_acos(cos_a);
    let theta_b = safe_acos(cos_b);
    let theta_d = angle_between(a, b);
    if (theta_d + theta_b).min(PI) <= theta_a {
        return (a, cos_a);
    }
    if (theta_d + theta_a).min(PI) <= theta_b {
        return (b, cos_b);
    }
    let theta_o = (theta_a + theta_d + theta_b) / 2.0;
    if theta_o >= PI {
        return (a, -1.0);
    }
    let theta_r = theta_o - theta_a;
    let wr = a.cross(b);
    if wr.length_squared() == 0.0 {
        return (a, -1.0);
    }
    let w = (Quat::from_axis_angle(wr.normalize(), theta_r) * a).normalize();
    // Guard the rounding of the rotation: widen by a hair.
    (w, (theta_o + 1e-5).min(PI).cos())
}

/// One node of the flattened tree: the left child follows its parent.
/// Only what the descent reads at every step (12 bytes; its bounds are in
/// `LightBvh::bounds`): with the bounds inside, a node took a cache line of
/// its own, and the descent through many-lights' 72,000 nodes waited on
/// memory.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// Leaf: the light index; interior: the index of the right child.
    child_or_light: u32,
    is_leaf: bool,
    /// Interior node whose children are a convex quad's halves: its index
    /// in `LightBvh::quads` (`NO_QUAD` otherwise; set by
    /// [`LightBvh::set_triangles`]).
    quad: u32,
    /// Interior node whose descent decides among its four grandchildren at
    /// once (module docs, "Four-way decisions"; set by [`LightBvh::build`]).
    four: bool,
}

/// [`Node::quad`] of a node that is no quad.
const NO_QUAD: u32 = u32::MAX;

/// The light BVH (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct LightBvh {
    nodes: Vec<Node>,
    /// Per node: the bounds of the light below it (the build's; the
    /// descent reads them in query form, `query` and `pairs`).
    bounds: Vec<LightBounds>,
    /// Per light index: its root-to-leaf bit trail, `u64::MAX` if not in the tree.
    trail: Vec<u64>,
    /// Per node: its bounds in query form (what the descent reads).
    query: Vec<QueryBounds>,
    /// Per node: its children's bounds as a [`PairQuery`] (a leaf's entry is
    /// unused), read by every decision of the descent.
    pairs: Vec<PairQuery>,
    /// Per light index: the triangle of a triangle light and Φ/A, for the
    /// exact choice between two sibling leaves ([`LightBvh::set_triangles`]).
    triangles: Vec<Option<LeafTriangle>>,
    /// Per node: the range of its leaves in `leaf_light` (leaves in node
    /// order, which is depth-first: a subtree's leaves are contiguous).
    leaf_range: Vec<(u32, u32)>,
    /// Per leaf in node order: its light index.
    leaf_light: Vec<u32>,
    /// Prefix sums of Φ over the leaves in node order (`len + 1` entries).
    leaf_cdf: Vec<f64>,
    /// Per light index: its position in `leaf_light` (`u32::MAX` if absent).
    leaf_of_light: Vec<u32>,
    /// Per node: it is a left child, and it and its sibling are triangle
    /// leaves in one plane with one radiance, a quad's halves (module docs,
    /// "Quad halves"; set by [`LightBvh::set_triangles`]).
    twin: Vec<bool>,
    /// The convex quads whose halves are sibling leaves (`Node::quad`),
    /// sampled whole where they fill the receiver's sky (module docs,
    /// "Whole quads").
    quads: Vec<QuadLamp>,
}

/// A convex quad lamp made of two sibling triangle leaves (module docs,
/// "Whole quads").
#[derive(Clone, Copy, Debug, PartialEq)]
struct QuadLamp {
    /// Its corners, in order around it.
    corners: [Vec3; 4],
    /// The corners' centroid and the largest squared distance from it to
    /// a corner: the bounding sphere of [`crate::angular_size`]'s test.
    centroid: Vec3,
    r2: f32,
    /// Unit normal of its plane, and the largest squared length of its
    /// sides and diagonals (the scale of [`crate::MIN_PLANE_DISTANCE`]).
    normal: Vec3,
    edge2: f32,
    /// The halves' light indices, left leaf first.
    halves: [u32; 2],
}

/// What a descent that samples quads whole ([`LightBvh::sample_reusing_whole`])
/// chose: plain data, so that the light sample's hot path stays as lean as
/// [`LightBvh::sample_reusing`]'s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chosen {
    /// The light chosen, or with `whole_quad` the node above the halves of
    /// a quad lamp to sample whole by the receiver's cosine (its halves,
    /// normal and sectors from [`LightBvh::whole_quad_at`]).
    pub index: u32,
    /// Its probability.
    pub pmf: f32,
    /// The rescaled point coordinate (as [`LightBvh::sample_reusing`]
    /// returns it).
    pub u: f32,
    /// `index` is a quad's node, not a light.
    pub whole_quad: bool,
}

/// The selection density that goes with [`Chosen`] for one light
/// ([`LightBvh::pmf_whole`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Selected {
    /// The light is selected with this probability.
    Light(f32),
    /// The light is a half of a quad sampled whole: the node above the
    /// halves (see [`LightBvh::whole_quad_at`]) and its probability.
    WholeQuad { node: u32, pmf: f32 },
}

/// (r/d)² of both halves' bounding spheres below which a quad's two halves
/// are chosen between by power (module docs, "Quad halves").
pub const TWIN_POWER_ANGULAR_SIZE: f32 = 0.25;

/// (r/d)² of a subtree's bounding sphere below which the descent stops and
/// chooses among the subtree's lights by power (module docs, "Far subtrees").
pub const TRUNCATE_ANGULAR_SIZE: f32 = 0.0025;

/// An emitting triangle as the descent's last decision sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LeafTriangle {
    v: [Vec3; 3],
    /// Φ/A, proportional to the triangle's radiance.
    phi_per_area: f32,
}

impl LeafTriangle {
    /// The receiver's side of its plane the triangle is seen on (its normal
    /// `n` or −`n`, see `crate::facing_normal`) and whether the triangle is
    /// wholly above it; `None` without a normal (`n` ZERO).
    #[inline]
    fn seen_from(&self, p: Vec3, n: Vec3) -> Option<(Vec3, bool)> {
        (n != Vec3::ZERO).then(|| {
            let up = crate::facing_normal(self.v, p, n);
            (up, triangle_above_plane(self.v, p, up, 0.0))
        })
    }

    /// What the triangle sends to the receiver at `p` (seen as `side`, from
    /// [`LeafTriangle::seen_from`]), up to a factor common to all
    /// triangles: radiance × projected solid angle ∫cos θ dω when the
    /// triangle is wholly above the receiver's plane (on either side), else
    /// radiance × solid angle (an upper bound: positive wherever the
    /// triangle can light `p`).
    ///
    /// For a triangle of angular size `size` (see `crate::angular_size`)
    /// large enough to be cosine-sampled, the projected solid angle is that
    /// of its cosine sectors, kept in `memo` for the cosine sampling of the
    /// triangle chosen (the same Φ bit for bit as `projected_solid_angle`:
    /// its sum halved); a smaller one spares the sectors' tangents.
    #[inline]
    fn importance(
        &self,
        light: u32,
        size: f32,
        side: Option<(Vec3, bool)>,
        p: Vec3,
        memo: &mut LightMemo,
    ) -> f32 {
        let e = match side {
            Some((up, true)) if size >= crate::COSINE_MIN_ANGULAR_SIZE_WHOLE => memo
                .sectors(light, p, up, false, || CosineSectors::new(self.v, p, up))
                .map_or(0.0, |s| s.phi),
            Some((up, true)) => projected_solid_angle(self.v, p, up),
            _ => triangle_solid_angle(self.v, p),
        };
        let i = self.phi_per_area * e;
        if i.is_finite() { i.max(0.0) } else { 0.0 }
    }
}

/// The descent may truncate (choose by power, see "Far subtrees") only
/// below the first decision at which the path's probability so far, or the
/// decision's smaller side, is under this. All three descents (`sample`,
/// `sample_reusing`, `pmf`) apply the same rule, so they truncate at the same
/// node. (Until session 7 this was also where `sample_reusing` stopped
/// taking decisions from the point's coordinate; see there.)
pub const TRUNCATE_BELOW_PROBABILITY: f32 = 1.0 / 16.0;

/// Whether a decision (left with probability `pl`, on a path of probability
/// `pmf` so far) lets the descent truncate below it
/// ([`TRUNCATE_BELOW_PROBABILITY`]).
#[inline]
fn opens_truncation(pmf: f32, pl: f32) -> bool {
    !(pmf >= TRUNCATE_BELOW_PROBABILITY && pl.min(1.0 - pl) >= TRUNCATE_BELOW_PROBABILITY)
}

/// A node's decision among its four grandchildren (module docs, "Four-way
/// decisions"): grandchild k with probability p_k = I_k / ΣI, I its
/// bounds' importance.
#[derive(Clone, Copy, Debug)]
struct FourWay {
    /// p_k, in the order (left's left, left's right, right's left, right's
    /// right), as the pmf reports them.
    p: Vec4,
}

impl FourWay {
    /// The decision for importances `imp`; `None` when none is positive.
    #[inline]
    fn new(imp: Vec4) -> Option<FourWay> {
        let total = (imp.x + imp.y) + (imp.z + imp.w);
        (total > 0.0 && total.is_finite()).then(|| FourWay {
            p: imp / Vec4::splat(total),
        })
    }

    /// Whether it lets the descent truncate below it, on a path of
    /// probability `pmf` so far, with grandchild `k` chosen: where the two
    /// two-way decisions it stands for would ([`opens_truncation`] for the
    /// child, then for its child with the path's probability through the
    /// child), so that a path truncates where the same choices taken two
    /// ways would. (The smallest of the four probabilities taken as the
    /// decision's smaller side opened truncation sooner: veach-mis's relMSE
    /// +3.4 % over this rule, 16 seeds.)
    #[inline]
    fn opens_truncation(&self, pmf: f32, k: usize) -> bool {
        let [a, b, c, d] = self.p.to_array();
        let pl = (a + b) / ((a + b) + (c + d));
        if opens_truncation(pmf, pl) {
            return true;
        }
        let (child, (x, y)) = if k < 2 {
            (pl, (a, b))
        } else {
            (1.0 - pl, (c, d))
        };
        opens_truncation(pmf * child, x / (x + y))
    }

    /// The smallest probability that can be chosen (the reuse rule's
    /// smaller side, [`REUSE_MIN_PROBABILITY`]).
    #[inline]
    fn smallest_positive(&self) -> f32 {
        Vec4::select(self.p.cmpgt(Vec4::ZERO), self.p, Vec4::ONE).min_element()
    }

    /// The grandchild that the uniform `u` on [0, 1) picks, and `u`
    /// rescaled to [0, 1) within its share. The shares are consecutive
    /// intervals of lengths p_k (in f64) scaled to [0, 1); k counts the
    /// interval ends at or below u, so a grandchild of zero probability
    /// (an empty interval) is never picked, and u stays below the last end.
    #[inline]
    fn choose(&self, u: f64) -> (usize, f64) {
        let q = self.p.to_array().map(|x| x as f64);
        let ends = [q[0], q[0] + q[1], (q[0] + q[1]) + q[2]];
        let total = ends[2] + q[3];
        // `new` makes total positive and finite.
        let x = (u * total).min(f64::from_bits(total.to_bits() - 1));
        let k = (x >= ends[0]) as usize + (x >= ends[1]) as usize + (x >= ends[2]) as usize;
        let start = [0.0, ends[0], ends[1], ends[2]][k];
        let rest = ((x - start) / q[k]).clamp(0.0, ONE_MINUS_EPSILON_F64);
        (k, if rest.is_finite() { rest } else { 0.0 })
    }
}

/// The corners, in order around it, of the quad that triangles `a` and `b`
/// make when they share an edge (two vertices at the same bits) and lie on
/// opposite sides of it, if that quad is convex with every corner turning
/// by at least 1e-3 (sine) — a margin far above the halves' allowed
/// non-planarity (1e-5), so that the quad seen from any receiver is a
/// convex spherical polygon, as `CosineSectors::new_quad` needs.
fn convex_quad(a: [Vec3; 3], b: [Vec3; 3]) -> Option<[Vec3; 4]> {
    let bits = |x: Vec3| x.to_array().map(f32::to_bits);
    let in_a = |x: Vec3| a.iter().position(|&y| bits(y) == bits(x));
    let shared: Vec<usize> = b.iter().filter_map(|&x| in_a(x)).collect();
    let &[s0, s1] = shared.as_slice() else {
        return None;
    };
    // The edge a[k] → a[k + 1] is the shared one; a[k + 2] is a's own corner.
    let k = if (s0 + 1) % 3 == s1 { s0 } else { s1 };
    let b_own = *b.iter().find(|&&x| in_a(x).is_none())?;
    let corners = [a[(k + 1) % 3], a[(k + 2) % 3], a[k], b_own];
    let normal = (a[1] - a[0]).cross(a[2] - a[0]);
    let mut sign = 0.0f32;
    for j in 0..4 {
        let e0 = corners[(j + 1) % 4] - corners[j];
        let e1 = corners[(j + 2) % 4] - corners[(j + 1) % 4];
        let turn = e0.cross(e1).dot(normal) / (e0.length() * e1.length() * normal.length());
        if !(turn.abs() >= 1e-3) || turn * sign < 0.0 {
            return None;
        }
        sign = turn;
    }
    Some(corners)
}

/// [`LightBvh::sample_reusing`] takes a decision from the point's
/// coordinate while the path's probability times the decision's smaller
/// side is at least this (2^-29): the coordinate's resolution, 2^-53 over
/// that product, then stays below the f32 rounding (2^-24) of the pmf it
/// reports.
pub const REUSE_MIN_PROBABILITY: f64 = 1.0 / (1u64 << 29) as f64;

/// The largest f32 below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;
/// The largest f64 below 1.
const ONE_MINUS_EPSILON_F64: f64 = 1.0 - f64::EPSILON / 2.0;

/// `u` (a uniform on [0, 1) on a grid of 2^-23 or finer, as the samplers
/// give: Sobol 2^-23, PCG32 2^-24) spread over its 2^-23 cell by `jitter` (a
/// 53-bit uniform independent of it): floor(u·2^23) + jitter, over 2^23. The
/// result is uniform on [0, 1) to f64 precision (2^-53 absolute) and in the
/// same 2^-23 cell, so every stratum of `u` keeps its points.
#[inline]
fn dithered_unit(u: f32, jitter: f64) -> f64 {
    const CELLS: f64 = (1u64 << 23) as f64;
    let cell = (u.clamp(0.0, ONE_MINUS_EPSILON) as f64 * CELLS).floor();
    // cell + jitter rounds to f64's spacing there (2^-30 for the last cells),
    // and may round up to the next cell: stay below it.
    let end = f64::from_bits(((cell + 1.0) / CELLS).to_bits() - 1);
    ((cell + jitter) / CELLS).min(end)
}

/// `u` as an f32 uniform on [0, 1) (rounded to nearest, never 1).
#[inline]
fn unit_f32(u: f64) -> f32 {
    (u as f32).clamp(0.0, ONE_MINUS_EPSILON)
}

/// Number of buckets of the binned build per axis (pbrt-v4: 12).
const BUCKETS: usize = 12;
/// Nodes with at most this many lights are split at the median of the
/// longest centroid axis instead of by the binned cost (faster, and the
/// cost hardly matters there).
const SMALL_NODE: usize = 4;
/// Depth after which splits are forced to the median (keeps trails < 64 bits).
const MAX_COST_DEPTH: u32 = 40;
/// Subtrees over more lights than this build their two halves in parallel.
pub const PARALLEL_ITEMS: usize = 4096;

/// Builds the subtree over `items` into `out` (exactly `2·items.len() − 1`
/// nodes, the subtree's root first, its left subtree next, then its right),
/// where `out[0]` has the index `base` in the whole tree; returns the
/// subtree's bounds.
fn build_into(
    items: &mut [(u32, LightBounds)],
    out: &mut [Node],
    bounds_out: &mut [LightBounds],
    base: u32,
    depth: u32,
    boxes: Option<Boxes>,
) -> LightBounds {
    debug_assert_eq!(out.len(), 2 * items.len() - 1);
    debug_assert_eq!(bounds_out.len(), out.len());
    if items.len() == 1 {
        let (light, b) = items[0];
        bounds_out[0] = b;
        out[0] = Node {
            child_or_light: light,
            is_leaf: true,
            quad: NO_QUAD,
            four: false,
        };
        return b;
    }
    let (mid, lb, rb) = split(items, depth, boxes);
    let (left, right) = items.split_at_mut(mid);
    let (me, rest) = out.split_first_mut().expect("2n − 1 ≥ 1 nodes");
    let (left_out, right_out) = rest.split_at_mut(2 * mid - 1);
    let (my_bounds, rest_bounds) = bounds_out.split_first_mut().expect("as many");
    let (left_bounds, right_bounds) = rest_bounds.split_at_mut(2 * mid - 1);
    let right_base = base + 2 * mid as u32;
    let (bl, br) = if left.len() + right.len() > PARALLEL_ITEMS {
        rayon::join(
            || build_into(left, left_out, left_bounds, base + 1, depth + 1, lb),
            || build_into(right, right_out, right_bounds, right_base, depth + 1, rb),
        )
    } else {
        (
            build_into(left, left_out, left_bounds, base + 1, depth + 1, lb),
            build_into(right, right_out, right_bounds, right_base, depth + 1, rb),
        )
    };
    let b = bl.union(&br);
    *my_bounds = b;
    *me = Node {
        child_or_light: right_base,
        is_leaf: false,
        quad: NO_QUAD,
        four: false,
    };
    b
}

impl LightBvh {
    /// Build the tree over `(light index, bounds)` pairs (lights with Φ ≤ 0 are
    /// left out). `num_lights` sizes the trail table. Deterministic: the
    /// result depends only on the input order and values, not on the number
    /// of threads (subtrees of over [`PARALLEL_ITEMS`] lights are built in
    /// parallel with rayon, each into its own, precomputed range of nodes: a
    /// subtree over `n` lights has exactly `2n − 1`).
    pub fn build(items: &[(u32, LightBounds)], num_lights: usize) -> LightBvh {
        let mut items: Vec<(u32, LightBounds)> = items
            .iter()
            .copied()
            .filter(|(_, b)| b.phi > 0.0 && b.phi.is_finite())
            .collect();
        let mut bvh = LightBvh {
            nodes: Vec::new(),
            bounds: Vec::new(),
            trail: vec![u64::MAX; num_lights],
            query: Vec::new(),
            pairs: Vec::new(),
            triangles: Vec::new(),
            leaf_range: Vec::new(),
            leaf_light: Vec::new(),
            leaf_cdf: Vec::new(),
            leaf_of_light: vec![u32::MAX; num_lights],
            twin: Vec::new(),
            quads: Vec::new(),
        };
        if items.is_empty() {
            return bvh;
        }
        let placeholder = Node {
            child_or_light: 0,
            is_leaf: true,
            quad: NO_QUAD,
            four: false,
        };
        bvh.nodes = vec![placeholder; 2 * items.len() - 1];
        bvh.bounds = vec![items[0].1; 2 * items.len() - 1];
        build_into(&mut items, &mut bvh.nodes, &mut bvh.bounds, 0, 0, None);
        // Four-way decisions where both children are interior and neither
        // has two leaves below it: a decision between two leaves (a quad's
        // halves, triangles refined by their projected solid angles, a
        // whole quad) stays a two-way one.
        let interior_over_a_subtree = |nodes: &[Node], c: usize| {
            let node = &nodes[c];
            let above_two_leaves =
                || nodes[c + 1].is_leaf && nodes[node.child_or_light as usize].is_leaf;
            !node.is_leaf && !above_two_leaves()
        };
        for i in 0..bvh.nodes.len() {
            let node = bvh.nodes[i];
            bvh.nodes[i].four = !node.is_leaf
                && interior_over_a_subtree(&bvh.nodes, i + 1)
                && interior_over_a_subtree(&bvh.nodes, node.child_or_light as usize);
        }
        // Bit trails, root to leaf (bit k = 1: right child at depth k).
        let mut stack = vec![(0usize, 0u64, 0u32)];
        while let Some((i, trail, depth)) = stack.pop() {
            let node = &bvh.nodes[i];
            if node.is_leaf {
                if let Some(t) = bvh.trail.get_mut(node.child_or_light as usize) {
                    *t = trail;
                }
            } else {
                stack.push((
                    node.child_or_light as usize,
                    trail | (1u64 << depth),
                    depth + 1,
                ));
                stack.push((i + 1, trail, depth + 1));
            }
        }
        bvh.query = bvh.bounds.iter().map(QueryBounds::new).collect();
        // The left child follows its parent; a leaf's unused entry pairs
        // its own bounds.
        bvh.pairs = (bvh.nodes.iter().enumerate())
            .map(|(i, node)| {
                let (l, r) = if node.is_leaf {
                    (i, i)
                } else {
                    (i + 1, node.child_or_light as usize)
                };
                PairQuery::new(&bvh.query[l], &bvh.query[r])
            })
            .collect();
        // Leaves in node order, their Φ prefix sums, and each node's range
        // (a subtree of k leaves spans 2k − 1 nodes from its root).
        let mut sum = 0.0f64;
        bvh.leaf_cdf.push(0.0);
        let mut rank = Vec::with_capacity(bvh.nodes.len());
        for (node, bounds) in bvh.nodes.iter().zip(&bvh.bounds) {
            rank.push(bvh.leaf_light.len() as u32);
            if node.is_leaf {
                let light = node.child_or_light;
                if let Some(slot) = bvh.leaf_of_light.get_mut(light as usize) {
                    *slot = bvh.leaf_light.len() as u32;
                }
                bvh.leaf_light.push(light);
                sum += bounds.phi as f64;
                bvh.leaf_cdf.push(sum);
            }
        }
        let mut size = vec![1u32; bvh.nodes.len()];
        for i in (0..bvh.nodes.len()).rev() {
            let node = &bvh.nodes[i];
            if !node.is_leaf {
                size[i] = 1 + size[i + 1] + size[node.child_or_light as usize];
            }
        }
        bvh.leaf_range = (0..bvh.nodes.len())
            .map(|i| (rank[i], rank[i] + size[i].div_ceil(2)))
            .collect();
        bvh
    }

    /// The descent stops at interior node `i` for the receiver `p` (module
    /// docs, "Far subtrees"); `sample`, `sample_reusing` and `pmf` share it.
    /// Never asked at the root: its decision always reuses, so a truncated
    /// node was chosen with non-zero probability and has lights that matter.
    #[inline]
    fn truncates(&self, i: usize, p: Vec3) -> bool {
        let q = &self.query[i];
        q.r2 < TRUNCATE_ANGULAR_SIZE * p.distance_squared(q.centroid)
    }

    /// The light of node `i`'s leaves for the uniform `u` (53 bits), chosen in
    /// proportion to Φ, and its probability within the node.
    #[inline]
    fn choose_by_power(&self, i: usize, u: f64) -> (u32, f32) {
        let (j, _) = self.power_leaf(i, u);
        (self.leaf_light[j], self.leaf_share(i, j))
    }

    /// The leaf position `j` that `u` picks in node `i`'s prefix sums of Φ,
    /// and where it falls in Φ units (`cdf[j] ≤ target < cdf[j + 1]`, to
    /// rounding).
    #[inline]
    fn power_leaf(&self, i: usize, u: f64) -> (usize, f64) {
        let (lo, hi) = self.leaf_range[i];
        let (c_lo, c_hi) = (self.leaf_cdf[lo as usize], self.leaf_cdf[hi as usize]);
        let target = c_lo + u * (c_hi - c_lo);
        // The first leaf j in [lo, hi) with cdf[j + 1] > target.
        let cdf = &self.leaf_cdf[lo as usize + 1..=hi as usize];
        let j = (lo as usize + cdf.partition_point(|&c| c <= target)).min(hi as usize - 1);
        (j, target)
    }

    /// [`LightBvh::choose_by_power`] with `u` reused: also returns where
    /// `u` fell inside the chosen leaf's share, rescaled to [0, 1).
    #[inline]
    fn choose_by_power_reusing(&self, i: usize, u: f64) -> (u32, f32, f64) {
        let (j, target) = self.power_leaf(i, u);
        let (a, b) = (self.leaf_cdf[j], self.leaf_cdf[j + 1]);
        let rest = ((target - a) / (b - a)).clamp(0.0, ONE_MINUS_EPSILON_F64);
        let rest = if rest.is_finite() { rest } else { 0.0 };
        (self.leaf_light[j], self.leaf_share(i, j), rest)
    }

    /// Φ of the leaf at position `j` over Φ of node `i` (`j` in its range).
    #[inline]
    fn leaf_share(&self, i: usize, j: usize) -> f32 {
        let (lo, hi) = self.leaf_range[i];
        let node = self.leaf_cdf[hi as usize] - self.leaf_cdf[lo as usize];
        ((self.leaf_cdf[j + 1] - self.leaf_cdf[j]) / node) as f32
    }

    /// Probability of `light` within node `i` under [`LightBvh::choose_by_power`].
    #[inline]
    fn power_share_in(&self, i: usize, light: u32) -> f32 {
        let (lo, hi) = self.leaf_range[i];
        let Some(&j) = self.leaf_of_light.get(light as usize) else {
            return 0.0;
        };
        if j < lo || j >= hi {
            return 0.0;
        }
        self.leaf_share(i, j as usize)
    }

    /// No light in the tree.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Bounds of every light in the tree (the root's), `None` when empty: what
    /// a selector above the tree weighs the whole tree by.
    #[inline]
    pub fn root_bounds(&self) -> Option<&LightBounds> {
        self.bounds.first()
    }

    /// Select a light for the receiver (`p`, unit normal `n` or ZERO): the
    /// light index and its probability, `None` if every light has zero
    /// importance there.
    #[inline]
    pub fn sample(&self, p: Vec3, n: Vec3, u: Vec2) -> Option<(u32, f32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let memo = &mut LightMemo::new();
        let mut stream = Stream::new(u);
        let mut uc = u.x;
        let mut pmf = 1.0f32;
        let mut i = 0usize;
        // The descent may truncate from here on (`opens_truncation`; the
        // same in all three descents).
        let mut truncatable = false;
        loop {
            let node = &self.nodes[i];
            if node.is_leaf {
                if i > 0 || self.query[i].importance(p, n) > 0.0 {
                    return Some((node.child_or_light, pmf));
                }
                return None;
            }
            if truncatable && self.truncates(i, p) {
                let (light, q) = self.choose_by_power(i, stream.next_f64());
                return Some((light, pmf * q));
            }
            if node.four {
                let (grandchildren, decision) =
                    (self.grandchildren(i), self.four_way(i, p, n, memo));
                let decision = decision?;
                let (k, _) = decision.choose(uc as f64);
                truncatable |= decision.opens_truncation(pmf, k);
                pmf *= decision.p[k];
                i = grandchildren[k];
                uc = stream.next();
                continue;
            }
            let (l, r) = (i + 1, node.child_or_light as usize);
            let (cl, cr) = self.child_importances(l, r, p, n, memo);
            let total = cl + cr;
            if !(total > 0.0) {
                return None;
            }
            let pl = cl / total;
            truncatable |= opens_truncation(pmf, pl);
            if uc < pl {
                pmf *= pl;
                i = l;
            } else {
                pmf *= 1.0 - pl;
                i = r;
            }
            uc = stream.next();
        }
    }

    /// Select a light as [`LightBvh::sample`] does, with the same
    /// probabilities (so [`LightBvh::pmf`] holds for it too), but take the
    /// decisions from `u_reuse`, one coordinate of the light point's 2D
    /// sample, and return that coordinate rescaled to a fresh uniform on
    /// [0, 1) for the point (the light, its pmf, the rescaled coordinate).
    ///
    /// Why: with a stratified (Sobol) point pair, the choice of triangle and
    /// the point on it are then one stratified 2D sample over the union of
    /// the triangles (Mitsuba 3's `sample_reuse`), instead of a stratified
    /// point inside a triangle chosen by an unrelated number: a lamp of two
    /// triangles gets its 2D strata over the whole quad, a sphere of hundreds
    /// of triangles over the whole sphere.
    ///
    /// Exactness: `u_reuse` is first spread over its 2^-23 cell by 53 bits
    /// from the hashed stream (`dithered_unit`), so the coordinate is
    /// uniform to f64 precision. Each decision (left with probability q) is
    /// `u < q`, after which `u` is rescaled in f64 to [0, 1) again: its
    /// resolution after a path of probability P is 2^-53/P, so a decision is
    /// taken with its probability to 2^-53/(P·min(q, 1 − q)) relative, below
    /// the f32 rounding of the reported pmf while that product is at least
    /// [`REUSE_MIN_PROBABILITY`] (2^-29); past it the remaining decisions
    /// come from the stream and `u` goes to the point as it is. A truncated
    /// subtree (see "Far subtrees") chooses its light from `u` in proportion
    /// to power, and rescales it too.
    ///
    /// Until session 7 the coordinate was rescaled in f32 (2^-24/P
    /// resolution), so reuse had to stop where P or min(q, 1 − q) fell under
    /// 1/16, and on Veach's spheres (hundreds of triangles each) the last
    /// decisions chose a triangle by a number unrelated to the point: reusing
    /// all the way cut relMSE at 64 spp by 15 % there (4 % with 300 lights).
    ///
    /// `memo` keeps the sibling importances for this receiver's
    /// [`LightBvh::pmf`] (see [`LightMemo`]).
    #[inline]
    pub fn sample_reusing(
        &self,
        p: Vec3,
        n: Vec3,
        u_sel: Vec2,
        u_reuse: f32,
        memo: &mut LightMemo,
    ) -> Option<(u32, f32, f32)> {
        let c = self.sample_reusing_whole(p, n, u_sel, u_reuse, false, memo)?;
        debug_assert!(!c.whole_quad, "not asked for");
        Some((c.index, c.pmf, c.u))
    }

    /// [`LightBvh::sample_reusing`], but with `whole_quads` a quad lamp that
    /// [`LightBvh::whole_quad`] samples whole from the receiver ends the
    /// descent at the node above its halves (module docs, "Whole quads"):
    /// the choice between them is left to the direction sampled.
    /// [`LightBvh::pmf_whole`] is the matching density.
    #[inline(always)]
    pub fn sample_reusing_whole(
        &self,
        p: Vec3,
        n: Vec3,
        u_sel: Vec2,
        u_reuse: f32,
        whole_quads: bool,
        memo: &mut LightMemo,
    ) -> Option<Chosen> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut stream = Stream::new(Vec2::new(u_sel.x, u_sel.y + u_reuse));
        let mut u = dithered_unit(u_reuse, stream.next_f64());
        let mut reusing = true;
        // As in `sample`: the descent may truncate from here on.
        let mut truncatable = false;
        let mut pmf = 1.0f32;
        let mut i = 0usize;
        loop {
            let node = &self.nodes[i];
            if node.is_leaf {
                if i > 0 || self.query[i].importance(p, n) > 0.0 {
                    return Some(Chosen {
                        index: node.child_or_light,
                        pmf,
                        u: unit_f32(u),
                        whole_quad: false,
                    });
                }
                return None;
            }
            if truncatable && self.truncates(i, p) {
                let (light, q, rest) = if reusing {
                    self.choose_by_power_reusing(i, u)
                } else {
                    let (light, q) = self.choose_by_power(i, stream.next_f64());
                    (light, q, u)
                };
                return Some(Chosen {
                    index: light,
                    pmf: pmf * q,
                    u: unit_f32(rest),
                    whole_quad: false,
                });
            }
            if whole_quads && node.quad != NO_QUAD && self.whole_quad(i, p, n, memo).is_some() {
                return Some(Chosen {
                    index: i as u32,
                    pmf,
                    u: unit_f32(u),
                    whole_quad: true,
                });
            }
            if node.four {
                let (grandchildren, decision) =
                    (self.grandchildren(i), self.four_way(i, p, n, memo));
                let decision = decision?;
                reusing &=
                    pmf as f64 * decision.smallest_positive() as f64 >= REUSE_MIN_PROBABILITY;
                let uc = if reusing { u } else { stream.next() as f64 };
                let (k, rest) = decision.choose(uc);
                truncatable |= decision.opens_truncation(pmf, k);
                pmf *= decision.p[k];
                i = grandchildren[k];
                if reusing {
                    u = rest;
                }
                continue;
            }
            let (l, r) = (i + 1, node.child_or_light as usize);
            let (cl, cr) = self.child_importances(l, r, p, n, memo);
            let total = cl + cr;
            if !(total > 0.0) {
                return None;
            }
            let pl = cl / total;
            truncatable |= opens_truncation(pmf, pl);
            reusing &= pmf as f64 * pl.min(1.0 - pl) as f64 >= REUSE_MIN_PROBABILITY;
            let q = pl as f64;
            let uc = if reusing { u } else { stream.next() as f64 };
            if uc < q {
                pmf *= pl;
                i = l;
                if reusing {
                    u = (u / q).min(ONE_MINUS_EPSILON_F64);
                }
            } else {
                pmf *= 1.0 - pl;
                i = r;
                if reusing {
                    u = ((u - q) / (1.0 - q)).clamp(0.0, ONE_MINUS_EPSILON_F64);
                }
            }
        }
    }

    /// The probability with which [`LightBvh::sample`] selects `light` for
    /// the receiver (`p`, `n`); 0 if it is not in the tree. `memo` keeps the
    /// sibling importances of this receiver (see [`LightMemo`]): pass the one
    /// the receiver's light sample used.
    #[inline]
    pub fn pmf(&self, p: Vec3, n: Vec3, light: u32, memo: &mut LightMemo) -> f32 {
        match self.pmf_whole(p, n, light, false, memo) {
            Selected::Light(pmf) => pmf,
            Selected::WholeQuad { .. } => 0.0, // not asked for
        }
    }

    /// The density of `light` under [`LightBvh::sample_reusing_whole`] with
    /// the same `whole_quads`: its probability, or, for a half of a quad
    /// sampled whole from the receiver, the probability of the node above
    /// the halves and the quad's sectors.
    #[inline]
    pub fn pmf_whole(
        &self,
        p: Vec3,
        n: Vec3,
        light: u32,
        whole_quads: bool,
        memo: &mut LightMemo,
    ) -> Selected {
        let Some(&trail) = self.trail.get(light as usize) else {
            return Selected::Light(0.0);
        };
        if trail == u64::MAX || self.nodes.is_empty() {
            return Selected::Light(0.0);
        }
        let mut bits = trail;
        let mut pmf = 1.0f32;
        let mut i = 0usize;
        let mut truncatable = false; // as in `sample`
        loop {
            let node = &self.nodes[i];
            if node.is_leaf {
                if i > 0 || self.query[i].importance(p, n) > 0.0 {
                    return Selected::Light(pmf);
                }
                return Selected::Light(0.0);
            }
            if truncatable && self.truncates(i, p) {
                return Selected::Light(pmf * self.power_share_in(i, light));
            }
            if whole_quads && node.quad != NO_QUAD && self.whole_quad(i, p, n, memo).is_some() {
                return Selected::WholeQuad {
                    node: i as u32,
                    pmf,
                };
            }
            if node.four {
                let (grandchildren, decision) =
                    (self.grandchildren(i), self.four_way(i, p, n, memo));
                let Some(decision) = decision else {
                    return Selected::Light(0.0);
                };
                // Two bits of the trail: the child, then its child.
                let k = 2 * (bits & 1) as usize + ((bits >> 1) & 1) as usize;
                truncatable |= decision.opens_truncation(pmf, k);
                pmf *= decision.p[k];
                i = grandchildren[k];
                bits >>= 2;
                continue;
            }
            let (l, r) = (i + 1, node.child_or_light as usize);
            let (cl, cr) = self.child_importances(l, r, p, n, memo);
            let total = cl + cr;
            if !(total > 0.0) {
                return Selected::Light(0.0);
            }
            let pl = cl / total;
            truncatable |= opens_truncation(pmf, pl);
            if bits & 1 == 0 {
                pmf *= pl;
                i = l;
            } else {
                pmf *= 1.0 - pl;
                i = r;
            }
            bits >>= 1;
        }
    }

    /// Give the tree the vertices and Φ/A of its triangle lights (indexed by
    /// light; `None` for other kinds). Then a choice between two sibling
    /// leaves that are both triangles uses their radiance × projected solid
    /// angle from the receiver instead of their bounds: the two triangles of
    /// a quad lamp share one bounding box and one normal, so their bounds
    /// give each 1/2 wherever the receiver is, while under a large lamp one
    /// of them can send 97 % of the light (a relative variance of 0.9 in
    /// NEE). Sampling and [`LightBvh::pmf`] both use it.
    pub fn set_triangles(&mut self, triangles: Vec<Option<([Vec3; 3], f32)>>) {
        self.triangles = triangles
            .into_iter()
            .map(|t| {
                t.map(|(v, phi_per_area)| LeafTriangle { v, phi_per_area })
                    .filter(|t| t.phi_per_area > 0.0 && t.phi_per_area.is_finite())
            })
            .collect();
        // The quad halves: sibling triangle leaves in one plane (to a
        // relative 1e-5: a choice's probabilities, not its correctness,
        // depend on it) with one radiance.
        self.twin = vec![false; self.nodes.len()];
        for (i, node) in self.nodes.iter().enumerate() {
            let (l, r) = (i + 1, node.child_or_light as usize);
            let (Some(nl), Some(nr)) = (self.nodes.get(l), self.nodes.get(r)) else {
                continue;
            };
            if node.is_leaf || !nl.is_leaf || !nr.is_leaf {
                continue;
            }
            let tri = |j: u32| self.triangles.get(j as usize).copied().flatten();
            if let (Some(a), Some(b)) = (tri(nl.child_or_light), tri(nr.child_or_light)) {
                // A triangle leaf's cone axis is its unit normal.
                let (na, nb) = (self.bounds[l].w, self.bounds[r].w);
                let scale = (a.v.iter().chain(&b.v))
                    .fold(f32::MIN_POSITIVE, |m, v| m.max(v.abs().max_element()));
                let coplanar = na.dot(nb).abs() > 1.0 - 1e-5
                    && b.v
                        .iter()
                        .all(|&v| (v - a.v[0]).dot(na).abs() <= 1e-5 * scale);
                self.twin[l] = coplanar && a.phi_per_area == b.phi_per_area;
            }
        }
        // The twins that form a convex quad, to be sampled whole.
        self.quads.clear();
        for i in 0..self.nodes.len() {
            self.nodes[i].quad = NO_QUAD;
            let l = i + 1;
            if self.nodes[i].is_leaf || !self.twin.get(l).copied().unwrap_or(false) {
                continue;
            }
            let r = self.nodes[i].child_or_light as usize;
            let halves = [self.nodes[l].child_or_light, self.nodes[r].child_or_light];
            let tri = |j: u32| self.triangles.get(j as usize).copied().flatten();
            let (Some(a), Some(b)) = (tri(halves[0]), tri(halves[1])) else {
                continue;
            };
            if let Some(corners) = convex_quad(a.v, b.v) {
                let centroid = (corners[0] + corners[1] + corners[2] + corners[3]) * 0.25;
                let r2 = corners
                    .iter()
                    .map(|&c| c.distance_squared(centroid))
                    .fold(0.0, f32::max);
                let normal = (corners[2] - corners[0])
                    .cross(corners[3] - corners[1])
                    .normalize_or_zero();
                let mut edge2 = 0.0f32;
                for j in 0..4 {
                    for k in j + 1..4 {
                        edge2 = edge2.max(corners[j].distance_squared(corners[k]));
                    }
                }
                self.nodes[i].quad = self.quads.len() as u32;
                self.quads.push(QuadLamp {
                    corners,
                    centroid,
                    r2,
                    normal,
                    edge2,
                    halves,
                });
            }
        }
    }

    /// The quad lamp below node `node` as [`Chosen`] (`whole_quad`) and
    /// [`Selected::WholeQuad`] name it, from the receiver (`p`, `n`) they
    /// were asked for: its halves' light indices (left leaf first), and the
    /// normal of the hemisphere sampled and the quad's sectors (kept in
    /// `memo`, which the descent filled); `None` for a node that is not
    /// sampled whole from there.
    #[inline]
    pub fn whole_quad_at<'m>(
        &self,
        node: u32,
        p: Vec3,
        n: Vec3,
        memo: &'m mut LightMemo,
    ) -> Option<([u32; 2], &'m (Vec3, CosineSectors))> {
        let i = node as usize;
        let quad = self.nodes.get(i)?.quad;
        let seen = self.whole_quad(i, p, n, memo)?;
        Some((self.quads[quad as usize].halves, seen))
    }

    /// Whether the quad lamp below interior node `i` is sampled whole from
    /// the receiver (`p`, unit normal `n`), and then the normal of the
    /// hemisphere sampled and the quad's sectors (module docs, "Whole
    /// quads"), by the rules of `LightSampler::cosine_decision` for one
    /// triangle:
    /// - the quad wholly above the receiver's plane (on either side, each
    ///   corner by the margin [`crate::COSINE_MIN_ELEVATION`]), of angular
    ///   size at least [`crate::COSINE_MIN_ANGULAR_SIZE_WHOLE`] and form
    ///   factor at least [`crate::MIN_COSINE_FORM_FACTOR`], about the
    ///   normal facing it;
    /// - else its part on `n`'s side, clipped at the receiver's horizon,
    ///   with form factor at least [`crate::MIN_CLIPPED_COSINE_FORM_FACTOR`],
    ///   unless the receiver is near the quad's plane (closer than
    ///   [`crate::MIN_PLANE_DISTANCE`] of its longest diagonal or side).
    ///
    /// A pure function of the node and the receiver, so the descents and
    /// `pmf_whole` agree; kept in `memo`.
    #[inline(always)]
    fn whole_quad<'m>(
        &self,
        i: usize,
        p: Vec3,
        n: Vec3,
        memo: &'m mut LightMemo,
    ) -> Option<&'m (Vec3, CosineSectors)> {
        let q = self.quads.get(self.nodes[i].quad as usize)?;
        // The cheap exit first, as `LightSampler::cosine_decision` takes it
        // (a small quad lamp, the usual one, goes no further): (r/d)² < s
        // without the division (s < 1, so d > r).
        let d2 = p.distance_squared(q.centroid);
        if q.r2 < crate::COSINE_MIN_ANGULAR_SIZE * d2 || n == Vec3::ZERO {
            return None;
        }
        memo.whole_quad(i as u32, p, n, || Self::whole_quad_seen(q, d2, p, n))
    }

    /// [`LightBvh::whole_quad`]'s answer past its cheap exit, not kept; `d2`
    /// is the squared distance from `p` to the quad's centroid.
    #[inline(never)]
    fn whole_quad_seen(q: &QuadLamp, d2: f32, p: Vec3, n: Vec3) -> Option<(Vec3, CosineSectors)> {
        let size = crate::sphere_angular_size(q.r2, d2);
        let up = crate::facing_normal_towards(q.centroid, p, n);
        if points_above_plane(&q.corners, p, up, crate::COSINE_MIN_ELEVATION) {
            if size < crate::COSINE_MIN_ANGULAR_SIZE_WHOLE {
                return None;
            }
            let sectors = CosineSectors::new_quad(q.corners, p, up)?;
            return (sectors.phi >= crate::MIN_COSINE_FORM_FACTOR * PI).then_some((up, sectors));
        }
        let h = q.normal.dot(p - q.corners[0]);
        if crate::plane_distance_at(h, q.edge2) != crate::PlaneDistance::Far {
            return None;
        }
        let sectors = CosineSectors::new_clipped_quad(q.corners, p, n)?;
        (sectors.phi >= crate::MIN_CLIPPED_COSINE_FORM_FACTOR * PI).then_some((n, sectors))
    }

    /// The four grandchildren of a node that decides four ways, in
    /// [`FourWay`]'s order.
    #[inline(always)]
    fn grandchildren(&self, i: usize) -> [usize; 4] {
        let (l, r) = (i + 1, self.nodes[i].child_or_light as usize);
        [
            l + 1,
            self.nodes[l].child_or_light as usize,
            r + 1,
            self.nodes[r].child_or_light as usize,
        ]
    }

    /// The decision among the four [`LightBvh::grandchildren`] of node `i`
    /// for the receiver (`p`, `n`) by their bounds' importances (through
    /// `memo`); `None` when none has a positive importance there.
    ///
    /// The grandchildren are not returned with it: this function is not
    /// inlined, and the caller's 16-byte read of the returned array
    /// straddled the 8-byte stores that wrote it, a failed store-to-load
    /// forward (about 1 % of the Veach and 300-light profiles).
    #[inline]
    fn four_way(&self, i: usize, p: Vec3, n: Vec3, memo: &mut LightMemo) -> Option<FourWay> {
        let (l, r) = (i + 1, self.nodes[i].child_or_light as usize);
        let imp = match memo.cached_grandchild_importances(i, p, n) {
            Some(v) => v,
            None => {
                let v = self.pairs[l].importances_with(&self.pairs[r], p, n);
                memo.keep_grandchild_importances(i, p, n, v);
                v
            }
        };
        FourWay::new(imp)
    }

    /// Importances of the children `l`, `r` of an interior node: their
    /// bounds' ([`QueryBounds::importance`]), refined by the triangles
    /// themselves when both are triangle leaves (see `set_triangles`), or
    /// their powers when they are a quad's halves looking small (module
    /// docs, "Quad halves"); through `memo`.
    #[inline]
    fn child_importances(
        &self,
        l: usize,
        r: usize,
        p: Vec3,
        n: Vec3,
        memo: &mut LightMemo,
    ) -> (f32, f32) {
        let (ql, qr) = (&self.query[l], &self.query[r]);
        // A quad's two halves, both looking small: by power (module docs,
        // "Quad halves"); cheaper than the memo's lookup, so before it.
        if self.twin.get(l).copied().unwrap_or(false)
            && ql.r2 < TWIN_POWER_ANGULAR_SIZE * p.distance_squared(ql.centroid)
            && qr.r2 < TWIN_POWER_ANGULAR_SIZE * p.distance_squared(qr.centroid)
        {
            return (ql.phi, qr.phi);
        }
        if let Some(v) = memo.cached_child_importances(l, p, n) {
            return v;
        }
        let v = 'refined: {
            // Node `l − 1` is the parent: the left child follows it.
            let pair = &self.pairs[l - 1];
            let inside = if pair.both_triangles {
                ql.importance_inside(p, n).zip(qr.importance_inside(p, n))
            } else {
                None
            };
            let (cl, cr) = inside.unwrap_or_else(|| pair.importances(p, n));
            let (nl, nr) = (&self.nodes[l], &self.nodes[r]);
            if nl.is_leaf && nr.is_leaf && cl > 0.0 && cr > 0.0 {
                let tri = |i: u32| self.triangles.get(i as usize).copied().flatten();
                if let (Some(a), Some(b)) = (tri(nl.child_or_light), tri(nr.child_or_light)) {
                    let (sa, sb) = (crate::angular_size(a.v, p), crate::angular_size(b.v, p));
                    // Only where a triangle looks large: far away the bounds
                    // are close to exact and the projected solid angles not
                    // worth their cost.
                    if sa.max(sb) >= crate::MIN_SPHERICAL_ANGULAR_SIZE {
                        let (la, lb) = (nl.child_or_light, nr.child_or_light);
                        let (side_a, side_b) = (a.seen_from(p, n), b.seen_from(p, n));
                        // The triangles' sectors go through the memo.
                        let el = a.importance(la, sa, side_a, p, memo);
                        let er = b.importance(lb, sb, side_b, p, memo);
                        if el > 0.0 && er > 0.0 {
                            break 'refined (el, er);
                        }
                    }
                }
            }
            (cl, cr)
        };
        memo.keep_child_importances(l, p, n, v);
        v
    }

    /// Number of nodes.
    pub fn num_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Depth of the deepest leaf (0 for a single light).
    pub fn depth(&self) -> u32 {
        fn rec(t: &LightBvh, i: usize) -> u32 {
            let n = &t.nodes[i];
            if n.is_leaf {
                0
            } else {
                1 + rec(t, i + 1).max(rec(t, n.child_or_light as usize))
            }
        }
        if self.nodes.is_empty() {
            0
        } else {
            rec(self, 0)
        }
    }
}

/// Further 24-bit uniforms for the descent, from the bits of `u` (SplitMix64).
struct Stream(u64);

impl Stream {
    #[inline]
    fn new(u: Vec2) -> Stream {
        Stream(((u.x.to_bits() as u64) << 32) | u.y.to_bits() as u64)
    }
    /// The next 64 bits (SplitMix64).
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A 24-bit uniform on [0, 1).
    #[inline]
    fn next(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
    /// A 53-bit uniform on [0, 1).
    #[inline]
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Per-bucket bounds for the build cost, without a cone union per item
/// (which costs trigonometry): one pass sums power, boxes and axes
/// (two-sided axes flipped to the bucket's first).
fn bucket_bounds(
    items: &[(u32, LightBounds)],
    bucket_of: impl Fn(&LightBounds) -> usize,
    bucket: &mut Vec<u8>,
) -> [Option<LightBounds>; BUCKETS] {
    let mut acc: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
    let mut first_w = [Vec3::ZERO; BUCKETS];
    let mut count = [0u32; BUCKETS];
    bucket.clear();
    for (_, b) in items {
        let k = bucket_of(b);
        bucket.push(k as u8);
        count[k] += 1;
        match &mut acc[k] {
            None => {
                first_w[k] = b.w;
                acc[k] = Some(LightBounds {
                    cos_theta_o: 1.0,
                    ..*b
                });
            }
            Some(a) => {
                let w = if b.two_sided && b.w.dot(first_w[k]) < 0.0 {
                    -b.w
                } else {
                    b.w
                };
                a.lo = a.lo.min(b.lo);
                a.hi = a.hi.max(b.hi);
                a.w += w;
                a.phi += b.phi;
                a.cos_theta_e = a.cos_theta_e.min(b.cos_theta_e);
                a.two_sided |= b.two_sided;
            }
        }
    }
    // The cone's spread from the mean resultant length |Σw|/count: an
    // estimate for the build cost only (node bounds are exact unions).
    for (a, &c) in acc.iter_mut().zip(&count) {
        if let Some(a) = a {
            let len = a.w.length();
            a.w = if len > 0.0 { a.w / len } else { Vec3::Z };
            a.cos_theta_o = if c > 0 {
                (len / c as f32).min(1.0)
            } else {
                1.0
            };
        }
    }
    acc
}

/// The centroid box and the position box of a set of lights.
#[derive(Clone, Copy, Debug)]
struct Boxes {
    clo: Vec3,
    chi: Vec3,
    lo: Vec3,
    hi: Vec3,
}

impl Boxes {
    const EMPTY: Boxes = Boxes {
        clo: Vec3::INFINITY,
        chi: Vec3::NEG_INFINITY,
        lo: Vec3::INFINITY,
        hi: Vec3::NEG_INFINITY,
    };

    #[inline(always)]
    fn add(&mut self, b: &LightBounds) {
        let c = b.centroid();
        self.clo = self.clo.min(c);
        self.chi = self.chi.max(c);
        self.lo = self.lo.min(b.lo);
        self.hi = self.hi.max(b.hi);
    }
}

/// Partition `items` (≥ 2) and return the split index in 1..len (and the
/// two sides' [`Boxes`] when they were gathered on the way): the
/// minimum of pbrt-v4's surface-area-orientation cost over 12 buckets per
/// axis for large nodes; the median of the longest centroid axis for small
/// ones, deep ones, or when no bucket split exists.
fn split(
    items: &mut [(u32, LightBounds)],
    depth: u32,
    boxes: Option<Boxes>,
) -> (usize, Option<Boxes>, Option<Boxes>) {
    let n = items.len();
    let Boxes { clo, chi, lo, hi } = boxes.unwrap_or_else(|| {
        let mut b = Boxes::EMPTY;
        items.iter().for_each(|(_, it)| b.add(it));
        b
    });
    let ext = chi - clo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let median = |items: &mut [(u32, LightBounds)], axis: usize| {
        let mid = items.len() / 2;
        items.select_nth_unstable_by(mid, |a, b| {
            a.1.centroid()[axis]
                .total_cmp(&b.1.centroid()[axis])
                .then(a.0.cmp(&b.0))
        });
        (mid, None, None)
    };
    if n <= SMALL_NODE || depth >= MAX_COST_DEPTH || !(ext.max_element() > 0.0) {
        return median(items, axis);
    }
    // Node bounds (for Kr) as a box.
    let diag = hi - lo;
    let mut best = (f32::INFINITY, 0usize, 0usize);
    // Each item's bucket, computed once for the cost and the partition.
    let mut bucket: Vec<u8> = Vec::with_capacity(n);
    // Binned along the longest centroid axis only (pbrt-v4 tries all three;
    // one axis keeps the build of 1 M lights well under a second).
    for dim in [axis] {
        let (c0, e) = (clo[dim], ext[dim]);
        let bucket_of = |b: &LightBounds| {
            let t = (b.centroid()[dim] - c0) / e;
            ((t * BUCKETS as f32) as usize).min(BUCKETS - 1)
        };
        let buckets = bucket_bounds(items, bucket_of, &mut bucket);
        let kr = diag.max_element() / diag[dim].max(f32::MIN_POSITIVE);
        let cost = |b: &Option<LightBounds>| {
            b.map_or(0.0, |b| b.phi * b.m_omega() * kr * b.surface_area())
        };
        // Prefix/suffix unions: cost of splitting after bucket i.
        let mut below: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
        let mut acc: Option<LightBounds> = None;
        for i in 0..BUCKETS {
            if let Some(b) = &buckets[i] {
                acc = Some(acc.map_or(*b, |a| a.union(b)));
            }
            below[i] = acc;
        }
        let mut acc: Option<LightBounds> = None;
        for i in (1..BUCKETS).rev() {
            if let Some(b) = &buckets[i] {
                acc = Some(acc.map_or(*b, |a| a.union(b)));
            }
            if below[i - 1].is_none() || acc.is_none() {
                continue;
            }
            let c = cost(&below[i - 1]) + cost(&acc);
            if c < best.0 {
                best = (c, dim, i);
            }
        }
    }
    if !best.0.is_finite() {
        return median(items, axis);
    }
    let (_, _, split_bucket) = best;
    // Stable-order partition (deterministic): the left side compacted in
    // place, the right side through a buffer. When every item lands on one
    // side the order is unchanged.
    // The children's boxes are gathered on the way (min / max: exact in
    // any order).
    let mut right: Vec<(u32, LightBounds)> = Vec::with_capacity(n);
    let mut mid = 0;
    let (mut lb, mut rb) = (Boxes::EMPTY, Boxes::EMPTY);
    for i in 0..n {
        if (bucket[i] as usize) < split_bucket {
            lb.add(&items[i].1);
            items[mid] = items[i];
            mid += 1;
        } else {
            rb.add(&items[i].1);
            right.push(items[i]);
        }
    }
    items[mid..].copy_from_slice(&right);
    if mid == 0 || mid == n {
        return median(items, axis);
    }
    (mid, Some(lb), Some(rb))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A four-way decision picks each grandchild for the share of [0, 1)
    /// its probability gives it (exactly, over a grid of u), never one of
    /// zero probability (leading, middle or trailing, even at u's end),
    /// and rescales u within the share to [0, 1) in order.
    #[test]
    fn four_way_choice_follows_its_probabilities() {
        let cases = [
            [1.0, 2.0, 3.0, 4.0],
            [0.0, 2.0, 0.0, 4.0],
            [3.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 5.0],
            [7.0, 0.0, 0.0, 0.0],
            [1e-30, 1.0, 1.0, 0.0],
        ];
        const N: usize = 100_000;
        for imp in cases {
            let decision = FourWay::new(Vec4::from_array(imp)).expect("positive");
            let mut count = [0usize; 4];
            let mut last_rest = [-1.0f64; 4];
            let grid = (0..N).map(|j| (j as f64 + 0.5) / N as f64);
            for u in [0.0].into_iter().chain(grid).chain([ONE_MINUS_EPSILON_F64]) {
                let (k, rest) = decision.choose(u);
                assert!(decision.p[k] > 0.0, "{imp:?} u {u}: picked {k}");
                assert!((0.0..1.0).contains(&rest), "{imp:?} u {u}: rest {rest}");
                assert!(rest >= last_rest[k], "{imp:?} u {u}: rest out of order");
                last_rest[k] = rest;
                count[k] += 1;
            }
            for (k, &c) in count.iter().enumerate() {
                let share = c as f64 / (N + 2) as f64;
                assert!(
                    (share - decision.p[k] as f64).abs() <= 3.0 / N as f64,
                    "{imp:?}: lane {k} share {share} vs {}",
                    decision.p[k]
                );
            }
        }
        assert!(FourWay::new(Vec4::ZERO).is_none());
        assert!(
            FourWay::new(Vec4::splat(f32::MAX)).is_none(),
            "overflowing total"
        );
    }

    /// The dithered coordinate stays in its 2^-23 cell (so strata keep their
    /// points), below 1, and spans the whole cell as the jitter does.
    #[test]
    fn dithered_unit_fills_its_cell() {
        let cell = 1.0 / (1u64 << 23) as f64;
        let grid24 = 1.0 / (1u64 << 24) as f32;
        for u in [
            0.0,
            grid24,
            2.0 * grid24,
            3.0 * grid24,
            0.25,
            0.5 + grid24,
            0.7,
            ONE_MINUS_EPSILON,
        ] {
            let lo = (u as f64 / cell).floor() * cell;
            for jitter in [0.0, 1e-9, 0.5, ONE_MINUS_EPSILON_F64] {
                let d = dithered_unit(u, jitter);
                assert!(
                    (lo..lo + cell).contains(&d) && d < 1.0,
                    "{u} {jitter} -> {d}"
                );
                assert!(
                    ((d - lo) / cell - jitter).abs() < 1e-6,
                    "{u} {jitter} -> {d}"
                );
            }
        }
        assert_eq!(unit_f32(ONE_MINUS_EPSILON_F64), ONE_MINUS_EPSILON);
        assert_eq!(unit_f32(0.0), 0.0);
    }
}
