//! `TriangleMesh` helpers and surface interactions.

use glam::{DVec3, Mat4, Vec2, Vec3};
use lumis_geometry::test_util::{cube, icosphere, mesh_from_arrays, plane};
use lumis_geometry::{Accel, Hit, MeshError, Ray, TriangleMesh};
use lumis_sampling::rng::Pcg32;

#[test]
fn fixtures_are_consistent() {
    for (m, n) in [
        (plane(), 2),
        (cube(), 12),
        (icosphere(0), 20),
        (icosphere(2), 320),
    ] {
        m.validate().unwrap();
        assert_eq!(m.len(), n);
    }
    // Closed meshes: every edge is shared by exactly two triangles in opposite directions.
    for m in [cube(), icosphere(3)] {
        let mut edges = std::collections::HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1));
        }
    }
    // Outward winding: ng·p > 0 at each triangle's centroid.
    for m in [cube(), icosphere(2)] {
        for prim in 0..m.len() as u32 {
            let (p, _, n) = m.point_on(prim, Vec3::splat(1.0 / 3.0));
            assert!(p.dot(n) > 0.0);
        }
    }
    let (lo, hi) = cube().bounds();
    assert_eq!((lo, hi), (Vec3::splat(-1.0), Vec3::ONE));
    assert!((cube().area(0) - 2.0).abs() < 1e-6);
    let (lo, hi) = TriangleMesh::new().bounds();
    assert!(lo.x > hi.x);
}

#[test]
fn append_rejects_bad_input() {
    let mut m = TriangleMesh::new();
    let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
    assert_eq!(
        m.append(&p, &[], &[], &[[0, 1, 2]], 0, 0),
        Err(MeshError::UnknownObject(0))
    );
    let o = m.add_object("a");
    assert!(matches!(
        m.append(&p, &[Vec3::Z], &[], &[[0, 1, 2]], 0, o),
        Err(MeshError::AttributeLength {
            attribute: "normals",
            ..
        })
    ));
    assert!(matches!(
        m.append(&p, &[], &[Vec2::ZERO; 2], &[[0, 1, 2]], 0, o),
        Err(MeshError::AttributeLength {
            attribute: "uvs",
            ..
        })
    ));
    assert!(matches!(
        m.append(&p, &[], &[], &[[0, 1, 3]], 0, o),
        Err(MeshError::IndexOutOfRange { index: 3, .. })
    ));
    assert!(m.is_empty() && m.positions.is_empty());
    m.append(&p, &[], &[], &[[0, 1, 2]], 5, o).unwrap();
    m.append(&p, &[], &[], &[[2, 1, 0]], 6, o).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [5, 4, 3]]);
    assert_eq!(m.material, vec![5, 6]);
    m.validate().unwrap();
    let mut bad = m.clone();
    bad.triangles[1][0] = 99;
    assert!(bad.validate().is_err());
    let mut bad = m.clone();
    bad.normals.pop();
    assert!(bad.validate().is_err());
    let mut bad = m.clone();
    bad.object[0] = 3;
    assert_eq!(bad.validate(), Err(MeshError::UnknownObject(3)));
    assert!(!MeshError::UnknownObject(3).to_string().is_empty());
}

#[test]
fn interaction_interpolates_attributes() {
    let mut m = TriangleMesh::new();
    let o = m.add_object("t");
    let p = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(2.0, 0.0, 1.0),
        Vec3::new(0.0, 2.0, 1.0),
    ];
    let n = [Vec3::Z, Vec3::X, Vec3::Y];
    let uv = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 1.0),
    ];
    m.append(&p, &n, &uv, &[[0, 1, 2]], 3, o).unwrap();
    let accel = Accel::build(&m);
    let ray = Ray::new(Vec3::new(0.5, 0.25, 3.0), Vec3::new(0.0, 0.0, -2.0));
    let hit = accel.intersect(&ray).unwrap();
    assert!((hit.t - 1.0).abs() < 1e-6);
    assert!((hit.b1 - 0.25).abs() < 1e-6 && (hit.b2 - 0.125).abs() < 1e-6);
    let si = m.interaction(&ray, &hit);
    assert!((si.p - Vec3::new(0.5, 0.25, 1.0)).length() < 1e-6);
    assert_eq!(si.ng, Vec3::Z);
    let want_ns = (0.625 * Vec3::Z + 0.25 * Vec3::X + 0.125 * Vec3::Y).normalize();
    assert!((si.ns - want_ns).length() < 1e-6);
    assert!((si.uv - Vec2::new(0.25, 0.125)).length() < 1e-6);
    assert_eq!((si.prim, si.material, si.object), (0, 3, o));
    // No shading normals: ns = ng; the back side does not flip ng.
    let q = mesh_from_arrays(&p, &[[0, 2, 1]]).unwrap();
    let si = q.interaction(
        &ray,
        &Hit {
            t: 1.0,
            prim: 0,
            b1: 0.2,
            b2: 0.2,
        },
    );
    assert_eq!(si.ng, -Vec3::Z);
    assert_eq!(si.ns, si.ng);
}

#[test]
fn degenerate_triangle_interaction_is_finite() {
    let m = mesh_from_arrays(&[Vec3::ZERO, Vec3::X, Vec3::X * 2.0], &[[0, 1, 2]]).unwrap();
    let si = m.interaction_at(0, Vec3::splat(1.0 / 3.0));
    assert!(si.ng.is_finite() && (si.ng.length() - 1.0).abs() < 1e-6);
    assert!(si.p.is_finite() && si.p_error.is_finite());
}

/// The error bound contains the exact point: p_error ≥ |p − p_exact| (f64 reference).
#[test]
fn point_error_bound_contains_exact_point() {
    let mut rng = Pcg32::new(21, 0);
    for i in 0..20_000 {
        let s = 10f64.powf(-3.0 + 8.0 * (i as f64 / 19_999.0)) as f32;
        let r =
            |rng: &mut Pcg32| Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
        let c = r(&mut rng) * 1000.0 * s;
        let v = [
            c + r(&mut rng) * s,
            c + r(&mut rng) * s,
            c + r(&mut rng) * s,
        ];
        let m = mesh_from_arrays(&v, &[[0, 1, 2]]).unwrap();
        let b = lumis_sampling::triangle::sample_triangle_barycentric(rng.next_2d());
        let (p, err, _) = m.point_on(0, b);
        let bd = b.as_dvec3();
        let exact: DVec3 = bd.x * v[0].as_dvec3() + bd.y * v[1].as_dvec3() + bd.z * v[2].as_dvec3();
        let d = (p.as_dvec3() - exact).abs();
        assert!(d.cmple(err.as_dvec3()).all(), "{d} > {err}");
    }
}

#[test]
fn mirrored_transform_keeps_winding_consistent() {
    let src = plane();
    let mut m = TriangleMesh::new();
    let o = m.add_object("mirrored");
    let xf = Mat4::from_scale(Vec3::new(-2.0, 1.0, 1.0)) * Mat4::from_translation(Vec3::Z);
    m.append_transformed(
        &src.positions,
        &src.normals,
        &src.uvs,
        &src.triangles,
        0,
        o,
        xf,
    )
    .unwrap();
    for prim in 0..2 {
        let si = m.interaction_at(prim, Vec3::splat(1.0 / 3.0));
        assert!((si.ng - Vec3::Z).length() < 1e-6, "{:?}", si.ng);
        assert!((si.ns - Vec3::Z).length() < 1e-6);
        assert!((si.p.z - 1.0).abs() < 1e-6 && si.p.x.abs() <= 2.0);
    }
    // Non-uniform scale: normals transform by the inverse transpose.
    let mut m = TriangleMesh::new();
    let o = m.add_object("sheared");
    let s = icosphere(1);
    let xf = Mat4::from_scale(Vec3::new(1.0, 1.0, 4.0));
    m.append_transformed(&s.positions, &s.normals, &[], &s.triangles, 0, o, xf)
        .unwrap();
    for prim in 0..m.len() as u32 {
        let si = m.interaction_at(prim, Vec3::splat(1.0 / 3.0));
        assert!(si.ns.dot(si.ng) > 0.9, "{prim}");
    }
}
