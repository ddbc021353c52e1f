//! Ray counts by kind.

use std::ops::{Add, AddAssign};

/// Rays traced, by kind. Counted per tile and summed after each pass, so
/// counting costs no contention.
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
