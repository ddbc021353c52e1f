//! Scene loading for lumis: glTF 2.0 (`.gltf`, `.glb`), OBJ/MTL (`.obj`) and
//! the project's TOML manifest (`.toml`, see [`manifest`] and `MANIFEST.md`)
//! into one [`Scene`]: a world-space [`TriangleMesh`] with its BVH, the
//! materials (four models, mapped as `SCENES.md` prescribes), textures, the
//! camera and a power-proportional [`LightSampler`].
//!
//! # Bad input
//!
//! Every loader returns a [`SceneError`] naming the file and the problem for
//! malformed input (bad syntax, indices out of range, accessors past their
//! buffers, wrong component types, missing files, non-finite or absurdly large
//! coordinates — beyond ±[`MAX_COORDINATE`] —, more than 2²⁷ triangles or
//! vertices after instancing), never a panic (parser panics are caught and
//! reported as parse errors), and allocates only in proportion to data that
//! exists. Textures that fail to decode are warnings (the material loses its
//! texture).
//!
//! Colours are linear RGB (SCENES.md). A colour a file gives outside its
//! range is **clamped with a warning** naming the file, the material and the
//! field — never an error, so files from other tools load —: a non-finite
//! channel becomes 0, a negative one 0; reflectances (`baseColorFactor`,
//! `Kd`, `Ks`) are clamped to at most 1, emitted radiance
//! (`emissiveFactor × emissiveStrength`, `Ke`) to at most [`MAX_RADIANCE`].
//! Roughness is clamped to [0, 1], an IOR outside [1, 100] falls back to 1.5.
//! Negative, NaN or infinite emission therefore never reaches the film.
//! [`Scene::new`] (scenes built in code) is strict instead: such a material is
//! an error.
//!
//! ```no_run
//! use std::path::Path;
//! use lumis_scene::{load, LoadOptions};
//! let scene = load(Path::new("scenes/default.gltf"), &LoadOptions::default())?;
//! for w in &scene.warnings {
//!     eprintln!("warning: {w}");
//! }
//! println!("{} triangles, {} emitters", scene.mesh.len(), scene.lights.num_emissive_triangles());
//! # Ok::<(), lumis_scene::SceneError>(())
//! ```

use std::path::{Path, PathBuf};

use glam::Vec3;
use lumis_geometry::{Accel, SurfaceInteraction, TriangleMesh};
use lumis_materials::{Bsdf, Material, Rgb};

pub mod camera;
mod gltf_loader;
pub mod manifest;
mod obj_loader;
mod parts;
pub mod texture;

pub use camera::Camera;
/// The light crate, re-exported: `lumis_scene::lights::…` keeps working.
pub use lumis_lights as lights;
pub use lumis_lights::{LightOptions, LightSample, LightSampler, ShadingPoint};
pub use parts::{MAX_COORDINATE, MAX_RADIANCE};
pub use texture::{Texture, Wrap};

/// Options for [`load`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Name of the camera to use (glTF node name or camera name); the first
    /// camera when `None`. A name that is not found is an error listing the
    /// available cameras.
    pub camera: Option<String>,
}

/// Render settings a manifest may suggest; the command line overrides them.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RenderDefaults {
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    pub max_depth: Option<u32>,
    /// Integrator name as written in the manifest (`"bsdf"`, `"nee"`, `"mis"`);
    /// interpreted by the integrator crate.
    pub integrator: Option<String>,
}

/// Everything that can go wrong loading a scene. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file (or a file it refers to) could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The extension is not one of `.gltf`, `.glb`, `.obj`, `.toml`.
    #[error("{}: unsupported scene format (expected .gltf, .glb, .obj or .toml)", path.display())]
    UnsupportedFormat { path: PathBuf },
    /// The file is not well-formed (bad JSON, bad GLB container, bad OBJ or TOML syntax).
    #[error("{}: parse error: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    /// The file is well-formed but its content is invalid (an index out of
    /// range, an accessor past its buffer, a wrong component type, NaN
    /// coordinates, an absurd count, …).
    #[error("{}: invalid scene: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    /// `LoadOptions::camera` names no camera of the file.
    #[error("{}: no camera named '{name}' (available: {})", path.display(),
        if available.is_empty() { "none".to_string() } else { available.join(", ") })]
    CameraNotFound {
        path: PathBuf,
        name: String,
        available: Vec<String>,
    },
    /// The scene has no triangle to render.
    #[error("{}: the scene contains no triangles", path.display())]
    Empty { path: PathBuf },
}

impl SceneError {
    pub(crate) fn invalid(path: &Path, message: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
    pub(crate) fn parse(path: &Path, message: impl Into<String>) -> SceneError {
        SceneError::Parse {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
    pub(crate) fn io(path: &Path, source: std::io::Error) -> SceneError {
        SceneError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// A loaded scene, ready to render.
#[derive(Debug)]
pub struct Scene {
    /// All triangles, world space.
    pub mesh: TriangleMesh,
    /// BVH over `mesh`.
    pub accel: Accel,
    /// Indexed by `mesh.material`.
    pub materials: Vec<Material>,
    /// Indexed by `Material::base_color_texture`.
    pub textures: Vec<Texture>,
    pub camera: Camera,
    pub lights: LightSampler,
    /// Everything the loader ignored or approximated, one message each.
    pub warnings: Vec<String>,
    pub defaults: RenderDefaults,
    /// The file it was loaded from (empty for scenes built in code).
    pub path: PathBuf,
    /// Where the loading time went.
    pub timings: LoadTimings,
}

/// Load time split (wall clock): parsing and validation, the BVH build, the
/// light tables.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadTimings {
    /// Reading and parsing the file(s), instancing, validation.
    pub parse: std::time::Duration,
    /// [`Accel::build`].
    pub bvh: std::time::Duration,
    /// The light sampler's tables.
    pub lights: std::time::Duration,
}

/// Load a scene file, choosing the loader by extension (case-insensitive):
/// `.gltf`/`.glb` (glTF 2.0), `.obj` (OBJ/MTL), `.toml` (manifest).
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Scene, SceneError> {
    let start = std::time::Instant::now();
    let parts = parts::load_parts(path, opts)?;
    let mut scene = parts.into_scene(path)?;
    scene.path = path.to_path_buf();
    let t = &mut scene.timings;
    t.parse = start.elapsed().saturating_sub(t.bvh + t.lights);
    Ok(scene)
}

impl Scene {
    /// Build a scene from parts made in code: validates the mesh (lengths,
    /// finite positions, material indices) and the materials, then builds the
    /// BVH and the light sampler.
    pub fn new(
        mesh: TriangleMesh,
        materials: Vec<Material>,
        textures: Vec<Texture>,
        camera: Camera,
    ) -> Result<Scene, SceneError> {
        let parts = parts::Parts {
            mesh,
            materials,
            textures,
            camera: Some(camera),
            warnings: Vec::new(),
            defaults: RenderDefaults::default(),
        };
        parts.into_scene(Path::new(""))
    }

    /// The material of triangle `prim` (a default grey if out of range, which a
    /// validated scene never has).
    #[inline]
    pub fn material_of(&self, prim: u32) -> &Material {
        let m = self.mesh.material.get(prim as usize).copied().unwrap_or(0);
        &self.materials[(m as usize).min(self.materials.len() - 1)]
    }

    /// The BSDF at a surface point, with the base-colour texture (if any)
    /// sampled at the hit's texture coordinates and multiplied in.
    #[inline]
    pub fn bsdf(&self, si: &SurfaceInteraction) -> Bsdf {
        let m = &self.materials[(si.material as usize).min(self.materials.len() - 1)];
        match m
            .base_color_texture
            .and_then(|t| self.textures.get(t as usize))
        {
            Some(tex) => m.bsdf.with_base_color(tex.sample(si.uv)),
            None => m.bsdf,
        }
    }

    /// Emitted radiance at a surface point (two-sided, so independent of the direction).
    #[inline]
    pub fn emission(&self, si: &SurfaceInteraction) -> Rgb {
        self.materials[(si.material as usize).min(self.materials.len() - 1)].emission
    }

    /// Emitted radiance of triangle `prim` (for light samples).
    #[inline]
    pub fn emission_of(&self, prim: u32) -> Rgb {
        self.material_of(prim).emission
    }

    /// [`LightSampler::sample`] with the radiance of triangle lights filled
    /// in (the scene owns materials and emissive textures).
    #[inline]
    pub fn sample_light(
        &self,
        opts: LightOptions,
        sp: &ShadingPoint,
        u_sel: glam::Vec2,
        u_pt: glam::Vec2,
    ) -> Option<LightSample> {
        let mut ls = self.lights.sample(opts, &self.mesh, sp, u_sel, u_pt)?;
        if ls.prim != u32::MAX {
            ls.radiance = self.emission_of(ls.prim);
        }
        Some(ls)
    }

    /// Axis-aligned bounds of the scene.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.mesh.bounds()
    }
}
