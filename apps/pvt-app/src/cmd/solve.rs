//! `pvt-app solve`: position, clocks, DOPs, formal σ and protection levels per epoch. The pass,
//! its layouts and summaries are `pipeline`'s ([`pipeline::solve`], [`pipeline::rows`],
//! [`pipeline::summary`]); here: the options, the files, the exports, the plots and the report.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::TimeSystem;
use pipeline::output::Sink;
use pipeline::solve::{
    solve_file, solve_into, summary_table, JobReport, Layout, Output, RowLayout,
};
use pipeline::summary::errors_and_pls;
use pvt::engine::Weighting;

pub use pipeline::solve::parse_weighting;

use crate::batch;
use crate::cmd::solve_plots;
use crate::run::{
    expand_inputs, run_stream, EpochStream, FileKind, Inputs, Progress, Row, RunArgs, RunMeta,
};

/// Options of `solve`: the solution's ([`pipeline::solve::SolveArgs`]) with the output,
/// batch, plot and report ones of the CLI in its presentation slot.
pub type Args = pipeline::solve::SolveArgs<Shown>;

/// The presentation options of `solve` (files, exports, batch jobs, plots, report).
#[derive(clap::Args, Debug)]
pub struct Shown {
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
}

/// Runs `solve`: one file (rows to `--out` or stdout), or a batch with `--out-dir`.
pub fn run_cmd(args: Args) -> anyhow::Result<()> {
    let shown = &args.shown;
    let limits = crate::cmd::compare::parse_alert_limits(&shown.alert_limits)?;
    let system = shown.pictures.time_system()?;
    let inputs = expand_inputs(&args.run.obs, FileKind::Observation)?;
    let weighting = args.checked_weighting(shown.out_dir.is_some())?;
    if shown.out_dir.is_some() {
        if args.run.continuous {
            bail!(
                "--continuous: the --obs files are one session with one output; --out-dir is \
                 for independent files"
            );
        }
        return run_batch(&args, weighting, &inputs, limits, system);
    }
    let run = args.single_run(inputs)?;
    let exports = match &shown.out {
        Some(out) => export_paths(shown, out)?,
        None if shown.export.is_empty() => Vec::new(),
        None => bail!(
            "--export {}: needs --out FILE or --out-dir DIR (the exports are written beside the \
             output, same stem)",
            shown.export.join(",")
        ),
    };
    if let Some(p) = &args.sis_out {
        crate::output::check_writable(p)?;
    }
    let mut exports = Some(exports);
    let mut open = |run: &RunArgs| {
        open_outputs(
            shown,
            run,
            shown.out.as_deref(),
            exports.take().unwrap_or_default(),
        )
    };
    let combination = run.combination.clone();
    let mut announce = |meta: &RunMeta| {
        for (sys, label) in &meta.signals {
            eprintln!("pvt-app: {sys}: {combination} {label}");
        }
    };
    let solution = solve_file(
        &args,
        run,
        &mut open,
        &mut announce,
        &mut |_, _| Ok(()),
        true,
    )?;
    let sis_text = match &solution.sis {
        Some(sis) => {
            if let Some(p) = &args.sis_out {
                let text =
                    serde_json::to_string_pretty(&sis.json).context("σ_SIS estimate JSON")?;
                crate::output::write_atomically(p, format!("{text}\n").as_bytes())?;
            }
            sis.text.as_str()
        }
        None => "",
    };
    let outcome = &solution.outcome;
    for note in &outcome.notes {
        eprintln!("pvt-app: {note}");
    }
    let frame = crate::figures::run_frame(&outcome.meta, outcome.t0, system);
    let plot_dir = shown.pictures.plot_dir(shown.plots.as_deref());
    if let Some(dir) = &plot_dir {
        solve_plots::plots(
            dir,
            &outcome.compact,
            outcome.meta.truth_ecef_m.is_some(),
            &frame,
            limits,
        )?;
    }
    let text = solution.summary.text() + sis_text;
    eprint!("{text}");
    if let Some(dir) = &shown.pictures.report {
        let (errors, pls) = errors_and_pls(&outcome.compact);
        let (h, v) = solve_plots::stanford_pair(&errors, &pls, limits.0, limits.1);
        let with_truth = outcome.meta.truth_ecef_m.is_some();
        crate::figures::solve_report(
            dir,
            &frame,
            &outcome.meta,
            &solution.run,
            &text,
            with_truth.then_some((&h, &v)),
            plot_dir.as_deref(),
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
    args: &Shown,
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
    args: &Shown,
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
    let plot_dir = args.shown.pictures.plot_dir(args.shown.plots.as_deref());
    let out_dir = args
        .shown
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
        .take(batch::thread_count(args.shown.jobs, jobs.len()))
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
    let inline = batch::thread_count(args.shown.jobs, jobs.len()) >= cores;
    let nav_label = format!("the {} navigation file(s)", navs.len());
    let reports = batch::run_jobs(
        &jobs,
        args.shown.jobs,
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
            let output = out_dir.join(format!(
                "{}.{}",
                job.name,
                output_extension(&args.shown.format)
            ));
            let exports = export_paths(&args.shown, &output)?;
            let outputs = open_outputs(&args.shown, &run, Some(&output), exports)?;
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
    if let Some(dir) = &args.shown.pictures.report {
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
