//! Pinhole camera rays.

use glam::{Vec2, Vec3};
use lumis_geometry::Ray;
use lumis_scene::Camera;

/// A pinhole camera resolved for one image size.
///
/// Raster (x, y) with y down maps to the film plane at distance 1 along
/// `forward`: s_x = (2x/W − 1)·tan(yfov/2)·W/H, s_y = (1 − 2y/H)·tan(yfov/2),
/// direction = normalize(forward + s_x·right + s_y·up) with right = forward × up
/// (glTF: the camera looks down −Z with +Y up, so right is +X).
#[derive(Clone, Copy, Debug)]
pub(crate) struct PinholeCamera {
    origin: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// Scale from [0, W)×[0, H) raster to the film plane.
    inv_size: Vec2,
    half_extent: Vec2,
}

impl PinholeCamera {
    pub(crate) fn new(camera: &Camera, width: u32, height: u32) -> Self {
        let forward = camera.forward.normalize_or(Vec3::NEG_Z);
        let mut right = forward.cross(camera.up);
        if !(right.length_squared() > 1e-12) {
            // `up` parallel to `forward` (bad input): any perpendicular will do.
            right = forward.any_orthonormal_vector();
        }
        let right = right.normalize();
        let up = right.cross(forward);
        let yfov =
            if camera.yfov.is_finite() && camera.yfov > 0.0 && camera.yfov < std::f32::consts::PI {
                camera.yfov
            } else {
                40f32.to_radians()
            };
        let tan_half = (0.5 * yfov).tan();
        let aspect = width as f32 / height as f32;
        Self {
            origin: camera.position,
            forward,
            right,
            up,
            inv_size: Vec2::new(1.0 / width as f32, 1.0 / height as f32),
            half_extent: Vec2::new(tan_half * aspect, tan_half),
        }
    }

    /// The ray through raster position (x + u.x, y + u.y) (box filter of one pixel).
    #[inline]
    pub(crate) fn ray(&self, x: u32, y: u32, u: Vec2) -> Ray {
        let r = (Vec2::new(x as f32, y as f32) + u) * self.inv_size; // in [0,1)²
        let s = Vec2::new(2.0 * r.x - 1.0, 1.0 - 2.0 * r.y) * self.half_extent;
        let dir = (self.forward + s.x * self.right + s.y * self.up).normalize();
        Ray {
            origin: self.origin.into(),
            dir: dir.into(),
            t_max: f32::INFINITY,
        }
    }
}
