//! Per-hit material inputs: the BSDF after textures (base colour × its
//! texture × `COLOR_0`, metallic-roughness texture, each texture's UV set
//! and transform), the normal-mapped shading normal, and alpha (MASK cuts
//! the surface out, BLEND keeps it with probability alpha) through the
//! BVH's hit filter (SCENES.md, Materials).

use glam::{Vec2, Vec3, Vec4};
use lumis_geometry::{Hit, Ray, SurfaceInteraction, VertexAttributes};
use lumis_materials::{Bsdf, Rgb};

use crate::Scene;
use crate::texture::{AlphaMode, MaterialMaps, TexRef};

/// A uniform number in [0, 1) from a ray and a triangle: the same for the
/// same (ray, triangle), so stochastic transparency is deterministic.
#[inline]
pub fn alpha_hash(ray: &Ray, prim: u32) -> f32 {
    let mut h: u64 = 0x9E37_79B9_7F4A_7C15 ^ prim as u64;
    for x in [
        ray.origin.x,
        ray.origin.y,
        ray.origin.z,
        ray.dir.x,
        ray.dir.y,
        ray.dir.z,
    ] {
        h ^= x.to_bits() as u64;
        // splitmix64 finaliser
        h = h.wrapping_add(0x9E37_79B9_7F4A_7C15);
        h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 31;
    }
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

impl Scene {
    #[inline]
    fn maps_of(&self, material: u32) -> Option<&MaterialMaps> {
        let mi = (material as usize).min(self.materials.len() - 1);
        self.maps.get(mi)
    }

    /// The texture coordinates of UV set `set` at `si`.
    #[inline]
    fn uv_set(&self, si: &SurfaceInteraction, set: u8) -> Vec2 {
        if set == 0 {
            return si.uv;
        }
        let t = self.mesh.triangles[si.prim as usize];
        VertexAttributes::lerp(&self.mesh.attributes.uvs1, t, si.b).unwrap_or(Vec2::ZERO)
    }

    /// The texel of a texture reference at `si` (its UV set and transform).
    #[inline]
    pub(crate) fn texel_at(&self, r: Option<TexRef>, si: &SurfaceInteraction) -> Option<Rgb> {
        let r = r?;
        let uv = r.transform.apply(self.uv_set(si, r.set));
        Some(self.textures.get(r.texture as usize)?.sample(uv))
    }

    /// COLOR_0 at `si`, if the mesh has it.
    #[inline]
    fn vertex_color(&self, si: &SurfaceInteraction) -> Option<Vec4> {
        let c = &self.mesh.attributes.colors;
        if c.is_empty() {
            return None;
        }
        VertexAttributes::lerp(c, self.mesh.triangles[si.prim as usize], si.b)
    }

    /// The BSDF and the shading normal at a hit: textures applied (base
    /// colour × texture × COLOR_0, metallic-roughness), and the normal map
    /// (tangent space, `scale`) bending the interpolated normal. The normal
    /// is not flipped to any side: the path loop applies its rule (a
    /// direction on different sides of ng and ns carries no light) to it.
    #[inline]
    pub fn shading(&self, si: &SurfaceInteraction) -> (Bsdf, Vec3) {
        let mi = (si.material as usize).min(self.materials.len() - 1);
        let m = &self.materials[mi];
        let color = self.vertex_color(si);
        let Some(maps) = self.maps.get(mi) else {
            let mut bsdf = match m
                .base_color_texture
                .and_then(|t| self.textures.get(t as usize))
            {
                Some(tex) => m.bsdf.with_base_color(tex.sample(si.uv)),
                None => m.bsdf,
            };
            if let Some(c) = color {
                bsdf = bsdf.with_base_color(c.truncate());
            }
            return (bsdf, si.ns);
        };
        let mut bsdf = m.bsdf;
        if let Some(texel) = self.texel_at(maps.base_color, si) {
            bsdf = bsdf.with_base_color(texel);
        }
        if let Some(c) = color {
            bsdf = bsdf.with_base_color(c.truncate());
        }
        if let Bsdf::MetallicRoughness(p) = &mut bsdf
            && let Some(mr) = self.texel_at(maps.metallic_roughness, si)
        {
            p.metallic = (p.metallic * mr.z).clamp(0.0, 1.0);
            p.roughness = (p.roughness * mr.y).clamp(0.0, 1.0);
        }
        let ns = match maps.normal {
            Some(_) => self.mapped_normal(si, maps).unwrap_or(si.ns),
            None => si.ns,
        };
        (bsdf, ns)
    }

    /// The normal-mapped shading normal (None: no tangent frame or texel).
    #[inline]
    fn mapped_normal(&self, si: &SurfaceInteraction, maps: &MaterialMaps) -> Option<Vec3> {
        let tri = self.mesh.triangles[si.prim as usize];
        let t4 = VertexAttributes::lerp(&self.mesh.attributes.tangents, tri, si.b)?;
        let n = si.ns;
        let t = t4.truncate();
        let t = (t - n * n.dot(t)).try_normalize()?;
        let w = if t4.w < 0.0 { -1.0 } else { 1.0 };
        let b = w * n.cross(t);
        let c = self.texel_at(maps.normal, si)? * 2.0 - Vec3::ONE;
        let c = Vec3::new(c.x * maps.normal_scale, c.y * maps.normal_scale, c.z);
        let out = (t * c.x + b * c.y + n * c.z).try_normalize()?;
        out.is_finite().then_some(out)
    }

    /// Alpha at barycentrics `b` of triangle `prim`: the material's factor ×
    /// its opacity texture × COLOR_0's alpha.
    pub fn alpha_at(&self, prim: u32, b: Vec3) -> f32 {
        let material = self.mesh.material.get(prim as usize).copied().unwrap_or(0);
        let Some(maps) = self.maps_of(material) else {
            return 1.0;
        };
        let tri = self.mesh.triangles[prim as usize];
        let mut a = maps.alpha_factor;
        if let Some(r) = maps.opacity
            && let Some(tex) = self.textures.get(r.texture as usize)
        {
            let uv = if r.set == 0 {
                VertexAttributes::lerp(&self.mesh.uvs, tri, b)
            } else {
                VertexAttributes::lerp(&self.mesh.attributes.uvs1, tri, b)
            }
            .unwrap_or(Vec2::ZERO);
            a *= tex.sample_opacity(r.transform.apply(uv));
        }
        if let Some(c) = VertexAttributes::lerp(&self.mesh.attributes.colors, tri, b) {
            a *= c.w;
        }
        a
    }

    /// Whether the surface is there for `ray` at `hit` (alpha modes; true for
    /// opaque materials).
    #[inline]
    pub fn surface_present(&self, ray: &Ray, hit: &Hit) -> bool {
        let material = self
            .mesh
            .material
            .get(hit.prim as usize)
            .copied()
            .unwrap_or(0);
        let Some(maps) = self.maps_of(material) else {
            return true;
        };
        let b = hit.barycentrics();
        match maps.alpha_mode {
            AlphaMode::Opaque => true,
            AlphaMode::Mask(cutoff) => self.alpha_at(hit.prim, b) >= cutoff,
            AlphaMode::Blend => alpha_hash(ray, hit.prim) < self.alpha_at(hit.prim, b),
        }
    }

    /// The closest surface the ray reaches (alpha cut-outs and stochastic
    /// transparency passed through).
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.intersect_with_vertices(ray).map(|(h, _)| h)
    }

    /// [`Scene::intersect`] with the hit triangle's vertex indices (see
    /// `Accel::intersect_filtered_with_vertices`).
    #[inline]
    pub fn intersect_with_vertices(&self, ray: &Ray) -> Option<(Hit, [u32; 3])> {
        self.accel
            .intersect_filtered_with_vertices(ray, &|h| self.surface_present(ray, &h))
    }

    /// Whether anything blocks the ray (alpha as for [`Scene::intersect`]).
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.accel
            .occluded_filtered(ray, &|h| self.surface_present(ray, &h))
    }

    /// Marks the triangles of materials with an alpha mode for the BVH's hit
    /// filter (opaque scenes mark none and pay nothing).
    pub(crate) fn set_alpha_filter(&mut self) {
        let alpha: Vec<bool> = (0..self.materials.len())
            .map(|i| {
                self.maps
                    .get(i)
                    .is_some_and(|m| m.alpha_mode != AlphaMode::Opaque)
            })
            .collect();
        if !alpha.iter().any(|&a| a) {
            return;
        }
        let mask: Vec<bool> = self
            .mesh
            .material
            .iter()
            .map(|&m| alpha[(m as usize).min(alpha.len() - 1)])
            .collect();
        self.accel.set_filter_mask(&mask);
    }
}
