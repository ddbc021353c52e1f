//! In-process rendering through `lumis-integrators`: the one place that
//! touches the renderer's API.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use lumis_integrators::{
    Budget, IntegratorKind, LightOptions, LightSampling, LightSelection, RenderSettings,
    SamplerKind, render,
};
use lumis_scene::{LoadOptions, Scene};

use crate::imageio::Img;
use crate::stats::BatchStats;

/// The integrators compared, in report order.
pub const INTEGRATORS: [IntegratorKind; 3] = IntegratorKind::ALL;

/// Path length of every xtask render unless the scene says otherwise.
pub const DEFAULT_MAX_DEPTH: u32 = 8;

/// One configuration of the renderer's sampling choices besides the
/// integrator: the sampler and the light sampling/selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Variant {
    pub sampler: SamplerKind,
    pub light: LightOptions,
    /// Suffix of the run name (`mis-independent`); empty for the default.
    pub suffix: &'static str,
}

impl Variant {
    /// The defaults: Sobol, solid-angle sampling, light-BVH selection.
    pub const DEFAULT: Variant = Variant {
        sampler: SamplerKind::Sobol,
        light: LightOptions {
            sampling: LightSampling::SolidAngle,
            selection: LightSelection::Bvh,
        },
        suffix: "",
    };
    /// Independent random numbers, the default light sampling.
    pub const INDEPENDENT: Variant = Variant {
        sampler: SamplerKind::Independent,
        suffix: "-independent",
        ..Variant::DEFAULT
    };
    /// The seed's light sampling: a triangle chosen by power, a point
    /// uniform by area (`--light-sampling area --light-selection power`),
    /// with the default sampler, so that the comparison isolates the lights.
    pub const SEED_LIGHTS: Variant = Variant {
        light: LightOptions::SEED,
        suffix: "-area-power",
        ..Variant::DEFAULT
    };

    /// Whether `kind` renders differently under this variant: BSDF sampling
    /// never samples a light, so its light variants would repeat its default.
    pub fn applies_to(self, kind: IntegratorKind) -> bool {
        kind != IntegratorKind::Bsdf || self.light == Variant::DEFAULT.light
    }
}

/// The variants compared, in report order: the default first (its runs keep
/// the plain integrator names, and so the baseline's keys).
pub const VARIANTS: [Variant; 3] = [Variant::DEFAULT, Variant::INDEPENDENT, Variant::SEED_LIGHTS];

pub fn integrator_name(kind: IntegratorKind) -> &'static str {
    kind.name()
}

/// Name of one configuration in the report and the baseline: `mis` for the
/// defaults, `mis-independent`, `mis-area-power` for the others.
pub fn run_name(kind: IntegratorKind, variant: Variant) -> String {
    format!("{}{}", kind.name(), variant.suffix)
}

pub fn parse_integrator(name: &str) -> Result<IntegratorKind> {
    INTEGRATORS
        .into_iter()
        .find(|k| integrator_name(*k) == name)
        .ok_or_else(|| anyhow!("unknown integrator {name:?} (bsdf, nee, mis)"))
}

/// The scenes directory: `scenes/` at the workspace root, or
/// `$XTASK_SCENES_DIR` (development: there `.obj` files count as scenes too).
pub fn scenes_dir() -> PathBuf {
    std::env::var_os("XTASK_SCENES_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| crate::workspace_root().join("scenes"))
}

/// The `.gltf`/`.glb` scenes of a directory, by name (file stem), sorted.
pub fn scene_files(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
        let path = entry?.path();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or_default();
        if ext == "gltf"
            || ext == "glb"
            || ext == "toml"
            || (ext == "obj" && std::env::var_os("XTASK_SCENES_DIR").is_some())
        {
            let name = path
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            out.push((name, path));
        }
    }
    out.sort();
    Ok(out)
}

/// Picks the named scenes (all when `names` is empty); an unknown name is an error.
pub fn select_scenes(dir: &Path, names: &[String]) -> Result<Vec<(String, PathBuf)>> {
    let all = scene_files(dir)?;
    if names.is_empty() {
        if all.is_empty() {
            anyhow::bail!(
                "no .gltf scenes in {} (run `cargo xtask scenes`)",
                dir.display()
            );
        }
        return Ok(all);
    }
    names
        .iter()
        .map(|n| {
            all.iter()
                .find(|(s, _)| s == n)
                .cloned()
                .ok_or_else(|| anyhow!("no scene {n:?} in {}", dir.display()))
        })
        .collect()
}

pub fn load_scene(path: &Path) -> Result<Scene> {
    let scene = lumis_scene::load(path, &LoadOptions::default())
        .map_err(|e| anyhow!("{e}"))
        .with_context(|| format!("loading {}", path.display()))?;
    Ok(scene)
}

/// Image height for a width, from the camera's aspect ratio (square
/// without one), rounded to even so that 2× downsampling stays exact.
pub fn height_for(scene: &Scene, width: u32) -> u32 {
    let aspect = scene
        .camera
        .aspect
        .filter(|a| a.is_finite() && *a > 0.0)
        .unwrap_or(1.0);
    let h = (width as f32 / aspect).round() as u32;
    (h + (h & 1)).max(2)
}

pub fn max_depth_for(scene: &Scene) -> u32 {
    scene.defaults.max_depth.unwrap_or(DEFAULT_MAX_DEPTH)
}

/// One finished render.
pub struct Rendered {
    pub image: Img,
    pub rays: u64,
    pub spp: u32,
    pub elapsed: Duration,
}

/// What to render: all but the budget.
#[derive(Clone, Copy, Debug)]
pub struct Job {
    pub kind: IntegratorKind,
    pub width: u32,
    pub height: u32,
    pub max_depth: u32,
    pub seed: u64,
    pub variant: Variant,
}

pub fn render_one(scene: &Scene, job: Job, budget: Budget) -> Result<Rendered> {
    let settings = RenderSettings {
        integrator: job.kind,
        width: job.width,
        height: job.height,
        max_depth: job.max_depth,
        seed: job.seed,
        threads: 0,
        light: job.variant.light,
        sampler: job.variant.sampler,
        rr_depth: lumis_integrators::DEFAULT_RR_DEPTH,
        rr_threshold: lumis_integrators::DEFAULT_RR_THRESHOLD,
    };
    let cancel = AtomicBool::new(false);
    let r = render(scene, &settings, budget, &cancel, |_| {})
        .map_err(|e| anyhow!("render failed: {e}"))?;
    let image = Img {
        width: r.image.width as usize,
        height: r.image.height as usize,
        pixels: r.image.pixels,
    };
    Ok(Rendered {
        image,
        rays: r.counts.total(),
        spp: r.spp,
        elapsed: r.elapsed,
    })
}

/// `batches` independent renders (seeds `job.seed + k`) of `budget` each:
/// per-pixel mean and variance over batches, total rays, spp and time.
pub struct Batched {
    pub stats: BatchStats,
    pub rays: u64,
    pub spp: u64,
    pub elapsed: Duration,
}

pub fn render_batches(
    scene: &Scene,
    job: Job,
    budget: Budget,
    batches: usize,
    mut progress: impl FnMut(usize),
) -> Result<Batched> {
    let mut stats = BatchStats::new(job.width as usize, job.height as usize);
    let (mut rays, mut spp, mut elapsed) = (0u64, 0u64, Duration::ZERO);
    for k in 0..batches {
        let r = render_one(
            scene,
            Job {
                seed: job.seed + k as u64,
                ..job
            },
            budget,
        )?;
        if r.image.has_non_finite() {
            anyhow::bail!(
                "render produced NaN or infinity (seed {})",
                job.seed + k as u64
            );
        }
        stats.add(&r.image);
        rays += r.rays;
        spp += r.spp as u64;
        elapsed += r.elapsed;
        progress(k + 1);
    }
    Ok(Batched {
        stats,
        rays,
        spp,
        elapsed,
    })
}
