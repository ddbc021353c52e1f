//! What to render and for how long: [`IntegratorKind`], [`RenderSettings`], [`Budget`].

use std::fmt;
use std::str::FromStr;
use std::time::Duration;

pub use lumis_lights::LightOptions;
use lumis_sampling::sampler::SamplerKind;

/// `max_depth` value meaning "no limit": paths end by Russian roulette only
/// (and by [`SAFETY_DEPTH_CAP`]).
pub const UNBOUNDED_DEPTH: u32 = u32::MAX;

/// Hard limit on the number of path segments, whatever `max_depth` says.
///
/// Russian roulette ends every path of a physically plausible scene (albedo
/// < 1) with probability 1; this cap only stops the pathological ones that
/// never end (a closed enclosure of albedo exactly 1, whose radiance is
/// infinite anyway). Its bias is the throughput left after 65 536 bounces.
pub const SAFETY_DEPTH_CAP: u32 = 65_536;

/// Default [`RenderSettings::rr_depth`]: Russian roulette from the third
/// vertex on, under the [`DEFAULT_RR_THRESHOLD`] rule (Mitsuba 3 starts at 5).
pub const DEFAULT_RR_DEPTH: u32 = 3;

/// Default [`RenderSettings::rr_threshold`] `T`: a path survives a vertex
/// with probability `q = min(1, max(β·η²) / T)` (β the throughput, η² the
/// refractions' radiance scaling undone, as pbrt-v4's `etaScale`), and a
/// survivor's β is divided by `q`. So only a path whose throughput has
/// fallen below `T` is at risk, and a survivor continues with throughput
/// `T`. `T` = 1 is the classic rule (pbrt-v4, Mitsuba 3), lumis's before.
///
/// The classic rule roulettes a path as soon as its throughput dips below
/// 1, which in a closed room is at every bounce, although each bounce still
/// carries a good share of the image. Measured on the eight generated scenes
/// (128², 64 spp, depth 8, MIS, Sobol, seeds 1–6, against the committed
/// references; cost = trimmed relMSE × rays traced, relative to the classic
/// rule from the third vertex), `T` = ½ from the third vertex costs 0.74× on
/// the default scene, 0.79× on the small-light box, 0.85× on the glass box,
/// 0.87× under the huge lamp, 0.90× on the large light, 0.97–0.99× under
/// the sun and with 300 lights and 1.00× on Veach's scene: 0.88× on average,
/// no scene more.
///
/// Starting earlier pays more where the camera sees dark surfaces (from the
/// first hit: 0.66× on Veach's scene, 0.84× on average), but it roulettes
/// the short paths by which BSDF sampling finds a light, whose rare hits on
/// a small light then weigh up to `T/β` times more: on Veach's scene the
/// BSDF estimator's untrimmed relMSE rose 1.6× at equal samples, and the
/// render check's bias test on it rejected 6 and 10 of 64 blocks (starts 1
/// and 2) where the third vertex gives 5, as the classic rule does (the
/// bound is 5: that check is already at its edge there). Other thresholds
/// from the first hit: `T` = 0.35, 0.83× on average but 1.03× with 300
/// lights; ¼, 0.85× (1.08×); 0.7, 0.90× (1.14× under the huge lamp). The
/// classic rule from the fifth vertex (Mitsuba's) costs 1.00× on average
/// and up to 1.25× (the glass box).
pub const DEFAULT_RR_THRESHOLD: f32 = 0.5;

/// The estimator: which strategy completes a path.
///
/// All three estimate the same image (they are unbiased); they differ in noise.
///
/// ```
/// use lumis_integrators::IntegratorKind;
/// let k: IntegratorKind = "NEE".parse().unwrap();
/// assert_eq!(k, IntegratorKind::Nee);
/// assert_eq!(k.to_string(), "nee");
/// assert!("bdpt".parse::<IntegratorKind>().is_err());
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum IntegratorKind {
    /// Sample the BSDF at every vertex; emission counts whenever a ray hits an emitter.
    Bsdf,
    /// Next event estimation: one light sample per non-delta vertex; emission
    /// hit by a ray counts only after the camera or a delta bounce.
    Nee,
    /// Both strategies at every non-delta vertex, combined by the power heuristic.
    #[default]
    Mis,
}

impl IntegratorKind {
    /// The three kinds, in the order bsdf, nee, mis.
    pub const ALL: [IntegratorKind; 3] = [
        IntegratorKind::Bsdf,
        IntegratorKind::Nee,
        IntegratorKind::Mis,
    ];

    /// Lower-case name, as accepted by [`FromStr`] and printed by [`fmt::Display`].
    pub const fn name(self) -> &'static str {
        match self {
            IntegratorKind::Bsdf => "bsdf",
            IntegratorKind::Nee => "nee",
            IntegratorKind::Mis => "mis",
        }
    }
}

impl fmt::Display for IntegratorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An integrator name that is not `bsdf`, `nee` or `mis`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown integrator {0:?} (expected \"bsdf\", \"nee\" or \"mis\")")]
pub struct ParseIntegratorError(pub String);

impl FromStr for IntegratorKind {
    type Err = ParseIntegratorError;

    /// Case-insensitive, surrounding white space ignored.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        IntegratorKind::ALL
            .into_iter()
            .find(|k| t.eq_ignore_ascii_case(k.name()))
            .ok_or_else(|| ParseIntegratorError(s.to_owned()))
    }
}

/// Everything that determines the image, plus the thread count (which does not).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// The estimator.
    pub integrator: IntegratorKind,
    /// Image width in pixels (≥ 1).
    pub width: u32,
    /// Image height in pixels (≥ 1).
    pub height: u32,
    /// Maximum number of path segments counted from the camera (SCENES.md,
    /// Mitsuba 3's `max_depth`): 1 = only emitters seen directly, 2 = plus
    /// direct lighting, …; 0 renders black; [`UNBOUNDED_DEPTH`] = no limit.
    pub max_depth: u32,
    /// Seed of all random streams.
    pub seed: u64,
    /// Worker threads of the renderer's own pool; 0 = all cores. The image
    /// does not depend on it (bit for bit).
    pub threads: usize,
    /// Light sampling and selection (`--light-sampling`, `--light-selection`);
    /// [`LightOptions::SEED`] is the seed's method.
    pub light: LightOptions,
    /// Where the path loop's uniform numbers come from (default: Sobol).
    pub sampler: SamplerKind,
    /// Russian roulette starts on the vertex that ends path segment
    /// `rr_depth` (the camera ray's hit ends segment 1), counted as Mitsuba
    /// 3's `rr_depth` is: 1 = from the first hit on; a value at or past
    /// `max_depth` turns it off for bounded paths (0 acts as 1). Default
    /// [`DEFAULT_RR_DEPTH`]. It changes the noise, not the expected image.
    pub rr_depth: u32,
    /// Russian roulette's throughput threshold `T` in (0, 1]: survival
    /// probability `min(1, max(β·η²) / T)` (see [`DEFAULT_RR_THRESHOLD`]);
    /// 1 is the classic rule. `rr_depth` 5 with `rr_threshold` 1 is Mitsuba
    /// 3's roulette (but for its 0.95 cap on survival). It changes the
    /// noise, not the expected image.
    pub rr_threshold: f32,
}

impl Default for RenderSettings {
    /// MIS, 512×512, `max_depth` 8, seed 0, all cores, Sobol sampler,
    /// roulette from the third vertex below throughput ½.
    fn default() -> Self {
        Self {
            integrator: IntegratorKind::Mis,
            width: 512,
            height: 512,
            max_depth: 8,
            seed: 0,
            threads: 0,
            light: LightOptions::default(),
            sampler: SamplerKind::Sobol,
            rr_depth: DEFAULT_RR_DEPTH,
            rr_threshold: DEFAULT_RR_THRESHOLD,
        }
    }
}

/// When [`render`](crate::render) stops. Every budget ends on a whole pass
/// (one sample per pixel over the whole image).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// Exactly this many samples per pixel (passes).
    Spp(u32),
    /// Stop after the pass during which this much time has run out (at least one pass).
    Time(Duration),
    /// Average rays per pixel, all kinds (camera + extension + shadow): keep
    /// rendering passes until total rays / (width·height) ≥ this (at least one pass).
    RayBudget(f64),
}

/// Deliberately wrong estimator variants, for the statistical tests only:
/// they prove that the tests can fail.
#[doc(hidden)]
#[cfg(feature = "bias-injection")]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Bias {
    /// The correct estimators.
    #[default]
    None,
    /// NEE also adds emission hit after a non-delta bounce: direct light counted twice.
    NeeDoubleCountEmission,
    /// NEE forgets to divide the light sample by its area density.
    NeeForgetLightPdf,
    /// MIS gives emission hit by a BSDF-sampled ray weight 1 (forgets the
    /// power heuristic there), so the weights no longer sum to 1.
    MisUnweightedEmitterHit,
    /// Every light-sample (NEE) contribution times `1 + permille/1000`
    /// (the realistic small bug the power tests must catch at 2 %).
    ScaleLightSample {
        /// Excess in parts per thousand (20 = +2 %).
        permille: u32,
    },
    /// Every emission found by a BSDF-sampled ray (after a non-delta
    /// bounce) times `1 + permille/1000`.
    ScaleBsdfHit {
        /// Excess in parts per thousand (20 = +2 %).
        permille: u32,
    },
}
