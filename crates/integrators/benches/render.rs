//! The full render loop: the Cornell box with a small light, 256×256,
//! max_depth 8, for each integrator. Prints samples/s and Mrays/s of a timed
//! render first (the figures to compare with Mitsuba 3's ≈ 3 M samples/s on
//! 2 cores), then lets criterion time one 2-spp render per iteration.

#[path = "../tests/common/mod.rs"]
mod common;

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use common::{Cornell, cornell};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lumis_integrators::{Budget, IntegratorKind, RenderSettings, Renderer, render};

const SIZE: u32 = 256;

fn settings(kind: IntegratorKind) -> RenderSettings {
    RenderSettings {
        integrator: kind,
        width: SIZE,
        height: SIZE,
        max_depth: 8,
        seed: 1,
        threads: 0,
        light: Default::default(),
        sampler: Default::default(),
        rr_depth: lumis_integrators::DEFAULT_RR_DEPTH,
        rr_threshold: lumis_integrators::DEFAULT_RR_THRESHOLD,
    }
}

fn bench(c: &mut Criterion) {
    let scene = cornell(Cornell::SmallLight { half: 0.15 });
    let cancel = AtomicBool::new(false);
    for kind in IntegratorKind::ALL {
        let s = settings(kind);
        let _ = render(&scene, &s, Budget::Spp(1), &cancel, |_| {});
        let t = Instant::now();
        let r = render(&scene, &s, Budget::Spp(16), &cancel, |_| {}).unwrap();
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{kind}: 16 spp in {secs:.3} s: {:.2} M samples/s, {:.2} M rays/s \
             (camera {}, extension {}, shadow {}); 64 spp would take {:.2} s",
            r.counts.camera as f64 / secs / 1e6,
            r.counts.total() as f64 / secs / 1e6,
            r.counts.camera,
            r.counts.extension,
            r.counts.shadow,
            secs * 4.0
        );
    }
    // Timing split: the same render with every ray traced twice; the extra
    // time is the BVH traversal (intersect + occluded) share.
    for kind in IntegratorKind::ALL {
        let time = |twice: bool| {
            let mut r = Renderer::new(&scene, settings(kind)).unwrap();
            r.set_trace_twice(twice);
            r.render_pass();
            let t = Instant::now();
            for _ in 0..8 {
                r.render_pass();
            }
            t.elapsed().as_secs_f64()
        };
        // Minimum of alternating runs: the machine is shared, the minimum is the least disturbed.
        let (mut once, mut twice) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            once = once.min(time(false));
            twice = twice.min(time(true));
        }
        println!(
            "{kind}: BVH traversal share ≈ {:.0}% ({once:.3} s, traced twice {twice:.3} s)",
            100.0 * (twice - once) / once
        );
    }
    let mut group = c.benchmark_group("render_cornell_256_d8_2spp");
    group.sample_size(10);
    group.throughput(Throughput::Elements(2 * (SIZE * SIZE) as u64));
    for kind in IntegratorKind::ALL {
        let s = settings(kind);
        group.bench_function(kind.name(), |b| {
            b.iter(|| render(&scene, &s, Budget::Spp(2), &cancel, |_| {}).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
