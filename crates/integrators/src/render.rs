//! The film, the pass scheduler and the budgeted render loop.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use glam::{DVec3, Vec3};
use lumis_sampling::PixelSampler;
use lumis_scene::Scene;
use rayon::prelude::*;

use crate::camera::PinholeCamera;
use crate::path::{PathParams, radiance};
#[cfg(feature = "bias-injection")]
use crate::settings::Bias;
use crate::settings::{Budget, RenderSettings, SAFETY_DEPTH_CAP};
use crate::stats::RayCounts;

/// Side of the square tiles a pass is split into (the unit of parallel work).
pub const TILE_SIZE: u32 = 16;

/// Largest accepted image, in pixels (2^28: 16384², far beyond any real use).
pub const MAX_PIXELS: u64 = 1 << 28;

/// Bad render settings, or no thread pool.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    /// Width or height is zero.
    #[error("image size {width}x{height} is empty")]
    ZeroSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// `rr_threshold` is not in (0, 1] (or is NaN): at `T` ≤ 0 the survival
    /// probability `max(β)/T` would end every path or none.
    #[error("Russian roulette threshold {0} is not in (0, 1]")]
    RrThreshold(String),
    /// More than [`MAX_PIXELS`] pixels.
    #[error(
        "image size {width}x{height} is too large (at most {} pixels)",
        MAX_PIXELS
    )]
    TooLarge {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// The worker pool could not be created.
    #[error("cannot create the render thread pool: {0}")]
    ThreadPool(String),
}

/// A rendered image: mean linear RGB per pixel, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width · height` pixels; pixel (x, y) is at `y · width + x`.
    pub pixels: Vec<Vec3>,
}

impl Image {
    /// A black image.
    pub fn black(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![Vec3::ZERO; width as usize * height as usize],
        }
    }

    /// Pixel (x, y); panics if out of range.
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside the image"
        );
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Mean over all pixels (accumulated in f64).
    pub fn mean(&self) -> Vec3 {
        if self.pixels.is_empty() {
            return Vec3::ZERO;
        }
        let s: DVec3 = self.pixels.iter().map(|p| p.as_dvec3()).sum();
        (s / self.pixels.len() as f64).as_vec3()
    }
}

/// One tile of the film: its own sums, so that tiles are rendered in parallel
/// without sharing anything.
#[derive(Debug)]
struct Tile {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
    /// Samples taken by every pixel of the tile (tiles only ever complete whole passes).
    samples: u32,
    /// Sum of sample values per pixel, row-major within the tile. f64 keeps
    /// long renders accurate; the order of addition is the sample order, so
    /// the sum is bit-identical for any schedule.
    sum: Vec<DVec3>,
}

/// Status reported after every chunk of passes of [`render`] (the first
/// pass is a chunk of its own; see [`render`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Passes so far.
    pub passes: u32,
    /// Samples per pixel so far (whole passes).
    pub spp: u32,
    /// Rays so far.
    pub counts: RayCounts,
    /// Time spent rendering so far.
    pub elapsed: Duration,
    /// Fraction of the budget done, in [0, 1].
    pub fraction: f64,
}

/// What [`render`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderResult {
    /// The mean image.
    pub image: Image,
    /// Rays traced.
    pub counts: RayCounts,
    /// Samples per pixel (the least-sampled pixel; all pixels unless cancelled).
    pub spp: u32,
    /// Passes started (a cancelled pass counts).
    pub passes: u32,
    /// Wall time spent rendering passes.
    pub elapsed: Duration,
    /// Whether `cancel` stopped the render before its budget.
    pub cancelled: bool,
    /// The settings used.
    pub settings: RenderSettings,
}

impl RenderResult {
    /// Camera samples per second (width · height · spp / elapsed).
    pub fn samples_per_second(&self) -> f64 {
        self.counts.camera as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    /// Rays of all kinds per second.
    pub fn rays_per_second(&self) -> f64 {
        self.counts.total() as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// A progressive renderer: call [`Renderer::render_pass`] as often as wanted,
/// read [`Renderer::image`] at any time.
///
/// The image after n passes is a pure function of the scene, the settings
/// (except `threads`) and n: sample `i` of pixel `p` uses the numbers of
/// `PixelSampler::new(settings.sampler, seed, p, i)` and each pixel adds its
/// samples in order.
///
/// ```no_run
/// # fn demo(scene: &lumis_scene::Scene) -> Result<(), lumis_integrators::RenderError> {
/// use lumis_integrators::{Renderer, RenderSettings, IntegratorKind};
/// let settings = RenderSettings { integrator: IntegratorKind::Nee, width: 64, height: 64, ..Default::default() };
/// let mut r = Renderer::new(scene, settings)?;
/// for _ in 0..4 {
///     r.render_pass();
/// }
/// assert_eq!(r.spp(), 4);
/// let image = r.image();
/// # Ok(()) }
/// ```
pub struct Renderer<'s> {
    scene: &'s Scene,
    settings: RenderSettings,
    camera: PinholeCamera,
    params: PathParams,
    pool: rayon::ThreadPool,
    tiles: Vec<Tile>,
    counts: RayCounts,
    passes: u32,
    elapsed: Duration,
}

impl<'s> Renderer<'s> {
    /// Checks the settings, builds the worker pool and an empty film.
    pub fn new(scene: &'s Scene, settings: RenderSettings) -> Result<Renderer<'s>, RenderError> {
        let (width, height) = (settings.width, settings.height);
        if width == 0 || height == 0 {
            return Err(RenderError::ZeroSize { width, height });
        }
        if width as u64 * height as u64 > MAX_PIXELS {
            return Err(RenderError::TooLarge { width, height });
        }
        if !(settings.rr_threshold > 0.0 && settings.rr_threshold <= 1.0) {
            return Err(RenderError::RrThreshold(settings.rr_threshold.to_string()));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(settings.threads)
            .thread_name(|i| format!("lumis-render-{i}"))
            .build()
            .map_err(|e| RenderError::ThreadPool(e.to_string()))?;
        let mut tiles = Vec::new();
        for y0 in (0..height).step_by(TILE_SIZE as usize) {
            for x0 in (0..width).step_by(TILE_SIZE as usize) {
                let w = TILE_SIZE.min(width - x0);
                let h = TILE_SIZE.min(height - y0);
                tiles.push(Tile {
                    x0,
                    y0,
                    w,
                    h,
                    samples: 0,
                    sum: vec![DVec3::ZERO; (w * h) as usize],
                });
            }
        }
        Ok(Renderer {
            scene,
            settings,
            camera: PinholeCamera::new(&scene.camera, width, height),
            params: PathParams {
                kind: settings.integrator,
                max_depth: settings.max_depth.min(SAFETY_DEPTH_CAP),
                light: settings.light,
                rr_depth: settings.rr_depth,
                rr_threshold: settings.rr_threshold,
                #[cfg(feature = "bias-injection")]
                bias: Bias::None,
                #[cfg(feature = "bias-injection")]
                trace_twice: false,
            },
            pool,
            tiles,
            counts: RayCounts::default(),
            passes: 0,
            elapsed: Duration::ZERO,
        })
    }

    /// Test only: switch to a deliberately wrong estimator.
    #[doc(hidden)]
    #[cfg(feature = "bias-injection")]
    pub fn set_bias(&mut self, bias: Bias) {
        self.params.bias = bias;
    }

    /// Profiling only: trace every ray twice (same image, doubled BVH time).
    #[doc(hidden)]
    #[cfg(feature = "bias-injection")]
    pub fn set_trace_twice(&mut self, on: bool) {
        self.params.trace_twice = on;
    }

    /// Renders one sample per pixel over all tiles.
    pub fn render_pass(&mut self) {
        let never = AtomicBool::new(false);
        self.render_pass_cancellable(&never);
    }

    /// Renders one sample per pixel over all tiles, skipping the tiles not yet
    /// started once `cancel` is set. Returns whether the pass is complete.
    /// A cut pass leaves some tiles one sample ahead; [`Renderer::image`]
    /// stays a correct per-pixel mean.
    pub fn render_pass_cancellable(&mut self, cancel: &AtomicBool) -> bool {
        self.pass(None, cancel)
    }

    /// Renders the pass of index `pass`: sample `pass` of every pixel (the
    /// pass index is the sample index that seeds the pixel's random numbers),
    /// skipping the tiles not yet started once `cancel` is set. Returns
    /// whether the pass is complete.
    ///
    /// Any set of distinct passes, rendered in any order and on any machine,
    /// gives the same per-pixel sums as rendering them here in increasing
    /// order (up to the order of the f64 additions): this is what lets
    /// `lumis render --shard K/N` spread passes over machines and
    /// `lumis merge` average them. Rendering the same index twice is the
    /// caller's mistake (the two samples would be identical).
    pub fn render_pass_index(&mut self, pass: u64, cancel: &AtomicBool) -> bool {
        self.pass(Some(&[pass]), cancel)
    }

    /// Renders the passes `indices` (distinct, and distinct from those
    /// rendered before) in one parallel sweep: each tile renders them all,
    /// in the order given, before the next tile starts. The sums are those
    /// of [`Renderer::render_pass_index`] called for each index in turn, bit
    /// for bit (every pixel adds its samples in the same order), but the
    /// threads meet once for the lot instead of once per pass, and a tile's
    /// passes run while its data (the scene nodes its rays visit, its film)
    /// are in the cache. Once `cancel` is set, tiles not yet started are
    /// skipped (a started tile renders all of `indices`). Returns whether
    /// every tile rendered them.
    pub fn render_pass_indices(&mut self, indices: &[u64], cancel: &AtomicBool) -> bool {
        self.pass(Some(indices), cancel)
    }

    /// Passes `indices` (each tile in turn renders them all, in order), or
    /// one pass of each tile's next sample (`tile.samples`) when `None`.
    fn pass(&mut self, indices: Option<&[u64]>, cancel: &AtomicBool) -> bool {
        let start = Instant::now();
        let scene = self.scene;
        let camera = &self.camera;
        let params = &self.params;
        let width = self.settings.width as u64;
        let seed = self.settings.seed;
        let sampler = self.settings.sampler;
        let tiles = &mut self.tiles;
        let (counts, complete) = self.pool.install(|| {
            tiles
                .par_iter_mut()
                .map(|tile| {
                    if cancel.load(Ordering::Relaxed) {
                        return (RayCounts::default(), false);
                    }
                    let mut counts = RayCounts::default();
                    let next = [tile.samples as u64];
                    for &sample_index in indices.unwrap_or(&next) {
                        counts += render_tile(
                            scene,
                            camera,
                            params,
                            width,
                            seed,
                            sampler,
                            sample_index,
                            tile,
                        );
                    }
                    (counts, true)
                })
                .reduce(
                    || (RayCounts::default(), true),
                    |a, b| (a.0 + b.0, a.1 && b.1),
                )
        });
        self.counts += counts;
        self.passes += indices.map_or(1, |i| i.len() as u32);
        self.elapsed += start.elapsed();
        complete
    }

    /// The mean image so far (black where no sample was taken).
    pub fn image(&self) -> Image {
        let mut image = Image::black(self.settings.width, self.settings.height);
        let w = self.settings.width as usize;
        for tile in &self.tiles {
            let inv = if tile.samples > 0 {
                1.0 / tile.samples as f64
            } else {
                0.0
            };
            for ty in 0..tile.h {
                for tx in 0..tile.w {
                    let s = tile.sum[(ty * tile.w + tx) as usize];
                    let idx = (tile.y0 + ty) as usize * w + (tile.x0 + tx) as usize;
                    image.pixels[idx] = (s * inv).as_vec3();
                }
            }
        }
        image
    }

    /// Rays traced so far.
    pub fn counts(&self) -> RayCounts {
        self.counts
    }

    /// Samples per pixel of the least-sampled pixel (= complete passes).
    pub fn spp(&self) -> u32 {
        self.tiles.iter().map(|t| t.samples).min().unwrap_or(0)
    }

    /// Passes run so far (including one cut short by cancellation).
    pub fn passes(&self) -> u32 {
        self.passes
    }

    /// Wall time spent in passes so far.
    pub fn elapsed(&self) -> Duration {
        self.elapsed
    }

    /// The settings this renderer was built with.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }
}

/// Asks for the cache line of `sum` ahead of its use. A pass visits every
/// tile before it returns to this one, so for images larger than the L2
/// cache (256² pixels are 1.5 MiB of sums) the pixel's sum has left it: the
/// add at the end of the sample waited on memory, about 1 % of the profile
/// samples under the huge lamp. Fetched before the path, it arrives while
/// the path is traced.
#[inline(always)]
fn prefetch(sum: &DVec3) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults, and `sum` is a valid reference.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        // A 24-byte sum may straddle two lines: ask for both ends.
        let first = (sum as *const DVec3).cast::<i8>();
        _mm_prefetch::<_MM_HINT_T0>(first);
        _mm_prefetch::<_MM_HINT_T0>(first.wrapping_add(std::mem::size_of::<DVec3>() - 1));
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = sum;
}

/// One sample for every pixel of `tile`; returns the rays traced.
#[inline]
#[allow(clippy::too_many_arguments)]
fn render_tile(
    scene: &Scene,
    camera: &PinholeCamera,
    params: &PathParams,
    width: u64,
    seed: u64,
    sampler: lumis_sampling::SamplerKind,
    sample_index: u64,
    tile: &mut Tile,
) -> RayCounts {
    let mut counts = RayCounts::default();
    // What each vertex's light sample computed, for the MIS density of the
    // emitter its BSDF ray hits. Its answers are pure functions of keys that
    // name the receiver, so one memo serves every path of the tile (a fresh
    // one per path cost 3 % on the default scene: it is 1 KiB).
    let mut light_memo = lumis_scene::LightMemo::new();
    // Each pixel's sampler, with its first Sobol window, is made one pixel
    // ahead: the window is a chain of about 70 dependent cycles that the
    // camera ray would wait on, and made ahead it runs beside the previous
    // pixel's path (huge lamp: 1.5–2.4 % of the render time). The numbers
    // drawn are the same. The window is computed in place: computed into a
    // new sampler that was then moved, it was read back in 8- and 16-byte
    // pieces of its 64-byte store, which the CPU does not forward (1 % of
    // the huge lamp's profile).
    let make_sampler = |s: &mut PixelSampler, tx: u32, ty: u32| {
        let pixel = (tile.y0 + ty) as u64 * width + (tile.x0 + tx) as u64;
        *s = PixelSampler::new(sampler, seed, pixel, sample_index);
        s.precompute_next_groups();
    };
    let mut next_sampler = PixelSampler::new(sampler, seed, 0, 0);
    make_sampler(&mut next_sampler, 0, 0);
    for ty in 0..tile.h {
        let y = tile.y0 + ty;
        for tx in 0..tile.w {
            let x = tile.x0 + tx;
            let sum_index = (ty * tile.w + tx) as usize;
            prefetch(&tile.sum[sum_index]);
            let mut sampler = next_sampler;
            let next = sum_index as u32 + 1;
            if next < tile.w * tile.h {
                make_sampler(&mut next_sampler, next % tile.w, next / tile.w);
            }
            // Camera group: pixel jitter 2D (2 spare slots).
            let ray = camera.ray(x, y, sampler.next_2d());
            counts.camera += 1;
            let l = radiance(
                scene,
                params,
                ray,
                &mut sampler,
                &mut light_memo,
                &mut counts,
            );
            debug_assert!(l.is_finite(), "non-finite sample {l:?} at pixel ({x}, {y})");
            tile.sum[sum_index] += l.as_dvec3();
        }
    }
    tile.samples += 1;
    counts
}

/// Renders `scene` until `budget` is met or `cancel` is set, calling
/// `progress` after every chunk of passes. The passes are rendered in
/// chunks, each in one parallel sweep over the tiles
/// ([`Renderer::render_pass_indices`]): the first pass alone, then as many
/// as fit in about a second and in what the passes so far say is left of
/// the budget (an spp budget exactly; half the estimate for time and ray
/// budgets, so that their last passes still go one by one). The
/// budget and `cancel` are checked between chunks, so the result always
/// holds whole passes: a render cancelled (from the callback or another
/// thread) after n passes is exactly the n-pass render. A cancel during a
/// chunk takes effect when that chunk ends
/// ([`Renderer::render_pass_cancellable`] stops between tiles instead).
///
/// ```no_run
/// # fn demo(scene: &lumis_scene::Scene) -> Result<(), lumis_integrators::RenderError> {
/// use std::sync::atomic::AtomicBool;
/// use lumis_integrators::{render, Budget, RenderSettings};
/// let cancel = AtomicBool::new(false);
/// let result = render(scene, &RenderSettings::default(), Budget::Spp(16), &cancel, |p| {
///     eprintln!("{:.0}%", 100.0 * p.fraction);
/// })?;
/// assert_eq!(result.spp, 16);
/// # Ok(()) }
/// ```
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    budget: Budget,
    cancel: &AtomicBool,
    progress: impl FnMut(&Progress),
) -> Result<RenderResult, RenderError> {
    render_passes(scene, settings, budget, 0.., cancel, progress)
}

/// [`render`] restricted to the passes `indices` yields, taken in order until
/// `budget` is met (or `indices` ends): pass `i` of a render always uses
/// sample index `i`, so `lumis render --shard K/N` renders
/// `(K..).step_by(N)` here and the union of the shards' passes is the
/// single-machine render. `Budget::Spp(n)` means n passes of `indices`;
/// time and ray budgets apply to this call alone. The indices must be
/// distinct. `RenderResult::passes` counts the passes started; the first
/// `RenderResult::spp` of `indices` are in the image.
pub fn render_passes(
    scene: &Scene,
    settings: &RenderSettings,
    budget: Budget,
    indices: impl IntoIterator<Item = u64>,
    cancel: &AtomicBool,
    mut progress: impl FnMut(&Progress),
) -> Result<RenderResult, RenderError> {
    let mut indices = indices.into_iter();
    let mut renderer = Renderer::new(scene, *settings)?;
    let pixels = settings.width as f64 * settings.height as f64;
    let mut cancelled = false;
    let mut chunk = Vec::new();
    loop {
        let (done, _) = budget_status(budget, &renderer, pixels);
        if done {
            break;
        }
        if cancel.load(Ordering::Relaxed) {
            cancelled = true;
            break;
        }
        chunk.clear();
        let len = chunk_len(
            budget,
            renderer.passes(),
            renderer.elapsed().as_secs_f64(),
            renderer.counts().total() as f64 / pixels,
        );
        chunk.extend(indices.by_ref().take(len));
        if chunk.is_empty() {
            break;
        }
        // Not `cancel`: a pass cut between tiles would leave some pixels a
        // sample ahead (timing-dependent images, not the n-pass render).
        let complete = renderer.render_pass_indices(&chunk, &AtomicBool::new(false));
        let (_, fraction) = budget_status(budget, &renderer, pixels);
        progress(&Progress {
            passes: renderer.passes(),
            spp: renderer.spp(),
            counts: renderer.counts(),
            elapsed: renderer.elapsed(),
            fraction,
        });
        if !complete {
            cancelled = true;
            break;
        }
    }
    Ok(RenderResult {
        image: renderer.image(),
        counts: renderer.counts(),
        spp: renderer.spp(),
        passes: renderer.passes(),
        elapsed: renderer.elapsed(),
        cancelled,
        settings: *settings,
    })
}

/// The estimated wall time of one chunk of passes that [`render_passes`]
/// aims at, at most: a Ctrl-C or a cancel waits for the chunk in progress,
/// and progress is reported after each chunk.
const CHUNK_SECONDS: f64 = 1.0;

/// How many passes [`render_passes`] renders next in one parallel sweep
/// ([`Renderer::render_pass_indices`]), after `passes` passes that took
/// `seconds` and cast `rays_per_pixel` rays per pixel on average.
///
/// Meeting once per pass cost the threads their wait for each other and
/// every tile a cold cache: 1–5 % of a 2-thread render of 256², 64 spp
/// (interleaved runs, wave 3 session 24). So the passes go in chunks. The
/// first pass goes alone (it times a pass and reports early). After it, a
/// chunk is what is left of an spp budget, or half of what the passes so far
/// say is left of a time or ray budget (so a chunk ends before the budget
/// unless a pass takes twice the average time or rays, and the last passes
/// go one by one, as before), and at most [`CHUNK_SECONDS`] of passes. The
/// image never depends on the chunks: a pixel adds its samples in pass order
/// whatever they are.
fn chunk_len(budget: Budget, passes: u32, seconds: f64, rays_per_pixel: f64) -> usize {
    if passes == 0 {
        return 1;
    }
    let per_pass = |x: f64| x / passes as f64;
    // Half the passes that `left` leaves room for at `each` a pass (0 for
    // NaN and negatives; the cast saturates).
    let half_of = |left: f64, each: f64| (0.5 * left / each).max(0.0) as u64;
    let by_budget = match budget {
        Budget::Spp(n) => n.saturating_sub(passes) as u64,
        Budget::Time(d) => half_of(d.as_secs_f64() - seconds, per_pass(seconds)),
        Budget::RayBudget(target) => half_of(target - rays_per_pixel, per_pass(rays_per_pixel)),
    };
    let by_time = (CHUNK_SECONDS / per_pass(seconds)).max(0.0) as u64;
    by_budget.min(by_time).clamp(1, 1 << 16) as usize
}

/// Whether the budget is met after the passes so far, and the fraction done.
fn budget_status(budget: Budget, r: &Renderer<'_>, pixels: f64) -> (bool, f64) {
    let passes = r.passes();
    match budget {
        Budget::Spp(n) => {
            let f = if n == 0 {
                1.0
            } else {
                passes as f64 / n as f64
            };
            (passes >= n, f.min(1.0))
        }
        Budget::Time(d) => {
            let e = r.elapsed();
            let f = if d.is_zero() {
                1.0
            } else {
                e.as_secs_f64() / d.as_secs_f64()
            };
            (passes >= 1 && e >= d, f.min(1.0))
        }
        Budget::RayBudget(target) => {
            let per_pixel = r.counts().total() as f64 / pixels;
            // A NaN or non-positive target is met by the first pass.
            let met = !(per_pixel < target);
            let f = if target > 0.0 {
                per_pixel / target
            } else {
                1.0
            };
            (passes >= 1 && met, f.clamp(0.0, 1.0))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{CHUNK_SECONDS, chunk_len};
    use crate::settings::Budget;
    use std::time::Duration;

    #[test]
    fn the_first_pass_goes_alone() {
        for budget in [
            Budget::Spp(64),
            Budget::Time(Duration::from_secs(60)),
            Budget::RayBudget(1e6),
        ] {
            assert_eq!(chunk_len(budget, 0, 0.0, 0.0), 1, "{budget:?}");
        }
    }

    #[test]
    fn an_spp_budget_takes_what_is_left_up_to_the_chunk_time() {
        // 10 ms a pass: the rest of the budget fits in a chunk.
        assert_eq!(chunk_len(Budget::Spp(64), 1, 0.01, 5.0), 63);
        assert_eq!(chunk_len(Budget::Spp(64), 60, 0.6, 300.0), 4);
        // 100 ms a pass: CHUNK_SECONDS of passes.
        let cap = (CHUNK_SECONDS / 0.1) as usize;
        assert_eq!(chunk_len(Budget::Spp(64), 1, 0.1, 5.0), cap);
        // Slower than the chunk time: one by one, never none.
        assert_eq!(chunk_len(Budget::Spp(64), 1, 2.0 * CHUNK_SECONDS, 5.0), 1);
        assert_eq!(chunk_len(Budget::Spp(64), 64, 0.64, 5.0), 1);
        // A pass that took no measurable time: the cap, not an overflow.
        assert_eq!(chunk_len(Budget::Spp(u32::MAX), 1, 0.0, 5.0), 1 << 16);
    }

    #[test]
    fn time_and_ray_budgets_take_half_of_what_is_left() {
        let time = |s: u64| Budget::Time(Duration::from_secs(s));
        // 1 ms a pass, 1 s left: half of it, 500 passes.
        assert_eq!(chunk_len(time(2), 1000, 1.0, 0.0), 500);
        // 100 ms a pass, 250 ms left: 1 (half of 2.5, rounded down).
        let budget = Budget::Time(Duration::from_millis(1250));
        assert_eq!(chunk_len(budget, 10, 1.0, 0.0), 1);
        // Past the budget (the caller stops before asking): still 1.
        assert_eq!(chunk_len(time(1), 200, 2.0, 0.0), 1);
        // 10 rays per pixel a pass, 80 left: 4.
        assert_eq!(chunk_len(Budget::RayBudget(100.0), 2, 0.0, 20.0), 4);
        assert_eq!(chunk_len(Budget::RayBudget(25.0), 2, 0.0, 20.0), 1);
        assert_eq!(chunk_len(Budget::RayBudget(f64::NAN), 2, 0.0, 20.0), 1);
        // The chunk time caps them too.
        assert_eq!(
            chunk_len(Budget::RayBudget(1e9), 1, 0.1, 20.0),
            (CHUNK_SECONDS / 0.1) as usize
        );
    }
}
