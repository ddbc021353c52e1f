//! The ray-tracing acceleration structure: a BVH built by obvhs (PLOC, as a
//! compressed wide BVH, Ylitie et al. 2017), converted to our 8-wide SoA
//! layout ([`crate::wide`]) and traversed with a SIMD node test chosen at run
//! time, our own robust (conservative) slab test and the watertight
//! ray/triangle test of Woop, Benthin and Wald (2013).

use crate::build::{Prims, Splits, bounds, pre_split, run_ploc, valid_bounds};
use crate::mesh::TriangleMesh;
use crate::ray::Ray;
use crate::spawn::gamma;
use crate::wide::{self, Isa, Node8, NodeRay, WIDTH};
use glam::{Vec3, Vec3A, Vec3Swizzles, Vec4};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::ploc::{PlocBuilder, PlocSearchDistance, SortPrecision};
use rayon::prelude::*;
use std::mem::MaybeUninit;
use std::time::{Duration, Instant};

/// A ray/triangle hit.
///
/// The barycentrics are the weights of vertices 1 and 2; vertex 0 has
/// `b0 = 1 − b1 − b2`. All three are in `[0, 1]` up to rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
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

impl Hit {
    /// The barycentrics `(b0, b1, b2)` of the hit, each clamped to `[0, 1]`
    /// (the watertight test can return values a rounding outside).
    #[inline(always)]
    pub fn barycentrics(&self) -> Vec3 {
        let b1 = self.b1.clamp(0.0, 1.0);
        let b2 = self.b2.clamp(0.0, 1.0);
        Vec3::new((1.0 - b1 - b2).max(0.0), b1, b2)
    }

    /// The hit whose fields are the lanes of `v` (`prim`'s bits in lane 1),
    /// so that the traversal writes it with one 16-byte store. Written field
    /// by field, a caller's 8-byte read of `(b1, b2)` (the compiler pairs
    /// their clamps) spanned two 4-byte stores, which the CPU cannot forward
    /// to a load: the stall held about 1 % of the render's profile samples.
    #[inline(always)]
    fn from_lanes(v: Vec4) -> Hit {
        // SAFETY: `Hit` is `repr(C)`, four 4-byte fields (16 bytes, as
        // `Vec4`), and every bit pattern is a valid `f32` or `u32`.
        unsafe { std::mem::transmute::<Vec4, Hit>(v) }
    }
}

/// Triangle vertices laid out for the leaf test in BVH primitive order:
/// structure-of-arrays per triangle, `x = (p0.x, p1.x, p2.x)` etc., so that the
/// three vertices are sheared at once in SIMD lanes. The fourth lane of `x`
/// holds the bits of the triangle's index in the mesh: the hit's index comes
/// with the data just read (a separate slot → index array cost a cache miss
/// per ray). The triangle's vertex indices fill the rest of a 64-byte cache
/// line, so that the path loop reads the hit's shading normals and uvs
/// without first reading the mesh's index array: on a 1 M-triangle mesh that
/// read missed the caches on nearly every hit, and the normals' loads waited
/// for it (64-spp renders of the bench scene ×1.03 and ×1.05 faster, pair
/// medians of two runs of 8 interleaved pairs, session 26; 48 → 64 B/tri,
/// and every triangle on one line).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct LeafTri {
    /// `x`, `y`, `z` of the three vertices, by axis (indexed by the ray's
    /// permuted axes at run time; see `PreparedRay::axes`).
    rows: [Vec4; 3],
    /// The vertex indices in the mesh (and a spare word).
    verts: [u32; 4],
}

impl LeafTri {
    fn new(v: [Vec3; 3], prim: u32, verts: [u32; 3]) -> Self {
        Self {
            verts: [verts[0], verts[1], verts[2], 0],
            rows: [
                Vec4::new(v[0].x, v[1].x, v[2].x, f32::from_bits(prim)),
                Vec4::new(v[0].y, v[1].y, v[2].y, 0.0),
                Vec4::new(v[0].z, v[1].z, v[2].z, 0.0),
            ],
        }
    }

    /// The triangle's index in the mesh.
    #[inline(always)]
    fn prim(&self) -> u32 {
        self.rows[0].w.to_bits()
    }

    /// The vertices' coordinates on axis `a` (< 3).
    #[inline(always)]
    fn row(&self, a: usize) -> Vec3A {
        debug_assert!(a < 3);
        // SAFETY: `a` is one of `PreparedRay::axes`, all below 3.
        Vec3A::from_vec4(unsafe { *self.rows.get_unchecked(a) })
    }
}

/// Per-ray constants, computed once per ray (Woop et al. 2013, §3).
struct PreparedRay {
    /// Node-test constants: the reciprocal direction with each |component|
    /// clamped to ≥ 1e-18 (as Embree does) so slab distances stay finite, its
    /// signs picking the near planes, the origin, and the slack
    /// `S = γ(8)·|1/d|·(2·extent + 2·|bounds| + |o|)` (per axis, scene-wide
    /// `extent` and largest `|coordinate|`), which bounds the rounding error
    /// of every slab distance `fl(q·(2^e/d) + fl(fl(p − o)/d) ± S)` of every
    /// node (at most γ(3)·|1/d|·(|p| + |b| + 2|o|) plus the reciprocal's).
    node: NodeRay,
    t_max: f32,
    /// The permuted axes `(kx, ky, kz)` = `(kz + 1, kz + 2, kz) mod 3`, `kz`
    /// the dominant axis of the direction.
    axes: [usize; 3],
    /// The origin's coordinates on `axes`, each splatted over the three
    /// vertex lanes.
    o_kx: Vec3A,
    o_ky: Vec3A,
    o_kz: Vec3A,
    /// Shear constants `S_x = d_kx/d_kz`, `S_y = d_ky/d_kz`, `S_z = 1/d_kz`.
    sx: Vec3A,
    sy: Vec3A,
    sz: Vec3A,
}

impl PreparedRay {
    #[inline(always)]
    fn new(ray: &Ray, scene_slack: Vec3A) -> Option<Self> {
        if !ray.is_valid() {
            return None;
        }
        let o = ray.origin;
        // `+ 0.0` turns −0 into +0 so the octant and the reciprocal's sign agree.
        let dir = ray.dir + Vec3A::ZERO;
        let a = dir.abs();
        // The axes (kx, ky, kz) and the direction and origin in that order,
        // by a lane shuffle rather than three indexed reads each.
        let (axes, d_k, o_k) = if a.x >= a.y && a.x >= a.z {
            ([1, 2, 0], dir.yzx(), o.yzx())
        } else if a.y >= a.z {
            ([2, 0, 1], dir.zxy(), o.zxy())
        } else {
            ([0, 1, 2], dir, o)
        };
        let clamped = Vec3A::select(a.cmplt(Vec3A::splat(1e-18)), Vec3A::splat(1e-18), a);
        let inv_dir = Vec3A::ONE / clamped.copysign(dir);
        // (d_kx/d_kz, d_ky/d_kz, 1/d_kz) in one vector division: each lane is
        // the same correctly rounded quotient as a scalar division.
        let shear = Vec3A::new(d_k.x, d_k.y, 1.0) / Vec3A::splat(d_k.z);
        let slack = NODE_SLACK * inv_dir.abs() * (scene_slack + o.abs());
        // Bit a set: the ray goes down axis a (the reciprocal is never 0 or NaN).
        let (near, far) = NEAR_FAR_ROWS[inv_dir.is_negative_bitmask() as usize];
        Some(Self {
            node: NodeRay {
                inv_dir: inv_dir.extend(0.0).to_array(),
                origin: o.extend(0.0).to_array(),
                slack: slack.extend(0.0).to_array(),
                near,
                far,
            },
            t_max: ray.t_max,
            axes,
            o_kx: Vec3A::splat(o_k.x),
            o_ky: Vec3A::splat(o_k.y),
            o_kz: Vec3A::splat(o_k.z),
            sx: Vec3A::splat(shear.x),
            sy: Vec3A::splat(shear.y),
            sz: Vec3A::splat(shear.z),
        })
    }
}

/// Per octant of the direction (bit a: negative along axis a), the rows of
/// `Node8::q` holding each axis's near and far planes: the minimum (row a)
/// is near for a positive direction, the maximum (row 3 + a) for a negative.
const NEAR_FAR_ROWS: [([u8; 3], [u8; 3]); 8] = {
    let mut t = [([0; 3], [0; 3]); 8];
    let mut octant = 0;
    while octant < 8 {
        let mut a = 0;
        while a < 3 {
            let neg = (octant >> a) & 1;
            t[octant].0[a] = (a + 3 * neg) as u8;
            t[octant].1[a] = (a + 3 * (1 - neg)) as u8;
            a += 1;
        }
        octant += 1;
    }
    t
};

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
fn intersect_tri(tri: &LeafTri, r: &PreparedRay, t_max: f32) -> Option<(f32, f32, f32)> {
    // The permutation is in the addresses loaded: no code per axis order.
    let dkx = tri.row(r.axes[0]) - r.o_kx;
    let dky = tri.row(r.axes[1]) - r.o_ky;
    let dkz = tri.row(r.axes[2]) - r.o_kz;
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
    // The shear's rounding error x′ = x − S_x·z is bounded by the sheared
    // coordinates before the 1/d_z scaling (|S_x| ≤ 1). pbrt-v4 uses the
    // scaled z here, which assumes |d| ≈ 1: a shadow ray whose direction is
    // a short difference of points (a scene 1e-7 across) was then rejected.
    let max_dz = dkz.abs().max_element();
    let delta_x = gamma(5) * (max_x + max_dz);
    let delta_y = gamma(5) * (max_y + max_dz);
    let delta_e = 2.0 * (gamma(2) * max_x * max_y + delta_y * max_x + delta_x * max_y);
    let delta_t =
        3.0 * (gamma(3) * max_e * max_z + delta_e * max_z + delta_z * max_e) * inv_det.abs();
    if t <= delta_t {
        return None;
    }
    Some((t, uvw.y * inv_det, uvw.z * inv_det))
}

/// Relative error bound used for the node slabs; covers the rounding of the
/// slab distances, of obvhs's node quantisation (its f32 `floor`/`ceil` of
/// rounded differences) and of its pre-split clipping (a few ulps of the
/// coordinates involved).
const NODE_SLACK: f32 = gamma(8);

/// Build settings of the final BVH over `triangles` triangles: obvhs's
/// `slow_build` (PLOC with a high search distance, pre-splitting of large
/// triangles, reinsertion of 20 % of the nodes, 128-bit Morton codes), and
/// for meshes of [`LARGE_MESH_TRIANGLES`] or more a cheaper build that
/// traverses as fast: the reinsertion's first batch capped at
/// [`REINSERTION_MAX_BATCH`] nodes, PLOC's medium search distance and 64-bit
/// Morton codes.
///
/// Measured on this project's 2-core machine (`benches/study.rs`, thread CPU
/// time): `very_slow_build` gave at most ~5% faster incoherent traversal on the
/// bunny and none on a 1.3M-triangle mesh, for 2.5–4× the build time
/// (1M triangles: ~2.5 s `slow` vs ~7–17 s `very_slow`); `medium_build` is ~2×
/// faster to build and within a few percent in traversal. `slow` is the
/// compromise for a build done once per render.
///
/// The large-mesh settings: obvhs's reinsertion pass (`find_reinsertion`)
/// was a third of the load's CPU time on the 1.05 M-triangle bench scene and
/// bought nothing there. On the 1.3 M-triangle bumpy sphere
/// (`examples/trace`, one thread, medians of 20 runs interleaved) a 2 % batch
/// traced incoherent closest rays at 0.763 Mrays/s against 0.731 for 20 %,
/// any-hit 1.000 against 0.955, camera 6.73 against 6.66; on the bench
/// scene the image is the same bit for bit and the BVH build fell from 1.63
/// to 1.01 s (medians of 6 interleaved loads, 2 threads) with the render no
/// slower. The medium search distance and 64-bit codes then took the build
/// from 0.90 to 0.75 and 0.89 s (with unordered CWBVH children, see
/// [`Accel::build_with_params`], 0.66 s; 6 interleaved loads), the image
/// again the same bit for bit, and traversal the same to the noise (bumpy
/// sphere, 25 runs: incoherent 0.638 both, any-hit 0.842 → 0.848). Smaller
/// meshes keep `slow_build` whole: its 20 % reinsertion gains 2–3 % in
/// incoherent traversal on the bunny, for milliseconds of build.
pub fn default_build_params(triangles: usize) -> BvhBuildParams {
    let slow = BvhBuildParams::slow_build();
    if triangles < LARGE_MESH_TRIANGLES {
        return slow;
    }
    // About two binary nodes per triangle; at LARGE_MESH_TRIANGLES this is
    // slow_build's 20 % (the assertion below), past it less.
    BvhBuildParams {
        reinsertion_batch_ratio: REINSERTION_MAX_BATCH / (2.0 * triangles as f32),
        ploc_search_distance: PlocSearchDistance::Medium,
        sort_precision: SortPrecision::U64,
        ..slow
    }
}

/// Meshes of at least this many triangles get [`default_build_params`]'
/// large-mesh settings: where `slow_build`'s 20 % reinsertion batch
/// (about 0.2 × 2 nodes per triangle) would pass [`REINSERTION_MAX_BATCH`].
pub const LARGE_MESH_TRIANGLES: usize = 125_000;

/// Nodes reinserted in the first (largest) batch of obvhs's reinsertion
/// optimiser at most, on large meshes (see [`default_build_params`]); its
/// later batches take 1/3, 1/5, … 1/31 of the first.
pub const REINSERTION_MAX_BATCH: f32 = 50_000.0;

const _: () = assert!(REINSERTION_MAX_BATCH as usize == LARGE_MESH_TRIANGLES * 2 / 5);

/// A wide BVH over a [`TriangleMesh`] (built by obvhs, traversed with our
/// 8-wide SoA layout of [`crate::wide`]), with the leaf triangles copied in
/// BVH order.
///
/// Triangles with non-finite vertices, out-of-range indices or a zero cross
/// product (zero area) are left out: they can never be hit.
#[derive(Clone, Debug, Default)]
pub struct Accel {
    nodes: Vec<Node8>,
    /// Leaf triangle data, indexed by BVH primitive slot: each node's leaves
    /// in turn, in node order (see [`Node8`]).
    tris: Vec<LeafTri>,
    /// `2·extent + 2·max|coordinate|` of the scene bounds, per axis (for the
    /// node-test error bound).
    scene_slack: Vec3A,
    /// Per mesh triangle, one bit: consult the hit filter for it (see
    /// [`Accel::set_filter_mask`]). Empty when no triangle needs a filter.
    filter_bits: Vec<u64>,
    /// Prefetch children (see [`Accel::prefetch`]): only when the nodes and
    /// leaf triangles exceed [`PREFETCH_MIN_BYTES`]. Read on x86-64 only
    /// (stable Rust has no prefetch intrinsic elsewhere).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    prefetch: bool,
    /// The tree is at most [`MAX_DEPTH_WITHOUT_SPILL`] levels deep: the
    /// traversal runs with a [`Stack`] that cannot spill.
    spill_free: bool,
    isa: Isa,
    build_time: Duration,
}

/// Smallest structure (nodes + leaf triangles) whose traversal prefetches.
/// A structure this small stays in the L2 cache (1 MiB per core here), where
/// the prefetch instructions only cost: a 5 k-triangle mesh (0.3 MB) traced
/// ~10 % faster without them (incoherent closest hit, 30 interleaved runs),
/// a 20 k one (1.2 MB) the same with or without, an 80 k one (4.8 MB)
/// ~13 % slower without.
const PREFETCH_MIN_BYTES: usize = 1 << 20;

/// Capacity of the on-stack traversal stack. obvhs's CWBVH is at most 32
/// levels deep (checked by its validation), so at most 7·32 + 1 entries are
/// live; deeper trees spill to a `Vec` instead of failing.
const STACK: usize = 256;

/// Deepest tree (levels of nodes, the root's is 1) whose traversal never
/// needs more than [`STACK`] entries: at a node of level d at most 7 entries
/// wait per level above it, 7·(d − 1), and the node adds up to 8 before it
/// takes one (the sorted push writes all 8 lanes), so 7·(D − 1) + 8 ≤ STACK.
const MAX_DEPTH_WITHOUT_SPILL: usize = (STACK - WIDTH) / (WIDTH - 1) + 1;

/// LIFO of traversal entries (`u64`: see [`Accel::nearest_child`]) on the call
/// stack. With `SPILL` it spills to the heap past [`STACK`]; without, the
/// tree is known to be shallow enough ([`MAX_DEPTH_WITHOUT_SPILL`]) and
/// overflowing it is a bug (a panic, never memory unsafety).
///
/// Without the spill the traversal loop calls nothing that returns: the
/// call that grows the spill clobbered every vector register, so the
/// compiler kept the ray's constants in memory and reloaded them at every
/// node. Without it (and with POPCNT for the count of entered children),
/// the 5 k-triangle trace (`examples/trace.rs`, callgrind) spends 2.9 % fewer
/// instructions in closest-hit traversal and 9.6 % fewer in any-hit.
struct Stack<const SPILL: bool> {
    buf: [MaybeUninit<u64>; STACK],
    len: usize,
    spill: Vec<u64>,
}

/// A spill-free [`Stack`] overflowed: the depth bound was wrong.
#[cold]
#[inline(never)]
fn stack_bound_broken() -> ! {
    panic!(
        "BVH traversal stack overflow in a tree checked to be at most {MAX_DEPTH_WITHOUT_SPILL} levels deep"
    )
}

#[cold]
#[inline(never)]
fn spill_push(spill: &mut Vec<u64>, e: u64) {
    spill.push(e);
}

impl<const SPILL: bool> Stack<SPILL> {
    #[inline(always)]
    fn new() -> Self {
        Self {
            buf: [const { MaybeUninit::uninit() }; STACK],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline(always)]
    fn push(&mut self, e: u64) {
        if self.len < STACK {
            self.buf[self.len] = MaybeUninit::new(e);
            self.len += 1;
        } else if SPILL {
            spill_push(&mut self.spill, e);
        } else {
            stack_bound_broken();
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<u64> {
        if SPILL && !self.spill.is_empty() {
            return self.spill.pop();
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: entries below `len` were written by `push`.
        Some(unsafe { self.buf[self.len].assume_init() })
    }

    /// Pushes the sorted entries of a node's `k` ≥ 2 hit children
    /// ([`wide::sorted_entries_avx2`], farthest first) but the nearest, and
    /// returns the nearest's child reference.
    ///
    /// # Safety
    /// AVX2 must be available and the caller compiled with it.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn push_sorted_avx2(
        &mut self,
        entries: (std::arch::x86_64::__m256i, std::arch::x86_64::__m256i),
        k: usize,
    ) -> u32 {
        use std::arch::x86_64::_mm256_storeu_si256;
        debug_assert!((2..=WIDTH).contains(&k));
        if self.len + WIDTH <= STACK {
            // All eight written, `k − 1` kept: no loop over the children.
            // SAFETY: `len + 8 ≤ STACK` entries fit; unaligned stores of
            // 32 bytes each into the buffer.
            unsafe {
                let p = self.buf.as_mut_ptr().add(self.len) as *mut std::arch::x86_64::__m256i;
                _mm256_storeu_si256(p, entries.0);
                _mm256_storeu_si256(p.add(1), entries.1);
            }
            self.len += k - 1;
            // SAFETY: written just above.
            unsafe { self.buf[self.len].assume_init() as u32 }
        } else {
            let mut all = [0u64; WIDTH];
            // SAFETY: `all` holds eight `u64`.
            unsafe {
                let p = all.as_mut_ptr() as *mut std::arch::x86_64::__m256i;
                _mm256_storeu_si256(p, entries.0);
                _mm256_storeu_si256(p.add(1), entries.1);
            }
            for &e in &all[..k - 1] {
                self.push(e);
            }
            all[k - 1] as u32
        }
    }

    /// Pops entries until one whose entry distance (the key's upper half,
    /// see [`Accel::nearest_child`]) is at most `t`: its child reference.
    #[inline(always)]
    fn pop_nearer(&mut self, t: f32) -> Option<u32> {
        loop {
            let e = self.pop()?;
            if (e >> 32) as u32 <= t.to_bits() {
                return Some(e as u32);
            }
        }
    }
}

const ISA_PORTABLE: u8 = 0;
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const ISA_AVX2: u8 = 1;

impl Accel {
    /// Builds the BVH over all valid triangles of `mesh` with
    /// [`default_build_params`] for its size.
    pub fn build(mesh: &TriangleMesh) -> Accel {
        Self::build_with_params(mesh, default_build_params(mesh.len()))
    }

    /// Builds with explicit obvhs build settings.
    ///
    /// The steps of obvhs's `build_cwbvh_from_tris` (pre-split, PLOC,
    /// reinsertion; then the collapse to 8-wide nodes, [`crate::collapse`]'s
    /// parallel version of obvhs's), rearranged so that the transient
    /// copies do not all live at once (peak on a 1.05 M-triangle mesh, VmHWM
    /// over the resident set before loading: 330 B/tri with the plain obvhs
    /// calls). PLOC's leaves are written straight from the mesh: no per-triangle
    /// box array (32 B/tri) alive through PLOC and none of the per-thread
    /// `(index, &node, &id)` chunks (24 B/tri) obvhs's own leaf setup collects,
    /// which stayed resident in malloc's thread arenas until the end of the
    /// build. The pre-split sees only its candidates (`pre_split`). The
    /// binary tree goes before the leaf data is copied, and the leaf data is
    /// read from the mesh.
    ///
    /// obvhs's binary nodes are its 32-byte `small_bvh2_node` layout (the
    /// workspace enables the feature): the box's two `Vec3A`s with the count
    /// and the index in their spare lanes, where the default node adds 16
    /// bytes after the box. The trees are the same bit for bit (final node and
    /// leaf arrays hashed on every scene here and on the 1.05 M-triangle
    /// mesh); the peak fell from 266 to 231 B/tri.
    ///
    /// Then the collapse: obvhs's kept a table of 7 × 8 B per binary node
    /// (112 B/tri) beside the binary tree, and that was the peak; lumis's
    /// keeps 8 B per binary node, and the peak fell from 230 to 186 B/tri
    /// (`cargo xtask bench`, session 26). The other high point is obvhs's:
    /// at the end of PLOC its binary tree (64 B/tri of nodes, 4 of indices),
    /// the builder's two node buffers (32 B/tri each) and Morton codes
    /// (32 B/tri, of which only 1 B/tri serves after the sort).
    pub fn build_with_params(mesh: &TriangleMesh, params: BvhBuildParams) -> Accel {
        let start = Instant::now();
        let isa = Isa::detect();
        let mut ids = Vec::with_capacity(mesh.len());
        let (mut lo, mut hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut largest, mut area_sum) = (0.0f32, 0.0f32);
        for prim in 0..mesh.len() as u32 {
            let Some(b) = valid_bounds(mesh, prim) else {
                continue;
            };
            ids.push(prim);
            lo = lo.min(b.min);
            hi = hi.max(b.max);
            let h = b.half_area();
            largest = largest.max(h);
            area_sum += h;
        }
        if ids.is_empty() {
            return Accel {
                isa,
                build_time: start.elapsed(),
                ..Default::default()
            };
        }
        let prims = Prims::new(ids, mesh.len());
        let splits = if params.pre_split {
            pre_split(mesh, &prims, area_sum / prims.len() as f32, largest)
        } else {
            Splits::default()
        };
        let added = splits.boxes.len() - splits.pos.len();
        let slots = prims.len() + added;
        // What obvhs's `PlocBuilder::build` does before its merging: one leaf
        // node per box, the primitive index of slot `i` being `i` (a position
        // in `prims`; split boxes name their triangle's position), and the
        // union of all boxes for the Morton codes.
        let mut indices = Vec::with_capacity(slots);
        let mut ploc = PlocBuilder::with_capacity(slots);
        ploc.current_nodes.clear();
        let mut total = Aabb::empty();
        let mut leaf_node = |b: Aabb, index: u32| {
            total.extend(b.min);
            total.extend(b.max);
            indices.push(index);
            Bvh2Node::new(b, 1, index)
        };
        let mut split_boxes = splits.pos.iter().zip(&splits.boxes).peekable();
        for i in 0..prims.len() {
            let b = match split_boxes.next_if(|(pos, _)| **pos as usize == i) {
                Some((_, b)) => *b,
                None => bounds(mesh.vertices(prims.get(i))),
            };
            ploc.current_nodes.push(leaf_node(b, i as u32));
        }
        for (b, &owner) in splits.boxes[splits.pos.len()..]
            .iter()
            .zip(&splits.owner[splits.pos.len()..])
        {
            ploc.current_nodes
                .push(leaf_node(*b, splits.pos[owner as usize]));
        }
        drop(splits);
        let mut bvh2 = Bvh2::zeroed(slots);
        bvh2.reset_for_reuse(slots, Some(indices));
        run_ploc(&mut ploc, &mut bvh2, total, &params);
        drop(ploc);
        bvh2.uses_spatial_splits = params.pre_split;
        ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
        // The collapse reads only the nodes and the primitive indices: the
        // parent links the reinsertion added (8 B/tri) go before it, and so
        // does the memory the reinsertion freed, which malloc kept resident
        // (~30 B/tri, measured on the 1.05 M-triangle mesh).
        bvh2.parents = Vec::new();
        crate::huge::release_free_memory();
        let (nodes, order) = crate::collapse::collapse(&bvh2, params.max_prims_per_leaf);
        drop(bvh2);
        // In parallel: a gather from the whole mesh, and 64 B/tri of fresh
        // pages to fault in.
        let mut leaf = crate::huge::vec_with_capacity(order.len());
        leaf.par_extend(order.par_iter().map(|&index| {
            let prim = prims.get(index as usize);
            LeafTri::new(mesh.vertices(prim), prim, mesh.triangles[prim as usize])
        }));
        drop(order);
        crate::huge::release_free_memory();
        let scene_slack = 2.0 * (hi - lo) + 2.0 * lo.abs().max(hi.abs());
        let bytes = nodes.len() * std::mem::size_of::<Node8>()
            + leaf.len() * std::mem::size_of::<LeafTri>();
        let spill_free = wide::depth(&nodes) <= MAX_DEPTH_WITHOUT_SPILL;
        Accel {
            nodes,
            scene_slack,
            prefetch: bytes > PREFETCH_MIN_BYTES,
            spill_free,
            tris: leaf,
            filter_bits: Vec::new(),
            isa,
            build_time: start.elapsed(),
        }
    }

    /// The instruction set the traversal uses (detected at build).
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Forces an instruction set, for tests and measurements; a set the CPU
    /// lacks falls back to the best one it has.
    pub fn set_isa(&mut self, isa: Isa) {
        let best = Isa::detect();
        self.isa = match (isa, best) {
            (Isa::Portable, _) => Isa::Portable,
            (_, Isa::Portable) => Isa::Portable,
            (Isa::Avx2, _) => Isa::Avx2,
            (Isa::Avx512, b) => b,
        };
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
        self.tris.len()
    }

    /// Number of 8-wide BVH nodes.
    pub fn num_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Heap memory held by the structure, in bytes.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node8>()
            + self.tris.capacity() * std::mem::size_of::<LeafTri>()
            + self.filter_bits.capacity() * 8
    }

    /// Wall time of [`Accel::build`] (including the leaf data copy).
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// True when no triangle can be hit.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The closest hit with `0 < t < ray.t_max`, or `None`. Invalid rays (NaN,
    /// infinite, zero direction) return `None`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.closest_dispatch::<false>(ray, &|_| true)
            .map(|(h, _)| h)
    }

    /// True when anything is hit with `0 < t < ray.t_max`; stops at the first
    /// such hit. Invalid rays return `false`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.any_dispatch::<false>(ray, &|_| true)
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
        self.intersect_filtered_with_vertices(ray, filter)
            .map(|(h, _)| h)
    }

    /// [`Accel::intersect_filtered`], with the hit triangle's vertex indices
    /// in the mesh (`mesh.triangles[hit.prim]`), read from the leaf data the
    /// traversal has just tested: the mesh's index array would be one more
    /// cache miss per hit on a large mesh, in front of the normals'.
    #[inline]
    pub fn intersect_filtered_with_vertices(
        &self,
        ray: &Ray,
        filter: &impl Fn(Hit) -> bool,
    ) -> Option<(Hit, [u32; 3])> {
        if self.filter_bits.is_empty() {
            return self.closest_dispatch::<false>(ray, &|_| true);
        }
        self.closest_dispatch::<true>(ray, filter)
    }

    /// Like [`Accel::occluded`], with the filter of
    /// [`Accel::intersect_filtered`]: a marked triangle occludes only when
    /// `filter(hit)` is true. Stops at the first accepted hit.
    #[inline]
    pub fn occluded_filtered(&self, ray: &Ray, filter: &impl Fn(Hit) -> bool) -> bool {
        if self.filter_bits.is_empty() {
            return self.occluded(ray);
        }
        self.any_dispatch::<true>(ray, filter)
    }

    #[inline(always)]
    fn closest_dispatch<const FILTER: bool>(
        &self,
        ray: &Ray,
        filter: &impl Fn(Hit) -> bool,
    ) -> Option<(Hit, [u32; 3])> {
        if self.nodes.is_empty() {
            return None;
        }
        let r = PreparedRay::new(ray, self.scene_slack)?;
        if self.spill_free {
            self.closest_in::<FILTER, false>(&r, filter)
        } else {
            self.closest_in::<FILTER, true>(&r, filter)
        }
    }

    /// Closest hit in the instruction set of `self.isa`.
    #[inline(always)]
    fn closest_in<const FILTER: bool, const SPILL: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> Option<(Hit, [u32; 3])> {
        #[cfg(target_arch = "x86_64")]
        {
            match self.isa {
                // SAFETY: `isa` is only Avx2/Avx512 when the CPU has those
                // features (`Isa::detect`, `set_isa`).
                Isa::Avx512 => return unsafe { self.closest_avx512::<FILTER, SPILL>(r, filter) },
                Isa::Avx2 => return unsafe { self.closest_avx2::<FILTER, SPILL>(r, filter) },
                Isa::Portable => {}
            }
        }
        self.closest::<FILTER, ISA_PORTABLE, SPILL>(r, filter)
    }

    #[inline(always)]
    fn any_dispatch<const FILTER: bool>(&self, ray: &Ray, filter: &impl Fn(Hit) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let Some(r) = PreparedRay::new(ray, self.scene_slack) else {
            return false;
        };
        if self.spill_free {
            self.any_in::<FILTER, false>(&r, filter)
        } else {
            self.any_in::<FILTER, true>(&r, filter)
        }
    }

    /// Any hit in the instruction set of `self.isa`.
    #[inline(always)]
    fn any_in<const FILTER: bool, const SPILL: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            match self.isa {
                // SAFETY: as in `closest_in`.
                Isa::Avx512 => return unsafe { self.any_avx512::<FILTER, SPILL>(r, filter) },
                Isa::Avx2 => return unsafe { self.any_avx2::<FILTER, SPILL>(r, filter) },
                Isa::Portable => {}
            }
        }
        self.any::<FILTER, ISA_PORTABLE, SPILL>(r, filter)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn closest_avx2<const FILTER: bool, const SPILL: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> Option<(Hit, [u32; 3])> {
        self.closest::<FILTER, ISA_AVX2, SPILL>(r, filter)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt,avx512f,avx512vl")]
    unsafe fn closest_avx512<const FILTER: bool, const SPILL: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> Option<(Hit, [u32; 3])> {
        self.closest::<FILTER, ISA_AVX2, SPILL>(r, filter)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn any_avx2<const FILTER: bool, const SPILL: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> bool {
        self.any::<FILTER, ISA_AVX2, SPILL>(r, filter)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt,avx512f,avx512vl")]
    unsafe fn any_avx512<const FILTER: bool, const SPILL: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> bool {
        self.any::<FILTER, ISA_AVX2, SPILL>(r, filter)
    }

    /// The 8-lane node test in the instruction set `ISA`.
    #[inline(always)]
    fn node_test<const ISA: u8>(node: &Node8, r: &NodeRay, t_max: f32) -> (u32, [f32; 8]) {
        #[cfg(target_arch = "x86_64")]
        if ISA == ISA_AVX2 {
            // SAFETY: ISA_AVX2 code is only instantiated inside functions
            // with `target_feature(enable = "avx2,fma")`, which are only
            // called when the CPU has them.
            return unsafe { wide::test_avx2(node, r, t_max) };
        }
        wide::test_portable(node, r, t_max)
    }

    /// Tests the children of `n` and pushes those the ray enters onto
    /// `stack`, farthest first, but the nearest, whose reference it returns
    /// (`None`: the ray enters none).
    ///
    /// A stack entry is one `u64`: the entry distance's bits above the child
    /// reference. Entry distances are never negative (nor −0), so their bits
    /// order them as unsigned integers, and sorting the children is sorting
    /// integers. AVX2 sorts all of them at once, without a branch
    /// ([`wide::sorted_entries_avx2`]), the portable code by insertion.
    /// Measured against the insertion sort in AVX2 (`examples/trace.rs`,
    /// incoherent closest hit on 5 k triangles): per ray 1370 → 1150
    /// instructions and 19.6 → 11.7 mispredicted branches (callgrind's
    /// branch model), thread time ×1.10–1.32 in three interleaved runs; on
    /// 1.3 M triangles, where misses dominate, ×1.00–1.06. A single entered
    /// child skips the sort: sorting it too cost ×0.94 (the sort's latency
    /// then sits between a node and the next). The sort was tried for
    /// any-hit rays too (which need no order) and cost ×0.85 there.
    #[inline(always)]
    fn nearest_child<const ISA: u8, const SPILL: bool>(
        &self,
        n: &Node8,
        r: &NodeRay,
        t_best: f32,
        stack: &mut Stack<SPILL>,
    ) -> Option<u32> {
        #[cfg(target_arch = "x86_64")]
        if ISA == ISA_AVX2 {
            // SAFETY: as in `node_test`.
            let (mask, tmin) = unsafe { wide::test_avx2_vec(n, r, t_best) };
            if mask == 0 {
                return None;
            }
            let mut m = mask;
            while self.prefetch && m != 0 {
                self.prefetch(n, m.trailing_zeros() as usize);
                m &= m - 1;
            }
            let k = mask.count_ones() as usize;
            if k == 1 {
                return Some(n.child(mask.trailing_zeros() as usize));
            }
            // SAFETY: as in `node_test`.
            return Some(unsafe {
                stack.push_sorted_avx2(wide::sorted_entries_avx2(n, mask, tmin), k)
            });
        }
        let (mut mask, tmin) = Self::node_test::<ISA>(n, r, t_best);
        // The hit children's keys, farthest first (equal distances in the
        // order of their references). `% WIDTH` never wraps (at most eight
        // children): it only lets the bounds checks go.
        let mut keys = [0u64; WIDTH];
        let mut k = 0usize;
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            self.prefetch(n, i);
            debug_assert!(tmin[i].to_bits() >> 31 == 0, "negative entry distance");
            let key = (tmin[i].to_bits() as u64) << 32 | n.child(i) as u64;
            let mut j = k;
            while j > 0 && keys[(j - 1) % WIDTH] < key {
                keys[j % WIDTH] = keys[(j - 1) % WIDTH];
                j -= 1;
            }
            keys[j % WIDTH] = key;
            k += 1;
        }
        if k == 0 {
            return None;
        }
        for &key in &keys[..(k - 1) % WIDTH] {
            stack.push(key);
        }
        Some(keys[(k - 1) % WIDTH] as u32)
    }

    /// Closest hit: children are visited front to back (sorted by their
    /// entry distance along the ray, so the order follows the ray's direction
    /// and origin; see [`Accel::nearest_child`]), and a popped child whose
    /// entry distance is beyond the closest hit so far is skipped. The
    /// nearest child is visited at once, not pushed.
    #[inline(always)]
    fn closest<const FILTER: bool, const ISA: u8, const SPILL: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> Option<(Hit, [u32; 3])> {
        let nodes = &self.nodes[..];
        let mut stack = Stack::<SPILL>::new();
        let mut t_best = r.t_max;
        let mut best: Option<(usize, f32, f32)> = None;
        let mut node = 0usize;
        'traverse: loop {
            let nearest =
                self.nearest_child::<ISA, SPILL>(&nodes[node], &r.node, t_best, &mut stack);
            let mut next = match nearest.or_else(|| stack.pop_nearer(t_best)) {
                Some(child) => child,
                None => break 'traverse,
            };
            loop {
                let (first, count) = match wide::decode(next) {
                    Ok(child) => {
                        node = child;
                        continue 'traverse;
                    }
                    Err(leaf) => leaf,
                };
                for slot in first..first + count {
                    if let Some((t, b1, b2)) = intersect_tri(&self.tris[slot], r, t_best)
                        && t < t_best
                        && (!FILTER || self.accept_slot(slot, t, b1, b2, filter))
                    {
                        t_best = t;
                        best = Some((slot, b1, b2));
                    }
                }
                next = match stack.pop_nearer(t_best) {
                    Some(child) => child,
                    None => break 'traverse,
                };
            }
        }
        best.map(|(slot, b1, b2)| {
            let tri = &self.tris[slot];
            (
                Hit::from_lanes(Vec4::new(t_best, f32::from_bits(tri.prim()), b1, b2)),
                [tri.verts[0], tri.verts[1], tri.verts[2]],
            )
        })
    }

    /// Any hit: no ordering, stops at the first accepted hit.
    #[inline(always)]
    fn any<const FILTER: bool, const ISA: u8, const SPILL: bool>(
        &self,
        r: &PreparedRay,
        filter: &impl Fn(Hit) -> bool,
    ) -> bool {
        let nodes = &self.nodes[..];
        let mut stack = Stack::<SPILL>::new();
        let mut node = 0usize;
        'traverse: loop {
            let n = &nodes[node];
            let (mut mask, _) = Self::node_test::<ISA>(n, &r.node, r.t_max);
            while mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                self.prefetch(n, i);
                stack.push(n.child(i) as u64);
            }
            loop {
                let Some(e) = stack.pop() else {
                    break 'traverse;
                };
                let (first, count) = match wide::decode(e as u32) {
                    Ok(child) => {
                        node = child;
                        continue 'traverse;
                    }
                    Err(leaf) => leaf,
                };
                for slot in first..first + count {
                    if let Some((t, b1, b2)) = intersect_tri(&self.tris[slot], r, r.t_max)
                        && t < r.t_max
                        && (!FILTER || self.accept_slot(slot, t, b1, b2, filter))
                    {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Asks for the data of child `i` of `n` to be brought into the cache,
    /// when it is an inner node: its two cache lines and the triangles of its
    /// own leaves (see [`Node8`]). Children are tested as soon as their
    /// parent is, and fetching all of them at once overlaps their misses. A
    /// leaf child needs nothing: its triangles were asked for with its
    /// parent node (the root's leaves excepted). Nothing either for a
    /// structure that fits in the L2 cache ([`PREFETCH_MIN_BYTES`]).
    #[inline(always)]
    fn prefetch(&self, n: &Node8, i: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            if !self.prefetch || n.inner >> i & 1 == 0 {
                return;
            }
            #[inline(always)]
            fn lines(ptr: *const i8, bytes: usize) {
                let end = ptr.wrapping_add(bytes);
                let mut p = ptr.wrapping_sub(ptr as usize & 63);
                while p < end {
                    // SAFETY: a prefetch never faults, whatever the address.
                    #[allow(unused_unsafe)]
                    unsafe {
                        _mm_prefetch::<_MM_HINT_T0>(p)
                    };
                    p = p.wrapping_add(64);
                }
            }
            let node = self.nodes.as_ptr().wrapping_add(n.child(i) as usize) as *const i8;
            lines(node, std::mem::size_of::<Node8>());
            let (first, count) = n.child_tris(i);
            lines(
                self.tris.as_ptr().wrapping_add(first) as *const i8,
                count * std::mem::size_of::<LeafTri>(),
            );
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (n, i);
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
        let prim = self.tris[slot].prim();
        !self.needs_filter(prim) || filter(Hit { t, prim, b1, b2 })
    }
}

#[cfg(test)]
mod tests {
    use super::{Accel, MAX_DEPTH_WITHOUT_SPILL, STACK, Stack, WIDTH};
    use crate::Ray;
    use crate::test_util::bumpy_sphere;
    use glam::Vec3;

    /// Small meshes get `slow_build` unchanged; large ones reinsert about
    /// `REINSERTION_MAX_BATCH` nodes (never none) with the cheaper PLOC.
    #[test]
    fn default_build_params_lighten_the_build_of_large_meshes_only() {
        use super::{LARGE_MESH_TRIANGLES, REINSERTION_MAX_BATCH, default_build_params};
        use obvhs::ploc::{PlocSearchDistance, SortPrecision};
        let slow = obvhs::BvhBuildParams::slow_build();
        // obvhs's settings have no PartialEq: compare their Debug forms.
        let same = |a: &obvhs::BvhBuildParams| format!("{a:?}") == format!("{slow:?}");
        for tris in [0, 1, 50, 100_000, LARGE_MESH_TRIANGLES - 1] {
            assert!(same(&default_build_params(tris)), "{tris}");
        }
        for tris in [LARGE_MESH_TRIANGLES, 1_046_554, 50_000_000] {
            let p = default_build_params(tris);
            let batch = p.reinsertion_batch_ratio * 2.0 * tris as f32;
            assert!(p.reinsertion_batch_ratio > 0.0, "{tris}");
            assert!(p.reinsertion_batch_ratio <= slow.reinsertion_batch_ratio);
            assert!(
                (batch / REINSERTION_MAX_BATCH - 1.0).abs() < 1e-3,
                "{tris}: {batch}"
            );
            assert!(matches!(p.ploc_search_distance, PlocSearchDistance::Medium));
            assert!(matches!(p.sort_precision, SortPrecision::U64));
            assert!(p.pre_split && p.max_prims_per_leaf == slow.max_prims_per_leaf);
        }
    }

    /// Past its capacity the spill-free stack panics (a broken depth
    /// bound is a bug, never a wrong hit or memory unsafety).
    #[test]
    #[should_panic(expected = "stack overflow")]
    fn spill_free_stack_panics_past_its_capacity() {
        let mut stack = Stack::<false>::new();
        for i in 0..=STACK as u64 {
            stack.push(i);
        }
    }

    /// The bound is the deepest tree whose traversal fits: one level more
    /// would not.
    #[test]
    fn spill_free_depth_bound_is_tight() {
        let need = |d: usize| (WIDTH - 1) * (d - 1) + WIDTH;
        assert!(need(MAX_DEPTH_WITHOUT_SPILL) <= STACK);
        assert!(need(MAX_DEPTH_WITHOUT_SPILL + 1) > STACK);
    }

    /// The spill-free traversal (what every tree obvhs builds gets) and the
    /// spilling one give the same hits, bit for bit, closest and any.
    #[test]
    fn spill_free_traversal_matches_the_spilling_one() {
        let mesh = bumpy_sphere(4, 0.08);
        let mut accel = Accel::build(&mesh);
        assert!(accel.spill_free, "a 5 k-triangle sphere is shallow");
        let depth = super::wide::depth(&accel.nodes);
        assert!(
            (3..=MAX_DEPTH_WITHOUT_SPILL).contains(&depth),
            "depth {depth}"
        );
        let mut rng = lumis_sampling::rng::Pcg32::new(9, 0);
        let rays: Vec<Ray> = (0..4000)
            .map(|_| {
                let o = 2.5 * (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5);
                let d = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
                Ray::new(o, d.normalize_or(Vec3::Z))
            })
            .collect();
        let trace = |a: &Accel| -> Vec<(Option<(u32, u32)>, bool)> {
            rays.iter()
                .map(|r| {
                    (
                        a.intersect(r).map(|h| (h.prim, h.t.to_bits())),
                        a.occluded(r),
                    )
                })
                .collect()
        };
        let free = trace(&accel);
        accel.spill_free = false;
        let spilling = trace(&accel);
        assert_eq!(free, spilling);
        assert!(free.iter().filter(|h| h.0.is_some()).count() > 1000);
    }

    /// Past its on-stack capacity the traversal stack spills to the heap and
    /// still pops last in, first out; `pop_nearer` skips entries whose
    /// distance (upper half) is beyond its bound.
    #[test]
    fn stack_spills_and_pops_in_order() {
        let mut stack = Stack::<true>::new();
        let n = STACK as u64 + 40;
        for i in 0..n {
            stack.push(((i as f32).to_bits() as u64) << 32 | i);
        }
        for i in (0..n).rev() {
            assert_eq!(stack.pop(), Some(((i as f32).to_bits() as u64) << 32 | i));
        }
        assert_eq!(stack.pop(), None);
        for i in 0..n {
            stack.push(((i as f32).to_bits() as u64) << 32 | i);
        }
        // Entries 0..=10 are at distance ≤ 10: the nearest on top is 10.
        assert_eq!(stack.pop_nearer(10.0), Some(10));
        assert_eq!(stack.pop_nearer(0.5), Some(0));
        assert_eq!(stack.pop_nearer(0.5), None);
    }
}
