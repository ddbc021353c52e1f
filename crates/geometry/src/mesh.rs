//! World-space triangle meshes and surface interactions.

use crate::accel::Hit;
use crate::ray::Ray;
use crate::spawn::gamma;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec3A, Vec4};
use std::fmt;

/// The whole scene's triangles, flattened into one indexed mesh in world space.
///
/// Invariants (checked by [`TriangleMesh::validate`] and kept by the `append`
/// helpers): `normals` and `uvs` have the length of `positions`; `material`
/// and `object` have the length of `triangles`; every index is in range and
/// every object id indexes `object_names`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions (world space).
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals; the zero vector means "no shading normal".
    pub normals: Vec<Vec3>,
    /// Per-vertex TEXCOORD_0; zero where the source had none.
    pub uvs: Vec<Vec2>,
    /// Vertex indices of each triangle. The winding `p0 → p1 → p2`
    /// (counter-clockwise seen from the front) defines the geometric normal
    /// `ng = normalize((p1 − p0) × (p2 − p0))`.
    pub triangles: Vec<[u32; 3]>,
    /// Material index of each triangle.
    pub material: Vec<u32>,
    /// Object id of each triangle (mesh instance / OBJ group), indexing `object_names`.
    pub object: Vec<u32>,
    /// Name of each object.
    pub object_names: Vec<String>,
    /// Optional per-vertex attributes (each empty when no vertex has it, else
    /// one entry per position): plain scenes carry none and pay nothing.
    pub attributes: VertexAttributes,
}

/// Optional per-vertex attributes of a [`TriangleMesh`] (materials' inputs
/// beyond TEXCOORD_0). Each vector is empty (absent for every vertex) or has
/// one entry per position.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VertexAttributes {
    /// Tangents (world space, unit xyz; w = ±1, the bitangent's handedness:
    /// b = w · (n × t)); zero means "none" (glTF `TANGENT` or MikkTSpace).
    pub tangents: Vec<Vec4>,
    /// TEXCOORD_1.
    pub uvs1: Vec<Vec2>,
    /// COLOR_0 (linear RGBA; white where the source had none).
    pub colors: Vec<Vec4>,
}

impl VertexAttributes {
    /// True when no attribute is stored.
    pub fn is_empty(&self) -> bool {
        self.tangents.is_empty() && self.uvs1.is_empty() && self.colors.is_empty()
    }

    /// Pads every non-empty attribute to `n` vertices with its neutral value
    /// (no tangent, uv (0, 0), white).
    pub fn pad_to(&mut self, n: usize) {
        if !self.tangents.is_empty() {
            self.tangents.resize(n, Vec4::ZERO);
        }
        if !self.uvs1.is_empty() {
            self.uvs1.resize(n, Vec2::ZERO);
        }
        if !self.colors.is_empty() {
            self.colors.resize(n, Vec4::ONE);
        }
    }

    /// Interpolates attribute `a` (empty: `None`) at barycentrics `b` of the
    /// triangle with vertex indices `t`.
    #[inline]
    pub fn lerp<T>(a: &[T], t: [u32; 3], b: Vec3) -> Option<T>
    where
        T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
    {
        let (x, y, z) = (
            *a.get(t[0] as usize)?,
            *a.get(t[1] as usize)?,
            *a.get(t[2] as usize)?,
        );
        Some(x * b.x + y * b.y + z * b.z)
    }
}

/// Why mesh data was rejected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MeshError {
    /// `normals`/`uvs` given with a length different from `positions`.
    AttributeLength {
        /// Which attribute.
        attribute: &'static str,
        /// Its length.
        len: usize,
        /// The number of positions.
        expected: usize,
    },
    /// A triangle references a vertex that does not exist.
    IndexOutOfRange {
        /// Triangle number (within the appended part).
        triangle: usize,
        /// The offending index.
        index: u32,
        /// Number of vertices available.
        vertices: usize,
    },
    /// An object id that has no entry in `object_names`.
    UnknownObject(u32),
    /// More than `u32::MAX` vertices or triangles.
    TooLarge,
    /// Per-triangle arrays (`material`, `object`) of the wrong length.
    TriangleArrayLength {
        /// Which array.
        attribute: &'static str,
        /// Its length.
        len: usize,
        /// The number of triangles.
        expected: usize,
    },
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::AttributeLength {
                attribute,
                len,
                expected,
            } => write!(
                f,
                "vertex attribute `{attribute}` has {len} entries but there are {expected} positions"
            ),
            MeshError::IndexOutOfRange {
                triangle,
                index,
                vertices,
            } => write!(
                f,
                "triangle {triangle} references vertex {index}, but there are only {vertices} vertices"
            ),
            MeshError::UnknownObject(id) => write!(f, "object id {id} has no name entry"),
            MeshError::TooLarge => write!(f, "mesh exceeds 2^32 vertices or triangles"),
            MeshError::TriangleArrayLength {
                attribute,
                len,
                expected,
            } => write!(
                f,
                "per-triangle array `{attribute}` has {len} entries but there are {expected} triangles"
            ),
        }
    }
}

impl std::error::Error for MeshError {}

/// The local geometry at a ray hit (or a sampled surface point).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceInteraction {
    /// The point, computed from barycentrics.
    pub p: Vec3,
    /// Conservative bound on the absolute error of each coordinate of `p`
    /// (pass to [`crate::spawn_ray`] / [`crate::offset_ray_origin`]).
    pub p_error: Vec3,
    /// Unit geometric normal from the winding (not flipped towards the ray).
    pub ng: Vec3,
    /// Unit interpolated shading normal; `ng` where the mesh has none. Not
    /// flipped to `ng`'s side.
    pub ns: Vec3,
    /// Interpolated TEXCOORD_0.
    pub uv: Vec2,
    /// Triangle index.
    pub prim: u32,
    /// Material index of the triangle.
    pub material: u32,
    /// Object id of the triangle (addition to the contract).
    pub object: u32,
    /// Barycentrics (b0, b1, b2) of `p` on the triangle (for per-vertex
    /// attributes).
    pub b: Vec3,
}

/// Bound on the error of `p = b0·p0 + b1·p1 + b2·p2` (pbrt-v4 eq. 6.39 with
/// γ(7) as in pbrt-v4's `Triangle::InteractionFromIntersection`).
#[inline]
fn barycentric_point(v: [Vec3A; 3], b: Vec3) -> (Vec3, Vec3) {
    // In SIMD lanes (`Vec3A`): the same roundings as the scalar form.
    let [v0, v1, v2] = v;
    let (b0, b1, b2) = (Vec3A::splat(b.x), Vec3A::splat(b.y), Vec3A::splat(b.z));
    let p = b0 * v0 + b1 * v1 + b2 * v2;
    let err = gamma(7) * ((b0 * v0).abs() + (b1 * v1).abs() + (b2 * v2).abs());
    (p.into(), err.into())
}

/// Unit normal of the winding; `+Z` for a degenerate (zero-area) triangle so the
/// result is always a finite unit vector.
#[inline]
pub(crate) fn geometric_normal(v: [Vec3A; 3]) -> Vec3 {
    // In SIMD lanes (`Vec3A`): the same roundings as the scalar form.
    let [v0, v1, v2] = v;
    let n = (v1 - v0).cross(v2 - v0);
    let len = n.length();
    if len > 0.0 && len.is_finite() {
        (n / len).into()
    } else {
        // Retry in f64 for triangles so small that the f32 cross product underflows.
        let a = Vec3::from(v[1] - v[0]).as_dvec3();
        let b = Vec3::from(v[2] - v[0]).as_dvec3();
        let n = a.cross(b).normalize_or_zero().as_vec3();
        if n != Vec3::ZERO {
            n.normalize()
        } else {
            Vec3::Z
        }
    }
}

impl TriangleMesh {
    /// An empty mesh.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of triangles.
    #[inline]
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True when there are no triangles.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The three vertex positions of triangle `prim`.
    ///
    /// # Panics
    /// If `prim` or its vertex indices are out of range (see [`Self::try_vertices`]).
    #[inline]
    pub fn vertices(&self, prim: u32) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[prim as usize];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// [`Self::vertices`] in SIMD lanes, each position read straight into
    /// its vector. Built from a `[Vec3; 3]` on the stack instead, the
    /// compiler stored each position in 8- and 4-byte pieces and read them
    /// back as 16-byte vectors: a failed store-to-load forward that held 16 %
    /// of `interaction_at`'s profile samples (huge lamp).
    #[inline(always)]
    fn vertices_a(&self, prim: u32) -> [Vec3A; 3] {
        self.positions_a(self.triangles[prim as usize])
    }

    /// The positions of vertices `verts`, as `Vec3A`.
    #[inline(always)]
    fn positions_a(&self, [a, b, c]: [u32; 3]) -> [Vec3A; 3] {
        [
            Vec3A::from(self.positions[a as usize]),
            Vec3A::from(self.positions[b as usize]),
            Vec3A::from(self.positions[c as usize]),
        ]
    }

    /// The three vertex positions, or `None` if `prim` or an index is out of range.
    #[inline]
    pub fn try_vertices(&self, prim: u32) -> Option<[Vec3; 3]> {
        let [a, b, c] = *self.triangles.get(prim as usize)?;
        Some([
            *self.positions.get(a as usize)?,
            *self.positions.get(b as usize)?,
            *self.positions.get(c as usize)?,
        ])
    }

    /// Area `|(p1 − p0) × (p2 − p0)| / 2` of triangle `prim`.
    #[inline]
    pub fn area(&self, prim: u32) -> f32 {
        let v = self.vertices(prim);
        let a = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
        if a > 0.0 && a.is_finite() {
            return a;
        }
        // |n|² over- or underflows f32 for edges beyond ~1e9 or below ~1e-11
        // (an area of 1e24 is still an f32): redo it in f64.
        let (e1, e2) = ((v[1] - v[0]).as_dvec3(), (v[2] - v[0]).as_dvec3());
        (0.5 * e1.cross(e2).length()) as f32
    }

    /// Axis-aligned bounds `(min, max)` of all vertices referenced by triangles
    /// (non-finite positions are ignored). `(+∞, −∞)` for an empty mesh.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        // Vec3A: one SIMD min and max per vertex (the loading computes the
        // bounds two or three times; with `Vec3` this was 15 ms a call on a
        // 1 M-triangle mesh).
        let mut lo = Vec3A::INFINITY;
        let mut hi = Vec3A::NEG_INFINITY;
        for t in &self.triangles {
            for &i in t {
                if let Some(&p) = self.positions.get(i as usize) {
                    let p = Vec3A::from(p);
                    if p.is_finite() {
                        lo = lo.min(p);
                        hi = hi.max(p);
                    }
                }
            }
        }
        (lo.into(), hi.into())
    }

    /// Registers an object name and returns its id for the `append` helpers.
    pub fn add_object(&mut self, name: impl Into<String>) -> u32 {
        self.object_names.push(name.into());
        (self.object_names.len() - 1) as u32
    }

    /// Checks the invariants listed on [`TriangleMesh`].
    pub fn validate(&self) -> Result<(), MeshError> {
        let n = self.positions.len();
        if self.normals.len() != n {
            return Err(MeshError::AttributeLength {
                attribute: "normals",
                len: self.normals.len(),
                expected: n,
            });
        }
        if self.uvs.len() != n {
            return Err(MeshError::AttributeLength {
                attribute: "uvs",
                len: self.uvs.len(),
                expected: n,
            });
        }
        let a = &self.attributes;
        for (attribute, len) in [
            ("tangents", a.tangents.len()),
            ("uvs1", a.uvs1.len()),
            ("colors", a.colors.len()),
        ] {
            if len != 0 && len != n {
                return Err(MeshError::AttributeLength {
                    attribute,
                    len,
                    expected: n,
                });
            }
        }
        let nt = self.triangles.len();
        for (attribute, len) in [
            ("material", self.material.len()),
            ("object", self.object.len()),
        ] {
            if len != nt {
                return Err(MeshError::TriangleArrayLength {
                    attribute,
                    len,
                    expected: nt,
                });
            }
        }
        if n > u32::MAX as usize || nt > u32::MAX as usize {
            return Err(MeshError::TooLarge);
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            for &index in tri {
                if index as usize >= n {
                    return Err(MeshError::IndexOutOfRange {
                        triangle: t,
                        index,
                        vertices: n,
                    });
                }
            }
        }
        if let Some(&o) = self
            .object
            .iter()
            .find(|&&o| o as usize >= self.object_names.len())
        {
            return Err(MeshError::UnknownObject(o));
        }
        Ok(())
    }

    /// Appends an indexed triangle list already in world space.
    ///
    /// `normals` and `uvs` may be empty (absent) or have one entry per position.
    /// Indices are local to `positions`. All triangles get `material` and the
    /// object id `object` (from [`Self::add_object`]). On error nothing is appended.
    pub fn append(
        &mut self,
        positions: &[Vec3],
        normals: &[Vec3],
        uvs: &[Vec2],
        triangles: &[[u32; 3]],
        material: u32,
        object: u32,
    ) -> Result<(), MeshError> {
        self.append_transformed(
            positions,
            normals,
            uvs,
            triangles,
            material,
            object,
            Mat4::IDENTITY,
        )
    }

    /// Like [`Self::append`], transforming by the affine `xform` (object to world).
    ///
    /// Positions are transformed as points, normals by the inverse transpose of
    /// the linear part (then renormalised; zero stays zero). When `xform`
    /// mirrors (negative determinant) the winding of every triangle is reversed,
    /// so that the geometric normal keeps facing the same side as the shading
    /// normals (the glTF rule for mirrored nodes).
    #[allow(clippy::too_many_arguments)]
    pub fn append_transformed(
        &mut self,
        positions: &[Vec3],
        normals: &[Vec3],
        uvs: &[Vec2],
        triangles: &[[u32; 3]],
        material: u32,
        object: u32,
        xform: Mat4,
    ) -> Result<(), MeshError> {
        let n = positions.len();
        if !normals.is_empty() && normals.len() != n {
            return Err(MeshError::AttributeLength {
                attribute: "normals",
                len: normals.len(),
                expected: n,
            });
        }
        if !uvs.is_empty() && uvs.len() != n {
            return Err(MeshError::AttributeLength {
                attribute: "uvs",
                len: uvs.len(),
                expected: n,
            });
        }
        if object as usize >= self.object_names.len() {
            return Err(MeshError::UnknownObject(object));
        }
        let base = self.positions.len();
        if base + n > u32::MAX as usize
            || self.triangles.len() + triangles.len() > u32::MAX as usize
        {
            return Err(MeshError::TooLarge);
        }
        for (t, tri) in triangles.iter().enumerate() {
            for &index in tri {
                if index as usize >= n {
                    return Err(MeshError::IndexOutOfRange {
                        triangle: t,
                        index,
                        vertices: n,
                    });
                }
            }
        }
        let linear = Mat3::from_mat4(xform);
        let identity = xform == Mat4::IDENTITY;
        let normal_matrix = linear.inverse().transpose();
        let normal_matrix = if normal_matrix.is_finite() {
            normal_matrix
        } else {
            linear
        };
        let mirrored = linear.determinant() < 0.0;
        if identity {
            self.positions.extend_from_slice(positions);
        } else {
            self.positions
                .extend(positions.iter().map(|&p| xform.transform_point3(p)));
        }
        if normals.is_empty() {
            self.normals.extend(std::iter::repeat_n(Vec3::ZERO, n));
        } else if identity {
            self.normals
                .extend(normals.iter().map(|&v| v.normalize_or_zero()));
        } else {
            self.normals.extend(
                normals
                    .iter()
                    .map(|&v| (normal_matrix * v).normalize_or_zero()),
            );
        }
        if uvs.is_empty() {
            self.uvs.extend(std::iter::repeat_n(Vec2::ZERO, n));
        } else {
            self.uvs.extend_from_slice(uvs);
        }
        let b = base as u32;
        self.triangles.extend(triangles.iter().map(|&[i, j, k]| {
            if mirrored {
                [b + i, b + k, b + j]
            } else {
                [b + i, b + j, b + k]
            }
        }));
        self.material
            .extend(std::iter::repeat_n(material, triangles.len()));
        self.object
            .extend(std::iter::repeat_n(object, triangles.len()));
        self.attributes.pad_to(self.positions.len());
        Ok(())
    }

    /// Appends one unindexed triangle (three new vertices). `normals` of zero
    /// mean "none". Fails only for an unknown object id or overflow.
    pub fn push_triangle(
        &mut self,
        positions: [Vec3; 3],
        normals: [Vec3; 3],
        uvs: [Vec2; 3],
        material: u32,
        object: u32,
    ) -> Result<(), MeshError> {
        self.append(&positions, &normals, &uvs, &[[0, 1, 2]], material, object)
    }

    /// The surface interaction of a hit returned by [`crate::Accel::intersect`]
    /// on this mesh.
    ///
    /// The point is computed from the barycentrics (not `o + t·d`, whose error
    /// grows with `t`), with its error bound `γ(7)·Σ|bᵢ·pᵢ|`.
    ///
    /// # Panics
    /// If `hit.prim` is not a triangle of this mesh.
    #[inline]
    pub fn interaction(&self, ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        // The ray is part of the contract for future use (e.g. ray differentials);
        // everything here comes from the barycentrics.
        let _ = ray;
        self.interaction_at(hit.prim, hit.barycentrics())
    }

    /// A point on triangle `prim` with barycentrics `b = (b0, b1, b2)`:
    /// `(p, p_error, ng)` with `ng` the unit geometric normal of the winding.
    /// Used for light samples.
    #[inline]
    pub fn point_on(&self, prim: u32, b: Vec3) -> (Vec3, Vec3, Vec3) {
        let v = self.vertices_a(prim);
        let (p, err) = barycentric_point(v, b);
        (p, err, geometric_normal(v))
    }

    /// The point of [`Self::point_on`] and its error bound, without the normal
    /// (for callers that cache it).
    #[inline]
    pub fn point_and_error(&self, prim: u32, b: Vec3) -> (Vec3, Vec3) {
        barycentric_point(self.vertices_a(prim), b)
    }

    /// The full [`SurfaceInteraction`] at barycentrics `b` on `prim`.
    pub fn interaction_at(&self, prim: u32, b: Vec3) -> SurfaceInteraction {
        self.interaction_at_verts(prim, self.triangles[prim as usize], b)
    }

    /// [`Self::interaction`] with the triangle's vertex indices already known
    /// (`self.triangles[hit.prim]`, e.g. from
    /// `Accel::intersect_filtered_with_vertices`): the path loop's call.
    // `inline(always)`, with `interaction_at_verts`: out of line, it wrote
    // the interaction through memory, each `Vec3` as 8 + 4 bytes, and the
    // path loop read some back as 4 + 8, which the CPU does not forward
    // from those stores. Inlined into the path loop: small-light box and
    // huge lamp -2.8 % and -2.2 % time (one thread, fastest of 12; measured
    // on its predecessor, `interaction_with_ng`).
    #[inline(always)]
    pub fn interaction_with_vertices(&self, hit: &Hit, verts: [u32; 3]) -> SurfaceInteraction {
        self.interaction_at_verts(hit.prim, verts, hit.barycentrics())
    }

    #[inline(always)]
    fn interaction_at_verts(
        &self,
        prim: u32,
        [i0, i1, i2]: [u32; 3],
        b: Vec3,
    ) -> SurfaceInteraction {
        let v = self.positions_a([i0, i1, i2]);
        let (p, p_error) = barycentric_point(v, b);
        // Computed, not cached in the BVH: reading a cached normal cost a
        // cache miss per hit, and 12 bytes per triangle.
        let ng = geometric_normal(v);
        let ns = match (
            self.normals.get(i0 as usize),
            self.normals.get(i1 as usize),
            self.normals.get(i2 as usize),
        ) {
            (Some(&n0), Some(&n1), Some(&n2))
                if n0 != Vec3::ZERO && n1 != Vec3::ZERO && n2 != Vec3::ZERO =>
            {
                let n = Vec3A::splat(b.x) * Vec3A::from(n0)
                    + Vec3A::splat(b.y) * Vec3A::from(n1)
                    + Vec3A::splat(b.z) * Vec3A::from(n2);
                let n = n.normalize_or_zero();
                if n.is_finite() && n != Vec3A::ZERO {
                    n.into()
                } else {
                    ng
                }
            }
            _ => ng,
        };
        let uv = match (
            self.uvs.get(i0 as usize),
            self.uvs.get(i1 as usize),
            self.uvs.get(i2 as usize),
        ) {
            (Some(&a), Some(&bb), Some(&c)) => b.x * a + b.y * bb + b.z * c,
            _ => Vec2::ZERO,
        };
        SurfaceInteraction {
            p,
            p_error,
            ng,
            ns,
            uv,
            prim,
            material: self.material.get(prim as usize).copied().unwrap_or(0),
            object: self.object.get(prim as usize).copied().unwrap_or(0),
            b,
        }
    }
}
