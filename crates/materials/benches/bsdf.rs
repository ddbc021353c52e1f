//! eval and sample of each model (criterion). Run briefly with
//! `cargo bench -p lumis-materials --bench bsdf -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use lumis_materials::{Bsdf, Rgb};
use lumis_sampling::rng::Pcg32;

fn models() -> [(&'static str, Bsdf); 5] {
    [
        (
            "diffuse",
            Bsdf::Diffuse {
                albedo: Rgb::splat(0.7),
            },
        ),
        ("dielectric", Bsdf::Dielectric { eta: 1.5 }),
        (
            "conductor",
            Bsdf::Conductor {
                f0: Rgb::new(0.9, 0.6, 0.3),
                alpha: 0.2,
            },
        ),
        (
            "mirror",
            Bsdf::Conductor {
                f0: Rgb::new(0.9, 0.6, 0.3),
                alpha: 0.0,
            },
        ),
        (
            "plastic",
            Bsdf::Plastic {
                albedo: Rgb::splat(0.7),
                eta: 1.5,
                alpha: 0.2,
            },
        ),
    ]
}

fn bench(c: &mut Criterion) {
    // A fixed table of direction pairs and uniforms, cycled, so the loop
    // measures the BSDF and not the generator.
    let mut rng = Pcg32::new(1, 2);
    let n = 1024;
    let dirs: Vec<(Vec3, Vec3, f32, Vec2)> = (0..n)
        .map(|_| {
            let wo = lumis_sampling::warp::square_to_cosine_hemisphere(rng.next_2d());
            let wi = lumis_sampling::warp::square_to_cosine_hemisphere(rng.next_2d());
            (wo, wi, rng.next_f32(), rng.next_2d())
        })
        .collect();
    for (name, bsdf) in models() {
        let mut i = 0usize;
        c.bench_function(&format!("eval/{name}"), |b| {
            b.iter(|| {
                let (wo, wi, _, _) = dirs[i % n];
                i = i.wrapping_add(1);
                black_box(black_box(bsdf).eval(wo, wi))
            })
        });
        let mut i = 0usize;
        c.bench_function(&format!("sample/{name}"), |b| {
            b.iter(|| {
                let (wo, _, uc, u) = dirs[i % n];
                i = i.wrapping_add(1);
                black_box(black_box(bsdf).sample(wo, uc, u))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
