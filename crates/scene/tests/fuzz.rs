//! Fuzzing the loaders: random mutations of valid `.gltf`, `.glb`, `.obj`,
//! `.mtl` and `.toml` files must load to `Ok` or a clean `Err` — never a
//! panic, never a huge allocation — and an `Ok` scene must be sane: finite
//! positions within ±`MAX_COORDINATE`, finite non-negative emission, valid
//! BSDFs, a finite camera, light samples with finite positive densities, and
//! finite surface interactions for a few camera rays.
//!
//! Mutations are described by a small "plan" (a list of `(op, a, b)` triples)
//! that proptest generates and shrinks; applying a plan is deterministic. The
//! proptest RNG has a fixed seed and the case counts are bounded, so the file
//! is reproducible and finishes in seconds.
//!
//! A global allocator refuses any single allocation above 1 GiB: the inputs
//! here are a few kilobytes, so such a request can only come from trusting a
//! claimed count, and it aborts the test binary loudly
//! ("memory allocation of N bytes failed").

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use lumis_geometry::Ray;
use lumis_scene::{LoadOptions, MAX_COORDINATE, MAX_RADIANCE, Scene, load};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};
use serde_json::Value;

/// Refuses (returns null for) any single allocation above 1 GiB.
struct CappedAlloc;

const ALLOC_CAP: usize = 1 << 30;

unsafe impl GlobalAlloc for CappedAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > ALLOC_CAP {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > ALLOC_CAP {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > ALLOC_CAP {
            return std::ptr::null_mut();
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CappedAlloc = CappedAlloc;

/// A mutation plan: `(operation, a, b)` triples interpreted by each file kind.
type Plan = Vec<(u8, u64, u64)>;

fn plan(max_len: usize) -> impl Strategy<Value = Plan> {
    prop::collection::vec((any::<u8>(), any::<u64>(), any::<u64>()), 1..=max_len)
}

fn config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        // Shrinking a failure must not take minutes.
        max_shrink_iters: 256,
        // A failure is reported with its input, never written into the
        // source tree (proptest's default persists it beside this file).
        failure_persistence: None,
        ..Config::default()
    }
}

/// Numbers and strings that break careless parsers.
const EXTREME_NUMBERS: &[&str] = &[
    "1e38",
    "-1e38",
    "3.4028235e38",
    "1e39",
    "-1",
    "0",
    "1",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "-2147483648",
    "1e-45",
    "0.5",
    "65535",
    "2147483647",
];
const EXTREME_TOKENS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "Infinity",
    "1e38",
    "-1e38",
    "-1",
    "0",
    "4294967295",
    "-4294967295",
    "1e-45",
    "garbage",
    "",
    "1/2/3",
    "//",
    "-0",
];

fn extreme_value(i: u64) -> Value {
    let n = EXTREME_NUMBERS.len() as u64;
    if i % 24 < n {
        serde_json::from_str(EXTREME_NUMBERS[(i % n) as usize]).unwrap_or(Value::Null)
    } else {
        match i % 24 - n {
            0 => Value::String("NaN".into()),
            1 => Value::String("garbage".into()),
            2 => Value::String(String::new()),
            3 => Value::Null,
            4 => Value::Bool(true),
            5 => Value::Array(vec![]),
            6 => Value::Object(Default::default()),
            7 => Value::String("data:application/octet-stream;base64,AAAA".into()),
            _ => Value::String("does-not-exist.bin".into()),
        }
    }
}

/// Every path (object keys / array indices) to a node of `v`, root excluded.
fn paths(v: &Value, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                prefix.push(Seg::Key(k.clone()));
                out.push(prefix.clone());
                paths(c, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                prefix.push(Seg::Index(i));
                out.push(prefix.clone());
                paths(c, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Index(usize),
}

fn get_mut<'v>(v: &'v mut Value, path: &[Seg]) -> Option<&'v mut Value> {
    let mut cur = v;
    for s in path {
        cur = match (s, cur) {
            (Seg::Key(k), Value::Object(m)) => m.get_mut(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// Apply one JSON-level mutation.
fn mutate_json(doc: &mut Value, (op, a, b): (u8, u64, u64)) {
    let mut all = Vec::new();
    paths(doc, &mut Vec::new(), &mut all);
    if all.is_empty() {
        return;
    }
    let path = all[(a % all.len() as u64) as usize].clone();
    match op % 6 {
        // Replace a node by an extreme value.
        0 | 1 => {
            if let Some(n) = get_mut(doc, &path) {
                *n = extreme_value(b);
            }
        }
        // Delete a field or array element.
        2 => {
            let (last, parent) = path.split_last().expect("non-empty path");
            if let Some(p) = get_mut(doc, parent) {
                match (last, p) {
                    (Seg::Key(k), Value::Object(m)) => {
                        m.remove(k);
                    }
                    (Seg::Index(i), Value::Array(v)) => {
                        v.remove(*i);
                    }
                    _ => {}
                }
            }
        }
        // Duplicate an array element (more primitives, children, …).
        3 => {
            let (last, parent) = path.split_last().expect("non-empty path");
            if let (Seg::Index(i), Some(Value::Array(v))) = (last, get_mut(doc, parent)) {
                let c = v[*i].clone();
                v.insert(*i, c);
            }
        }
        // Scale a number by a large or tiny factor, or offset an integer.
        4 => {
            if let Some(n) = get_mut(doc, &path)
                && let Some(x) = n.as_f64()
            {
                let f = [1e30, -1.0, 1e-30, 1e5, 0.0, 3.0][(b % 6) as usize];
                *n = serde_json::Number::from_f64(x * f)
                    .map(Value::Number)
                    .unwrap_or(Value::Null);
                if b % 7 == 0
                    && let Some(u) = x.is_sign_positive().then_some(x as u64)
                {
                    *n = Value::from(u + (b >> 8) % 5);
                }
            }
        }
        // Mutate the bytes of the data-URI buffer (positions → NaN, indices → huge).
        _ => mutate_buffer(doc, a, b),
    }
}

fn mutate_buffer(doc: &mut Value, a: u64, b: u64) {
    let Some(Value::String(uri)) = get_mut(
        doc,
        &[
            Seg::Key("buffers".into()),
            Seg::Index(0),
            Seg::Key("uri".into()),
        ],
    ) else {
        return;
    };
    let Some(pos) = uri.find("base64,") else {
        return;
    };
    let Some(mut bytes) = decode_base64(&uri[pos + 7..]) else {
        return;
    };
    if bytes.is_empty() {
        return;
    }
    let i = (a % bytes.len() as u64) as usize & !3;
    let word: [u8; 4] = match b % 5 {
        0 => f32::NAN.to_le_bytes(),
        1 => f32::INFINITY.to_le_bytes(),
        2 => 1e38f32.to_le_bytes(),
        3 => u32::MAX.to_le_bytes(),
        _ => (b as u32).to_le_bytes(),
    };
    for (k, w) in word.iter().enumerate() {
        if let Some(x) = bytes.get_mut(i + k) {
            *x = *w;
        }
    }
    *uri = format!("{}{}", &uri[..pos + 7], common::base64(&bytes));
}

/// The bytes of standard base64, padded or not (`None` if it is not base64).
fn decode_base64(s: &str) -> Option<Vec<u8>> {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD_NO_PAD
        .decode(s.trim_end_matches('='))
        .ok()
}

/// Byte-level mutations: flip, overwrite with a u32 extreme, truncate, insert.
fn mutate_bytes(bytes: &mut Vec<u8>, (op, a, b): (u8, u64, u64)) {
    if bytes.is_empty() {
        bytes.push(b as u8);
        return;
    }
    let i = (a % bytes.len() as u64) as usize;
    match op % 5 {
        0 | 1 => bytes[i] ^= (b as u8) | 1,
        2 => {
            let w = [u32::MAX, 0, 0x7fc0_0000, 1 << 31, b as u32][(b % 5) as usize];
            for (k, x) in w.to_le_bytes().iter().enumerate() {
                if let Some(y) = bytes.get_mut(i + k) {
                    *y = *x;
                }
            }
        }
        3 => bytes.truncate(i),
        _ => {
            let extra = EXTREME_TOKENS[(b % EXTREME_TOKENS.len() as u64) as usize];
            bytes.splice(i..i, extra.bytes());
        }
    }
}

/// Token-level mutations of a text format (OBJ, MTL, TOML): replace a token
/// by an extreme one, delete or duplicate a line, or a byte-level mutation.
fn mutate_text(text: &str, (op, a, b): (u8, u64, u64)) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return EXTREME_TOKENS[(b % EXTREME_TOKENS.len() as u64) as usize].to_string();
    }
    let li = (a % lines.len() as u64) as usize;
    match op % 6 {
        0..=2 => {
            let mut toks: Vec<String> = lines[li].split(' ').map(str::to_string).collect();
            let ti = ((a >> 32) % toks.len() as u64) as usize;
            // Keep the statement keyword most of the time so the value parsers are hit.
            let ti = if ti == 0 && toks.len() > 1 && b % 4 != 0 {
                1
            } else {
                ti
            };
            toks[ti] = EXTREME_TOKENS[(b % EXTREME_TOKENS.len() as u64) as usize].to_string();
            lines[li] = toks.join(" ");
        }
        3 => {
            lines.remove(li);
        }
        4 => {
            let l = lines[li].clone();
            lines.insert(li, l);
        }
        _ => {
            let mut bytes = lines[li].clone().into_bytes();
            mutate_bytes(&mut bytes, (op / 6, a >> 16, b));
            lines[li] = String::from_utf8_lossy(&bytes).into_owned();
        }
    }
    lines.join("\n") + "\n"
}

/// The invariants every successfully loaded scene must satisfy.
fn check_scene(s: &Scene) -> Result<(), String> {
    for (i, p) in s.mesh.positions.iter().enumerate() {
        if !(p.is_finite() && p.abs().max_element() <= MAX_COORDINATE) {
            return Err(format!("vertex {i} at {p:?}"));
        }
    }
    for (i, t) in s.mesh.triangles.iter().enumerate() {
        if t.iter().any(|&v| v as usize >= s.mesh.positions.len()) {
            return Err(format!("triangle {i} {t:?} out of range"));
        }
    }
    for m in &s.materials {
        if !(m.emission.is_finite()
            && m.emission.min_element() >= 0.0
            && m.emission.max_element() <= MAX_RADIANCE)
        {
            return Err(format!("material '{}' emission {:?}", m.name, m.emission));
        }
        m.bsdf
            .validate()
            .map_err(|e| format!("material '{}': {e}", m.name))?;
    }
    for n in &s.mesh.normals {
        if !n.is_finite() {
            return Err(format!("normal {n:?}"));
        }
    }
    let c = &s.camera;
    if !(c.position.is_finite()
        && c.forward.is_finite()
        && c.up.is_finite()
        && (c.forward.length() - 1.0).abs() < 1e-3
        && c.yfov > 0.0
        && c.yfov < std::f32::consts::PI)
    {
        return Err(format!("camera {c:?}"));
    }
    if !(s.lights.total_power().is_finite() && s.lights.total_power() >= 0.0) {
        return Err(format!("light power {}", s.lights.total_power()));
    }
    for k in 0..8 {
        let u = Vec2::new(k as f32 / 8.0 + 0.01, 0.37 + 0.07 * k as f32);
        if let Some(ls) = s.lights.sample_area(&s.mesh, u, Vec2::new(u.y, u.x))
            && !(ls.p.is_finite()
                && ls.n.is_finite()
                && ls.pdf_area.is_finite()
                && ls.pdf_area > 0.0)
        {
            return Err(format!("light sample {ls:?}"));
        }
    }
    // A few camera rays: the hit and its shading data must be finite.
    for y in 0..4 {
        for x in 0..4 {
            let ndc = Vec2::new(x as f32 / 1.5 - 1.0, y as f32 / 1.5 - 1.0);
            let dir = c.ray_direction(ndc, 1.0).normalize_or_zero();
            let ray = Ray::new(c.position, dir);
            if let Some(hit) = s.accel.intersect(&ray) {
                let si = s.mesh.interaction(&ray, &hit);
                if !(si.p.is_finite() && si.ng.is_finite() && si.ns.is_finite()) {
                    return Err(format!("interaction {si:?}"));
                }
                let bsdf = s.bsdf(&si);
                bsdf.validate()
                    .map_err(|e| format!("textured bsdf {bsdf:?}: {e}"))?;
                if !s.emission(&si).is_finite() {
                    return Err("emission at hit".into());
                }
                if let Some(bs) =
                    bsdf.sample(Vec3::new(0.3, 0.2, 0.93).normalize(), 0.4, Vec2::splat(0.3))
                    && !(bs.weight.is_finite() && bs.wi.is_finite())
                {
                    return Err(format!("bsdf sample {bs:?}"));
                }
            }
        }
    }
    Ok(())
}

/// Load `bytes` as `dir/name`; `Ok` scenes must pass [`check_scene`], errors
/// must name the file.
fn load_checked(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), TestCaseError> {
    let path = common::write(dir, name, bytes);
    let r = load(&path, &LoadOptions::default());
    if std::env::var_os("LUMIS_FUZZ_VERBOSE").is_some() {
        match &r {
            Ok(s) => eprintln!(
                "OK {name}: {} tris, {} warnings {:?}",
                s.mesh.len(),
                s.warnings.len(),
                s.warnings.first()
            ),
            Err(e) => eprintln!("ERR {e}"),
        }
    }
    match r {
        Ok(s) => {
            check_scene(&s).map_err(|e| TestCaseError::fail(format!("{name}: bad Ok scene: {e}")))
        }
        Err(e) => {
            let msg = e.to_string();
            // Every error starts with the file it is about: this one, or a
            // file it refers to (a missing buffer, an included file).
            prop_assert!(
                msg.starts_with(&dir.display().to_string()),
                "error does not name the file: {msg}"
            );
            Ok(())
        }
    }
}

/// A 2×2 PNG (for the texture path of the fuzzed glTF).
fn png_2x2() -> Vec<u8> {
    let img = image::RgbImage::from_fn(2, 2, |x, y| image::Rgb([200 * x as u8, 100, 50 * y as u8]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// The base glTF: a quad with a textured diffuse material instanced twice,
/// an emissive quad instance with emissive strength, and a camera.
fn base_gltf() -> String {
    let materials = r#"{"name": "tex", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0, "baseColorTexture": {"index": 0}}},
        {"name": "lamp", "emissiveFactor": [1, 0.5, 0.25], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 3}}},
        {"name": "glass", "pbrMetallicRoughness": {"roughnessFactor": 0}, "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1.5}}}"#;
    let png = format!("data:image/png;base64,{}", common::base64(&png_2x2()));
    let extra = format!(
        r#""extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"],
        "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.8, "aspectRatio": 1.0, "znear": 0.01}}}}],
        "images": [{{"uri": "{png}"}}],
        "samplers": [{{"wrapS": 33071}}],
        "textures": [{{"source": 0, "sampler": 0}}],"#
    );
    let prims = r#", {"attributes": {"POSITION": 0}, "indices": 1, "material": 2}"#;
    let nodes = r#"{"name": "root", "children": [1, 2, 3], "scale": [2, 2, 2]},
        {"name": "quad", "mesh": 0},
        {"name": "lamp", "mesh": 1, "translation": [0, 0, 1]},
        {"name": "cam", "camera": 0, "translation": [0.5, 0.5, 3]}"#;
    let text = common::quad_gltf(&extra, prims, materials, nodes);
    // A second mesh for the lamp, sharing the accessors.
    text.replacen(
        r#""meshes": ["#,
        r#""meshes": [{"name": "lampmesh", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 1}]}, "#,
        1,
    )
    // Mesh indices shifted by the insertion: the quad is now mesh 1.
    .replace(r#""name": "quad", "mesh": 0"#, r#""name": "quad", "mesh": 1"#)
    .replace(r#""name": "lamp", "mesh": 1"#, r#""name": "lamp", "mesh": 0"#)
}

/// The base glTF as a GLB (JSON chunk + BIN chunk).
fn base_glb() -> Vec<u8> {
    let text = base_gltf();
    let mut doc: Value = serde_json::from_str(&text).unwrap();
    doc["buffers"][0].as_object_mut().unwrap().remove("uri");
    common::glb(&serde_json::to_vec(&doc).unwrap(), &common::quad_buffer())
}

const BASE_OBJ: &str = "mtllib m.mtl\no box\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl white\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\ng lamp\nv 0 0 1\nv 1 0 1\nv 1 1 1\nusemtl lamp\nf -3 -2 -1\ng glass\nusemtl glass\nf 1 2 3 4\ng shiny\nusemtl plastic\nf 4 3 2\ng metal\nusemtl metal\nf 1 3 2\n";
const BASE_MTL: &str = "newmtl white\nKd 0.8 0.7 0.6\nmap_Kd -s 1 1 1 tex.png\n\nnewmtl lamp\nKd 0 0 0\nKe 5 4 3\n\nnewmtl glass\nillum 7\nNi 1.5\nd 0.5\nTr 0.5\n\nnewmtl plastic\nKd 0.5 0.5 0.5\nKs 0.1 0.1 0.1\nillum 2\nNs 10\nNi 1.4\n\nnewmtl metal\nKd 0.9 0.8 0.7\nPm 1\nPr 0.3\n";
const BASE_TOML: &str = "[[include]]\nfile = \"base.obj\"\ntranslate = [1, 2, 3]\nrotate = [0, 90, 0]\nscale = 2\n\n[[include]]\nfile = \"base.gltf\"\nmatrix = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n\n[camera]\nlook_from = [0, 0, 5]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 40\naspect = 1.5\n\n[render]\nwidth = 64\nheight = 64\nspp = 4\nmax_depth = 5\nintegrator = \"mis\"\n";

/// A directory with the unmutated companions (MTL, texture, OBJ, glTF).
fn fixture_dir(name: &str) -> PathBuf {
    let dir = common::temp_dir(name);
    common::write(&dir, "m.mtl", BASE_MTL.as_bytes());
    common::write(&dir, "tex.png", &png_2x2());
    common::write(&dir, "base.obj", BASE_OBJ.as_bytes());
    common::write(&dir, "base.gltf", base_gltf().as_bytes());
    dir
}

#[test]
fn base_files_load() {
    let dir = fixture_dir("base");
    for (name, bytes) in [
        ("b.gltf", base_gltf().into_bytes()),
        ("b.glb", base_glb()),
        ("b.obj", BASE_OBJ.as_bytes().to_vec()),
        ("b.toml", BASE_TOML.as_bytes().to_vec()),
    ] {
        let p = common::write(&dir, name, &bytes);
        let s = load(&p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_scene(&s).unwrap();
        assert!(s.lights.num_emissive_triangles() > 0, "{name}");
        assert!(
            !s.textures.is_empty(),
            "{name}: texture not loaded {:?}",
            s.warnings
        );
    }
}

proptest! {
    #![proptest_config(config(1920, 0x6c75_6d69_7301))]
    #[test]
    fn fuzz_gltf_json(p in plan(4)) {
        let dir = fixture_dir("gltf-json");
        let mut doc: Value = serde_json::from_str(&base_gltf()).unwrap();
        for m in &p {
            mutate_json(&mut doc, *m);
        }
        load_checked(&dir, "f.gltf", &serde_json::to_vec(&doc).unwrap())?;
    }
}

proptest! {
    #![proptest_config(config(960, 0x6c75_6d69_7302))]
    #[test]
    fn fuzz_gltf_bytes(p in plan(3)) {
        let dir = fixture_dir("gltf-bytes");
        let mut bytes = base_gltf().into_bytes();
        for m in &p {
            mutate_bytes(&mut bytes, *m);
        }
        load_checked(&dir, "f.gltf", &bytes)?;
    }
}

proptest! {
    #![proptest_config(config(1200, 0x6c75_6d69_7303))]
    #[test]
    fn fuzz_glb(p in plan(3)) {
        let dir = fixture_dir("glb");
        let mut bytes = base_glb();
        for m in &p {
            // Aim a third of the mutations at the 28-byte header and chunk headers.
            let m = if m.0 % 3 == 0 { (2, m.1 % 28, m.2) } else { *m };
            mutate_bytes(&mut bytes, m);
        }
        load_checked(&dir, "f.glb", &bytes)?;
    }
}

proptest! {
    #![proptest_config(config(1920, 0x6c75_6d69_7304))]
    #[test]
    fn fuzz_obj(p in plan(4)) {
        let dir = fixture_dir("obj");
        let mut text = BASE_OBJ.to_string();
        for m in &p {
            text = mutate_text(&text, *m);
        }
        load_checked(&dir, "f.obj", text.as_bytes())?;
    }
}

proptest! {
    #![proptest_config(config(1200, 0x6c75_6d69_7305))]
    #[test]
    fn fuzz_mtl(p in plan(4)) {
        let dir = fixture_dir("mtl");
        let mut text = BASE_MTL.to_string();
        for m in &p {
            text = mutate_text(&text, *m);
        }
        common::write(&dir, "m.mtl", text.as_bytes());
        load_checked(&dir, "f.obj", BASE_OBJ.as_bytes())?;
    }
}

proptest! {
    #![proptest_config(config(960, 0x6c75_6d69_7306))]
    #[test]
    fn fuzz_toml(p in plan(3)) {
        let dir = fixture_dir("toml");
        let mut text = BASE_TOML.to_string();
        for m in &p {
            text = mutate_text(&text, *m);
        }
        load_checked(&dir, "f.toml", text.as_bytes())?;
    }
}

/// The allocation cap is really in place: a 2 GiB request fails cleanly here.
#[test]
fn allocation_cap_is_active() {
    let mut v: Vec<u8> = Vec::new();
    assert!(v.try_reserve_exact(2 << 30).is_err());
    assert!(v.try_reserve_exact(1 << 20).is_ok());
}
