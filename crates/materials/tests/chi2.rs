//! Chi-square goodness-of-fit tests of every sampler against its `pdf`, in
//! the manner of Mitsuba 3's and pbrt-v4's BSDF tests, on the shared harness
//! `lumis_sampling::chi2`. Fixed seeds; the per-test significance is
//! Šidák-corrected for the number of tests in this file (family α = 0.01), so
//! a correct sampler passes deterministically and a wrong one is rejected
//! (see the `wrong_*` tests, which must fail).
//!
//! Narrow GGX lobes (α down to 0.01) are tested after the change of
//! variables of `common::Stretch` (the microfacet normal in the configuration
//! stretched by 1/α), where every lobe is as wide as the α = 1 one and the
//! harness's Simpson quadrature is accurate; broad lobes are also tested
//! directly in wi.

mod common;

use common::{ALPHAS, IORS, Stretch, dir, draw, hemi_to_sphere, sphere_to_hemi, wo_set};
use glam::Vec3;
use lumis_materials::{Bsdf, Rgb, fresnel_dielectric, microfacet, reflect, refract};
use lumis_sampling::chi2::{Chi2Outcome, SphereChi2, chi2_test, sidak_alpha, sphere_chi2};
use lumis_sampling::rng::Pcg32;

/// Number of chi-square tests in this file that must pass (the `wrong_*`
/// tests are excluded: they must fail).
const N_DIFFUSE: usize = 6 + 1;
const N_CONDUCTOR: usize = ALPHAS.len() * 6 + (3 * 6 - 1);
const N_PLASTIC: usize = ALPHAS.len() * IORS.len() * 6;
const N_DIELECTRIC: usize = IORS.len() * 12;
const N_TESTS: usize = N_DIFFUSE + N_CONDUCTOR + N_PLASTIC + N_DIELECTRIC;
const FAMILY_ALPHA: f64 = 0.01;

fn level() -> f64 {
    sidak_alpha(FAMILY_ALPHA, N_TESTS)
}

const SAMPLES: usize = 100_000;

/// Chi-square of a sampler of upper-hemisphere directions (None = absorbed
/// or below the surface) against its density, through `hemi_to_sphere`.
fn chi2_hemi(
    mut sample: impl FnMut(&mut Pcg32) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
    seed: u64,
    res_cos: usize,
) -> Chi2Outcome {
    sphere_chi2(
        SphereChi2 {
            res_cos,
            res_phi: 2 * res_cos,
            samples: SAMPLES,
            seed,
        },
        |rng| sample(rng).and_then(hemi_to_sphere),
        |wp| match sphere_to_hemi(wp) {
            Some((w, jac)) => pdf(w) * jac,
            None => 0.0,
        },
    )
}

/// [`chi2_hemi`] after the stretch change of variables of `common::Stretch`
/// (for a sampler of wi and its density in wi).
fn chi2_stretched(
    mut sample: impl FnMut(&mut Pcg32) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
    st: Stretch,
    seed: u64,
    res_cos: usize,
) -> Chi2Outcome {
    chi2_hemi(
        |rng| sample(rng).and_then(|wi| st.wi_to_v(wi)),
        |v| st.pdf_v(&pdf, v),
        seed,
        res_cos,
    )
}

#[test]
fn diffuse_sampling_matches_pdf() {
    let bsdf = Bsdf::diffuse(Rgb::new(0.8, 0.5, 0.2)).unwrap();
    let mut wos = wo_set();
    // Seen from below: two-sided, mirrored hemisphere.
    wos.push(dir(-0.6, 2.0));
    for (k, wo) in wos.into_iter().enumerate() {
        // The cosine lobe vanishes at the horizon: the plain sphere grid works.
        let out = sphere_chi2(
            SphereChi2 {
                res_cos: 16,
                res_phi: 32,
                samples: SAMPLES,
                seed: 10 + k as u64,
            },
            |rng| draw(&bsdf, wo, rng).map(|s| s.wi),
            |wi| f64::from(bsdf.pdf(wo, wi)),
        );
        assert!(out.passes(level()), "diffuse wo={wo}: {out}");
    }
}

/// The conductor sampler = reflection about a visible normal, with the
/// directions below the surface discarded. Proven in three parts:
/// 1. for every α and wo, the visible-normal reflection (nothing discarded)
///    matches `microfacet::reflection_pdf` (stretched space, chi-square);
/// 2. `Bsdf::sample` returns exactly that reflection when it is above the
///    surface and `None` otherwise, and `Bsdf::pdf` is that density there
///    (deterministic, many uniforms);
/// 3. for the broad lobes (α ≥ 0.3, not the most grazing wo at α = 0.3), `Bsdf::sample` against `Bsdf::pdf`
///    directly in wi (chi-square, the discarded mass in the harness's
///    missing-mass bin).
#[test]
fn conductor_sampling_matches_pdf() {
    let f0 = Rgb::new(0.9, 0.6, 0.3);
    for (a, &alpha) in ALPHAS.iter().enumerate() {
        let bsdf = Bsdf::conductor(f0, alpha).unwrap();
        for (k, wo) in wo_set().into_iter().enumerate() {
            let seed = 1000 + 10 * a as u64 + k as u64;
            let st = Stretch { wo, s: alpha };
            let out = chi2_stretched(
                |rng| {
                    let wm = microfacet::sample_visible_normal(wo, alpha, rng.next_2d())?;
                    Some(reflect(wo, wm))
                },
                |wi| f64::from(microfacet::reflection_pdf(wo, wi, alpha)),
                st,
                seed,
                16,
            );
            assert!(
                out.passes(level()),
                "VNDF reflection α={alpha} wo={wo}: {out}"
            );

            let mut rng = Pcg32::new(seed, 1);
            for _ in 0..2000 {
                let (uc, u) = (rng.next_f32(), rng.next_2d());
                let expect = microfacet::sample_visible_normal(wo, alpha, u)
                    .map(|wm| reflect(wo, wm))
                    .filter(|wi| wi.z > 0.0);
                let got = bsdf.sample(wo, uc, u);
                match (expect, got) {
                    (Some(wi), Some(s)) => {
                        assert!((wi - s.wi).length() < 1e-5);
                        let pdf = microfacet::reflection_pdf(wo, s.wi, alpha);
                        assert!((s.pdf - pdf).abs() <= 1e-4 * pdf);
                        assert!((bsdf.pdf(wo, s.wi) - pdf).abs() <= 1e-4 * pdf);
                    }
                    (None, None) => {}
                    (e, g) => panic!("sample mismatch α={alpha} wo={wo}: {e:?} vs {g:?}"),
                }
            }

            // (At α = 0.3 and cosθo = 1e-3 the lobe's fast variation around
            // wi ≈ −wo, just above the horizon, is below the grid's resolution.)
            if alpha >= 0.3 && !(alpha < 0.5 && wo.z < 0.01) {
                let out = chi2_hemi(
                    |rng| draw(&bsdf, wo, rng).map(|s| s.wi),
                    |wi| f64::from(bsdf.pdf(wo, wi)),
                    seed + 500,
                    16,
                );
                assert!(
                    out.passes(level()),
                    "conductor α={alpha} wo={wo} (wi): {out}"
                );
            }
        }
    }
}

/// Plastic: `Bsdf::sample` against the mixture `Bsdf::pdf`, at every α, η and
/// wo including grazing. Broad coats (α ≥ 0.5) directly in wi; narrower coats in
/// the stretched space (s = α) on a finer grid, where the coat lobe is broad
/// and the √z map of `hemi_to_sphere` spreads the diffuse lobe, which the
/// stretch pushes towards v's horizon.
#[test]
fn plastic_sampling_matches_pdf() {
    let albedo = Rgb::new(0.7, 0.4, 0.2);
    for (a, &alpha) in ALPHAS.iter().enumerate() {
        for (e, &eta) in IORS.iter().enumerate() {
            let bsdf = Bsdf::plastic(albedo, eta, alpha).unwrap();
            for (k, wo) in wo_set().into_iter().enumerate() {
                let seed = 5000 + 100 * a as u64 + 10 * e as u64 + k as u64;
                let out = if alpha >= 0.5 {
                    chi2_hemi(
                        |rng| draw(&bsdf, wo, rng).map(|s| s.wi),
                        |wi| f64::from(bsdf.pdf(wo, wi)),
                        seed,
                        16,
                    )
                } else {
                    chi2_stretched(
                        |rng| draw(&bsdf, wo, rng).map(|s| s.wi),
                        |wi| f64::from(bsdf.pdf(wo, wi)),
                        Stretch { wo, s: alpha },
                        seed,
                        64,
                    )
                };
                assert!(
                    out.passes(level()),
                    "plastic α={alpha} η={eta} wo={wo}: {out}"
                );
            }
        }
    }
}

/// Dielectric: the discrete choice between reflection and refraction must
/// have frequencies F and 1 − F (a chi-square test on two bins), and the
/// directions, weights and pdfs must be exactly the mirror / Snell ones.
#[test]
fn dielectric_choice_frequencies_and_exact_directions() {
    let mut rng = lumis_sampling::rng::Pcg32::new(77, 3);
    for &eta in &IORS {
        let bsdf = Bsdf::dielectric(eta).unwrap();
        for wo in wo_set()
            .into_iter()
            .flat_map(|w| [w, Vec3::new(w.x, w.y, -w.z)])
        {
            let f = fresnel_dielectric(wo.z, eta);
            let (n, etap) = if wo.z > 0.0 {
                (Vec3::Z, eta)
            } else {
                (-Vec3::Z, 1.0 / eta)
            };
            let mirror = reflect(wo, Vec3::Z);
            let refracted = refract(wo, n, etap);
            let mut counts = [0.0f64; 2];
            for _ in 0..SAMPLES {
                let s = draw(&bsdf, wo, &mut rng).expect("a dielectric never absorbs");
                assert!(s.is_delta);
                if s.wi.z * wo.z > 0.0 {
                    counts[0] += 1.0;
                    assert!((s.wi - mirror).length() < 1e-6, "reflection not a mirror");
                    assert_eq!(s.weight, Rgb::ONE);
                    assert!((s.pdf - f).abs() < 1e-6);
                } else {
                    counts[1] += 1.0;
                    let t = refracted.expect("refraction under total internal reflection");
                    assert!((s.wi - t).length() < 1e-6);
                    // Snell's law: η_o sinθ_o = η_i sinθ_i, azimuth opposite.
                    let sin_o = Vec3::new(wo.x, wo.y, 0.0).length();
                    let sin_i = Vec3::new(s.wi.x, s.wi.y, 0.0).length();
                    assert!((sin_o - etap * sin_i).abs() < 1e-5, "Snell");
                    assert!(wo.x * s.wi.x + wo.y * s.wi.y <= 1e-7, "azimuth flipped");
                    assert!((s.wi.length() - 1.0).abs() < 1e-5);
                    assert!(
                        (s.weight - Rgb::splat(1.0 / (etap * etap)))
                            .abs()
                            .max_element()
                            < 1e-6
                    );
                    assert!((s.pdf - (1.0 - f)).abs() < 1e-6);
                }
            }
            let n = SAMPLES as f64;
            let expected = [n * f64::from(f), n * (1.0 - f64::from(f))];
            let out = chi2_test(&counts, &expected, 5.0);
            assert!(out.passes(level()), "dielectric η={eta} wo={wo}: {out}");
        }
    }
}

// ---- Deliberately wrong samplers: the test must reject them. ----

/// A GGX sampler that uses α·1.1 while the pdf uses α.
#[test]
fn wrong_alpha_sampler_is_rejected() {
    let alpha = 0.3;
    let wo = dir(0.7, 0.4);
    let out = chi2_stretched(
        |rng| {
            let wm = microfacet::sample_visible_normal(wo, alpha * 1.1, rng.next_2d())?;
            Some(reflect(wo, wm))
        },
        |wi| f64::from(microfacet::reflection_pdf(wo, wi, alpha)),
        Stretch { wo, s: alpha },
        99,
        16,
    );
    assert!(
        !out.passes(level()),
        "α·1.1 sampler was not rejected: {out}"
    );
}

/// Plain NDF sampling (wm ∝ D(wm) cosθm) with the visible-normal pdf.
#[test]
fn wrong_ndf_sampler_with_vndf_pdf_is_rejected() {
    let alpha = 0.3f32;
    let wo = dir(0.5, 1.0);
    let out = chi2_stretched(
        |rng| {
            let u = rng.next_2d();
            // tan²θm = α² u / (1 − u), φ = 2π u₁ (Walter et al. 2007, eq. 35).
            let tan2 = alpha * alpha * u.x / (1.0 - u.x);
            let cos = 1.0 / (1.0 + tan2).sqrt();
            let wm = dir(cos, std::f32::consts::TAU * u.y);
            (wo.dot(wm) > 0.0).then(|| reflect(wo, wm))
        },
        |wi| f64::from(microfacet::reflection_pdf(wo, wi, alpha)),
        Stretch { wo, s: alpha },
        98,
        16,
    );
    assert!(
        !out.passes(level()),
        "NDF sampler with VNDF pdf was not rejected: {out}"
    );
}

/// A plastic sampler that picks the coat more often than its mixture pdf
/// says must be rejected too.
#[test]
fn wrong_plastic_mixture_is_rejected() {
    let bsdf = Bsdf::plastic(Rgb::splat(0.5), 1.5, 0.3).unwrap();
    let wo = dir(0.8, 0.2);
    let out = chi2_hemi(
        // uc·0.5 doubles the chance of uc < p_spec.
        |rng| {
            let uc = rng.next_f32() * 0.5;
            bsdf.sample(wo, uc, rng.next_2d()).map(|s| s.wi)
        },
        |wi| f64::from(bsdf.pdf(wo, wi)),
        97,
        16,
    );
    assert!(
        !out.passes(level()),
        "wrong lobe mixture was not rejected: {out}"
    );
}
