//! Convergence plots (plotters): relMSE against time and against the ray
//! budget, log–log, one line per integrator, as PNG and SVG.
//!
//! Text needs a font. plotters is built with its pure-Rust `ab_glyph`
//! backend (no fontconfig/freetype at build time); a TrueType font is looked
//! up at run time ([`ensure_font`]). Without one the plots are drawn without
//! text, and the report's tables carry the numbers.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One line of a plot.
pub struct Series {
    pub label: String,
    /// (x, y) points, x ascending.
    pub points: Vec<(f64, f64)>,
}

/// Fixed colours per integrator (bsdf, nee, mis) and a fallback.
pub fn colour(label: &str) -> RGBColor {
    // `mis-independent` etc.: the integrator's colour, lighter.
    if let Some((base, _)) = label.split_once('-') {
        let RGBColor(r, g, b) = colour(base);
        let lighten = |c: u8| c + (255 - c) / 2;
        return RGBColor(lighten(r), lighten(g), lighten(b));
    }
    match label {
        "bsdf" => RGBColor(0xd6, 0x27, 0x28),
        "nee" => RGBColor(0x1f, 0x77, 0xb4),
        "mis" => RGBColor(0x2c, 0xa0, 0x2c),
        _ => RGBColor(0x55, 0x55, 0x55),
    }
}

const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/Library/Fonts/Arial.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

fn find_font_file() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("LUMIS_FONT")
        .map(PathBuf::from)
        .filter(|p| p.is_file())
    {
        return Some(p);
    }
    if let Some(p) = FONT_CANDIDATES
        .iter()
        .map(PathBuf::from)
        .find(|p| p.is_file())
    {
        return Some(p);
    }
    // Any TrueType font under the usual root, breadth first, bounded.
    let mut dirs = vec![PathBuf::from("/usr/share/fonts")];
    let mut seen = 0;
    while let Some(d) = dirs.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            seen += 1;
            if seen > 5000 {
                return None;
            }
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else if p
                .extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| x.eq_ignore_ascii_case("ttf"))
            {
                return Some(p);
            }
        }
    }
    None
}

/// Registers a system TrueType font as plotters' sans-serif, once. Returns
/// the font's path, or None when the machine has no font (plots then carry
/// no text).
pub fn ensure_font() -> Option<&'static Path> {
    static FONT: OnceLock<Option<PathBuf>> = OnceLock::new();
    FONT.get_or_init(|| {
        let path = find_font_file()?;
        let bytes: &'static [u8] = Box::leak(std::fs::read(&path).ok()?.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).ok()?;
        Some(path)
    })
    .as_deref()
}

/// Bounds of the positive values, padded by a fraction of a decade.
fn log_bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.filter(|v| *v > 0.0 && v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    if hi / lo < 1.5 {
        (lo / 1.5, hi * 1.5)
    } else {
        (lo / 1.25, hi * 1.25)
    }
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_desc: &str,
    series: &[Series],
    text: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (x0, x1) = log_bounds(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let (y0, y1) = log_bounds(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let mut b = ChartBuilder::on(area);
    b.margin(12);
    if text {
        b.caption(title, ("sans-serif", 20))
            .x_label_area_size(40)
            .y_label_area_size(64);
    } else {
        b.x_label_area_size(4).y_label_area_size(4);
    }
    let mut chart = b
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(|e| anyhow!("plot: {e}"))?;
    {
        let mut mesh = chart.configure_mesh();
        mesh.light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(200, 200, 200));
        if text {
            mesh.x_desc(x_desc)
                .y_desc("relMSE (0.1% trimmed)")
                .x_label_formatter(&|v| fmt_tick(*v))
                .y_label_formatter(&|v| fmt_tick(*v))
                .label_style(("sans-serif", 14));
        } else {
            // No font: no labels, and no axes either (plotters measures the
            // axis label area with the font even when there are no labels).
            mesh.x_labels(0)
                .y_labels(0)
                .disable_x_axis()
                .disable_y_axis();
        }
        mesh.draw().map_err(|e| anyhow!("plot: {e}"))?;
    }
    for s in series {
        let c = colour(&s.label);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0 > 0.0 && p.1 > 0.0)
            .collect();
        let line = chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(|e| anyhow!("plot: {e}"))?;
        if text {
            line.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
            });
        }
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(|e| anyhow!("plot: {e}"))?;
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
    }
    Ok(())
}

/// Tick labels: plain numbers between 0.01 and 10⁴, exponents outside.
pub fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&a) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// The two panels of one scene: relMSE vs seconds, relMSE vs rays/pixel.
pub struct ConvergencePlot<'a> {
    pub scene: &'a str,
    pub vs_time: &'a [Series],
    pub vs_budget: &'a [Series],
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    p: &ConvergencePlot,
    text: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
    let (l, r) = root.split_horizontally(root.dim_in_pixel().0 / 2);
    panel(
        &l,
        &format!("{}: relMSE vs time", p.scene),
        "render time (s)",
        p.vs_time,
        text,
    )?;
    panel(
        &r,
        &format!("{}: relMSE vs ray budget", p.scene),
        "rays per pixel",
        p.vs_budget,
        text,
    )?;
    root.present().map_err(|e| anyhow!("plot: {e}"))?;
    Ok(())
}

pub const PLOT_SIZE: (u32, u32) = (1000, 420);

/// Writes `<stem>.svg` and `<stem>.png`. Returns whether text was drawn.
pub fn write_convergence(dir: &Path, stem: &str, p: &ConvergencePlot) -> Result<bool> {
    let text = ensure_font().is_some();
    let svg = dir.join(format!("{stem}.svg"));
    draw(
        SVGBackend::new(&svg, PLOT_SIZE).into_drawing_area(),
        p,
        text,
    )?;
    let png = dir.join(format!("{stem}.png"));
    draw(
        BitMapBackend::new(&png, PLOT_SIZE).into_drawing_area(),
        p,
        text,
    )?;
    Ok(text)
}

/// The same plot as an SVG string (tests).
#[cfg(test)]
pub fn convergence_svg(p: &ConvergencePlot, text: bool) -> Result<String> {
    let mut s = String::new();
    draw(
        SVGBackend::with_string(&mut s, PLOT_SIZE).into_drawing_area(),
        p,
        text,
    )?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> Vec<Series> {
        ["bsdf", "nee", "mis"]
            .iter()
            .enumerate()
            .map(|(i, l)| Series {
                label: l.to_string(),
                points: [16.0, 64.0, 256.0]
                    .iter()
                    .map(|&b: &f64| (b, (i + 1) as f64 / b))
                    .collect(),
            })
            .collect()
    }

    #[test]
    fn draws_without_text() {
        let s = demo();
        let p = ConvergencePlot {
            scene: "demo",
            vs_time: &s,
            vs_budget: &s,
        };
        let svg = convergence_svg(&p, false).unwrap();
        assert!(svg.contains("<svg") && svg.contains("polyline"));
        // A bitmap without a font must not panic either.
        let mut buf = vec![0u8; (PLOT_SIZE.0 * PLOT_SIZE.1 * 3) as usize];
        draw(
            BitMapBackend::with_buffer(&mut buf, PLOT_SIZE).into_drawing_area(),
            &p,
            false,
        )
        .unwrap();
    }

    #[test]
    fn draws_with_text_when_a_font_exists() {
        if ensure_font().is_none() {
            eprintln!("note: no TrueType font on this machine; text plot test skipped");
            return;
        }
        let s = demo();
        let p = ConvergencePlot {
            scene: "demo",
            vs_time: &s,
            vs_budget: &s,
        };
        let svg = convergence_svg(&p, true).unwrap();
        assert!(svg.contains("relMSE") && svg.contains("mis"));
        let mut buf = vec![0u8; (PLOT_SIZE.0 * PLOT_SIZE.1 * 3) as usize];
        draw(
            BitMapBackend::with_buffer(&mut buf, PLOT_SIZE).into_drawing_area(),
            &p,
            true,
        )
        .unwrap();
        assert!(buf.iter().any(|&b| b < 128), "nothing drawn");
    }

    #[test]
    fn tick_format() {
        assert_eq!(fmt_tick(0.05), "0.05");
        assert_eq!(fmt_tick(100.0), "100");
        assert_eq!(fmt_tick(1e-4), "1e-4");
    }
}
