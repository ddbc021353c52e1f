//! `lumis info`: what a scene contains, as text or one JSON object.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use anyhow::Result;
use lumis_materials::Bsdf;
use lumis_scene::Scene;
use serde::Serialize;

use crate::args::InfoArgs;
use crate::render::load_scene;
use crate::{Outcome, print_stdout};

#[derive(Debug, Serialize)]
struct CameraInfo {
    name: Option<String>,
    position: [f32; 3],
    forward: [f32; 3],
    up: [f32; 3],
    yfov_degrees: f32,
    aspect: Option<f32>,
}

#[derive(Debug, Serialize)]
struct ObjectInfo {
    name: String,
    triangles: usize,
    /// Radiant power Φ (W) when emissive.
    power: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Defaults {
    width: Option<u32>,
    height: Option<u32>,
    spp: Option<u32>,
    max_depth: Option<u32>,
    integrator: Option<String>,
}

#[derive(Debug, Serialize)]
struct LightInfo {
    /// "triangles", "point", "spot", "directional", "environment".
    kind: &'static str,
    /// Power used for light selection (W; SCENES.md).
    power: f64,
    /// Probability with which the light selector picks it.
    selection_probability: f32,
    /// Position (point, spot) or the direction light travels (spot axis, directional).
    position: Option<[f32; 3]>,
    direction: Option<[f32; 3]>,
    /// I (W/sr) for point and spot, E (W/m²) for directional, constant L for a
    /// constant environment.
    value: Option<[f32; 3]>,
}

/// `lumis info --json`. Field names are relied on by scripts: add, never rename.
#[derive(Debug, Serialize)]
struct Info {
    scene: String,
    objects: usize,
    triangles: usize,
    vertices: usize,
    emissive_objects: usize,
    emissive_triangles: usize,
    /// Σ Φ over emissive triangles, Φ = π·A·2·lum(Le) (W).
    total_power: f64,
    bounds_min: [f32; 3],
    bounds_max: [f32; 3],
    camera: CameraInfo,
    /// Material counts by model: diffuse, dielectric, conductor, mirror, plastic.
    materials: BTreeMap<&'static str, usize>,
    material_count: usize,
    emissive_materials: usize,
    textures: usize,
    defaults: Defaults,
    object_list: Vec<ObjectInfo>,
    /// Every light the selector can choose (all emissive triangles as one entry).
    lights: Vec<LightInfo>,
    /// Counts by kind: triangles (emissive), point, spot, directional, environment.
    light_counts: BTreeMap<&'static str, usize>,
    warnings: Vec<String>,
}

fn lights(scene: &Scene) -> (Vec<LightInfo>, BTreeMap<&'static str, usize>) {
    use lumis_scene::{LightEntry, PunctualLight};
    let mut out = Vec::new();
    let mut counts = BTreeMap::new();
    counts.insert("triangles", scene.lights.num_emissive_triangles());
    for k in ["point", "spot", "directional", "environment"] {
        counts.insert(k, 0);
    }
    for l in &scene.punctual {
        *counts.entry(l.kind_name()).or_insert(0) += 1;
    }
    if scene.environment.is_some() {
        counts.insert("environment", 1);
    }
    let prob = |e: LightEntry| {
        scene
            .light_selector
            .entries()
            .find(|x| x.0 == e)
            .map_or(0.0, |x| x.2)
    };
    if scene.lights.num_emissive_triangles() > 0 {
        out.push(LightInfo {
            kind: "triangles",
            power: scene.lights.total_power(),
            selection_probability: prob(LightEntry::Triangles),
            position: None,
            direction: None,
            value: None,
        });
    }
    let r = scene.bounding_radius();
    for (i, l) in scene.punctual.iter().enumerate() {
        let (position, direction, value) = match l {
            PunctualLight::Point(p) => (Some(p.position), None, p.intensity),
            PunctualLight::Spot(s) => (Some(s.position), Some(s.direction), s.intensity),
            PunctualLight::Directional(d) => (None, Some(d.direction), d.irradiance),
        };
        out.push(LightInfo {
            kind: l.kind_name(),
            power: l.power(r),
            selection_probability: prob(LightEntry::Punctual(i as u32)),
            position: position.map(|v| v.to_array()),
            direction: direction.map(|v| v.to_array()),
            value: Some(value.to_array()),
        });
    }
    if let Some(env) = &scene.environment {
        out.push(LightInfo {
            kind: "environment",
            power: env.power(r),
            selection_probability: prob(LightEntry::Environment),
            position: None,
            direction: None,
            value: env.constant_radiance().map(|v| v.to_array()),
        });
    }
    (out, counts)
}

/// Watts with six decimals, never "-0.000000": exactly "0" for zero power.
fn watts(p: f64) -> String {
    if p == 0.0 || p.is_nan() {
        "0".to_string()
    } else {
        format!("{:.6}", p + 0.0)
    }
}

fn model(b: &Bsdf) -> &'static str {
    match b {
        Bsdf::Diffuse { .. } => "diffuse",
        Bsdf::Dielectric { .. } => "dielectric",
        Bsdf::Conductor { .. } if b.is_delta() => "mirror",
        Bsdf::Conductor { .. } => "conductor",
        Bsdf::Plastic { .. } => "plastic",
        Bsdf::MetallicRoughness(_) => "metallic-roughness",
    }
}

fn gather(scene: &Scene) -> Info {
    let mesh = &scene.mesh;
    let (bmin, bmax) = scene.bounds();
    let mut materials = BTreeMap::new();
    for m in &scene.materials {
        *materials.entry(model(&m.bsdf)).or_insert(0) += 1;
    }
    let mut tris = vec![0usize; mesh.object_names.len()];
    for &o in &mesh.object {
        if let Some(t) = tris.get_mut(o as usize) {
            *t += 1;
        }
    }
    let mut power: Vec<Option<f64>> = vec![None; mesh.object_names.len()];
    for (o, p, _) in scene.lights.objects() {
        if let Some(slot) = power.get_mut(o as usize) {
            *slot = Some(p);
        }
    }
    let object_list = mesh
        .object_names
        .iter()
        .enumerate()
        .map(|(i, n)| ObjectInfo {
            name: n.clone(),
            triangles: tris[i],
            power: power[i],
        })
        .collect();
    let c = &scene.camera;
    let d = &scene.defaults;
    let (lights, light_counts) = lights(scene);
    Info {
        scene: scene.path.display().to_string(),
        objects: mesh.object_names.len(),
        triangles: mesh.len(),
        vertices: mesh.positions.len(),
        emissive_objects: scene.lights.num_objects(),
        emissive_triangles: scene.lights.num_emissive_triangles(),
        total_power: scene.lights.total_power(),
        bounds_min: bmin.to_array(),
        bounds_max: bmax.to_array(),
        camera: CameraInfo {
            name: c.name.clone(),
            position: c.position.to_array(),
            forward: c.forward.to_array(),
            up: c.up.to_array(),
            yfov_degrees: c.yfov.to_degrees(),
            aspect: c.aspect,
        },
        materials,
        material_count: scene.materials.len(),
        emissive_materials: scene
            .materials
            .iter()
            .filter(|m| m.emission.max_element() > 0.0)
            .count(),
        textures: scene.textures.len(),
        defaults: Defaults {
            width: d.width,
            height: d.height,
            spp: d.spp,
            max_depth: d.max_depth,
            integrator: d.integrator.clone(),
        },
        object_list,
        lights,
        light_counts,
        warnings: scene.warnings.clone(),
    }
}

fn v3(v: [f32; 3]) -> String {
    // `+ 0.0` turns −0 into +0, so "-0.0000" is never printed.
    format!("({:.4}, {:.4}, {:.4})", v[0] + 0.0, v[1] + 0.0, v[2] + 0.0)
}

fn text(i: &Info) -> String {
    // Writing to a String cannot fail.
    let mut s = String::new();
    let _ = writeln!(s, "scene               {}", i.scene);
    let _ = writeln!(s, "objects             {}", i.objects);
    let _ = writeln!(
        s,
        "triangles           {} ({} vertices)",
        i.triangles, i.vertices
    );
    let _ = writeln!(
        s,
        "emitters            {} objects, {} triangles, total power {} W",
        i.emissive_objects,
        i.emissive_triangles,
        watts(i.total_power)
    );
    for l in &i.lights {
        let mut extra = String::new();
        if let Some(p) = l.position {
            let _ = write!(extra, " at {}", v3(p));
        }
        if let Some(d) = l.direction {
            let _ = write!(extra, " towards {}", v3(d));
        }
        if let Some(v) = l.value {
            let _ = write!(extra, ", {}", v3(v));
        }
        let _ = writeln!(
            s,
            "  light             {}: power {} W, power share {:.4}{extra}",
            l.kind,
            watts(l.power),
            l.selection_probability
        );
    }
    let _ = writeln!(
        s,
        "bounds              {} .. {}",
        v3(i.bounds_min),
        v3(i.bounds_max)
    );
    let c = &i.camera;
    let _ = writeln!(
        s,
        "camera              {} at {} looking {}, up {}, yfov {:.2}°, aspect {}",
        c.name.as_deref().unwrap_or("(unnamed)"),
        v3(c.position),
        v3(c.forward),
        v3(c.up),
        c.yfov_degrees,
        c.aspect
            .map_or("from image size".to_string(), |a| format!("{a:.4}"))
    );
    let models: Vec<String> = i
        .materials
        .iter()
        .map(|(k, n)| format!("{n} {k}"))
        .collect();
    let _ = writeln!(
        s,
        "materials           {} ({}); {} emissive; {} textures",
        i.material_count,
        if models.is_empty() {
            "none".to_string()
        } else {
            models.join(", ")
        },
        i.emissive_materials,
        i.textures
    );
    let d = &i.defaults;
    if d.width.is_some()
        || d.height.is_some()
        || d.spp.is_some()
        || d.max_depth.is_some()
        || d.integrator.is_some()
    {
        let f = |o: Option<u32>| o.map_or("-".to_string(), |v| v.to_string());
        let _ = writeln!(
            s,
            "manifest defaults   width {} height {} spp {} max-depth {} integrator {}",
            f(d.width),
            f(d.height),
            f(d.spp),
            f(d.max_depth),
            d.integrator.as_deref().unwrap_or("-")
        );
    }
    const MAX_LISTED: usize = 32;
    for o in i.object_list.iter().take(MAX_LISTED) {
        let p = o
            .power
            .map_or(String::new(), |p| format!(", emits {} W", watts(p)));
        let name = if o.name.is_empty() {
            "(unnamed)"
        } else {
            &o.name
        };
        let _ = writeln!(
            s,
            "  object            {name}: {} triangles{p}",
            o.triangles
        );
    }
    if i.object_list.len() > MAX_LISTED {
        let _ = writeln!(
            s,
            "  ... and {} more objects",
            i.object_list.len() - MAX_LISTED
        );
    }
    let _ = writeln!(s, "warnings            {}", i.warnings.len());
    for w in &i.warnings {
        let _ = writeln!(s, "  warning: {w}");
    }
    s
}

pub fn run(a: &InfoArgs) -> Result<Outcome> {
    let scene = load_scene(&a.scene, a.camera.as_deref())?;
    let info = gather(&scene);
    let out = if a.json {
        format!("{}\n", serde_json::to_string_pretty(&info)?)
    } else {
        text(&info)
    };
    print_stdout(&out)?;
    Ok(Outcome::Done)
}
