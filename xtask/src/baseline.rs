//! The committed error baseline (`scenes/baseline.json`) and the checks of a
//! run against it.
//!
//! Renders are deterministic (fixed seeds, per-pixel random streams, a ray
//! budget that always ends on a whole pass), so unchanged code reproduces the
//! baseline's numbers exactly. The tolerance is for legitimate changes that
//! alter the random numbers drawn (a new sampling routine, a reordered
//! estimator): those move relMSE within its seed-to-seed spread, which the
//! report measures; a real loss of efficiency moves it past that.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

/// A render fails when its relMSE exceeds the baseline's at the same budget,
/// seed and resolution by more than this factor. Seed-to-seed variation of
/// relMSE over 4–16 k pixels is a few per cent for smooth images and up to a
/// few tens of per cent where a handful of fireflies dominate (measured by
/// `cargo xtask render --seed-spread`); halving the effective sample count,
/// the smallest regression worth catching, doubles relMSE.
pub const RATIO_TOLERANCE: f64 = 1.5;

/// Above this ratio of untrimmed to trimmed relMSE a ladder counts as
/// heavy-tailed and its slope is not enforced (see [`slope_check`]).
pub const HEAVY_TAIL_RATIO: f64 = 1.5;

/// relMSE must fall with the budget at least like budget^SLOPE_MAX (an
/// unbiased estimator falls like 1/budget, slope −1; a biased one flattens
/// towards slope 0 once the bias dominates the noise).
pub const SLOPE_MAX: f64 = -0.6;

/// One measured render of the ladder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub scene: String,
    pub integrator: String,
    /// Rays per pixel (the `Budget::RayBudget`).
    pub budget: f64,
    pub width: u32,
    pub height: u32,
    pub seed: u64,
    pub rel_mse: f64,
    /// relMSE without the worst 0.1 % of pixels: what the checks compare.
    pub rel_mse_trimmed: f64,
    /// `rel_mse_trimmed` with the reference's own noise taken out
    /// ([`crate::stats::Errors::rel_mse_trimmed_net`]): for the
    /// report's ratios between variants, never compared with the baseline.
    #[serde(default)]
    pub rel_mse_trimmed_net: f64,
    pub mse: f64,
    pub mae: f64,
    pub spp: u32,
    pub rays: u64,
    /// Informative only (machine dependent): never compared.
    pub seconds: f64,
}

impl Entry {
    pub fn key(&self) -> Key {
        Key {
            scene: self.scene.clone(),
            integrator: self.integrator.clone(),
            budget_milli: (self.budget * 1000.0).round() as u64,
            width: self.width,
            height: self.height,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Key {
    pub scene: String,
    pub integrator: String,
    pub budget_milli: u64,
    pub width: u32,
    pub height: u32,
}

/// The file: entries of every mode (full and quick differ in resolution and
/// budgets, so they never collide).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    pub version: u32,
    pub ratio_tolerance: f64,
    pub slope_max: f64,
    pub commit: String,
    pub entries: Vec<Entry>,
}

impl Baseline {
    pub fn load(path: &Path) -> Result<Option<Baseline>> {
        if !path.exists() {
            return Ok(None);
        }
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let b =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        Ok(Some(b))
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        let mut text = serde_json::to_string_pretty(self)?;
        text.push('\n');
        crate::write_whole(path, text)
    }

    pub fn index(&self) -> BTreeMap<Key, &Entry> {
        self.entries.iter().map(|e| (e.key(), e)).collect()
    }

    /// Replaces the entries measured in this run (same keys) and keeps the
    /// rest, sorted for stable diffs.
    pub fn merged(&self, fresh: &[Entry], commit: &str) -> Baseline {
        let mut map: BTreeMap<Key, Entry> =
            self.entries.iter().map(|e| (e.key(), e.clone())).collect();
        for e in fresh {
            map.insert(e.key(), e.clone());
        }
        Baseline {
            version: 1,
            ratio_tolerance: RATIO_TOLERANCE,
            slope_max: SLOPE_MAX,
            commit: commit.to_string(),
            entries: map.into_values().collect(),
        }
    }
}

/// One failed check, a row of the failure table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Failure {
    pub scene: String,
    pub integrator: String,
    /// Budget in rays per pixel, or None for checks over the whole ladder.
    pub budget: Option<f64>,
    pub what: String,
    pub by_how_much: String,
}

/// relMSE against the baseline at each budget.
pub fn compare(fresh: &[Entry], baseline: &Baseline) -> (Vec<Failure>, Vec<String>) {
    let index = baseline.index();
    let mut failures = Vec::new();
    let mut notes = Vec::new();
    for e in fresh {
        match index.get(&e.key()) {
            None => notes.push(format!(
                "{} / {} / {} rpp at {}x{}: no baseline entry (run with --bless)",
                e.scene, e.integrator, e.budget, e.width, e.height
            )),
            Some(b) => {
                let ratio = e.rel_mse_trimmed / b.rel_mse_trimmed.max(1e-300);
                if ratio.is_nan() || ratio > RATIO_TOLERANCE {
                    failures.push(Failure {
                        scene: e.scene.clone(),
                        integrator: e.integrator.clone(),
                        budget: Some(e.budget),
                        what: "relMSE worse than baseline".into(),
                        by_how_much: format!(
                            "trimmed relMSE {:.4e} vs {:.4e}: x{ratio:.2} > x{RATIO_TOLERANCE}",
                            e.rel_mse_trimmed, b.rel_mse_trimmed
                        ),
                    });
                }
            }
        }
    }
    (failures, notes)
}

/// The convergence check of one scene × integrator ladder: the log–log slope
/// of relMSE against the budget.
///
/// The check is enforced only on a light-tailed ladder: where, at every
/// budget, the untrimmed relMSE is within `HEAVY_TAIL_RATIO` of the trimmed
/// one. Estimators with rare, very bright paths (caustics through glass seen
/// only after a delta bounce, tiny lights found only by BSDF sampling) have
/// errors dominated by a handful of pixels whose count grows with the budget,
/// and their relMSE falls much more slowly than 1/budget over a 4–16× ladder
/// although they are unbiased; for those the slope is reported, not
/// enforced, and bias is left to the per-pixel bias test, which has a
/// variance floor made for them (`regress.rs`).
pub fn slope_check(ladder: &[&Entry]) -> Option<Failure> {
    let pts: Vec<(f64, f64)> = ladder
        .iter()
        .map(|e| (e.budget, e.rel_mse_trimmed))
        .collect();
    let first = ladder.first()?;
    let tail_ratio = ladder
        .iter()
        .map(|e| e.rel_mse / e.rel_mse_trimmed.max(1e-300))
        .fold(1.0f64, f64::max);
    if tail_ratio > HEAVY_TAIL_RATIO {
        eprintln!(
            "{:>20} {:>4} slope check not enforced: heavy-tailed errors (untrimmed / trimmed relMSE up to {tail_ratio:.1})",
            first.scene, first.integrator
        );
        return None;
    }
    let fit = crate::stats::fit_loglog(&pts)?;
    (fit.slope.is_nan() || fit.slope > SLOPE_MAX).then(|| Failure {
        scene: first.scene.clone(),
        integrator: first.integrator.clone(),
        budget: None,
        what: "relMSE does not fall with the budget".into(),
        by_how_much: format!(
            "log-log slope {:.2} > {SLOPE_MAX} (unbiased: -1)",
            fit.slope
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(integrator: &str, budget: f64, rel_mse: f64) -> Entry {
        Entry {
            scene: "s".into(),
            integrator: integrator.into(),
            budget,
            width: 64,
            height: 64,
            seed: 1,
            rel_mse,
            rel_mse_trimmed: rel_mse,
            rel_mse_trimmed_net: rel_mse,
            mse: rel_mse,
            mae: rel_mse,
            spp: 1,
            rays: 1,
            seconds: 0.1,
        }
    }

    #[test]
    fn round_trip_and_merge() {
        let b =
            Baseline::default().merged(&[entry("mis", 16.0, 0.1), entry("nee", 16.0, 0.2)], "abc");
        let dir = std::env::temp_dir().join(format!("xtask-bl-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("b.json");
        b.save(&p).unwrap();
        let back = Baseline::load(&p).unwrap().unwrap();
        assert_eq!(back, b);
        let m = back.merged(&[entry("mis", 16.0, 0.3), entry("mis", 64.0, 0.05)], "def");
        assert_eq!(m.entries.len(), 3);
        assert_eq!(m.index()[&entry("mis", 16.0, 0.0).key()].rel_mse, 0.3);
        assert!(Baseline::load(&dir.join("none.json")).unwrap().is_none());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn ratio_tolerance_applies() {
        let b = Baseline::default().merged(&[entry("mis", 16.0, 0.1)], "x");
        let (f, n) = compare(&[entry("mis", 16.0, 0.14)], &b);
        assert!(f.is_empty() && n.is_empty());
        let (f, _) = compare(&[entry("mis", 16.0, 0.16)], &b);
        assert_eq!(f.len(), 1);
        assert!(f[0].by_how_much.contains("x1.60"), "{}", f[0].by_how_much);
        let (f, _) = compare(&[entry("mis", 16.0, f64::NAN)], &b);
        assert_eq!(f.len(), 1);
        let (f, n) = compare(&[entry("nee", 16.0, 1.0)], &b);
        assert!(f.is_empty() && n.len() == 1);
    }

    #[test]
    fn slope_check_catches_plateau() {
        let good = [
            entry("mis", 16.0, 0.16),
            entry("mis", 64.0, 0.04),
            entry("mis", 256.0, 0.011),
        ];
        assert!(slope_check(&good.iter().collect::<Vec<_>>()).is_none());
        // A bias of relMSE 0.03 under the noise: the error plateaus.
        let biased: Vec<Entry> = [16.0, 64.0, 256.0]
            .iter()
            .map(|&b| entry("nee", b, 0.03 + 1.0 / b))
            .collect();
        let f = slope_check(&biased.iter().collect::<Vec<_>>()).unwrap();
        assert!(f.by_how_much.contains("slope"), "{f:?}");
    }
}
