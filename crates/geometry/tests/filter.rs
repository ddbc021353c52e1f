//! The hit-filter API (`intersect_filtered` / `occluded_filtered`): marked
//! triangles are confirmed by the filter, unmarked ones never consult it.

use glam::Vec3;
use lumis_geometry::test_util::{icosphere, plane};
use lumis_geometry::{Accel, Hit, Ray, TriangleMesh};
use lumis_sampling::rng::Pcg32;
use std::cell::Cell;

fn unit_sphere(rng: &mut Pcg32) -> Vec3 {
    lumis_sampling::warp::square_to_uniform_sphere(rng.next_2d())
}

/// A deterministic "cut-out" decision per triangle (a hash of its index).
fn rejected(prim: u32) -> bool {
    (prim.wrapping_mul(0x9E37_79B9) >> 29) & 1 == 1
}

/// Icosphere plus a ground plane; marks every other triangle by a hash.
fn scene() -> (TriangleMesh, Vec<bool>) {
    let mut mesh = icosphere(3);
    let p = plane();
    let obj = mesh.add_object("plane");
    let moved: Vec<Vec3> = p
        .positions
        .iter()
        .map(|v| *v * 3.0 + Vec3::new(0.0, 0.0, -1.5))
        .collect();
    mesh.append(&moved, &p.normals, &p.uvs, &p.triangles, 1, obj)
        .unwrap();
    let mask = (0..mesh.len() as u32).map(|i| i % 3 != 0).collect();
    (mesh, mask)
}

/// The same mesh without the triangles the filter removes.
fn without_rejected(mesh: &TriangleMesh, mask: &[bool]) -> (TriangleMesh, Vec<u32>) {
    let mut out = mesh.clone();
    let mut keep = Vec::new();
    out.triangles.clear();
    out.material.clear();
    out.object.clear();
    for (prim, &marked) in mask.iter().enumerate() {
        if marked && rejected(prim as u32) {
            continue;
        }
        keep.push(prim as u32);
        out.triangles.push(mesh.triangles[prim]);
        out.material.push(mesh.material[prim]);
        out.object.push(mesh.object[prim]);
    }
    (out, keep)
}

#[test]
fn filtered_equals_mesh_without_rejected_triangles() {
    let (mesh, mask) = scene();
    let mut accel = Accel::build(&mesh);
    accel.set_filter_mask(&mask);
    let (reduced, keep) = without_rejected(&mesh, &mask);
    let reference = Accel::build(&reduced);
    let calls = Cell::new(0u32);
    let filter = |h: Hit| {
        assert!(
            mask[h.prim as usize],
            "filter called for unmarked {}",
            h.prim
        );
        calls.set(calls.get() + 1);
        !rejected(h.prim)
    };
    let mut rng = Pcg32::new(7, 0);
    let (mut hits, mut differs) = (0, 0);
    for _ in 0..4000 {
        let o = 3.0 * unit_sphere(&mut rng) * rng.next_f32();
        let d = unit_sphere(&mut rng) * (0.1 + rng.next_f32());
        let ray = Ray::new(o, d);
        let got = accel.intersect_filtered(&ray, &filter);
        let want = reference.intersect(&ray).map(|h| Hit {
            prim: keep[h.prim as usize],
            ..h
        });
        assert_eq!(got, want, "{ray:?}");
        assert_eq!(accel.occluded_filtered(&ray, &filter), want.is_some());
        if got.is_some() {
            hits += 1;
        }
        if got != accel.intersect(&ray) {
            differs += 1;
        }
    }
    assert!(hits > 1000, "{hits}");
    // The filter must actually have changed answers (it can fail).
    assert!(differs > 200, "{differs}");
    assert!(calls.get() > 0);
}

#[test]
fn filter_sees_the_unfiltered_hit_and_can_accept_it() {
    let (mesh, mask) = scene();
    let mut accel = Accel::build(&mesh);
    accel.set_filter_mask(&mask);
    let mut rng = Pcg32::new(8, 0);
    for _ in 0..1000 {
        let o = 3.0 * unit_sphere(&mut rng) * rng.next_f32();
        let ray = Ray::new(o, unit_sphere(&mut rng));
        let plain = accel.intersect(&ray);
        // An accepting filter changes nothing.
        assert_eq!(accel.intersect_filtered(&ray, &|_| true), plain);
        assert_eq!(accel.occluded_filtered(&ray, &|_| true), plain.is_some());
        // A filter that records the closest hit it saw, then accepts.
        let seen = Cell::new(None::<Hit>);
        let _ = accel.intersect_filtered(&ray, &|h: Hit| {
            if seen.get().is_none_or(|s| h.t < s.t) {
                seen.set(Some(h));
            }
            true
        });
        if let (Some(p), Some(s)) = (plain, seen.get())
            && p.prim == s.prim
        {
            assert_eq!(p, s);
        }
    }
}

#[test]
fn no_mask_never_calls_the_filter() {
    let (mesh, _) = scene();
    let mut accel = Accel::build(&mesh);
    let never = |_: Hit| -> bool { panic!("filter called without a mask") };
    let ray = Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z);
    assert!(accel.intersect_filtered(&ray, &never).is_some());
    assert!(accel.occluded_filtered(&ray, &never));
    // An all-false mask is the same as none; a rejecting filter on a fully
    // marked mesh removes everything.
    accel.set_filter_mask(&vec![false; mesh.len()]);
    assert!(accel.intersect_filtered(&ray, &never).is_some());
    accel.set_filter_mask(&vec![true; mesh.len()]);
    assert!(accel.intersect_filtered(&ray, &|_| false).is_none());
    assert!(!accel.occluded_filtered(&ray, &|_| false));
    assert!(accel.needs_filter(0) && !accel.needs_filter(mesh.len() as u32));
}
