//! Scenes built in code, and statistics shared by the integration tests and the bench.
#![allow(dead_code)]

use std::sync::atomic::AtomicBool;

use glam::{Mat4, Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_integrators::{Budget, Image, IntegratorKind, RenderSettings, Renderer, render};
use lumis_materials::{Bsdf, Material, Rgb};
use lumis_scene::{Camera, Scene};

/// Appends the parallelogram `c ± u ± v` (two triangles) whose winding normal is `u × v`.
pub fn quad(mesh: &mut TriangleMesh, c: Vec3, u: Vec3, v: Vec3, material: u32, name: &str) {
    let object = mesh.add_object(name);
    let p = [c - u - v, c + u - v, c + u + v, c - u + v];
    let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    mesh.append(&p, &[], &uv, &[[0, 1, 2], [0, 2, 3]], material, object)
        .expect("valid quad");
}

/// Appends a closed box (outward winding), `[-1,1]³` mapped by `xform`.
pub fn cuboid(mesh: &mut TriangleMesh, xform: Mat4, material: u32, name: &str) {
    let cube = lumis_geometry::test_util::cube();
    let object = mesh.add_object(name);
    mesh.append_transformed(
        &cube.positions,
        &[],
        &[],
        &cube.triangles,
        material,
        object,
        xform,
    )
    .expect("valid cube");
}

/// Appends a sphere (icosphere with shading normals) of radius `r` at `c`.
pub fn sphere(
    mesh: &mut TriangleMesh,
    c: Vec3,
    r: f32,
    subdivisions: u32,
    material: u32,
    name: &str,
) {
    let s = lumis_geometry::test_util::icosphere(subdivisions);
    let object = mesh.add_object(name);
    mesh.append_transformed(
        &s.positions,
        &s.normals,
        &s.uvs,
        &s.triangles,
        material,
        object,
        Mat4::from_scale_rotation_translation(Vec3::splat(r), glam::Quat::IDENTITY, c),
    )
    .expect("valid sphere");
}

pub fn diffuse(name: &str, albedo: f32) -> Material {
    Material::new(name, Bsdf::diffuse(Rgb::splat(albedo)).unwrap())
}

pub fn emitter(name: &str, radiance: Rgb) -> Material {
    let mut m = Material::new(name, Bsdf::diffuse(Rgb::ZERO).unwrap());
    m.emission = radiance;
    m
}

/// Which variant of the seed's Cornell box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cornell {
    /// Small ceiling light (`half` = half side), diffuse boxes.
    SmallLight { half: f32 },
    /// Small light, a glass sphere and a mirror-ish block.
    Glass,
}

/// The seed's Cornell box: `[-1,1]³`, open at +z, camera on +z looking −z.
/// Materials: 0 white, 1 red, 2 green, 3 light, 4 glass.
pub fn cornell(variant: Cornell) -> Scene {
    let mut mesh = TriangleMesh::new();
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    quad(&mut mesh, -y, z, x, 0, "floor"); // normal +y
    quad(&mut mesh, -z, x, y, 0, "back"); // normal +z
    quad(&mut mesh, -x, y, z, 1, "left"); // normal +x
    quad(&mut mesh, x, z, y, 2, "right"); // normal −x
    let half = match variant {
        Cornell::SmallLight { half } => half,
        Cornell::Glass => 0.15,
    };
    // The ceiling (normal −y) has a square hole that the light fills, in the
    // ceiling's plane: its upper side then shines into the void, not onto a
    // ceiling a hair's breadth away.
    let side = 0.5 * (1.0 - half); // half-width of the strips beside the hole
    quad(
        &mut mesh,
        Vec3::new(0.0, 1.0, -(half + side)),
        x,
        z * side,
        0,
        "ceiling back",
    );
    quad(
        &mut mesh,
        Vec3::new(0.0, 1.0, half + side),
        x,
        z * side,
        0,
        "ceiling front",
    );
    quad(
        &mut mesh,
        Vec3::new(-(half + side), 1.0, 0.0),
        x * side,
        z * half,
        0,
        "ceiling left",
    );
    quad(
        &mut mesh,
        Vec3::new(half + side, 1.0, 0.0),
        x * side,
        z * half,
        0,
        "ceiling right",
    );
    // Power kept constant across light sizes: L·A = 40·0.04.
    let le = 1.6 / (4.0 * half * half);
    quad(
        &mut mesh,
        Vec3::new(0.0, 1.0, 0.0),
        x * half,
        z * half,
        3,
        "light",
    );
    match variant {
        Cornell::SmallLight { .. } => {
            two_blocks(&mut mesh, 0, 0);
        }
        Cornell::Glass => {
            sphere(&mut mesh, Vec3::new(0.3, -0.55, 0.2), 0.45, 3, 4, "glass");
            cuboid(
                &mut mesh,
                Mat4::from_translation(Vec3::new(-0.45, -0.5, -0.4))
                    * Mat4::from_scale(Vec3::new(0.3, 0.5, 0.3)),
                5,
                "metal",
            );
        }
    }
    let materials = vec![
        diffuse("white", 0.75),
        Material::new("red", Bsdf::diffuse(Rgb::new(0.65, 0.06, 0.05)).unwrap()),
        Material::new("green", Bsdf::diffuse(Rgb::new(0.12, 0.5, 0.1)).unwrap()),
        emitter("light", Rgb::new(1.0, 0.85, 0.6) * le),
        Material::new("glass", Bsdf::dielectric(1.5).unwrap()),
        Material::new(
            "metal",
            Bsdf::conductor(Rgb::new(0.9, 0.8, 0.6), 0.1).unwrap(),
        ),
    ];
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 3.6), Vec3::ZERO, Vec3::Y, 38.0);
    Scene::new(mesh, materials, vec![], camera).expect("valid Cornell box")
}

/// The Cornell box's tall and short blocks, with materials `tall` and `short`.
fn two_blocks(mesh: &mut TriangleMesh, tall: u32, short: u32) {
    cuboid(
        mesh,
        Mat4::from_translation(Vec3::new(-0.35, -0.4, -0.3))
            * Mat4::from_rotation_y(0.3)
            * Mat4::from_scale(Vec3::new(0.3, 0.6, 0.3)),
        tall,
        "tall",
    );
    cuboid(
        mesh,
        Mat4::from_translation(Vec3::new(0.4, -0.7, 0.3))
            * Mat4::from_rotation_y(-0.3)
            * Mat4::from_scale(Vec3::splat(0.3)),
        short,
        "short",
    );
}

/// The seed's last scene: no walls, a huge dim ceiling lamp (10×10, 33× the
/// side of the glass scene's light and 100× dimmer) over a floor with two
/// blocks. (With a 3×3 lamp NEE still wins; the lamp must fill most of the
/// sky for BSDF sampling to win clearly.)
pub fn huge_dim_light() -> Scene {
    let mut mesh = TriangleMesh::new();
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    quad(&mut mesh, -y, z * 3.0, x * 3.0, 0, "floor");
    let half = 5.0; // 33× the side (1100× the area) of the half-size 0.15 light
    let le = 1.6 / (4.0 * 0.15 * 0.15) / 100.0;
    quad(
        &mut mesh,
        Vec3::new(0.0, 0.98, 0.0),
        x * half,
        z * half,
        1,
        "light",
    );
    two_blocks(&mut mesh, 0, 2);
    let materials = vec![
        diffuse("white", 0.75),
        emitter("light", Rgb::new(1.0, 0.85, 0.6) * le),
        Material::new("red", Bsdf::diffuse(Rgb::new(0.65, 0.06, 0.05)).unwrap()),
    ];
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 3.6), Vec3::ZERO, Vec3::Y, 38.0);
    Scene::new(mesh, materials, vec![], camera).expect("valid scene")
}

pub fn settings(kind: IntegratorKind, size: u32, max_depth: u32, seed: u64) -> RenderSettings {
    RenderSettings {
        integrator: kind,
        width: size,
        height: size,
        max_depth,
        seed,
        threads: 0,
        light: Default::default(),
        sampler: Default::default(),
        rr_depth: lumis_integrators::DEFAULT_RR_DEPTH,
        rr_threshold: lumis_integrators::DEFAULT_RR_THRESHOLD,
    }
}

/// Renders `spp` passes.
pub fn render_spp(scene: &Scene, s: RenderSettings, spp: u32) -> Image {
    let cancel = AtomicBool::new(false);
    render(scene, &s, Budget::Spp(spp), &cancel, |_| {})
        .expect("render")
        .image
}

/// Renders with a renderer hook (e.g. to inject a bias) before the passes.
pub fn render_with(
    scene: &Scene,
    s: RenderSettings,
    spp: u32,
    hook: impl FnOnce(&mut Renderer<'_>),
) -> Image {
    let mut r = Renderer::new(scene, s).expect("renderer");
    hook(&mut r);
    for _ in 0..spp {
        r.render_pass();
    }
    r.image()
}

/// Block means (block × block pixels, per channel) of an image: `[block][channel]`.
pub fn block_means(image: &Image, block: u32) -> Vec<[f64; 3]> {
    let bw = image.width / block;
    let bh = image.height / block;
    let mut out = vec![[0.0f64; 3]; (bw * bh) as usize];
    for y in 0..bh * block {
        for x in 0..bw * block {
            let p = image.get(x, y);
            let o = &mut out[((y / block) * bw + x / block) as usize];
            for c in 0..3 {
                o[c] += p[c] as f64;
            }
        }
    }
    let n = (block * block) as f64;
    for o in &mut out {
        for v in o.iter_mut() {
            *v /= n;
        }
    }
    out
}

/// Mean and standard error of the mean, per block and channel, over
/// independent renders: `(mean, se)`.
pub fn block_stats(runs: &[Vec<[f64; 3]>]) -> Vec<([f64; 3], [f64; 3])> {
    let r = runs.len() as f64;
    (0..runs[0].len())
        .map(|b| {
            let mut mean = [0.0; 3];
            let mut se = [0.0; 3];
            for c in 0..3 {
                let m = runs.iter().map(|x| x[b][c]).sum::<f64>() / r;
                let var = runs.iter().map(|x| (x[b][c] - m).powi(2)).sum::<f64>() / (r - 1.0);
                mean[c] = m;
                se[c] = (var / r).sqrt();
            }
            (mean, se)
        })
        .collect()
}

/// Relative MSE of `image` against `reference`: mean of (x − r)² / (r² + 0.01)
/// over pixels and channels.
pub fn rel_mse(image: &Image, reference: &Image) -> f64 {
    let mut s = 0.0;
    for (a, b) in image.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (a, b) = (a[c] as f64, b[c] as f64);
            s += (a - b).powi(2) / (b * b + 0.01);
        }
    }
    s / (3 * image.pixels.len()) as f64
}

pub fn assert_finite(image: &Image, what: &str) {
    for (i, p) in image.pixels.iter().enumerate() {
        assert!(p.is_finite(), "{what}: pixel {i} is {p:?}");
        assert!(
            p.min_element() >= 0.0,
            "{what}: pixel {i} is negative {p:?}"
        );
    }
}

/// Per-block, per-channel statistics as [`block_stats`] returns them:
/// (mean, standard error of the mean).
pub type BlockStats = [([f64; 3], [f64; 3])];

/// The largest Welch |t| = |m_a − s·m_b| / √(se_a² + s²·se_b²) over blocks and
/// channels between `a` and `b` scaled by `s = scale_b`, with its block and
/// channel. Where both spreads are zero, means equal to 1e-6 relative give
/// t = 0 and different ones t = ∞.
pub fn max_block_t(a: &BlockStats, b: &BlockStats, scale_b: f64) -> (f64, usize, usize) {
    let mut worst = (0.0f64, 0, 0);
    for (i, ((ma, sa), (mb, sb))) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            let d = (ma[c] - mb[c] * scale_b).abs();
            let se = (sa[c] * sa[c] + sb[c] * sb[c] * scale_b * scale_b).sqrt();
            let t = if se > 0.0 {
                d / se
            } else if d <= 1e-6 * ma[c].abs().max((mb[c] * scale_b).abs()) {
                0.0
            } else {
                f64::INFINITY
            };
            if t > worst.0 {
                worst = (t, i, c);
            }
        }
    }
    worst
}

/// One of the generated scenes in `scenes/` (`cargo xtask scenes`), or `None`
/// with a printed note when it is absent.
pub fn load_generated(name: &str) -> Option<Scene> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(format!("{name}.gltf"));
    if !path.exists() {
        println!("note: {} is absent, skipped", path.display());
        return None;
    }
    Some(
        lumis_scene::load(&path, &lumis_scene::LoadOptions::default())
            .unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
}

/// Mean of the pixels' channel averages and the standard error of that mean
/// (pixels as independent samples: each is its own estimate).
///
/// The standard error is floored at 1e-5 of the mean: an estimator can be
/// exact per sample (NEE with cosine sampling of a lamp filling the sky of a
/// diffuse floor: every sample is ρ·L·F), and then the f32 rounding of the
/// film, not noise, is the only difference from an f64 expected value. A 2 %
/// bias is still 2000 floored standard errors.
pub fn mean_se(image: &Image) -> (f64, f64) {
    let v: Vec<f64> = image
        .pixels
        .iter()
        .map(|p| (p.x as f64 + p.y as f64 + p.z as f64) / 3.0)
        .collect();
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt().max(1e-5 * m.abs()))
}

/// Point form factor from a differential area to a parallel rectangle
/// `x × y` whose corner is straight above it at height `h`
/// (Howell's catalogue, C-11): F = 1/(2π)·[X/√(1+X²)·atan(Y/√(1+X²)) + Y/√(1+Y²)·atan(X/√(1+Y²))],
/// X = x/h, Y = y/h.
pub fn form_factor_corner(x: f64, y: f64, h: f64) -> f64 {
    let (a, b) = (x / h, y / h);
    let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * std::f64::consts::PI)
}

/// A diffuse floor (albedo `rho`) under a parallel square emitter of side `a`
/// (radiance `l`) centred at height `h`, seen straight down at the point below
/// the centre with a field of view of `yfov` radians. Returns the scene and
/// the exact radiance every pixel estimates at depth 2: at that point
/// E = π·L·F with F = 4·F_corner(a/2, a/2, h), so L_out = ρ/π·E = ρ·L·F. Only
/// paths of exactly 2 segments exist (D = 1 is black).
pub fn square_light_floor(a: f32, h: f32, l: f32, rho: f32, yfov: f32) -> (Scene, f64) {
    let mut mesh = TriangleMesh::new();
    quad(
        &mut mesh,
        Vec3::ZERO,
        Vec3::Z * 20.0,
        Vec3::X * 20.0,
        0,
        "floor",
    );
    quad(
        &mut mesh,
        Vec3::new(0.0, h, 0.0),
        Vec3::X * (a / 2.0),
        Vec3::Z * (a / 2.0),
        1,
        "light",
    );
    let materials = vec![diffuse("floor", rho), emitter("light", Rgb::splat(l))];
    let mut camera = Camera::look_at(Vec3::new(0.0, 0.5 * h, 0.0), Vec3::ZERO, Vec3::Z, 1.0);
    camera.yfov = yfov;
    let scene = Scene::new(mesh, materials, vec![], camera).unwrap();
    let f = 4.0 * form_factor_corner(a as f64 / 2.0, a as f64 / 2.0, h as f64);
    (scene, rho as f64 * l as f64 * f)
}

/// A closed diffuse box of albedo ρ whose walls emit L_e, seen from inside:
/// radiance L_e/(1 − ρ) everywhere at unbounded depth, L_e·(1 − ρ^D)/(1 − ρ)
/// at depth D. Every estimator's mean is within its standard error here:
/// near each edge a wall sees its neighbour edge-on, which the light sampler
/// samples as a spherical triangle in f64 (`lumis_lights::MIN_PLANE_DISTANCE`);
/// by area, as before, NEE's mean over 64 renders (32², 16 spp) ranged from
/// 1.4 % low to 27 % high, against ±0.5 % now.
pub fn furnace_box(albedo: f32, le: f32) -> Scene {
    let mut mesh = TriangleMesh::new();
    cuboid(
        &mut mesh,
        Mat4::from_scale(Vec3::new(1.0, 0.7, 1.3)),
        0,
        "box",
    );
    let mut m = Material::new("wall", Bsdf::diffuse(Rgb::splat(albedo)).unwrap());
    m.emission = Rgb::splat(le);
    let camera = Camera::look_at(
        Vec3::new(0.2, 0.1, 0.3),
        Vec3::new(-1.0, -0.3, -0.4),
        Vec3::Y,
        90.0,
    );
    Scene::new(mesh, vec![m], vec![], camera).unwrap()
}
