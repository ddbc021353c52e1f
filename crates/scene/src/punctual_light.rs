//! Punctual lights: point, spot and directional (glTF `KHR_lights_punctual`).
//!
//! Dirac deltas in position (point, spot) or direction (directional): only
//! light sampling reaches them, a BSDF-sampled ray never does, so a sample
//! carries no MIS weight and its "density" is the selection probability
//! alone (pbrt-v4 §12.1–12.4).
//!
//! Units (SCENES.md): intensity I in W·sr⁻¹ (point, spot), irradiance E in
//! W·m⁻² on a surface facing the light (directional). The incident term a
//! sample carries is I·falloff/d² (point, spot) or E (directional): the
//! estimator multiplies it by f·|cosθ| only.

// `!(x > 0.0)` is deliberate: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::Vec3;

use crate::lights::luminance;

type Rgb = Vec3;

/// A point light at `position` radiating `intensity` (W·sr⁻¹) in every direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    pub intensity: Rgb,
}

/// A spot light at `position` shining along the unit `direction`; the
/// intensity at angle α to the axis is I·t², t = clamp((cos α − cos_outer) /
/// (cos_inner − cos_outer), 0, 1) (the glTF specification's cone falloff,
/// squared as SCENES.md fixes it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    pub position: Vec3,
    pub direction: Vec3,
    pub intensity: Rgb,
    pub cos_inner: f32,
    pub cos_outer: f32,
}

/// A directional light whose light travels along the unit `direction`,
/// giving irradiance `irradiance` (W·m⁻²) on a surface facing it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    pub direction: Vec3,
    pub irradiance: Rgb,
}

/// One punctual light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PunctualLight {
    Point(PointLight),
    Spot(SpotLight),
    Directional(DirectionalLight),
}

/// The incident light of a punctual light at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PunctualSample {
    /// Unit direction from the receiving point towards the light.
    pub wi: Vec3,
    /// Distance to the light; `f32::INFINITY` for a directional light.
    pub dist: f32,
    /// The light's position (the receiving point + `wi` for a directional light).
    pub p: Vec3,
    /// Incident term: I·falloff/d², or E.
    pub radiance: Rgb,
}

impl SpotLight {
    /// The cone falloff t² for cos α = `cos_a`.
    #[inline]
    pub fn falloff(&self, cos_a: f32) -> f32 {
        let width = self.cos_inner - self.cos_outer;
        let t = if width > 0.0 {
            ((cos_a - self.cos_outer) / width).clamp(0.0, 1.0)
        } else if cos_a >= self.cos_outer {
            1.0
        } else {
            0.0
        };
        t * t
    }
}

impl PunctualLight {
    /// The light moved by the affine transform `m` (a manifest placing a file).
    pub fn transformed(self, m: &glam::Mat4) -> PunctualLight {
        let dir = |d: Vec3| m.transform_vector3(d).normalize_or(d);
        match self {
            PunctualLight::Point(l) => PunctualLight::Point(PointLight {
                position: m.transform_point3(l.position),
                ..l
            }),
            PunctualLight::Spot(l) => PunctualLight::Spot(SpotLight {
                position: m.transform_point3(l.position),
                direction: dir(l.direction),
                ..l
            }),
            PunctualLight::Directional(l) => PunctualLight::Directional(DirectionalLight {
                direction: dir(l.direction),
                ..l
            }),
        }
    }

    /// Short kind name: "point", "spot", "directional".
    pub fn kind_name(&self) -> &'static str {
        match self {
            PunctualLight::Point(_) => "point",
            PunctualLight::Spot(_) => "spot",
            PunctualLight::Directional(_) => "directional",
        }
    }

    /// Radiant power for light selection (SCENES.md): point 4π·lum(I); spot
    /// 2π·lum(I)·(1 − (cos inner + cos outer)/2); directional π r²·lum(E),
    /// r the radius of the scene's bounding sphere.
    pub fn power(&self, scene_radius: f32) -> f64 {
        use std::f64::consts::PI;
        let p = match self {
            PunctualLight::Point(l) => 4.0 * PI * luminance(l.intensity) as f64,
            PunctualLight::Spot(l) => {
                2.0 * PI
                    * luminance(l.intensity) as f64
                    * (1.0 - (l.cos_inner as f64 + l.cos_outer as f64) / 2.0)
            }
            PunctualLight::Directional(l) => {
                let r = scene_radius as f64;
                PI * r * r * luminance(l.irradiance) as f64
            }
        };
        if p.is_finite() && p > 0.0 { p } else { 0.0 }
    }

    /// The light arriving at point `p`; `None` where it is zero (outside a
    /// spot's cone, at the light's own position).
    #[inline]
    pub fn sample(&self, p: Vec3) -> Option<PunctualSample> {
        match self {
            PunctualLight::Point(l) => {
                let d = l.position - p;
                let d2 = d.length_squared();
                if !(d2 > 0.0) || !d2.is_finite() {
                    return None;
                }
                let dist = d2.sqrt();
                Some(PunctualSample {
                    wi: d / dist,
                    dist,
                    p: l.position,
                    radiance: l.intensity / d2,
                })
            }
            PunctualLight::Spot(l) => {
                let d = l.position - p;
                let d2 = d.length_squared();
                if !(d2 > 0.0) || !d2.is_finite() {
                    return None;
                }
                let dist = d2.sqrt();
                let wi = d / dist;
                let falloff = l.falloff((-wi).dot(l.direction));
                if !(falloff > 0.0) {
                    return None;
                }
                Some(PunctualSample {
                    wi,
                    dist,
                    p: l.position,
                    radiance: l.intensity * (falloff / d2),
                })
            }
            PunctualLight::Directional(l) => Some(PunctualSample {
                wi: -l.direction,
                dist: f32::INFINITY,
                p: p - l.direction,
                radiance: l.irradiance,
            }),
        }
    }
}
