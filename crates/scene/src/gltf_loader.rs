//! glTF 2.0 loading (`.gltf` with external or data-URI buffers, `.glb`).
//!
//! The document is parsed and validated by the `gltf` crate, but buffers,
//! images and accessors are read here: every accessor range is checked
//! against the real length of its buffer before anything is read, and every
//! allocation is bounded by data that actually exists, so a malformed or
//! hostile file gives a [`SceneError`], never a panic or a huge allocation.
//!
//! Mapping (SCENES.md):
//! * geometry: every TRIANGLES primitive of every mesh instance of the default
//!   scene (or the first; or all root nodes when there is no scene), placed by
//!   the node hierarchy; other modes are skipped with a warning naming the mesh;
//!   one mesh object per mesh instance (node);
//! * materials: the glTF metallic-roughness BSDF of SCENES.md
//!   ([`lumis_materials::MetallicRoughness`]: metallic, roughness,
//!   `KHR_materials_ior` (1.5), `KHR_materials_specular` (factor 1 and
//!   colour white when absent), `KHR_materials_transmission`, smooth or
//!   rough); where it reduces exactly to an older model that model is used:
//!   metallic 0, transmission 0 and `specularFactor` 0 → Lambertian with
//!   albedo = base colour; metallic 1 → GGX conductor, F0 = base colour,
//!   α = roughness²; metallic 0, transmission 1, roughness 0 → smooth
//!   dielectric. The base-colour texture (sRGB, TEXCOORD_0) multiplies the
//!   base colour;
//! * emission = `emissiveFactor` × `emissiveStrength` (1) × the mean of the
//!   emissive texture: emissive textures are approximated by their mean colour
//!   (with a warning) so that an emitter's radiance is constant per material, as
//!   the light sampler's power weights assume;
//! * primitives without a material get glTF's default material
//!   (base colour 1, metallic 1, roughness 1 → a rough white conductor);
//! * camera: the perspective camera of the lowest-index node (or the one named
//!   by [`LoadOptions::camera`], matched against node and camera names);
//! * `KHR_lights_punctual`: one warning, lights ignored.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec2, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use lumis_materials::{Bsdf, Material};

use crate::parts::{
    ColourKind, MAX_RADIANCE, MAX_TRIANGLES, MAX_VERTICES, Parts, sanitize_colour, sanitize_scalar,
};
use crate::texture::{MaterialMaps, TexRef, UvTransform, Wrap};
use crate::{Camera, LoadOptions, SceneError, Texture};

#[path = "gltf_extras.rs"]
mod extras;

/// Extensions whose presence in `extensionsRequired` we accept.
const SUPPORTED_REQUIRED: &[&str] = &[
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_lights_punctual",
    "KHR_lights_punctual",
    "KHR_mesh_quantization",
    "KHR_texture_transform",
];

/// Extensions lumis models (others in `extensionsUsed`: one warning each).
const MODELLED_EXTENSIONS: &[&str] = &[
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_lights_punctual",
    "KHR_mesh_quantization",
    "KHR_texture_transform",
];

/// An accessor without a buffer view is all zeros; cap what we allocate for it.
const MAX_ZERO_ACCESSOR: usize = 1 << 24;
/// Largest accepted index of refraction.
pub(crate) const MAX_IOR: f32 = 100.0;
/// Node hierarchies deeper than this are taken to be cyclic.
const MAX_DEPTH: usize = 1024;
/// Total node visits (a DAG of shared children can explode).
const MAX_VISITS: usize = 1 << 20;

pub(crate) fn load(path: &Path, opts: &LoadOptions) -> Result<Parts, SceneError> {
    let bytes = crate::parts::read_file(path).map_err(|e| SceneError::io(path, e))?;
    // The gltf crate is well behaved, but a panic deep inside a dependency on a
    // malformed file must still surface as an error, not abort a render farm.
    match std::panic::catch_unwind(|| load_bytes(path, &bytes, opts)) {
        Ok(r) => r,
        Err(_) => Err(SceneError::parse(path, "malformed glTF (parser panicked)")),
    }
}

/// Parse `bytes` (JSON or GLB) as the glTF file `path`.
pub(crate) fn load_bytes(
    path: &Path,
    bytes: &[u8],
    opts: &LoadOptions,
) -> Result<Parts, SceneError> {
    let (json_bytes, blob): (Vec<u8>, Option<Vec<u8>>) = if bytes.starts_with(b"glTF") {
        // Check the header ourselves: the crate subtracts 12 from the declared length.
        if bytes.len() < 12 {
            return Err(SceneError::parse(path, "GLB header truncated"));
        }
        let version = u32::from_le_bytes(bytes[4..8].try_into().unwrap_or_default());
        let length = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or_default()) as usize;
        if version != 2 {
            return Err(SceneError::parse(
                path,
                format!("GLB version {version} (only 2 is supported)"),
            ));
        }
        if length < 12 || length > bytes.len() {
            return Err(SceneError::parse(
                path,
                format!("GLB declares {length} bytes, the file has {}", bytes.len()),
            ));
        }
        let glb = gltf::binary::Glb::from_slice(&bytes[..length])
            .map_err(|e| SceneError::parse(path, format!("GLB container: {e}")))?;
        (glb.json.into_owned(), glb.bin.map(|b| b.into_owned()))
    } else {
        (bytes.to_vec(), None)
    };
    let mut root: gltf::json::Root = gltf::json::deserialize::from_slice(&json_bytes)
        .map_err(|e| SceneError::parse(path, format!("JSON: {e}")))?;
    for ext in &root.extensions_required {
        if !SUPPORTED_REQUIRED.contains(&ext.as_str()) {
            return Err(SceneError::invalid(
                path,
                format!("requires unsupported extension {ext}"),
            ));
        }
    }
    // gltf-json 1.4's validation indexes `accessors` with a primitive's POSITION
    // index before checking it (and panics): check attribute indices first.
    for (mi, mesh) in root.meshes.iter().enumerate() {
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &prim.attributes {
                if index.value() >= root.accessors.len() {
                    return Err(SceneError::invalid(
                        path,
                        format!(
                            "meshes[{mi}].primitives[{pi}] attribute {semantic:?} refers to accessor {} ({} exist)",
                            index.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    // We handle these ourselves; the crate's validation would reject some of them.
    root.extensions_required.clear();
    let doc = gltf::Document::from_json(root)
        .map_err(|e| SceneError::invalid(path, format!("glTF validation: {e}")))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Loader {
        path,
        base,
        doc: &doc,
        buffers: Vec::new(),
        parts: Parts::default(),
        material_map: HashMap::new(),
        image_map: HashMap::new(),
        default_material: None,
    }
    .run(blob, opts)
}

struct Loader<'a> {
    path: &'a Path,
    base: PathBuf,
    doc: &'a gltf::Document,
    buffers: Vec<Vec<u8>>,
    parts: Parts,
    /// glTF material index → our index.
    material_map: HashMap<usize, u32>,
    /// glTF texture index → our texture index (None: failed to decode).
    /// (glTF texture, sRGB?) → our texture index (None: failed to decode).
    image_map: HashMap<(usize, bool), Option<u32>>,
    default_material: Option<u32>,
}

/// A perspective camera found during traversal.
struct FoundCamera {
    node: usize,
    node_name: Option<String>,
    camera_name: Option<String>,
    camera: Camera,
}

/// Each byte's base64 sextet (the standard and the URL-safe alphabets), or
/// [`NOT_BASE64`].
const BASE64_SEXTETS: [u8; 256] = {
    let mut t = [NOT_BASE64; 256];
    let mut i = 0;
    while i < 26 {
        t[b'A' as usize + i] = i as u8;
        t[b'a' as usize + i] = 26 + i as u8;
        i += 1;
    }
    let mut d = 0;
    while d < 10 {
        t[b'0' as usize + d] = 52 + d as u8;
        d += 1;
    }
    t[b'+' as usize] = 62;
    t[b'-' as usize] = 62;
    t[b'/' as usize] = 63;
    t[b'_' as usize] = 63;
    t
};
/// Marks a byte outside both alphabets (its high bit set; sextets are < 64).
const NOT_BASE64: u8 = 0xff;

/// Decode standard base64 (RFC 4648, padding optional; whitespace and the
/// URL-safe alphabet accepted).
///
/// Whole groups of four alphabet characters decode by table, three bytes at a
/// time: the embedded buffers of a large glTF are tens of megabytes (33 MB on
/// the bench's 1 M-triangle scene, where a bit-at-a-time loop took 0.19 s of
/// the load). The first group holding anything else, and the last partial
/// group, go through the general loop, which skips whitespace and names a bad
/// character.
pub(crate) fn base64_decode(s: &str) -> Result<Vec<u8>, String> {
    let bytes = s.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(bytes.len() / 4 * 3 + 3);
    let mut whole = 0;
    for group in bytes.chunks_exact(4) {
        let [a, b, c, d] = [0, 1, 2, 3].map(|i| BASE64_SEXTETS[group[i] as usize]);
        if (a | b | c | d) & 0x80 != 0 {
            break;
        }
        let bits = (a as u32) << 18 | (b as u32) << 12 | (c as u32) << 6 | d as u32;
        out.extend_from_slice(&bits.to_be_bytes()[1..]);
        whole += 4;
    }
    let (mut acc, mut bits) = (0u32, 0u32);
    for &c in &bytes[whole..] {
        if c.is_ascii_whitespace() {
            continue;
        }
        let v = BASE64_SEXTETS[c as usize];
        if v == NOT_BASE64 {
            return Err(format!("invalid base64 character {:?}", c as char));
        }
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

/// Decode `%XX` escapes of a relative URI.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let Ok(v) =
                u8::from_str_radix(std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("zz"), 16)
        {
            out.push(v);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl<'a> Loader<'a> {
    fn err(&self, msg: impl Into<String>) -> SceneError {
        SceneError::invalid(self.path, msg)
    }

    fn warn(&mut self, msg: impl Into<String>) {
        self.parts
            .warnings
            .push(format!("{}: {}", self.path.display(), msg.into()));
    }

    /// The bytes behind a URI: a `data:` URI or a file relative to the glTF.
    fn read_uri(&self, uri: &str) -> Result<Vec<u8>, SceneError> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (meta, data) = rest
                .split_once(',')
                .ok_or_else(|| self.err("data URI without ','"))?;
            if meta.ends_with(";base64") {
                base64_decode(data).map_err(|e| self.err(format!("data URI: {e}")))
            } else {
                Ok(percent_decode(data).into_bytes())
            }
        } else if uri.contains("://") {
            Err(self.err(format!(
                "URI '{uri}' is not a relative file path (no network access)"
            )))
        } else {
            let file = self.base.join(percent_decode(uri));
            crate::parts::read_file(&file).map_err(|e| SceneError::io(&file, e))
        }
    }

    fn load_buffers(&mut self, mut blob: Option<Vec<u8>>) -> Result<(), SceneError> {
        for buffer in self.doc.buffers() {
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                    self.err(format!(
                        "buffer {} refers to a GLB binary chunk, but there is none",
                        buffer.index()
                    ))
                })?,
                gltf::buffer::Source::Uri(uri) => self.read_uri(uri)?,
            };
            if data.len() < buffer.length() {
                return Err(self.err(format!(
                    "buffer {} declares {} bytes but only {} are available",
                    buffer.index(),
                    buffer.length(),
                    data.len()
                )));
            }
            self.buffers.push(data);
        }
        Ok(())
    }

    /// The bytes of a buffer view, range-checked.
    fn view_bytes(&self, view: &gltf::buffer::View) -> Result<&[u8], SceneError> {
        let buf = &self.buffers[view.buffer().index()];
        let end = view
            .offset()
            .checked_add(view.length())
            .filter(|&e| e <= buf.len())
            .ok_or_else(|| {
                self.err(format!(
                    "buffer view {} (offset {}, length {}) runs past its buffer ({} bytes)",
                    view.index(),
                    view.offset(),
                    view.length(),
                    buf.len()
                ))
            })?;
        Ok(&buf[view.offset()..end])
    }

    /// Read an accessor as `count × n` floats, any component type (normalised
    /// integers per the glTF spec; plain integers as their value, which
    /// KHR_mesh_quantization allows). Ranges are checked before reading.
    fn read_floats(
        &self,
        acc: &gltf::Accessor,
        n: usize,
        what: &str,
    ) -> Result<Vec<f32>, SceneError> {
        let dims = match acc.dimensions() {
            Dimensions::Scalar => 1,
            Dimensions::Vec2 => 2,
            Dimensions::Vec3 => 3,
            Dimensions::Vec4 => 4,
            _ => 0,
        };
        if dims != n {
            return Err(self.err(format!(
                "accessor {} ({what}) has type {:?}, expected {n} components",
                acc.index(),
                acc.dimensions()
            )));
        }
        if acc.sparse().is_some() {
            return Err(self.err(format!(
                "accessor {} ({what}): sparse accessors are not supported",
                acc.index()
            )));
        }
        let count = acc.count();
        let cs = match acc.data_type() {
            DataType::I8 | DataType::U8 => 1,
            DataType::I16 | DataType::U16 => 2,
            DataType::U32 | DataType::F32 => 4,
        };
        let Some(view) = acc.view() else {
            if count > MAX_ZERO_ACCESSOR {
                return Err(self.err(format!(
                    "accessor {} ({what}) has an absurd count {count}",
                    acc.index()
                )));
            }
            return Ok(vec![0.0; count * n]);
        };
        let bytes = self.view_bytes(&view)?;
        let elem = cs * n;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(self.err(format!(
                "accessor {} ({what}): byteStride {stride} < element size {elem}",
                acc.index()
            )));
        }
        self.check_range(acc, bytes.len(), acc.offset(), stride, elem, count, what)?;
        let normalized = acc.normalized();
        let ty = acc.data_type();
        let mut out = Vec::with_capacity(count * n);
        for i in 0..count {
            let e = &bytes[acc.offset() + i * stride..][..elem];
            for c in 0..n {
                let b = &e[c * cs..(c + 1) * cs];
                let v = match ty {
                    DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                    DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
                    DataType::U16 => {
                        let x = u16::from_le_bytes([b[0], b[1]]) as f32;
                        if normalized { x / 65535.0 } else { x }
                    }
                    DataType::I16 => {
                        let x = i16::from_le_bytes([b[0], b[1]]) as f32;
                        if normalized {
                            (x / 32767.0).max(-1.0)
                        } else {
                            x
                        }
                    }
                    DataType::U8 => {
                        let x = b[0] as f32;
                        if normalized { x / 255.0 } else { x }
                    }
                    DataType::I8 => {
                        let x = b[0] as i8 as f32;
                        if normalized { (x / 127.0).max(-1.0) } else { x }
                    }
                };
                out.push(v);
            }
        }
        Ok(out)
    }

    #[allow(clippy::too_many_arguments)]
    fn check_range(
        &self,
        acc: &gltf::Accessor,
        len: usize,
        offset: usize,
        stride: usize,
        elem: usize,
        count: usize,
        what: &str,
    ) -> Result<(), SceneError> {
        if count == 0 {
            return Ok(());
        }
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(elem));
        match end {
            Some(e) if e <= len => Ok(()),
            _ => Err(self.err(format!(
                "accessor {} ({what}, {count} elements at offset {offset}, stride {stride}) runs past its buffer view ({len} bytes)",
                acc.index()
            ))),
        }
    }

    fn read_indices(&self, acc: &gltf::Accessor) -> Result<Vec<u32>, SceneError> {
        if acc.dimensions() != Dimensions::Scalar {
            return Err(self.err(format!("index accessor {} is not SCALAR", acc.index())));
        }
        let cs = match acc.data_type() {
            DataType::U8 => 1,
            DataType::U16 => 2,
            DataType::U32 => 4,
            t => {
                return Err(self.err(format!(
                    "index accessor {} has component type {t:?} (expected UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT)",
                    acc.index()
                )));
            }
        };
        if acc.sparse().is_some() {
            return Err(self.err(format!(
                "accessor {}: sparse accessors are not supported",
                acc.index()
            )));
        }
        let count = acc.count();
        let Some(view) = acc.view() else {
            if count > MAX_ZERO_ACCESSOR {
                return Err(self.err(format!(
                    "accessor {} has an absurd count {count}",
                    acc.index()
                )));
            }
            return Ok(vec![0; count]);
        };
        let bytes = self.view_bytes(&view)?;
        let stride = view.stride().unwrap_or(cs).max(cs);
        self.check_range(acc, bytes.len(), acc.offset(), stride, cs, count, "indices")?;
        let mut out = Vec::with_capacity(count);
        for i in 0..count {
            let b = &bytes[acc.offset() + i * stride..];
            out.push(match cs {
                1 => b[0] as u32,
                2 => u16::from_le_bytes([b[0], b[1]]) as u32,
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            });
        }
        Ok(out)
    }

    /// Decode (once) the image of glTF texture `tex`, with its sampler's wraps.
    /// Decoded with (`srgb`) or without the sRGB curve.
    fn texture_as(&mut self, tex: gltf::Texture, purpose: &str, srgb: bool) -> Option<u32> {
        if let Some(&t) = self.image_map.get(&(tex.index(), srgb)) {
            return t;
        }
        let image = tex.source();
        let name = image
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("image {}", image.index()));
        let bytes = match image.source() {
            gltf::image::Source::View { view, .. } => self.view_bytes(&view).map(<[u8]>::to_vec),
            gltf::image::Source::Uri { uri, .. } => self.read_uri(uri),
        };
        let decoded = bytes.map_err(|e| e.to_string()).and_then(|b| {
            if srgb {
                Texture::decode_srgb(name.clone(), &b)
            } else {
                Texture::decode_linear(name.clone(), &b)
            }
        });
        let wrap = |w: gltf::texture::WrappingMode| match w {
            gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        let result = match decoded {
            Ok(mut t) => {
                t.wrap_u = wrap(tex.sampler().wrap_s());
                t.wrap_v = wrap(tex.sampler().wrap_t());
                self.parts.textures.push(t);
                Some((self.parts.textures.len() - 1) as u32)
            }
            Err(e) => {
                self.warn(format!("{purpose} texture '{name}' not used: {e}"));
                None
            }
        };
        self.image_map.insert((tex.index(), srgb), result);
        result
    }

    /// A material's texture reference: the decoded texture, its
    /// `KHR_texture_transform` (whose `texCoord` overrides the info's) and
    /// its TEXCOORD set (0 or 1; others are read as 0, with a warning).
    fn tex_ref(
        &mut self,
        info: &gltf::texture::Info,
        material: &str,
        purpose: &str,
        srgb: bool,
    ) -> Option<TexRef> {
        let xf = info
            .texture_transform()
            .map(|t| (t.offset(), t.rotation(), t.scale(), t.tex_coord()));
        self.tex_ref_parts(
            info.texture(),
            info.tex_coord(),
            xf,
            material,
            purpose,
            srgb,
        )
    }

    /// [`Self::tex_ref`] from its parts (the normal texture's info type has
    /// no transform accessor: its JSON is read by the caller).
    #[allow(clippy::type_complexity)]
    fn tex_ref_parts(
        &mut self,
        texture: gltf::Texture,
        info_tex_coord: u32,
        xf: Option<([f32; 2], f32, [f32; 2], Option<u32>)>,
        material: &str,
        purpose: &str,
        srgb: bool,
    ) -> Option<TexRef> {
        let (transform, tex_coord) = match xf {
            Some((offset, rotation, scale, tc)) => (
                UvTransform::new(offset, rotation, scale),
                tc.unwrap_or(info_tex_coord),
            ),
            None => (UvTransform::IDENTITY, info_tex_coord),
        };
        if !transform.m.iter().flatten().all(|x| x.is_finite()) {
            self.warn(format!(
                "material '{material}': non-finite KHR_texture_transform on the {purpose} texture, ignored"
            ));
            return None;
        }
        let set = if tex_coord > 1 {
            self.warn(format!(
                "material '{material}': {purpose} texture uses TEXCOORD_{tex_coord}, read as TEXCOORD_0"
            ));
            0
        } else {
            tex_coord as u8
        };
        let texture = self.texture_as(texture, purpose, srgb)?;
        Some(TexRef {
            texture,
            transform,
            set,
        })
    }

    /// Our material index for a primitive's material (mapped once).
    fn material(&mut self, m: gltf::Material) -> u32 {
        let Some(index) = m.index() else {
            return *self.default_material.get_or_insert_with(|| {
                self.parts.materials.push(Material::new(
                    "glTF default",
                    Bsdf::Conductor {
                        f0: Vec3::ONE,
                        alpha: 1.0,
                    },
                ));
                (self.parts.materials.len() - 1) as u32
            });
        };
        if let Some(&i) = self.material_map.get(&index) {
            return i;
        }
        let name = m
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("material {index}"));
        let pbr = m.pbr_metallic_roughness();
        let file = self.path;
        let mut w = Vec::new();
        let bc = pbr.base_color_factor();
        let base = sanitize_colour(
            [bc[0], bc[1], bc[2]],
            ColourKind::Reflectance,
            file,
            &name,
            "baseColorFactor",
            &mut w,
        );
        let roughness = sanitize_scalar(
            pbr.roughness_factor(),
            0.0,
            1.0,
            1.0,
            file,
            &name,
            "roughnessFactor",
            &mut w,
        );
        let alpha = roughness * roughness;
        let ior = match m.ior() {
            None => 1.5,
            // glTF allows any IOR ≥ 1; beyond 100 (diamond is 2.4) it is a broken file.
            Some(v) if v.is_finite() && (1.0..=MAX_IOR).contains(&v) => v,
            Some(v) => {
                self.warn(format!(
                    "material '{name}': unusable KHR_materials_ior {v}, using 1.5"
                ));
                1.5
            }
        };
        let transmission = m
            .transmission()
            .map(|t| t.transmission_factor())
            .unwrap_or(0.0);
        // KHR_materials_specular: absent = factor 1, colour white (glTF).
        let (specular, specular_color) = m.specular().map_or((1.0, Vec3::ONE), |s| {
            (
                s.specular_factor(),
                Vec3::from_array(s.specular_color_factor()),
            )
        });
        let specular = sanitize_scalar(
            specular,
            0.0,
            1.0,
            1.0,
            file,
            &name,
            "specularFactor",
            &mut w,
        );
        let metallic = sanitize_scalar(
            pbr.metallic_factor(),
            0.0,
            1.0,
            1.0,
            file,
            &name,
            "metallicFactor",
            &mut w,
        );
        let transmission = sanitize_scalar(
            transmission,
            0.0,
            1.0,
            0.0,
            file,
            &name,
            "transmissionFactor",
            &mut w,
        );
        let specular_color = if specular_color.is_finite() {
            specular_color.max(Vec3::ZERO)
        } else {
            Vec3::ONE
        };
        // The metallic-roughness BSDF (SCENES.md); where it reduces exactly
        // to one of the older models, that model (same image, cheaper).
        let mr_texture = pbr.metallic_roughness_texture();
        let bsdf = if metallic == 0.0 && transmission == 0.0 && specular == 0.0 {
            Bsdf::Diffuse { albedo: base }
        } else if metallic == 1.0 && mr_texture.is_none() {
            Bsdf::Conductor { f0: base, alpha }
        } else if metallic == 0.0 && transmission == 1.0 && roughness == 0.0 {
            Bsdf::Dielectric { eta: ior }
        } else {
            Bsdf::MetallicRoughness(lumis_materials::MetallicRoughness {
                base,
                metallic,
                roughness,
                eta: ior,
                specular,
                specular_color,
                transmission,
            })
        };
        let mut maps = MaterialMaps::default();
        let base_color_texture = match pbr.base_color_texture() {
            Some(info) if !matches!(bsdf, Bsdf::Dielectric { .. }) => {
                maps.base_color = self.tex_ref(&info, &name, "base colour", true);
                maps.base_color.map(|r| r.texture)
            }
            _ => None,
        };
        if let Some(info) = mr_texture
            && matches!(bsdf, Bsdf::MetallicRoughness(_))
        {
            maps.metallic_roughness = self.tex_ref(&info, &name, "metallic-roughness", false);
        }
        self.material_extras(&m, &name, bc[3], &mut maps);
        let ef = m.emissive_factor();
        let strength = sanitize_scalar(
            m.emissive_strength().unwrap_or(1.0),
            0.0,
            MAX_RADIANCE,
            0.0,
            file,
            &name,
            "emissiveStrength",
            &mut w,
        );
        // Product first, then one check: 1e30 × 1e30 overflows to infinity.
        let mut emission = sanitize_colour(
            (Vec3::from_array(ef) * strength).to_array(),
            ColourKind::Radiance,
            file,
            &name,
            "emissiveFactor × emissiveStrength",
            &mut w,
        );
        self.parts.warnings.append(&mut w);
        if emission != Vec3::ZERO
            && let Some(info) = m.emissive_texture()
            && let Some(r) = self.tex_ref(&info, &name, "emissive", true)
        {
            // Radiance per texel; the light selector's power uses the mean
            // (any texel > 0 makes the mean > 0, so selection stays unbiased).
            let mean = self.parts.textures[r.texture as usize].mean();
            maps.emissive = Some(r);
            maps.emission_factor = emission;
            emission *= mean;
        }
        if maps != MaterialMaps::default() {
            let mi = self.parts.materials.len();
            self.parts.maps.resize(mi, MaterialMaps::default());
            self.parts.maps.push(maps);
        }
        self.parts.materials.push(Material {
            name,
            bsdf,
            emission,
            base_color_texture,
        });
        let i = (self.parts.materials.len() - 1) as u32;
        self.material_map.insert(index, i);
        i
    }

    /// Append one instance of `mesh` with world transform `m`.
    fn add_mesh(
        &mut self,
        mesh: gltf::Mesh,
        m: &Mat4,
        instance_name: String,
    ) -> Result<(), SceneError> {
        let mesh_name = mesh
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("mesh {}", mesh.index()));
        let object = self.parts.mesh.add_object(instance_name);
        let normal_m = glam::Mat3::from_mat4(*m).inverse().transpose();
        let flip = glam::Mat3::from_mat4(*m).determinant() < 0.0;
        for prim in mesh.primitives() {
            if prim.mode() != Mode::Triangles {
                self.warn(format!(
                    "mesh '{mesh_name}' primitive {}: mode {:?} is not TRIANGLES, skipped",
                    prim.index(),
                    prim.mode()
                ));
                continue;
            }
            let pos_acc = prim.get(&gltf::Semantic::Positions).ok_or_else(|| {
                self.err(format!(
                    "mesh '{mesh_name}' primitive {} has no POSITION",
                    prim.index()
                ))
            })?;
            let pos = self.read_floats(&pos_acc, 3, "POSITION")?;
            let nv = pos.len() / 3;
            let normals = match prim.get(&gltf::Semantic::Normals) {
                Some(a) => Some(self.read_floats(&a, 3, "NORMAL")?),
                None => None,
            };
            let uvs = match prim.get(&gltf::Semantic::TexCoords(0)) {
                Some(a) => Some(self.read_floats(&a, 2, "TEXCOORD_0")?),
                None => None,
            };
            if normals.as_ref().is_some_and(|n| n.len() / 3 != nv)
                || uvs.as_ref().is_some_and(|t| t.len() / 2 != nv)
            {
                return Err(self.err(format!(
                    "mesh '{mesh_name}' primitive {}: attribute counts differ",
                    prim.index()
                )));
            }
            let indices = match prim.indices() {
                Some(a) => self.read_indices(&a)?,
                None => (0..nv as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= nv) {
                return Err(self.err(format!(
                    "mesh '{mesh_name}' primitive {}: index {bad} out of range ({nv} vertices)",
                    prim.index()
                )));
            }
            if indices.len() % 3 != 0 {
                self.warn(format!(
                    "mesh '{mesh_name}' primitive {}: {} indices is not a multiple of 3; the rest is ignored",
                    prim.index(),
                    indices.len()
                ));
            }
            if self.parts.mesh.triangles.len() + indices.len() / 3 > MAX_TRIANGLES {
                return Err(self.err("more than 2^27 triangles in the scene"));
            }
            // Instancing can repeat a large vertex array many times: bound the total.
            if self.parts.mesh.positions.len() + nv > MAX_VERTICES {
                return Err(self.err("more than 2^27 vertices in the scene (after instancing)"));
            }
            let material = self.material(prim.material());
            let md = &mut self.parts.mesh;
            let vbase = md.positions.len() as u32;
            for v in 0..nv {
                let p = Vec3::new(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]);
                md.positions.push(m.transform_point3(p));
                let n = match &normals {
                    Some(n) => (normal_m * Vec3::new(n[3 * v], n[3 * v + 1], n[3 * v + 2]))
                        .try_normalize()
                        .unwrap_or(Vec3::ZERO),
                    None => Vec3::ZERO,
                };
                md.normals.push(n);
                md.uvs.push(match &uvs {
                    Some(t) => Vec2::new(t[2 * v], t[2 * v + 1]),
                    None => Vec2::ZERO,
                });
            }
            for t in indices.chunks_exact(3) {
                let tri = [vbase + t[0], vbase + t[1], vbase + t[2]];
                md.triangles
                    .push(if flip { [tri[0], tri[2], tri[1]] } else { tri });
                md.material.push(material);
                md.object.push(object);
            }
            self.vertex_extras(
                &prim,
                &mesh_name,
                material,
                &pos,
                normals.as_deref(),
                uvs.as_deref(),
                &indices,
                m,
            )?;
        }
        Ok(())
    }

    fn run(mut self, blob: Option<Vec<u8>>, opts: &LoadOptions) -> Result<Parts, SceneError> {
        self.load_buffers(blob)?;
        let doc = self.doc;
        for ext in doc.extensions_used() {
            if !MODELLED_EXTENSIONS.contains(&ext) {
                self.warn(format!("extension {ext} is not modelled and is ignored"));
            }
        }

        let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(s) => s.nodes().collect(),
            None => {
                let mut is_child = vec![false; doc.nodes().len()];
                for n in doc.nodes() {
                    for c in n.children() {
                        is_child[c.index()] = true;
                    }
                }
                doc.nodes().filter(|n| !is_child[n.index()]).collect()
            }
        };
        let mut cameras: Vec<FoundCamera> = Vec::new();
        let mut ortho_warned = false;
        let mut stack: Vec<(gltf::Node, Mat4, usize)> = roots
            .into_iter()
            .rev()
            .map(|n| (n, Mat4::IDENTITY, 0))
            .collect();
        let mut visits = 0usize;
        while let Some((node, parent, depth)) = stack.pop() {
            visits += 1;
            if depth > MAX_DEPTH || visits > MAX_VISITS {
                return Err(self.err("node hierarchy is cyclic or absurdly deep"));
            }
            let local = Mat4::from_cols_array_2d(&node.transform().matrix());
            if !local.is_finite() {
                return Err(self.err(format!("node {} has a non-finite transform", node.index())));
            }
            let world = parent * local;
            if let Some(mesh) = node.mesh() {
                let name = node
                    .name()
                    .or(mesh.name())
                    .map(str::to_string)
                    .unwrap_or_else(|| format!("node {}", node.index()));
                self.add_mesh(mesh, &world, name)?;
            }
            if let Some(light) = node.light()
                && let Some(l) = crate::punctual::light_of_node(
                    &light,
                    &world,
                    self.path,
                    &mut self.parts.warnings,
                )
            {
                self.parts.punctual.push(l);
            }
            if let Some(cam) = node.camera() {
                match cam.projection() {
                    gltf::camera::Projection::Perspective(p) => {
                        let mut c = Camera::from_world_matrix(&world, p.yfov(), p.aspect_ratio());
                        c.name = node.name().or(cam.name()).map(str::to_string);
                        cameras.push(FoundCamera {
                            node: node.index(),
                            node_name: node.name().map(str::to_string),
                            camera_name: cam.name().map(str::to_string),
                            camera: c,
                        });
                    }
                    gltf::camera::Projection::Orthographic(_) => {
                        if !ortho_warned {
                            ortho_warned = true;
                            self.warn("orthographic cameras are not supported and are ignored");
                        }
                    }
                }
            }
            for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push((child, world, depth + 1));
            }
        }
        cameras.sort_by_key(|c| c.node);
        self.parts.camera = match &opts.camera {
            Some(name) => {
                let found = cameras.iter().find(|c| {
                    c.node_name.as_deref() == Some(name.as_str())
                        || c.camera_name.as_deref() == Some(name.as_str())
                });
                match found {
                    Some(c) => Some(c.camera.clone()),
                    None => {
                        return Err(SceneError::CameraNotFound {
                            path: self.path.to_path_buf(),
                            name: name.clone(),
                            available: cameras
                                .iter()
                                .map(|c| {
                                    c.node_name
                                        .clone()
                                        .or(c.camera_name.clone())
                                        .unwrap_or_else(|| format!("node {}", c.node))
                                })
                                .collect(),
                        });
                    }
                }
            }
            None => cameras.first().map(|c| c.camera.clone()),
        };
        if self.parts.mesh.triangles.is_empty() {
            return Err(SceneError::Empty {
                path: self.path.to_path_buf(),
            });
        }
        Ok(self.parts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_roundtrip_known() {
        assert_eq!(base64_decode("TWFu").unwrap(), b"Man");
        assert_eq!(base64_decode("TWE=").unwrap(), b"Ma");
        assert_eq!(base64_decode("TQ==").unwrap(), b"M");
        assert!(base64_decode("T!==").is_err());
        assert_eq!(percent_decode("a%20b.bin"), "a b.bin");
        assert_eq!(percent_decode("100%"), "100%");
    }

    proptest::proptest! {
        /// The table-driven whole groups and the general loop decode what the
        /// `base64` crate encodes: any bytes, either alphabet, padded or not,
        /// with whitespace anywhere (which sends the rest through the general
        /// loop).
        #[test]
        fn base64_decodes_what_it_encodes(
            data in proptest::collection::vec(proptest::num::u8::ANY, 0..100),
            url_safe: bool,
            padded: bool,
            space_at in proptest::option::of(0usize..200),
        ) {
            use base64::Engine as _;
            use base64::engine::general_purpose::{STANDARD, URL_SAFE};
            let mut text = if url_safe { URL_SAFE.encode(&data) } else { STANDARD.encode(&data) };
            if !padded {
                text = text.trim_end_matches('=').to_string();
            }
            if let Some(at) = space_at {
                let at = at.min(text.trim_end_matches('=').len());
                text.insert_str(at, " \n");
            }
            proptest::prop_assert_eq!(base64_decode(&text).unwrap(), data);
        }
    }

    #[test]
    fn base64_names_a_bad_character_in_a_whole_group_or_the_tail() {
        let e = base64_decode("TWFuTW*u").unwrap_err();
        assert!(e.contains("'*'"), "{e}");
        let e = base64_decode("TWFuTW.").unwrap_err();
        assert!(e.contains("'.'"), "{e}");
    }
}
