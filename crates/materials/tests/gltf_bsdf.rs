//! The glTF metallic-roughness BSDF and the rough dielectric
//! (`lumis_materials::gltf_bsdf`, `rough_dielectric`, `albedo`):
//! * the Kulla–Conty albedo table against an independent f64 quadrature;
//! * `eval` against independent f64 reference formulas;
//! * `specularFactor` 0 is exactly the Lambertian model;
//! * chi-square of `sample` against `pdf` over many (metallic, roughness,
//!   ior, specular, transmission) settings, and a wrong mixture rejected;
//! * white furnace: directional albedo ≤ 1 + 1e-3 at every angle and
//!   roughness (0 to 1; cosθo down to 3e-4), estimated as the mean sample
//!   weight minus 4 standard errors; reciprocity of `eval`; sample weight =
//!   f·cos/pdf.
//!
//! Fixed seeds; Šidák-corrected significance (family α = 0.01).

mod common;

use common::{dir, draw, hemi_to_sphere, integrate_about, sphere_to_hemi, wo_set};
use glam::{DVec3, Vec2, Vec3};
use lumis_materials::{Bsdf, MetallicRoughness, Rgb, albedo, rough_dielectric};
use lumis_sampling::chi2::{Chi2Outcome, SphereChi2, sidak_alpha, sphere_chi2};
use lumis_sampling::rng::Pcg32;

// ---------- independent f64 reference formulas ----------

fn d64(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// GGX D (Walter et al. 2007 eq. 33), f64.
fn ggx_d(m: DVec3, a: f64) -> f64 {
    if m.z <= 0.0 {
        return 0.0;
    }
    let c2 = m.z * m.z;
    let t2 = (1.0 - c2) / c2;
    let x = a * a + t2;
    a * a / (std::f64::consts::PI * c2 * c2 * x * x)
}

/// Smith Λ for GGX (Heitz 2014 eq. 72), f64.
fn lambda(w: DVec3, a: f64) -> f64 {
    let c2 = w.z * w.z;
    let t2 = (1.0 - c2) / c2;
    0.5 * ((1.0 + a * a * t2).sqrt() - 1.0)
}

fn g2(wo: DVec3, wi: DVec3, a: f64) -> f64 {
    1.0 / (1.0 + lambda(wo, a) + lambda(wi, a))
}

fn schlick(f0: f64, f90: f64, c: f64) -> f64 {
    f0 + (f90 - f0) * (1.0 - c.abs()).powi(5)
}

fn fresnel_exact(cos_i: f64, eta: f64) -> f64 {
    let s2 = (1.0 - cos_i * cos_i) / (eta * eta);
    if s2 >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - s2).sqrt();
    let rs = (cos_i - eta * ct) / (cos_i + eta * ct);
    let rp = (eta * cos_i - ct) / (eta * cos_i + ct);
    0.5 * (rs * rs + rp * rp)
}

/// Directional albedo of the GGX layer for F ≡ (F0, F90) Schlick at μ, by a
/// product Gauss–Legendre-free midpoint quadrature of ∫ f cos dω in
/// (θi = π/2·s², φ) — independent of the crate's VNDF-based table.
fn layer_albedo_ref(f0: f64, f90: f64, mu: f64, a: f64) -> f64 {
    layer_albedo_ref_n(f0, f90, mu, a, 600, 300)
}

fn layer_albedo_ref_n(f0: f64, f90: f64, mu: f64, a: f64, nt: usize, np: usize) -> f64 {
    let wo = DVec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let mut s = 0.0;
    for i in 0..nt {
        let t = (i as f64 + 0.5) / nt as f64;
        // A plain θ grid: accurate to ~1e-5 for α ≥ 0.06 and μ ≥ 0.1.
        let th = std::f64::consts::FRAC_PI_2 * t;
        let dth = std::f64::consts::FRAC_PI_2 / nt as f64;
        for j in 0..np {
            // φ symmetric: integrate [0, π] and double.
            let ph = std::f64::consts::PI * (j as f64 + 0.5) / np as f64;
            let wi = DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
            let h = (wo + wi).normalize();
            let f = schlick(f0, f90, wo.dot(h)) * ggx_d(h, a) * g2(wo, wi, a) / (4.0 * wo.z);
            s += f * th.sin() * dth * (std::f64::consts::PI / np as f64) * 2.0;
        }
    }
    s
}

/// f64 reference of the metallic-roughness BSDF's reflection (both z > 0),
/// given the crate's E(μ) and E_avg (checked separately against
/// [`layer_albedo_ref`]).
fn mr_reference(p: &MetallicRoughness, wo: Vec3, wi: Vec3) -> DVec3 {
    let (o, i) = (d64(wo), d64(wi));
    let a = f64::from(p.roughness).powi(2).clamp(1e-3, 1.0);
    let h = (o + i).normalize();
    let spec = ggx_d(h, a) * g2(o, i, a) / (4.0 * o.z * i.z);
    let m = f64::from(p.metallic);
    let t = f64::from(p.transmission);
    let base = d64(p.base);
    let c = o.dot(h);
    let metal = DVec3::new(
        schlick(base.x, 1.0, c),
        schlick(base.y, 1.0, c),
        schlick(base.z, 1.0, c),
    ) * spec;
    let eta = f64::from(p.eta);
    let f0i = ((eta - 1.0) / (eta + 1.0)).powi(2);
    let sc = d64(p.specular_color);
    let sf = f64::from(p.specular);
    let f0 = (sc * f0i).min(DVec3::ONE) * sf;
    let (f0f, f90) = (f0.as_vec3(), p.specular);
    let alpha = (a as f32).max(1e-3);
    let eo = d64(albedo::specular_albedo(f0f, f90, wo.z, alpha));
    let ei = d64(albedo::specular_albedo(f0f, f90, wi.z, alpha));
    let ea = d64(albedo::specular_albedo_average(f0f, f90, alpha));
    let layer = DVec3::new(
        schlick(f0.x, sf, c),
        schlick(f0.y, sf, c),
        schlick(f0.z, sf, c),
    ) * spec
        + base / std::f64::consts::PI * (DVec3::ONE - eo) * (DVec3::ONE - ei) / (DVec3::ONE - ea);
    let mut f = m * metal + (1.0 - m) * (1.0 - t) * layer;
    if t > 0.0 {
        f += (1.0 - m) * t * DVec3::splat(fresnel_exact(c, eta) * spec);
    }
    f
}

/// f64 reference of the rough dielectric's transmission (wo.z > 0 > wi.z),
/// Walter et al. 2007 eq. 21 with the 1/η² radiance scaling.
fn rough_transmission_reference(wo: Vec3, wi: Vec3, eta: f64, a: f64) -> f64 {
    let (o, i) = (d64(wo), d64(wi));
    let mut h = -(o + i * eta).normalize();
    if h.z < 0.0 {
        h = -h;
    }
    if o.dot(h) <= 0.0 || i.dot(h) >= 0.0 {
        return 0.0;
    }
    let f = fresnel_exact(o.dot(h), eta);
    let den = o.dot(h) + eta * i.dot(h);
    (1.0 - f) * ggx_d(h, a) * g2(o, i, a) * (o.dot(h) * i.dot(h)).abs()
        / (o.z * i.z).abs()
        / (den * den)
}

// ---------- settings ----------

fn mr(
    base: Rgb,
    metallic: f32,
    roughness: f32,
    eta: f32,
    specular: f32,
    transmission: f32,
) -> MetallicRoughness {
    MetallicRoughness {
        base,
        metallic,
        roughness,
        eta,
        specular,
        specular_color: Rgb::ONE,
        transmission,
    }
}

/// The settings of the statistical tests: (metallic, roughness, ior,
/// specular, transmission), all four lobes and their mixtures.
fn settings() -> Vec<MetallicRoughness> {
    let base = Rgb::new(0.8, 0.5, 0.2);
    let mut v = Vec::new();
    for &rough in &[0.5f32, 0.75, 1.0] {
        for &(m, ior, spec, t) in &[
            (0.0f32, 1.5f32, 1.0f32, 0.0f32),
            (1.0, 1.5, 1.0, 0.0),
            (0.5, 1.5, 1.0, 0.0),
            (0.0, 2.4, 0.5, 0.0),
            (0.3, 1.33, 1.0, 0.5),
            (0.0, 1.5, 1.0, 1.0),
        ] {
            v.push(mr(base, m, rough, ior, spec, t));
        }
    }
    v
}

const WO_CHI2: [f32; 4] = [1.0, 0.7, 0.3, 0.05];

fn n_chi2_tests() -> usize {
    settings().len() * WO_CHI2.len() * 2 + 3 * 4 * 2
}

fn level() -> f64 {
    sidak_alpha(0.01, n_chi2_tests())
}

fn flip(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

// ---------- the table ----------

#[test]
fn albedo_table_matches_independent_quadrature() {
    let mut worst = 0.0f64;
    for &r in &[0.25f64, 0.4, 0.55, 0.7, 0.85, 1.0] {
        let a = r * r;
        for &mu in &[0.12f64, 0.2, 0.35, 0.5, 0.77, 1.0] {
            let (e1, ew) = albedo::albedo_terms(mu as f32, a as f32);
            let r1 = layer_albedo_ref(1.0, 1.0, mu, a);
            let cond = Bsdf::Conductor {
                f0: Rgb::ONE,
                alpha: a as f32,
            };
            for &(nt, np) in &[(768usize, 256usize), (2048, 1024)] {
                let wo = dir(mu as f32, 0.0);
                let e = integrate_about(
                    Vec3::new(-wo.x, -wo.y, wo.z),
                    |wi| f64::from(cond.eval(wo, wi).x) * f64::from(wi.z.abs()),
                    nt,
                    np,
                );
                eprintln!("crate eval integral {e}");
            }

            let rw = layer_albedo_ref(0.0, 1.0, mu, a);
            let err = (f64::from(e1) - r1).abs().max((f64::from(ew) - rw).abs());
            worst = worst.max(err);
            assert!(
                err < 3e-3,
                "E(μ={mu}, α={a}): table ({e1}, {ew}) vs reference ({r1}, {rw})"
            );
        }
    }
    eprintln!("largest table error {worst:.2e}");
}

// ---------- eval against the references ----------

#[test]
fn eval_matches_f64_reference() {
    let mut rng = Pcg32::new(3, 4);
    let mut all = settings();
    all.push(MetallicRoughness {
        specular_color: Rgb::new(2.0, 0.5, 1.0),
        ..mr(Rgb::new(0.2, 0.9, 0.4), 0.2, 0.4, 1.7, 0.8, 0.0)
    });
    for p in all {
        let b = Bsdf::MetallicRoughness(p);
        for _ in 0..300 {
            let wo = lumis_sampling::warp::square_to_cosine_hemisphere(rng.next_2d());
            let wi = lumis_sampling::warp::square_to_uniform_hemisphere(rng.next_2d());
            if wo.z < 1e-2 || wi.z < 1e-2 {
                continue;
            }
            let got = d64(b.eval(wo, wi));
            let want = mr_reference(&p, wo, wi);
            let err = (got - want).abs().max_element();
            assert!(
                err <= 2e-3 * want.max_element().max(1e-2),
                "{p:?} wo={wo} wi={wi}: {got} vs {want}"
            );
            // Two-sided.
            let got_below = d64(b.eval(flip(wo), flip(wi)));
            if p.transmission == 0.0 {
                assert!((got_below - got).abs().max_element() <= 1e-6 * got.max_element());
            }
            // Transmission side.
            if p.transmission > 0.0 {
                let wt = flip(wi);
                let got = f64::from(b.eval(wo, wt).x);
                let a = f64::from(p.roughness).powi(2);
                let want = (1.0 - f64::from(p.metallic))
                    * f64::from(p.transmission)
                    * rough_transmission_reference(wo, wt, f64::from(p.eta), a);
                assert!(
                    (got - want).abs() <= 2e-3 * want.max(1e-2),
                    "{p:?} transmission wo={wo} wi={wt}: {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn specular_zero_is_exactly_lambertian() {
    let albedo = Rgb::new(0.7, 0.3, 0.1);
    let p = Bsdf::MetallicRoughness(mr(albedo, 0.0, 0.6, 1.5, 0.0, 0.0));
    let d = Bsdf::Diffuse { albedo };
    let mut rng = Pcg32::new(9, 9);
    for _ in 0..2000 {
        let wo = lumis_sampling::warp::square_to_uniform_sphere(rng.next_2d());
        let wi = lumis_sampling::warp::square_to_uniform_sphere(rng.next_2d());
        assert_eq!(p.eval(wo, wi), d.eval(wo, wi));
        assert_eq!(p.pdf(wo, wi), d.pdf(wo, wi));
        let (uc, u) = (rng.next_f32(), rng.next_2d());
        let (a, b) = (p.sample(wo, uc, u), d.sample(wo, uc, u));
        match (a, b) {
            (Some(a), Some(b)) => {
                assert_eq!(a.wi, b.wi);
                assert_eq!(a.pdf, b.pdf);
                assert!((a.weight - b.weight).abs().max_element() <= 1e-6);
            }
            (None, None) => {}
            (a, b) => panic!("{a:?} vs {b:?}"),
        }
    }
}

// ---------- chi-square ----------

/// Chi-square of the reflected directions (upper side of `wo`) and of the
/// transmitted ones (lower side, broad lobes only), each through the √z map
/// of `hemi_to_sphere` (lobes that do not vanish at the horizon stay
/// testable). Delta samples and samples on the other side count as missing
/// mass.
fn chi2_both_sides(b: &Bsdf, wo: Vec3, seed: u64) -> Vec<Chi2Outcome> {
    let up = wo.z > 0.0;
    let s = |w: Vec3| if up { w } else { flip(w) };
    let grid = |seed| SphereChi2 {
        res_cos: 16,
        res_phi: 32,
        samples: 100_000,
        seed,
    };
    let mut out = vec![sphere_chi2(
        grid(seed),
        |rng| {
            draw(b, wo, rng)
                .filter(|x| !x.is_delta)
                .and_then(|x| hemi_to_sphere(s(x.wi)))
        },
        |wp| match sphere_to_hemi(wp) {
            Some((w, jac)) => f64::from(b.pdf(wo, s(w))) * jac,
            None => 0.0,
        },
    )];
    let Bsdf::MetallicRoughness(p) = *b else {
        return out;
    };
    if !p.has_transmission() || p.is_delta() {
        return out;
    }
    // The transmitted lobe is narrower than the reflected one by about
    // (η − 1)/η: test it in the space of its microfacet normal stretched by
    // 1/α (the transmission analogue of `common::Stretch`):
    // v = normalize(wm.x/α, wm.y/α, wm.z), wm = ±normalize(η wi + wo)
    // (Walter et al. 2007), p_v = p_wi · |dωi/dωm| · |dωm/dωv| with
    // |dωi/dωm| = (η wi·wm + wo·wm)² / (η² |wi·wm|), |dωm/dωv| = α²/|M⁻¹v|³.
    let a = p.roughness * p.roughness;
    let eta = if up { p.eta } else { 1.0 / p.eta };
    let wo_u = s(wo);
    out.push(sphere_chi2(
        SphereChi2 {
            res_cos: 32,
            res_phi: 64,
            samples: 200_000,
            seed: seed + 7,
        },
        |rng| {
            let x = draw(b, wo, rng).filter(|x| !x.is_delta && x.wi.z * wo.z < 0.0)?;
            let wi = s(x.wi);
            let mut wm = (wi * eta + wo_u).normalize();
            if wm.z < 0.0 {
                wm = -wm;
            }
            hemi_to_sphere(Vec3::new(wm.x / a, wm.y / a, wm.z).normalize())
        },
        |wp| {
            let Some((v, jac)) = sphere_to_hemi(wp) else {
                return 0.0;
            };
            let q = Vec3::new(a * v.x, a * v.y, v.z);
            let len = f64::from(q.length());
            let wm = q.normalize();
            if wo_u.dot(wm) <= 0.0 {
                return 0.0;
            }
            let Some(wi) = lumis_materials::refract(wo_u, wm, eta) else {
                return 0.0;
            };
            if wi.z >= 0.0 {
                return 0.0;
            }
            let (dwi, dwo) = (f64::from(wi.dot(wm)), f64::from(wo_u.dot(wm)));
            let e = f64::from(eta);
            let jac_im = (e * dwi + dwo).powi(2) / (e * e * dwi.abs());
            let jac_mv = f64::from(a * a) / (len * len * len);
            f64::from(b.pdf(wo, s(wi))) * jac_im * jac_mv * jac
        },
    ));
    out
}

#[test]
fn mixed_bsdf_sampling_matches_pdf() {
    for (k, p) in settings().into_iter().enumerate() {
        let b = Bsdf::MetallicRoughness(p);
        for (w, &c) in WO_CHI2.iter().enumerate() {
            let wo = dir(c, 0.4 + w as f32);
            let wo = if k % 2 == 1 && p.transmission > 0.0 {
                flip(wo)
            } else {
                wo
            };
            let seed = 20_000 + 100 * k as u64 + 10 * w as u64;
            for out in chi2_both_sides(&b, wo, seed) {
                assert!(out.passes(level()), "{p:?} wo={wo}: {out}");
            }
        }
    }
}

/// The rough dielectric alone, entering and leaving, with total internal reflection.
#[test]
fn rough_dielectric_sampling_matches_pdf() {
    for (k, &(eta, rough)) in [(1.5f32, 0.5f32), (1.33, 0.8), (2.4, 0.6)]
        .iter()
        .enumerate()
    {
        let p = mr(Rgb::ONE, 0.0, rough, eta, 1.0, 1.0);
        let b = Bsdf::MetallicRoughness(p);
        for (w, wo) in [dir(0.9, 0.2), dir(0.2, 1.0)]
            .into_iter()
            .flat_map(|w| [w, flip(w)])
            .enumerate()
            .filter(|(w, _)| *w < 4)
        {
            let seed = 40_000 + 100 * k as u64 + 10 * w as u64;
            for out in chi2_both_sides(&b, wo, seed) {
                assert!(
                    out.passes(level()),
                    "rough dielectric η={eta} r={rough} wo={wo}: {out}"
                );
            }
        }
    }
}

#[test]
fn wrong_lobe_choice_is_rejected() {
    let p = mr(Rgb::new(0.8, 0.5, 0.2), 0.5, 0.5, 1.5, 1.0, 0.0);
    let b = Bsdf::MetallicRoughness(p);
    let wo = dir(0.7, 0.3);
    let out = sphere_chi2(
        SphereChi2 {
            res_cos: 16,
            res_phi: 32,
            samples: 100_000,
            seed: 5,
        },
        |rng| {
            let uc = rng.next_f32() * 0.8; // favours the first lobes
            b.sample(wo, uc, rng.next_2d())
                .and_then(|s| hemi_to_sphere(s.wi))
        },
        |wp| match sphere_to_hemi(wp) {
            Some((w, jac)) => f64::from(b.pdf(wo, w)) * jac,
            None => 0.0,
        },
    );
    assert!(!out.passes(level()), "wrong lobe choice accepted: {out}");
}

// ---------- energy, reciprocity, consistency ----------

/// Directional albedo as the mean sample weight (f·|cosθi|/pdf, delta
/// lobes included) and its standard error: jittered-stratified `u`, random
/// lobe choice `uc`. Unbiased whatever the lobe's width (the weights are
/// checked against `eval`/`pdf` elsewhere), where a quadrature cannot
/// resolve a near-delta lobe at grazing angles.
fn albedo_sampled(b: &Bsdf, wo: Vec3, rng: &mut Pcg32) -> (f64, f64) {
    const NU: usize = 128;
    const REP: usize = 4;
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    for _ in 0..REP {
        for i in 0..NU {
            for j in 0..NU {
                let r = rng.next_2d();
                let u = Vec2::new((i as f32 + r.x) / NU as f32, (j as f32 + r.y) / NU as f32);
                let w = b
                    .sample(wo, rng.next_f32(), u)
                    .map_or(0.0, |s| f64::from(s.weight.max_element()));
                sum += w;
                sum2 += w * w;
            }
        }
    }
    let n = (REP * NU * NU) as f64;
    let m = sum / n;
    (m, ((sum2 / n - m * m).max(0.0) / (n - 1.0)).sqrt())
}

#[test]
fn white_furnace_at_every_angle_and_roughness() {
    let mut worst = 0.0f64;
    let mut worst_se = 0.0f64;
    let mut worst_mean = 0.0f64;
    let mut rng = Pcg32::new(2024, 15);
    for &rough in &[
        0.0f32, 0.03, 0.05, 0.1, 0.15, 0.2, 0.35, 0.5, 0.7, 0.85, 1.0,
    ] {
        for (m, spec, ior) in [(0.0f32, 1.0f32, 1.5f32), (0.0, 1.0, 3.0), (0.5, 1.0, 1.5)] {
            let b = Bsdf::MetallicRoughness(mr(Rgb::ONE, m, rough, ior, spec, 0.0));
            for &c in &[1.0f32, 0.7, 0.4, 0.2, 0.1, 0.03, 5e-3, 1e-3, 3e-4] {
                let wo = dir(c, 0.5);
                let (e, se) = albedo_sampled(&b, wo, &mut rng);
                worst_se = worst_se.max(se);
                worst_mean = worst_mean.max(e);
                let e = e - 4.0 * se;
                worst = worst.max(e);
                assert!(
                    e <= 1.0 + 1e-3,
                    "albedo {e} (− 4 se) > 1 + 1e-3: roughness {rough} m {m} ior {ior} cosθo {c}"
                );
            }
        }
    }
    eprintln!(
        "largest albedo − 4 se {worst:.5}; largest se {worst_se:.2e}; largest mean {worst_mean:.5}"
    );
}

#[test]
fn eval_is_reciprocal_and_weights_consistent() {
    let mut rng = Pcg32::new(77, 1);
    for p in settings() {
        let b = Bsdf::MetallicRoughness(p);
        for wo in wo_set().into_iter().flat_map(|w| [w, flip(w)]) {
            for _ in 0..200 {
                let wi = lumis_sampling::warp::square_to_uniform_sphere(rng.next_2d());
                if p.transmission == 0.0 {
                    let (a, c) = (b.eval(wo, wi), b.eval(wi, wo));
                    assert!(
                        (a - c).abs().max_element() <= 1e-4 * a.max_element().max(1e-3),
                        "{p:?}: f({wo},{wi}) = {a} ≠ {c}"
                    );
                }
                let Some(s) = draw(&b, wo, &mut rng) else {
                    continue;
                };
                assert!(s.weight.is_finite() && s.pdf > 0.0);
                if s.is_delta {
                    continue;
                }
                let pdf = b.pdf(wo, s.wi);
                assert!((pdf - s.pdf).abs() <= 1e-3 * pdf, "{p:?}");
                let expect = b.eval(wo, s.wi) * s.wi.z.abs() / pdf;
                assert!(
                    (expect - s.weight).abs().max_element()
                        <= 1e-3 * expect.max_element().max(1e-3),
                    "{p:?}: weight {} vs {expect}",
                    s.weight
                );
            }
        }
    }
}

/// Rough transmission with the radiance scaling: η² f(wo→wi) for wo outside
/// equals f for the reversed pair seen from inside (f_t/η_t² is symmetric,
/// Veach 1997 §5.2), and the smooth limit keeps its delta lobes.
#[test]
fn rough_transmission_generalised_reciprocity_and_smooth_limit() {
    let mut rng = Pcg32::new(5, 5);
    for &eta in &[1.33f32, 1.5, 2.4] {
        for &a in &[0.05f32, 0.3, 1.0] {
            for _ in 0..300 {
                let wo = lumis_sampling::warp::square_to_cosine_hemisphere(rng.next_2d());
                let wi = flip(lumis_sampling::warp::square_to_cosine_hemisphere(
                    rng.next_2d(),
                ));
                // Outside → inside (η) vs inside → outside (1/η), mirrored
                // frame: f_rad(o→i) = f_W(o→i)/η², f_rad(i→o) = η² f_W(i→o),
                // and f_W(o→i)/η² = f_W(i→o) (Veach 1997, eq. 5.12).
                let f1 = rough_dielectric::eval(wo, wi, eta, a);
                let f2 = rough_dielectric::eval(flip(wi), flip(wo), 1.0 / eta, a) / (eta * eta);
                assert!(
                    (f1 - f2).abs() <= 1e-3 * f1.max(1e-3),
                    "η={eta} α={a}: {f1} vs {f2}"
                );
            }
        }
    }
    let glass = Bsdf::MetallicRoughness(mr(Rgb::ONE, 0.0, 0.0, 1.5, 1.0, 1.0));
    assert!(glass.is_delta() && glass.has_transmission());
    let s = glass.sample(dir(0.8, 0.1), 0.99, Vec2::splat(0.5)).unwrap();
    assert!(s.is_delta && s.wi.z < 0.0);
}

/// The table's hemispherical averages are the integrals 2∫E(μ)μ dμ of its
/// own interpolant (what makes the layered base integrate to base·(1 − E)):
/// checked against a fine midpoint rule over the lookups, at every r node
/// and between nodes. (A repeated μ node once made them NaN.)
#[test]
fn albedo_averages_integrate_the_interpolant() {
    let n = 20000;
    for j in 0..2 * albedo::N_R {
        let a = (j as f32 / (2 * albedo::N_R - 2) as f32).powi(2).min(1.0);
        let (a1, aw) = albedo::average_terms(a);
        let (mut s1, mut sw) = (0.0f64, 0.0f64);
        for i in 0..n {
            let mu = (i as f64 + 0.5) / n as f64;
            let (e1, ew) = albedo::albedo_terms(mu as f32, a);
            s1 += 2.0 * f64::from(e1) * mu / n as f64;
            sw += 2.0 * f64::from(ew) * mu / n as f64;
        }
        assert!(a1.is_finite() && aw.is_finite(), "α {a}: {a1} {aw}");
        assert!(
            (f64::from(a1) - s1).abs() < 1e-4,
            "α {a}: E1_avg {a1} vs {s1}"
        );
        assert!(
            (f64::from(aw) - sw).abs() < 1e-4,
            "α {a}: Ew_avg {aw} vs {sw}"
        );
    }
}
