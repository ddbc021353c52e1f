//! The seed's light selection, proportional to radiant power (moved here from
//! `lumis-scene`, behaviour unchanged).
//!
//! Every emissive triangle's radiant power is
//! Φ = π · A · 2 · lum(L_e), lum = 0.2126 R + 0.7152 G + 0.0722 B
//! (SCENES.md, "Lights": π·A·L for a Lambertian emitter of area A, doubled for
//! the two sides). A light is selected in two steps, as in the seed text:
//!
//! 1. a group — an emissive object (mesh instance / OBJ group), or a single
//!    non-triangle light — from an alias table over the groups weighted by
//!    their total power, p_grp = Φ_grp / Φ_total, with `u.x`;
//! 2. a light in it from that group's alias table, p_in = Φ / Φ_grp, with `u.y`.
//!
//! The selection probability is p_grp · p_in = Φ / Φ_total (to rounding),
//! stored per light ([`PowerSelector::pmf`]). Lights with Φ = 0 (zero-area or
//! black triangles) are in no table and have probability 0.

use glam::Vec2;
use lumis_sampling::alias::AliasTable;

/// One group of lights (an emissive object): its lights and the alias table over them.
#[derive(Clone, Debug)]
pub(crate) struct Group {
    /// Group key (mesh object id for triangles; see [`PowerSelector::build`]).
    pub key: u64,
    /// Light indices (into the light list) with Φ > 0, in the table's order.
    pub lights: Vec<u32>,
    /// Alias table over `lights` weighted by Φ.
    table: AliasTable,
    /// Σ Φ over `lights`.
    pub power: f64,
}

/// Two-level power-proportional selection (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct PowerSelector {
    pub(crate) groups: Vec<Group>,
    /// Alias table over `groups` weighted by their power; `None` without lights.
    group_table: Option<AliasTable>,
    /// Per light: its selection probability p_grp · p_in (0 for Φ = 0), in f64.
    pmf: Vec<f64>,
    total_power: f64,
}

impl PowerSelector {
    /// Build both levels of alias tables from `(group key, power)` per light
    /// (index = light index). Groups keep their first-seen order; lights with
    /// a power that is not positive and finite are left out.
    pub fn build(lights: &[(u64, f64)]) -> PowerSelector {
        let mut by_group: Vec<(u64, Vec<u32>, Vec<f64>)> = Vec::new();
        let mut slot_of_group: std::collections::HashMap<u64, usize> =
            std::collections::HashMap::new();
        for (i, &(key, phi)) in lights.iter().enumerate() {
            if !(phi > 0.0 && phi.is_finite()) {
                continue;
            }
            let slot = *slot_of_group.entry(key).or_insert_with(|| {
                by_group.push((key, Vec::new(), Vec::new()));
                by_group.len() - 1
            });
            by_group[slot].1.push(i as u32);
            by_group[slot].2.push(phi);
        }
        let mut groups = Vec::with_capacity(by_group.len());
        for (key, members, weights) in by_group {
            // Weights are positive and finite, so construction cannot fail; skip the
            // group defensively if it does rather than panic.
            let Ok(table) = AliasTable::new(&weights) else {
                continue;
            };
            let power = weights.iter().sum();
            groups.push(Group {
                key,
                lights: members,
                table,
                power,
            });
        }
        let group_weights: Vec<f64> = groups.iter().map(|g| g.power).collect();
        let group_table = if groups.is_empty() {
            None
        } else {
            AliasTable::new(&group_weights).ok()
        };
        let total_power: f64 = group_weights.iter().sum();
        let mut pmf = vec![0.0f64; lights.len()];
        if group_table.is_some() && total_power > 0.0 {
            for g in &groups {
                let p_grp = g.power / total_power;
                for &l in &g.lights {
                    let p_in = lights[l as usize].1 / g.power;
                    pmf[l as usize] = p_grp * p_in;
                }
            }
        }
        PowerSelector {
            groups,
            group_table,
            pmf,
            total_power,
        }
    }

    /// Select a light: `u.x` picks the group, `u.y` the light in it. `None`
    /// without lights.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<u32> {
        let table = self.group_table.as_ref()?;
        let g = self.groups.get(table.sample_one(u.x))?;
        g.lights.get(g.table.sample_one(u.y)).copied()
    }

    /// Probability with which [`PowerSelector::sample`] returns light `light`
    /// (Φ / Φ_total to rounding; 0 for Φ = 0 or out of range).
    #[inline]
    pub fn pmf(&self, light: u32) -> f64 {
        self.pmf.get(light as usize).copied().unwrap_or(0.0)
    }

    /// Σ Φ over every selectable light.
    pub fn total_power(&self) -> f64 {
        self.total_power
    }

    /// No selectable light.
    pub fn is_empty(&self) -> bool {
        self.group_table.is_none()
    }
}
