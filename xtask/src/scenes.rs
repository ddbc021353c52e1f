//! Generator of the project's glTF scenes (`cargo xtask scenes`).
//!
//! Every scene is one self-contained `.gltf` file (buffer embedded as a
//! base64 data URI), with a perspective camera of aspect ratio 1, written with
//! `serde_json`. Emitters use `KHR_materials_emissive_strength` so that
//! `emissiveFactor` stays in [0, 1]; glass uses `KHR_materials_transmission`
//! and `KHR_materials_ior`. Radiant powers quoted below follow SCENES.md:
//! Φ = π · A · 2 · lum(L_e).
//!
//! | scene | what |
//! |---|---|
//! | `cornell-small-light` | Cornell box (±1), two blocks, 0.2 × 0.2 ceiling light |
//! | `cornell-glass` | the same box and light with a glass sphere (IOR 1.5) and a diffuse one |
//! | `large-light` | no walls: a floor, two spheres and a block under a 2 × 2 lamp, 100× the area and 1/100 the radiance of the small light, 0.5 above the floor |
//! | `huge-lamp` | the issue-13 counter-case of the seed: a floor, a diffuse sphere and a block under an 8 × 8 lamp 0.6 above the floor (the large light's radiance), which fills nearly all of the sky of the floor; diffuse only, so that it measures light sampling and nothing else |
//! | `veach-mis` | Veach's MIS test: four conductor plates (α = 0.005, 0.02, 0.08, 0.25) and four spherical emitters (r = 0.9, 0.3, 0.1, 0.0333) of equal power |
//! | `many-lights` | an open room lit by 300 small spherical emitters whose powers span four decades |
//! | `default` | Cornell box with a rough gold sphere, a glass sphere and the standard-size light |
//! | `sun-sky` | a manifest (`sun-sky.toml`) placing `sun-sky/geometry.gltf` (floor, gold and white spheres, block; no emitter) under the environment map `sun-sky/sky.exr` (written here too: sky gradient, grey ground, a 2° sun holding most of the power) |

use std::f32::consts::PI;
use std::path::{Path, PathBuf};

use anyhow::Context;
use glam::{Quat, Vec3};
use serde_json::{Value, json};

/// Standard base64 (RFC 4648) with padding.
fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = ((b[0] as u32) << 16) | ((b[1] as u32) << 8) | b[2] as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(A[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Triangle geometry in local coordinates.
#[derive(Default, Clone)]
struct Geo {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    indices: Vec<u32>,
}

impl Geo {
    /// A parallelogram `corner + s·u + t·v`, s, t ∈ [0, 1], facing `u × v`.
    fn quad(corner: Vec3, u: Vec3, v: Vec3) -> Geo {
        let n = u.cross(v).normalize();
        Geo {
            positions: vec![corner, corner + u, corner + u + v, corner + v],
            normals: vec![n; 4],
            indices: vec![0, 1, 2, 0, 2, 3],
        }
    }

    /// The rectangle `[x0, x1] × [z0, z1]` in the plane `y`, facing −Y, built
    /// from its four corners so that neighbouring rectangles that share a
    /// coordinate share their edge vertices bit for bit (no cracks).
    fn ceiling_rect(y: f32, x0: f32, x1: f32, z0: f32, z1: f32) -> Geo {
        Geo {
            positions: vec![
                Vec3::new(x0, y, z0),
                Vec3::new(x1, y, z0),
                Vec3::new(x1, y, z1),
                Vec3::new(x0, y, z1),
            ],
            normals: vec![Vec3::NEG_Y; 4],
            indices: vec![0, 1, 2, 0, 2, 3],
        }
    }

    /// An axis-aligned box centred at the origin with half extents `h`, faces outward.
    fn cuboid(h: Vec3) -> Geo {
        let mut g = Geo::default();
        let (x, y, z) = (Vec3::X * h.x, Vec3::Y * h.y, Vec3::Z * h.z);
        for (c, u, v) in [
            (-x - y + z, 2.0 * x, 2.0 * y),  // +Z
            (x - y - z, -2.0 * x, 2.0 * y),  // −Z
            (x - y + z, -2.0 * z, 2.0 * y),  // +X
            (-x - y - z, 2.0 * z, 2.0 * y),  // −X
            (-x + y + z, 2.0 * x, -2.0 * z), // +Y
            (-x - y - z, 2.0 * x, 2.0 * z),  // −Y
        ] {
            g.append(&Geo::quad(c, u, v));
        }
        g
    }

    /// A unit UV sphere with `rings` latitude bands and `segments` longitudes:
    /// 2·segments·(rings − 1) triangles.
    fn sphere(rings: u32, segments: u32) -> Geo {
        let mut g = Geo::default();
        for r in 0..=rings {
            let theta = PI * r as f32 / rings as f32;
            for s in 0..=segments {
                let phi = 2.0 * PI * s as f32 / segments as f32;
                let p = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    -theta.sin() * phi.sin(),
                );
                g.positions.push(p);
                g.normals.push(p);
            }
        }
        let w = segments + 1;
        for r in 0..rings {
            for s in 0..segments {
                let (a, b, c, d) = (
                    r * w + s,
                    r * w + s + 1,
                    (r + 1) * w + s,
                    (r + 1) * w + s + 1,
                );
                if r != 0 {
                    g.indices.extend([a, c, b]);
                }
                if r != rings - 1 {
                    g.indices.extend([b, c, d]);
                }
            }
        }
        g
    }

    fn append(&mut self, o: &Geo) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&o.positions);
        self.normals.extend_from_slice(&o.normals);
        self.indices.extend(o.indices.iter().map(|i| i + base));
    }

    fn triangles(&self) -> usize {
        self.indices.len() / 3
    }
}

/// A material description.
#[derive(Clone)]
enum Mat {
    Diffuse(Vec3),
    /// Base colour (F0) and glTF roughness (α = roughness²).
    Metal(Vec3, f32),
    Glass(f32),
    /// Radiance (emitters are black otherwise).
    Emitter(Vec3),
}

/// Accumulates one glTF document.
#[derive(Default)]
pub(crate) struct Doc {
    buffer: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    materials: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    cameras: Vec<Value>,
    triangles: usize,
    /// Σ Φ over emitters, computed from the geometry (W).
    power: f64,
    emitters: usize,
}

fn lum(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

impl Doc {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.buffer.len().is_multiple_of(4) {
            self.buffer.push(0);
        }
        let offset = self.buffer.len();
        self.buffer.extend_from_slice(bytes);
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        self.views.len() - 1
    }

    fn vec3_accessor(&mut self, v: &[Vec3], minmax: bool) -> usize {
        let bytes: Vec<u8> = v
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = self.view(&bytes);
        let mut a =
            json!({"bufferView": view, "componentType": 5126, "count": v.len(), "type": "VEC3"});
        if minmax {
            let min = v.iter().fold(Vec3::INFINITY, |m, p| m.min(*p));
            let max = v.iter().fold(Vec3::NEG_INFINITY, |m, p| m.max(*p));
            a["min"] = json!(min.to_array());
            a["max"] = json!(max.to_array());
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// Store geometry once; returns (POSITION, NORMAL, indices) accessors.
    fn geometry(&mut self, g: &Geo) -> (usize, usize, usize) {
        let p = self.vec3_accessor(&g.positions, true);
        let n = self.vec3_accessor(&g.normals, false);
        let bytes: Vec<u8> = g.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors
            .push(json!({"bufferView": view, "componentType": 5125, "count": g.indices.len(), "type": "SCALAR"}));
        (p, n, self.accessors.len() - 1)
    }

    fn material(&mut self, name: &str, m: &Mat) -> usize {
        let v = match m {
            // specularFactor 0: a pure Lambertian surface (SCENES.md), as
            // scenes written for comparison with other renderers do.
            Mat::Diffuse(c) => json!({"name": name, "pbrMetallicRoughness": {
                "baseColorFactor": [c.x, c.y, c.z, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
                "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}}),
            Mat::Metal(c, r) => json!({"name": name, "pbrMetallicRoughness": {
                "baseColorFactor": [c.x, c.y, c.z, 1.0], "metallicFactor": 1.0, "roughnessFactor": r}}),
            Mat::Glass(ior) => json!({"name": name, "pbrMetallicRoughness": {
                    "baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.0},
                "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                               "KHR_materials_ior": {"ior": ior}}}),
            Mat::Emitter(le) => {
                let s = le.max_element().max(1e-30);
                let f = *le / s;
                let mut v = json!({"name": name, "pbrMetallicRoughness": {
                        "baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
                    "emissiveFactor": [f.x, f.y, f.z],
                    "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}});
                if s != 1.0 {
                    v["extensions"]["KHR_materials_emissive_strength"] =
                        json!({"emissiveStrength": s});
                }
                v
            }
        };
        self.materials.push(v);
        self.materials.len() - 1
    }

    /// A mesh instance: geometry accessors `acc` (of geometry `g`, for
    /// bookkeeping), material `m`, node transform (translation, rotation, uniform scale).
    #[allow(clippy::too_many_arguments)]
    fn instance(
        &mut self,
        name: &str,
        g: &Geo,
        acc: (usize, usize, usize),
        m: &Mat,
        t: Vec3,
        r: Quat,
        s: f32,
    ) {
        let mat = self.material(name, m);
        self.meshes.push(json!({"name": name, "primitives": [{
            "attributes": {"POSITION": acc.0, "NORMAL": acc.1}, "indices": acc.2, "material": mat}]}));
        let mut node = json!({"name": name, "mesh": self.meshes.len() - 1});
        if t != Vec3::ZERO {
            node["translation"] = json!(t.to_array());
        }
        if r != Quat::IDENTITY {
            node["rotation"] = json!(r.normalize().to_array());
        }
        if s != 1.0 {
            node["scale"] = json!([s, s, s]);
        }
        self.nodes.push(node);
        self.triangles += g.triangles();
        if let Mat::Emitter(le) = m {
            let area: f64 = g
                .indices
                .chunks_exact(3)
                .map(|t| {
                    let [a, b, c] = [0, 1, 2].map(|k| g.positions[t[k] as usize] * s);
                    0.5 * (b - a).cross(c - a).length() as f64
                })
                .sum();
            self.power += std::f64::consts::PI * area * 2.0 * lum(*le) as f64;
            self.emitters += 1;
        }
    }

    /// Geometry used once, placed in world coordinates.
    fn object(&mut self, name: &str, g: &Geo, m: &Mat) {
        let acc = self.geometry(g);
        self.instance(name, g, acc, m, Vec3::ZERO, Quat::IDENTITY, 1.0);
    }

    fn camera(&mut self, from: Vec3, at: Vec3, yfov_deg: f32) {
        self.cameras
            .push(json!({"name": "camera", "type": "perspective",
            "perspective": {"yfov": yfov_deg.to_radians(), "aspectRatio": 1.0, "znear": 0.01}}));
        // Camera looks down its local −Z with +Y up.
        let f = (at - from).normalize();
        let right = f.cross(Vec3::Y).normalize();
        let up = right.cross(f);
        let rot = Quat::from_mat3(&glam::Mat3::from_cols(right, up, -f));
        self.nodes.push(json!({"name": "camera", "camera": 0,
            "translation": from.to_array(), "rotation": rot.normalize().to_array()}));
    }

    pub(crate) fn write(self, path: &Path, description: &str) -> anyhow::Result<()> {
        let mut used = vec!["KHR_materials_emissive_strength"];
        let text = serde_json::to_string(&self.materials)?;
        if text.contains("KHR_materials_specular") {
            used.push("KHR_materials_specular");
        }
        if text.contains("KHR_materials_transmission") {
            used.extend(["KHR_materials_transmission", "KHR_materials_ior"]);
        }
        let doc = json!({
            "asset": {"version": "2.0", "generator": "lumis xtask scenes",
                      "extras": {"description": description}},
            "extensionsUsed": used,
            "scene": 0,
            "scenes": [{"name": "scene", "nodes": (0..self.nodes.len()).collect::<Vec<_>>()}],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "cameras": self.cameras,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": self.buffer.len(),
                         "uri": format!("data:application/octet-stream;base64,{}", base64(&self.buffer))}],
        });
        let text = serde_json::to_string(&doc)?;
        crate::write_whole(path, text)?;
        println!(
            "{}: {} triangles, {} emitters, total power {:.4} W, {} bytes",
            path.display(),
            self.triangles,
            self.emitters,
            self.power,
            std::fs::metadata(path)?.len()
        );
        Ok(())
    }
}

const WHITE: Vec3 = Vec3::new(0.725, 0.71, 0.68);
const RED: Vec3 = Vec3::new(0.63, 0.065, 0.05);
const GREEN: Vec3 = Vec3::new(0.14, 0.45, 0.091);
/// Radiance of the standard Cornell light (0.47 × 0.38 in Mitsuba's box).
const CORNELL_LE: Vec3 = Vec3::new(17.0, 12.0, 4.0);
/// Side of the small square ceiling light.
const SMALL_SIDE: f32 = 0.2;

/// The radiance of the small light: the standard Cornell light's power on 0.2 × 0.2.
fn small_le() -> Vec3 {
    CORNELL_LE * (0.47 * 0.38) / (SMALL_SIDE * SMALL_SIDE)
}

/// The Cornell box (x, y, z ∈ [−1, 1], open at +z), inward-facing walls,
/// with a `light_x × light_z` ceiling light centred in the ceiling.
///
/// The light fills a hole cut in the ceiling, flush with it, rather than
/// hanging just below it: emitters are two-sided (SCENES.md), and a light a
/// hair below the ceiling lights the ceiling above it through a hidden slit
/// with enormous irradiance that only grazing paths find — fireflies for
/// every estimator, and a variance that defeats any error comparison. The
/// light's upper side now faces the open space above the box.
fn cornell_walls(d: &mut Doc, light_x: f32, light_z: f32, le: Vec3) {
    let w = Mat::Diffuse(WHITE);
    d.object(
        "floor",
        &Geo::quad(Vec3::new(-1.0, -1.0, 1.0), Vec3::X * 2.0, Vec3::NEG_Z * 2.0),
        &w,
    );
    // The ceiling as the eight cells of a 3 × 3 grid around the light.
    let xs = [-1.0, -0.5 * light_x, 0.5 * light_x, 1.0];
    let zs = [-1.0, -0.5 * light_z, 0.5 * light_z, 1.0];
    let mut ceiling = Geo::default();
    for i in 0..3 {
        for j in 0..3 {
            if i == 1 && j == 1 {
                continue;
            }
            ceiling.append(&Geo::ceiling_rect(1.0, xs[i], xs[i + 1], zs[j], zs[j + 1]));
        }
    }
    d.object("ceiling", &ceiling, &w);
    d.object(
        "light",
        &Geo::ceiling_rect(1.0, xs[1], xs[2], zs[1], zs[2]),
        &Mat::Emitter(le),
    );
    d.object(
        "back",
        &Geo::quad(Vec3::new(-1.0, -1.0, -1.0), Vec3::X * 2.0, Vec3::Y * 2.0),
        &w,
    );
    d.object(
        "left",
        &Geo::quad(Vec3::new(-1.0, -1.0, 1.0), Vec3::NEG_Z * 2.0, Vec3::Y * 2.0),
        &Mat::Diffuse(RED),
    );
    d.object(
        "right",
        &Geo::quad(Vec3::new(1.0, -1.0, -1.0), Vec3::Z * 2.0, Vec3::Y * 2.0),
        &Mat::Diffuse(GREEN),
    );
}

fn cornell_camera(d: &mut Doc) {
    d.camera(Vec3::new(0.0, 0.0, 3.9), Vec3::ZERO, 39.3);
}

fn cornell_small_light() -> Doc {
    let mut d = Doc::default();
    cornell_camera(&mut d);
    cornell_walls(&mut d, SMALL_SIDE, SMALL_SIDE, small_le());
    let short = Geo::cuboid(Vec3::new(0.3, 0.3, 0.3));
    let acc = d.geometry(&short);
    d.instance(
        "short block",
        &short,
        acc,
        &Mat::Diffuse(WHITE),
        Vec3::new(0.33, -0.7, 0.37),
        Quat::from_rotation_y(-0.29),
        1.0,
    );
    let tall = Geo::cuboid(Vec3::new(0.3, 0.6, 0.3));
    let acc = d.geometry(&tall);
    d.instance(
        "tall block",
        &tall,
        acc,
        &Mat::Diffuse(WHITE),
        Vec3::new(-0.35, -0.4, -0.3),
        Quat::from_rotation_y(0.31),
        1.0,
    );
    d
}

/// The Cornell box (small light) holding one diffuse UV sphere of
/// `2·segments·(rings − 1)` triangles: `cargo xtask bench`'s big-mesh scene.
pub(crate) fn cornell_big_sphere(rings: u32, segments: u32) -> Doc {
    let mut d = Doc::default();
    cornell_camera(&mut d);
    cornell_walls(&mut d, SMALL_SIDE, SMALL_SIDE, small_le());
    let s = Geo::sphere(rings, segments);
    let acc = d.geometry(&s);
    d.instance(
        "big sphere",
        &s,
        acc,
        &Mat::Diffuse(Vec3::new(0.6, 0.6, 0.6)),
        Vec3::new(0.0, -0.45, 0.0),
        Quat::IDENTITY,
        0.5,
    );
    d
}

fn cornell_glass() -> Doc {
    let mut d = Doc::default();
    cornell_camera(&mut d);
    cornell_walls(&mut d, SMALL_SIDE, SMALL_SIDE, small_le());
    let s = Geo::sphere(32, 64);
    let acc = d.geometry(&s);
    d.instance(
        "glass sphere",
        &s,
        acc,
        &Mat::Glass(1.5),
        Vec3::new(0.4, -0.6, 0.2),
        Quat::IDENTITY,
        0.4,
    );
    d.instance(
        "diffuse sphere",
        &s,
        acc,
        &Mat::Diffuse(Vec3::new(0.6, 0.6, 0.6)),
        Vec3::new(-0.45, -0.65, -0.35),
        Quat::IDENTITY,
        0.35,
    );
    d
}

/// The camera and the 3 × 3 floor of `large-light` and `huge-lamp` (no walls).
fn lamp_scene_floor() -> Doc {
    let mut d = Doc::default();
    d.camera(Vec3::new(0.0, 0.45, 2.6), Vec3::new(0.0, 0.12, 0.0), 40.0);
    d.object(
        "floor",
        &Geo::quad(Vec3::new(-1.5, 0.0, 1.5), Vec3::X * 3.0, Vec3::NEG_Z * 3.0),
        &Mat::Diffuse(WHITE),
    );
    d
}

fn large_light() -> Doc {
    // Floor larger than the lamp; no walls.
    let mut d = lamp_scene_floor();
    // 100× the small light's area (2 × 2 = 4 = 100 · 0.04), 1/100 of its radiance:
    // the same power, filling most of the upper hemisphere of what lies below it.
    let le = small_le() / 100.0;
    let g = Geo::quad(Vec3::new(-1.0, 0.5, -1.0), Vec3::X * 2.0, Vec3::Z * 2.0);
    d.object("lamp", &g, &Mat::Emitter(le));
    lamp_scene_objects(
        &mut d,
        "metal sphere",
        &Mat::Metal(Vec3::new(0.9, 0.9, 0.9), 0.3),
    );
    d
}

/// The objects on the floor of `large-light` and `huge-lamp`: a red sphere,
/// a second sphere (`second`, named `name`) and a green block.
fn lamp_scene_objects(d: &mut Doc, name: &str, second: &Mat) {
    let s = Geo::sphere(32, 64);
    let acc = d.geometry(&s);
    d.instance(
        "red sphere",
        &s,
        acc,
        &Mat::Diffuse(RED),
        Vec3::new(-0.45, 0.15, 0.0),
        Quat::IDENTITY,
        0.15,
    );
    d.instance(
        name,
        &s,
        acc,
        second,
        Vec3::new(0.4, 0.15, 0.1),
        Quat::IDENTITY,
        0.15,
    );
    let b = Geo::cuboid(Vec3::new(0.12, 0.12, 0.12));
    let acc = d.geometry(&b);
    d.instance(
        "block",
        &b,
        acc,
        &Mat::Diffuse(GREEN),
        Vec3::new(0.0, 0.12, -0.45),
        Quat::from_rotation_y(0.5),
        1.0,
    );
}

/// The seed's counter-case at its most extreme: seen from the floor, the
/// lamp fills nearly the whole upper hemisphere (form factor 0.97 under its
/// middle), so that BSDF sampling finds it with almost every ray, while the
/// seed's area sampling spends most of its samples on far, grazing parts of
/// the lamp. Everything is diffuse: the glossy sphere of `large-light`,
/// where NEE loses to BSDF sampling whatever the light sampler, is left out.
fn huge_lamp() -> Doc {
    let mut d = lamp_scene_floor();
    let g = Geo::quad(Vec3::new(-4.0, 0.6, -4.0), Vec3::X * 8.0, Vec3::Z * 8.0);
    d.object("lamp", &g, &Mat::Emitter(small_le() / 100.0));
    lamp_scene_objects(&mut d, "white sphere", &Mat::Diffuse(WHITE));
    d
}

fn veach_mis() -> Doc {
    let mut d = Doc::default();
    let cam = Vec3::new(0.0, 2.0, 15.0);
    d.camera(cam, Vec3::new(0.0, -2.0, 2.5), 36.0);
    // Backdrop: a dark floor and back wall.
    let dark = Mat::Diffuse(Vec3::splat(0.1));
    d.object(
        "floor",
        &Geo::quad(
            Vec3::new(-10.0, -4.2, 12.0),
            Vec3::X * 20.0,
            Vec3::NEG_Z * 16.0,
        ),
        &dark,
    );
    d.object(
        "wall",
        &Geo::quad(Vec3::new(-10.0, -4.2, -4.0), Vec3::X * 20.0, Vec3::Y * 14.0),
        &dark,
    );
    // Four plates: each oriented so that the light row's centre is mirrored
    // towards the camera at the plate's centre (half-vector normal).
    let light_centre = Vec3::new(0.0, 1.0, 0.0);
    let alphas = [0.005f32, 0.02, 0.08, 0.25];
    for (i, alpha) in alphas.iter().enumerate() {
        let p = Vec3::new(0.0, -1.0 - 0.8 * i as f32, 1.2 + 1.3 * i as f32);
        let n = ((cam - p).normalize() + (light_centre - p).normalize()).normalize();
        let t = n.cross(Vec3::X).normalize() * 0.8; // depth direction in the y–z plane
        let u = Vec3::X * 7.2;
        let corner = p - 0.5 * u - 0.5 * t;
        // Winding such that u × v faces n.
        let (uu, vv) = if u.cross(t).dot(n) > 0.0 {
            (u, t)
        } else {
            (t, u)
        };
        let g = Geo::quad(corner, uu, vv);
        d.object(
            &format!("plate {} (alpha {alpha})", i + 1),
            &g,
            &Mat::Metal(Vec3::new(0.7, 0.7, 0.7), alpha.sqrt()),
        );
    }
    // Four spherical emitters of equal power: L ∝ 1/r².
    let s = Geo::sphere(16, 32);
    let acc = d.geometry(&s);
    for (x, r) in [(-2.7f32, 0.9f32), (-0.9, 0.3), (0.9, 0.1), (2.7, 0.1 / 3.0)] {
        let le = Vec3::splat(1.0 / (r * r));
        d.instance(
            &format!("light r={r:.4}"),
            &s,
            acc,
            &Mat::Emitter(le),
            Vec3::new(x, light_centre.y, light_centre.z),
            Quat::IDENTITY,
            r,
        );
    }
    d
}

fn many_lights() -> Doc {
    let mut d = Doc::default();
    d.camera(Vec3::new(0.0, 1.2, 5.5), Vec3::new(0.0, 1.0, 0.0), 45.0);
    let w = Mat::Diffuse(WHITE);
    // An open room: x ∈ [−2, 2], y ∈ [0, 2.5], z ∈ [−2, 2], open towards +z.
    d.object(
        "floor",
        &Geo::quad(Vec3::new(-2.0, 0.0, 2.0), Vec3::X * 4.0, Vec3::NEG_Z * 4.0),
        &w,
    );
    d.object(
        "ceiling",
        &Geo::quad(Vec3::new(-2.0, 2.5, -2.0), Vec3::X * 4.0, Vec3::Z * 4.0),
        &w,
    );
    d.object(
        "back",
        &Geo::quad(Vec3::new(-2.0, 0.0, -2.0), Vec3::X * 4.0, Vec3::Y * 2.5),
        &w,
    );
    d.object(
        "left",
        &Geo::quad(Vec3::new(-2.0, 0.0, 2.0), Vec3::NEG_Z * 4.0, Vec3::Y * 2.5),
        &Mat::Diffuse(RED),
    );
    d.object(
        "right",
        &Geo::quad(Vec3::new(2.0, 0.0, -2.0), Vec3::Z * 4.0, Vec3::Y * 2.5),
        &Mat::Diffuse(GREEN),
    );
    let s = Geo::sphere(16, 32);
    let acc = d.geometry(&s);
    d.instance(
        "metal sphere",
        &s,
        acc,
        &Mat::Metal(Vec3::new(0.95, 0.93, 0.88), 0.25),
        Vec3::new(-0.6, 0.5, -0.4),
        Quat::IDENTITY,
        0.5,
    );
    let b = Geo::cuboid(Vec3::new(0.35, 0.35, 0.35));
    let acc_b = d.geometry(&b);
    d.instance(
        "block",
        &b,
        acc_b,
        &Mat::Diffuse(WHITE),
        Vec3::new(0.8, 0.35, 0.2),
        Quat::from_rotation_y(0.6),
        1.0,
    );
    // 300 small emitters: low-poly spheres, radius 0.015–0.05, radiance
    // log-uniform over 4 decades with varied hues (fixed seed).
    let light = Geo::sphere(6, 12);
    let acc_l = d.geometry(&light);
    let mut rng = lumis_sampling::rng::Pcg32::new(0x5eed, 7);
    for i in 0..300 {
        let p = Vec3::new(
            -1.8 + 3.6 * rng.next_f32(),
            1.2 + 1.2 * rng.next_f32(),
            -1.8 + 3.4 * rng.next_f32(),
        );
        let r = 0.015 + 0.035 * rng.next_f32();
        let hue = rng.next_f32();
        let colour = Vec3::new(
            0.5 + 0.5 * (2.0 * PI * hue).cos(),
            0.5 + 0.5 * (2.0 * PI * (hue - 1.0 / 3.0)).cos(),
            0.5 + 0.5 * (2.0 * PI * (hue - 2.0 / 3.0)).cos(),
        )
        .max(Vec3::splat(0.05));
        // Scaled so that the room, lit by all 300, is exposed near 1.
        let le = colour * 10f32.powf(4.0 * rng.next_f32()) * 0.004;
        d.instance(
            &format!("light {i}"),
            &light,
            acc_l,
            &Mat::Emitter(le),
            p,
            Quat::IDENTITY,
            r,
        );
    }
    d
}

fn default_scene() -> Doc {
    let mut d = Doc::default();
    cornell_camera(&mut d);
    cornell_walls(&mut d, 0.47, 0.38, CORNELL_LE);
    let s = Geo::sphere(32, 64);
    let acc = d.geometry(&s);
    d.instance(
        "gold sphere",
        &s,
        acc,
        &Mat::Metal(Vec3::new(1.0, 0.78, 0.34), 0.25),
        Vec3::new(-0.42, -0.62, -0.3),
        Quat::IDENTITY,
        0.38,
    );
    d.instance(
        "glass sphere",
        &s,
        acc,
        &Mat::Glass(1.5),
        Vec3::new(0.45, -0.65, 0.3),
        Quat::IDENTITY,
        0.35,
    );
    d
}

/// Geometry of `sun-sky`: a floor, a rough gold sphere, a white sphere and a
/// block, no emitter; lit only by the environment of `sun-sky.toml`.
fn sun_sky_geometry() -> Doc {
    let mut d = Doc::default();
    d.camera(Vec3::new(0.0, 0.6, 2.8), Vec3::new(0.0, 0.2, 0.0), 40.0);
    d.object(
        "floor",
        &Geo::quad(Vec3::new(-3.0, 0.0, 3.0), Vec3::X * 6.0, Vec3::NEG_Z * 6.0),
        &Mat::Diffuse(WHITE),
    );
    let s = Geo::sphere(32, 64);
    let acc = d.geometry(&s);
    d.instance(
        "gold sphere",
        &s,
        acc,
        &Mat::Metal(Vec3::new(1.0, 0.78, 0.34), 0.3),
        Vec3::new(-0.4, 0.3, 0.0),
        Quat::IDENTITY,
        0.3,
    );
    d.instance(
        "white sphere",
        &s,
        acc,
        &Mat::Diffuse(WHITE),
        Vec3::new(0.45, 0.25, 0.25),
        Quat::IDENTITY,
        0.25,
    );
    let b = Geo::cuboid(Vec3::new(0.15, 0.15, 0.15));
    let acc = d.geometry(&b);
    d.instance(
        "block",
        &b,
        acc,
        &Mat::Diffuse(GREEN),
        Vec3::new(0.1, 0.15, -0.6),
        Quat::from_rotation_y(0.6),
        1.0,
    );
    d
}

/// The sky of `sun-sky`: a 256 × 128 equirectangular map (Blender's mapping):
/// a blue sky brightening towards the horizon, a grey ground, and a sun of
/// angular radius ≈ 2° (≈ 3 pixels across), 35° above the horizon towards
/// +X+Z, holding most of the power.
fn sun_sky_map(path: &Path) -> anyhow::Result<()> {
    let (w, h) = (256usize, 128usize);
    let sun_dir = Vec3::new(0.6, 0.57, 0.56).normalize();
    let cos_sun = 2.0f32.to_radians().cos();
    exr::prelude::write_rgb_file(path, w, h, |x, y| {
        let s = (x as f32 + 0.5) / w as f32;
        let t = (y as f32 + 0.5) / h as f32;
        let theta = std::f32::consts::PI * t;
        let phi = 2.0 * std::f32::consts::PI * (s - 0.5);
        let d = Vec3::new(
            theta.sin() * phi.cos(),
            theta.cos(),
            theta.sin() * phi.sin(),
        );
        let c = if d.dot(sun_dir) > cos_sun {
            Vec3::new(4000.0, 3600.0, 3000.0)
        } else if d.y > 0.0 {
            Vec3::new(0.25, 0.45, 0.9).lerp(Vec3::new(0.8, 0.85, 0.95), (1.0 - d.y).powi(4))
        } else {
            Vec3::splat(0.15)
        };
        (c.x, c.y, c.z)
    })
    .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))
}

/// `scenes/sun-sky.toml`: the manifest placing `sun-sky/geometry.gltf` under
/// `sun-sky/sky.exr` (in a subfolder, so that only the manifest is a scene).
fn write_sun_sky(out: &Path) -> anyhow::Result<PathBuf> {
    let dir = out.join("sun-sky");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    sun_sky_geometry().write(
        &dir.join("geometry.gltf"),
        "Floor, gold and white spheres, block; no emitter (lit by sun-sky.toml's environment)",
    )?;
    sun_sky_map(&dir.join("sky.exr"))?;
    let path = out.join("sun-sky.toml");
    crate::write_whole(
        &path,
        "# Generated by `cargo xtask scenes`: spheres and a block lit only by an\n\
         # environment map with a small sun (Blender's equirectangular mapping).\n\
         [[include]]\nfile = \"sun-sky/geometry.gltf\"\n\n\
         [environment]\nfile = \"sun-sky/sky.exr\"\nstrength = 1.0\nrotate = 0.0\n",
    )?;
    Ok(path)
}

/// Write every scene into `out` and check that each loads.
pub fn run(out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    type Entry = (&'static str, fn() -> Doc, &'static str);
    let scenes: [Entry; 7] = [
        (
            "cornell-small-light",
            cornell_small_light,
            "Cornell box with a small 0.2 x 0.2 ceiling light",
        ),
        (
            "cornell-glass",
            cornell_glass,
            "Cornell box, small light, glass sphere (IOR 1.5) and diffuse sphere",
        ),
        (
            "large-light",
            large_light,
            "No walls; a lamp 100x larger and 100x dimmer than the small light",
        ),
        (
            "huge-lamp",
            huge_lamp,
            "Diffuse floor, sphere and block under an 8 x 8 lamp 0.6 above the floor",
        ),
        (
            "veach-mis",
            veach_mis,
            "Veach's MIS test: four glossy plates, four equal-power spherical lights",
        ),
        (
            "many-lights",
            many_lights,
            "Open room lit by 300 small emitters of widely varied power",
        ),
        (
            "default",
            default_scene,
            "Cornell box with a rough gold sphere and a glass sphere",
        ),
    ];
    for (name, build, description) in scenes {
        let path = out.join(format!("{name}.gltf"));
        build().write(&path, description)?;
        let t = std::time::Instant::now();
        let scene = lumis_scene::load(&path, &lumis_scene::LoadOptions::default())
            .with_context(|| format!("re-loading {}", path.display()))?;
        println!(
            "  loads in {:.1} ms: {} triangles, {} emissive objects, {} emissive triangles, Φ = {:.4} W{}",
            t.elapsed().as_secs_f64() * 1e3,
            scene.mesh.len(),
            scene.lights.num_objects(),
            scene.lights.num_emissive_triangles(),
            scene.lights.total_power(),
            if scene.warnings.is_empty() {
                String::new()
            } else {
                format!("; warnings: {:?}", scene.warnings)
            }
        );
    }
    let path = write_sun_sky(out)?;
    let scene = lumis_scene::load(&path, &lumis_scene::LoadOptions::default())
        .with_context(|| format!("re-loading {}", path.display()))?;
    println!(
        "{}: {} triangles, environment {:?}, power {:.4} W",
        path.display(),
        scene.mesh.len(),
        scene.environment.as_ref().and_then(|e| e.map_size()),
        scene
            .environment
            .as_ref()
            .map_or(0.0, |e| e.power(scene.bounding_radius()))
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_known() {
        assert_eq!(base64(b"Man"), "TWFu");
        assert_eq!(base64(b"Ma"), "TWE=");
        assert_eq!(base64(b"M"), "TQ==");
    }

    #[test]
    fn sphere_counts() {
        assert_eq!(Geo::sphere(32, 64).triangles(), 2 * 64 * 31);
        assert_eq!(Geo::cuboid(Vec3::ONE).triangles(), 12);
    }
}
