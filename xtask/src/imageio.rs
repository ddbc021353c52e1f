//! Images as the xtask sees them: linear RGB in memory, ZIP-compressed EXR
//! on disk (references), sRGB PNG for the report.

use std::path::Path;

use anyhow::{Context, Result, bail};
use glam::Vec3;

/// A linear RGB image, row-major, top row first (the renderer's layout).
#[derive(Clone, Debug, PartialEq)]
pub struct Img {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Vec3>,
}

impl Img {
    pub fn new(width: usize, height: usize) -> Img {
        Img {
            width,
            height,
            pixels: vec![Vec3::ZERO; width * height],
        }
    }

    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> Vec3) -> Img {
        let mut pixels = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                pixels.push(f(x, y));
            }
        }
        Img {
            width,
            height,
            pixels,
        }
    }

    #[inline]
    pub fn get(&self, x: usize, y: usize) -> Vec3 {
        self.pixels[y * self.width + x]
    }

    /// Box-downsamples by an integer factor. With the renderer's one-pixel box
    /// filter, a pixel of a `w/f × h/f` render covers exactly `f²` pixels of
    /// the `w × h` render, so the mean of those is its exact expectation: a
    /// 128² reference serves 64² regression renders without re-rendering.
    pub fn downsample(&self, factor: usize) -> Result<Img> {
        if factor == 0 || !self.width.is_multiple_of(factor) || !self.height.is_multiple_of(factor)
        {
            bail!(
                "cannot downsample {}x{} by {factor}",
                self.width,
                self.height
            );
        }
        let (w, h) = (self.width / factor, self.height / factor);
        let norm = 1.0 / (factor * factor) as f32;
        Ok(Img::from_fn(w, h, |x, y| {
            let mut s = Vec3::ZERO;
            for dy in 0..factor {
                for dx in 0..factor {
                    s += self.get(x * factor + dx, y * factor + dy);
                }
            }
            s * norm
        }))
    }

    /// Downsampling of a per-pixel *variance* image: the mean of `f²`
    /// independent pixels has variance Σσᵢ² / f⁴.
    pub fn downsample_variance(&self, factor: usize) -> Result<Img> {
        let mut m = self.downsample(factor)?;
        let norm = 1.0 / (factor * factor) as f32;
        for p in &mut m.pixels {
            *p *= norm;
        }
        Ok(m)
    }

    /// Resizes to `width × height` by an integer box downsampling factor, or
    /// returns a copy when the size already matches.
    pub fn fit_to(&self, width: usize, height: usize, variance: bool) -> Result<Img> {
        if self.width == width && self.height == height {
            return Ok(self.clone());
        }
        if width == 0
            || !self.width.is_multiple_of(width)
            || self.width / width * height != self.height
        {
            bail!(
                "reference is {}x{}, cannot serve a {width}x{height} render",
                self.width,
                self.height
            );
        }
        let f = self.width / width;
        if variance {
            self.downsample_variance(f)
        } else {
            self.downsample(f)
        }
    }

    pub fn has_non_finite(&self) -> bool {
        self.pixels.iter().any(|p| !p.is_finite())
    }
}

/// Writes a linear RGB f32 EXR, ZIP-compressed (lossless; 16-line blocks).
pub fn write_exr(path: &Path, img: &Img) -> Result<()> {
    use exr::prelude::*;
    let layer = Layer::new(
        (img.width, img.height),
        LayerAttributes::named("rgb"),
        Encoding::SMALL_LOSSLESS,
        SpecificChannels::rgb(|pos: Vec2<usize>| {
            let p = img.get(pos.x(), pos.y());
            (p.x, p.y, p.z)
        }),
    );
    // Whole or not at all: a temporary file beside it, then a rename.
    let tmp = temporary_beside(path);
    Image::from_layer(layer)
        .write()
        .to_file(&tmp)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
}

/// `path` with `.tmp` appended to its file name.
pub fn temporary_beside(path: &Path) -> std::path::PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Reads the first RGB(A) layer of an EXR as linear RGB.
pub fn read_exr(path: &Path) -> Result<Img> {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |res: Vec2<usize>, _| Img::new(res.width(), res.height()),
        |img: &mut Img, pos: Vec2<usize>, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = img.width;
            img.pixels[pos.y() * w + pos.x()] = Vec3::new(r, g, b);
        },
    )
    .with_context(|| format!("reading {}", path.display()))?;
    Ok(image.layer_data.channel_data.pixels)
}

/// The sRGB transfer function (IEC 61966-2-1), input clamped to [0, 1].
#[inline]
pub fn srgb_encode(v: f32) -> u8 {
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Tone-maps (exposure in stops, clamp, sRGB) to 8-bit RGB bytes.
pub fn to_srgb8(img: &Img, exposure: f32) -> Vec<u8> {
    let k = exposure.exp2();
    img.pixels
        .iter()
        .flat_map(|p| {
            [
                srgb_encode(p.x * k),
                srgb_encode(p.y * k),
                srgb_encode(p.z * k),
            ]
        })
        .collect()
}

/// Writes an sRGB PNG, each pixel enlarged `scale`× (nearest neighbour) so
/// that noise stays visible in the report.
pub fn write_png(path: &Path, img: &Img, exposure: f32, scale: usize) -> Result<()> {
    let scale = scale.max(1);
    let big = Img::from_fn(img.width * scale, img.height * scale, |x, y| {
        img.get(x / scale, y / scale)
    });
    let bytes = to_srgb8(&big, exposure);
    image::save_buffer(
        path,
        &bytes,
        big.width as u32,
        big.height as u32,
        image::ColorType::Rgb8,
    )
    .with_context(|| format!("writing {}", path.display()))
}

/// Places images side by side with a `gap`-pixel white separator.
pub fn hstack(images: &[Img], gap: usize) -> Img {
    let h = images.iter().map(|i| i.height).max().unwrap_or(0);
    let w = images.iter().map(|i| i.width).sum::<usize>() + gap * images.len().saturating_sub(1);
    let mut out = Img::from_fn(w, h, |_, _| Vec3::ONE * 1e3);
    let mut x0 = 0;
    for im in images {
        for y in 0..im.height {
            for x in 0..im.width {
                out.pixels[y * w + x0 + x] = im.get(x, y);
            }
        }
        x0 += im.width + gap;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trip_is_lossless() {
        let img = Img::from_fn(17, 9, |x, y| {
            Vec3::new(x as f32 * 0.37, y as f32 * 1e-3, 1e4 / (1 + x + y) as f32)
        });
        let dir = std::env::temp_dir().join(format!("xtask-exr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.exr");
        write_exr(&p, &img).unwrap();
        let back = read_exr(&p).unwrap();
        assert_eq!(back, img);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn downsample_means_and_variances() {
        let img = Img::from_fn(4, 2, |x, y| Vec3::splat((x + 4 * y) as f32));
        let d = img.downsample(2).unwrap();
        assert_eq!((d.width, d.height), (2, 1));
        assert_eq!(d.get(0, 0), Vec3::splat((0.0 + 1.0 + 4.0 + 5.0) / 4.0));
        let v = Img::from_fn(2, 2, |_, _| Vec3::ONE)
            .downsample_variance(2)
            .unwrap();
        assert_eq!(v.get(0, 0), Vec3::splat(0.25));
        assert!(img.downsample(3).is_err());
        assert!(img.fit_to(3, 1, false).is_err());
        assert_eq!(img.fit_to(4, 2, false).unwrap(), img);
    }

    #[test]
    fn srgb_endpoints() {
        assert_eq!(srgb_encode(0.0), 0);
        assert_eq!(srgb_encode(1.0), 255);
        assert_eq!(srgb_encode(f32::NAN), 0);
        assert!((127..=128).contains(&srgb_encode(0.214_041)));
    }
}
