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
//! [`LightSampler`]: crate::LightSampler

use glam::Vec2;
use lumis_geometry::TriangleMesh;
use lumis_sampling::alias::AliasTable;

use crate::environment::{EnvSample, Environment};
use crate::lights::{LightOptions, LightSample, LightSampler, ShadingPoint};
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

/// A light sample of any kind, with the probability of choosing its entry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyLightSample {
    /// A point on an emissive triangle (radiance not yet filled in); its
    /// `pdf` does NOT include `select`.
    Triangle { sample: LightSample, select: f32 },
    /// A punctual light (a Dirac delta: no density beyond `select`).
    Punctual { sample: PunctualSample, select: f32 },
    /// A direction of the environment; `pdf` does NOT include `select`.
    Environment { sample: EnvSample, select: f32 },
}

/// The top-level, power-proportional selector (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct LightSelector {
    entries: Vec<LightEntry>,
    power: Vec<f64>,
    table: Option<AliasTable>,
    p_triangles: f32,
    p_environment: f32,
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
        let prob = |e: LightEntry| -> f32 {
            match &table {
                Some(t) => entries
                    .iter()
                    .position(|&x| x == e)
                    .map_or(0.0, |i| t.pdf(i)),
                None => 0.0,
            }
        };
        let p_triangles = prob(LightEntry::Triangles);
        let p_environment = prob(LightEntry::Environment);
        LightSelector {
            entries,
            power,
            table,
            p_triangles,
            p_environment,
        }
    }

    /// No light of any kind.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.table.is_none()
    }

    /// Entries with their selection power (W) and probability.
    pub fn entries(&self) -> impl Iterator<Item = (LightEntry, f64, f32)> + '_ {
        self.entries.iter().enumerate().map(|(i, &e)| {
            (
                e,
                self.power[i],
                self.table.as_ref().map_or(0.0, |t| t.pdf(i)),
            )
        })
    }

    /// Probability of choosing the triangles (1 when they are the only light).
    #[inline]
    pub fn p_triangles(&self) -> f32 {
        self.p_triangles
    }

    /// Probability of choosing the environment (0 without one).
    #[inline]
    pub fn p_environment(&self) -> f32 {
        self.p_environment
    }

    /// Draw a light sample from the point `p` (see the module docs for the numbers).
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
    ) -> Option<AnyLightSample> {
        let table = self.table.as_ref()?;
        let (i, select) = if self.entries.len() == 1 {
            (0, 1.0)
        } else {
            let (a, b) = hash_uniforms(u_light, u_point);
            table.sample_with_pdf(a, b)
        };
        match self.entries[i] {
            LightEntry::Triangles => triangles
                .sample(opts, mesh, sp, u_light, u_point)
                .map(|sample| AnyLightSample::Triangle { sample, select }),
            LightEntry::Punctual(k) => punctual
                .get(k as usize)?
                .sample(sp.p)
                .map(|sample| AnyLightSample::Punctual { sample, select }),
            LightEntry::Environment => environment?
                .sample(u_point)
                .map(|sample| AnyLightSample::Environment { sample, select }),
        }
    }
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
