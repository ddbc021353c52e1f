//! Rays, world-space triangle meshes, an 8-wide SIMD BVH (built with obvhs)
//! with a watertight triangle test, and robust ray spawning.
//!
//! ```
//! use glam::Vec3;
//! use lumis_geometry::{Accel, Ray, spawn_ray, test_util};
//!
//! let mesh = test_util::cube();
//! let accel = Accel::build(&mesh);
//! let ray = Ray::new(Vec3::new(0.1, 0.2, 5.0), -Vec3::Z);
//! let hit = accel.intersect(&ray).unwrap();
//! assert!((hit.t - 4.0).abs() < 1e-6);
//! let si = mesh.interaction(&ray, &hit);
//! assert_eq!(si.ng, Vec3::Z);
//! // Leave the surface without re-hitting it:
//! let out = spawn_ray(si.p, si.p_error, si.ng, Vec3::new(0.3, 0.0, 1.0));
//! assert!(accel.intersect(&out).is_none());
//! ```

pub mod accel;
mod build;
mod collapse;
mod huge;
pub mod mesh;
pub mod ray;
pub mod spawn;
pub mod test_util;
pub mod wide;

pub use accel::{Accel, Hit, default_build_params};
pub use mesh::{MeshError, SurfaceInteraction, TriangleMesh, VertexAttributes};
pub use ray::Ray;
pub use spawn::{
    MACHINE_EPSILON, SHADOW_EPSILON, gamma, next_float_down, next_float_up, offset_ray_origin,
    spawn_ray, spawn_ray_to, spawn_ray_to_point,
};
pub use wide::Isa;
