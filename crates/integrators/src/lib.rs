//! The lumis integrators: three unbiased estimators of the same image —
//! **bsdf** (BSDF sampling only), **nee** (next event estimation, the seed's
//! method) and **mis** (both, power heuristic) — in one path loop, rendered in
//! deterministic parallel passes.
//!
//! * [`Renderer`] renders progressive passes (one sample per pixel over all
//!   16×16 tiles, scheduled by its own rayon pool); [`render`] runs passes
//!   until a [`Budget`] is met, with a cancel flag and a progress callback.
//! * The image is bit-identical for any thread count: sample `i` of pixel `p`
//!   draws from `PixelSampler::new(sampler, seed, p, i)` (Owen-scrambled
//!   Sobol by default, or `Pcg32::for_sample(seed, p, i)`) and each pixel
//!   adds its samples in order.
//! * Path length `max_depth` counts segments from the camera (Mitsuba 3's
//!   `max_depth`); Russian roulette from the third bounce on; see the
//!   `path` module docs for the shading-normal rule.
//!
//! No NaN or infinity reaches the film: zero densities, zero distances and
//! grazing cosines are rejected where they arise (debug builds assert it).
#![deny(missing_docs)]
#![warn(clippy::all)]
// `!(x > 0.0)` is the idiom that also rejects NaN; it is used on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod camera;
mod path;
mod render;
mod settings;
mod stats;

pub use lumis_lights::{LightOptions, LightSampling, LightSelection};
pub use render::{
    Image, MAX_PIXELS, Progress, RenderError, RenderResult, Renderer, TILE_SIZE, render,
    render_passes,
};
#[doc(hidden)]
#[cfg(feature = "bias-injection")]
pub use settings::Bias;
pub use settings::{
    Budget, DEFAULT_RR_DEPTH, DEFAULT_RR_THRESHOLD, IntegratorKind, ParseIntegratorError,
    RenderSettings, SAFETY_DEPTH_CAP, UNBOUNDED_DEPTH,
};
pub use stats::{RayCounts, TRIM_FRACTION, trimmed_mean};

/// The sampler choice of [`RenderSettings::sampler`] (from `lumis-sampling`).
pub use lumis_sampling::sampler::{ParseSamplerError, SamplerKind};
