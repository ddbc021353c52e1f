//! Helpers of [`crate::Accel::build_with_params`]: the steps of obvhs's
//! build that it runs itself, with less memory alive at once.

use crate::mesh::TriangleMesh;
use glam::{Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::ploc::{PlocBuilder, PlocSearchDistance};
use obvhs::splits::split_aabbs_preset;
use obvhs::triangle::Triangle;

/// Triangle vertices as obvhs's `Triangle` (its pre-split clips them).
#[inline]
pub(crate) fn obvhs_triangle(v: [Vec3; 3]) -> Triangle {
    Triangle {
        v0: v[0].into(),
        v1: v[1].into(),
        v2: v[2].into(),
    }
}

/// The bounding box of triangle `prim`, or `None` when it can never be hit
/// (an index out of range, a non-finite vertex, a zero cross product).
#[inline]
pub(crate) fn valid_bounds(mesh: &TriangleMesh, prim: u32) -> Option<Aabb> {
    let v = mesh.try_vertices(prim)?;
    if !v.iter().all(|p| p.is_finite()) {
        return None;
    }
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    if n == Vec3::ZERO || !n.is_finite() {
        return None;
    }
    Some(bounds(v))
}

/// The bounding box of three vertices.
#[inline]
pub(crate) fn bounds(v: [Vec3; 3]) -> Aabb {
    let (a, b, c) = (Vec3A::from(v[0]), Vec3A::from(v[1]), Vec3A::from(v[2]));
    Aabb::new(a.min(b).min(c), a.max(b).max(c))
}

/// The mesh triangles a BVH is built over (the valid ones), by position.
pub(crate) struct Prims {
    /// The triangle at each position; `None` when every triangle of the mesh
    /// is valid and position `i` is triangle `i` (no 4 B/tri array).
    ids: Option<Vec<u32>>,
    len: usize,
}

impl Prims {
    pub(crate) fn new(ids: Vec<u32>, mesh_len: usize) -> Prims {
        let len = ids.len();
        Prims {
            ids: (len != mesh_len).then_some(ids),
            len,
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// The mesh triangle at position `i`.
    #[inline]
    pub(crate) fn get(&self, i: usize) -> u32 {
        self.ids.as_ref().map_or(i as u32, |ids| ids[i])
    }
}

/// The result of the pre-split: the positions (ascending) of the boxes it
/// considered, and the boxes it ended with: first those boxes, possibly
/// shrunk, then the boxes it added, each with `owner`, the index into `pos`
/// of the triangle it bounds.
#[derive(Default)]
pub(crate) struct Splits {
    pub(crate) pos: Vec<u32>,
    pub(crate) boxes: Vec<Aabb>,
    pub(crate) owner: Vec<u32>,
}

/// obvhs's pre-split of large triangles (`split_aabbs_preset`) over the
/// triangles of `prims`, given their boxes' average and largest half areas.
///
/// The preset only ever looks at boxes whose half area exceeds 3× the average
/// (its `area_thresh_low`; every box it adds is one of theirs): called on
/// just those boxes and their triangles, in order, it makes the same changes
/// and adds the same boxes in the same order as on all of them, without the
/// box of every triangle (32 B/tri) and a copy of every triangle (48 B/tri).
/// `pre_split_sees_only_its_candidates` checks the equivalence.
pub(crate) fn pre_split(
    mesh: &TriangleMesh,
    prims: &Prims,
    avg_half_area: f32,
    largest: f32,
) -> Splits {
    let threshold = avg_half_area * 3.0;
    let mut splits = Splits::default();
    let mut tris = Vec::new();
    for i in 0..prims.len() {
        let v = mesh.vertices(prims.get(i));
        let b = bounds(v);
        if b.half_area() > threshold {
            splits.pos.push(i as u32);
            splits.boxes.push(b);
            tris.push(obvhs_triangle(v));
        }
    }
    splits.owner = (0..splits.pos.len() as u32).collect();
    split_aabbs_preset(
        &mut splits.boxes,
        &mut splits.owner,
        &tris,
        avg_half_area,
        largest,
    );
    splits
}

/// obvhs's PLOC over the leaves in `ploc.current_nodes` (what
/// `PlocBuilder::build_with_bvh` runs after setting them up), with the search
/// distance of `params` as its constant.
pub(crate) fn run_ploc(
    ploc: &mut PlocBuilder,
    bvh2: &mut Bvh2,
    total: Aabb,
    params: &BvhBuildParams,
) {
    let (sort, depth) = (params.sort_precision, params.search_depth_threshold);
    match params.ploc_search_distance {
        PlocSearchDistance::Minimum => {
            ploc.build_ploc_from_leaves::<1, false>(bvh2, total, sort, depth)
        }
        PlocSearchDistance::VeryLow => {
            ploc.build_ploc_from_leaves::<2, false>(bvh2, total, sort, depth)
        }
        PlocSearchDistance::Low => {
            ploc.build_ploc_from_leaves::<6, false>(bvh2, total, sort, depth)
        }
        PlocSearchDistance::Medium => {
            ploc.build_ploc_from_leaves::<14, false>(bvh2, total, sort, depth)
        }
        PlocSearchDistance::High => {
            ploc.build_ploc_from_leaves::<24, false>(bvh2, total, sort, depth)
        }
        PlocSearchDistance::VeryHigh => {
            ploc.build_ploc_from_leaves::<32, false>(bvh2, total, sort, depth)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::bumpy_sphere;

    /// [`pre_split`] gives exactly the boxes and indices of obvhs's preset
    /// called on every box (as `build_cwbvh_from_tris` does), on a mesh with
    /// long slivers that split, some of them many times.
    #[test]
    fn pre_split_sees_only_its_candidates() {
        let mut mesh = bumpy_sphere(3, 0.08);
        let obj = mesh.add_object("slivers");
        for i in 0..60 {
            let a = Vec3::new(-40.0 + i as f32, -3.0, -20.0);
            let v = [
                a,
                a + Vec3::new(60.0, 60.0 + i as f32 * 0.1, 0.5),
                a + Vec3::new(60.5, 60.0, 0.0),
            ];
            mesh.push_triangle(v, [Vec3::ZERO; 3], [glam::Vec2::ZERO; 3], 0, obj)
                .unwrap();
        }
        let n = mesh.len();
        let prims = Prims::new((0..n as u32).collect(), n);
        let mut aabbs: Vec<Aabb> = (0..n as u32).map(|p| bounds(mesh.vertices(p))).collect();
        let (mut largest, mut sum) = (0.0f32, 0.0f32);
        for b in &aabbs {
            largest = largest.max(b.half_area());
            sum += b.half_area();
        }
        let avg = sum / n as f32;
        let tris = crate::test_util::obvhs_triangles(&mesh);
        let mut indices: Vec<u32> = (0..n as u32).collect();
        split_aabbs_preset(&mut aabbs, &mut indices, &tris, avg, largest);
        assert!(
            aabbs.len() > n + 60,
            "the slivers split ({} boxes)",
            aabbs.len()
        );

        let s = pre_split(&mesh, &prims, avg, largest);
        let mut mine: Vec<Aabb> = (0..n as u32).map(|p| bounds(mesh.vertices(p))).collect();
        let mut my_indices: Vec<u32> = (0..n as u32).collect();
        for (&pos, b) in s.pos.iter().zip(&s.boxes) {
            mine[pos as usize] = *b;
        }
        for (b, &owner) in s.boxes[s.pos.len()..].iter().zip(&s.owner[s.pos.len()..]) {
            mine.push(*b);
            my_indices.push(s.pos[owner as usize]);
        }
        assert_eq!(my_indices, indices);
        assert_eq!(mine.len(), aabbs.len());
        for (m, a) in mine.iter().zip(&aabbs) {
            assert_eq!(
                (m.min.to_array(), m.max.to_array()),
                (a.min.to_array(), a.max.to_array())
            );
        }
    }
}
