//! The command-line surface (clap derive). Value parsers reject what can be
//! rejected without reading the scene, so such mistakes exit with clap's usage
//! status 2 before any work is done.

use std::path::PathBuf;

use clap::{ArgGroup, Args, Parser, Subcommand, ValueEnum};
use glam::Vec3;
use lumis_cli::ImageFormat;
use lumis_integrators::{
    IntegratorKind, LightSampling, LightSelection, SamplerKind, UNBOUNDED_DEPTH,
};

/// Largest width or height accepted on the command line. The pixel count is
/// further limited by the renderer (`lumis_integrators::MAX_PIXELS`).
pub const MAX_DIM: u32 = 65_536;
/// Default `--max-depth`.
pub const DEFAULT_MAX_DEPTH: u32 = 16;
/// Default `--spp` when no budget is given (and no manifest suggests one).
pub const DEFAULT_SPP: u32 = 64;
/// Default `--width`.
pub const DEFAULT_WIDTH: u32 = 512;
/// Default `--fov` (degrees) of a `--look-from` camera.
pub const DEFAULT_FOV: f32 = 40.0;

const MAIN_AFTER_HELP: &str = "\
Examples:
  lumis render scenes/default.gltf -o default.png
  lumis render scenes/cornell-small-light.gltf --integrator nee --time 30 -o nee.exr
  lumis info scenes/default.gltf
  lumis diff test.exr reference.exr --json

Exit status: 0 success, 1 bad input or failure, 2 bad usage, 130 interrupted (Ctrl-C).";

const RENDER_AFTER_HELP: &str = "\
Budgets (at most one; every budget ends on a whole pass of one sample per pixel):
  --spp N               N passes (default 64, or the manifest's spp)
  --time SECONDS        stop after the pass during which the time ran out
  --ray-budget R        stop once rays cast (camera + extension + shadow) reach R per pixel on average

Passes run in chunks of up to about a second (the first pass alone). Ctrl-C
finishes the chunk in progress, writes the image of the passes completed so
far and exits with status 130; a second Ctrl-C aborts at once.

Examples:
  lumis render scenes/default.gltf
  lumis render scenes/cornell-small-light.gltf --integrator bsdf --spp 256 -o bsdf.exr
  lumis render scenes/cornell-small-light.gltf --sampler independent -o independent.png
  lumis render scene.glb --time 60 --width 1920 --height 1080 --exposure 1 -o out.png
  lumis render CornellBox-Sphere.obj --look-from 0,1,3.5 --look-at 0,1,0 --fov 40
  lumis render scene.toml --ray-budget 2000 --stats-json stats.json --quiet -o out.exr
  lumis render scene.gltf --spp 1000 --shard 3/8 -o part3.exr   (then lumis merge)
  lumis render scene.gltf --spp 500 --resume out.exr            (continue a render)";

const MERGE_AFTER_HELP: &str = "\
The parts must come from the same scene files, settings and lumis version
(recorded in their EXR headers) and hold disjoint passes; the result is their
pass-weighted mean, and an .exr result records the union of the passes.

Examples:
  for k in 0 1 2 3; do lumis render scene.gltf --spp 1000 --shard $k/4 -o part$k.exr; done
  lumis merge -o final.exr part0.exr part1.exr part2.exr part3.exr
  lumis merge -o final.png --exposure 1 part*.exr";

const INFO_AFTER_HELP: &str = "\
Examples:
  lumis info scenes/default.gltf
  lumis info scene.toml --json | jq .total_power";

const DIFF_AFTER_HELP: &str = "\
Metrics over all pixels and the three channels (b = the reference B):
  MSE          mean (a - b)^2
  relMSE       mean (a - b)^2 / (b^2 + 0.01)
  relMSE trim  relMSE without the worst 0.1 % of pixels (what cargo xtask render checks)
  mean abs     mean |a - b|;  max abs  max |a - b|
Pixels where either image is NaN or infinite are counted and left out.

Examples:
  lumis diff nee.exr reference.exr
  lumis diff mis.exr reference.exr --json";

/// lumis: a physically based CPU path tracer.
#[derive(Debug, Parser)]
#[command(name = "lumis", version, about, after_help = MAIN_AFTER_HELP)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

// Parsed once per process: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene to an image (.png or .exr).
    #[command(after_help = RENDER_AFTER_HELP)]
    Render(RenderArgs),
    /// Print a summary of a scene: geometry, emitters, camera, materials, warnings.
    #[command(after_help = INFO_AFTER_HELP)]
    Info(InfoArgs),
    /// Compare an EXR image with a reference EXR of the same size.
    #[command(after_help = DIFF_AFTER_HELP)]
    Diff(DiffArgs),
    /// Merge partial renders (`lumis render --shard K/N` parts) into one image.
    #[command(after_help = MERGE_AFTER_HELP)]
    Merge(MergeArgs),
}

/// The three estimators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Integrator {
    /// Path tracing by BSDF sampling only.
    Bsdf,
    /// Next event estimation (one light sample per vertex).
    Nee,
    /// BSDF and light sampling combined by multiple importance sampling.
    Mis,
}

impl From<Integrator> for IntegratorKind {
    fn from(i: Integrator) -> Self {
        match i {
            Integrator::Bsdf => IntegratorKind::Bsdf,
            Integrator::Nee => IntegratorKind::Nee,
            Integrator::Mis => IntegratorKind::Mis,
        }
    }
}

/// Where the path loop's uniform numbers come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum Sampler {
    /// Owen-scrambled Sobol points (Burley 2020): stratified, lower noise.
    #[default]
    Sobol,
    /// Independent PCG32 numbers (lumis before samplers existed).
    Independent,
}

impl From<Sampler> for SamplerKind {
    fn from(s: Sampler) -> Self {
        match s {
            Sampler::Sobol => SamplerKind::Sobol,
            Sampler::Independent => SamplerKind::Independent,
        }
    }
}

#[derive(Clone, Debug, Args)]
#[command(group(ArgGroup::new("budget").args(["spp", "time", "ray_budget"]).multiple(false)))]
pub struct RenderArgs {
    /// Scene file: .gltf, .glb, .obj (with its .mtl) or a .toml manifest.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,

    /// Output image; the format follows the extension: .png (8-bit sRGB,
    /// exposure applied) or .exr (linear float RGB, with the passes it
    /// holds, for `lumis merge` and `--resume`) [default: render.png, or the
    /// --resume file].
    #[arg(short, long, value_name = "OUT", value_parser = parse_output)]
    pub output: Option<PathBuf>,

    /// Render only passes K, K+N, K+2N, ... of this render (0 <= K < N), to
    /// an .exr partial result for `lumis merge`. With --spp S the shards
    /// together render passes 0..S; --time and --ray-budget apply to each
    /// shard on its own.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,

    /// Continue the render in FILE.exr (same scene and settings): add the
    /// next passes until the budget is met (--spp is the total; --time and
    /// --ray-budget are for this run), then write it back to FILE.exr (or -o).
    #[arg(long, value_name = "FILE.exr", value_parser = parse_exr_path)]
    pub resume: Option<PathBuf>,

    /// Estimator [default: mis, or the manifest's integrator].
    #[arg(long, value_enum)]
    pub integrator: Option<Integrator>,

    /// How a point on an emitting triangle is sampled: `area` (the seed's
    /// method, uniform by area) or `solid-angle` (uniform over the spherical
    /// triangle, cosine-warped).
    #[arg(long, value_name = "MODE", default_value = "solid-angle")]
    pub light_sampling: LightSampling,

    /// How a light is selected: `power` (the seed's alias tables) or `bvh`
    /// (light BVH: power, distance and orientation).
    #[arg(long, value_name = "MODE", default_value = "bvh")]
    pub light_selection: LightSelection,
    /// Sampler: where each sample's uniform numbers come from.
    #[arg(long, value_enum, default_value_t = Sampler::Sobol)]
    pub sampler: Sampler,

    /// Samples per pixel [default: 64, or the manifest's spp].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1_000_000_000))]
    pub spp: Option<u32>,

    /// Time budget in seconds (render time, excluding loading).
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds)]
    pub time: Option<f64>,

    /// Rays (all kinds) per pixel on average.
    #[arg(long, value_name = "RAYS_PER_PIXEL", value_parser = parse_ray_budget)]
    pub ray_budget: Option<f64>,

    /// Image width in pixels [default: 512, or the manifest's width; from the
    /// height and the camera's aspect ratio when only --height is given].
    #[arg(long, value_name = "W", value_parser = clap::value_parser!(u32).range(1..=MAX_DIM as i64))]
    pub width: Option<u32>,

    /// Image height in pixels [default: width / the camera's aspect ratio
    /// (1 when the scene gives none), or the manifest's height].
    #[arg(long, value_name = "H", value_parser = clap::value_parser!(u32).range(1..=MAX_DIM as i64))]
    pub height: Option<u32>,

    /// Maximum path segments from the camera: 1 = emitters seen directly,
    /// 2 = + direct lighting, ... (Mitsuba 3's max_depth); `inf` = no limit.
    /// The default, 16, is deep enough for the glass paths of the Cornell
    /// scenes (in, through and out of a sphere, then on to the light) while
    /// Russian roulette keeps long paths cheap [default: 16, or the manifest's].
    #[arg(long, value_name = "D", value_parser = parse_depth)]
    pub max_depth: Option<u32>,

    /// Russian roulette starts at the vertex that ends path segment N
    /// (counted as --max-depth; Mitsuba 3's rr_depth, whose default is 5).
    /// It changes the noise and the time per sample, not the expected image.
    #[arg(long, value_name = "N", default_value_t = lumis_integrators::DEFAULT_RR_DEPTH,
          value_parser = clap::value_parser!(u32).range(1..=lumis_integrators::SAFETY_DEPTH_CAP as i64))]
    pub rr_depth: u32,

    /// Russian roulette's throughput threshold T in (0, 1]: a path survives
    /// a vertex with probability min(1, max(throughput)/T), so only paths
    /// whose throughput fell below T are at risk. 1 is the classic rule
    /// (pbrt-v4, Mitsuba 3: give `--rr-depth 5 --rr-threshold 1` to match
    /// Mitsuba's noise sample for sample).
    #[arg(long, value_name = "T", default_value_t = lumis_integrators::DEFAULT_RR_THRESHOLD,
          value_parser = parse_rr_threshold)]
    pub rr_threshold: f32,

    /// Seed of all random streams; the image is a pure function of the scene,
    /// the settings and the seed (not of --threads).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,

    /// Worker threads [default: all cores].
    #[arg(long, value_name = "T", value_parser = clap::value_parser!(u64).range(1..=4096))]
    pub threads: Option<u64>,

    /// Camera to use (glTF camera or node name); the first camera by default.
    #[arg(long, value_name = "NAME")]
    pub camera: Option<String>,

    /// Replace the scene's camera: eye position (with --look-at).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, requires = "look_at", allow_hyphen_values = true)]
    pub look_from: Option<Vec3>,

    /// Point the --look-from camera looks at.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, requires = "look_from", allow_hyphen_values = true)]
    pub look_at: Option<Vec3>,

    /// Up direction of the --look-from camera [default: 0,1,0].
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, requires = "look_from", allow_hyphen_values = true)]
    pub up: Option<Vec3>,

    /// Vertical field of view in degrees, in (0, 180); with --look-from
    /// [default: 40], otherwise it replaces the scene camera's.
    #[arg(long, value_name = "DEG", value_parser = parse_fov)]
    pub fov: Option<f32>,

    /// Exposure in stops for PNG output: pixels are scaled by 2^EV (EXR is
    /// written unscaled).
    #[arg(long, value_name = "EV", default_value_t = 0.0, value_parser = parse_exposure, allow_hyphen_values = true)]
    pub exposure: f32,

    /// Write render statistics as one JSON object to FILE.
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,

    /// Environment light: constant radiance R,G,B or an equirectangular
    /// .exr/.hdr map of linear radiance (Blender's mapping; replaces a
    /// manifest's `[environment]`).
    #[arg(long, value_name = "R,G,B|FILE", value_parser = lumis_scene::EnvOptions::parse_source)]
    pub env: Option<lumis_scene::EnvSource>,

    /// Multiply the environment's radiance by S (default 1).
    #[arg(long, value_name = "S", value_parser = parse_env_strength)]
    pub env_strength: Option<f32>,

    /// Turn the environment by DEG degrees about +Y, counter-clockwise seen
    /// from above (default 0).
    #[arg(long, value_name = "DEG", value_parser = parse_env_rotate, allow_hyphen_values = true)]
    pub env_rotate: Option<f32>,

    /// No progress bar, summary or warnings (errors are still printed).
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Scene file: .gltf, .glb, .obj or .toml.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// Camera to report (glTF camera or node name).
    #[arg(long, value_name = "NAME")]
    pub camera: Option<String>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Merged image: .exr (with the union of the passes) or .png.
    #[arg(short, long, value_name = "OUT", value_parser = parse_output)]
    pub output: PathBuf,
    /// Partial renders (.exr written by `lumis render`), disjoint passes of
    /// one scene and settings.
    #[arg(value_name = "PART.exr", required = true, num_args = 1..)]
    pub parts: Vec<PathBuf>,
    /// Exposure in stops for PNG output.
    #[arg(long, value_name = "EV", default_value_t = 0.0, value_parser = parse_exposure, allow_hyphen_values = true)]
    pub exposure: f32,
    /// No summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--shard K/N`: pass indices K, K+N, K+2N, ...
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// K, in 0..N.
    pub index: u64,
    /// N ≥ 1.
    pub count: u64,
}

#[derive(Debug, Args)]
pub struct DiffArgs {
    /// Test image (.exr).
    #[arg(value_name = "A.exr")]
    pub a: PathBuf,
    /// Reference image (.exr).
    #[arg(value_name = "B.exr")]
    pub b: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_output(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match ImageFormat::from_path(&p) {
        Some(_) if p.file_name().is_some() => Ok(p),
        _ => Err(format!(
            "'{s}' is not a .png or .exr file name (the format follows the extension)"
        )),
    }
}

fn parse_exr_path(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match ImageFormat::from_path(&p) {
        Some(ImageFormat::Exr) => Ok(p),
        _ => Err(format!(
            "'{s}' is not an .exr file name (only EXR renders record their passes)"
        )),
    }
}

/// Largest N of `--shard K/N`.
pub const MAX_SHARDS: u64 = 1 << 20;

fn parse_shard(s: &str) -> Result<Shard, String> {
    let err = || format!("'{s}' is not a shard K/N (integers, 0 <= K < N <= {MAX_SHARDS})");
    let (k, n) = s.trim().split_once('/').ok_or_else(err)?;
    let k: u64 = k.trim().parse().map_err(|_| err())?;
    let n: u64 = n.trim().parse().map_err(|_| err())?;
    if n == 0 || n > MAX_SHARDS {
        return Err(format!(
            "'{s}': the shard count N must be in 1..={MAX_SHARDS}"
        ));
    }
    if k >= n {
        return Err(format!(
            "'{s}': the shard index K must be in 0..{n} (shards are numbered from 0)"
        ));
    }
    Ok(Shard { index: k, count: n })
}

fn parse_positive(s: &str, what: &str, max: f64) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if !(v.is_finite() && v > 0.0 && v <= max) {
        return Err(format!("{what} must be > 0 and at most {max:e}, got {s}"));
    }
    Ok(v)
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    // A year: beyond it Duration arithmetic is still fine, but it is a typo.
    parse_positive(s, "the time budget", 365.0 * 24.0 * 3600.0)
}

fn parse_ray_budget(s: &str) -> Result<f64, String> {
    parse_positive(s, "the ray budget", 1e12)
}

fn parse_rr_threshold(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(t) if t > 0.0 && t <= 1.0 => Ok(t),
        _ => Err(format!(
            "'{s}' is not a roulette threshold (a number in (0, 1])"
        )),
    }
}

fn parse_depth(s: &str) -> Result<u32, String> {
    let t = s.trim();
    if ["inf", "infinite", "unbounded", "-1"]
        .iter()
        .any(|k| t.eq_ignore_ascii_case(k))
    {
        return Ok(UNBOUNDED_DEPTH);
    }
    match t.parse::<u32>() {
        Ok(d) if (1..=65_536).contains(&d) => Ok(d),
        _ => Err(format!(
            "'{s}' is not a path depth (an integer in 1..=65536, or 'inf')"
        )),
    }
}

fn parse_fov(s: &str) -> Result<f32, String> {
    let v: f32 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if !(v.is_finite() && v > 0.0 && v < 180.0) {
        return Err(format!(
            "the field of view must be in (0, 180) degrees, got {s}"
        ));
    }
    Ok(v)
}

fn parse_env_strength(s: &str) -> Result<f32, String> {
    let v: f32 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(format!(
            "the environment strength must be finite and >= 0, got {s}"
        ));
    }
    Ok(v)
}

fn parse_env_rotate(s: &str) -> Result<f32, String> {
    let v: f32 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if !v.is_finite() {
        return Err(format!("the environment rotation must be finite, got {s}"));
    }
    Ok(v)
}

fn parse_exposure(s: &str) -> Result<f32, String> {
    let v: f32 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if !(v.is_finite() && v.abs() <= 64.0) {
        return Err(format!("the exposure must be in [-64, 64] stops, got {s}"));
    }
    Ok(v)
}

/// `X,Y,Z` (spaces allowed around the numbers), finite.
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let err = || format!("'{s}' is not a vector X,Y,Z of three finite numbers");
    if parts.len() != 3 {
        return Err(err());
    }
    let mut v = [0.0f32; 3];
    for (out, p) in v.iter_mut().zip(parts) {
        *out = p.parse().map_err(|_| err())?;
        if !out.is_finite() {
            return Err(err());
        }
    }
    Ok(Vec3::from_array(v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn clap_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn vec3_parsing() {
        assert_eq!(parse_vec3("1, -2,3.5"), Ok(Vec3::new(1.0, -2.0, 3.5)));
        assert!(parse_vec3("1,2").is_err());
        assert!(parse_vec3("1,2,nan").is_err());
        assert!(parse_vec3("1,2,x").is_err());
    }

    #[test]
    fn value_parsers() {
        assert!(parse_output("a/b.EXR").is_ok());
        assert!(parse_output("b.jpg").is_err());
        assert_eq!(parse_depth("inf"), Ok(UNBOUNDED_DEPTH));
        assert!(parse_depth("0").is_err());
        assert!(parse_seconds("0").is_err());
        assert!(parse_seconds("inf").is_err());
        assert!(parse_fov("180").is_err());
        assert!(parse_exposure("-2.5").is_ok());
        assert_eq!(parse_shard("2/3"), Ok(Shard { index: 2, count: 3 }));
        assert_eq!(parse_shard("0/1"), Ok(Shard { index: 0, count: 1 }));
        for bad in ["3/2", "2/2", "0/0", "1", "-1/2", "a/b", "1/2/3"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        assert!(parse_exr_path("a.exr").is_ok() && parse_exr_path("a.png").is_err());
    }
}
