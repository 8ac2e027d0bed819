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

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use pvt::OrbitSource;
use smooth::{
    CheckCell, CheckConfig, RestartedCheck, DEFAULT_CHECK_EPOCHS, MIN_JUDGED_ARCS,
    OVER_BOUND_RATIO, UNDER_BOUND_RATIO,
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

pub use pipeline::validate::{report_json, report_text, verdict_result, UnderBound, Window};

/// The check of `table` on `arcs` ([`pipeline::validate::check_arcs`]), with a warning for the
/// arcs the table has no model for.
pub fn check_arcs<'a>(
    table: &CalibrationTable,
    arcs: impl IntoIterator<Item = &'a pvt::cmc::CmcArc>,
    config: CheckConfig,
) -> anyhow::Result<RestartedCheck> {
    let (check, no_model) = pipeline::validate::check_arcs(table, arcs, config)?;
    for key in no_model {
        eprintln!("pvt-app: warning: the table has no model for {key}: its arcs are not checked");
    }
    Ok(check)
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
