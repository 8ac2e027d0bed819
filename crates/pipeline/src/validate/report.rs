//! The restarted-filter check as text (the report printed) and as JSON (`validate --out`,
//! `calibrate --check-out`).

use std::fmt::Write as _;
use std::path::Path;

use smooth::{
    CheckCell, Form, ModelCheck, PooledRatio, RestartedCheck, Verdict, OVER_BOUND_RATIO,
    UNDER_BOUND_RATIO,
};
use stochastic::AgeClass;

/// `ratio±se[arcs]` with the judged marks of the cells.
fn pooled_text(p: &PooledRatio) -> String {
    ratio_text(p.ratio, p.ratio_se, p.arcs, p.judged, p.verdict)
}

/// Per age class, the elevation bins pooled: the propagated and the direct (elevation-only)
/// ratio, judged by the cells' rule.
fn age_class_text(s: &mut String, m: &ModelCheck) {
    let classes = m.age_classes();
    if classes.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "  age classes, elevation bins pooled (a coarser cell, same rule):"
    );
    let _ = writeln!(
        s,
        "    {:<8}{:>10}  {:>17}  {:>17}",
        "age", "samples", "propagated", "direct"
    );
    for c in &classes {
        let direct = c.direct.as_ref().map_or("-".to_string(), pooled_text);
        let _ = writeln!(
            s,
            "    {:<8}{:>10}  {:>17}  {direct:>17}",
            age_label(c.class),
            c.propagated.samples,
            pooled_text(&c.propagated)
        );
    }
    for c in classes.iter().filter(|c| c.propagated.judged) {
        let Some(r) = c.propagated.ratio else {
            continue;
        };
        match c.propagated.verdict {
            Some(Verdict::UnderBound) => {
                let _ = writeln!(
                    s,
                    "  FAIL: {} {} (bins pooled): under-bound, ratio {r:.3}",
                    m.key(),
                    age_label(c.class)
                );
            }
            Some(Verdict::OverBound) => {
                let _ = writeln!(
                    s,
                    "  warning: {} {} (bins pooled): over-bound, ratio {r:.3}: σ {:.2}× what the \
                     data need",
                    m.key(),
                    age_label(c.class),
                    1.0 / r
                );
            }
            _ => {}
        }
    }
}

/// `k=1`, `k=2-4`, `k=5-10`, `k>10`.
fn age_label(c: AgeClass) -> String {
    let l = c.label();
    if l.starts_with('>') {
        format!("k{l}")
    } else {
        format!("k={l}")
    }
}

fn cell_text(c: &CheckCell) -> String {
    ratio_text(c.ratio, c.ratio_se, c.arcs, c.judged, c.verdict)
}

/// `ratio±se[arcs]` and its mark: `!` under-bound, `~` over-bound (judged), `?` not judged.
fn ratio_text(
    ratio: Option<f64>,
    ratio_se: Option<f64>,
    arcs: u64,
    judged: bool,
    verdict: Option<Verdict>,
) -> String {
    let Some(r) = ratio else {
        return "-".into();
    };
    let se = ratio_se.map_or(String::new(), |s| format!("±{s:.2}"));
    let mark = match (judged, verdict) {
        (true, Some(Verdict::UnderBound)) => "!",
        (true, Some(Verdict::OverBound)) => "~",
        (true, _) => " ",
        (false, _) => "?",
    };
    format!("{r:.2}{se}[{arcs}]{mark}")
}

fn model_text(s: &mut String, m: &ModelCheck) {
    let table_note = if m.table_signals() == m.key().signals {
        String::new()
    } else {
        format!(" (the table's {} model)", m.table_signals())
    };
    let _ = writeln!(s, "{}{table_note}, {} arcs:", m.key(), m.arcs());
    let _ = write!(s, "  elev_deg  epochs");
    for c in AgeClass::ALL {
        let _ = write!(s, "  {:>17}", age_label(c));
    }
    let _ = writeln!(s, "  | direct k=1 .. >10");
    let cells = m.cells();
    let mut bins: Vec<usize> = cells.iter().map(|c| c.bin).collect();
    bins.dedup();
    for bin in bins {
        let row: Vec<&CheckCell> = cells.iter().filter(|c| c.bin == bin).collect();
        let Some(first) = row.first() else { continue };
        let _ = write!(
            s,
            "  {:>3.0}-{:<4.0}{:>8}",
            first.elevation_min_deg, first.elevation_max_deg, first.epochs
        );
        for class in AgeClass::ALL {
            let text = row
                .iter()
                .find(|c| c.class == class)
                .map_or("-".to_string(), |c| cell_text(c));
            let _ = write!(s, "  {text:>17}");
        }
        let _ = write!(s, "  |");
        for class in AgeClass::ALL {
            let d = row
                .iter()
                .find(|c| c.class == class)
                .and_then(|c| c.direct_ratio)
                .map_or("-".to_string(), |d| format!("{d:.2}"));
            let _ = write!(s, " {d:>5}");
        }
        let _ = writeln!(s);
    }
    for c in cells.iter().filter(|c| c.judged) {
        let Some(r) = c.ratio else { continue };
        match c.verdict {
            Some(Verdict::OverBound) => {
                let _ = writeln!(
                    s,
                    "  warning: {} {:.0}-{:.0}° {}: over-bound, ratio {r:.3}: the propagated σ \
                     (and a protection level this line dominates) is {:.2}× what the data need",
                    m.key(),
                    c.elevation_min_deg,
                    c.elevation_max_deg,
                    age_label(c.class),
                    1.0 / r
                );
            }
            Some(Verdict::UnderBound) => {
                let _ = writeln!(
                    s,
                    "  FAIL: {} {:.0}-{:.0}° {}: under-bound, ratio {r:.3}: the data's σ is \
                     {r:.2}× the propagated one",
                    m.key(),
                    c.elevation_min_deg,
                    c.elevation_max_deg,
                    age_label(c.class)
                );
            }
            _ => {}
        }
    }
    let (ok, over, under) = m.verdict_counts();
    let _ = writeln!(
        s,
        "{}: {} judged cells: {ok} ok, {over} over-bound, {under} under-bound",
        m.key(),
        ok + over + under
    );
}

/// The check on screen: per model a table of cells `ratio±se[arcs]` with `!` under-bound,
/// `~` over-bound (judged cells), `?` not judged; the direct ratios; warnings with their cost;
/// the verdict line.
pub fn report_text(check: &RestartedCheck) -> String {
    let c = check.config();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "check: T = {} s, {} propagator, a filter started at every epoch of every arc ≥ {} s and \
         run up to {} epochs, raw arc mean removed. Cells: empirical σ / propagated σ ± standard \
         error [arcs]; judged with ≥ {} arcs and a standard error ≤ {}: ok within \
         [{OVER_BOUND_RATIO}, {UNDER_BOUND_RATIO}], ! under-bound (a failure), ~ over-bound (a \
         warning); ? not judged",
        c.smoothing_s,
        match c.form {
            Form::Exact => "exact",
            _ => "simplified",
        },
        c.min_arc_s,
        c.max_epochs,
        c.min_arcs,
        c.max_ratio_se
    );
    for m in check.models() {
        model_text(&mut s, m);
        age_class_text(&mut s, m);
    }
    let (short, no_model) = check.arcs_left_out();
    if short + no_model > 0 {
        let _ = writeln!(
            s,
            "  arcs left out: {short} shorter than {} s, {no_model} without a model",
            c.min_arc_s
        );
    }
    let (pok, pover, punder) = check.age_class_verdict_counts();
    let _ = writeln!(
        s,
        "check: {} judged age classes (bins pooled): {pok} ok, {pover} over-bound, {punder} \
         under-bound",
        pok + pover + punder
    );
    let (ok, over, under) = check.verdict_counts();
    let judged = ok + over + under;
    let line = if judged == 0 {
        "check: no judged cell (too few arcs)".to_string()
    } else if under > 0 {
        format!("check: FAIL: {under} of {judged} judged cells under-bound ({over} over-bound)")
    } else if over > 0 {
        format!("check: pass with warnings: {over} of {judged} judged cells over-bound, none under-bound")
    } else {
        format!("check: pass: all {judged} judged cells within [{OVER_BOUND_RATIO}, {UNDER_BOUND_RATIO}]")
    };
    let _ = writeln!(s, "{line}");
    s
}

/// The check as JSON: settings, a summary per model, and `cells`.
pub fn report_json(check: &RestartedCheck, table: Option<&Path>) -> serde_json::Value {
    let c = check.config();
    let num = |v: Option<f64>| v.filter(|x| x.is_finite());
    let mut cells = Vec::new();
    let mut models = Vec::new();
    let mut age_classes = Vec::new();
    let pooled = |p: Option<&PooledRatio>| match p {
        None => serde_json::Value::Null,
        Some(p) => serde_json::json!({
            "samples": p.samples,
            "arcs": p.arcs,
            "ratio": num(p.ratio),
            "ratio_se": num(p.ratio_se),
            "judged": p.judged,
            "verdict": p.verdict.map(|v| v.as_str()),
        }),
    };
    for m in check.models() {
        let k = m.key();
        for a in m.age_classes() {
            age_classes.push(serde_json::json!({
                "system": k.system.to_string(),
                "signals": k.signals,
                "combination": k.combination.as_str(),
                "age_class": a.class.label(),
                "propagated": pooled(Some(&a.propagated)),
                "direct": pooled(a.direct.as_ref()),
            }));
        }
    }
    for m in check.models() {
        let k = m.key();
        let (ok, over, under) = m.verdict_counts();
        models.push(serde_json::json!({
            "system": k.system.to_string(),
            "signals": k.signals,
            "table_signals": m.table_signals(),
            "combination": k.combination.as_str(),
            "arcs": m.arcs(),
            "judged_cells": ok + over + under,
            "ok": ok,
            "over_bound": over,
            "under_bound": under,
        }));
        for cell in m.cells() {
            cells.push(serde_json::json!({
                "system": k.system.to_string(),
                "signals": k.signals,
                "combination": k.combination.as_str(),
                "elev_lo_deg": cell.elevation_min_deg,
                "elev_hi_deg": cell.elevation_max_deg,
                "age_class": cell.class.label(),
                "epochs": cell.epochs,
                "samples": cell.samples,
                "arcs": cell.arcs,
                "ratio": num(cell.ratio),
                "ratio_se": num(cell.ratio_se),
                "empirical_sigma_m": num(Some(cell.empirical_sigma_m)),
                "predicted_sigma_m": num(Some(cell.predicted_sigma_m)),
                "direct_ratio": num(cell.direct_ratio),
                "judged": cell.judged,
                "verdict": cell.verdict.map(|v| v.as_str()),
                // Over-bound: how much larger σ (and a PL this line dominates) is than needed.
                "pl_inflation": num(cell.ratio.filter(|&r| r > 0.0 && r < OVER_BOUND_RATIO).map(|r| 1.0 / r)),
            }));
        }
    }
    let (ok, over, under) = check.verdict_counts();
    let (pok, pover, punder) = check.age_class_verdict_counts();
    serde_json::json!({
        "table": table.map(|p| p.display().to_string()),
        "smoothing_s": c.smoothing_s,
        "interval_s": c.interval_s,
        "max_epochs": c.max_epochs,
        "min_arc_s": c.min_arc_s,
        "min_arcs": c.min_arcs,
        "max_ratio_se": c.max_ratio_se,
        "propagator": match c.form { Form::Exact => "exact", _ => "simplified" },
        "sigma_phase_m": c.sigma_phase_m,
        "over_bound_below": OVER_BOUND_RATIO,
        "under_bound_above": UNDER_BOUND_RATIO,
        "judged_cells": ok + over + under,
        "over_bound_cells": over,
        "under_bound_cells": under,
        "pass": under + punder == 0,
        "judged_age_classes": pok + pover + punder,
        "over_bound_age_classes": pover,
        "under_bound_age_classes": punder,
        "models": models,
        "cells": cells,
        "age_classes": age_classes,
    })
}
