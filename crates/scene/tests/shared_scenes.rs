//! Loads every third-party scene in /work/shared/scenes/ and checks what the
//! files say: triangle counts, the light group, and the material models.

mod common;

use glam::Vec3;
use lumis_materials::Bsdf;
use lumis_scene::{LoadOptions, Scene, load};

fn load_shared(rel: &str) -> Option<Scene> {
    let p = common::shared_scene(rel)?;
    let t = std::time::Instant::now();
    let s = load(&p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "{rel}: {} triangles in {:?}; warnings: {:?}",
        s.mesh.len(),
        t.elapsed(),
        s.warnings
    );
    Some(s)
}

fn material<'a>(s: &'a Scene, name: &str) -> &'a lumis_materials::Material {
    s.materials
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no material {name}"))
}

/// The single emissive object is the `light` group with Ke 10.
fn check_light(s: &Scene) {
    assert_eq!(s.lights.num_objects(), 1);
    let (obj, power, ntri) = s.lights.objects().next().unwrap();
    assert_eq!(s.mesh.object_names[obj as usize], "light");
    assert!(ntri >= 2);
    // Φ = π·A·2·lum(Le) with Le = 10 (lum = 10).
    let area: f64 = (0..s.mesh.len() as u32)
        .filter(|&p| s.mesh.object[p as usize] == obj)
        .map(|p| s.mesh.area(p) as f64)
        .sum();
    let expect = std::f64::consts::PI * area * 2.0 * 10.0;
    assert!(
        (power - expect).abs() < 1e-4 * expect,
        "{power} vs {expect}"
    );
    assert_eq!(material(s, "light").emission, Vec3::splat(10.0));
    assert!(!s.lights.is_empty());
}

#[test]
fn cornell_sphere() {
    let Some(s) = load_shared("CornellBox-Sphere/CornellBox-Sphere.obj") else {
        return;
    };
    assert_eq!(s.mesh.len(), 2188);
    check_light(&s);
    // illum 5 → perfect mirror with reflectance Ks.
    assert_eq!(
        material(&s, "leftSphere").bsdf,
        Bsdf::Conductor {
            f0: Vec3::splat(0.95),
            alpha: 0.0
        }
    );
    assert!(material(&s, "leftSphere").bsdf.is_delta());
    // illum 7, Ni 2.5 → dielectric 2.5.
    assert_eq!(
        material(&s, "rightSphere").bsdf,
        Bsdf::Dielectric { eta: 2.5 }
    );
    // illum 2 with Ks = 0 → Lambertian Kd.
    assert_eq!(
        material(&s, "leftWall").bsdf,
        Bsdf::Diffuse {
            albedo: Vec3::new(0.63, 0.065, 0.05)
        }
    );
    assert_eq!(
        material(&s, "light").bsdf,
        Bsdf::Diffuse {
            albedo: Vec3::splat(0.78)
        }
    );
    // Tf is an MTL statement lumis ignores: warned once, by name.
    assert_eq!(s.warnings.iter().filter(|w| w.contains("'Tf'")).count(), 1);
    assert_eq!(s.mesh.object_names.len(), 8);
    // No camera: auto-framed from +Z.
    assert!((s.camera.forward - Vec3::NEG_Z).length() < 1e-6);
}

#[test]
fn cornell_glossy() {
    let Some(s) = load_shared("CornellBox-Glossy/CornellBox-Glossy.obj") else {
        return;
    };
    assert_eq!(s.mesh.len(), 1112);
    check_light(&s);
    // illum 2, Ks 0.7, Ns 32, no Ni → plastic, α = sqrt(2/34), IOR 1.5.
    let Bsdf::Plastic { albedo, eta, alpha } = material(&s, "sphere").bsdf else {
        panic!("sphere is not plastic: {:?}", material(&s, "sphere").bsdf);
    };
    assert_eq!(albedo, Vec3::new(0.486, 0.631, 0.663));
    assert_eq!(eta, 1.5);
    assert!((alpha - (2.0f32 / 34.0).sqrt()).abs() < 1e-6);
    // Floor: Ks 0.3, Ns 80, Ni 1.5.
    let Bsdf::Plastic { eta, alpha, .. } = material(&s, "floor").bsdf else {
        panic!("floor is not plastic");
    };
    assert_eq!(eta, 1.5);
    assert!((alpha - (2.0f32 / 82.0).sqrt()).abs() < 1e-6);
    assert!(matches!(
        material(&s, "shortBox").bsdf,
        Bsdf::Diffuse { .. }
    ));
}

#[test]
fn cornell_water() {
    let Some(s) = load_shared("CornellBox-Water/CornellBox-Water.obj") else {
        return;
    };
    assert_eq!(s.mesh.len(), 7088);
    check_light(&s);
    let water = material(&s, "water");
    assert!(
        matches!(water.bsdf, Bsdf::Dielectric { eta } if (eta - 1.33).abs() < 1e-6),
        "{:?}",
        water.bsdf
    );
    assert_eq!(
        material(&s, "rightSphere").bsdf,
        Bsdf::Dielectric { eta: 2.5 }
    );
}

#[test]
fn bunny() {
    let Some(s) = load_shared("bunny/bunny.obj") else {
        return;
    };
    assert_eq!(s.mesh.len(), 27864);
    // No materials: one default Lambertian, no emitter.
    assert!(s.lights.is_empty());
    assert_eq!(s.lights.num_emissive_triangles(), 0);
    assert!(
        s.materials
            .iter()
            .all(|m| matches!(m.bsdf, Bsdf::Diffuse { .. }))
    );
    let (min, max) = s.bounds();
    let c = 0.5 * (min + max);
    let r = 0.5 * (max - min).length();
    let d = (s.camera.position - c).length();
    assert!((r / d).asin() <= 0.5 * s.camera.yfov + 1e-4);
}

/// The project's generated scenes (`cargo xtask scenes`) load, each with a
/// camera of aspect 1 and at least one emitter.
#[test]
fn generated_scenes_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for name in [
        "cornell-small-light",
        "cornell-glass",
        "large-light",
        "huge-lamp",
        "veach-mis",
        "many-lights",
        "default",
    ] {
        let p = dir.join(format!("{name}.gltf"));
        if !p.exists() {
            println!("note: {} not generated; skipping", p.display());
            continue;
        }
        let s = load(&p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.warnings.is_empty(), "{name}: {:?}", s.warnings);
        assert_eq!(s.camera.aspect, Some(1.0), "{name}");
        assert!(!s.lights.is_empty(), "{name}");
    }
}
