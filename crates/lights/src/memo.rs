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
//! The memo holds the results of four pure functions of the receiver, keyed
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

/// A slot's key: an id (0 marks an empty slot; what the id names differs
/// per table) and the bits of the receiver's point and direction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Key {
    id: u64,
    p: [u32; 3],
    n: [u32; 3],
}

impl Key {
    /// The key of `id` seen from (`p`, `n`); `id` ≠ 0.
    #[inline(always)]
    fn new(id: u64, p: Vec3, n: Vec3) -> Key {
        Key {
            id,
            p: p.to_array().map(f32::to_bits),
            n: n.to_array().map(f32::to_bits),
        }
    }

    /// Whether this is [`Key::new`]`(id, p, n)`, compared against `p` and
    /// `n` where they are, in registers. A key built on the stack and
    /// compared as memory was read back in 16-byte pieces that straddled
    /// the 4- and 8-byte stores that built it, which the CPU does not
    /// forward: the memo's lookups were about 1 % of the lamp scenes'
    /// profiles.
    #[inline(always)]
    fn is(&self, id: u64, p: Vec3, n: Vec3) -> bool {
        let diff = |k: [u32; 3], v: Vec3| {
            (k[0] ^ v.x.to_bits()) | (k[1] ^ v.y.to_bits()) | (k[2] ^ v.z.to_bits())
        };
        (self.id ^ id) | u64::from(diff(self.p, p) | diff(self.n, n)) == 0
    }
}

/// Id of the sectors of triangle light `light`, whole or `clipped`.
#[inline(always)]
fn sector_id(light: u32, clipped: bool) -> u64 {
    (u64::from(light) + 1) << 1 | u64::from(clipped)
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
    /// Id: the left child + 1.
    bvh_key: [Key; BVH_SLOTS],
    bvh_value: [(f32, f32); BVH_SLOTS],
    /// Id: the node + 1.
    four_key: [Key; BVH_SLOTS],
    four_value: [Vec4; BVH_SLOTS],
    /// Id: [`sector_id`]; the direction is the sectors' normal.
    sector_key: [Key; SECTOR_SLOTS],
    sector_value: [Option<CosineSectors>; SECTOR_SLOTS],
    /// Id: the light + 1; the direction is the receiver's `ns`.
    cosine_key: [Key; COSINE_SLOTS],
    /// Whether that light is cosine-sampled from there: the hemisphere's
    /// normal and whether its sectors are clipped.
    cosine_value: [Option<(Vec3, bool)>; COSINE_SLOTS],
    /// Id: the node + 1; the direction is the receiver's `ns`.
    quad_key: [Key; QUAD_SLOTS],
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
            bvh_key: [Key::default(); BVH_SLOTS],
            bvh_value: [(0.0, 0.0); BVH_SLOTS],
            four_key: [Key::default(); BVH_SLOTS],
            four_value: [Vec4::ZERO; BVH_SLOTS],
            sector_key: [Key::default(); SECTOR_SLOTS],
            sector_value: [None; SECTOR_SLOTS],
            cosine_key: [Key::default(); COSINE_SLOTS],
            cosine_value: [None; COSINE_SLOTS],
            quad_key: [Key::default(); QUAD_SLOTS],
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
        self.bvh_key[slot]
            .is(l as u64 + 1, p, n)
            .then(|| self.bvh_value[slot])
    }

    /// Keeps `value` as those importances.
    #[inline]
    pub(crate) fn keep_child_importances(&mut self, l: usize, p: Vec3, n: Vec3, value: (f32, f32)) {
        let slot = l % BVH_SLOTS;
        self.bvh_key[slot] = Key::new(l as u64 + 1, p, n);
        self.bvh_value[slot] = value;
    }

    /// The kept importances of the four grandchildren of node `i` (a node
    /// that decides four ways), seen from (`p`, `n`), if any.
    #[inline]
    pub(crate) fn cached_grandchild_importances(&self, i: usize, p: Vec3, n: Vec3) -> Option<Vec4> {
        let slot = i % BVH_SLOTS;
        self.four_key[slot]
            .is(i as u64 + 1, p, n)
            .then(|| self.four_value[slot])
    }

    /// Keeps `value` as those importances.
    #[inline]
    pub(crate) fn keep_grandchild_importances(&mut self, i: usize, p: Vec3, n: Vec3, value: Vec4) {
        let slot = i % BVH_SLOTS;
        self.four_key[slot] = Key::new(i as u64 + 1, p, n);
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
        let (id, slot) = (sector_id(light, clipped), sector_slot(light, clipped));
        if !self.sector_key[slot].is(id, p, n) {
            self.sector_value[slot] = compute();
            self.sector_key[slot] = Key::new(id, p, n);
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
        let slot = light as usize % COSINE_SLOTS;
        self.cosine_key[slot]
            .is(u64::from(light) + 1, p, ns)
            .then(|| self.cosine_value[slot])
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
        self.cosine_key[slot] = Key::new(u64::from(light) + 1, p, ns);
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
        let (id, slot) = (u64::from(node) + 1, node as usize % QUAD_SLOTS);
        if !self.quad_key[slot].is(id, p, ns) {
            self.quad_value[slot] = compute();
            self.quad_key[slot] = Key::new(id, p, ns);
        }
        self.quad_value[slot].as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Key::is` is the equality of `Key::new`'s keys: true for the same
    /// id and bits, false when any one bit of the id, the point or the
    /// direction differs (−0 and +0 included: keys are bits, not values).
    #[test]
    fn key_is_equality_of_bits() {
        let (p, n) = (Vec3::new(0.5, -2.0, 3.25), Vec3::new(0.0, 0.6, -0.8));
        let key = Key::new(7, p, n);
        assert!(key.is(7, p, n));
        assert_eq!(key, Key::new(7, p, n));
        for bit in 0..64 {
            assert!(!key.is(7 ^ (1 << bit), p, n), "id bit {bit}");
        }
        let flip = |v: Vec3, axis: usize, bit: u32| {
            let mut a = v.to_array();
            a[axis] = f32::from_bits(a[axis].to_bits() ^ (1 << bit));
            Vec3::from_array(a)
        };
        for axis in 0..3 {
            for bit in 0..32 {
                assert!(!key.is(7, flip(p, axis, bit), n), "p[{axis}] bit {bit}");
                assert!(!key.is(7, p, flip(n, axis, bit)), "n[{axis}] bit {bit}");
            }
        }
        // An empty slot matches no id a table uses (all are ≥ 1).
        assert!(!Key::default().is(1, Vec3::ZERO, Vec3::ZERO));
    }
}
