//! The ray-tracing acceleration structure: an obvhs compressed wide BVH (CWBVH,
//! Ylitie et al. 2017) over the mesh's triangles, with our own robust node test
//! and the watertight ray/triangle test of Woop, Benthin and Wald (2013).

use crate::mesh::TriangleMesh;
use crate::ray::Ray;
use crate::spawn::gamma;
use glam::{UVec2, Vec3, Vec3A, Vec3Swizzles, Vec4};
use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::cwbvh::node::{CwBvhNode, extract_byte64};
use obvhs::triangle::Triangle;
use std::time::{Duration, Instant};

/// A ray/triangle hit.
///
/// The barycentrics are the weights of vertices 1 and 2; vertex 0 has
/// `b0 = 1 − b1 − b2`. All three are in `[0, 1]` up to rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit (units of `ray.dir`), `0 < t < ray.t_max`.
    pub t: f32,
    /// Triangle index in the [`TriangleMesh`].
    pub prim: u32,
    /// Barycentric weight of vertex 1.
    pub b1: f32,
    /// Barycentric weight of vertex 2.
    pub b2: f32,
}

/// Triangle vertices laid out for the leaf test in BVH primitive order:
/// structure-of-arrays per triangle, `x = (p0.x, p1.x, p2.x)` etc., so that the
/// three vertices are sheared at once in SIMD lanes and a leaf reads 48
/// contiguous bytes per triangle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub(crate) struct LeafTri {
    x: Vec3A,
    y: Vec3A,
    z: Vec3A,
}

impl LeafTri {
    fn new(v: [Vec3; 3]) -> Self {
        Self {
            x: Vec3A::new(v[0].x, v[1].x, v[2].x),
            y: Vec3A::new(v[0].y, v[1].y, v[2].y),
            z: Vec3A::new(v[0].z, v[1].z, v[2].z),
        }
    }
}

/// Per-ray constants, computed once per ray (Woop et al. 2013, §3).
struct PreparedRay {
    /// Reciprocal direction with each |component| clamped to ≥ 1e-18 (as Embree
    /// does) so slab distances stay finite; its signs pick the near planes.
    inv_dir: Vec3A,
    /// Direction used for the traversal order (signs match `inv_dir`).
    dir: Vec3A,
    neg: [bool; 3],
    t_max: f32,
    /// Origin coordinates splatted over the three vertex lanes.
    ox: Vec3A,
    oy: Vec3A,
    oz: Vec3A,
    /// Shear constants `S_x = d_kx/d_kz`, `S_y = d_ky/d_kz`, `S_z = 1/d_kz`.
    sx: Vec3A,
    sy: Vec3A,
    sz: Vec3A,
    /// The dominant axis of the direction.
    kz: usize,
    /// `o/d + S` and `o/d − S`, where `S = γ(8)·|1/d|·(2·extent + 2·|bounds| + |o|)`
    /// (per axis, scene-wide `extent` and largest `|coordinate|`) bounds the
    /// rounding error of every slab distance `(p + q·e − o)/d` of every node.
    slab_lo: Vec3A,
    slab_hi: Vec3A,
}

impl PreparedRay {
    #[inline(always)]
    fn new(ray: &Ray, scene_slack: Vec3A) -> Option<Self> {
        if !ray.is_valid() {
            return None;
        }
        // `+ 0.0` turns −0 into +0 so the octant and the reciprocal's sign agree.
        let dir = Vec3A::from(ray.dir) + Vec3A::ZERO;
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let clamped = Vec3A::select(a.cmplt(Vec3A::splat(1e-18)), Vec3A::splat(1e-18), a);
        let inv_dir = Vec3A::ONE / clamped.copysign(dir);
        let o = Vec3A::from(ray.origin);
        let dz = dir[kz];
        let o_inv = o * inv_dir;
        let slack = NODE_SLACK * inv_dir.abs() * (scene_slack + o.abs());
        Some(Self {
            slab_lo: o_inv + slack,
            slab_hi: o_inv - slack,
            inv_dir,
            dir,
            neg: [inv_dir.x < 0.0, inv_dir.y < 0.0, inv_dir.z < 0.0],
            t_max: ray.t_max,
            ox: Vec3A::splat(o.x),
            oy: Vec3A::splat(o.y),
            oz: Vec3A::splat(o.z),
            sx: Vec3A::splat(dir[kx] / dz),
            sy: Vec3A::splat(dir[ky] / dz),
            sz: Vec3A::splat(1.0 / dz),
            kz,
        })
    }
}

/// Watertight ray/triangle intersection (Woop, Benthin, Wald 2013, "Watertight
/// Ray/Triangle Intersection", JCGT 2(1)), with pbrt-v4's conservative
/// `t > 0` check (§6.8.4).
///
/// The ray is translated to the origin, the axes are permuted so that the
/// dominant direction axis `kz` becomes z, and the vertices are sheared so the
/// ray becomes the +z axis. The 2D edge functions `U, V, W` of the sheared
/// vertices are then the same floating-point numbers (up to sign) for every
/// triangle sharing an edge, so a ray through an edge or vertex of a closed mesh
/// is inside at least one of them. Edge functions that round to exactly zero
/// are recomputed in f64, where the products of f32 values are exact.
///
/// Returns `(t, b1, b2)` for a hit with `0 < t ≤ t_max`.
#[inline(always)]
fn intersect_tri<const KZ: usize>(
    tri: &LeafTri,
    r: &PreparedRay,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    let dx = tri.x - r.ox;
    let dy = tri.y - r.oy;
    let dz = tri.z - r.oz;
    // Permute (kx, ky, kz) = (kz+1, kz+2, kz) mod 3; resolved at compile time.
    let (dkx, dky, dkz) = match KZ {
        0 => (dy, dz, dx),
        1 => (dz, dx, dy),
        _ => (dx, dy, dz),
    };
    // Lanes: (A, B, C) = vertices 0, 1, 2 in the sheared frame.
    let px = dkx - r.sx * dkz;
    let py = dky - r.sy * dkz;
    // U = Cx·By − Cy·Bx, V = Ax·Cy − Ay·Cx, W = Bx·Ay − By·Ax.
    let mut uvw = px.zxy() * py.yzx() - py.zxy() * px.yzx();
    if uvw.cmpeq(Vec3A::ZERO).any() {
        // Exact products in f64 give the correct sign of edge functions that
        // rounded to zero (a ray exactly through an edge or vertex).
        let (ax, bx, cx) = (px.x as f64, px.y as f64, px.z as f64);
        let (ay, by, cy) = (py.x as f64, py.y as f64, py.z as f64);
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        uvw = Vec3A::new(u as f32, v as f32, w as f32);
    } else if uvw.cmplt(Vec3A::ZERO).any() && uvw.cmpgt(Vec3A::ZERO).any() {
        return None;
    }
    let det = uvw.x + uvw.y + uvw.z;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let pz = r.sz * dkz;
    let t_scaled = uvw.dot(pz);
    // Compare T and t_max·det without dividing, for either sign of det.
    let sign = det.to_bits() & 0x8000_0000;
    let t_signed = f32::from_bits(t_scaled.to_bits() ^ sign);
    if t_signed <= 0.0 || t_signed > t_max * det.abs() {
        return None;
    }
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    // pbrt-v4: make sure t is conservatively greater than zero, i.e. larger
    // than the accumulated rounding error of its computation.
    let max_z = pz.abs().max_element();
    let max_x = px.abs().max_element();
    let max_y = py.abs().max_element();
    let max_e = uvw.abs().max_element();
    let delta_z = gamma(3) * max_z;
    let delta_x = gamma(5) * (max_x + max_z);
    let delta_y = gamma(5) * (max_y + max_z);
    let delta_e = 2.0 * (gamma(2) * max_x * max_y + delta_y * max_x + delta_x * max_y);
    let delta_t =
        3.0 * (gamma(3) * max_e * max_z + delta_e * max_z + delta_z * max_e) * inv_det.abs();
    if t <= delta_t {
        return None;
    }
    Some((t, uvw.y * inv_det, uvw.z * inv_det))
}

/// Relative error bound used for the node slabs; covers the rounding of the
/// quantised-plane reconstruction, of the node quantisation itself and of the
/// pre-split clipping of obvhs (a few ulps of the coordinates involved).
const NODE_SLACK: f32 = gamma(8);

#[inline(always)]
fn q4(v: &[u8; 8], i: usize) -> Vec4 {
    Vec4::new(
        v[i * 4] as f32,
        v[i * 4 + 1] as f32,
        v[i * 4 + 2] as f32,
        v[i * 4 + 3] as f32,
    )
}

/// Ray against the eight quantised child boxes of a CWBVH node.
///
/// Same as obvhs's `CwBvhNode::intersect_ray_simd` except that (1) the
/// interval starts at 0 instead of obvhs's hard-coded 1e-4, which would skip
/// close hits of short or unnormalised rays, and (2) every slab interval is
/// widened by a conservative bound on its rounding error (in the spirit of Ize
/// 2013, "Robust BVH Ray Traversal"), so a ray grazing a box that holds the
/// triangle it hits is never culled — watertightness of the leaf test is only
/// useful if the leaf is reached. The per-axis slab offsets
/// `p/d − (o/d ± S)` use the per-ray constants of [`PreparedRay::slab_lo`].
#[inline(always)]
fn intersect_node(node: &CwBvhNode, r: &PreparedRay, t_max: f32, oct_inv4: u32) -> u32 {
    let p_inv = Vec3A::from(node.p) * r.inv_dir;
    let adj_dir_inv = node.compute_extent() * r.inv_dir;
    let lo = p_inv - r.slab_lo;
    let hi = p_inv - r.slab_hi;
    let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
    let (sdx, sdy, sdz) = (
        Vec4::splat(adj_dir_inv.x),
        Vec4::splat(adj_dir_inv.y),
        Vec4::splat(adj_dir_inv.z),
    );
    let (lox, loy, loz) = (Vec4::splat(lo.x), Vec4::splat(lo.y), Vec4::splat(lo.z));
    let (hix, hiy, hiz) = (Vec4::splat(hi.x), Vec4::splat(hi.y), Vec4::splat(hi.z));
    let tmax_v = Vec4::splat(t_max);
    let mut hit_mask = 0u32;
    for i in 0..2 {
        let (a, b) = (q4(&node.child_min_x, i), q4(&node.child_max_x, i));
        let (near, far) = if r.neg[0] { (b, a) } else { (a, b) };
        let tmin_x = near * sdx + lox;
        let tmax_x = far * sdx + hix;
        let (a, b) = (q4(&node.child_min_y, i), q4(&node.child_max_y, i));
        let (near, far) = if r.neg[1] { (b, a) } else { (a, b) };
        let tmin_y = near * sdy + loy;
        let tmax_y = far * sdy + hiy;
        let (a, b) = (q4(&node.child_min_z, i), q4(&node.child_max_z, i));
        let (near, far) = if r.neg[2] { (b, a) } else { (a, b) };
        let tmin_z = near * sdz + loz;
        let tmax_z = far * sdz + hiz;
        let tmin = tmin_x.max(tmin_y).max(tmin_z).max(Vec4::ZERO);
        let tmax = tmax_x.min(tmax_y).min(tmax_z).min(tmax_v);
        let mask = tmin.cmple(tmax).bitmask();
        for j in 0..4 {
            if mask & (1 << j) != 0 {
                let offset = i * 4 + j;
                hit_mask |=
                    extract_byte64(child_bits8, offset) << extract_byte64(bit_index8, offset);
            }
        }
    }
    hit_mask
}

/// Build settings of the final BVH: obvhs's `slow_build` (PLOC with a high
/// search distance, pre-splitting of large triangles, 20% reinsertion).
///
/// Measured on this project's 2-core machine (`benches/study.rs`, thread CPU
/// time): `very_slow_build` gave at most ~5% faster incoherent traversal on the
/// bunny and none on a 1.3M-triangle mesh, for 2.5–4× the build time
/// (1M triangles: ~2.5 s `slow` vs ~7–17 s `very_slow`); `medium_build` is ~2×
/// faster to build and within a few percent in traversal. `slow` is the
/// compromise for a build done once per render.
pub fn default_build_params() -> BvhBuildParams {
    BvhBuildParams::slow_build()
}

/// A CWBVH over a [`TriangleMesh`], with the leaf triangles copied in BVH order.
///
/// Triangles with non-finite vertices, out-of-range indices or a zero cross
/// product (zero area) are left out: they can never be hit.
#[derive(Clone, Debug, Default)]
pub struct Accel {
    bvh: CwBvh,
    /// Leaf triangle data, indexed by BVH primitive slot.
    tris: Vec<LeafTri>,
    /// Slot → triangle index in the mesh.
    prims: Vec<u32>,
    /// Per mesh triangle: its unit geometric normal, exactly as
    /// `TriangleMesh::interaction` computes it (`+Z` for triangles that are
    /// not in the BVH and so are never hit).
    prim_ng: Vec<Vec3>,
    /// `2·extent + 2·max|coordinate|` of the scene bounds, per axis (for the
    /// node-test error bound).
    scene_slack: Vec3A,
    /// Per mesh triangle, one bit: consult the hit filter for it (see
    /// [`Accel::set_filter_mask`]). Empty when no triangle needs a filter.
    filter_bits: Vec<u64>,
    build_time: Duration,
}

impl Accel {
    /// Builds the BVH over all valid triangles of `mesh` with
    /// [`default_build_params`].
    pub fn build(mesh: &TriangleMesh) -> Accel {
        Self::build_with_params(mesh, default_build_params())
    }

    /// Builds with explicit obvhs build settings.
    pub fn build_with_params(mesh: &TriangleMesh, params: BvhBuildParams) -> Accel {
        let start = Instant::now();
        let mut ids = Vec::with_capacity(mesh.len());
        let mut tris = Vec::with_capacity(mesh.len());
        for prim in 0..mesh.len() as u32 {
            let Some(v) = mesh.try_vertices(prim) else {
                continue;
            };
            if !v.iter().all(|p| p.is_finite()) {
                continue;
            }
            let n = (v[1] - v[0]).cross(v[2] - v[0]);
            if n == Vec3::ZERO || !n.is_finite() {
                continue;
            }
            ids.push(prim);
            tris.push(Triangle {
                v0: v[0].into(),
                v1: v[1].into(),
                v2: v[2].into(),
            });
        }
        let prim_ng = (0..mesh.len() as u32)
            .map(|prim| {
                mesh.try_vertices(prim)
                    .map_or(Vec3::Z, crate::mesh::geometric_normal)
            })
            .collect();
        if tris.is_empty() {
            return Accel {
                build_time: start.elapsed(),
                ..Default::default()
            };
        }
        let mut core = Duration::ZERO;
        let mut bvh = build_cwbvh_from_tris(&tris, params, &mut core);
        let mut leaf = Vec::with_capacity(bvh.primitive_indices.len());
        let mut prims = Vec::with_capacity(bvh.primitive_indices.len());
        for &i in &bvh.primitive_indices {
            let t = &tris[i as usize];
            leaf.push(LeafTri::new([t.v0.into(), t.v1.into(), t.v2.into()]));
            prims.push(ids[i as usize]);
        }
        // Traversal reports BVH slots; `prims` replaces obvhs's index map.
        bvh.primitive_indices = Vec::new();
        bvh.exact_node_aabbs = None;
        bvh.nodes.shrink_to_fit();
        let (lo, hi) = tris
            .iter()
            .fold((Vec3A::INFINITY, Vec3A::NEG_INFINITY), |(lo, hi), t| {
                (
                    lo.min(t.v0).min(t.v1).min(t.v2),
                    hi.max(t.v0).max(t.v1).max(t.v2),
                )
            });
        let scene_slack = 2.0 * (hi - lo) + 2.0 * lo.abs().max(hi.abs());
        Accel {
            bvh,
            scene_slack,
            tris: leaf,
            prims,
            prim_ng,
            filter_bits: Vec::new(),
            build_time: start.elapsed(),
        }
    }

    /// Marks the triangles whose hits must be confirmed by the filter of
    /// [`Accel::intersect_filtered`] / [`Accel::occluded_filtered`] (e.g.
    /// alpha-tested ones): `mask[prim]` true means "ask the filter". Missing
    /// entries (a shorter mask) count as false. An all-false mask frees the
    /// bits, so opaque scenes pay nothing.
    pub fn set_filter_mask(&mut self, mask: &[bool]) {
        self.filter_bits.clear();
        if !mask.iter().any(|&b| b) {
            self.filter_bits.shrink_to_fit();
            return;
        }
        self.filter_bits = vec![0; mask.len().div_ceil(64)];
        for (i, _) in mask.iter().enumerate().filter(|(_, b)| **b) {
            self.filter_bits[i / 64] |= 1 << (i % 64);
        }
    }

    /// True when triangle `prim` is marked for the hit filter.
    #[inline(always)]
    pub fn needs_filter(&self, prim: u32) -> bool {
        let i = prim as usize;
        self.filter_bits
            .get(i / 64)
            .is_some_and(|w| w >> (i % 64) & 1 != 0)
    }

    /// Number of BVH primitive slots (≥ number of valid triangles when obvhs
    /// splits large triangles over several leaves).
    pub fn num_slots(&self) -> usize {
        self.prims.len()
    }

    /// The unit geometric normal of mesh triangle `prim` (the same bits as
    /// [`TriangleMesh::interaction`] computes), or `None` out of range. Pass
    /// it to [`TriangleMesh::interaction_with_ng`].
    #[inline]
    pub fn geometric_normal(&self, prim: u32) -> Option<Vec3> {
        self.prim_ng.get(prim as usize).copied()
    }

    /// Number of CWBVH nodes.
    pub fn num_nodes(&self) -> usize {
        self.bvh.nodes.len()
    }

    /// Heap memory held by the structure, in bytes.
    pub fn memory_bytes(&self) -> usize {
        self.bvh.nodes.capacity() * std::mem::size_of::<CwBvhNode>()
            + self.tris.capacity() * std::mem::size_of::<LeafTri>()
            + self.prims.capacity() * 4
            + self.prim_ng.capacity() * std::mem::size_of::<Vec3>()
    }

    /// Wall time of [`Accel::build`] (including the leaf data copy).
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// True when no triangle can be hit.
    pub fn is_empty(&self) -> bool {
        self.bvh.nodes.is_empty()
    }

    /// The closest hit with `0 < t < ray.t_max`, or `None`. Invalid rays (NaN,
    /// infinite, zero direction) return `None`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if self.bvh.nodes.is_empty() {
            return None;
        }
        let r = PreparedRay::new(ray, self.scene_slack)?;
        let accept = |_: Hit| true;
        match r.kz {
            0 => self.closest::<0, false>(&r, &accept),
            1 => self.closest::<1, false>(&r, &accept),
            _ => self.closest::<2, false>(&r, &accept),
        }
    }

    /// Like [`Accel::intersect`], but a hit on a triangle marked by
    /// [`Accel::set_filter_mask`] counts only when `filter(hit)` returns
    /// true (the ray passes through it otherwise, e.g. an alpha cut-out).
    /// Unmarked triangles never call the filter. The filter may be called
    /// more than once for one triangle (obvhs splits large triangles over
    /// several leaves) and for hits farther than the final one, always with
    /// the same `Hit` for the same ray and triangle: it must be a pure
    /// function of `(ray, hit)` for the result to be well defined.
    #[inline]
    pub fn intersect_filtered(&self, ray: &Ray, filter: &impl Fn(Hit) -> bool) -> Option<Hit> {
        if self.filter_bits.is_empty() {
            return self.intersect(ray);
        }
        if self.bvh.nodes.is_empty() {
            return None;
        }
        let r = PreparedRay::new(ray, self.scene_slack)?;
        match r.kz {
            0 => self.closest::<0, true>(&r, filter),
            1 => self.closest::<1, true>(&r, filter),
            _ => self.closest::<2, true>(&r, filter),
        }
    }

    /// Like [`Accel::occluded`], with the filter of
    /// [`Accel::intersect_filtered`]: a marked triangle occludes only when
    /// `filter(hit)` is true. Stops at the first accepted hit.
    #[inline]
    pub fn occluded_filtered(&self, ray: &Ray, filter: &impl Fn(Hit) -> bool) -> bool {
        if self.filter_bits.is_empty() {
            return self.occluded(ray);
        }
        if self.bvh.nodes.is_empty() {
            return false;
        }
        let Some(r) = PreparedRay::new(ray, self.scene_slack) else {
            return false;
        };
        match r.kz {
            0 => self.any::<0, true>(&r, filter),
            1 => self.any::<1, true>(&r, filter),
            _ => self.any::<2, true>(&r, filter),
        }
    }

    /// True when anything is hit with `0 < t < ray.t_max`; stops at the first
    /// such hit. Invalid rays return `false`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.bvh.nodes.is_empty() {
            return false;
        }
        let Some(r) = PreparedRay::new(ray, self.scene_slack) else {
            return false;
        };
        let accept = |_: Hit| true;
        match r.kz {
            0 => self.any::<0, false>(&r, &accept),
            1 => self.any::<1, false>(&r, &accept),
            _ => self.any::<2, false>(&r, &accept),
        }
    }

    #[inline(always)]
    fn closest<const KZ: usize, const FILTER: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> Option<Hit> {
        let mut state = self.bvh.new_traversal(r.dir);
        let mut node;
        let mut t_best = r.t_max;
        let mut best = None;
        obvhs::traverse!(
            self.bvh,
            node,
            state,
            intersect_node(node, r, t_best, state.oct_inv4),
            {
                let slot = state.primitive_id as usize;
                if let Some((t, b1, b2)) = intersect_tri::<KZ>(&self.tris[slot], r, t_best)
                    && t < t_best
                    && (!FILTER || self.accept_slot(slot, t, b1, b2, filter))
                {
                    t_best = t;
                    best = Some((slot, b1, b2));
                }
            }
        );
        best.map(|(slot, b1, b2)| Hit {
            t: t_best,
            prim: self.prims[slot],
            b1,
            b2,
        })
    }

    #[inline(always)]
    fn any<const KZ: usize, const FILTER: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> bool {
        let mut state = self.bvh.new_traversal(r.dir);
        let mut node;
        let mut hit = false;
        'outer: {
            obvhs::traverse!(
                self.bvh,
                node,
                state,
                intersect_node(node, r, r.t_max, state.oct_inv4),
                {
                    let slot = state.primitive_id as usize;
                    if let Some((t, b1, b2)) = intersect_tri::<KZ>(&self.tris[slot], r, r.t_max)
                        && t < r.t_max
                        && (!FILTER || self.accept_slot(slot, t, b1, b2, filter))
                    {
                        hit = true;
                        break 'outer;
                    }
                }
            );
        }
        hit
    }

    /// The filter's verdict on a leaf hit (true for unmarked triangles).
    #[inline(always)]
    fn accept_slot(
        &self,
        slot: usize,
        t: f32,
        b1: f32,
        b2: f32,
        filter: &impl Fn(Hit) -> bool,
    ) -> bool {
        let prim = self.prims[slot];
        !self.needs_filter(prim) || filter(Hit { t, prim, b1, b2 })
    }
}
