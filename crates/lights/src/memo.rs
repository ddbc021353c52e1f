//! [`LightMemo`]: what one vertex's light sample computed, kept for the MIS
//! density of the emitter that the vertex's BSDF-sampled ray hits.
//!
//! Under MIS the path loop asks two questions at every non-delta vertex: a
//! light sample ([`crate::LightSampler::sample`]) and, when the BSDF ray
//! lands on an emitter, the density with which that sample could have
//! produced the hit ([`crate::LightSampler::pdf_triangle_hit`]). Both
//! walk the light BVH from the same receiver (`p`, `ns`) and, for a big lamp,
//! build the same projected solid angles and cosine sectors: under a lamp
//! that fills the sky, most BSDF rays hit it, and the second question
//! repeated the first one's most expensive work (a profile of `huge-lamp`:
//! light sampling 40 % of an MIS render, triangle importances and sectors
//! more than half of that).
//!
//! The memo holds the results of three pure functions of the receiver, keyed
//! by every input they read except the light sampler itself, so a result
//! from the memo is bit for bit the one a recomputation would give:
//! - the importances of two sibling children of the light BVH
//!   (`LightBvh::child_importances`), and of a four-way node's four
//!   grandchildren (`LightBvh::four_way`), keyed by the node and the
//!   receiver's `p` and `n`;
//! - the cosine sectors of a triangle light
//!   (`lumis_sampling::projected_triangle::CosineSectors`), whole or clipped
//!   at the receiver's horizon, keyed by the light, the receiver's `p` and
//!   the normal: the descent's last decision takes their Φ as the
//!   triangles' importances, and cosine sampling of the chosen triangle (or
//!   the density of the one hit) then finds its sectors built;
//! - whether a triangle light is cosine-sampled from the receiver, about
//!   which normal and clipped or not (`LightSampler::cosine_sampling`'s
//!   decision), keyed by the light and the receiver's `p` and `ns`;
//! - whether a quad lamp is sampled whole from the receiver, and then its
//!   hemisphere's normal and cosine sectors (`LightBvh::whole_quad`), keyed
//!   by the node and the receiver's `p` and `ns`.
//!
//! A memo belongs to one [`crate::LightSampler`] and one
//! [`crate::LightOptions`] (keys name neither): it may serve any number of
//! receivers and paths (lumis-integrators keeps one per tile), but must not
//! be carried to another scene or other options. It is plain data, about
//! 1.7 KiB, on the stack; a miss costs a comparison.

use glam::{Vec3, Vec4};
use lumis_sampling::projected_triangle::CosineSectors;

/// Receiver key: the bits of a point and a direction.
type PointKey = [u32; 6];

#[inline(always)]
fn point_key(p: Vec3, n: Vec3) -> PointKey {
    [
        p.x.to_bits(),
        p.y.to_bits(),
        p.z.to_bits(),
        n.x.to_bits(),
        n.y.to_bits(),
        n.z.to_bits(),
    ]
}

/// Key of the sectors of triangle light `light` seen from `p` about `n`,
/// whole or `clipped` (`light + 1`: 0 marks an empty slot).
#[inline(always)]
fn sector_key(light: u32, p: Vec3, n: Vec3, clipped: bool) -> (u32, PointKey, bool) {
    (light.wrapping_add(1), point_key(p, n), clipped)
}

/// Slot of those sectors: a quad's two triangles (by light index), each
/// whole and clipped.
#[inline(always)]
fn sector_slot(light: u32, clipped: bool) -> usize {
    2 * (light as usize % 2) + clipped as usize
}

/// Slots of the sibling-importance memo (direct-mapped by node index). A
/// descent of the sampled light and the pmf descent of the light that was
/// hit share their first levels; eight slots hold a path of eight levels.
const BVH_SLOTS: usize = 8;
/// Slots of the sectors memo: a quad lamp's two triangles (by light index),
/// each whole and clipped at the receiver's horizon.
const SECTOR_SLOTS: usize = 4;

/// Kept results of one receiver's light queries (module docs).
#[derive(Clone, Debug)]
pub struct LightMemo {
    /// `(left child + 1, receiver)`: 0 marks an empty slot.
    bvh_key: [(u32, PointKey); BVH_SLOTS],
    bvh_value: [(f32, f32); BVH_SLOTS],
    /// `(node + 1, receiver)`: 0 marks an empty slot.
    four_key: [(u32, PointKey); BVH_SLOTS],
    four_value: [Vec4; BVH_SLOTS],
    /// `(light + 1, receiver's p and the normal, clipped)`: 0 marks an
    /// empty slot.
    sector_key: [(u32, PointKey, bool); SECTOR_SLOTS],
    sector_value: [Option<CosineSectors>; SECTOR_SLOTS],
    /// `(light + 1, receiver's p and ns)`: 0 marks an empty slot.
    cosine_key: [(u32, PointKey); COSINE_SLOTS],
    /// Whether that light is cosine-sampled from there: the hemisphere's
    /// normal and whether its sectors are clipped.
    cosine_value: [Option<(Vec3, bool)>; COSINE_SLOTS],
    /// `(node + 1, receiver's p and ns)`: 0 marks an empty slot.
    quad_key: [(u32, PointKey); QUAD_SLOTS],
    /// Whether that quad is sampled whole from there: the hemisphere's
    /// normal and the quad's sectors.
    quad_value: [Option<(Vec3, CosineSectors)>; QUAD_SLOTS],
}

/// Slots of the whole-quad memo (by node index): two quad lamps.
const QUAD_SLOTS: usize = 2;

/// Slots of the cosine-decision memo (by light index): a quad's two
/// triangles.
const COSINE_SLOTS: usize = 2;

impl Default for LightMemo {
    fn default() -> Self {
        Self::new()
    }
}

impl LightMemo {
    /// An empty memo.
    #[inline]
    pub fn new() -> LightMemo {
        LightMemo {
            bvh_key: [(0, [0; 6]); BVH_SLOTS],
            bvh_value: [(0.0, 0.0); BVH_SLOTS],
            four_key: [(0, [0; 6]); BVH_SLOTS],
            four_value: [Vec4::ZERO; BVH_SLOTS],
            sector_key: [(0, [0; 6], false); SECTOR_SLOTS],
            sector_value: [None; SECTOR_SLOTS],
            cosine_key: [(0, [0; 6]); COSINE_SLOTS],
            cosine_value: [None; COSINE_SLOTS],
            quad_key: [(0, [0; 6]); QUAD_SLOTS],
            quad_value: [None; QUAD_SLOTS],
        }
    }

    /// The kept importances of the children of the node whose left child
    /// is `l`, seen from (`p`, `n`), if any.
    #[inline]
    pub(crate) fn cached_child_importances(
        &self,
        l: usize,
        p: Vec3,
        n: Vec3,
    ) -> Option<(f32, f32)> {
        let slot = l % BVH_SLOTS;
        (self.bvh_key[slot] == (l as u32 + 1, point_key(p, n))).then(|| self.bvh_value[slot])
    }

    /// Keeps `value` as those importances.
    #[inline]
    pub(crate) fn keep_child_importances(&mut self, l: usize, p: Vec3, n: Vec3, value: (f32, f32)) {
        let slot = l % BVH_SLOTS;
        self.bvh_key[slot] = (l as u32 + 1, point_key(p, n));
        self.bvh_value[slot] = value;
    }

    /// The kept importances of the four grandchildren of node `i` (a node
    /// that decides four ways), seen from (`p`, `n`), if any.
    #[inline]
    pub(crate) fn cached_grandchild_importances(&self, i: usize, p: Vec3, n: Vec3) -> Option<Vec4> {
        let slot = i % BVH_SLOTS;
        (self.four_key[slot] == (i as u32 + 1, point_key(p, n))).then(|| self.four_value[slot])
    }

    /// Keeps `value` as those importances.
    #[inline]
    pub(crate) fn keep_grandchild_importances(&mut self, i: usize, p: Vec3, n: Vec3, value: Vec4) {
        let slot = i % BVH_SLOTS;
        self.four_key[slot] = (i as u32 + 1, point_key(p, n));
        self.four_value[slot] = value;
    }

    /// The cosine sectors of triangle light `light` seen from `p` about the
    /// unit normal `n`, of the whole triangle or (`clipped`) of its part
    /// above the plane: from the memo, or computed by `compute` and kept.
    #[inline]
    pub(crate) fn sectors(
        &mut self,
        light: u32,
        p: Vec3,
        n: Vec3,
        clipped: bool,
        compute: impl FnOnce() -> Option<CosineSectors>,
    ) -> Option<&CosineSectors> {
        let (key, slot) = (
            sector_key(light, p, n, clipped),
            sector_slot(light, clipped),
        );
        if key.0 == 0 || self.sector_key[slot] != key {
            self.sector_value[slot] = compute();
            self.sector_key[slot] = key;
        }
        self.sector_value[slot].as_ref()
    }

    /// The kept decision whether triangle light `light` is cosine-sampled
    /// from the receiver (`p`, `ns`), and about which normal, clipped or not
    /// (`LightSampler::cosine_sampling`'s, a pure function of the light and
    /// the receiver), if any.
    #[inline]
    pub(crate) fn cached_cosine_decision(
        &self,
        light: u32,
        p: Vec3,
        ns: Vec3,
    ) -> Option<Option<(Vec3, bool)>> {
        let key = (light.wrapping_add(1), point_key(p, ns));
        let slot = light as usize % COSINE_SLOTS;
        (key.0 != 0 && self.cosine_key[slot] == key).then(|| self.cosine_value[slot])
    }

    /// Keeps `value` as that decision.
    #[inline]
    pub(crate) fn keep_cosine_decision(
        &mut self,
        light: u32,
        p: Vec3,
        ns: Vec3,
        value: Option<(Vec3, bool)>,
    ) {
        let slot = light as usize % COSINE_SLOTS;
        self.cosine_key[slot] = (light.wrapping_add(1), point_key(p, ns));
        self.cosine_value[slot] = value;
    }

    /// Whether the quad at BVH node `node` is sampled whole from the
    /// receiver (`p`, `ns`), and then about which normal with which sectors
    /// (`LightBvh::whole_quad`'s answer, a pure function of the node and
    /// the receiver): from the memo, or computed by `compute` and kept.
    #[inline]
    pub(crate) fn whole_quad(
        &mut self,
        node: u32,
        p: Vec3,
        ns: Vec3,
        compute: impl FnOnce() -> Option<(Vec3, CosineSectors)>,
    ) -> Option<&(Vec3, CosineSectors)> {
        let key = (node.wrapping_add(1), point_key(p, ns));
        let slot = node as usize % QUAD_SLOTS;
        if key.0 == 0 || self.quad_key[slot] != key {
            self.quad_value[slot] = compute();
            self.quad_key[slot] = key;
        }
        self.quad_value[slot].as_ref()
    }

    /// Makes the memo hold the whole-triangle sectors of lights `la` and
    /// `lb` seen from `p` about the unit normal `n` (as [`LightMemo::sectors`]
    /// with `clipped` false would compute them), computing both by
    /// `compute` when either is missing. When the two share a slot the
    /// second wins, and the first is computed again when asked for.
    #[inline]
    pub(crate) fn prefill_sector_pair(
        &mut self,
        la: u32,
        lb: u32,
        p: Vec3,
        n: Vec3,
        compute: impl FnOnce() -> (Option<CosineSectors>, Option<CosineSectors>),
    ) {
        let (ka, kb) = (sector_key(la, p, n, false), sector_key(lb, p, n, false));
        let (sa, sb) = (sector_slot(la, false), sector_slot(lb, false));
        if ka.0 == 0 || kb.0 == 0 {
            return;
        }
        if self.sector_key[sa] == ka && self.sector_key[sb] == kb {
            return;
        }
        let (a, b) = compute();
        self.sector_key[sa] = ka;
        self.sector_value[sa] = a;
        self.sector_key[sb] = kb;
        self.sector_value[sb] = b;
    }
}
