//! `pvt-app validate`: the restarted-filter check of a given calibration table on other data
//! (other days, other stations with the same receiver type; docs/calibration.md): filters
//! started at every epoch of every arc, empirical over propagated σ per constellation, signal
//! pair, elevation bin and filter age, with an asymmetric verdict per cell
//! (`smooth::RestartedCheck`). `calibrate --check` is the same check on the calibration data:
//! both print, write and plot it through this module.
//!
//! Exit status: 1 when a judged cell under-bounds (ratio > 1.15: the model promises a smaller
//! error than the data have), after everything was written; 0 otherwise (over-bounding is a
//! warning with its cost); 2 on bad input.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use pvt::OrbitSource;
use smooth::{
    ArcCheck, CheckCell, CheckConfig, Form, ModelCheck, PooledRatio, RestartedCheck, Verdict,
    DEFAULT_CHECK_EPOCHS, MIN_JUDGED_ARCS, OVER_BOUND_RATIO, UNDER_BOUND_RATIO,
};
use stochastic::{AgeClass, CalibrationTable, Combination};

use crate::output::write_atomically;
use crate::plot::{Axis, Chart, Frame, Series};
use crate::run::{expand_inputs, parse_systems, FileKind, Navigation};

/// Options of `validate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The calibration table to validate (JSON, docs/calibration-table.md).
    #[arg(long)]
    calibration: PathBuf,
    /// Observation files (RINEX 2/3/4, CRINEX, gzip), pooled; they must share one interval.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    obs: Vec<PathBuf>,
    /// Navigation files, for the elevations.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    nav: Vec<PathBuf>,
    /// Precise orbits (SP3) for the elevations instead of the broadcast ones.
    #[arg(long)]
    sp3: Option<PathBuf>,
    /// RINEX clock files replacing the SP3 clocks (needs --sp3).
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    clk: Vec<PathBuf>,
    /// Constellations, by RINEX letter (G, R, E, C, J).
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    systems: Vec<String>,
    /// Code/phase combination.
    #[arg(long, default_value = "iono-free", value_parser = ["iono-free", "divergence-free", "single"])]
    combination: String,
    /// Hatch time constant T (s, within (0, 3600]); default the table's `smoothing_s`.
    #[arg(long)]
    smoothing_s: Option<f64>,
    /// Epochs each restarted filter runs for (at least 1).
    #[arg(long, default_value_t = DEFAULT_CHECK_EPOCHS)]
    check_epochs: u32,
    /// Elevation bin width (deg), within (0, 90].
    #[arg(long, default_value_t = 5.0)]
    bin_deg: f64,
    /// Lower edge of the first bin (deg), within [0, 90).
    #[arg(long, default_value_t = 5.0)]
    elevation_mask_deg: f64,
    /// Arcs shorter than this (s, within [0, 86400]) are not used.
    #[arg(long, default_value_t = 900.0)]
    min_arc_s: f64,
    /// Arcs a cell needs to be judged (at least 2).
    #[arg(long, default_value_t = MIN_JUDGED_ARCS)]
    min_arcs: u64,
    /// Propagator form of the prediction: the engine's `simplified` (carrier noise neglected)
    /// or `exact` (with --sigma-phase-m).
    #[arg(long, default_value = "simplified", value_parser = ["simplified", "exact"])]
    propagator: String,
    /// White carrier noise σ_Φ of the combination (m, within [0, 1]) for the exact form.
    #[arg(long, default_value_t = 0.0)]
    sigma_phase_m: f64,
    /// Only epochs at or after this time (ISO 8601, GPST, e.g. 2024-01-01T12:07:30).
    #[arg(long)]
    from: Option<String>,
    /// Only epochs before this time (ISO 8601, GPST).
    #[arg(long)]
    to: Option<String>,
    /// The cells as JSON: {"cells": [{"system", "signals", "elev_lo_deg", ...}]}.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder for the ratio plots (one per model).
    #[arg(long)]
    plots: Option<PathBuf>,
}

/// A judged cell under-bounds: the exit status is 1 (not 2: the input was fine).
#[derive(Debug)]
pub struct UnderBound {
    /// Judged cells with ratio > 1.15.
    pub cells: usize,
}

impl std::fmt::Display for UnderBound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} judged cell(s) under-bound (empirical / propagated σ > {UNDER_BOUND_RATIO}): the \
             table promises a smaller error than the data have",
            self.cells
        )
    }
}

impl std::error::Error for UnderBound {}

/// An epoch window in GPST nanoseconds: [from, to).
#[derive(Debug, Clone, Copy, Default)]
pub struct Window {
    from_ns: Option<i64>,
    to_ns: Option<i64>,
}

impl Window {
    /// From the `--from` / `--to` options.
    pub fn parse(from: Option<&str>, to: Option<&str>) -> anyhow::Result<Window> {
        let one = |name: &str, v: Option<&str>| -> anyhow::Result<Option<i64>> {
            v.map(|s| {
                obs::Epoch::parse_iso8601(s, obs::TimeSystem::Gpst)
                    .map(|e| e.gpst_ns())
                    .with_context(|| {
                        format!(
                            "{name} {s:?}: expected an ISO 8601 time such as 2024-01-01T12:07:30"
                        )
                    })
            })
            .transpose()
        };
        let w = Window {
            from_ns: one("--from", from)?,
            to_ns: one("--to", to)?,
        };
        if let (Some(a), Some(b)) = (w.from_ns, w.to_ns) {
            if b <= a {
                bail!("--to must be later than --from");
            }
        }
        Ok(w)
    }

    /// Whether an epoch is inside.
    pub fn contains(&self, t: obs::Epoch) -> bool {
        let ns = t.gpst_ns();
        self.from_ns.is_none_or(|a| ns >= a) && self.to_ns.is_none_or(|b| ns < b)
    }
}

/// Runs `validate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    use crate::run::{check_range, Range, MAX_SMOOTHING_S};
    for (name, v, range) in [
        ("--bin-deg", args.bin_deg, Range::above(0.0, 90.0)),
        (
            "--elevation-mask-deg",
            args.elevation_mask_deg,
            Range::below(0.0, 90.0),
        ),
        ("--min-arc-s", args.min_arc_s, Range::closed(0.0, 86_400.0)),
        (
            "--sigma-phase-m",
            args.sigma_phase_m,
            Range::closed(0.0, 1.0),
        ),
    ] {
        check_range(name, v, range)?;
    }
    if let Some(t) = args.smoothing_s {
        check_range("--smoothing-s", t, Range::above(0.0, MAX_SMOOTHING_S))?;
    }
    if args.check_epochs == 0 {
        bail!("--check-epochs must be at least 1");
    }
    if args.min_arcs < 2 {
        bail!("--min-arcs must be at least 2 (a standard error needs two arcs)");
    }
    let form = crate::run::parse_form(&args.propagator)?;
    let window = Window::parse(args.from.as_deref(), args.to.as_deref())?;
    let systems = parse_systems(&args.systems)?;
    let combination: Combination = args
        .combination
        .parse()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))?;
    let table = crate::run::load_table(Some(&args.calibration))?;
    let obs_files = expand_inputs(&args.obs, FileKind::Observation)?;
    let store = Navigation::load(&expand_inputs(&args.nav, FileKind::Navigation)?, &systems)?.store;
    let precise = crate::run::load_precise(args.sp3.as_deref(), &args.clk)?;
    let orbits: &dyn OrbitSource = match &precise {
        Some(p) => p,
        None => &store,
    };

    let mut arcs = Vec::new();
    let mut interval_s: Option<f64> = None;
    let mut first_header: Option<obs::ObsHeader> = None;
    for path in &obs_files {
        let file = super::calibrate::read_arcs(path, orbits, &systems, combination, window)?;
        first_header.get_or_insert_with(|| file.header.clone());
        match interval_s {
            None => interval_s = Some(file.interval_s),
            Some(first) if (first - file.interval_s).abs() > 1e-6 * first => bail!(
                "{}: epoch interval {} s differs from the first file's {first} s: validate each \
                 interval separately",
                path.display(),
                file.interval_s
            ),
            Some(_) => {}
        }
        eprint!("{}", file.summary);
        arcs.extend(file.arcs);
    }
    let interval_s = interval_s.context("no observation file given")?;
    if let Some(t) = table.interval_s() {
        if (t - interval_s).abs() > 1e-6 * t {
            eprintln!(
                "pvt-app: warning: {} was calibrated at {t} s, the data are at {interval_s} s: the \
                 white/Gauss-Markov split depends on the interval",
                args.calibration.display()
            );
        }
    }
    let mut config = CheckConfig::new(interval_s, args.smoothing_s.unwrap_or(table.smoothing_s()));
    config.max_epochs = args.check_epochs;
    config.bin_deg = args.bin_deg;
    config.min_elevation_deg = args.elevation_mask_deg;
    config.min_arc_s = args.min_arc_s;
    config.form = form;
    config.sigma_phase_m = args.sigma_phase_m;
    config.min_arcs = args.min_arcs;
    let check = check_arcs(&table, &arcs, config)?;
    eprint!("{}", report_text(&check));
    if let Some(out) = &args.out {
        let json = report_json(&check, Some(&args.calibration));
        let text = serde_json::to_string_pretty(&json).context("encoding the cells")?;
        write_atomically(out, format!("{text}\n").as_bytes())?;
        eprintln!("pvt-app: wrote {}", out.display());
    }
    if let Some(dir) = &args.plots {
        let frame = match &first_header {
            Some(h) => Frame::new(
                h.marker_name.trim(),
                h.time_of_first_obs,
                obs::TimeSystem::Gpst,
            ),
            None => Frame::plain("GPST"),
        };
        plots(dir, &check, &frame)?;
    }
    verdict_result(&check)
}

/// The check of `table` on `arcs`.
pub fn check_arcs<'a>(
    table: &CalibrationTable,
    arcs: impl IntoIterator<Item = &'a pvt::cmc::CmcArc>,
    config: CheckConfig,
) -> anyhow::Result<RestartedCheck> {
    let mut check = RestartedCheck::new(config).context("check settings")?;
    let mut no_model = std::collections::BTreeSet::new();
    for arc in arcs {
        let r = check
            .add_arc(table, &arc.key, &arc.samples)
            .with_context(|| format!("{} arc", arc.sat))?;
        if r == ArcCheck::NoModel {
            no_model.insert(arc.key.to_string());
        }
    }
    for key in no_model {
        eprintln!("pvt-app: warning: the table has no model for {key}: its arcs are not checked");
    }
    Ok(check)
}

/// Ok, or [`UnderBound`] when a judged cell or a judged age class (bins pooled) under-bounds.
pub fn verdict_result(check: &RestartedCheck) -> anyhow::Result<()> {
    let (_, _, under) = check.verdict_counts();
    let (_, _, under_pooled) = check.age_class_verdict_counts();
    if under + under_pooled > 0 {
        return Err(UnderBound {
            cells: under + under_pooled,
        }
        .into());
    }
    Ok(())
}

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

/// Per model `DIR/<system>_<signals>_<combination>_check.svg`: the propagated ratio of the judged
/// cells per age class against elevation (lines), the direct ones (dashed), and the two bounds.
pub fn plots(dir: &Path, check: &RestartedCheck, frame: &Frame) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for m in check.models() {
        let k = m.key();
        let stem = format!(
            "{}_{}_{}",
            k.system,
            k.signals.replace('+', "-"),
            k.combination.as_str()
        );
        let cells = m.cells();
        let centre = |c: &CheckCell| 0.5 * (c.elevation_min_deg + c.elevation_max_deg);
        let (x0, x1) = cells
            .iter()
            .map(centre)
            .fold((90.0f64, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
        let (x0, x1) = if x0 <= x1 { (x0, x1) } else { (0.0, 90.0) };
        let ratios = |a: AgeClass, direct: bool| -> Vec<(f64, f64)> {
            cells
                .iter()
                .filter(|c| c.judged && c.class == a)
                .filter_map(|c| {
                    if direct { c.direct_ratio } else { c.ratio }.map(|r| (centre(c), r))
                })
                .collect()
        };
        // One colour an age class: solid the propagated model, dashed the direct one.
        let mut series: Vec<Series> = AgeClass::ALL
            .iter()
            .enumerate()
            .map(|(j, &a)| Series::solid(format!("k = {}", a.label()), ratios(a, false)).index(j))
            .collect();
        series.extend(
            AgeClass::ALL
                .iter()
                .enumerate()
                .map(|(j, &a)| Series::dashed("", ratios(a, true)).index(j)),
        );
        for b in [OVER_BOUND_RATIO, UNDER_BOUND_RATIO] {
            series.push(Series::line("", vec![(x0, b), (x1, b)]).index(7));
        }
        Chart::new(
            &format!(
                "{k}: empirical / predicted σ of the smoothed CmC (T = {} s, judged cells)",
                check.config().smoothing_s
            ),
            frame,
            Axis::linear("elevation (deg)"),
            Axis::linear("empirical / predicted σ (ratio, 1)"),
        )
        .series(series)
        .note(&format!(
            "solid: the propagated model; dashed: the direct (elevation-only) σ; grey: \
             over-bound below {OVER_BOUND_RATIO}, under-bound above {UNDER_BOUND_RATIO}"
        ))
        .write(&dir.join(format!("{stem}_check.svg")))?;
    }
    Ok(())
}
