//! The descent's precomputed importance ([`QueryBounds::importance`]) against
//! the textbook form ([`LightBounds::importance`], pbrt-v4's
//! `LightBounds::Importance` written out): equal to rounding over random
//! bounds, cones and receivers, near, far and inside the bounds. The selection
//! probabilities the BVH reports are products of these, so a slip in the fast
//! form (a wrong bounding angle, a missing clamp) would bias NEE without this.

use glam::Vec3;
use lumis_lights::bvh::{LightBounds, QueryBounds};
use lumis_sampling::rng::Pcg32;

/// The same importance in f64, angles explicit (θ′ = max(0, θ_w − θ_o − θ_b),
/// θ′_i = max(0, θ_i − θ_b)): the ground truth both f32 forms round from.
fn importance_f64(b: &LightBounds, p: Vec3, n: Vec3) -> f64 {
    let d = |v: Vec3| [v.x as f64, v.y as f64, v.z as f64];
    let (lo, hi, p, n, w) = (d(b.lo), d(b.hi), d(p), d(n), d(b.w));
    let c: Vec<f64> = (0..3).map(|k| 0.5 * (lo[k] + hi[k])).collect();
    let diag2: f64 = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum();
    let v: Vec<f64> = (0..3).map(|k| p[k] - c[k]).collect();
    let dc2: f64 = v.iter().map(|x| x * x).sum();
    let d2 = dc2.max(0.25 * diag2);
    let len = dc2.sqrt();
    let wi: Vec<f64> = v.iter().map(|x| x / len).collect();
    let r2 = 0.25 * diag2;
    let theta_b = if dc2 <= r2 {
        std::f64::consts::PI
    } else {
        (r2 / dc2).sqrt().asin()
    };
    let dot = |a: &[f64], b: &[f64]| (0..3).map(|k| a[k] * b[k]).sum::<f64>();
    let mut cos_w = dot(&w, &wi);
    if b.two_sided {
        cos_w = cos_w.abs();
    }
    let theta_w = cos_w.clamp(-1.0, 1.0).acos();
    let theta_o = (b.cos_theta_o as f64).clamp(-1.0, 1.0).acos();
    let theta_p = (theta_w - theta_o - theta_b).max(0.0);
    let cos_p = theta_p.cos();
    if cos_p <= b.cos_theta_e as f64 {
        return 0.0;
    }
    let mut imp = b.phi as f64 * cos_p / d2;
    if n != [0.0; 3] {
        let theta_i = dot(&wi, &n).abs().clamp(0.0, 1.0).acos();
        imp *= (theta_i - theta_b).max(0.0).cos();
    }
    imp.max(0.0)
}

fn unit(rng: &mut Pcg32) -> Vec3 {
    loop {
        let v = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
        let l = v.length_squared();
        if l > 1e-4 && l <= 1.0 {
            return v / l.sqrt();
        }
    }
}

#[test]
fn query_importance_equals_the_reference_form() {
    let mut rng = Pcg32::new(0x1_4b0d, 3);
    let (mut both, mut zero) = (0, 0);
    for i in 0..200_000 {
        let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 4.0 - 2.0;
        let half = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
            * [0.0, 0.01, 0.3, 2.0][i % 4];
        let cos_o = [1.0, 0.9, 0.0, -1.0][(i / 4) % 4];
        let b = LightBounds {
            lo: c - half,
            hi: c + half,
            w: unit(&mut rng),
            phi: 0.1 + 10.0 * rng.next_f32(),
            cos_theta_o: cos_o,
            cos_theta_e: [0.0, 0.5, -1.0][(i / 16) % 3],
            two_sided: i % 2 == 0,
        };
        let scale = [0.01, 1.0, 30.0][(i / 48) % 3];
        let p = c + unit(&mut rng) * scale * rng.next_f32();
        let n = if i % 5 == 0 {
            Vec3::ZERO
        } else {
            unit(&mut rng)
        };
        let exact = importance_f64(&b, p, n);
        let reference = b.importance(p, n) as f64;
        let fast = QueryBounds::new(&b).importance(p, n) as f64;
        assert!(fast.is_finite() && fast >= 0.0);
        // The fast form is at least as close to the f64 value as the
        // textbook f32 form (which loses sin θ_b to cancellation far from
        // small bounds), to a few ulps of Φ/d²; zero exactly where the exact
        // value is (up to the cone test's rounding at its boundary).
        let d2 = p
            .distance_squared(b.centroid())
            .max((b.hi - b.lo).length() * 0.5);
        let bound = (b.phi / d2) as f64;
        let slack = 1e-5 * bound + 1e-4 * exact;
        assert!(
            (fast - exact).abs() <= (reference - exact).abs() + slack,
            "{b:?} at {p} n {n}: fast {fast}, textbook {reference}, exact {exact}"
        );
        if exact > 0.0 && fast > 0.0 {
            both += 1;
        } else {
            zero += 1;
        }
    }
    // Both regimes were exercised.
    assert!(
        both > 50_000 && zero > 5_000,
        "{both} positive, {zero} zero"
    );
}
