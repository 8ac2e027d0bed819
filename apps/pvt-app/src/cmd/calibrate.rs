//! `pvt-app calibrate`: the elevation-dependent error model from raw code-minus-carrier
//! (ALGORITHM.md §4), written as a calibration table (docs/calibration-table.md), with plots
//! and `--check`: the paper's claim that the propagated σ follows the smoothed error at every
//! filter age, where the direct (elevation-only) calibration cannot (docs/calibration.md).

use std::path::{Path, PathBuf};

use anyhow::Context;
use pipeline::calibrate::{
    calibrate_files, summary_table, CalibrateArgs, CheckArgs, JobReport, ModelArgs, Orbits,
    Outcome, WindowArgs,
};
use stochastic::CalibrationTable;

use crate::batch;
use crate::output::write_atomically;
use crate::plot::{Axis, Chart, Frame, Series};
use crate::run::{expand_inputs, FileKind};

/// Options of `calibrate`: the pipeline's [`CalibrateArgs`] in three parts among the outputs.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    model: ModelArgs,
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
    #[command(flatten)]
    check: CheckArgs,
    /// Also write the --check cells as JSON to this file (the format of `validate --out`).
    #[arg(long, requires = "check", conflicts_with = "out_dir")]
    check_out: Option<PathBuf>,
    #[command(flatten)]
    pictures: crate::report::Args,
    #[command(flatten)]
    window: WindowArgs,
}

/// Where one calibration writes.
struct Outputs<'a> {
    table: &'a Path,
    check: Option<&'a Path>,
    plots: Option<&'a Path>,
}

/// Runs `calibrate`: one table pooled over the files (`--out`), or one per file (`--out-dir`).
pub fn run(args: Args) -> anyhow::Result<()> {
    let cal = CalibrateArgs {
        model: args.model.clone(),
        check: args.check.clone(),
        window: args.window.clone(),
    };
    cal.check_ranges()?;
    let m = &cal.model;
    let (systems, combination) = (m.systems()?, m.combination()?);
    let obs_files = expand_inputs(&m.obs, FileKind::Observation)?;
    let orbits = Orbits::load(&m.nav, m.sp3.as_deref(), &m.clk, &systems)?;
    let calibrate = |paths: &[PathBuf], outputs: &Outputs<'_>| -> anyhow::Result<Outcome> {
        let outcome = calibrate_files(&cal, paths, orbits.source(), &systems, combination)?;
        write_outputs(&args, paths, &outcome, outputs)?;
        Ok(outcome)
    };
    if let Some(dir) = &args.out_dir {
        return run_batch(&args, dir, &obs_files, calibrate);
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
    let outcome = calibrate(&obs_files, &outputs)?;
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

/// The table (and check, plots) of one calibration over `paths`, written to `outputs`.
fn write_outputs(
    args: &Args,
    paths: &[PathBuf],
    outcome: &Outcome,
    outputs: &Outputs<'_>,
) -> anyhow::Result<()> {
    let json =
        serde_json::to_string_pretty(&outcome.calibration.table).context("encoding the table")?;
    write_atomically(outputs.table, format!("{json}\n").as_bytes())?;
    if let (Some(c), Some(p)) = (&outcome.check, outputs.check) {
        let json = super::validate::report_json(c, Some(outputs.table));
        let text = serde_json::to_string_pretty(&json).context("encoding the check")?;
        write_atomically(p, format!("{text}\n").as_bytes())?;
    }
    if let Some(dir) = outputs.plots {
        let header = &outcome.header;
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
        plots(dir, &outcome.calibration.table, &frame)?;
        if let Some(c) = &outcome.check {
            super::validate::plots(dir, c, &frame)?;
        }
    }
    Ok(())
}

/// One table per observation file, on the job pool, with a summary table.
fn run_batch(
    args: &Args,
    dir: &Path,
    obs_files: &[PathBuf],
    calibrate: impl Fn(&[PathBuf], &Outputs<'_>) -> anyhow::Result<Outcome> + Sync,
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
                check: args.check.check.then_some(check.as_path()),
                plots: plot_dir.as_deref(),
            };
            let outcome = calibrate(std::slice::from_ref(&job.input), &outputs)?;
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
    let table = summary_table(&jobs, &reports, args.check.check);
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
        let stem = k.file_stem();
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
            let curve = (0..=100)
                .map(|j| {
                    let lag = max_lag * f64::from(j) / 100.0;
                    (lag, p.correlated_m2(lag))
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
