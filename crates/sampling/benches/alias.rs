//! Alias table construction (n = 10^3, 10^6) and sampling throughput.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lumis_sampling::alias::AliasTable;
use lumis_sampling::rng::Pcg32;
use std::hint::black_box;

fn weights(n: usize) -> Vec<f64> {
    let mut rng = Pcg32::new(1, 2);
    (0..n)
        .map(|i| {
            if i % 5 == 0 {
                0.0
            } else {
                f64::from(rng.next_f32()) * 100.0
            }
        })
        .collect()
}

fn build(c: &mut Criterion) {
    let mut group = c.benchmark_group("alias_build");
    for n in [1_000usize, 1_000_000] {
        let w = weights(n);
        group.throughput(Throughput::Elements(n as u64));
        if n >= 1_000_000 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::from_parameter(n), &w, |b, w| {
            b.iter(|| AliasTable::new(black_box(w)).unwrap());
        });
    }
    group.finish();
}

/// Samples per iteration; the uniforms are drawn beforehand so the
/// benchmark measures the table, not the generator.
const BATCH: usize = 4096;

fn sample(c: &mut Criterion) {
    let mut group = c.benchmark_group("alias_sample");
    group.throughput(Throughput::Elements(BATCH as u64));
    let mut rng = Pcg32::new(3, 4);
    let us: Vec<(f32, f32)> = (0..BATCH)
        .map(|_| (rng.next_f32(), rng.next_f32()))
        .collect();
    for n in [1_000usize, 1_000_000] {
        let table = AliasTable::new(&weights(n)).unwrap();
        group.bench_function(BenchmarkId::new("two_uniform", n), |b| {
            b.iter(|| {
                let mut acc = 0usize;
                for &(u, v) in &us {
                    acc = acc.wrapping_add(table.sample(black_box(u), black_box(v)));
                }
                acc
            });
        });
        group.bench_function(BenchmarkId::new("one_uniform", n), |b| {
            b.iter(|| {
                let mut acc = 0usize;
                for &(u, _) in &us {
                    acc = acc.wrapping_add(table.sample_one(black_box(u)));
                }
                acc
            });
        });
    }
    group.finish();
}

criterion_group!(benches, build, sample);
criterion_main!(benches);
