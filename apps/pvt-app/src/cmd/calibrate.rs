//! `pvt-app calibrate`: the elevation-dependent error model from raw code-minus-carrier
//! (ALGORITHM.md §4), written as a calibration table (docs/calibration-table.md), with plots
//! and `--check`: the paper's claim that the propagated σ follows the smoothed error at every
//! filter age, where the direct (elevation-only) calibration cannot (docs/calibration.md).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use pvt::OrbitSource;
use smooth::CheckConfig;
use stochastic::{
    ArcUse, CalibrationAccumulator, CalibrationConfig, CalibrationTable, Combination, ModelKey,
};

use super::validate::Window;
use crate::batch;
use crate::output::write_atomically;
use crate::plot::{Axis, Chart, Frame, Series};
use crate::run::{expand_inputs, parse_systems, FileKind, Navigation};

/// Options of `calibrate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Observation files (RINEX 2/3/4, CRINEX, gzip); several files (days, stations) pool into
    /// one table. Repeat or list several.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    obs: Vec<PathBuf>,
    /// Navigation files (RINEX 2/3/4, gzip), for the elevations; repeat or list several.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    nav: Vec<PathBuf>,
    /// Precise orbits (SP3-c/d) for the elevations instead of the broadcast ones.
    #[arg(long)]
    sp3: Option<PathBuf>,
    /// RINEX clock files replacing the SP3 clocks (needs --sp3; the elevations do not depend on
    /// them, but a satellite without a clock has no state).
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    clk: Vec<PathBuf>,
    /// Elevation bin width (deg), within (0, 90].
    #[arg(long, default_value_t = 5.0)]
    bin_deg: f64,
    /// Lowest elevation reported (deg, within [0, 90)): the lower edge of the first bin. Arcs are still used
    /// down to the horizon, below it only as the later ends of sample pairs.
    #[arg(long, default_value_t = 5.0)]
    elevation_mask_deg: f64,
    /// Noise floor σ_NF (m, within [0, 10]): chosen, not estimated (arc-mean removal hides it).
    #[arg(long, default_value_t = 0.02)]
    noise_floor_m: f64,
    /// Hatch time constant T (s, within (0, 3600]) of the direct calibration `sigma_smoothed_m`
    /// and of `--check`.
    #[arg(long, default_value_t = 100.0)]
    smoothing_s: f64,
    /// Constellations, by RINEX letter.
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    systems: Vec<String>,
    /// Code/phase combination.
    #[arg(long, default_value = "iono-free", value_parser = ["iono-free", "divergence-free", "single"])]
    combination: String,
    /// Arcs shorter than this (s, within [0, 86400]) are dropped: their mean, which is removed,
    /// is too uncertain.
    #[arg(long, default_value_t = 900.0)]
    min_arc_s: f64,
    /// Largest lag of the de-correlation (s, within (0, 86400]); lags are 1, 2, 4, ... × the
    /// epoch interval.
    #[arg(long, default_value_t = 2000.0)]
    max_lag_s: f64,
    /// Upper bound of the Gauss-Markov τ in the fit (s, within (1, 100000]); ALGORITHM.md §4's
    /// 10⁴ s by default. `--max-tau-s 1000` (about the shortest arc used) keeps the fit from a
    /// τ the arcs cannot resolve (docs/calibration.md, ZIMM).
    #[arg(long, default_value_t = 1e4)]
    max_tau_s: f64,
    /// The calibration table to write (JSON, docs/calibration-table.md); written atomically.
    #[arg(long, required_unless_present = "out_dir", conflicts_with = "out_dir")]
    out: Option<PathBuf>,
    /// Batch mode: one table per observation file instead of one pooled table, in this folder
    /// (`<input>.json`, its report `<input>.txt`, `<input>.check.json` with --check) and
    /// `summary.csv` (also shown on screen).
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Jobs running at once in batch mode (0: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Folder for plots: per constellation the reconstructed ACF with the fitted model, the
    /// straight-line first guess, σ and τ against elevation (and the --check ratios).
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Check the calibrated model against the data: smoothed code-minus-carrier of filters
    /// started at every epoch against the propagated σ, per constellation, signal pair,
    /// elevation bin and filter age (the check of `validate`, on the calibration data). Exit
    /// status 1 when a judged cell under-bounds.
    #[arg(long)]
    check: bool,
    /// Epochs each filter of --check runs for.
    #[arg(long, default_value_t = smooth::DEFAULT_CHECK_EPOCHS)]
    check_epochs: u32,
    /// Arcs a cell of --check needs to be judged (at least 2).
    #[arg(long, default_value_t = smooth::MIN_JUDGED_ARCS)]
    check_min_arcs: u64,
    /// Also write the --check cells as JSON to this file (the format of `validate --out`).
    #[arg(long, requires = "check", conflicts_with = "out_dir")]
    check_out: Option<PathBuf>,
    #[command(flatten)]
    pictures: crate::report::Args,
    /// Only epochs at or after this time (ISO 8601, GPST).
    #[arg(long)]
    from: Option<String>,
    /// Only epochs before this time (ISO 8601, GPST).
    #[arg(long)]
    to: Option<String>,
}

/// Where one calibration writes.
struct Outputs<'a> {
    table: &'a Path,
    check: Option<&'a Path>,
    plots: Option<&'a Path>,
}

/// Runs `calibrate`: one table pooled over the files (`--out`), or one per file (`--out-dir`).
pub fn run(args: Args) -> anyhow::Result<()> {
    validate(&args)?;
    let systems = parse_systems(&args.systems)?;
    let combination: Combination = args
        .combination
        .parse()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))?;
    let obs_files = expand_inputs(&args.obs, FileKind::Observation)?;
    let store = Navigation::load(&expand_inputs(&args.nav, FileKind::Navigation)?, &systems)?.store;
    let precise = crate::run::load_precise(args.sp3.as_deref(), &args.clk)?;
    let orbits: &(dyn OrbitSource + Sync) = match &precise {
        Some(p) => p,
        None => &store,
    };
    if let Some(dir) = &args.out_dir {
        return run_batch(&args, dir, &obs_files, orbits, &systems, combination);
    }
    let out = args
        .out
        .as_deref()
        .context("--out FILE for one pooled table, or --out-dir DIR for one table per file")?;
    let plot_dir = args.pictures.plot_dir(args.plots.as_deref());
    let outputs = Outputs {
        table: out,
        check: args.check_out.as_deref(),
        plots: plot_dir.as_deref(),
    };
    let outcome = calibrate_files(&args, &obs_files, orbits, &systems, combination, &outputs)?;
    eprint!("{}", outcome.log);
    eprintln!("pvt-app: wrote {}", out.display());
    if let Some(dir) = &args.pictures.report {
        let frame = Frame::new(
            outcome.header.marker_name.trim(),
            outcome.header.time_of_first_obs,
            args.pictures.time_system()?,
        );
        crate::figures::calibrate_report(
            dir,
            &frame,
            &outcome.calibration.table,
            &outcome.log,
            &obs_files,
            plot_dir.as_deref(),
        )?;
    }
    match &outcome.check {
        Some(c) => super::validate::verdict_result(c),
        None => Ok(()),
    }
}

/// One calibration pooled over `paths`: the table (and check, plots) written to `outputs`.
fn calibrate_files(
    args: &Args,
    paths: &[PathBuf],
    orbits: &dyn OrbitSource,
    systems: &[obs::Constellation],
    combination: Combination,
    outputs: &Outputs<'_>,
) -> anyhow::Result<Outcome> {
    let mut log = String::new();
    let mut arcs = Vec::new();
    let mut interval_s: Option<f64> = None;
    let (mut epochs, mut samples) = (0, 0);
    let mut header = None;
    let window = Window::parse(args.from.as_deref(), args.to.as_deref())?;
    for path in paths {
        let file = read_arcs(path, orbits, systems, combination, window)?;
        let dt = file.interval_s;
        match interval_s {
            None => interval_s = Some(dt),
            Some(first) if (first - dt).abs() > 1e-6 * first => bail!(
                "{}: epoch interval {dt} s differs from the first file's {first} s; a table \
                 holds one sampling (the white/Gauss-Markov split depends on it): calibrate \
                 each interval separately",
                path.display()
            ),
            Some(_) => {}
        }
        log.push_str(&file.summary);
        epochs += file.epochs;
        samples += file.samples;
        header.get_or_insert(file.header);
        arcs.extend(file.arcs);
    }
    let (Some(interval_s), Some(header)) = (interval_s, header) else {
        bail!("no observation file given");
    };

    let mut config = CalibrationConfig::new(interval_s);
    config.bin_deg = args.bin_deg;
    config.min_elevation_deg = args.elevation_mask_deg;
    config.max_lag_s = args.max_lag_s.max(interval_s);
    config.max_tau_s = args.max_tau_s;
    config.noise_floor_m = args.noise_floor_m;
    config.min_arc_s = args.min_arc_s;
    config.smoothing_s = args.smoothing_s;
    let mut acc = CalibrationAccumulator::new(config).context("calibration settings")?;
    let mut used = Vec::with_capacity(arcs.len());
    let mut per_key: BTreeMap<ModelKey, (u64, u64)> = BTreeMap::new();
    for arc in &arcs {
        let u = acc
            .add_arc_with_direct(&arc.key, &arc.samples)
            .with_context(|| format!("{} arc", arc.sat))?;
        let counts = per_key.entry(arc.key.clone()).or_default();
        match u {
            ArcUse::Used { .. } => {
                counts.0 += 1;
                used.push(arc);
            }
            _ => counts.1 += 1,
        }
    }
    let calibration = acc.finish().context("calibration")?;
    let json = serde_json::to_string_pretty(&calibration.table).context("encoding the table")?;
    write_atomically(outputs.table, format!("{json}\n").as_bytes())?;
    log.push_str(&table_report(&calibration, &per_key, &config));
    log.push_str(&glonass_pooling_report(&arcs, &config));

    let check = if args.check {
        let mut c = CheckConfig::new(config.interval_s, config.smoothing_s);
        c.max_epochs = args.check_epochs;
        c.bin_deg = config.bin_deg;
        c.min_elevation_deg = config.min_elevation_deg;
        c.min_arc_s = config.min_arc_s;
        c.min_arcs = args.check_min_arcs;
        let c = super::validate::check_arcs(&calibration.table, used.iter().copied(), c)?;
        log.push_str(&super::validate::report_text(&c));
        if let Some(p) = outputs.check {
            let json = super::validate::report_json(&c, Some(outputs.table));
            let text = serde_json::to_string_pretty(&json).context("encoding the check")?;
            write_atomically(p, format!("{text}\n").as_bytes())?;
        }
        Some(c)
    } else {
        None
    };
    if let Some(dir) = outputs.plots {
        let station = if paths.len() > 1 {
            format!(
                "{} files pooled, the first {}",
                paths.len(),
                header.marker_name.trim()
            )
        } else {
            header.marker_name.trim().to_string()
        };
        let frame = Frame::new(
            &station,
            header.time_of_first_obs,
            args.pictures.time_system()?,
        );
        plots(dir, &calibration.table, &frame)?;
        if let Some(c) = &check {
            super::validate::plots(dir, c, &frame)?;
        }
    }
    Ok(Outcome {
        log,
        calibration,
        check,
        epochs,
        samples,
        interval_s,
        header,
    })
}

/// One table per observation file, on the job pool, with a summary table.
fn run_batch(
    args: &Args,
    dir: &Path,
    obs_files: &[PathBuf],
    orbits: &(dyn OrbitSource + Sync),
    systems: &[obs::Constellation],
    combination: Combination,
) -> anyhow::Result<()> {
    let jobs = batch::jobs(obs_files)?;
    batch::prepare_out_dir(dir)?;
    let batch_plots = args.pictures.plot_dir(args.plots.as_deref());
    let reports = batch::run_jobs(
        &jobs,
        args.jobs,
        |_, job, bar| -> anyhow::Result<JobReport> {
            let started = std::time::Instant::now();
            let table = dir.join(format!("{}.json", job.name));
            let check = dir.join(format!("{}.check.json", job.name));
            let plot_dir = batch_plots.as_ref().map(|p| p.join(&job.name));
            let outputs = Outputs {
                table: &table,
                check: args.check.then_some(check.as_path()),
                plots: plot_dir.as_deref(),
            };
            let paths = [job.input.clone()];
            let outcome = calibrate_files(args, &paths, orbits, systems, combination, &outputs)?;
            write_atomically(
                &dir.join(format!("{}.txt", job.name)),
                outcome.log.as_bytes(),
            )?;
            bar.inc(outcome.epochs);
            Ok(JobReport {
                outcome,
                seconds: started.elapsed().as_secs_f64(),
            })
        },
    )?;
    let table = summary_table(&jobs, &reports, args.check);
    if let Some(report) = &args.pictures.report {
        crate::figures::batch_report(
            report,
            "calibrate",
            &table,
            None,
            batch_plots.as_deref(),
            args.pictures.time_system()?,
        )?;
    }
    batch::finish(dir, &jobs, &reports, &table, "tables")?;
    // A check that under-bounds in any job: exit 1 (after every output was written).
    let under: usize = reports
        .iter()
        .flatten()
        .filter_map(|r| r.outcome.check.as_ref())
        .map(|c| c.verdict_counts().2)
        .sum();
    if under > 0 {
        return Err(super::validate::UnderBound { cells: under }.into());
    }
    Ok(())
}

fn validate(args: &Args) -> anyhow::Result<()> {
    use crate::run::{check_range, Range, MAX_SMOOTHING_S};
    for (name, v, range) in [
        ("--bin-deg", args.bin_deg, Range::above(0.0, 90.0)),
        (
            "--smoothing-s",
            args.smoothing_s,
            Range::above(0.0, MAX_SMOOTHING_S),
        ),
        (
            "--max-lag-s",
            args.max_lag_s,
            Range::above(0.0, SECONDS_PER_DAY),
        ),
        ("--max-tau-s", args.max_tau_s, Range::above(1.0, 1e5)),
        (
            "--noise-floor-m",
            args.noise_floor_m,
            Range::closed(0.0, MAX_NOISE_FLOOR_M),
        ),
        (
            "--min-arc-s",
            args.min_arc_s,
            Range::closed(0.0, SECONDS_PER_DAY),
        ),
        (
            "--elevation-mask-deg",
            args.elevation_mask_deg,
            Range::below(0.0, 90.0),
        ),
    ] {
        check_range(name, v, range)?;
    }
    if args.check_epochs == 0 {
        bail!("--check-epochs must be at least 1");
    }
    if args.check_min_arcs < 2 {
        bail!("--check-min-arcs must be at least 2 (a standard error needs two arcs)");
    }
    Ok(())
}

/// A day (s): the longest arc or lag of a calibration.
const SECONDS_PER_DAY: f64 = 86_400.0;
/// Largest noise floor accepted (m): a code bias of 10 m is a fault, not a floor.
const MAX_NOISE_FLOOR_M: f64 = 10.0;

pub(crate) use pipeline::calibrate::read_arcs;
use pipeline::calibrate::{
    glonass_pooling_report, summary_table, table_report, JobReport, Outcome,
};

/// Up to `n` indices spread evenly over `0..len`.
fn spread(len: usize, n: usize) -> Vec<usize> {
    if len <= n {
        return (0..len).collect();
    }
    let mut v: Vec<usize> = (0..n)
        .map(|j| ((j * (len - 1)) as f64 / (n - 1) as f64).round() as usize)
        .collect();
    v.dedup();
    v
}

/// Elevation bins shown in the ACF and first-guess figures (one legend entry each).
const PLOT_BINS: usize = 5;
/// Figure 2 shows lags up to this many intervals.
const ACF_PLOT_LAGS: f64 = 16.0 * (1.0 + 1e-9);

fn plots(dir: &Path, table: &CalibrationTable, frame: &Frame) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for m in table.models() {
        let k = m.key();
        let stem = format!(
            "{}_{}_{}",
            k.system,
            k.signals.replace('+', "-"),
            k.combination.as_str()
        );
        let bins = m.bins();
        let table_dt = table.interval_s().unwrap_or(30.0);
        let pick = spread(bins.len(), PLOT_BINS);

        // Figure 2: reconstructed ACF (markers, R(0) at lag 0) and the fitted model (the line of
        // the same colour; one legend entry for both).
        let mut series = Vec::new();
        for (j, &i) in pick.iter().enumerate() {
            let b = &bins[i];
            let mut pts: Vec<(f64, f64)> =
                b.sigma_total_m.map(|s| (0.0, s * s)).into_iter().collect();
            // The informative lags: up to 16 intervals (all of them are in the table).
            let shown = b.acf.iter().filter(|p| p.lag_s <= ACF_PLOT_LAGS * table_dt);
            pts.extend(shown.clone().map(|p| (p.lag_s, p.acf_m2)));
            let max_lag = shown.map(|p| p.lag_s).fold(0.0, f64::max);
            let p = b.params;
            let (gm2, nf2) = (p.sigma_gm_m().powi(2), p.sigma_nf_m().powi(2));
            let curve = (0..=100)
                .map(|j| {
                    let lag = max_lag * f64::from(j) / 100.0;
                    (lag, gm2 * (-lag / p.tau_s()).exp() + nf2)
                })
                .collect();
            series.push(Series::points("", pts).index(j));
            series.push(
                Series::line(
                    format!(
                        "{:.1}°: σ_GM {:.2} m, τ {:.0} s, σ_WN {:.2} m",
                        b.elevation_deg,
                        p.sigma_gm_m(),
                        p.tau_s(),
                        p.sigma_wn_m()
                    ),
                    curve,
                )
                .index(j),
            );
        }
        Chart::new(
            &format!("{k}: reconstructed ACF R(τ') = R(0) − D(τ') and fitted model"),
            frame,
            Axis::linear("lag τ' (s)"),
            Axis::linear("R(τ') (m²)"),
        )
        .series(series)
        .note(
            "markers: the data of each elevation bin (at lag 0 R(0), with the white noise σ_WN²); \
             lines: the fitted σ_GM² exp(−τ'/τ) + σ_NF², same colour",
        )
        .write(&dir.join(format!("{stem}_acf.svg")))?;

        // Figure 3: the straight-line first guess through R(τ') - σ_NF² at the smallest lags.
        let mut series = Vec::new();
        for (j, &i) in pick.iter().enumerate() {
            let b = &bins[i];
            let Some(l) = b.first_guess else { continue };
            let nf2 = b.params.sigma_nf_m().powi(2);
            let x_max = 4.0 * l.max_lag_s;
            let pts = b
                .acf
                .iter()
                .filter(|p| p.lag_s <= x_max)
                .map(|p| (p.lag_s, p.acf_m2 - nf2))
                .collect();
            let x_end = (-l.intercept_m2 / l.slope_m2_s).clamp(0.0, 1.5 * l.max_lag_s);
            let x_end = if x_end > 0.0 {
                x_end
            } else {
                1.5 * l.max_lag_s
            };
            series.push(Series::points("", pts).index(j));
            series.push(
                Series::dashed(
                    format!(
                        "{:.1}°: line {:.3} m² {:+.5} m²/s·τ'",
                        b.elevation_deg, l.intercept_m2, l.slope_m2_s
                    ),
                    vec![
                        (0.0, l.intercept_m2),
                        (x_end, l.intercept_m2 + l.slope_m2_s * x_end),
                    ],
                )
                .index(j),
            );
        }
        if !series.is_empty() {
            Chart::new(
                &format!("{k}: straight-line first guess (intercept ≈ σ_GM², slope ≈ −σ_GM²/τ)"),
                frame,
                Axis::linear("lag τ' (s)"),
                Axis::linear("R(τ') − σ_NF² (m²)"),
            )
            .series(series)
            .note("markers: R(τ') − σ_NF² of each elevation bin; dashed: its line, same colour")
            .write(&dir.join(format!("{stem}_first_guess.svg")))?;
        }

        // σ against elevation.
        let col = |f: &dyn Fn(&stochastic::CalibrationBin) -> Option<f64>| -> Vec<(f64, f64)> {
            bins.iter()
                .filter_map(|b| f(b).map(|v| (b.elevation_deg, v)))
                .collect()
        };
        Chart::new(
            &format!("{k}: σ of raw code-minus-carrier and of the converged smoothed range"),
            frame,
            Axis::linear("elevation (deg)"),
            Axis::linear("σ (m)").from_zero(),
        )
        .series(vec![
            Series::line("σ_total", col(&|b| b.sigma_total_m)),
            Series::line("σ_WN (white)", col(&|b| Some(b.params.sigma_wn_m()))),
            Series::line("σ_GM (Gauss-Markov)", col(&|b| Some(b.params.sigma_gm_m()))),
            Series::dashed(
                format!("σ smoothed, direct (T = {} s)", table.smoothing_s()),
                col(&|b| b.sigma_smoothed_m),
            ),
        ])
        .write(&dir.join(format!("{stem}_sigma.svg")))?;
        Chart::new(
            &format!("{k}: Gauss-Markov correlation time"),
            frame,
            Axis::linear("elevation (deg)"),
            Axis::log("τ (s, log scale)"),
        )
        .series(vec![Series::line("τ", col(&|b| Some(b.params.tau_s())))])
        .write(&dir.join(format!("{stem}_tau.svg")))?;
        Chart::new(
            &format!("{k}: mean arc-mean-removed code-minus-carrier (a code bias, not noise)"),
            frame,
            Axis::linear("elevation (deg)"),
            Axis::linear("mean CmC (m)"),
        )
        .series(vec![Series::line("mean CmC", col(&|b| b.mean_cmc_m))])
        .write(&dir.join(format!("{stem}_mean_cmc.svg")))?;
    }
    Ok(())
}
