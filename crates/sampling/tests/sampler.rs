//! The pixel samplers: the independent sampler is today's PCG32 stream, the
//! Sobol sampler is exactly stratified per pixel, uniform over pixels at any
//! sample count, decorrelated between pixels and unbiased at any spp.

use lumis_sampling::chi2::{chi2_test, sidak_alpha};
use lumis_sampling::rng::Pcg32;
use lumis_sampling::sampler::{PixelSampler, SOBOL_GROUPS, SamplerKind};
use statrs::distribution::{ContinuousCDF, Normal};

const FAMILY_ALPHA: f64 = 0.01;

/// The first `groups` 4D groups of sample `i` of `pixel`.
fn groups(seed: u64, pixel: u64, i: u64, groups: usize) -> Vec<[f32; 4]> {
    let mut s = PixelSampler::new(SamplerKind::Sobol, seed, pixel, i);
    (0..groups).map(|_| s.next_4d()).collect()
}

/// t-value of the 2D projection onto Sobol dimensions (a, b) of the first
/// four (Joe–Kuo), the largest over 2^0..2^16 points: (0,1) is a
/// (0,2)-sequence.
fn sobol_t(a: usize, b: usize) -> u32 {
    const T: [[u32; 4]; 4] = [[0, 0, 1, 2], [0, 0, 1, 2], [1, 1, 0, 2], [2, 2, 2, 0]];
    T[a][b]
}

/// Slot → Sobol dimension for group `g` (camera, then A/B alternating), as
/// documented in `sampler.rs`.
fn slot_dims(g: usize) -> [usize; 4] {
    match g {
        0 => [0, 1, 2, 3],
        _ if g % 2 == 1 => [2, 3, 0, 1],
        _ => [2, 0, 1, 3],
    }
}

/// Whether every elementary interval [i/2^a, (i+1)/2^a) × [j/2^b, (j+1)/2^b)
/// with a + b = m − t holds exactly 2^t of the points (2^m of them).
fn is_stratified(pts: &[(f32, f32)], m: u32, t: u32) -> bool {
    assert_eq!(pts.len(), 1 << m);
    let k = m - t;
    (0..=k).all(|a| {
        let b = k - a;
        let mut count = vec![0u32; 1 << k];
        for &(x, y) in pts {
            let i = (x * (1u32 << a) as f32) as usize;
            let j = (y * (1u32 << b) as f32) as usize;
            count[(i << b) | j] += 1;
        }
        count.iter().all(|&c| c == 1 << t)
    })
}

#[test]
fn independent_is_the_pcg32_stream() {
    // Camera 2D, then per vertex two 4D groups: exactly the PCG32 draws of
    // `Pcg32::for_sample`, in order (the camera's spare slots draw nothing).
    for (seed, pixel, i) in [(0u64, 0u64, 0u64), (1, 12345, 7), (99, 1 << 40, 1 << 20)] {
        let mut s = PixelSampler::new(SamplerKind::Independent, seed, pixel, i);
        let mut r = Pcg32::for_sample(seed, pixel, i);
        let c = s.next_2d();
        assert_eq!(c, r.next_2d());
        for _ in 0..5 {
            let a = s.next_4d();
            let b = s.next_4d();
            for v in a.into_iter().chain(b) {
                assert_eq!(v, r.next_f32());
            }
        }
        assert_eq!(s.next_1d(), r.next_f32());
    }
}

#[test]
fn sobol_every_projection_is_stratified() {
    // Every 2D projection of each group, and every 1D projection, of the
    // first 2^m samples of a pixel: exact counts in every elementary
    // interval (area 2^(t−m), t = the pair's t-value; t = 0 for the pixel
    // jitter, light point and BSDF direction). Several pixels, seeds,
    // a group past the Sobol dimensions' reach is excluded (independent),
    // and the second block of 2^16 samples (a fresh randomisation).
    const G: usize = 8;
    for (seed, pixel, base) in [(0u64, 0u64, 0u64), (3, 777, 0), (12, 1 << 33, 1 << 16)] {
        for m in 0..=12u32 {
            let n = 1u64 << m;
            let pts: Vec<Vec<[f32; 4]>> =
                (0..n).map(|i| groups(seed, pixel, base + i, G)).collect();
            for g in 0..G {
                let dims = slot_dims(g);
                for a in 0..4 {
                    let mut count = vec![0u32; 1 << m];
                    for p in &pts {
                        count[(p[g][a] * n as f32) as usize] += 1;
                    }
                    assert!(
                        count.iter().all(|&c| c == 1),
                        "1D slot {a}, group {g}, 2^{m}"
                    );
                    for b in a + 1..4 {
                        let t = sobol_t(dims[a].min(dims[b]), dims[a].max(dims[b])).min(m);
                        let xy: Vec<(f32, f32)> = pts.iter().map(|p| (p[g][a], p[g][b])).collect();
                        assert!(
                            is_stratified(&xy, m, t),
                            "slots ({a},{b}) of group {g}, 2^{m} points, t={t}, seed {seed}, pixel {pixel}"
                        );
                    }
                }
            }
        }
    }
    // The pairs the path loop uses as 2D points are exactly stratified (t = 0).
    for (g, (a, b)) in [(0, (0, 1)), (1, (2, 3)), (2, (1, 2))] {
        let d = slot_dims(g);
        assert_eq!(sobol_t(d[a], d[b]), 0);
    }
}

#[test]
fn sobol_next_1d_2d_read_the_groups() {
    // Sequential reads see the same numbers as whole groups; a 2D pair
    // never straddles two groups.
    let mut a = PixelSampler::new(SamplerKind::Sobol, 5, 6, 7);
    let g = groups(5, 6, 7, 3);
    let cam = a.next_2d();
    assert_eq!((cam.x, cam.y), (g[0][0], g[0][1]));
    assert_eq!(a.next_4d(), g[1]);
    assert_eq!(a.next_1d(), g[2][0]);
    assert_eq!(a.next_2d().to_array(), [g[2][1], g[2][2]]);
    assert_eq!(a.next_1d(), g[2][3]);
    let mut b = PixelSampler::new(SamplerKind::Sobol, 5, 6, 7);
    b.next_1d();
    b.next_1d();
    b.next_1d();
    let p = b.next_2d(); // slot 3 is skipped: the pair is group 1's slots 0, 1
    assert_eq!(p.to_array(), [g[1][0], g[1][1]]);
}

#[test]
fn chi2_uniform_over_pixels_at_37_spp() {
    // 37 samples (not a power of two) of each of 3000 pixels: every used 2D
    // pair of the camera, A, B groups, of a deep vertex and of a group past
    // the Sobol dimensions is uniform on a 16×16 grid.
    const PIXELS: u64 = 3000;
    const SPP: u64 = 37;
    const RES: usize = 16;
    let cases: [(usize, usize, usize); 6] = [
        (0, 0, 1),
        (1, 0, 1),
        (1, 2, 3),
        (2, 1, 2),
        (41, 2, 3),
        (SOBOL_GROUPS as usize + 3, 0, 1),
    ];
    let ng = SOBOL_GROUPS as usize + 4;
    let mut hist = vec![vec![0.0f64; RES * RES]; cases.len()];
    for pixel in 0..PIXELS {
        for i in 0..SPP {
            let mut s = PixelSampler::new(SamplerKind::Sobol, 2024, pixel, i);
            let mut gs = Vec::with_capacity(ng);
            for _ in 0..ng {
                gs.push(s.next_4d());
            }
            for (h, &(g, a, b)) in hist.iter_mut().zip(&cases) {
                let (x, y) = (gs[g][a], gs[g][b]);
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
                let cell = (x * RES as f32) as usize * RES + (y * RES as f32) as usize;
                h[cell] += 1.0;
            }
        }
    }
    let alpha = sidak_alpha(FAMILY_ALPHA, cases.len());
    let expected = vec![(PIXELS * SPP) as f64 / (RES * RES) as f64; RES * RES];
    for (h, c) in hist.iter().zip(&cases) {
        let out = chi2_test(h, &expected, 5.0);
        assert!(out.passes(alpha), "group/slots {c:?}: {out}");
    }
}

#[test]
fn two_pixels_are_decorrelated() {
    // Sample i of pixel p against sample i of pixel q, over i < 4096, per
    // slot of the first groups: Pearson's r is ~N(0, 1/n) for independent
    // randomisations; Šidák-corrected two-sided bound.
    const N: u64 = 4096;
    const G: usize = 5;
    let pairs = [(0u64, 1u64), (100, 100 + 512), (7, 1 << 32), (5, 6)];
    let tests = pairs.len() * G * 4;
    let z = Normal::standard().inverse_cdf(1.0 - sidak_alpha(FAMILY_ALPHA, tests) / 2.0);
    let bound = z / (N as f64).sqrt();
    for (p, q) in pairs {
        let a: Vec<Vec<[f32; 4]>> = (0..N).map(|i| groups(9, p, i, G)).collect();
        let b: Vec<Vec<[f32; 4]>> = (0..N).map(|i| groups(9, q, i, G)).collect();
        for g in 0..G {
            for s in 0..4 {
                let x: Vec<f64> = a.iter().map(|v| f64::from(v[g][s])).collect();
                let y: Vec<f64> = b.iter().map(|v| f64::from(v[g][s])).collect();
                let r = correlation(&x, &y);
                assert!(
                    r.abs() < bound,
                    "pixels {p}, {q}: group {g} slot {s}: r = {r} (bound {bound})"
                );
            }
        }
    }
}

fn correlation(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    sxy / (sxx * syy).sqrt()
}

#[test]
fn unbiased_at_any_spp() {
    // A discontinuous 4D integrand, ∫ [x² + y < 0.8] (1 + u)·2v = 0.8^1.5,
    // estimated per pixel with n samples (n not a power of two), averaged
    // over independent pixels (replicas): a z-test against the exact value
    // for each n and group kind. Replicas are independent, so the test's
    // variance is the replicas' sample variance.
    let exact = 0.8f64.powf(1.5);
    let f = |p: [f32; 4], s: [usize; 4]| -> f64 {
        let (u, x, y, v) = (
            p[s[0]] as f64,
            p[s[1]] as f64,
            p[s[2]] as f64,
            p[s[3]] as f64,
        );
        if x * x + y < 0.8 {
            (1.0 + u) * 2.0 * v
        } else {
            0.0
        }
    };
    // (group, slot order (u, x, y, v)): the 2D pair (x, y) is the group's
    // stratified pair.
    let cases: [(usize, [usize; 4]); 4] = [
        (0, [2, 0, 1, 3]),
        (1, [0, 2, 3, 1]),
        (2, [0, 1, 2, 3]),
        (SOBOL_GROUPS as usize, [0, 1, 2, 3]),
    ];
    let counts = [1u64, 3, 37, 100];
    let replicas = 4000u64;
    let alpha = sidak_alpha(FAMILY_ALPHA, cases.len() * counts.len() * 2);
    let z = Normal::standard().inverse_cdf(1.0 - alpha / 2.0);
    let ng = SOBOL_GROUPS as usize + 1;
    for kind in SamplerKind::ALL {
        for &n in &counts {
            let mut est = vec![vec![0.0f64; replicas as usize]; cases.len()];
            for pixel in 0..replicas {
                for i in 0..n {
                    let mut s = PixelSampler::new(kind, 31, pixel, i);
                    let gs: Vec<[f32; 4]> = (0..ng).map(|_| s.next_4d()).collect();
                    for (e, &(g, slots)) in est.iter_mut().zip(&cases) {
                        e[pixel as usize] += f(gs[g], slots) / n as f64;
                    }
                }
            }
            for (e, c) in est.iter().zip(&cases) {
                let m = e.iter().sum::<f64>() / replicas as f64;
                let var = e.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (replicas - 1) as f64;
                let se = (var / replicas as f64).sqrt();
                assert!(
                    (m - exact).abs() < z * se,
                    "{kind} at {n} spp, group {}: mean {m} vs {exact} (se {se})",
                    c.0
                );
            }
        }
    }
}

#[test]
fn sobol_beats_independent_on_a_smooth_integrand() {
    // Not a speed claim: the point of the sampler. At 64 spp the variance of
    // the per-pixel estimate of the integrand above (discontinuous, 4D) is
    // several times lower with Sobol than with independent numbers.
    let f = |p: [f32; 4]| -> f64 {
        let (x, y) = (p[1] as f64, p[2] as f64);
        if x * x + y < 0.8 {
            1.0 + p[0] as f64
        } else {
            0.0
        }
    };
    let var = |kind: SamplerKind| {
        let est: Vec<f64> = (0..2000u64)
            .map(|pixel| {
                (0..64u64)
                    .map(|i| {
                        let mut s = PixelSampler::new(kind, 1, pixel, i);
                        s.next_2d();
                        s.next_4d();
                        f(s.next_4d()) / 64.0
                    })
                    .sum()
            })
            .collect();
        let m = est.iter().sum::<f64>() / est.len() as f64;
        est.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (est.len() - 1) as f64
    };
    let (vs, vi) = (var(SamplerKind::Sobol), var(SamplerKind::Independent));
    assert!(vs < 0.25 * vi, "sobol variance {vs} vs independent {vi}");
}

#[test]
fn kinds_parse_and_print() {
    for k in SamplerKind::ALL {
        assert_eq!(k.to_string().parse::<SamplerKind>(), Ok(k));
    }
    assert_eq!(" SOBOL ".parse::<SamplerKind>(), Ok(SamplerKind::Sobol));
    let e = "stratified".parse::<SamplerKind>().unwrap_err();
    assert!(e.to_string().contains("stratified"), "{e}");
}

/// `skip_4d` moves past a group exactly as `next_4d` does: the numbers that
/// follow are bit-identical, for both samplers, also after a partial group.
#[test]
fn skip_4d_keeps_the_layout() {
    for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
        for i in [0u64, 1, 5, 70_000] {
            let mut a = PixelSampler::new(kind, 9, 1234, i);
            let mut b = a;
            let _ = a.next_1d(); // a partial camera group
            let _ = b.next_1d();
            let _ = a.next_4d();
            b.skip_4d();
            for _ in 0..6 {
                assert_eq!(a.next_4d().map(f32::to_bits), b.next_4d().map(f32::to_bits));
            }
        }
    }
}

/// The table-driven first 4D set is the crate's `sample_4d` bit for bit, for
/// every index of a sequence and a spread of seeds.
#[test]
fn sobol_4d_first_set_matches_the_crate() {
    use lumis_sampling::sampler::sobol_4d_first_set;
    for seed in [0u32, 1, 0x9e37_79b9, 0xffff_ffff, 0x1234_5678] {
        for i in 0..(1u32 << 16) {
            let ours = sobol_4d_first_set(i, seed).map(f32::to_bits);
            let theirs = sobol_burley::sample_4d(i, 0, seed).map(f32::to_bits);
            assert_eq!(ours, theirs, "index {i}, seed {seed:#x}");
        }
    }
}

/// The four-group form (AVX2 where the CPU has it) is four first sets bit
/// for bit, for every index and several sets of seeds.
#[test]
fn sobol_4d_first_set_quad_is_four_first_sets() {
    use lumis_sampling::sampler::{sobol_4d_first_set, sobol_4d_first_set_quad};
    let seeds = [0u32, 1, 0x9e37_79b9, 0xffff_ffff, 0x1234_5678, 0x8000_0000];
    for k in 0..seeds.len() {
        let four = [0, 1, 2, 3].map(|j| seeds[(k + j) % seeds.len()]);
        for i in 0..(1u32 << 16) {
            let got = sobol_4d_first_set_quad(i, four).map(|p| p.map(f32::to_bits));
            for (j, &seed) in four.iter().enumerate() {
                assert_eq!(
                    got[j],
                    sobol_4d_first_set(i, seed).map(f32::to_bits),
                    "index {i}, seed {seed:#x} in lane group {j}"
                );
            }
        }
    }
}

/// `precompute_next_groups` changes no number drawn, wherever it is called:
/// between groups, inside one, twice in a row, before a skipped group, and
/// past the sequence's groups.
#[test]
fn precomputing_groups_changes_no_number() {
    for kind in SamplerKind::ALL {
        for pattern in 0u32..64 {
            let mut a = PixelSampler::new(kind, 11, u64::from(pattern), 5);
            let mut b = PixelSampler::new(kind, 11, u64::from(pattern), 5);
            let mut calls = Pcg32::new(u64::from(pattern), 3);
            for step in 0..(SOBOL_GROUPS as usize + 8) {
                for _ in 0..calls.next_u32() % 3 {
                    b.precompute_next_groups();
                }
                match (step + pattern as usize) % 5 {
                    0 => assert_eq!(a.next_1d().to_bits(), b.next_1d().to_bits()),
                    1 => assert_eq!(a.next_2d(), b.next_2d()),
                    2 => {
                        a.skip_4d();
                        b.skip_4d();
                    }
                    _ => assert_eq!(
                        a.next_4d().map(f32::to_bits),
                        b.next_4d().map(f32::to_bits),
                        "{kind} pattern {pattern} step {step}"
                    ),
                }
            }
        }
    }
}
