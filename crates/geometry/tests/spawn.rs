//! Robust spawning: rays leaving a surface never re-hit it, at scene scales
//! from 1e-3 to 1e5 (the "Reintersect" test of pbrt-v4's `shapes_test.cpp`).

use glam::{Mat4, Vec3};
use lumis_geometry::test_util::{icosphere_raw, mesh_from_arrays};
use lumis_geometry::{
    Accel, TriangleMesh, next_float_down, next_float_up, offset_ray_origin, spawn_ray, spawn_ray_to,
};
use lumis_sampling::triangle::sample_triangle_barycentric;
use lumis_sampling::warp::square_to_uniform_sphere;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(0x006c_756d_6973),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn v3() -> impl Strategy<Value = Vec3> {
    (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn u2() -> impl Strategy<Value = glam::Vec2> {
    (0.0f32..1.0, 0.0f32..1.0).prop_map(|(x, y)| glam::Vec2::new(x, y))
}

/// A random triangle of size `10^log_scale` centred up to 100 sizes away from the origin.
fn triangle(log_scale: f32, center: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [Vec3; 3] {
    let s = 10f32.powf(log_scale);
    let o = center * 100.0 * s;
    [o + a * s, o + b * s, o + c * s]
}

proptest! {
    #![proptest_config(config(4000))]

    #[test]
    fn reintersect_own_triangle(
        log_scale in -3.0f32..5.0,
        center in v3(), a in v3(), b in v3(), c in v3(),
        ub in u2(), uw in u2(), dir_len in -3.0f32..3.0, flip_n in any::<bool>(),
    ) {
        let v = triangle(log_scale, center, a, b, c);
        let mesh = mesh_from_arrays(&v, &[[0, 1, 2]]).unwrap();
        let accel = Accel::build(&mesh);
        prop_assume!(!accel.is_empty());
        let bary = sample_triangle_barycentric(ub);
        let (p, err, mut n) = mesh.point_on(0, bary);
        if flip_n { n = -n; }
        let w = square_to_uniform_sphere(uw) * 10f32.powf(dir_len);
        let ray = spawn_ray(p, err, n, w);
        prop_assert!(accel.intersect(&ray).is_none(), "re-hit: {:?} {:?}", ray, accel.intersect(&ray));
        prop_assert!(!accel.occluded(&ray));
    }

    #[test]
    fn shadow_ray_between_two_triangles(
        log_scale in -3.0f32..5.0,
        c1 in v3(), a1 in v3(), b1 in v3(), d1 in v3(),
        c2 in v3(), a2 in v3(), b2 in v3(), d2 in v3(),
        u1 in u2(), u2_ in u2(),
    ) {
        let t1 = triangle(log_scale, c1, a1, b1, d1);
        let t2 = triangle(log_scale, c2, a2, b2, d2);
        let mut pos = t1.to_vec();
        pos.extend(t2);
        let mesh = mesh_from_arrays(&pos, &[[0, 1, 2], [3, 4, 5]]).unwrap();
        let accel = Accel::build(&mesh);
        prop_assume!(accel.num_slots() >= 2);
        let (p1, e1, n1) = mesh.point_on(0, sample_triangle_barycentric(u1));
        let (p2, e2, n2) = mesh.point_on(1, sample_triangle_barycentric(u2_));
        // The segment must not cross either triangle elsewhere: true unless it
        // runs (nearly) within a triangle's plane, which is excluded.
        let w = (p2 - p1).normalize();
        prop_assume!(w.dot(n1).abs() > 1e-3 && w.dot(n2).abs() > 1e-3);
        // And it must not pass through the other triangle (then it is occluded).
        let ray = spawn_ray_to(p1, e1, n1, p2, e2, n2);
        prop_assert!(!accel.occluded(&ray), "{:?}", accel.intersect(&ray));
        prop_assert!(accel.intersect(&ray).is_none());
    }
}

/// Closed configuration: two points on different faces of a randomly placed and
/// scaled convex polyhedron; the chord between them lies inside, so the shadow
/// ray must be unoccluded, and rays leaving either point outwards escape.
#[test]
fn shadow_rays_inside_closed_mesh() {
    let (p0, tris) = icosphere_raw(1);
    let mut rng = lumis_sampling::rng::Pcg32::new(5, 1);
    let mut tested = 0;
    for case in 0..400 {
        let log_scale = -3.0 + 8.0 * (case as f32 / 399.0);
        let s = 10f32.powf(log_scale);
        let offset = (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * 200.0 * s;
        let xform = Mat4::from_scale_rotation_translation(
            Vec3::splat(s),
            glam::Quat::from_axis_angle(
                square_to_uniform_sphere(rng.next_2d()),
                rng.next_f32() * 6.0,
            ),
            offset,
        );
        let mut mesh = TriangleMesh::new();
        let obj = mesh.add_object("sphere");
        mesh.append_transformed(&p0, &[], &[], &tris, 0, obj, xform)
            .unwrap();
        let accel = Accel::build(&mesh);
        for _ in 0..50 {
            let a = (rng.next_f32() * mesh.len() as f32) as u32 % mesh.len() as u32;
            let b = (rng.next_f32() * mesh.len() as f32) as u32 % mesh.len() as u32;
            if a == b {
                continue;
            }
            let (pa, ea, na) = mesh.point_on(a, sample_triangle_barycentric(rng.next_2d()));
            let (pb, eb, nb) = mesh.point_on(b, sample_triangle_barycentric(rng.next_2d()));
            let ray = spawn_ray_to(pa, ea, na, pb, eb, nb);
            assert!(
                !accel.occluded(&ray),
                "scale {s}: {ray:?} hit {:?}",
                accel.intersect(&ray)
            );
            // Leaving outwards escapes; leaving inwards hits another face.
            let out = spawn_ray(
                pa,
                ea,
                na,
                na + 0.3 * square_to_uniform_sphere(rng.next_2d()),
            );
            assert!(accel.intersect(&out).is_none(), "scale {s}");
            let inw = spawn_ray(pa, ea, na, pb - pa);
            let h = accel.intersect(&inw).expect("chord hits the far side");
            assert_ne!(h.prim, a);
            tested += 1;
        }
    }
    assert!(tested > 15000);
}

#[test]
fn offset_moves_to_the_side_of_w() {
    let p = Vec3::new(1.0, -2.0, 3.0);
    let err = Vec3::splat(1e-6);
    let n = Vec3::new(0.0, 0.6, 0.8);
    let up = offset_ray_origin(p, err, n, n);
    let down = offset_ray_origin(p, err, -n, n);
    assert!((up - p).dot(n) > 0.0 && (down - p).dot(n) > 0.0);
    let below = offset_ray_origin(p, err, n, -n);
    assert!((below - p).dot(n) < 0.0);
    // An exact point (zero error) is not moved.
    assert_eq!(offset_ray_origin(p, Vec3::ZERO, Vec3::Z, Vec3::Z), p);
    // Otherwise it is rounded one more float away along each moved axis.
    let o = offset_ray_origin(p, Vec3::new(0.0, 0.0, 1e-9), Vec3::Z, Vec3::Z);
    assert_eq!(o, Vec3::new(p.x, p.y, next_float_up(p.z)));
}

#[test]
fn next_float_steps() {
    assert!(next_float_up(0.0) > 0.0 && next_float_up(-0.0) > 0.0);
    assert!(next_float_down(0.0) < 0.0 && next_float_down(-0.0) < 0.0);
    assert_eq!(next_float_up(1.0), 1.0 + f32::EPSILON);
    assert_eq!(next_float_down(1.0), 1.0 - f32::EPSILON / 2.0);
    assert_eq!(next_float_up(-1.0), -1.0 + f32::EPSILON / 2.0);
    assert_eq!(next_float_up(f32::INFINITY), f32::INFINITY);
    assert_eq!(next_float_down(f32::NEG_INFINITY), f32::NEG_INFINITY);
    assert_eq!(next_float_up(f32::MAX), f32::INFINITY);
    assert_eq!(next_float_up(f32::NEG_INFINITY), -f32::MAX);
    assert!(next_float_up(f32::NAN).is_nan());
    for v in [1e-30f32, -3.5, 7e20, -1e-40] {
        assert!(next_float_up(v) > v && next_float_down(v) < v);
        assert_eq!(next_float_down(next_float_up(v)), v);
    }
}

/// A deliberately wrong variant: without the offset (origin = computed hit
/// point) the reintersect test must fail at some scale, proving the test bites.
#[test]
fn reintersect_fails_without_offset() {
    let mut rng = lumis_sampling::rng::Pcg32::new(9, 0);
    let mut rehits = 0;
    for i in 0..2000 {
        let s = 10f32.powf(-3.0 + 8.0 * (i as f32 / 1999.0));
        let r = |rng: &mut lumis_sampling::rng::Pcg32| {
            Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0
        };
        let o = r(&mut rng) * 100.0 * s;
        let v = [
            o + r(&mut rng) * s,
            o + r(&mut rng) * s,
            o + r(&mut rng) * s,
        ];
        let mesh = mesh_from_arrays(&v, &[[0, 1, 2]]).unwrap();
        let accel = Accel::build(&mesh);
        let (p, _, n) = mesh.point_on(0, sample_triangle_barycentric(rng.next_2d()));
        let w = square_to_uniform_sphere(rng.next_2d());
        let _ = n;
        if accel.intersect(&lumis_geometry::Ray::new(p, w)).is_some() {
            rehits += 1;
        }
    }
    assert!(rehits > 10, "only {rehits} re-hits without offset");
}
