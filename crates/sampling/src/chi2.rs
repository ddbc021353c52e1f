//! Chi-square goodness-of-fit harness for samplers (feature `testing`).
//!
//! The procedure follows Mitsuba's and pbrt's sampling tests: draw many
//! samples, histogram them, compare each cell with the count expected from
//! the claimed density integrated over the cell, pool cells whose expected
//! count is too small for the χ² approximation, and compute a p-value. A
//! test *passes* at significance `alpha` if `p ≥ alpha`; run `k` tests with
//! the per-test level [`sidak_alpha`]`(alpha, k)` so that the whole family
//! has false-rejection probability `alpha`. With fixed seeds a test is then
//! deterministic: it never flakes, yet a wrong density is rejected.
//!
//! ```
//! use lumis_sampling::chi2::{sphere_chi2, integrate_sphere, sidak_alpha, SphereChi2};
//! use lumis_sampling::warp;
//!
//! let pdf = |w: glam::Vec3| f64::from(warp::cosine_hemisphere_pdf(w.z));
//! assert!((integrate_sphere(&pdf, 16, 32) - 1.0).abs() < 1e-6);
//! let params = SphereChi2 { res_cos: 16, res_phi: 32, samples: 100_000, seed: 1 };
//! let outcome = sphere_chi2(
//!     params,
//!     |rng| Some(warp::square_to_cosine_hemisphere(rng.next_2d())),
//!     pdf,
//! );
//! assert!(outcome.passes(sidak_alpha(0.01, 1)), "{outcome}");
//! ```

use crate::rng::Pcg32;
use glam::Vec3;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::TAU;
use std::fmt;

/// Result of a chi-square test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chi2Outcome {
    /// Pearson's statistic `Σ (O − E)² / E` over the pooled bins (`+∞` if
    /// samples fell where the density is zero, or samples were invalid).
    pub statistic: f64,
    /// Degrees of freedom: number of bins after pooling − 1.
    pub dof: usize,
    /// Probability of a statistic at least this large if the sampler is
    /// correct (upper tail of χ²(dof)); 0 for impossible observations, 1
    /// when there are too few bins to test anything.
    pub p_value: f64,
}

impl Chi2Outcome {
    /// `true` if the null hypothesis (sampler matches density) is *not*
    /// rejected at significance `alpha`, i.e. `p_value ≥ alpha`.
    #[inline]
    #[must_use]
    pub fn passes(&self, alpha: f64) -> bool {
        self.p_value >= alpha
    }

    fn impossible(dof: usize) -> Self {
        Self {
            statistic: f64::INFINITY,
            dof,
            p_value: 0.0,
        }
    }
}

impl fmt::Display for Chi2Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "chi2 = {:.3}, dof = {}, p = {:.3e}",
            self.statistic, self.dof, self.p_value
        )
    }
}

/// Šidák-corrected per-test significance for `tests` independent tests with
/// family-wise significance `alpha`: `1 − (1 − alpha)^(1/tests)` (computed
/// with `ln_1p`/`exp_m1` for accuracy). `tests == 0` is treated as 1.
///
/// ```
/// use lumis_sampling::chi2::sidak_alpha;
/// assert!((sidak_alpha(0.01, 1) - 0.01).abs() < 1e-15);
/// assert!(sidak_alpha(0.01, 10) < 0.001006 && sidak_alpha(0.01, 10) > 0.001004);
/// ```
#[must_use]
pub fn sidak_alpha(alpha: f64, tests: usize) -> f64 {
    let k = tests.max(1) as f64;
    -((-alpha).ln_1p() / k).exp_m1()
}

/// Pearson's chi-square test of `observed` counts against `expected`
/// counts (same length; the caller scales `expected` to the same total).
///
/// Bins with `expected < min_expected` (5 is the usual rule) are pooled
/// into a single bin; if that pooled bin is itself below `min_expected` it
/// is merged into the smallest remaining bin. `dof` = bins after pooling − 1.
/// Any observation in a bin with expected count exactly 0 (or a negative /
/// non-finite entry) makes the test fail outright (`p = 0`): the sampler
/// produced something its density says is impossible.
///
/// ```
/// use lumis_sampling::chi2::chi2_test;
/// let fair = chi2_test(&[98.0, 103.0, 99.0], &[100.0, 100.0, 100.0], 5.0);
/// assert_eq!(fair.dof, 2);
/// assert!(fair.passes(0.01));
/// let biased = chi2_test(&[150.0, 50.0, 100.0], &[100.0, 100.0, 100.0], 5.0);
/// assert!(!biased.passes(0.01));
/// ```
#[must_use]
pub fn chi2_test(observed: &[f64], expected: &[f64], min_expected: f64) -> Chi2Outcome {
    assert_eq!(
        observed.len(),
        expected.len(),
        "chi2_test: observed and expected differ in length"
    );
    let mut bins: Vec<(f64, f64)> = Vec::with_capacity(observed.len() + 1);
    let (mut pool_o, mut pool_e) = (0.0f64, 0.0f64);
    for (&o, &e) in observed.iter().zip(expected) {
        if !(o.is_finite() && e.is_finite() && o >= 0.0 && e >= 0.0) || (e == 0.0 && o > 0.0) {
            return Chi2Outcome::impossible(observed.len().saturating_sub(1));
        }
        if e < min_expected {
            pool_o += o;
            pool_e += e;
        } else {
            bins.push((o, e));
        }
    }
    if pool_e >= min_expected || (pool_e > 0.0 && bins.is_empty()) {
        bins.push((pool_o, pool_e));
    } else if pool_e > 0.0 || pool_o > 0.0 {
        // Too small to stand alone: fold into the smallest bin.
        let smallest = bins
            .iter_mut()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("bins is non-empty here");
        smallest.0 += pool_o;
        smallest.1 += pool_e;
    }
    if bins.len() < 2 {
        return Chi2Outcome {
            statistic: 0.0,
            dof: 0,
            p_value: 1.0,
        };
    }
    let statistic: f64 = bins.iter().map(|&(o, e)| (o - e) * (o - e) / e).sum();
    let dof = bins.len() - 1;
    let p_value = ChiSquared::new(dof as f64)
        .map(|d| d.sf(statistic))
        .unwrap_or(0.0);
    Chi2Outcome {
        statistic,
        dof,
        p_value,
    }
}

/// Parameters of [`sphere_chi2`]: a grid of `res_cos × res_phi` cells
/// uniform in `cos θ ∈ [−1, 1]` and `φ ∈ [0, 2π)` (so every cell has the
/// same solid angle `4π / (res_cos·res_phi)`), `samples` draws, and the
/// seed of the [`Pcg32`] handed to the sampler.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SphereChi2 {
    /// Cells in `cos θ`; keep it even so the equator is a cell boundary
    /// (hemispherical densities are discontinuous there).
    pub res_cos: usize,
    /// Cells in `φ`.
    pub res_phi: usize,
    /// Number of samples drawn.
    pub samples: usize,
    /// Seed of the generator passed to the sampler (stream fixed).
    pub seed: u64,
}

impl Default for SphereChi2 {
    /// 16 × 32 cells, 200 000 samples (≈ 390 expected per cell for a
    /// uniform density), seed 0.
    fn default() -> Self {
        Self {
            res_cos: 16,
            res_phi: 32,
            samples: 200_000,
            seed: 0,
        }
    }
}

/// Composite Simpson intervals per cell and axis (even). The densities of
/// interest are smooth inside a cell; 8 intervals integrate polynomials of
/// degree 3 in `(cos θ, φ)` exactly and smooth lobes to ~1e-8.
const SIMPSON_INTERVALS: usize = 8;

#[inline]
fn direction(cos_theta: f64, phi: f64) -> Vec3 {
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (s, c) = phi.sin_cos();
    Vec3::new(
        (sin_theta * c) as f32,
        (sin_theta * s) as f32,
        cos_theta as f32,
    )
}

#[inline]
fn simpson_weight(i: usize, n: usize) -> f64 {
    if i == 0 || i == n {
        1.0
    } else if i % 2 == 1 {
        4.0
    } else {
        2.0
    }
}

/// Fraction of a cell's width by which the outermost Simpson nodes are
/// pulled inside the cell. Densities are often discontinuous exactly on a
/// cell boundary (a hemispherical lobe at `cos θ = 0`, `x > 0` splits in
/// `φ`); evaluating there would credit one cell with its neighbour's value.
/// Using the one-sided limit instead costs an error of order `1e-6 · f′`.
const EDGE_INSET: f64 = 1e-6;

/// `∫ pdf dω` over one cell `[c0, c1] × [p0, p1]` in `(cos θ, φ)`, with
/// `dω = d(cos θ) dφ`, by composite Simpson's rule (nodes at the cell's
/// edges taken just inside, see [`EDGE_INSET`]).
fn integrate_cell(pdf: &impl Fn(Vec3) -> f64, c0: f64, c1: f64, p0: f64, p1: f64) -> f64 {
    let n = SIMPSON_INTERVALS;
    let (hc, hp) = ((c1 - c0) / n as f64, (p1 - p0) / n as f64);
    let node = |lo: f64, h: f64, i: usize| {
        let inset = EDGE_INSET * h * n as f64;
        if i == 0 {
            lo + inset
        } else if i == n {
            lo + h * n as f64 - inset
        } else {
            lo + h * i as f64
        }
    };
    let mut sum = 0.0;
    for i in 0..=n {
        let c = node(c0, hc, i);
        let wi = simpson_weight(i, n);
        for j in 0..=n {
            let p = node(p0, hp, j);
            let v = pdf(direction(c, p));
            // A density must be finite and non-negative; anything else makes
            // the cell "impossible" and is reported through a NaN mass.
            let v = if v.is_finite() && v >= 0.0 {
                v
            } else {
                f64::NAN
            };
            sum += wi * simpson_weight(j, n) * v;
        }
    }
    sum * hc * hp / 9.0
}

/// The probability mass of `pdf` (a solid-angle density) in every cell of a
/// `res_cos × res_phi` grid over the sphere (row-major, `cos θ` index
/// major, cell `(i, j)` covering `cos θ ∈ [−1 + 2i/res_cos, −1 + 2(i+1)/res_cos]`
/// and `φ ∈ [2πj/res_phi, 2π(j+1)/res_phi]`), by composite Simpson
/// quadrature in `(cos θ, φ)`. NaN for a cell where `pdf` returned a
/// negative or non-finite value.
#[must_use]
pub fn sphere_cell_masses(pdf: &impl Fn(Vec3) -> f64, res_cos: usize, res_phi: usize) -> Vec<f64> {
    let (res_cos, res_phi) = (res_cos.max(1), res_phi.max(1));
    let (dc, dp) = (2.0 / res_cos as f64, TAU / res_phi as f64);
    let mut masses = Vec::with_capacity(res_cos * res_phi);
    for i in 0..res_cos {
        let c0 = -1.0 + dc * i as f64;
        for j in 0..res_phi {
            let p0 = dp * j as f64;
            masses.push(integrate_cell(pdf, c0, c0 + dc, p0, p0 + dp));
        }
    }
    masses
}

/// `∫_{S²} pdf(ω) dω`, by the same quadrature as [`sphere_chi2`] over a
/// `res_cos × res_phi` grid; should be 1 for a density that never fails
/// (less if part of the mass is absorbed). NaN if `pdf` returned a negative
/// or non-finite value anywhere it was evaluated.
///
/// ```
/// use lumis_sampling::chi2::integrate_sphere;
/// let uniform = |_w: glam::Vec3| 0.25 / std::f64::consts::PI;
/// assert!((integrate_sphere(&uniform, 8, 16) - 1.0).abs() < 1e-12);
/// ```
#[must_use]
pub fn integrate_sphere(pdf: &impl Fn(Vec3) -> f64, res_cos: usize, res_phi: usize) -> f64 {
    sphere_cell_masses(pdf, res_cos, res_phi).iter().sum()
}

/// Index of the `(cos θ, φ)` cell containing unit direction `w`.
#[inline]
fn cell_of(w: Vec3, res_cos: usize, res_phi: usize) -> usize {
    let (x, y, z) = (f64::from(w.x), f64::from(w.y), f64::from(w.z));
    let c = ((z.clamp(-1.0, 1.0) + 1.0) * 0.5 * res_cos as f64) as usize;
    let mut phi = y.atan2(x);
    if phi < 0.0 {
        phi += TAU;
    }
    let p = (phi / TAU * res_phi as f64) as usize;
    c.min(res_cos - 1) * res_phi + p.min(res_phi - 1)
}

/// Chi-square test of a direction sampler against its claimed solid-angle
/// density over the whole sphere.
///
/// `sample` receives a [`Pcg32`] seeded from `params.seed` and returns a
/// unit direction, or `None` if the sample was absorbed / failed (e.g. a
/// BSDF lobe with albedo < 1 or a direction below the surface that the
/// sampler rejects). `pdf` is the density of the returned directions
/// **with respect to solid angle over the whole sampling process**, so it
/// integrates to `1 − P(None)`.
///
/// Observed counts are histogrammed on the `(cos θ, φ)` grid; the expected
/// count of each cell is `samples · ∫_cell pdf dω` (see
/// [`sphere_cell_masses`]); a final bin holds the `None` count against the
/// expected missing mass `samples · (1 − ∫ pdf)` (clamped at 0). Cells with
/// expected count < 5 are pooled by [`chi2_test`]. A direction that is not
/// finite or not unit length (|‖w‖ − 1| > 1e-3) fails the test outright.
/// For a delta lobe use a different test: a Dirac density cannot be
/// histogrammed against a pdf.
#[must_use]
pub fn sphere_chi2(
    params: SphereChi2,
    mut sample: impl FnMut(&mut Pcg32) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
) -> Chi2Outcome {
    let (res_cos, res_phi) = (params.res_cos.max(1), params.res_phi.max(1));
    let cells = res_cos * res_phi;
    let mut observed = vec![0.0f64; cells + 1];
    let mut rng = Pcg32::new(params.seed, 0x6c75_6d69_735f_6332); // "lumis_c2"
    for _ in 0..params.samples {
        match sample(&mut rng) {
            Some(w) => {
                if !w.is_finite() || (w.length() - 1.0).abs() > 1e-3 {
                    return Chi2Outcome::impossible(cells);
                }
                observed[cell_of(w, res_cos, res_phi)] += 1.0;
            }
            None => observed[cells] += 1.0,
        }
    }
    let n = params.samples as f64;
    let masses = sphere_cell_masses(&pdf, res_cos, res_phi);
    if masses.iter().any(|m| !m.is_finite()) {
        return Chi2Outcome::impossible(cells);
    }
    let total: f64 = masses.iter().sum();
    let mut expected: Vec<f64> = masses.iter().map(|m| m * n).collect();
    // Round-off can make 1 − ∫pdf slightly negative for lossless samplers.
    expected.push((1.0 - total).max(0.0) * n);
    chi2_test(&observed, &expected, 5.0)
}
