//! glTF material inputs (SCENES.md, Materials): normal maps (TANGENT and
//! MikkTSpace), alpha MASK / BLEND through the hit filter, COLOR_0, each
//! texture's TEXCOORD set, KHR_texture_transform and wrap modes, and the
//! handling of extensions that are not modelled.

mod common;
#[path = "common/gltf_build.rs"]
mod gltf_build;

use glam::{Vec2, Vec3};
use gltf_build::{gltf, png_rgba, quad};
use lumis_geometry::Ray;
use lumis_materials::Bsdf;
use lumis_sampling::frame::Frame;
use lumis_scene::{LoadOptions, Scene, load};

fn load_json(name: &str, json: &str) -> Result<Scene, lumis_scene::SceneError> {
    let dir = common::temp_dir(name);
    let p = common::write(&dir, &format!("{name}.gltf"), json.as_bytes());
    load(&p, &LoadOptions::default())
}

/// A mirror quad in z = 0 (normal +Z), uv u along +x, v along −y.
fn mirror_quad(tangent: Option<[f32; 4]>) -> gltf_build::Prim {
    let mut q = quad([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 0);
    if let Some(t) = tangent {
        q.tangents = vec![t; 4];
    }
    q
}

/// The tangent-space normal the 8-bit texel `c` encodes (×scale in x, y).
fn decoded(c: [u8; 3], scale: f32) -> Vec3 {
    let f = |x: u8| 2.0 * x as f32 / 255.0 - 1.0;
    Vec3::new(f(c[0]) * scale, f(c[1]) * scale, f(c[2])).normalize()
}

fn mirror_scene(tangent: Option<[f32; 4]>, texel: [u8; 3], scale: f32) -> Scene {
    let mats = format!(
        r#"{{"name": "mirror", "pbrMetallicRoughness": {{"metallicFactor": 1, "roughnessFactor": 0}},
            "normalTexture": {{"index": 0, "scale": {scale}}}}}"#
    );
    let img = png_rgba(1, 1, &[[texel[0], texel[1], texel[2], 255]]);
    let json = gltf(&[mirror_quad(tangent)], &mats, &[img], &[], "");
    load_json("nmap", &json).unwrap()
}

/// A flat mirror with a constant tilted normal map reflects like a mirror
/// tilted by that normal: with TANGENT (both handednesses) and with
/// MikkTSpace tangents (no TANGENT), and with the map's `scale`.
#[test]
fn normal_map_tilts_a_mirror() {
    let texel = [170u8, 150, 230];
    let wo = Vec3::new(0.2, -0.3, 1.0).normalize();
    for (tangent, flip_y, scale) in [
        (Some([1.0, 0.0, 0.0, 1.0]), 1.0, 1.0),
        (Some([1.0, 0.0, 0.0, -1.0]), -1.0, 1.0),
        // MikkTSpace, as Blender computes it: tangent +u = +x, bitangent
        // towards the image's top (uv v = 0) = +y, handedness +1.
        (None, 1.0, 1.0),
        (None, 1.0, 0.5),
    ] {
        let s = mirror_scene(tangent, texel, scale);
        let n_ts = decoded(texel, scale);
        let expected = Vec3::new(n_ts.x, flip_y * n_ts.y, n_ts.z);
        let si = s.mesh.interaction_at(0, Vec3::new(0.2, 0.3, 0.5));
        let (bsdf, ns) = s.shading(&si);
        assert!(
            (ns - expected).length() < 1e-5,
            "{tangent:?} scale {scale}: ns {ns} expected {expected}"
        );
        // Reflection about the tilted normal.
        let frame = Frame::from_normal(ns);
        let bs = bsdf
            .sample(frame.to_local(wo), 0.5, Vec2::new(0.5, 0.5))
            .unwrap();
        assert!(bs.is_delta);
        let wi = frame.to_world(bs.wi);
        let want = 2.0 * wo.dot(expected) * expected - wo;
        assert!((wi - want).length() < 1e-5, "{wi} vs {want}");
        // An untilted mirror would reflect elsewhere.
        assert!((wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() > 0.1);
    }
}

/// A 2×2 checker RGBA texture: alpha 0 at (0,0) and (1,1), 255 elsewhere.
fn checker_alpha() -> Vec<u8> {
    png_rgba(
        2,
        2,
        &[
            [255, 255, 255, 0],
            [255, 255, 255, 255],
            [255, 255, 255, 255],
            [255, 255, 255, 0],
        ],
    )
}

/// MASK cuts the surface out for closest-hit and shadow rays alike,
/// exactly where alpha < cutoff; OPAQUE ignores the same texture; BLEND
/// keeps it with probability alpha, deterministically.
#[test]
fn alpha_mask_and_blend() {
    let mats = r#"{"name": "mask", "alphaMode": "MASK", "alphaCutoff": 0.5,
            "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}},
        {"name": "opaque", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}},
        {"name": "blend", "alphaMode": "BLEND",
            "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.3], "metallicFactor": 0}}"#;
    // Nearest-like lookups: sample texel centres (bilinear is exact there).
    let prims = [
        quad([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 0),
        quad([0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 1),
    ];
    let json = gltf(&prims, mats, &[checker_alpha()], &[], "");
    let s = load_json("alpha", &json).unwrap();
    // uv (0.25, 0.25) is texel (0, 0): alpha 0 → the ray passes the mask
    // and hits the opaque quad at z = −1; (0.75, 0.25) is opaque.
    // World: u = (x + 1)/2, v = (1 − y)/2.
    let down = |x: f32, y: f32| Ray::new(Vec3::new(x, y, 1.0), Vec3::NEG_Z);
    let hit = s.intersect(&down(-0.5, 0.5)).unwrap();
    assert_eq!(s.mesh.material[hit.prim as usize], 1, "cut-out not passed");
    let hit = s.intersect(&down(0.5, 0.5)).unwrap();
    assert_eq!(s.mesh.material[hit.prim as usize], 0);
    // Shadow rays: a segment ending between the two quads.
    let seg = |x: f32, y: f32| Ray {
        t_max: 1.5,
        ..down(x, y)
    };
    assert!(!s.occluded(&seg(-0.5, 0.5)));
    assert!(!s.occluded(&seg(0.5, -0.5)));
    assert!(s.occluded(&seg(0.5, 0.5)));
    assert!(s.occluded(&seg(-0.5, -0.5)));

    // BLEND: a third quad in front with alpha 0.3.
    let prims = [
        quad([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 2),
        quad([0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 1),
    ];
    let json = gltf(&prims, mats, &[checker_alpha()], &[], "");
    let s = load_json("blend", &json).unwrap();
    let n = 20000;
    let mut kept = 0;
    for i in 0..n {
        let x = (i % 200) as f32 / 200.0 - 0.5;
        let y = (i / 200) as f32 / 200.0 - 0.5;
        let r = down(x, y);
        let h = s.intersect(&r).unwrap();
        // Deterministic: the same ray gives the same answer.
        assert_eq!(s.intersect(&r).unwrap().prim, h.prim);
        if s.materials[s.mesh.material[h.prim as usize] as usize].name == "blend" {
            kept += 1;
        }
    }
    let f = kept as f64 / n as f64;
    // Binomial: sd = sqrt(0.3·0.7/20000) = 0.0032; 5 sd.
    assert!((f - 0.3).abs() < 0.017, "blend kept {f}");
}

/// COLOR_0 multiplies the base colour; a texture reads its own TEXCOORD set
/// through KHR_texture_transform and the sampler's wrap modes, landing on
/// the expected texel (pixel-exact lookups on a known 4×2 texture).
#[test]
fn vertex_colour_texcoord_transform_and_wraps() {
    // Green channel (roughness, linear) = 10·(1 + x + 4y) / 255.
    let px: Vec<[u8; 4]> = (0..8).map(|i| [0, 10 * (i as u8 + 1), 255, 255]).collect();
    let img = png_rgba(4, 2, &px);
    let g = |x: usize, y: usize| (10 * (1 + x + 4 * y)) as f32 / 255.0;
    let mats = r#"{"name": "vc", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0}}},
        {"name": "xf", "pbrMetallicRoughness": {"metallicFactor": 0.5,
            "metallicRoughnessTexture": {"index": 0, "texCoord": 0,
              "extensions": {"KHR_texture_transform": {"offset": [0.25, 0], "scale": [1, 2], "texCoord": 1}}}}},
        {"name": "wrap", "pbrMetallicRoughness": {"metallicFactor": 0.5,
            "metallicRoughnessTexture": {"index": 1, "texCoord": 1}}}"#;
    let mut vc = quad([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 0);
    vc.colors = vec![[0.2, 0.4, 0.6, 1.0]; 4];
    let mut xf = quad([3.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 1);
    // TEXCOORD_0 deliberately elsewhere: only set 1 must be read.
    xf.uv0 = vec![[0.9, 0.9]; 4];
    xf.uv1 = vec![[0.125, 0.125]; 4];
    let mut wr = quad([6.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 2);
    wr.uv0 = vec![[0.4, 0.3]; 4];
    wr.uv1 = vec![[3.0, 1.125]; 4];
    let top = r#""extensionsUsed": ["KHR_materials_specular", "KHR_texture_transform"],"#;
    // Texture 0: default sampler (repeat); texture 1: clamp S, mirror T.
    let json = gltf(
        &[vc, xf, wr],
        mats,
        &[img.clone(), img],
        &["{}", r#"{"wrapS": 33071, "wrapT": 33648}"#],
        top,
    );
    let s = load_json("uvsets", &json).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let at = |tri: u32| s.bsdf(&s.mesh.interaction_at(tri, Vec3::new(0.2, 0.3, 0.5)));
    let Bsdf::Diffuse { albedo } = at(0) else {
        panic!("{:?}", at(0))
    };
    assert!((albedo - Vec3::new(0.1, 0.2, 0.3)).abs().max_element() < 1e-6);
    // (0.125, 0.125) → scale (1, 2), offset (0.25, 0) → (0.375, 0.25): texel (1, 0).
    let Bsdf::MetallicRoughness(p) = at(2) else {
        panic!("{:?}", at(2))
    };
    assert!((p.roughness - g(1, 0)).abs() < 1e-6, "{}", p.roughness);
    assert!((p.metallic - 0.5).abs() < 1e-6);
    // (3.0, 1.125): u clamps to the last column, v mirrors to 0.875 → row 1.
    let Bsdf::MetallicRoughness(p) = at(4) else {
        panic!("{:?}", at(4))
    };
    assert!((p.roughness - g(3, 1)).abs() < 1e-6, "{}", p.roughness);
}

/// Extensions that are not modelled: one warning naming each; required, an
/// error naming it.
#[test]
fn unmodelled_extensions_warn_or_fail() {
    let mats = r#"{"name": "m", "pbrMetallicRoughness": {"metallicFactor": 0}}"#;
    let prims = [quad([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 0)];
    let top = r#""extensionsUsed": ["KHR_materials_clearcoat", "KHR_materials_sheen"],"#;
    let s = load_json("extused", &gltf(&prims, mats, &[], &[], top)).unwrap();
    for ext in ["KHR_materials_clearcoat", "KHR_materials_sheen"] {
        let n = s.warnings.iter().filter(|w| w.contains(ext)).count();
        assert_eq!(n, 1, "{ext}: {:?}", s.warnings);
    }
    let top = r#""extensionsUsed": ["KHR_materials_volume"], "extensionsRequired": ["KHR_materials_volume"],"#;
    let e = load_json("extreq", &gltf(&prims, mats, &[], &[], top)).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("KHR_materials_volume"), "{msg}");
    assert!(msg.contains("extreq.gltf"), "{msg}");
}

/// OBJ/MTL: `map_d` is the same cut-out (value < 0.5); `map_Ks`, `map_Ns`
/// and `bump` are warnings.
#[test]
fn obj_map_d_cuts_out() {
    let dir = common::temp_dir("objmapd");
    let grey = png_rgba(
        2,
        2,
        &[
            [0, 0, 0, 255],
            [255, 255, 255, 255],
            [255, 255, 255, 255],
            [0, 0, 0, 255],
        ],
    );
    common::write(&dir, "d.png", &grey);
    common::write(
        &dir,
        "m.mtl",
        b"newmtl leaf\nKd 0.5 0.5 0.5\nmap_d d.png\nmap_Ks d.png\nmap_Ns d.png\nbump d.png\n",
    );
    // A quad in z = 0, x, y in [-1, 1]; OBJ v points up (flipped on load).
    let obj = "mtllib m.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl leaf\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
    let p = common::write(&dir, "q.obj", obj.as_bytes());
    let s = load(&p, &LoadOptions::default()).unwrap();
    for st in ["map_Ks", "map_Ns", "bump"] {
        assert!(
            s.warnings.iter().any(|w| w.contains(st)),
            "{st}: {:?}",
            s.warnings
        );
    }
    let down = |x: f32, y: f32| Ray::new(Vec3::new(x, y, 1.0), Vec3::NEG_Z);
    // Top-left of the image (texel (0, 0), black) is at x < 0, y > 0.
    assert!(s.intersect(&down(-0.5, 0.5)).is_none());
    assert!(s.intersect(&down(0.5, -0.5)).is_none());
    assert!(s.intersect(&down(0.5, 0.5)).is_some());
    assert!(s.occluded(&down(-0.5, -0.5)));
    assert!(!s.occluded(&down(-0.5, 0.5)));
}
