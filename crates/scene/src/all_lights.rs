//! One light selector over every kind of light (SCENES.md, "Lights"): the
//! emissive triangles (as one entry, whose own [`LightSampler`] then picks an
//! object, a triangle and a point), each punctual light, and the environment,
//! chosen in proportion to their power:
//! triangles Σ π·A·2·lum(L_e); point 4π·lum(I); spot
//! 2π·lum(I)·(1 − (cos inner + cos outer)/2); directional π r²·lum(E);
//! environment π r²·∫lum(L) dω, r the radius of the scene's bounding sphere
//! (pbrt-v4's `PowerLightSampler` with its `Phi` of each light).
//!
//! # Random numbers
//! The path loop gives each light sample four numbers, `u_light` (2D) and
//! `u_point` (2D), and the triangle sampler already uses all four. When the
//! scene has more than one kind of light, the top-level choice therefore
//! takes its number from a hash (SplitMix64 finaliser) of the four numbers'
//! bits, which is independent of them for all practical purposes, so that
//! no number's leftover fraction is reused (ARCHITECTURE "exact light
//! selection"). With triangles only — every scene before punctual lights and
//! environments — the selector is skipped and the draw is exactly the seed's.
//!
//! # Spatial weights (`--light-selection bvh`)
//! Under BVH selection (the default) the top-level choice also weighs each
//! entry by what it can deliver to the shading point, on the scale of the
//! light BVH's importance (pbrt-v4 `LightBounds::Importance`: Φ cos θ′/d² ·
//! cos θ′_i, which for a point light is 4π × the irradiance it gives the
//! receiver):
//! - the triangles: the importance of the triangle BVH's root bounds;
//! - a point light: Φ = 4π·lum(I) at its position; a spot: the same Φ with
//!   the cone (θ_o = inner angle, θ_e = outer − inner), which is exactly 0
//!   where its falloff is 0;
//! - a directional light: 4π·lum(E)·|cos θ_i|;
//! - the environment: 4π·π·L̄ = π·∫lum(L) dω (4π × the irradiance of its
//!   mean radiance on a plane).
//!
//! The probability of entry e is then p_e = (1 − ε)·w_e/Σw + ε·Φ_e/ΣΦ with
//! ε = [`POWER_SHARE`]: the power term keeps every light with power
//! selectable from everywhere, so the estimator stays unbiased whatever the
//! weights miss (a spot whose cone the bound cuts too tightly, shading
//! normals), at a small cost in variance. Where every weight is 0, p_e is
//! the power share alone. A spot in a Blender room, 4 % of the light's power,
//! gets about a third of the samples inside its cone and ε·4 % outside it.
//!
//! Over [`MAX_SPATIAL_ENTRIES`] entries the weights would cost a pass over
//! every light per sample; the choice is then by power alone (punctual
//! lights in the light BVH itself would lift this).
//!
//! [`LightSampler`]: crate::LightSampler

use glam::{Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_sampling::alias::AliasTable;

use crate::environment::{EnvSample, Environment};
use crate::lights::{
    LightBounds, LightMemo, LightOptions, LightSample, LightSampler, LightSelection, QueryBounds,
    ShadingPoint, luminance,
};
use crate::punctual_light::{PunctualLight, PunctualSample};

/// One selectable entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightEntry {
    /// All emissive triangles (the triangle sampler's two-level tables).
    Triangles,
    /// Punctual light `i` of [`crate::Scene::punctual`].
    Punctual(u32),
    /// The environment.
    Environment,
}

/// A punctual light's sample as a [`LightSample`], its density the
/// probability `select` of choosing its entry (a Dirac delta has no other).
#[inline]
fn punctual_light_sample(sample: PunctualSample, select: f32) -> LightSample {
    LightSample {
        wi: sample.wi,
        dist: sample.dist,
        p: sample.p,
        p_error: Vec3::ZERO,
        n: Vec3::ZERO,
        radiance: sample.radiance,
        pdf: select,
        is_delta: true,
        light: u32::MAX,
        prim: u32::MAX,
    }
}

/// An environment direction's sample as a [`LightSample`] from the
/// receiver `p`, its density including the probability `select` of
/// choosing the environment.
#[inline]
fn environment_light_sample(sample: EnvSample, select: f32, p: Vec3) -> LightSample {
    LightSample {
        wi: sample.wi,
        dist: f32::INFINITY,
        p: p + sample.wi,
        p_error: Vec3::ZERO,
        n: Vec3::ZERO,
        radiance: sample.radiance,
        pdf: sample.pdf * select,
        is_delta: false,
        light: u32::MAX,
        prim: u32::MAX,
    }
}

/// Share of the top-level choice kept proportional to power under spatial
/// weights (ε in the module docs).
pub const POWER_SHARE: f32 = 0.1;

/// Most entries the spatial weights are computed over per sample (module docs).
pub const MAX_SPATIAL_ENTRIES: usize = 32;

/// What an entry's spatial weight is computed from (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Shape {
    /// Triangles, point and spot lights: importance of these bounds.
    Bounded(QueryBounds),
    /// A directional light: `scale`·|n·`to_light`|.
    Directional { to_light: Vec3, scale: f32 },
    /// The environment: a constant.
    Environment { weight: f32 },
}

impl Shape {
    #[inline]
    fn weight(&self, sp: &ShadingPoint) -> f32 {
        let w = match *self {
            Shape::Bounded(q) => q.importance(sp.p, sp.ns),
            Shape::Directional { to_light, scale } => {
                if sp.ns == Vec3::ZERO {
                    scale
                } else {
                    scale * sp.ns.dot(to_light).abs()
                }
            }
            Shape::Environment { weight } => weight,
        };
        if w.is_finite() && w > 0.0 { w } else { 0.0 }
    }
}

/// The top-level selector (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct LightSelector {
    entries: Vec<LightEntry>,
    power: Vec<f64>,
    /// Per entry: what its spatial weight comes from; empty when the
    /// weights are not used (one entry, or over [`MAX_SPATIAL_ENTRIES`]).
    shape: Vec<Shape>,
    /// Power selection over the entries; its `pdf(i)` is entry i's power share.
    table: Option<AliasTable>,
    /// Positions of the triangles' and the environment's entries.
    triangles_at: Option<usize>,
    environment_at: Option<usize>,
}

impl LightSelector {
    /// Build from the triangle sampler, the punctual lights and the
    /// environment; entries of zero power are left out.
    pub fn build(
        triangles: &LightSampler,
        punctual: &[PunctualLight],
        environment: Option<&Environment>,
        scene_radius: f32,
    ) -> LightSelector {
        let mut entries = Vec::new();
        let mut power = Vec::new();
        if !triangles.is_empty() && triangles.total_power() > 0.0 {
            entries.push(LightEntry::Triangles);
            power.push(triangles.total_power());
        }
        for (i, l) in punctual.iter().enumerate() {
            let p = l.power(scene_radius);
            if p > 0.0 {
                entries.push(LightEntry::Punctual(i as u32));
                power.push(p);
            }
        }
        if let Some(env) = environment {
            let p = env.power(scene_radius);
            if p > 0.0 {
                entries.push(LightEntry::Environment);
                power.push(p);
            }
        }
        let table = if entries.is_empty() {
            None
        } else {
            AliasTable::new(&power).ok()
        };
        let at = |e: LightEntry| entries.iter().position(|&x| x == e);
        let (triangles_at, environment_at) =
            (at(LightEntry::Triangles), at(LightEntry::Environment));
        let spatial = entries.len() > 1 && entries.len() <= MAX_SPATIAL_ENTRIES;
        let shape = if spatial {
            entries
                .iter()
                .map(|&e| entry_shape(e, triangles, punctual, environment))
                .collect::<Option<Vec<Shape>>>()
                .unwrap_or_default()
        } else {
            Vec::new()
        };
        LightSelector {
            entries,
            power,
            shape,
            table,
            triangles_at,
            environment_at,
        }
    }

    /// No light of any kind.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.table.is_none()
    }

    /// Entries with their selection power (W) and their probability under
    /// power selection (under BVH selection it varies from point to point:
    /// [`LightSelector::probability`]).
    pub fn entries(&self) -> impl Iterator<Item = (LightEntry, f64, f32)> + '_ {
        self.entries
            .iter()
            .enumerate()
            .map(|(i, &e)| (e, self.power[i], self.power_share(i)))
    }

    /// The spatial weights apply to this choice.
    #[inline]
    fn spatial(&self, opts: LightOptions) -> bool {
        opts.selection == LightSelection::Bvh && !self.shape.is_empty()
    }

    /// Spatial weights of every entry at `sp` into `w`, and their sum.
    #[inline]
    fn weights(&self, sp: &ShadingPoint, w: &mut [f32; MAX_SPATIAL_ENTRIES]) -> f32 {
        let mut sum = 0.0;
        for (wi, shape) in w.iter_mut().zip(&self.shape) {
            *wi = shape.weight(sp);
            sum += *wi;
        }
        if sum.is_finite() { sum } else { 0.0 }
    }

    /// Entry `i`'s share of the power (its probability under power selection).
    #[inline]
    fn power_share(&self, i: usize) -> f32 {
        self.table.as_ref().map_or(0.0, |t| t.pdf(i))
    }

    /// p_e from the weight `w` of entry `i` and the weights' sum (module docs).
    #[inline]
    fn mix(&self, i: usize, w: f32, sum: f32) -> f32 {
        if sum > 0.0 {
            (1.0 - POWER_SHARE) * (w / sum) + POWER_SHARE * self.power_share(i)
        } else {
            self.power_share(i)
        }
    }

    /// Probability that the selection from `sp` under `opts` picks `entry`
    /// (what [`LightSelector::sample`] reports for it; 0 if it is no entry).
    #[inline]
    pub fn probability(&self, opts: LightOptions, sp: &ShadingPoint, entry: LightEntry) -> f32 {
        self.entries
            .iter()
            .position(|&e| e == entry)
            .map_or(0.0, |i| self.probability_of(opts, sp, i))
    }

    /// [`LightSelector::probability`] of the entry at position `i`.
    #[inline]
    fn probability_of(&self, opts: LightOptions, sp: &ShadingPoint, i: usize) -> f32 {
        if self.entries.len() == 1 {
            return 1.0;
        }
        if !self.spatial(opts) {
            return self.power_share(i);
        }
        let mut w = [0.0; MAX_SPATIAL_ENTRIES];
        let sum = self.weights(sp, &mut w);
        self.mix(i, w[i], sum)
    }

    /// Probability of choosing the triangles from `sp` (1 when they are the only light).
    #[inline]
    pub fn p_triangles(&self, opts: LightOptions, sp: &ShadingPoint) -> f32 {
        self.triangles_at
            .map_or(0.0, |i| self.probability_of(opts, sp, i))
    }

    /// Probability of choosing the environment from `sp` (0 without one).
    #[inline]
    pub fn p_environment(&self, opts: LightOptions, sp: &ShadingPoint) -> f32 {
        self.environment_at
            .map_or(0.0, |i| self.probability_of(opts, sp, i))
    }

    /// The entry for the uniform pair (`a`, `b`) and its probability.
    #[inline]
    fn choose(&self, opts: LightOptions, sp: &ShadingPoint, a: f32, b: f32) -> (usize, f32) {
        if !self.spatial(opts) {
            let table = self
                .table
                .as_ref()
                .expect("a selector with entries has a table");
            return table.sample_with_pdf(a, b);
        }
        let mut w = [0.0; MAX_SPATIAL_ENTRIES];
        let sum = self.weights(sp, &mut w);
        // Inversion of the discrete CDF of p_e; the last entry of non-zero
        // probability takes what rounding leaves above the CDF's top.
        let n = self.shape.len();
        let mut cdf = 0.0;
        let mut last = (0, 0.0);
        for (i, &wi) in w.iter().enumerate().take(n) {
            let p = self.mix(i, wi, sum);
            if p > 0.0 {
                cdf += p;
                last = (i, p);
                if a < cdf {
                    return last;
                }
            }
        }
        last
    }

    /// The entry a light sample from `sp` with these numbers takes, and its
    /// probability ([`LightSelector::probability`]); `None` without lights.
    #[inline]
    pub fn select(
        &self,
        opts: LightOptions,
        sp: &ShadingPoint,
        u_light: Vec2,
        u_point: Vec2,
    ) -> Option<(LightEntry, f32)> {
        self.table.as_ref()?;
        if self.entries.len() == 1 {
            return Some((self.entries[0], 1.0));
        }
        let (a, b) = hash_uniforms(u_light, u_point);
        let (i, p) = self.choose(opts, sp, a, b);
        Some((self.entries[i], p))
    }

    /// Draw a light sample from the point `sp` (see the module docs for the
    /// numbers); `memo` is the receiver's (see `lumis_lights::LightMemo`).
    /// The sample's `pdf` includes the probability of its entry; a
    /// triangle's `radiance` is not filled in ([`crate::Scene::sample_light`]
    /// does that).
    ///
    /// Every kind comes back as one [`LightSample`]. An enum of the three
    /// kinds' samples, converted by the caller, was read back from memory
    /// in pieces that straddled the stores that wrote it (the variants lay
    /// their fields out differently), which the CPU does not forward: about
    /// 1 % of every scene's profile, on the light sample's critical path.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn sample(
        &self,
        triangles: &LightSampler,
        opts: LightOptions,
        mesh: &TriangleMesh,
        punctual: &[PunctualLight],
        environment: Option<&Environment>,
        sp: &ShadingPoint,
        u_light: Vec2,
        u_point: Vec2,
        memo: &mut LightMemo,
    ) -> Option<LightSample> {
        let (entry, select) = self.select(opts, sp, u_light, u_point)?;
        match entry {
            LightEntry::Triangles => triangles
                .sample(opts, mesh, sp, u_light, u_point, memo)
                .map(|mut sample| {
                    sample.pdf *= select;
                    sample
                }),
            LightEntry::Punctual(k) => punctual
                .get(k as usize)?
                .sample(sp.p)
                .map(|sample| punctual_light_sample(sample, select)),
            LightEntry::Environment => environment?
                .sample(u_point)
                .map(|sample| environment_light_sample(sample, select, sp.p)),
        }
    }
}

/// The spatial-weight source of one entry (module docs); `None` if the
/// entry has none (the selector then keeps power selection).
fn entry_shape(
    entry: LightEntry,
    triangles: &LightSampler,
    punctual: &[PunctualLight],
    environment: Option<&Environment>,
) -> Option<Shape> {
    use std::f32::consts::PI;
    Some(match entry {
        LightEntry::Triangles => Shape::Bounded(QueryBounds::new(triangles.bvh().root_bounds()?)),
        LightEntry::Punctual(k) => match punctual.get(k as usize)? {
            PunctualLight::Point(l) => Shape::Bounded(QueryBounds::new(&LightBounds::point(
                l.position,
                4.0 * PI * luminance(l.intensity),
            ))),
            PunctualLight::Spot(l) => Shape::Bounded(QueryBounds::new(&LightBounds::spot(
                l.position,
                l.direction,
                4.0 * PI * luminance(l.intensity),
                l.cos_inner,
                l.cos_outer,
            ))),
            PunctualLight::Directional(l) => Shape::Directional {
                to_light: -l.direction,
                scale: 4.0 * PI * luminance(l.irradiance),
            },
        },
        LightEntry::Environment => Shape::Environment {
            weight: PI * environment?.luminance_integral() as f32,
        },
    })
}

/// Two uniforms in [0, 1) from a hash of the four numbers' bits (SplitMix64's
/// finaliser, twice), 24 bits each.
#[inline]
fn hash_uniforms(a: Vec2, b: Vec2) -> (f32, f32) {
    #[inline]
    fn mix(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    let k1 = ((a.x.to_bits() as u64) << 32) | a.y.to_bits() as u64;
    let k2 = ((b.x.to_bits() as u64) << 32) | b.y.to_bits() as u64;
    let h = mix(mix(k1 ^ 0x9e37_79b9_7f4a_7c15).wrapping_add(k2));
    let scale = 1.0 / (1u32 << 24) as f32;
    (
        (h >> 40) as f32 * scale,
        ((h >> 16) & 0xff_ffff) as f32 * scale,
    )
}
