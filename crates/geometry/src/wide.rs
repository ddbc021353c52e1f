//! The traversal layout: an 8-wide BVH with structure-of-arrays child boxes
//! in plain `f32`, converted from the CWBVH obvhs builds (obvhs stays the
//! builder; the layout and the traversal are ours).
//!
//! One [`Node8`] holds the boxes of its (up to) eight children as six arrays
//! of eight floats (`min x, min y, min z, max x, max y, max z`), so a single
//! ray is tested against all eight boxes with one 8-lane slab test: one AVX2
//! instruction per step on x86-64 CPUs that have it ([`Isa::Avx2`],
//! [`Isa::Avx512`], chosen at run time with `is_x86_feature_detected!`), eight
//! plain lanes elsewhere ([`Isa::Portable`]: SSE2 on x86-64 through the
//! compiler's vectoriser, scalar or NEON on aarch64). Empty child slots hold
//! the inverted box `[+∞, −∞]`, which no ray enters.
//!
//! The slab test is conservative: every slab distance is widened by a bound on
//! its rounding error (Ize 2013, "Robust BVH Ray Traversal"; the bound is the
//! one of [`crate::accel`]'s per-ray constants), so a ray grazing a box that
//! holds the triangle it hits is never culled.

use crate::spawn::{next_float_down, next_float_up};
use obvhs::cwbvh::CwBvh;

/// Lanes of a node.
pub(crate) const WIDTH: usize = 8;

/// An 8-wide BVH node: SoA child boxes and child references.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Node8 {
    /// `bounds[k][i]`: for `k` = 0, 1, 2 the minimum x, y, z of child `i`,
    /// for `k` = 3, 4, 5 its maximum x, y, z.
    pub bounds: [[f32; WIDTH]; 6],
    /// Inner child: its node index. Leaf child: its first primitive slot.
    pub child: [u32; WIDTH],
    /// 0 for an inner child (or an empty slot), else the number of primitive
    /// slots of the leaf (1..=3).
    pub count: [u8; WIDTH],
}

impl Default for Node8 {
    fn default() -> Self {
        Self {
            bounds: [
                [f32::INFINITY; WIDTH],
                [f32::INFINITY; WIDTH],
                [f32::INFINITY; WIDTH],
                [f32::NEG_INFINITY; WIDTH],
                [f32::NEG_INFINITY; WIDTH],
                [f32::NEG_INFINITY; WIDTH],
            ],
            child: [0; WIDTH],
            count: [0; WIDTH],
        }
    }
}

/// Rounds an f64 down / up to the nearest f32 (so a box converted from f64
/// only grows).
#[inline]
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x { next_float_down(f) } else { f }
}

#[inline]
fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { next_float_up(f) } else { f }
}

/// Converts a CWBVH into [`Node8`]s, node for node (same indices, node 0 is
/// the root). The quantised child planes `p + e·q` are evaluated exactly in
/// f64 and rounded outwards, so every box contains the quantised one.
pub(crate) fn from_cwbvh(bvh: &CwBvh) -> Vec<Node8> {
    let mut out = Vec::with_capacity(bvh.nodes.len());
    for n in &bvh.nodes {
        let mut w = Node8::default();
        let e = n.compute_extent();
        let p = [n.p.x as f64, n.p.y as f64, n.p.z as f64];
        let e = [e.x as f64, e.y as f64, e.z as f64];
        for i in 0..WIDTH {
            if n.is_child_empty(i) {
                continue;
            }
            let qlo = [n.child_min_x[i], n.child_min_y[i], n.child_min_z[i]];
            let qhi = [n.child_max_x[i], n.child_max_y[i], n.child_max_z[i]];
            for a in 0..3 {
                w.bounds[a][i] = f32_down(p[a] + e[a] * qlo[a] as f64);
                w.bounds[a + 3][i] = f32_up(p[a] + e[a] * qhi[a] as f64);
            }
            if n.is_leaf(i) {
                let (start, count) = n.child_primitives(i);
                w.child[i] = start;
                w.count[i] = count as u8;
            } else {
                w.child[i] = n.child_node_index(i);
            }
        }
        out.push(w);
    }
    out
}

/// The instruction set of the node test, chosen once per [`crate::Accel`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Isa {
    /// Eight plain lanes (SSE2 through the vectoriser on x86-64; any CPU).
    #[default]
    Portable,
    /// AVX2 + FMA.
    Avx2,
    /// The AVX2 code compiled with AVX-512F/VL enabled (EVEX encodings,
    /// mask registers).
    Avx512,
}

impl Isa {
    /// The best set this CPU supports. The environment variable `LUMIS_ISA`
    /// (`portable`, `avx2`, `avx512`) can lower the choice, for measurements;
    /// it never raises it past what the CPU has.
    pub fn detect() -> Isa {
        let best = Self::best();
        match std::env::var("LUMIS_ISA").as_deref() {
            Ok("portable") | Ok("sse2") | Ok("scalar") => Isa::Portable,
            Ok("avx2") if best != Isa::Portable => Isa::Avx2,
            _ => best,
        }
    }

    #[cfg(target_arch = "x86_64")]
    fn best() -> Isa {
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512vl") {
                Isa::Avx512
            } else {
                Isa::Avx2
            }
        } else {
            Isa::Portable
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    fn best() -> Isa {
        Isa::Portable
    }

    /// Lower-case name (`portable`, `avx2`, `avx512`).
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}

/// Per-ray constants of the node test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NodeRay {
    /// Clamped reciprocal direction (finite, non-zero).
    pub inv_dir: [f32; 3],
    /// `o/d + S` and `o/d − S` per axis (see `PreparedRay`).
    pub slab_lo: [f32; 3],
    pub slab_hi: [f32; 3],
    /// Row of `Node8::bounds` holding the near / far plane of each axis.
    pub near: [usize; 3],
    pub far: [usize; 3],
}

/// Ray against the eight child boxes of `node`: bit `i` of the mask is set
/// when child `i`'s slab interval `[max(t_near, 0), min(t_far, t_max)]` is not
/// empty; `tmin[i]` is its (conservatively low) entry distance.
///
/// `t_near = b_near·(1/d) − (o/d + S)` and `t_far = b_far·(1/d) − (o/d − S)`,
/// evaluated as `a·b + c` in two roundings.
#[inline(always)]
pub(crate) fn test_portable(node: &Node8, r: &NodeRay, t_max: f32) -> (u32, [f32; WIDTH]) {
    let mut tmin = [0.0f32; WIDTH];
    let mut tmax = [t_max; WIDTH];
    for a in 0..3 {
        let near = &node.bounds[r.near[a]];
        let far = &node.bounds[r.far[a]];
        for i in 0..WIDTH {
            let tn = near[i] * r.inv_dir[a] - r.slab_lo[a];
            let tf = far[i] * r.inv_dir[a] - r.slab_hi[a];
            tmin[i] = if tn > tmin[i] { tn } else { tmin[i] };
            tmax[i] = if tf < tmax[i] { tf } else { tmax[i] };
        }
    }
    let mut mask = 0u32;
    for i in 0..WIDTH {
        mask |= ((tmin[i] <= tmax[i]) as u32) << i;
    }
    (mask, tmin)
}

/// [`test_portable`] in AVX2 + FMA (`t = b·(1/d) − c` in one rounding).
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(crate) unsafe fn test_avx2(node: &Node8, r: &NodeRay, t_max: f32) -> (u32, [f32; WIDTH]) {
    use std::arch::x86_64::*;
    let b = &node.bounds;
    let mut tmin = _mm256_setzero_ps();
    let mut tmax = _mm256_set1_ps(t_max);
    for a in 0..3 {
        // SAFETY: the rows are 8 contiguous f32 (unaligned loads).
        let (near, far) = unsafe {
            (
                _mm256_loadu_ps(b[r.near[a]].as_ptr()),
                _mm256_loadu_ps(b[r.far[a]].as_ptr()),
            )
        };
        let inv = _mm256_set1_ps(r.inv_dir[a]);
        let tn = _mm256_fmsub_ps(near, inv, _mm256_set1_ps(r.slab_lo[a]));
        let tf = _mm256_fmsub_ps(far, inv, _mm256_set1_ps(r.slab_hi[a]));
        tmin = _mm256_max_ps(tmin, tn);
        tmax = _mm256_min_ps(tmax, tf);
    }
    let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(tmin, tmax);
    let mask = _mm256_movemask_ps(hit) as u32;
    let mut out = [0.0f32; WIDTH];
    // SAFETY: `out` holds 8 f32.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), tmin) };
    (mask, out)
}
