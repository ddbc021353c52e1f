//! Bad input beyond `errors.rs`: the colour policy (clamp with a warning),
//! special files, decompression bombs, instancing explosions, absurd
//! coordinates and camera values. Each case is a clean error naming the
//! file, or a documented clamp with a warning naming the file and material.

mod common;

use std::path::Path;

use glam::Vec3;
use lumis_materials::Bsdf;
use lumis_scene::{LoadOptions, MAX_RADIANCE, Scene, SceneError, load};

const NODE: &str = r#"{"name": "quad node", "mesh": 0}"#;

fn load_text(dir: &Path, name: &str, text: &str) -> Result<Scene, SceneError> {
    let p = common::write(dir, name, text.as_bytes());
    load(&p, &LoadOptions::default())
}

fn warned(s: &Scene, needles: &[&str]) -> bool {
    s.warnings
        .iter()
        .any(|w| needles.iter().all(|n| w.contains(n)))
}

fn assert_err_names(e: &SceneError, file: &str, what: &str) {
    let msg = e.to_string();
    assert!(msg.contains(file), "error does not name {file}: {msg}");
    assert!(msg.contains(what), "error does not say '{what}': {msg}");
}

#[test]
fn gltf_colours_are_clamped_with_a_warning() {
    let dir = common::temp_dir("bad-colours");
    let mats = r#"{"name": "neg", "pbrMetallicRoughness": {"baseColorFactor": [-1, 2, 0.5, 1], "metallicFactor": 0, "roughnessFactor": -3},
        "emissiveFactor": [-1, 0.5, 1]},
        {"name": "overflow", "emissiveFactor": [1e30, 1, 0], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 1e30}}},
        {"name": "bright", "emissiveFactor": [1, 1, 1], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 1e25}}},
        {"name": "negstrength", "emissiveFactor": [1, 1, 1], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": -2}}}"#;
    let prims = r#", {"attributes": {"POSITION": 0}, "indices": 1, "material": 1},
        {"attributes": {"POSITION": 0}, "indices": 1, "material": 2},
        {"attributes": {"POSITION": 0}, "indices": 1, "material": 3}"#;
    let extra = r#""extensionsUsed": ["KHR_materials_emissive_strength"],"#;
    let s = load_text(&dir, "c.gltf", &common::quad_gltf(extra, prims, mats, NODE)).unwrap();
    assert_eq!(
        s.materials[0].bsdf,
        Bsdf::Diffuse {
            albedo: Vec3::new(0.0, 1.0, 0.5)
        }
    );
    assert_eq!(s.materials[0].emission, Vec3::new(0.0, 0.5, 1.0));
    assert!(
        warned(&s, &["c.gltf", "'neg'", "baseColorFactor"]),
        "{:?}",
        s.warnings
    );
    assert!(
        warned(&s, &["c.gltf", "'neg'", "emissive"]),
        "{:?}",
        s.warnings
    );
    assert!(
        warned(&s, &["c.gltf", "'neg'", "roughnessFactor"]),
        "{:?}",
        s.warnings
    );
    // 1e30 × 1e30 overflows: that channel is dropped, not infinite.
    assert_eq!(s.materials[1].emission, Vec3::new(0.0, MAX_RADIANCE, 0.0));
    assert!(warned(&s, &["'overflow'"]), "{:?}", s.warnings);
    assert_eq!(s.materials[2].emission, Vec3::splat(MAX_RADIANCE));
    assert_eq!(s.materials[3].emission, Vec3::ZERO);
    assert!(
        warned(&s, &["'negstrength'", "emissiveStrength"]),
        "{:?}",
        s.warnings
    );
    for m in &s.materials {
        assert!(m.emission.is_finite() && m.emission.min_element() >= 0.0);
        m.bsdf.validate().unwrap();
    }
    assert!(s.lights.total_power().is_finite());
}

#[test]
fn mtl_colours_are_clamped_with_a_warning() {
    let dir = common::temp_dir("bad-mtl");
    common::write(
        &dir,
        "m.mtl",
        b"newmtl a\nKd -1 2 nan\nKe nan inf -5\n\nnewmtl b\nKd 0.25\nKe 1e30 0 0\n\nnewmtl c\nKd 1 2\nKs -1 -1 -1\nillum 2\nNi nan\nNs -5\n\nnewmtl d\nKe 1e39 1 1\n",
    );
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 2 3\nusemtl c\nf 1 2 3\nusemtl d\nf 1 2 3\n";
    let s = load_text(&dir, "m.obj", obj).unwrap();
    let m = |n: &str| s.materials.iter().find(|m| m.name == n).unwrap().clone();
    assert_eq!(
        m("a").bsdf,
        Bsdf::Diffuse {
            albedo: Vec3::new(0.0, 1.0, 0.0)
        }
    );
    assert_eq!(m("a").emission, Vec3::ZERO);
    assert!(warned(&s, &["m.obj", "'a'", "Kd"]), "{:?}", s.warnings);
    assert!(warned(&s, &["m.obj", "'a'", "Ke"]), "{:?}", s.warnings);
    // `Kd r` means `Kd r r r` (MTL); tobj 4.0 panics on it, the loader normalises it.
    assert_eq!(
        m("b").bsdf,
        Bsdf::Diffuse {
            albedo: Vec3::splat(0.25)
        }
    );
    assert_eq!(m("b").emission, Vec3::new(MAX_RADIANCE, 0.0, 0.0));
    // `Kd 1 2` is malformed: dropped (default albedo), and `Ks -1` clamps to 0,
    // so `illum 2` has no coat: Lambertian.
    assert!(matches!(m("c").bsdf, Bsdf::Diffuse { .. }), "{:?}", m("c"));
    // 1e39 does not fit an f32: tobj reads infinity, the loader drops it.
    assert!(m("d").emission.is_finite());
    for m in &s.materials {
        assert!(m.emission.is_finite() && m.emission.min_element() >= 0.0);
        m.bsdf.validate().unwrap();
    }
}

#[test]
fn code_built_scene_is_strict_about_colours() {
    use lumis_geometry::TriangleMesh;
    use lumis_materials::Material;
    for le in [
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(f32::NAN, 1.0, 1.0),
        Vec3::splat(f32::INFINITY),
        Vec3::splat(MAX_RADIANCE * 10.0),
    ] {
        let mut mesh = TriangleMesh::new();
        let o = mesh.add_object("t");
        mesh.push_triangle(
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::ZERO; 3],
            [glam::Vec2::ZERO; 3],
            0,
            o,
        )
        .unwrap();
        let mut m = Material::new("lamp", Bsdf::Diffuse { albedo: Vec3::ONE });
        m.emission = le;
        let e = Scene::new(mesh, vec![m], vec![], lumis_scene::Camera::default()).unwrap_err();
        assert!(e.to_string().contains("emission"), "{e}");
    }
}

#[test]
fn special_files_are_not_read() {
    let dir = common::temp_dir("special");
    // A directory with a scene extension.
    std::fs::create_dir_all(dir.join("folder.gltf")).unwrap();
    let e = load(&dir.join("folder.gltf"), &LoadOptions::default()).unwrap_err();
    assert_err_names(&e, "folder.gltf", "not a regular file");
    if Path::new("/dev/zero").exists() {
        // A buffer URI naming /dev/zero would read forever.
        let base = common::quad_gltf(
            "",
            "",
            r#"{"name": "w", "pbrMetallicRoughness": {"metallicFactor": 0}}"#,
            NODE,
        );
        let start = base.find("data:").unwrap();
        let end = start + base[start..].find('"').unwrap();
        let text = format!("{}/dev/zero{}", &base[..start], &base[end..]);
        let e = load_text(&dir, "zero.gltf", &text).unwrap_err();
        assert_err_names(&e, "/dev/zero", "not a regular file");
        // mtllib and map_Kd naming /dev/zero: warnings.
        common::write(&dir, "z.mtl", b"newmtl t\nKd 1 1 1\nmap_Kd /dev/zero\n");
        let s = load_text(
            &dir,
            "zero.obj",
            "mtllib /dev/zero\nmtllib z.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl t\nf 1 2 3\n",
        )
        .unwrap();
        assert!(
            warned(&s, &["/dev/zero", "cannot be opened"]),
            "{:?}",
            s.warnings
        );
        assert!(warned(&s, &["/dev/zero", "not used"]), "{:?}", s.warnings);
        assert!(s.textures.is_empty());
    }
}

/// A PNG that is only a signature and an IHDR chunk claiming `w × h`.
fn png_header(w: u32, h: u32) -> Vec<u8> {
    fn crc32(data: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8-bit RGB
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    // An empty zlib stream as the only IDAT, then IEND: a complete, tiny file.
    for (kind, data) in [
        (
            b"IDAT",
            &[0x78u8, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01][..],
        ),
        (b"IEND", &[][..]),
    ] {
        let mut chunk = kind.to_vec();
        chunk.extend_from_slice(data);
        png.extend_from_slice(&(data.len() as u32).to_be_bytes());
        png.extend_from_slice(&chunk);
        png.extend_from_slice(&crc32(&chunk).to_be_bytes());
    }
    png
}

#[test]
fn textures_that_fail_to_decode_are_warnings() {
    let dir = common::temp_dir("bad-tex");
    common::write(&dir, "junk.png", b"\x89PNG but not really");
    common::write(&dir, "huge.png", &png_header(16000, 16000));
    common::write(&dir, "side.png", &png_header(100_000, 1));
    common::write(
        &dir,
        "t.mtl",
        b"newmtl a\nmap_Kd junk.png\nnewmtl b\nmap_Kd huge.png\nnewmtl c\nmap_Kd side.png\nnewmtl d\nmap_Kd gone.png\n",
    );
    let obj = "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 2 3\nusemtl c\nf 1 2 3\nusemtl d\nf 1 2 3\n";
    let s = load_text(&dir, "t.obj", obj).unwrap();
    assert!(s.textures.is_empty());
    for f in ["junk.png", "huge.png", "side.png", "gone.png"] {
        assert!(
            warned(&s, &["t.obj", f, "not used"]),
            "{f}: {:?}",
            s.warnings
        );
    }
    assert!(warned(&s, &["huge.png", "more than"]), "{:?}", s.warnings);
}

#[test]
fn absurd_counts_and_instancing_explosions() {
    let dir = common::temp_dir("absurd");
    let base = common::quad_gltf(
        "",
        "",
        r#"{"name": "w", "pbrMetallicRoughness": {"metallicFactor": 0}}"#,
        NODE,
    );
    // An accessor without a buffer view claiming 2^32 − 1 elements.
    let text = base.replace(
        r#"{"bufferView": 0, "componentType": 5126, "count": 4"#,
        r#"{"componentType": 5126, "count": 4294967295"#,
    );
    assert_ne!(text, base);
    let e = load_text(&dir, "count.gltf", &text).unwrap_err();
    assert!(matches!(e, SceneError::Invalid { .. }), "{e:?}");
    assert_err_names(&e, "count.gltf", "bufferView");
    // A node DAG: 24 levels, each node with the next one twice as children
    // (2^24 visits of the leaf mesh): a clean error, found quickly.
    let mut nodes = String::new();
    for i in 0..24 {
        nodes.push_str(&format!(r#"{{"children": [{0}, {0}]}}, "#, i + 1));
    }
    nodes.push_str(NODE);
    let text = common::quad_gltf(
        "",
        "",
        r#"{"name": "w", "pbrMetallicRoughness": {"metallicFactor": 0}}"#,
        &nodes,
    );
    // (No clock: the error names the reason, so the loader refused the
    // DAG instead of instancing its 2^24 copies.)
    match load_text(&dir, "dag.gltf", &text) {
        Err(e) => assert_err_names(&e, "dag.gltf", "cyclic or absurdly deep"),
        Ok(s) => panic!("a 2^24-fold instancing loaded: {} triangles", s.mesh.len()),
    }
    // Sparse accessors are not supported: an error, not a silent misread.
    let text = base.replace(
        r#""count": 4, "type": "VEC3""#,
        r#""count": 4, "type": "VEC3", "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 0}}"#,
    );
    let e = load_text(&dir, "sparse.gltf", &text).unwrap_err();
    assert_err_names(&e, "sparse.gltf", "sparse");
}

#[test]
fn absurd_coordinates() {
    let dir = common::temp_dir("coords");
    let base = common::quad_gltf(
        "",
        "",
        r#"{"name": "w", "pbrMetallicRoughness": {"metallicFactor": 0}}"#,
        r#"{"name": "quad node", "mesh": 0, "scale": [1e30, 1e30, 1e30]}"#,
    );
    let e = load_text(&dir, "big.gltf", &base).unwrap_err();
    assert_err_names(&e, "big.gltf", "beyond");
    let e = load_text(&dir, "big.obj", "v 0 0 0\nv 1e30 0 0\nv 0 1 0\nf 1 2 3\n").unwrap_err();
    assert_err_names(&e, "big.obj", "beyond");
    let e = load_text(&dir, "inf.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n").unwrap_err();
    assert_err_names(&e, "inf.obj", "non-finite");
    // Index 2^32 − 1 and a negative index beyond the start.
    for (i, f) in [
        "f 1 2 4294967295",
        "f 1 2 -4294967295",
        "f 1 2 0",
        "f -9 1 2",
    ]
    .iter()
    .enumerate()
    {
        let name = format!("idx{i}.obj");
        let e = load_text(&dir, &name, &format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n{f}\n")).unwrap_err();
        assert!(e.to_string().contains(&name), "{e}");
    }
}

#[test]
fn manifest_camera_values_are_checked() {
    let dir = common::temp_dir("cam");
    common::write(&dir, "tri.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    for (i, cam) in [
        "look_from = [nan, 0, 5]\nlook_at = [0, 0, 0]",
        "look_from = [0, 0, 5]\nlook_at = [0, inf, 0]",
        "look_from = [0, 0, 5]\nlook_at = [0, 0, 0]\nup = [nan, 1, 0]",
        "fov = nan",
        "fov = 0",
        "fov = 180",
        "fov = -5",
        "aspect = nan",
        "aspect = -1",
    ]
    .iter()
    .enumerate()
    {
        let name = format!("cam{i}.toml");
        let text = format!("[[include]]\nfile = \"tri.obj\"\n[camera]\n{cam}\n");
        let e = load_text(&dir, &name, &text).unwrap_err();
        assert_err_names(&e, &name, "[camera]");
    }
    // Degenerate but finite: look_from == look_at, up parallel to the view.
    let s = load_text(
        &dir,
        "same.toml",
        "[[include]]\nfile = \"tri.obj\"\n[camera]\nlook_from = [1, 1, 1]\nlook_at = [1, 1, 1]\nup = [0, 0, 0]\n",
    )
    .unwrap();
    assert!(s.camera.forward.is_finite() && s.camera.up.is_finite());
    // Singular and non-finite include transforms.
    for (i, t) in [
        "scale = 0",
        "scale = nan",
        "scale = 1e38\nrotate = [0, 45, 0]",
        "translate = [inf, 0, 0]",
    ]
    .iter()
    .enumerate()
    {
        let name = format!("xf{i}.toml");
        let e = load_text(
            &dir,
            &name,
            &format!("[[include]]\nfile = \"tri.obj\"\n{t}\n"),
        )
        .unwrap_err();
        assert!(
            e.to_string().contains(&name) || e.to_string().contains("tri.obj"),
            "{e}"
        );
    }
}
