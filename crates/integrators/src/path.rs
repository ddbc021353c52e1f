//! The path loop shared by the three estimators.
//!
//! One function, [`radiance`], parameterised by [`IntegratorKind`] (a `match`,
//! no trait objects). Notation follows pbrt-v4 §13: `beta` is the path
//! throughput (product of f·|cosθ|/pdf), `eta_scale` undoes the 1/η′² radiance
//! scaling of refraction for Russian roulette only.
//!
//! # Path length
//! `segment` is the index of the segment the current ray is on (the camera ray
//! is segment 1). The vertex it reaches ends a path of `segment` segments: its
//! emission counts if `segment ≤ D` (it is, since the loop stops before tracing
//! a segment beyond `D`), and both a BSDF extension and a light sample from it
//! make paths of `segment + 1` segments, so neither happens when
//! `segment ≥ D`. The three estimators therefore sum exactly the same set of
//! paths for every `D`.
//!
//! # Shading normals
//! The geometric normal `ng` (from the winding) decides sides. The shading
//! normal `ns` is first made consistent with the winding (flipped if
//! `ns·ng < 0`); for the reflecting models it is then flipped to the side of
//! `ng` that faces `wo` (the materials are two-sided anyway), for the
//! dielectric it is not (the sign of `wo.z` tells the BSDF whether the path
//! enters or leaves). A direction — `wo`, a BSDF-sampled `wi` or a
//! light-sampled `wi` — whose side with respect to `ng` differs from its side
//! with respect to `ns` carries no light (Veach 1997 §5.3 discusses why
//! interpolated normals need such a rule): for `wo` the path ends, a sampled
//! `wi` ends the path, a light-sampled `wi` contributes 0. The same rule for
//! both strategies keeps them estimates of the same integral.

use glam::Vec3;
use lumis_geometry::{Ray, spawn_ray, spawn_ray_to};
use lumis_materials::Bsdf;
use lumis_sampling::Pcg32;
use lumis_sampling::frame::Frame;
use lumis_sampling::mis::power_heuristic;
use lumis_scene::Scene;

#[cfg(feature = "bias-injection")]
use crate::settings::Bias;
use crate::settings::IntegratorKind;
use crate::stats::RayCounts;

/// Everything the path loop needs besides the scene and the random stream.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PathParams {
    pub kind: IntegratorKind,
    /// Maximum number of segments, already capped by `SAFETY_DEPTH_CAP`.
    pub max_depth: u32,
    #[cfg(feature = "bias-injection")]
    pub bias: Bias,
    /// Profiling only: trace every ray twice, so that the time difference is
    /// the BVH's share.
    #[cfg(feature = "bias-injection")]
    pub trace_twice: bool,
}

#[inline(always)]
fn intersect(scene: &Scene, _params: &PathParams, ray: &Ray) -> Option<lumis_geometry::Hit> {
    #[cfg(feature = "bias-injection")]
    if _params.trace_twice {
        std::hint::black_box(scene.accel.intersect(std::hint::black_box(ray)));
    }
    scene.accel.intersect(ray)
}

#[inline(always)]
fn occluded(scene: &Scene, _params: &PathParams, ray: &Ray) -> bool {
    #[cfg(feature = "bias-injection")]
    if _params.trace_twice {
        std::hint::black_box(scene.accel.occluded(std::hint::black_box(ray)));
    }
    scene.accel.occluded(ray)
}

impl PathParams {
    #[inline(always)]
    fn bias_is(&self, _b: BiasKind) -> bool {
        #[cfg(feature = "bias-injection")]
        {
            matches!(
                (self.bias, _b),
                (Bias::NeeDoubleCountEmission, BiasKind::NeeDouble)
                    | (Bias::NeeForgetLightPdf, BiasKind::NeeNoPdf)
                    | (Bias::MisUnweightedEmitterHit, BiasKind::MisUnweightedHit)
            )
        }
        #[cfg(not(feature = "bias-injection"))]
        {
            false
        }
    }

    /// Factor of a contribution (1 unless a `Scale*` bias is injected).
    #[inline(always)]
    fn bias_factor(&self, _b: BiasKind) -> f32 {
        #[cfg(feature = "bias-injection")]
        match (self.bias, _b) {
            (Bias::ScaleLightSample { permille }, BiasKind::LightSample)
            | (Bias::ScaleBsdfHit { permille }, BiasKind::BsdfHit) => {
                return 1.0 + permille as f32 / 1000.0;
            }
            _ => {}
        }
        1.0
    }
}

/// Internal mirror of `Bias` that exists in every build, so the hot loop has no `cfg`s.
#[derive(Clone, Copy)]
enum BiasKind {
    NeeDouble,
    NeeNoPdf,
    MisUnweightedHit,
    LightSample,
    BsdfHit,
}

/// Russian roulette starts on the vertex that ends this segment.
const RR_START_SEGMENT: u32 = 3;

/// Radiance arriving at the camera along `ray` (the camera ray, already
/// counted by the caller), estimated by one path.
///
/// Draws from `rng` in a fixed order per vertex (light: 2 + 2 numbers, BSDF:
/// 1 + 2, roulette: 1), so that a given `(seed, pixel, sample)` stream always
/// produces the same path.
#[inline]
pub(crate) fn radiance(
    scene: &Scene,
    params: &PathParams,
    mut ray: Ray,
    rng: &mut Pcg32,
    counts: &mut RayCounts,
) -> Vec3 {
    let kind = params.kind;
    let use_light_sampling = !matches!(kind, IntegratorKind::Bsdf);
    let mut l = Vec3::ZERO;
    let mut beta = Vec3::ONE;
    let mut eta_scale = 1.0f32;
    // How the current ray was generated: by the camera or a delta lobe (then
    // no other strategy could have produced it), else with solid-angle density `prev_pdf`.
    let mut prev_delta = true;
    let mut prev_pdf = 0.0f32;
    let mut segment = 1u32;

    if params.max_depth == 0 {
        return l;
    }

    // A ray that escapes ends the path: there is no environment light.
    while let Some(hit) = intersect(scene, params, &ray) {
        // Same as `scene.mesh.interaction(&ray, &hit)`, with the cached normal.
        let si = scene
            .mesh
            .interaction_with_ng(&hit, scene.accel.geometric_normal(hit.prim));
        // Rays are spawned with unit directions, so t is the distance.
        let wo = -ray.dir.normalize_or_zero();
        let ng = si.ng;

        // --- Emission reached by this ray (two-sided).
        let material = &scene.materials[si.material as usize];
        if material.is_emissive() {
            let weight = match kind {
                IntegratorKind::Bsdf => 1.0,
                IntegratorKind::Nee => {
                    // The seed's `ray_constrained`: set by the camera and by
                    // delta bounces, where no light sample was possible.
                    if prev_delta || params.bias_is(BiasKind::NeeDouble) {
                        1.0
                    } else {
                        0.0
                    }
                }
                IntegratorKind::Mis => {
                    if prev_delta || params.bias_is(BiasKind::MisUnweightedHit) {
                        1.0
                    } else {
                        emitter_hit_weight(scene, si.prim, hit.t, wo.dot(ng).abs(), prev_pdf)
                    }
                }
            };
            if weight > 0.0 {
                let weight = if prev_delta {
                    weight
                } else {
                    weight * params.bias_factor(BiasKind::BsdfHit)
                };
                l += beta * (weight * scene.emission(&si));
            }
        }

        if segment >= params.max_depth {
            break;
        }

        // --- Local shading frame (see the module docs for the rule).
        let bsdf = scene.bsdf(&si);
        // `ng_f` is ng flipped exactly like the frame normal, so that the
        // product of a direction's cosines with both is positive exactly when
        // it is on the same side of ng and ns.
        let mut ns = si.ns;
        if ns.dot(ng) < 0.0 {
            ns = -ns;
        }
        let mut ng_f = ng;
        if !bsdf.has_transmission() && wo.dot(ng) < 0.0 {
            ns = -ns;
            ng_f = -ng;
        }
        let frame = Frame::from_normal(ns);
        let wo_local = frame.to_local(wo);
        if !(wo.dot(ng_f) * wo_local.z > 0.0) {
            break;
        }

        // --- Next event estimation: one light sample (segment + 1 ≤ D holds here).
        let u_light = rng.next_2d();
        let u_point = rng.next_2d();
        if use_light_sampling && !bsdf.is_delta() {
            l += beta
                * sample_light(
                    scene, params, &si, ng_f, &bsdf, &frame, wo_local, u_light, u_point, counts,
                );
        }

        // --- BSDF sampling: the extension ray.
        let uc = rng.next_f32();
        let u = rng.next_2d();
        let Some(bs) = bsdf.sample(wo_local, uc, u) else {
            break;
        };
        let wi = frame.to_world(bs.wi);
        if !(wi.dot(ng_f) * bs.wi.z > 0.0) {
            break;
        }
        beta *= bs.weight;
        if let Bsdf::Dielectric { eta } = bsdf
            && bs.wi.z * wo_local.z < 0.0
        {
            // Refraction scaled radiance by 1/η′²; undo it for roulette
            // (pbrt-v4 `etaScale`), η′ = IOR on wi's side / IOR on wo's side.
            let etap = if wo_local.z > 0.0 { eta } else { 1.0 / eta };
            eta_scale *= etap * etap;
        }
        if !(beta.max_element() > 0.0) {
            break;
        }
        prev_delta = bs.is_delta;
        prev_pdf = bs.pdf;

        // --- Russian roulette (survival q = min(1, max(β·η_scale)), β /= q).
        let u_rr = rng.next_f32();
        if segment >= RR_START_SEGMENT {
            let q = (beta * eta_scale).max_element().min(1.0);
            if q < 1.0 {
                if !(u_rr < q) {
                    break; // also catches q = 0
                }
                beta /= q;
            }
        }

        ray = spawn_ray(si.p, si.p_error, ng, wi);
        counts.extension += 1;
        segment += 1;
    }
    debug_assert!(l.is_finite(), "non-finite radiance {l:?}");
    l
}

/// MIS weight of emission reached by a BSDF-sampled ray of solid-angle density
/// `bsdf_pdf`, on triangle `prim` at distance `dist` with |cosθ_y| = `abs_cos_y`.
///
/// The light strategy's density for the same point, converted to solid angle,
/// is p_A · d² / |cosθ_y| (from dω = |cosθ_y| dA / d²).
#[inline]
fn emitter_hit_weight(scene: &Scene, prim: u32, dist: f32, abs_cos_y: f32, bsdf_pdf: f32) -> f32 {
    let pdf_area = scene.lights.pdf_area(prim);
    if !(pdf_area > 0.0) {
        // Light sampling can never produce this point (zero power): the BSDF
        // strategy is the only one, weight 1.
        return 1.0;
    }
    if !(abs_cos_y > 0.0) {
        // Exactly grazing: a set of measure zero; the light density is infinite there.
        return 0.0;
    }
    let light_pdf = pdf_area * (dist * dist) / abs_cos_y;
    if !light_pdf.is_finite() {
        return 0.0;
    }
    power_heuristic(1, bsdf_pdf, 1, light_pdf)
}

/// One light sample from the vertex `si` (NEE and MIS): the contribution
/// L_e · f · |cosθ_x| · |cosθ_y| / (d² · p_A) · w, to be multiplied by the
/// throughput. `w` = 1 for NEE and the power heuristic against the BSDF
/// density for MIS.
#[inline]
#[allow(clippy::too_many_arguments)]
fn sample_light(
    scene: &Scene,
    params: &PathParams,
    si: &lumis_geometry::SurfaceInteraction,
    ng_f: Vec3,
    bsdf: &Bsdf,
    frame: &Frame,
    wo_local: Vec3,
    u_light: glam::Vec2,
    u_point: glam::Vec2,
    counts: &mut RayCounts,
) -> Vec3 {
    let Some(ls) = scene.lights.sample(&scene.mesh, u_light, u_point) else {
        return Vec3::ZERO; // no emitter in the scene
    };
    if !(ls.pdf_area > 0.0) {
        return Vec3::ZERO;
    }
    let d = ls.p - si.p;
    let dist_sq = d.length_squared();
    if !(dist_sq > 0.0) || !dist_sq.is_finite() {
        return Vec3::ZERO;
    }
    let wi = d / dist_sq.sqrt();
    let wi_local = frame.to_local(wi);
    // The light point must be on the side the vertex faces (wo's side: every
    // non-delta model only reflects), and on the same side of ng and ns.
    if !(wi_local.z * wo_local.z > 0.0) || !(wi.dot(ng_f) * wi_local.z > 0.0) {
        return Vec3::ZERO;
    }
    let abs_cos_y = wi.dot(ls.n).abs(); // two-sided emitter
    if !(abs_cos_y > 0.0) {
        return Vec3::ZERO;
    }
    let f = bsdf.eval(wo_local, wi_local) * wi_local.z.abs();
    if !(f.max_element() > 0.0) {
        return Vec3::ZERO;
    }
    let le = scene.emission_of(ls.prim);
    if !(le.max_element() > 0.0) {
        return Vec3::ZERO;
    }
    // G / p_A = |cosθ_y| / (d² p_A); |cosθ_x| is inside f.
    let pdf_area = if params.bias_is(BiasKind::NeeNoPdf) {
        1.0
    } else {
        ls.pdf_area
    };
    let g_over_pdf = abs_cos_y / dist_sq / pdf_area;
    if !g_over_pdf.is_finite() {
        return Vec3::ZERO;
    }
    let weight = match params.kind {
        IntegratorKind::Mis => {
            let light_pdf = ls.pdf_area * dist_sq / abs_cos_y;
            if !light_pdf.is_finite() {
                return Vec3::ZERO;
            }
            power_heuristic(1, light_pdf, 1, bsdf.pdf(wo_local, wi_local))
        }
        _ => 1.0,
    };
    if !(weight > 0.0) {
        return Vec3::ZERO;
    }
    let shadow = spawn_ray_to(si.p, si.p_error, si.ng, ls.p, ls.p_error, ls.n);
    counts.shadow += 1;
    if occluded(scene, params, &shadow) {
        return Vec3::ZERO;
    }
    le * f * (g_over_pdf * weight * params.bias_factor(BiasKind::LightSample))
}
