//! Partial renders: an EXR image that is the mean of a known set of passes,
//! with the provenance needed to merge it with others or to continue it.
//!
//! A lumis image is a deterministic function of (scene, settings, seed, pass
//! index), and every pass is an unbiased estimate of the whole image, so
//! passes rendered anywhere can be averaged: the mean of passes `P ∪ Q`
//! (disjoint) is `(|P| · mean_P + |Q| · mean_Q) / (|P| + |Q|)`. `lumis render`
//! stores in every EXR it writes, as custom header attributes of its layer:
//!
//! | attribute          | value (text)                                              |
//! |--------------------|-----------------------------------------------------------|
//! | `lumis.version`    | the lumis version that rendered it                        |
//! | `lumis.scene`      | SHA-256 of the scene file and every file it references    |
//! | `lumis.settings`   | SHA-256 of `lumis.setup` below                            |
//! | `lumis.setup`      | the settings that change the image, as text (see `shard.rs`) |
//! | `lumis.passes`     | the pass indices held, as ranges ([`PassSet`] text form)  |
//! | `lumis.passCount`  | their number (a consistency check)                        |
//!
//! The pixels are the f32 mean of the passes: merging is exact up to float
//! rounding (the film sums in f64; one f32 rounding per part).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, BufReader, Read};
use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail, ensure};
use glam::{DVec3, Vec3};
use sha2::{Digest, Sha256};

use crate::Image;

/// Attribute names (at most 31 bytes: the short form of OpenEXR names).
pub const ATTR_VERSION: &str = "lumis.version";
/// SHA-256 of the scene's files.
pub const ATTR_SCENE: &str = "lumis.scene";
/// SHA-256 of [`ATTR_SETUP`].
pub const ATTR_SETTINGS: &str = "lumis.settings";
/// The settings as text (so a mismatch can say which setting differs).
pub const ATTR_SETUP: &str = "lumis.setup";
/// The passes held, [`PassSet`] text form.
pub const ATTR_PASSES: &str = "lumis.passes";
/// Number of passes held.
pub const ATTR_PASS_COUNT: &str = "lumis.passCount";

/// Most ranges a pass set may hold (a parsed header beyond it is refused
/// rather than expanded into memory).
pub const MAX_RANGES: usize = 1 << 22;

/// A set of pass indices: sorted, disjoint, non-adjacent half-open ranges.
///
/// Text form (header attribute, messages): comma-separated terms, each `a`
/// (one pass), `a-b` (passes a to b inclusive) or `a-b:s` (a, a+s, …, b: a
/// shard's passes), in increasing order.
///
/// ```
/// use lumis_cli::partial::PassSet;
/// let s = PassSet::from_indices((1..20).step_by(4)).unwrap();
/// assert_eq!(s.to_string(), "1-17:4");
/// assert_eq!(PassSet::parse("1-17:4").unwrap(), s);
/// let all = s.union(&PassSet::range(0, 1)).unwrap();
/// assert_eq!(all.to_string(), "0-1,5-17:4");
/// ```
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PassSet {
    ranges: Vec<Range<u64>>,
}

impl PassSet {
    /// The empty set.
    pub fn new() -> PassSet {
        PassSet::default()
    }

    /// Passes `start..end`.
    pub fn range(start: u64, end: u64) -> PassSet {
        let mut s = PassSet::new();
        if start < end {
            s.ranges.push(start..end);
        }
        s
    }

    /// The set of `indices`; `Err(i)` names the first index given twice.
    pub fn from_indices(indices: impl IntoIterator<Item = u64>) -> Result<PassSet, u64> {
        let mut v: Vec<u64> = indices.into_iter().collect();
        v.sort_unstable();
        if let Some(w) = v.windows(2).find(|w| w[0] == w[1]) {
            return Err(w[0]);
        }
        let mut s = PassSet::new();
        for i in v {
            s.push_sorted(i..i + 1);
        }
        Ok(s)
    }

    /// Appends a range that starts after every range held (merging adjacent ones).
    fn push_sorted(&mut self, r: Range<u64>) {
        debug_assert!(self.ranges.last().is_none_or(|l| l.end <= r.start));
        match self.ranges.last_mut() {
            Some(last) if last.end == r.start => last.end = r.end,
            _ => self.ranges.push(r),
        }
    }

    /// Number of passes.
    pub fn len(&self) -> u64 {
        self.ranges.iter().map(|r| r.end - r.start).sum()
    }

    /// Whether no pass is held.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }

    /// Whether pass `i` is held.
    pub fn contains(&self, i: u64) -> bool {
        let k = self.ranges.partition_point(|r| r.end <= i);
        self.ranges.get(k).is_some_and(|r| r.start <= i)
    }

    /// The ranges, increasing.
    pub fn ranges(&self) -> &[Range<u64>] {
        &self.ranges
    }

    /// The union of two disjoint sets; `Err(i)` names the smallest pass both hold.
    pub fn union(&self, other: &PassSet) -> Result<PassSet, u64> {
        let mut out = PassSet::new();
        let (mut a, mut b) = (
            self.ranges.iter().peekable(),
            other.ranges.iter().peekable(),
        );
        loop {
            let from_a = match (a.peek(), b.peek()) {
                (Some(x), Some(y)) => {
                    if x.start < y.end && y.start < x.end {
                        return Err(x.start.max(y.start));
                    }
                    x.start < y.start
                }
                (Some(_), None) => true,
                (None, Some(_)) => false,
                (None, None) => break,
            };
            let next = if from_a { a.next() } else { b.next() };
            if let Some(r) = next {
                out.push_sorted(r.clone());
            }
        }
        Ok(out)
    }

    /// Parses the text form (see [`PassSet`]).
    pub fn parse(text: &str) -> Result<PassSet, String> {
        let mut s = PassSet::new();
        if text.trim().is_empty() {
            return Ok(s);
        }
        let num = |t: &str| -> Result<u64, String> {
            t.trim()
                .parse::<u64>()
                .map_err(|_| format!("'{t}' is not a pass index"))
        };
        let mut prev_end: Option<u64> = None;
        for term in text.split(',') {
            let (span, step) = match term.split_once(':') {
                Some((a, s)) => (a, num(s)?),
                None => (term, 1),
            };
            let (a, b) = match span.split_once('-') {
                Some((a, b)) => (num(a)?, num(b)?),
                None => (num(span)?, num(span)?),
            };
            if b < a || step == 0 || (b - a) % step != 0 || b == u64::MAX {
                return Err(format!("bad pass range '{term}'"));
            }
            if prev_end.is_some_and(|e| a < e) {
                return Err(format!(
                    "pass ranges not increasing and disjoint at '{term}'"
                ));
            }
            if step == 1 {
                s.push_sorted(a..b + 1);
            } else {
                let n = (b - a) / step + 1;
                if s.ranges.len() as u64 + n > MAX_RANGES as u64 {
                    return Err(format!("too many pass ranges (more than {MAX_RANGES})"));
                }
                for k in 0..n {
                    let i = a + k * step;
                    s.push_sorted(i..i + 1);
                }
            }
            if s.ranges.len() > MAX_RANGES {
                return Err(format!("too many pass ranges (more than {MAX_RANGES})"));
            }
            prev_end = Some(b + 1);
        }
        Ok(s)
    }
}

impl std::fmt::Display for PassSet {
    /// Single passes in arithmetic progression (three or more) become `a-b:s`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = &self.ranges;
        let mut out = String::new();
        let mut i = 0;
        while i < r.len() {
            if !out.is_empty() {
                out.push(',');
            }
            let single = |k: usize| r[k].end - r[k].start == 1;
            if single(i) && i + 2 < r.len() && single(i + 1) && single(i + 2) {
                let step = r[i + 1].start - r[i].start;
                if r[i + 2].start - r[i + 1].start == step {
                    let mut j = i + 2;
                    while j + 1 < r.len() && single(j + 1) && r[j + 1].start - r[j].start == step {
                        j += 1;
                    }
                    let _ = write!(out, "{}-{}:{step}", r[i].start, r[j].start);
                    i = j + 1;
                    continue;
                }
            }
            if single(i) {
                let _ = write!(out, "{}", r[i].start);
            } else {
                let _ = write!(out, "{}-{}", r[i].start, r[i].end - 1);
            }
            i += 1;
        }
        f.write_str(&out)
    }
}

/// Where an image comes from: everything that must agree for two partial
/// renders to be merged.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Provenance {
    /// lumis version.
    pub version: String,
    /// Hex SHA-256 of the scene's files ([`hash_scene_files`]).
    pub scene: String,
    /// Hex SHA-256 of `setup`.
    pub settings: String,
    /// The settings that change the image, as text.
    pub setup: String,
}

impl Provenance {
    /// This lumis version, the scene hash and the settings text (hashed here).
    pub fn new(scene: String, setup: String) -> Provenance {
        Provenance {
            version: env!("CARGO_PKG_VERSION").to_owned(),
            scene,
            settings: hex(&Sha256::digest(setup.as_bytes())),
            setup,
        }
    }

    /// `None` when `other` matches; else what differs, for an error message.
    pub fn mismatch(&self, other: &Provenance) -> Option<String> {
        if self.version != other.version {
            return Some(format!(
                "rendered by lumis {} (expected {})",
                other.version, self.version
            ));
        }
        if self.scene != other.scene {
            return Some(format!(
                "rendered from a different scene (scene files hash {} vs {})",
                short(&other.scene),
                short(&self.scene)
            ));
        }
        if self.settings != other.settings {
            return Some(format!(
                "rendered with different settings ({})",
                setup_difference(&self.setup, &other.setup)
            ));
        }
        None
    }
}

fn short(h: &str) -> &str {
    &h[..h.len().min(12)]
}

/// The first `name: value` line that differs between two setup texts.
fn setup_difference(expected: &str, got: &str) -> String {
    let lines = |t: &str| -> Vec<String> {
        t.lines()
            .map(|l| l.trim().trim_end_matches(',').to_owned())
            .collect()
    };
    let (e, g) = (lines(expected), lines(got));
    for k in 0..e.len().max(g.len()) {
        let (a, b) = (e.get(k), g.get(k));
        if a != b {
            let nothing = "<nothing>".to_owned();
            return format!(
                "{} instead of {}",
                b.unwrap_or(&nothing),
                a.unwrap_or(&nothing)
            );
        }
    }
    "settings hash differs".to_owned()
}

/// A partial render: the f32 mean of `passes`, and where it comes from.
#[derive(Clone, Debug, PartialEq)]
pub struct Partial {
    /// The mean of the passes.
    pub image: Image,
    /// The passes averaged.
    pub passes: PassSet,
    /// Scene, settings and version.
    pub provenance: Provenance,
}

/// Lower-case hex of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(2 * bytes.len());
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// SHA-256 of a file's contents, streamed; errors name the file.
pub fn hash_file(path: &Path) -> Result<String> {
    let f = File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut r = BufReader::with_capacity(1 << 16, f);
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = r
            .read(&mut buf)
            .with_context(|| format!("cannot read {}", path.display()))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(&h.finalize()))
}

/// SHA-256 over the contents of `files` in order (each as its own hash, so
/// file boundaries count). Paths do not enter: the same scene copied to
/// another directory or machine hashes the same.
pub fn hash_scene_files(files: &[PathBuf]) -> Result<String> {
    let mut h = Sha256::new();
    for f in files {
        h.update(hash_file(f)?.as_bytes());
        h.update(b"\n");
    }
    Ok(hex(&h.finalize()))
}

/// The scene file and every file it references, transitively, in a stable
/// order without repeats: manifest includes (and any string value of a
/// manifest naming an existing file: environment maps, say), glTF buffers and
/// images given by URI, OBJ `mtllib` files and MTL texture maps. References
/// that do not exist are left out (the loader reports them).
pub fn scene_files(path: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    collect_files(path, 0, &mut out)?;
    Ok(out)
}

fn collect_files(path: &Path, depth: u32, out: &mut Vec<PathBuf>) -> Result<()> {
    let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    if out
        .iter()
        .any(|p: &PathBuf| p.canonicalize().ok().as_ref() == Some(&key))
        || depth > 16
    {
        return Ok(());
    }
    if !path.is_file() {
        if depth == 0 {
            bail!("{}: no such file", path.display());
        }
        return Ok(());
    }
    out.push(path.to_path_buf());
    let dir = path.parent().unwrap_or(Path::new("."));
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let mut refs: Vec<String> = Vec::new();
    match ext.as_str() {
        "toml" => {
            if let Ok(text) = std::fs::read_to_string(path)
                && let Ok(v) = toml::from_str::<toml::Table>(&text)
            {
                strings_of_toml(&toml::Value::Table(v), &mut refs);
            }
        }
        "gltf" => {
            if let Ok(bytes) = std::fs::read(path)
                && let Ok(v) = serde_json::from_slice::<serde_json::Value>(&bytes)
            {
                uris_of_gltf(&v, &mut refs);
            }
        }
        "glb" => {
            if let Ok(bytes) = std::fs::read(path)
                && let Some(json) = glb_json(&bytes)
                && let Ok(v) = serde_json::from_slice::<serde_json::Value>(json)
            {
                uris_of_gltf(&v, &mut refs);
            }
        }
        "obj" | "mtl" => {
            if let Ok(text) = std::fs::read_to_string(path) {
                for line in text.lines() {
                    let line = line.trim();
                    let Some((key, rest)) = line.split_once(char::is_whitespace) else {
                        continue;
                    };
                    let k = key.to_ascii_lowercase();
                    if k == "mtllib"
                        || k.starts_with("map_")
                        || ["bump", "disp", "decal", "refl", "norm"].contains(&k.as_str())
                    {
                        // The whole rest (names with spaces) and its last word
                        // (after options such as `-bm 1`).
                        refs.push(rest.trim().to_owned());
                        if let Some(last) = rest.split_whitespace().last() {
                            refs.push(last.to_owned());
                        }
                        if k == "mtllib" {
                            refs.extend(rest.split_whitespace().map(str::to_owned));
                        }
                    }
                }
            }
        }
        _ => {}
    }
    for r in refs {
        if r.is_empty() || r.starts_with("data:") {
            continue;
        }
        let decoded = percent_decode(&r);
        let p = dir.join(&decoded);
        if p.is_file() {
            collect_files(&p, depth + 1, out)?;
        }
    }
    Ok(())
}

fn strings_of_toml(v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::String(s) => out.push(s.clone()),
        toml::Value::Array(a) => a.iter().for_each(|x| strings_of_toml(x, out)),
        toml::Value::Table(t) => t.values().for_each(|x| strings_of_toml(x, out)),
        _ => {}
    }
}

fn uris_of_gltf(v: &serde_json::Value, out: &mut Vec<String>) {
    for key in ["buffers", "images"] {
        if let Some(arr) = v.get(key).and_then(|a| a.as_array()) {
            for item in arr {
                if let Some(u) = item.get("uri").and_then(|u| u.as_str()) {
                    out.push(u.to_owned());
                }
            }
        }
    }
}

/// The JSON chunk of a GLB container.
fn glb_json(bytes: &[u8]) -> Option<&[u8]> {
    if bytes.len() < 20 || &bytes[0..4] != b"glTF" || &bytes[16..20] != b"JSON" {
        return None;
    }
    let len = u32::from_le_bytes(bytes[12..16].try_into().ok()?) as usize;
    bytes.get(20..20usize.checked_add(len)?)
}

/// `%20` etc. of a URI; anything malformed is kept as it is.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hexpair = b
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok());
        if b[i] == b'%'
            && let Some(Ok(v)) = hexpair.map(|h| u8::from_str_radix(h, 16))
        {
            out.push(v);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).unwrap_or_else(|_| s.to_owned())
}

/// ASCII-only text for an EXR attribute (others as `\u{..}` escapes).
fn ascii(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii() {
                c.to_string()
            } else {
                c.escape_unicode().to_string()
            }
        })
        .collect()
}

/// Writes `partial` as a linear f32 RGB EXR with its provenance attributes,
/// atomically ([`crate::write_atomic`]).
pub fn write_partial_exr(path: &Path, partial: &Partial) -> Result<()> {
    use exr::meta::attribute::{AttributeValue, Text};
    use exr::prelude::{
        Encoding, Image as ExrImage, LayerAttributes, SpecificChannels, Vec2 as ExrVec2,
        WritableImage,
    };
    let image = &partial.image;
    ensure!(
        image.width > 0
            && image.height > 0
            && image.pixels.len() == image.width as usize * image.height as usize,
        "cannot write {}: bad image {}x{}",
        path.display(),
        image.width,
        image.height
    );
    let w = image.width as usize;
    let pr = &partial.provenance;
    let mut attrs = LayerAttributes::default();
    let mut put = |k: &str, v: &str| {
        attrs.other.insert(
            Text::new_or_panic(k),
            AttributeValue::Text(Text::new_or_panic(ascii(v))),
        );
    };
    put(ATTR_VERSION, &pr.version);
    put(ATTR_SCENE, &pr.scene);
    put(ATTR_SETTINGS, &pr.settings);
    put(ATTR_SETUP, &pr.setup);
    put(ATTR_PASSES, &partial.passes.to_string());
    put(ATTR_PASS_COUNT, &partial.passes.len().to_string());
    attrs.software_name = Some(Text::new_or_panic(format!("lumis {}", pr.version)));
    let channels = SpecificChannels::rgb(|ExrVec2(x, y): ExrVec2<usize>| {
        let p = image.pixels[y * w + x];
        (p.x, p.y, p.z)
    });
    let layer = exr::prelude::Layer::new(
        (w, image.height as usize),
        attrs,
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let exr_image = ExrImage::from_layer(layer);
    crate::write_atomic(path, |file| {
        exr_image
            .write()
            .to_buffered(file)
            .map_err(|e| io::Error::other(e.to_string()))
    })
}

/// Reads a partial render written by [`write_partial_exr`] (any EXR that
/// `lumis render` wrote). Errors name the file: not an EXR, truncated, or an
/// EXR without lumis's attributes.
pub fn read_partial_exr(path: &Path) -> Result<Partial> {
    use exr::meta::MetaData;
    use exr::meta::attribute::AttributeValue;
    if !path.is_file() {
        bail!("{}: no such file", path.display());
    }
    let meta = MetaData::read_from_file(path, false)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot read OpenEXR image {}", path.display()))?;
    let header = meta
        .headers
        .first()
        .with_context(|| format!("{}: OpenEXR image without a layer", path.display()))?;
    let mut text: HashMap<String, String> = HashMap::new();
    for (k, v) in header
        .own_attributes
        .other
        .iter()
        .chain(header.shared_attributes.other.iter())
    {
        if let AttributeValue::Text(t) = v {
            text.insert(k.to_string(), t.to_string());
        }
    }
    let get = |k: &str| -> Result<String> {
        text.get(k).cloned().with_context(|| {
            format!(
                "{}: not a lumis render (the OpenEXR header has no {k} attribute)",
                path.display()
            )
        })
    };
    let version = get(ATTR_VERSION)?;
    let scene = get(ATTR_SCENE)?;
    let settings = get(ATTR_SETTINGS)?;
    let setup = get(ATTR_SETUP)?;
    let passes = PassSet::parse(&get(ATTR_PASSES)?)
        .map_err(|e| anyhow::anyhow!("{}: bad {ATTR_PASSES} attribute: {e}", path.display()))?;
    let count: u64 = get(ATTR_PASS_COUNT)?
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("{}: bad {ATTR_PASS_COUNT} attribute", path.display()))?;
    ensure!(
        count == passes.len() && count > 0,
        "{}: {ATTR_PASS_COUNT} is {count} but {ATTR_PASSES} holds {} passes",
        path.display(),
        passes.len()
    );
    let expected = hex(&Sha256::digest(setup.as_bytes()));
    ensure!(
        expected == settings,
        "{}: the {ATTR_SETTINGS} hash does not match {ATTR_SETUP} (edited header?)",
        path.display()
    );
    let image = crate::read_exr(path)?;
    if let Some(p) = image.pixels.iter().position(|p| !p.is_finite()) {
        bail!(
            "{}: pixel ({}, {}) is not finite",
            path.display(),
            p % image.width as usize,
            p / image.width as usize
        );
    }
    Ok(Partial {
        image,
        passes,
        provenance: Provenance {
            version,
            scene,
            settings,
            setup,
        },
    })
}

/// Pass-weighted mean of partial images of one size (f64 accumulation).
pub fn weighted_mean(parts: &[(&Image, u64)]) -> Image {
    let (w, h) = (parts[0].0.width, parts[0].0.height);
    let total: u64 = parts.iter().map(|p| p.1).sum();
    let mut acc = vec![DVec3::ZERO; parts[0].0.pixels.len()];
    for (img, n) in parts {
        debug_assert!(img.width == w && img.height == h);
        let n = *n as f64;
        for (a, p) in acc.iter_mut().zip(&img.pixels) {
            *a += p.as_dvec3() * n;
        }
    }
    let inv = 1.0 / total.max(1) as f64;
    Image {
        width: w,
        height: h,
        pixels: acc
            .into_iter()
            .map(|a| (a * inv).as_vec3())
            .collect::<Vec<Vec3>>(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pass_set_text_round_trips() {
        for s in [
            PassSet::new(),
            PassSet::range(0, 20),
            PassSet::from_indices([3, 7, 11, 15, 20, 21, 22, 40]).unwrap(),
            PassSet::from_indices([0, 2]).unwrap(),
            PassSet::from_indices((2..100).step_by(3)).unwrap(),
        ] {
            let t = s.to_string();
            assert_eq!(PassSet::parse(&t).unwrap(), s, "{t}");
        }
        assert_eq!(
            PassSet::from_indices([3, 7, 11, 15, 20, 21, 22, 40])
                .unwrap()
                .to_string(),
            "3-15:4,20-22,40"
        );
        assert_eq!(PassSet::from_indices([1, 1]), Err(1));
    }

    #[test]
    fn pass_set_rejects_bad_text() {
        for t in ["x", "3-1", "1-4:2", "0-3,2", "5,4", "1-2:0", "-1"] {
            assert!(PassSet::parse(t).is_err(), "{t}");
        }
        assert!(PassSet::parse("0-100000000000:2").is_err());
    }

    #[test]
    fn union_finds_overlaps() {
        let a = PassSet::from_indices((0..10).step_by(3)).unwrap();
        let b = PassSet::from_indices((1..10).step_by(3)).unwrap();
        let u = a.union(&b).unwrap();
        assert_eq!(u.len(), 7);
        assert!(u.contains(4) && !u.contains(5));
        assert_eq!(u.union(&PassSet::range(8, 12)), Err(9));
        assert_eq!(a.union(&PassSet::range(0, 1)), Err(0));
    }
}
