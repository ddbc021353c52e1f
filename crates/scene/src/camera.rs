//! The pinhole camera of a scene: position, orientation and field of view.
//!
//! Conventions (SCENES.md, "Camera"): the camera looks down `forward` with
//! `up` pointing to the top of the image; `yfov` is the full vertical field of
//! view in radians; there is no near or far clipping distance. Auto-framing
//! looks at the whole bounding box from +Z with a 40° vertical field of view.

use glam::{Mat4, Vec2, Vec3};

/// Vertical field of view used by auto-framing, in degrees (SCENES.md).
pub const AUTO_FRAME_YFOV_DEGREES: f32 = 40.0;

/// A perspective pinhole camera.
///
/// Invariants (kept by every constructor): `forward` and `up` are unit,
/// mutually orthogonal, finite; `yfov` is in (0, π).
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Name of the glTF camera node (or camera) this came from, if any.
    pub name: Option<String>,
    /// Centre of projection, world space.
    pub position: Vec3,
    /// Viewing direction, unit.
    pub forward: Vec3,
    /// Image-up direction, unit and orthogonal to `forward`.
    pub up: Vec3,
    /// Full vertical field of view, radians.
    pub yfov: f32,
    /// Width / height from the scene file (glTF `aspectRatio`), if given.
    pub aspect: Option<f32>,
}

impl Default for Camera {
    /// At the origin, looking down −Z with +Y up, 40° vertical field of view.
    fn default() -> Self {
        Camera {
            name: None,
            position: Vec3::ZERO,
            forward: Vec3::NEG_Z,
            up: Vec3::Y,
            yfov: AUTO_FRAME_YFOV_DEGREES.to_radians(),
            aspect: None,
        }
    }
}

/// Clamp a vertical field of view (radians) into the open interval (0, π);
/// non-finite values give the auto-framing default.
fn sane_yfov(yfov: f32) -> f32 {
    if !yfov.is_finite() {
        return AUTO_FRAME_YFOV_DEGREES.to_radians();
    }
    yfov.clamp(1e-4, std::f32::consts::PI - 1e-4)
}

/// Orthonormalise (`forward`, `up`) by Gram–Schmidt, with fallbacks so the
/// result is always finite and unit: a degenerate `forward` becomes −Z, an
/// `up` parallel to `forward` is replaced by the world axis least aligned with it.
fn orthonormal(forward: Vec3, up: Vec3) -> (Vec3, Vec3) {
    let f = forward.try_normalize().unwrap_or(Vec3::NEG_Z);
    let mut u = (up - f * up.dot(f)).try_normalize();
    if u.is_none() {
        // Pick the axis least parallel to f, then project it.
        let a = f.abs();
        let axis = if a.x <= a.y && a.x <= a.z {
            Vec3::X
        } else if a.y <= a.z {
            Vec3::Y
        } else {
            Vec3::Z
        };
        u = (axis - f * axis.dot(f)).try_normalize();
    }
    (f, u.unwrap_or(Vec3::Y))
}

impl Camera {
    /// A camera at `from` looking at `at`, with `up` projected orthogonal to the
    /// view direction, and a vertical field of view of `yfov_degrees`.
    ///
    /// Degenerate input never gives NaN: a non-finite `from` is the origin,
    /// `from == at` looks down −Z, an `up`
    /// parallel to the view direction is replaced by a perpendicular axis, and a
    /// field of view outside (0°, 180°) is clamped.
    ///
    /// ```
    /// use glam::Vec3;
    /// use lumis_scene::Camera;
    /// let c = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 40.0);
    /// assert!((c.forward - Vec3::NEG_Z).length() < 1e-6);
    /// assert!((c.yfov - 40f32.to_radians()).abs() < 1e-6);
    /// ```
    pub fn look_at(from: Vec3, at: Vec3, up: Vec3, yfov_degrees: f32) -> Camera {
        let (forward, up) = orthonormal(at - from, up);
        Camera {
            name: None,
            position: if from.is_finite() { from } else { Vec3::ZERO },
            forward,
            up,
            yfov: sane_yfov(yfov_degrees.to_radians()),
            aspect: None,
        }
    }

    /// Auto-framing (SCENES.md): the box `[min, max]` seen from +Z with a 40°
    /// vertical field of view, far enough that its bounding sphere (centre
    /// c = (min+max)/2, radius r = |max−min|/2) fits the vertical field of view:
    /// distance d = r / sin(fov/2) from c along +Z.
    ///
    /// An empty or non-finite box frames the unit cube at the origin.
    ///
    /// ```
    /// use glam::Vec3;
    /// use lumis_scene::Camera;
    /// let c = Camera::frame_bounds(Vec3::splat(-1.0), Vec3::splat(1.0));
    /// assert!(c.position.z > 3.0_f32.sqrt());
    /// assert!((c.forward - Vec3::NEG_Z).length() < 1e-6);
    /// ```
    pub fn frame_bounds(min: Vec3, max: Vec3) -> Camera {
        let (min, max) = if min.is_finite() && max.is_finite() && min.cmple(max).all() {
            (min, max)
        } else {
            (Vec3::splat(-0.5), Vec3::splat(0.5))
        };
        let centre = 0.5 * (min + max);
        let mut radius = 0.5 * (max - min).length();
        if radius.is_nan() || radius <= 0.0 || !radius.is_finite() {
            // A single point (or a flat degenerate box): any positive distance works.
            radius = centre.abs().max_element().max(1.0) * 1e-3;
        }
        let half = 0.5 * AUTO_FRAME_YFOV_DEGREES.to_radians();
        let distance = radius / half.sin();
        Camera::look_at(
            centre + Vec3::Z * distance,
            centre,
            Vec3::Y,
            AUTO_FRAME_YFOV_DEGREES,
        )
    }

    /// A camera from a glTF-style camera-to-world matrix: position from the
    /// translation, looking down the local −Z with local +Y up. Any scale or
    /// shear in `m` is ignored (the axes are orthonormalised).
    pub fn from_world_matrix(m: &Mat4, yfov: f32, aspect: Option<f32>) -> Camera {
        let position = m.w_axis.truncate();
        let (forward, up) = orthonormal(-m.z_axis.truncate(), m.y_axis.truncate());
        Camera {
            name: None,
            position: if position.is_finite() {
                position
            } else {
                Vec3::ZERO
            },
            forward,
            up,
            yfov: sane_yfov(yfov),
            aspect: aspect.filter(|a| a.is_finite() && *a > 0.0),
        }
    }

    /// The unit right vector, `forward × up`.
    #[inline]
    pub fn right(&self) -> Vec3 {
        self.forward.cross(self.up)
    }

    /// Direction (not normalised) of the primary ray through the film point
    /// `ndc` ∈ [−1, 1]², x to the right and y up, for an image of
    /// width / height `aspect`: `forward + ndc.x·tan(yfov/2)·aspect·right + ndc.y·tan(yfov/2)·up`.
    #[inline]
    pub fn ray_direction(&self, ndc: Vec2, aspect: f32) -> Vec3 {
        let t = (0.5 * self.yfov).tan();
        self.forward + self.right() * (ndc.x * t * aspect) + self.up * (ndc.y * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_degenerate_is_finite() {
        for (from, at, up) in [
            (Vec3::ZERO, Vec3::ZERO, Vec3::Y),
            (Vec3::ZERO, Vec3::Y, Vec3::Y),
            (Vec3::ZERO, Vec3::X, Vec3::ZERO),
        ] {
            let c = Camera::look_at(from, at, up, 400.0);
            assert!(c.forward.is_finite() && c.up.is_finite());
            assert!((c.forward.length() - 1.0).abs() < 1e-5);
            assert!((c.up.length() - 1.0).abs() < 1e-5);
            assert!(c.forward.dot(c.up).abs() < 1e-5);
            assert!(c.yfov < std::f32::consts::PI);
        }
    }

    #[test]
    fn frame_bounds_contains_sphere() {
        let (min, max) = (Vec3::new(-1.0, 0.0, -2.0), Vec3::new(3.0, 2.0, 1.0));
        let c = Camera::frame_bounds(min, max);
        let centre = 0.5 * (min + max);
        let r = 0.5 * (max - min).length();
        let d = (c.position - centre).length();
        // Angular radius of the sphere is at most half the field of view.
        assert!((r / d).asin() <= 0.5 * c.yfov + 1e-5);
        assert!(c.position.z > max.z);
        let empty = Camera::frame_bounds(Vec3::INFINITY, Vec3::NEG_INFINITY);
        assert!(empty.position.is_finite());
    }

    #[test]
    fn world_matrix_ignores_scale() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::splat(1000.0),
            glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
            Vec3::new(1.0, 2.0, 3.0),
        );
        let c = Camera::from_world_matrix(&m, 0.5, Some(1.0));
        assert!((c.position - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-4);
        // Rotating −Z by +90° about Y gives −X.
        assert!((c.forward - Vec3::NEG_X).length() < 1e-5);
        assert!((c.up - Vec3::Y).length() < 1e-5);
    }
}
