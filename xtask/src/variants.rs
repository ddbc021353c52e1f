//! The variants side by side: per scene and integrator, the defaults' relMSE
//! over each other variant's (the independent sampler; the seed's light
//! sampling, area + power) at equal rays and at equal time, and the seed's
//! own claim about NEE against BSDF sampling under both light samplers.

use std::fmt::Write as _;

use lumis_integrators::IntegratorKind;

use crate::baseline::Entry;
use crate::engine::{VARIANTS, Variant};
use crate::report::SceneRun;

/// What a variant's table calls it.
fn label(v: Variant) -> &'static str {
    v.suffix.trim_start_matches('-')
}

/// Markdown tables comparing the default runs with their twins of every other
/// variant (`mis` with `mis-independent`, `mis-area-power`), and the NEE/BSDF
/// claim table; empty when a scene has no such pair.
///
/// At equal rays: the ratio of trimmed relMSE at the same ray budget, and
/// the same ratio with the reference's own noise taken out of both
/// ([`crate::stats::ReferenceNoise`]; "—" where a render is not clearly
/// above that noise). At equal time: the ratio of relMSE × seconds
/// (the cost; relMSE ∝ 1/time for an unbiased estimator, so this is the
/// relMSE ratio the two would reach in the same time).
pub fn comparison_md(s: &SceneRun) -> String {
    let mut out = String::new();
    for v in VARIANTS.into_iter().filter(|v| *v != Variant::DEFAULT) {
        out.push_str(&twin_table(s, v));
    }
    out.push_str(&claim_table(s));
    out
}

fn twin_table(s: &SceneRun, v: Variant) -> String {
    let other = label(v);
    let mut rows = String::new();
    for r in &s.runs {
        let twin_name = format!("{}{}", r.integrator, v.suffix);
        let Some(twin) = s.runs.iter().find(|t| t.integrator == twin_name) else {
            continue;
        };
        for (a, b) in r.entries.iter().zip(&twin.entries) {
            if a.budget != b.budget {
                continue;
            }
            let rays = a.rel_mse_trimmed / b.rel_mse_trimmed.max(1e-300);
            let net = net_ratio(a, b, s.reference_rel_mse)
                .map_or_else(|| "—".to_string(), |q| format!("{q:.3}"));
            let time = a.seconds / b.seconds.max(1e-9);
            let _ = writeln!(
                rows,
                "| {} | {} | {:.3} | {} | {:.3} | {:.3} |",
                r.integrator,
                a.budget,
                rays,
                net,
                time,
                rays * time
            );
        }
    }
    if rows.is_empty() {
        return rows;
    }
    let mut t = format!(
        "\n| integrator | rays/px | relMSE default / {other} (equal rays) | same, reference noise out | time default / {other} | relMSE default / {other} (equal time) |\n"
    );
    t.push_str("|---|---:|---:|---:|---:|---:|\n");
    t.push_str(&rows);
    t
}

/// The ratio of two renders' trimmed relMSE with the reference's own noise
/// (`n` per channel on average) taken out of both. `None` unless both
/// renders stand clearly above it (relMSE above 2n): close to it the
/// difference is mostly the noise of the noise.
fn net_ratio(a: &Entry, b: &Entry, n: f64) -> Option<f64> {
    (a.rel_mse_trimmed > 2.0 * n && b.rel_mse_trimmed > 2.0 * n)
        .then(|| a.rel_mse_trimmed_net / b.rel_mse_trimmed_net)
}

/// The seed's claim, kept visible: at the largest budget, NEE's relMSE over
/// BSDF sampling's with the seed's light sampling (area + power; < 1 on
/// small lights, > 1 on huge dim ones) and with the defaults; and MIS over
/// the better of the two.
fn claim_table(s: &SceneRun) -> String {
    let last = |name: &str| {
        s.runs
            .iter()
            .find(|r| r.integrator == name)
            .and_then(|r| r.entries.last())
    };
    let bsdf = IntegratorKind::Bsdf.name();
    let Some(b) = last(bsdf) else {
        return String::new();
    };
    let mut rows = String::new();
    for v in [Variant::SEED_LIGHTS, Variant::DEFAULT] {
        let nee = format!("{}{}", IntegratorKind::Nee.name(), v.suffix);
        let mis = format!("{}{}", IntegratorKind::Mis.name(), v.suffix);
        let (Some(n), Some(m)) = (last(&nee), last(&mis)) else {
            continue;
        };
        let nb = n.rel_mse_trimmed / b.rel_mse_trimmed.max(1e-300);
        let better = n.rel_mse_trimmed.min(b.rel_mse_trimmed).max(1e-300);
        let _ = writeln!(
            rows,
            "| {} | {} | {:.3} ({}) | {:.3} |",
            if v == Variant::DEFAULT {
                "default (solid-angle, bvh)"
            } else {
                "seed (area, power)"
            },
            b.budget,
            nb,
            if nb < 1.0 { "NEE wins" } else { "BSDF wins" },
            m.rel_mse_trimmed / better
        );
    }
    if rows.is_empty() {
        return rows;
    }
    let mut t = String::from(
        "\n| light sampling | rays/px | relMSE NEE / BSDF | relMSE MIS / min(BSDF, NEE) |\n|---|---:|---:|---:|\n",
    );
    t.push_str(&rows);
    t
}
