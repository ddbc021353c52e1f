//! The lumis scene manifest: a small TOML file that assembles glTF, OBJ (and
//! other manifest) files into one scene, places each with a transform,
//! overrides the camera and suggests render settings.
//!
//! # Grammar
//!
//! All sections are optional except at least one `[[include]]`. Unknown keys
//! are errors (so typos do not pass silently). Paths are relative to the
//! manifest's folder. Angles are in degrees.
//!
//! ```toml
//! # One table per included file, in order; the first included camera wins.
//! [[include]]
//! file = "cornell.obj"          # .gltf, .glb, .obj or .toml (nesting depth ≤ 8)
//! translate = [0.0, 0.0, 0.0]   # optional, default 0
//! rotate = [0.0, 90.0, 0.0]     # optional, degrees about X, then Y, then Z
//! scale = 2.0                   # optional: a number or [sx, sy, sz]; default 1
//!
//! [[include]]
//! file = "bunny.obj"
//! # Instead of translate/rotate/scale: a 4×4 matrix, row-major, as 16 numbers
//! # or 4 rows of 4 (the last row is normally [0, 0, 0, 1]).
//! matrix = [1, 0, 0, 0,
//!           0, 1, 0, 0,
//!           0, 0, 1, 0,
//!           0, 0, 0, 1]
//!
//! [camera]                      # optional; without it the included files'
//!                               # camera is used, else auto-framing
//! look_from = [0.0, 1.0, 4.0]   # with look_at: an explicit camera
//! look_at = [0.0, 1.0, 0.0]
//! up = [0.0, 1.0, 0.0]          # optional, default +Y
//! fov = 40.0                    # optional, vertical, degrees; default 40
//! aspect = 1.0                  # optional, width / height
//! # name = "Camera"             # alternatively: a named camera of the included files
//!
//! [render]                      # optional defaults; the command line overrides them
//! width = 512
//! height = 512
//! spp = 64
//! max_depth = 8
//! integrator = "mis"            # "bsdf", "nee" or "mis"
//! ```
//!
//! The transform of an include is M = T · R_z · R_y · R_x · S (scale first,
//! then the rotations about X, Y and Z, then the translation), or `matrix`.
//! It applies to the included file's geometry and camera.
//!
//! Camera precedence: `LoadOptions::camera` (the `--camera` flag, looked up
//! in the included files) > `[camera]` > the first camera of the included
//! files > auto-framing.

use std::path::Path;

use glam::{EulerRot, Mat4, Quat, Vec3};
use serde::Deserialize;

use crate::parts::{Parts, load_parts};
use crate::{Camera, LoadOptions, RenderDefaults, SceneError};

/// Nesting limit for manifests that include manifests (cycles end here).
const MAX_NESTING: usize = 8;

thread_local! {
    static NESTING: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// A whole manifest file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    #[serde(default)]
    pub include: Vec<Include>,
    pub camera: Option<CameraSpec>,
    pub render: Option<RenderSpec>,
    pub environment: Option<EnvironmentSpec>,
}

/// The `[environment]` table: `color = [r, g, b]` (constant radiance) or
/// `file = "sky.exr"` (relative to the manifest), with optional `strength`
/// (default 1) and `rotate` (degrees about +Y, counter-clockwise seen from
/// above, default 0). The command line's `--env*` options override it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSpec {
    pub color: Option<[f32; 3]>,
    pub file: Option<String>,
    pub strength: Option<f32>,
    pub rotate: Option<f32>,
}

/// One `[[include]]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Include {
    pub file: String,
    pub translate: Option<[f32; 3]>,
    pub rotate: Option<[f32; 3]>,
    pub scale: Option<Scale>,
    pub matrix: Option<MatrixSpec>,
}

/// A uniform or per-axis scale.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum Scale {
    Uniform(f32),
    Axes([f32; 3]),
}

/// A row-major 4×4 matrix, flat or as rows.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum MatrixSpec {
    Flat([f32; 16]),
    Rows([[f32; 4]; 4]),
}

/// The `[camera]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    pub name: Option<String>,
    pub look_from: Option<[f32; 3]>,
    pub look_at: Option<[f32; 3]>,
    pub up: Option<[f32; 3]>,
    pub fov: Option<f32>,
    pub aspect: Option<f32>,
}

/// The `[render]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSpec {
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    pub max_depth: Option<u32>,
    pub integrator: Option<String>,
}

impl Include {
    /// The include's transform (see the module docs).
    pub fn transform(&self) -> Result<Mat4, String> {
        let m = if let Some(m) = &self.matrix {
            if self.translate.is_some() || self.rotate.is_some() || self.scale.is_some() {
                return Err("'matrix' excludes 'translate', 'rotate' and 'scale'".into());
            }
            let rows: [[f32; 4]; 4] = match m {
                MatrixSpec::Flat(f) => [
                    [f[0], f[1], f[2], f[3]],
                    [f[4], f[5], f[6], f[7]],
                    [f[8], f[9], f[10], f[11]],
                    [f[12], f[13], f[14], f[15]],
                ],
                MatrixSpec::Rows(r) => *r,
            };
            Mat4::from_cols_array_2d(&rows).transpose()
        } else {
            let t = Vec3::from(self.translate.unwrap_or([0.0; 3]));
            let r = Vec3::from(self.rotate.unwrap_or([0.0; 3]));
            let s = match self.scale {
                None => Vec3::ONE,
                Some(Scale::Uniform(s)) => Vec3::splat(s),
                Some(Scale::Axes(a)) => Vec3::from(a),
            };
            // R = Rz·Ry·Rx: glam's ZYX Euler applies X first.
            let q = Quat::from_euler(
                EulerRot::ZYX,
                r.z.to_radians(),
                r.y.to_radians(),
                r.x.to_radians(),
            );
            Mat4::from_scale_rotation_translation(s, q, t)
        };
        if !m.is_finite() {
            return Err("transform is not finite".into());
        }
        if m.determinant().abs() < 1e-30 || !m.determinant().is_finite() {
            return Err("transform is singular".into());
        }
        Ok(m)
    }
}

/// Parse manifest text (no file access).
pub fn parse(text: &str) -> Result<Manifest, String> {
    toml::from_str(text).map_err(|e| e.to_string())
}

pub(crate) fn load(path: &Path, opts: &LoadOptions) -> Result<Parts, SceneError> {
    let depth = NESTING.with(|n| n.get());
    if depth >= MAX_NESTING {
        return Err(SceneError::invalid(
            path,
            "manifests nested too deeply (an include cycle?)",
        ));
    }
    NESTING.with(|n| n.set(depth + 1));
    let r = load_inner(path, opts);
    NESTING.with(|n| n.set(depth));
    r
}

fn load_inner(path: &Path, opts: &LoadOptions) -> Result<Parts, SceneError> {
    let bytes = crate::parts::read_file(path).map_err(|e| SceneError::io(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| SceneError::parse(path, "the manifest is not valid UTF-8"))?;
    let manifest = parse(&text).map_err(|e| SceneError::parse(path, e))?;
    if manifest.include.is_empty() {
        return Err(SceneError::invalid(
            path,
            "the manifest includes no file ([[include]] file = ...)",
        ));
    }
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let spec = manifest.camera.as_ref();
    if let Some(c) = spec {
        if c.name.is_some() && (c.look_from.is_some() || c.look_at.is_some()) {
            return Err(SceneError::invalid(
                path,
                "[camera]: 'name' excludes 'look_from'/'look_at'",
            ));
        }
        if c.look_from.is_some() != c.look_at.is_some() {
            return Err(SceneError::invalid(
                path,
                "[camera]: 'look_from' and 'look_at' go together",
            ));
        }
    }
    if let Some(c) = spec {
        // Camera values feed the camera basis and the primary rays directly:
        // a NaN here would reach every pixel.
        for (key, v) in [
            ("look_from", c.look_from),
            ("look_at", c.look_at),
            ("up", c.up),
        ] {
            if let Some(v) = v
                && !v
                    .iter()
                    .all(|x| x.is_finite() && x.abs() <= crate::parts::MAX_COORDINATE)
            {
                return Err(SceneError::invalid(
                    path,
                    format!("[camera]: '{key}' {v:?} is not a finite point"),
                ));
            }
        }
        if let Some(f) = c.fov
            && !(f > 0.0 && f < 180.0)
        {
            return Err(SceneError::invalid(
                path,
                format!("[camera]: 'fov' {f} is not in (0, 180) degrees"),
            ));
        }
        if let Some(a) = c.aspect
            && !(a.is_finite() && a > 0.0)
        {
            return Err(SceneError::invalid(
                path,
                format!("[camera]: 'aspect' {a} is not a positive number"),
            ));
        }
    }
    // The camera name to look up in the included files, if any.
    let wanted = opts
        .camera
        .clone()
        .or_else(|| spec.and_then(|c| c.name.clone()));

    let mut parts = Parts::default();
    let mut named_found = false;
    let mut available = Vec::new();
    for inc in &manifest.include {
        let file = dir.join(&inc.file);
        let m = inc
            .transform()
            .map_err(|e| SceneError::invalid(path, format!("include '{}': {e}", inc.file)))?;
        let sub = match &wanted {
            Some(name) if !named_found => {
                match load_parts(
                    &file,
                    &LoadOptions {
                        camera: Some(name.clone()),
                    },
                ) {
                    Ok(p) => {
                        named_found = true;
                        p
                    }
                    Err(SceneError::CameraNotFound { available: a, .. }) => {
                        available.extend(a);
                        let mut p = load_parts(&file, &LoadOptions::default())?;
                        p.camera = None;
                        p
                    }
                    Err(e) => return Err(e),
                }
            }
            _ => {
                let mut p = load_parts(&file, &LoadOptions::default())?;
                if wanted.is_some() {
                    // Only the file with the named camera contributes one.
                    p.camera = None;
                }
                p
            }
        };
        parts.append(sub, &m, path)?;
    }
    if let Some(name) = &wanted
        && !named_found
    {
        return Err(SceneError::CameraNotFound {
            path: path.to_path_buf(),
            name: name.clone(),
            available,
        });
    }
    if opts.camera.is_none()
        && let Some(c) = spec
        && let (Some(from), Some(at)) = (c.look_from, c.look_at)
    {
        let mut cam = Camera::look_at(
            Vec3::from(from),
            Vec3::from(at),
            Vec3::from(c.up.unwrap_or([0.0, 1.0, 0.0])),
            c.fov.unwrap_or(crate::camera::AUTO_FRAME_YFOV_DEGREES),
        );
        cam.aspect = c.aspect.filter(|a| a.is_finite() && *a > 0.0);
        parts.camera = Some(cam);
    } else if let Some(c) = spec
        && let Some(cam) = parts.camera.as_mut()
    {
        // fov / aspect without a position adjust the included camera.
        if let Some(f) = c.fov {
            cam.yfov = f.to_radians().clamp(1e-4, std::f32::consts::PI - 1e-4);
        }
        if let Some(a) = c.aspect.filter(|a| a.is_finite() && *a > 0.0) {
            cam.aspect = Some(a);
        }
    }
    if let Some(e) = manifest.environment {
        let source = match (e.color, &e.file) {
            (Some(c), None) => {
                if c.iter().any(|x| !x.is_finite() || *x < 0.0) {
                    return Err(SceneError::invalid(
                        path,
                        format!("[environment]: 'color' {c:?} must be finite and >= 0"),
                    ));
                }
                crate::envmap::EnvSource::Constant(glam::Vec3::from_array(c))
            }
            (None, Some(f)) => crate::envmap::EnvSource::File(dir.join(f)),
            _ => {
                return Err(SceneError::invalid(
                    path,
                    "[environment]: give exactly one of 'color' and 'file'",
                ));
            }
        };
        let strength = e.strength.unwrap_or(1.0);
        let rotate = e.rotate.unwrap_or(0.0);
        if !(strength.is_finite() && strength >= 0.0 && rotate.is_finite()) {
            return Err(SceneError::invalid(
                path,
                "[environment]: 'strength' must be finite and >= 0, 'rotate' finite",
            ));
        }
        parts.environment = Some(crate::envmap::EnvOptions {
            source,
            strength,
            rotate_degrees: rotate,
        });
    }
    if let Some(r) = manifest.render {
        parts.defaults = RenderDefaults {
            width: r.width,
            height: r.height,
            spp: r.spp,
            max_depth: r.max_depth,
            integrator: r.integrator,
        };
    }
    Ok(parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_order_and_matrix() {
        let inc = Include {
            file: "x".into(),
            translate: Some([1.0, 0.0, 0.0]),
            rotate: Some([0.0, 90.0, 0.0]),
            scale: Some(Scale::Uniform(2.0)),
            matrix: None,
        };
        let m = inc.transform().unwrap();
        // (0,0,1) scaled → (0,0,2), rotated +90° about Y → (2,0,0), translated → (3,0,0).
        assert!((m.transform_point3(Vec3::Z) - Vec3::new(3.0, 0.0, 0.0)).length() < 1e-5);
        let inc = Include {
            file: "x".into(),
            translate: None,
            rotate: None,
            scale: None,
            matrix: Some(MatrixSpec::Flat([
                1.0, 0.0, 0.0, 5.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            ])),
        };
        assert!(
            (inc.transform().unwrap().transform_point3(Vec3::ZERO) - Vec3::new(5.0, 0.0, 0.0))
                .length()
                < 1e-6
        );
        let singular = Include {
            file: "x".into(),
            translate: None,
            rotate: None,
            scale: Some(Scale::Uniform(0.0)),
            matrix: None,
        };
        assert!(singular.transform().is_err());
    }

    #[test]
    fn parse_grammar() {
        let m = parse(
            r#"
            [[include]]
            file = "a.obj"
            scale = [1, 2, 3]
            [[include]]
            file = "b.gltf"
            matrix = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]
            [camera]
            look_from = [0, 0, 5]
            look_at = [0, 0, 0]
            fov = 30
            [render]
            width = 64
            integrator = "nee"
            "#,
        )
        .unwrap();
        assert_eq!(m.include.len(), 2);
        assert_eq!(m.render.unwrap().width, Some(64));
        assert!(parse("[[include]]\nfile = \"a\"\ntypo = 1\n").is_err());
        assert!(parse("[[include]\n").is_err());
    }
}
