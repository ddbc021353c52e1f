//! The traversal layout: an 8-wide BVH whose nodes keep their child boxes
//! quantised to 8 bits per plane as a CWBVH does (Ylitie et al. 2017),
//! structure-of-arrays, plus direct child references (obvhs builds the
//! binary tree; the collapse, [`crate::collapse`], the layout and the
//! traversal are ours).
//!
//! One `Node8` (96 bytes, two cache lines) holds the boxes of its (up to)
//! eight children as six arrays of eight bytes (`min x, min y, min z, max x,
//! max y, max z`); child `i`'s plane on axis `a` is `p[a] + 2^e[a] · q` with
//! the node's origin `p` and power-of-two scale `2^e`. A ray is tested against
//! all eight boxes with one 8-lane slab test, the ray transformed into the
//! node's frame (`t = q · (2^e/d) + (p − o)/d`, one fused multiply-add per
//! plane): AVX2 on x86-64 CPUs that have it ([`Isa::Avx2`], [`Isa::Avx512`],
//! chosen at run time with `is_x86_feature_detected!`), eight plain lanes
//! elsewhere ([`Isa::Portable`]: SSE2 on x86-64 through the compiler's
//! vectoriser, scalar or NEON on aarch64). Empty child slots are masked out.
//!
//! An earlier layout kept the same (quantised) boxes decoded to `f32`: 256
//! bytes a node, four cache lines. Incoherent rays on a 1 M-triangle mesh miss
//! the caches at nearly every node, so the bytes per node set their speed;
//! decoding eight bytes per plane in registers costs far less than the
//! misses it saves.
//!
//! The slab test is conservative: every slab distance is widened by a bound on
//! its rounding error (Ize 2013, "Robust BVH Ray Traversal"; the bound is the
//! one of [`crate::accel`]'s per-ray constants, which also covers the rounding
//! of `(p − o)/d` and of the multiply-add), so a ray grazing a box that holds
//! the triangle it hits is never culled.

#[cfg(test)]
use obvhs::cwbvh::CwBvh;

/// Lanes of a node.
pub(crate) const WIDTH: usize = 8;

/// Child reference flag: the child is a leaf.
pub(crate) const LEAF: u32 = 1 << 31;
/// Leaf references: number of primitive slots (1..=3) in bits 29..30, first
/// slot in bits 0..28.
pub(crate) const LEAF_COUNT_SHIFT: u32 = 29;
/// Largest first slot a leaf reference can hold.
pub(crate) const MAX_SLOT: u32 = (1 << LEAF_COUNT_SHIFT) - 1;

/// Decodes a child reference: `Ok(node)` or `Err((first slot, count))`.
#[inline(always)]
pub(crate) fn decode(child: u32) -> Result<usize, (usize, usize)> {
    if child & LEAF == 0 {
        Ok(child as usize)
    } else {
        Err((
            (child & MAX_SLOT) as usize,
            ((child >> LEAF_COUNT_SHIFT) & 3) as usize,
        ))
    }
}

/// An 8-wide BVH node: quantised SoA child boxes and compact child
/// references.
///
/// The leaf triangles are stored in node order (node 0's leaves, then node
/// 1's, ...), and the inner children of a node are consecutive nodes, so
/// their triangle blocks are consecutive too: a node locates, for each inner
/// child, the child's node *and* the triangles of the child's own leaves.
/// The traversal prefetches both when it pushes the child, so that a leaf's
/// triangles are in flight one level before the leaf is reached. Before,
/// they were fetched when the parent of the leaf was tested, and the leaf
/// (often the nearest child, popped next) then waited for them: ~18 % of the
/// closest-hit samples sat on that load for incoherent rays on the 1.3 M
/// mesh. Measured (`examples/trace.rs`, medians of 30 interleaved runs):
/// incoherent closest hit ×1.10, any hit ×1.11, camera rays ×1.16, for the
/// same node size. (A separate per-node table of leaf ranges, looked up at
/// the push, gained nothing: the lookup missed the cache in turn.)
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct Node8 {
    /// Origin of the quantisation grid (the node box's minimum corner).
    pub p: [f32; 3],
    /// Biased `f32` exponents of the grid step per axis: the step is
    /// `f32::from_bits(e << 23)`, a power of two.
    pub e: [u8; 3],
    /// Bit `i` set: slot `i` holds a child.
    pub valid: u8,
    /// Bit `i` set: slot `i` holds an inner node (else a leaf, if valid).
    pub inner: u8,
    pub _pad: [u8; 3],
    /// Node index of the first inner child.
    pub node_base: u32,
    /// First slot of this node's leaf triangles.
    pub slot_base: u32,
    /// First slot of the triangles of the inner children's own leaves.
    pub group_base: u32,
    /// Leaf child: `count << 5 | offset` (its slots are `slot_base + offset
    /// ..` , `count` in 1..=3). Inner child: `rank << 5 | tris` (its node is
    /// `node_base + rank`; its own leaves hold `tris` ≤ 24 triangles).
    pub meta: [u8; WIDTH],
    /// Inner child: first slot of its own leaves' triangles, from
    /// `group_base`.
    pub group_offset: [u8; WIDTH],
    /// `q[k][i]`: for `k` = 0, 1, 2 the quantised minimum x, y, z of child
    /// `i`, for `k` = 3, 4, 5 its maximum x, y, z (rounded outwards).
    pub q: [[u8; WIDTH]; 6],
}

// `test_avx2` loads `p` and `e` as the node's first 16 bytes.
const _: () = assert!(std::mem::offset_of!(Node8, p) == 0 && std::mem::offset_of!(Node8, e) == 12);

impl Node8 {
    /// Child `i`'s reference in the stack format of [`decode`].
    #[inline(always)]
    pub(crate) fn child(&self, i: usize) -> u32 {
        let m = self.meta[i] as u32;
        let leaf = LEAF | (m >> 5) << LEAF_COUNT_SHIFT | (self.slot_base + (m & 31));
        let node = self.node_base + (m >> 5);
        if self.inner >> i & 1 != 0 { node } else { leaf }
    }

    /// Inner child `i`: the first slot and the number of the triangles of
    /// its own leaves (for the prefetch, x86-64 only).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    #[inline(always)]
    pub(crate) fn child_tris(&self, i: usize) -> (usize, usize) {
        (
            (self.group_base + self.group_offset[i] as u32) as usize,
            (self.meta[i] & 31) as usize,
        )
    }
}

/// The reference for [`crate::collapse::collapse`]'s tests (the build's
/// path until session 26): converts a CWBVH into [`Node8`]s, node for node
/// (same indices, node 0 is the root), keeping its quantised boxes bit for
/// bit. Returns the nodes and the order of the leaf slots: new slot `s`
/// holds obvhs's primitive slot `order[s]` (node order, see [`Node8`]).
///
/// # Panics
/// If a slot does not fit in [`MAX_SLOT`] (over 5·10⁸ primitive slots).
#[cfg(test)]
pub(crate) fn from_cwbvh(bvh: &CwBvh) -> (Vec<Node8>, Vec<u32>) {
    assert!(
        bvh.primitive_indices.len() <= MAX_SLOT as usize,
        "too many BVH primitive slots"
    );
    // First slot of each node's own leaves, in node order.
    let mut start = Vec::with_capacity(bvh.nodes.len() + 1);
    let mut order = Vec::with_capacity(bvh.primitive_indices.len());
    for n in &bvh.nodes {
        start.push(order.len() as u32);
        for i in 0..WIDTH {
            if !n.is_child_empty(i) && n.is_leaf(i) {
                let (first, count) = n.child_primitives(i);
                order.extend(first..first + count);
            }
        }
    }
    start.push(order.len() as u32);
    let mut out = crate::huge::vec_with_capacity(bvh.nodes.len());
    for (index, n) in bvh.nodes.iter().enumerate() {
        let mut w = Node8 {
            p: n.p.to_array(),
            e: n.e,
            q: [
                n.child_min_x,
                n.child_min_y,
                n.child_min_z,
                n.child_max_x,
                n.child_max_y,
                n.child_max_z,
            ],
            node_base: n.child_base_idx,
            slot_base: start[index],
            ..Default::default()
        };
        let children = &start[(n.child_base_idx as usize).min(bvh.nodes.len())..];
        w.group_base = children[0];
        let (mut leaf_offset, mut rank) = (0u32, 0usize);
        for i in 0..WIDTH {
            if n.is_child_empty(i) {
                w.q[0][i] = 0;
                w.q[3][i] = 0;
                continue;
            }
            w.valid |= 1 << i;
            if n.is_leaf(i) {
                let (_, count) = n.child_primitives(i);
                w.meta[i] = (count << 5 | leaf_offset) as u8;
                leaf_offset += count;
            } else {
                debug_assert_eq!(n.child_node_index(i), n.child_base_idx + rank as u32);
                let tris = children[rank + 1] - children[rank];
                w.meta[i] = ((rank as u32) << 5 | tris) as u8;
                w.group_offset[i] = (children[rank] - children[0]) as u8;
                w.inner |= 1 << i;
                rank += 1;
            }
        }
        out.push(w);
    }
    (out, order)
}

/// Levels of the tree of `nodes` (node 0 the root; 1 for a root alone, 0
/// for no nodes): the bound on the traversal stack is 7 entries per level.
pub(crate) fn depth(nodes: &[Node8]) -> usize {
    if nodes.is_empty() {
        return 0;
    }
    let mut deepest = 0;
    let mut todo = vec![(0usize, 1usize)];
    while let Some((n, d)) = todo.pop() {
        deepest = deepest.max(d);
        let node = &nodes[n];
        for i in 0..WIDTH {
            if node.valid >> i & 1 != 0
                && let Ok(child) = decode(node.child(i))
            {
                todo.push((child, d + 1));
            }
        }
    }
    deepest
}

/// The instruction set of the node test, chosen once per [`crate::Accel`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Isa {
    /// Eight plain lanes (SSE2 through the vectoriser on x86-64; any CPU).
    #[default]
    Portable,
    /// AVX2 + FMA (with BMI1/2, LZCNT and POPCNT).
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
        // The AVX2 traversal is also compiled with the bit-manipulation
        // sets every AVX2 CPU has (`popcnt` for the children's count).
        if is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma")
            && is_x86_feature_detected!("bmi1")
            && is_x86_feature_detected!("bmi2")
            && is_x86_feature_detected!("lzcnt")
            && is_x86_feature_detected!("popcnt")
        {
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
    /// Clamped reciprocal direction (finite, non-zero). This and the next
    /// two have a fourth lane (0), to be loaded as vectors.
    pub inv_dir: [f32; 4],
    /// The origin.
    pub origin: [f32; 4],
    /// Per axis, the bound `S` on the rounding error of a slab distance (see
    /// `PreparedRay`): near distances are lowered by it, far ones raised.
    pub slack: [f32; 4],
    /// Row of `Node8::q` holding the near / far plane of each axis (bytes:
    /// the ray setup copies six bytes, not six words).
    pub near: [u8; 3],
    pub far: [u8; 3],
}

/// The node's per-axis transform of the ray: `t = q·scale + offset`.
#[inline(always)]
fn frame(node: &Node8, r: &NodeRay) -> ([f32; 3], [f32; 3]) {
    let mut scale = [0.0f32; 3];
    let mut offset = [0.0f32; 3];
    for a in 0..3 {
        scale[a] = f32::from_bits((node.e[a] as u32) << 23) * r.inv_dir[a];
        offset[a] = (node.p[a] - r.origin[a]) * r.inv_dir[a];
    }
    (scale, offset)
}

/// Ray against the eight child boxes of `node`: bit `i` of the mask is set
/// when child `i` exists and its slab interval `[max(t_near, 0), min(t_far,
/// t_max)]` is not empty; `tmin[i]` is its (conservatively low) entry
/// distance.
///
/// `t_near = q_near·scale + (offset − S)` and `t_far = q_far·scale +
/// (offset + S)`, evaluated as `a·b + c` in two roundings.
#[inline(always)]
pub(crate) fn test_portable(node: &Node8, r: &NodeRay, t_max: f32) -> (u32, [f32; WIDTH]) {
    let (scale, offset) = frame(node, r);
    let mut tmin = [0.0f32; WIDTH];
    let mut tmax = [t_max; WIDTH];
    for a in 0..3 {
        let near = &node.q[r.near[a] as usize];
        let far = &node.q[r.far[a] as usize];
        let (lo, hi) = (offset[a] - r.slack[a], offset[a] + r.slack[a]);
        for i in 0..WIDTH {
            let tn = near[i] as f32 * scale[a] + lo;
            let tf = far[i] as f32 * scale[a] + hi;
            tmin[i] = if tn > tmin[i] { tn } else { tmin[i] };
            tmax[i] = if tf < tmax[i] { tf } else { tmax[i] };
        }
    }
    let mut mask = 0u32;
    for i in 0..WIDTH {
        mask |= ((tmin[i] <= tmax[i]) as u32) << i;
    }
    (mask & node.valid as u32, tmin)
}

/// [`test_portable`] in AVX2 + FMA (`t = q·scale + c` in one rounding).
///
/// Not itself a `#[target_feature]` function, so that it can be
/// `#[inline(always)]`d into the AVX2 / AVX-512 traversals (a
/// `target_feature` function is only inlined at the compiler's discretion,
/// and was not: a call and a round trip of the distances through memory per
/// node); its intrinsics are inlined once it sits inside them.
///
/// # Safety
/// The CPU must support AVX2 and FMA, and the caller must be compiled with
/// them enabled (`#[target_feature(enable = "avx2,fma")]`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) unsafe fn test_avx2(node: &Node8, r: &NodeRay, t_max: f32) -> (u32, [f32; WIDTH]) {
    // SAFETY: the caller's contract.
    let (mask, tmin) = unsafe { test_avx2_vec(node, r, t_max) };
    let mut out = [0.0f32; WIDTH];
    // SAFETY: as above; `out` holds eight floats.
    unsafe { std::arch::x86_64::_mm256_storeu_ps(out.as_mut_ptr(), tmin) };
    (mask, out)
}

/// [`test_avx2`] with the entry distances left in a register.
///
/// # Safety
/// As for [`test_avx2`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) unsafe fn test_avx2_vec(
    node: &Node8,
    r: &NodeRay,
    t_max: f32,
) -> (u32, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    #[inline(always)]
    fn load_q(row: &[u8; WIDTH]) -> __m256 {
        // SAFETY: the row is 8 bytes; `_mm_loadl_epi64` reads exactly 8,
        // unaligned. Only reached from AVX2 code (see `test_avx2`).
        unsafe {
            let b = _mm_loadl_epi64(row.as_ptr() as *const __m128i);
            _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(b))
        }
    }
    // SAFETY: AVX2 + FMA are available (the caller's contract); the node is
    // 32-byte aligned and its first 16 bytes are `p` and `e`.
    unsafe {
        // The node's frame in one vector per quantity, as `frame` computes
        // it lane by lane (the same roundings): lanes 0..2 are x, y, z.
        let head = _mm_load_si128(node as *const Node8 as *const __m128i);
        let inv = _mm_loadu_ps(r.inv_dir.as_ptr());
        let offset = _mm_mul_ps(
            _mm_sub_ps(_mm_castsi128_ps(head), _mm_loadu_ps(r.origin.as_ptr())),
            inv,
        );
        // Bytes 12..14 (e) to the low byte of lanes 0..2, shifted into the
        // exponent field: 2^(e − 127) per axis.
        let e = _mm_shuffle_epi8(
            head,
            _mm_setr_epi8(
                12, -1, -1, -1, 13, -1, -1, -1, 14, -1, -1, -1, -1, -1, -1, -1,
            ),
        );
        let scale =
            _mm256_castps128_ps256(_mm_mul_ps(_mm_castsi128_ps(_mm_slli_epi32::<23>(e)), inv));
        let slack = _mm_loadu_ps(r.slack.as_ptr());
        let lo = _mm256_castps128_ps256(_mm_sub_ps(offset, slack));
        let hi = _mm256_castps128_ps256(_mm_add_ps(offset, slack));
        let mut tmin = _mm256_setzero_ps();
        let mut tmax = _mm256_set1_ps(t_max);
        for a in 0..3 {
            let lane = _mm256_set1_epi32(a as i32);
            let near = load_q(&node.q[r.near[a] as usize]);
            let far = load_q(&node.q[r.far[a] as usize]);
            let s = _mm256_permutevar8x32_ps(scale, lane);
            let tn = _mm256_fmadd_ps(near, s, _mm256_permutevar8x32_ps(lo, lane));
            let tf = _mm256_fmadd_ps(far, s, _mm256_permutevar8x32_ps(hi, lane));
            // `max(tn, tmin)`: for equal zeros `maxps` returns its second
            // operand, so the entry distance is never −0 (its bits order
            // the traversal stack as an unsigned integer).
            tmin = _mm256_max_ps(tn, tmin);
            tmax = _mm256_min_ps(tf, tmax);
        }
        let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(tmin, tmax);
        let mask = _mm256_movemask_ps(hit) as u32 & node.valid as u32;
        (mask, tmin)
    }
}

/// Lane `i` all ones where bit `i` of `bits` is set, else zero.
///
/// # Safety
/// As for [`test_avx2`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn lane_mask_avx2(bits: u32) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    // SAFETY: AVX2 is available (the caller's contract).
    unsafe {
        let bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let b = _mm256_set1_epi32(bits as i32);
        _mm256_cmpeq_epi32(_mm256_and_si256(b, bit), bit)
    }
}

/// The child references of all eight slots of `node` (as [`Node8::child`]),
/// in one vector.
///
/// # Safety
/// As for [`test_avx2`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn child_refs_avx2(node: &Node8) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    // SAFETY: AVX2 is available (the caller's contract); `meta` is 8 bytes.
    unsafe {
        let inner = lane_mask_avx2(node.inner as u32);
        let m = _mm256_cvtepu8_epi32(_mm_loadl_epi64(node.meta.as_ptr().cast()));
        let rank = _mm256_srli_epi32::<5>(m);
        let inner_ref = _mm256_add_epi32(_mm256_set1_epi32(node.node_base as i32), rank);
        let leaf_ref = _mm256_or_si256(
            _mm256_or_si256(
                _mm256_set1_epi32(LEAF as i32),
                _mm256_slli_epi32::<{ LEAF_COUNT_SHIFT as i32 }>(rank),
            ),
            _mm256_add_epi32(
                _mm256_set1_epi32(node.slot_base as i32),
                _mm256_and_si256(m, _mm256_set1_epi32(31)),
            ),
        );
        _mm256_blendv_epi8(leaf_ref, inner_ref, inner)
    }
}

/// The stack entries of the children of `node` whose bits are set in `mask`
/// (at least one), with entry distances `tmin`, sorted farthest first, in
/// two vectors of four `u64` (entries 0..4 and 4..8; those past the number
/// of children are meaningless: distance 0, slot 0's reference).
///
/// The sort key of a child is the bits of its entry distance with the three
/// low bits replaced by its slot: unique per child, and the slot comes back
/// out of it once sorted. An entry is `d << 32 | child reference`, with `d`
/// the key's distance bits alone (the low three cleared): that lowers a
/// non-negative distance by at most 7 ulps, so the culling of popped
/// entries by their distance stays conservative. The sort is a bitonic
/// network on eight `u32` lanes (Batcher 1968; six compare-exchange steps
/// of one permute, one min, one max and one blend each): no branch, where
/// an insertion sort's compares mispredicted about every other time for
/// incoherent rays.
///
/// # Safety
/// As for [`test_avx2`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) unsafe fn sorted_entries_avx2(
    node: &Node8,
    mask: u32,
    tmin: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256i, std::arch::x86_64::__m256i) {
    use std::arch::x86_64::*;
    /// One compare-exchange step between lanes `i` and `i ^ j`: lane `i`
    /// keeps the larger key where `take_max` has lane `i` set.
    #[inline(always)]
    fn step(v: __m256i, partner: [i32; 8], take_max: [i32; 8]) -> __m256i {
        // SAFETY: only reached from AVX2 code (see `test_avx2`).
        unsafe {
            let p = _mm256_permutevar8x32_epi32(v, _mm256_loadu_si256(partner.as_ptr().cast()));
            let hi = _mm256_max_epu32(v, p);
            let lo = _mm256_min_epu32(v, p);
            _mm256_blendv_epi8(lo, hi, _mm256_loadu_si256(take_max.as_ptr().cast()))
        }
    }
    // SAFETY: AVX2 is available (the caller's contract); `meta` is 8 bytes.
    unsafe {
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let keys = _mm256_or_si256(
            _mm256_andnot_si256(_mm256_set1_epi32(7), _mm256_castps_si256(tmin)),
            lane,
        );
        let mut v = _mm256_and_si256(keys, lane_mask_avx2(mask));
        // Bitonic sort, descending: steps (k, j) = (2,1) (4,2) (4,1) (8,4)
        // (8,2) (8,1); lane i pairs with i ^ j and keeps the larger key when
        // (i < i ^ j) == (i & k == 0).
        v = step(v, [1, 0, 3, 2, 5, 4, 7, 6], [-1, 0, 0, -1, -1, 0, 0, -1]);
        v = step(v, [2, 3, 0, 1, 6, 7, 4, 5], [-1, -1, 0, 0, 0, 0, -1, -1]);
        v = step(v, [1, 0, 3, 2, 5, 4, 7, 6], [-1, 0, -1, 0, 0, -1, 0, -1]);
        v = step(v, [4, 5, 6, 7, 0, 1, 2, 3], [-1, -1, -1, -1, 0, 0, 0, 0]);
        v = step(v, [2, 3, 0, 1, 6, 7, 4, 5], [-1, -1, 0, 0, -1, -1, 0, 0]);
        v = step(v, [1, 0, 3, 2, 5, 4, 7, 6], [-1, 0, -1, 0, -1, 0, -1, 0]);
        // The child references in the sorted order.
        let refs = _mm256_permutevar8x32_epi32(
            child_refs_avx2(node),
            _mm256_and_si256(v, _mm256_set1_epi32(7)),
        );
        // The distances: the keys without their slots. Interleave (ref, d)
        // into u64 lanes: unpack works per 128-bit half, giving entries
        // (0, 1, 4, 5) and (2, 3, 6, 7).
        let d = _mm256_andnot_si256(_mm256_set1_epi32(7), v);
        let a = _mm256_unpacklo_epi32(refs, d);
        let b = _mm256_unpackhi_epi32(refs, d);
        (
            _mm256_permute2x128_si256::<0x20>(a, b),
            _mm256_permute2x128_si256::<0x31>(a, b),
        )
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use lumis_sampling::rng::Pcg32;

    /// The branch-free sort gives what sorting the entries one by one gives:
    /// the entered children's `(key distance, reference)` pairs, farthest
    /// first, each distance at most the child's own and within 7 ulps of it.
    #[test]
    fn sorted_entries_match_a_plain_sort() {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            return;
        }
        #[target_feature(enable = "avx2,fma")]
        unsafe fn entries(node: &Node8, mask: u32, tmin: &[f32; WIDTH]) -> [u64; WIDTH] {
            use std::arch::x86_64::*;
            let mut out = [0u64; WIDTH];
            // SAFETY: AVX2 is available (checked by the caller); `out` holds 8 u64.
            unsafe {
                let (a, b) = sorted_entries_avx2(node, mask, _mm256_loadu_ps(tmin.as_ptr()));
                _mm256_storeu_si256(out.as_mut_ptr().cast(), a);
                _mm256_storeu_si256(out.as_mut_ptr().add(4).cast(), b);
            }
            out
        }
        let mut rng = Pcg32::new(5, 0);
        for trial in 0..20_000 {
            let mut node = Node8 {
                valid: 0xff,
                inner: rng.next_u32() as u8,
                node_base: rng.next_u32() >> 4,
                slot_base: rng.next_u32() >> 4,
                ..Default::default()
            };
            for i in 0..WIDTH {
                node.meta[i] = rng.next_u32() as u8;
            }
            let mask = rng.next_u32() & 0xff;
            let mut tmin = [0.0f32; WIDTH];
            for t in &mut tmin {
                // Zeros, ties and near-ties included.
                *t = match rng.next_u32() % 4 {
                    0 => 0.0,
                    1 => 1.0,
                    2 => f32::from_bits(1.0f32.to_bits() + rng.next_u32() % 16),
                    _ => rng.next_f32() * 100.0,
                };
            }
            let k = mask.count_ones() as usize;
            if k == 0 {
                continue;
            }
            // SAFETY: AVX2 and FMA were detected above.
            let got = unsafe { entries(&node, mask, &tmin) };
            let mut want: Vec<(u32, u32)> = (0..WIDTH)
                .filter(|&i| mask >> i & 1 != 0)
                .map(|i| ((tmin[i].to_bits() & !7) | i as u32, i as u32))
                .collect();
            want.sort_by(|a, b| b.cmp(a));
            for (p, &(key, i)) in want.iter().enumerate() {
                let (d, child) = ((got[p] >> 32) as u32, got[p] as u32);
                assert_eq!(d, key & !7, "trial {trial} position {p}");
                assert_eq!(child, node.child(i as usize), "trial {trial} position {p}");
                let exact = tmin[i as usize].to_bits();
                assert!(d <= exact && exact - d <= 7);
            }
        }
    }
}
