//! Punctual lights (glTF `KHR_lights_punctual`): point, spot, directional.
//!
//! Placeholder types of the light-crate skeleton; the `envpunct` helper
//! (issue 14) fills them: their data, `sample`/`power`/bounds per SCENES.md.
//! Until then no loader creates them, and [`crate::LightSampler`] skips them.

use glam::Vec3;
use lumis_materials::Rgb;

/// Isotropic point light: intensity I (W·sr⁻¹) at `p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Position, world space.
    pub p: Vec3,
    /// Radiant intensity I, W·sr⁻¹ per channel.
    pub intensity: Rgb,
}

/// Spot light at `p` shining along `dir` with glTF cone falloff.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    /// Position, world space.
    pub p: Vec3,
    /// Unit axis the spot shines along.
    pub dir: Vec3,
    /// Radiant intensity on the axis, W·sr⁻¹.
    pub intensity: Rgb,
    /// cos of the inner cone angle.
    pub cos_inner: f32,
    /// cos of the outer cone angle.
    pub cos_outer: f32,
}

/// Directional light: irradiance E (W·m⁻²) arriving along `dir`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction the light travels in.
    pub dir: Vec3,
    /// Irradiance on a surface facing the light, W·m⁻².
    pub irradiance: Rgb,
}
