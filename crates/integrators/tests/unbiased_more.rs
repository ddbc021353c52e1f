//! The three estimators converge to the same image on the remaining scenes:
//! `veach-mis` (tiny bright spheres seen in glossy plates), `default` (rough
//! gold and glass spheres in a Cornell box) and `many-lights` (300 small
//! emitters over four decades of radiance).
//!
//! Method: the block statistic of `unbiased.rs`. For each estimator, `RUNS`
//! independent renders (fixed seeds) of a 32×32 image; every 8×8 block and
//! colour channel gives one value per run. Each estimator (bsdf, nee and mis,
//! each from its own seeds) is compared with a high-spp MIS reference by
//! t = (m − m_ref)/√(se² + se_ref²), the standard errors estimated from the
//! runs. Under "both unbiased" t is approximately Student-t with at least
//! RUNS − 1 degrees of freedom (Welch–Satterthwaite never gives fewer), so
//! the t quantile with RUNS − 1 dof is conservative. The level α = 1e-3 is
//! for the whole file's family, Šidák-corrected over every comparison
//! (scenes × estimators × blocks × channels, plus the bias-rejection
//! comparisons).
//!
//! Heavy tails: BSDF sampling finds the r = 0.033 sphere of `veach-mis` (and
//! the 300 tiny lamps of `many-lights`) only rarely, with a large weight; a
//! run mean over too few samples is then skewed (usually too low, with a
//! too small standard error) and the t statistic is not t-distributed. Each
//! estimator therefore gets its own sample count, large enough that a block
//! of one run holds many such hits (BSDF sampling is also the cheapest per
//! sample); the MIS reference, the least noisy estimator on these scenes,
//! gets 2–4× the samples of the MIS runs compared with it.
//!
//! Power: on every scene a deliberately wrong estimator (the hidden `Bias`
//! knob of the `bias-injection` feature) is rendered the same way and must
//! be rejected by the very same comparison and threshold.
//!
//! Margins (checked with three different seed sets while choosing the
//! sample counts): the correct estimators gave max |t| ≤ 4.1 against a
//! critical value of 7.50, the biased variants max |t| ≥ 9.5.

mod common;

use common::*;
use lumis_integrators::{Bias, IntegratorKind, RenderSettings};
use lumis_scene::Scene;
use statrs::distribution::{ContinuousCDF, StudentsT};

const SIZE: u32 = 32;
const BLOCK: u32 = 8;
const BLOCKS: usize = ((SIZE / BLOCK) * (SIZE / BLOCK)) as usize;
const RUNS: u64 = 16;
const MAX_DEPTH: u32 = 6;
/// Family-wise significance level of the whole file.
const ALPHA: f64 = 1e-3;
/// Scenes in the family.
const SCENES: usize = 3;
/// Comparisons in the family, each over blocks × channels: per scene, the
/// estimators against the reference (three, but only two on `veach-mis`:
/// see [`Spp::nee`]) plus one biased variant against the reference.
const FAMILY: usize = (SCENES * (3 + 1) - 1) * BLOCKS * 3;

fn critical_t() -> f64 {
    let per_test = 1.0 - (1.0 - ALPHA).powf(1.0 / FAMILY as f64);
    let t = StudentsT::new(0.0, 1.0, (RUNS - 1) as f64).unwrap();
    t.inverse_cdf(1.0 - per_test / 2.0)
}

/// Samples per pixel of one run, per scene and estimator.
#[derive(Clone, Copy, Debug)]
struct Spp {
    bsdf: u32,
    /// `None`: not compared. On `veach-mis` NEE finds the reflection of the
    /// r = 0.9 sphere in the α = 0.005 plate only when a light sample lands
    /// in the plate's ~0.01 rad lobe (of order 1 in 10³ light samples there,
    /// with a weight of order 10³): Veach's own example of the strategy
    /// failing. Its run means over those blocks are far from normal at any
    /// spp this file can afford: measured |t| = 13.6 at 64 spp (16 runs,
    /// 32×32), while at 1024 spp (8 runs, 64×64) the same region agrees
    /// (|t| ≤ 3.6) with standard errors 10–1000× those of MIS. NEE is
    /// compared here on the other two scenes and on six more in `unbiased.rs`.
    nee: Option<u32>,
    mis: u32,
    reference: u32,
}

impl Spp {
    fn of(&self, kind: IntegratorKind) -> Option<u32> {
        match kind {
            IntegratorKind::Bsdf => Some(self.bsdf),
            IntegratorKind::Nee => self.nee,
            IntegratorKind::Mis => Some(self.mis),
        }
    }
}

/// `RUNS` renders with fixed seeds; `stream` separates the renders of one
/// scene (reference, each estimator, the biased variant).
fn runs(
    scene: &Scene,
    kind: IntegratorKind,
    spp: u32,
    bias: Bias,
    stream: u64,
) -> Vec<Vec<[f64; 3]>> {
    (1..=RUNS)
        .map(|run| {
            let seed = stream * 104_729 + run * 7919;
            let s = RenderSettings {
                threads: 0,
                ..settings(kind, SIZE, MAX_DEPTH, seed)
            };
            let img = render_with(scene, s, spp, |r| r.set_bias(bias));
            assert_finite(&img, "unbiasedness render");
            block_means(&img, BLOCK)
        })
        .collect()
}

/// Checks the three estimators against the reference, then that `wrong`
/// (an estimator with a bias) is rejected.
fn check_scene(name: &str, spp: Spp, wrong: (IntegratorKind, Bias)) {
    let Some(scene) = load_generated(name) else {
        return;
    };
    let crit = critical_t();
    let start = std::time::Instant::now();
    let reference = runs(&scene, IntegratorKind::Mis, spp.reference, Bias::None, 0);
    for (k, kind) in IntegratorKind::ALL.into_iter().enumerate() {
        let Some(n) = spp.of(kind) else {
            println!("{name}: {kind} not compared (see `Spp::nee`)");
            continue;
        };
        let est = runs(&scene, kind, n, Bias::None, 1 + k as u64);
        let (t, b, c) = max_block_t(&block_stats(&est), &block_stats(&reference), 1.0);
        println!(
            "{name}: {kind} ({n} spp) vs mis reference ({} spp): max |t| = {t:.2} at block {b} channel {c} (critical {crit:.2})",
            spp.reference
        );
        assert!(
            t < crit,
            "{name}: {kind} disagrees with the reference (max |t| = {t:.2} ≥ {crit:.2})"
        );
    }
    let (kind, bias) = wrong;
    let n = spp.of(kind).expect("the biased estimator is compared");
    let est = runs(&scene, kind, n, bias, 9);
    let (t, b, c) = max_block_t(&block_stats(&est), &block_stats(&reference), 1.0);
    println!("{name}: {kind} with {bias:?}: max |t| = {t:.2} at block {b} channel {c}");
    assert!(
        t >= crit,
        "{name}: {bias:?} was not detected (max |t| = {t:.2} < {crit:.2})"
    );
    println!("{name}: {:.1} s", start.elapsed().as_secs_f64());
}

#[test]
fn veach_mis_estimators_agree_and_bias_is_rejected() {
    check_scene(
        "veach-mis",
        Spp {
            bsdf: 256,
            nee: None,
            mis: 64,
            reference: 256,
        },
        (IntegratorKind::Mis, Bias::MisUnweightedEmitterHit),
    );
}

#[test]
fn default_estimators_agree_and_bias_is_rejected() {
    check_scene(
        "default",
        Spp {
            bsdf: 64,
            nee: Some(32),
            mis: 32,
            reference: 128,
        },
        (IntegratorKind::Nee, Bias::NeeDoubleCountEmission),
    );
}

#[test]
fn many_lights_estimators_agree_and_bias_is_rejected() {
    check_scene(
        "many-lights",
        Spp {
            bsdf: 256,
            nee: Some(32),
            mis: 32,
            reference: 128,
        },
        (IntegratorKind::Nee, Bias::NeeForgetLightPdf),
    );
}
