//! Piecewise-constant 1D and 2D distributions on `[0, 1)` and `[0, 1)²`,
//! sampled by CDF inversion.
//!
//! pbrt-v4's `PiecewiseConstant1D` / `PiecewiseConstant2D` (§A.4.1 and §A.4.2;
//! 2D: a marginal density over rows times one conditional density per row).
//! The warp is continuous and monotone in each coordinate (inside a bin the
//! sample moves linearly with the uniform), so stratified or low-discrepancy
//! uniforms stay well distributed, and it is exactly invertible
//! ([`Distribution2D::invert`]). Alias tables would be O(1) instead of
//! O(log n) but scramble neighbouring uniforms across the domain.
//!
//! Cumulative sums are computed in `f64` and stored in `f32` with the last
//! entry exactly 1; the densities returned are the exact densities of the
//! stored tables (to `f32` rounding of a division), so that MIS and
//! chi-square tests see the density the sampler really has.

use glam::Vec2;

/// A piecewise-constant density on `[0, 1)` with `n` equal bins of weights
/// `f_i ≥ 0`: p(x) = f_i / (Σf / n) on bin i. All-zero weights give the
/// uniform density.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    /// Bin weights (non-negative, finite; zeros where the input was NaN/negative).
    func: Vec<f32>,
    /// cdf[0] = 0, cdf[n] = 1, non-decreasing; length n + 1.
    cdf: Vec<f32>,
    /// ∫f over [0, 1) = Σf / n (0 when all weights are 0).
    integral: f64,
}

impl Distribution1D {
    /// Build from bin weights. Negative, NaN or infinite weights count as 0.
    /// An empty slice is treated as one bin of weight 0.
    pub fn new(weights: &[f32]) -> Distribution1D {
        let mut func: Vec<f32> = weights
            .iter()
            .map(|&w| if w.is_finite() && w > 0.0 { w } else { 0.0 })
            .collect();
        if func.is_empty() {
            func.push(0.0);
        }
        let n = func.len();
        let total: f64 = func.iter().map(|&w| w as f64).sum();
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f32);
        if total > 0.0 && total.is_finite() {
            let mut acc = 0.0f64;
            for &w in &func {
                acc += w as f64;
                cdf.push((acc / total) as f32);
            }
        } else {
            // Uniform fallback (pbrt-v4 does the same).
            for i in 1..=n {
                cdf.push((i as f64 / n as f64) as f32);
            }
        }
        cdf[n] = 1.0;
        let integral = if total.is_finite() {
            total / n as f64
        } else {
            0.0
        };
        Distribution1D {
            func,
            cdf,
            integral,
        }
    }

    /// Number of bins.
    #[inline]
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// Never true (an empty input makes one bin).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// ∫ f over [0, 1) (Σf / n); 0 when every weight is 0.
    #[inline]
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Bin weights as stored.
    #[inline]
    pub fn func(&self) -> &[f32] {
        &self.func
    }

    /// Probability mass of bin `i` (`cdf[i+1] − cdf[i]`); 0 out of range.
    #[inline]
    pub fn bin_mass(&self, i: usize) -> f32 {
        if i + 1 < self.cdf.len() {
            self.cdf[i + 1] - self.cdf[i]
        } else {
            0.0
        }
    }

    /// The bin containing the uniform `u`: the last i with cdf[i] ≤ u, so a
    /// bin of zero mass is never returned for u in [0, 1).
    #[inline]
    fn find_bin(&self, u: f32) -> usize {
        // partition_point: first index with cdf[idx] > u; the bin is idx − 1.
        let idx = self.cdf.partition_point(|&c| c <= u);
        idx.saturating_sub(1).min(self.func.len() - 1)
    }

    /// Sample x in [0, 1) from `u` in [0, 1); returns (x, density p(x), bin).
    ///
    /// Inside bin i: x = (i + (u − cdf_i)/(cdf_{i+1} − cdf_i)) / n, density
    /// n · (cdf_{i+1} − cdf_i) (= f_i / ∫f).
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len();
        let u = u.clamp(0.0, 1.0);
        let i = self.find_bin(u);
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        let mass = c1 - c0;
        let du = if mass > 0.0 {
            ((u - c0) / mass).clamp(0.0, 1.0)
        } else {
            0.0
        };
        // Keep x < 1 (a sample at exactly 1 would map outside the last bin).
        let x = ((i as f32 + du) / n as f32).min(ONE_MINUS_EPSILON);
        (x, mass * n as f32, i)
    }

    /// Density at x in [0, 1): n · (cdf_{i+1} − cdf_i) for the bin i holding x;
    /// 0 outside [0, 1].
    #[inline]
    pub fn pdf(&self, x: f32) -> f32 {
        if !(0.0..=1.0).contains(&x) {
            return 0.0;
        }
        let n = self.func.len();
        let i = ((x * n as f32) as usize).min(n - 1);
        self.bin_mass(i) * n as f32
    }

    /// Inverse of [`Distribution1D::sample`]: the uniform u that maps to x
    /// (u = cdf_i + (x·n − i)(cdf_{i+1} − cdf_i)). `None` outside [0, 1].
    #[inline]
    pub fn invert(&self, x: f32) -> Option<f32> {
        if !(0.0..=1.0).contains(&x) {
            return None;
        }
        let n = self.func.len();
        let i = ((x * n as f32) as usize).min(n - 1);
        let dx = (x * n as f32 - i as f32).clamp(0.0, 1.0);
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        Some(c0 + dx * (c1 - c0))
    }
}

/// Largest f32 below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// A piecewise-constant density on `[0, 1)²` over an `nu × nv` grid of
/// weights (row-major, `nu` columns per row; row `j` covers v in
/// [j/nv, (j+1)/nv)): p(u, v) = f(u, v) / ∫f. Sampled as pbrt-v4's
/// `PiecewiseConstant2D`: v from the marginal over rows (weights = row
/// integrals), then u from that row's conditional.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// Build from `nu × nv` weights, row-major (row `j`, column `i` at
    /// `weights[j * nu + i]`). `None` when `nu` or `nv` is 0 or the length is not
    /// `nu · nv`. All-zero weights give the uniform density.
    pub fn new(weights: &[f32], nu: usize, nv: usize) -> Option<Distribution2D> {
        if nu == 0 || nv == 0 || nu.checked_mul(nv)? != weights.len() {
            return None;
        }
        let conditional: Vec<Distribution1D> =
            weights.chunks_exact(nu).map(Distribution1D::new).collect();
        let row_int: Vec<f32> = conditional.iter().map(|c| c.integral() as f32).collect();
        let marginal = Distribution1D::new(&row_int);
        Some(Distribution2D {
            conditional,
            marginal,
        })
    }

    /// Grid size (nu columns, nv rows).
    #[inline]
    pub fn resolution(&self) -> (usize, usize) {
        (self.conditional[0].len(), self.conditional.len())
    }

    /// ∫ f over [0, 1)².
    #[inline]
    pub fn integral(&self) -> f64 {
        self.marginal.integral()
    }

    /// Sample a point of [0, 1)² from uniforms `u` (u.x → column via the
    /// conditional, u.y → row via the marginal); returns the point and its
    /// density p(u, v) = p_marginal(v) · p_conditional(u | v).
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (v, pdf_v, row) = self.marginal.sample(u.y);
        let (x, pdf_u, _) = self.conditional[row].sample(u.x);
        (Vec2::new(x, v), pdf_v * pdf_u)
    }

    /// Density of [`Distribution2D::sample`] at `p` (0 outside [0, 1]²).
    #[inline]
    pub fn pdf(&self, p: Vec2) -> f32 {
        if !(0.0..=1.0).contains(&p.x) || !(0.0..=1.0).contains(&p.y) {
            return 0.0;
        }
        let nv = self.conditional.len();
        let row = ((p.y * nv as f32) as usize).min(nv - 1);
        self.marginal.pdf(p.y) * self.conditional[row].pdf(p.x)
    }

    /// Inverse of [`Distribution2D::sample`]: the uniforms that map to `p`
    /// (`None` outside [0, 1]²).
    #[inline]
    pub fn invert(&self, p: Vec2) -> Option<Vec2> {
        let uy = self.marginal.invert(p.y)?;
        let nv = self.conditional.len();
        let row = ((p.y * nv as f32) as usize).min(nv - 1);
        let ux = self.conditional[row].invert(p.x)?;
        Some(Vec2::new(ux, uy))
    }
}
