//! The speed-versus-error report: `target/xtask/report/index.html` (static,
//! images referenced relatively) and `report.md`, with one convergence plot
//! per scene, a table per scene and image strips.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use crate::baseline::{Entry, Failure, RATIO_TOLERANCE, SLOPE_MAX};
use crate::plot::{self, ConvergencePlot, Series};
use crate::stats::{BiasOutcome, LogLogFit, fit_loglog};

/// relMSE the "time to reach" column extrapolates to.
pub const TARGET_REL_MSE: f64 = 0.01;

/// One integrator on one scene.
pub struct IntegratorRun {
    pub integrator: String,
    /// The budget ladder, ascending.
    pub entries: Vec<Entry>,
    pub bias: Option<BiasOutcome>,
    /// Bias-test render: resolution, batches, budget per batch.
    pub bias_desc: String,
    /// relMSE ratio max/min over extra seeds at each budget (`--seed-spread`).
    pub spread: Vec<f64>,
}

impl IntegratorRun {
    pub fn fit_budget(&self) -> Option<LogLogFit> {
        fit_loglog(
            &self
                .entries
                .iter()
                .map(|e| (e.budget, e.rel_mse_trimmed))
                .collect::<Vec<_>>(),
        )
    }
    pub fn fit_time(&self) -> Option<LogLogFit> {
        fit_loglog(
            &self
                .entries
                .iter()
                .map(|e| (e.seconds, e.rel_mse_trimmed))
                .collect::<Vec<_>>(),
        )
    }
    /// Seconds to reach [`TARGET_REL_MSE`], extrapolated from the log–log fit
    /// of relMSE against time.
    pub fn time_to_target(&self) -> Option<f64> {
        self.fit_time()?.x_at(TARGET_REL_MSE)
    }
}

pub struct SceneRun {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub reference: String,
    /// The reference's own noise in a render's relMSE against it
    /// ([`crate::stats::ReferenceNoise::rel_mse`]), at this size.
    pub reference_rel_mse: f64,
    pub runs: Vec<IntegratorRun>,
    /// Strip file name (in the report directory) and its budget.
    pub strip: Option<(String, f64)>,
}

pub struct RunSummary {
    pub mode: String,
    pub commit: String,
    pub scenes: Vec<SceneRun>,
    pub failures: Vec<Failure>,
    pub notes: Vec<String>,
    pub seconds: f64,
    pub alpha_pixel: f64,
    pub alpha_render: f64,
    pub plots_have_text: bool,
}

fn fmt_opt_s(v: Option<f64>) -> String {
    match v {
        Some(s) if s < 1.0 => format!("{:.0} ms", s * 1e3),
        Some(s) if s < 600.0 => format!("{s:.1} s"),
        Some(s) if s < 36_000.0 => format!("{:.0} min", s / 60.0),
        Some(s) => format!("{:.0} h", s / 3600.0),
        None => "never (no fall)".into(),
    }
}

pub fn mrays_per_s(e: &Entry) -> f64 {
    e.rays as f64 / e.seconds.max(1e-9) / 1e6
}

/// Markdown table rows per scene (also printed on the console).
pub fn scene_table_md(s: &SceneRun) -> String {
    let mut t = String::new();
    t.push_str("| integrator | rays/px | spp | relMSE | relMSE trimmed | MSE | MAE | time | rays | Mrays/s |\n");
    t.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in &s.runs {
        for e in &r.entries {
            let _ = writeln!(
                t,
                "| {} | {} | {} | {:.4e} | {:.4e} | {:.3e} | {:.3e} | {:.3} s | {:.2e} | {:.2} |",
                r.integrator,
                e.budget,
                e.spp,
                e.rel_mse,
                e.rel_mse_trimmed,
                e.mse,
                e.mae,
                e.seconds,
                e.rays as f64,
                mrays_per_s(e)
            );
        }
    }
    t.push('\n');
    t.push_str(
        "| integrator | slope vs budget | slope vs time | time to relMSE 0.01 | bias test (rejecting px / allowed) |",
    );
    if s.runs.iter().any(|r| !r.spread.is_empty()) {
        t.push_str(" relMSE max/min over seeds |");
    }
    t.push('\n');
    t.push_str("|---|---:|---:|---:|---|");
    if s.runs.iter().any(|r| !r.spread.is_empty()) {
        t.push_str("---|");
    }
    t.push('\n');
    for r in &s.runs {
        let slope = |f: Option<LogLogFit>| f.map_or("-".to_string(), |f| format!("{:.2}", f.slope));
        let bias = r.bias.map_or("-".into(), |b| {
            format!(
                "{} / {} of {} ({}; p = {:.2e}) — {}",
                b.rejected,
                b.allowed,
                b.pixels,
                if b.passed { "pass" } else { "FAIL" },
                b.p_value,
                r.bias_desc
            )
        });
        let _ = write!(
            t,
            "| {} | {} | {} | {} | {} |",
            r.integrator,
            slope(r.fit_budget()),
            slope(r.fit_time()),
            fmt_opt_s(r.time_to_target()),
            bias
        );
        if !r.spread.is_empty() {
            let sp: Vec<String> = r.spread.iter().map(|x| format!("{x:.2}")).collect();
            let _ = write!(t, " {} |", sp.join(", "));
        }
        t.push('\n');
    }
    t.push_str(&crate::variants::comparison_md(s));
    t
}

pub fn failures_md(f: &[Failure]) -> String {
    let mut t = String::from(
        "| scene | integrator | budget | what failed | by how much |\n|---|---|---:|---|---|\n",
    );
    for x in f {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} |",
            x.scene,
            x.integrator,
            x.budget.map_or("all".into(), |b| format!("{b}")),
            x.what,
            x.by_how_much
        );
    }
    t
}

fn series(s: &SceneRun, time: bool) -> Vec<Series> {
    s.runs
        .iter()
        .map(|r| Series {
            label: r.integrator.clone(),
            points: r
                .entries
                .iter()
                .map(|e| (if time { e.seconds } else { e.budget }, e.rel_mse_trimmed))
                .collect(),
        })
        .collect()
}

/// Writes the plots of every scene; returns whether they carry text.
pub fn write_plots(dir: &Path, sum: &RunSummary) -> Result<bool> {
    let mut text = true;
    for s in &sum.scenes {
        let (t, b) = (series(s, true), series(s, false));
        text &= plot::write_convergence(
            dir,
            &format!("convergence-{}", s.scene),
            &ConvergencePlot {
                scene: &s.scene,
                vs_time: &t,
                vs_budget: &b,
            },
        )?;
    }
    Ok(text)
}

fn method_md(sum: &RunSummary) -> String {
    format!(
        "relMSE = mean over pixels and channels of (x - r)^2 / (r^2 + 0.01); the plots, slopes, \
         times to 0.01 and checks use the *trimmed* relMSE, which leaves out the 0.1 % worst pixels \
         (fireflies: heavy-tailed, they make the untrimmed number a lottery).\n\n\
         Every scene is rendered by each integrator at equal ray budgets (camera + extension + \
         shadow rays per pixel, `Budget::RayBudget`) with fixed seeds, and compared with a converged MIS \
         reference (`scenes/refs/`).\n\n\
         Checks:\n\
         - **Baseline**: relMSE at each budget may exceed `scenes/baseline.json` by at most x{RATIO_TOLERANCE}. \
         Renders are deterministic, so unchanged code reproduces the baseline exactly; the tolerance admits \
         legitimate changes of the random sequence (relMSE's seed-to-seed spread) but not a halving of efficiency.\n\
         - **Convergence**: the log-log slope of relMSE against the budget must be <= {SLOPE_MAX} \
         (an unbiased estimator's is -1; bias makes the error plateau).\n\
         - **Bias**: per pixel a Welch t-test of the test render's mean (independent batches give its variance) \
         against the reference's mean and variance; a pixel rejects at alpha = {} (Sidak over its 3 channels); \
         the render fails when the count of rejecting pixels exceeds the binomial bound at alpha = {:.2e} \
         (0.01 Sidak-corrected over the renders tested).\n",
        sum.alpha_pixel, sum.alpha_render
    )
}

pub fn write_markdown(dir: &Path, sum: &RunSummary) -> Result<()> {
    let mut md = String::new();
    let _ = writeln!(md, "# lumis render regressions ({} mode)\n", sum.mode);
    let _ = writeln!(
        md,
        "Commit `{}`, {:.0} s in all.\n",
        sum.commit, sum.seconds
    );
    if sum.failures.is_empty() {
        md.push_str("**All checks passed.**\n\n");
    } else {
        let _ = writeln!(md, "**{} check(s) failed:**\n", sum.failures.len());
        md.push_str(&failures_md(&sum.failures));
        md.push('\n');
    }
    for n in &sum.notes {
        let _ = writeln!(md, "- note: {n}");
    }
    md.push('\n');
    md.push_str(&method_md(sum));
    md.push('\n');
    for s in &sum.scenes {
        let _ = writeln!(md, "## {} ({}x{})\n", s.scene, s.width, s.height);
        let _ = writeln!(md, "Reference: {}\n", s.reference);
        let _ = writeln!(md, "![convergence](convergence-{}.svg)\n", s.scene);
        if let Some((strip, b)) = &s.strip {
            let names: Vec<&str> = s.runs.iter().map(|r| r.integrator.as_str()).collect();
            let _ = writeln!(
                md,
                "Reference, {} at {b} rays per pixel:\n\n![strip]({strip})\n",
                names.join(", ")
            );
        }
        md.push_str(&scene_table_md(s));
        md.push('\n');
    }
    crate::write_whole(&dir.join("report.md"), md)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A minimal Markdown-table-to-HTML conversion for our own tables.
fn md_table_to_html(md: &str) -> String {
    let mut h = String::new();
    let mut in_table = false;
    for line in md.lines() {
        if line.starts_with('|') {
            if line.starts_with("|---") {
                continue;
            }
            let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
            let tag = if !in_table { "th" } else { "td" };
            if !in_table {
                h.push_str("<table>\n");
                in_table = true;
            }
            h.push_str("<tr>");
            for c in cells {
                let cls = if c.contains("FAIL") {
                    " class=\"fail\""
                } else {
                    ""
                };
                let _ = write!(h, "<{tag}{cls}>{}</{tag}>", esc(c));
            }
            h.push_str("</tr>\n");
        } else if in_table {
            h.push_str("</table>\n");
            in_table = false;
        }
    }
    if in_table {
        h.push_str("</table>\n");
    }
    h
}

pub fn write_html(dir: &Path, sum: &RunSummary) -> Result<()> {
    let mut h = String::new();
    h.push_str(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>lumis render report</title>\n<style>\n\
         body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}\n\
         table{border-collapse:collapse;margin:1em 0;font-size:90%}\n\
         td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}\n\
         th{background:#f0f0f0}\n.fail{color:#b00;font-weight:bold}\n\
         img{max-width:100%;image-rendering:pixelated}\n</style></head><body>\n",
    );
    let _ = writeln!(
        h,
        "<h1>lumis render regressions ({} mode)</h1>",
        esc(&sum.mode)
    );
    let _ = writeln!(
        h,
        "<p>Commit <code>{}</code>, {:.0} s in all.</p>",
        esc(&sum.commit),
        sum.seconds
    );
    if sum.failures.is_empty() {
        h.push_str("<p><b>All checks passed.</b></p>\n");
    } else {
        let _ = writeln!(
            h,
            "<p class=\"fail\">{} check(s) failed:</p>",
            sum.failures.len()
        );
        h.push_str(&md_table_to_html(&failures_md(&sum.failures)));
    }
    if !sum.notes.is_empty() {
        h.push_str("<ul>\n");
        for n in &sum.notes {
            let _ = writeln!(h, "<li>note: {}</li>", esc(n));
        }
        h.push_str("</ul>\n");
    }
    for para in method_md(sum).split("\n- ") {
        let _ = writeln!(h, "<p>{}</p>", esc(para.trim()).replace("**", ""));
    }
    for s in &sum.scenes {
        let _ = writeln!(h, "<h2>{} ({}x{})</h2>", esc(&s.scene), s.width, s.height);
        let _ = writeln!(h, "<p>Reference: {}</p>", esc(&s.reference));
        let _ = writeln!(
            h,
            "<img src=\"convergence-{}.svg\" alt=\"convergence of {}\">",
            s.scene,
            esc(&s.scene)
        );
        if let Some((strip, b)) = &s.strip {
            let names: Vec<&str> = s.runs.iter().map(|r| r.integrator.as_str()).collect();
            let _ = writeln!(
                h,
                "<p>Reference, {} at {b} rays per pixel:</p>\n<img src=\"{strip}\" alt=\"strip\">",
                names.join(", ")
            );
        }
        h.push_str(&md_table_to_html(&scene_table_md(s)));
    }
    h.push_str("</body></html>\n");
    crate::write_whole(&dir.join("index.html"), h)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(name: &str, k: f64) -> IntegratorRun {
        IntegratorRun {
            integrator: name.into(),
            entries: [16.0, 64.0, 256.0]
                .iter()
                .map(|&b| Entry {
                    scene: "demo".into(),
                    integrator: name.into(),
                    budget: b,
                    width: 64,
                    height: 64,
                    seed: 1,
                    rel_mse: k / b,
                    rel_mse_trimmed: k / b,
                    rel_mse_trimmed_net: k / b,
                    mse: k / b,
                    mae: 0.1,
                    spp: (b / 4.0) as u32,
                    rays: (b * 4096.0) as u64,
                    seconds: b / 100.0,
                })
                .collect(),
            bias: Some(BiasOutcome {
                pixels: 4096,
                rejected: 40,
                allowed: 60,
                p_value: 0.5,
                passed: true,
            }),
            bias_desc: "64x64".into(),
            spread: vec![],
        }
    }

    #[test]
    fn time_to_target_from_fit() {
        // relMSE = k/b, seconds = b/100 → relMSE = k/(100 s): 0.01 at s = k.
        let r = run("mis", 2.0);
        assert!((r.time_to_target().unwrap() - 2.0).abs() < 1e-9);
        assert!((r.fit_budget().unwrap().slope + 1.0).abs() < 1e-12);
    }

    #[test]
    fn writes_static_report() {
        let dir = std::env::temp_dir().join(format!("xtask-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let sum = RunSummary {
            mode: "quick".into(),
            commit: "abc".into(),
            scenes: vec![SceneRun {
                scene: "demo".into(),
                width: 64,
                height: 64,
                reference: "test".into(),
                reference_rel_mse: 0.0,
                runs: vec![run("bsdf", 4.0), run("nee", 1.0), run("mis", 1.0)],
                strip: Some(("strip-demo.png".into(), 64.0)),
            }],
            failures: vec![Failure {
                scene: "demo".into(),
                integrator: "nee".into(),
                budget: Some(16.0),
                what: "relMSE worse than baseline".into(),
                by_how_much: "x2 > x1.5".into(),
            }],
            notes: vec!["a <note>".into()],
            seconds: 1.0,
            alpha_pixel: 0.01,
            alpha_render: 1e-3,
            plots_have_text: true,
        };
        write_plots(&dir, &sum).unwrap();
        write_markdown(&dir, &sum).unwrap();
        write_html(&dir, &sum).unwrap();
        let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
        assert!(html.contains("convergence-demo.svg") && html.contains("&lt;note&gt;"));
        assert!(!html.contains("<script") && !html.contains("http"));
        assert!(dir.join("convergence-demo.png").exists());
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        assert!(
            md.contains("| nee | 16 |") && md.contains("relMSE worse"),
            "{md}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
