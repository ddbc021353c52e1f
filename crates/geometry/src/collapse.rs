//! The binary tree obvhs builds, collapsed into [`Node8`]s: the optimal
//! collapse of Ylitie, Karras and Laine 2017 ("Efficient Incoherent Ray
//! Traversal on GPUs Through Compressed Wide BVHs", §4.1), on both cores.
//!
//! This is the collapse obvhs's `bvh2_to_cwbvh` performs, with the same cost
//! model, the same tie-breaking and the same node numbering, so the trees
//! are the same bit for bit (a test holds the two to each other). What
//! differs is the work: obvhs's dynamic programme runs on one thread and
//! keeps a 56-byte table entry per binary node and per slot count (112 B a
//! triangle), reading the children's entries back from it; it then writes a
//! CWBVH that [`crate::wide::from_cwbvh`] converted once more. Here the
//! costs travel up the recursion by value, the two halves of the tree run in
//! parallel (`rayon::join`), only the decisions are kept (one byte per slot
//! count, 8 B a node), and the [`Node8`]s are written directly, in parallel.
//! On the 1.05 M-triangle bench mesh obvhs's collapse and the conversion
//! took about 0.34 s of CPU on one thread, nearly half of the BVH build's
//! wall time; this one takes about 0.14 s of wall time on two threads (the
//! costs 0.05 s, the depth-first numbering and the leaf slots, on one
//! thread, 0.06 s, the nodes 0.03 s).
//!
//! The dynamic programme. For a binary node `n` with box half-area `A(n)`
//! and `P(n)` primitives, `C(n, j)` is the least SAH cost of representing
//! `n`'s subtree by at most `j` slots of a wide node (`j` = 1..=7 here;
//! index `j − 1`):
//! - a binary leaf (one primitive): `C(n, j) = A(n) · P(n) · c_prim`,
//!   a leaf, for every `j`;
//! - `C(n, 1) = min(leaf, internal)` with leaf `= P(n) · A(n) · c_prim` when
//!   `P(n) ≤` the leaf size (else ∞), internal `= A(n) + min_k C(l, k) +
//!   C(r, 8 − k)`: `n` becomes a wide node whose eight slots are shared
//!   between its children `l`, `r`;
//! - `C(n, j) = min(C(n, j − 1), min_k C(l, k) + C(r, j − k))` for `j` ≥ 2:
//!   `n` is dissolved and its children take its place ("distribute").
//!
//! `c_prim` = 0.3, obvhs's value. Ties keep the first option in the order
//! above (and the smallest `k`), as obvhs does.
//!
//! A wide node's children stay in the order the binary tree gives them
//! (obvhs's `order_children` false). obvhs can order a node's slots by the
//! octant of the ray direction that the CWBVH traversal of Ylitie et al.
//! would visit them in; lumis's traversal sorts the children it enters by
//! distance instead (closest hit) or needs no order (any hit). The ordering
//! was 5 % of the 1 M-triangle load's CPU; without it every scene here
//! renders bit for bit the same, and the trace example (5 k, 20 k, 1.3 M
//! triangles) is as fast (session 25).

use crate::wide::{MAX_SLOT, Node8, WIDTH};
use glam::{UVec3, Vec3A};
use obvhs::bvh2::Bvh2;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// SAH cost of intersecting one primitive, relative to one node test.
const PRIM_COST: f32 = 0.3;

/// Slot counts the programme tracks (1..=7; the eighth only at the top of a
/// wide node).
const COUNTS: usize = 7;

/// Below this depth of the binary tree the two children's subtrees are
/// costed in parallel: 2^10 tasks keep two cores busy on unbalanced trees
/// without measurable overhead.
const PARALLEL_DEPTH: u32 = 10;

/// A decision for one slot count: how the subtree fills its slots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// One slot: a leaf of the subtree's primitives.
    Leaf = 0,
    /// One slot: a wide node.
    Internal = 1,
    /// The node dissolves: its children share the slots.
    Distribute = 2,
}

/// One decision, packed in a byte: `kind | left << 2 | right << 5`, where
/// `left` and `right` are the slot-count indices (slot count − 1) the
/// children get when the node becomes a wide node (`Internal`, index 0) or
/// dissolves (`Distribute`).
#[derive(Clone, Copy, Debug)]
struct Decision(u8);

impl Decision {
    const LEAF: Decision = Decision(0);

    fn new(kind: Kind, left: usize, right: usize) -> Decision {
        debug_assert!(left < COUNTS && right < COUNTS);
        Decision(kind as u8 | (left as u8) << 2 | (right as u8) << 5)
    }

    fn kind(self) -> Kind {
        match self.0 & 3 {
            0 => Kind::Leaf,
            1 => Kind::Internal,
            _ => Kind::Distribute,
        }
    }

    fn left(self) -> usize {
        (self.0 >> 2 & 7) as usize
    }

    fn right(self) -> usize {
        (self.0 >> 5) as usize
    }
}

/// Each binary node's seven decisions, one byte each, in one word (written
/// once by the task that costs the node, read after all tasks joined).
struct Decisions(Vec<AtomicU64>);

impl Decisions {
    fn set(&self, node: usize, d: [Decision; COUNTS]) {
        let mut w = 0u64;
        for (j, d) in d.iter().enumerate() {
            w |= (d.0 as u64) << (8 * j);
        }
        self.0[node].store(w, Ordering::Relaxed);
    }

    fn get(&self, node: usize, j: usize) -> Decision {
        Decision((self.0[node].load(Ordering::Relaxed) >> (8 * j)) as u8)
    }
}

/// Fills the decisions of `node`'s subtree; returns its costs `C(node, j)`
/// by slot-count index and its number of primitives. The top
/// [`PARALLEL_DEPTH`] levels split into parallel tasks; below, [`cost_serial`].
fn cost(
    bvh2: &Bvh2,
    max_leaf: u32,
    dec: &Decisions,
    node: usize,
    depth: u32,
) -> ([f32; COUNTS], u32) {
    let n = &bvh2.nodes[node];
    if n.is_leaf() || depth >= PARALLEL_DEPTH {
        return cost_serial(bvh2, max_leaf, dec, node);
    }
    let (l, r) = (n.first_index as usize, n.first_index as usize + 1);
    let (left, right) = rayon::join(
        || cost(bvh2, max_leaf, dec, l, depth + 1),
        || cost(bvh2, max_leaf, dec, r, depth + 1),
    );
    combine(bvh2, max_leaf, dec, node, left, right)
}

/// [`cost`] on one thread, by an explicit post-order walk: the binary tree of
/// a degenerate mesh (thousands of identical or nested triangles) can be as
/// deep as it has triangles, which recursion would not survive on a worker
/// thread's stack.
fn cost_serial(bvh2: &Bvh2, max_leaf: u32, dec: &Decisions, root: usize) -> ([f32; COUNTS], u32) {
    // (node, its children are costed already)
    let mut todo = vec![(root, false)];
    let mut costed: Vec<([f32; COUNTS], u32)> = Vec::new();
    while let Some((node, children_done)) = todo.pop() {
        let n = &bvh2.nodes[node];
        if n.is_leaf() {
            costed.push(leaf_cost(bvh2, dec, node));
        } else if !children_done {
            todo.push((node, true));
            todo.push((n.first_index as usize + 1, false));
            todo.push((n.first_index as usize, false));
        } else {
            let right = costed.pop().expect("right child costed");
            let left = costed.pop().expect("left child costed");
            costed.push(combine(bvh2, max_leaf, dec, node, left, right));
        }
    }
    costed.pop().expect("root costed")
}

/// A binary leaf (one primitive) is a leaf however many slots it may take.
fn leaf_cost(bvh2: &Bvh2, dec: &Decisions, node: usize) -> ([f32; COUNTS], u32) {
    let n = &bvh2.nodes[node];
    assert_eq!(
        n.prim_count, 1,
        "the collapse expects one primitive per binary leaf"
    );
    dec.set(node, [Decision::LEAF; COUNTS]);
    let half_area = n.aabb().half_area();
    (
        [half_area * n.prim_count as f32 * PRIM_COST; COUNTS],
        n.prim_count,
    )
}

/// The costs and decisions of inner node `node` from its children's.
fn combine(
    bvh2: &Bvh2,
    max_leaf: u32,
    dec: &Decisions,
    node: usize,
    (cl, pl): ([f32; COUNTS], u32),
    (cr, pr): ([f32; COUNTS], u32),
) -> ([f32; COUNTS], u32) {
    let half_area = bvh2.nodes[node].aabb().half_area();
    let prims = pl + pr;
    let mut c = [0.0; COUNTS];
    let mut d = [Decision::LEAF; COUNTS];

    // One slot: a leaf, or a wide node whose 8 slots the children share
    // (k + 1 and 7 − k of them).
    let leaf = if prims <= max_leaf {
        prims as f32 * half_area * PRIM_COST
    } else {
        f32::INFINITY
    };
    let (mut best, mut split) = (f32::INFINITY, (0, 0));
    for k in 0..COUNTS {
        let s = cl[k] + cr[COUNTS - 1 - k];
        if s < best {
            (best, split) = (s, (k, COUNTS - 1 - k));
        }
    }
    let internal = best + half_area;
    (c[0], d[0]) = if leaf < internal {
        (leaf, Decision::new(Kind::Leaf, split.0, split.1))
    } else {
        (internal, Decision::new(Kind::Internal, split.0, split.1))
    };

    // j + 1 slots: as with j, or dissolved into the children's k + 1 and
    // j − k slots.
    for j in 1..COUNTS {
        (c[j], d[j]) = (c[j - 1], d[j - 1]);
        for k in 0..j {
            let s = cl[k] + cr[j - 1 - k];
            if s < c[j] {
                (c[j], d[j]) = (s, Decision::new(Kind::Distribute, k, j - 1 - k));
            }
        }
    }
    dec.set(node, d);
    (c, prims)
}

/// The slots of the wide node that binary node `node` becomes under
/// decision index `j`, in order (obvhs's `get_children`).
fn children(
    bvh2: &Bvh2,
    dec: &Decisions,
    node: usize,
    j: usize,
    out: &mut [u32; WIDTH],
    count: &mut usize,
) {
    let n = &bvh2.nodes[node];
    if n.is_leaf() {
        out[*count] = node as u32;
        *count += 1;
        return;
    }
    let d = dec.get(node, j);
    for (child, cj) in [
        (n.first_index as usize, d.left()),
        (n.first_index as usize + 1, d.right()),
    ] {
        if dec.get(child, cj).kind() == Kind::Distribute {
            children(bvh2, dec, child, cj, out, count);
        } else {
            out[*count] = child as u32;
            *count += 1;
        }
    }
}

/// Appends the primitive slots under binary node `node`, left to right.
fn leaf_prims(bvh2: &Bvh2, node: usize, out: &mut Vec<u32>) {
    let n = &bvh2.nodes[node];
    if n.is_leaf() {
        out.push(bvh2.primitive_indices[n.first_index as usize]);
    } else {
        leaf_prims(bvh2, n.first_index as usize, out);
        leaf_prims(bvh2, n.first_index as usize + 1, out);
    }
}

/// A wide node before it is written: its binary node, its slots' binary
/// nodes (`u32::MAX` empty), which of them are wide nodes, the index of its
/// first wide child, and the number of primitives of each leaf slot.
#[derive(Clone)]
struct Family {
    bvh2: u32,
    slots: [u32; WIDTH],
    inner: u8,
    node_base: u32,
    leaf_count: [u8; WIDTH],
}

impl Family {
    const EMPTY: Family = Family {
        bvh2: 0,
        slots: [u32::MAX; WIDTH],
        inner: 0,
        node_base: 0,
        leaf_count: [0; WIDTH],
    };
}

/// Collapses `bvh2` (one primitive per leaf, as PLOC builds it) into
/// [`Node8`]s with leaves of at most `max_leaf` (1..=3) primitives. Returns
/// the nodes (node 0 the root) and, per leaf slot in node order, the value
/// of `bvh2.primitive_indices` it holds: the same as
/// `wide::from_cwbvh(&bvh2_to_cwbvh(bvh2, max_leaf, false, false))`, node
/// for node and slot for slot.
///
/// # Panics
/// If a binary leaf holds other than one primitive, or the slots do not fit
/// in [`MAX_SLOT`].
pub(crate) fn collapse(bvh2: &Bvh2, max_leaf: u32) -> (Vec<Node8>, Vec<u32>) {
    if bvh2.nodes.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let max_leaf = max_leaf.clamp(1, 3);
    assert!(
        bvh2.primitive_indices.len() <= MAX_SLOT as usize,
        "too many BVH primitive slots"
    );
    let dec = Decisions((0..bvh2.nodes.len()).map(|_| AtomicU64::new(0)).collect());
    cost(bvh2, max_leaf, &dec, 0, 0);

    // The wide nodes in obvhs's numbering: depth first, each node's wide
    // children numbered together, in slot order, when the node is visited.
    let mut families: Vec<Family> = Vec::new();
    let mut todo = vec![(0u32, 0usize)];
    let mut allocated = 1u32;
    while let Some((bvh2_node, index)) = todo.pop() {
        let (mut slots, mut count) = ([u32::MAX; WIDTH], 0);
        children(bvh2, &dec, bvh2_node as usize, 0, &mut slots, &mut count);
        let mut inner = 0u8;
        for (i, &s) in slots[..count].iter().enumerate() {
            if dec.get(s as usize, 0).kind() == Kind::Internal {
                inner |= 1 << i;
            }
        }
        let node_base = allocated;
        allocated += inner.count_ones();
        if families.len() <= index {
            families.resize(index + 1, Family::EMPTY);
        }
        families[index] = Family {
            bvh2: bvh2_node,
            slots,
            inner,
            node_base,
            ..Family::EMPTY
        };
        // Visit the wide children in slot order (the stack pops the last
        // push); the one in slot `i` is number `node_base + rank`, `rank`
        // counting the wide children before it.
        for i in (0..count).rev().filter(|&i| inner >> i & 1 != 0) {
            let rank = (inner & ((1u8 << i) - 1)).count_ones();
            todo.push((slots[i], (node_base + rank) as usize));
        }
    }
    debug_assert_eq!(families.len(), allocated as usize);

    // Leaf slots in node order; `start[n]` is node n's first.
    let mut start = Vec::with_capacity(families.len() + 1);
    let mut order = crate::huge::vec_with_capacity(bvh2.primitive_indices.len());
    for f in &mut families {
        start.push(order.len() as u32);
        for (i, &s) in f.slots.iter().enumerate() {
            if s != u32::MAX && f.inner >> i & 1 == 0 {
                let before = order.len();
                leaf_prims(bvh2, s as usize, &mut order);
                let n = order.len() - before;
                assert!((1..=3).contains(&n), "leaf of {n} primitives");
                f.leaf_count[i] = n as u8;
            }
        }
    }
    start.push(order.len() as u32);

    let mut nodes = crate::huge::vec_with_capacity(families.len());
    nodes.resize(families.len(), Node8::default());
    nodes
        .par_iter_mut()
        .zip(families.par_iter())
        .enumerate()
        .for_each(|(index, (w, f))| *w = node(bvh2, f, &start, index));
    (nodes, order)
}

/// Writes one wide node: its quantisation frame and child boxes (obvhs's
/// rounding: the frame's step per axis is the power of two at or above the
/// box's extent / 255, child planes rounded outwards), and the child
/// references of [`Node8`].
fn node(bvh2: &Bvh2, f: &Family, start: &[u32], index: usize) -> Node8 {
    /// 1/255: the grid has 255 steps per axis.
    const DENOM: f32 = 1.0 / 255.0;
    let aabb = bvh2.nodes[f.bvh2 as usize].aabb();
    let p = aabb.min;
    let e = ((aabb.max - aabb.min).max(Vec3A::splat(1e-20)) * DENOM)
        .log2()
        .ceil()
        .exp2();
    let rcp_e = 1.0 / e;
    let bits = UVec3::new(e.x.to_bits(), e.y.to_bits(), e.z.to_bits()) >> 23u32;
    let node_base = f.node_base;
    let children = &start[(node_base as usize).min(start.len() - 1)..];
    let mut w = Node8 {
        p: p.to_array(),
        e: [bits.x as u8, bits.y as u8, bits.z as u8],
        node_base,
        slot_base: start[index],
        group_base: children[0],
        ..Default::default()
    };
    let (mut leaf_offset, mut rank) = (0u32, 0usize);
    for (i, &s) in f.slots.iter().enumerate() {
        if s == u32::MAX {
            continue;
        }
        let b = bvh2.nodes[s as usize].aabb();
        let lo = ((b.min - p) * rcp_e)
            .floor()
            .clamp(Vec3A::ZERO, Vec3A::splat(255.0));
        let hi = ((b.max - p) * rcp_e)
            .ceil()
            .clamp(Vec3A::ZERO, Vec3A::splat(255.0));
        for a in 0..3 {
            w.q[a][i] = lo[a] as u8;
            w.q[a + 3][i] = hi[a] as u8;
        }
        w.valid |= 1 << i;
        if f.inner >> i & 1 == 0 {
            let count = f.leaf_count[i] as u32;
            w.meta[i] = (count << 5 | leaf_offset) as u8;
            leaf_offset += count;
        } else {
            let tris = children[rank + 1] - children[rank];
            w.meta[i] = ((rank as u32) << 5 | tris) as u8;
            w.group_offset[i] = (children[rank] - children[0]) as u8;
            w.inner |= 1 << i;
            rank += 1;
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TriangleMesh;
    use crate::test_util;
    use crate::wide::from_cwbvh;
    use glam::Vec3;
    use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
    use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
    use obvhs::ploc::{PlocBuilder, PlocSearchDistance, SortPrecision};

    /// obvhs's PLOC tree over the triangles' boxes, reinserted as lumis's
    /// build does.
    fn binary_tree(mesh: &TriangleMesh) -> Bvh2 {
        let tris = test_util::obvhs_triangles(mesh);
        let indices = (0..tris.len() as u32).collect();
        let mut bvh2 = PlocBuilder::new().build(
            PlocSearchDistance::High,
            &tris,
            indices,
            SortPrecision::U64,
            1,
        );
        ReinsertionOptimizer::default().run(&mut bvh2, 0.2, None);
        bvh2
    }

    /// `collapse` against obvhs's `bvh2_to_cwbvh` followed by the CWBVH →
    /// `Node8` conversion it replaces: the same nodes, bit for bit, and the
    /// same primitive in every leaf slot.
    fn assert_same_as_obvhs(mesh: &TriangleMesh) {
        let bvh2 = binary_tree(mesh);
        for max_leaf in 1..=3 {
            let (nodes, order) = collapse(&bvh2, max_leaf);
            let cwbvh = bvh2_to_cwbvh(&bvh2, max_leaf, false, false);
            let (want_nodes, want_order) = from_cwbvh(&cwbvh);
            let want_order: Vec<u32> = want_order
                .iter()
                .map(|&s| cwbvh.primitive_indices[s as usize])
                .collect();
            assert_eq!(
                nodes.len(),
                want_nodes.len(),
                "{} triangles, leaves of {max_leaf}",
                mesh.len()
            );
            for (i, (a, b)) in nodes.iter().zip(&want_nodes).enumerate() {
                assert_eq!(
                    a,
                    b,
                    "node {i} of {}, {} triangles, leaves of {max_leaf}",
                    nodes.len(),
                    mesh.len()
                );
            }
            assert_eq!(
                order,
                want_order,
                "{} triangles, leaves of {max_leaf}",
                mesh.len()
            );
        }
    }

    /// `n` triangles of random size and place from a fixed seed (a soup: no
    /// shared vertices, overlapping, some slivers).
    fn soup(n: usize, seed: u64) -> TriangleMesh {
        let mut rng = lumis_sampling::Pcg32::new(seed, 1);
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for t in 0..n as u32 {
            let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0;
            let size = 0.01 + rng.next_f32().powi(4) * 3.0;
            for _ in 0..3 {
                let d = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
                positions.push(c + d * size);
            }
            triangles.push([3 * t, 3 * t + 1, 3 * t + 2]);
        }
        test_util::mesh_from_arrays(&positions, &triangles).unwrap()
    }

    #[test]
    fn collapse_builds_obvhs_trees_bit_for_bit() {
        assert_same_as_obvhs(&test_util::plane());
        assert_same_as_obvhs(&test_util::cube());
        assert_same_as_obvhs(&test_util::icosphere(4));
        assert_same_as_obvhs(&test_util::bumpy_sphere(5, 0.2));
        assert_same_as_obvhs(&soup(1, 1));
        assert_same_as_obvhs(&soup(5, 2));
        assert_same_as_obvhs(&soup(3000, 3));
        assert_same_as_obvhs(&soup(20_000, 4));
    }

    #[test]
    fn collapse_of_identical_triangles_matches_obvhs() {
        // Equal boxes everywhere: every cost ties, so the tie-breaking must
        // match.
        let v = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let positions: Vec<Vec3> = (0..500).flat_map(|_| v).collect();
        let triangles: Vec<[u32; 3]> = (0..500u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        assert_same_as_obvhs(&test_util::mesh_from_arrays(&positions, &triangles).unwrap());
    }

    #[test]
    fn collapse_survives_a_tree_as_deep_as_its_triangles() {
        // Concentric, nested triangles: PLOC merges the smallest pair first,
        // so the binary tree is nearly a chain (it overflowed the stack of a
        // worker thread when the costs were computed by recursion).
        let n = 20_000u32;
        let mut positions = Vec::new();
        for i in 0..n {
            let s = 1.0001f32.powi(i as i32);
            positions.extend([
                Vec3::new(-s, -s, 0.0),
                Vec3::new(s, -s, 0.0),
                Vec3::new(0.0, s, 0.0),
            ]);
        }
        let triangles: Vec<[u32; 3]> = (0..n).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        let mesh = test_util::mesh_from_arrays(&positions, &triangles).unwrap();
        let tris = test_util::obvhs_triangles(&mesh);
        let bvh2 = PlocBuilder::new().build(
            PlocSearchDistance::Minimum,
            &tris,
            (0..n).collect(),
            SortPrecision::U64,
            1,
        );
        let (nodes, order) = collapse(&bvh2, 3);
        assert_eq!(order.len(), n as usize);
        assert!(
            crate::wide::depth(&nodes) > 1000,
            "not deep: {}",
            crate::wide::depth(&nodes)
        );
    }

    #[test]
    fn decisions_pack_into_a_byte() {
        for kind in [Kind::Leaf, Kind::Internal, Kind::Distribute] {
            for left in 0..COUNTS {
                for right in 0..COUNTS {
                    let d = Decision::new(kind, left, right);
                    assert_eq!((d.kind(), d.left(), d.right()), (kind, left, right));
                }
            }
        }
    }
}
