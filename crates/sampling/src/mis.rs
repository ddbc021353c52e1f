//! Multiple importance sampling weights (Veach & Guibas 1995; Veach 1997,
//! ch. 9), with pbrt-v4's signatures: `nf` samples from a technique with
//! density `f_pdf` are combined with `ng` samples from one with `g_pdf`.
//!
//! Edge cases, chosen so the weights of the two techniques still sum to 1
//! whenever at least one pdf is positive, and never NaN:
//! * `f_pdf = ∞` (a delta the other technique cannot produce): 1, or ½ if
//!   `g_pdf` is infinite too; `g_pdf = ∞` with finite `f_pdf`: 0.
//! * both zero (0/0): 0. Negative or NaN pdfs count as 0.

/// `nf · pdf` with non-positive and NaN pdfs mapped to 0.
#[inline]
fn scaled(n: u32, pdf: f32) -> f32 {
    if pdf > 0.0 { n as f32 * pdf } else { 0.0 }
}

/// Balance heuristic `f / (f + g)` with `f = nf·f_pdf`, `g = ng·g_pdf`
/// (Veach 1997, eq. 9.4). Provably good: no other weighting reduces
/// variance by much more than a factor `1 − 1/n`.
///
/// ```
/// use lumis_sampling::mis::balance_heuristic;
/// assert_eq!(balance_heuristic(1, 3.0, 1, 1.0), 0.75);
/// assert_eq!(balance_heuristic(1, 0.0, 1, 0.0), 0.0);
/// assert_eq!(balance_heuristic(1, f32::INFINITY, 1, 2.0), 1.0);
/// ```
#[inline]
#[must_use]
pub fn balance_heuristic(nf: u32, f_pdf: f32, ng: u32, g_pdf: f32) -> f32 {
    let (f, g) = (scaled(nf, f_pdf), scaled(ng, g_pdf));
    match (f.is_infinite(), g.is_infinite()) {
        (true, true) => 0.5,
        (true, false) => 1.0,
        (false, true) => 0.0,
        (false, false) => {
            let sum = f + g;
            if sum > 0.0 {
                // f ≤ sum, so the ratio is in [0, 1]; the sum may overflow
                // only if both are near f32::MAX: then halve both.
                if sum.is_finite() {
                    f / sum
                } else {
                    (0.5 * f) / (0.5 * f + 0.5 * g)
                }
            } else {
                0.0
            }
        }
    }
}

/// Power heuristic with exponent β = 2: `f² / (f² + g²)` with `f = nf·f_pdf`,
/// `g = ng·g_pdf` (Veach 1997, eq. 9.13). Evaluated through the ratio of the
/// smaller to the larger so that `f²` cannot overflow.
///
/// ```
/// use lumis_sampling::mis::power_heuristic;
/// assert!((power_heuristic(1, 3.0, 1, 1.0) - 0.9).abs() < 1e-6);
/// assert_eq!(power_heuristic(1, 0.0, 1, 0.0), 0.0);
/// assert_eq!(power_heuristic(1, 1.0, 1, f32::INFINITY), 0.0);
/// assert_eq!(power_heuristic(1, 1e30, 1, 1e30), 0.5); // no overflow
/// ```
#[inline]
#[must_use]
pub fn power_heuristic(nf: u32, f_pdf: f32, ng: u32, g_pdf: f32) -> f32 {
    let (f, g) = (scaled(nf, f_pdf), scaled(ng, g_pdf));
    match (f.is_infinite(), g.is_infinite()) {
        (true, true) => 0.5,
        (true, false) => 1.0,
        (false, true) => 0.0,
        (false, false) => {
            if f >= g {
                if f == 0.0 {
                    return 0.0; // 0/0
                }
                let r = g / f;
                1.0 / (1.0 + r * r)
            } else {
                let r = f / g;
                let r2 = r * r;
                r2 / (1.0 + r2)
            }
        }
    }
}
