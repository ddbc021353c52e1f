//! `cargo xtask reference [SCENE…]`: converged MIS references with a
//! per-pixel variance estimate, stored under `scenes/refs/`.
//!
//! Per scene three files: `<scene>.exr` (the mean of all batches, linear
//! RGB f32, ZIP), `<scene>.var.exr` (the unbiased sample variance of one
//! *batch mean* across the K batches, so the variance of the stored mean is
//! `var / K`) and `<scene>.json` (settings, commit, time, spp).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use lumis_integrators::{Budget, IntegratorKind};
use serde::{Deserialize, Serialize};

use crate::engine::{self, Job};
use crate::imageio::{self, Img};

/// Seeds of reference batch k: `REF_SEED_BASE + k`, far from the regression
/// renders' seeds so that no test render shares random numbers with its
/// reference.
pub const REF_SEED_BASE: u64 = 1_000_000;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RefMeta {
    pub scene: String,
    pub integrator: String,
    pub width: u32,
    pub height: u32,
    pub max_depth: u32,
    /// Samples per pixel in all.
    pub spp: u64,
    /// Independent batches (seeds) the variance is estimated from.
    pub batches: usize,
    pub spp_per_batch: u32,
    pub seed_base: u64,
    pub commit: String,
    /// Whether the work tree had uncommitted changes.
    pub dirty: bool,
    pub seconds: f64,
    pub rays: u64,
    pub mrays_per_second: f64,
    pub variance_file: String,
    pub variance_meaning: String,
}

/// A loaded reference.
pub struct Reference {
    pub meta: RefMeta,
    pub mean: Img,
    /// Variance of one batch mean; the stored mean's variance is this / K.
    pub batch_var: Img,
}

impl Reference {
    pub fn load(dir: &Path, scene: &str) -> Result<Option<Reference>> {
        let json = dir.join(format!("{scene}.json"));
        if !json.exists() {
            return Ok(None);
        }
        let meta: RefMeta = serde_json::from_str(
            &std::fs::read_to_string(&json)
                .with_context(|| format!("reading {}", json.display()))?,
        )
        .with_context(|| format!("parsing {}", json.display()))?;
        let mean = imageio::read_exr(&dir.join(format!("{scene}.exr")))?;
        let batch_var = imageio::read_exr(&dir.join(&meta.variance_file))?;
        anyhow::ensure!(
            (mean.width, mean.height) == (meta.width as usize, meta.height as usize)
                && (batch_var.width, batch_var.height) == (mean.width, mean.height),
            "reference {scene}: image sizes disagree with {}",
            json.display()
        );
        Ok(Some(Reference {
            meta,
            mean,
            batch_var,
        }))
    }

    /// Mean and variance of the mean at `width × height` (box-downsampled).
    pub fn at(&self, width: usize, height: usize) -> Result<(Img, Img)> {
        let mean = self.mean.fit_to(width, height, false)?;
        let mut var = self.batch_var.fit_to(width, height, true)?;
        let k = self.meta.batches.max(1) as f32;
        for p in &mut var.pixels {
            *p /= k;
        }
        Ok((mean, var))
    }
}

/// `git rev-parse HEAD` and whether the tree is dirty ("unknown" outside git).
pub fn git_commit(root: &Path) -> (String, bool) {
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = run(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty =
        run(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    (commit, dirty)
}

pub struct RefArgs {
    pub scenes: Vec<String>,
    pub width: u32,
    pub spp: u32,
    pub batches: usize,
    pub scenes_dir: PathBuf,
    pub out_dir: PathBuf,
}

pub fn run(args: &RefArgs) -> Result<()> {
    let root = crate::workspace_root();
    let (commit, dirty) = git_commit(&root);
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("creating {}", args.out_dir.display()))?;
    let batches = args.batches.max(2);
    let per_batch = args.spp.div_ceil(batches as u32).max(1);
    for (name, path) in engine::select_scenes(&args.scenes_dir, &args.scenes)? {
        let scene = engine::load_scene(&path)?;
        let job = Job {
            kind: IntegratorKind::Mis,
            width: args.width,
            height: engine::height_for(&scene, args.width),
            max_depth: engine::max_depth_for(&scene),
            seed: REF_SEED_BASE,
            // The committed references were rendered with independent
            // numbers: keep them reproducible bit for bit.
            variant: engine::Variant::INDEPENDENT,
        };
        eprintln!(
            "reference {name}: {}x{}, MIS, max depth {}, {batches} batches x {per_batch} spp",
            job.width, job.height, job.max_depth
        );
        let t0 = Instant::now();
        let b = engine::render_batches(&scene, job, Budget::Spp(per_batch), batches, |k| {
            let el = t0.elapsed().as_secs_f64();
            eprintln!(
                "  batch {k}/{batches}  {el:.0} s, ~{:.0} s left",
                el / k as f64 * (batches - k) as f64
            );
        })?;
        let seconds = t0.elapsed().as_secs_f64();
        let var_file = format!("{name}.var.exr");
        imageio::write_exr(&args.out_dir.join(format!("{name}.exr")), &b.stats.mean())?;
        imageio::write_exr(&args.out_dir.join(&var_file), &b.stats.batch_variance())?;
        let meta = RefMeta {
            scene: name.clone(),
            integrator: "mis".into(),
            width: job.width,
            height: job.height,
            max_depth: job.max_depth,
            spp: b.spp,
            batches,
            spp_per_batch: per_batch,
            seed_base: REF_SEED_BASE,
            commit: commit.clone(),
            dirty,
            seconds,
            rays: b.rays,
            mrays_per_second: b.rays as f64 / b.elapsed.as_secs_f64().max(1e-9) / 1e6,
            variance_file: var_file,
            variance_meaning: format!(
                "per-pixel unbiased sample variance of one batch mean ({per_batch} spp) over {batches} \
                 independent seeds; variance of the stored mean = var / {batches}"
            ),
        };
        let json = args.out_dir.join(format!("{name}.json"));
        std::fs::write(&json, serde_json::to_string_pretty(&meta)? + "\n")
            .with_context(|| format!("writing {}", json.display()))?;
        eprintln!(
            "  wrote {} ({seconds:.0} s, {} spp, {:.1} Mrays/s)",
            json.display(),
            b.spp,
            meta.mrays_per_second
        );
    }
    Ok(())
}
