//! A base-colour texture is applied, where the uv coordinates put it: a white
//! diffuse plane textured with two colours (left half A, right half B along
//! u) under a constant environment L, seen from straight above. With
//! nothing above the plane, its radiance is ρ·L exactly (the environment
//! fills the hemisphere), so the two halves of the image are A·L and B·L —
//! in the ratio of the two colours. BSDF sampling makes this exact per
//! pixel (cosine sampling of a Lambertian: every sample is ρ·L); NEE and
//! MIS are checked by the region means (6 standard errors).

mod common;

use common::*;
use glam::Vec3;
use lumis_geometry::TriangleMesh;
use lumis_integrators::{Image, IntegratorKind};
use lumis_materials::{Bsdf, Material, Rgb};
use lumis_scene::{Camera, Environment, Scene, Texture};

const A: Rgb = Rgb::new(0.8, 0.4, 0.1);
const B: Rgb = Rgb::new(0.1, 0.5, 0.9);
const L: f32 = 1.7;
const SIZE: u32 = 32;

/// The plane z × x ∈ [−½, ½]² (normal +y, u along +z), a 16 × 1 texture
/// (8 texels A, 8 texels B), the camera 1 above with "up" = +x, so that the
/// image's x axis is +z = +u, covering z ∈ [−0.45, 0.45].
fn scene() -> Scene {
    let mut mesh = TriangleMesh::new();
    quad(
        &mut mesh,
        Vec3::ZERO,
        Vec3::Z * 0.5,
        Vec3::X * 0.5,
        0,
        "plane",
    );
    let texels = (0..16).map(|i| if i < 8 { A } else { B }).collect();
    let tex = Texture::new("halves", 16, 1, texels).unwrap();
    let mut m = Material::new("plane", Bsdf::diffuse(Rgb::ONE).unwrap());
    m.base_color_texture = Some(0);
    let mut camera = Camera::look_at(Vec3::Y, Vec3::ZERO, Vec3::X, 1.0);
    camera.yfov = 2.0 * 0.45f32.atan();
    let mut scene = Scene::new(mesh, vec![m], vec![tex], camera).unwrap();
    scene.set_environment(Some(Environment::constant(Rgb::splat(L))));
    scene
}

/// Per-channel mean and standard error over the columns `cols`.
fn region(img: &Image, cols: std::ops::Range<u32>) -> ([f64; 3], [f64; 3]) {
    let mut v: [Vec<f64>; 3] = Default::default();
    for y in 0..img.height {
        for x in cols.clone() {
            let p = img.get(x, y);
            for c in 0..3 {
                v[c].push(p[c] as f64);
            }
        }
    }
    let mut m = [0.0; 3];
    let mut se = [0.0; 3];
    for c in 0..3 {
        let n = v[c].len() as f64;
        m[c] = v[c].iter().sum::<f64>() / n;
        se[c] = (v[c].iter().map(|x| (x - m[c]).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    }
    (m, se)
}

#[test]
fn the_two_halves_have_the_two_colours() {
    let scene = scene();
    // Columns 0..13 see u < 0.47, 19..32 see u > 0.53: single texels only
    // (bilinear lookup blends A and B within half a texel of u = 0.5).
    let (left, right) = (0..13, 19..SIZE);
    for kind in IntegratorKind::ALL {
        let img = render_spp(&scene, settings(kind, SIZE, 2, 5), 16);
        assert_finite(&img, &format!("{kind}"));
        let (ml, sl) = region(&img, left.clone());
        let (mr, sr) = region(&img, right.clone());
        for c in 0..3 {
            let (a, b) = ((A[c] * L) as f64, (B[c] * L) as f64);
            println!(
                "{kind} channel {c}: left {:.5} ± {:.5} (A·L {a:.5}), right {:.5} ± {:.5} (B·L {b:.5})",
                ml[c], sl[c], mr[c], sr[c]
            );
            if kind == IntegratorKind::Bsdf {
                assert!(
                    (ml[c] - a).abs() < 1e-4 * a && (mr[c] - b).abs() < 1e-4 * b,
                    "{kind} channel {c}: halves {} / {}, expected {a} / {b}",
                    ml[c],
                    mr[c]
                );
                assert!(sl[c] < 1e-4 * a && sr[c] < 1e-4 * b, "{kind}: not uniform");
            } else {
                assert!(
                    (ml[c] - a).abs() < 6.0 * sl[c] + 1e-6
                        && (mr[c] - b).abs() < 6.0 * sr[c] + 1e-6,
                    "{kind} channel {c}: halves {} ± {} / {} ± {}, expected {a} / {b}",
                    ml[c],
                    sl[c],
                    mr[c],
                    sr[c]
                );
            }
        }
        // The ratio of the halves is the ratio of the colours.
        let ratio = |m: [f64; 3]| m[0] / m[2];
        let want = (A[0] / A[2]) as f64 / (B[0] / B[2]) as f64;
        let got = ratio(ml) / ratio(mr);
        assert!(
            (got / want - 1.0).abs() < 0.05,
            "{kind}: red/blue ratio of the halves {got}, colours {want}"
        );
    }
}
