//! `cargo xtask bench`: speed and memory of every generated scene and of a
//! generated 1 M-triangle scene (a Cornell box holding a finely tessellated
//! sphere).
//!
//! Each scene runs in its own child process (`xtask bench-one`, hidden) so
//! that its peak memory (`VmHWM`) and resident set after loading (`VmRSS`)
//! are its own. Per scene it reports
//! - load time, split into parse (+ validation), BVH build and light tables;
//! - resident bytes after loading and the peak during loading, per triangle;
//! - a render (MIS, `--width`², `--spp`, depth `--depth`, `--threads`):
//!   samples/s and Mrays/s of all rays traced;
//! - traversal alone, one thread, per ray kind: coherent camera rays
//!   (closest hit), incoherent rays from random surface points in uniform
//!   directions (closest hit) and shadow rays between random surface points
//!   (any hit), in Mrays/s of thread CPU time, the median of `--reps` runs.
//!
//! Wall-clock figures on a shared machine are noisy: compare builds by
//! running them interleaved (A B A B) and quoting medians or ratios.

use crate::engine;
use anyhow::{Context, Result, anyhow, bail};
use glam::Vec2;
use lumis_geometry::{Accel, Ray, TriangleMesh, spawn_ray, spawn_ray_to};
use lumis_integrators::{Budget, IntegratorKind, RenderSettings, render};
use lumis_sampling::rng::Pcg32;
use lumis_sampling::triangle::sample_triangle_barycentric;
use lumis_sampling::warp::square_to_uniform_sphere;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Options of `cargo xtask bench`.
#[derive(Clone, Debug)]
pub struct BenchArgs {
    pub width: u32,
    pub spp: u32,
    pub depth: u32,
    pub threads: usize,
    pub reps: usize,
    /// Only these scenes (file stems; `big` is the 1 M-triangle one).
    pub scenes: Vec<String>,
    /// Where the JSON goes.
    pub out: PathBuf,
    /// Latitude bands of the big sphere (triangles ≈ 4·rings²).
    pub big_rings: u32,
}

/// One scene's figures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    pub scene: String,
    pub triangles: usize,
    pub isa: String,
    pub load_s: f64,
    pub parse_s: f64,
    pub bvh_s: f64,
    pub lights_s: f64,
    /// VmRSS after loading minus before, per triangle.
    pub resident_bytes_per_tri: Option<f64>,
    /// VmHWM (peak) after loading minus VmRSS before, per triangle.
    pub peak_load_bytes_per_tri: Option<f64>,
    pub peak_rss_mb: Option<f64>,
    pub accel_bytes_per_tri: f64,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub threads: usize,
    pub render_s: f64,
    pub samples_per_s: f64,
    pub mrays_per_s: f64,
    pub rays_camera: u64,
    pub rays_extension: u64,
    pub rays_shadow: u64,
    /// Traversal only, one thread (Mrays/s of thread CPU time, median).
    pub trace_camera_mrays: f64,
    pub trace_incoherent_mrays: f64,
    pub trace_shadow_mrays: f64,
}

/// `VmRSS` / `VmHWM` of this process in bytes (Linux; `None` elsewhere).
fn proc_status(key: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// CPU time of the calling thread, in seconds (robust to other processes).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Median Mrays/s (thread CPU time) of `reps` passes of `f` over `rays`.
fn trace_rate(rays: &[Ray], reps: usize, f: impl Fn(&Ray) -> bool) -> f64 {
    let mut rates: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t = thread_cpu_s();
            let n = rays.iter().filter(|r| f(r)).count();
            std::hint::black_box(n);
            rays.len() as f64 / (thread_cpu_s() - t).max(1e-9) / 1e6
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    rates[rates.len() / 2]
}

fn surface_point(mesh: &TriangleMesh, rng: &mut Pcg32) -> (glam::Vec3, glam::Vec3, glam::Vec3) {
    let prim = rng.next_u32() % mesh.len() as u32;
    mesh.point_on(prim, sample_triangle_barycentric(rng.next_2d()))
}

/// The three ray sets of the traversal benchmark.
fn ray_sets(scene: &lumis_scene::Scene, n: usize) -> [Vec<Ray>; 3] {
    let mesh = &scene.mesh;
    let cam = &scene.camera;
    let res = (n as f64).sqrt() as u32;
    let mut camera = Vec::with_capacity((res * res) as usize);
    for y in 0..res {
        for x in 0..res {
            let ndc = Vec2::new(
                2.0 * (x as f32 + 0.5) / res as f32 - 1.0,
                1.0 - 2.0 * (y as f32 + 0.5) / res as f32,
            );
            camera.push(Ray::new(
                cam.position,
                cam.ray_direction(ndc, 1.0).normalize(),
            ));
        }
    }
    let mut rng = Pcg32::new(12, 0);
    let incoherent = (0..n)
        .map(|_| {
            let (p, e, ng) = surface_point(mesh, &mut rng);
            spawn_ray(p, e, ng, square_to_uniform_sphere(rng.next_2d()))
        })
        .collect();
    let shadow = (0..n)
        .map(|_| {
            let (p, e, ng) = surface_point(mesh, &mut rng);
            let (q, eq, nq) = surface_point(mesh, &mut rng);
            spawn_ray_to(p, e, ng, q, eq, nq)
        })
        .collect();
    [camera, incoherent, shadow]
}

/// The child process: measure one scene, print its [`Row`] as JSON.
pub fn run_one(path: &Path, a: &BenchArgs) -> Result<()> {
    let rss0 = proc_status("VmRSS:");
    let t = Instant::now();
    let scene = engine::load_scene(path)?;
    let load_s = t.elapsed().as_secs_f64();
    let rss1 = proc_status("VmRSS:");
    let hwm1 = proc_status("VmHWM:");
    let tris = scene.mesh.len();
    let per_tri = |a: Option<f64>, b: Option<f64>| Some((a? - b?) / tris as f64);
    let height = engine::height_for(&scene, a.width);
    let settings = RenderSettings {
        integrator: IntegratorKind::Mis,
        width: a.width,
        height,
        max_depth: a.depth,
        seed: 1,
        threads: a.threads,
        ..RenderSettings::default()
    };
    let cancel = AtomicBool::new(false);
    let r = render(&scene, &settings, Budget::Spp(a.spp), &cancel, |_| {})
        .map_err(|e| anyhow!("render failed: {e}"))?;
    let render_s = r.elapsed.as_secs_f64();
    let samples = a.width as f64 * height as f64 * r.spp as f64;
    let [camera, incoherent, shadow] = ray_sets(&scene, 65_536);
    let accel: &Accel = &scene.accel;
    let row = Row {
        scene: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        triangles: tris,
        isa: accel.isa().name().to_string(),
        load_s,
        parse_s: scene.timings.parse.as_secs_f64(),
        bvh_s: scene.timings.bvh.as_secs_f64(),
        lights_s: scene.timings.lights.as_secs_f64(),
        resident_bytes_per_tri: per_tri(rss1, rss0),
        peak_load_bytes_per_tri: per_tri(hwm1, rss0),
        peak_rss_mb: proc_status("VmHWM:").map(|b| b / 1048576.0),
        accel_bytes_per_tri: accel.memory_bytes() as f64 / tris as f64,
        width: a.width,
        height,
        spp: r.spp,
        threads: a.threads,
        render_s,
        samples_per_s: samples / render_s.max(1e-9),
        mrays_per_s: r.counts.total() as f64 / render_s.max(1e-9) / 1e6,
        rays_camera: r.counts.camera,
        rays_extension: r.counts.extension,
        rays_shadow: r.counts.shadow,
        trace_camera_mrays: trace_rate(&camera, a.reps, |r| accel.intersect(r).is_some()),
        trace_incoherent_mrays: trace_rate(&incoherent, a.reps, |r| accel.intersect(r).is_some()),
        trace_shadow_mrays: trace_rate(&shadow, a.reps, |r| accel.occluded(r)),
    };
    println!("{}", serde_json::to_string(&row)?);
    Ok(())
}

/// Writes the 1 M-triangle scene (once per size) and returns its path.
fn big_scene(rings: u32) -> Result<PathBuf> {
    let dir = crate::workspace_root().join("target/xtask/bench");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let segments = 2 * rings;
    let tris = 2 * segments * (rings - 1);
    let path = dir.join(format!("cornell-sphere-{tris}.gltf"));
    if !path.exists() {
        crate::scenes::cornell_big_sphere(rings, segments).write(
            &path,
            &format!("Cornell box holding a {tris}-triangle diffuse sphere (xtask bench)"),
        )?;
    }
    Ok(path)
}

fn child_args(a: &BenchArgs) -> Vec<String> {
    vec![
        "--width".into(),
        a.width.to_string(),
        "--spp".into(),
        a.spp.to_string(),
        "--depth".into(),
        a.depth.to_string(),
        "--threads".into(),
        a.threads.to_string(),
        "--reps".into(),
        a.reps.to_string(),
    ]
}

/// The parent: every scene in a child process, then the table and the JSON.
pub fn run(a: &BenchArgs) -> Result<()> {
    let mut files = engine::scene_files(&engine::scenes_dir())?;
    let want = |n: &str| a.scenes.is_empty() || a.scenes.iter().any(|s| s == n);
    files.retain(|(n, _)| want(n));
    if want("big") {
        files.push(("big".into(), big_scene(a.big_rings)?));
    }
    if files.is_empty() {
        bail!("no scene selected");
    }
    let exe = std::env::current_exe().context("locating the xtask binary")?;
    let mut rows = Vec::new();
    for (name, path) in &files {
        eprintln!("bench: {name} ...");
        let out = std::process::Command::new(&exe)
            .arg("bench-one")
            .arg(path)
            .args(child_args(a))
            .output()
            .with_context(|| format!("running the benchmark of {}", path.display()))?;
        if !out.status.success() {
            bail!(
                "benchmark of {} failed: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let line = String::from_utf8_lossy(&out.stdout);
        let row: Row = serde_json::from_str(line.trim())
            .with_context(|| format!("reading the figures of {}", path.display()))?;
        rows.push(row);
    }
    println!("{}", table(&rows));
    if let Some(dir) = a.out.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    crate::write_whole(&a.out, serde_json::to_string_pretty(&rows)?)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}

fn opt(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{v:.0}"))
}

/// The Markdown table the README quotes.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| scene | triangles | load s (parse / BVH / lights) | B/tri resident / peak | samples/s | Mrays/s | trace Mrays/s 1 thread: camera / incoherent / shadow |\n|---|---:|---|---|---:|---:|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.3} ({:.3} / {:.3} / {:.3}) | {} / {} | {:.2e} | {:.2} | {:.2} / {:.2} / {:.2} |\n",
            r.scene,
            r.triangles,
            r.load_s,
            r.parse_s,
            r.bvh_s,
            r.lights_s,
            opt(r.resident_bytes_per_tri),
            opt(r.peak_load_bytes_per_tri),
            r.samples_per_s,
            r.mrays_per_s,
            r.trace_camera_mrays,
            r.trace_incoherent_mrays,
            r.trace_shadow_mrays,
        );
    }
    s
}
