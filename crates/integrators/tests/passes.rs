//! Explicit pass indices (`render_passes`, `Renderer::render_pass_index`):
//! the contract that shards, merge and resume rely on.

mod common;

use std::sync::atomic::AtomicBool;

use common::*;
use lumis_integrators::{Budget, Image, IntegratorKind, Renderer, render, render_passes};

/// Pass-weighted mean of partial images, in f64 (what `lumis merge` does).
fn weighted_mean(parts: &[(Image, u32)]) -> Vec<[f64; 3]> {
    let total: u32 = parts.iter().map(|p| p.1).sum();
    let n = parts[0].0.pixels.len();
    let mut out = vec![[0.0f64; 3]; n];
    for (img, k) in parts {
        for (o, p) in out.iter_mut().zip(&img.pixels) {
            for c in 0..3 {
                o[c] += p[c] as f64 * *k as f64;
            }
        }
    }
    for o in &mut out {
        for c in o.iter_mut() {
            *c /= total as f64;
        }
    }
    out
}

#[test]
fn pass_i_uses_sample_index_i_whatever_the_order() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let s = settings(IntegratorKind::Mis, 16, 5, 7);
    let never = AtomicBool::new(false);
    let mut a = Renderer::new(&scene, s).unwrap();
    for _ in 0..3 {
        a.render_pass();
    }
    let mut b = Renderer::new(&scene, s).unwrap();
    for i in [2u64, 0, 1] {
        assert!(b.render_pass_index(i, &never));
    }
    let (ia, ib) = (a.image(), b.image());
    for (pa, pb) in ia.pixels.iter().zip(&ib.pixels) {
        // Same samples, summed in another order: equal to f64 rounding.
        assert!((*pa - *pb).abs().max_element() <= 1e-6 * pa.abs().max_element().max(1.0));
    }
    assert_eq!(b.spp(), 3);
}

#[test]
fn shards_of_a_render_average_to_the_whole_render() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let s = settings(IntegratorKind::Nee, 16, 5, 3);
    let never = AtomicBool::new(false);
    let spp = 7u32;
    let whole = render(&scene, &s, Budget::Spp(spp), &never, |_| {}).unwrap();
    for n in [1u64, 3, 4] {
        let mut parts = Vec::new();
        for k in 0..n {
            let indices: Vec<u64> = (k..spp as u64).step_by(n as usize).collect();
            let count = indices.len() as u32;
            let r = render_passes(&scene, &s, Budget::Spp(count), indices, &never, |_| {}).unwrap();
            assert_eq!(r.spp, count);
            parts.push((r.image, count));
        }
        let merged = weighted_mean(&parts);
        let mut worst = 0.0f64;
        for (m, w) in merged.iter().zip(&whole.image.pixels) {
            for c in 0..3 {
                let d = (m[c] - w[c] as f64).abs() / (w[c] as f64).abs().max(1e-3);
                worst = worst.max(d);
            }
        }
        assert!(worst < 1e-5, "N = {n}: relative difference {worst}");
        // And a different pass set is a different image (the test can fail).
        let other = render_passes(&scene, &s, Budget::Spp(spp), 1.., &never, |_| {}).unwrap();
        assert_ne!(other.image, whole.image);
    }
}

#[test]
fn render_passes_stops_when_the_indices_run_out() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let s = settings(IntegratorKind::Bsdf, 8, 3, 1);
    let never = AtomicBool::new(false);
    let r = render_passes(&scene, &s, Budget::Spp(10), [4u64, 9], &never, |_| {}).unwrap();
    assert_eq!((r.passes, r.spp), (2, 2));
}

/// A chunk of passes in one sweep (`Renderer::render_pass_indices`, what
/// `render` does after its first pass) is those passes one by one, bit for
/// bit and ray for ray, on two threads and for indices in any order.
#[test]
fn a_chunk_of_passes_is_its_passes_one_by_one() {
    let scene = cornell(Cornell::Glass);
    let mut s = settings(IntegratorKind::Mis, 40, 6, 11);
    s.threads = 2;
    let never = AtomicBool::new(false);
    for indices in [vec![0u64, 1, 2, 3, 4], vec![7, 2, 12]] {
        let mut one_by_one = Renderer::new(&scene, s).unwrap();
        for &i in &indices {
            assert!(one_by_one.render_pass_index(i, &never));
        }
        let mut chunked = Renderer::new(&scene, s).unwrap();
        assert!(chunked.render_pass_indices(&indices[..1], &never));
        assert!(chunked.render_pass_indices(&indices[1..], &never));
        assert_eq!(chunked.passes(), indices.len() as u32);
        assert_eq!(chunked.spp(), indices.len() as u32);
        assert_eq!(chunked.counts(), one_by_one.counts());
        assert!(chunked.image() == one_by_one.image(), "{indices:?}");
    }
}
