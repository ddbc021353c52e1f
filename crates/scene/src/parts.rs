//! A scene under construction: what each loader produces, before the BVH and
//! the light sampler are built. The manifest merges several of these.

use std::path::Path;

use glam::{Mat3, Mat4, Vec2, Vec3};
use lumis_geometry::{Accel, TriangleMesh};
use lumis_materials::Material;

use crate::{Camera, LightSampler, LoadOptions, RenderDefaults, Scene, SceneError, Texture};

/// Upper bound on the triangles of one scene (after instancing): beyond this a
/// file is taken to be malformed rather than allocated.
pub(crate) const MAX_TRIANGLES: usize = 1 << 27;

/// Upper bound on the vertices of one scene (after instancing): a small file
/// that instances a mesh with many vertices a million times is malformed, not
/// a reason to allocate tens of gigabytes.
pub(crate) const MAX_VERTICES: usize = 1 << 27;

/// Largest accepted coordinate magnitude. Products of two coordinates (edge
/// cross products, squared distances) must stay finite in `f32`
/// (|x| ≤ 3.4·10³⁸), so every coordinate must be well below 10¹⁹.
pub const MAX_COORDINATE: f32 = 1e18;

/// Scene scales that render reliably (the image of a scaled scene equals the
/// unscaled one; `crates/integrators/tests/scale.rs`): the bounding box's
/// diagonal at least [`MIN_RELIABLE_SIZE`], every coordinate of the mesh and
/// the camera within ±[`MAX_RELIABLE_COORDINATE`]. Beyond them the watertight
/// ray/triangle test's products of three coordinates leave f32's normal range
/// (measured: a Cornell box 3.5·10⁻¹⁴ across loses 4 % of its light, at
/// coordinates 4·10¹³ 43 %, and renders black from 10¹⁴). A scene outside
/// gets a warning, not an error: it may still render, less accurately.
pub const MIN_RELIABLE_SIZE: f32 = 1e-11;
/// See [`MIN_RELIABLE_SIZE`].
pub const MAX_RELIABLE_COORDINATE: f32 = 1e12;

/// The warning for a scene outside the reliable range of scales, if it is.
pub(crate) fn scale_warning(mesh: &TriangleMesh, camera: &Camera) -> Option<String> {
    let (min, max) = mesh.bounds();
    if !(min.is_finite() && max.is_finite()) {
        return None;
    }
    let size = (max - min).length();
    let coord = min
        .abs()
        .max(max.abs())
        .max(camera.position.abs())
        .max_element();
    if size < MIN_RELIABLE_SIZE {
        Some(format!(
            "the scene is {size:e} across, below {MIN_RELIABLE_SIZE:e}: f32 ray intersection underflows at this scale and the image will be darker or black; scale the scene up"
        ))
    } else if coord > MAX_RELIABLE_COORDINATE {
        Some(format!(
            "the scene or camera reaches coordinate {coord:e}, beyond ±{MAX_RELIABLE_COORDINATE:e}: f32 ray intersection overflows at this scale and the image will be darker or black; scale the scene down"
        ))
    } else {
        None
    }
}

/// Largest accepted emitted radiance per channel (W·sr⁻¹·m⁻²). The Sun's disc is
/// about 2·10⁷; anything beyond 10²⁰ is a broken file, and keeping radiance this
/// far below `f32::MAX` leaves room for the path throughput and geometry
/// factors that multiply it on the way to the film.
pub const MAX_RADIANCE: f32 = 1e20;

/// What a colour read from a file means, which fixes its valid range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ColourKind {
    /// Albedo, F0, `Ks`: a reflectance in [0, 1] (a reflectance above 1 would
    /// create energy at every bounce and let path throughputs overflow).
    Reflectance,
    /// Emitted radiance in [0, [`MAX_RADIANCE`]].
    Radiance,
}

/// The colour policy of every loader (documented in the crate docs):
/// colours are linear RGB, so a non-finite channel becomes 0, a negative one
/// 0, and a channel above the kind's maximum is clamped to it — each with one
/// warning naming the file, the material and the field. Negative, NaN or
/// infinite values therefore never reach a BSDF or the film, and scenes from
/// other tools still load (SCENES.md asks that they load without editing).
pub(crate) fn sanitize_colour(
    c: [f32; 3],
    kind: ColourKind,
    file: &Path,
    material: &str,
    field: &str,
    warnings: &mut Vec<String>,
) -> Vec3 {
    let max = match kind {
        ColourKind::Reflectance => 1.0,
        ColourKind::Radiance => MAX_RADIANCE,
    };
    let clean = |x: f32| {
        if x.is_finite() {
            x.clamp(0.0, max)
        } else {
            0.0
        }
    };
    let out = Vec3::new(clean(c[0]), clean(c[1]), clean(c[2]));
    // `!=` on the arrays is also true for NaN, which is what we want.
    if out.to_array() != c {
        warnings.push(format!(
            "{}: material '{material}': {field} {c:?} is not a valid {} (each channel finite, in [0, {max:e}]); using {:?}",
            file.display(),
            match kind {
                ColourKind::Reflectance => "reflectance",
                ColourKind::Radiance => "radiance",
            },
            out.to_array()
        ));
    }
    out
}

/// A scalar parameter (roughness, strength, …) that must be finite and within
/// `[lo, hi]`: otherwise clamped (non-finite → `fallback`) with a warning.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sanitize_scalar(
    x: f32,
    lo: f32,
    hi: f32,
    fallback: f32,
    file: &Path,
    material: &str,
    field: &str,
    warnings: &mut Vec<String>,
) -> f32 {
    let out = if x.is_finite() {
        x.clamp(lo, hi)
    } else {
        fallback
    };
    if out != x {
        warnings.push(format!(
            "{}: material '{material}': {field} {x} is outside [{lo}, {hi:e}]; using {out}",
            file.display()
        ));
    }
    out
}

/// Read a whole file that a scene names (the scene itself, a buffer, an MTL
/// library, a texture). Only regular files are read: a URI or `mtllib` naming
/// `/dev/zero`, a FIFO or a directory would otherwise hang or fill memory.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, std::io::Error> {
    check_regular_file(path)?;
    std::fs::read(path)
}

/// `Ok` if `path` is a regular file (after following symlinks).
pub(crate) fn check_regular_file(path: &Path) -> Result<(), std::io::Error> {
    let meta = std::fs::metadata(path)?;
    if meta.is_file() {
        Ok(())
    } else {
        Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ))
    }
}

/// A loaded but not yet finished scene.
#[derive(Debug, Default)]
pub(crate) struct Parts {
    pub mesh: TriangleMesh,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    /// Per material (may be shorter than `materials`: the rest have none).
    pub maps: Vec<crate::texture::MaterialMaps>,
    pub camera: Option<Camera>,
    pub warnings: Vec<String>,
    pub defaults: RenderDefaults,
    /// `KHR_lights_punctual` lights, world space.
    pub punctual: Vec<crate::punctual_light::PunctualLight>,
    /// The manifest's `[environment]`.
    pub environment: Option<crate::envmap::EnvOptions>,
}

/// Dispatch on the extension.
pub(crate) fn load_parts(path: &Path, opts: &LoadOptions) -> Result<Parts, SceneError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("gltf") | Some("glb") => crate::gltf_loader::load(path, opts),
        Some("obj") => crate::obj_loader::load(path, opts),
        Some("toml") => crate::manifest::load(path, opts),
        _ => {
            // Report a missing file as such rather than as a format problem.
            if !path.exists() {
                return Err(SceneError::io(
                    path,
                    std::io::Error::new(std::io::ErrorKind::NotFound, "file not found"),
                ));
            }
            Err(SceneError::UnsupportedFormat {
                path: path.to_path_buf(),
            })
        }
    }
}

impl Parts {
    /// Append `other` transformed by `m` (positions by `m`, shading normals by
    /// its inverse transpose; a mirroring transform flips the winding so the
    /// geometric normal keeps its side). The camera of `other` is transformed
    /// too and kept if `self` has none.
    pub fn append(&mut self, other: Parts, m: &Mat4, path: &Path) -> Result<(), SceneError> {
        let Parts {
            mesh,
            materials,
            textures,
            maps,
            camera,
            warnings,
            defaults: _,
            punctual,
            environment: _,
        } = other;
        if self.mesh.triangles.len() + mesh.triangles.len() > MAX_TRIANGLES {
            return Err(SceneError::invalid(
                path,
                "more than 2^27 triangles in the scene",
            ));
        }
        if self.mesh.positions.len() + mesh.positions.len() > MAX_VERTICES {
            return Err(SceneError::invalid(
                path,
                "more than 2^27 vertices in the scene",
            ));
        }
        let vbase = self.mesh.positions.len() as u32;
        let mbase = self.materials.len() as u32;
        let tbase = self.textures.len() as u32;
        let obase = self.mesh.object_names.len() as u32;
        let normal_m = Mat3::from_mat4(*m).inverse().transpose();
        let flip = Mat3::from_mat4(*m).determinant() < 0.0;
        self.mesh
            .positions
            .extend(mesh.positions.iter().map(|&p| m.transform_point3(p)));
        self.mesh.normals.extend(mesh.normals.iter().map(|&n| {
            if n == Vec3::ZERO {
                n
            } else {
                (normal_m * n).try_normalize().unwrap_or(Vec3::ZERO)
            }
        }));
        self.mesh.uvs.extend_from_slice(&mesh.uvs);
        {
            let (a, b) = (&mut self.mesh.attributes, &mesh.attributes);
            let (n0, n1) = (vbase as usize, mesh.positions.len());
            let m3 = Mat3::from_mat4(*m);
            let sign = if flip { -1.0 } else { 1.0 };
            if !b.tangents.is_empty() {
                a.tangents.resize(n0, glam::Vec4::ZERO);
                a.tangents.extend(b.tangents.iter().map(|t| {
                    let d = (m3 * t.truncate()).normalize_or_zero();
                    if d.is_finite() && d != Vec3::ZERO {
                        d.extend(t.w * sign)
                    } else {
                        glam::Vec4::ZERO
                    }
                }));
            }
            if !b.uvs1.is_empty() {
                a.uvs1.resize(n0, Vec2::ZERO);
                a.uvs1.extend_from_slice(&b.uvs1);
            }
            if !b.colors.is_empty() {
                a.colors.resize(n0, glam::Vec4::ONE);
                a.colors.extend_from_slice(&b.colors);
            }
            a.pad_to(n0 + n1);
        }
        self.mesh.triangles.extend(mesh.triangles.iter().map(|t| {
            let t = [t[0] + vbase, t[1] + vbase, t[2] + vbase];
            if flip { [t[0], t[2], t[1]] } else { t }
        }));
        self.mesh
            .material
            .extend(mesh.material.iter().map(|&i| i + mbase));
        self.mesh
            .object
            .extend(mesh.object.iter().map(|&i| i + obase));
        self.mesh.object_names.extend(mesh.object_names);
        self.materials.extend(materials.into_iter().map(|mut mat| {
            mat.base_color_texture = mat.base_color_texture.map(|t| t + tbase);
            mat
        }));
        self.textures.extend(textures);
        if !maps.is_empty() {
            let shift = |r: Option<crate::texture::TexRef>| {
                r.map(|r| crate::texture::TexRef {
                    texture: r.texture + tbase,
                    ..r
                })
            };
            self.maps.resize(mbase as usize, Default::default());
            self.maps
                .extend(maps.into_iter().map(|m| crate::texture::MaterialMaps {
                    base_color: shift(m.base_color),
                    metallic_roughness: shift(m.metallic_roughness),
                    emissive: shift(m.emissive),
                    ..m
                }));
        }
        if self.camera.is_none()
            && let Some(c) = camera
        {
            let world = Mat4::from_cols(
                m.transform_vector3(c.right()).extend(0.0),
                m.transform_vector3(c.up).extend(0.0),
                m.transform_vector3(-c.forward).extend(0.0),
                m.transform_point3(c.position).extend(1.0),
            );
            let mut t = Camera::from_world_matrix(&world, c.yfov, c.aspect);
            t.name = c.name;
            self.camera = Some(t);
        }
        self.warnings.extend(warnings);
        self.punctual
            .extend(punctual.into_iter().map(|l| l.transformed(m)));
        Ok(())
    }

    /// Validate, frame a camera if there is none, and build the BVH and lights.
    pub fn into_scene(mut self, path: &Path) -> Result<Scene, SceneError> {
        let n_v = self.mesh.positions.len();
        let n_t = self.mesh.triangles.len();
        if n_t == 0 {
            return Err(SceneError::Empty {
                path: path.to_path_buf(),
            });
        }
        // Fill optional per-vertex attributes so the layout invariants hold.
        if self.mesh.normals.len() != n_v {
            if self.mesh.normals.is_empty() {
                self.mesh.normals = vec![Vec3::ZERO; n_v];
            } else {
                return Err(SceneError::invalid(
                    path,
                    "normals and positions differ in length",
                ));
            }
        }
        if self.mesh.uvs.len() != n_v {
            if self.mesh.uvs.is_empty() {
                self.mesh.uvs = vec![Vec2::ZERO; n_v];
            } else {
                return Err(SceneError::invalid(
                    path,
                    "uvs and positions differ in length",
                ));
            }
        }
        self.mesh.attributes.pad_to(n_v);
        if self.mesh.material.len() != n_t {
            return Err(SceneError::invalid(path, "per-triangle materials missing"));
        }
        if self.mesh.object.len() != n_t {
            if self.mesh.object.is_empty() {
                self.mesh.object = vec![0; n_t];
            } else {
                return Err(SceneError::invalid(path, "per-triangle objects missing"));
            }
        }
        if self.materials.is_empty() {
            return Err(SceneError::invalid(path, "no materials"));
        }
        let n_o = self.mesh.object.iter().copied().max().unwrap_or(0) as usize + 1;
        while self.mesh.object_names.len() < n_o {
            let i = self.mesh.object_names.len();
            self.mesh.object_names.push(format!("object {i}"));
        }
        if let Some(i) = self.mesh.positions.iter().position(|p| !p.is_finite()) {
            return Err(SceneError::invalid(
                path,
                format!("vertex {i} has a non-finite position"),
            ));
        }
        if let Some(i) = self
            .mesh
            .positions
            .iter()
            .position(|p| p.abs().max_element() > MAX_COORDINATE)
        {
            return Err(SceneError::invalid(
                path,
                format!(
                    "vertex {i} at {:?} is beyond ±{MAX_COORDINATE:e}, where f32 products of coordinates overflow",
                    self.mesh.positions[i]
                ),
            ));
        }
        if n_v > MAX_VERTICES || n_t > MAX_TRIANGLES {
            return Err(SceneError::invalid(
                path,
                format!("{n_v} vertices / {n_t} triangles: more than 2^27"),
            ));
        }
        for n in &mut self.mesh.normals {
            if !n.is_finite() {
                *n = Vec3::ZERO;
            }
        }
        for uv in &mut self.mesh.uvs {
            if !uv.is_finite() {
                *uv = Vec2::ZERO;
            }
        }
        for (i, t) in self.mesh.triangles.iter().enumerate() {
            if t.iter().any(|&v| v as usize >= n_v) {
                return Err(SceneError::invalid(
                    path,
                    format!("triangle {i} has a vertex index out of range ({n_v} vertices)"),
                ));
            }
        }
        if let Some(i) = self
            .mesh
            .material
            .iter()
            .position(|&m| m as usize >= self.materials.len())
        {
            return Err(SceneError::invalid(
                path,
                format!("triangle {i} has a material index out of range"),
            ));
        }
        for m in &self.materials {
            if let Err(e) = m.bsdf.validate() {
                return Err(SceneError::invalid(
                    path,
                    format!("material '{}': {e}", m.name),
                ));
            }
            // `is_finite` first: glam's min/max_element skip NaN.
            if !(m.emission.is_finite()
                && m.emission.min_element() >= 0.0
                && m.emission.max_element() <= MAX_RADIANCE)
            {
                return Err(SceneError::invalid(
                    path,
                    format!(
                        "material '{}': emission {:?} must be finite, >= 0 and <= {MAX_RADIANCE:e}",
                        m.name, m.emission
                    ),
                ));
            }
            if let Some(t) = m.base_color_texture
                && t as usize >= self.textures.len()
            {
                return Err(SceneError::invalid(
                    path,
                    format!("material '{}': texture index out of range", m.name),
                ));
            }
        }

        let mesh = self.mesh;
        let camera = match self.camera {
            Some(c) => c,
            None => {
                let (min, max) = mesh.bounds();
                Camera::frame_bounds(min, max)
            }
        };
        // The BVH first: its build is the peak of the loading, and the light
        // tables (their triangle → light map alone is 4 B/tri) need not be
        // alive then.
        let accel = Accel::build(&mesh);
        let t_lights = std::time::Instant::now();
        let lights = LightSampler::build(&mesh, &self.materials);
        let t_lights = t_lights.elapsed();
        let timings = crate::LoadTimings {
            parse: Default::default(),
            bvh: accel.build_time(),
            lights: t_lights,
        };
        let mut warnings = self.warnings;
        warnings.extend(scale_warning(&mesh, &camera));
        let environment = match &self.environment {
            Some(opts) => Some(opts.build(&mut warnings)?),
            None => None,
        };
        let mut scene = Scene {
            timings,
            mesh,
            accel,
            materials: self.materials,
            textures: self.textures,
            maps: self.maps,
            camera,
            lights,
            warnings,
            defaults: self.defaults,
            path: path.to_path_buf(),
            punctual: self.punctual,
            environment: None,
            light_selector: Default::default(),
        };
        scene.set_alpha_filter();
        scene.set_environment(environment);
        Ok(scene)
    }
}
