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
//! running them interleaved and quoting ratios. `--against OTHER_XTASK`
//! does that: each round runs every scene in this build and in the other
//! (the order alternating between rounds, A B then B A), and the report adds,
//! per scene, the median and range of the rounds' ratios this build / that
//! one. Both builds measure the same scene files, this workspace's.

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
    /// Another build's xtask binary to run interleaved with this one.
    pub against: Option<PathBuf>,
    /// Rounds over all scenes (≥ 1).
    pub rounds: usize,
}

/// One scene's figures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// Which build measured it: `this`, or `against` (the `--against`
    /// binary). Filled in by the parent; absent from a child's line.
    #[serde(default)]
    pub build: String,
    /// The round (0-based) it was measured in.
    #[serde(default)]
    pub round: usize,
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
    let rates: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t = thread_cpu_s();
            let n = rays.iter().filter(|r| f(r)).count();
            std::hint::black_box(n);
            rays.len() as f64 / (thread_cpu_s() - t).max(1e-9) / 1e6
        })
        .collect();
    median_range(&rates).0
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
        build: String::new(),
        round: 0,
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

/// Runs `exe bench-one` on one scene and reads its row.
fn run_child(exe: &Path, path: &Path, a: &BenchArgs) -> Result<Row> {
    let out = std::process::Command::new(exe)
        .arg("bench-one")
        .arg(path)
        .args(child_args(a))
        .output()
        .with_context(|| format!("running {} bench-one on {}", exe.display(), path.display()))?;
    if !out.status.success() {
        bail!(
            "benchmark of {} by {} failed: {}",
            path.display(),
            exe.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let line = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(line.trim()).with_context(|| {
        format!(
            "reading the figures of {} from {}",
            path.display(),
            exe.display()
        )
    })
}

/// The parent: every scene in a child process (in each build, each round),
/// then the tables and the JSON (every row measured).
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
    let this = std::env::current_exe().context("locating the xtask binary")?;
    let mut builds = vec![("this", this)];
    if let Some(other) = &a.against {
        if !other.is_file() {
            bail!(
                "--against {}: no such binary (build it with `cargo build --release -p xtask` in that tree)",
                other.display()
            );
        }
        builds.push(("against", other.clone()));
    }
    let mut rows = Vec::new();
    for round in 0..a.rounds {
        for (name, path) in &files {
            for k in 0..builds.len() {
                // Round r starts with build r mod 2: A B, then B A.
                let (build, exe) = &builds[(k + round) % builds.len()];
                eprintln!(
                    "bench: round {} of {}, {name}, {build} ...",
                    round + 1,
                    a.rounds
                );
                let mut row = run_child(exe, path, a)?;
                row.build = build.to_string();
                row.round = round;
                rows.push(row);
            }
        }
    }
    let of =
        |build: &str| -> Vec<Row> { rows.iter().filter(|r| r.build == build).cloned().collect() };
    println!("{}", table(&median_rows(&of("this"))));
    if a.against.is_some() {
        println!("{}", ab_table(&of("this"), &of("against")));
    }
    if let Some(dir) = a.out.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    crate::write_whole(&a.out, serde_json::to_string_pretty(&rows)?)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}

/// Per scene (in first-seen order), the row of the round with the median
/// samples/s (the lower middle for an even count): one whole measurement,
/// not a mix of rounds.
pub fn median_rows(rows: &[Row]) -> Vec<Row> {
    scene_order(rows)
        .iter()
        .map(|s| {
            let mut of: Vec<&Row> = rows.iter().filter(|r| r.scene == *s).collect();
            of.sort_by(|a, b| a.samples_per_s.total_cmp(&b.samples_per_s));
            of[(of.len() - 1) / 2].clone()
        })
        .collect()
}

/// The scenes of `rows`, each once, in first-seen order.
fn scene_order(rows: &[Row]) -> Vec<&str> {
    let mut scenes: Vec<&str> = Vec::new();
    for r in rows {
        if !scenes.contains(&r.scene.as_str()) {
            scenes.push(&r.scene);
        }
    }
    scenes
}

/// Median, smallest and largest of `x` (empty: NaNs). The median of an even
/// count is the mean of the two middle values.
pub fn median_range(x: &[f64]) -> (f64, f64, f64) {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => (f64::NAN, f64::NAN, f64::NAN),
        n => {
            let m = if n % 2 == 1 {
                v[n / 2]
            } else {
                0.5 * (v[n / 2 - 1] + v[n / 2])
            };
            (m, v[0], v[n - 1])
        }
    }
}

/// The A/B table: per scene, this build's figure over the other's in the
/// same round, as the median of the rounds' ratios and their range.
/// Rates (samples/s, Mrays/s) above 1 and load time below 1 mean this build
/// is faster.
pub fn ab_table(this: &[Row], against: &[Row]) -> String {
    let mut s = String::from(
        "this build / against, per round (median, range):\n\n| scene | rounds | samples/s | load s | trace camera | trace incoherent | trace shadow |\n|---|---:|---|---|---|---|---|\n",
    );
    for scene in scene_order(this) {
        let pairs: Vec<(&Row, &Row)> = this
            .iter()
            .filter(|r| r.scene == scene)
            .filter_map(|a| {
                against
                    .iter()
                    .find(|b| b.scene == scene && b.round == a.round)
                    .map(|b| (a, b))
            })
            .collect();
        let cell = |f: fn(&Row) -> f64| {
            let ratios: Vec<f64> = pairs.iter().map(|(a, b)| f(a) / f(b)).collect();
            let (m, lo, hi) = median_range(&ratios);
            format!("{m:.3} ({lo:.3}–{hi:.3})")
        };
        s += &format!(
            "| {scene} | {} | {} | {} | {} | {} | {} |\n",
            pairs.len(),
            cell(|r| r.samples_per_s),
            cell(|r| r.load_s),
            cell(|r| r.trace_camera_mrays),
            cell(|r| r.trace_incoherent_mrays),
            cell(|r| r.trace_shadow_mrays),
        );
    }
    s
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

#[cfg(test)]
mod tests {
    use super::*;

    fn row(scene: &str, round: usize, samples_per_s: f64, load_s: f64) -> Row {
        let line = format!(
            r#"{{"scene": "{scene}", "triangles": 1, "isa": "avx2", "load_s": {load_s},
              "parse_s": 0, "bvh_s": 0, "lights_s": 0, "resident_bytes_per_tri": null,
              "peak_load_bytes_per_tri": null, "peak_rss_mb": null, "accel_bytes_per_tri": 1,
              "width": 1, "height": 1, "spp": 1, "threads": 1, "render_s": 1,
              "samples_per_s": {samples_per_s}, "mrays_per_s": 1, "rays_camera": 1,
              "rays_extension": 0, "rays_shadow": 0, "trace_camera_mrays": 2,
              "trace_incoherent_mrays": 1, "trace_shadow_mrays": 1}}"#
        );
        // A child's line carries no build or round (and an older build's
        // never did): they default, and the parent fills them in.
        let mut r: Row = serde_json::from_str(&line).unwrap();
        assert_eq!((r.build.as_str(), r.round), ("", 0));
        r.round = round;
        r
    }

    #[test]
    fn median_range_of_odd_even_and_empty_counts() {
        assert_eq!(median_range(&[3.0, 1.0, 2.0]), (2.0, 1.0, 3.0));
        assert_eq!(median_range(&[4.0, 1.0, 2.0, 3.0]), (2.5, 1.0, 4.0));
        assert!(median_range(&[]).0.is_nan());
    }

    #[test]
    fn median_rows_keep_one_whole_round_per_scene() {
        let rows = [
            row("a", 0, 10.0, 1.0),
            row("b", 0, 5.0, 9.0),
            row("a", 1, 30.0, 2.0),
            row("a", 2, 20.0, 3.0),
        ];
        let m = median_rows(&rows);
        assert_eq!(m.len(), 2);
        assert_eq!(
            (m[0].scene.as_str(), m[0].round, m[0].load_s),
            ("a", 2, 3.0)
        );
        assert_eq!((m[1].scene.as_str(), m[1].round), ("b", 0));
    }

    #[test]
    fn ab_table_pairs_rows_of_the_same_round() {
        let this = [row("a", 0, 20.0, 1.0), row("a", 1, 30.0, 1.0)];
        // Round 1 of the other build is listed first: pairing is by round.
        let against = [row("a", 1, 10.0, 2.0), row("a", 0, 10.0, 4.0)];
        let t = ab_table(&this, &against);
        let line = t.lines().find(|l| l.starts_with("| a |")).unwrap();
        // samples/s ratios 2 and 3; load ratios 1/4 and 1/2.
        assert!(
            line.contains("| 2 | 2.500 (2.000–3.000) | 0.375 (0.250–0.500) |"),
            "{line}"
        );
        assert!(line.contains("| 1.000 (1.000–1.000) |"), "{line}");
    }
}
