//! Light selection and sampling: the BVH's (and the power tables')
//! selection frequencies against the probabilities they report
//! (chi-square), and for every mode the density of a light sample equals
//! `pdf_triangle_hit` for the same point (the MIS agreement).

use glam::{Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_lights::{LightOptions, LightSampler, LightSampling, LightSelection, ShadingPoint};
use lumis_materials::{Bsdf, Material};
use lumis_sampling::chi2::{chi2_test, sidak_alpha};
use lumis_sampling::rng::Pcg32;

const ALPHA: f64 = 0.01;

/// `n` emissive triangles of mixed size, power and orientation in a box.
fn many_lights(n: usize, seed: u64) -> (TriangleMesh, Vec<Material>) {
    let mut m = TriangleMesh::default();
    let mut rng = Pcg32::new(seed, 9);
    let diffuse = Bsdf::Diffuse {
        albedo: Vec3::splat(0.5),
    };
    let mut materials = Vec::new();
    for k in 0..4 {
        materials.push(Material {
            emission: Vec3::splat([0.5, 3.0, 20.0, 100.0][k]),
            ..Material::new(format!("e{k}"), diffuse)
        });
    }
    for i in 0..n {
        let o = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 8.0 - 4.0;
        let s = 0.05 + 0.4 * rng.next_f32();
        let a = Vec3::new(
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
        );
        let b = Vec3::new(
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
        );
        let base = m.positions.len() as u32;
        m.positions.extend([o, o + a * s, o + b * s]);
        m.normals.extend([Vec3::ZERO; 3]);
        m.uvs.extend([Vec2::ZERO; 3]);
        m.triangles.push([base, base + 1, base + 2]);
        m.material.push((i % 4) as u32);
        m.object.push((i % 3) as u32);
    }
    (m, materials)
}

fn points() -> Vec<ShadingPoint> {
    vec![
        ShadingPoint {
            p: Vec3::new(0.1, -0.2, 0.3),
            p_error: Vec3::ZERO,
            n: Vec3::Y,
            ns: Vec3::Y,
            cos_warp: true,
        },
        ShadingPoint {
            p: Vec3::new(6.0, 1.0, -5.0),
            p_error: Vec3::ZERO,
            n: Vec3::new(-1.0, 0.0, 1.0).normalize(),
            ns: Vec3::new(-1.0, 0.2, 1.0).normalize(),
            cos_warp: true,
        },
        ShadingPoint::at(Vec3::new(-3.0, 3.5, 2.0)),
    ]
}

#[test]
fn selection_frequencies_match_reported_pmf() {
    let (mesh, materials) = many_lights(300, 1);
    let ls = LightSampler::build(&mesh, &materials);
    let n = ls.lights().len();
    assert_eq!(n, 300);
    let sps = points();
    let tests = 2 * sps.len();
    let alpha = sidak_alpha(ALPHA, tests);
    for selection in LightSelection::ALL {
        let opts = LightOptions {
            sampling: LightSampling::Area,
            selection,
        };
        for (k, sp) in sps.iter().enumerate() {
            let mut counts = vec![0.0f64; n + 1];
            let mut rng = Pcg32::new(11 + k as u64, 3);
            let samples = 300_000;
            for _ in 0..samples {
                match ls.select(opts, sp, rng.next_2d()) {
                    Some((l, pmf)) => {
                        let p = ls.pmf(opts, sp, l);
                        assert!((pmf - p).abs() <= 1e-5 * p, "{pmf} vs {p}");
                        counts[l as usize] += 1.0;
                    }
                    None => counts[n] += 1.0,
                }
            }
            let mut expected: Vec<f64> = (0..n)
                .map(|l| ls.pmf(opts, sp, l as u32) as f64 * samples as f64)
                .collect();
            let total: f64 = expected.iter().sum::<f64>() / samples as f64;
            assert!(
                (total - 1.0).abs() < 1e-4 || selection == LightSelection::Bvh,
                "{total}"
            );
            expected.push((1.0 - total).max(0.0) * samples as f64);
            let o = chi2_test(&counts, &expected, 5.0);
            println!("{selection} point {k}: Σpmf = {total:.6} {o:?}");
            assert!(o.passes(alpha), "{selection} point {k}: {o:?}");
        }
    }
}

/// The BVH descent that reuses the point's `y` (what a light sample uses):
/// its choices follow the reported pmf, and the coordinate it hands back is a
/// fresh uniform for each chosen light (chi-square over light × 16 bins),
/// so the point on the light stays uniform on its triangle.
#[test]
fn reusing_selection_matches_pmf_and_returns_a_fresh_uniform() {
    let (mesh, materials) = many_lights(300, 1);
    let ls = LightSampler::build(&mesh, &materials);
    let n = ls.lights().len();
    let opts = LightOptions::default();
    let sps = points();
    let alpha = sidak_alpha(ALPHA, 2 * sps.len());
    const BINS: usize = 16;
    for (k, sp) in sps.iter().enumerate() {
        let samples = 400_000;
        let mut counts = vec![0.0f64; n + 1];
        let mut joint = vec![0.0f64; n * BINS];
        let mut rng = Pcg32::new(101 + k as u64, 5);
        for _ in 0..samples {
            let (u_sel, u_pt) = (rng.next_2d(), rng.next_2d());
            match ls.select_reusing(opts, sp, u_sel, u_pt) {
                Some((l, pmf, u)) => {
                    let p = ls.pmf(opts, sp, l);
                    assert!((pmf - p).abs() <= 1e-5 * p, "{pmf} vs {p}");
                    assert_eq!(u.x, u_pt.x);
                    assert!((0.0..1.0).contains(&u.y), "{u}");
                    counts[l as usize] += 1.0;
                    joint[l as usize * BINS + (u.y * BINS as f32) as usize] += 1.0;
                }
                None => counts[n] += 1.0,
            }
        }
        let mut expected: Vec<f64> = (0..n)
            .map(|l| ls.pmf(opts, sp, l as u32) as f64 * samples as f64)
            .collect();
        let total: f64 = expected.iter().sum::<f64>() / samples as f64;
        expected.push((1.0 - total).max(0.0) * samples as f64);
        let o = chi2_test(&counts, &expected, 5.0);
        println!("reusing, point {k}: {o:?}");
        assert!(o.passes(alpha), "reusing, point {k}: {o:?}");
        // Uniformity of the rescaled coordinate given the light.
        let expected_joint: Vec<f64> = (0..n * BINS)
            .map(|c| counts[c / BINS] / BINS as f64)
            .collect();
        let o = chi2_test(&joint, &expected_joint, 5.0);
        println!("reusing, point {k}, rescaled y given the light: {o:?}");
        assert!(o.passes(alpha), "rescaled y, point {k}: {o:?}");
    }
}

/// A BVH whose reported pmf is distorted (squared and renormalised) is rejected.
#[test]
fn wrong_pmf_is_rejected() {
    let (mesh, materials) = many_lights(300, 1);
    let ls = LightSampler::build(&mesh, &materials);
    let opts = LightOptions::default();
    let sp = points()[0];
    let n = ls.lights().len();
    let mut counts = vec![0.0f64; n];
    let mut rng = Pcg32::new(5, 3);
    let samples = 300_000;
    for _ in 0..samples {
        if let Some((l, _)) = ls.select(opts, &sp, rng.next_2d()) {
            counts[l as usize] += 1.0;
        }
    }
    let w: Vec<f64> = (0..n)
        .map(|l| (ls.pmf(opts, &sp, l as u32) as f64).powf(1.1))
        .collect();
    let sum: f64 = w.iter().sum();
    let expected: Vec<f64> = w.iter().map(|x| x / sum * samples as f64).collect();
    assert!(!chi2_test(&counts, &expected, 5.0).passes(sidak_alpha(ALPHA, 1)));
}

#[test]
fn sample_pdf_equals_hit_pdf_in_every_mode() {
    let (mesh, materials) = many_lights(60, 2);
    let ls = LightSampler::build(&mesh, &materials);
    let mut rng = Pcg32::new(7, 7);
    for sampling in LightSampling::ALL {
        for selection in LightSelection::ALL {
            let opts = LightOptions {
                sampling,
                selection,
            };
            for sp in points() {
                let mut worst = 0.0f32;
                for _ in 0..20_000 {
                    let Some(s) = ls.sample(opts, &mesh, &sp, rng.next_2d(), rng.next_2d()) else {
                        continue;
                    };
                    let hit = ls.pdf_triangle_hit(opts, &mesh, &sp, s.prim, s.p);
                    let rel = (hit - s.pdf).abs() / s.pdf;
                    worst = worst.max(rel);
                }
                println!("{sampling}/{selection}: worst relative pdf mismatch {worst:.2e}");
                assert!(worst < 2e-2, "{sampling}/{selection}: {worst}");
            }
        }
    }
}

#[test]
fn seed_mode_is_the_seed_area_density() {
    let (mesh, materials) = many_lights(40, 3);
    let ls = LightSampler::build(&mesh, &materials);
    let sp = points()[0];
    let mut rng = Pcg32::new(1, 1);
    for _ in 0..1000 {
        let (u, v) = (rng.next_2d(), rng.next_2d());
        let s = ls.sample(LightOptions::SEED, &mesh, &sp, u, v).unwrap();
        let a = ls.sample_area(&mesh, u, v).unwrap();
        assert_eq!(s.p, a.p);
        assert_eq!(s.prim, a.prim);
        let d2 = (a.p - sp.p).length_squared();
        let expect = a.pdf_area * d2 / (a.p - sp.p).normalize().dot(a.n).abs();
        assert!((s.pdf - expect).abs() <= 1e-5 * expect);
    }
}

/// Build time of the BVH over 1 M emissive triangles (run with
/// `--ignored --nocapture --release`-like profile; measurement, not a test).
#[test]
#[ignore]
fn build_one_million() {
    let (mesh, materials) = many_lights(1_000_000, 4);
    let t = std::time::Instant::now();
    let ls = LightSampler::build(&mesh, &materials);
    println!(
        "LightSampler::build (power tables + BVH) over 1M triangles: {:.3} s, {} nodes, depth {}",
        t.elapsed().as_secs_f64(),
        ls.bvh().num_nodes(),
        ls.bvh().depth()
    );
}
