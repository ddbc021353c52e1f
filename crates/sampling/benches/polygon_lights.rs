//! Throughput of the routines a light sample of a triangle or quad lamp
//! runs (`lumis-lights`): the cosine sectors of a quad and of a quad's two
//! triangles, spherical-triangle sampling and its inverse, and the
//! projected solid angle, over 4096 random lamps and receivers below them.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use lumis_sampling::projected_triangle::{CosineSectors, projected_solid_angle};
use lumis_sampling::rng::Pcg32;
use lumis_sampling::spherical_triangle::{
    invert_spherical_triangle_sample, sample_spherical_triangle, triangle_solid_angle,
};
use std::hint::black_box;

const BATCH: usize = 4096;

/// A quad lamp (corners in order) at height 1 to 2 over a receiver near the
/// origin, and a uniform pair.
struct Case {
    quad: [Vec3; 4],
    p: Vec3,
    u: Vec2,
}

fn cases() -> Vec<Case> {
    let mut rng = Pcg32::new(12, 34);
    (0..BATCH)
        .map(|_| {
            let c = (rng.next_3d() - Vec3::splat(0.5)) * Vec3::new(2.0, 0.0, 2.0);
            let (w, d) = (0.2 + rng.next_f32(), 0.2 + rng.next_f32());
            let h = 1.0 + rng.next_f32();
            let quad = [
                Vec3::new(c.x - w, h, c.z - d),
                Vec3::new(c.x + w, h, c.z - d),
                Vec3::new(c.x + w, h, c.z + d),
                Vec3::new(c.x - w, h, c.z + d),
            ];
            let p = (rng.next_3d() - Vec3::splat(0.5)) * Vec3::new(1.0, 0.0, 1.0);
            Case {
                quad,
                p,
                u: rng.next_2d(),
            }
        })
        .collect()
}

fn polygon_lights(c: &mut Criterion) {
    let cases = cases();
    let n = Vec3::Y;
    let mut group = c.benchmark_group("polygon_lights");
    group.throughput(Throughput::Elements(BATCH as u64));
    group.bench_function("cosine_sectors_quad", |b| {
        b.iter(|| {
            cases.iter().fold(0.0, |acc, k| {
                acc + CosineSectors::new_quad(black_box(k.quad), k.p, n).map_or(0.0, |s| s.phi)
            })
        });
    });
    group.bench_function("cosine_sectors_halves", |b| {
        b.iter(|| {
            cases.iter().fold(0.0, |acc, k| {
                let q = black_box(k.quad);
                let (a, b) = (
                    CosineSectors::new([q[0], q[1], q[2]], k.p, n),
                    CosineSectors::new([q[0], q[2], q[3]], k.p, n),
                );
                acc + a.map_or(0.0, |s| s.phi) + b.map_or(0.0, |s| s.phi)
            })
        });
    });
    group.bench_function("projected_solid_angle", |b| {
        b.iter(|| {
            cases.iter().fold(0.0, |acc, k| {
                let q = black_box(k.quad);
                acc + projected_solid_angle([q[0], q[1], q[2]], k.p, n)
            })
        });
    });
    group.bench_function("sample_spherical_triangle", |b| {
        b.iter(|| {
            cases.iter().fold(0.0, |acc, k| {
                let q = black_box(k.quad);
                acc + sample_spherical_triangle([q[0], q[1], q[2]], k.p, k.u)
                    .map_or(0.0, |(b, _)| b.x)
            })
        });
    });
    group.bench_function("invert_spherical_triangle_sample", |b| {
        b.iter(|| {
            cases.iter().fold(0.0, |acc, k| {
                let q = black_box(k.quad);
                let w = ((q[0] + q[1] + q[2]) / 3.0 - k.p).normalize();
                acc + invert_spherical_triangle_sample([q[0], q[1], q[2]], k.p, w).x
            })
        });
    });
    group.bench_function("triangle_solid_angle", |b| {
        b.iter(|| {
            cases.iter().fold(0.0, |acc, k| {
                let q = black_box(k.quad);
                acc + triangle_solid_angle([q[0], q[1], q[2]], k.p)
            })
        });
    });
    group.finish();
}

criterion_group!(benches, polygon_lights);
criterion_main!(benches);
