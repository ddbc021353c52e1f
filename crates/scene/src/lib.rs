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

mod all_lights;
pub mod camera;
pub mod environment;
pub mod envmap;
mod gltf_loader;
pub mod manifest;
mod obj_loader;
mod parts;
mod punctual;
pub mod punctual_light;
mod shading;
pub mod texture;

pub use all_lights::{LightEntry, LightSelector, POWER_SHARE};
pub use camera::Camera;
pub use environment::{EnvSample, Environment};
pub use envmap::{EnvOptions, EnvSource};
/// The light crate, re-exported: `lumis_scene::lights::…` keeps working.
pub use lumis_lights as lights;
pub use lumis_lights::{LightMemo, LightOptions, LightSample, LightSampler, ShadingPoint};
pub use parts::{MAX_COORDINATE, MAX_RADIANCE, MAX_RELIABLE_COORDINATE, MIN_RELIABLE_SIZE};
pub use punctual_light::{PunctualLight, PunctualSample};
pub use shading::alpha_hash;
pub use texture::{AlphaMode, MaterialMaps, TexRef, Texture, UvTransform, Wrap};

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
    /// Indexed by `Material::base_color_texture` and the [`MaterialMaps`].
    pub textures: Vec<Texture>,
    /// Further textures of each material (indexed like `materials`; may be
    /// shorter — the rest have none): glTF metallic-roughness, emissive,
    /// texture transforms.
    pub maps: Vec<MaterialMaps>,
    pub camera: Camera,
    pub lights: LightSampler,
    /// Everything the loader ignored or approximated, one message each.
    pub warnings: Vec<String>,
    pub defaults: RenderDefaults,
    /// The file it was loaded from (empty for scenes built in code).
    pub path: PathBuf,
    /// Punctual lights (glTF `KHR_lights_punctual`), world space.
    pub punctual: Vec<PunctualLight>,
    /// The environment (none: escaping rays carry nothing). Set it with
    /// [`Scene::set_environment`], which rebuilds the light selector.
    pub environment: Option<Environment>,
    /// Power-proportional choice between triangles, punctual lights and the
    /// environment (kept in step by [`Scene::set_environment`] /
    /// [`Scene::rebuild_light_selector`]).
    pub light_selector: LightSelector,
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
            maps: Vec::new(),
            camera: Some(camera),
            warnings: Vec::new(),
            defaults: RenderDefaults::default(),
            punctual: Vec::new(),
            environment: None,
        };
        parts.into_scene(Path::new(""))
    }

    /// Radius of the bounding sphere of the mesh (half the bounding box's
    /// diagonal), for the power of directional lights and the environment.
    pub fn bounding_radius(&self) -> f32 {
        let (min, max) = self.mesh.bounds();
        let r = 0.5 * (max - min).length();
        if r.is_finite() { r } else { 0.0 }
    }

    /// Replace the environment and rebuild the light selector.
    pub fn set_environment(&mut self, environment: Option<Environment>) {
        self.environment = environment;
        self.rebuild_light_selector();
    }

    /// Rebuild the light selector after changing `lights`, `punctual` or `environment`.
    pub fn rebuild_light_selector(&mut self) {
        self.light_selector = LightSelector::build(
            &self.lights,
            &self.punctual,
            self.environment.as_ref(),
            self.bounding_radius(),
        );
    }

    /// True when the scene has a punctual light (a Dirac delta: BSDF sampling alone cannot see it).
    pub fn has_delta_lights(&self) -> bool {
        !self.punctual.is_empty()
    }

    /// True when the scene has no light of any kind (the image will be black).
    pub fn has_no_light(&self) -> bool {
        self.light_selector.is_empty()
    }

    /// Solid-angle density with which [`Scene::sample_light`] would produce
    /// the point `p_hit` of the emissive triangle `prim` from `sp` (every
    /// selection probability included; 0 for a triangle that is no light).
    /// `memo` is the one `sp`'s light sample used, if any (a fresh one
    /// otherwise): it spares the work that sample did (`LightMemo`).
    #[inline]
    pub fn light_pdf_triangle_hit(
        &self,
        opts: LightOptions,
        sp: &ShadingPoint,
        prim: u32,
        p_hit: Vec3,
        memo: &mut LightMemo,
    ) -> f32 {
        self.lights
            .pdf_triangle_hit(opts, &self.mesh, sp, prim, p_hit, memo)
            * self.light_selector.p_triangles(opts, sp)
    }

    /// Solid-angle density with which [`Scene::sample_light`] picks the
    /// environment direction `wi` from `sp` (selection included; 0 without one).
    #[inline]
    pub fn light_pdf_environment(&self, opts: LightOptions, sp: &ShadingPoint, wi: Vec3) -> f32 {
        match &self.environment {
            Some(env) => env.pdf(wi) * self.light_selector.p_environment(opts, sp),
            None => 0.0,
        }
    }

    /// The material of triangle `prim` (a default grey if out of range, which a
    /// validated scene never has).
    #[inline]
    pub fn material_of(&self, prim: u32) -> &Material {
        let m = self.mesh.material.get(prim as usize).copied().unwrap_or(0);
        &self.materials[(m as usize).min(self.materials.len() - 1)]
    }

    /// The BSDF at a surface point, textures applied (see [`Scene::shading`],
    /// which also gives the normal-mapped shading normal).
    #[inline]
    pub fn bsdf(&self, si: &SurfaceInteraction) -> Bsdf {
        self.shading(si).0
    }

    /// The texel of a texture reference at `uv` (its transform applied).
    #[inline]
    fn texel(&self, r: Option<TexRef>, uv: glam::Vec2) -> Option<Rgb> {
        let r = r?;
        Some(
            self.textures
                .get(r.texture as usize)?
                .sample(r.transform.apply(uv)),
        )
    }

    /// Emitted radiance at a surface point (two-sided, so independent of the
    /// direction): with an emissive texture, its texel times the factor.
    #[inline]
    pub fn emission(&self, si: &SurfaceInteraction) -> Rgb {
        self.emission_uv(si.material, si.uv)
    }

    #[inline]
    fn emission_uv(&self, material: u32, uv: glam::Vec2) -> Rgb {
        let mi = (material as usize).min(self.materials.len() - 1);
        let m = &self.materials[mi];
        if !m.is_emissive() {
            return Rgb::ZERO;
        }
        match self.maps.get(mi) {
            Some(maps) if maps.emissive.is_some() => self
                .texel(maps.emissive, uv)
                .map_or(m.emission, |t| maps.emission_factor * t),
            _ => m.emission,
        }
    }

    /// Emitted radiance of triangle `prim` (for light samples), the
    /// material's constant radiance (an emissive texture's mean).
    #[inline]
    pub fn emission_of(&self, prim: u32) -> Rgb {
        self.material_of(prim).emission
    }

    /// A light sample of any kind from `sp`: the power-proportional
    /// [`LightSelector`] picks the emissive triangles (whose
    /// [`LightSampler`] then picks one in `opts`' mode), a punctual light or
    /// the environment. The sample's `pdf` includes every selection
    /// probability (for a punctual light it is that probability alone); the
    /// radiance of triangle lights is filled in here (the scene owns the
    /// materials and emissive textures). `memo` keeps what the triangles'
    /// sampler computed for `sp`, for [`Scene::light_pdf_triangle_hit`] of
    /// an emitter hit from `sp` (`LightMemo`; one may serve many paths).
    #[inline]
    pub fn sample_light(
        &self,
        opts: LightOptions,
        sp: &ShadingPoint,
        u_sel: glam::Vec2,
        u_pt: glam::Vec2,
        memo: &mut LightMemo,
    ) -> Option<LightSample> {
        let mut sample = self.light_selector.sample(
            &self.lights,
            opts,
            &self.mesh,
            &self.punctual,
            self.environment.as_ref(),
            sp,
            u_sel,
            u_pt,
            memo,
        )?;
        if sample.prim != u32::MAX {
            sample.radiance = self.emission_at(sample.prim, sample.p);
        }
        Some(sample)
    }

    /// Emitted radiance of triangle `prim` at the point `p` on it (for light
    /// samples): the emissive texture's texel there, if any.
    #[inline]
    pub fn emission_at(&self, prim: u32, p: Vec3) -> Rgb {
        let material = self.mesh.material.get(prim as usize).copied().unwrap_or(0);
        let mi = (material as usize).min(self.materials.len() - 1);
        if self.maps.get(mi).is_none_or(|m| m.emissive.is_none()) {
            return self.materials[mi].emission;
        }
        let Some(v) = self.mesh.try_vertices(prim) else {
            return self.materials[mi].emission;
        };
        // Barycentrics of p (on the triangle) by areas.
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        let nn = n.length_squared();
        if nn.is_nan() || nn <= 0.0 {
            return self.materials[mi].emission;
        }
        let b1 = (p - v[0]).cross(v[2] - v[0]).dot(n) / nn;
        let b2 = (v[1] - v[0]).cross(p - v[0]).dot(n) / nn;
        let [i0, i1, i2] = self.mesh.triangles[prim as usize];
        let uv = |i: u32| self.mesh.uvs.get(i as usize).copied().unwrap_or_default();
        let t = uv(i0) * (1.0 - b1 - b2) + uv(i1) * b1 + uv(i2) * b2;
        self.emission_uv(material, t)
    }

    /// Axis-aligned bounds of the scene.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.mesh.bounds()
    }
}
