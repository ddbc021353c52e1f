//! `--env`, `--env-strength`, `--env-rotate` and the warnings about lights.

use std::path::Path;

use anyhow::{Result, anyhow};
use lumis_integrators::IntegratorKind;
use lumis_scene::{EnvOptions, Scene};

use crate::args::RenderArgs;

/// Set the environment from the command line: `--env` replaces a manifest's;
/// `--env-strength` / `--env-rotate` alone adjust the manifest's.
pub fn apply_env_args(scene: &mut Scene, a: &RenderArgs) -> Result<()> {
    if let Some(source) = &a.env {
        let opts = EnvOptions {
            source: source.clone(),
            strength: a.env_strength.unwrap_or(1.0),
            rotate_degrees: a.env_rotate.unwrap_or(0.0),
        };
        let mut warnings = Vec::new();
        let env = opts
            .build(&mut warnings)
            .map_err(|e| anyhow!(e).context("cannot load environment"))?;
        scene.warnings.extend(warnings);
        scene.set_environment(Some(env));
    } else if a.env_strength.is_some() || a.env_rotate.is_some() {
        match scene.environment.take() {
            Some(mut env) => {
                if let Some(s) = a.env_strength {
                    env = env.with_strength(s);
                }
                if let Some(r) = a.env_rotate {
                    env = env.with_rotation_degrees(r);
                }
                scene.set_environment(Some(env));
            }
            None => scene.warnings.push(
                "--env-strength/--env-rotate given without an environment (--env or a manifest's [environment]): ignored"
                    .to_string(),
            ),
        }
    }
    Ok(())
}

/// Warn when nothing lights the scene, and when BSDF sampling alone cannot
/// see its punctual lights.
pub fn light_warnings(scene: &Scene, path: &Path, integrator: IntegratorKind) {
    if scene.has_no_light() {
        eprintln!(
            "warning: {}: the scene has no light (no emitter, punctual light or environment): the image will be black",
            path.display()
        );
    }
    if integrator == IntegratorKind::Bsdf && scene.has_delta_lights() {
        eprintln!(
            "warning: {}: --integrator bsdf cannot see the scene's {} punctual light(s) (Dirac deltas: only light sampling reaches them)",
            path.display(),
            scene.punctual.len()
        );
    }
}
