//! Emissive-triangle lights for lumis ([`Light`]), their selection
//! ([`LightSampler`]: the seed's power alias tables or a light BVH) and the
//! sampling of a light from a shading point, each beside its density.
//! Punctual lights and the environment are `lumis-scene`'s
//! (`all_lights::LightEntry`), whose one selector chooses among them and
//! this crate's triangles (as one entry).
//!
//! Layering: `lumis-sampling` ← `lumis-geometry`, `lumis-materials` ←
//! **`lumis-lights`** ← `lumis-scene` ← `lumis-integrators`.
//!
//! # Densities
//! [`LightSampler::sample`] returns a [`LightSample`] whose `pdf` is the
//! **solid-angle** density of `wi` at the shading point, selection
//! probability included (for delta lights: the selection probability alone).
//! [`LightSampler::pdf_triangle_hit`] gives the same density for a point that
//! a BSDF-sampled ray hit, so MIS weights both strategies with exactly the
//! densities they use. Every call takes the [`LightOptions`] of the render.
//!
//! # Emission
//! Triangle radiance is the scene's business (materials, emissive
//! textures): `sample` leaves `radiance` at zero for triangles and
//! `lumis-scene` fills it.

#![warn(clippy::all)]
// `!(x > 0.0)` is deliberate: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_materials::{Material, Rgb};
use lumis_sampling::projected_triangle::{
    CosineSectors, cosine_in_triangle_pdf, sample_cosine_in_quad, sample_cosine_in_triangle,
    triangle_above_plane,
};
use lumis_sampling::spherical_triangle::{
    bilinear_pdf, cosine_warp_weights, in_f64, invert_spherical_triangle_sample, sample_bilinear,
    sample_spherical_triangle, triangle_solid_angle,
};
use lumis_sampling::triangle::{sample_triangle, sample_triangle_low_distortion};

pub mod bvh;
pub mod memo;
pub mod options;
pub mod power;

pub use bvh::{Chosen, LightBounds, LightBvh, PairQuery, QueryBounds, Selected};
pub use memo::LightMemo;
pub use options::{LightOptions, LightSampling, LightSelection, ParseLightOptionError};
pub use power::PowerSelector;

/// Rec. 709 luminance of a linear RGB colour.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Radiant power Φ = π · A · 2 · lum(L_e) of a two-sided emitting triangle of
/// area `area` and radiance `le`, in f64. Negative or non-finite results are 0.
#[inline]
pub fn triangle_power(area: f32, le: Rgb) -> f64 {
    let phi = std::f64::consts::PI * area as f64 * 2.0 * luminance(le) as f64;
    if phi.is_finite() && phi > 0.0 {
        phi
    } else {
        0.0
    }
}

/// One light of this crate: plain data, matched in hot paths. Only
/// emissive triangles: lumis-scene's `all_lights` holds the other kinds.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// An emissive triangle of the mesh (its radiance is its material's emission).
    Triangle {
        /// Triangle index in the mesh.
        prim: u32,
    },
}

/// The point a light is sampled from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingPoint {
    /// Position, world space.
    pub p: Vec3,
    /// Conservative absolute error bound of `p`.
    pub p_error: Vec3,
    /// Unit geometric normal, or `Vec3::ZERO` for "no surface".
    pub n: Vec3,
    /// Unit shading normal, or `Vec3::ZERO`. With `cos_warp` it must point
    /// to the side light can reach the receiver from (wo's side:
    /// lumis-integrators counts a light sample on the other side as 0): a
    /// triangle that crosses the receiver's plane is sampled on that side
    /// only (see [`MIN_CLIPPED_COSINE_FORM_FACTOR`]).
    pub ns: Vec3,
    /// The receiver is not a delta surface: the cosine warp may be used.
    pub cos_warp: bool,
}

impl ShadingPoint {
    /// A point with no surface (no normal, no cosine warp).
    pub fn at(p: Vec3) -> ShadingPoint {
        ShadingPoint {
            p,
            p_error: Vec3::ZERO,
            n: Vec3::ZERO,
            ns: Vec3::ZERO,
            cos_warp: false,
        }
    }
}

/// A light sample seen from a [`ShadingPoint`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the shading point towards the light.
    pub wi: Vec3,
    /// Distance to the light point; `f32::INFINITY` for directional/environment.
    pub dist: f32,
    /// Point on the light (triangle), or the punctual light's position.
    pub p: Vec3,
    /// Conservative absolute error bound of `p`.
    pub p_error: Vec3,
    /// Unit geometric normal of the light point (two-sided triangles); ZERO for punctual.
    pub n: Vec3,
    /// Emitted radiance towards the shading point (triangles: filled by the
    /// scene; punctual: the incident term I/d²; environment: its radiance).
    pub radiance: Rgb,
    /// Solid-angle density of `wi`, selection included; for delta lights the
    /// selection probability.
    pub pdf: f32,
    /// Delta light: no MIS weight, BSDF sampling never hits it.
    pub is_delta: bool,
    /// Index into [`LightSampler::lights`].
    pub light: u32,
    /// The emissive triangle, or `u32::MAX`.
    pub prim: u32,
}

/// A point sampled uniformly by area on a triangle chosen by power: the
/// seed's light sample, kept for the tests and tools that use it directly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaSample {
    /// Point on the light, world space.
    pub p: Vec3,
    /// Conservative absolute error bound of `p` (for robust ray spawning).
    pub p_error: Vec3,
    /// Unit geometric normal of the triangle (emission is two-sided).
    pub n: Vec3,
    /// The emitting triangle; its radiance is the emission of its material.
    pub prim: u32,
    /// Density of `p` with respect to area, p_obj · p_tri / A.
    pub pdf_area: f32,
}

/// A sampled point on a triangle light as seen from the receiver: what
/// every point-sampling strategy computes before its density.
#[derive(Clone, Copy, Debug)]
struct LightPoint {
    p: Vec3,
    p_error: Vec3,
    /// Unit direction from the receiver, the distance and its square.
    wi: Vec3,
    dist: f32,
    dist_sq: f32,
}

impl LightPoint {
    /// The point at barycentrics `bary` of triangle `prim`, seen from
    /// `from`; `None` where it coincides with `from` or is not finite.
    #[inline]
    fn new(mesh: &TriangleMesh, prim: u32, bary: Vec3, from: Vec3) -> Option<LightPoint> {
        let (p, p_error) = mesh.point_and_error(prim, bary);
        let d = p - from;
        let dist_sq = d.length_squared();
        if !(dist_sq > 0.0) || !dist_sq.is_finite() {
            return None;
        }
        let dist = dist_sq.sqrt();
        Some(LightPoint {
            p,
            p_error,
            wi: d / dist,
            dist,
            dist_sq,
        })
    }

    /// The light sample of this point of triangle light `light` = `prim`
    /// (unit normal `n`) with solid-angle density `pdf`; `None` unless the
    /// density is positive and finite.
    #[inline]
    fn sample(self, n: Vec3, pdf: f32, light: u32, prim: u32) -> Option<LightSample> {
        (pdf > 0.0 && pdf.is_finite()).then_some(LightSample {
            wi: self.wi,
            dist: self.dist,
            p: self.p,
            p_error: self.p_error,
            n,
            radiance: Vec3::ZERO,
            pdf,
            is_delta: false,
            light,
            prim,
        })
    }
}

/// Light selection and sampling over all lights of a scene.
#[derive(Clone, Debug, Default)]
pub struct LightSampler {
    lights: Vec<Light>,
    /// Φ per light (W).
    power: Vec<f64>,
    /// Per light: unit geometric normal of a triangle light (ZERO otherwise).
    normal: Vec<Vec3>,
    /// Per light: area of a triangle light (`TriangleMesh::area`), kept:
    /// area sampling's density needs it per sample, and recomputing it was
    /// 2.5 % of the instructions of an MIS render of the small-light box.
    area: Vec<f32>,
    /// Per light: the centroid of a triangle light and the squared radius
    /// of its bounding sphere about it, [`angular_size`]'s (same
    /// operations, so the same bits), kept: each light sample asks for the
    /// angular size up to three times (cosine sampling, point sampling, the
    /// density of a BSDF ray that hits the light).
    bounding_sphere: Vec<(Vec3, f32)>,
    /// Per light: area density p_obj · p_tri / A of power selection + area
    /// sampling (0 for non-triangles).
    pdf_area: Vec<f32>,
    /// Per triangle of the mesh: its light index, `u32::MAX` for non-emitters.
    light_of_prim: Vec<u32>,
    power_sel: PowerSelector,
    /// Light BVH over the lights.
    bvh: LightBvh,
    num_emissive_triangles: usize,
}

/// Smallest solid angle (sr) sampled as a spherical triangle; below it the
/// f32 construction loses accuracy and area sampling is used (pbrt-v4: 3e-4).
/// Measured: see `threshold_sweep` in lumis-sampling's tests.
pub const MIN_SPHERICAL_SOLID_ANGLE: f32 = 3e-4;
/// Largest solid angle (sr) sampled as a spherical triangle; above it (a
/// triangle filling nearly a hemisphere) Arvo's construction is unstable
/// (pbrt-v4: 6.22).
pub const MAX_SPHERICAL_SOLID_ANGLE: f32 = 6.22;
/// Points closer to a triangle's plane than this fraction of its longest
/// edge sample its spherical triangle in f64
/// (`lumis_sampling::spherical_triangle::in_f64`), down to
/// [`MIN_PLANE_DISTANCE_F64`]: seen from there it is a sliver the f32
/// construction cannot follow (at 1e-5 of an edge its samples are far off
/// their density), and area sampling, the fallback before, has unbounded
/// variance there.
pub const MIN_PLANE_DISTANCE: f32 = 1e-2;
/// Points closer to a triangle's plane than this fraction of its longest
/// edge sample it by area. There the light point's f32 rounding (about 1e-7
/// of the coordinates) is no longer small against the distance from a
/// receiver beside the triangle's edge to the points it sees most of the
/// triangle through, so the directions drawn stop following their density
/// (measured: solid angle 4 % high at 3.5e-7 of an edge beside the edge of
/// a lamp, exact at 1.1e-6; `lumis-lights` tests `cosine.rs`); and the light
/// there is at most a grazing cos θ_y = h/d of it.
pub const MIN_PLANE_DISTANCE_F64: f32 = 1e-6;
/// Smallest form factor F = Φ/π (the fraction of cosine-weighted
/// directions that reach the triangle) at which a triangle wholly above a
/// receiver is sampled by the receiver's cosine instead of as a spherical
/// triangle (`lumis_sampling::projected_triangle`): there the bilinear warp
/// no longer follows the cosine (a lamp filling the sky of the point under
/// it), while cosine directions hit the triangle often enough. Measured on
/// the large-light scene: see the note of issue 13.
pub const MIN_COSINE_FORM_FACTOR: f32 = 0.2;
/// [`MIN_COSINE_FORM_FACTOR`] for a triangle that crosses the receiver's
/// plane (a lamp seen from the side of a sphere under it), cosine-sampled on
/// the side of [`ShadingPoint::ns`] with the Φ of its part there: the
/// spherical triangle would spend samples below the horizon, and its
/// bilinear warp cannot follow a cosine that changes sign inside it.
/// Measured on a vertical receiver under the huge-lamp scene's lamp: the
/// relative standard deviation of one light sample fell from 1.29 (BSDF
/// sampling: 1.13) to 0.05.
pub const MIN_CLIPPED_COSINE_FORM_FACTOR: f32 = 0.05;
/// Smallest (r/d)² (the triangle's bounding sphere about its centroid, seen
/// from the receiver; see [`angular_size`]) at which solid-angle sampling
/// uses the spherical triangle; smaller triangles are sampled by area. There
/// the density over the triangle, d²/|cos θ_y|, varies by a few per cent
/// (r/d < 0.2): measured on the small-light Cornell box, the spherical
/// construction and its MIS inverse cost twice the time per ray of area
/// sampling for 1.3 % less relMSE at equal rays.
pub const MIN_SPHERICAL_ANGULAR_SIZE: f32 = 0.04;

/// Below this angular size (r/d)² (see [`angular_size`]) no triangle is
/// cosine-sampled: F ≤ Ω/π ≤ 2(1 − √(1 − s)) for s = (r/d)² of the bounding
/// sphere, so F ≥ [`MIN_CLIPPED_COSINE_FORM_FACTOR`] = 0.05 needs s ≥ 0.049.
pub const COSINE_MIN_ANGULAR_SIZE: f32 = 0.049;

/// The same bound for a triangle wholly above the receiver's plane:
/// F ≥ [`MIN_COSINE_FORM_FACTOR`] = 0.2 needs s ≥ 0.19.
pub const COSINE_MIN_ANGULAR_SIZE_WHOLE: f32 = 0.19;

/// (r/d)² of triangle `v` seen from `p`: r the radius of the sphere about its
/// centroid through the farthest vertex, d the distance to that centroid;
/// +∞ inside the sphere. An upper bound of the triangle's angular size:
/// Ω ≤ 2π(1 − √(1 − (r/d)²)).
#[inline]
pub fn angular_size(v: [Vec3; 3], p: Vec3) -> f32 {
    let (c, r2) = bounding_sphere(v);
    sphere_angular_size(r2, c.distance_squared(p))
}

/// The sphere [`angular_size`] bounds triangle `v` by: its centroid and the
/// largest squared distance of a vertex from it.
#[inline]
fn bounding_sphere(v: [Vec3; 3]) -> (Vec3, f32) {
    let c = (v[0] + v[1] + v[2]) * (1.0 / 3.0);
    let r2 = c
        .distance_squared(v[0])
        .max(c.distance_squared(v[1]))
        .max(c.distance_squared(v[2]));
    (c, r2)
}

/// (r/d)² of a sphere of squared radius `r2` whose centre is `d2` (squared)
/// away; +∞ from inside it (see [`angular_size`]).
#[inline]
pub(crate) fn sphere_angular_size(r2: f32, d2: f32) -> f32 {
    if d2 > r2 { r2 / d2 } else { f32::INFINITY }
}

/// `n` or `−n`, whichever faces the centroid of triangle `v` from `p`: the
/// side of the receiver's plane a (two-sided) receiver sees the triangle on.
#[inline]
pub(crate) fn facing_normal(v: [Vec3; 3], p: Vec3, n: Vec3) -> Vec3 {
    facing_normal_towards((v[0] + v[1] + v[2]) * (1.0 / 3.0), p, n)
}

/// `n` or `−n`, whichever faces the point `c` from `p`.
#[inline]
pub(crate) fn facing_normal_towards(c: Vec3, p: Vec3, n: Vec3) -> Vec3 {
    if n.dot(c - p) >= 0.0 { n } else { -n }
}

/// Where `p` lies from the plane of triangle `v` (unit normal `n`), in
/// units of the triangle's longest edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PlaneDistance {
    /// At least [`MIN_PLANE_DISTANCE`].
    Far,
    /// Below [`MIN_PLANE_DISTANCE`], where the spherical triangle becomes a
    /// sliver the f32 construction cannot follow, but at least
    /// [`MIN_PLANE_DISTANCE_F64`].
    Near,
    /// Below [`MIN_PLANE_DISTANCE_F64`] (or NaN).
    On,
}

/// [`PlaneDistance`] of `p` from triangle `v`.
#[inline]
fn plane_distance(v: [Vec3; 3], n: Vec3, p: Vec3) -> PlaneDistance {
    let edge = (v[1] - v[0])
        .length_squared()
        .max((v[2] - v[1]).length_squared())
        .max((v[0] - v[2]).length_squared());
    plane_distance_at(n.dot(p - v[0]), edge)
}

/// [`PlaneDistance`] of a point at signed height `h` above a light's plane,
/// `edge` the square of the light's longest edge (or diagonal).
#[inline]
pub(crate) fn plane_distance_at(h: f32, edge: f32) -> PlaneDistance {
    let h2 = h * h;
    if h2 >= MIN_PLANE_DISTANCE * MIN_PLANE_DISTANCE * edge {
        PlaneDistance::Far
    } else if h2 >= MIN_PLANE_DISTANCE_F64 * MIN_PLANE_DISTANCE_F64 * edge {
        PlaneDistance::Near
    } else {
        PlaneDistance::On
    }
}

/// How a triangle light's point is sampled from a receiver
/// ([`LightSampler::triangle_sampling`]): a function of the receiver and the
/// triangle only, so that a light sample and the density of a BSDF ray that
/// hits the light take the same branch. `v` are the triangle's vertices
/// (not loaded for area sampling).
#[derive(Clone, Copy, Debug)]
enum TriangleSampling<'m> {
    /// Uniform by area.
    Area,
    /// By the receiver's cosine about `up`, from the sectors of the
    /// triangle (or its part) in that hemisphere
    /// ([`LightSampler::cosine_sampling`]).
    Cosine {
        v: [Vec3; 3],
        up: Vec3,
        sectors: &'m CosineSectors,
    },
    /// Uniform over the spherical triangle of solid angle `omega`
    /// (cosine-warped for non-delta receivers), in f32.
    Spherical { v: [Vec3; 3], omega: f32 },
    /// The same in f64 (`lumis_sampling::spherical_triangle::in_f64`), for
    /// a receiver near the triangle's plane ([`PlaneDistance::Near`]). Area
    /// sampling there has unbounded variance: a receiver at height h beside
    /// the triangle weighs its samples by cos θ_x cos θ_y / d², up to ~1/h²
    /// (measured by area: the furnace box's NEE mean, whose walls see each
    /// other edge-on near every corner, ranged from 1.4 % low to 27 % high
    /// over 64 renders of 32², 16 spp; by this, ±0.5 %, as MIS).
    SphericalF64 { v: [Vec3; 3], omega: f64 },
}

/// Cosine directions tried per light sample before giving up (no sample).
/// The estimate of a cosine-sampled triangle is nearly constant (the cosine
/// cancels), so a miss, which returns nothing, is most of what noise is left:
/// a try hits with probability q = Φ/A⁺ ≥ F ≥ 0.2 (1 when the receiver's
/// normal passes through the triangle; `lumis_sampling::projected_triangle`),
/// so the miss probability (1 − q)^64 is below 1e-6, and a try costs one
/// ray–triangle test (about 1/q of them per sample). The density accounts
/// for the misses exactly.
pub const COSINE_TRIES: u32 = 64;
/// Elevation margin (sine) every vertex must have above the receiver's
/// plane for a triangle to count as wholly above it (no clipping at the
/// horizon).
const COSINE_MIN_ELEVATION: f32 = 1e-3;

impl LightSampler {
    /// An empty sampler: `sample` returns `None`, every pdf is 0.
    pub fn empty() -> LightSampler {
        LightSampler::default()
    }

    /// Build the light list and selection structures from the emission of
    /// each triangle's material. Triangles whose material index is out of
    /// range count as non-emitting; those with Φ = 0 (zero area, black) are
    /// not lights.
    pub fn build(mesh: &TriangleMesh, materials: &[Material]) -> LightSampler {
        let n = mesh.triangles.len();
        let mut s = LightSampler {
            light_of_prim: vec![u32::MAX; n],
            ..LightSampler::default()
        };
        let mut keys = Vec::new();
        for prim in 0..n {
            let Some(m) = materials.get(mesh.material[prim] as usize) else {
                continue;
            };
            if m.emission == Vec3::ZERO {
                continue;
            }
            let area = mesh.area(prim as u32);
            let phi = triangle_power(area, m.emission);
            if phi <= 0.0 {
                continue;
            }
            let object = mesh.object.get(prim).copied().unwrap_or(0);
            s.light_of_prim[prim] = s.lights.len() as u32;
            s.lights.push(Light::Triangle { prim: prim as u32 });
            s.power.push(phi);
            s.normal.push(mesh.point_on(prim as u32, Vec3::X).2);
            s.area.push(area);
            s.bounding_sphere
                .push(bounding_sphere(mesh.vertices(prim as u32)));
            keys.push((object as u64, phi));
        }
        s.power_sel = PowerSelector::build(&keys);
        let items: Vec<(u32, LightBounds)> = s
            .lights
            .iter()
            .enumerate()
            .map(|(i, &Light::Triangle { prim })| {
                (
                    i as u32,
                    LightBounds::triangle(mesh.vertices(prim), s.normal[i], s.power[i] as f32),
                )
            })
            .collect();
        s.bvh = LightBvh::build(&items, s.lights.len());
        s.bvh.set_triangles(
            s.lights
                .iter()
                .enumerate()
                .map(|(i, &Light::Triangle { prim })| {
                    Some((mesh.vertices(prim), (s.power[i] / s.area[i] as f64) as f32))
                })
                .collect(),
        );
        s.pdf_area = vec![0.0; s.lights.len()];
        for i in 0..s.lights.len() {
            let pmf = s.power_sel.pmf(i as u32);
            if pmf > 0.0 {
                let pdf = pmf / s.area[i] as f64;
                s.pdf_area[i] = if pdf.is_finite() { pdf as f32 } else { 0.0 };
                s.num_emissive_triangles += 1;
            }
        }
        s
    }

    /// The lights, indexed by [`LightSample::light`].
    #[inline]
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// Radiant power Φ of light `i` (W), 0 out of range.
    #[inline]
    pub fn power(&self, i: usize) -> f64 {
        self.power.get(i).copied().unwrap_or(0.0)
    }

    /// The light index of triangle `prim`, `None` if it does not emit (Φ = 0).
    #[inline]
    pub fn light_of_prim(&self, prim: u32) -> Option<u32> {
        match self.light_of_prim.get(prim as usize) {
            Some(&l) if l != u32::MAX => Some(l),
            _ => None,
        }
    }

    /// Select a light for `sp`: (light index, probability).
    #[inline]
    pub fn select(&self, opts: LightOptions, sp: &ShadingPoint, u: Vec2) -> Option<(u32, f32)> {
        match opts.selection {
            LightSelection::Power => {
                let l = self.power_sel.sample(u)?;
                Some((l, self.power_sel.pmf(l) as f32))
            }
            LightSelection::Bvh => self.bvh.sample(sp.p, sp.ns, u),
        }
    }

    /// [`LightSampler::select`] for a light sample: the same probabilities,
    /// but under BVH selection the descent starts from the point sample's
    /// `u_pt.y` ([`LightBvh::sample_reusing`]), which comes back rescaled, so
    /// that choice and point form one stratified 2D sample. Power selection
    /// (the seed's method) keeps `select` exactly.
    #[inline]
    pub fn select_reusing(
        &self,
        opts: LightOptions,
        sp: &ShadingPoint,
        u_sel: Vec2,
        u_pt: Vec2,
        memo: &mut LightMemo,
    ) -> Option<(u32, f32, Vec2)> {
        if opts.selection == LightSelection::Bvh {
            let (l, pmf, y) = self.bvh.sample_reusing(sp.p, sp.ns, u_sel, u_pt.y, memo)?;
            return Some((l, pmf, Vec2::new(u_pt.x, y)));
        }
        let (l, pmf) = self.select(opts, sp, u_sel)?;
        Some((l, pmf, u_pt))
    }

    /// Probability that light `light` is selected from `sp` under `opts`
    /// (what [`LightSampler::select`] reports for it). `memo` keeps what it
    /// computes for this receiver (see [`LightMemo`]; `&mut LightMemo::new()`
    /// for a question on its own).
    #[inline]
    pub fn pmf(
        &self,
        opts: LightOptions,
        sp: &ShadingPoint,
        light: u32,
        memo: &mut LightMemo,
    ) -> f32 {
        match opts.selection {
            LightSelection::Power => self.power_sel.pmf(light) as f32,
            LightSelection::Bvh => self.bvh.pmf(sp.p, sp.ns, light, memo),
        }
    }

    /// The light BVH (built for every scene; used with [`LightSelection::Bvh`]).
    pub fn bvh(&self) -> &LightBvh {
        &self.bvh
    }

    /// Sample a light from `sp`: `u_sel` selects the light, `u_pt` the point
    /// on it. `None` when there is no light, or the sample carries no light
    /// (zero density, degenerate geometry). The returned `pdf` equals
    /// [`LightSampler::pdf_triangle_hit`] for the same point (to rounding).
    /// `memo` keeps what the sample computes for this receiver, for its
    /// `pdf_triangle_hit` (see [`LightMemo`]; `&mut LightMemo::new()` for a
    /// sample on its own): the same sample bit for bit, with or without.
    #[inline]
    pub fn sample(
        &self,
        opts: LightOptions,
        mesh: &TriangleMesh,
        sp: &ShadingPoint,
        u_sel: Vec2,
        u_pt: Vec2,
        memo: &mut LightMemo,
    ) -> Option<LightSample> {
        let (light, pmf, u_pt) = if Self::whole_quads(opts, sp) {
            let c = self
                .bvh
                .sample_reusing_whole(sp.p, sp.ns, u_sel, u_pt.y, true, memo)?;
            let u_pt = Vec2::new(u_pt.x, c.u);
            if c.whole_quad {
                let (halves, (up, sectors)) = self.bvh.whole_quad_at(c.index, sp.p, sp.ns, memo)?;
                return self.sample_quad_cosine(mesh, sp, halves, c.pmf, *up, sectors, u_pt);
            }
            (c.index, c.pmf, u_pt)
        } else {
            self.select_reusing(opts, sp, u_sel, u_pt, memo)?
        };
        if !(pmf > 0.0) {
            return None;
        }
        let &Light::Triangle { prim } = self.lights.get(light as usize)?;
        self.sample_triangle(opts, mesh, sp, light, prim, pmf, u_pt, memo)
    }

    /// Whether a quad lamp may be sampled whole by the receiver's cosine
    /// ([`LightBvh::sample_reusing_whole`]): under BVH selection and
    /// solid-angle sampling, from a non-delta receiver with a normal (where
    /// its triangles would be cosine-sampled too).
    #[inline]
    fn whole_quads(opts: LightOptions, sp: &ShadingPoint) -> bool {
        opts.selection == LightSelection::Bvh
            && opts.sampling == LightSampling::SolidAngle
            && sp.cos_warp
            && sp.ns != Vec3::ZERO
    }

    /// A light sample of the quad lamp of triangle lights `halves` by the
    /// receiver's cosine about `up` (`sectors`, the whole quad's): the
    /// node above the halves was chosen with probability `pmf`; density
    /// pmf · cos θ (1 − (1 − Φ/A⁺)^k)/Φ with the quad's Φ and A⁺.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn sample_quad_cosine(
        &self,
        mesh: &TriangleMesh,
        sp: &ShadingPoint,
        halves: [u32; 2],
        pmf: f32,
        up: Vec3,
        sectors: &CosineSectors,
        u_pt: Vec2,
    ) -> Option<LightSample> {
        if !(pmf > 0.0) {
            return None;
        }
        let prim_of = |light: u32| match self.lights.get(light as usize) {
            Some(&Light::Triangle { prim }) if (prim as usize) < mesh.triangles.len() => Some(prim),
            _ => None,
        };
        let prims = [prim_of(halves[0])?, prim_of(halves[1])?];
        // Tries after the first: hashed from the sample's own numbers.
        let mut rng = lumis_sampling::rng::Pcg32::new(
            ((u_pt.x.to_bits() as u64) << 32) | u_pt.y.to_bits() as u64,
            prims[0] as u64,
        );
        let tris = prims.map(|prim| mesh.vertices(prim));
        let (half, _, bary, _) =
            sample_cosine_in_quad(tris, sp.p, up, sectors, u_pt, COSINE_TRIES, || {
                rng.next_2d()
            })?;
        self.cosine_light_sample(mesh, sp, halves[half], prims[half], bary, pmf, up, sectors)
    }

    /// The light sample at barycentrics `bary` of triangle light `light` =
    /// `prim`, reached by a cosine direction about `up` drawn from `sectors`
    /// (a triangle's or a whole quad's), whose choice had probability `pmf`:
    /// the density from the final direction, as `pdf_triangle_hit`
    /// computes it, pmf · cos θ (1 − (1 − Φ/A⁺)^k)/Φ.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn cosine_light_sample(
        &self,
        mesh: &TriangleMesh,
        sp: &ShadingPoint,
        light: u32,
        prim: u32,
        bary: Vec3,
        pmf: f32,
        up: Vec3,
        sectors: &CosineSectors,
    ) -> Option<LightSample> {
        let at = LightPoint::new(mesh, prim, bary, sp.p)?;
        let pdf =
            pmf * cosine_in_triangle_pdf(at.wi.dot(up), sectors.phi, sectors.a_plus, COSINE_TRIES);
        at.sample(self.normal[light as usize], pdf, light, prim)
    }

    /// Solid-angle density of direction `wi` towards triangle `v` (solid
    /// angle `omega`) under spherical sampling from `sp`: bilinear_pdf(u)/Ω
    /// with u the inverse of the spherical map, or 1/Ω without the warp.
    #[inline]
    fn spherical_pdf(v: [Vec3; 3], sp: &ShadingPoint, wi: Vec3, omega: f32) -> f32 {
        let warp_pdf = if sp.cos_warp && sp.ns != Vec3::ZERO {
            let u = invert_spherical_triangle_sample(v, sp.p, wi);
            bilinear_pdf(u, cosine_warp_weights(v, sp.p, sp.ns))
        } else {
            1.0
        };
        warp_pdf / omega
    }

    /// Solid-angle density of area sampling on triangle light `light`
    /// (selected with probability `pmf`) at a point `dist_sq` away, seen at
    /// |cos θ_y| = `abs_cos_y`: p_ω = p_A · d² / |cos θ_y|
    /// (dω = |cos θ_y| dA / d²); with power selection p_A is the seed's
    /// stored p_obj · p_tri / A.
    #[inline]
    fn area_sampled_pdf(
        &self,
        opts: LightOptions,
        light: u32,
        pmf: f32,
        dist_sq: f32,
        abs_cos_y: f32,
    ) -> f32 {
        let pdf_area = match opts.selection {
            LightSelection::Power => self.pdf_area[light as usize],
            LightSelection::Bvh => pmf / self.area[light as usize],
        };
        pdf_area * dist_sq / abs_cos_y
    }

    /// [`LightSampler::spherical_pdf`] of [`TriangleSampling::SphericalF64`]:
    /// the direction from `sp.p` to `p_light`, its inverse and Ω in f64
    /// (the bilinear warp in f32, as sampled).
    #[inline]
    fn spherical_pdf_f64(v: [Vec3; 3], sp: &ShadingPoint, p_light: Vec3, omega: f64) -> f32 {
        let warp_pdf = if sp.cos_warp && sp.ns != Vec3::ZERO {
            let w = (p_light.as_dvec3() - sp.p.as_dvec3()).normalize_or_zero();
            let u =
                in_f64::invert_spherical_triangle_sample(v.map(Vec3::as_dvec3), sp.p.as_dvec3(), w);
            f64::from(bilinear_pdf(
                u.as_vec2(),
                cosine_warp_weights(v, sp.p, sp.ns),
            ))
        } else {
            1.0
        };
        (warp_pdf / omega) as f32
    }

    /// Under solid-angle sampling, whether triangle `v` is sampled by the
    /// receiver's cosine (`lumis_sampling::projected_triangle`): a
    /// non-delta receiver with a normal, and a form factor of at least
    /// [`MIN_COSINE_FORM_FACTOR`] of the whole triangle when it is wholly
    /// above the receiver's plane (on either side), else of at least
    /// [`MIN_CLIPPED_COSINE_FORM_FACTOR`] of its part on the side of `sp.ns`.
    /// Returns the normal of the hemisphere sampled and the sectors of the
    /// triangle (or its part) in it.
    /// A function of the receiver and the triangle only, so that sampling
    /// and `pdf_triangle_hit` take the same branch.
    /// `memo` keeps the sectors per triangle light and receiver (see
    /// [`LightMemo`]). `size` is [`angular_size`]`(v, sp.p)`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn cosine_sampling<'m>(
        opts: LightOptions,
        light: u32,
        v: [Vec3; 3],
        n: Vec3,
        sp: &ShadingPoint,
        size: f32,
        memo: &'m mut LightMemo,
    ) -> Option<(Vec3, &'m CosineSectors)> {
        if opts.sampling != LightSampling::SolidAngle || !sp.cos_warp || sp.ns == Vec3::ZERO {
            return None;
        }
        // A cheap exit for every small light, before the memo.
        if size < COSINE_MIN_ANGULAR_SIZE {
            return None;
        }
        // The decision (which hemisphere, clipped or not), kept for the
        // second question about this light from this receiver (the density
        // of a BSDF ray that hits it), which then skips the tests of
        // `cosine_decision` (under huge-lamp's lamp `cosine_sampling` was
        // 8 % of an MIS render).
        let (up, clipped) = match memo.cached_cosine_decision(light, sp.p, sp.ns) {
            Some(decision) => decision,
            None => {
                let decision = Self::cosine_decision(light, v, n, sp, size, memo);
                memo.keep_cosine_decision(light, sp.p, sp.ns, decision);
                decision
            }
        }?;
        // Built by the decision, or by the light BVH's last decision.
        let sectors = if clipped {
            memo.sectors(light, sp.p, up, true, || {
                CosineSectors::new_clipped(v, sp.p, up)
            })
        } else {
            memo.sectors(light, sp.p, up, false, || CosineSectors::new(v, sp.p, up))
        }?;
        Some((up, sectors))
    }

    /// [`LightSampler::cosine_sampling`]'s decision, not kept: the normal
    /// of the hemisphere sampled and whether the triangle is clipped at its
    /// horizon, or `None`. The sectors it builds go into `memo`.
    #[inline]
    fn cosine_decision(
        light: u32,
        v: [Vec3; 3],
        n: Vec3,
        sp: &ShadingPoint,
        size: f32,
        memo: &mut LightMemo,
    ) -> Option<(Vec3, bool)> {
        // (`cosine_sampling` returned for sizes below COSINE_MIN_ANGULAR_SIZE.)
        let up = facing_normal(v, sp.p, sp.ns);
        if triangle_above_plane(v, sp.p, up, COSINE_MIN_ELEVATION) {
            if size < COSINE_MIN_ANGULAR_SIZE_WHOLE {
                return None;
            }
            let sectors =
                memo.sectors(light, sp.p, up, false, || CosineSectors::new(v, sp.p, up))?;
            return (sectors.phi >= MIN_COSINE_FORM_FACTOR * std::f32::consts::PI)
                .then_some((up, false));
        }
        // Crossing the plane (or within the margin of it): the part on ns's
        // side, the only one whose light counts, unless the receiver is near
        // the triangle's plane, as for spherical sampling: seen from there
        // the spherical triangle degenerates towards a lune, and Lambert's
        // sum of its clipped part is off by far more than f32 rounding
        // (measured: NEE 13 % bright in a furnace of interpolated normals,
        // where a wall point sees its neighbours' planes pass a hair away;
        // and a receiver on the lamp itself would see Φ = π from inside the
        // triangle, and spend every try grazing it).
        if plane_distance(v, n, sp.p) != PlaneDistance::Far {
            return None;
        }
        let sectors = memo.sectors(light, sp.p, sp.ns, true, || {
            CosineSectors::new_clipped(v, sp.p, sp.ns)
        })?;
        (sectors.phi >= MIN_CLIPPED_COSINE_FORM_FACTOR * std::f32::consts::PI)
            .then_some((sp.ns, true))
    }

    /// A light sample of triangle `prim` by the receiver's cosine (see
    /// [`LightSampler::cosine_sampling`]); density pmf · cos θ (1 − (1 − Φ/A⁺)^k)/Φ.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn sample_triangle_cosine(
        &self,
        mesh: &TriangleMesh,
        sp: &ShadingPoint,
        light: u32,
        prim: u32,
        pmf: f32,
        v: [Vec3; 3],
        up: Vec3,
        sectors: &CosineSectors,
        u_pt: Vec2,
    ) -> Option<LightSample> {
        // Tries after the first: hashed from the sample's own numbers.
        let mut rng = lumis_sampling::rng::Pcg32::new(
            ((u_pt.x.to_bits() as u64) << 32) | u_pt.y.to_bits() as u64,
            prim as u64,
        );
        let (_, bary, _) =
            sample_cosine_in_triangle(v, sp.p, up, sectors, u_pt, COSINE_TRIES, || rng.next_2d())?;
        self.cosine_light_sample(mesh, sp, light, prim, bary, pmf, up, sectors)
    }

    /// How triangle light `light` = `prim` is sampled from `sp` (see
    /// [`TriangleSampling`]), the one decision of [`LightSampler::sample_triangle`]
    /// and [`LightSampler::pdf_triangle_hit`]:
    /// - by area under area sampling and for triangles of angular size
    ///   below [`MIN_SPHERICAL_ANGULAR_SIZE`] ([`LightSampler::area_sampled_by_size`],
    ///   answered without the vertices or the memo);
    /// - else by the receiver's cosine where [`LightSampler::cosine_sampling`] says so;
    /// - else by [`LightSampler::point_sampling`].
    #[inline]
    fn triangle_sampling<'m>(
        &self,
        opts: LightOptions,
        mesh: &TriangleMesh,
        light: u32,
        prim: u32,
        sp: &ShadingPoint,
        memo: &'m mut LightMemo,
    ) -> TriangleSampling<'m> {
        let size = self.angular_size_of(light, sp.p);
        if Self::area_sampled_by_size(opts, size) {
            return TriangleSampling::Area;
        }
        let v = mesh.vertices(prim);
        let n = self.normal[light as usize];
        if let Some((up, sectors)) = Self::cosine_sampling(opts, light, v, n, sp, size, memo) {
            return TriangleSampling::Cosine { v, up, sectors };
        }
        Self::point_sampling(v, n, sp.p)
    }

    /// How triangle `v` (unit normal `n`) is point-sampled from `p` under
    /// solid-angle sampling when it is neither small
    /// ([`LightSampler::area_sampled_by_size`]) nor cosine-sampled: by area
    /// for `p` on the triangle's plane and for solid angles outside
    /// [`MIN_SPHERICAL_SOLID_ANGLE`]..=[`MAX_SPHERICAL_SOLID_ANGLE`] (the
    /// lower bound in f32 only: near the plane a large triangle is a thin
    /// sliver, not a small one), else over the spherical triangle.
    #[inline]
    fn point_sampling(v: [Vec3; 3], n: Vec3, p: Vec3) -> TriangleSampling<'static> {
        match plane_distance(v, n, p) {
            PlaneDistance::Far => {
                let omega = triangle_solid_angle(v, p);
                if (MIN_SPHERICAL_SOLID_ANGLE..=MAX_SPHERICAL_SOLID_ANGLE).contains(&omega) {
                    TriangleSampling::Spherical { v, omega }
                } else {
                    TriangleSampling::Area
                }
            }
            PlaneDistance::Near => {
                let omega = in_f64::triangle_solid_angle(v.map(Vec3::as_dvec3), p.as_dvec3());
                if omega > 0.0 && omega <= f64::from(MAX_SPHERICAL_SOLID_ANGLE) {
                    TriangleSampling::SphericalF64 { v, omega }
                } else {
                    TriangleSampling::Area
                }
            }
            PlaneDistance::On => TriangleSampling::Area,
        }
    }

    /// Point sampling on triangle light `light` = `prim`, selected with
    /// probability `pmf`: uniform by area (p_ω = pmf · d² / (A |cos θ_y|)),
    /// or uniform over the spherical triangle, cosine-warped for non-delta
    /// receivers (p_ω = pmf · bilinear_pdf(u) / Ω).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn sample_triangle(
        &self,
        opts: LightOptions,
        mesh: &TriangleMesh,
        sp: &ShadingPoint,
        light: u32,
        prim: u32,
        pmf: f32,
        u_pt: Vec2,
        memo: &mut LightMemo,
    ) -> Option<LightSample> {
        if prim as usize >= mesh.triangles.len() {
            return None;
        }
        let n = self.normal[light as usize];
        let warped = |v: [Vec3; 3]| {
            if sp.cos_warp && sp.ns != Vec3::ZERO {
                sample_bilinear(u_pt, cosine_warp_weights(v, sp.p, sp.ns))
            } else {
                u_pt
            }
        };
        // The spherical densities come from the final direction, by the same
        // functions as `pdf_triangle_hit`: MIS needs both strategies to use
        // one density, and the f32 construction's own 1/Ω (from the vertex
        // angles) drifts from it for small Ω.
        let (at, pdf) = match self.triangle_sampling(opts, mesh, light, prim, sp, memo) {
            TriangleSampling::Area => {
                return self.sample_triangle_area(opts, mesh, sp, light, prim, pmf, n, u_pt);
            }
            TriangleSampling::Cosine { v, up, sectors } => {
                return self
                    .sample_triangle_cosine(mesh, sp, light, prim, pmf, v, up, sectors, u_pt);
            }
            TriangleSampling::Spherical { v, omega } => {
                let bary = sample_spherical_triangle(v, sp.p, warped(v))?.0;
                let at = LightPoint::new(mesh, prim, bary, sp.p)?;
                (at, pmf * Self::spherical_pdf(v, sp, at.wi, omega))
            }
            TriangleSampling::SphericalF64 { v, omega } => {
                let u = warped(v).as_dvec2();
                let (b, _) =
                    in_f64::sample_spherical_triangle(v.map(Vec3::as_dvec3), sp.p.as_dvec3(), u)?;
                let at = LightPoint::new(mesh, prim, b.as_vec3(), sp.p)?;
                (at, pmf * Self::spherical_pdf_f64(v, sp, at.p, omega))
            }
        };
        at.sample(n, pdf, light, prim)
    }

    /// [`LightSampler::sample_triangle`] by area: p_ω = pmf · d² / (A |cos θ_y|).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn sample_triangle_area(
        &self,
        opts: LightOptions,
        mesh: &TriangleMesh,
        sp: &ShadingPoint,
        light: u32,
        prim: u32,
        pmf: f32,
        n: Vec3,
        u_pt: Vec2,
    ) -> Option<LightSample> {
        // The seed's parallelogram method for the seed's options (the
        // baseline); otherwise Heitz's map, which keeps the Sobol pair's
        // strata (direct lighting of the small-light box at 64 spp: relMSE
        // −34 %).
        let bary = if opts == LightOptions::SEED {
            let v = mesh.vertices(prim);
            sample_triangle(v[0], v[1], v[2], u_pt).1
        } else {
            sample_triangle_low_distortion(u_pt)
        };
        let at = LightPoint::new(mesh, prim, bary, sp.p)?;
        // Two-sided emitter: |cos θ_y|.
        let pdf = self.area_sampled_pdf(opts, light, pmf, at.dist_sq, at.wi.dot(n).abs());
        at.sample(n, pdf, light, prim)
    }

    /// [`angular_size`] of triangle light `light` from `p`, from its kept
    /// bounding sphere (the same bits).
    #[inline]
    fn angular_size_of(&self, light: u32, p: Vec3) -> f32 {
        let (c, r2) = self.bounding_sphere[light as usize];
        sphere_angular_size(r2, c.distance_squared(p))
    }

    /// Whether a triangle light of angular size `size` is sampled by area
    /// from the receiver for that alone: under area sampling, or too small
    /// for spherical sampling ([`MIN_SPHERICAL_ANGULAR_SIZE`]), hence for
    /// cosine sampling too ([`COSINE_MIN_ANGULAR_SIZE`] is larger). Then
    /// [`LightSampler::cosine_sampling`] would answer `None`, and area
    /// sampling is what the solid-angle mode always chose for them: this
    /// answers without the triangle's vertices or the memo. Every light of the small-light box,
    /// of Veach's scene and of the 300 lights is this small from nearly
    /// every receiver.
    #[inline(always)]
    fn area_sampled_by_size(opts: LightOptions, size: f32) -> bool {
        const _: () = assert!(MIN_SPHERICAL_ANGULAR_SIZE <= COSINE_MIN_ANGULAR_SIZE);
        opts.sampling != LightSampling::SolidAngle || size < MIN_SPHERICAL_ANGULAR_SIZE
    }

    /// Solid-angle density with which [`LightSampler::sample`] would have
    /// produced the point `p_hit` on triangle `prim` from `sp` (0 if `prim`
    /// is no light or the geometry is degenerate). `memo` is the one the
    /// receiver's light sample used, if any (see [`LightMemo`]): it spares
    /// that sample's work; the same density bit for bit.
    #[inline]
    pub fn pdf_triangle_hit(
        &self,
        opts: LightOptions,
        mesh: &TriangleMesh,
        sp: &ShadingPoint,
        prim: u32,
        p_hit: Vec3,
        memo: &mut LightMemo,
    ) -> f32 {
        let Some(light) = self.light_of_prim(prim) else {
            return 0.0;
        };
        let d = p_hit - sp.p;
        let dist_sq = d.length_squared();
        if opts == LightOptions::SEED {
            // The seed's density, computed exactly as before.
            let pdf_area = self.pdf_area[light as usize];
            if !(pdf_area > 0.0) {
                return 0.0;
            }
            let abs_cos_y = d.dot(self.normal[light as usize]).abs() / dist_sq.sqrt();
            // Exactly grazing gives +∞ (a set of measure zero), left to the caller.
            let pdf = pdf_area * dist_sq / abs_cos_y;
            return if pdf.is_nan() { 0.0 } else { pdf };
        }
        let pmf = if Self::whole_quads(opts, sp) {
            match self.bvh.pmf_whole(sp.p, sp.ns, light, true, memo) {
                Selected::Light(pmf) => pmf,
                Selected::WholeQuad { node, pmf } => {
                    let Some((_, (up, sectors))) = self.bvh.whole_quad_at(node, sp.p, sp.ns, memo)
                    else {
                        return 0.0;
                    };
                    let cos = (d / dist_sq.sqrt()).dot(*up);
                    let pdf = pmf
                        * cosine_in_triangle_pdf(cos, sectors.phi, sectors.a_plus, COSINE_TRIES);
                    return if pdf.is_nan() { 0.0 } else { pdf };
                }
            }
        } else {
            self.pmf(opts, sp, light, memo)
        };
        if !(pmf > 0.0) || prim as usize >= mesh.triangles.len() {
            return 0.0;
        }
        let pdf = match self.triangle_sampling(opts, mesh, light, prim, sp, memo) {
            TriangleSampling::Area => {
                let abs_cos_y = d.dot(self.normal[light as usize]).abs() / dist_sq.sqrt();
                self.area_sampled_pdf(opts, light, pmf, dist_sq, abs_cos_y)
            }
            TriangleSampling::Cosine { up, sectors, .. } => {
                let cos = (d / dist_sq.sqrt()).dot(up);
                pmf * cosine_in_triangle_pdf(cos, sectors.phi, sectors.a_plus, COSINE_TRIES)
            }
            TriangleSampling::Spherical { v, omega } => {
                pmf * Self::spherical_pdf(v, sp, d / dist_sq.sqrt(), omega)
            }
            TriangleSampling::SphericalF64 { v, omega } => {
                pmf * Self::spherical_pdf_f64(v, sp, p_hit, omega)
            }
        };
        if pdf.is_nan() { 0.0 } else { pdf }
    }

    /// The seed's sample: a triangle by power (`u_light.x` the object,
    /// `u_light.y` the triangle), a uniform point on it by `u_point`.
    /// `pdf_area` equals [`LightSampler::pdf_area`]`(prim)`.
    #[inline]
    pub fn sample_area(
        &self,
        mesh: &TriangleMesh,
        u_light: Vec2,
        u_point: Vec2,
    ) -> Option<AreaSample> {
        let light = self.power_sel.sample(u_light)?;
        let Light::Triangle { prim } = *self.lights.get(light as usize)?;
        if prim as usize >= mesh.triangles.len() {
            return None;
        }
        let pdf_area = self.pdf_area[light as usize];
        if !(pdf_area > 0.0) {
            return None;
        }
        let [p0, p1, p2] = mesh.vertices(prim);
        let (_, bary) = sample_triangle(p0, p1, p2, u_point);
        let (p, p_error) = mesh.point_and_error(prim, bary);
        Some(AreaSample {
            p,
            p_error,
            n: self.normal[light as usize],
            prim,
            pdf_area,
        })
    }

    /// Area density with which power selection + area sampling picks a
    /// point on triangle `prim`: p_obj · p_tri / A, 0 for non-emitters.
    #[inline]
    pub fn pdf_area(&self, prim: u32) -> f32 {
        self.light_of_prim(prim)
            .map_or(0.0, |l| self.pdf_area[l as usize])
    }

    /// No light at all.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.power_sel.is_empty()
    }

    /// Σ Φ over every selectable light (W).
    pub fn total_power(&self) -> f64 {
        self.power_sel.total_power()
    }

    /// Number of emissive objects (with Φ > 0).
    pub fn num_objects(&self) -> usize {
        self.power_sel
            .groups
            .iter()
            .filter(|g| matches!(self.lights[g.lights[0] as usize], Light::Triangle { .. }))
            .count()
    }

    /// Number of emissive triangles with Φ > 0.
    pub fn num_emissive_triangles(&self) -> usize {
        self.num_emissive_triangles
    }

    /// The emissive objects as (mesh object id, power Φ_obj, triangle count).
    pub fn objects(&self) -> impl Iterator<Item = (u32, f64, usize)> + '_ {
        self.power_sel
            .groups
            .iter()
            .filter(|g| matches!(self.lights[g.lights[0] as usize], Light::Triangle { .. }))
            .map(|g| (g.key as u32, g.power, g.lights.len()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lumis_materials::Bsdf;
    use lumis_sampling::rng::Pcg32;

    /// A light's kept bounding sphere gives [`angular_size`]'s bits from
    /// any receiver, so the area fast path (`area_sampled_by_size`) decides
    /// exactly as the full decision (`cosine_sampling`, then
    /// `point_sampling`) would: the images do not depend on it.
    #[test]
    fn kept_bounding_sphere_gives_angular_size_bit_for_bit() {
        let mut rng = Pcg32::new(17, 3);
        let mut mesh = TriangleMesh::default();
        let mut r = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
        for i in 0..64u32 {
            let o = r() * 10.0 - 5.0;
            let s = 0.01 + 2.0 * r().x;
            mesh.positions
                .extend([o, o + (r() - 0.5) * s, o + (r() - 0.5) * s]);
            mesh.normals.extend([Vec3::ZERO; 3]);
            mesh.uvs.extend([Vec2::ZERO; 3]);
            mesh.triangles.push([3 * i, 3 * i + 1, 3 * i + 2]);
            mesh.material.push(0);
            mesh.object.push(0);
        }
        let diffuse = Bsdf::Diffuse {
            albedo: Vec3::splat(0.5),
        };
        let materials = [Material {
            emission: Vec3::ONE,
            ..Material::new("lamp".to_string(), diffuse)
        }];
        let sampler = LightSampler::build(&mesh, &materials);
        assert_eq!(sampler.lights().len(), 64);
        let (mut small, mut large) = (0, 0);
        for _ in 0..2000 {
            let p = r() * 14.0 - 7.0;
            for (light, l) in sampler.lights().iter().enumerate() {
                let Light::Triangle { prim } = *l;
                let want = angular_size(mesh.vertices(prim), p);
                let got = sampler.angular_size_of(light as u32, p);
                assert_eq!(got.to_bits(), want.to_bits(), "light {light} from {p}");
                if got < MIN_SPHERICAL_ANGULAR_SIZE {
                    small += 1;
                } else {
                    large += 1;
                }
            }
        }
        // Both sides of the threshold were seen.
        assert!(small > 1000 && large > 1000, "{small} small, {large} large");
    }
}
