//! Environment options (`--env`, `--env-strength`, `--env-rotate`, the
//! manifest's `[environment]`) and loading of equirectangular maps:
//! `.exr` (first RGB(A) layer, via the `exr` crate) and `.hdr` (Radiance
//! RGBE, via `image`), both linear radiance.

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::SceneError;
use crate::environment::Environment;

/// Where the environment's radiance comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvSource {
    /// Constant radiance (linear RGB, W·sr⁻¹·m⁻²).
    Constant(Vec3),
    /// An equirectangular `.exr` or `.hdr` map.
    File(PathBuf),
}

/// An environment as the user asks for it.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvOptions {
    pub source: EnvSource,
    /// Radiance multiplier (default 1).
    pub strength: f32,
    /// Rotation about +Y in degrees, counter-clockwise seen from above (default 0).
    pub rotate_degrees: f32,
}

impl EnvOptions {
    /// Parse `--env`'s value: `R,G,B` (three finite numbers ≥ 0) or a path.
    pub fn parse_source(s: &str) -> Result<EnvSource, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() == 3 && parts.iter().all(|p| p.parse::<f32>().is_ok()) {
            let v: Vec<f32> = parts.iter().map(|p| p.parse::<f32>().unwrap()).collect();
            if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
                return Err(format!(
                    "environment radiance '{s}' must be three finite numbers ≥ 0"
                ));
            }
            return Ok(EnvSource::Constant(Vec3::new(v[0], v[1], v[2])));
        }
        if s.is_empty() {
            return Err("empty environment".to_string());
        }
        Ok(EnvSource::File(PathBuf::from(s)))
    }

    /// Build the environment, reading the map if there is one. Warnings (pixels
    /// that were not finite or negative) go to `warnings`.
    pub fn build(&self, warnings: &mut Vec<String>) -> Result<Environment, SceneError> {
        let env = match &self.source {
            EnvSource::Constant(l) => Environment::constant(*l),
            EnvSource::File(path) => load_map(path, warnings)?,
        };
        Ok(env
            .with_strength(self.strength)
            .with_rotation_degrees(self.rotate_degrees))
    }
}

/// Largest map accepted (pixels).
const MAX_MAP_PIXELS: usize = 1 << 28;

/// Load an equirectangular map (`.exr` or `.hdr`).
pub fn load_map(path: &Path, warnings: &mut Vec<String>) -> Result<Environment, SceneError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !path.exists() {
        return Err(SceneError::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "environment map not found"),
        ));
    }
    let (w, h, pixels) = match ext.as_str() {
        "exr" => read_exr(path)?,
        "hdr" => read_hdr(path)?,
        _ => {
            return Err(SceneError::invalid(
                path,
                "unsupported environment map format (expected .exr or .hdr)",
            ));
        }
    };
    let (env, bad) =
        Environment::from_map(w, h, pixels).map_err(|m| SceneError::invalid(path, m))?;
    if bad > 0 {
        warnings.push(format!(
            "{}: {bad} pixel(s) with negative or non-finite radiance set to 0",
            path.display()
        ));
    }
    Ok(env)
}

type Pixels = (usize, usize, Vec<Vec3>);

fn read_exr(path: &Path) -> Result<Pixels, SceneError> {
    use exr::prelude::{Vec2 as ExrVec2, read_first_rgba_layer_from_file};
    let img = std::panic::catch_unwind(|| {
        read_first_rgba_layer_from_file(
            path,
            |size: ExrVec2<usize>, _| {
                let n = size.0.saturating_mul(size.1);
                let ok = n <= MAX_MAP_PIXELS;
                (
                    size.0,
                    size.1,
                    if ok { vec![Vec3::ZERO; n] } else { Vec::new() },
                )
            },
            |(w, _, px): &mut (usize, usize, Vec<Vec3>),
             ExrVec2(x, y): ExrVec2<usize>,
             (r, g, b, _a): (f32, f32, f32, f32)| {
                if let Some(p) = px.get_mut(y * *w + x) {
                    *p = Vec3::new(r, g, b);
                }
            },
        )
    })
    .map_err(|_| SceneError::parse(path, "OpenEXR decoder failed"))?
    .map_err(|e| SceneError::parse(path, format!("cannot read OpenEXR image: {e}")))?;
    let (w, h, px) = img.layer_data.channel_data.pixels;
    if px.len() != w * h || px.is_empty() {
        return Err(SceneError::invalid(
            path,
            format!("environment map is empty or too large ({w}x{h})"),
        ));
    }
    Ok((w, h, px))
}

fn read_hdr(path: &Path) -> Result<Pixels, SceneError> {
    let file = std::fs::File::open(path).map_err(|e| SceneError::io(path, e))?;
    let decoder = image::codecs::hdr::HdrDecoder::new(std::io::BufReader::new(file))
        .map_err(|e| SceneError::parse(path, format!("cannot read Radiance HDR image: {e}")))?;
    let img = image::DynamicImage::from_decoder(decoder)
        .map_err(|e| SceneError::parse(path, format!("cannot read Radiance HDR image: {e}")))?
        .into_rgb32f();
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 || h == 0 || w.saturating_mul(h) > MAX_MAP_PIXELS {
        return Err(SceneError::invalid(
            path,
            format!("environment map is empty or too large ({w}x{h})"),
        ));
    }
    let px = img
        .pixels()
        .map(|p| Vec3::new(p.0[0], p.0[1], p.0[2]))
        .collect();
    Ok((w, h, px))
}
