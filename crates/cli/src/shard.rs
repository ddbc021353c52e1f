//! Provenance of a render for `--shard`, `--resume` and `lumis merge`: what
//! must agree for passes rendered by different processes to be averaged.
//!
//! The settings text is derived from the structures, never from a hand-kept
//! list, so that options added later are covered by default:
//! - `RenderSettings` (`{:#?}`) with `threads` set to 0 (the image does not
//!   depend on it);
//! - the camera actually used, after `--camera`/`--look-from`/`--fov` (`{:#?}`);
//! - every `lumis render` argument (`{:#?}` of `RenderArgs`) except those that
//!   cannot change the image (budget, shard, resume, output, threads,
//!   exposure, statistics, quiet) and those already resolved into the two
//!   above (so `--width 512` and the default 512 agree). A new option (an
//!   environment map, a light-sampling strategy, ...) is therefore part of
//!   the settings unless it is added to [`normalised_args`]. A quoted string
//!   in that text that names an existing file (an environment map, say) is
//!   replaced by the SHA-256 of the file's contents, so that it is the data,
//!   not the path, that must agree.

use std::path::{Path, PathBuf};

use anyhow::Result;
use lumis_cli::partial::{Provenance, hash_file, hash_scene_files, scene_files};
use lumis_integrators::RenderSettings;
use lumis_scene::Camera;

use crate::args::RenderArgs;

/// `a` with the arguments that do not change the image (or that are
/// resolved into `RenderSettings` and the camera) reset.
pub fn normalised_args(a: &RenderArgs) -> RenderArgs {
    let mut n = a.clone();
    // Not part of the image.
    n.scene = PathBuf::new(); // its contents are hashed instead
    n.output = None;
    n.shard = None;
    n.resume = None;
    n.spp = None;
    n.time = None;
    n.ray_budget = None;
    n.threads = None;
    n.exposure = 0.0;
    n.stats_json = None;
    n.quiet = false;
    // Resolved into RenderSettings and the camera, hashed there.
    n.integrator = None;
    n.width = None;
    n.height = None;
    n.max_depth = None;
    n.rr_depth = 0;
    n.rr_threshold = 0.0;
    n.seed = 0;
    n.camera = None;
    n.look_from = None;
    n.look_at = None;
    n.up = None;
    n.fov = None;
    n
}

/// The settings text of a render (see the module documentation).
pub fn setup_text(a: &RenderArgs, settings: &RenderSettings, camera: &Camera) -> Result<String> {
    let mut s = *settings;
    s.threads = 0;
    let args = format!("{:#?}", normalised_args(a));
    Ok(format!(
        "{s:#?}\n{camera:#?}\n{}\n",
        replace_file_strings(&args)?
    ))
}

/// Replaces each `"quoted"` string of a `Debug` text that names an existing
/// file by `file:<sha256 of its contents>`.
fn replace_file_strings(text: &str) -> Result<String> {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find('"') {
        out.push_str(&rest[..start]);
        let after = &rest[start + 1..];
        // The closing quote: the first one not escaped by a backslash.
        let mut end = None;
        let mut escaped = false;
        for (i, c) in after.char_indices() {
            match c {
                '\\' if !escaped => escaped = true,
                '"' if !escaped => {
                    end = Some(i);
                    break;
                }
                _ => escaped = false,
            }
        }
        let Some(end) = end else {
            out.push_str(&rest[start..]);
            return Ok(out);
        };
        let quoted = &after[..end];
        let path = Path::new(quoted);
        if !quoted.is_empty() && !quoted.contains('\\') && path.is_file() {
            out.push_str(&format!("file:{}", hash_file(path)?));
        } else {
            out.push('"');
            out.push_str(quoted);
            out.push('"');
        }
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// The provenance of a render of `a.scene` with these settings and camera.
pub fn provenance(
    a: &RenderArgs,
    settings: &RenderSettings,
    camera: &Camera,
) -> Result<Provenance> {
    let files = scene_files(&a.scene)?;
    let scene = hash_scene_files(&files)?;
    Ok(Provenance::new(scene, setup_text(a, settings, camera)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_strings_become_content_hashes() {
        let dir = std::env::temp_dir().join(format!("lumis-shard-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("env.hdr");
        std::fs::write(&f, b"abc").unwrap();
        let text = format!(
            "X {{ env: Some({:?}), name: \"no such\", e: \"a\\\"b\" }}",
            f
        );
        let r = replace_file_strings(&text).unwrap();
        assert!(
            r.contains("file:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"),
            "{r}"
        );
        assert!(r.contains("\"no such\"") && r.contains("\"a\\\"b\""), "{r}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
