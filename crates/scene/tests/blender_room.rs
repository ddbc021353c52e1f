//! The shared Blender 5.0 export `blender/blender-room.glb`: each material's
//! parameters and textures as Blender exported them (its JSON chunk: floor,
//! wall, gold, checker, glass, bumpy, panel; two 256×256 RGB PNGs, the
//! checker as base colour and the bumps as a normal map without TANGENT).
//! Skipped (with a note) where the shared scenes are absent.

mod common;

use glam::Vec3;
use lumis_materials::{Bsdf, MetallicRoughness};
use lumis_scene::texture::srgb_to_linear;
use lumis_scene::{LoadOptions, Scene, load};

fn room() -> Option<Scene> {
    let Some(p) = common::shared_scene("blender/blender-room.glb") else {
        println!("note: blender-room.glb absent, skipped");
        return None;
    };
    Some(load(&p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}")))
}

fn index(s: &Scene, name: &str) -> usize {
    s.materials
        .iter()
        .position(|m| m.name == name)
        .unwrap_or_else(|| panic!("no material {name}"))
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-6
}

/// A Blender non-metal: "Specular IOR Level" 0.5 is exported as no
/// KHR_materials_specular (factor 1), IOR 1.5: the layered BSDF.
fn dielectric(base: Vec3, roughness: f32) -> MetallicRoughness {
    MetallicRoughness {
        base,
        metallic: 0.0,
        roughness,
        ..MetallicRoughness::default()
    }
}

#[test]
fn materials_as_exported() {
    let Some(s) = room() else { return };
    assert!(
        !s.warnings.iter().any(|w| w.contains("not modelled")),
        "{:?}",
        s.warnings
    );
    let bsdf = |n: &str| s.materials[index(&s, n)].bsdf;
    let mr = |n: &str| match bsdf(n) {
        Bsdf::MetallicRoughness(p) => p,
        b => panic!("{n}: {b:?}"),
    };
    let eq = |n: &str, want: MetallicRoughness| {
        let p = mr(n);
        assert!(close(p.base, want.base), "{n}: {p:?}");
        assert!((p.roughness - want.roughness).abs() < 1e-6, "{n}: {p:?}");
        assert_eq!(
            (
                p.metallic,
                p.eta,
                p.specular,
                p.specular_color,
                p.transmission
            ),
            (
                want.metallic,
                want.eta,
                want.specular,
                want.specular_color,
                want.transmission
            ),
            "{n}"
        );
    };
    eq("floor", dielectric(Vec3::splat(0.55), 0.7));
    eq("wall", dielectric(Vec3::new(0.7, 0.65, 0.6), 0.9));
    eq("checker", dielectric(Vec3::ONE, 0.5));
    eq("bumpy", dielectric(Vec3::new(0.3, 0.5, 0.7), 0.4));
    eq("panel", dielectric(Vec3::ZERO, 0.5));
    // gold: metallicFactor absent (1): the metal lobe alone, α = 0.3².
    let Bsdf::Conductor { f0, alpha } = bsdf("gold") else {
        panic!("{:?}", bsdf("gold"))
    };
    assert!(close(f0, Vec3::new(1.0, 0.78, 0.34)), "{f0}");
    assert!((alpha - 0.09).abs() < 1e-6);
    // glass: transmission 1, roughness 0, IOR 1.45: the smooth dielectric.
    let Bsdf::Dielectric { eta } = bsdf("glass") else {
        panic!("{:?}", bsdf("glass"))
    };
    assert!((eta - 1.45).abs() < 1e-6);
    // panel: emissiveFactor (1, 0.9, 0.8) × strength 6.
    let panel = &s.materials[index(&s, "panel")];
    assert!(
        close(panel.emission, Vec3::new(6.0, 5.4, 4.8)),
        "{:?}",
        panel.emission
    );
    for n in ["floor", "wall", "gold", "checker", "glass", "bumpy"] {
        assert_eq!(s.materials[index(&s, n)].emission, Vec3::ZERO, "{n}");
    }
    assert_eq!(s.punctual.len(), 3);
}

#[test]
fn textures_as_exported() {
    let Some(s) = room() else { return };
    let maps = |n: &str| s.maps.get(index(&s, n)).copied().unwrap_or_default();
    // checker: the base colour texture (sRGB), TEXCOORD_0, no transform.
    let c = maps("checker");
    let r = c.base_color.expect("checker has a base colour texture");
    assert_eq!(
        (r.set, r.transform),
        (0, lumis_scene::UvTransform::IDENTITY)
    );
    let t = &s.textures[r.texture as usize];
    assert!(t.name.contains("checker"), "{}", t.name);
    assert_eq!((t.width, t.height), (256, 256));
    // The two colours of make_blender_scenes.py, stored as 8-bit sRGB.
    let a = Vec3::new(0.9, 0.85, 0.75).map(srgb_to_linear);
    let b = Vec3::new(0.15, 0.2, 0.35).map(srgb_to_linear);
    let tol = 2.0 / 255.0;
    for p in &t.pixels {
        assert!(
            (*p - a).abs().max_element() < tol || (*p - b).abs().max_element() < tol,
            "{p}"
        );
    }
    assert!((t.pixels[0] - a).abs().max_element() < tol);
    assert!((t.pixels[32] - b).abs().max_element() < tol);
    assert!(c.normal.is_none() && c.metallic_roughness.is_none());
    // bumpy: the normal map (linear), scale 1.
    let m = maps("bumpy");
    let r = m.normal.expect("bumpy has a normal texture");
    assert_eq!(m.normal_scale, 1.0);
    let t = &s.textures[r.texture as usize];
    assert!(t.name.contains("bumps"), "{}", t.name);
    // Linear decoding: unit normals (z up) encoded as n/2 + 1/2.
    let mean_len: f32 = t
        .pixels
        .iter()
        .map(|p| (*p * 2.0 - Vec3::ONE).length())
        .sum::<f32>()
        / t.pixels.len() as f32;
    assert!((mean_len - 1.0).abs() < 0.01, "{mean_len}");
    assert!(m.base_color.is_none());
    // No alpha anywhere (all OPAQUE), so no hit filter.
    for n in [
        "floor", "wall", "gold", "checker", "glass", "bumpy", "panel",
    ] {
        assert_eq!(maps(n).alpha_mode, lumis_scene::AlphaMode::Opaque, "{n}");
    }
    // MikkTSpace tangents (no TANGENT in the file) on every vertex of the
    // cylinder, unit and orthogonal to the vertex normal.
    let bumpy = index(&s, "bumpy") as u32;
    let tan = &s.mesh.attributes.tangents;
    assert_eq!(tan.len(), s.mesh.positions.len());
    let mut n_checked = 0;
    for (t, tri) in s.mesh.triangles.iter().enumerate() {
        if s.mesh.material[t] != bumpy {
            continue;
        }
        for &v in tri {
            let tv = tan[v as usize];
            let n = s.mesh.normals[v as usize];
            assert!((tv.truncate().length() - 1.0).abs() < 1e-4, "{tv}");
            assert!(tv.w.abs() == 1.0);
            assert!(tv.truncate().dot(n).abs() < 1e-3, "{tv} vs {n}");
            n_checked += 1;
        }
    }
    assert!(n_checked > 0);
}
