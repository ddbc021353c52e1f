//! One test per loader error class: each must be a clean, typed error (or a
//! warning, where SCENES.md says so), naming the file.

mod common;

use std::path::Path;

use lumis_materials::Bsdf;
use lumis_scene::{LoadOptions, SceneError, load};

const DIFFUSE: &str = r#"{"name": "white", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0}}"#;
const NODE: &str = r#"{"name": "quad node", "mesh": 0}"#;

fn load_text(dir: &Path, name: &str, text: &str) -> Result<lumis_scene::Scene, SceneError> {
    let p = common::write(dir, name, text.as_bytes());
    load(&p, &LoadOptions::default())
}

fn assert_names_file(e: &SceneError, file: &str) {
    let msg = e.to_string();
    assert!(msg.contains(file), "error does not name {file}: {msg}");
}

#[test]
fn valid_quad_loads() {
    let dir = common::temp_dir("valid");
    let s = load_text(&dir, "quad.gltf", &common::quad_gltf("", "", DIFFUSE, NODE)).unwrap();
    assert_eq!(s.mesh.len(), 2);
    assert_eq!(s.mesh.object_names, vec!["quad node".to_string()]);
    // A glTF non-metal keeps its specular layer (F0 = 0.04, SCENES.md);
    // roughness defaults to 1.
    assert_eq!(
        s.materials[0].bsdf,
        Bsdf::MetallicRoughness(lumis_materials::MetallicRoughness {
            base: glam::Vec3::splat(0.5),
            metallic: 0.0,
            roughness: 1.0,
            eta: 1.5,
            specular: 1.0,
            specular_color: glam::Vec3::ONE,
            transmission: 0.0,
        })
    );
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

#[test]
fn missing_file() {
    for name in ["nope.gltf", "nope.glb", "nope.obj", "nope.toml", "nope.xyz"] {
        let e = load(
            Path::new("/nonexistent/dir").join(name).as_path(),
            &LoadOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(e, SceneError::Io { .. }), "{name}: {e:?}");
        assert_names_file(&e, name);
    }
}

#[test]
fn wrong_extension() {
    let dir = common::temp_dir("ext");
    let e = load_text(&dir, "scene.fbx", "whatever").unwrap_err();
    assert!(matches!(e, SceneError::UnsupportedFormat { .. }), "{e:?}");
    assert_names_file(&e, "scene.fbx");
}

#[test]
fn malformed_json() {
    let dir = common::temp_dir("json");
    for (i, text) in ["{", "not json", "{\"asset\": 5}", "", "[1,2,3]"]
        .iter()
        .enumerate()
    {
        let name = format!("bad{i}.gltf");
        let e = load_text(&dir, &name, text).unwrap_err();
        assert!(
            matches!(e, SceneError::Parse { .. } | SceneError::Invalid { .. }),
            "{e:?}"
        );
        assert_names_file(&e, &name);
    }
}

#[test]
fn malformed_glb() {
    let dir = common::temp_dir("glb");
    let mut cases: Vec<Vec<u8>> = vec![b"glTF".to_vec(), b"glTF\x02\0\0\0\x04\0\0\0".to_vec()];
    // Header claims more bytes than there are.
    cases.push(
        [
            b"glTF".as_slice(),
            &2u32.to_le_bytes(),
            &1000u32.to_le_bytes(),
            &[0u8; 8],
        ]
        .concat(),
    );
    // JSON chunk longer than the file.
    cases.push(
        [
            b"glTF".as_slice(),
            &2u32.to_le_bytes(),
            &28u32.to_le_bytes(),
            &500u32.to_le_bytes(),
            b"JSON",
            b"{}  ",
        ]
        .concat(),
    );
    for (i, c) in cases.iter().enumerate() {
        let name = format!("bad{i}.glb");
        let p = common::write(&dir, &name, c);
        let e = load(&p, &LoadOptions::default()).unwrap_err();
        assert!(matches!(e, SceneError::Parse { .. }), "{e:?}");
        assert_names_file(&e, &name);
    }
}

#[test]
fn index_out_of_range() {
    let dir = common::temp_dir("index");
    // Rewrite one index (the last u16) to 9 with 4 vertices.
    let mut buf = common::quad_buffer();
    let n = buf.len();
    buf[n - 2] = 9;
    let text = common::quad_gltf("", "", DIFFUSE, NODE).replace(
        &common::base64(&common::quad_buffer()),
        &common::base64(&buf),
    );
    let e = load_text(&dir, "idx.gltf", &text).unwrap_err();
    assert!(matches!(e, SceneError::Invalid { .. }), "{e:?}");
    assert!(e.to_string().contains("out of range"), "{e}");
    assert_names_file(&e, "idx.gltf");
}

#[test]
fn accessor_past_buffer_and_absurd_counts() {
    let dir = common::temp_dir("accessor");
    let base = common::quad_gltf("", "", DIFFUSE, NODE);
    let cases = [
        // Accessor count beyond its view.
        base.replace(
            r#""count": 4, "type": "VEC3""#,
            r#""count": 400000000, "type": "VEC3""#,
        ),
        // View beyond its buffer.
        base.replace(
            r#""byteOffset": 48, "byteLength": 12"#,
            r#""byteOffset": 48, "byteLength": 1200"#,
        ),
        // Buffer claims more than the data URI holds.
        base.replace(r#""byteLength": 60"#, r#""byteLength": 6000000000"#),
        // Accessor offset past the view.
        base.replace(
            r#""componentType": 5123, "count": 6"#,
            r#""componentType": 5123, "byteOffset": 40, "count": 6"#,
        ),
    ];
    for (i, text) in cases.iter().enumerate() {
        assert_ne!(text, &base, "case {i} did not change the file");
        let name = format!("acc{i}.gltf");
        let e = load_text(&dir, &name, text).unwrap_err();
        assert!(matches!(e, SceneError::Invalid { .. }), "case {i}: {e:?}");
        assert_names_file(&e, &name);
    }
}

#[test]
fn wrong_component_types() {
    let dir = common::temp_dir("types");
    let base = common::quad_gltf("", "", DIFFUSE, NODE);
    let cases = [
        // Float indices.
        base.replace(
            r#""componentType": 5123, "count": 6"#,
            r#""componentType": 5126, "count": 3"#,
        ),
        // VEC2 positions.
        base.replace(
            r#""count": 4, "type": "VEC3""#,
            r#""count": 4, "type": "VEC2""#,
        ),
    ];
    for (i, text) in cases.iter().enumerate() {
        assert_ne!(text, &base);
        let name = format!("type{i}.gltf");
        let e = load_text(&dir, &name, text).unwrap_err();
        assert!(matches!(e, SceneError::Invalid { .. }), "case {i}: {e:?}");
        assert_names_file(&e, &name);
    }
}

#[test]
fn missing_buffer_file() {
    let dir = common::temp_dir("buffer");
    let base = common::quad_gltf("", "", DIFFUSE, NODE);
    let start = base.find("data:").unwrap();
    let end = start + base[start..].find('"').unwrap();
    let text = format!("{}missing.bin{}", &base[..start], &base[end..]);
    let e = load_text(&dir, "buf.gltf", &text).unwrap_err();
    assert!(matches!(e, SceneError::Io { .. }), "{e:?}");
    assert_names_file(&e, "missing.bin");
    // An external buffer that exists loads.
    common::write(&dir, "quad.bin", &common::quad_buffer());
    let text = format!("{}quad.bin{}", &base[..start], &base[end..]);
    assert_eq!(load_text(&dir, "ext.gltf", &text).unwrap().mesh.len(), 2);
}

#[test]
fn unsupported_primitive_mode_warns() {
    let dir = common::temp_dir("mode");
    let points = r#", {"attributes": {"POSITION": 0}, "mode": 0}"#;
    let s = load_text(
        &dir,
        "mode.gltf",
        &common::quad_gltf("", points, DIFFUSE, NODE),
    )
    .unwrap();
    assert_eq!(s.mesh.len(), 2);
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(
        s.warnings[0].contains("quad") && s.warnings[0].contains("Points"),
        "{:?}",
        s.warnings
    );
    // Only non-triangle primitives: nothing to render, an error.
    let only = common::quad_gltf("", "", DIFFUSE, NODE).replace(
        r#""indices": 1, "material": 0}"#,
        r#""indices": 1, "material": 0, "mode": 1}"#,
    );
    let e = load_text(&dir, "lines.gltf", &only).unwrap_err();
    assert!(matches!(e, SceneError::Empty { .. }), "{e:?}");
}

/// Lights that no node places are not in the scene (and are no longer
/// "ignored" with a warning: placed ones are loaded, issue 14).
#[test]
fn unplaced_punctual_lights_are_not_loaded() {
    let dir = common::temp_dir("punctual");
    let extra = r#""extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point"}, {"type": "spot", "spot": {}}]}},"#;
    let s = load_text(
        &dir,
        "lights.gltf",
        &common::quad_gltf(extra, "", DIFFUSE, NODE),
    )
    .unwrap();
    let w: Vec<_> = s
        .warnings
        .iter()
        .filter(|w| w.contains("KHR_lights_punctual"))
        .collect();
    assert!(w.is_empty(), "{:?}", s.warnings);
    assert!(s.lights.is_empty());
    assert!(s.punctual.is_empty());
}

#[test]
fn unsupported_required_extension() {
    let dir = common::temp_dir("required");
    let extra = r#""extensionsRequired": ["KHR_draco_mesh_compression"], "extensionsUsed": ["KHR_draco_mesh_compression"],"#;
    let e = load_text(
        &dir,
        "draco.gltf",
        &common::quad_gltf(extra, "", DIFFUSE, NODE),
    )
    .unwrap_err();
    assert!(e.to_string().contains("KHR_draco_mesh_compression"), "{e}");
}

#[test]
fn cameras_first_named_and_missing() {
    let dir = common::temp_dir("camera");
    let extra = r#""cameras": [{"name": "camA", "type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 2.0, "znear": 0.1}},
                               {"name": "camB", "type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1}}],"#;
    // Node 1: camera A under a parent that scales by 100 and translates;
    // node 2: camera B rotated 90° about Y.
    let nodes = r#"{"name": "quad node", "mesh": 0, "children": [1, 2]},
        {"name": "nodeA", "camera": 0, "translation": [0, 0, 5], "scale": [100, 100, 100]},
        {"name": "nodeB", "camera": 1, "rotation": [0, 0.7071068, 0, 0.7071068]}"#;
    let text = common::quad_gltf(extra, "", DIFFUSE, nodes);
    let p = common::write(&dir, "cams.gltf", text.as_bytes());
    let s = load(&p, &LoadOptions::default()).unwrap();
    assert_eq!(s.camera.name.as_deref(), Some("nodeA"));
    assert!((s.camera.position - glam::Vec3::new(0.0, 0.0, 5.0)).length() < 1e-5);
    assert!((s.camera.forward - glam::Vec3::NEG_Z).length() < 1e-5);
    assert!((s.camera.yfov - 0.5).abs() < 1e-6);
    assert_eq!(s.camera.aspect, Some(2.0));
    let s = load(
        &p,
        &LoadOptions {
            camera: Some("camB".into()),
        },
    )
    .unwrap();
    assert!(
        (s.camera.forward - glam::Vec3::NEG_X).length() < 1e-5,
        "{:?}",
        s.camera
    );
    assert_eq!(s.camera.aspect, None);
    let e = load(
        &p,
        &LoadOptions {
            camera: Some("nope".into()),
        },
    )
    .unwrap_err();
    let SceneError::CameraNotFound { available, .. } = &e else {
        panic!("{e:?}");
    };
    assert_eq!(available, &vec!["nodeA".to_string(), "nodeB".to_string()]);
    assert!(e.to_string().contains("nodeA, nodeB"), "{e}");
}

#[test]
fn glb_roundtrip() {
    let dir = common::temp_dir("glbok");
    // Build a GLB: the JSON with the buffer as the BIN chunk.
    let bin = common::quad_buffer();
    let json = common::quad_gltf("", "", DIFFUSE, NODE);
    let start = json.find(r#", "uri""#).unwrap();
    let end = start + json[start..].find('}').unwrap();
    let json = format!("{}{}", &json[..start], &json[end..]);
    let glb = common::glb(json.as_bytes(), &bin);
    let p = common::write(&dir, "quad.glb", &glb);
    let s = load(&p, &LoadOptions::default()).unwrap();
    assert_eq!(s.mesh.len(), 2);
}

#[test]
fn gltf_material_mapping() {
    let dir = common::temp_dir("materials");
    let mats = r#"{"name": "glass", "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1.33}}, "pbrMetallicRoughness": {"metallicFactor": 0, "roughnessFactor": 0.3}},
        {"name": "metal", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.8, 0.7, 1], "metallicFactor": 0.5, "roughnessFactor": 0.4}},
        {"name": "plastic", "extensions": {"KHR_materials_specular": {"specularFactor": 1}}, "pbrMetallicRoughness": {"metallicFactor": 0, "roughnessFactor": 0.5}},
        {"name": "diffuse", "pbrMetallicRoughness": {"metallicFactor": 0.2}, "emissiveFactor": [1, 0.5, 0], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4}}}"#;
    // Four primitives sharing the quad, one per material.
    let prims = r#", {"attributes": {"POSITION": 0}, "indices": 1, "material": 1},
        {"attributes": {"POSITION": 0}, "indices": 1, "material": 2},
        {"attributes": {"POSITION": 0}, "indices": 1, "material": 3}"#;
    let extra = r#""extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_specular", "KHR_materials_emissive_strength"],"#;
    let s = load_text(
        &dir,
        "mats.gltf",
        &common::quad_gltf(extra, prims, mats, NODE),
    )
    .unwrap();
    use glam::Vec3;
    use lumis_materials::MetallicRoughness;
    // Rough glass: the rough dielectric inside the metallic-roughness BSDF
    // (no "rendered smooth" warning any more).
    let Bsdf::MetallicRoughness(glass) = s.materials[0].bsdf else {
        panic!("{:?}", s.materials[0])
    };
    assert_eq!(
        (glass.eta, glass.transmission, glass.metallic),
        (1.33, 1.0, 0.0)
    );
    assert_eq!(glass.roughness, 0.3);
    assert!(
        !s.warnings.iter().any(|w| w.contains("smooth")),
        "{:?}",
        s.warnings
    );
    // metallic 0.5: the mix of both lobes, not a threshold.
    assert_eq!(
        s.materials[1].bsdf,
        Bsdf::MetallicRoughness(MetallicRoughness {
            base: Vec3::new(0.9, 0.8, 0.7),
            metallic: 0.5,
            roughness: 0.4,
            ..MetallicRoughness::default()
        })
    );
    assert_eq!(
        s.materials[2].bsdf,
        Bsdf::MetallicRoughness(MetallicRoughness {
            metallic: 0.0,
            roughness: 0.5,
            ..MetallicRoughness::default()
        })
    );
    assert_eq!(
        s.materials[3].bsdf,
        Bsdf::MetallicRoughness(MetallicRoughness {
            metallic: 0.2,
            ..MetallicRoughness::default()
        })
    );
    assert_eq!(s.materials[3].emission, Vec3::new(4.0, 2.0, 0.0));
    assert_eq!(s.lights.num_emissive_triangles(), 2);
}

#[test]
fn obj_errors_and_warnings() {
    let dir = common::temp_dir("obj");
    // Index out of range.
    let e = load_text(&dir, "oob.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap_err();
    assert!(matches!(e, SceneError::Invalid { .. }), "{e:?}");
    assert_names_file(&e, "oob.obj");
    // NaN coordinates.
    let e = load_text(&dir, "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap_err();
    assert!(matches!(e, SceneError::Invalid { .. }), "{e:?}");
    assert_names_file(&e, "nan.obj");
    // Garbage coordinates: a parse error.
    let e = load_text(&dir, "junk.obj", "v 0 zero 0\n").unwrap_err();
    assert_names_file(&e, "junk.obj");
    // Missing .mtl and an unknown statement (twice): warnings, default material.
    let s = load_text(
        &dir,
        "warn.obj",
        "mtllib gone.mtl\ncstype bezier\ncstype bezier\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n",
    )
    .unwrap();
    assert_eq!(s.mesh.len(), 1);
    assert!(
        s.warnings.iter().any(|w| w.contains("gone.mtl")),
        "{:?}",
        s.warnings
    );
    assert_eq!(
        s.warnings.iter().filter(|w| w.contains("'cstype'")).count(),
        1,
        "{:?}",
        s.warnings
    );
    assert!(matches!(s.materials[0].bsdf, Bsdf::Diffuse { .. }));
}

#[test]
fn obj_mtl_mapping() {
    let dir = common::temp_dir("mtl");
    common::write(
        &dir,
        "m.mtl",
        b"newmtl glass\nd 0.5\n\nnewmtl mirror\nillum 3\nKs 0.9 0.9 0.9\n\nnewmtl metal\nKd 0.8 0.6 0.2\nPm 1\nPr 0.3\n\
          \nnewmtl plastic\nillum 2\nKd 0.5 0.5 0.5\nKs 0.1 0.1 0.1\nNs 198\nNi 1\n\nnewmtl lamp\nKd 0 0 0\nKe 5 5 5\nfoo 1\nfoo 2\n",
    );
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n\
        g a\nusemtl glass\nf 1 2 3\ng b\nusemtl mirror\nf 2 4 3\ng c\nusemtl metal\nf 1 2 3\n\
        g d\nusemtl plastic\nf 1 2 3\ng lamp\nusemtl lamp\nf 1 2 3\nf 2 4 3\n";
    let s = load_text(&dir, "m.obj", obj).unwrap();
    use glam::Vec3;
    let m = |n: &str| s.materials.iter().find(|m| m.name == n).unwrap().clone();
    assert_eq!(m("glass").bsdf, Bsdf::Dielectric { eta: 1.5 });
    assert_eq!(
        m("mirror").bsdf,
        Bsdf::Conductor {
            f0: Vec3::splat(0.9),
            alpha: 0.0
        }
    );
    let Bsdf::Conductor { f0, alpha } = m("metal").bsdf else {
        panic!()
    };
    assert_eq!(f0, Vec3::new(0.8, 0.6, 0.2));
    assert!((alpha - 0.09).abs() < 1e-6);
    assert_eq!(
        m("plastic").bsdf,
        Bsdf::Plastic {
            albedo: Vec3::splat(0.5),
            eta: 1.5,
            alpha: 0.1
        }
    );
    assert_eq!(m("lamp").emission, Vec3::splat(5.0));
    assert_eq!(s.lights.num_objects(), 1);
    assert_eq!(s.lights.num_emissive_triangles(), 2);
    assert_eq!(
        s.warnings.iter().filter(|w| w.contains("'foo'")).count(),
        1,
        "{:?}",
        s.warnings
    );
    assert_eq!(s.mesh.object_names, vec!["a", "b", "c", "d", "lamp"]);
}

#[test]
fn manifest_includes_transforms_camera_and_defaults() {
    let dir = common::temp_dir("manifest");
    common::write(&dir, "tri.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    common::write(
        &dir,
        "quad.gltf",
        common::quad_gltf("", "", DIFFUSE, NODE).as_bytes(),
    );
    let text = r#"
        [[include]]
        file = "tri.obj"
        translate = [10, 0, 0]
        [[include]]
        file = "quad.gltf"
        scale = 2
        [camera]
        look_from = [0, 0, 10]
        look_at = [0, 0, 0]
        fov = 30
        [render]
        width = 320
        height = 200
        spp = 16
        max_depth = 5
        integrator = "mis"
    "#;
    let s = load_text(&dir, "scene.toml", text).unwrap();
    assert_eq!(s.mesh.len(), 3);
    let (min, max) = s.bounds();
    assert!((min - glam::Vec3::ZERO).length() < 1e-6, "{min}");
    assert!(
        (max - glam::Vec3::new(11.0, 2.0, 0.0)).length() < 1e-6,
        "{max}"
    );
    assert!((s.camera.yfov - 30f32.to_radians()).abs() < 1e-6);
    assert_eq!(s.defaults.width, Some(320));
    assert_eq!(s.defaults.integrator.as_deref(), Some("mis"));
    // Errors: syntax, unknown key, missing include, named camera not found.
    let e = load_text(&dir, "bad.toml", "[[include]\n").unwrap_err();
    assert!(matches!(e, SceneError::Parse { .. }), "{e:?}");
    let e = load_text(
        &dir,
        "typo.toml",
        "[[include]]\nfile = \"tri.obj\"\ntranslat = [1,2,3]\n",
    )
    .unwrap_err();
    assert!(e.to_string().contains("translat"), "{e}");
    let e = load_text(&dir, "gone.toml", "[[include]]\nfile = \"gone.obj\"\n").unwrap_err();
    assert!(
        matches!(e, SceneError::Io { .. }) && e.to_string().contains("gone.obj"),
        "{e}"
    );
    let e = load_text(
        &dir,
        "cam.toml",
        "[[include]]\nfile = \"tri.obj\"\n[camera]\nname = \"x\"\n",
    )
    .unwrap_err();
    assert!(matches!(e, SceneError::CameraNotFound { .. }), "{e:?}");
    let e = load_text(&dir, "cycle.toml", "[[include]]\nfile = \"cycle.toml\"\n").unwrap_err();
    assert!(e.to_string().contains("nested"), "{e}");
}
