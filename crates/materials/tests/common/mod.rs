//! Helpers shared by the integration tests.
#![allow(dead_code)]

use glam::{Vec2, Vec3};
use lumis_materials::Bsdf;
use lumis_materials::microfacet;
use lumis_sampling::rng::Pcg32;

/// Unit direction from cosθ and φ.
pub fn dir(cos_theta: f32, phi: f32) -> Vec3 {
    let sin = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    Vec3::new(sin * phi.cos(), sin * phi.sin(), cos_theta)
}

/// The outgoing directions of the statistical tests: normal to grazing
/// (cosθ down to 1e-3), at varied azimuths.
pub const WO_COS: [f32; 6] = [1.0, 0.8, 0.5, 0.2, 0.05, 1e-3];

pub fn wo_set() -> Vec<Vec3> {
    WO_COS
        .iter()
        .enumerate()
        .map(|(k, &c)| dir(c, 0.3 + 1.1 * k as f32))
        .collect()
}

pub const ALPHAS: [f32; 6] = [0.01, 0.05, 0.1, 0.3, 0.6, 1.0];
pub const IORS: [f32; 3] = [1.33, 1.5, 2.4];

/// A change of variables that makes narrow GGX lobes testable on the
/// harness's (cosθ, φ) grid: wi ↦ wm = normalize(wo + wi) ↦
/// v = normalize(wm.x/s, wm.y/s, wm.z), the microfacet normal in the
/// configuration stretched by 1/s (s = α turns any GGX lobe into the α = 1
/// one). It is a bijection between the directions wi with wo·wm > 0 and
/// the upper hemisphere of v, so a sampler of wi is correct iff the induced
/// sampler of v matches the induced density
///   p_v(v) = p_wi(wi) · |dω_wi/dωm| · |dωm/dω_v|
///          = p_wi(wi) · 4 (wo·wm) · s² / |M⁻¹v|³,   M⁻¹v = (s v.x, s v.y, v.z),
/// (reflection Jacobian 4|wo·wm|, Walter et al. 2007; linear-transform Jacobian
/// |det M| / |M wm|³ with M = diag(1/s, 1/s, 1)).
#[derive(Clone, Copy, Debug)]
pub struct Stretch {
    pub wo: Vec3,
    pub s: f32,
}

impl Stretch {
    pub fn wi_to_v(self, wi: Vec3) -> Option<Vec3> {
        let wm = microfacet::half_vector(self.wo, wi)?;
        let v = Vec3::new(wm.x / self.s, wm.y / self.s, wm.z).normalize();
        v.is_finite().then_some(v)
    }

    /// (wi, Jacobian |dω_wi/dω_v|) for a v of the upper hemisphere, or None
    /// where v corresponds to no reachable wi.
    pub fn v_to_wi(self, v: Vec3) -> Option<(Vec3, f64)> {
        if v.z <= 0.0 {
            return None;
        }
        let q = Vec3::new(self.s * v.x, self.s * v.y, v.z);
        let len = f64::from(q.length());
        let wm = q.normalize();
        let dot = self.wo.dot(wm);
        if dot <= 0.0 {
            return None;
        }
        let wi = (2.0 * dot * wm - self.wo).normalize();
        let s = f64::from(self.s);
        Some((wi, 4.0 * f64::from(dot) * s * s / (len * len * len)))
    }

    pub fn pdf_v(self, pdf_wi: impl Fn(Vec3) -> f64, v: Vec3) -> f64 {
        match self.v_to_wi(v) {
            Some((wi, jac)) => pdf_wi(wi) * jac,
            None => 0.0,
        }
    }
}

/// A second change of variables for densities on the upper hemisphere that do
/// not vanish at the horizon (microfacet lobes at grazing incidence, samplers
/// that discard directions below the surface): (z, φ) ↦ (z′ = 2√z − 1, φ)
/// maps the upper hemisphere onto the whole sphere with dω′ = dω/√z, so the
/// density becomes p′ = p·√z, which goes to 0 continuously at the horizon
/// (z′ = −1). The harness's Simpson nodes on cell boundaries then never sit on
/// a discontinuity.
pub fn hemi_to_sphere(w: Vec3) -> Option<Vec3> {
    if w.z.is_nan() || w.z <= 0.0 {
        return None;
    }
    let z = w.z.min(1.0);
    let zp = 2.0 * z.sqrt() - 1.0;
    let sin_p = (1.0 - zp * zp).max(0.0).sqrt();
    let xy = glam::Vec2::new(w.x, w.y);
    let len = xy.length();
    let (c, s) = if len > 0.0 {
        (w.x / len, w.y / len)
    } else {
        (1.0, 0.0)
    };
    Some(Vec3::new(sin_p * c, sin_p * s, zp))
}

/// Inverse of [`hemi_to_sphere`] with the Jacobian factor √z = |dω/dω′|.
pub fn sphere_to_hemi(wp: Vec3) -> Option<(Vec3, f64)> {
    let t = 0.5 * (f64::from(wp.z) + 1.0); // = √z
    if t <= 0.0 {
        return None;
    }
    let z = t * t;
    let sin = (1.0 - z * z).max(0.0).sqrt();
    let xy = glam::Vec2::new(wp.x, wp.y);
    let len = xy.length();
    let (c, s) = if len > 0.0 {
        (wp.x / len, wp.y / len)
    } else {
        (1.0, 0.0)
    };
    Some((
        Vec3::new(
            (sin * f64::from(c)) as f32,
            (sin * f64::from(s)) as f32,
            z as f32,
        ),
        t,
    ))
}

/// Draws a BSDF sample with fresh uniforms from `rng`.
pub fn draw(bsdf: &Bsdf, wo: Vec3, rng: &mut Pcg32) -> Option<lumis_materials::BsdfSample> {
    let uc = rng.next_f32();
    let u = rng.next_2d();
    bsdf.sample(wo, uc, u)
}

/// Midpoint quadrature of ∫ f dω over the sphere in (θ, φ) about the pole
/// `axis`, with θ = π t² so that cells are fine near the pole (where narrow
/// lobes are put). dω = sinθ · 2πt dt dφ.
pub fn integrate_about(axis: Vec3, f: impl Fn(Vec3) -> f64, nt: usize, nphi: usize) -> f64 {
    let frame = lumis_sampling::frame::Frame::from_normal(axis);
    let mut sum = 0.0f64;
    let dt = 1.0 / nt as f64;
    let dphi = std::f64::consts::TAU / nphi as f64;
    for i in 0..nt {
        let t = (i as f64 + 0.5) * dt;
        let theta = std::f64::consts::PI * t * t;
        let jac = theta.sin() * 2.0 * std::f64::consts::PI * t * dt * dphi;
        for j in 0..nphi {
            let phi = (j as f64 + 0.5) * dphi;
            let local = Vec3::new(
                (theta.sin() * phi.cos()) as f32,
                (theta.sin() * phi.sin()) as f32,
                theta.cos() as f32,
            );
            sum += f(frame.to_world(local)) * jac;
        }
    }
    sum
}

pub fn u2(rng: &mut Pcg32) -> Vec2 {
    rng.next_2d()
}
