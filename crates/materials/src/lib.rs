//! The four material models of lumis: Lambertian **diffuse**, smooth
//! **dielectric** (glass), GGX **conductor** (metal, or a perfect mirror), and
//! **plastic** (a Lambertian base under a GGX dielectric coat, glTF
//! `fresnel_mix`). See `/work/shared/SCENES.md` for how scenes map onto them.
//!
//! # Conventions
//!
//! * Every [`Bsdf`] method works in the **local shading frame**: z is the
//!   shading normal, `wo` points away from the surface towards the previous
//!   path vertex, `wi` away from the surface towards the next one. All
//!   directions are unit vectors. Build the frame with
//!   `lumis_sampling::frame::Frame::from_normal(ns)`.
//! * [`Bsdf::eval`] returns f(wo, wi) without the cosine; [`Bsdf::pdf`] is a
//!   solid-angle density; [`BsdfSample::weight`] is f·|cosθi|/pdf.
//! * **Two-sidedness.** The reflecting models (diffuse, conductor, plastic)
//!   are two-sided: if `wo.z < 0` the frame is flipped (z → −z) so that the
//!   surface seen from below behaves exactly as seen from above. They only
//!   reflect: f = 0 and pdf = 0 unless `wo.z` and `wi.z` are non-zero with the
//!   same sign. The dielectric uses the sign of `wo.z` to know whether the path
//!   is outside (`wo.z > 0`, the side the shading normal points to, IOR 1) or
//!   inside (`wo.z < 0`, IOR `eta`).
//! * **Exact grazing.** A `wo` with `wo.z == 0` lies in the tangent plane:
//!   every model returns `f = 0`, `pdf = 0` and `sample → None`.
//! * **Shading vs geometric normal.** This crate sees the shading frame only.
//!   The integrator must reject a sampled (or light) direction whose side with
//!   respect to the *geometric* normal disagrees with its side with respect to
//!   the shading normal (sign(wi·ng) ≠ sign(wi·ns)), and likewise for `wo`;
//!   that avoids light leaks through interpolated normals.
//! * **Delta lobes** (smooth dielectric, conductor with α < [`MIRROR_ALPHA`]):
//!   `eval` and `pdf` are 0; `sample` returns `is_delta = true`, `pdf` = the
//!   *discrete* probability of the chosen lobe (F or 1 − F for the
//!   dielectric, 1 for the mirror), and `weight` = the ratio of the delta's
//!   coefficient to that probability.
//! * **No NaN, no infinity**: for any pair of unit directions (including
//!   grazing, normal, `wo == wi`, `wo == −wi`) every method returns finite
//!   values, provided the material parameters are finite (use the checked
//!   constructors such as [`Bsdf::conductor`]); `eta` and `alpha` are sanitised
//!   anyway.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use lumis_materials::{Bsdf, Rgb};
//!
//! let bsdf = Bsdf::diffuse(Rgb::splat(0.5)).unwrap();
//! let wo = Vec3::new(0.0, 0.6, 0.8);
//! let s = bsdf.sample(wo, 0.3, Vec2::new(0.2, 0.7)).unwrap();
//! let f = bsdf.eval(wo, s.wi);
//! let expect = f * s.wi.z.abs() / s.pdf;
//! assert!((s.weight - expect).abs().max_element() < 1e-5);
//! ```

// `!(x > 0.0)` is deliberate throughout: a NaN must take the rejecting
// branch. Likewise `x.max(lo).min(hi)` instead of `clamp`: it maps a NaN to
// a bound, where `clamp` would propagate it.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::manual_clamp)]
#![deny(missing_docs)]

use std::f32::consts::FRAC_1_PI;
use std::fmt;

use glam::{Vec2, Vec3};

pub mod albedo;
pub mod fresnel;
pub mod gltf_bsdf;
pub mod microfacet;
pub mod rough_dielectric;

pub use fresnel::{
    f0_from_ior, fresnel_dielectric, fresnel_schlick, fresnel_schlick_scalar, reflect, refract,
};
pub use gltf_bsdf::MetallicRoughness;
pub use microfacet::MIN_ALPHA;

/// Linear Rec. 709 RGB.
pub type Rgb = Vec3;

/// Conductors with α below this are perfect mirrors (a Dirac delta).
pub const MIRROR_ALPHA: f32 = 1e-3;

/// Luminance of linear Rec. 709 RGB: 0.2126 R + 0.7152 G + 0.0722 B.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// A BSDF: plain data, evaluated in the local shading frame (see the crate docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    /// Lambertian reflection: f = albedo/π, sampled cosine-weighted.
    Diffuse {
        /// Reflectance in [0, 1] per channel.
        albedo: Rgb,
    },
    /// Smooth dielectric interface (glass): exact Fresnel reflection plus
    /// Snell refraction, both Dirac deltas.
    Dielectric {
        /// IOR inside / IOR outside; the outside is the side the shading normal
        /// points to.
        eta: f32,
    },
    /// GGX microfacet conductor with Schlick Fresnel; a perfect mirror for
    /// α < [`MIRROR_ALPHA`].
    Conductor {
        /// Reflectance at normal incidence (the base colour).
        f0: Rgb,
        /// GGX α (= roughness²), used directly; clamped to ≤ 1.
        alpha: f32,
    },
    /// Lambertian base under a GGX dielectric coat, glTF `fresnel_mix`:
    /// f = (1 − F)·albedo/π + F·D·G2/(4|cosθo||cosθi|), F = Schlick(F0, |wo·h|),
    /// F0 = ((1 − η)/(1 + η))². α is clamped to [[`MIN_ALPHA`], 1], so the coat
    /// is never a delta (`is_delta()` is false even for α = 0: a very sharp
    /// but finite lobe). Like the glTF form it copies, it is not exactly energy
    /// conserving (the base is weighted by 1 − F(|wo·h|), not by one minus the
    /// coat's albedo): a white base reflects ≈ 1.03 at cosθo = 0.5 and up to
    /// ≈ 1.3 towards grazing.
    Plastic {
        /// Base (diffuse) reflectance.
        albedo: Rgb,
        /// Coat IOR (relative to the outside).
        eta: f32,
        /// Coat GGX α (= roughness²).
        alpha: f32,
    },
    /// The glTF metallic-roughness BSDF, energy-conserving, with IOR,
    /// specular and (smooth or rough) transmission: see [`gltf_bsdf`].
    MetallicRoughness(MetallicRoughness),
}

/// One sampled direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// The sampled direction (unit, local frame).
    pub wi: Vec3,
    /// f·|cosθi|/pdf (for a delta lobe: coefficient / discrete probability);
    /// for refraction it includes the radiance scaling 1/η′² (see [`Bsdf::sample`]).
    pub weight: Rgb,
    /// Solid-angle density of `wi`, or the discrete probability of the chosen
    /// lobe when `is_delta`. Always > 0.
    pub pdf: f32,
    /// Whether `wi` was drawn from a Dirac delta lobe (MIS must not weight it).
    pub is_delta: bool,
}

/// A material as stored in a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name from the scene file (may be empty).
    pub name: String,
    /// The scattering model (before any texture is applied).
    pub bsdf: Bsdf,
    /// Emitted radiance, the same on both sides of the surface.
    pub emission: Rgb,
    /// Index into the scene's textures of the base-colour texture, if any; the
    /// scene multiplies its texel in with [`Bsdf::with_base_color`].
    pub base_color_texture: Option<u32>,
}

impl Material {
    /// A non-emissive, untextured material.
    pub fn new(name: impl Into<String>, bsdf: Bsdf) -> Self {
        Self {
            name: name.into(),
            bsdf,
            emission: Rgb::ZERO,
            base_color_texture: None,
        }
    }

    /// Whether the material emits (any channel of `emission` > 0).
    #[inline]
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

/// A material parameter that is out of range (returned by the checked constructors).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaterialError {
    /// A colour with a negative or non-finite channel.
    InvalidColor {
        /// Which parameter.
        parameter: &'static str,
        /// The offending value.
        value: [f32; 3],
    },
    /// An IOR that is not finite and > 0.
    InvalidIor(f32),
    /// A roughness α that is not finite and ≥ 0.
    InvalidAlpha(f32),
    /// A factor (metallic, roughness, specular, transmission) outside [0, 1].
    InvalidFactor {
        /// Which parameter.
        parameter: &'static str,
        /// The offending value.
        value: f32,
    },
}

impl fmt::Display for MaterialError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MaterialError::InvalidColor { parameter, value } => write!(
                f,
                "invalid {parameter} {value:?}: channels must be finite and non-negative"
            ),
            MaterialError::InvalidIor(v) => {
                write!(f, "invalid index of refraction {v}: must be finite and > 0")
            }
            MaterialError::InvalidAlpha(v) => {
                write!(f, "invalid roughness alpha {v}: must be finite and >= 0")
            }
            MaterialError::InvalidFactor { parameter, value } => {
                write!(f, "invalid {parameter} {value}: must lie in [0, 1]")
            }
        }
    }
}

impl std::error::Error for MaterialError {}

fn check_color(parameter: &'static str, c: Rgb) -> Result<(), MaterialError> {
    if c.is_finite() && c.min_element() >= 0.0 {
        Ok(())
    } else {
        Err(MaterialError::InvalidColor {
            parameter,
            value: c.to_array(),
        })
    }
}

fn check_ior(eta: f32) -> Result<(), MaterialError> {
    if eta.is_finite() && eta > 0.0 {
        Ok(())
    } else {
        Err(MaterialError::InvalidIor(eta))
    }
}

fn check_alpha(alpha: f32) -> Result<(), MaterialError> {
    if alpha.is_finite() && alpha >= 0.0 {
        Ok(())
    } else {
        Err(MaterialError::InvalidAlpha(alpha))
    }
}

/// Flips the frame so that `wo` is on the upper side (two-sided reflection).
#[inline]
fn to_upper(wo: Vec3, wi: Vec3) -> (Vec3, Vec3) {
    if wo.z < 0.0 {
        (Vec3::new(wo.x, wo.y, -wo.z), Vec3::new(wi.x, wi.y, -wi.z))
    } else {
        (wo, wi)
    }
}

/// Sanitised IOR: NaN or ≤ 0 would make Snell's law meaningless.
#[inline]
fn safe_eta(eta: f32) -> f32 {
    eta.max(1e-4).min(1e4)
}

/// Cosine-weighted hemisphere sample (density cosθ/π), from lumis-sampling.
#[inline]
fn cosine_sample(u: Vec2) -> Vec3 {
    lumis_sampling::warp::square_to_cosine_hemisphere(u)
}

impl Bsdf {
    /// Checked constructor: Lambertian with `albedo` (finite, ≥ 0).
    pub fn diffuse(albedo: Rgb) -> Result<Bsdf, MaterialError> {
        check_color("albedo", albedo)?;
        Ok(Bsdf::Diffuse { albedo })
    }

    /// Checked constructor: smooth dielectric with relative IOR `eta` (finite, > 0).
    pub fn dielectric(eta: f32) -> Result<Bsdf, MaterialError> {
        check_ior(eta)?;
        Ok(Bsdf::Dielectric { eta })
    }

    /// Checked constructor: GGX conductor (mirror when `alpha` < [`MIRROR_ALPHA`]).
    pub fn conductor(f0: Rgb, alpha: f32) -> Result<Bsdf, MaterialError> {
        check_color("f0", f0)?;
        check_alpha(alpha)?;
        Ok(Bsdf::Conductor { f0, alpha })
    }

    /// Checked constructor: plastic (Lambertian base, GGX dielectric coat).
    pub fn plastic(albedo: Rgb, eta: f32, alpha: f32) -> Result<Bsdf, MaterialError> {
        check_color("albedo", albedo)?;
        check_ior(eta)?;
        check_alpha(alpha)?;
        Ok(Bsdf::Plastic { albedo, eta, alpha })
    }

    /// Checks the parameters of an already-built value (same rules as the constructors).
    pub fn validate(&self) -> Result<(), MaterialError> {
        match *self {
            Bsdf::Diffuse { albedo } => check_color("albedo", albedo),
            Bsdf::Dielectric { eta } => check_ior(eta),
            Bsdf::Conductor { f0, alpha } => {
                check_color("f0", f0)?;
                check_alpha(alpha)
            }
            Bsdf::Plastic { albedo, eta, alpha } => {
                check_color("albedo", albedo)?;
                check_ior(eta)?;
                check_alpha(alpha)
            }
            Bsdf::MetallicRoughness(p) => {
                check_color("base colour", p.base)?;
                check_color("specular colour", p.specular_color)?;
                check_ior(p.eta)?;
                for (parameter, value) in [
                    ("metallic", p.metallic),
                    ("roughness", p.roughness),
                    ("specular", p.specular),
                    ("transmission", p.transmission),
                ] {
                    if !(0.0..=1.0).contains(&value) {
                        return Err(MaterialError::InvalidFactor { parameter, value });
                    }
                }
                Ok(())
            }
        }
    }

    /// Whether the model reflects and transmits nothing at all: `eval` is 0
    /// and every sample's weight is 0, for every pair of directions (a
    /// lamp's usual black body). Only a black Lambertian, or a glTF material
    /// that is a black non-metal with no specular layer and no
    /// transmission: a conductor or a coat still reflects at grazing angles
    /// (Schlick's Fresnel tends to 1) whatever its colour.
    #[inline]
    pub fn is_black(&self) -> bool {
        match *self {
            Bsdf::Diffuse { albedo } => albedo == Rgb::ZERO,
            Bsdf::MetallicRoughness(p) => {
                p.base == Rgb::ZERO
                    && p.metallic == 0.0
                    && p.specular == 0.0
                    && p.transmission == 0.0
            }
            Bsdf::Dielectric { .. } | Bsdf::Conductor { .. } | Bsdf::Plastic { .. } => false,
        }
    }

    /// Whether every lobe is a Dirac delta: the smooth dielectric, and the
    /// conductor with α < [`MIRROR_ALPHA`]. For these `eval` and `pdf` are 0
    /// and only `sample` produces directions.
    #[inline]
    pub fn is_delta(&self) -> bool {
        match *self {
            Bsdf::Dielectric { .. } => true,
            Bsdf::Conductor { alpha, .. } => !(alpha >= MIRROR_ALPHA),
            Bsdf::Diffuse { .. } | Bsdf::Plastic { .. } => false,
            Bsdf::MetallicRoughness(p) => p.is_delta(),
        }
    }

    /// Whether the model can transmit (send `wi` to the other side of the surface).
    #[inline]
    pub fn has_transmission(&self) -> bool {
        match self {
            Bsdf::Dielectric { .. } => true,
            Bsdf::MetallicRoughness(p) => p.has_transmission(),
            _ => false,
        }
    }

    /// The relative IOR of a transmitting model (for the integrator's
    /// radiance-scaling bookkeeping, pbrt-v4 `etaScale`), `None` otherwise.
    #[inline]
    pub fn transmission_eta(&self) -> Option<f32> {
        match *self {
            Bsdf::Dielectric { eta } => Some(safe_eta(eta)),
            Bsdf::MetallicRoughness(p) if p.has_transmission() => Some(safe_eta(p.eta)),
            _ => None,
        }
    }

    /// Multiplies the base colour by a texture value: the albedo of diffuse and
    /// plastic, F0 of the conductor; the dielectric is unchanged.
    #[inline]
    #[must_use]
    pub fn with_base_color(self, texel: Rgb) -> Bsdf {
        match self {
            Bsdf::Diffuse { albedo } => Bsdf::Diffuse {
                albedo: albedo * texel,
            },
            Bsdf::Conductor { f0, alpha } => Bsdf::Conductor {
                f0: f0 * texel,
                alpha,
            },
            Bsdf::Plastic { albedo, eta, alpha } => Bsdf::Plastic {
                albedo: albedo * texel,
                eta,
                alpha,
            },
            d @ Bsdf::Dielectric { .. } => d,
            Bsdf::MetallicRoughness(p) => Bsdf::MetallicRoughness(MetallicRoughness {
                base: p.base * texel,
                ..p
            }),
        }
    }

    /// Evaluates f(wo, wi) (no cosine factor). Zero for delta lobes, for
    /// `wo`/`wi` on opposite sides (all non-delta models only reflect) and for
    /// exactly grazing directions.
    ///
    /// * Diffuse: albedo/π.
    /// * Conductor: F(wo·wm)·D(wm)·G2(wo,wi)/(4|cosθo||cosθi|), wm = normalize(wo+wi),
    ///   F Schlick with F0, G2 height-correlated Smith (Heitz 2014).
    /// * Plastic: (1 − F)·albedo/π + F·D·G2/(4|cosθo||cosθi|),
    ///   F = F0 + (1 − F0)(1 − |wo·wm|)⁵ (glTF 2.0 Appendix B `fresnel_mix`).
    ///
    /// Reciprocal: f(wo, wi) = f(wi, wo).
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if let Bsdf::MetallicRoughness(p) = self {
            return p.eval(wo, wi);
        }
        if self.is_delta() || !(wo.z * wi.z > 0.0) {
            return Rgb::ZERO;
        }
        let (wo, wi) = to_upper(wo, wi);
        match *self {
            Bsdf::Diffuse { albedo } => albedo * FRAC_1_PI,
            Bsdf::Conductor { f0, alpha } => {
                let alpha = microfacet::clamp_alpha(alpha);
                let Some(wm) = microfacet::half_vector(wo, wi) else {
                    return Rgb::ZERO;
                };
                let spec = microfacet::specular_no_fresnel(wo, wi, wm, alpha);
                fresnel_schlick(f0, wo.dot(wm)) * spec
            }
            Bsdf::Plastic { albedo, eta, alpha } => {
                let alpha = microfacet::clamp_alpha(alpha);
                let Some(wm) = microfacet::half_vector(wo, wi) else {
                    return Rgb::ZERO;
                };
                let f = fresnel_schlick_scalar(f0_from_ior(safe_eta(eta)), wo.dot(wm));
                let spec = microfacet::specular_no_fresnel(wo, wi, wm, alpha);
                (1.0 - f) * FRAC_1_PI * albedo + Rgb::splat(f * spec)
            }
            Bsdf::Dielectric { .. } | Bsdf::MetallicRoughness(_) => Rgb::ZERO,
        }
    }

    /// Solid-angle density with which [`Bsdf::sample`] produces `wi` given `wo`
    /// (zero for delta lobes and wherever `eval` is zero by geometry).
    ///
    /// * Diffuse: |cosθi|/π.
    /// * Conductor: the visible-normal density reflected,
    ///   D_wo(wm)/(4|wo·wm|) = G1(wo)·D(wm)/(4|cosθo|) (Heitz 2018). Samples whose
    ///   reflection falls below the surface are discarded by `sample`, so this
    ///   integrates over the upper hemisphere to 1 minus that (small) probability.
    /// * Plastic: p_spec·(conductor density) + (1 − p_spec)·|cosθi|/π, with the
    ///   lobe probability p_spec of [`Bsdf::plastic_specular_probability`].
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if let Bsdf::MetallicRoughness(p) = self {
            return p.pdf(wo, wi);
        }
        if self.is_delta() || !(wo.z * wi.z > 0.0) {
            return 0.0;
        }
        let (wo, wi) = to_upper(wo, wi);
        match *self {
            Bsdf::Diffuse { .. } => wi.z * FRAC_1_PI,
            Bsdf::Conductor { alpha, .. } => {
                microfacet::reflection_pdf(wo, wi, microfacet::clamp_alpha(alpha))
            }
            Bsdf::Plastic { albedo, eta, alpha } => {
                let p_spec = plastic_p_spec(albedo, eta, wo.z);
                let spec = microfacet::reflection_pdf(wo, wi, microfacet::clamp_alpha(alpha));
                p_spec * spec + (1.0 - p_spec) * wi.z * FRAC_1_PI
            }
            Bsdf::Dielectric { .. } | Bsdf::MetallicRoughness(_) => 0.0,
        }
    }

    /// Probability with which the plastic's sampler picks the specular coat
    /// lobe for a `wo` at cosine `cos_o`: Fs/(Fs + (1 − Fs)·lum(albedo)) with
    /// Fs = Schlick(F0, |cos_o|) (an estimate of the two lobes' albedos); 0.5
    /// when both vanish. `None` for the other models.
    pub fn plastic_specular_probability(&self, cos_o: f32) -> Option<f32> {
        match *self {
            Bsdf::Plastic { albedo, eta, .. } => Some(plastic_p_spec(albedo, eta, cos_o)),
            _ => None,
        }
    }

    /// Samples `wi` given `wo`. `uc` (in [0, 1)) chooses a lobe, `u` (in [0, 1)²)
    /// the direction. Returns `None` when the sample is absorbed or degenerate
    /// (grazing `wo`, a microfacet reflection below the surface).
    ///
    /// * Diffuse: cosine-weighted on `wo`'s side; weight = albedo.
    /// * Conductor: visible normal wm (Dupuy & Benyoub 2023), wi = reflect(wo, wm);
    ///   weight = F(wo·wm)·G2(wo,wi)/G1(wo). With α < [`MIRROR_ALPHA`]: the mirror
    ///   direction, weight = Schlick(F0, |cosθo|), `pdf = 1`, delta.
    /// * Plastic: the coat lobe with probability p_spec, else the cosine lobe;
    ///   `pdf` is the full mixture density of [`Bsdf::pdf`] and
    ///   weight = eval·|cosθi|/pdf, so the estimator is exact for any `wi`.
    /// * Dielectric (delta): reflection with probability F =
    ///   [`fresnel_dielectric`]`(cosθo, η)` (1 under total internal reflection),
    ///   weight 1, `pdf = F`; otherwise refraction by Snell's law with
    ///   `pdf = 1 − F` and weight **1/η′²**, where η′ = η_t/η_i is the ratio of
    ///   the IOR on `wi`'s side to the IOR on `wo`'s side (η′ = η entering,
    ///   `wo.z > 0`; 1/η leaving). This is the radiance-transport (camera path)
    ///   scaling: radiance L arriving along −wi becomes L/η′² on `wo`'s side
    ///   (pbrt-v4 `TransportMode::Radiance`). Before that scaling the two
    ///   weights times their probabilities give R + T = F + (1 − F) = 1.
    #[inline]
    pub fn sample(&self, wo: Vec3, uc: f32, u: Vec2) -> Option<BsdfSample> {
        if !(wo.z != 0.0) {
            return None;
        }
        match *self {
            Bsdf::Dielectric { eta } => sample_dielectric(safe_eta(eta), wo, uc),
            Bsdf::MetallicRoughness(p) => p.sample(wo, uc, u),
            Bsdf::Diffuse { albedo } => {
                let flip = wo.z < 0.0;
                let wi = cosine_sample(u);
                let pdf = wi.z * FRAC_1_PI;
                if !(pdf > 0.0) {
                    return None;
                }
                Some(BsdfSample {
                    wi: flip_z(wi, flip),
                    weight: albedo,
                    pdf,
                    is_delta: false,
                })
            }
            Bsdf::Conductor { f0, alpha } => {
                let flip = wo.z < 0.0;
                let wo = flip_z(wo, flip);
                if !(alpha >= MIRROR_ALPHA) {
                    let wi = Vec3::new(-wo.x, -wo.y, wo.z);
                    return Some(BsdfSample {
                        wi: flip_z(wi, flip),
                        weight: fresnel_schlick(f0, wo.z),
                        pdf: 1.0,
                        is_delta: true,
                    });
                }
                let alpha = microfacet::clamp_alpha(alpha);
                let wm = microfacet::sample_visible_normal(wo, alpha, u)?;
                let wi = reflect(wo, wm);
                if !(wi.z > 0.0) {
                    return None;
                }
                let pdf = microfacet::reflection_pdf(wo, wi, alpha);
                self.reflection_sample(wo, wi, pdf, flip)
            }
            Bsdf::Plastic { albedo, eta, alpha } => {
                let flip = wo.z < 0.0;
                let wo = flip_z(wo, flip);
                let p_spec = plastic_p_spec(albedo, eta, wo.z);
                let wi = if uc < p_spec {
                    let wm =
                        microfacet::sample_visible_normal(wo, microfacet::clamp_alpha(alpha), u)?;
                    reflect(wo, wm)
                } else {
                    cosine_sample(u)
                };
                if !(wi.z > 0.0) {
                    return None;
                }
                self.reflection_sample(wo, wi, self.pdf(wo, wi), flip)
            }
        }
    }

    /// The sample of a non-delta reflection at `wi`, drawn with density `pdf`
    /// (`wo` and `wi` in the frame where `wo.z > 0`): weight = f·cosθi/pdf.
    /// `None` where the density vanishes or the weight is not finite; `flip`
    /// maps `wi` back to the side `wo` really is on.
    #[inline]
    fn reflection_sample(&self, wo: Vec3, wi: Vec3, pdf: f32, flip: bool) -> Option<BsdfSample> {
        if !(pdf > 0.0) {
            return None;
        }
        let weight = self.eval(wo, wi) * (wi.z / pdf);
        if !weight.is_finite() {
            return None;
        }
        Some(BsdfSample {
            wi: flip_z(wi, flip),
            weight,
            pdf,
            is_delta: false,
        })
    }
}

#[inline]
fn flip_z(v: Vec3, flip: bool) -> Vec3 {
    if flip { Vec3::new(v.x, v.y, -v.z) } else { v }
}

#[inline]
fn plastic_p_spec(albedo: Rgb, eta: f32, cos_o: f32) -> f32 {
    let fs = fresnel_schlick_scalar(f0_from_ior(safe_eta(eta)), cos_o);
    let diffuse = (1.0 - fs) * luminance(albedo).max(0.0);
    let total = fs + diffuse;
    if total > 0.0 && total.is_finite() {
        (fs / total).clamp(0.0, 1.0)
    } else {
        0.5
    }
}

/// Smooth dielectric sampling; see [`Bsdf::sample`]. `wo.z != 0`.
#[inline]
pub(crate) fn sample_dielectric(eta: f32, wo: Vec3, uc: f32) -> Option<BsdfSample> {
    let cos_o = wo.z;
    let f = fresnel_dielectric(cos_o, eta);
    if uc < f {
        // Reflection (includes total internal reflection, where f = 1).
        return Some(BsdfSample {
            wi: Vec3::new(-wo.x, -wo.y, wo.z),
            weight: Rgb::ONE,
            pdf: f,
            is_delta: true,
        });
    }
    // Refraction: η′ = IOR on wi's side / IOR on wo's side.
    let (n, etap) = if cos_o > 0.0 {
        (Vec3::Z, eta)
    } else {
        (-Vec3::Z, 1.0 / eta)
    };
    let wi = refract(wo, n, etap)?;
    let pdf = 1.0 - f;
    if !(pdf > 0.0) {
        return None;
    }
    Some(BsdfSample {
        wi,
        weight: Rgb::splat(1.0 / (etap * etap)),
        pdf,
        is_delta: true,
    })
}
