//! glTF `KHR_lights_punctual` → [`PunctualLight`]s (SCENES.md, "Punctual lights").
//!
//! A light is placed by the world transform of the node that carries it:
//! its position is the node's origin, spot and directional lights shine along
//! the node's local −Z. Radiometric intensity = colour × intensity / 683
//! (candela → W·sr⁻¹, lux → W·m⁻²; the luminous efficacy Blender's glTF
//! exporter and importer assume). `range` is ignored with a warning: light
//! falls off as 1/d².

use std::path::Path;

use glam::{Mat4, Vec3};

use crate::punctual_light::{DirectionalLight, PointLight, PunctualLight, SpotLight};

/// Luminous efficacy used to turn photometric glTF units into radiometric ones (lm/W).
pub const LUMENS_PER_WATT: f32 = 683.0;

/// The light a node carries, placed by the node's world matrix `world`.
/// Invalid values (non-finite or negative colour or intensity, cone angles
/// out of the specification's range) are fixed with a warning naming the
/// file and the light; a light that cannot be placed (a degenerate matrix)
/// is dropped with a warning.
pub(crate) fn light_of_node(
    light: &gltf::khr_lights_punctual::Light,
    world: &Mat4,
    file: &Path,
    warnings: &mut Vec<String>,
) -> Option<PunctualLight> {
    let name = light
        .name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("light {}", light.index()));
    let mut warn =
        |msg: String| warnings.push(format!("{}: light '{name}': {msg}", file.display()));
    let c = light.color();
    let colour = Vec3::new(
        clean(c[0]).min(1e6),
        clean(c[1]).min(1e6),
        clean(c[2]).min(1e6),
    );
    if colour.to_array() != c {
        warn(format!(
            "colour {c:?} is not a valid colour; using {:?}",
            colour.to_array()
        ));
    }
    let raw = light.intensity();
    let intensity = clean(raw).min(1e30);
    if intensity != raw {
        warn(format!(
            "intensity {raw} is not a valid intensity; using {intensity}"
        ));
    }
    if light.range().is_some() {
        warn("range is ignored: light falls off as 1/d²".to_string());
    }
    let value = colour * (intensity / LUMENS_PER_WATT);
    let position = world.transform_point3(Vec3::ZERO);
    let direction = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
    let needs_direction = !matches!(light.kind(), gltf::khr_lights_punctual::Kind::Point);
    if !position.is_finite() || (needs_direction && direction == Vec3::ZERO) {
        warn("its node's transform is degenerate; the light is dropped".to_string());
        return None;
    }
    Some(match light.kind() {
        gltf::khr_lights_punctual::Kind::Point => PunctualLight::Point(PointLight {
            position,
            intensity: value,
        }),
        gltf::khr_lights_punctual::Kind::Directional => {
            PunctualLight::Directional(DirectionalLight {
                direction,
                irradiance: value,
            })
        }
        gltf::khr_lights_punctual::Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => {
            // Specification: 0 ≤ inner < outer ≤ π/2.
            let half_pi = std::f32::consts::FRAC_PI_2;
            let mut outer = outer_cone_angle;
            let mut inner = inner_cone_angle;
            if !(outer.is_finite() && outer > 0.0 && outer <= half_pi) {
                let fixed = if outer.is_finite() {
                    outer.clamp(0.0, half_pi)
                } else {
                    std::f32::consts::FRAC_PI_4
                };
                warn(format!(
                    "outerConeAngle {outer} is outside (0, π/2]; using {fixed}"
                ));
                outer = fixed;
            }
            if !(inner.is_finite() && (0.0..=outer).contains(&inner)) {
                let fixed = if inner.is_finite() {
                    inner.clamp(0.0, outer)
                } else {
                    0.0
                };
                warn(format!(
                    "innerConeAngle {inner} is outside [0, outerConeAngle]; using {fixed}"
                ));
                inner = fixed;
            }
            PunctualLight::Spot(SpotLight {
                position,
                direction,
                intensity: value,
                cos_inner: inner.cos(),
                cos_outer: outer.cos(),
            })
        }
    })
}

#[inline]
fn clean(x: f32) -> f32 {
    if x.is_finite() && x > 0.0 { x } else { 0.0 }
}
