//! Environment maps (mapping, rotation, file loading, importance sampling
//! against its pdf) and `KHR_lights_punctual` loading (the shared Blender
//! scene).

use std::path::Path;

use glam::{Vec2, Vec3};
use lumis_sampling::chi2::{chi2_test, sidak_alpha};
use lumis_sampling::rng::Pcg32;
use lumis_scene::{EnvOptions, EnvSource, Environment, LoadOptions, PunctualLight};

const FAMILY_ALPHA: f64 = 0.01;
/// chi-square tests expected to pass in this file.
const PASSING_TESTS: usize = 2;

/// A 64×32 map: a dim sky gradient (brighter at the zenith), black below
/// the horizon, and a 1-pixel sun 10⁴ times brighter.
fn sun_map() -> (usize, usize, Vec<Vec3>) {
    let (w, h) = (64, 32);
    let mut px = vec![Vec3::ZERO; w * h];
    for j in 0..h / 2 {
        for i in 0..w {
            px[j * w + i] = Vec3::new(0.2, 0.3, 0.5) * (1.0 - j as f32 / h as f32);
        }
    }
    px[9 * w + 40] = Vec3::splat(3000.0);
    (w, h, px)
}

fn direction_of(s: f32, t: f32) -> Vec3 {
    Environment::st_to_direction(Vec2::new(s, t)).0
}

#[test]
fn mapping_is_blenders() {
    let (w, h) = (8, 4);
    // Mark the centre pixel column right of the middle on the row below the middle … use one
    // colour per pixel: red = column, green = row.
    let px: Vec<Vec3> = (0..w * h)
        .map(|k| Vec3::new((k % w) as f32, (k / w) as f32, 1.0))
        .collect();
    let (env, _) = Environment::from_map(w, h, px).unwrap();
    // Looking along +X: the image centre (u = 0.5, v = 0.5): column 4 (just right of the middle), row 2 (just below).
    let c = env.eval(Vec3::new(1.0, -1e-4, 1e-4).normalize());
    assert_eq!((c.x, c.y), (4.0, 2.0));
    // Zenith: top row; nadir: bottom row.
    assert_eq!(env.eval(Vec3::Y).y, 0.0);
    assert_eq!(env.eval(-Vec3::Y).y, 3.0);
    // u = 0.5 + atan2(z, x)/2π: +Z is at u = 0.75 (column 6), −Z at u = 0.25 (column 2), −X at the edges.
    assert_eq!(env.eval(Vec3::new(-1e-3, 0.1, 1.0).normalize()).x, 6.0);
    assert_eq!(env.eval(Vec3::new(1e-4, 0.1, -1.0).normalize()).x, 2.0);
    let back = env.eval(Vec3::new(-1.0, 0.1, 1e-3).normalize()).x;
    assert!(back == 7.0 || back == 0.0);
    // Round trip of the (s, t) parametrisation.
    for &(s, t) in &[(0.1f32, 0.2f32), (0.7, 0.9), (0.5, 0.5)] {
        let st = Environment::direction_to_st(direction_of(s, t));
        assert!((st - Vec2::new(s, t)).abs().max_element() < 1e-5, "{st}");
    }
}

#[test]
fn rotation_is_counter_clockwise_from_above() {
    let (w, h) = (8, 4);
    let px: Vec<Vec3> = (0..w * h).map(|k| Vec3::splat((k % w) as f32)).collect();
    let (env, _) = Environment::from_map(w, h, px).unwrap();
    let looking_x = env.eval(Vec3::new(1.0, 0.1, 1e-4).normalize());
    // Turned 90° counter-clockwise seen from above (right-handed about +Y: +Z turns
    // towards +X, +X towards −Z), what was seen looking +X is seen looking −Z.
    let env90 = env.clone().with_rotation_degrees(90.0);
    assert_eq!(
        env90.eval(Vec3::new(1e-4, 0.1, -1.0).normalize()),
        looking_x
    );
    // Sampling and pdf follow the rotation.
    let (w2, h2, px2) = sun_map();
    let (sun, _) = Environment::from_map(w2, h2, px2).unwrap();
    let sun = sun.with_rotation_degrees(37.0).with_strength(2.0);
    let mut rng = Pcg32::new(3, 3);
    for _ in 0..1000 {
        let s = sun.sample(rng.next_2d()).unwrap();
        assert!(
            (s.pdf - sun.pdf(s.wi)).abs() <= 1e-3 * s.pdf,
            "{} vs {}",
            s.pdf,
            sun.pdf(s.wi)
        );
        assert_eq!(s.radiance, sun.eval(s.wi));
    }
}

/// Histogram of environment samples over the map's own pixels (in (s, t) of
/// the unrotated map) against the solid-angle pdf integrated over each pixel
/// (4×4 midpoint rule of pdf · 2π² sin θ): tests the sampler, the pdf and the
/// Jacobian together, on a map with a sharp sun.
fn env_chi2(env: &Environment, rotate: f32, samples: usize, seed: u64) -> f64 {
    let (w, h) = env.map_size().unwrap();
    let env_r = env.clone().with_rotation_degrees(rotate);
    let unrotate = |d: Vec3| {
        // World → map: rotate by −angle about +Y.
        let (s, c) = (-rotate.to_radians()).sin_cos();
        Vec3::new(d.x * c + d.z * s, d.y, -d.x * s + d.z * c)
    };
    let mut obs = vec![0.0f64; w * h];
    let mut rng = Pcg32::new(seed, 11);
    for _ in 0..samples {
        if let Some(s) = env_r.sample(rng.next_2d()) {
            let st = Environment::direction_to_st(unrotate(s.wi));
            let i = ((st.x * w as f32) as usize).min(w - 1);
            let j = ((st.y * h as f32) as usize).min(h - 1);
            obs[j * w + i] += 1.0;
        }
    }
    let k = 4;
    let pi = std::f64::consts::PI;
    let exp: Vec<f64> = (0..w * h)
        .map(|p| {
            let (i, j) = (p % w, p / w);
            let mut m = 0.0;
            for a in 0..k {
                for b in 0..k {
                    let s = (i as f64 + (a as f64 + 0.5) / k as f64) / w as f64;
                    let t = (j as f64 + (b as f64 + 0.5) / k as f64) / h as f64;
                    let (dir, sin_t) = Environment::st_to_direction(Vec2::new(s as f32, t as f32));
                    let (sr, cr) = rotate.to_radians().sin_cos();
                    let world = Vec3::new(dir.x * cr + dir.z * sr, dir.y, -dir.x * sr + dir.z * cr);
                    m += env_r.pdf(world) as f64 * 2.0 * pi * pi * sin_t as f64;
                }
            }
            m / (k * k * w * h) as f64 * samples as f64
        })
        .collect();
    chi2_test(&obs, &exp, 5.0).p_value
}

#[test]
fn chi2_environment_sampler_sharp_sun() {
    let alpha = sidak_alpha(FAMILY_ALPHA, PASSING_TESTS);
    let (w, h, px) = sun_map();
    let (env, bad) = Environment::from_map(w, h, px).unwrap();
    assert_eq!(bad, 0);
    for (rot, seed) in [(0.0f32, 1u64), (123.0, 2)] {
        let p = env_chi2(&env, rot, 300_000, seed);
        assert!(p > alpha, "rotation {rot}: p = {p}");
    }
    // The density follows luminance: the sun pixel has (almost) all the mass.
    let sun_dir = direction_of(40.5 / 64.0, 9.5 / 32.0);
    let sky_dir = direction_of(10.5 / 64.0, 9.5 / 32.0);
    let ratio = env.pdf(sun_dir) / env.pdf(sky_dir);
    let lum = |c: Vec3| 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
    let expect = 3000.0 / lum(Vec3::new(0.2, 0.3, 0.5) * (1.0 - 9.0 / 32.0));
    assert!((ratio / expect - 1.0).abs() < 1e-3, "{ratio} vs {expect}");
    assert_eq!(env.pdf(-Vec3::Y), 0.0, "black below the horizon");
}

#[test]
fn constant_environment() {
    let env = Environment::constant(Vec3::new(0.5, 1.0, 2.0)).with_strength(2.0);
    assert_eq!(env.eval(Vec3::X), Vec3::new(1.0, 2.0, 4.0));
    let s = env.sample(Vec2::new(0.3, 0.8)).unwrap();
    assert!((s.pdf - 1.0 / (4.0 * std::f32::consts::PI)).abs() < 1e-7);
    assert_eq!(env.pdf(Vec3::Y), s.pdf);
    // Power: π r² · 4π · lum(L).
    let lum = 0.2126 * 1.0 + 0.7152 * 2.0 + 0.0722 * 4.0;
    let expect = std::f64::consts::PI * 4.0 * 4.0 * std::f64::consts::PI * lum;
    assert!((env.power(2.0) / expect - 1.0).abs() < 1e-5);
    // A black environment is never sampled.
    assert!(
        Environment::constant(Vec3::ZERO)
            .sample(Vec2::splat(0.5))
            .is_none()
    );
    assert_eq!(
        Environment::constant(Vec3::new(f32::NAN, -1.0, 1.0)).eval(Vec3::X),
        Vec3::new(0.0, 0.0, 1.0)
    );
}

#[test]
fn env_option_parsing() {
    assert_eq!(
        EnvOptions::parse_source("0.04,0.05, 0.07").unwrap(),
        EnvSource::Constant(Vec3::new(0.04, 0.05, 0.07))
    );
    assert!(EnvOptions::parse_source("1,-2,3").is_err());
    assert!(EnvOptions::parse_source("1,nan,3").is_err());
    assert_eq!(
        EnvOptions::parse_source("sky.exr").unwrap(),
        EnvSource::File("sky.exr".into())
    );
}

#[test]
fn maps_load_from_exr_and_hdr_files() {
    let dir = std::env::temp_dir().join(format!("lumis-env-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (16usize, 8usize);
    // Top-left pixel bright red, everything else dim grey.
    let value = |x: usize, y: usize| {
        if x == 0 && y == 0 {
            Vec3::new(8.0, 0.0, 0.0)
        } else {
            Vec3::splat(0.25)
        }
    };
    // EXR.
    let exr_path = dir.join("map.exr");
    exr::prelude::write_rgb_file(&exr_path, w, h, |x, y| {
        let v = value(x, y);
        (v.x, v.y, v.z)
    })
    .unwrap();
    // HDR.
    let hdr_path = dir.join("map.hdr");
    {
        let data: Vec<image::Rgb<f32>> = (0..w * h)
            .map(|k| {
                let v = value(k % w, k / w);
                image::Rgb([v.x, v.y, v.z])
            })
            .collect();
        let f = std::fs::File::create(&hdr_path).unwrap();
        image::codecs::hdr::HdrEncoder::new(f)
            .encode(&data, w, h)
            .unwrap();
    }
    for path in [&exr_path, &hdr_path] {
        let opts = EnvOptions {
            source: EnvSource::File(path.clone()),
            strength: 1.0,
            rotate_degrees: 0.0,
        };
        let mut warnings = Vec::new();
        let env = opts.build(&mut warnings).unwrap();
        assert_eq!(env.map_size(), Some((w, h)));
        // Top-left pixel: near the zenith, towards −X slightly to −Z (u ≈ 0).
        let d = direction_of(0.5 / w as f32, 0.5 / h as f32);
        assert!(
            (env.eval(d) - Vec3::new(8.0, 0.0, 0.0)).abs().max_element() < 0.1,
            "{}",
            path.display()
        );
        assert!((env.eval(Vec3::X) - Vec3::splat(0.25)).abs().max_element() < 0.01);
    }
    // Bad files: errors naming the file, no panic.
    let bad = dir.join("bad.exr");
    std::fs::write(&bad, b"not an exr").unwrap();
    let mut warnings = Vec::new();
    let e = lumis_scene::envmap::load_map(&bad, &mut warnings).unwrap_err();
    assert!(e.to_string().contains("bad.exr"), "{e}");
    let e = lumis_scene::envmap::load_map(&dir.join("missing.hdr"), &mut warnings).unwrap_err();
    assert!(e.to_string().contains("missing.hdr"), "{e}");
    let txt = dir.join("sky.png");
    std::fs::write(&txt, b"x").unwrap();
    assert!(lumis_scene::envmap::load_map(&txt, &mut warnings).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn blender_room_punctual_lights_and_camera() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes/blender/blender-room.glb");
    if !path.exists() {
        println!("note: {} is absent, skipped", path.display());
        return;
    }
    let scene = lumis_scene::load(&path, &LoadOptions::default()).unwrap();
    assert_eq!(scene.punctual.len(), 3, "{:?}", scene.punctual);
    let near = |a: Vec3, b: Vec3, tol: f32| (a - b).abs().max_element() < tol;
    let mut kinds: Vec<&str> = scene.punctual.iter().map(|l| l.kind_name()).collect();
    kinds.sort();
    assert_eq!(kinds, ["directional", "point", "spot"]);
    let four_pi = 4.0 * std::f32::consts::PI;
    for l in &scene.punctual {
        match l {
            PunctualLight::Point(p) => {
                // Blender: 120 W point lamp at (1.5, -1.5, 2.5) (Z up) → I = 120/4π W/sr.
                assert!(
                    near(p.position, Vec3::new(1.5, 2.5, 1.5), 1e-4),
                    "{:?}",
                    p.position
                );
                assert!(
                    near(p.intensity, Vec3::splat(120.0 / four_pi), 1e-3),
                    "{:?}",
                    p.intensity
                );
            }
            PunctualLight::Spot(s) => {
                assert!(near(s.position, Vec3::new(-0.5, 3.2, 2.5), 1e-4));
                assert!(near(s.intensity, Vec3::splat(400.0 / four_pi), 1e-3));
                // 50° spot, blend 0.3: outer 25°, inner 17.5°.
                assert!((s.cos_outer - 25f32.to_radians().cos()).abs() < 1e-5);
                assert!((s.cos_inner - 17.5f32.to_radians().cos()).abs() < 1e-5);
                assert!(
                    s.direction.y < -0.5,
                    "the spot points down: {:?}",
                    s.direction
                );
            }
            PunctualLight::Directional(d) => {
                assert!(near(d.irradiance, Vec3::splat(1.5), 1e-4));
                assert!(d.direction.y < -0.5 && (d.direction.length() - 1.0).abs() < 1e-5);
            }
        }
    }
    // The camera as Blender placed it (blender-room.json: yfov 37.849°).
    let c = &scene.camera;
    assert!(
        near(c.position, Vec3::new(0.5, 2.2, 5.2), 1e-4),
        "{:?}",
        c.position
    );
    assert!((c.yfov.to_degrees() - 37.849_29).abs() < 1e-3);
    assert!(c.forward.z < -0.9 && c.forward.y < 0.0, "{:?}", c.forward);
    // Every light is in the selector; no range warning (the file has none).
    assert_eq!(scene.light_selector.entries().count(), 4);
    assert!(!scene.warnings.iter().any(|w| w.contains("range")));
}
