//! `cargo xtask render`: render regressions and the speed-versus-error report.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use lumis_integrators::{Budget, IntegratorKind};

use crate::baseline::{self, Baseline, Entry, Failure};
use crate::engine::{self, Job};
use crate::imageio;
use crate::reference::{self, Reference};
use crate::report::{self, IntegratorRun, RunSummary, SceneRun};
use crate::stats::{self, BiasTest, Estimate};

/// Everything a mode fixes.
#[derive(Clone, Debug)]
pub struct Mode {
    pub name: &'static str,
    /// Width of the ladder renders (height from the reference's aspect).
    pub width: u32,
    /// The ray budgets (rays per pixel).
    pub budgets: Vec<f64>,
    /// Budget of the image strips.
    pub strip_budget: f64,
    /// Bias test: width, independent batches, budget of each batch.
    pub bias_width: u32,
    pub bias_batches: usize,
    pub bias_budget: f64,
    /// Side of the square pixel blocks the bias test compares (block means
    /// are closer to normal than single pixels: see `stats::bias_test`).
    pub bias_block: usize,
}

impl Mode {
    pub fn full() -> Mode {
        Mode {
            name: "full",
            width: 128,
            budgets: vec![16.0, 64.0, 256.0],
            strip_budget: 64.0,
            bias_width: 64,
            bias_batches: 16,
            bias_budget: 128.0,
            // 8×8 like quick: with 4×4 blocks the block means of BSDF
            // sampling on veach-mis (tiny lights seen in glossy plates) are
            // still far from normal at 16 batches, and the test rejects an
            // estimator that the integrators' own unbiasedness tests accept.
            bias_block: 8,
        }
    }
    pub fn quick() -> Mode {
        Mode {
            name: "quick",
            width: 64,
            budgets: vec![16.0, 64.0],
            strip_budget: 64.0,
            bias_width: 64,
            // 8 batches of 128 rays/px (8 of 64 before Sobol became the
            // default): BSDF sampling of veach-mis's tiny lights is
            // heavy-tailed, and at 64 rays/px its batches miss the rare paths
            // (7 of 64 blocks rejected, 5 allowed; 16 batches of 32 were worse).
            bias_batches: 8,
            bias_budget: 128.0,
            bias_block: 8,
        }
    }
}

/// Per-pixel level of the bias test.
pub const ALPHA_PIXEL: f64 = 0.01;
/// Family-wise level of the bias verdicts of one run.
pub const ALPHA_RUN: f64 = 0.01;

/// Seed of ladder rung i: `LADDER_SEED + i`; of bias batch k: `BIAS_SEED + k`.
pub const LADDER_SEED: u64 = 1;
pub const BIAS_SEED: u64 = 100;
/// Extra seeds of `--seed-spread`.
pub const SPREAD_SEED: u64 = 10_000;

pub struct RenderArgs {
    pub quick: bool,
    pub bless: bool,
    pub update_docs: bool,
    pub scenes: Vec<String>,
    pub integrators: Vec<String>,
    pub seed_spread: usize,
    /// First seed of the bias batches ([`BIAS_SEED`] by default).
    pub bias_seed: u64,
    /// Factor on the bias test's test means (1 but for power measurements).
    pub bias_power_scale: f32,
}

fn scale_to(width: u32, reference: &Reference) -> Result<(u32, u32)> {
    let (rw, rh) = (reference.meta.width, reference.meta.height);
    anyhow::ensure!(
        width > 0 && rw % width == 0,
        "reference width {rw} is not a multiple of {width}"
    );
    Ok((width, rh * width / rw))
}

pub fn run(args: &RenderArgs) -> Result<bool> {
    let t_start = Instant::now();
    let root = crate::workspace_root();
    let scenes_dir = engine::scenes_dir();
    let refs_dir = scenes_dir.join("refs");
    let baseline_path = scenes_dir.join("baseline.json");
    let out = root.join("target").join("xtask").join("report");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mode = if args.quick {
        Mode::quick()
    } else {
        Mode::full()
    };
    let kinds: Vec<IntegratorKind> = if args.integrators.is_empty() {
        engine::INTEGRATORS.to_vec()
    } else {
        args.integrators
            .iter()
            .map(|n| engine::parse_integrator(n))
            .collect::<Result<_>>()?
    };
    let (commit, dirty) = reference::git_commit(&root);
    let mut notes = Vec::new();

    // Scenes with a reference; the others are noted and skipped.
    let mut work = Vec::new();
    for (name, path) in engine::select_scenes(&scenes_dir, &args.scenes)? {
        match Reference::load(&refs_dir, &name)? {
            Some(r) => work.push((name, path, r)),
            None => notes.push(format!(
                "{name}: no reference in {} (run `cargo xtask reference {name}`)",
                refs_dir.display()
            )),
        }
    }
    anyhow::ensure!(
        !work.is_empty(),
        "no scene has a reference in {}",
        refs_dir.display()
    );
    let configs: Vec<(IntegratorKind, engine::Variant)> = kinds
        .iter()
        .flat_map(|&k| {
            engine::VARIANTS
                .into_iter()
                .filter(move |v| v.applies_to(k))
                .map(move |v| (k, v))
        })
        .collect();
    let tests = work.len() * configs.len();
    let cfg = BiasTest {
        alpha_pixel: ALPHA_PIXEL,
        alpha_render: stats::sidak_alpha(ALPHA_RUN, tests),
    };

    let mut failures: Vec<Failure> = Vec::new();
    let mut scene_runs = Vec::new();
    let mut fresh: Vec<Entry> = Vec::new();
    for (name, path, reference) in &work {
        let scene = engine::load_scene(path)?;
        let (w, h) = scale_to(mode.width, reference)?;
        let (ref_mean, ref_var) = reference.at(w as usize, h as usize)?;
        let ref_noise = stats::ReferenceNoise::new(&ref_mean, &ref_var);
        let (bw, bh) = scale_to(mode.bias_width, reference)?;
        let (bias_ref_mean, bias_ref_var) = reference.at(bw as usize, bh as usize)?;
        // Per-sample variances of a block mean (per sample of each of the
        // block's pixels), the floors of the bias tests (see below): MIS's,
        // and the BSDF estimator's own where the reference has it.
        let floor_of = |kind| -> Result<Option<imageio::Img>> {
            reference
                .per_sample_variance(kind, bw as usize, bh as usize)?
                .map(|v| v.downsample_variance(mode.bias_block))
                .transpose()
        };
        let mis_floor = floor_of(IntegratorKind::Mis)?
            .context("the reference has no MIS per-sample variance")?;
        let bsdf_floor = floor_of(IntegratorKind::Bsdf)?;
        let max_depth = reference.meta.max_depth;
        let mut runs = Vec::new();
        let mut strip_imgs = vec![ref_mean.clone()];
        for &(kind, variant) in &configs {
            let iname = engine::run_name(kind, variant);
            let iname = iname.as_str();
            let mut entries = Vec::new();
            let mut spread = Vec::new();
            for (i, &budget) in mode.budgets.iter().enumerate() {
                let job = Job {
                    kind,
                    width: w,
                    height: h,
                    max_depth,
                    seed: LADDER_SEED + i as u64,
                    variant,
                };
                let r = engine::render_one(&scene, job, Budget::RayBudget(budget))?;
                if r.image.has_non_finite() {
                    failures.push(Failure {
                        scene: name.clone(),
                        integrator: iname.into(),
                        budget: Some(budget),
                        what: "NaN or infinity in the image".into(),
                        by_how_much: format!(
                            "{} pixels",
                            r.image.pixels.iter().filter(|p| !p.is_finite()).count()
                        ),
                    });
                }
                let err = stats::errors(&r.image, &ref_mean, Some(&ref_noise));
                if budget == mode.strip_budget {
                    strip_imgs.push(r.image.clone());
                }
                let e = Entry {
                    scene: name.clone(),
                    integrator: iname.into(),
                    budget,
                    width: w,
                    height: h,
                    seed: job.seed,
                    rel_mse: err.rel_mse,
                    rel_mse_trimmed: err.rel_mse_trimmed,
                    rel_mse_trimmed_net: err.rel_mse_trimmed_net,
                    mse: err.mse,
                    mae: err.mae,
                    spp: r.spp,
                    rays: r.rays,
                    seconds: r.elapsed.as_secs_f64(),
                };
                eprintln!(
                    "{name:>20} {iname:>4} {budget:>6} rpp: relMSE {:.4e} (trimmed {:.4e})  {:>4} spp  {:.3} s  {:.2} Mrays/s",
                    e.rel_mse,
                    e.rel_mse_trimmed,
                    e.spp,
                    e.seconds,
                    report::mrays_per_s(&e)
                );
                if args.seed_spread > 0 {
                    let mut vals = vec![e.rel_mse_trimmed];
                    for s in 0..args.seed_spread {
                        let j = Job {
                            seed: SPREAD_SEED + (i * 1000 + s) as u64,
                            ..job
                        };
                        let rr = engine::render_one(&scene, j, Budget::RayBudget(budget))?;
                        vals.push(stats::errors(&rr.image, &ref_mean, None).rel_mse_trimmed);
                    }
                    let (lo, hi) = vals
                        .iter()
                        .fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
                    spread.push(hi / lo.max(1e-300));
                }
                entries.push(e);
            }
            if let Some(f) = baseline::slope_check(&entries.iter().collect::<Vec<_>>()) {
                failures.push(f);
            }
            // The bias test: independent batches give the test's variance.
            let bjob = Job {
                kind,
                width: bw,
                height: bh,
                max_depth,
                seed: args.bias_seed,
                variant,
            };
            let b = engine::render_batches(
                &scene,
                bjob,
                Budget::RayBudget(mode.bias_budget),
                mode.bias_batches,
                |_| {},
            )?;
            let bb = mode.bias_block;
            let (rm, rv) = (
                bias_ref_mean.downsample(bb)?,
                bias_ref_var.downsample_variance(bb)?,
            );
            let (mut tm, mut tv) = (
                b.stats.mean().downsample(bb)?,
                b.stats.variance_of_mean().downsample_variance(bb)?,
            );
            if args.bias_power_scale != 1.0 {
                for p in &mut tm.pixels {
                    *p *= args.bias_power_scale;
                }
            }
            // A floor under the test's variance, from the reference's.
            //
            // Rare, bright paths — caustics through glass found only by a BSDF
            // sample after a delta bounce, tiny lights found only by BSDF
            // sampling — make some estimators heavy-tailed: at a few hundred
            // samples most batches see none of those paths, so the batches
            // agree with each other, their variance is far too small and their
            // mean too low, and the Welch test rejects an unbiased render. The
            // reference has 16× more samples per batch and sees them: its
            // per-sample variance σ² ≈ var(ref mean) · N_ref, scaled to the
            // test's N_test samples, bounds the test's variance of the mean
            // from below. For the MIS test (the reference's own estimator) the
            // floor is exactly its expected variance; for BSDF and NEE it is
            // the MIS variance, which the rare paths dominate in all three
            // (the same paths, the same weights: see `crates/integrators`).
            // The floor only lowers the test's power, never raises its false
            // rejections; a bias the size of the reference's per-sample noise
            // over √N_test still rejects (unit test
            // `bias_test_accepts_unbiased_and_rejects_biased`).
            //
            // That last premise fails for BSDF sampling where it must find
            // small bright lights (Veach's scene): its variance is many times
            // MIS's there, and with the MIS floor the test rejected 6 of 10
            // bias seeds (`reference::EstimatorVariance`). So the BSDF test
            // takes its floor from the BSDF estimator's own per-sample
            // variance, where the reference has it.
            let per_sample = match (&bsdf_floor, kind) {
                (Some(bsdf), IntegratorKind::Bsdf) => bsdf,
                _ => &mis_floor,
            };
            let inv_test_samples = (1.0 / (b.spp as f64).max(1.0)) as f32;
            for (t, s) in tv.pixels.iter_mut().zip(&per_sample.pixels) {
                *t = t.max(*s * inv_test_samples);
            }
            let outcome = stats::bias_test(
                &Estimate {
                    mean: &rm,
                    var_mean: &rv,
                    dof: (reference.meta.batches - 1) as f64,
                },
                &Estimate {
                    mean: &tm,
                    var_mean: &tv,
                    dof: (mode.bias_batches - 1) as f64,
                },
                cfg,
            );
            eprintln!(
                "{name:>20} {iname:>4} bias test: {} of {} pixels reject (allowed {}), p = {:.2e}: {}",
                outcome.rejected,
                outcome.pixels,
                outcome.allowed,
                outcome.p_value,
                if outcome.passed { "pass" } else { "FAIL" }
            );
            if !outcome.passed {
                failures.push(Failure {
                    scene: name.clone(),
                    integrator: iname.into(),
                    budget: Some(mode.bias_budget * mode.bias_batches as f64),
                    what: "biased: per-pixel Welch tests reject too often".into(),
                    by_how_much: format!(
                        "{} of {} pixels reject, binomial bound {} (p = {:.1e})",
                        outcome.rejected, outcome.pixels, outcome.allowed, outcome.p_value
                    ),
                });
            }
            fresh.extend(entries.iter().cloned());
            runs.push(IntegratorRun {
                integrator: iname.into(),
                entries,
                bias: Some(outcome),
                bias_desc: format!(
                    "{bw}x{bh} in {bb}x{bb} blocks, {} batches x {} rays/px",
                    mode.bias_batches, mode.bias_budget
                ),
                spread,
            });
        }
        let strip = if strip_imgs.len() > 1 {
            let file = format!("strip-{name}.png");
            let scale = (256 / w.max(1)).max(1) as usize;
            imageio::write_png(
                &out.join(&file),
                &imageio::hstack(&strip_imgs, 2),
                0.0,
                scale,
            )?;
            Some((file, mode.strip_budget))
        } else {
            None
        };
        let m = &reference.meta;
        scene_runs.push(SceneRun {
            scene: name.clone(),
            width: w,
            height: h,
            reference: format!(
                "{}x{} MIS, {} spp in {} batches, {:.0} s, commit {}",
                m.width,
                m.height,
                m.spp,
                m.batches,
                m.seconds,
                &m.commit[..m.commit.len().min(10)]
            ),
            reference_rel_mse: ref_noise.rel_mse,
            runs,
            strip,
        });
    }

    // Against the committed baseline.
    match Baseline::load(&baseline_path)? {
        Some(b) => {
            let (f, n) = baseline::compare(&fresh, &b);
            if !args.bless {
                failures.extend(f);
            } else if !f.is_empty() {
                notes.push(format!(
                    "--bless: {} baseline regression(s) accepted",
                    f.len()
                ));
            }
            notes.extend(n);
        }
        None => notes.push(format!(
            "no baseline at {} (run with --bless)",
            baseline_path.display()
        )),
    }
    if args.bless {
        let old = Baseline::load(&baseline_path)?.unwrap_or_default();
        let c = if dirty {
            format!("{commit}+dirty")
        } else {
            commit.clone()
        };
        old.merged(&fresh, &c).save(&baseline_path)?;
        eprintln!(
            "blessed {} entries into {}",
            fresh.len(),
            baseline_path.display()
        );
    }

    let mut summary = RunSummary {
        mode: mode.name.into(),
        commit: if dirty {
            format!("{commit} (dirty)")
        } else {
            commit
        },
        scenes: scene_runs,
        failures,
        notes,
        seconds: 0.0,
        alpha_pixel: cfg.alpha_pixel,
        alpha_render: cfg.alpha_render,
        plots_have_text: true,
    };
    summary.plots_have_text = report::write_plots(&out, &summary)?;
    if !summary.plots_have_text {
        summary
            .notes
            .push("no TrueType font found (set LUMIS_FONT): plots are drawn without text".into());
    }
    summary.seconds = t_start.elapsed().as_secs_f64();
    report::write_markdown(&out, &summary)?;
    report::write_html(&out, &summary)?;
    if args.update_docs {
        update_docs(&out, &root.join("docs"), &summary)?;
    }

    for s in &summary.scenes {
        println!("\n## {}\n\n{}", s.scene, report::scene_table_md(s));
    }
    for n in &summary.notes {
        println!("note: {n}");
    }
    println!("\nreport: {}", out.join("index.html").display());
    println!("render {} mode: {:.0} s", mode.name, summary.seconds);
    if summary.failures.is_empty() {
        println!("all checks passed");
        Ok(true)
    } else {
        println!(
            "\n{} check(s) FAILED:\n\n{}",
            summary.failures.len(),
            report::failures_md(&summary.failures)
        );
        Ok(false)
    }
}

/// Copies the plots and strips into `docs/` for the README.
fn update_docs(report: &Path, docs: &Path, sum: &RunSummary) -> Result<()> {
    std::fs::create_dir_all(docs)?;
    for s in &sum.scenes {
        let mut files: Vec<PathBuf> = ["svg", "png"]
            .iter()
            .map(|e| PathBuf::from(format!("convergence-{}.{e}", s.scene)))
            .collect();
        if let Some((strip, _)) = &s.strip {
            files.push(PathBuf::from(strip));
        }
        for f in files {
            std::fs::copy(report.join(&f), docs.join(&f))
                .with_context(|| format!("copying {} to {}", f.display(), docs.display()))?;
        }
    }
    eprintln!("copied plots and strips into {}", docs.display());
    Ok(())
}
