//! Closest-hit and occlusion queries of `Accel`.

use glam::{DVec3, Vec2, Vec3};
use lumis_geometry::test_util::{cube, icosphere, mesh_from_arrays, obvhs_triangles, plane};
use lumis_geometry::{Accel, Ray, TriangleMesh};
use lumis_sampling::rng::Pcg32;
use obvhs::ray::Ray as ObRay;

fn single_triangle() -> TriangleMesh {
    mesh_from_arrays(
        &[
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 3.0, 0.0),
        ],
        &[[0, 1, 2]],
    )
    .unwrap()
}

fn unit_sphere(rng: &mut Pcg32) -> Vec3 {
    let u = rng.next_2d();
    lumis_sampling::warp::square_to_uniform_sphere(u)
}

#[test]
fn hit_distance_and_barycentrics_match_analytic() {
    let mesh = single_triangle();
    let accel = Accel::build(&mesh);
    let mut rng = Pcg32::new(1, 0);
    let v = mesh.vertices(0);
    for _ in 0..2000 {
        let b = lumis_sampling::triangle::sample_triangle_barycentric(rng.next_2d());
        let target = b.x * v[0] + b.y * v[1] + b.z * v[2];
        // Random origin above or below, unnormalised direction of random length.
        let side = if rng.next_f32() < 0.5 { 1.0 } else { -1.0 };
        let origin = target
            + Vec3::new(
                rng.next_f32() - 0.5,
                rng.next_f32() - 0.5,
                side * (0.1 + rng.next_f32()),
            );
        let len = 0.01 + 10.0 * rng.next_f32();
        let dir = (target - origin) / len;
        let ray = Ray::new(origin, dir);
        let hit = accel
            .intersect(&ray)
            .expect("ray aimed at the interior must hit");
        assert_eq!(hit.prim, 0);
        assert!((hit.t - len).abs() <= 1e-5 * len, "t {} vs {}", hit.t, len);
        assert!(
            (hit.b1 - b.y).abs() < 1e-5 && (hit.b2 - b.z).abs() < 1e-5,
            "{hit:?} vs {b}"
        );
        assert!(accel.occluded(&ray));
    }
}

#[test]
fn misses() {
    let accel = Accel::build(&single_triangle());
    let cases = [
        // Pointing away.
        Ray::new(Vec3::new(0.5, 0.5, 1.0), Vec3::Z),
        // Beside the triangle (outside the hypotenuse).
        Ray::new(Vec3::new(1.5, 1.5, 1.0), -Vec3::Z),
        // Outside the legs.
        Ray::new(Vec3::new(-0.1, 0.5, 1.0), -Vec3::Z),
        Ray::new(Vec3::new(0.5, -0.1, 1.0), -Vec3::Z),
        // Parallel to the plane, in it and above it.
        Ray::new(Vec3::new(-1.0, 0.5, 0.0), Vec3::X),
        Ray::new(Vec3::new(-1.0, 0.5, 0.1), Vec3::X),
        // Segment ends before the triangle.
        Ray::with_t_max(Vec3::new(0.5, 0.5, 1.0), -Vec3::Z, 0.999),
        // Origin behind, with the triangle at negative t.
        Ray::new(Vec3::new(0.5, 0.5, -1.0), -Vec3::Z),
    ];
    for r in cases {
        assert!(accel.intersect(&r).is_none(), "{r:?}");
        assert!(!accel.occluded(&r), "{r:?}");
    }
}

#[test]
fn occlusion_respects_t_max() {
    let accel = Accel::build(&plane());
    let o = Vec3::new(0.2, 0.3, 2.0);
    let d = Vec3::new(0.0, 0.0, -0.5); // hit at t = 4
    assert_eq!(accel.intersect(&Ray::new(o, d)).map(|h| h.t), Some(4.0));
    assert!(accel.occluded(&Ray::with_t_max(o, d, 4.001)));
    assert!(!accel.occluded(&Ray::with_t_max(o, d, 3.999)));
    assert!(accel.intersect(&Ray::with_t_max(o, d, 3.999)).is_none());
}

#[test]
fn empty_mesh_never_hits() {
    for mesh in [
        TriangleMesh::new(),
        mesh_from_arrays(&[Vec3::ZERO; 3], &[[0, 1, 2]]).unwrap(),
    ] {
        let accel = Accel::build(&mesh);
        assert!(accel.is_empty());
        let r = Ray::new(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z);
        assert!(accel.intersect(&r).is_none());
        assert!(!accel.occluded(&r));
    }
    assert!(
        Accel::default()
            .intersect(&Ray::new(Vec3::ZERO, Vec3::X))
            .is_none()
    );
}

#[test]
fn degenerate_triangles_never_hit() {
    // Collinear, repeated-vertex and point triangles in the plane z = 0, plus
    // one proper triangle far away so the BVH is non-trivial.
    let positions = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(2.0, 2.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(10.0, 0.0, 0.0),
        Vec3::new(11.0, 0.0, 0.0),
        Vec3::new(10.0, 1.0, 0.0),
        Vec3::new(f32::NAN, 0.0, 0.0),
    ];
    let tris = [
        [0, 1, 2],
        [0, 0, 3],
        [3, 3, 3],
        [1, 1, 2],
        [4, 5, 6],
        [7, 0, 1],
    ];
    let mesh = mesh_from_arrays(&positions, &tris).unwrap();
    let accel = Accel::build(&mesh);
    assert_eq!(accel.num_slots(), 1);
    let mut rng = Pcg32::new(7, 0);
    for _ in 0..1000 {
        // Aim at points on the degenerate segments, from random directions.
        let s = rng.next_f32() * 2.0;
        let target = if rng.next_f32() < 0.5 {
            Vec3::new(s, s, 0.0)
        } else {
            Vec3::new(s * 0.5, 0.0, 0.0)
        };
        let o = target + unit_sphere(&mut rng);
        let r = Ray::new(o, target - o);
        assert!(accel.intersect(&r).is_none(), "{r:?}");
        assert!(!accel.occluded(&r));
    }
    let good = Ray::new(Vec3::new(10.2, 0.2, 1.0), -Vec3::Z);
    assert_eq!(accel.intersect(&good).unwrap().prim, 4);
}

#[test]
fn invalid_rays_return_none() {
    let accel = Accel::build(&cube());
    let bad = [
        Ray::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X),
        Ray::new(Vec3::ZERO, Vec3::new(f32::NAN, 1.0, 0.0)),
        Ray::new(Vec3::ZERO, Vec3::ZERO),
        Ray::new(Vec3::new(f32::INFINITY, 0.0, 0.0), -Vec3::X),
        Ray::new(Vec3::ZERO, Vec3::new(f32::INFINITY, 0.0, 0.0)),
        Ray::with_t_max(Vec3::ZERO, Vec3::X, f32::NAN),
        Ray::with_t_max(Vec3::ZERO, Vec3::X, 0.0),
        Ray::with_t_max(Vec3::ZERO, Vec3::X, -1.0),
    ];
    for r in bad {
        assert!(accel.intersect(&r).is_none(), "{r:?}");
        assert!(!accel.occluded(&r), "{r:?}");
    }
    // Signed zeros and tiny components are fine.
    let r = Ray::new(Vec3::ZERO, Vec3::new(-0.0, 1e-30, 1.0));
    assert!(accel.intersect(&r).is_some());
}

/// Reference: f64 ray/triangle intersection (the exact answer up to f64 rounding).
fn brute_force(mesh: &TriangleMesh, ray: &Ray) -> Option<(u32, f64)> {
    let o = ray.origin.as_dvec3();
    let d = ray.dir.as_dvec3();
    let mut best: Option<(u32, f64)> = None;
    for prim in 0..mesh.len() as u32 {
        let v = mesh.vertices(prim).map(|p| p.as_dvec3());
        let e1 = v[1] - v[0];
        let e2 = v[2] - v[0];
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det == 0.0 {
            continue;
        }
        let s = o - v[0];
        let u = s.dot(pv) / det;
        let q = s.cross(e1);
        let w = d.dot(q) / det;
        let t = e2.dot(q) / det;
        if u >= 0.0
            && w >= 0.0
            && u + w <= 1.0
            && t > 0.0
            && t < ray.t_max as f64
            && best.is_none_or(|b| t < b.1)
        {
            best = Some((prim, t));
        }
    }
    best
}

#[test]
fn closest_hit_matches_brute_force() {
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
    let accel = Accel::build(&mesh);
    let mut rng = Pcg32::new(3, 0);
    let mut hits = 0;
    for _ in 0..3000 {
        let o = 3.0 * unit_sphere(&mut rng) * rng.next_f32();
        let d = unit_sphere(&mut rng) * (0.1 + rng.next_f32());
        let ray = Ray::new(o, d);
        let got = accel.intersect(&ray);
        let want = brute_force(&mesh, &ray);
        match (got, want) {
            (Some(h), Some((prim, t))) => {
                hits += 1;
                assert!(
                    (h.t as f64 - t).abs() <= 1e-4 * t.max(1.0),
                    "{h:?} vs {prim} {t}"
                );
                // Near-ties (an edge) may pick either neighbour; the distance must agree.
                if h.prim != prim {
                    let si = mesh.interaction(&ray, &h);
                    assert!((si.p.as_dvec3() - (o.as_dvec3() + t * d.as_dvec3())).length() < 1e-4);
                }
                assert!(accel.occluded(&ray));
            }
            (None, None) => assert!(!accel.occluded(&ray)),
            (g, w) => {
                // Only acceptable as a grazing tie within rounding of an edge.
                panic!("mismatch {g:?} vs {w:?} for {ray:?}");
            }
        }
    }
    assert!(hits > 1000, "{hits}");
}

/// The closest hit with vertex indices is the closest hit, with the hit
/// triangle's indices, and its surface interaction is the one the mesh
/// computes from the index array, bit for bit (the path loop relies on it),
/// also through the hit filter.
#[test]
fn hit_vertices_are_the_hit_triangles() {
    let mut mesh = icosphere(3);
    // Shared and unshared vertices: a soup beside the indexed sphere.
    let soup: Vec<Vec3> = (0..30)
        .map(|i| Vec3::new((i % 7) as f32 * 0.3 - 1.0, (i % 5) as f32 * 0.4 - 1.0, 1.6))
        .collect();
    let tris: Vec<[u32; 3]> = (0..10).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    let obj = mesh.add_object("soup");
    mesh.append(&soup, &[], &[], &tris, 1, obj).unwrap();
    let mut accel = Accel::build(&mesh);
    let mut rng = Pcg32::new(5, 0);
    let mut hits = 0;
    for filtered in [false, true] {
        if filtered {
            let mask: Vec<bool> = (0..mesh.len()).map(|p| p.is_multiple_of(3)).collect();
            accel.set_filter_mask(&mask);
        }
        let keep = |h: lumis_geometry::Hit| h.prim.is_multiple_of(2);
        for _ in 0..2000 {
            let o = 3.0 * unit_sphere(&mut rng);
            let d = -o + unit_sphere(&mut rng);
            let ray = Ray::new(o, d);
            let got = accel.intersect_filtered_with_vertices(&ray, &keep);
            assert_eq!(got.map(|(h, _)| h), accel.intersect_filtered(&ray, &keep));
            if let Some((h, verts)) = got {
                hits += 1;
                assert_eq!(verts, mesh.triangles[h.prim as usize]);
                assert_eq!(
                    mesh.interaction_with_vertices(&h, verts),
                    mesh.interaction(&ray, &h)
                );
            }
        }
    }
    assert!(hits > 2000, "{hits}");
}

/// Rays from inside a closed mesh aimed exactly at its vertices and at points
/// on its edges must always hit (watertightness), with the origin at the
/// centre and at random interior points.
fn watertight_misses(
    mesh: &TriangleMesh,
    mut hit: impl FnMut(&Ray) -> bool,
    seed: u64,
    origins: usize,
) -> usize {
    let mut rng = Pcg32::new(seed, 0);
    let mut misses = 0;
    let mut targets: Vec<Vec3> = mesh.positions.clone();
    for t in &mesh.triangles {
        for k in 0..3 {
            let a = mesh.positions[t[k] as usize];
            let b = mesh.positions[t[(k + 1) % 3] as usize];
            targets.push(a + (b - a) * 0.5);
            targets.push(a + (b - a) * rng.next_f32());
        }
    }
    for i in 0..origins {
        let o = if i == 0 {
            Vec3::ZERO
        } else {
            0.5 * unit_sphere(&mut rng) * rng.next_f32()
        };
        for &t in &targets {
            if !hit(&Ray::new(o, t - o)) {
                misses += 1;
            }
        }
    }
    misses
}

#[test]
fn watertight_on_shared_edges_and_vertices() {
    for mesh in [cube(), icosphere(2), icosphere(4)] {
        let accel = Accel::build(&mesh);
        let m = watertight_misses(&mesh, |r| accel.intersect(r).is_some(), 11, 8);
        assert_eq!(m, 0, "closest-hit rays slipped through");
        let m = watertight_misses(&mesh, |r| accel.occluded(r), 11, 8);
        assert_eq!(m, 0, "occlusion rays slipped through");
    }
}

/// The same harness rejects obvhs's Möller–Trumbore test, which is not
/// watertight: it proves the harness can fail.
#[test]
fn watertight_harness_rejects_moller_trumbore() {
    let mesh = icosphere(4);
    let tris = obvhs_triangles(&mesh);
    let m = watertight_misses(
        &mesh,
        |r| {
            let ob = ObRay::new_inf(r.origin, r.dir);
            tris.iter().any(|t| t.intersect(&ob).is_finite())
        },
        11,
        2,
    );
    assert!(m > 0, "Möller–Trumbore unexpectedly watertight on this set");
}

#[test]
fn short_rays_at_small_scale_hit() {
    // obvhs's own node test starts at t = 1e-4; ours must find hits closer than
    // that, at any scale.
    for scale in [1e-3f32, 1.0, 1e5] {
        let v = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]
        .map(|p| p * scale + Vec3::splat(3.0 * scale));
        let mesh = mesh_from_arrays(&v, &[[0, 1, 2]]).unwrap();
        let accel = Accel::build(&mesh);
        let target = v[0] + 0.25 * (v[1] - v[0]) + 0.25 * (v[2] - v[0]);
        for dist in [1e-6f32, 1e-4, 1e-2] {
            let o = target + Vec3::new(0.0, 0.0, dist * scale);
            let h = accel.intersect(&Ray::new(o, -Vec3::Z)).expect("close hit");
            assert!((h.t - dist * scale).abs() <= 1e-3 * dist * scale + 1e-6 * scale);
            // Unnormalised direction: target at t = 1.
            let r = Ray::with_t_max(o, target - o, 2.0);
            assert!(accel.occluded(&r));
        }
    }
}

#[test]
fn far_from_origin_and_axis_parallel() {
    let mut mesh = TriangleMesh::new();
    let obj = mesh.add_object("far");
    let c = cube();
    let shift = Vec3::new(1e5, -2e5, 3e4);
    let pos: Vec<Vec3> = c.positions.iter().map(|p| *p + shift).collect();
    mesh.append(&pos, &[], &[], &c.triangles, 0, obj).unwrap();
    let accel = Accel::build(&mesh);
    let dirs = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    for d in dirs {
        let h = accel
            .intersect(&Ray::new(shift + 0.25 * Vec3::ONE, d))
            .expect("axis ray from inside");
        assert!((h.t - if d.max_element() > 0.0 { 0.75 } else { 1.25 }).abs() < 0.02);
    }
    let _ = DVec3::ZERO;
    let _ = Vec2::ZERO;
}

#[test]
fn accel_is_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<Accel>();
    check::<TriangleMesh>();
}

#[test]
fn bunny_matches_brute_force() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes/bunny/bunny.obj");
    let Some(mesh) = lumis_geometry::test_util::load_obj_positions(&path) else {
        eprintln!("note: {} not found, skipping", path.display());
        return;
    };
    assert_eq!(mesh.len(), 27_864);
    let accel = Accel::build(&mesh);
    let (lo, hi) = mesh.bounds();
    let c = 0.5 * (lo + hi);
    let r = (hi - lo).length();
    let mut rng = Pcg32::new(17, 0);
    for _ in 0..200 {
        let o = c + unit_sphere(&mut rng) * r;
        let target =
            c + (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * (hi - lo);
        let ray = Ray::new(o, target - o);
        let got = accel.intersect(&ray).map(|h| h.t as f64);
        let want = brute_force(&mesh, &ray).map(|w| w.1);
        match (got, want) {
            (Some(g), Some(w)) => assert!((g - w).abs() < 1e-4 * w.max(1.0)),
            (None, None) => {}
            other => panic!("{other:?}"),
        }
    }
}
