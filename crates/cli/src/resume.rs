//! Which passes `lumis render` renders (`--shard K/N`, `--resume FILE.exr`)
//! and how it writes them: an EXR output is always a partial render
//! (`lumis_cli::partial`), so any EXR lumis writes can be merged or resumed.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use lumis_cli::ImageFormat;
use lumis_cli::partial::{
    Partial, PassSet, Provenance, read_partial_exr, weighted_mean, write_partial_exr,
};
use lumis_integrators::{Budget, RenderResult, RenderSettings};
use lumis_scene::Scene;

use crate::UsageError;
use crate::args::RenderArgs;

/// The output file: `-o`, else the `--resume` file, else `render.png`.
/// `--shard` and `--resume` need an EXR output (a PNG cannot record passes).
pub fn output_of(a: &RenderArgs) -> Result<PathBuf> {
    let out = a
        .output
        .clone()
        .or_else(|| a.resume.clone())
        .unwrap_or_else(|| PathBuf::from("render.png"));
    if (a.shard.is_some() || a.resume.is_some())
        && ImageFormat::from_path(&out) != Some(ImageFormat::Exr)
    {
        let flag = if a.shard.is_some() {
            "--shard"
        } else {
            "--resume"
        };
        return Err(UsageError(format!(
            "{flag} writes a partial render, which only an .exr output can hold (-o {} is not .exr)",
            out.display()
        ))
        .into());
    }
    Ok(out)
}

/// The passes to render and what to write afterwards.
pub struct Plan {
    /// The budget for `render_passes` (an `--spp` total becomes the number
    /// of passes still missing).
    pub budget: Budget,
    /// First pass and stride of the sequence (`--shard K/N`: K, N; else 0, 1).
    start: u64,
    stride: u64,
    /// With `--spp S`: the sequence stops before S.
    end: Option<u64>,
    /// Passes already in the `--resume` file (skipped).
    held: PassSet,
    previous: Option<Partial>,
    /// For EXR outputs.
    provenance: Option<Provenance>,
}

/// Plans the render; `Ok(None)` when a `--resume` file already holds the
/// whole budget (it is then written to `-o` if that is another file).
pub fn plan(
    a: &RenderArgs,
    scene: &Scene,
    settings: &RenderSettings,
    budget: Budget,
    output: &Path,
) -> Result<Option<Plan>> {
    let exr = ImageFormat::from_path(output) == Some(ImageFormat::Exr);
    let provenance = if exr || a.resume.is_some() {
        Some(crate::shard::provenance(a, settings, &scene.camera)?)
    } else {
        None
    };
    let previous = match &a.resume {
        Some(f) => {
            let p = read_partial_exr(f)?;
            let this = provenance.as_ref().expect("computed for --resume");
            if let Some(why) = this.mismatch(&p.provenance) {
                bail!("{}: does not match this render: {why}", f.display());
            }
            if (p.image.width, p.image.height) != (settings.width, settings.height) {
                bail!(
                    "{}: image is {}x{}, this render {}x{}",
                    f.display(),
                    p.image.width,
                    p.image.height,
                    settings.width,
                    settings.height
                );
            }
            Some(p)
        }
        None => None,
    };
    let (start, stride) = a.shard.map_or((0, 1), |s| (s.index, s.count));
    let held = previous
        .as_ref()
        .map(|p| p.passes.clone())
        .unwrap_or_default();
    let mut plan = Plan {
        budget,
        start,
        stride,
        end: None,
        held,
        previous,
        provenance,
    };
    if let Budget::Spp(total) = budget {
        // Passes of the sequence below S, less those held (counted, not
        // listed: --spp may be huge and the render cut short by Ctrl-C).
        let end = u64::from(total);
        let in_seq = |lo: u64, hi: u64| -> u64 {
            let lo = lo.max(start);
            if hi <= lo {
                0
            } else {
                (hi - start).div_ceil(stride) - (lo - start).div_ceil(stride)
            }
        };
        let held_in_seq: u64 = plan
            .held
            .ranges()
            .iter()
            .map(|r| in_seq(r.start, r.end.min(end)))
            .sum();
        let missing = in_seq(0, end) - held_in_seq;
        if missing == 0 {
            if let Some(prev) = &plan.previous {
                let f = a.resume.as_deref().unwrap_or(output);
                if !a.quiet {
                    eprintln!(
                        "{}: already holds the passes of --spp {total} ({} passes): nothing to render",
                        f.display(),
                        prev.passes.len()
                    );
                }
                if output != f {
                    write_partial_exr(output, prev)?;
                }
                return Ok(None);
            }
            let s = a
                .shard
                .expect("an empty list without --resume needs --shard");
            return Err(UsageError(format!(
                "--shard {}/{} of --spp {total} holds no pass (K must be less than the spp)",
                s.index, s.count
            ))
            .into());
        }
        plan.budget = Budget::Spp(u32::try_from(missing).unwrap_or(u32::MAX));
        plan.end = Some(end);
    }
    Ok(Some(plan))
}

impl Plan {
    /// The pass indices to render, in order.
    pub fn indices(&self) -> Box<dyn Iterator<Item = u64> + '_> {
        let end = self.end.unwrap_or(u64::MAX);
        Box::new(
            (self.start..end)
                .step_by(self.stride as usize)
                .filter(|i| !self.held.contains(*i)),
        )
    }

    /// Writes the image: PNG as it is; EXR as a partial render of the passes
    /// rendered (plus those of the `--resume` file), atomically.
    pub fn write(&self, output: &Path, result: &RenderResult, exposure: f32) -> Result<()> {
        if result.passes != result.spp {
            bail!(
                "internal error: a pass was cut short ({} started, {} complete)",
                result.passes,
                result.spp
            );
        }
        let Some(provenance) = &self.provenance else {
            return lumis_cli::write_image(output, &result.image, exposure);
        };
        let passes = PassSet::from_indices(self.indices().take(result.spp as usize))
            .map_err(|i| anyhow::anyhow!("internal error: pass {i} rendered twice"))?;
        let mut partial = Partial {
            image: result.image.clone(),
            passes,
            provenance: provenance.clone(),
        };
        if let Some(prev) = &self.previous {
            let union = prev
                .passes
                .union(&partial.passes)
                .map_err(|i| anyhow::anyhow!("internal error: pass {i} rendered again"))?;
            partial.image = weighted_mean(&[
                (&prev.image, prev.passes.len()),
                (&partial.image, partial.passes.len()),
            ]);
            partial.passes = union;
        }
        if ImageFormat::from_path(output) == Some(ImageFormat::Exr) {
            write_partial_exr(output, &partial)
        } else {
            lumis_cli::write_image(output, &partial.image, exposure)
        }
    }
}
