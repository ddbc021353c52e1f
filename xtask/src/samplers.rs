//! The samplers side by side: per scene and integrator, the default sampler's
//! relMSE over the independent sampler's at equal rays and at equal time.

use std::fmt::Write as _;

use lumis_integrators::SamplerKind;

use crate::report::SceneRun;

/// Markdown table comparing the default (Sobol) runs with their
/// `-independent` twins; empty when a scene has no such pair.
///
/// At equal rays: the ratio of trimmed relMSE at the same ray budget. At
/// equal time: the ratio of relMSE × seconds (the cost; relMSE ∝ 1/time for
/// an unbiased estimator, so this is the relMSE ratio the two would reach in
/// the same time).
pub fn comparison_md(s: &SceneRun) -> String {
    let other = SamplerKind::Independent.name();
    let mut rows = String::new();
    for r in &s.runs {
        let twin_name = format!("{}-{other}", r.integrator);
        let Some(twin) = s.runs.iter().find(|t| t.integrator == twin_name) else {
            continue;
        };
        for (a, b) in r.entries.iter().zip(&twin.entries) {
            if a.budget != b.budget {
                continue;
            }
            let rays = a.rel_mse_trimmed / b.rel_mse_trimmed.max(1e-300);
            let time = a.seconds / b.seconds.max(1e-9);
            let _ = writeln!(
                rows,
                "| {} | {} | {:.3} | {:.3} | {:.3} |",
                r.integrator,
                a.budget,
                rays,
                time,
                rays * time
            );
        }
    }
    if rows.is_empty() {
        return rows;
    }
    let mut t = format!(
        "\n| integrator | rays/px | relMSE {d} / {other} (equal rays) | time {d} / {other} | relMSE {d} / {other} (equal time) |\n",
        d = SamplerKind::default().name()
    );
    t.push_str("|---|---:|---:|---:|---:|\n");
    t.push_str(&rows);
    t
}
