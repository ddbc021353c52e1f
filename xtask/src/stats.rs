//! The statistics of the render regressions: error metrics, the per-pixel
//! Welch test for bias, Šidák and binomial bounds, and log–log fits.

use glam::Vec3;
use statrs::distribution::{Binomial, ContinuousCDF, DiscreteCDF, StudentsT};

use crate::imageio::Img;

/// ε of the relative MSE, (x − r)² / (r² + ε): keeps black pixels from
/// dominating (the usual choice, e.g. Rousselle et al. 2011, Mitsuba).
pub const REL_EPS: f64 = 1e-2;

/// Error of an image against a reference, averaged over pixels and channels.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Errors {
    pub mse: f64,
    pub rel_mse: f64,
    /// relMSE without the [`lumis_integrators::TRIM_FRACTION`] worst pixels:
    /// the checks' metric.
    pub rel_mse_trimmed: f64,
    /// `rel_mse_trimmed` with the reference's own noise taken out pixel by
    /// pixel ([`ReferenceNoise`]; each pixel's error less its share, then the
    /// same trim): an estimate of the render's own trimmed relMSE, which may
    /// come out negative for a render hardly noisier than the reference.
    /// Equal to `rel_mse_trimmed` when no noise is given.
    pub rel_mse_trimmed_net: f64,
    pub mae: f64,
}

/// MSE, relMSE and mean absolute error of `img` against `reference`, and
/// the trimmed relMSE less the reference's `noise` where it is given.
pub fn errors(img: &Img, reference: &Img, noise: Option<&ReferenceNoise>) -> Errors {
    assert_eq!((img.width, img.height), (reference.width, reference.height));
    if let Some(noise) = noise {
        assert_eq!(noise.per_pixel.len(), img.pixels.len());
    }
    let (mut se, mut rse, mut ae) = (0.0f64, 0.0f64, 0.0f64);
    let mut per_pixel = Vec::with_capacity(img.pixels.len());
    let mut per_pixel_net = Vec::with_capacity(noise.map_or(0, |_| img.pixels.len()));
    for (i, (a, r)) in img.pixels.iter().zip(&reference.pixels).enumerate() {
        let before = rse;
        for c in 0..3 {
            let (x, r) = (a[c] as f64, r[c] as f64);
            // A NaN in a test render is an error of its own; count it as huge.
            let d = if x.is_finite() { x - r } else { 1e10 };
            se += d * d;
            rse += d * d / (r * r + REL_EPS);
            ae += d.abs();
        }
        per_pixel.push(rse - before);
        if let Some(noise) = noise {
            per_pixel_net.push(rse - before - noise.per_pixel[i]);
        }
    }
    let n = (img.pixels.len() * 3).max(1) as f64;
    let trimmed = lumis_integrators::trimmed_mean(&mut per_pixel, 3);
    let trimmed_net = if noise.is_some() {
        lumis_integrators::trimmed_mean(&mut per_pixel_net, 3)
    } else {
        trimmed
    };
    Errors {
        mse: se / n,
        rel_mse: rse / n,
        rel_mse_trimmed: trimmed,
        rel_mse_trimmed_net: trimmed_net,
        mae: ae / n,
    }
}

/// The reference's own share of a render's relMSE against it.
///
/// A render `a` and the reference `r` are independent unbiased estimates of
/// one image, so E[(a − r)²] = var(a) + var(r): [`errors`] overstates a
/// render's own relMSE by the reference's share. A ratio of two renders'
/// relMSE is pulled towards 1 by it, the more so the better the renders
/// (Sobol at 64 spp is within a factor of a few of a 4096-spp independent
/// reference). Computed once per reference and size, used for every render.
pub struct ReferenceNoise {
    /// Per pixel, `Σ_c var(ref) / (ref² + REL_EPS)` over the channels.
    per_pixel: Vec<f64>,
    /// Their mean per channel: what the reference adds to the (untrimmed)
    /// relMSE in expectation.
    pub rel_mse: f64,
}

impl ReferenceNoise {
    /// The noise of `reference`, whose mean has per-pixel variance
    /// `var_of_mean`.
    pub fn new(reference: &Img, var_of_mean: &Img) -> ReferenceNoise {
        assert_eq!(
            (reference.width, reference.height),
            (var_of_mean.width, var_of_mean.height)
        );
        let per_pixel: Vec<f64> = reference
            .pixels
            .iter()
            .zip(&var_of_mean.pixels)
            .map(|(r, v)| {
                (0..3)
                    .map(|c| (r[c] as f64, v[c] as f64))
                    .filter(|(r, v)| r.is_finite() && v.is_finite())
                    .map(|(r, v)| v / (r * r + REL_EPS))
                    .sum()
            })
            .collect();
        let rel_mse = per_pixel.iter().sum::<f64>() / (per_pixel.len() * 3).max(1) as f64;
        ReferenceNoise { per_pixel, rel_mse }
    }
}

/// The per-test level that keeps the family-wise error rate at `alpha` over
/// `tests` independent tests (Šidák 1967): 1 − (1 − α)^(1/m).
pub fn sidak_alpha(alpha: f64, tests: usize) -> f64 {
    let m = tests.max(1) as f64;
    -f64::exp_m1(f64::ln_1p(-alpha) / m)
}

/// P(X ≥ k) for X ~ Binomial(n, p).
pub fn binomial_at_least(k: u64, n: u64, p: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if k > n {
        return 0.0;
    }
    let b = Binomial::new(p.clamp(0.0, 1.0), n).expect("valid binomial");
    b.sf(k - 1).clamp(0.0, 1.0)
}

/// The largest count of rejecting pixels that is still consistent with no
/// bias: the smallest k with P(X > k) ≤ α for X ~ Binomial(n, p).
pub fn binomial_bound(n: u64, p: f64, alpha: f64) -> u64 {
    let b = Binomial::new(p.clamp(0.0, 1.0), n).expect("valid binomial");
    let mut k = (n as f64 * p).floor() as u64;
    while k < n && b.sf(k) > alpha {
        k += 1;
    }
    k
}

/// One side of a Welch test at one pixel: the mean estimate, the variance
/// *of that mean* (σ²/n) and the degrees of freedom of that variance.
#[derive(Clone, Copy, Debug)]
pub struct Side {
    pub mean: f64,
    pub var_mean: f64,
    pub dof: f64,
}

/// Two-sided p-value of Welch's t-test for equal means, with the
/// Welch–Satterthwaite degrees of freedom (Welch 1947):
/// t = (m₁ − m₂)/√(v₁ + v₂), ν = (v₁ + v₂)² / (v₁²/ν₁ + v₂²/ν₂).
/// Zero variance on both sides: equal means pass, different ones fail.
pub fn welch_p(a: Side, b: Side) -> f64 {
    let d = a.mean - b.mean;
    let v = a.var_mean.max(0.0) + b.var_mean.max(0.0);
    if !d.is_finite() || !v.is_finite() {
        return 0.0;
    }
    let scale = a.mean.abs().max(b.mean.abs());
    if v <= 1e-30 * scale * scale || v == 0.0 {
        return if d.abs() <= 1e-5 * scale + 1e-9 {
            1.0
        } else {
            0.0
        };
    }
    let t = d.abs() / v.sqrt();
    let den =
        a.var_mean.max(0.0).powi(2) / a.dof.max(1.0) + b.var_mean.max(0.0).powi(2) / b.dof.max(1.0);
    let nu = if den > 0.0 {
        (v * v / den).clamp(1.0, 1e6)
    } else {
        1e6
    };
    let st = StudentsT::new(0.0, 1.0, nu).expect("valid t");
    (2.0 * st.sf(t)).clamp(0.0, 1.0)
}

/// Configuration of the per-pixel bias test.
#[derive(Clone, Copy, Debug)]
pub struct BiasTest {
    /// Level of the test at one pixel (all three channels together).
    pub alpha_pixel: f64,
    /// Level of the whole render's verdict (already Šidák-corrected for the
    /// number of renders tested in the run).
    pub alpha_render: f64,
}

/// The verdict of the bias test on one render.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct BiasOutcome {
    pub pixels: u64,
    pub rejected: u64,
    /// Largest rejected count consistent with no bias.
    pub allowed: u64,
    /// P(Binomial(n, α_pixel) ≥ rejected): the render's p-value.
    pub p_value: f64,
    pub passed: bool,
}

/// Mean and variance-of-the-mean images with the degrees of freedom of the
/// variance (K − 1 for K independent batches).
pub struct Estimate<'a> {
    pub mean: &'a Img,
    pub var_mean: &'a Img,
    pub dof: f64,
}

/// Pixel-by-pixel Welch tests (in the manner of Mitsuba 3's render tests,
/// with the test render's variance estimated too). A pixel rejects when any
/// of its channels rejects at the Šidák level for 3 tests, so a pixel rejects
/// with probability α_pixel under the null hypothesis; pixels are
/// independent (independent random streams), so the number of rejecting
/// pixels of an unbiased render is Binomial(n, α_pixel) and the render fails
/// when that count is improbable at `alpha_render`.
pub fn bias_test(reference: &Estimate, test: &Estimate, cfg: BiasTest) -> BiasOutcome {
    let alpha_c = sidak_alpha(cfg.alpha_pixel, 3);
    let mut rejected = 0u64;
    let n = reference.mean.pixels.len();
    for i in 0..n {
        let (rm, rv) = (reference.mean.pixels[i], reference.var_mean.pixels[i]);
        let (tm, tv) = (test.mean.pixels[i], test.var_mean.pixels[i]);
        let side = |m: Vec3, v: Vec3, c: usize, dof: f64| Side {
            mean: m[c] as f64,
            var_mean: v[c] as f64,
            dof,
        };
        let rejects = (0..3)
            .any(|c| welch_p(side(rm, rv, c, reference.dof), side(tm, tv, c, test.dof)) < alpha_c);
        rejected += rejects as u64;
    }
    let pixels = n as u64;
    let allowed = binomial_bound(pixels, cfg.alpha_pixel, cfg.alpha_render);
    let p_value = binomial_at_least(rejected, pixels, cfg.alpha_pixel);
    BiasOutcome {
        pixels,
        rejected,
        allowed,
        p_value,
        passed: rejected <= allowed,
    }
}

/// Running per-pixel mean and variance over independent batches (Welford).
pub struct BatchStats {
    pub count: usize,
    mean: Vec<[f64; 3]>,
    m2: Vec<[f64; 3]>,
    width: usize,
    height: usize,
}

impl BatchStats {
    pub fn new(width: usize, height: usize) -> BatchStats {
        BatchStats {
            count: 0,
            mean: vec![[0.0; 3]; width * height],
            m2: vec![[0.0; 3]; width * height],
            width,
            height,
        }
    }

    pub fn add(&mut self, img: &Img) {
        assert_eq!((img.width, img.height), (self.width, self.height));
        self.count += 1;
        let k = self.count as f64;
        for (i, p) in img.pixels.iter().enumerate() {
            for c in 0..3 {
                let x = p[c] as f64;
                let d = x - self.mean[i][c];
                self.mean[i][c] += d / k;
                self.m2[i][c] += d * (x - self.mean[i][c]);
            }
        }
    }

    /// The mean over batches.
    pub fn mean(&self) -> Img {
        self.image(|i, c| self.mean[i][c])
    }

    /// Unbiased sample variance of one batch (K − 1 in the denominator).
    pub fn batch_variance(&self) -> Img {
        let den = (self.count.max(2) - 1) as f64;
        self.image(|i, c| self.m2[i][c] / den)
    }

    /// Variance of the mean over batches: batch variance / K.
    pub fn variance_of_mean(&self) -> Img {
        let k = self.count.max(1) as f64;
        let mut v = self.batch_variance();
        for p in &mut v.pixels {
            *p /= k as f32;
        }
        v
    }

    fn image(&self, f: impl Fn(usize, usize) -> f64) -> Img {
        Img::from_fn(self.width, self.height, |x, y| {
            let i = y * self.width + x;
            Vec3::new(f(i, 0) as f32, f(i, 1) as f32, f(i, 2) as f32)
        })
    }
}

/// Least-squares line through (ln x, ln y): y ≈ e^a · x^b.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LogLogFit {
    pub slope: f64,
    pub intercept: f64,
}

impl LogLogFit {
    /// The x where the fitted line reaches `y` (None when the fit is flat or
    /// rising: the target is never reached).
    pub fn x_at(&self, y: f64) -> Option<f64> {
        if self.slope >= -1e-9 || y <= 0.0 {
            return None;
        }
        let x = ((y.ln() - self.intercept) / self.slope).exp();
        x.is_finite().then_some(x)
    }
}

/// Fits y = e^a x^b in log–log space; needs two positive points.
pub fn fit_loglog(points: &[(f64, f64)]) -> Option<LogLogFit> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    Some(LogLogFit {
        slope,
        intercept: my - slope * mx,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 (Steele et al. 2014): a self-contained generator for tests.
    struct Rng(u64);
    impl Rng {
        fn new(seed: u64, stream: u64) -> Rng {
            Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ stream)
        }
        fn next_f64(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn gauss(rng: &mut Rng) -> f64 {
        // Box–Muller; 1 − u keeps the log finite.
        let u1 = 1.0 - rng.next_f64();
        let u2 = rng.next_f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Two renders' relMSE against a noisy reference, less the reference's
    /// own (`ReferenceNoise`), give the ratio of their true relMSE: here
    /// 1/4, where the raw ratio is 1/2 (the reference's noise is half the
    /// second render's). Fixed seed; 3 × 65 536 samples put the estimate
    /// within about 1 % of 1/4.
    #[test]
    fn reference_noise_comes_out_of_a_relmse_ratio() {
        let (w, h) = (256, 256);
        let mut rng = Rng::new(11, 3);
        let (var_a, var_b, var_ref) = (0.25e-4, 1e-4, 0.5e-4);
        let mut truth = Img::new(w, h);
        for p in &mut truth.pixels {
            *p = Vec3::new(
                0.2 + rng.next_f64() as f32,
                0.2 + rng.next_f64() as f32,
                0.2 + rng.next_f64() as f32,
            );
        }
        let noisy = |var: f64, rng: &mut Rng| {
            let mut img = truth.clone();
            for p in &mut img.pixels {
                for c in 0..3 {
                    p[c] += (var.sqrt() * gauss(rng)) as f32;
                }
            }
            img
        };
        let reference = noisy(var_ref, &mut rng);
        let (a, b) = (noisy(var_a, &mut rng), noisy(var_b, &mut rng));
        let mut var = Img::new(w, h);
        for p in &mut var.pixels {
            *p = Vec3::splat(var_ref as f32);
        }
        let noise = ReferenceNoise::new(&reference, &var);
        let n = noise.rel_mse;
        let (ea, eb) = (
            errors(&a, &reference, None).rel_mse,
            errors(&b, &reference, None).rel_mse,
        );
        let raw = ea / eb;
        let net = (ea - n) / (eb - n);
        assert!((raw - 0.5).abs() < 0.02, "raw ratio {raw}");
        assert!(
            (net - 0.25).abs() < 0.01,
            "ratio without the reference's noise {net}"
        );
        // The trimmed form, pixel by pixel, agrees (Gaussian noise: the
        // trimmed 0.1 % hardly matter).
        let (ta, tb) = (
            errors(&a, &reference, Some(&noise)).rel_mse_trimmed_net,
            errors(&b, &reference, Some(&noise)).rel_mse_trimmed_net,
        );
        assert!((ta / tb - 0.25).abs() < 0.01, "trimmed ratio {}", ta / tb);
    }

    #[test]
    fn sidak_matches_closed_form() {
        assert!((sidak_alpha(0.05, 1) - 0.05).abs() < 1e-15);
        let a = sidak_alpha(0.01, 100);
        assert!(((1.0 - a).powi(100) - 0.99).abs() < 1e-12);
    }

    #[test]
    fn binomial_bound_is_tight() {
        let (n, p, alpha) = (10_000, 0.01, 1e-3);
        let k = binomial_bound(n, p, alpha);
        // P(X > k) ≤ α, P(X > k − 1) > α.
        assert!(binomial_at_least(k + 1, n, p) <= alpha);
        assert!(binomial_at_least(k, n, p) > alpha);
        assert!(k > 100 && k < 140, "{k}");
        assert_eq!(binomial_at_least(0, n, p), 1.0);
    }

    #[test]
    fn welch_edge_cases() {
        let s = |mean, var_mean| Side {
            mean,
            var_mean,
            dof: 7.0,
        };
        assert_eq!(welch_p(s(1.0, 0.0), s(1.0, 0.0)), 1.0);
        assert_eq!(welch_p(s(1.0, 0.0), s(1.1, 0.0)), 0.0);
        assert_eq!(welch_p(s(f64::NAN, 0.0), s(1.0, 0.1)), 0.0);
        assert!((welch_p(s(0.0, 1.0), s(0.0, 1.0)) - 1.0).abs() < 1e-12);
        let p = welch_p(
            Side {
                mean: 1.96,
                var_mean: 1.0,
                dof: 1e9,
            },
            Side {
                mean: 0.0,
                var_mean: 0.0,
                dof: 1e9,
            },
        );
        assert!((p - 0.05).abs() < 1e-3, "{p}");
    }

    /// Simulated renders: every pixel a Gaussian of known mean, K batches.
    fn simulate(bias: f32, seed: u64, k: usize, w: usize) -> (Img, Img) {
        let mut rng = Rng::new(seed, 7);
        let truth = |i: usize| Vec3::new(0.2 + (i % 7) as f32 * 0.1, 0.5, 1.0 + (i % 3) as f32);
        let mut st = BatchStats::new(w, w);
        for _ in 0..k {
            let img = Img::from_fn(w, w, |x, y| {
                let t = truth(y * w + x);
                Vec3::new(
                    gauss(&mut rng) as f32,
                    gauss(&mut rng) as f32,
                    gauss(&mut rng) as f32,
                ) * 0.3
                    * t
                    + t * (1.0 + bias)
            });
            st.add(&img);
        }
        (st.mean(), st.variance_of_mean())
    }

    #[test]
    fn bias_test_accepts_unbiased_and_rejects_biased() {
        let w = 64;
        let cfg = BiasTest {
            alpha_pixel: 0.01,
            alpha_render: sidak_alpha(0.01, 4),
        };
        let (rm, rv) = simulate(0.0, 1, 16, w);
        let reference = Estimate {
            mean: &rm,
            var_mean: &rv,
            dof: 15.0,
        };
        for seed in [2, 3] {
            let (tm, tv) = simulate(0.0, seed, 8, w);
            let out = bias_test(
                &reference,
                &Estimate {
                    mean: &tm,
                    var_mean: &tv,
                    dof: 7.0,
                },
                cfg,
            );
            assert!(out.passed, "unbiased rejected: {out:?}");
        }
        // The deliberately wrong variant: 10 % too bright everywhere, about
        // one standard deviation of a pixel's mean (0.3/√8 ≈ 11 %): few single
        // pixels are significant, but their count is.
        let (tm, tv) = simulate(0.10, 4, 8, w);
        let out = bias_test(
            &reference,
            &Estimate {
                mean: &tm,
                var_mean: &tv,
                dof: 7.0,
            },
            cfg,
        );
        assert!(!out.passed, "bias not caught: {out:?}");
    }

    #[test]
    fn batch_stats_match_two_pass() {
        let imgs: Vec<Img> = (0..5)
            .map(|k| Img::from_fn(2, 1, |x, _| Vec3::splat((k * k + x) as f32)))
            .collect();
        let mut st = BatchStats::new(2, 1);
        imgs.iter().for_each(|i| st.add(i));
        let xs: Vec<f64> = (0..5).map(|k| (k * k) as f64).collect();
        let m = xs.iter().sum::<f64>() / 5.0;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 4.0;
        assert!((st.mean().get(0, 0).x as f64 - m).abs() < 1e-5);
        assert!((st.batch_variance().get(0, 0).x as f64 - v).abs() < 1e-4);
        assert!((st.variance_of_mean().get(0, 0).x as f64 - v / 5.0).abs() < 1e-4);
    }

    #[test]
    fn loglog_fit_recovers_power_law() {
        let pts: Vec<(f64, f64)> = [16.0, 64.0, 256.0]
            .iter()
            .map(|&b: &f64| (b, 3.0 / b))
            .collect();
        let f = fit_loglog(&pts).unwrap();
        assert!((f.slope + 1.0).abs() < 1e-12);
        assert!((f.x_at(0.01).unwrap() - 300.0).abs() < 1e-9);
        assert!(fit_loglog(&pts[..1]).is_none());
        assert!(
            LogLogFit {
                slope: 0.1,
                intercept: 0.0
            }
            .x_at(0.01)
            .is_none()
        );
    }

    #[test]
    fn errors_of_known_images() {
        let r = Img::from_fn(2, 1, |_, _| Vec3::ONE);
        let a = Img::from_fn(2, 1, |x, _| Vec3::splat(1.0 + x as f32));
        let e = errors(&a, &r, None);
        assert!((e.mse - 0.5).abs() < 1e-12);
        assert!((e.mae - 0.5).abs() < 1e-12);
        assert!((e.rel_mse - 0.5 / 1.01).abs() < 1e-12);
        let nan = Img::from_fn(2, 1, |_, _| Vec3::NAN);
        assert!(errors(&nan, &r, None).mse > 1e19);
        // Trimming drops the worst 0.1 %: one firefly in 2000 pixels.
        let r = Img::from_fn(2000, 1, |_, _| Vec3::ONE);
        let a = Img::from_fn(2000, 1, |x, _| Vec3::splat(if x == 7 { 1e3 } else { 1.1 }));
        let e = errors(&a, &r, None);
        assert!(e.rel_mse > 100.0);
        assert!((e.rel_mse_trimmed - 0.01 / 1.01).abs() < 1e-6, "{e:?}");
    }
}
