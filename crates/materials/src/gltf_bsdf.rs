//! The glTF 2.0 metallic-roughness BSDF (glTF 2.0 specification, Appendix B),
//! made energy-conserving, with `KHR_materials_ior`, `KHR_materials_specular`
//! and `KHR_materials_transmission` (see `SCENES.md`, Materials).
//!
//! With m = metallic, t = transmission, α = roughness², c = base colour:
//!
//!   f = m · f_metal + (1 − m) · [(1 − t) · (f_spec + f_base) + t · f_interface]
//!
//! * f_metal = F_s(c, 1; wo·wm) D G2 / (4 cosθo cosθi): GGX, Schlick Fresnel
//!   with F0 = c (a perfect mirror, a Dirac delta, where α < [`MIRROR_ALPHA`]);
//! * f_spec = F_s(F0, F90; wo·wm) D G2 / (4 cosθo cosθi), the dielectric's
//!   specular layer, F0 = min(((η−1)/(η+1))² · specularColor, 1) · specular,
//!   F90 = specular (`KHR_materials_specular`); α clamped to [`crate::MIN_ALPHA`];
//! * f_base = c/π · (1 − E(μo)) (1 − E(μi)) / (1 − E_avg): the Lambertian base
//!   under the layer, E the layer's directional albedo and E_avg its
//!   hemispherical average ([`crate::albedo`]; Kulla & Conty 2017). Its albedo
//!   is c·(1 − E(μo)), so the pair reflects E(μo) + c(1 − E(μo)) ≤ 1, and the
//!   form is symmetric in (wo, wi) (reciprocal). With specular = 0, E = 0 and
//!   f = c/π: exactly the Lambertian [`crate::Bsdf::Diffuse`];
//! * f_interface: the dielectric interface of IOR η and the same α, with
//!   exact Fresnel reflection and refraction: the rough one of
//!   [`crate::rough_dielectric`] (Walter et al. 2007), or the smooth delta
//!   interface where α < [`MIRROR_ALPHA`].
//!
//! Two-sided like the other reflecting models: with `wo.z < 0` the frame is
//! mirrored (and the interface is seen with 1/η).
//!
//! **Sampling** picks one lobe with probability proportional to an estimate
//! of its albedo at μo (the metal's and the layer's from the table, the base's
//! c(1 − E(μo)), the interface's 1), each times its weight in the mixture;
//! [`MetallicRoughness::pdf`] is that mixture of the non-delta lobes'
//! densities, exactly. A delta lobe chosen returns `is_delta` with the
//! discrete probability of the choice.

use std::f32::consts::FRAC_1_PI;

use glam::{Vec2, Vec3};

use crate::{
    BsdfSample, MIRROR_ALPHA, Rgb, albedo, f0_from_ior, fresnel_schlick, luminance, microfacet,
    reflect, rough_dielectric,
};

/// Parameters of the glTF metallic-roughness BSDF at one point (after
/// textures). Plain data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetallicRoughness {
    /// Base colour c (linear, each channel in [0, 1]).
    pub base: Rgb,
    /// Metallic m in [0, 1].
    pub metallic: f32,
    /// glTF roughness in [0, 1] (α = roughness²).
    pub roughness: f32,
    /// IOR η (`KHR_materials_ior`, 1.5 by default), relative to the outside.
    pub eta: f32,
    /// `KHR_materials_specular.specularFactor` (× its texture's alpha): the layer's F90.
    pub specular: f32,
    /// `specularColorFactor` (× its texture).
    pub specular_color: Rgb,
    /// `KHR_materials_transmission.transmissionFactor` t in [0, 1].
    pub transmission: f32,
}

impl Default for MetallicRoughness {
    /// glTF's defaults: white, metallic 1, roughness 1, IOR 1.5, specular 1.
    fn default() -> Self {
        Self {
            base: Rgb::ONE,
            metallic: 1.0,
            roughness: 1.0,
            eta: 1.5,
            specular: 1.0,
            specular_color: Rgb::ONE,
            transmission: 0.0,
        }
    }
}

/// Lobe selection probabilities at one μo (they sum to 1).
#[derive(Clone, Copy, Debug)]
struct Lobes {
    metal: f32,
    spec: f32,
    base: f32,
    interface: f32,
}

impl MetallicRoughness {
    /// Sanitised copy: every parameter finite and in range (NaN → the lower bound).
    #[inline]
    #[must_use]
    pub fn sanitized(self) -> Self {
        let unit = |x: f32| x.max(0.0).min(1.0);
        let unit3 = |c: Rgb| Rgb::new(unit(c.x), unit(c.y), unit(c.z));
        Self {
            base: unit3(self.base),
            metallic: unit(self.metallic),
            roughness: unit(self.roughness),
            eta: self.eta.max(1e-4).min(1e4),
            specular: unit(self.specular),
            specular_color: Rgb::new(
                self.specular_color.x.max(0.0).min(1e4),
                self.specular_color.y.max(0.0).min(1e4),
                self.specular_color.z.max(0.0).min(1e4),
            ),
            transmission: unit(self.transmission),
        }
    }

    /// GGX α = roughness².
    #[inline]
    pub fn alpha(&self) -> f32 {
        self.roughness * self.roughness
    }

    /// The metal lobe is a perfect mirror.
    #[inline]
    fn metal_is_delta(&self) -> bool {
        !(self.alpha() >= MIRROR_ALPHA)
    }

    /// The specular layer's (F0, F90).
    #[inline]
    pub fn layer_fresnel(&self) -> (Rgb, f32) {
        let f0 =
            (Rgb::splat(f0_from_ior(self.eta)) * self.specular_color).min(Rgb::ONE) * self.specular;
        (f0, self.specular)
    }

    /// Whether the mixture has weight on the transmitting interface.
    #[inline]
    pub fn has_transmission(&self) -> bool {
        self.transmission > 0.0 && self.metallic < 1.0
    }

    /// Whether every lobe with non-zero weight is a Dirac delta.
    #[inline]
    pub fn is_delta(&self) -> bool {
        let delta = self.metal_is_delta();
        let w_metal = self.metallic;
        let w_layer = (1.0 - self.metallic) * (1.0 - self.transmission);
        let w_if = (1.0 - self.metallic) * self.transmission;
        !(w_layer > 0.0) && (!(w_metal > 0.0) || delta) && (!(w_if > 0.0) || delta)
    }

    #[inline]
    fn lobes(&self, mu: f32) -> Option<Lobes> {
        let alpha = microfacet::clamp_alpha(self.alpha());
        let m = self.metallic;
        let t = self.transmission;
        let w_metal = if m > 0.0 {
            m * luminance(albedo::specular_albedo(self.base, 1.0, mu, alpha)).max(1e-4)
        } else {
            0.0
        };
        let wl = (1.0 - m) * (1.0 - t);
        let (f0, f90) = self.layer_fresnel();
        let e = albedo::specular_albedo(f0, f90, mu, alpha);
        let w_spec = wl * luminance(e);
        let w_base = wl * luminance(self.base * (Rgb::ONE - e));
        let w_if = (1.0 - m) * t;
        let total = w_metal + w_spec + w_base + w_if;
        if !(total > 0.0) || !total.is_finite() {
            return None;
        }
        Some(Lobes {
            metal: w_metal / total,
            spec: w_spec / total,
            base: w_base / total,
            interface: w_if / total,
        })
    }

    /// Probabilities (metal, specular layer, base, interface) with which
    /// [`MetallicRoughness::sample`] picks each lobe for `wo` at cosine `cos_o`.
    pub fn lobe_probabilities(&self, cos_o: f32) -> [f32; 4] {
        self.lobes(cos_o.abs())
            .map_or([0.0; 4], |l| [l.metal, l.spec, l.base, l.interface])
    }

    /// The reflecting part (metal, layer, base) for wo, wi both with z > 0.
    #[inline]
    fn eval_reflection(&self, wo: Vec3, wi: Vec3) -> Rgb {
        let alpha = microfacet::clamp_alpha(self.alpha());
        let Some(wm) = microfacet::half_vector(wo, wi) else {
            return Rgb::ZERO;
        };
        let m = self.metallic;
        let t = self.transmission;
        let spec = microfacet::specular_no_fresnel(wo, wi, wm, alpha);
        let c = wo.dot(wm);
        let mut f = Rgb::ZERO;
        if m > 0.0 && !self.metal_is_delta() {
            f += m * spec * fresnel_schlick(self.base, c);
        }
        let wl = (1.0 - m) * (1.0 - t);
        if wl > 0.0 {
            let (f0, f90) = self.layer_fresnel();
            let fs = schlick_f90(f0, f90, c);
            let eo = albedo::specular_albedo(f0, f90, wo.z, alpha);
            let ei = albedo::specular_albedo(f0, f90, wi.z, alpha);
            let eavg = albedo::specular_albedo_average(f0, f90, alpha);
            let norm = (Rgb::ONE - eavg).max(Rgb::splat(1e-6));
            let base = self.base * FRAC_1_PI * (Rgb::ONE - eo) * (Rgb::ONE - ei) / norm;
            f += wl * (spec * fs + base);
        }
        if self.has_transmission() && !self.metal_is_delta() {
            f += (1.0 - m) * t * rough_dielectric::eval(wo, wi, self.eta, alpha);
        }
        f
    }

    /// f(wo, wi) without the cosine, the delta lobes excluded.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if !(wo.z != 0.0) || !(wi.z != 0.0) {
            return Rgb::ZERO;
        }
        let (wo, wi, eta) = self.upper(wo, wi);
        if wi.z > 0.0 {
            Self { eta, ..*self }.eval_reflection(wo, wi)
        } else if self.has_transmission() && !self.metal_is_delta() {
            let alpha = microfacet::clamp_alpha(self.alpha());
            (1.0 - self.metallic)
                * self.transmission
                * rough_dielectric::eval_rgb(wo, wi, eta, alpha)
        } else {
            Rgb::ZERO
        }
    }

    /// Mirrors the frame so that `wo.z > 0`; the interface's η becomes 1/η.
    #[inline]
    fn upper(&self, wo: Vec3, wi: Vec3) -> (Vec3, Vec3, f32) {
        if wo.z < 0.0 {
            (
                Vec3::new(wo.x, wo.y, -wo.z),
                Vec3::new(wi.x, wi.y, -wi.z),
                1.0 / self.eta,
            )
        } else {
            (wo, wi, self.eta)
        }
    }

    /// The mixture density of the non-delta lobes (solid angle).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !(wo.z != 0.0) || !(wi.z != 0.0) {
            return 0.0;
        }
        let (wo, wi, eta) = self.upper(wo, wi);
        let Some(l) = self.lobes(wo.z) else {
            return 0.0;
        };
        self.pdf_upper(&l, wo, wi, eta)
    }

    #[inline]
    fn pdf_upper(&self, l: &Lobes, wo: Vec3, wi: Vec3, eta: f32) -> f32 {
        let alpha = microfacet::clamp_alpha(self.alpha());
        let rough = !self.metal_is_delta();
        let mut p = 0.0;
        if wi.z > 0.0 {
            let p_metal = if rough { l.metal } else { 0.0 };
            let p_ggx = p_metal + l.spec;
            if p_ggx > 0.0 {
                p += p_ggx * microfacet::reflection_pdf(wo, wi, alpha);
            }
            p += l.base * wi.z * FRAC_1_PI;
        }
        if rough && l.interface > 0.0 {
            p += l.interface * rough_dielectric::pdf(wo, wi, eta, alpha);
        }
        if p.is_finite() { p } else { 0.0 }
    }

    /// Samples `wi`: `uc` picks the lobe (and, rescaled, the interface's
    /// reflection or refraction), `u` the direction.
    #[inline]
    pub fn sample(&self, wo: Vec3, uc: f32, u: Vec2) -> Option<BsdfSample> {
        if !(wo.z != 0.0) {
            return None;
        }
        let flip = wo.z < 0.0;
        let (wo, _, eta) = self.upper(wo, Vec3::Z);
        let l = self.lobes(wo.z)?;
        let alpha = microfacet::clamp_alpha(self.alpha());
        let back = |w: Vec3| if flip { Vec3::new(w.x, w.y, -w.z) } else { w };
        let delta = self.metal_is_delta();
        let c1 = l.metal;
        let c2 = c1 + l.spec;
        let c3 = c2 + l.base;
        let wi = if uc < c1 {
            if delta {
                let wi = Vec3::new(-wo.x, -wo.y, wo.z);
                let w = self.metallic * fresnel_schlick(self.base, wo.z) / l.metal;
                return delta_sample(back(wi), w, l.metal);
            }
            upper_only(reflect(
                wo,
                microfacet::sample_visible_normal(wo, alpha, u)?,
            ))?
        } else if uc < c2 {
            upper_only(reflect(
                wo,
                microfacet::sample_visible_normal(wo, alpha, u)?,
            ))?
        } else if uc < c3 || !(l.interface > 0.0) {
            lumis_sampling::warp::square_to_cosine_hemisphere(u)
        } else {
            // Rescale uc to [0, 1) within the interface's share.
            let uc2 = ((uc - c3) / l.interface).max(0.0).min(1.0 - f32::EPSILON);
            let k = (1.0 - self.metallic) * self.transmission / l.interface;
            if delta {
                let s = crate::sample_dielectric(eta, wo, uc2)?;
                return delta_sample(back(s.wi), s.weight * k, s.pdf * l.interface);
            }
            rough_dielectric::sample(wo, eta, alpha, uc2, u)?.0
        };
        if !(wi.z != 0.0) || (wi.z < 0.0 && !(l.interface > 0.0)) {
            return None;
        }
        let pdf = self.pdf_upper(&l, wo, wi, eta);
        if !(pdf > 0.0) {
            return None;
        }
        let f = if wi.z > 0.0 {
            Self { eta, ..*self }.eval_reflection(wo, wi)
        } else {
            (1.0 - self.metallic)
                * self.transmission
                * rough_dielectric::eval_rgb(wo, wi, eta, alpha)
        };
        let weight = f * (wi.z.abs() / pdf);
        if !weight.is_finite() {
            return None;
        }
        Some(BsdfSample {
            wi: back(wi),
            weight,
            pdf,
            is_delta: false,
        })
    }
}

/// A reflection lobe's sample: discarded below the surface (its density
/// there belongs to no lobe of the mixture but the interface's).
#[inline]
fn upper_only(wi: Vec3) -> Option<Vec3> {
    (wi.z > 0.0).then_some(wi)
}

#[inline]
fn delta_sample(wi: Vec3, weight: Rgb, pdf: f32) -> Option<BsdfSample> {
    (pdf > 0.0 && weight.is_finite()).then_some(BsdfSample {
        wi,
        weight,
        pdf,
        is_delta: true,
    })
}

/// Schlick with F90: F0 + (F90 − F0)(1 − |c|)⁵ (per channel).
#[inline]
pub fn schlick_f90(f0: Rgb, f90: f32, c: f32) -> Rgb {
    let m = (1.0 - c.abs().min(1.0)).max(0.0);
    let m5 = m * m * m * m * m;
    f0 + (Rgb::splat(f90) - f0) * m5
}
