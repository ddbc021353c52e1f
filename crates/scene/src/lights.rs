//! Light selection over emissive triangles, proportional to radiant power.
//!
//! Every emitter is a triangle whose material has a non-zero emission L_e
//! (radiance, the same on both sides). Its radiant power is
//! Φ = π · A · 2 · lum(L_e), lum = 0.2126 R + 0.7152 G + 0.0722 B
//! (SCENES.md, "Lights": π·A·L for a Lambertian emitter of area A, doubled for the
//! two sides). A light sample is drawn in three steps, as in the seed text:
//!
//! 1. an emissive object (mesh instance / OBJ group) with p_obj = Φ_obj / Φ_total;
//! 2. a triangle in it, p_tri = Φ_tri / Φ_obj;
//! 3. a uniform point on the triangle (parallelogram method), density 1/A.
//!
//! Steps 1 and 2 are one exact draw from a single alias table over all
//! emissive triangles weighted by Φ_tri (same law, p_obj · p_tri =
//! Φ_tri / Φ_total): two chained one-`f32` draws were not exact for large
//! tables. The area density of the point is therefore
//! p_A = p_obj · p_tri / A = Φ_tri / (Φ_total · A) = 2π·lum(L_e) / Φ_total,
//! which [`LightSampler::pdf_area`] returns for any triangle so that MIS can
//! weight a BSDF-sampled hit on an emitter. Triangles with Φ = 0 (zero area or
//! black emission) are in no table and have density 0.

use glam::{Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_materials::{Material, Rgb};
use lumis_sampling::alias::AliasTable;
use lumis_sampling::triangle::sample_triangle;

/// Rec. 709 luminance of a linear RGB colour.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Radiant power Φ = π · A · 2 · lum(L_e) of a two-sided emitting triangle of
/// area `area` and radiance `le`, in f64. Negative or non-finite results are 0.
#[inline]
pub fn triangle_power(area: f32, le: Rgb) -> f64 {
    let phi = std::f64::consts::PI * area as f64 * 2.0 * luminance(le) as f64;
    if phi.is_finite() && phi > 0.0 {
        phi
    } else {
        0.0
    }
}

/// A point sampled on an emitter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Point on the light, world space.
    pub p: Vec3,
    /// Conservative absolute error bound of `p` (for robust ray spawning).
    pub p_error: Vec3,
    /// Unit geometric normal of the triangle (emission is two-sided).
    pub n: Vec3,
    /// The emitting triangle; its radiance is the emission of its material.
    pub prim: u32,
    /// Density of `p` with respect to area, p_obj · p_tri / A.
    pub pdf_area: f32,
}

/// One emissive object: its triangles and the alias table over them.
#[derive(Clone, Debug)]
struct EmissiveObject {
    /// Mesh object id (index into `TriangleMesh::object_names`).
    object: u32,
    /// Emissive triangles of the object with Φ > 0.
    prims: Vec<u32>,
    /// Σ Φ over `prims`.
    power: f64,
}

/// Power-proportional emitter sampler (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct LightSampler {
    objects: Vec<EmissiveObject>,
    /// Alias table over every emissive triangle (objects in order) weighted
    /// by Φ; `None` without emitters.
    table: Option<AliasTable>,
    /// The triangle of each table entry.
    table_prims: Vec<u32>,
    /// Unit geometric normal of each of `table_prims` (`TriangleMesh::point_on`'s,
    /// cached: it does not depend on the sampled point).
    table_normals: Vec<Vec3>,
    /// Per triangle of the mesh: its area density p_A (0 for non-emitters).
    prim_pdf: Vec<f32>,
    total_power: f64,
    num_emissive_triangles: usize,
}

impl LightSampler {
    /// An empty sampler: `sample` returns `None`, every `pdf_area` is 0.
    pub fn empty() -> LightSampler {
        LightSampler::default()
    }

    /// Build both levels of alias tables once, from the emission of each
    /// triangle's material. Triangles whose material index is out of range
    /// count as non-emitting.
    pub fn build(mesh: &TriangleMesh, materials: &[Material]) -> LightSampler {
        let n = mesh.triangles.len();
        // Group emissive triangles by object, keeping the objects in first-seen order.
        let mut by_object: Vec<(u32, Vec<u32>, Vec<f64>)> = Vec::new();
        let mut slot_of_object: std::collections::HashMap<u32, usize> =
            std::collections::HashMap::new();
        for prim in 0..n {
            let Some(m) = materials.get(mesh.material[prim] as usize) else {
                continue;
            };
            if m.emission == Vec3::ZERO {
                continue;
            }
            let phi = triangle_power(mesh.area(prim as u32), m.emission);
            if phi <= 0.0 {
                continue;
            }
            let object = mesh.object.get(prim).copied().unwrap_or(0);
            let slot = *slot_of_object.entry(object).or_insert_with(|| {
                by_object.push((object, Vec::new(), Vec::new()));
                by_object.len() - 1
            });
            by_object[slot].1.push(prim as u32);
            by_object[slot].2.push(phi);
        }

        let mut objects = Vec::with_capacity(by_object.len());
        let mut table_prims = Vec::new();
        let mut table_weights = Vec::new();
        for (object, prims, weights) in by_object {
            let power = weights.iter().sum();
            table_prims.extend_from_slice(&prims);
            table_weights.extend_from_slice(&weights);
            objects.push(EmissiveObject {
                object,
                prims,
                power,
            });
        }
        let table_normals = table_prims
            .iter()
            .map(|&prim| mesh.point_on(prim, Vec3::X).2)
            .collect();
        // Weights are positive and finite, so construction cannot fail
        // (`None` without emitters).
        let table = AliasTable::new(&table_weights).ok();
        let total_power: f64 = objects.iter().map(|o| o.power).sum();

        let mut prim_pdf = vec![0.0f32; n];
        let mut num_emissive_triangles = 0;
        if let Some(table) = &table {
            for (k, &prim) in table_prims.iter().enumerate() {
                // The table's exact selection probability (= Φ_tri/Φ_total to
                // within 2^-32 of a column), over the area.
                let pdf = table.pdf_f64(k) / mesh.area(prim) as f64;
                prim_pdf[prim as usize] = if pdf.is_finite() { pdf as f32 } else { 0.0 };
                num_emissive_triangles += 1;
            }
        }
        LightSampler {
            objects,
            table,
            table_prims,
            table_normals,
            prim_pdf,
            total_power,
            num_emissive_triangles,
        }
    }

    /// Sample a point on an emitter: `u_light` selects the triangle (object and
    /// triangle in one exact alias draw), `u_point` a uniform point on it. `None` when the scene has no
    /// emitter (or `mesh` is not the mesh the sampler was built from).
    ///
    /// The returned `pdf_area` equals [`LightSampler::pdf_area`]`(prim)`.
    #[inline]
    pub fn sample(&self, mesh: &TriangleMesh, u_light: Vec2, u_point: Vec2) -> Option<LightSample> {
        let k = self.table.as_ref()?.sample(u_light.x, u_light.y);
        let prim = *self.table_prims.get(k)?;
        let n = *self.table_normals.get(k)?;
        if prim as usize >= mesh.triangles.len() {
            return None;
        }
        let pdf_area = self.prim_pdf[prim as usize];
        if pdf_area.is_nan() || pdf_area <= 0.0 {
            return None;
        }
        let [p0, p1, p2] = mesh.vertices(prim);
        let (_, bary) = sample_triangle(p0, p1, p2, u_point);
        // Same as `mesh.point_on(prim, bary)`, with the cached normal.
        let (p, p_error) = mesh.point_and_error(prim, bary);
        Some(LightSample {
            p,
            p_error,
            n,
            prim,
            pdf_area,
        })
    }

    /// Area density with which [`LightSampler::sample`] picks a point on
    /// triangle `prim`: p_obj · p_tri / A, 0 for non-emitting or zero-power triangles.
    #[inline]
    pub fn pdf_area(&self, prim: u32) -> f32 {
        self.prim_pdf.get(prim as usize).copied().unwrap_or(0.0)
    }

    /// No emitter at all.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.table.is_none()
    }

    /// Σ Φ over every emissive triangle (W).
    pub fn total_power(&self) -> f64 {
        self.total_power
    }

    /// Number of emissive objects (with Φ > 0).
    pub fn num_objects(&self) -> usize {
        self.objects.len()
    }

    /// Number of emissive triangles with Φ > 0.
    pub fn num_emissive_triangles(&self) -> usize {
        self.num_emissive_triangles
    }

    /// The emissive objects as (mesh object id, power Φ_obj, triangle count).
    pub fn objects(&self) -> impl Iterator<Item = (u32, f64, usize)> + '_ {
        self.objects
            .iter()
            .map(|o| (o.object, o.power, o.prims.len()))
    }
}
