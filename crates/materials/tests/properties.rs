//! Deterministic properties: sample/eval/pdf consistency, normalisation of
//! the pdfs, reciprocity, energy (white furnace), Fresnel identities,
//! two-sidedness, parameter handling.

mod common;

use common::{ALPHAS, IORS, dir, draw, integrate_about, wo_set};
use glam::{Vec2, Vec3};
use lumis_materials::{
    Bsdf, MIRROR_ALPHA, Material, MaterialError, Rgb, f0_from_ior, fresnel_dielectric,
    fresnel_schlick, microfacet, reflect,
};
use lumis_sampling::rng::Pcg32;
use lumis_sampling::warp;

fn rough_models() -> Vec<Bsdf> {
    let mut v = vec![Bsdf::Diffuse {
        albedo: Rgb::new(0.8, 0.5, 0.1),
    }];
    for &alpha in &ALPHAS {
        v.push(Bsdf::Conductor {
            f0: Rgb::new(0.95, 0.6, 0.3),
            alpha,
        });
        for &eta in &IORS {
            v.push(Bsdf::Plastic {
                albedo: Rgb::new(0.6, 0.3, 0.9),
                eta,
                alpha,
            });
        }
    }
    v
}

fn flip(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

#[test]
fn sample_weight_is_eval_cos_over_pdf() {
    let mut rng = Pcg32::new(1, 1);
    for bsdf in rough_models() {
        for wo in wo_set().into_iter().flat_map(|w| [w, flip(w)]) {
            for _ in 0..500 {
                let Some(s) = draw(&bsdf, wo, &mut rng) else {
                    continue;
                };
                assert!(!s.is_delta && s.pdf > 0.0);
                assert!(s.wi.z * wo.z > 0.0, "reflection stays on wo's side");
                let pdf = bsdf.pdf(wo, s.wi);
                assert!(
                    (pdf - s.pdf).abs() <= 1e-3 * pdf,
                    "{bsdf:?}: {pdf} vs {}",
                    s.pdf
                );
                let expect = bsdf.eval(wo, s.wi) * s.wi.z.abs() / pdf;
                let err = (expect - s.weight).abs().max_element();
                assert!(
                    err <= 1e-3 * expect.max_element().max(1e-3),
                    "{bsdf:?} wo={wo}: {expect} vs {}",
                    s.weight
                );
            }
        }
    }
}

/// ∫ pdf over the sphere, by midpoint quadrature about the lobe's peak.
fn integral_of_pdf(bsdf: &Bsdf, wo: Vec3) -> f64 {
    let axis = reflect(wo, Vec3::Z);
    integrate_about(axis, |wi| f64::from(bsdf.pdf(wo, wi)), 2048, 512)
}

/// Fraction of samples that `sample` discards (returns `None`) and its
/// standard error.
fn discarded(bsdf: &Bsdf, wo: Vec3, n: usize) -> (f64, f64) {
    let mut rng = Pcg32::new(9, 9);
    let lost = (0..n)
        .filter(|_| draw(bsdf, wo, &mut rng).is_none())
        .count() as f64
        / n as f64;
    (lost, (lost * (1.0 - lost) / n as f64).sqrt())
}

/// The pdfs integrate to 1: exactly for the diffuse lobe; for the microfacet
/// lobes the reflected visible-normal density integrates to 1 over the whole
/// sphere of wi, and `Bsdf::pdf` (which keeps only the upper side, where the
/// sampled directions are kept) integrates to 1 − P(discarded). Tolerance
/// 1e-2 (quadrature) + 3σ of the Monte Carlo estimate of P(discarded), for
/// every α including 0.01 (the quadrature grid is refined about the peak).
#[test]
fn pdfs_integrate_to_one() {
    let diffuse = Bsdf::Diffuse { albedo: Rgb::ONE };
    for wo in wo_set() {
        let total = integral_of_pdf(&diffuse, wo);
        assert!((total - 1.0).abs() < 1e-3, "diffuse: {total}");
    }
    for &alpha in &ALPHAS {
        for wo in wo_set() {
            let axis = reflect(wo, Vec3::Z);
            let whole = integrate_about(
                axis,
                |wi| f64::from(microfacet::reflection_pdf(wo, wi, alpha)),
                2048,
                512,
            );
            assert!(
                (whole - 1.0).abs() < 1e-2,
                "VNDF reflection α={alpha} wo={wo}: {whole}"
            );
            for bsdf in [
                Bsdf::Conductor {
                    f0: Rgb::ONE,
                    alpha,
                },
                Bsdf::Plastic {
                    albedo: Rgb::splat(0.5),
                    eta: 1.5,
                    alpha,
                },
            ] {
                let upper = integral_of_pdf(&bsdf, wo);
                let (lost, sigma) = discarded(&bsdf, wo, 100_000);
                let total = upper + lost;
                assert!(
                    (total - 1.0).abs() < 1e-2 + 3.0 * sigma,
                    "{bsdf:?} wo={wo}: ∫pdf = {upper}, discarded {lost}"
                );
            }
        }
    }
}

#[test]
fn eval_is_reciprocal_and_two_sided() {
    let mut rng = Pcg32::new(3, 3);
    for bsdf in rough_models() {
        for _ in 0..2000 {
            let a = warp::square_to_uniform_hemisphere(rng.next_2d());
            let b = warp::square_to_uniform_hemisphere(rng.next_2d());
            let fab = bsdf.eval(a, b);
            let fba = bsdf.eval(b, a);
            let tol = 1e-4 * fab.max_element().max(1e-6);
            assert!(
                (fab - fba).abs().max_element() <= tol,
                "{bsdf:?}: {fab} vs {fba}"
            );
            // Seen from below: identical.
            assert_eq!(bsdf.eval(flip(a), flip(b)), fab);
            assert_eq!(bsdf.pdf(flip(a), flip(b)), bsdf.pdf(a, b));
            // Opposite sides: no transmission.
            assert_eq!(bsdf.eval(a, flip(b)), Rgb::ZERO);
            assert_eq!(bsdf.pdf(a, flip(b)), 0.0);
        }
    }
}

/// ∫ f(wo, wi) |cosθi| dωi by uniform hemisphere sampling (independent of the
/// BSDF's sampler): mean and standard error, per channel (max channel returned).
fn albedo_uniform(bsdf: &Bsdf, wo: Vec3, n: usize, seed: u64) -> (f64, f64) {
    let mut rng = Pcg32::new(seed, 5);
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let wi = warp::square_to_uniform_hemisphere(rng.next_2d());
        let v = f64::from(bsdf.eval(wo, wi).max_element() * wi.z / warp::uniform_hemisphere_pdf());
        s += v;
        s2 += v * v;
    }
    let mean = s / n as f64;
    (mean, ((s2 / n as f64 - mean * mean) / n as f64).sqrt())
}

/// ∫ f |cos| by the BSDF's own sampler: the mean of the weights.
fn albedo_sampled(bsdf: &Bsdf, wo: Vec3, n: usize, seed: u64) -> (f64, f64) {
    let mut rng = Pcg32::new(seed, 6);
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let v = draw(bsdf, wo, &mut rng).map_or(0.0, |s| f64::from(s.weight.max_element()));
        s += v;
        s2 += v * v;
    }
    let mean = s / n as f64;
    (mean, ((s2 / n as f64 - mean * mean) / n as f64).sqrt())
}

#[test]
fn white_furnace() {
    // Diffuse, albedo 1: f = 1/π exactly (so ∫ f cos = 1 analytically), and
    // the Monte Carlo estimate by uniform sampling is within 3σ of 1.
    let diffuse = Bsdf::Diffuse { albedo: Rgb::ONE };
    for wo in wo_set() {
        assert_eq!(
            diffuse.eval(wo, Vec3::Z),
            Rgb::splat(std::f32::consts::FRAC_1_PI)
        );
        let (m, se) = albedo_uniform(&diffuse, wo, 200_000, 1);
        assert!((m - 1.0).abs() < 3.0 * se, "diffuse furnace {m} ± {se}");
        let (m, _) = albedo_sampled(&diffuse, wo, 10_000, 2);
        assert!((m - 1.0).abs() < 1e-6, "diffuse sampled weights {m}");
    }
    // Conductor, F0 = 1: reflects ≤ 1 (single scattering loses energy at high
    // roughness), > 0.95 at low α; the sampled and the uniform estimates agree.
    for &alpha in &ALPHAS {
        let bsdf = Bsdf::Conductor {
            f0: Rgb::ONE,
            alpha,
        };
        for &c in &[1.0f32, 0.7, 0.4] {
            let wo = dir(c, 0.5);
            let (m, se) = albedo_sampled(&bsdf, wo, 200_000, 3);
            assert!(
                m <= 1.0 + 3.0 * se + 1e-5,
                "conductor α={alpha} cos={c}: {m}"
            );
            if alpha <= 0.1 {
                assert!(m > 0.95, "conductor α={alpha} cos={c}: {m}");
            }
            if alpha >= 0.3 {
                let (mu, seu) = albedo_uniform(&bsdf, wo, 400_000, 4);
                let tol = 4.0 * (se * se + seu * seu).sqrt();
                assert!(
                    (m - mu).abs() < tol,
                    "α={alpha} cos={c}: sampled {m} vs uniform {mu} ± {tol}"
                );
            }
        }
    }
    // Perfect mirror with F0 = 1 reflects exactly 1.
    let mirror = Bsdf::Conductor {
        f0: Rgb::ONE,
        alpha: 0.0,
    };
    let s = mirror.sample(dir(0.3, 1.0), 0.5, Vec2::splat(0.5)).unwrap();
    assert_eq!(s.weight, Rgb::ONE);
    // Plastic with a white base: glTF's fresnel_mix weights the base by
    // 1 − F(|wo·h|) per microfacet rather than by 1 − (directional albedo of
    // the coat), so it is *not* energy conserving: towards grazing the base
    // keeps ≈ 1 − F(≈ normal) while the coat adds ≈ F(grazing). Measured: ≈ 1.03
    // at cosθo = 0.5, ≈ 1.3 at cosθo = 0.2 (α = 0.01); ≤ 1 near normal incidence.
    for &alpha in &ALPHAS {
        let bsdf = Bsdf::Plastic {
            albedo: Rgb::ONE,
            eta: 1.5,
            alpha,
        };
        for wo in wo_set().into_iter().take(4) {
            let (m, se) = albedo_sampled(&bsdf, wo, 100_000, 5);
            assert!(m > 0.9 && m < 1.5, "plastic α={alpha} wo={wo}: {m} ± {se}");
            if wo.z >= 0.8 {
                assert!(m <= 1.0 + 3.0 * se, "plastic α={alpha} wo={wo}: {m} ± {se}");
            }
        }
    }
}

/// Exact transmittance of a smooth interface from the Fresnel transmission
/// amplitudes (Born & Wolf): T = (η cosθt / cosθi)·(t∥² + t⊥²)/2 — an
/// independent formula, so R + T = 1 is a real check of `fresnel_dielectric`.
fn transmittance(cos_i: f32, eta: f32) -> f64 {
    let (c, e) = if cos_i < 0.0 {
        (-f64::from(cos_i), 1.0 / f64::from(eta))
    } else {
        (f64::from(cos_i), f64::from(eta))
    };
    let sin2_t = (1.0 - c * c) / (e * e);
    if sin2_t >= 1.0 {
        return 0.0;
    }
    let ct = (1.0 - sin2_t).sqrt();
    let t_par = 2.0 * c / (e * c + ct);
    let t_perp = 2.0 * c / (c + e * ct);
    e * ct / c * 0.5 * (t_par * t_par + t_perp * t_perp)
}

#[test]
fn fresnel_identities() {
    for &eta in &[1.0f32, 1.33, 1.5, 2.4, 0.7] {
        // Normal incidence: ((η − 1)/(η + 1))², from either side.
        let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
        assert!((fresnel_dielectric(1.0, eta) - f0).abs() < 1e-6);
        assert!((fresnel_dielectric(-1.0, eta) - f0).abs() < 1e-6);
        assert!((f0_from_ior(eta) - f0).abs() < 1e-6);
        // R + T = 1 at every angle, both sides (T before the 1/η² scaling).
        for i in 0..=1000 {
            let c = -1.0 + 2.0 * i as f32 / 1000.0;
            if c == 0.0 {
                continue;
            }
            let r = f64::from(fresnel_dielectric(c, eta));
            let t = transmittance(c, eta);
            assert!((r + t - 1.0).abs() < 1e-5, "η={eta} cos={c}: R={r} T={t}");
        }
        // Exactly grazing: total reflection.
        assert_eq!(fresnel_dielectric(0.0, eta), 1.0);
    }
    // Brewster's angle tanθ = η: r∥ = 0, so R = r⊥²/2.
    let eta = 1.5f32;
    let theta_b = eta.atan();
    let c = theta_b.cos();
    let ct = (1.0 - (1.0 - c * c) / (eta * eta)).sqrt();
    let r_perp = (c - eta * ct) / (c + eta * ct);
    assert!((fresnel_dielectric(c, eta) - 0.5 * r_perp * r_perp).abs() < 1e-6);
    // Total internal reflection beyond the critical angle sinθc = 1/η.
    let crit = (1.0 / eta).asin();
    assert_eq!(fresnel_dielectric(-(crit + 0.01).cos(), eta), 1.0);
    assert!(fresnel_dielectric(-(crit - 0.01).cos(), eta) < 1.0);
    // Schlick: F0 at normal incidence, 1 at grazing.
    let f0 = Rgb::new(0.9, 0.5, 0.1);
    assert!((fresnel_schlick(f0, 1.0) - f0).abs().max_element() < 1e-7);
    assert!((fresnel_schlick(f0, 0.0) - Rgb::ONE).abs().max_element() < 1e-7);
}

/// The dielectric's sampled weights conserve energy: Σ over the two choices of
/// probability × weight × η′² = F + (1 − F) = 1 (before the radiance scaling).
#[test]
fn dielectric_energy_and_radiance_scaling() {
    for &eta in &IORS {
        let bsdf = Bsdf::Dielectric { eta };
        for wo in wo_set().into_iter().flat_map(|w| [w, flip(w)]) {
            let f = fresnel_dielectric(wo.z, eta);
            let etap = if wo.z > 0.0 { eta } else { 1.0 / eta };
            let r = bsdf.sample(wo, 0.0, Vec2::ZERO).unwrap();
            let mut total = r.pdf * r.weight.x;
            if f < 1.0 {
                let t = bsdf.sample(wo, 0.999_999, Vec2::ZERO).unwrap();
                assert!(t.wi.z * wo.z < 0.0);
                assert!((t.weight.x - 1.0 / (etap * etap)).abs() < 1e-6);
                total += t.pdf * t.weight.x * etap * etap;
            }
            assert!((total - 1.0).abs() < 1e-6, "η={eta} wo={wo}: {total}");
            assert!(bsdf.is_delta());
            assert_eq!(bsdf.eval(wo, r.wi), Rgb::ZERO);
            assert_eq!(bsdf.pdf(wo, r.wi), 0.0);
        }
    }
    // Leaving the glass beyond the critical angle: always reflected.
    let bsdf = Bsdf::Dielectric { eta: 1.5 };
    let wo = dir(-0.3, 0.0);
    for i in 0..100 {
        let s = bsdf.sample(wo, i as f32 / 100.0, Vec2::ZERO).unwrap();
        assert!(s.wi.z < 0.0 && s.pdf == 1.0);
    }
}

#[test]
fn mirror_conductor_is_delta() {
    let f0 = Rgb::new(0.9, 0.7, 0.2);
    let bsdf = Bsdf::Conductor {
        f0,
        alpha: 0.5 * MIRROR_ALPHA,
    };
    assert!(bsdf.is_delta());
    assert!(
        !Bsdf::Conductor {
            f0,
            alpha: MIRROR_ALPHA
        }
        .is_delta()
    );
    for wo in wo_set().into_iter().flat_map(|w| [w, flip(w)]) {
        let s = bsdf.sample(wo, 0.3, Vec2::new(0.1, 0.9)).unwrap();
        assert!(s.is_delta && s.pdf == 1.0);
        assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
        assert!(
            (s.weight - fresnel_schlick(f0, wo.z.abs()))
                .abs()
                .max_element()
                < 1e-7
        );
        assert_eq!(bsdf.eval(wo, s.wi), Rgb::ZERO);
        assert_eq!(bsdf.pdf(wo, s.wi), 0.0);
    }
}

#[test]
fn base_color_and_flags() {
    let t = Rgb::new(0.5, 0.25, 2.0);
    let d = Bsdf::Diffuse { albedo: Rgb::ONE }.with_base_color(t);
    assert_eq!(d, Bsdf::Diffuse { albedo: t });
    let c = Bsdf::Conductor {
        f0: Rgb::splat(0.5),
        alpha: 0.2,
    }
    .with_base_color(t);
    assert_eq!(
        c,
        Bsdf::Conductor {
            f0: 0.5 * t,
            alpha: 0.2
        }
    );
    let p = Bsdf::Plastic {
        albedo: Rgb::ONE,
        eta: 1.5,
        alpha: 0.1,
    }
    .with_base_color(t);
    assert_eq!(
        p,
        Bsdf::Plastic {
            albedo: t,
            eta: 1.5,
            alpha: 0.1
        }
    );
    let g = Bsdf::Dielectric { eta: 1.5 };
    assert_eq!(g.with_base_color(t), g);
    assert!(g.has_transmission() && !d.has_transmission());
    assert!(!d.is_delta() && !p.is_delta() && !c.is_delta());
    // Plastic at α = 0 is clamped, never a delta.
    assert!(
        !Bsdf::Plastic {
            albedo: Rgb::ONE,
            eta: 1.5,
            alpha: 0.0
        }
        .is_delta()
    );

    let m = Material::new("glass", g);
    assert!(!m.is_emissive() && m.base_color_texture.is_none());
}

#[test]
fn checked_constructors_reject_bad_input() {
    assert!(Bsdf::diffuse(Rgb::splat(0.5)).is_ok());
    assert!(matches!(
        Bsdf::diffuse(Rgb::new(-0.1, 0.0, 0.0)),
        Err(MaterialError::InvalidColor { .. })
    ));
    assert!(Bsdf::diffuse(Rgb::new(f32::NAN, 0.0, 0.0)).is_err());
    assert_eq!(Bsdf::dielectric(0.0), Err(MaterialError::InvalidIor(0.0)));
    assert!(Bsdf::dielectric(f32::INFINITY).is_err());
    assert!(Bsdf::conductor(Rgb::ONE, -1.0).is_err());
    assert!(Bsdf::conductor(Rgb::ONE, f32::NAN).is_err());
    assert!(Bsdf::plastic(Rgb::ONE, 1.5, 0.2).is_ok());
    assert!(Bsdf::plastic(Rgb::ONE, -1.5, 0.2).is_err());
    let e = Bsdf::dielectric(-2.0).unwrap_err();
    assert!(e.to_string().contains("-2"));
    assert!(
        Bsdf::Conductor {
            f0: Rgb::ONE,
            alpha: f32::NAN
        }
        .validate()
        .is_err()
    );
}

/// The glossy Cornell box's plastics (OBJ Ns 32 and 80 → α = √(2/(Ns+2)))
/// are ordinary rough plastics whose sampling is consistent.
#[test]
fn cornell_glossy_plastics() {
    for ns in [32.0f32, 80.0] {
        let alpha = (2.0 / (ns + 2.0)).sqrt();
        let bsdf = Bsdf::plastic(Rgb::new(0.7, 0.7, 0.7), 1.5, alpha).unwrap();
        let wo = dir(0.6, 0.0);
        let (m, se) = albedo_sampled(&bsdf, wo, 100_000, 11);
        let (mu, seu) = albedo_uniform(&bsdf, wo, 400_000, 12);
        assert!(
            (m - mu).abs() < 4.0 * (se * se + seu * seu).sqrt(),
            "Ns={ns}: {m} vs {mu}"
        );
        assert!(m > 0.5 && m < 1.0);
    }
}

/// `is_black` holds exactly for the models that return nothing: their `eval`
/// and every sample's weight are 0 at every pair of directions; and the
/// near-black ones that still reflect at grazing angles (a black conductor,
/// a black coat, a black glTF metal or specular layer) are not black.
#[test]
fn black_models_return_nothing_and_no_other_is_black() {
    use lumis_materials::gltf_bsdf::MetallicRoughness;
    let black_mr = MetallicRoughness {
        base: Rgb::ZERO,
        metallic: 0.0,
        specular: 0.0,
        ..MetallicRoughness::default()
    };
    let black = [
        Bsdf::Diffuse { albedo: Rgb::ZERO },
        Bsdf::MetallicRoughness(black_mr),
    ];
    let near_black = [
        Bsdf::Conductor {
            f0: Rgb::ZERO,
            alpha: 0.3,
        },
        Bsdf::Plastic {
            albedo: Rgb::ZERO,
            eta: 1.5,
            alpha: 0.3,
        },
        Bsdf::MetallicRoughness(MetallicRoughness {
            metallic: 1.0,
            ..black_mr
        }),
        Bsdf::MetallicRoughness(MetallicRoughness {
            specular: 0.5,
            ..black_mr
        }),
        Bsdf::MetallicRoughness(MetallicRoughness {
            transmission: 1.0,
            ..black_mr
        }),
        Bsdf::MetallicRoughness(MetallicRoughness {
            base: Rgb::new(0.0, 0.0, 0.01),
            ..black_mr
        }),
        Bsdf::Diffuse {
            albedo: Rgb::new(0.0, 0.01, 0.0),
        },
    ];
    let mut rng = Pcg32::new(7, 2);
    for bsdf in black {
        assert!(bsdf.is_black(), "{bsdf:?}");
        for wo in wo_set().into_iter().flat_map(|w| [w, flip(w)]) {
            for _ in 0..200 {
                let wi = warp::square_to_uniform_sphere(rng.next_2d());
                assert_eq!(bsdf.eval(wo, wi), Rgb::ZERO, "{bsdf:?} at {wo} {wi}");
                if let Some(s) = draw(&bsdf, wo, &mut rng) {
                    assert_eq!(s.weight, Rgb::ZERO, "{bsdf:?}");
                }
            }
        }
    }
    for bsdf in near_black {
        assert!(!bsdf.is_black(), "{bsdf:?}");
        // Each returns something somewhere (grazing, or by sampling).
        let reflects = wo_set().into_iter().chain([dir(0.05, 0.3)]).any(|wo| {
            (0..2000).any(|_| {
                let wi = warp::square_to_uniform_sphere(rng.next_2d());
                bsdf.eval(wo, wi).max_element() > 0.0
                    || draw(&bsdf, wo, &mut rng).is_some_and(|s| s.weight.max_element() > 0.0)
            })
        });
        assert!(reflects, "{bsdf:?} is not black but returned nothing");
    }
}
