//! `lumis render`: load, configure, render in passes with a progress bar,
//! write the image (and statistics) atomically; Ctrl-C ends on a whole pass.

use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use glam::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lumis_integrators::{
    Budget, IntegratorKind, MAX_PIXELS, RenderResult, RenderSettings, UNBOUNDED_DEPTH,
};
use lumis_scene::{Camera, LoadOptions, Scene};
use serde::Serialize;

use crate::args::{
    DEFAULT_FOV, DEFAULT_MAX_DEPTH, DEFAULT_SPP, DEFAULT_WIDTH, MAX_DIM, RenderArgs,
};
use crate::{EXIT_INTERRUPTED, Outcome, UsageError};

/// Set by the first Ctrl-C; the render loop stops after the pass in progress.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);
/// Ctrl-C presses so far; the second aborts the process.
static INTERRUPTS: AtomicUsize = AtomicUsize::new(0);

/// Scene file extensions `lumis_scene::load` understands.
pub const SCENE_EXTENSIONS: [&str; 4] = ["gltf", "glb", "obj", "toml"];

/// The statistics `--stats-json` writes. Field names are relied on by
/// comparison scripts: add, never rename.
#[derive(Debug, Serialize)]
struct Stats {
    integrator: &'static str,
    /// `--light-sampling`: "area" or "solid-angle".
    light_sampling: &'static str,
    /// `--light-selection`: "power" or "bvh".
    light_selection: &'static str,
    /// "sobol" or "independent".
    sampler: &'static str,
    width: u32,
    height: u32,
    /// Samples per pixel rendered (whole passes).
    spp: u32,
    passes: u32,
    /// Render time in seconds, excluding loading and BVH build.
    seconds: f64,
    /// Scene loading time in seconds, BVH and light sampler build included.
    load_seconds: f64,
    /// `load_seconds` split: reading, parsing and validating the file(s)
    /// (the environment included), the BVH build, the light tables.
    load_parse_seconds: f64,
    load_bvh_seconds: f64,
    load_lights_seconds: f64,
    rays_camera: u64,
    rays_extension: u64,
    rays_shadow: u64,
    rays_total: u64,
    rays_per_pixel: f64,
    mrays_per_s: f64,
    seed: u64,
    /// Worker threads actually used.
    threads: usize,
    /// `null` when unbounded.
    max_depth: Option<u32>,
    /// `--rr-depth`: the segment whose vertex starts Russian roulette.
    rr_depth: u32,
    /// `--rr-threshold`: the throughput below which roulette plays.
    rr_threshold: f32,
    /// "spp", "time" or "ray-budget".
    budget: &'static str,
    budget_value: f64,
    scene: String,
    output: String,
    camera: Option<String>,
    exposure: f32,
    interrupted: bool,
    triangles: usize,
    /// Lights by kind: emissive triangles, point, spot, directional lights, environment (0 or 1).
    lights_emissive_triangles: usize,
    lights_point: usize,
    lights_spot: usize,
    lights_directional: usize,
    lights_environment: usize,
    version: &'static str,
}

/// Installs the Ctrl-C handler (once per process): the first press asks the
/// render loop to stop after the chunk of passes in progress (at most about
/// a second of them, `lumis_integrators::render_passes`), the second exits
/// at once.
fn install_interrupt_handler(quiet: bool) {
    let r = ctrlc::set_handler(move || {
        if INTERRUPTS.fetch_add(1, Ordering::SeqCst) == 0 {
            INTERRUPTED.store(true, Ordering::SeqCst);
            if !quiet {
                eprintln!(
                    "\ninterrupt: finishing the passes in progress, then writing the image (Ctrl-C again to abort)"
                );
            }
        } else {
            lumis_cli::remove_partial_files();
            eprintln!("\ninterrupt: aborted");
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
    });
    if let Err(e) = r
        && !quiet
    {
        eprintln!("warning: cannot install the Ctrl-C handler: {e}");
    }
}

fn check_scene_extension(path: &Path) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext {
        Some(e) if SCENE_EXTENSIONS.contains(&e.as_str()) => Ok(()),
        // A file that is not a scene is bad input (exit 1), not a usage error.
        _ => Err(anyhow!(
            "{}: not a scene file (expected .gltf, .glb, .obj or .toml)",
            path.display()
        )),
    }
}

/// Loads a scene with a context line naming it; the loader's own message
/// names the file and the problem.
pub fn load_scene(path: &Path, camera: Option<&str>) -> Result<Scene> {
    check_scene_extension(path)?;
    let opts = LoadOptions {
        camera: camera.map(str::to_owned),
    };
    lumis_scene::load(path, &opts).map_err(|e| anyhow!(e).context("cannot load scene"))
}

/// Applies `--look-from/--look-at/--up/--fov` to the scene's camera.
fn override_camera(camera: &mut Camera, a: &RenderArgs) -> Result<()> {
    if let (Some(from), Some(at)) = (a.look_from, a.look_at) {
        let up = a.up.unwrap_or(Vec3::Y);
        let dir = at - from;
        if dir.length_squared() <= f32::MIN_POSITIVE || !dir.is_finite() {
            return Err(
                UsageError("--look-from and --look-at must be different points".into()).into(),
            );
        }
        if dir.normalize().cross(up.normalize_or_zero()).length() < 1e-4 {
            return Err(UsageError(
                "--up must not be zero or parallel to the view direction (--look-at minus --look-from)"
                    .into(),
            )
            .into());
        }
        let aspect = camera.aspect;
        *camera = Camera::look_at(from, at, up, a.fov.unwrap_or(DEFAULT_FOV));
        camera.aspect = aspect;
    } else if let Some(fov) = a.fov {
        camera.yfov = fov.to_radians();
    }
    Ok(())
}

/// Rounds a derived dimension; `None` when it is out of range.
fn derived_dim(v: f64) -> Option<u32> {
    let r = v.round().max(1.0);
    (r.is_finite() && r <= MAX_DIM as f64).then_some(r as u32)
}

/// Width and height: flags win, then the manifest, then 512 wide with the
/// height from the aspect ratio (the manifest's width/height, else the
/// camera's, else 1).
fn resolve_size(a: &RenderArgs, scene: &Scene) -> Result<(u32, u32)> {
    let d = &scene.defaults;
    let aspect = match (d.width, d.height) {
        (Some(w), Some(h)) if w > 0 && h > 0 => w as f64 / h as f64,
        _ => scene
            .camera
            .aspect
            .filter(|x| x.is_finite() && *x > 0.0)
            .map_or(1.0, f64::from),
    };
    let (w, h, from_flags) = match (a.width, a.height) {
        (Some(w), Some(h)) => (Some(w), Some(h), true),
        (Some(w), None) => (Some(w), None, true),
        (None, Some(h)) => (None, Some(h), true),
        (None, None) => match (d.width, d.height) {
            (None, None) => (Some(DEFAULT_WIDTH), None, false),
            (w, h) => (w, h, false),
        },
    };
    let bad = |msg: String| -> anyhow::Error {
        if from_flags {
            UsageError(msg).into()
        } else {
            anyhow!("{}: {msg}", scene.path.display())
        }
    };
    let (w, h) = match (w, h) {
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (
            w,
            derived_dim(w as f64 / aspect).ok_or_else(|| {
                bad(format!(
                    "width {w} with aspect ratio {aspect} gives a height out of range 1..={MAX_DIM}"
                ))
            })?,
        ),
        (None, Some(h)) => (
            derived_dim(h as f64 * aspect).ok_or_else(|| {
                bad(format!(
                    "height {h} with aspect ratio {aspect} gives a width out of range 1..={MAX_DIM}"
                ))
            })?,
            h,
        ),
        (None, None) => unreachable!("one dimension is always known"),
    };
    if w == 0 || h == 0 || w > MAX_DIM || h > MAX_DIM {
        return Err(bad(format!(
            "image size {w}x{h} is out of range (1..={MAX_DIM} per side)"
        )));
    }
    if w as u64 * h as u64 > MAX_PIXELS {
        return Err(bad(format!(
            "image size {w}x{h} is too large (at most {MAX_PIXELS} pixels)"
        )));
    }
    Ok((w, h))
}

fn integrator_of(a: &RenderArgs, scene: &Scene) -> Result<IntegratorKind> {
    if let Some(i) = a.integrator {
        return Ok(i.into());
    }
    match &scene.defaults.integrator {
        Some(name) => name
            .parse::<IntegratorKind>()
            .with_context(|| format!("{}: bad default integrator", scene.path.display())),
        None => Ok(IntegratorKind::Mis),
    }
}

fn budget_of(a: &RenderArgs, scene: &Scene) -> (Budget, &'static str, f64) {
    if let Some(t) = a.time {
        (Budget::Time(Duration::from_secs_f64(t)), "time", t)
    } else if let Some(r) = a.ray_budget {
        (Budget::RayBudget(r), "ray-budget", r)
    } else {
        let n = a
            .spp
            .or(scene.defaults.spp.filter(|&n| n > 0))
            .unwrap_or(DEFAULT_SPP);
        (Budget::Spp(n), "spp", f64::from(n))
    }
}

fn progress_bar(quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] [{wide_bar}] {percent:>3}% {msg} ETA {eta}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    pb.set_style(style);
    pb.set_message("pass 0");
    pb.enable_steady_tick(Duration::from_millis(250));
    pb
}

fn mrays_per_s(rays: u64, seconds: f64) -> f64 {
    if seconds > 0.0 {
        rays as f64 / seconds / 1e6
    } else {
        0.0
    }
}

/// Fails early, before a long render, if `path` cannot be created: its
/// directory must exist.
pub fn check_writable_target(path: &Path, what: &str) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        anyhow::bail!(
            "cannot write {what} {}: directory {} does not exist",
            path.display(),
            dir.display()
        );
    }
    if path.is_dir() {
        anyhow::bail!("cannot write {what} {}: it is a directory", path.display());
    }
    Ok(())
}

pub fn run(a: &RenderArgs) -> Result<Outcome> {
    check_scene_extension(&a.scene)?;
    let output = crate::resume::output_of(a)?;
    check_writable_target(&output, "image")?;
    if let Some(p) = &a.stats_json {
        check_writable_target(p, "statistics")?;
    }
    install_interrupt_handler(a.quiet);

    let t0 = Instant::now();
    let mut scene = load_scene(&a.scene, a.camera.as_deref())?;
    crate::env::apply_env_args(&mut scene, a)?;
    let load_seconds = t0.elapsed().as_secs_f64();
    override_camera(&mut scene.camera, a)?;
    let (width, height) = resolve_size(a, &scene)?;
    let integrator = integrator_of(a, &scene)?;
    if !a.quiet {
        for w in &scene.warnings {
            eprintln!("warning: {w}");
        }
        crate::env::light_warnings(&scene, &a.scene, integrator);
    }
    let max_depth = a
        .max_depth
        .or(scene.defaults.max_depth.filter(|&d| d > 0))
        .unwrap_or(DEFAULT_MAX_DEPTH);
    let threads = a.threads.map_or(0, |t| t as usize);
    let settings = RenderSettings {
        integrator,
        width,
        height,
        max_depth,
        seed: a.seed,
        threads,
        light: lumis_integrators::LightOptions {
            sampling: a.light_sampling,
            selection: a.light_selection,
        },
        sampler: a.sampler.into(),
        rr_depth: a.rr_depth,
        rr_threshold: a.rr_threshold,
    };
    let (budget, budget_name, budget_value) = budget_of(a, &scene);
    let plan = crate::resume::plan(a, &scene, &settings, budget, &output)?;
    let Some(plan) = plan else {
        return Ok(Outcome::Done); // --resume: nothing left to render
    };

    if INTERRUPTED.load(Ordering::SeqCst) {
        eprintln!("interrupted before the first pass: nothing written");
        return Ok(Outcome::Interrupted);
    }

    let pb = progress_bar(a.quiet);
    // `stop` is the renderer's cancel flag. It is raised only between chunks
    // of passes (from the progress callback), so the first Ctrl-C lets the
    // passes in progress finish instead of leaving some tiles a sample ahead.
    let stop = AtomicBool::new(false);
    // Without a terminal (scripts, tests) one line says the first pass is
    // done: a ready signal for whoever waits to interrupt the render.
    let announce_first_pass = AtomicBool::new(!a.quiet && !std::io::stderr().is_terminal());
    let result: RenderResult = lumis_integrators::render_passes(
        &scene,
        &settings,
        plan.budget,
        plan.indices(),
        &stop,
        |p| {
            if p.passes >= 1 && announce_first_pass.swap(false, Ordering::SeqCst) {
                eprintln!("first pass done");
            }
            let secs = p.elapsed.as_secs_f64();
            pb.set_position((p.fraction.clamp(0.0, 1.0) * 1000.0) as u64);
            pb.set_message(format!(
                "pass {} | {} spp | {:.1} Mrays/s",
                p.passes,
                p.spp,
                mrays_per_s(p.counts.total(), secs)
            ));
            if INTERRUPTED.load(Ordering::SeqCst) {
                stop.store(true, Ordering::SeqCst);
            }
        },
    )
    .with_context(|| format!("cannot render {}", a.scene.display()))?;
    pb.finish_and_clear();

    let interrupted = INTERRUPTED.load(Ordering::SeqCst) || result.cancelled;
    if result.spp == 0 {
        eprintln!("interrupted before any pass completed: nothing written");
        return Ok(Outcome::Interrupted);
    }

    plan.write(&output, &result, a.exposure)?;

    let seconds = result.elapsed.as_secs_f64();
    let counts = result.counts;
    let mrays = mrays_per_s(counts.total(), seconds);
    if let Some(path) = &a.stats_json {
        let used_threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        let count_kind = |k: &str| scene.punctual.iter().filter(|l| l.kind_name() == k).count();
        let stats = Stats {
            integrator: integrator.name(),
            light_sampling: a.light_sampling.name(),
            light_selection: a.light_selection.name(),
            sampler: settings.sampler.name(),
            width,
            height,
            spp: result.spp,
            passes: result.passes,
            seconds,
            load_seconds,
            load_parse_seconds: scene.timings.parse.as_secs_f64(),
            load_bvh_seconds: scene.timings.bvh.as_secs_f64(),
            load_lights_seconds: scene.timings.lights.as_secs_f64(),
            rays_camera: counts.camera,
            rays_extension: counts.extension,
            rays_shadow: counts.shadow,
            rays_total: counts.total(),
            rays_per_pixel: counts.total() as f64 / (width as f64 * height as f64),
            mrays_per_s: mrays,
            seed: a.seed,
            threads: used_threads,
            max_depth: (max_depth != UNBOUNDED_DEPTH).then_some(max_depth),
            rr_depth: settings.rr_depth,
            rr_threshold: settings.rr_threshold,
            budget: budget_name,
            budget_value,
            scene: a.scene.display().to_string(),
            output: output.display().to_string(),
            camera: scene.camera.name.clone(),
            exposure: a.exposure,
            interrupted,
            triangles: scene.mesh.len(),
            lights_emissive_triangles: scene.lights.num_emissive_triangles(),
            lights_point: count_kind("point"),
            lights_spot: count_kind("spot"),
            lights_directional: count_kind("directional"),
            lights_environment: usize::from(scene.environment.is_some()),
            version: env!("CARGO_PKG_VERSION"),
        };
        lumis_cli::write_json_atomic(path, &stats)?;
    }

    if interrupted {
        eprintln!(
            "interrupted: wrote {} after {} completed pass{} ({} spp, {:.2} s)",
            output.display(),
            result.spp,
            if result.spp == 1 { "" } else { "es" },
            result.spp,
            seconds
        );
        return Ok(Outcome::Interrupted);
    }
    if !a.quiet {
        eprintln!(
            "{} spp, {integrator}, {}, {width}x{height} in {seconds:.2} s ({mrays:.1} Mrays/s) -> {}",
            result.spp,
            settings.sampler,
            output.display()
        );
    }
    Ok(Outcome::Done)
}
