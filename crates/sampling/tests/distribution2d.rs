//! Piecewise-constant 1D/2D distributions: chi-square of the samples against
//! the density (on a histogram finer than the distribution's grid, so the
//! in-bin warp is tested too), exact inversion, normalisation.

use glam::Vec2;
use lumis_sampling::chi2::{chi2_test, sidak_alpha};
use lumis_sampling::distribution2d::{Distribution1D, Distribution2D};
use lumis_sampling::rng::Pcg32;

const FAMILY_ALPHA: f64 = 0.01;
/// chi-square tests that are expected to pass in this file.
const PASSING_TESTS: usize = 3;

fn alpha() -> f64 {
    sidak_alpha(FAMILY_ALPHA, PASSING_TESTS)
}

/// A 16×8 map with a black band, smooth variation and a sharp "sun" bin that
/// holds most of the mass.
fn sun_map() -> (Vec<f32>, usize, usize) {
    let (nu, nv) = (16, 8);
    let mut w = vec![0.0f32; nu * nv];
    for j in 0..nv {
        for i in 0..nu {
            w[j * nu + i] = if j == 0 {
                0.0
            } else {
                0.05 + 0.1 * ((i * 7 + j * 3) % 5) as f32
            };
        }
    }
    w[5 * nu + 11] = 400.0; // the sun
    (w, nu, nv)
}

/// Histogram of `n` samples of `d` on a grid `sub`× finer than its own, and
/// the expected counts from `pdf` (constant over each sub-cell).
fn chi2_2d(d: &Distribution2D, pdf: impl Fn(Vec2) -> f64, sub: usize, n: usize, seed: u64) -> f64 {
    let (nu, nv) = d.resolution();
    let (hu, hv) = (nu * sub, nv * sub);
    let mut obs = vec![0.0f64; hu * hv];
    let mut rng = Pcg32::new(seed, 3);
    for _ in 0..n {
        let (p, pdf_s) = d.sample(rng.next_2d());
        assert!(
            (0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y),
            "{p}"
        );
        assert!(pdf_s > 0.0, "sampled a point of zero density");
        let (i, j) = ((p.x * hu as f32) as usize, (p.y * hv as f32) as usize);
        obs[j.min(hv - 1) * hu + i.min(hu - 1)] += 1.0;
    }
    let cell = 1.0 / (hu * hv) as f64;
    let exp: Vec<f64> = (0..hu * hv)
        .map(|k| {
            let c = Vec2::new(
                ((k % hu) as f32 + 0.5) / hu as f32,
                ((k / hu) as f32 + 0.5) / hv as f32,
            );
            pdf(c) * cell * n as f64
        })
        .collect();
    chi2_test(&obs, &exp, 5.0).p_value
}

#[test]
fn chi2_sun_map_2d() {
    let (w, nu, nv) = sun_map();
    let d = Distribution2D::new(&w, nu, nv).unwrap();
    let total: f64 = w.iter().map(|&x| x as f64).sum::<f64>() / (nu * nv) as f64;
    // The reference density from the weights (f64), not from the tables.
    let pdf = |p: Vec2| {
        let (i, j) = ((p.x * nu as f32) as usize, (p.y * nv as f32) as usize);
        w[j * nu + i] as f64 / total
    };
    let p = chi2_2d(&d, pdf, 3, 400_000, 1);
    assert!(p > alpha(), "p = {p}");
}

#[test]
fn chi2_detects_a_wrong_density() {
    // The same test rejects a density that is off by 10 % in the sun bin: the
    // test can fail.
    let (w, nu, nv) = sun_map();
    let d = Distribution2D::new(&w, nu, nv).unwrap();
    let mut w2 = w.clone();
    w2[5 * nu + 11] *= 1.1;
    let total: f64 = w2.iter().map(|&x| x as f64).sum::<f64>() / (nu * nv) as f64;
    let pdf = |p: Vec2| {
        let (i, j) = ((p.x * nu as f32) as usize, (p.y * nv as f32) as usize);
        w2[j * nu + i] as f64 / total
    };
    let p = chi2_2d(&d, pdf, 3, 400_000, 1);
    assert!(p < 1e-6, "p = {p}");
}

#[test]
fn chi2_1d() {
    let w = [0.0f32, 1.0, 3.0, 0.0, 0.5, 8.0, 0.25];
    let d = Distribution1D::new(&w);
    let n = w.len();
    let sub = 4;
    let samples = 200_000;
    let mut obs = vec![0.0f64; n * sub];
    let mut rng = Pcg32::new(7, 1);
    for _ in 0..samples {
        let (x, pdf, bin) = d.sample(rng.next_f32());
        assert!(pdf > 0.0 && bin == (x * n as f32) as usize);
        obs[((x * (n * sub) as f32) as usize).min(n * sub - 1)] += 1.0;
    }
    let total: f64 = w.iter().map(|&x| x as f64).sum();
    let exp: Vec<f64> = (0..n * sub)
        .map(|k| w[k / sub] as f64 / total / sub as f64 * samples as f64)
        .collect();
    let p = chi2_test(&obs, &exp, 5.0).p_value;
    assert!(p > alpha(), "p = {p}");
}

#[test]
fn chi2_all_zero_is_uniform() {
    let d = Distribution2D::new(&[0.0; 12], 4, 3).unwrap();
    let p = chi2_2d(&d, |_| 1.0, 2, 100_000, 9);
    assert!(p > alpha(), "p = {p}");
    assert!((d.pdf(Vec2::new(0.3, 0.7)) - 1.0).abs() < 1e-6);
}

#[test]
fn pdf_matches_sample_and_normalises() {
    let (w, nu, nv) = sun_map();
    let d = Distribution2D::new(&w, nu, nv).unwrap();
    let mut rng = Pcg32::new(11, 2);
    for _ in 0..10_000 {
        let (p, pdf) = d.sample(rng.next_2d());
        let q = d.pdf(p);
        assert!((pdf - q).abs() <= 1e-5 * pdf, "{pdf} vs {q} at {p}");
    }
    // ∫ pdf = 1 by the midpoint rule (exact for piecewise constants).
    let sum: f64 = (0..nu * nv)
        .map(|k| {
            let c = Vec2::new(
                ((k % nu) as f32 + 0.5) / nu as f32,
                ((k / nu) as f32 + 0.5) / nv as f32,
            );
            d.pdf(c) as f64
        })
        .sum::<f64>()
        / (nu * nv) as f64;
    assert!((sum - 1.0).abs() < 1e-5, "{sum}");
    assert_eq!(d.pdf(Vec2::new(0.5, 0.05)), 0.0, "the black row");
    assert_eq!(d.pdf(Vec2::new(1.5, 0.5)), 0.0);
}

#[test]
fn invert_round_trips() {
    let (w, nu, nv) = sun_map();
    let d = Distribution2D::new(&w, nu, nv).unwrap();
    let mut rng = Pcg32::new(12, 4);
    for _ in 0..10_000 {
        let u = rng.next_2d();
        let (p, _) = d.sample(u);
        let back = d.invert(p).unwrap();
        let (p2, _) = d.sample(back);
        assert!(
            (p - p2).abs().max_element() < 1e-4,
            "{u} -> {p} -> {back} -> {p2}"
        );
        assert!((u - back).abs().max_element() < 1e-3, "{u} vs {back}");
    }
    // The warp is monotone in u.x within a row: continuous, stratification-preserving.
    let mut last = -1.0;
    for k in 0..1000 {
        let (p, _) = d.sample(Vec2::new(k as f32 / 1000.0, 0.5));
        assert!(p.x >= last);
        last = p.x;
    }
    assert!(d.invert(Vec2::new(-0.1, 0.5)).is_none());
}

#[test]
fn bad_input() {
    assert!(Distribution2D::new(&[1.0; 5], 2, 2).is_none());
    assert!(Distribution2D::new(&[], 0, 0).is_none());
    let d = Distribution1D::new(&[f32::NAN, -1.0, f32::INFINITY, 2.0]);
    assert_eq!(d.func(), &[0.0, 0.0, 0.0, 2.0]);
    let (x, pdf, _) = d.sample(0.3);
    assert!(x >= 0.75 && pdf == 4.0);
    let e = Distribution1D::new(&[]);
    assert_eq!(e.len(), 1);
    assert_eq!(e.sample(0.5).0, 0.5);
}
