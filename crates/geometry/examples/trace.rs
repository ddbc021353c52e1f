//! Traversal timing on a 1.3 M-triangle bumpy sphere (one thread, thread CPU
//! time): `cargo run --release -p lumis-geometry --example trace`.
//! `TRACE_PRESET=fast|medium|slow|very_slow` (default: lumis's own
//! settings, `default_build_params`), `TRACE_REPS=n`, `TRACE_SUB=n`.
//! `TRACE_DUMP=prefix` also writes the mesh (`prefix.tris.f32`: nine
//! little-endian `f32` per triangle) and the two ray sets
//! (`prefix.incoherent.f32`, `prefix.camera.f32`: origin, direction, `t_max`,
//! seven `f32` per ray), so another ray tracer can be timed on the very same
//! triangles and rays.
use glam::Vec3;
use lumis_geometry::test_util::bumpy_sphere;
use lumis_geometry::{Accel, Ray, TriangleMesh, spawn_ray};
use lumis_sampling::rng::Pcg32;
use lumis_sampling::triangle::sample_triangle_barycentric;
use lumis_sampling::warp::square_to_uniform_sphere;
use obvhs::BvhBuildParams;
use std::time::Instant;

fn thread_cpu_secs() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: valid out-pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn incoherent(mesh: &TriangleMesh, n: usize) -> Vec<Ray> {
    let mut rng = Pcg32::new(1, 0);
    (0..n)
        .map(|_| {
            let prim = rng.next_u32() % mesh.len() as u32;
            let (p, e, ng) = mesh.point_on(prim, sample_triangle_barycentric(rng.next_2d()));
            spawn_ray(p, e, ng, square_to_uniform_sphere(rng.next_2d()))
        })
        .collect()
}

fn camera(mesh: &TriangleMesh, res: u32) -> Vec<Ray> {
    let (lo, hi) = mesh.bounds();
    let c = 0.5 * (lo + hi);
    let r = 0.5 * (hi - lo).length();
    let tan = (20f32).to_radians().tan();
    let eye = c + Vec3::new(0.0, 0.0, r / (20f32).to_radians().sin());
    let mut rays = Vec::new();
    for y in 0..res {
        for x in 0..res {
            let sx = (2.0 * (x as f32 + 0.5) / res as f32 - 1.0) * tan;
            let sy = (1.0 - 2.0 * (y as f32 + 0.5) / res as f32) * tan;
            rays.push(Ray::new(eye, Vec3::new(sx, sy, -1.0).normalize()));
        }
    }
    rays
}

/// Writes `values` as little-endian `f32` to `path` (a temporary file, then
/// a rename, so an interrupted dump leaves no half file).
fn write_f32s(path: &str, values: impl Iterator<Item = f32>) {
    let bytes: Vec<u8> = values.flat_map(f32::to_le_bytes).collect();
    let tmp = format!("{path}.tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .unwrap_or_else(|e| {
            eprintln!("error: cannot write {path}: {e}");
            std::process::exit(1)
        });
    eprintln!("wrote {path}");
}

/// The `TRACE_DUMP` files (module docs).
fn dump(prefix: &str, mesh: &TriangleMesh, inc: &[Ray], cam: &[Ray]) {
    let tris = (0..mesh.len() as u32)
        .flat_map(|p| mesh.vertices(p))
        .flat_map(|v| v.to_array());
    write_f32s(&format!("{prefix}.tris.f32"), tris);
    let row = |r: &Ray| {
        let (o, d) = (r.origin, r.dir);
        [o.x, o.y, o.z, d.x, d.y, d.z, r.t_max]
    };
    write_f32s(
        &format!("{prefix}.incoherent.f32"),
        inc.iter().flat_map(row),
    );
    write_f32s(&format!("{prefix}.camera.f32"), cam.iter().flat_map(row));
}

fn main() {
    let reps: usize = std::env::var("TRACE_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    // `TRACE_SUB=n`: icosphere subdivisions (8: 1.3 M triangles, 4: 5 k, which
    // fit in the L2 cache and show the traversal's compute cost alone).
    let sub = std::env::var("TRACE_SUB")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(8);
    let mesh = bumpy_sphere(sub, 0.08);
    let params = match std::env::var("TRACE_PRESET").as_deref() {
        Ok("medium") => BvhBuildParams::medium_build(),
        Ok("slow") => BvhBuildParams::slow_build(),
        Ok("very_slow") => BvhBuildParams::very_slow_build(),
        Ok("fast") => BvhBuildParams::fast_build(),
        _ => lumis_geometry::default_build_params(mesh.len()),
    };
    let t = Instant::now();
    let accel = Accel::build_with_params(&mesh, params);
    eprintln!(
        "{} tris, build {:.2} s, {} nodes, {} slots, {:.1} MB, isa {}",
        mesh.len(),
        t.elapsed().as_secs_f64(),
        accel.num_nodes(),
        accel.num_slots(),
        accel.memory_bytes() as f64 / 1e6,
        accel.isa().name()
    );
    let inc = incoherent(&mesh, 100_000);
    let cam = camera(&mesh, 256);
    if let Ok(prefix) = std::env::var("TRACE_DUMP") {
        dump(&prefix, &mesh, &inc, &cam);
    }
    // A checksum of every closest hit (triangle and the bits of t), to check
    // that a traversal change returns the same hits.
    let sum = inc.iter().chain(&cam).fold(0u64, |s, r| {
        let h = accel
            .intersect(r)
            .map_or(0, |h| (h.prim as u64) << 32 | h.t.to_bits() as u64);
        s.rotate_left(5) ^ h.wrapping_mul(0x9e37_79b9_7f4a_7c15)
    });
    eprintln!("closest-hit checksum {sum:016x}");
    for _ in 0..reps {
        let t = thread_cpu_secs();
        let h = inc.iter().filter(|r| accel.intersect(r).is_some()).count();
        let ti = thread_cpu_secs() - t;
        let t = thread_cpu_secs();
        let o = inc.iter().filter(|r| accel.occluded(r)).count();
        let to = thread_cpu_secs() - t;
        let t = thread_cpu_secs();
        let c = cam.iter().filter(|r| accel.intersect(r).is_some()).count();
        let tc = thread_cpu_secs() - t;
        println!(
            "incoherent closest {:.3}  any {:.3}  camera {:.3} Mrays/s  (hits {h} {o} {c})",
            inc.len() as f64 / ti / 1e6,
            inc.len() as f64 / to / 1e6,
            cam.len() as f64 / tc / 1e6
        );
    }
}
