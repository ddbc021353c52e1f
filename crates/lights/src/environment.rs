//! The environment light (at most one): radiance of escaping rays.
//!
//! Placeholder of the light-crate skeleton; the `envpunct` helper (issue 14)
//! fills it (map, importance sampling, `pdf`). Until then it is a constant
//! radiance that no loader creates.

use glam::Vec3;
use lumis_materials::Rgb;

/// Environment light (placeholder: constant radiance).
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    /// Constant radiance (placeholder).
    pub radiance: Rgb,
}

impl Environment {
    /// Radiance arriving from direction `wi` (unit, world space).
    #[inline]
    pub fn eval(&self, _wi: Vec3) -> Rgb {
        self.radiance
    }
}
