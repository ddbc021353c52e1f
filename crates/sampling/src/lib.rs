//! Sampling routines for light transport, each beside its density.
//!
//! `lumis-sampling` knows nothing about scenes: every routine takes
//! uniform variates in `[0, 1)` as arguments and returns a sample together
//! with (or next to) a function giving its probability density, so that it
//! can be lifted into another renderer unchanged. Its only dependency is
//! [`glam`] and `sobol_burley` (plus `statrs` behind the `testing` feature).
//!
//! | module | contents |
//! |---|---|
//! | [`rng`] | [`Pcg32`], O'Neill's PCG32 with hashed per-sample streams |
//! | [`sampler`] | [`PixelSampler`]: independent or Owen-scrambled Sobol numbers in a fixed layout |
//! | [`alias`] | [`AliasTable`]: O(1) discrete sampling (Walker/Vose) |
//! | [`distribution2d`] | piecewise-constant 1D/2D densities by CDF inversion (pbrt-v4 `PiecewiseConstant2D`) |
//! | [`triangle`] | uniform points on triangles (parallelogram method), density 1/area |
//! | [`spherical_triangle`] | uniform spherical-triangle sampling (Arvo), bilinear cosine warp, inverses |
//! | [`warp`] | square → disk / hemisphere / sphere warps with pdfs and inverses |
//! | [`lanes`] | [`Vec3x4`](lanes::Vec3x4): four `Vec3`s in SIMD lanes, each lane bit-identical to `Vec3`'s arithmetic |
//! | [`math`] | `f32` elementary functions for hot paths (arcsine, also in four lanes), error-bounded |
//! | [`measure`] | area ↔ solid-angle density conversions |
//! | [`mis`] | balance and power heuristics for multiple importance sampling |
//! | [`frame`] | [`Frame`]: orthonormal basis from a normal (Duff et al. 2017) |
//! | `chi2` | (feature `testing`) chi-square goodness-of-fit harness |
//!
//! ```
//! use lumis_sampling::{rng::Pcg32, warp, frame::Frame};
//! use glam::Vec3;
//!
//! let mut rng = Pcg32::for_sample(7, 1234, 0);
//! let local = warp::square_to_cosine_hemisphere(rng.next_2d());
//! let pdf = warp::cosine_hemisphere_pdf(local.z); // = cos θ / π
//! let world = Frame::from_normal(Vec3::Y).to_world(local);
//! assert!(world.y >= 0.0 && pdf >= 0.0);
//! ```
#![deny(missing_docs)]
#![warn(clippy::all)]

pub mod alias;
#[cfg(feature = "testing")]
pub mod chi2;
pub mod distribution2d;
pub mod frame;
pub mod lanes;
pub mod math;
pub mod measure;
pub mod mis;
pub mod projected_triangle;
pub mod rng;
pub mod sampler;
pub mod spherical_triangle;
pub mod triangle;
pub mod warp;

/// Re-export of the vector library used in signatures, so downstream code
/// that lifts this crate uses a matching version.
pub use glam;

pub use alias::{AliasError, AliasTable};
pub use distribution2d::{Distribution1D, Distribution2D};
pub use frame::Frame;
pub use rng::Pcg32;
pub use sampler::{PixelSampler, SamplerKind};
