//! `cargo xtask reference [SCENE…]`: converged MIS references with a
//! per-pixel variance estimate, stored under `scenes/refs/`.
//!
//! Per scene four files: `<scene>.exr` (the mean of all batches, linear
//! RGB f32, ZIP), `<scene>.var.exr` (the unbiased sample variance of one
//! *batch mean* across the K batches, so the variance of the stored mean is
//! `var / K`), `<scene>.bsdf.var.exr` (the same variance for the BSDF
//! estimator, whose mean is not kept: see [`EstimatorVariance`]) and
//! `<scene>.json` (settings, commit, time, spp).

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
    /// The BSDF estimator's own variance, for the floor of its bias test.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bsdf_variance: Option<EstimatorVariance>,
}

/// The per-pixel variance of one batch mean of another estimator than the
/// reference's, at the reference's size and depth, from independent batches
/// (independent random numbers, as the reference).
///
/// Why: the bias test floors the test render's variance by the reference's
/// per-sample variance (`regress.rs`), which is MIS's. BSDF sampling of
/// small bright lights is far noisier and heavy-tailed: at a test's few
/// thousand samples per block most batches miss the rare light hits, agree
/// with each other and sit below the mean, and the Welch test rejects an
/// unbiased render. On Veach's scene with the MIS floor, 10 bias seeds
/// gave 2–8 rejecting blocks of 64 (mean 5.0, expected 0.64 at α = 0.01),
/// and 6 of the 10 failed. The BSDF estimator's own per-sample variance,
/// from 4096 samples per pixel, is the floor that matches it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EstimatorVariance {
    pub integrator: String,
    pub file: String,
    pub batches: usize,
    pub spp_per_batch: u32,
    pub seed_base: u64,
    pub commit: String,
    pub dirty: bool,
    pub seconds: f64,
}

/// Seeds of the BSDF variance batches: `REF_SEED_BASE + BSDF_SEED_OFFSET + k`.
pub const BSDF_SEED_OFFSET: u64 = 500_000;

/// A loaded reference.
pub struct Reference {
    pub meta: RefMeta,
    pub mean: Img,
    /// Variance of one batch mean; the stored mean's variance is this / K.
    pub batch_var: Img,
    /// Variance of one BSDF batch mean ([`RefMeta::bsdf_variance`]).
    pub bsdf_batch_var: Option<Img>,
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
        let bsdf_batch_var = match &meta.bsdf_variance {
            Some(v) => Some(imageio::read_exr(&dir.join(&v.file))?),
            None => None,
        };
        let size = (mean.width, mean.height);
        anyhow::ensure!(
            size == (meta.width as usize, meta.height as usize)
                && (batch_var.width, batch_var.height) == size
                && bsdf_batch_var
                    .as_ref()
                    .is_none_or(|v| (v.width, v.height) == size),
            "reference {scene}: image sizes disagree with {}",
            json.display()
        );
        Ok(Some(Reference {
            meta,
            mean,
            batch_var,
            bsdf_batch_var,
        }))
    }

    /// The per-sample variance of `kind`'s estimator at `width × height`
    /// (box-downsampled; per pixel of that size, i.e. of one sample's pixel
    /// mean there), where the reference knows it: MIS (the reference's own)
    /// and BSDF ([`RefMeta::bsdf_variance`]). `None` for other estimators.
    pub fn per_sample_variance(
        &self,
        kind: IntegratorKind,
        width: usize,
        height: usize,
    ) -> Result<Option<Img>> {
        let (batch_var, spp_per_batch) = match kind {
            IntegratorKind::Mis => (&self.batch_var, self.meta.spp_per_batch),
            IntegratorKind::Bsdf => match (&self.bsdf_batch_var, &self.meta.bsdf_variance) {
                (Some(v), Some(m)) => (v, m.spp_per_batch),
                _ => return Ok(None),
            },
            _ => return Ok(None),
        };
        // A batch mean of n samples per reference pixel averages
        // n·(ref pixels per pixel here) samples of a pixel here.
        let per_pixel = (self.meta.width as f64 / width.max(1) as f64).powi(2);
        let samples = (spp_per_batch as f64 * per_pixel) as f32;
        let mut var = batch_var.fit_to(width, height, true)?;
        for p in &mut var.pixels {
            *p *= samples;
        }
        Ok(Some(var))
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
    /// Keep the MIS reference and (re)render only the BSDF variance.
    pub bsdf_variance_only: bool,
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
        let json = args.out_dir.join(format!("{name}.json"));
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
        let mut meta = if args.bsdf_variance_only {
            let r = Reference::load(&args.out_dir, &name)?.with_context(|| {
                format!(
                    "{}: no reference to add the BSDF variance to",
                    json.display()
                )
            })?;
            r.meta
        } else {
            let meta = render_mis(&scene, &name, job, batches, per_batch, args, &commit, dirty)?;
            // The MIS reference is the long part: keep it described on disk
            // before the BSDF batches start, in case they are interrupted.
            crate::write_whole(&json, serde_json::to_string_pretty(&meta)? + "\n")?;
            meta
        };
        // The BSDF estimator's variance at the reference's size and depth.
        let bjob = Job {
            kind: IntegratorKind::Bsdf,
            width: meta.width,
            height: meta.height,
            max_depth: meta.max_depth,
            seed: REF_SEED_BASE + BSDF_SEED_OFFSET,
            ..job
        };
        eprintln!(
            "BSDF variance {name}: {}x{}, {batches} batches x {per_batch} spp",
            bjob.width, bjob.height
        );
        let t0 = Instant::now();
        let b = engine::render_batches(&scene, bjob, Budget::Spp(per_batch), batches, |_| {})?;
        let file = format!("{name}.bsdf.var.exr");
        imageio::write_exr(&args.out_dir.join(&file), &b.stats.batch_variance())?;
        meta.bsdf_variance = Some(EstimatorVariance {
            integrator: "bsdf".into(),
            file,
            batches,
            spp_per_batch: per_batch,
            seed_base: bjob.seed,
            commit: commit.clone(),
            dirty,
            seconds: t0.elapsed().as_secs_f64(),
        });
        crate::write_whole(&json, serde_json::to_string_pretty(&meta)? + "\n")?;
        eprintln!(
            "  wrote {} ({:.0} s)",
            json.display(),
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// Renders and writes the MIS reference of one scene; returns its metadata.
#[allow(clippy::too_many_arguments)]
fn render_mis(
    scene: &lumis_scene::Scene,
    name: &str,
    job: Job,
    batches: usize,
    per_batch: u32,
    args: &RefArgs,
    commit: &str,
    dirty: bool,
) -> Result<RefMeta> {
    eprintln!(
        "reference {name}: {}x{}, MIS, max depth {}, {batches} batches x {per_batch} spp",
        job.width, job.height, job.max_depth
    );
    let t0 = Instant::now();
    let b = engine::render_batches(scene, job, Budget::Spp(per_batch), batches, |k| {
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
    eprintln!("  MIS: {seconds:.0} s, {} spp", b.spp);
    Ok(RefMeta {
        scene: name.to_string(),
        integrator: "mis".into(),
        width: job.width,
        height: job.height,
        max_depth: job.max_depth,
        spp: b.spp,
        batches,
        spp_per_batch: per_batch,
        seed_base: REF_SEED_BASE,
        commit: commit.to_string(),
        dirty,
        seconds,
        rays: b.rays,
        mrays_per_second: b.rays as f64 / b.elapsed.as_secs_f64().max(1e-9) / 1e6,
        variance_file: var_file,
        variance_meaning: format!(
            "per-pixel unbiased sample variance of one batch mean ({per_batch} spp) over {batches} \
             independent seeds; variance of the stored mean = var / {batches}"
        ),
        bsdf_variance: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn meta(bsdf: Option<EstimatorVariance>) -> RefMeta {
        RefMeta {
            scene: "s".into(),
            integrator: "mis".into(),
            width: 4,
            height: 4,
            max_depth: 8,
            spp: 64,
            batches: 16,
            spp_per_batch: 4,
            seed_base: REF_SEED_BASE,
            commit: "c".into(),
            dirty: false,
            seconds: 0.0,
            rays: 0,
            mrays_per_second: 0.0,
            variance_file: "s.var.exr".into(),
            variance_meaning: String::new(),
            bsdf_variance: bsdf,
        }
    }

    /// A batch mean of n samples with per-sample variance σ² has variance
    /// σ²/n; at half the size a pixel averages 4 reference pixels, so its
    /// batch mean has σ²/(4n) and one sample of it σ² (to the stratification
    /// over the 4 sub-pixels, which it ignores).
    #[test]
    fn per_sample_variance_undoes_the_batch_and_the_downsampling() {
        let sigma2 = 3.0f32;
        let bsdf = EstimatorVariance {
            integrator: "bsdf".into(),
            file: "s.bsdf.var.exr".into(),
            batches: 16,
            spp_per_batch: 8,
            seed_base: REF_SEED_BASE + BSDF_SEED_OFFSET,
            commit: "c".into(),
            dirty: false,
            seconds: 0.0,
        };
        let r = Reference {
            meta: meta(Some(bsdf)),
            mean: Img::new(4, 4),
            batch_var: Img::from_fn(4, 4, |_, _| Vec3::splat(sigma2 / 4.0)),
            bsdf_batch_var: Some(Img::from_fn(4, 4, |_, _| Vec3::splat(2.0 * sigma2 / 8.0))),
        };
        for (kind, want) in [
            (IntegratorKind::Mis, sigma2),
            (IntegratorKind::Bsdf, 2.0 * sigma2),
        ] {
            for size in [4, 2, 1] {
                let v = r.per_sample_variance(kind, size, size).unwrap().unwrap();
                for p in &v.pixels {
                    assert!((p.x - want).abs() < 1e-5 * want, "{kind:?} at {size}: {p}");
                }
            }
        }
        assert!(
            r.per_sample_variance(IntegratorKind::Nee, 2, 2)
                .unwrap()
                .is_none()
        );
        let old = Reference {
            meta: meta(None),
            bsdf_batch_var: None,
            ..r
        };
        assert!(
            old.per_sample_variance(IntegratorKind::Bsdf, 2, 2)
                .unwrap()
                .is_none()
        );
        // References written before the BSDF variance still parse.
        let json = serde_json::to_string(&meta(None)).unwrap();
        assert!(!json.contains("bsdf_variance"));
        let back: RefMeta = serde_json::from_str(&json).unwrap();
        assert_eq!(back, meta(None));
    }
}
