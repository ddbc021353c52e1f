//! One-off measurements printed as a table: build time and memory per obvhs
//! preset, traversal speed per preset, and our traversal vs raw obvhs.
//! `cargo bench -p lumis-geometry --bench study`.

mod common;

use common::*;
use lumis_geometry::{Accel, Ray};
use obvhs::BvhBuildParams;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::Instant;

struct Counting;
static CUR: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        let c = CUR.fetch_add(l.size(), Relaxed) + l.size();
        PEAK.fetch_max(c, Relaxed);
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        CUR.fetch_sub(l.size(), Relaxed);
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static A: Counting = Counting;

fn mrays(n: usize, f: impl Fn() -> usize) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut hits = 0;
    for _ in 0..3 {
        let t = thread_cpu_secs();
        hits = std::hint::black_box(f());
        best = best.min(thread_cpu_secs() - t);
    }
    (n as f64 / best / 1e6, hits)
}

fn study(name: &str, mesh: &lumis_geometry::TriangleMesh, presets: &[(&str, BvhBuildParams)]) {
    let cam = camera_rays(mesh, 384);
    let inc = incoherent_rays(mesh, 150_000, 1);
    println!("\n== {name}: {} triangles ==", mesh.len());
    println!(
        "preset      build_s  peak_build_MB  accel_MB  slots   cam_Mr/s  inc_Mr/s  inc_any_Mr/s"
    );
    for (pname, params) in presets {
        let before = CUR.load(Relaxed);
        PEAK.store(before, Relaxed);
        let t = Instant::now();
        let accel = Accel::build_with_params(mesh, *params);
        let bt = t.elapsed().as_secs_f64();
        let peak = PEAK.load(Relaxed) - before;
        let (c, _) = mrays(cam.len(), || count_hits(&accel, &cam));
        let (i, _) = mrays(inc.len(), || count_hits(&accel, &inc));
        let (ia, _) = mrays(inc.len(), || count_occluded(&accel, &inc));
        println!(
            "{pname:<11} {bt:>7.3}  {:>13.1}  {:>8.1}  {:>7}  {c:>8.3}  {i:>8.3}  {ia:>8.3}",
            peak as f64 / 1e6,
            accel.memory_bytes() as f64 / 1e6,
            accel.num_slots(),
        );
    }
}

/// CPU time of the calling thread, in seconds (immune to time spent by other
/// processes while this thread is descheduled).
fn thread_cpu_secs() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: valid pointer to a timespec; the clock id is supported on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Interleaves two measurements round by round so that both see the same
/// machine load; best of `rounds` each.
fn paired(
    n: usize,
    rounds: usize,
    a: impl Fn() -> usize,
    b: impl Fn() -> usize,
) -> (f64, f64, usize, usize) {
    let (mut ta, mut tb) = (f64::INFINITY, f64::INFINITY);
    let (mut ha, mut hb) = (0, 0);
    for _ in 0..rounds {
        let t = thread_cpu_secs();
        ha = std::hint::black_box(a());
        ta = ta.min(thread_cpu_secs() - t);
        let t = thread_cpu_secs();
        hb = std::hint::black_box(b());
        tb = tb.min(thread_cpu_secs() - t);
    }
    (n as f64 / ta / 1e6, n as f64 / tb / 1e6, ha, hb)
}

fn ratio(name: &str, mesh: &lumis_geometry::TriangleMesh, params: BvhBuildParams) {
    let accel = Accel::build_with_params(mesh, params);
    let raw = RawObvhs::build(mesh, params);
    println!(
        "\n{name}: Accel {:.1} MB ({} nodes x 96 B, {} leaf slots x 48 B), built in {:.3} s",
        accel.memory_bytes() as f64 / 1e6,
        accel.num_nodes(),
        accel.num_slots(),
        accel.build_time().as_secs_f64()
    );
    let cam = camera_rays(mesh, 384);
    let inc = incoherent_rays(mesh, 150_000, 1);
    println!(
        "\n== {name}: ours vs raw obvhs (1 thread, Mrays/s of thread CPU time, best of 7 interleaved) =="
    );
    let sets: [(&str, &Vec<Ray>); 2] = [("camera", &cam), ("incoherent", &inc)];
    for (sname, rays) in sets {
        let (ours, theirs, h1, h2) = paired(
            rays.len(),
            7,
            || count_hits(&accel, rays),
            || raw.count_hits(rays),
        );
        println!(
            "closest {sname:<10} ours {ours:>7.3}  raw {theirs:>7.3}  raw/ours time ratio {:.3}  (hits {h1} vs {h2})",
            theirs / ours
        );
        let (ours, theirs, h1, h2) = paired(
            rays.len(),
            7,
            || count_occluded(&accel, rays),
            || raw.count_occluded(rays),
        );
        println!(
            "anyhit  {sname:<10} ours {ours:>7.3}  raw {theirs:>7.3}  raw/ours time ratio {:.3}  (hits {h1} vs {h2})",
            theirs / ours
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    // "lumis" is what `Accel::build` uses: `slow` lightened for large meshes
    // (the same as `slow` below `LARGE_MESH_TRIANGLES`).
    let presets = |triangles: usize| {
        [
            ("medium", BvhBuildParams::medium_build()),
            ("slow", BvhBuildParams::slow_build()),
            ("lumis", lumis_geometry::default_build_params(triangles)),
            ("very_slow", BvhBuildParams::very_slow_build()),
        ]
    };
    let only_ratio = std::env::var("STUDY_RATIO_ONLY").is_ok();
    if let Some(b) = bunny() {
        if !only_ratio {
            study("bunny", &b, &presets(b.len()));
        }
        ratio("bunny", &b, lumis_geometry::default_build_params(b.len()));
    }
    let big = big();
    if !only_ratio {
        study("bumpy sphere", &big, &presets(big.len()));
    }
    ratio(
        "bumpy sphere",
        &big,
        lumis_geometry::default_build_params(big.len()),
    );
}
