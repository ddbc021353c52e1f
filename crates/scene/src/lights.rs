//! Light selection over emissive triangles, proportional to radiant power.
//!
//! Every emitter is a triangle whose material has a non-zero emission L_e
//! (radiance, the same on both sides). Its radiant power is
//! Φ = π · A · 2 · lum(L_e), lum = 0.2126 R + 0.7152 G + 0.0722 B
//! (SCENES.md, "Lights": π·A·L for a Lambertian emitter of area A, doubled for the
//! two sides). A light sample is drawn in three steps, as in the seed text:
//!
//! 1. an emissive object (mesh instance / OBJ group) from an alias table over
//!    the objects weighted by their total power, p_obj = Φ_obj / Φ_total;
//! 2. a triangle in it from that object's alias table, p_tri = Φ_tri / Φ_obj;
//! 3. a uniform point on the triangle (parallelogram method), density 1/A.
//!
//! The area density of the point is therefore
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
    /// Emissive triangles of the object with Φ > 0, in the table's order.
    prims: Vec<u32>,
    /// Unit geometric normal of each of `prims` (`TriangleMesh::point_on`'s,
    /// cached: it does not depend on the sampled point).
    normals: Vec<Vec3>,
    /// Alias table over `prims` weighted by Φ.
    table: AliasTable,
    /// Σ Φ over `prims`.
    power: f64,
}

/// Power-proportional emitter sampler (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct LightSampler {
    objects: Vec<EmissiveObject>,
    /// Alias table over `objects` weighted by their power; `None` without emitters.
    object_table: Option<AliasTable>,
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
        for (object, prims, weights) in by_object {
            // Weights are positive and finite, so construction cannot fail; skip the
            // object defensively if it does rather than panic.
            let Ok(table) = AliasTable::new(&weights) else {
                continue;
            };
            let power = weights.iter().sum();
            let normals = prims
                .iter()
                .map(|&prim| mesh.point_on(prim, Vec3::X).2)
                .collect();
            objects.push(EmissiveObject {
                object,
                prims,
                normals,
                table,
                power,
            });
        }
        let object_weights: Vec<f64> = objects.iter().map(|o| o.power).collect();
        let object_table = if objects.is_empty() {
            None
        } else {
            AliasTable::new(&object_weights).ok()
        };
        let total_power: f64 = object_weights.iter().sum();

        let mut prim_pdf = vec![0.0f32; n];
        let mut num_emissive_triangles = 0;
        if object_table.is_some() && total_power > 0.0 {
            for o in &objects {
                let p_obj = o.power / total_power;
                for &prim in &o.prims {
                    let area = mesh.area(prim) as f64;
                    let phi = triangle_power(
                        mesh.area(prim),
                        materials[mesh.material[prim as usize] as usize].emission,
                    );
                    let p_tri = phi / o.power;
                    let pdf = p_obj * p_tri / area;
                    prim_pdf[prim as usize] = if pdf.is_finite() { pdf as f32 } else { 0.0 };
                    num_emissive_triangles += 1;
                }
            }
        }
        LightSampler {
            objects,
            object_table,
            prim_pdf,
            total_power,
            num_emissive_triangles,
        }
    }

    /// Sample a point on an emitter: `u_light.x` selects the object through the
    /// object alias table, `u_light.y` the triangle through the object's table,
    /// `u_point` a uniform point on the triangle. `None` when the scene has no
    /// emitter (or `mesh` is not the mesh the sampler was built from).
    ///
    /// The returned `pdf_area` equals [`LightSampler::pdf_area`]`(prim)`.
    #[inline]
    pub fn sample(&self, mesh: &TriangleMesh, u_light: Vec2, u_point: Vec2) -> Option<LightSample> {
        let table = self.object_table.as_ref()?;
        let obj = self.objects.get(table.sample_one(u_light.x))?;
        let k = obj.table.sample_one(u_light.y);
        let prim = *obj.prims.get(k)?;
        let n = *obj.normals.get(k)?;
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
        self.object_table.is_none()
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
