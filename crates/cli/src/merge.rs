//! `lumis merge -o OUT PART.exr…`: the pass-weighted mean of partial renders
//! of one scene and settings, holding disjoint passes.

use anyhow::{Result, bail};
use lumis_cli::ImageFormat;
use lumis_cli::partial::{Partial, read_partial_exr, weighted_mean, write_partial_exr};

use crate::Outcome;
use crate::args::MergeArgs;
use crate::render::check_writable_target;

/// Checks `parts` (named by `names`) against the first and merges them: same
/// provenance and size, disjoint passes. Errors name the first part that
/// differs.
pub fn merge_parts(parts: &[Partial], names: &[String]) -> Result<Partial> {
    let first = &parts[0];
    let mut passes = first.passes.clone();
    for (k, p) in parts.iter().enumerate().skip(1) {
        if let Some(why) = first.provenance.mismatch(&p.provenance) {
            bail!("{}: does not match {}: {why}", names[k], names[0]);
        }
        if (p.image.width, p.image.height) != (first.image.width, first.image.height) {
            bail!(
                "{}: image is {}x{}, but {} is {}x{}",
                names[k],
                p.image.width,
                p.image.height,
                names[0],
                first.image.width,
                first.image.height
            );
        }
        passes = passes.union(&p.passes).map_err(|i| {
            let other = (0..k)
                .find(|&j| parts[j].passes.contains(i))
                .map_or_else(|| names[0].clone(), |j| names[j].clone());
            anyhow::anyhow!(
                "{}: pass {i} is also in {other} (parts must hold disjoint passes)",
                names[k]
            )
        })?;
    }
    let weighted: Vec<_> = parts.iter().map(|p| (&p.image, p.passes.len())).collect();
    Ok(Partial {
        image: weighted_mean(&weighted),
        passes,
        provenance: first.provenance.clone(),
    })
}

pub fn run(a: &MergeArgs) -> Result<Outcome> {
    check_writable_target(&a.output, "image")?;
    let mut parts = Vec::with_capacity(a.parts.len());
    let names: Vec<String> = a.parts.iter().map(|p| p.display().to_string()).collect();
    for p in &a.parts {
        parts.push(read_partial_exr(p)?);
    }
    let merged = merge_parts(&parts, &names)?;
    match ImageFormat::from_path(&a.output) {
        Some(ImageFormat::Exr) => write_partial_exr(&a.output, &merged)?,
        _ => lumis_cli::write_image(&a.output, &merged.image, a.exposure)?,
    }
    if !a.quiet {
        eprintln!(
            "merged {} part{} ({} passes: {}) -> {}",
            parts.len(),
            if parts.len() == 1 { "" } else { "s" },
            merged.passes.len(),
            merged.passes,
            a.output.display()
        );
    }
    Ok(Outcome::Done)
}
