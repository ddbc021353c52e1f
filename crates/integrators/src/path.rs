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
use lumis_sampling::PixelSampler;
use lumis_sampling::frame::Frame;
use lumis_sampling::mis::power_heuristic;
use lumis_scene::{LightMemo, LightOptions, Scene, ShadingPoint};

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
    /// Light sampling and selection (`--light-sampling`, `--light-selection`).
    pub light: LightOptions,
    /// Russian roulette starts on the vertex that ends this segment
    /// (`RenderSettings::rr_depth`).
    pub rr_depth: u32,
    /// Russian roulette's throughput threshold (`RenderSettings::rr_threshold`).
    pub rr_threshold: f32,
    #[cfg(feature = "bias-injection")]
    pub bias: Bias,
    /// Profiling only: trace every ray twice, so that the time difference is
    /// the BVH's share.
    #[cfg(feature = "bias-injection")]
    pub trace_twice: bool,
}

#[inline(always)]
fn intersect(
    scene: &Scene,
    _params: &PathParams,
    ray: &Ray,
) -> Option<(lumis_geometry::Hit, [u32; 3])> {
    #[cfg(feature = "bias-injection")]
    if _params.trace_twice {
        std::hint::black_box(scene.accel.intersect(std::hint::black_box(ray)));
    }
    scene.intersect_with_vertices(ray)
}

#[inline(always)]
fn occluded(scene: &Scene, _params: &PathParams, ray: &Ray) -> bool {
    #[cfg(feature = "bias-injection")]
    if _params.trace_twice {
        std::hint::black_box(scene.accel.occluded(std::hint::black_box(ray)));
    }
    scene.occluded(ray)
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

/// Radiance arriving at the camera along `ray` (the camera ray, already
/// counted by the caller), estimated by one path. `light_memo` may come from
/// earlier paths of the same render (`LightMemo`: its keys name the
/// receiver, so it never answers for another one).
///
/// Draws from `sampler` in the fixed layout of `lumis_sampling::sampler`
/// (after the camera group): per vertex group A = (light selection 2D,
/// light point 2D), group B = (BSDF lobe 1D, BSDF direction 2D, roulette
/// 1D), so that a given `(seed, pixel, sample)` always produces the same path
/// and each 2D pair is stratified. New consumers take these slots (or a
/// group C at the end of the vertex), never draws in between.
#[inline]
pub(crate) fn radiance(
    scene: &Scene,
    params: &PathParams,
    mut ray: Ray,
    sampler: &mut PixelSampler,
    light_memo: &mut LightMemo,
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
    // The vertex the current ray left (for the light density of an emitter hit).
    let mut prev_sp = ShadingPoint::at(ray.origin.into());
    let mut segment = 1u32;

    if params.max_depth == 0 {
        return l;
    }

    // A ray that escapes ends the path, after adding the environment (if any).
    loop {
        let Some((hit, verts)) = intersect(scene, params, &ray) else {
            l += beta * escaped_radiance(scene, params, &prev_sp, &ray, prev_delta, prev_pdf);
            break;
        };
        // Same as `scene.mesh.interaction(&ray, &hit)`.
        let si = scene.mesh.interaction_with_vertices(&hit, verts);
        // Rays are spawned with unit directions, so t is the distance.
        let wo = -Vec3::from(ray.dir).normalize_or_zero();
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
                        emitter_hit_weight(
                            scene, params, &prev_sp, si.prim, si.p, prev_pdf, light_memo,
                        )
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
        // The BSDF after textures and the (normal-mapped) shading normal.
        let (bsdf, mut ns) = scene.shading(&si);
        // A black surface (a lamp's usual body) sends nothing on: a light
        // sample and an extension from it would both carry exactly 0 (and
        // the path draws no more numbers), so the path ends here. Under a
        // lamp that fills the sky most BSDF rays end on it.
        if bsdf.is_black() {
            break;
        }
        // `ng_f` is ng flipped exactly like the frame normal, so that the
        // product of a direction's cosines with both is positive exactly when
        // it is on the same side of ng and ns.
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

        // The vertex scatters: its groups are computed (four at a time, so
        // with the next vertex's) while its light sample is taken, if the
        // camera's or an earlier vertex's computation did not bring them.
        sampler.precompute_next_groups();

        // --- Next event estimation: one light sample (segment + 1 ≤ D holds here).
        let sp = ShadingPoint {
            p: si.p,
            p_error: si.p_error,
            n: ng_f,
            // Turned to wo's side, the one `sample_light` counts light on.
            ns: if wo_local.z >= 0.0 { ns } else { -ns },
            cos_warp: !bsdf.is_delta(),
        };
        if use_light_sampling && !bsdf.is_delta() {
            let [a0, a1, a2, a3] = sampler.next_4d(); // group A
            let u_light = glam::Vec2::new(a0, a1);
            let u_point = glam::Vec2::new(a2, a3);
            l += beta
                * sample_light(
                    scene, params, &si, &sp, &bsdf, &frame, wo_local, u_light, u_point, light_memo,
                    counts,
                );
        } else {
            // No light sample here (BSDF integrator, delta vertex): keep the
            // layout, but don't compute group A's scrambles.
            sampler.skip_4d();
        }

        // --- BSDF sampling: the extension ray.
        let [uc, b1, b2, u_rr] = sampler.next_4d(); // group B
        let u = glam::Vec2::new(b1, b2);
        let Some(bs) = bsdf.sample(wo_local, uc, u) else {
            break;
        };
        let wi = frame.to_world(bs.wi);
        if !(wi.dot(ng_f) * bs.wi.z > 0.0) {
            break;
        }
        beta *= bs.weight;
        if let Some(eta) = bsdf.transmission_eta()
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
        prev_sp = sp;

        // --- Russian roulette (survival q = min(1, max(β·η_scale) / T), β /= q;
        // T = `rr_threshold`, 1 the classic rule: see `DEFAULT_RR_THRESHOLD`).
        if segment >= params.rr_depth {
            let q = ((beta * eta_scale).max_element() / params.rr_threshold).min(1.0);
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

/// The environment's radiance seen by a ray that escapes, weighted as
/// emission is: 1 for BSDF sampling and after the camera or a delta bounce;
/// 0 for NEE otherwise (light sampling counted it); for MIS the power
/// heuristic against the environment's light-sampling density (selection included).
#[inline]
fn escaped_radiance(
    scene: &Scene,
    params: &PathParams,
    sp: &ShadingPoint,
    ray: &Ray,
    prev_delta: bool,
    prev_pdf: f32,
) -> Vec3 {
    let Some(env) = &scene.environment else {
        return Vec3::ZERO;
    };
    let wi = Vec3::from(ray.dir).normalize_or_zero();
    let weight = match params.kind {
        IntegratorKind::Bsdf => 1.0,
        _ if prev_delta => 1.0,
        IntegratorKind::Nee => 0.0,
        IntegratorKind::Mis => {
            let light_pdf = scene.light_pdf_environment(params.light, sp, wi);
            if light_pdf > 0.0 {
                power_heuristic(1, prev_pdf, 1, light_pdf)
            } else {
                1.0 // light sampling never produces this direction
            }
        }
    };
    if !(weight > 0.0) {
        return Vec3::ZERO;
    }
    let le = env.eval(wi) * weight;
    if le.is_finite() { le } else { Vec3::ZERO }
}

/// MIS weight of emission reached by a BSDF-sampled ray of solid-angle density
/// `bsdf_pdf` from the vertex `sp`, on triangle `prim` at `p_hit`.
///
/// The light strategy's density for the same point and direction is
/// [`lumis_lights::LightSampler::pdf_triangle_hit`], the density `sample_light`
/// uses, under the same light options.
#[inline]
fn emitter_hit_weight(
    scene: &Scene,
    params: &PathParams,
    sp: &ShadingPoint,
    prim: u32,
    p_hit: Vec3,
    bsdf_pdf: f32,
    light_memo: &mut LightMemo,
) -> f32 {
    if scene.lights.light_of_prim(prim).is_none() {
        // Light sampling can never produce this point (zero power): the BSDF
        // strategy is the only one, weight 1.
        return 1.0;
    }
    let light_pdf = scene.light_pdf_triangle_hit(params.light, sp, prim, p_hit, light_memo);
    if !(light_pdf > 0.0) || !light_pdf.is_finite() {
        // Exactly grazing (a set of measure zero; infinite density) or a
        // point the light sampler cannot produce from here.
        return if light_pdf == 0.0 { 1.0 } else { 0.0 };
    }
    power_heuristic(1, bsdf_pdf, 1, light_pdf)
}

/// One light sample from the vertex `si` (NEE and MIS): the contribution
/// L_e · f · |cosθ_x| / p_ω · w, to be multiplied by the throughput, with p_ω
/// the light sample's solid-angle density. `w` = 1 for NEE and the power
/// heuristic against the BSDF density for MIS.
#[inline]
#[allow(clippy::too_many_arguments)]
fn sample_light(
    scene: &Scene,
    params: &PathParams,
    si: &lumis_geometry::SurfaceInteraction,
    sp: &ShadingPoint,
    bsdf: &Bsdf,
    frame: &Frame,
    wo_local: Vec3,
    u_light: glam::Vec2,
    u_point: glam::Vec2,
    light_memo: &mut LightMemo,
    counts: &mut RayCounts,
) -> Vec3 {
    let Some(ls) = scene.sample_light(params.light, sp, u_light, u_point, light_memo) else {
        return Vec3::ZERO; // no light, or a sample that carries none
    };
    if !(ls.pdf > 0.0) {
        return Vec3::ZERO;
    }
    let wi = ls.wi;
    let wi_local = frame.to_local(wi);
    // The light point must be on the side the vertex faces (wo's side: every
    // non-delta model only reflects), and on the same side of ng and ns.
    if !(wi_local.z * wo_local.z > 0.0) || !(wi.dot(sp.n) * wi_local.z > 0.0) {
        return Vec3::ZERO;
    }
    let f = bsdf.eval(wo_local, wi_local) * wi_local.z.abs();
    if !(f.max_element() > 0.0) {
        return Vec3::ZERO;
    }
    let le = ls.radiance;
    if !(le.max_element() > 0.0) {
        return Vec3::ZERO;
    }
    // 1 / p_ω (the light's |cosθ_y| / d² is inside p_ω; |cosθ_x| is inside f).
    let pdf = if params.bias_is(BiasKind::NeeNoPdf) {
        // The seed's bug variant: forget the area density, keep the geometry term.
        ls.pdf / scene.lights.pdf_area(ls.prim).max(f32::MIN_POSITIVE)
    } else {
        ls.pdf
    };
    let inv_pdf = 1.0 / pdf;
    if !inv_pdf.is_finite() {
        return Vec3::ZERO;
    }
    let weight = match params.kind {
        IntegratorKind::Mis if !ls.is_delta => {
            power_heuristic(1, ls.pdf, 1, bsdf.pdf(wo_local, wi_local))
        }
        _ => 1.0,
    };
    if !(weight > 0.0) {
        return Vec3::ZERO;
    }
    let shadow = if ls.is_delta && ls.dist.is_finite() {
        // A point or spot light: no surface at the far end to offset from.
        lumis_geometry::spawn_ray_to_point(si.p, si.p_error, si.ng, ls.p)
    } else if ls.dist.is_finite() {
        spawn_ray_to(si.p, si.p_error, si.ng, ls.p, ls.p_error, ls.n)
    } else {
        spawn_ray(si.p, si.p_error, si.ng, wi)
    };
    counts.shadow += 1;
    if occluded(scene, params, &shadow) {
        return Vec3::ZERO;
    }
    le * f * (inv_pdf * weight * params.bias_factor(BiasKind::LightSample))
}
