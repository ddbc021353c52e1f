//! A small glTF writer for material tests: primitives with any of
//! NORMAL, TEXCOORD_0/1, TANGENT, COLOR_0, PNG images as data URIs.
//! Shared by the scene and integrator tests (`#[path]`).
#![allow(dead_code)]

use std::fmt::Write as _;

/// One primitive (its own mesh and node).
#[derive(Clone, Debug, Default)]
pub struct Prim {
    pub pos: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub uv0: Vec<[f32; 2]>,
    pub uv1: Vec<[f32; 2]>,
    pub tangents: Vec<[f32; 4]>,
    pub colors: Vec<[f32; 4]>,
    pub indices: Vec<u32>,
    pub material: usize,
}

/// A quad c ± u ± v (normal u × v), uv0 (0, 0) at c − u + v and (s, s) at
/// c + u − v (glTF: v down, so "up" along `v` is uv v = 0).
pub fn quad(c: [f32; 3], u: [f32; 3], v: [f32; 3], s: f32, material: usize) -> Prim {
    let p = |a: f32, b: f32| {
        [
            c[0] + a * u[0] + b * v[0],
            c[1] + a * u[1] + b * v[1],
            c[2] + a * u[2] + b * v[2],
        ]
    };
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let n = [n[0] / l, n[1] / l, n[2] / l];
    Prim {
        pos: vec![p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)],
        normals: vec![n; 4],
        uv0: vec![[0.0, s], [s, s], [s, 0.0], [0.0, 0.0]],
        indices: vec![0, 1, 2, 0, 2, 3],
        material,
        ..Default::default()
    }
}

/// Standard base64 with padding (RFC 4648), as glTF data URIs carry it.
pub fn base64(data: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(data)
}

/// An RGBA8 PNG.
pub fn png_rgba(w: u32, h: u32, px: &[[u8; 4]]) -> Vec<u8> {
    let img = image::RgbaImage::from_fn(w, h, |x, y| image::Rgba(px[(y * w + x) as usize]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// The glTF JSON: `prims` (one node each), `materials` (a JSON array body),
/// `images` (PNG bytes; texture i uses image i and sampler `samplers[i]`
/// when given, else none), `top` extra top-level members (ending in ",").
pub fn gltf(
    prims: &[Prim],
    materials: &str,
    images: &[Vec<u8>],
    samplers: &[&str],
    top: &str,
) -> String {
    gltf_nodes(prims, materials, images, samplers, top, &[])
}

/// [`gltf`] with extra nodes (JSON objects, e.g. a camera node) in the scene.
pub fn gltf_nodes(
    prims: &[Prim],
    materials: &str,
    images: &[Vec<u8>],
    samplers: &[&str],
    top: &str,
    extra_nodes: &[&str],
) -> String {
    let mut w = Writer::default();
    let mut meshes = String::new();
    let mut nodes = String::new();
    for (i, p) in prims.iter().enumerate() {
        let flat3 = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let flat2 = |v: &[[f32; 2]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let flat4 = |v: &[[f32; 4]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let mut attrs = format!(r#""POSITION": {}"#, w.add(&flat3(&p.pos), "VEC3", 3, true));
        if !p.normals.is_empty() {
            let a = w.add(&flat3(&p.normals), "VEC3", 3, false);
            write!(attrs, r#", "NORMAL": {a}"#).unwrap();
        }
        if !p.uv0.is_empty() {
            let a = w.add(&flat2(&p.uv0), "VEC2", 2, false);
            write!(attrs, r#", "TEXCOORD_0": {a}"#).unwrap();
        }
        if !p.uv1.is_empty() {
            let a = w.add(&flat2(&p.uv1), "VEC2", 2, false);
            write!(attrs, r#", "TEXCOORD_1": {a}"#).unwrap();
        }
        if !p.tangents.is_empty() {
            let a = w.add(&flat4(&p.tangents), "VEC4", 4, false);
            write!(attrs, r#", "TANGENT": {a}"#).unwrap();
        }
        if !p.colors.is_empty() {
            let a = w.add(&flat4(&p.colors), "VEC4", 4, false);
            write!(attrs, r#", "COLOR_0": {a}"#).unwrap();
        }
        let idx = w.indices(&p.indices);
        if i > 0 {
            meshes.push(',');
            nodes.push(',');
        }
        write!(
            meshes,
            r#"{{"primitives": [{{"attributes": {{{attrs}}}, "indices": {idx}, "material": {}}}]}}"#,
            p.material
        )
        .unwrap();
        write!(nodes, r#"{{"name": "n{i}", "mesh": {i}}}"#).unwrap();
    }
    for n in extra_nodes {
        nodes.push(',');
        nodes.push_str(n);
    }
    let node_list: Vec<usize> = (0..prims.len() + extra_nodes.len()).collect();
    let imgs: Vec<String> = images
        .iter()
        .map(|b| format!(r#"{{"uri": "data:image/png;base64,{}"}}"#, base64(b)))
        .collect();
    let texs: Vec<String> = (0..images.len())
        .map(|i| {
            if i < samplers.len() {
                format!(r#"{{"source": {i}, "sampler": {i}}}"#)
            } else {
                format!(r#"{{"source": {i}}}"#)
            }
        })
        .collect();
    let tex_part = if images.is_empty() {
        String::new()
    } else {
        format!(
            r#""images": [{}], "textures": [{}], {}"#,
            imgs.join(","),
            texs.join(","),
            if samplers.is_empty() {
                String::new()
            } else {
                format!(r#""samplers": [{}],"#, samplers.join(","))
            }
        )
    };
    format!(
        r#"{{"asset": {{"version": "2.0"}}, {top}
  "scene": 0, "scenes": [{{"nodes": {node_list:?}}}],
  "nodes": [{nodes}], "meshes": [{meshes}], "materials": [{materials}], {tex_part}
  "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}],
  "bufferViews": [{views}], "accessors": [{accs}]}}"#,
        w.buf.len(),
        base64(&w.buf),
        views = w.views,
        accs = w.accs,
    )
}

#[derive(Default)]
struct Writer {
    buf: Vec<u8>,
    views: String,
    accs: String,
    n: usize,
}

impl Writer {
    fn view(&mut self, bytes: &[u8]) -> usize {
        let off = self.buf.len();
        self.buf.extend_from_slice(bytes);
        if self.n > 0 {
            self.views.push(',');
            self.accs.push(',');
        }
        write!(
            self.views,
            r#"{{"buffer": 0, "byteOffset": {off}, "byteLength": {}}}"#,
            bytes.len()
        )
        .unwrap();
        self.n += 1;
        self.n - 1
    }

    fn add(&mut self, data: &[f32], ty: &str, n: usize, minmax: bool) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let i = self.view(&bytes);
        let mm = if minmax {
            let mut lo = vec![f32::INFINITY; n];
            let mut hi = vec![f32::NEG_INFINITY; n];
            for (k, x) in data.iter().enumerate() {
                lo[k % n] = lo[k % n].min(*x);
                hi[k % n] = hi[k % n].max(*x);
            }
            format!(r#", "min": {lo:?}, "max": {hi:?}"#)
        } else {
            String::new()
        };
        write!(
            self.accs,
            r#"{{"bufferView": {i}, "componentType": 5126, "count": {}, "type": "{ty}"{mm}}}"#,
            data.len() / n
        )
        .unwrap();
        i
    }

    fn indices(&mut self, idx: &[u32]) -> usize {
        let bytes: Vec<u8> = idx.iter().flat_map(|x| x.to_le_bytes()).collect();
        let i = self.view(&bytes);
        write!(
            self.accs,
            r#"{{"bufferView": {i}, "componentType": 5125, "count": {}, "type": "SCALAR"}}"#,
            idx.len()
        )
        .unwrap();
        i
    }
}
