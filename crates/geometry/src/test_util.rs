//! Shared fixtures for tests and benchmarks (of this and other crates).
//!
//! All meshes have one object named after the fixture and material 0, and
//! share vertices between triangles (so closed meshes are really closed:
//! neighbouring triangles reference bit-identical vertices).

use crate::mesh::{MeshError, TriangleMesh};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;

/// A mesh from raw positions and indices, with no normals or uvs, one object
/// named `"mesh"` and material 0.
pub fn mesh_from_arrays(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
) -> Result<TriangleMesh, MeshError> {
    let mut mesh = TriangleMesh::new();
    let obj = mesh.add_object("mesh");
    mesh.append(positions, &[], &[], triangles, 0, obj)?;
    Ok(mesh)
}

fn single(
    name: &str,
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: &[Vec2],
    tris: &[[u32; 3]],
) -> TriangleMesh {
    let mut mesh = TriangleMesh::new();
    let obj = mesh.add_object(name);
    mesh.append(positions, normals, uvs, tris, 0, obj)
        .expect("fixture data is consistent");
    mesh
}

/// The square `[-1, 1]² × {0}` facing +z, two triangles, normals +z, uvs in `[0,1]²`.
pub fn plane() -> TriangleMesh {
    let p = [
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let uv = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ];
    single("plane", &p, &[Vec3::Z; 4], &uv, &[[0, 1, 2], [0, 2, 3]])
}

/// The cube `[-1, 1]³`, 12 triangles over 8 shared vertices, wound so that the
/// geometric normals point outwards. No shading normals.
pub fn cube() -> TriangleMesh {
    let p: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 != 0 { 1.0 } else { -1.0 },
                if i & 2 != 0 { 1.0 } else { -1.0 },
                if i & 4 != 0 { 1.0 } else { -1.0 },
            )
        })
        .collect();
    // Faces as quads (counter-clockwise seen from outside).
    let quads = [
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
    ];
    let tris: Vec<[u32; 3]> = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    single("cube", &p, &[], &[], &tris)
}

/// A unit icosphere: the icosahedron with each triangle split into 4
/// `subdivisions` times (`20·4^s` triangles), vertices projected onto the unit
/// sphere and shared, outward winding, normals = positions, equirectangular uvs.
pub fn icosphere(subdivisions: u32) -> TriangleMesh {
    let (p, t) = icosphere_raw(subdivisions);
    let uvs: Vec<Vec2> = p
        .iter()
        .map(|v| {
            Vec2::new(
                0.5 + v.y.atan2(v.x) / std::f32::consts::TAU,
                v.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI,
            )
        })
        .collect();
    single("icosphere", &p, &p, &uvs, &t)
}

/// Positions and indices of the unit icosphere of [`icosphere`].
pub fn icosphere_raw(subdivisions: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let g = (1.0 + 5.0f32.sqrt()) / 2.0;
    let mut pos: Vec<Vec3> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut cache: HashMap<(u32, u32), u32> = HashMap::with_capacity(tris.len() * 2);
        let mut mid = |a: u32, b: u32, pos: &mut Vec<Vec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *cache.entry(key).or_insert_with(|| {
                pos.push(((pos[a as usize] + pos[b as usize]) * 0.5).normalize());
                (pos.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for &[a, b, c] in &tris {
            let ab = mid(a, b, &mut pos);
            let bc = mid(b, c, &mut pos);
            let ca = mid(c, a, &mut pos);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    (pos, tris)
}

/// An icosphere with a deterministic radial bump pattern of relative amplitude
/// `amplitude` (a less trivial benchmark surface than a sphere: concave
/// regions, varying triangle sizes). `subdivisions = 8` gives 1,310,720 triangles.
pub fn bumpy_sphere(subdivisions: u32, amplitude: f32) -> TriangleMesh {
    let (mut p, t) = icosphere_raw(subdivisions);
    for v in &mut p {
        let bump = (7.0 * v.x).sin() * (9.0 * v.y).sin() * (11.0 * v.z).sin()
            + 0.5 * (23.0 * v.x + 5.0 * v.z).sin() * (19.0 * v.y).cos();
        *v *= 1.0 + amplitude * bump;
    }
    single("bumpy_sphere", &p, &[], &[], &t)
}

/// A tiny Wavefront OBJ reader for tests and benchmarks: `v` and `f` lines
/// only (polygons fan-triangulated, negative indices, `v/vt/vn` forms), all in
/// one object. Returns `None` if the file cannot be read or parsed.
pub fn load_obj_positions(path: &Path) -> Option<TriangleMesh> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut c = [0.0f32; 3];
                for x in &mut c {
                    *x = it.next()?.parse().ok()?;
                }
                pos.push(Vec3::from(c));
            }
            Some("f") => {
                let idx: Option<Vec<u32>> = it
                    .map(|s| {
                        let i: i64 = s.split('/').next()?.parse().ok()?;
                        let i = if i < 0 { pos.len() as i64 + i } else { i - 1 };
                        u32::try_from(i).ok()
                    })
                    .collect();
                let idx = idx?;
                for k in 1..idx.len().saturating_sub(1) {
                    tris.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    let mut mesh = TriangleMesh::new();
    let obj = mesh.add_object(path.file_stem().and_then(|s| s.to_str()).unwrap_or("obj"));
    mesh.append(&pos, &[], &[], &tris, 0, obj).ok()?;
    Some(mesh)
}

/// Every triangle of `mesh` as obvhs's `Triangle` (for comparisons against
/// obvhs's own routines).
pub fn obvhs_triangles(mesh: &TriangleMesh) -> Vec<obvhs::triangle::Triangle> {
    (0..mesh.len() as u32)
        .map(|p| crate::build::obvhs_triangle(mesh.vertices(p)))
        .collect()
}
