//! The environment light: constant radiance or an equirectangular map of
//! linear radiance at infinity, with a strength and a rotation about +Y.
//!
//! # Mapping (SCENES.md, Blender's)
//! In glTF axes (+Y up) the unit direction (x, y, z) is at
//! u = 0.5 + atan2(z, x) / 2π across the image from its left edge and
//! v = 0.5 + asin(y) / π up from its bottom row. Writing `s = u` (column
//! fraction from the left) and `t = 1 − v` (row fraction from the top,
//! the order the pixels are stored in), the polar angle from +Y is θ = π t
//! and φ = atan2(z, x) = 2π (s − 0.5):
//! (x, y, z) = (sin θ cos φ, cos θ, sin θ sin φ).
//! So dω = sin θ dθ dφ = 2π² sin θ ds dt: a density p(s, t) on the image
//! square is p(s, t) / (2π² sin θ) in solid angle (pbrt-v4 §12.5.2 with its
//! own equal-area-free equirect convention; Blender: `direction_to_equirectangular`).
//!
//! The rotation `R` turns the environment counter-clockwise seen from above
//! (right-handed about +Y): a world direction `d` looks up the map at
//! `R⁻¹ d`, a map direction `m` is the world direction `R m`.
//!
//! # Lookup and sampling
//! Radiance is looked up at the nearest pixel (piecewise constant), so the
//! importance-sampling density, a [`Distribution2D`] over the pixels with
//! weights lum(pixel) · sin θ(row centre), follows the integrand exactly up
//! to the variation of sin θ within a row. A constant environment is sampled
//! uniformly over the sphere (density 1/4π): it needs no surface normal, so
//! its density is the same whoever asks.

// `!(x > 0.0)` is deliberate: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{Vec2, Vec3};
use lumis_sampling::distribution2d::Distribution2D;
use lumis_sampling::warp::{square_to_uniform_sphere, uniform_sphere_pdf};

use crate::lights::luminance;

type Rgb = Vec3;

const PI: f32 = std::f32::consts::PI;

/// What the environment radiates, before strength.
#[derive(Clone, Debug, PartialEq)]
enum Radiance {
    Constant(Rgb),
    Map {
        width: usize,
        height: usize,
        /// Row-major, top row first, linear RGB, every channel finite and ≥ 0.
        pixels: Vec<Rgb>,
        /// Over (s, t) = (column fraction, row fraction from the top).
        dist: Distribution2D,
    },
}

/// An environment light (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    radiance: Radiance,
    strength: f32,
    /// Rotation about +Y in radians (counter-clockwise seen from above).
    rotation: f32,
    cos_r: f32,
    sin_r: f32,
    /// ∫ L dω over the sphere, luminance (W·m⁻² per unit... = "irradiance" of a
    /// whole sphere): for the selection power π r² ∫L dω.
    lum_integral: f64,
}

/// A direction sampled on the environment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvSample {
    /// Unit world direction towards the environment.
    pub wi: Vec3,
    /// Radiance arriving from `wi` (strength included).
    pub radiance: Rgb,
    /// Solid-angle density of `wi`.
    pub pdf: f32,
}

impl Environment {
    /// A constant environment of radiance `l` (negative or non-finite
    /// channels become 0).
    pub fn constant(l: Rgb) -> Environment {
        let l = sanitize(l);
        Environment {
            radiance: Radiance::Constant(l),
            strength: 1.0,
            rotation: 0.0,
            cos_r: 1.0,
            sin_r: 0.0,
            lum_integral: luminance(l) as f64 * 4.0 * std::f64::consts::PI,
        }
    }

    /// An equirectangular map, `width × height` pixels row-major with the top
    /// row first. Negative or non-finite channels become 0; the count of such
    /// pixels is returned beside the environment so the loader can warn.
    pub fn from_map(
        width: usize,
        height: usize,
        pixels: Vec<Rgb>,
    ) -> Result<(Environment, usize), String> {
        if width == 0 || height == 0 {
            return Err(format!("environment map is empty ({width}x{height})"));
        }
        if width.checked_mul(height) != Some(pixels.len()) {
            return Err(format!(
                "environment map has {} pixels, expected {width}x{height}",
                pixels.len()
            ));
        }
        let mut bad = 0usize;
        let pixels: Vec<Rgb> = pixels
            .into_iter()
            .map(|p| {
                let q = sanitize(p);
                if q != p {
                    bad += 1;
                }
                q
            })
            .collect();
        let mut weights = vec![0.0f32; width * height];
        let mut lum_integral = 0.0f64;
        for j in 0..height {
            let sin_theta = (PI * (j as f32 + 0.5) / height as f32).sin();
            for i in 0..width {
                let lum = luminance(pixels[j * width + i]).max(0.0);
                weights[j * width + i] = lum * sin_theta;
                lum_integral += (lum * sin_theta) as f64;
            }
        }
        // Σ lum sinθ · (2π² / (W H)) ≈ ∫ L dω.
        lum_integral *= 2.0 * std::f64::consts::PI * std::f64::consts::PI / (width * height) as f64;
        let dist = Distribution2D::new(&weights, width, height)
            .ok_or_else(|| "environment map: bad size".to_string())?;
        Ok((
            Environment {
                radiance: Radiance::Map {
                    width,
                    height,
                    pixels,
                    dist,
                },
                strength: 1.0,
                rotation: 0.0,
                cos_r: 1.0,
                sin_r: 0.0,
                lum_integral,
            },
            bad,
        ))
    }

    /// Scale the radiance by `strength` (≥ 0; negative or non-finite → 0).
    pub fn with_strength(mut self, strength: f32) -> Environment {
        self.strength = if strength.is_finite() && strength > 0.0 {
            strength
        } else {
            0.0
        };
        self
    }

    /// Turn the environment by `degrees` about +Y, counter-clockwise seen from above.
    pub fn with_rotation_degrees(mut self, degrees: f32) -> Environment {
        let r = if degrees.is_finite() {
            degrees.to_radians()
        } else {
            0.0
        };
        self.rotation = r;
        self.cos_r = r.cos();
        self.sin_r = r.sin();
        self
    }

    /// The strength multiplier.
    pub fn strength(&self) -> f32 {
        self.strength
    }

    /// The rotation in degrees.
    pub fn rotation_degrees(&self) -> f32 {
        self.rotation.to_degrees()
    }

    /// Constant radiance, if the environment is constant (strength included).
    pub fn constant_radiance(&self) -> Option<Rgb> {
        match &self.radiance {
            Radiance::Constant(l) => Some(*l * self.strength),
            Radiance::Map { .. } => None,
        }
    }

    /// Map size, if it is a map.
    pub fn map_size(&self) -> Option<(usize, usize)> {
        match &self.radiance {
            Radiance::Constant(_) => None,
            Radiance::Map { width, height, .. } => Some((*width, *height)),
        }
    }

    /// ∫ lum(L) dω over the sphere (strength included).
    pub fn luminance_integral(&self) -> f64 {
        self.lum_integral * self.strength as f64
    }

    /// Power for light selection (SCENES.md): π r² · ∫ lum(L) dω
    /// (= π r² · mean luminance · 4π), r the radius of the scene's bounding sphere.
    pub fn power(&self, scene_radius: f32) -> f64 {
        let r = scene_radius as f64;
        let p = std::f64::consts::PI * r * r * self.luminance_integral();
        if p.is_finite() && p > 0.0 { p } else { 0.0 }
    }

    /// World → map direction (R⁻¹, rotation by −angle about +Y).
    #[inline]
    fn to_map(&self, d: Vec3) -> Vec3 {
        // R(α): x' = x cos α + z sin α, z' = −x sin α + z cos α (z turns into x).
        Vec3::new(
            d.x * self.cos_r - d.z * self.sin_r,
            d.y,
            d.x * self.sin_r + d.z * self.cos_r,
        )
    }

    /// Map → world direction (R).
    #[inline]
    fn to_world(&self, m: Vec3) -> Vec3 {
        Vec3::new(
            m.x * self.cos_r + m.z * self.sin_r,
            m.y,
            -m.x * self.sin_r + m.z * self.cos_r,
        )
    }

    /// (s, t) of a unit map direction: s from the left, t from the top.
    #[inline]
    pub fn direction_to_st(m: Vec3) -> Vec2 {
        let s = 0.5 + lumis_sampling::math::atan2(m.z, m.x) / (2.0 * PI);
        let t = 0.5 - lumis_sampling::math::asin(m.y.clamp(-1.0, 1.0)) / PI;
        Vec2::new(s.clamp(0.0, 1.0), t.clamp(0.0, 1.0))
    }

    /// Unit map direction of (s, t); also sin θ.
    #[inline]
    pub fn st_to_direction(st: Vec2) -> (Vec3, f32) {
        let theta = PI * st.y;
        let phi = 2.0 * PI * (st.x - 0.5);
        let (sin_t, cos_t) = theta.sin_cos();
        let (sin_p, cos_p) = phi.sin_cos();
        (Vec3::new(sin_t * cos_p, cos_t, sin_t * sin_p), sin_t)
    }

    /// Radiance arriving from the unit world direction `wi` (strength included).
    #[inline]
    pub fn eval(&self, wi: Vec3) -> Rgb {
        match &self.radiance {
            Radiance::Constant(l) => *l * self.strength,
            Radiance::Map {
                width,
                height,
                pixels,
                ..
            } => {
                let st = Self::direction_to_st(self.to_map(wi));
                let i = ((st.x * *width as f32) as usize).min(width - 1);
                let j = ((st.y * *height as f32) as usize).min(height - 1);
                pixels[j * width + i] * self.strength
            }
        }
    }

    /// Sample a direction from two uniforms. `None` when the environment is
    /// black or the sample degenerates (a pole).
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<EnvSample> {
        if !(self.strength > 0.0) {
            return None;
        }
        match &self.radiance {
            Radiance::Constant(l) => {
                if !(l.max_element() > 0.0) {
                    return None;
                }
                Some(EnvSample {
                    wi: square_to_uniform_sphere(u),
                    radiance: *l * self.strength,
                    pdf: uniform_sphere_pdf(),
                })
            }
            Radiance::Map {
                width,
                height,
                pixels,
                dist,
            } => {
                if !(dist.integral() > 0.0) {
                    return None;
                }
                let (st, pdf_st) = dist.sample(u);
                let (m, sin_theta) = Self::st_to_direction(st);
                if !(sin_theta > 0.0) || !(pdf_st > 0.0) {
                    return None;
                }
                // p_ω = p(s, t) / (2π² sin θ).
                let pdf = pdf_st / (2.0 * PI * PI * sin_theta);
                if !pdf.is_finite() {
                    return None;
                }
                let i = ((st.x * *width as f32) as usize).min(width - 1);
                let j = ((st.y * *height as f32) as usize).min(height - 1);
                Some(EnvSample {
                    wi: self.to_world(m).normalize(),
                    radiance: pixels[j * width + i] * self.strength,
                    pdf,
                })
            }
        }
    }

    /// Solid-angle density with which [`Environment::sample`] produces the
    /// unit world direction `wi`.
    #[inline]
    pub fn pdf(&self, wi: Vec3) -> f32 {
        if !(self.strength > 0.0) {
            return 0.0;
        }
        match &self.radiance {
            Radiance::Constant(l) => {
                if l.max_element() > 0.0 {
                    uniform_sphere_pdf()
                } else {
                    0.0
                }
            }
            Radiance::Map { dist, .. } => {
                if !(dist.integral() > 0.0) {
                    return 0.0;
                }
                let m = self.to_map(wi);
                let st = Self::direction_to_st(m);
                let sin_theta = (1.0 - m.y * m.y).max(0.0).sqrt();
                if !(sin_theta > 0.0) {
                    return 0.0;
                }
                let pdf = dist.pdf(st) / (2.0 * PI * PI * sin_theta);
                if pdf.is_finite() { pdf } else { 0.0 }
            }
        }
    }
}

#[inline]
fn sanitize(c: Rgb) -> Rgb {
    let f = |x: f32| if x.is_finite() && x > 0.0 { x } else { 0.0 };
    Vec3::new(f(c.x), f(c.y), f(c.z))
}
