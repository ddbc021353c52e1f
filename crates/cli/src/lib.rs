//! The reusable half of the `lumis` command line: image output, EXR input and
//! image-difference metrics.
//!
//! The binary (`lumis render | info | diff`) and the `xtask` comparison scripts
//! share these so that every image on disk is written, read and compared the
//! same way:
//!
//! - [`write_image`] picks the format from the extension: `.exr` stores linear
//!   `f32` RGB exactly as rendered; `.png` stores 8-bit sRGB after scaling by
//!   2^EV and clamping to [0, 1]. Both are written to a temporary file beside
//!   the target and renamed over it ([`write_atomic`]), so an interrupted write
//!   never leaves a truncated image where a good one is expected.
//! - [`read_exr`] reads the first RGB(A) layer of an OpenEXR file back.
//! - [`diff`] computes MSE, relMSE, mean and max absolute error between a test
//!   image and a reference.
//!
//! ```
//! use glam::Vec3;
//! use lumis_cli::{diff, read_exr, write_image, Image};
//!
//! let dir = std::env::temp_dir().join(format!("lumis-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("grey.exr");
//! let img = Image { width: 4, height: 2, pixels: vec![Vec3::splat(0.18); 8] };
//! write_image(&path, &img, 0.0).unwrap();
//! let back = read_exr(&path).unwrap();
//! assert_eq!(diff(&back, &img).unwrap().max_abs, 0.0);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

pub mod partial;

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result, bail, ensure};
use glam::Vec3;
use serde::Serialize;

pub use lumis_integrators::Image;

/// Image file formats `lumis` writes, chosen by the output's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// OpenEXR, linear `f32` RGB, lossless.
    Exr,
    /// PNG, 8-bit sRGB, exposure applied and clamped.
    Png,
}

impl ImageFormat {
    /// The format for `path`'s extension (case-insensitive), or `None` for
    /// anything but `.exr` and `.png`.
    pub fn from_path(path: &Path) -> Option<ImageFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "exr" => Some(ImageFormat::Exr),
            "png" => Some(ImageFormat::Png),
            _ => None,
        }
    }
}

/// Writes `image` to `path` in the format its extension names (see
/// [`ImageFormat`]). `exposure` is in stops: PNG pixels are scaled by
/// 2^`exposure` before the sRGB transfer function; EXR pixels are stored
/// unscaled (exposure is a display choice, the EXR is the measurement).
///
/// The file appears atomically (see [`write_atomic`]).
pub fn write_image(path: &Path, image: &Image, exposure: f32) -> Result<()> {
    check_image(image).with_context(|| format!("cannot write {}", path.display()))?;
    match ImageFormat::from_path(path) {
        Some(ImageFormat::Exr) => write_exr(path, image),
        Some(ImageFormat::Png) => write_png(path, image, exposure),
        None => bail!(
            "cannot write {}: unknown image format (use .exr or .png)",
            path.display()
        ),
    }
}

fn check_image(image: &Image) -> Result<()> {
    let (w, h) = (image.width as usize, image.height as usize);
    ensure!(w > 0 && h > 0, "image is empty ({w}x{h})");
    ensure!(
        w.checked_mul(h) == Some(image.pixels.len()),
        "image is {w}x{h} but holds {} pixels",
        image.pixels.len()
    );
    Ok(())
}

/// Writes linear `f32` RGB OpenEXR (ZIP-compressed, lossless), atomically.
/// Non-finite values are stored as they are: an EXR is a measurement and the
/// caller (or `lumis diff`) should see them.
pub fn write_exr(path: &Path, image: &Image) -> Result<()> {
    use exr::prelude::{
        Encoding, Image as ExrImage, SpecificChannels, Vec2 as ExrVec2, WritableImage,
    };
    check_image(image).with_context(|| format!("cannot write {}", path.display()))?;
    let w = image.width as usize;
    let channels = SpecificChannels::rgb(|ExrVec2(x, y): ExrVec2<usize>| {
        let p = image.pixels[y * w + x];
        (p.x, p.y, p.z)
    });
    let exr_image = ExrImage::from_encoded_channels(
        (w, image.height as usize),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    write_atomic(path, |file| {
        exr_image
            .write()
            .to_buffered(file)
            .map_err(|e| io::Error::other(e.to_string()))
    })
}

/// Writes 8-bit sRGB PNG after scaling by 2^`exposure` and clamping, atomically.
pub fn write_png(path: &Path, image: &Image, exposure: f32) -> Result<()> {
    use image::ImageEncoder;
    use image::codecs::png::PngEncoder;
    check_image(image).with_context(|| format!("cannot write {}", path.display()))?;
    let bytes = to_srgb8(image, exposure);
    write_atomic(path, |file| {
        PngEncoder::new(file)
            .write_image(
                &bytes,
                image.width,
                image.height,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| io::Error::other(e.to_string()))
    })
}

/// The 8-bit sRGB bytes (RGB, row-major, top row first) of `image` after
/// scaling by 2^`exposure`; NaN becomes 0, everything is clamped to [0, 1].
pub fn to_srgb8(image: &Image, exposure: f32) -> Vec<u8> {
    let scale = if exposure.is_finite() {
        exposure.exp2()
    } else {
        1.0
    };
    let mut out = Vec::with_capacity(image.pixels.len() * 3);
    for p in &image.pixels {
        for c in (*p * scale).to_array() {
            out.push(encode_srgb8(c));
        }
    }
    out
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value, clamped to
/// [0, 1] and quantised to 8 bits with rounding. NaN maps to 0.
#[inline]
pub fn encode_srgb8(linear: f32) -> u8 {
    let v = if linear.is_nan() {
        0.0
    } else {
        linear.clamp(0.0, 1.0)
    };
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Reads the first RGB(A) layer of an OpenEXR file as linear RGB (alpha is
/// dropped). Errors name the file.
pub fn read_exr(path: &Path) -> Result<Image> {
    use exr::prelude::{Vec2 as ExrVec2, read_first_rgba_layer_from_file};
    let img = read_first_rgba_layer_from_file(
        path,
        |size: ExrVec2<usize>, _| (size.0, size.1, vec![Vec3::ZERO; size.0 * size.1]),
        |(w, _, px): &mut (usize, usize, Vec<Vec3>),
         ExrVec2(x, y): ExrVec2<usize>,
         (r, g, b, _a): (f32, f32, f32, f32)| {
            px[y * *w + x] = Vec3::new(r, g, b);
        },
    )
    .map_err(|e| anyhow::anyhow!("{e}"))
    .with_context(|| format!("cannot read OpenEXR image {}", path.display()))?;
    let (w, h, pixels) = img.layer_data.channel_data.pixels;
    ensure!(
        w > 0 && h > 0,
        "OpenEXR image {} is empty ({w}x{h})",
        path.display()
    );
    ensure!(
        w <= u32::MAX as usize && h <= u32::MAX as usize,
        "OpenEXR image {} is too large ({w}x{h})",
        path.display()
    );
    Ok(Image {
        width: w as u32,
        height: h as u32,
        pixels,
    })
}

/// Error metrics of a test image against a reference, over all pixels and
/// the three channels where both images are finite.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct DiffStats {
    /// Mean squared error, mean over pixels and channels of (a − b)².
    pub mse: f64,
    /// Relative MSE, mean of (a − b)² / (b² + 0.01), b the reference; the
    /// 0.01 keeps dark reference pixels from dominating (Rousselle et al. 2011).
    pub rel_mse: f64,
    /// relMSE without the worst 0.1 % of the pixels (those with the largest
    /// relative squared error, `lumis_integrators::TRIM_FRACTION`), as
    /// `cargo xtask render`'s checks measure it: a few fireflies decide the
    /// untrimmed number of a heavy-tailed estimator, the trimmed one follows
    /// the bulk of the image.
    pub rel_mse_trimmed: f64,
    /// Mean absolute error, mean of |a − b|.
    pub mean_abs: f64,
    /// Largest absolute channel difference.
    pub max_abs: f64,
    /// Pixels where either image has a NaN or infinite channel; they are
    /// excluded from the other metrics so one bad pixel does not hide the rest.
    pub non_finite: u64,
    /// Of those, pixels non-finite in the test image `a`.
    pub non_finite_a: u64,
    /// Of those, pixels non-finite in the reference `b`.
    pub non_finite_b: u64,
    /// Pixels compared (width × height).
    pub pixels: u64,
}

/// Compares test image `a` with reference `b` (see [`DiffStats`]). The sizes
/// must match.
pub fn diff(a: &Image, b: &Image) -> Result<DiffStats> {
    check_image(a).context("test image")?;
    check_image(b).context("reference image")?;
    ensure!(
        a.width == b.width && a.height == b.height,
        "image sizes differ: {}x{} vs reference {}x{}",
        a.width,
        a.height,
        b.width,
        b.height
    );
    let mut s = DiffStats {
        pixels: a.pixels.len() as u64,
        ..DiffStats::default()
    };
    let (mut sum_sq, mut sum_rel, mut sum_abs, mut n) = (0.0f64, 0.0f64, 0.0f64, 0u64);
    // Each compared pixel's relative squared error summed over its channels.
    let mut per_pixel = Vec::with_capacity(a.pixels.len());
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        let (fa, fb) = (pa.is_finite(), pb.is_finite());
        if !(fa && fb) {
            s.non_finite += 1;
            s.non_finite_a += u64::from(!fa);
            s.non_finite_b += u64::from(!fb);
            continue;
        }
        let mut pixel_rel = 0.0f64;
        for (ca, cb) in pa.to_array().into_iter().zip(pb.to_array()) {
            let (ca, cb) = (f64::from(ca), f64::from(cb));
            let d = ca - cb;
            sum_sq += d * d;
            pixel_rel += d * d / (cb * cb + 0.01);
            sum_abs += d.abs();
            s.max_abs = s.max_abs.max(d.abs());
            n += 1;
        }
        sum_rel += pixel_rel;
        per_pixel.push(pixel_rel);
    }
    s.rel_mse_trimmed = lumis_integrators::trimmed_mean(&mut per_pixel, 3);
    if n > 0 {
        let n = n as f64;
        s.mse = sum_sq / n;
        s.rel_mse = sum_rel / n;
        s.mean_abs = sum_abs / n;
    }
    Ok(s)
}

/// Writes a file atomically: `write` fills a new temporary file in the same
/// directory (so the rename cannot cross file systems), which is flushed,
/// synced and renamed over `path`. On any error the temporary file is removed
/// and `path` is untouched.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<()> {
    let tmp = temp_path_beside(path)?;
    let _registered = InProgress::register(&tmp);
    let result = (|| -> io::Result<()> {
        let file = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", path.display()));
    }
    Ok(())
}

/// Temporary files [`write_atomic`] is filling right now.
static IN_PROGRESS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Registration of one temporary file in [`IN_PROGRESS`], undone on drop.
struct InProgress(PathBuf);

impl InProgress {
    fn register(tmp: &Path) -> InProgress {
        if let Ok(mut v) = IN_PROGRESS.lock() {
            v.push(tmp.to_path_buf());
        }
        InProgress(tmp.to_path_buf())
    }
}

impl Drop for InProgress {
    fn drop(&mut self) {
        if let Ok(mut v) = IN_PROGRESS.lock() {
            v.retain(|p| p != &self.0);
        }
    }
}

/// Deletes the temporary files of writes still in progress. For a process
/// about to exit in the middle of [`write_atomic`] (a second Ctrl-C, say):
/// the target is untouched and no hidden partial file is left beside it.
pub fn remove_partial_files() {
    // `try_lock`: never wait on (or deadlock with) a writer being torn down.
    if let Ok(v) = IN_PROGRESS.try_lock() {
        for p in v.iter() {
            let _ = fs::remove_file(p);
        }
    }
}

/// `dir/.name.<pid>.<n>.tmp` beside `path`: hidden, unique per process and call.
fn temp_path_beside(path: &Path) -> Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .with_context(|| format!("cannot write {}: not a file name", path.display()))?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp_name = format!(".{}.{}.{n}.tmp", name.to_string_lossy(), std::process::id());
    Ok(path.with_file_name(tmp_name))
}

/// Serialises `value` as pretty JSON (with a trailing newline) to `path`,
/// atomically.
pub fn write_json_atomic(path: &Path, value: &impl Serialize) -> Result<()> {
    write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value).map_err(io::Error::other)?;
        w.write_all(b"\n")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(w: u32, h: u32, f: impl Fn(u32, u32) -> Vec3) -> Image {
        let mut pixels = Vec::new();
        for y in 0..h {
            for x in 0..w {
                pixels.push(f(x, y));
            }
        }
        Image {
            width: w,
            height: h,
            pixels,
        }
    }

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("lumis-cli-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn format_from_extension() {
        assert_eq!(
            ImageFormat::from_path(Path::new("a/b.EXR")),
            Some(ImageFormat::Exr)
        );
        assert_eq!(
            ImageFormat::from_path(Path::new("b.png")),
            Some(ImageFormat::Png)
        );
        assert_eq!(ImageFormat::from_path(Path::new("b.jpg")), None);
        assert_eq!(ImageFormat::from_path(Path::new("png")), None);
    }

    #[test]
    fn srgb_encoding() {
        assert_eq!(encode_srgb8(0.0), 0);
        assert_eq!(encode_srgb8(1.0), 255);
        assert_eq!(encode_srgb8(7.0), 255);
        assert_eq!(encode_srgb8(-1.0), 0);
        assert_eq!(encode_srgb8(f32::NAN), 0);
        assert_eq!(encode_srgb8(f32::INFINITY), 255);
        // Linear 0.18 (middle grey) is sRGB 0.4614 -> 118.
        assert_eq!(encode_srgb8(0.18), 118);
        // Monotone.
        let mut last = 0;
        for i in 0..=1000 {
            let v = encode_srgb8(i as f32 / 1000.0);
            assert!(v >= last);
            last = v;
        }
    }

    #[test]
    fn exposure_scales_by_two_to_the_ev() {
        let i = img(1, 1, |_, _| Vec3::splat(0.25));
        assert_eq!(to_srgb8(&i, 2.0), vec![255; 3]);
        assert_eq!(
            to_srgb8(&i, 1.0),
            to_srgb8(&img(1, 1, |_, _| Vec3::splat(0.5)), 0.0)
        );
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let d = tmpdir("exr");
        let p = d.join("t.exr");
        let a = img(7, 5, |x, y| {
            Vec3::new(x as f32 * 0.37, y as f32 * 1e-6, 1e4 + x as f32)
        });
        write_image(&p, &a, 3.0).unwrap();
        let b = read_exr(&p).unwrap();
        assert_eq!((b.width, b.height), (7, 5));
        assert_eq!(a.pixels, b.pixels);
        let s = diff(&b, &a).unwrap();
        assert_eq!((s.mse, s.max_abs, s.non_finite), (0.0, 0.0, 0));
        // Only the target is left in the directory: no temporary file.
        let names: Vec<_> = fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("t.exr")]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn png_decodes_to_the_srgb_bytes() {
        let d = tmpdir("png");
        let p = d.join("t.png");
        let a = img(3, 2, |x, y| Vec3::new(x as f32 / 2.0, y as f32, 0.18));
        write_image(&p, &a, 0.0).unwrap();
        let dec = image::open(&p).unwrap().to_rgb8();
        assert_eq!(dec.dimensions(), (3, 2));
        assert_eq!(dec.into_raw(), to_srgb8(&a, 0.0));
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn failed_write_leaves_old_file_and_no_temp() {
        let d = tmpdir("atomic");
        let p = d.join("keep.png");
        fs::write(&p, b"old").unwrap();
        let r = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("interrupted"))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(fs::read_dir(&d).unwrap().count(), 1);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn unknown_format_and_bad_images_are_errors() {
        let d = tmpdir("bad");
        let a = img(2, 2, |_, _| Vec3::ONE);
        let e = write_image(&d.join("x.jpg"), &a, 0.0).unwrap_err();
        assert!(format!("{e:#}").contains("x.jpg"));
        let bad = Image {
            width: 3,
            height: 3,
            pixels: vec![Vec3::ONE; 2],
        };
        assert!(write_image(&d.join("x.exr"), &bad, 0.0).is_err());
        assert!(!d.join("x.exr").exists());
        let e = read_exr(&d.join("missing.exr")).unwrap_err();
        assert!(format!("{e:#}").contains("missing.exr"));
        fs::write(d.join("junk.exr"), b"not an exr").unwrap();
        assert!(read_exr(&d.join("junk.exr")).is_err());
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn diff_metrics() {
        let b = img(2, 1, |x, _| Vec3::splat(x as f32)); // 0 and 1
        let a = img(2, 1, |x, _| Vec3::splat(x as f32 + 0.5)); // 0.5 and 1.5
        let s = diff(&a, &b).unwrap();
        assert!((s.mse - 0.25).abs() < 1e-12);
        assert!((s.mean_abs - 0.5).abs() < 1e-12);
        assert!((s.max_abs - 0.5).abs() < 1e-12);
        let rel = (0.25 / 0.01 + 0.25 / 1.01) / 2.0;
        assert!((s.rel_mse - rel).abs() < 1e-9, "{} vs {rel}", s.rel_mse);
        // Fewer than 1000 pixels: nothing is trimmed.
        assert_eq!(s.rel_mse_trimmed.to_bits(), s.rel_mse.to_bits());
        assert_eq!(s.pixels, 2);
    }

    #[test]
    fn diff_trims_the_worst_tenth_of_a_percent() {
        // 2000 pixels off by 0.1 and two fireflies off by 100: the two are
        // the 0.1 % trimmed, and the trimmed relMSE is the bulk's.
        let b = img(2002, 1, |_, _| Vec3::ONE);
        let a = img(2002, 1, |x, _| {
            Vec3::splat(if x % 1000 == 7 { 101.0 } else { 1.1 })
        });
        let s = diff(&a, &b).unwrap();
        let bulk = 0.01 / 1.01;
        assert!(
            (s.rel_mse_trimmed / bulk - 1.0).abs() < 1e-5,
            "{}",
            s.rel_mse_trimmed
        );
        assert!(s.rel_mse > 5.0, "{}", s.rel_mse);
    }

    #[test]
    fn diff_counts_and_skips_non_finite() {
        let b = img(3, 1, |_, _| Vec3::ONE);
        let mut a = b.clone();
        a.pixels[0].x = f32::NAN;
        a.pixels[1].y = f32::INFINITY;
        a.pixels[2] = Vec3::splat(2.0);
        let s = diff(&a, &b).unwrap();
        assert_eq!((s.non_finite, s.non_finite_a, s.non_finite_b), (2, 2, 0));
        assert!((s.mse - 1.0).abs() < 1e-12);
        assert!(s.rel_mse.is_finite());
    }

    #[test]
    fn diff_rejects_size_mismatch() {
        let e = diff(&img(2, 2, |_, _| Vec3::ONE), &img(2, 3, |_, _| Vec3::ONE)).unwrap_err();
        assert!(e.to_string().contains("2x2"), "{e}");
    }
}
