//! Throughput of the warps, triangle sampling, frames and the generator.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use lumis_sampling::frame::Frame;
use lumis_sampling::rng::Pcg32;
use lumis_sampling::triangle::sample_triangle;
use lumis_sampling::warp::*;
use std::hint::black_box;

const BATCH: usize = 4096;

fn uniforms() -> Vec<Vec2> {
    let mut rng = Pcg32::new(5, 6);
    (0..BATCH).map(|_| rng.next_2d()).collect()
}

fn bench_map<T: std::ops::Add<Output = T> + Copy>(
    c: &mut Criterion,
    name: &str,
    zero: T,
    f: impl Fn(Vec2) -> T,
) {
    let us = uniforms();
    let mut group = c.benchmark_group("warp");
    group.throughput(Throughput::Elements(BATCH as u64));
    group.bench_function(name, |b| {
        b.iter(|| us.iter().fold(zero, |acc, &u| acc + f(black_box(u))));
    });
    group.finish();
}

fn warps(c: &mut Criterion) {
    bench_map(
        c,
        "cosine_hemisphere",
        Vec3::ZERO,
        square_to_cosine_hemisphere,
    );
    bench_map(
        c,
        "uniform_hemisphere",
        Vec3::ZERO,
        square_to_uniform_hemisphere,
    );
    bench_map(c, "uniform_sphere", Vec3::ZERO, square_to_uniform_sphere);
    bench_map(
        c,
        "concentric_disk",
        Vec2::ZERO,
        square_to_uniform_disk_concentric,
    );
    bench_map(c, "cosine_hemisphere_inverse", Vec2::ZERO, |u| {
        cosine_hemisphere_to_square(square_to_cosine_hemisphere(u))
    });
    let (p0, p1, p2) = (Vec3::ZERO, Vec3::X, Vec3::new(0.3, 1.0, 0.2));
    bench_map(c, "triangle", Vec3::ZERO, |u| {
        sample_triangle(p0, p1, p2, u).0
    });
    bench_map(c, "frame_to_world", Vec3::ZERO, |u| {
        let n = square_to_uniform_sphere(u);
        Frame::from_normal(n).to_world(Vec3::new(0.1, 0.2, 0.97))
    });
}

fn generator(c: &mut Criterion) {
    let mut group = c.benchmark_group("rng");
    group.throughput(Throughput::Elements(BATCH as u64));
    group.bench_function("next_f32", |b| {
        let mut rng = Pcg32::new(1, 1);
        b.iter(|| (0..BATCH).fold(0.0f32, |acc, _| acc + rng.next_f32()));
    });
    group.bench_function("for_sample", |b| {
        b.iter(|| {
            (0..BATCH as u64).fold(0u32, |acc, i| {
                acc ^ Pcg32::for_sample(black_box(7), i, 3).next_u32()
            })
        });
    });
    group.finish();
}

criterion_group!(benches, warps, generator);
criterion_main!(benches);
