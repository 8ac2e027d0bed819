//! `pvt-app solve`: position, clocks, DOPs, formal σ and protection levels per epoch.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::{Constellation, TimeSystem};
use pvt::engine::Weighting;

use crate::batch;
use crate::plot::{Axis, Chart, Frame, Series, Stanford};
use crate::run::{
    expand_inputs, run_stream, run_streaming, EpochStream, FileKind, Inputs, Progress, Row,
    RunArgs, RunMeta,
};
use crate::stats::accuracy;

/// Options of `solve`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    run: RunArgs,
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

/// Parses a weighting name.
pub fn parse_weighting(text: &str) -> anyhow::Result<Weighting> {
    Ok(match text {
        "propagated" => Weighting::Propagated,
        "elevation" => Weighting::Elevation,
        "equal" => Weighting::Equal,
        other => bail!("unknown weighting {other:?}: use propagated, elevation or equal"),
    })
}

/// What the summary and the plots keep of an epoch (the rows themselves are written out as
/// they come: memory stays flat in the file's length).
#[derive(Debug, Clone, Copy)]
pub struct Compact {
    /// Seconds since the first epoch.
    pub t_s: f64,
    /// Status word.
    pub status: &'static str,
    /// (HPL, VPL, lines used, excluded) of a solution.
    pub solution: Option<(f64, f64, usize, bool)>,
    /// ENU error against the truth (m).
    pub error_enu_m: Option<[f64; 3]>,
    /// Lines of sight the solution used, per constellation ([`Constellation::index`]; saturates
    /// at 255).
    pub used_by_system: [u8; 7],
}

impl Compact {
    /// The compact record of a row, `t0` the run's first epoch.
    pub fn of(row: &Row, t0: obs::Epoch) -> Compact {
        let mut used_by_system = [0u8; 7];
        if let Some(sol) = &row.result.solution {
            for line in sol.used.iter().filter_map(|&i| row.result.lines.get(i)) {
                let n = &mut used_by_system[line.sat.system.index()];
                *n = n.saturating_add(1);
            }
        }
        Compact {
            t_s: row.result.time.seconds_since(t0),
            status: row.result.status.word(),
            solution: row
                .result
                .solution
                .as_ref()
                .map(|s| (s.hpl_m, s.vpl_m, s.used.len(), s.excluded.is_some())),
            error_enu_m: row.error_enu_m,
            used_by_system,
        }
    }
}

/// Where the rows go: a temporary sibling of the output file (renamed when complete) or stdout.
enum Sink {
    File {
        tmp: PathBuf,
        path: PathBuf,
        w: std::io::BufWriter<std::fs::File>,
    },
    Stdout(std::io::BufWriter<std::io::Stdout>),
}

impl Sink {
    fn open(out: Option<&Path>) -> anyhow::Result<Sink> {
        match out {
            None => Ok(Sink::Stdout(std::io::BufWriter::new(std::io::stdout()))),
            Some(path) => {
                crate::output::check_writable(path)?;
                let tmp = crate::output::temporary(path);
                let f = std::fs::File::create(&tmp)
                    .with_context(|| format!("writing {}", path.display()))?;
                Ok(Sink::File {
                    tmp,
                    path: path.to_path_buf(),
                    w: std::io::BufWriter::new(f),
                })
            }
        }
    }
    fn write(&mut self, text: &str) -> anyhow::Result<()> {
        match self {
            Sink::File { path, w, .. } => w
                .write_all(text.as_bytes())
                .with_context(|| format!("writing {}", path.display())),
            Sink::Stdout(w) => w.write_all(text.as_bytes()).context("writing to stdout"),
        }
    }
    fn finish(self) -> anyhow::Result<()> {
        match self {
            Sink::File { tmp, path, w } => {
                let f = w
                    .into_inner()
                    .map_err(|e| e.into_error())
                    .with_context(|| format!("writing {}", path.display()))?;
                f.sync_all()
                    .with_context(|| format!("writing {}", path.display()))?;
                std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))
            }
            Sink::Stdout(mut w) => w.flush().context("writing to stdout"),
        }
    }
    /// Whether the rows go to a file.
    fn is_file(&self) -> bool {
        matches!(self, Sink::File { .. })
    }

    /// Finishes a file with `prefix` before what was written (copied, never held in memory).
    fn finish_with_prefix(self, prefix: &str) -> anyhow::Result<()> {
        match self {
            Sink::File { tmp, path, w } => {
                let ctx = || format!("writing {}", path.display());
                let f = w
                    .into_inner()
                    .map_err(|e| e.into_error())
                    .with_context(ctx)?;
                drop(f);
                let body = crate::output::temporary(&path.with_extension("body"));
                std::fs::rename(&tmp, &body).with_context(ctx)?;
                let result = (|| -> std::io::Result<()> {
                    let mut out = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
                    out.write_all(prefix.as_bytes())?;
                    std::io::copy(&mut std::fs::File::open(&body)?, &mut out)?;
                    let f = out.into_inner().map_err(|e| e.into_error())?;
                    f.sync_all()?;
                    std::fs::rename(&tmp, &path)
                })();
                let _ = std::fs::remove_file(&body);
                if result.is_err() {
                    let _ = std::fs::remove_file(&tmp);
                }
                result.with_context(ctx)
            }
            Sink::Stdout(mut w) => w.flush().context("writing to stdout"),
        }
    }

    /// Drops a partly written file (the final name is never created).
    fn abandon(&self) {
        if let Sink::File { tmp, .. } = self {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// What a pass over one observation file leaves: the compact records (summary, plots), the
/// run's metadata and the warnings to show.
struct Outcome {
    compact: Vec<Compact>,
    /// The first epoch.
    t0: Option<obs::Epoch>,
    meta: RunMeta,
    notes: Vec<String>,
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
        let table = crate::run::engine_config(&run, weighting, None)?.sis;
        let mut first = pvt::sis_vce::SisEstimator::new(table);
        run_streaming(&run, weighting, true, &mut |_, row| {
            first.add_epoch(&row.result);
            Ok(())
        })?;
        let estimate = first.estimate();
        let applied = estimate.applied(&table);
        sis_text +=
            &crate::sis_report::text("σ_SIS estimate, first pass (table weights)", &estimate);
        sis_json.insert("mode".into(), "apply".into());
        sis_json.insert(
            "first_pass".into(),
            crate::sis_report::json_value(&estimate, Some(&applied)),
        );
        run.sis_sigma
            .extend(crate::sis_report::sis_sigma_items(&estimate, &applied));
    }
    let table = crate::run::engine_config(&run, weighting, None)?.sis;
    let mut estimator = pvt::sis_vce::SisEstimator::new(table);
    let estimating = args.estimate_sis.is_some();
    let sink = Sink::open(args.out.as_deref())?;
    let extras = open_exports(exports, &sink)?;
    let outcome = solve_into(&args, &run, &navs, (sink, extras), true, &mut |on_row| {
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
        plots(
            &dir,
            &outcome.compact,
            outcome.meta.truth_ecef_m.is_some(),
            &frame,
            limits,
        )?;
    }
    let text = summary(&outcome.compact, &outcome.meta) + &sis_text;
    eprint!("{text}");
    if let Some(dir) = &args.pictures.report {
        let (errors, pls) = errors_and_pls(&outcome.compact);
        let (h, v) = stanford_pair(&errors, &pls, limits.0, limits.1);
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

/// One pass: rows written to `sink` as `drive` produces them, the compact records kept.
fn solve_into(
    args: &Args,
    run: &crate::run::RunArgs,
    navs: &str,
    (mut sink, mut extras): (Sink, Vec<(crate::export::Exporter, Sink)>),
    announce: bool,
    drive: &mut dyn FnMut(
        &mut dyn FnMut(&RunMeta, Row) -> anyhow::Result<()>,
    ) -> anyhow::Result<RunMeta>,
) -> anyhow::Result<Outcome> {
    let mut compact: Vec<Compact> = Vec::new();
    let mut t0: Option<obs::Epoch> = None;
    let mut started = false;
    let mut t_first_solved: Option<obs::Epoch> = None;
    let mut missing = crate::run::MissingReport::default();
    let format = args.format.clone();
    let mut exporter = crate::export::Exporter::new(&format);
    // The .pos header names the first and last epoch: written once they are known (a file
    // output gets it prepended when complete; stdout from the observation header).
    let pos_deferred = format == "pos" && sink.is_file();
    let mut last: Option<obs::Epoch> = None;
    let result = drive(&mut |meta, row| {
        let with_truth = meta.truth_ecef_m.is_some();
        if !started {
            started = true;
            for (e, s) in &mut extras {
                s.write(&e.header(meta.header.marker_name.trim()))?;
            }
            if announce {
                for (sys, label) in &meta.signals {
                    eprintln!("pvt-app: {sys}: {} {label}", args.run.combination);
                }
            }
            match &exporter {
                Some(e) => sink.write(&e.header(meta.header.marker_name.trim()))?,
                None if format == "pos" => {
                    if !pos_deferred {
                        let end = meta.header.time_of_last_obs;
                        sink.write(&pos_header(meta, run, Some(row.result.time), end))?;
                    }
                }
                None => sink.write(&file_header(&format, meta))?,
            }
        }
        if row.result.solution.is_some() {
            t_first_solved.get_or_insert(row.result.time);
            last = Some(row.result.time);
        }
        match &mut exporter {
            Some(e) => sink.write(&e.row(&row))?,
            None => sink.write(&format_row(&format, &row, with_truth)?)?,
        }
        for (e, s) in &mut extras {
            s.write(&e.row(&row))?;
        }
        missing.add(&row.result);
        let t0 = *t0.get_or_insert(row.result.time);
        compact.push(Compact::of(&row, t0));
        Ok(())
    });
    let meta = match result {
        Ok(m) => m,
        Err(e) => {
            sink.abandon();
            extras.iter().for_each(|(_, s)| s.abandon());
            return Err(e);
        }
    };
    if !started {
        for (e, s) in &mut extras {
            s.write(&e.header(meta.header.marker_name.trim()))?;
        }
        match &exporter {
            Some(e) => sink.write(&e.header(meta.header.marker_name.trim()))?,
            None if format == "pos" && pos_deferred => {}
            None if format == "pos" => sink.write(&pos_header(&meta, run, None, None))?,
            None => sink.write(&file_header(&format, &meta))?,
        }
    }
    if let Some(e) = &exporter {
        sink.write(&e.footer())?;
    }
    for (e, s) in &mut extras {
        s.write(&e.footer())?;
    }
    if !compact.is_empty() && compact.iter().all(|r| r.status == "no-ephemeris") {
        sink.abandon();
        extras.iter().for_each(|(_, s)| s.abandon());
        bail!(
            "{}: no usable ephemeris for the observations: {}",
            missing.source_name(navs, args.run.sp3.as_deref(), &args.run.clk),
            missing.text()
        );
    }
    if !compact.is_empty()
        && compact.iter().all(|r| r.solution.is_none())
        && missing.all_unhealthy()
    {
        sink.abandon();
        extras.iter().for_each(|(_, s)| s.abandon());
        bail!(
            "{navs}: no epoch solved: the satellites in view are flagged unhealthy by their \
             ephemerides: {}",
            missing.unhealthy_text()
        );
    }
    let mut notes = meta.notes.clone();
    if missing.has_missing() {
        notes.push(format!(
            "{}: no usable ephemeris for {}",
            missing.source_name(navs, args.run.sp3.as_deref(), &args.run.clk),
            missing.text()
        ));
    }
    if missing.has_unhealthy() {
        notes.push(format!(
            "{navs}: unhealthy, not used: {}",
            missing.unhealthy_text()
        ));
    }
    if let Some(served) = missing.served_text() {
        notes.push(served);
    }
    if pos_deferred {
        sink.finish_with_prefix(&pos_header(&meta, run, t_first_solved, last))?;
    } else {
        sink.finish()?;
    }
    for (_, s) in extras {
        s.finish()?;
    }
    Ok(Outcome {
        compact,
        t0,
        meta,
        notes,
    })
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

/// Opens the export files; on a failure none is left behind, nor `main`'s temporary file.
fn open_exports(
    paths: Vec<(crate::export::Exporter, PathBuf)>,
    main: &Sink,
) -> anyhow::Result<Vec<(crate::export::Exporter, Sink)>> {
    let mut sinks: Vec<(crate::export::Exporter, Sink)> = Vec::new();
    for (exporter, path) in paths {
        match Sink::open(Some(&path)) {
            Ok(s) => sinks.push((exporter, s)),
            Err(e) => {
                main.abandon();
                sinks.iter().for_each(|(_, s)| s.abandon());
                return Err(e);
            }
        }
    }
    Ok(sinks)
}

/// The file extension of a `--format`.
fn extension(format: &str) -> &'static str {
    if let Some(e) = crate::export::Exporter::new(format) {
        return e.extension();
    }
    match format {
        "pos" => "pos",
        "json" => "jsonl",
        _ => "csv",
    }
}

/// What one job of a batch reports.
struct JobReport {
    outcome: Outcome,
    output: PathBuf,
    seconds: f64,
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
            let output = out_dir.join(format!("{}.{}", job.name, extension(&args.format)));
            let exports = export_paths(args, &output)?;
            let sink = Sink::open(Some(&output))?;
            let extras = open_exports(exports, &sink)?;
            let mut stream = Some(stream);
            let job_run = run.clone();
            let sinks = (sink, extras);
            let mut outcome =
                solve_into(args, &job_run, &nav_label, sinks, false, &mut |on_row| {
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
                plots(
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
        batch_plot(dir, &jobs, &reports, limits, system)?;
    }
    let table = summary_table(&jobs, &reports);
    if let Some(dir) = &args.pictures.report {
        let (h, v) = pooled_stanford(&reports, limits);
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

const SUMMARY_COLUMNS: [&str; 25] = [
    "input",
    "station",
    "day",
    "epochs",
    "solved",
    "solved_pct",
    "sats_mean",
    "sats_by_system",
    "h_rms_m",
    "v_rms_m",
    "h95_m",
    "v95_m",
    "misleading_h",
    "misleading_v",
    "hpl_mean_m",
    "hpl_max_m",
    "vpl_mean_m",
    "vpl_max_m",
    "exclusions",
    "skipped_records",
    "output",
    "seconds",
    "result",
    "error",
    "notes",
];

/// The columns of the batch summary that are statistics over the epochs: "n/a" when they have
/// nothing to be computed from.
const STATISTICS: [&str; 13] = [
    "sats_mean",
    "sats_by_system",
    "h_rms_m",
    "v_rms_m",
    "h95_m",
    "v95_m",
    "misleading_h",
    "misleading_v",
    "hpl_mean_m",
    "hpl_max_m",
    "vpl_mean_m",
    "vpl_max_m",
    "exclusions",
];

/// The batch summary: one row a job, failed ones with their error.
fn summary_table(jobs: &[batch::Job], reports: &[anyhow::Result<JobReport>]) -> batch::Table {
    let mut rows = Vec::with_capacity(jobs.len());
    for (job, report) in jobs.iter().zip(reports) {
        let mut row = vec![String::new(); SUMMARY_COLUMNS.len()];
        let mut set = |col: &str, v: String| {
            if let Some(i) = SUMMARY_COLUMNS.iter().position(|c| *c == col) {
                row[i] = v;
            }
        };
        set("input", job.name.clone());
        match report {
            Err(e) => {
                set("result", "failed".into());
                set("error", format!("{e:#}"));
                // The station from the file name (RINEX 3 long names and RINEX 2 both start
                // with the 4-character marker).
                set(
                    "station",
                    job.name.chars().take(4).collect::<String>().to_uppercase(),
                );
            }
            Ok(r) => {
                let o = &r.outcome;
                let h = &o.meta.header;
                let marker = h.marker_name.trim();
                set(
                    "station",
                    if marker.is_empty() {
                        job.name.chars().take(4).collect::<String>().to_uppercase()
                    } else {
                        marker.to_uppercase()
                    },
                );
                if let Some(t) = h.time_of_first_obs {
                    set("day", batch::day_of_year(t));
                }
                let n = o.compact.len();
                let solved: Vec<(f64, f64, usize, bool)> =
                    o.compact.iter().filter_map(|c| c.solution).collect();
                set("epochs", n.to_string());
                set("solved", solved.len().to_string());
                set(
                    "solved_pct",
                    batch::cell(Some(100.0 * solved.len() as f64 / n.max(1) as f64), 1),
                );
                if !solved.is_empty() {
                    let k = solved.len() as f64;
                    let mean = |f: fn(&(f64, f64, usize, bool)) -> f64| {
                        Some(solved.iter().map(f).sum::<f64>() / k)
                    };
                    let max = |f: fn(&(f64, f64, usize, bool)) -> f64| {
                        Some(solved.iter().map(f).fold(0.0, f64::max))
                    };
                    set("sats_mean", batch::cell(mean(|x| x.2 as f64), 1));
                    set(
                        "sats_by_system",
                        used_by_system_text(&used_by_system_means(&o.compact), "; "),
                    );
                    set("hpl_mean_m", batch::cell(mean(|x| x.0), 2));
                    set("hpl_max_m", batch::cell(max(|x| x.0), 2));
                    set("vpl_mean_m", batch::cell(mean(|x| x.1), 2));
                    set("vpl_max_m", batch::cell(max(|x| x.1), 2));
                    set(
                        "exclusions",
                        solved.iter().filter(|x| x.3).count().to_string(),
                    );
                }
                if o.meta.truth_ecef_m.is_some() {
                    let (errors, pls) = errors_and_pls(&o.compact);
                    if let Some(a) = accuracy(&errors, &pls) {
                        set("h_rms_m", batch::cell(Some(a.h_rms_m), 3));
                        set("v_rms_m", batch::cell(Some(a.v_rms_m), 3));
                        set("h95_m", batch::cell(Some(a.h95_m), 3));
                        set("v95_m", batch::cell(Some(a.v95_m), 3));
                        set("misleading_h", a.misleading_h.to_string());
                        set("misleading_v", a.misleading_v.to_string());
                    }
                }
                set("skipped_records", o.meta.skipped.to_string());
                set(
                    "output",
                    r.output
                        .file_name()
                        .map(|f| f.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                );
                set("seconds", batch::cell(Some(r.seconds), 2));
                set("result", "ok".into());
                set("notes", o.notes.join("; "));
                // A statistic with nothing to be computed from (no solved epoch, no truth).
                for col in STATISTICS {
                    if let Some(i) = SUMMARY_COLUMNS.iter().position(|c| *c == col) {
                        if row[i].is_empty() {
                            row[i] = batch::NOT_AVAILABLE.into();
                        }
                    }
                }
            }
        }
        rows.push(row);
    }
    batch::Table {
        columns: SUMMARY_COLUMNS.to_vec(),
        screen: vec![
            "input",
            "station",
            "day",
            "epochs",
            "solved_pct",
            "h95_m",
            "v95_m",
            "hpl_mean_m",
            "vpl_mean_m",
            "misleading_h",
            "misleading_v",
            "result",
        ],
        rows,
    }
}

/// Per job: 95 % errors (where a truth exists) and mean protection levels, one category a
/// station-day; and the Stanford-ESA diagrams of every job pooled.
fn batch_plot(
    dir: &Path,
    jobs: &[batch::Job],
    reports: &[anyhow::Result<JobReport>],
    (hal_m, val_m): (f64, f64),
    system: TimeSystem,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut series: Vec<Series> = ["H95", "V95", "HPL mean", "VPL mean"]
        .iter()
        .map(|n| Series::points(*n, Vec::new()))
        .collect();
    let mut names = Vec::new();
    let (pooled_h, pooled_v) = pooled_stanford(reports, (hal_m, val_m));
    for (i, (job, r)) in jobs.iter().zip(reports).enumerate() {
        let x = i as f64;
        let Ok(r) = r else {
            names.push(format!(
                "{} (failed)",
                job.name.chars().take(4).collect::<String>()
            ));
            continue;
        };
        let h = &r.outcome.meta.header;
        let marker = h.marker_name.trim();
        let station = if marker.is_empty() {
            job.name.chars().take(4).collect::<String>()
        } else {
            marker.chars().take(9).collect()
        }
        .to_uppercase();
        names.push(match h.time_of_first_obs {
            Some(t) => format!("{station} {}", batch::day_of_year(t)),
            None => station,
        });
        let c = &r.outcome.compact;
        let solved: Vec<(f64, f64)> = c
            .iter()
            .filter_map(|c| c.solution.map(|s| (s.0, s.1)))
            .collect();
        if !solved.is_empty() {
            let k = solved.len() as f64;
            series[2]
                .points
                .push((x, solved.iter().map(|s| s.0).sum::<f64>() / k));
            series[3]
                .points
                .push((x, solved.iter().map(|s| s.1).sum::<f64>() / k));
        }
        let (errors, pls) = errors_and_pls(c);
        if let (true, Some(a)) = (
            r.outcome.meta.truth_ecef_m.is_some(),
            accuracy(&errors, &pls),
        ) {
            series[0].points.push((x, a.h95_m));
            series[1].points.push((x, a.v95_m));
        }
    }
    let frame = Frame {
        subtitle: format!(
            "batch of {} files · {}",
            jobs.len(),
            crate::plot::axis::system_name(system)
        ),
        t0: None,
        system,
    };
    write_stanford_pair(dir, "_pooled", &pooled_h, &pooled_v, &frame)?;
    if series.iter().all(|s| s.points.is_empty()) {
        return Ok(());
    }
    Chart::new(
        "Batch: 95 % errors and mean protection levels per station-day (summary.csv order)",
        &frame,
        Axis::categories("station, day (year-day of year)", names),
        Axis::log("95 % error, mean protection level (m)"),
    )
    .series(series)
    .write(&dir.join("batch_summary.svg"))
}

/// The Stanford-ESA diagrams of every job with a truth, pooled.
fn pooled_stanford(
    reports: &[anyhow::Result<JobReport>],
    (hal_m, val_m): (f64, f64),
) -> (Stanford, Stanford) {
    let mut pooled_h = Stanford::new(hal_m);
    let mut pooled_v = Stanford::new(val_m);
    for r in reports.iter().flatten() {
        if r.outcome.meta.truth_ecef_m.is_some() {
            let (errors, pls) = errors_and_pls(&r.outcome.compact);
            let (h, v) = stanford_pair(&errors, &pls, hal_m, val_m);
            pooled_h.merge(&h);
            pooled_v.merge(&v);
        }
    }
    (pooled_h, pooled_v)
}

/// The lines a file of `format` starts with.
fn file_header(format: &str, meta: &RunMeta) -> String {
    match format {
        "json" => String::new(),
        _ => csv_header(meta.truth_ecef_m.is_some()),
    }
}

/// One row in `format`.
fn format_row(format: &str, row: &Row, with_truth: bool) -> anyhow::Result<String> {
    match format {
        "pos" => Ok(pos_line(row)),
        "json" => json_line(row, with_truth),
        _ => Ok(csv_line(row, with_truth)),
    }
}

/// The CSV header of `solve` (with the truth columns when a truth is given).
pub fn csv_header(with_truth: bool) -> String {
    let mut h = String::from(
        "time_gpst,week,tow_s,status,x_m,y_m,z_m,lat_deg,lon_deg,height_m,n_sats,gdop,hdop,vdop,\
         sigma_e_m,sigma_n_m,sigma_u_m,hpl_m,vpl_m",
    );
    if with_truth {
        h.push_str(",err_e_m,err_n_m,err_u_m");
    }
    h.push_str(",excluded,n_seen\n");
    h
}

/// One CSV line (with newline) for a row.
pub fn csv_line(row: &Row, with_truth: bool) -> String {
    let r = &row.result;
    let t = r.time.to_system(TimeSystem::Gpst);
    let (week, tow) = t.gps_week_tow_s();
    let mut s = String::new();
    let _ = write!(s, "{},{},{:.3},{}", t.iso8601(), week, tow, r.status.word());
    match &r.solution {
        Some(sol) => {
            let g = sol.geodetic;
            let [se, sn, su] = sol.sigma_enu_m();
            let _ = write!(
                s,
                ",{:.4},{:.4},{:.4},{:.9},{:.9},{:.4},{},{:.3},{:.3},{:.3},{:.4},{:.4},{:.4},{:.3},{:.3}",
                sol.pos_ecef_m[0],
                sol.pos_ecef_m[1],
                sol.pos_ecef_m[2],
                g.lat_rad.to_degrees(),
                g.lon_rad.to_degrees(),
                g.height_m,
                sol.used.len(),
                sol.gdop,
                sol.hdop,
                sol.vdop,
                se,
                sn,
                su,
                sol.hpl_m,
                sol.vpl_m
            );
        }
        None => s.push_str(",,,,,,,,,,,,,,,"),
    }
    if with_truth {
        match row.error_enu_m {
            Some(e) => {
                let _ = write!(s, ",{:.4},{:.4},{:.4}", e[0], e[1], e[2]);
            }
            None => s.push_str(",,,"),
        }
    }
    let excluded = r
        .solution
        .as_ref()
        .and_then(|sol| sol.excluded)
        .and_then(|i| r.lines.get(i))
        .map(|l| l.sat.to_string())
        .unwrap_or_default();
    let _ = writeln!(s, ",{},{}", excluded, r.lines.len());
    s
}

/// RTKLIB .pos header as rnx2rtkp writes it (program, input files, first and last solved
/// epoch, options, the column header; ECEF, Q = 5 single), so RTKPLOT and pos2kml read the file.
fn pos_header(
    meta: &RunMeta,
    run: &crate::run::RunArgs,
    start: Option<obs::Epoch>,
    end: Option<obs::Epoch>,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "% program   : pvt-app {}", env!("CARGO_PKG_VERSION"));
    for p in run
        .obs
        .iter()
        .chain(&run.nav)
        .chain(&run.sp3)
        .chain(&run.clk)
    {
        let _ = writeln!(s, "% inp file  : {}", p.display());
    }
    let marker = meta.header.marker_name.trim();
    if !marker.is_empty() {
        let _ = writeln!(s, "% marker    : {marker}");
    }
    for (label, t) in [("obs start", start), ("obs end  ", end)] {
        if let Some(t) = t {
            let t = t.to_system(TimeSystem::Gpst);
            let c = t.calendar();
            let (week, tow) = t.gps_week_tow_s();
            let _ = writeln!(
                s,
                "% {label} : {:04}/{:02}/{:02} {:02}:{:02}:{:04.1} GPST (week{week:04} {tow:8.1}s)",
                c.year,
                c.month,
                c.day,
                c.hour,
                c.minute,
                c.nanos_of_minute as f64 / 1e9
            );
        }
    }
    let _ = writeln!(
        s,
        "% pos mode  : single (carrier-smoothed, {})",
        run.combination
    );
    let _ = writeln!(s, "% elev mask : {:.1} deg", run.elevation_mask_deg);
    let iono = match run.combination.as_str() {
        "iono-free" => "iono-free LC",
        _ => "broadcast",
    };
    let _ = writeln!(s, "% ionos opt : {iono}");
    let _ = writeln!(s, "% tropo opt : saastamoinen");
    let eph = if run.sp3.is_some() {
        "precise"
    } else {
        "broadcast"
    };
    let _ = writeln!(s, "% ephemeris : {eph}");
    let systems: Vec<&str> = meta
        .signals
        .iter()
        .map(|(sys, _)| match sys.letter() {
            'G' => "gps",
            'R' => "glonass",
            'E' => "galileo",
            'C' => "beidou",
            'J' => "qzss",
            _ => "other",
        })
        .collect();
    let _ = writeln!(s, "% navi sys  : {}", systems.join(" "));
    let _ = writeln!(s, "%");
    let _ = writeln!(
        s,
        "% (x/y/z-ecef=WGS84,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp,ns=# of satellites)"
    );
    let _ = writeln!(
        s,
        "%  GPST                      x-ecef(m)      y-ecef(m)      z-ecef(m)   Q  ns   sdx(m)   sdy(m)   sdz(m)  sdxy(m)  sdyz(m)  sdzx(m) age(s)  ratio"
    );
    s
}

/// One RTKLIB .pos line; epochs without a solution are left out, as RTKLIB does.
fn pos_line(row: &Row) -> String {
    let mut s = String::new();
    let Some(sol) = &row.result.solution else {
        return s;
    };
    let t = row.result.time.to_system(TimeSystem::Gpst);
    let c = t.calendar();
    let sec = c.nanos_of_minute as f64 / 1e9;
    let cov = enu_to_ecef_cov(sol);
    let sd = |v: f64| v.signum() * v.abs().sqrt();
    let _ = writeln!(
        s,
        "{:04}/{:02}/{:02} {:02}:{:02}:{:06.3} {:14.4} {:14.4} {:14.4} {:3} {:3} {:8.4} {:8.4} {:8.4} {:8.4} {:8.4} {:8.4} {:6.2} {:6.1}",
        c.year,
        c.month,
        c.day,
        c.hour,
        c.minute,
        sec,
        sol.pos_ecef_m[0],
        sol.pos_ecef_m[1],
        sol.pos_ecef_m[2],
        5,
        sol.used.len(),
        cov[0][0].max(0.0).sqrt(),
        cov[1][1].max(0.0).sqrt(),
        cov[2][2].max(0.0).sqrt(),
        sd(cov[0][1]),
        sd(cov[1][2]),
        sd(cov[2][0]),
        0.0,
        0.0
    );
    s
}

/// One JSON object (a line) with the CSV's keys.
pub fn json_line(row: &Row, with_truth: bool) -> anyhow::Result<String> {
    let header = csv_header(with_truth);
    let line = csv_line(row, with_truth);
    let mut obj = serde_json::Map::new();
    for (k, v) in header.trim_end().split(',').zip(line.trim_end().split(',')) {
        let value = if v.is_empty() {
            serde_json::Value::Null
        } else if matches!(k, "time_gpst" | "status" | "excluded") {
            serde_json::Value::String(v.to_string())
        } else {
            v.parse::<f64>()
                .ok()
                .and_then(serde_json::Number::from_f64)
                .map_or(serde_json::Value::Null, serde_json::Value::Number)
        };
        obj.insert(k.to_string(), value);
    }
    let mut s = serde_json::to_string(&obj).context("serialising a row")?;
    s.push('\n');
    Ok(s)
}

/// The ECEF position covariance from the ENU one: Rᵀ C R.
fn enu_to_ecef_cov(sol: &pvt::Solution) -> [[f64; 3]; 3] {
    let r = pvt::geodesy::enu_rotation(sol.geodetic.lat_rad, sol.geodetic.lon_rad);
    let c = &sol.cov_enu_m2;
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let mut acc = 0.0;
            for a in 0..3 {
                for b in 0..3 {
                    acc += r[a][i] * c[a][b] * r[b][j];
                }
            }
            *v = acc;
        }
    }
    out
}

/// Mean lines of sight used per solved epoch, per constellation that has any.
fn used_by_system_means(rows: &[Compact]) -> Vec<(Constellation, f64)> {
    let solved: Vec<&Compact> = rows.iter().filter(|r| r.solution.is_some()).collect();
    if solved.is_empty() {
        return Vec::new();
    }
    Constellation::ALL
        .into_iter()
        .filter_map(|sys| {
            let total: u64 = solved
                .iter()
                .map(|r| u64::from(r.used_by_system[sys.index()]))
                .sum();
            (total > 0).then(|| (sys, total as f64 / solved.len() as f64))
        })
        .collect()
}

/// [`used_by_system_means`] as text: `G 8.7, R 6.0` (`sep` between constellations).
fn used_by_system_text(means: &[(Constellation, f64)], sep: &str) -> String {
    means
        .iter()
        .map(|(sys, n)| format!("{} {n:.1}", sys.letter()))
        .collect::<Vec<_>>()
        .join(sep)
}

/// The one-screen summary printed at the end of a run.
pub fn summary(rows: &[Compact], meta: &RunMeta) -> String {
    let n = rows.len();
    let solved: Vec<(f64, f64, usize, bool)> = rows.iter().filter_map(|r| r.solution).collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "epochs {n}, solved {} ({:.1} %)",
        solved.len(),
        100.0 * solved.len() as f64 / n.max(1) as f64
    );
    let mut by_status: std::collections::BTreeMap<&str, usize> = Default::default();
    for r in rows {
        *by_status.entry(r.status).or_default() += 1;
    }
    let statuses: Vec<String> = by_status.iter().map(|(k, v)| format!("{k} {v}")).collect();
    let _ = writeln!(s, "status: {}", statuses.join(", "));
    if !solved.is_empty() {
        let k = solved.len() as f64;
        let excluded = solved.iter().filter(|x| x.3).count();
        let sats = solved.iter().map(|x| x.2 as f64).sum::<f64>() / k;
        let hpl_mean = solved.iter().map(|x| x.0).sum::<f64>() / k;
        let vpl_mean = solved.iter().map(|x| x.1).sum::<f64>() / k;
        let _ = writeln!(
            s,
            "lines of sight used {sats:.1} per epoch; HPL mean {hpl_mean:.2} m (max {:.2}); VPL mean {vpl_mean:.2} m (max {:.2}); exclusions {excluded}",
            solved.iter().map(|x| x.0).fold(0.0, f64::max),
            solved.iter().map(|x| x.1).fold(0.0, f64::max),
        );
        let per_system = used_by_system_means(rows);
        if per_system.len() > 1 {
            let _ = writeln!(
                s,
                "lines of sight used per epoch by constellation: {}",
                used_by_system_text(&per_system, ", ")
            );
        }
    }
    if solved.is_empty() {
        let _ = writeln!(s, "no solved epoch: lines of sight used, HPL, VPL n/a");
    }
    if meta.truth_ecef_m.is_some() {
        let (errors, pls) = errors_and_pls(rows);
        match accuracy(&errors, &pls) {
            Some(a) => {
                let _ = writeln!(
                    s,
                    "against truth: H rms {:.3} m, V rms {:.3} m, H95 {:.3} m, V95 {:.3} m; misleading H {}, V {}",
                    a.h_rms_m, a.v_rms_m, a.h95_m, a.v95_m, a.misleading_h, a.misleading_v
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "against truth: H rms n/a, V rms n/a, H95 n/a, V95 n/a (no solved epoch)"
                );
            }
        }
    }
    if meta.skipped > 0 {
        let _ = writeln!(s, "records skipped by the reader: {}", meta.skipped);
    }
    s
}

/// ENU errors and (HPL, VPL) of the solved epochs that have a truth.
pub fn errors_and_pls(rows: &[Compact]) -> (Vec<[f64; 3]>, Vec<(f64, f64)>) {
    rows.iter()
        .filter_map(|r| Some((r.error_enu_m?, r.solution.map(|s| (s.0, s.1))?)))
        .unzip()
}

/// The plots of one run: errors and protection levels against clock time, the Stanford-ESA
/// diagrams (H and V), the horizontal scatter with its 95 % circle.
fn plots(
    dir: &Path,
    rows: &[Compact],
    with_truth: bool,
    frame: &Frame,
    (hal_m, val_m): (f64, f64),
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let pl = |k: usize| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| r.solution.map(|s| (r.t_s, if k == 0 { s.0 } else { s.1 })))
            .collect()
    };
    let mut series = vec![Series::line("HPL", pl(0)), Series::dashed("VPL", pl(1))];
    if with_truth {
        let err = |k: usize| -> Vec<(f64, f64)> {
            rows.iter()
                .filter_map(|r| {
                    r.error_enu_m
                        .map(|e| (r.t_s, if k == 0 { e[0].hypot(e[1]) } else { e[2].abs() }))
                })
                .collect()
        };
        series.push(Series::points("horizontal error", err(0)));
        series.push(Series::points("|vertical error|", err(1)));
        let (errors, pls) = errors_and_pls(rows);
        let (h, v) = stanford_pair(&errors, &pls, hal_m, val_m);
        write_stanford_pair(dir, "", &h, &v, frame)?;
        let r95 = accuracy(&errors, &pls).map_or(0.0, |a| a.h95_m);
        if !errors.is_empty() {
            Chart::new(
                "Horizontal error against the truth",
                frame,
                Axis::linear("east error (m)"),
                Axis::linear("north error (m)"),
            )
            .equal_aspect()
            .series(vec![Series::points(
                format!("epochs (n = {})", errors.len()),
                errors.iter().map(|e| (e[0], e[1])).collect(),
            )
            .index(2)])
            .circle(r95, &format!("95 % of the epochs: radius {r95:.2} m"))
            .write(&dir.join("horizontal_scatter.svg"))?;
        }
    }
    Chart::new(
        "Position errors and protection levels",
        frame,
        frame.clock_axis(),
        Axis::linear("error, protection level (m)").from_zero(),
    )
    .series(series)
    .write(&dir.join("errors_and_pl.svg"))
}

/// The horizontal and vertical Stanford-ESA diagrams of epochs with a truth.
pub fn stanford_pair(
    errors: &[[f64; 3]],
    pls: &[(f64, f64)],
    hal_m: f64,
    val_m: f64,
) -> (Stanford, Stanford) {
    let mut h = Stanford::new(hal_m);
    let mut v = Stanford::new(val_m);
    for (e, p) in errors.iter().zip(pls) {
        h.add(p.0, e[0].hypot(e[1]));
        v.add(p.1, e[2].abs());
    }
    (h, v)
}

/// Writes `stanford_horizontal{suffix}.svg` and `stanford_vertical{suffix}.svg` (nothing when
/// no epoch has a truth).
pub fn write_stanford_pair(
    dir: &Path,
    suffix: &str,
    h: &Stanford,
    v: &Stanford,
    frame: &Frame,
) -> anyhow::Result<()> {
    if h.regions().total() == 0 {
        return Ok(());
    }
    let what = if suffix.is_empty() {
        String::new()
    } else {
        format!(", {}", suffix.trim_start_matches('_'))
    };
    h.write(
        &dir.join(format!("stanford_horizontal{suffix}.svg")),
        &format!("Stanford-ESA diagram, horizontal{what}"),
        frame,
        "HPL (m)",
        "horizontal position error (m)",
        "HAL",
    )?;
    v.write(
        &dir.join(format!("stanford_vertical{suffix}.svg")),
        &format!("Stanford-ESA diagram, vertical{what}"),
        frame,
        "VPL (m)",
        "|vertical position error| (m)",
        "VAL",
    )
}
