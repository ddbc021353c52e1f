//! Helpers shared by the integration tests: locating the shared scenes and
//! writing small glTF files.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// `/work/shared/scenes/<rel>` relative to this crate, or `None` (with a note) if absent.
pub fn shared_scene(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes")
        .join(rel);
    if p.exists() {
        Some(p)
    } else {
        println!("note: {} not found; skipping", p.display());
        None
    }
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lumis-scene-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Standard base64 with padding (RFC 4648), as glTF data URIs carry it.
pub fn base64(data: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(data)
}

/// Bytes of a unit quad in the z = 0 plane (4 positions as f32) followed by
/// 6 u16 indices: positions at offset 0 (48 bytes), indices at 48 (12 bytes).
pub fn quad_buffer() -> Vec<u8> {
    let mut b = Vec::new();
    for p in [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        for c in p {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

/// A glTF document (JSON text) with one quad mesh; `extra` is spliced into
/// the top-level object (e.g. `"cameras": [...],`), `mesh_extra` into the
/// primitive list (e.g. a second primitive), `materials` is the materials array.
pub fn quad_gltf(extra: &str, primitive_extra: &str, materials: &str, nodes: &str) -> String {
    let buf = quad_buffer();
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  {extra}
  "buffers": [{{"byteLength": {len}, "uri": "data:application/octet-stream;base64,{b64}"}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ],
  "materials": [{materials}],
  "meshes": [{{"name": "quad", "primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}{primitive_extra}]}}],
  "nodes": [{nodes}],
  "scenes": [{{"nodes": [0]}}],
  "scene": 0
}}"#,
        len = buf.len(),
        b64 = base64(&buf)
    )
}

/// Write `text` to `dir/name` and return the path.
pub fn write(dir: &Path, name: &str, text: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A binary glTF (GLB 2.0) of a `json` chunk and a `bin` chunk, each padded
/// to 4 bytes (JSON with spaces, BIN with zeros) as the specification asks.
pub fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let mut json = json.to_vec();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    [
        b"glTF".as_slice(),
        &2u32.to_le_bytes(),
        &(total as u32).to_le_bytes(),
        &(json.len() as u32).to_le_bytes(),
        b"JSON",
        &json,
        &(bin.len() as u32).to_le_bytes(),
        b"BIN\0",
        &bin,
    ]
    .concat()
}
