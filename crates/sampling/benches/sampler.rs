//! The pixel samplers' cost: one 4D Sobol group (ours, from byte tables and
//! scalar lanes, against `sobol_burley::sample_4d`, which it equals bit for
//! bit), and a path's worth of draws from a `PixelSampler` of each kind.
//! Each draw's seed depends on the previous draw, as in a path, so the
//! figures are latencies rather than throughputs.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lumis_sampling::sampler::{
    PixelSampler, SamplerKind, sobol_4d_first_set, sobol_4d_first_set_quad,
};
use std::hint::black_box;

const BATCH: u32 = 4096;

fn groups(c: &mut Criterion) {
    let mut group = c.benchmark_group("sobol_4d");
    group.throughput(Throughput::Elements(BATCH as u64));
    let chain = |f: fn(u32, u32) -> [f32; 4]| {
        move || {
            let mut s = 1u32;
            for i in 0..BATCH {
                s = s.wrapping_add(f(black_box(i), s)[0].to_bits());
            }
            s
        }
    };
    group.bench_function("lumis_first_set", |b| b.iter(chain(sobol_4d_first_set)));
    // Four groups a call (what the pixel sampler computes at once), per group.
    group.bench_function("lumis_first_set_quad", |b| {
        b.iter(|| {
            let mut s = 1u32;
            for i in 0..BATCH / 4 {
                let [p, _, _, q] = sobol_4d_first_set_quad(black_box(i), [s, s ^ 1, s ^ 2, s ^ 3]);
                s = s.wrapping_add(p[0].to_bits() ^ q[3].to_bits());
            }
            s
        })
    });
    group.bench_function("lumis_first_set_two", |b| {
        b.iter(|| {
            let mut s = 1u32;
            for i in 0..BATCH / 2 {
                let (p, q) = (
                    sobol_4d_first_set(black_box(i), s),
                    sobol_4d_first_set(black_box(i), s ^ 0x5bd1_e995),
                );
                s = s.wrapping_add(p[0].to_bits() ^ q[3].to_bits());
            }
            s
        })
    });
    // Throughput: seeds that do not wait on earlier results.
    group.bench_function("lumis_first_set_quad_throughput", |b| {
        b.iter(|| {
            let mut s = 0u32;
            for i in 0..BATCH / 4 {
                let seed = black_box(i).wrapping_mul(0x9e37_79b9);
                let [p, _, _, q] = sobol_4d_first_set_quad(i, [seed, seed ^ 1, seed ^ 2, seed ^ 3]);
                s ^= p[0].to_bits() ^ p[1].to_bits() ^ q[2].to_bits() ^ q[3].to_bits();
            }
            s
        })
    });
    group.bench_function("lumis_first_set_two_throughput", |b| {
        b.iter(|| {
            let mut s = 0u32;
            for i in 0..BATCH / 2 {
                let seed = black_box(i).wrapping_mul(0x9e37_79b9);
                let (p, q) = (
                    sobol_4d_first_set(i, seed),
                    sobol_4d_first_set(i, seed ^ 0x5bd1_e995),
                );
                s ^= p[0].to_bits() ^ p[1].to_bits() ^ q[2].to_bits() ^ q[3].to_bits();
            }
            s
        })
    });
    group.bench_function("sobol_burley_sample_4d", |b| {
        b.iter(chain(|i, s| sobol_burley::sample_4d(i, 0, s)))
    });
    group.finish();
}

/// Camera group, then 4 vertices of two groups each (the path loop's layout).
fn paths(c: &mut Criterion) {
    let mut group = c.benchmark_group("pixel_sampler_path");
    group.throughput(Throughput::Elements(BATCH as u64));
    for kind in SamplerKind::ALL {
        group.bench_function(kind.name(), |b| {
            b.iter(|| {
                let mut acc = 0.0f32;
                for i in 0..BATCH {
                    let mut s = PixelSampler::new(kind, 7, u64::from(i), u64::from(i) / 64);
                    acc += s.next_2d().x;
                    for _ in 0..4 {
                        acc += s.next_4d()[0] + s.next_4d()[1];
                    }
                }
                black_box(acc)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, groups, paths);
criterion_main!(benches);
