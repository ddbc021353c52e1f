//! Criterion benchmarks: BVH build, closest-hit and any-hit throughput on
//! coherent camera rays and incoherent bounce rays, 1 and 2 threads, on the
//! Stanford bunny (27,864 triangles) and a 1.31M-triangle bumpy sphere.
//!
//! `cargo bench -p lumis-geometry --bench bvh -- --warm-up-time 1 --measurement-time 3`

mod common;

use common::*;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lumis_geometry::{Accel, Ray, TriangleMesh};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Duration;

fn scenes() -> Vec<(&'static str, TriangleMesh)> {
    let mut s = Vec::new();
    if let Some(b) = bunny() {
        s.push(("bunny", b));
    }
    s.push(("sphere1M", big()));
    s
}

fn bench_build(c: &mut Criterion) {
    let mut g = c.benchmark_group("build");
    g.sample_size(10);
    for (name, mesh) in scenes() {
        g.throughput(Throughput::Elements(mesh.len() as u64));
        g.bench_function(name, |b| b.iter(|| black_box(Accel::build(&mesh))));
    }
    g.finish();
}

fn par_count(pool: &rayon::ThreadPool, rays: &[Ray], f: impl Fn(&Ray) -> bool + Sync) -> usize {
    pool.install(|| {
        rays.par_chunks(512)
            .map(|c| c.iter().filter(|r| f(r)).count())
            .sum()
    })
}

fn bench_traversal(c: &mut Criterion) {
    let pools: Vec<(usize, rayon::ThreadPool)> = [1, 2]
        .iter()
        .map(|&n| {
            (
                n,
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .unwrap(),
            )
        })
        .collect();
    for (name, mesh) in scenes() {
        let accel = Accel::build(&mesh);
        let sets = [
            ("camera", camera_rays(&mesh, 256)),
            ("incoherent", incoherent_rays(&mesh, 65_536, 1)),
        ];
        for (query, closest) in [("closest", true), ("anyhit", false)] {
            let mut g = c.benchmark_group(format!("{query}/{name}"));
            g.sample_size(10);
            for (set, rays) in &sets {
                g.throughput(Throughput::Elements(rays.len() as u64));
                for (threads, pool) in &pools {
                    g.bench_with_input(
                        BenchmarkId::new(*set, format!("{threads}t")),
                        rays,
                        |b, rays| {
                            b.iter(|| {
                                if closest {
                                    par_count(pool, rays, |r| accel.intersect(r).is_some())
                                } else {
                                    par_count(pool, rays, |r| accel.occluded(r))
                                }
                            })
                        },
                    );
                }
            }
            g.finish();
        }
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = bench_build, bench_traversal }
criterion_main!(benches);
