//! Light selection and sampling: the BVH's (and the power tables')
//! selection frequencies against the probabilities they report
//! (chi-square), and for every mode the density of a light sample equals
//! `pdf_triangle_hit` for the same point (the MIS agreement).

use glam::{Vec2, Vec3};
use lumis_geometry::TriangleMesh;
use lumis_lights::{
    LightMemo, LightOptions, LightSampler, LightSampling, LightSelection, ShadingPoint,
};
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
                        let p = ls.pmf(opts, sp, l, &mut LightMemo::new());
                        assert!((pmf - p).abs() <= 1e-5 * p, "{pmf} vs {p}");
                        counts[l as usize] += 1.0;
                    }
                    None => counts[n] += 1.0,
                }
            }
            let mut expected: Vec<f64> = (0..n)
                .map(|l| ls.pmf(opts, sp, l as u32, &mut LightMemo::new()) as f64 * samples as f64)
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
            match ls.select_reusing(opts, sp, u_sel, u_pt, &mut LightMemo::new()) {
                Some((l, pmf, u)) => {
                    let p = ls.pmf(opts, sp, l, &mut LightMemo::new());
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
            .map(|l| ls.pmf(opts, sp, l as u32, &mut LightMemo::new()) as f64 * samples as f64)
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
        .map(|l| (ls.pmf(opts, &sp, l as u32, &mut LightMemo::new()) as f64).powf(1.1))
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
                    let Some(s) = ls.sample(
                        opts,
                        &mesh,
                        &sp,
                        rng.next_2d(),
                        rng.next_2d(),
                        &mut LightMemo::new(),
                    ) else {
                        continue;
                    };
                    let hit =
                        ls.pdf_triangle_hit(opts, &mesh, &sp, s.prim, s.p, &mut LightMemo::new());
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
        let s = ls
            .sample(LightOptions::SEED, &mesh, &sp, u, v, &mut LightMemo::new())
            .unwrap();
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
    let total = t.elapsed().as_secs_f64();
    let items = bvh_items(&mesh, &materials);
    let t = std::time::Instant::now();
    let cpu = process_cpu_s();
    let bvh = lumis_lights::bvh::LightBvh::build(&items, mesh.len());
    let cpu = process_cpu_s().zip(cpu).map(|(b, a)| b - a);
    println!(
        "LightSampler::build (power tables + BVH) over 1M triangles: {total:.3} s; LightBvh::build alone {:.3} s wall, {cpu:?} s CPU (all threads), {} nodes, depth {}, pmf digest {:016x}",
        t.elapsed().as_secs_f64(),
        ls.bvh().num_nodes(),
        ls.bvh().depth(),
        pmf_digest(&bvh, mesh.len())
    );
}

/// User + system CPU time of this process (Linux `/proc/self/stat`, in
/// clock ticks of 10 ms), `None` elsewhere.
fn process_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// The BVH items `LightSampler::build` makes (one per emissive triangle).
fn bvh_items(
    mesh: &TriangleMesh,
    materials: &[Material],
) -> Vec<(u32, lumis_lights::bvh::LightBounds)> {
    (0..mesh.len() as u32)
        .map(|i| {
            let v = mesh.vertices(i);
            let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
            let e = materials[mesh.material[i as usize] as usize].emission;
            let phi = e.element_sum() / 3.0 * mesh.area(i) * std::f32::consts::PI * 2.0;
            (i, lumis_lights::bvh::LightBounds::triangle(v, n, phi))
        })
        .collect()
}

/// A hash of the tree's pmf bits over fixed points and lights: equal for
/// equal trees.
fn pmf_digest(bvh: &lumis_lights::bvh::LightBvh, lights: usize) -> u64 {
    let mut rng = Pcg32::new(77, 1);
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for _ in 0..2000 {
        let p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0 - 5.0;
        let light = rng.next_u32() % lights as u32;
        let sel = bvh.sample(p, Vec3::Y, rng.next_2d());
        for x in [
            bvh.pmf(p, Vec3::Y, light, &mut LightMemo::new()).to_bits() as u64,
            sel.map_or(u64::MAX, |(l, q)| ((l as u64) << 32) | q.to_bits() as u64),
        ] {
            h = (h ^ x).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// The tree does not depend on the number of threads that build it (the
/// build splits its work over rayon's pool for large subtrees).
#[test]
fn bvh_build_is_independent_of_thread_count() {
    let (mesh, materials) = many_lights(60_000, 5);
    let items = bvh_items(&mesh, &materials);
    let digest = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                pmf_digest(
                    &lumis_lights::bvh::LightBvh::build(&items, mesh.len()),
                    mesh.len(),
                )
            })
    };
    let one = digest(1);
    assert_eq!(digest(3), one);
    assert_eq!(digest(2), one);
}

/// Far subtrees (bvh.rs, "Far subtrees"): a cluster of 1,500 small lights
/// 40 units away, whose subtrees the descent does not enter but chooses
/// among by power, beside 60 lights near the receivers. The pmf still sums
/// to 1 over all lights, and both descents (with and without reuse) follow
/// it (chi-square over every light).
#[test]
fn truncated_descent_follows_its_pmf() {
    let (mut mesh, materials) = many_lights(60, 5);
    let (far, _) = many_lights(1500, 6);
    let base = mesh.positions.len() as u32;
    mesh.positions.extend(
        far.positions
            .iter()
            .map(|&p| p * 0.08 + Vec3::new(40.0, 5.0, -3.0)),
    );
    mesh.normals.extend(far.normals.iter().copied());
    mesh.uvs.extend(far.uvs.iter().copied());
    mesh.triangles.extend(
        far.triangles
            .iter()
            .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
    );
    // The far lights 300 times brighter: they carry about half the mass.
    mesh.material.extend(far.material.iter().map(|m| m + 4));
    mesh.object.extend(far.object.iter().copied());
    let mut materials = materials;
    for k in 0..4 {
        let mut m = materials[k].clone();
        m.emission *= 300.0;
        materials.push(m);
    }
    let ls = LightSampler::build(&mesh, &materials);
    let n = ls.lights().len();
    assert_eq!(n, 1560);
    let opts = LightOptions {
        sampling: LightSampling::Area,
        selection: LightSelection::Bvh,
    };
    let sps = points();
    let alpha = sidak_alpha(ALPHA, 2 * sps.len());
    for (k, sp) in sps.iter().enumerate() {
        let pmf: Vec<f64> = (0..n)
            .map(|l| ls.pmf(opts, sp, l as u32, &mut LightMemo::new()) as f64)
            .collect();
        let total: f64 = pmf.iter().sum();
        assert!((total - 1.0).abs() < 1e-4, "point {k}: Σpmf = {total}");
        let far_mass: f64 = pmf[60..].iter().sum();
        assert!(
            far_mass > 0.05,
            "point {k}: the far cluster gets {far_mass}"
        );
        for reuse in [false, true] {
            let samples = 600_000;
            let mut counts = vec![0.0f64; n];
            let mut rng = Pcg32::new(41 + k as u64, reuse as u64);
            for _ in 0..samples {
                let (u1, u2) = (rng.next_2d(), rng.next_2d());
                let (l, p) = if reuse {
                    let (l, p, _) = ls
                        .select_reusing(opts, sp, u1, u2, &mut LightMemo::new())
                        .expect("a light");
                    (l, p)
                } else {
                    ls.select(opts, sp, u1).expect("a light")
                };
                let q = pmf[l as usize] as f32;
                assert!((p - q).abs() <= 1e-5 * q, "light {l}: {p} vs {q}");
                counts[l as usize] += 1.0;
            }
            let expected: Vec<f64> = pmf.iter().map(|p| p * samples as f64).collect();
            let o = chi2_test(&counts, &expected, 5.0);
            println!("point {k}, reuse {reuse}: far mass {far_mass:.4} {o:?}");
            assert!(o.passes(alpha), "point {k}, reuse {reuse}: {o:?}");
        }
    }
}

/// One memo, carried across receivers and questions as the path loop carries
/// it (a light sample, then the density of a hit), changes no answer by a
/// bit: on many small lights plus a quad lamp far larger than its height
/// above the receivers (whose sectors the memo keeps), in every mode.
#[test]
fn memo_changes_no_sample_and_no_density() {
    let (mut mesh, mut materials) = many_lights(60, 3);
    let base = mesh.positions.len() as u32;
    let h = 0.5;
    mesh.positions.extend([
        Vec3::new(-6.0, h, -6.0),
        Vec3::new(6.0, h, -6.0),
        Vec3::new(6.0, h, 6.0),
        Vec3::new(-6.0, h, 6.0),
    ]);
    mesh.normals.extend([Vec3::ZERO; 4]);
    mesh.uvs.extend([Vec2::ZERO; 4]);
    mesh.triangles.push([base, base + 1, base + 2]);
    mesh.triangles.push([base, base + 2, base + 3]);
    let lamp = materials.len() as u32;
    materials.push(Material {
        emission: Vec3::splat(50.0),
        ..Material::new(
            "lamp",
            Bsdf::Diffuse {
                albedo: Vec3::splat(0.5),
            },
        )
    });
    mesh.material.extend([lamp, lamp]);
    mesh.object.extend([3, 3]);
    let ls = LightSampler::build(&mesh, &materials);
    let emitters: Vec<u32> = (0..mesh.len() as u32)
        .filter(|&p| ls.light_of_prim(p).is_some())
        .collect();
    let mut rng = Pcg32::new(11, 4);
    let mut receivers = points();
    for _ in 0..40 {
        // Under the lamp, facing it, sideways (the lamp crosses the plane)
        // and away; two normals at each point and two points per normal, so
        // that a key missing either would be caught.
        let p = Vec3::new(rng.next_f32() * 8.0 - 4.0, rng.next_f32() * 0.6 - 0.2, 0.3);
        let q = p + Vec3::new(0.0, 0.0, 0.25);
        let n = Vec3::new(
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
        )
        .normalize_or(Vec3::Y);
        let m = Vec3::new(
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
        )
        .normalize_or(Vec3::X);
        for (p, n) in [(p, n), (p, m), (q, n), (p, n)] {
            receivers.push(ShadingPoint {
                p,
                p_error: Vec3::ZERO,
                n,
                ns: n,
                cos_warp: true,
            });
        }
    }
    let mut checked = 0;
    for sampling in LightSampling::ALL {
        for selection in LightSelection::ALL {
            let opts = LightOptions {
                sampling,
                selection,
            };
            let mut memo = LightMemo::new();
            for sp in &receivers {
                for _ in 0..12 {
                    let (u1, u2) = (rng.next_2d(), rng.next_2d());
                    let fresh = ls.sample(opts, &mesh, sp, u1, u2, &mut LightMemo::new());
                    let kept = ls.sample(opts, &mesh, sp, u1, u2, &mut memo);
                    assert_eq!(format!("{fresh:?}"), format!("{kept:?}"), "{opts:?} {sp:?}");
                    // The sampled point, then a point of any emitter (most
                    // often another triangle than the one sampled).
                    let other = emitters[rng.next_u32() as usize % emitters.len()];
                    let b = lumis_sampling::triangle::sample_triangle_barycentric(rng.next_2d());
                    let (q, _, _) = mesh.point_on(other, b);
                    let hits = fresh.map(|s| (s.prim, s.p)).into_iter().chain([(other, q)]);
                    for (prim, q) in hits {
                        let a =
                            ls.pdf_triangle_hit(opts, &mesh, sp, prim, q, &mut LightMemo::new());
                        let b = ls.pdf_triangle_hit(opts, &mesh, sp, prim, q, &mut memo);
                        assert_eq!(a.to_bits(), b.to_bits(), "{opts:?} {sp:?} prim {prim}");
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 10_000, "{checked}");
}

/// The two-lane importance of sibling bounds, and the four-lane one of two
/// pairs (a four-way decision's grandchildren), are the scalar one, lane
/// for lane, over random boxes, cones (one- and two-sided, points, spots,
/// wide unions) and receivers inside and outside them, with and without a
/// normal.
#[test]
fn importance_pair_is_importance() {
    use lumis_lights::{LightBounds, PairQuery, QueryBounds};
    let mut rng = Pcg32::new(21, 5);
    let mut v3 = |s: f32| (rng.next_3d() - Vec3::splat(0.5)) * s;
    let mut bounds = Vec::new();
    for k in 0..200 {
        let o = v3(6.0);
        let v = [o, o + v3(1.0), o + v3(1.0)];
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or(Vec3::Z);
        let mut b = match k % 4 {
            0 => LightBounds::triangle(v, n, 1.0 + k as f32),
            1 => LightBounds::point(o, 3.0),
            2 => LightBounds::spot(o, n, 2.0, 0.9, 0.7),
            _ => LightBounds::triangle(v, n, 0.5).union(&LightBounds::triangle(
                [v[0] + v3(3.0), v[1], v[2]],
                -n,
                2.0,
            )),
        };
        b.two_sided = k % 3 != 0;
        bounds.push(QueryBounds::new(&b));
    }
    let mut compared = 0;
    for i in 0..bounds.len() {
        let j = (i * 7 + 3) % bounds.len();
        for _ in 0..20 {
            let p = v3(10.0);
            let n = if compared % 5 == 0 {
                Vec3::ZERO
            } else {
                v3(1.0).normalize_or(Vec3::Y)
            };
            let (x, y) = QueryBounds::importance_pair(&bounds[i], &bounds[j], p, n);
            let (ex, ey) = (bounds[i].importance(p, n), bounds[j].importance(p, n));
            assert!(
                x == ex && y == ey,
                "{i} {j} {p} {n}: ({x}, {y}) vs ({ex}, {ey})"
            );
            // The four lanes: this pair, then the pair of the next two.
            let (k, l) = ((i + 1) % bounds.len(), (j + 5) % bounds.len());
            let four = PairQuery::new(&bounds[i], &bounds[j]).importances_with(
                &PairQuery::new(&bounds[k], &bounds[l]),
                p,
                n,
            );
            let expected = [i, j, k, l].map(|b| bounds[b].importance(p, n));
            assert_eq!(
                four.to_array().map(f32::to_bits),
                expected.map(f32::to_bits),
                "{i} {j} {k} {l} {p} {n}"
            );
            compared += 1;
        }
    }
    assert!(compared == 4000);
}

/// `QueryBounds::importance_inside`, where it answers, is the pair's lane
/// bit for bit: triangle bounds of every size and power, receivers inside
/// their bounding spheres (and some outside, where it must not answer),
/// with and without a normal; other kinds of bounds are left to the pair.
#[test]
fn importance_inside_is_importance_pair() {
    use lumis_lights::{LightBounds, QueryBounds};
    let mut rng = Pcg32::new(8, 13);
    let mut v3 = |s: f32| (rng.next_3d() - Vec3::splat(0.5)) * s;
    let (mut inside, mut outside) = (0, 0);
    for k in 0..4000 {
        let scale = [1e-3, 1.0, 8.0, 1e3][k % 4];
        let o = v3(6.0 * scale);
        let v = [o, o + v3(scale), o + v3(scale)];
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or(Vec3::Z);
        let phi = [1e-30, 1.0, 3e4][k % 3];
        let b = LightBounds::triangle(v, n, phi);
        let q = QueryBounds::new(&b);
        let other = QueryBounds::new(&LightBounds::point(o, 1.0));
        assert_eq!(other.importance_inside(o, Vec3::Z), None);
        let c = b.centroid();
        let r = 0.5 * (b.hi - b.lo).length();
        let p = c + v3(2.0 * r) * if k % 7 == 0 { 4.0 } else { 1.0 };
        let normal = if k % 5 == 0 {
            Vec3::ZERO
        } else {
            v3(1.0).normalize_or(Vec3::Y)
        };
        let (x, _) = QueryBounds::importance_pair(&q, &other, p, normal);
        match q.importance_inside(p, normal) {
            Some(y) => {
                assert_eq!(x.to_bits(), y.to_bits(), "{k}: {p} {normal}: {x} vs {y}");
                inside += 1;
            }
            None => {
                assert!(p.distance_squared(c) > 0.99 * r * r, "{k}: {p} inside");
                outside += 1;
            }
        }
    }
    assert!(inside > 1000 && outside > 300, "{inside} {outside}");
}

/// One quad light (a trapezoid: halves of areas 1 and 2 in one plane) or,
/// with `bend`, the same two triangles out of one plane.
fn quad_light(bend: f32) -> (TriangleMesh, Vec<Material>) {
    let mut m = TriangleMesh::default();
    let diffuse = Bsdf::Diffuse {
        albedo: Vec3::splat(0.5),
    };
    let materials = vec![Material {
        emission: Vec3::splat(5.0),
        ..Material::new("lamp".to_string(), diffuse)
    }];
    // y = 2 plane; (0,0)-(1,0)-(0,1) has area ½, (1,0)-(2,1)-(0,1) area 1.
    m.positions.extend([
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::new(1.0, 2.0, 0.0),
        Vec3::new(0.0, 2.0, 1.0),
        Vec3::new(2.0, 2.0 + bend, 1.0),
    ]);
    m.normals.extend([Vec3::ZERO; 4]);
    m.uvs.extend([Vec2::ZERO; 4]);
    m.triangles.extend([[0, 1, 2], [1, 3, 2]]);
    m.material.extend([0, 0]);
    m.object.extend([0, 0]);
    (m, materials)
}

/// A quad's halves seen from far away are chosen by power (areas ⅓ : ⅔),
/// from nearby by the BVH's importances, and out of one plane always by
/// the importances; in every case the selection frequencies follow the
/// reported pmf (chi-square) and a light sample's density is the hit
/// density (MIS agreement).
#[test]
fn quad_halves_far_away_are_chosen_by_power() {
    let opts = LightOptions {
        sampling: LightSampling::SolidAngle,
        selection: LightSelection::Bvh,
    };
    let sp = |p: Vec3, n: Vec3| ShadingPoint {
        p,
        p_error: Vec3::ZERO,
        n,
        ns: n,
        cos_warp: true,
    };
    // Far: r/d ≈ 0.7/20 for each half's box; near: 0.3 below the small half.
    let far = sp(Vec3::new(3.0, -17.0, 9.0), Vec3::new(0.0, 1.0, 0.0));
    let near = sp(Vec3::new(0.3, 1.7, 0.3), Vec3::Y);
    let tests = 2 * 2;
    let alpha = sidak_alpha(ALPHA, tests);
    for bend in [0.0f32, 0.5] {
        let (mesh, materials) = quad_light(bend);
        let ls = LightSampler::build(&mesh, &materials);
        assert_eq!(ls.lights().len(), 2);
        let light_of = |prim: u32| ls.light_of_prim(prim).unwrap();
        for (name, point) in [("far", far), ("near", near)] {
            let pmf_small = ls.pmf(opts, &point, light_of(0), &mut LightMemo::new());
            let pmf_large = ls.pmf(opts, &point, light_of(1), &mut LightMemo::new());
            assert!((pmf_small + pmf_large - 1.0).abs() < 1e-5);
            let by_power = (pmf_small - 1.0 / 3.0).abs() < 1e-5;
            println!("bend {bend} {name}: pmf {pmf_small:.5} / {pmf_large:.5}");
            // Only the flat quad seen from far is chosen by power.
            assert_eq!(by_power, bend == 0.0 && name == "far", "bend {bend} {name}");
            let mut counts = [0.0f64; 3];
            let mut rng = Pcg32::new(21, 4);
            let samples = 200_000;
            let mut worst = 0.0f32;
            for i in 0..samples {
                match ls.select(opts, &point, rng.next_2d()) {
                    Some((l, _)) => counts[l as usize] += 1.0,
                    None => counts[2] += 1.0,
                }
                if i % 20 == 0
                    && let Some(s) = ls.sample(
                        opts,
                        &mesh,
                        &point,
                        rng.next_2d(),
                        rng.next_2d(),
                        &mut LightMemo::new(),
                    )
                {
                    let hit = ls.pdf_triangle_hit(
                        opts,
                        &mesh,
                        &point,
                        s.prim,
                        s.p,
                        &mut LightMemo::new(),
                    );
                    worst = worst.max((hit - s.pdf).abs() / s.pdf);
                }
            }
            assert!(worst < 2e-2, "bend {bend} {name}: pdf mismatch {worst}");
            let expected = [
                ls.pmf(opts, &point, 0, &mut LightMemo::new()) as f64 * samples as f64,
                ls.pmf(opts, &point, 1, &mut LightMemo::new()) as f64 * samples as f64,
                0.0,
            ];
            let o = chi2_test(&counts, &expected, 5.0);
            assert!(o.passes(alpha), "bend {bend} {name}: {o:?}");
        }
    }
}
