//! Ray counts by kind, and the trimmed mean behind the trimmed relMSE that
//! `lumis diff` prints and `cargo xtask render` checks.

use std::ops::{Add, AddAssign};

/// Rays traced, by kind. Counted per tile and summed after each parallel sweep
/// of passes (`Renderer::render_pass_indices`), so counting costs no contention.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct RayCounts {
    /// Primary rays from the camera (one per sample).
    pub camera: u64,
    /// BSDF-sampled extension rays (closest hit).
    pub extension: u64,
    /// Shadow rays of light samples (any hit, `occluded`).
    pub shadow: u64,
}

impl RayCounts {
    /// All rays: camera + extension + shadow.
    ///
    /// ```
    /// use lumis_integrators::RayCounts;
    /// let c = RayCounts { camera: 1, extension: 2, shadow: 3 };
    /// assert_eq!(c.total(), 6);
    /// assert_eq!((c + c).shadow, 6);
    /// ```
    #[inline]
    pub fn total(&self) -> u64 {
        self.camera + self.extension + self.shadow
    }
}

impl Add for RayCounts {
    type Output = RayCounts;
    #[inline]
    fn add(self, o: RayCounts) -> RayCounts {
        RayCounts {
            camera: self.camera + o.camera,
            extension: self.extension + o.extension,
            shadow: self.shadow + o.shadow,
        }
    }
}

impl AddAssign for RayCounts {
    #[inline]
    fn add_assign(&mut self, o: RayCounts) {
        *self = *self + o;
    }
}

/// Share of the pixels (those with the largest relative squared errors) a
/// trimmed relMSE leaves out, as is usual in rendering papers (e.g. Müller
/// et al. 2017 drop 0.01–0.1 %). Fireflies of a path tracer have heavy
/// tails (where the variance is infinite, relMSE need not fall like
/// 1/budget at all); a few pixels then decide the untrimmed number, the
/// trimmed one follows the bulk of the image.
pub const TRIM_FRACTION: f64 = 0.001;

/// Mean of `per_pixel` without its largest [`TRIM_FRACTION`] (rounded down),
/// each value counted as `components` (a pixel's error summed over its
/// channels, say): the sum of the kept values over `kept · components`, or
/// 0 when nothing is kept. Sorts `per_pixel`.
///
/// ```
/// use lumis_integrators::trimmed_mean;
/// // 1000 pixels of error 3 summed over 3 channels, and one firefly: dropped.
/// let mut e = vec![3.0; 1000];
/// e.push(3e6);
/// assert_eq!(trimmed_mean(&mut e, 3), 1.0);
/// ```
pub fn trimmed_mean(per_pixel: &mut [f64], components: usize) -> f64 {
    per_pixel.sort_unstable_by(f64::total_cmp);
    let keep = per_pixel.len() - (per_pixel.len() as f64 * TRIM_FRACTION) as usize;
    per_pixel[..keep].iter().sum::<f64>() / (keep * components).max(1) as f64
}
