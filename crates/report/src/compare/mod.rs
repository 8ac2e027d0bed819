//! The text of `compare`'s report: the comparison table (Markdown, also printed), report.md
//! with its claims (each generated from a number of its tables), report.json, the per-age
//! table of the restarted-filter check ([`age_md`]) and the plots ([`plots`]). The numbers
//! are `pipeline::compare`'s.

mod ages;
mod plots;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use pipeline::compare::{
    AgeRow, Comparison, ModeReport, NormalisedCell, NORM_BIN_DEG, RESTART_EVERY, RESTART_RUN,
};
use pvt::engine::CONVERGED_T_FACTOR;
use smooth::{OVER_BOUND_RATIO, UNDER_BOUND_RATIO};

pub use ages::age_md;
pub use plots::plots;

/// report.json of `compare` over observation file `obs`: the alert limits, each mode's
/// report, the normalised smoothed-range errors and the restarted-filter check per age.
pub fn report_json(c: &Comparison, obs: &Path, ages: &[AgeRow]) -> serde_json::Value {
    let (hal, val) = c.alert_limits_m;
    serde_json::json!({
        "format": "pvt-compare/1",
        "observation_file": obs.display().to_string(),
        "alert_limits_m": {"hal": hal, "val": val},
        "modes": c.reports,
        "normalised_smoothed_error": c.normalised,
        "restarted_by_age": ages,
    })
}

/// A figure to 3 decimals, `n/a` when there is none.
fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.3}"))
}

/// A statistic to 2 decimals, `n/a` when there is none.
fn fmt_opt2(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.2}"))
}

/// The comparison table (Markdown, also printed).
pub fn table(reports: &BTreeMap<&str, ModeReport>, hal: f64, val: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| mode | epochs | solved | LOS/epoch | H rms | V rms | H95 | V95 | HPL mean | VPL mean | avail {hal:.0}/{val:.0} | avail {hal:.0}/35 | misleading H/V |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for name in ["propagated", "elevation", "equal"] {
        let Some(r) = reports.get(name) else { continue };
        let mis = match (r.misleading_h, r.misleading_v) {
            (Some(h), Some(v)) => format!("{h}/{v}"),
            _ => "-".into(),
        };
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.4} | {:.4} | {mis} |",
            r.epochs,
            r.solved,
            fmt_opt2(r.sats_mean),
            fmt_opt(r.h_rms_m),
            fmt_opt(r.v_rms_m),
            fmt_opt(r.h95_m),
            fmt_opt(r.v95_m),
            fmt_opt2(r.hpl_mean_m),
            fmt_opt2(r.vpl_mean_m),
            r.availability,
            r.availability_val35
        );
    }
    s
}

/// report.md of `compare`: the comparison table and its claims, the normalised smoothed-range
/// errors (with true code errors), the restarted-filter check per filter age and the plots, for
/// observation files `obs`, smoothing time `smoothing_s`, epoch interval `dt_s` and alert
/// limits `hal`, `val` (m).
pub fn report_md(
    obs: &[PathBuf],
    smoothing_s: f64,
    reports: &BTreeMap<&str, ModeReport>,
    normalised: Option<&[NormalisedCell]>,
    ages: &[AgeRow],
    dt_s: f64,
    (hal, val): (f64, f64),
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Propagated versus elevation-only weighting\n");
    let _ = writeln!(
        s,
        "Observation file `{}`; alert limits HAL {hal} m, VAL {val} m.\n",
        obs.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" ")
    );
    s.push_str(&table(reports, hal, val));
    let (p, e) = (&reports["propagated"], &reports["elevation"]);
    let _ = writeln!(s);
    s.push_str(&claims_md(p, e, hal, val));
    if let Some(cells) = normalised {
        let _ = writeln!(
            s,
            "\n## Normalised smoothed-range error (true error / σ), RMS per elevation bin and filter age\n\n\
             Hatch filters on the simulator's true iono-free code error of every line of sight, \
             started every {RESTART_EVERY} epochs and run up to {RESTART_RUN} epochs, so every filter \
             age is sampled; σ from this run's table.\n"
        );
        let _ = writeln!(
            s,
            "| elevation | age | n | propagated | elevation-only |\n|---|---|---|---|---|"
        );
        for c in cells {
            let _ = writeln!(
                s,
                "| {:.0}-{:.0}° | {} | {} | {:.3} | {:.3} |",
                c.elevation_from_deg,
                c.elevation_from_deg + NORM_BIN_DEG,
                c.age,
                c.n,
                c.propagated,
                c.elevation
            );
        }
        let _ = writeln!(
            s,
            "\nA value of 1 is an honest σ. Above 1 the model under-bounds (young filters under the \
             elevation-only model), below 1 it over-bounds (its converged σ is conservative)."
        );
    }
    {
        let c = smooth::CheckConfig::new(1.0, 1.0);
        let _ = writeln!(
            s,
            "\n## Restarted-filter check per filter age, both models\n\n\
             A Hatch filter started at every epoch of every code-minus-carrier arc ≥ {} s of this \
             file and run up to {} epochs (raw arc mean removed); empirical σ of its smoothed \
             error over the σ each model predicts for it, the elevation bins pooled per filter \
             age (docs/calibration.md). Judged with ≥ {} arcs and a standard error ≤ {}; \
             ok within [{OVER_BOUND_RATIO:.2}, {UNDER_BOUND_RATIO:.2}].\n",
            c.min_arc_s, c.max_epochs, c.min_arcs, c.max_ratio_se
        );
        let last_s = c.max_epochs as f64 * dt_s;
        let entry_s = CONVERGED_T_FACTOR * smoothing_s;
        let _ = writeln!(
            s,
            "k > 10 is k = 11-{} here: filters up to {last_s:.0} s old, {} the {entry_s:.0} s \
             (3T) after which the elevation mode uses a line of sight.\n",
            c.max_epochs,
            if last_s < entry_s {
                "younger than"
            } else {
                "reaching"
            }
        );
        if ages.is_empty() {
            let _ = writeln!(
                s,
                "No code-minus-carrier arc of this file is {} s long or longer: nothing to check.",
                c.min_arc_s
            );
        } else {
            s.push_str(&age_md(ages));
        }
    }
    let _ = writeln!(s, "\n## Plots\n");
    if reports.values().all(|r| r.solved == 0) {
        let _ = writeln!(s, "No epoch solved in any mode: no plots.");
        return s;
    }
    for (title, file) in [
        (
            "Stanford diagram, horizontal, propagated",
            "stanford_h_propagated.svg",
        ),
        (
            "Stanford diagram, vertical, propagated",
            "stanford_v_propagated.svg",
        ),
        (
            "Stanford diagram, horizontal, elevation-only",
            "stanford_h_elevation.svg",
        ),
        (
            "Stanford diagram, vertical, elevation-only",
            "stanford_v_elevation.svg",
        ),
        (
            "Stanford diagram, horizontal, equal",
            "stanford_h_equal.svg",
        ),
        ("Stanford diagram, vertical, equal", "stanford_v_equal.svg"),
        ("Protection levels against time", "pl_time.svg"),
        ("Lines of sight used against time", "los_time.svg"),
        (
            "σ of a rising and a setting satellite, both models",
            "sigma_rising_setting.svg",
        ),
    ] {
        let _ = writeln!(s, "![{title}]({file})");
    }
    s
}

/// How two figures compare at the precision they are printed with: the sentence never says
/// "lower" of two numbers that print the same.
fn compare_figure(
    name: &str,
    unit: &str,
    decimals: usize,
    p: Option<f64>,
    e: Option<f64>,
    lower_is_better: bool,
) -> Option<String> {
    let (a, b) = (p?, e?);
    let (sa, sb) = (format!("{a:.decimals$}"), format!("{b:.decimals$}"));
    let word = if sa == sb {
        return Some(format!("the same {name} ({sa}{unit} each)"));
    } else if (a < b) == lower_is_better {
        "a better"
    } else {
        "a worse"
    };
    Some(format!("{word} {name} ({sa}{unit} against {sb}{unit})"))
}

/// The report's claims, propagated against elevation-only, each generated from a number of its
/// tables: figures compared at their printed precision, the Stanford counts, the normalised
/// errors, the availability over common epochs. Nothing here is true by construction.
pub fn claims_md(p: &ModeReport, e: &ModeReport, hal: f64, val: f64) -> String {
    let mut s = String::new();
    let figures: Vec<String> = [
        compare_figure("H95", " m", 3, p.h95_m, e.h95_m, true),
        compare_figure("V95", " m", 3, p.v95_m, e.v95_m, true),
        compare_figure("mean HPL", " m", 2, p.hpl_mean_m, e.hpl_mean_m, true),
        compare_figure("mean VPL", " m", 2, p.vpl_mean_m, e.vpl_mean_m, true),
    ]
    .into_iter()
    .flatten()
    .collect();
    if !figures.is_empty() {
        let _ = writeln!(
            s,
            "**Accuracy and protection levels.** Against the elevation-only model, propagated \
             weighting has {}.\n",
            figures.join(", ")
        );
    }
    let _ =
        writeln!(
        s,
        "**Availability where both can solve.** {} epochs have no solution in at least one mode \
         (the elevation-only model waits for converged filters): they are left out here. Over \
         the other epochs availability at HAL {hal} m / VAL {val} m is {} (propagated) and {} \
         (elevation-only).\n",
        p.epochs_not_common,
        p.availability_common.map_or("n/a".into(), |a| format!("{a:.4}")),
        e.availability_common.map_or("n/a".into(), |a| format!("{a:.4}")),
    );
    if !p.stanford.is_empty() {
        let _ = writeln!(
            s,
            "**Stanford counts** (nominal / MI / HMI / unavailable; unavailable: no solution or PL \
             ≥ AL):\n\n| mode | HAL/VAL (m) | horizontal | vertical |\n|---|---|---|---|"
        );
        for (name, r) in [("propagated", p), ("elevation", e)] {
            for c in &r.stanford {
                let f = |x: &[usize; 4]| format!("{} / {} / {} / {}", x[0], x[1], x[2], x[3]);
                let _ = writeln!(
                    s,
                    "| {name} | {}/{} | {} | {} |",
                    c.hal_m,
                    c.val_m,
                    f(&c.h),
                    f(&c.v)
                );
            }
        }
        let _ = writeln!(s);
        for (name, r) in [("propagated", p), ("elevation", e)] {
            let mi: usize = r
                .stanford
                .iter()
                .map(|c| c.h[1] + c.h[2] + c.v[1] + c.v[2])
                .sum();
            let _ = writeln!(
                s,
                "{name}: {} at these limits.",
                if mi == 0 {
                    "no misleading epoch".to_string()
                } else {
                    format!("{mi} misleading axis-epochs")
                }
            );
        }
        let _ = writeln!(s);
    }
    if let (Some(a), Some(b)) = (p.normalised_error, e.normalised_error) {
        let _ = writeln!(
            s,
            "**Normalised position error** (|error| / formal σ; honest: RMS 1, vertical beyond 2σ \
             4.55 %, beyond 3σ 0.27 %):\n\n| mode | epochs | H RMS | V RMS | V > 2σ | V > 3σ |\n|---|---|---|---|---|---|"
        );
        for (name, x) in [("propagated", a), ("elevation", b)] {
            let _ = writeln!(
                s,
                "| {name} | {} | {:.2} | {:.2} | {:.2} % | {:.2} % |",
                x.n,
                x.h_rms,
                x.v_rms,
                100.0 * x.v_over_2,
                100.0 * x.v_over_3
            );
        }
        let _ = writeln!(s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(h95: f64, vpl: f64) -> ModeReport {
        ModeReport {
            epochs: 10,
            solved: 10,
            h_rms_m: Some(1.0),
            v_rms_m: Some(1.0),
            h95_m: Some(h95),
            v95_m: Some(2.0),
            hpl_mean_m: Some(3.11),
            vpl_mean_m: Some(vpl),
            availability: 1.0,
            availability_val35: 1.0,
            misleading_h: Some(0),
            misleading_v: Some(0),
            sats_mean: Some(13.17),
            availability_curve: Vec::new(),
            stanford: Vec::new(),
            normalised_error: None,
            availability_common: Some(1.0),
            epochs_not_common: 0,
        }
    }

    #[test]
    fn issue_20_comparatives_follow_the_printed_numbers() {
        // Propagated wins H95, loses VPL, ties the HPL at its printed precision.
        let p = report(0.500, 4.00);
        let e = report(0.600, 3.90);
        let text = claims_md(&p, &e, 40.0, 35.0);
        assert!(
            text.contains("a better H95 (0.500 m against 0.600 m)"),
            "{text}"
        );
        assert!(
            text.contains("a worse mean VPL (4.00 m against 3.90 m)"),
            "{text}"
        );
        assert!(text.contains("the same mean HPL (3.11 m each)"), "{text}");
        assert!(text.contains("the same V95 (2.000 m each)"), "{text}");
        // The other way round: the elevation-only model wins H95, propagated the VPL.
        let text = claims_md(&e, &p, 40.0, 35.0);
        assert!(
            text.contains("a worse H95 (0.600 m against 0.500 m)"),
            "{text}"
        );
        assert!(
            text.contains("a better mean VPL (3.90 m against 4.00 m)"),
            "{text}"
        );
        // 3.114 against 3.106 prints 3.11 both: never "worse on mean HPL (3.11 m against 3.11 m)".
        let mut a = report(0.5, 4.0);
        a.hpl_mean_m = Some(3.114);
        let mut b = report(0.5, 4.0);
        b.hpl_mean_m = Some(3.106);
        let text = claims_md(&a, &b, 40.0, 35.0);
        assert!(
            text.contains("the same mean HPL (3.11 m each)")
                && !text.contains("3.11 m against 3.11 m"),
            "{text}"
        );
    }
}
