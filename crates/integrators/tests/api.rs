//! The public API: parsing, settings validation, budgets, cancellation,
//! determinism across thread counts, ray counting.

mod common;

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::Duration;

use common::*;
use lumis_integrators::{
    Budget, IntegratorKind, RenderError, RenderSettings, Renderer, UNBOUNDED_DEPTH, render,
};

#[test]
fn integrator_kind_round_trips() {
    for k in IntegratorKind::ALL {
        assert_eq!(k.to_string().parse::<IntegratorKind>().unwrap(), k);
        assert_eq!(
            k.name().to_uppercase().parse::<IntegratorKind>().unwrap(),
            k
        );
    }
    assert_eq!(
        " mis ".parse::<IntegratorKind>().unwrap(),
        IntegratorKind::Mis
    );
    let e = "path".parse::<IntegratorKind>().unwrap_err();
    assert!(e.to_string().contains("path"));
    assert_eq!(IntegratorKind::default(), IntegratorKind::Mis);
}

#[test]
fn bad_sizes_are_typed_errors() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let s = RenderSettings {
        width: 0,
        ..RenderSettings::default()
    };
    assert!(matches!(
        Renderer::new(&scene, s),
        Err(RenderError::ZeroSize { .. })
    ));
    for rr_threshold in [0.0, -0.5, 1.5, f32::NAN] {
        let s = RenderSettings {
            rr_threshold,
            ..RenderSettings::default()
        };
        assert!(matches!(
            Renderer::new(&scene, s),
            Err(RenderError::RrThreshold(_))
        ));
    }
    let s = RenderSettings {
        width: 100_000,
        height: 100_000,
        ..RenderSettings::default()
    };
    let cancel = AtomicBool::new(false);
    assert!(matches!(
        render(&scene, &s, Budget::Spp(1), &cancel, |_| {}),
        Err(RenderError::TooLarge { .. })
    ));
}

/// Bit-identical images for 1 and 2 threads (and for a pass-by-pass render
/// versus `render`), for every integrator, on a scene with glass, metal and RR.
#[test]
fn deterministic_across_thread_counts() {
    let scene = cornell(Cornell::Glass);
    for kind in IntegratorKind::ALL {
        let mut s = settings(kind, 40, UNBOUNDED_DEPTH, 42);
        s.height = 24; // partial tiles on both axes
        s.threads = 1;
        let a = render_spp(&scene, s, 3);
        s.threads = 2;
        let b = render_spp(&scene, s, 3);
        s.threads = 0;
        let c = render_with(&scene, s, 3, |_| {});
        for ((pa, pb), pc) in a.pixels.iter().zip(&b.pixels).zip(&c.pixels) {
            assert_eq!(
                pa.to_array().map(f32::to_bits),
                pb.to_array().map(f32::to_bits)
            );
            assert_eq!(
                pa.to_array().map(f32::to_bits),
                pc.to_array().map(f32::to_bits)
            );
        }
        assert!(a.mean().max_element() > 0.0);
        // A different seed gives a different image.
        s.seed = 43;
        let d = render_spp(&scene, s, 3);
        assert_ne!(a, d);
    }
}

/// More threads than cores and tiles of uneven cost: 7 threads give the
/// same bits as 1, for both samplers (35 tiles, partial ones on both axes).
#[test]
fn seven_threads_equal_one() {
    let scene = cornell(Cornell::Glass);
    for sampler in [
        lumis_integrators::SamplerKind::Sobol,
        lumis_integrators::SamplerKind::Independent,
    ] {
        let mut s = settings(IntegratorKind::Mis, 100, UNBOUNDED_DEPTH, 7);
        s.height = 72;
        s.sampler = sampler;
        s.threads = 1;
        let a = render_spp(&scene, s, 2);
        s.threads = 7;
        let b = render_spp(&scene, s, 2);
        assert!(a.mean().max_element() > 0.0);
        for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
            assert_eq!(
                pa.to_array().map(f32::to_bits),
                pb.to_array().map(f32::to_bits),
                "{sampler:?}"
            );
        }
    }
}

#[test]
fn spp_budget_counts_and_progress() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let cancel = AtomicBool::new(false);
    for kind in IntegratorKind::ALL {
        let s = settings(kind, 20, 5, 1);
        let mut calls = Vec::new();
        let r = render(&scene, &s, Budget::Spp(3), &cancel, |p| calls.push(*p)).unwrap();
        assert_eq!((r.spp, r.passes), (3, 3));
        assert!(!r.cancelled);
        // The first pass alone, then the other two in one chunk.
        assert_eq!(calls.iter().map(|p| p.passes).collect::<Vec<_>>(), [1, 3]);
        assert!(calls[0].fraction > 0.0 && calls[0].fraction < 1.0);
        assert_eq!(calls[1].fraction, 1.0);
        assert_eq!(calls[1].counts, r.counts);
        assert_eq!(r.counts.camera, 3 * 400);
        // max_depth 5: at most 4 extension rays per camera ray, and
        // one shadow ray per non-delta vertex for NEE/MIS.
        assert!(r.counts.extension <= 4 * r.counts.camera);
        match kind {
            IntegratorKind::Bsdf => assert_eq!(r.counts.shadow, 0),
            _ => {
                assert!(r.counts.shadow > 0);
                assert!(r.counts.shadow <= r.counts.camera + r.counts.extension);
            }
        }
        assert!(r.samples_per_second() > 0.0 && r.rays_per_second() > 0.0);
    }
    let r = render(
        &scene,
        &settings(IntegratorKind::Mis, 8, 5, 1),
        Budget::Spp(0),
        &cancel,
        |_| {},
    )
    .unwrap();
    assert_eq!(r.passes, 0);
    assert!(r.image.pixels.iter().all(|p| *p == glam::Vec3::ZERO));
}

#[test]
fn ray_budget_stops_on_the_first_pass_that_reaches_it() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let cancel = AtomicBool::new(false);
    for kind in IntegratorKind::ALL {
        let s = settings(kind, 16, 8, 2);
        let target = 40.0;
        let r = render(&scene, &s, Budget::RayBudget(target), &cancel, |_| {}).unwrap();
        let pixels = 256.0;
        let per_pixel = r.counts.total() as f64 / pixels;
        assert!(per_pixel >= target, "{kind}: {per_pixel} < {target}");
        // One pass fewer would not have reached it.
        let mut shorter = Renderer::new(&scene, s).unwrap();
        for _ in 0..r.passes - 1 {
            shorter.render_pass();
        }
        assert!((shorter.counts().total() as f64 / pixels) < target);
        assert_eq!(shorter.passes() + 1, r.passes);
    }
}

#[test]
fn time_budget_renders_at_least_one_pass() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let cancel = AtomicBool::new(false);
    let s = settings(IntegratorKind::Nee, 16, 8, 2);
    let r = render(&scene, &s, Budget::Time(Duration::ZERO), &cancel, |_| {}).unwrap();
    assert_eq!(r.passes, 1);
    // A budget far away renders chunk after chunk of passes (no clock read
    // by the test: stopped from the progress callback at its second report).
    let stop = AtomicBool::new(false);
    let (reports, at_stop) = (AtomicU32::new(0), AtomicU32::new(0));
    let r = render(
        &scene,
        &s,
        Budget::Time(Duration::from_secs(3600)),
        &stop,
        |p| {
            if reports.fetch_add(1, Ordering::Relaxed) == 1 {
                at_stop.store(p.passes, Ordering::Relaxed);
                stop.store(true, Ordering::Relaxed);
            }
        },
    )
    .unwrap();
    let n = at_stop.into_inner();
    assert_eq!(reports.into_inner(), 2);
    // The first pass went alone, the second report closed a chunk of more.
    assert!(n > 2, "{n} passes at the second report");
    assert_eq!((r.passes, r.spp), (n, n));
    assert_eq!(r.image, render_spp(&scene, s, n));
}

#[test]
fn cancel_stops_the_render() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let cancel = AtomicBool::new(false);
    let s = settings(IntegratorKind::Mis, 16, 8, 2);
    let reports = AtomicU32::new(0);
    let r = render(&scene, &s, Budget::Spp(1_000_000), &cancel, |_| {
        if reports.fetch_add(1, Ordering::Relaxed) == 1 {
            cancel.store(true, Ordering::Relaxed);
        }
    })
    .unwrap();
    assert!(r.cancelled);
    assert_eq!(reports.into_inner(), 2);
    assert!(r.passes > 1 && r.passes < 1_000_000);
    assert_eq!(r.spp, r.passes);
    assert_finite(&r.image, "cancelled render");
    let set = AtomicBool::new(true);
    let r = render(&scene, &s, Budget::Spp(5), &set, |_| {}).unwrap();
    assert!(r.cancelled && r.passes == 0);
}

/// D = 1 shows only the emitters seen directly: the light's radiance where
/// it is visible, black elsewhere, and no extension or shadow ray at all.
#[test]
fn depth_one_is_direct_emission_only() {
    let scene = cornell(Cornell::SmallLight { half: 0.3 });
    let cancel = AtomicBool::new(false);
    for kind in IntegratorKind::ALL {
        let r = render(
            &scene,
            &settings(kind, 32, 1, 3),
            Budget::Spp(2),
            &cancel,
            |_| {},
        )
        .unwrap();
        assert_eq!(r.counts.extension + r.counts.shadow, 0);
        let le = scene.materials[3].emission;
        let lit = r
            .image
            .pixels
            .iter()
            .filter(|p| **p != glam::Vec3::ZERO)
            .count();
        assert!(lit > 0, "{kind}: light not visible");
        for p in &r.image.pixels {
            // Pixels straddling the light's edge hold a fraction of L_e.
            assert!(p.cmple(le * 1.0001).all(), "{kind}: {p:?}");
        }
    }
}
