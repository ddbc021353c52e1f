//! Project automation for lumis, run as `cargo xtask <command>`.
//!
//! - `cargo xtask scenes` regenerates the glTF scenes under `scenes/`.
//! - `cargo xtask reference [SCENE…]` renders converged references into `scenes/refs/`.
//! - `cargo xtask render [--quick] [--bless] [--update-docs]` runs the render
//!   regressions and writes the speed-versus-error report.

use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

mod baseline;
mod bench;
mod engine;
mod imageio;
mod plot;
mod reference;
mod regress;
mod report;
mod scenes;
mod stats;
mod variants;

#[derive(Parser)]
#[command(name = "xtask", about = "lumis project automation")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Regenerate the project's glTF scenes under `scenes/`.
    Scenes {
        /// Output directory (default: `scenes/` at the workspace root).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Render converged MIS references (mean + per-pixel variance) into
    /// `scenes/refs/`, with the BSDF estimator's variance beside them.
    Reference {
        /// Scenes to render (file stems in `scenes/`); all when none are given.
        scenes: Vec<String>,
        /// Image width (height from the camera's aspect ratio).
        #[arg(long, default_value_t = 128)]
        width: u32,
        /// Samples per pixel in all, split over the batches.
        #[arg(long, default_value_t = 4096)]
        spp: u32,
        /// Independent batches (seeds) for the variance estimate.
        #[arg(long, default_value_t = 16)]
        batches: usize,
        /// Keep the MIS references; render only the BSDF estimator's
        /// variance (the floor of its bias test) into them.
        #[arg(long)]
        bsdf_variance_only: bool,
    },
    /// Render regressions (every scene x integrator at equal ray budgets) and
    /// the speed-versus-error report in `target/xtask/report/`.
    Render {
        /// Reduced ladder for CI: 64x64, budgets 16 and 64 rays per pixel.
        #[arg(long)]
        quick: bool,
        /// Rewrite `scenes/baseline.json` with this run's errors.
        #[arg(long)]
        bless: bool,
        /// Copy the plots and strips into `docs/` for the README.
        #[arg(long)]
        update_docs: bool,
        /// Only these scenes (repeatable).
        #[arg(long = "scene")]
        scenes: Vec<String>,
        /// Only these integrators (repeatable: bsdf, nee, mis).
        #[arg(long = "integrator")]
        integrators: Vec<String>,
        /// Also render N extra seeds per budget and report relMSE's max/min
        /// spread (the evidence behind the baseline tolerance).
        #[arg(long, default_value_t = 0)]
        seed_spread: usize,
        /// First seed of the bias test's batches (batch k: seed + k). Other
        /// values than the default draw the test's null distribution, the
        /// evidence behind its calibration.
        #[arg(long, default_value_t = regress::BIAS_SEED)]
        bias_seed: u64,
        /// Multiply the bias test's test means by this factor: a deliberate
        /// bias, to measure the test's power (1: the real test).
        #[arg(long, default_value_t = 1.0, hide = true)]
        bias_power_scale: f32,
    },
    /// Speed and memory per generated scene and a generated 1 M-triangle
    /// scene: load time split, bytes/triangle, samples/s, Mrays/s by kind.
    Bench(BenchCli),
    /// One scene of `bench`, in its own process (prints one JSON row).
    #[command(hide = true)]
    BenchOne {
        scene: PathBuf,
        #[command(flatten)]
        opts: BenchCli,
    },
}

#[derive(clap::Args, Clone, Debug)]
struct BenchCli {
    /// Image width (height from the camera's aspect).
    #[arg(long, default_value_t = 256)]
    width: u32,
    #[arg(long, default_value_t = 64)]
    spp: u32,
    #[arg(long, default_value_t = 8)]
    depth: u32,
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Repetitions of each traversal measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Only these scenes (file stems, `big` for the 1 M-triangle scene; repeatable).
    #[arg(long = "scene")]
    scenes: Vec<String>,
    /// JSON output.
    #[arg(long, default_value = "target/xtask/bench.json")]
    out: PathBuf,
    /// Latitude bands of the big sphere: 2·(2r)·(r − 1) triangles (512: 1,046,528).
    #[arg(long, default_value_t = 512)]
    big_rings: u32,
    /// Another build's xtask binary (e.g. `target/release/xtask` of a git
    /// worktree at an older commit): every scene runs in both builds in
    /// turn, and a table of this build's figures over that one's follows.
    #[arg(long)]
    against: Option<PathBuf>,
    /// Rounds over all scenes (default 1; 4 with `--against`). With
    /// `--against`, the two builds alternate which goes first.
    #[arg(long)]
    rounds: Option<usize>,
}

impl BenchCli {
    fn args(self) -> bench::BenchArgs {
        bench::BenchArgs {
            width: self.width,
            spp: self.spp,
            depth: self.depth,
            threads: self.threads,
            reps: self.reps,
            scenes: self.scenes,
            out: self.out,
            big_rings: self.big_rings.max(2),
            rounds: self
                .rounds
                .unwrap_or(if self.against.is_some() { 4 } else { 1 })
                .max(1),
            against: self.against,
        }
    }
}

/// Writes `contents` to `path` whole or not at all: into a temporary file
/// beside it ([`imageio::temporary_beside`]), then renamed over it, so an
/// interrupted run never leaves half a reference, baseline or scene.
pub fn write_whole(path: &Path, contents: impl AsRef<[u8]>) -> anyhow::Result<()> {
    use anyhow::Context;
    let tmp = imageio::temporary_beside(path);
    std::fs::write(&tmp, contents).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
}

/// The workspace root: the parent of this crate's directory.
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Scenes { out } => {
            scenes::run(&out.unwrap_or_else(|| workspace_root().join("scenes")))
        }
        Command::Reference {
            scenes,
            width,
            spp,
            batches,
            bsdf_variance_only,
        } => reference::run(&reference::RefArgs {
            scenes,
            width,
            spp,
            batches,
            bsdf_variance_only,
            scenes_dir: engine::scenes_dir(),
            out_dir: engine::scenes_dir().join("refs"),
        }),
        Command::Bench(b) => bench::run(&b.args()),
        Command::BenchOne { scene, opts } => bench::run_one(&scene, &opts.args()),
        Command::Render {
            quick,
            bless,
            update_docs,
            scenes,
            integrators,
            seed_spread,
            bias_seed,
            bias_power_scale,
        } => {
            let passed = regress::run(&regress::RenderArgs {
                quick,
                bless,
                update_docs,
                scenes,
                integrators,
                seed_spread,
                bias_seed,
                bias_power_scale,
            })?;
            if !passed {
                std::process::exit(1);
            }
            Ok(())
        }
    }
}
