//! `pvt-app solve`: position, clocks, DOPs, formal σ and protection levels per epoch. The pass,
//! its layouts and summaries are `pipeline`'s ([`pipeline::solve`], [`pipeline::rows`],
//! [`pipeline::summary`]); here: the options, the files, the exports, the plots and the report.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::TimeSystem;
use pipeline::output::Sink;
use pipeline::solve::{solve_into, summary_table, JobReport, Layout, Output, RowLayout};
use pipeline::summary::{errors_and_pls, RunSummary};
use pvt::engine::Weighting;

pub use pipeline::solve::parse_weighting;

use crate::batch;
use crate::cmd::solve_plots;
use crate::run::{
    expand_inputs, run_stream, run_streaming, EpochStream, FileKind, Inputs, Progress, Row,
    RunArgs, RunMeta,
};

/// Options of `solve`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub run: RunArgs,
    /// Weighting: propagated (every line of sight from its first epoch with its propagated σ),
    /// elevation (direct calibration, converged filters only), equal.
    #[arg(long, default_value = "propagated", value_parser = ["propagated", "elevation", "equal"])]
    weighting: String,
    /// Output layout: csv, pos (RTKLIB, ECEF), json (one object a line), or a map/receiver
    /// export: kml, geojson, gpx, nmea (GGA/RMC/GST) (docs/reports.md).
    #[arg(long, default_value = "csv", value_parser = ["csv", "pos", "json", "kml", "geojson", "gpx", "nmea"])]
    format: String,
    /// Output file (stdout if absent); written under a temporary name and renamed when complete.
    #[arg(long, conflicts_with = "out_dir")]
    out: Option<PathBuf>,
    /// Map/receiver exports written beside the main output (same stem, `tlse.csv` gives
    /// `tlse.kml`...): kml, geojson, gpx, nmea, comma-separated; needs --out or --out-dir.
    #[arg(long, value_delimiter = ',', value_parser = ["kml", "geojson", "gpx", "nmea"])]
    export: Vec<String>,
    /// Batch mode: one output per observation file in this folder, named after the input
    /// (`NIST00USA_R_20230010000_01D_30S_MO.csv`), and `summary.csv` (also shown on screen).
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Jobs running at once in batch mode (0: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Folder for plots (error and PL time series, horizontal scatter, Stanford diagrams); in
    /// batch mode one subfolder per input and `batch_summary.svg`.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Horizontal and vertical alert limits HAL,VAL (m) of the Stanford-ESA diagrams.
    #[arg(long, default_value = "40,50")]
    alert_limits: String,
    #[command(flatten)]
    pictures: crate::report::Args,
    /// Estimate the signal-in-space σ per constellation (BeiDou per orbit type) from the run's
    /// post-fit residuals (variance components, docs/algorithms/sis-vce.md; propagated
    /// weighting, one observation file): `report` shows it (the run is unchanged), `apply`
    /// estimates in a first pass and weights the run with each estimated group's upper 95 %
    /// bound.
    #[arg(long, value_parser = ["report", "apply"])]
    estimate_sis: Option<String>,
    /// Write the σ_SIS estimate as JSON to this file (needs --estimate-sis).
    #[arg(long, requires = "estimate_sis")]
    sis_out: Option<PathBuf>,
}

/// Runs `solve`: one file (rows to `--out` or stdout), or a batch with `--out-dir`.
pub fn run_cmd(args: Args) -> anyhow::Result<()> {
    let weighting = parse_weighting(&args.weighting)?;
    let limits = crate::cmd::compare::parse_alert_limits(&args.alert_limits)?;
    let system = args.pictures.time_system()?;
    let inputs = expand_inputs(&args.run.obs, FileKind::Observation)?;
    if args.estimate_sis.is_some() {
        if args.out_dir.is_some() {
            bail!("--estimate-sis: one observation file (or --continuous session), not --out-dir");
        }
        if weighting != Weighting::Propagated {
            bail!(
                "--estimate-sis: needs --weighting propagated (the estimate splits the weights' \
                 variance into the propagated part and σ_SIS)"
            );
        }
    }
    if args.out_dir.is_some() {
        if args.run.continuous {
            bail!(
                "--continuous: the --obs files are one session with one output; --out-dir is \
                 for independent files"
            );
        }
        return run_batch(&args, weighting, &inputs, limits, system);
    }
    if inputs.len() != 1 && !args.run.continuous {
        bail!(
            "--obs: {} observation files: give --out-dir DIR for one output each and a summary, \
             or --continuous when they are consecutive parts of one session",
            inputs.len()
        );
    }
    let mut run = args.run.clone();
    run.obs = inputs;
    let navs = run
        .nav
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    // Every input is known before the output is opened: it may replace none of them.
    crate::run::protect_inputs(&run)?;
    let exports = match &args.out {
        Some(out) => export_paths(&args, out)?,
        None if args.export.is_empty() => Vec::new(),
        None => bail!(
            "--export {}: needs --out FILE or --out-dir DIR (the exports are written beside the \
             output, same stem)",
            args.export.join(",")
        ),
    };
    if let Some(p) = &args.sis_out {
        crate::output::check_writable(p)?;
    }
    // σ_SIS from the residuals: `apply` estimates in a first pass and reweights.
    let mut sis_text = String::new();
    let mut sis_json = serde_json::Map::new();
    if args.estimate_sis.as_deref() == Some("apply") {
        let (text, json, items) = pipeline::solve::sis_first_pass(&run, weighting)?;
        sis_text += &text;
        sis_json.insert("mode".into(), "apply".into());
        sis_json.insert("first_pass".into(), json);
        run.sis_sigma.extend(items);
    }
    let table = crate::run::engine_config(&run, weighting, None)?.sis;
    let mut estimator = pvt::sis_vce::SisEstimator::new(table);
    let estimating = args.estimate_sis.is_some();
    let outputs = open_outputs(&args, &run, args.out.as_deref(), exports)?;
    let mut announce = |meta: &RunMeta| {
        for (sys, label) in &meta.signals {
            eprintln!("pvt-app: {sys}: {} {label}", run.combination);
        }
    };
    let outcome = solve_into(&run, &navs, outputs, &mut announce, &mut |on_row| {
        run_streaming(&run, weighting, true, &mut |meta, row| {
            if estimating {
                estimator.add_epoch(&row.result);
            }
            on_row(meta, row)
        })
    })?;
    if estimating {
        let estimate = estimator.estimate();
        let (title, key) = if args.estimate_sis.as_deref() == Some("apply") {
            (
                "σ_SIS estimate, second pass (applied weights)",
                "second_pass",
            )
        } else {
            sis_json.insert("mode".into(), "report".into());
            (
                "σ_SIS estimate (table weights; the run is unchanged)",
                "estimate",
            )
        };
        sis_text += &crate::sis_report::text(title, &estimate);
        sis_json.insert(key.into(), crate::sis_report::json_value(&estimate, None));
        if let Some(p) = &args.sis_out {
            let text = serde_json::to_string_pretty(&serde_json::Value::Object(sis_json))
                .context("σ_SIS estimate JSON")?;
            crate::output::write_atomically(p, format!("{text}\n").as_bytes())?;
        }
    }
    for note in &outcome.notes {
        eprintln!("pvt-app: {note}");
    }
    let frame = crate::figures::run_frame(&outcome.meta, outcome.t0, system);
    if let Some(dir) = args.pictures.plot_dir(args.plots.as_deref()) {
        solve_plots::plots(
            &dir,
            &outcome.compact,
            outcome.meta.truth_ecef_m.is_some(),
            &frame,
            limits,
        )?;
    }
    let text = RunSummary::of(&outcome.compact, &outcome.meta).text() + &sis_text;
    eprint!("{text}");
    if let Some(dir) = &args.pictures.report {
        let (errors, pls) = errors_and_pls(&outcome.compact);
        let (h, v) = solve_plots::stanford_pair(&errors, &pls, limits.0, limits.1);
        let with_truth = outcome.meta.truth_ecef_m.is_some();
        crate::figures::solve_report(
            dir,
            &frame,
            &outcome.meta,
            &run,
            &text,
            with_truth.then_some((&h, &v)),
            args.pictures.plot_dir(args.plots.as_deref()).as_deref(),
        )?;
    }
    Ok(())
}

/// A map/receiver export (`crate::export`) as an output layout.
struct Export(crate::export::Exporter);

impl Layout for Export {
    fn header(&self, meta: &RunMeta, _first: Option<obs::Epoch>) -> String {
        self.0.header(meta.header.marker_name.trim())
    }
    fn row(&mut self, _meta: &RunMeta, row: &Row) -> anyhow::Result<String> {
        Ok(self.0.row(row))
    }
    fn footer(&self) -> String {
        self.0.footer()
    }
}

/// The `--export` files beside `output` (its stem, the format's extension), each checked
/// like an output (never an input); refused when one would be the main output itself.
fn export_paths(
    args: &Args,
    output: &Path,
) -> anyhow::Result<Vec<(crate::export::Exporter, PathBuf)>> {
    let mut paths = Vec::new();
    for format in &args.export {
        let exporter = crate::export::Exporter::new(format)
            .with_context(|| format!("--export {format}: use kml, geojson, gpx or nmea"))?;
        let path = output.with_extension(exporter.extension());
        if path == output || args.export.iter().filter(|f| *f == format).count() > 1 {
            bail!(
                "--export {format}: {} is already written (the main output or a repeated export)",
                path.display()
            );
        }
        crate::output::check_writable(&path)?;
        paths.push((exporter, path));
    }
    Ok(paths)
}

/// Opens the main output (`out`, stdout if `None`) in `--format` and the export files; on a
/// failure none is left behind.
fn open_outputs(
    args: &Args,
    run: &RunArgs,
    out: Option<&Path>,
    exports: Vec<(crate::export::Exporter, PathBuf)>,
) -> anyhow::Result<Vec<Output>> {
    let sink = Sink::open(out)?;
    let layout: Box<dyn Layout> = match crate::export::Exporter::new(&args.format) {
        Some(e) => Box::new(Export(e)),
        None => Box::new(RowLayout::new(&args.format, run, &sink)),
    };
    let mut outputs: Vec<Output> = vec![(layout, sink)];
    for (exporter, path) in exports {
        match Sink::open(Some(&path)) {
            Ok(s) => outputs.push((Box::new(Export(exporter)), s)),
            Err(e) => {
                outputs.iter().for_each(|(_, s)| s.abandon());
                return Err(e);
            }
        }
    }
    Ok(outputs)
}

/// The file extension of a `--format`.
fn output_extension(format: &str) -> &'static str {
    match crate::export::Exporter::new(format) {
        Some(e) => e.extension(),
        None => pipeline::solve::extension(format),
    }
}

/// `solve` over many files: one job per file on the pool, the navigation, table and SP3 read
/// once and shared, a summary table.
fn run_batch(
    args: &Args,
    weighting: Weighting,
    inputs: &[PathBuf],
    limits: (f64, f64),
    system: TimeSystem,
) -> anyhow::Result<()> {
    let plot_dir = args.pictures.plot_dir(args.plots.as_deref());
    let out_dir = args
        .out_dir
        .as_deref()
        .context("batch mode needs --out-dir")?;
    // Options are checked once, before any job starts.
    crate::run::engine_config(&args.run, weighting, None)?;
    let jobs = batch::jobs(inputs)?;
    batch::prepare_out_dir(out_dir)?;
    let navs = expand_inputs(&args.run.nav, FileKind::Navigation)?;
    // The first jobs start decoding while the navigation files are read.
    let first: Vec<usize> = batch::schedule(&jobs)
        .into_iter()
        .take(batch::thread_count(args.jobs, jobs.len()))
        .collect();
    let prefetched: Vec<std::sync::Mutex<Option<anyhow::Result<EpochStream>>>> = (0..jobs.len())
        .map(|i| {
            std::sync::Mutex::new(
                first
                    .contains(&i)
                    .then(|| EpochStream::open_ahead(&jobs[i].input, PREFETCH_EPOCHS)),
            )
        })
        .collect();
    let shared = Inputs::load(&args.run, &navs)?;
    // With a job per core the jobs are the parallelism and each decodes in its own thread;
    // with fewer (--jobs 1) each job decodes on a thread beside its computation.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let inline = batch::thread_count(args.jobs, jobs.len()) >= cores;
    let nav_label = format!("the {} navigation file(s)", navs.len());
    let reports = batch::run_jobs(
        &jobs,
        args.jobs,
        |i, job, bar| -> anyhow::Result<JobReport> {
            let started = std::time::Instant::now();
            let early = prefetched[i].lock().ok().and_then(|mut s| s.take());
            let stream = match early {
                Some(s) => s?,
                None if inline => EpochStream::open_inline(&job.input)?,
                None => EpochStream::open(&job.input)?,
            };
            let mut run = args.run.clone();
            run.obs = vec![job.input.clone()];
            let mut notes = Vec::new();
            if let Some(rows) = &shared.truth_rows {
                if let Err(why) = crate::truth::row_for(rows, stream.header()) {
                    // No truth for this station-day: solved all the same, accuracy left blank.
                    notes.push(format!("no truth: {why}"));
                    run.truth_csv = None;
                }
            }
            let output = out_dir.join(format!("{}.{}", job.name, output_extension(&args.format)));
            let exports = export_paths(args, &output)?;
            let outputs = open_outputs(args, &run, Some(&output), exports)?;
            let mut stream = Some(stream);
            let job_run = run.clone();
            let mut outcome =
                solve_into(&job_run, &nav_label, outputs, &mut |_| {}, &mut |on_row| {
                    let stream = stream.take().context("the job's stream is used once")?;
                    run_stream(
                        &run,
                        &job.input,
                        stream,
                        &shared,
                        weighting,
                        Progress::Shared(bar),
                        on_row,
                    )
                })?;
            notes.append(&mut outcome.notes);
            outcome.notes = notes;
            if let Some(dir) = &plot_dir {
                let frame = crate::figures::run_frame(&outcome.meta, outcome.t0, system);
                solve_plots::plots(
                    &dir.join(&job.name),
                    &outcome.compact,
                    outcome.meta.truth_ecef_m.is_some(),
                    &frame,
                    limits,
                )?;
            }
            Ok(JobReport {
                outcome,
                output,
                seconds: started.elapsed().as_secs_f64(),
            })
        },
    )?;
    if let Some(dir) = &plot_dir {
        solve_plots::batch_plot(dir, &jobs, &reports, limits, system)?;
    }
    let table = summary_table(&jobs, &reports);
    if let Some(dir) = &args.pictures.report {
        let (h, v) = solve_plots::pooled_stanford(&reports, limits);
        crate::figures::batch_report(
            dir,
            "solve",
            &table,
            Some((&h, &v)),
            plot_dir.as_deref(),
            system,
        )?;
    }
    batch::finish(out_dir, &jobs, &reports, &table, "solved files")
}

/// Epochs the first jobs of a batch may decode ahead while the navigation files are read (a
/// bound on memory: ~5 KB an epoch of 60 satellites; the NIST day decodes ~1 500 epochs in that
/// time). The later jobs decode in their own thread, epoch by epoch.
const PREFETCH_EPOCHS: usize = 2048;
