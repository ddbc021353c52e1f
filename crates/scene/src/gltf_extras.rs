//! glTF material and vertex inputs beyond the metallic-roughness factors:
//! `normalTexture`, `alphaMode`/`alphaCutoff`, and the per-vertex `TANGENT`
//! (or MikkTSpace tangents where it is absent), `TEXCOORD_1` and `COLOR_0`
//! (SCENES.md, Materials). A child module of the glTF loader.

use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};

use super::Loader;
use crate::SceneError;
use crate::texture::{AlphaMode, MaterialMaps};

/// `KHR_texture_transform` of a texture-info JSON object (offset, rotation,
/// scale, texCoord), for info types whose accessor the gltf crate lacks.
#[allow(clippy::type_complexity)]
fn transform_of(ext: Option<&gltf::json::Value>) -> Option<([f32; 2], f32, [f32; 2], Option<u32>)> {
    let v = ext?;
    let pair = |key: &str, default: [f32; 2]| -> [f32; 2] {
        v.get(key)
            .and_then(|a| a.as_array())
            .filter(|a| a.len() == 2)
            .map_or(default, |a| {
                [
                    a[0].as_f64().unwrap_or(default[0] as f64) as f32,
                    a[1].as_f64().unwrap_or(default[1] as f64) as f32,
                ]
            })
    };
    let rotation = v.get("rotation").and_then(|r| r.as_f64()).unwrap_or(0.0) as f32;
    let tex_coord = v
        .get("texCoord")
        .and_then(|t| t.as_u64())
        .map(|t| t.min(u32::MAX as u64) as u32);
    Some((
        pair("offset", [0.0, 0.0]),
        rotation,
        pair("scale", [1.0, 1.0]),
        tex_coord,
    ))
}

/// MikkTSpace over one primitive (object space), with v flipped to the
/// OpenGL convention Blender uses (glTF's v points down), so the tangent
/// frame matches Blender's and the glTF normal-map convention (+Y up).
struct Mikk<'a> {
    pos: &'a [f32],
    normals: Option<&'a [f32]>,
    uvs: &'a [f32],
    indices: &'a [u32],
    out: Vec<Vec4>,
}

impl Mikk<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.indices[3 * face + vert] as usize
    }
    fn p(&self, i: usize) -> Vec3 {
        Vec3::new(self.pos[3 * i], self.pos[3 * i + 1], self.pos[3 * i + 2])
    }
}

impl mikktspace::Geometry for Mikk<'_> {
    fn num_faces(&self) -> usize {
        self.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.p(self.vertex(face, vert)).to_array()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        let i = self.vertex(face, vert);
        match self.normals {
            Some(n) => [n[3 * i], n[3 * i + 1], n[3 * i + 2]],
            None => {
                // Flat shading (glTF: no NORMAL means flat normals).
                let [a, b, c] = [0, 1, 2].map(|k| self.p(self.vertex(face, k)));
                (b - a).cross(c - a).normalize_or_zero().to_array()
            }
        }
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let i = self.vertex(face, vert);
        [self.uvs[2 * i], 1.0 - self.uvs[2 * i + 1]]
    }
    fn set_tangent_encoded(&mut self, t: [f32; 4], face: usize, vert: usize) {
        let i = self.vertex(face, vert);
        self.out[i] = Vec4::from_array(t);
    }
}

/// MikkTSpace tangents (object space, w = handedness) per vertex of one
/// primitive; zero where the algorithm gives none.
pub(crate) fn mikktspace_tangents(
    pos: &[f32],
    normals: Option<&[f32]>,
    uvs: &[f32],
    indices: &[u32],
) -> Vec<Vec4> {
    let nv = pos.len() / 3;
    let tris = indices.len() / 3 * 3;
    let mut m = Mikk {
        pos,
        normals,
        uvs,
        indices: &indices[..tris],
        out: vec![Vec4::ZERO; nv],
    };
    if tris == 0 || uvs.len() / 2 != nv || !mikktspace::generate_tangents(&mut m) {
        return vec![Vec4::ZERO; nv];
    }
    m.out
        .into_iter()
        .map(|t| if t.is_finite() { t } else { Vec4::ZERO })
        .collect()
}

impl Loader<'_> {
    /// Normal texture and alpha of material `m` into `maps`.
    pub(super) fn material_extras(
        &mut self,
        m: &gltf::Material,
        name: &str,
        base_alpha: f32,
        maps: &mut MaterialMaps,
    ) {
        if let Some(nt) = m.normal_texture() {
            let xf = transform_of(nt.extension_value("KHR_texture_transform"));
            let scale = nt.scale();
            maps.normal =
                self.tex_ref_parts(nt.texture(), nt.tex_coord(), xf, name, "normal", false);
            maps.normal_scale = if scale.is_finite() { scale } else { 1.0 };
        }
        let alpha_factor = if base_alpha.is_finite() {
            base_alpha.clamp(0.0, 1.0)
        } else {
            1.0
        };
        maps.alpha_mode = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => {
                let c = m.alpha_cutoff().unwrap_or(0.5);
                AlphaMode::Mask(if c.is_finite() { c } else { 0.5 })
            }
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        };
        if maps.alpha_mode != AlphaMode::Opaque {
            maps.alpha_factor = alpha_factor;
            maps.opacity = maps.base_color;
        }
    }

    /// Per-vertex TANGENT (or MikkTSpace where the material has a normal
    /// map and the primitive no TANGENT), TEXCOORD_1 and COLOR_0 of one
    /// primitive whose `nv` vertices were just appended at `vbase`
    /// (`pos`, `normals`, `uvs` in object space; `m` the node's transform).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn vertex_extras(
        &mut self,
        prim: &gltf::Primitive,
        mesh_name: &str,
        material: u32,
        pos: &[f32],
        normals: Option<&[f32]>,
        uvs: Option<&[f32]>,
        indices: &[u32],
        m: &Mat4,
    ) -> Result<(), SceneError> {
        let nv = pos.len() / 3;
        let what = |s: &str| format!("mesh '{mesh_name}' primitive {}: {s}", prim.index());
        let needs_tangents = self
            .parts
            .maps
            .get(material as usize)
            .is_some_and(|mm| mm.normal.is_some());
        let tangents = match prim.get(&gltf::Semantic::Tangents) {
            Some(a) => {
                let t = self.read_floats(&a, 4, "TANGENT")?;
                if t.len() / 4 != nv {
                    return Err(self.err(what("attribute counts differ")));
                }
                Some(
                    t.chunks_exact(4)
                        .map(|c| Vec4::new(c[0], c[1], c[2], c[3]))
                        .collect::<Vec<_>>(),
                )
            }
            None if needs_tangents => match uvs {
                Some(uv) => Some(mikktspace_tangents(pos, normals, uv, indices)),
                None => {
                    self.warn(what(
                        "normal map without TEXCOORD or TANGENT: no tangent frame, map ignored",
                    ));
                    None
                }
            },
            None => None,
        };
        let read_opt =
            |l: &mut Self, sem: gltf::Semantic, n: usize, label: &str| match prim.get(&sem) {
                Some(a) => {
                    let v = l.read_floats(&a, n, label)?;
                    if v.len() / n != nv {
                        return Err(l.err(what("attribute counts differ")));
                    }
                    Ok(Some(v))
                }
                None => Ok(None),
            };
        let uv1 = read_opt(self, gltf::Semantic::TexCoords(1), 2, "TEXCOORD_1")?;
        let colors = match prim.get(&gltf::Semantic::Colors(0)) {
            Some(a) => {
                let n = match a.dimensions() {
                    gltf::accessor::Dimensions::Vec3 => 3,
                    _ => 4,
                };
                read_opt(self, gltf::Semantic::Colors(0), n, "COLOR_0")?.map(|v| {
                    v.chunks_exact(n)
                        .map(|c| {
                            let a = if n == 4 { c[3] } else { 1.0 };
                            let c = Vec4::new(c[0], c[1], c[2], a);
                            if c.is_finite() {
                                c.clamp(Vec4::ZERO, Vec4::ONE)
                            } else {
                                Vec4::ONE
                            }
                        })
                        .collect::<Vec<_>>()
                })
            }
            None => None,
        };
        let attrs = &mut self.parts.mesh.attributes;
        let n_total = self.parts.mesh.positions.len();
        let vbase = n_total - nv;
        if let Some(t) = tangents {
            let lin = Mat3::from_mat4(*m);
            let sign = if lin.determinant() < 0.0 { -1.0 } else { 1.0 };
            attrs.tangents.resize(vbase, Vec4::ZERO);
            attrs.tangents.extend(t.into_iter().map(|t| {
                let d = (lin * t.truncate()).normalize_or_zero();
                if d == Vec3::ZERO || !d.is_finite() {
                    Vec4::ZERO
                } else {
                    d.extend(if t.w < 0.0 { -sign } else { sign })
                }
            }));
        }
        if let Some(uv) = uv1 {
            attrs.uvs1.resize(vbase, Vec2::ZERO);
            attrs.uvs1.extend(uv.chunks_exact(2).map(|c| {
                let v = Vec2::new(c[0], c[1]);
                if v.is_finite() { v } else { Vec2::ZERO }
            }));
        }
        if let Some(c) = colors {
            attrs.colors.resize(vbase, Vec4::ONE);
            attrs.colors.extend(c);
        }
        attrs.pad_to(n_total);
        Ok(())
    }
}
