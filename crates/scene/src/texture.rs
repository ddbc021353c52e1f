//! Colour textures: decoded once to linear RGB, sampled bilinearly.
//!
//! Texture coordinates follow glTF: (0, 0) is the top-left corner of the
//! image (the first pixel in memory), u to the right, v down. The OBJ loader
//! flips v on load (OBJ's v points up) so one convention holds everywhere.

use glam::{Vec2, Vec3};
use lumis_materials::Rgb;

/// How a coordinate outside [0, 1] is wrapped (glTF sampler wrap modes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    /// Tile the image (glTF REPEAT, 10497; the default).
    #[default]
    Repeat,
    /// Clamp to the edge texel (glTF CLAMP_TO_EDGE, 33071).
    Clamp,
    /// Tile with every other copy mirrored (glTF MIRRORED_REPEAT, 33648).
    Mirror,
}

impl Wrap {
    /// Map a texel index into [0, n).
    #[inline]
    fn apply(self, i: i64, n: i64) -> usize {
        let j = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::Clamp => i.clamp(0, n - 1),
            Wrap::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m >= n { 2 * n - 1 - m } else { m }
            }
        };
        j as usize
    }
}

/// A linear-RGB image with wrap modes.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Where it came from (file name or glTF image name), for messages.
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Row-major, top row first, linear Rec. 709 RGB.
    pub pixels: Vec<Rgb>,
    pub wrap_u: Wrap,
    pub wrap_v: Wrap,
    /// The image's alpha channel (linear, row-major like `pixels`); empty
    /// when the image has none or it is all 1.
    pub alpha: Vec<f32>,
}

/// `KHR_texture_transform`: uv′ = T(offset) · R(rotation) · S(scale) · uv,
/// with R = [[cos r, sin r], [−sin r, cos r]] (the extension's matrices, in
/// glTF's uv convention: origin top-left, v down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// Rows of the 2×3 affine matrix.
    pub m: [[f32; 3]; 2],
}

impl Default for UvTransform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl UvTransform {
    /// No transform.
    pub const IDENTITY: UvTransform = UvTransform {
        m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    };

    /// From the extension's `offset`, `rotation` (radians) and `scale`.
    pub fn new(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> UvTransform {
        let (s, c) = rotation.sin_cos();
        UvTransform {
            m: [
                [c * scale[0], s * scale[1], offset[0]],
                [-s * scale[0], c * scale[1], offset[1]],
            ],
        }
    }

    /// The transformed coordinates.
    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let [a, b] = self.m;
        Vec2::new(
            a[0] * uv.x + a[1] * uv.y + a[2],
            b[0] * uv.x + b[1] * uv.y + b[2],
        )
    }
}

/// A material's reference to a texture: which texture, which TEXCOORD set
/// (only 0 is stored by the mesh; the loader warns for others) and its
/// `KHR_texture_transform`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexRef {
    /// Index into the scene's textures.
    pub texture: u32,
    /// The uv transform.
    pub transform: UvTransform,
    /// The TEXCOORD set (0 or 1; the transform's `texCoord` wins).
    pub set: u8,
}

/// glTF `alphaMode` (OBJ `map_d` is a mask with cutoff 0.5).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum AlphaMode {
    /// Alpha ignored.
    #[default]
    Opaque,
    /// Cut out where alpha < cutoff, for every ray.
    Mask(f32),
    /// Present with probability alpha (stochastic transparency).
    Blend,
}

/// The textures of one material beyond the legacy base-colour slot of
/// [`lumis_materials::Material`] (indexed like the scene's materials).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialMaps {
    /// `baseColorTexture` (sRGB), with its transform; replaces
    /// `Material::base_color_texture` when set.
    pub base_color: Option<TexRef>,
    /// `metallicRoughnessTexture` (linear; B = metallic, G = roughness).
    pub metallic_roughness: Option<TexRef>,
    /// `emissiveTexture` (sRGB): the radiance at a point is
    /// `emission_factor` × its texel.
    pub emissive: Option<TexRef>,
    /// `emissiveFactor` × `emissiveStrength` (used with `emissive`).
    pub emission_factor: Rgb,
    /// `normalTexture` (linear, tangent space).
    pub normal: Option<TexRef>,
    /// `normalTexture.scale` (x and y of the decoded normal).
    pub normal_scale: f32,
    /// How alpha is used.
    pub alpha_mode: AlphaMode,
    /// `baseColorFactor`'s alpha.
    pub alpha_factor: f32,
    /// The texture whose opacity multiplies `alpha_factor` (glTF: the base
    /// colour texture's alpha; OBJ: `map_d`).
    pub opacity: Option<TexRef>,
}

impl Default for MaterialMaps {
    fn default() -> Self {
        Self {
            base_color: None,
            metallic_roughness: None,
            emissive: None,
            emission_factor: Rgb::ZERO,
            normal: None,
            normal_scale: 1.0,
            alpha_mode: AlphaMode::Opaque,
            alpha_factor: 1.0,
            opacity: None,
        }
    }
}

/// The sRGB electro-optical transfer function (IEC 61966-2-1): encoded value
/// in [0, 1] to linear.
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl Texture {
    /// A texture from linear pixels. Returns `None` if the size does not match
    /// or is zero.
    pub fn new(
        name: impl Into<String>,
        width: u32,
        height: u32,
        pixels: Vec<Rgb>,
    ) -> Option<Texture> {
        if width == 0 || height == 0 || pixels.len() != width as usize * height as usize {
            return None;
        }
        Some(Texture {
            name: name.into(),
            width,
            height,
            pixels,
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::Repeat,
            alpha: Vec::new(),
        })
    }

    /// A 1×1 texture of one colour.
    pub fn constant(name: impl Into<String>, c: Rgb) -> Texture {
        Texture::new(name, 1, 1, vec![c]).expect("1x1 is a valid size")
    }

    /// Texel (x, y) after wrapping.
    #[inline]
    fn texel(&self, x: i64, y: i64) -> Rgb {
        let xi = self.wrap_u.apply(x, self.width as i64);
        let yi = self.wrap_v.apply(y, self.height as i64);
        self.pixels[yi * self.width as usize + xi]
    }

    /// Bilinear lookup at `uv` with texel centres at half-integers, wrap modes
    /// applied to each of the four texels. Non-finite coordinates read (0, 0).
    ///
    /// ```
    /// use glam::{Vec2, Vec3};
    /// use lumis_scene::Texture;
    /// let t = Texture::new("t", 2, 1, vec![Vec3::ZERO, Vec3::ONE]).unwrap();
    /// // Halfway between the two texel centres.
    /// assert!((t.sample(Vec2::new(0.5, 0.5)) - Vec3::splat(0.5)).length() < 1e-6);
    /// ```
    #[inline]
    pub fn sample(&self, uv: Vec2) -> Rgb {
        self.bilinear(uv, |x, y| self.texel(x, y))
    }

    /// Bilinear lookup of the alpha channel (1 where the image has none), as
    /// [`Texture::sample`] does for colour.
    #[inline]
    pub fn sample_alpha(&self, uv: Vec2) -> f32 {
        if self.alpha.len() != self.pixels.len() {
            return 1.0;
        }
        self.bilinear(uv, |x, y| {
            let xi = self.wrap_u.apply(x, self.width as i64);
            let yi = self.wrap_v.apply(y, self.height as i64);
            self.alpha[yi * self.width as usize + xi]
        })
    }

    /// The opacity a cut-out reads: the alpha channel where there is one,
    /// else the red channel (OBJ `map_d` is often a grey image).
    #[inline]
    pub fn sample_opacity(&self, uv: Vec2) -> f32 {
        if self.alpha.len() == self.pixels.len() {
            self.sample_alpha(uv)
        } else {
            self.sample(uv).x
        }
    }

    #[inline]
    fn bilinear<T>(&self, uv: Vec2, texel: impl Fn(i64, i64) -> T) -> T
    where
        T: Copy
            + std::ops::Sub<Output = T>
            + std::ops::Add<Output = T>
            + std::ops::Mul<f32, Output = T>,
    {
        let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
        // Keep the float-to-int conversion in range for absurd coordinates:
        // wrap repeat/mirror coordinates first (period 2 covers both).
        let reduce = |c: f32, w: Wrap| match w {
            Wrap::Clamp => c.clamp(-1.0, 2.0),
            _ => c - 2.0 * (c * 0.5).floor(),
        };
        let x = reduce(uv.x, self.wrap_u) * self.width as f32 - 0.5;
        let y = reduce(uv.y, self.wrap_v) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let a = texel(x0, y0);
        let b = texel(x0 + 1, y0);
        let c = texel(x0, y0 + 1);
        let d = texel(x0 + 1, y0 + 1);
        let top = a + (b - a) * fx;
        let bottom = c + (d - c) * fx;
        top + (bottom - top) * fy
    }

    /// The mean texel value (used to approximate emissive textures).
    pub fn mean(&self) -> Rgb {
        let sum: glam::DVec3 = self.pixels.iter().map(|p| p.as_dvec3()).sum();
        (sum / self.pixels.len().max(1) as f64).as_vec3()
    }

    /// Decode an encoded PNG or JPEG image whose values are already linear
    /// (metallic-roughness, normal maps) without the sRGB transfer function.
    pub fn decode_linear(name: impl Into<String>, bytes: &[u8]) -> Result<Texture, String> {
        Self::decode(name.into(), bytes, false)
    }

    /// Decode an encoded PNG or JPEG image (sRGB) to a linear texture.
    ///
    /// Decoding is bounded (at most 16384 pixels a side, 2^26 pixels in all,
    /// 512 MiB of decoder memory) so a corrupt header claiming a huge image,
    /// or a tiny compressed file that inflates to one (a "decompression bomb"),
    /// fails cleanly instead of allocating gigabytes.
    pub fn decode_srgb(name: impl Into<String>, bytes: &[u8]) -> Result<Texture, String> {
        Self::decode(name.into(), bytes, true)
    }

    fn decode(name: String, bytes: &[u8], srgb: bool) -> Result<Texture, String> {
        let tf = |x: f32| if srgb { srgb_to_linear(x) } else { x };
        let reader = || {
            let mut r = image::ImageReader::new(std::io::Cursor::new(bytes))
                .with_guessed_format()
                .map_err(|e| format!("image '{name}': {e}"))?;
            let mut limits = image::Limits::default();
            limits.max_image_width = Some(MAX_TEXTURE_SIDE);
            limits.max_image_height = Some(MAX_TEXTURE_SIDE);
            limits.max_alloc = Some(MAX_DECODE_BYTES);
            r.limits(limits);
            Ok::<_, String>(r)
        };
        // Check the claimed size before decoding anything: the linear texture
        // costs 12 bytes a pixel on top of the decoder's own buffer.
        let (w, h) = reader()?
            .into_dimensions()
            .map_err(|e| format!("image '{name}': {e}"))?;
        if w as u64 * h as u64 > MAX_TEXTURE_PIXELS {
            return Err(format!(
                "image '{name}': {w}×{h} is more than {MAX_TEXTURE_PIXELS} pixels"
            ));
        }
        let img = reader()?
            .decode()
            .map_err(|e| format!("image '{name}': {e}"))?;
        let (w, h) = (img.width(), img.height());
        let pixels: Vec<Rgb> = if img.color().bytes_per_pixel() / img.color().channel_count() == 1 {
            // 8-bit channels: convert through a 256-entry table, no f32 copy.
            let lut: [f32; 256] = std::array::from_fn(|i| tf(i as f32 / 255.0));
            img.to_rgb8()
                .pixels()
                .map(|p| Vec3::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]))
                .collect()
        } else {
            img.to_rgb32f()
                .pixels()
                .map(|p| {
                    // Float images may hold anything; keep texels finite and in [0, 1].
                    let c = |x: f32| {
                        if x.is_finite() {
                            tf(x.clamp(0.0, 1.0))
                        } else {
                            0.0
                        }
                    };
                    Vec3::new(c(p[0]), c(p[1]), c(p[2]))
                })
                .collect()
        };
        let alpha: Vec<f32> = if img.color().has_alpha() {
            match &img {
                image::DynamicImage::ImageRgba8(_) | image::DynamicImage::ImageLumaA8(_) => img
                    .to_rgba8()
                    .pixels()
                    .map(|p| p[3] as f32 / 255.0)
                    .collect(),
                _ => img
                    .to_rgba32f()
                    .pixels()
                    .map(|p| {
                        if p[3].is_finite() {
                            p[3].clamp(0.0, 1.0)
                        } else {
                            1.0
                        }
                    })
                    .collect(),
            }
        } else {
            Vec::new()
        };
        let mut t = Texture::new(name.clone(), w, h, pixels)
            .ok_or_else(|| format!("image '{name}': empty image"))?;
        if alpha.iter().any(|&a| a < 1.0) {
            t.alpha = alpha;
        }
        Ok(t)
    }
}

/// Largest accepted texture side, in pixels.
const MAX_TEXTURE_SIDE: u32 = 16384;
/// Largest accepted texture, in pixels (2^26: 8192 × 8192; 768 MiB as linear RGB).
const MAX_TEXTURE_PIXELS: u64 = 1 << 26;
/// Memory the image decoder may allocate.
const MAX_DECODE_BYTES: u64 = 512 << 20;

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> Texture {
        // 4×1: texel i has value i.
        Texture::new("r", 4, 1, (0..4).map(|i| Vec3::splat(i as f32)).collect()).unwrap()
    }

    #[test]
    fn wrap_modes() {
        assert_eq!(Wrap::Repeat.apply(-1, 4), 3);
        assert_eq!(Wrap::Repeat.apply(5, 4), 1);
        assert_eq!(Wrap::Clamp.apply(-3, 4), 0);
        assert_eq!(Wrap::Clamp.apply(9, 4), 3);
        assert_eq!(Wrap::Mirror.apply(-1, 4), 0);
        assert_eq!(Wrap::Mirror.apply(4, 4), 3);
        assert_eq!(Wrap::Mirror.apply(7, 4), 0);
        assert_eq!(Wrap::Mirror.apply(8, 4), 0);
    }

    #[test]
    fn bilinear_and_wrap_sampling() {
        let mut t = ramp();
        // Texel centre of texel 1 is u = 1.5/4.
        assert!((t.sample(Vec2::new(1.5 / 4.0, 0.5)).x - 1.0).abs() < 1e-5);
        assert!((t.sample(Vec2::new(2.0 / 4.0, 0.5)).x - 1.5).abs() < 1e-5);
        // Repeat: u = 0 blends texel 3 and texel 0.
        assert!((t.sample(Vec2::new(0.0, 0.5)).x - 1.5).abs() < 1e-5);
        t.wrap_u = Wrap::Clamp;
        assert!((t.sample(Vec2::new(0.0, 0.5)).x - 0.0).abs() < 1e-5);
        assert!((t.sample(Vec2::new(7.0, 0.5)).x - 3.0).abs() < 1e-5);
        t.wrap_u = Wrap::Mirror;
        assert!((t.sample(Vec2::new(0.0, 0.5)).x - 0.0).abs() < 1e-5);
        assert!((t.sample(Vec2::new(1.0 + 0.5 / 4.0, 0.5)).x - 3.0).abs() < 1e-5);
        for u in [f32::NAN, f32::INFINITY, -1e30, 1e30] {
            assert!(t.sample(Vec2::new(u, u)).is_finite());
        }
    }

    /// Pixel-exact lookups through `KHR_texture_transform` and each wrap
    /// mode: texel centres of a 4×2 ramp land exactly on their values.
    #[test]
    fn texture_transform_and_wraps_are_pixel_exact() {
        let px: Vec<Rgb> = (0..8).map(|i| Vec3::splat(i as f32)).collect();
        let mut t = Texture::new("r", 4, 2, px).unwrap();
        // Offset by one texel in u, scale 2 in v.
        let tr = UvTransform::new([0.25, 0.0], 0.0, [1.0, 2.0]);
        // uv (0.125, 0.125) → (0.375, 0.25): texel (1, 0).
        assert_eq!(
            t.sample(tr.apply(Vec2::new(0.125, 0.125))),
            Vec3::splat(1.0)
        );
        // Rotation by π/2: (u, v) → (v, −u) (R = [[c, s], [−s, c]]).
        let rot = UvTransform::new([0.0, 0.0], std::f32::consts::FRAC_PI_2, [1.0, 1.0]);
        let uv = rot.apply(Vec2::new(0.25, 0.625));
        assert!((uv - Vec2::new(0.625, -0.25)).length() < 1e-6);
        // Repeat: v = −0.25 is row 1 (v = 0.75), u = 0.625 is texel 2 → 6.
        assert_eq!(t.sample(Vec2::new(0.625, -0.25)), Vec3::splat(6.0));
        // Mirror: u = 1.125 mirrors to 0.875 → texel 3; v = 0.25 row 0.
        t.wrap_u = Wrap::Mirror;
        assert_eq!(t.sample(Vec2::new(1.125, 0.25)), Vec3::splat(3.0));
        assert_eq!(t.sample(Vec2::new(-0.125, 0.25)), Vec3::splat(0.0));
        // Clamp: far outside reads the edge texel exactly.
        t.wrap_u = Wrap::Clamp;
        t.wrap_v = Wrap::Clamp;
        assert_eq!(t.sample(Vec2::new(5.0, 0.25)), Vec3::splat(3.0));
        assert_eq!(t.sample(Vec2::new(-3.0, 9.0)), Vec3::splat(4.0));
        assert_eq!(
            UvTransform::IDENTITY.apply(Vec2::new(0.3, 0.7)),
            Vec2::new(0.3, 0.7)
        );
    }

    #[test]
    fn srgb_decode() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_to_linear(0.5) - 0.214).abs() < 1e-3);
        assert!(Texture::decode_srgb("bad", b"not an image").is_err());
    }
}
