//! Scenes and ray sets shared by the benchmarks.
#![allow(dead_code)]

use glam::Vec3;
use lumis_geometry::test_util::{bumpy_sphere, load_obj_positions};
use lumis_geometry::{Accel, Ray, TriangleMesh, spawn_ray};
use lumis_sampling::rng::Pcg32;
use lumis_sampling::triangle::sample_triangle_barycentric;
use lumis_sampling::warp::square_to_uniform_sphere;
use std::path::Path;

pub fn bunny() -> Option<TriangleMesh> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/bunny/bunny.obj");
    let m = load_obj_positions(&path);
    if m.is_none() {
        eprintln!("note: {} not found, skipping the bunny", path.display());
    }
    m
}

/// 1,310,720 triangles.
pub fn big() -> TriangleMesh {
    bumpy_sphere(8, 0.08)
}

/// Pinhole camera rays (unit directions) over a `res × res` image, framing the
/// mesh bounds from +Z with a 40° vertical field of view (SCENES.md auto-framing).
pub fn camera_rays(mesh: &TriangleMesh, res: u32) -> Vec<Ray> {
    let (lo, hi) = mesh.bounds();
    let c = 0.5 * (lo + hi);
    let r = 0.5 * (hi - lo).length();
    let tan = (20f32).to_radians().tan();
    let eye = c + Vec3::new(0.0, 0.0, r / (20f32).to_radians().sin());
    let mut rays = Vec::with_capacity((res * res) as usize);
    for y in 0..res {
        for x in 0..res {
            let sx = (2.0 * (x as f32 + 0.5) / res as f32 - 1.0) * tan;
            let sy = (1.0 - 2.0 * (y as f32 + 0.5) / res as f32) * tan;
            rays.push(Ray::new(eye, Vec3::new(sx, sy, -1.0).normalize()));
        }
    }
    rays
}

/// Incoherent rays: from uniformly chosen surface points (offset robustly),
/// uniform random unit directions — what path-tracing bounces look like.
pub fn incoherent_rays(mesh: &TriangleMesh, n: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Pcg32::new(seed, 0);
    (0..n)
        .map(|_| {
            let prim = rng.next_u32() % mesh.len() as u32;
            let (p, e, ng) = mesh.point_on(prim, sample_triangle_barycentric(rng.next_2d()));
            spawn_ray(p, e, ng, square_to_uniform_sphere(rng.next_2d()))
        })
        .collect()
}

pub fn count_hits(accel: &Accel, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| accel.intersect(r).is_some()).count()
}

pub fn count_occluded(accel: &Accel, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| accel.occluded(r)).count()
}

/// obvhs's own closest-hit traversal with its Möller–Trumbore test, triangles
/// reordered into BVH order (the fastest way to use it).
pub struct RawObvhs {
    pub bvh: obvhs::cwbvh::CwBvh,
    pub tris: Vec<obvhs::triangle::Triangle>,
}

impl RawObvhs {
    pub fn build(mesh: &TriangleMesh, params: obvhs::BvhBuildParams) -> Self {
        let tris: Vec<obvhs::triangle::Triangle> = (0..mesh.len() as u32)
            .map(|p| {
                let v = mesh.vertices(p);
                obvhs::triangle::Triangle {
                    v0: v[0].into(),
                    v1: v[1].into(),
                    v2: v[2].into(),
                }
            })
            .collect();
        let bvh =
            obvhs::cwbvh::builder::build_cwbvh_from_tris(&tris, params, &mut Default::default());
        let tris = bvh
            .primitive_indices
            .iter()
            .map(|&i| tris[i as usize])
            .collect();
        Self { bvh, tris }
    }

    pub fn count_hits(&self, rays: &[Ray]) -> usize {
        rays.iter()
            .filter(|r| {
                let ray = obvhs::ray::Ray::new_inf(r.origin, r.dir);
                let mut hit = obvhs::ray::RayHit::none();
                self.bvh
                    .ray_traverse(ray, &mut hit, |r, id| self.tris[id].intersect(r))
            })
            .count()
    }

    pub fn count_occluded(&self, rays: &[Ray]) -> usize {
        rays.iter()
            .filter(|r| {
                let ray = obvhs::ray::Ray::new_inf(r.origin, r.dir);
                !self
                    .bvh
                    .ray_traverse_miss(ray, |r, id| self.tris[id].intersect(r))
            })
            .count()
    }
}
