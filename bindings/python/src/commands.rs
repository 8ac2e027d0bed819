//! The engine's commands over an argument list parsed by the CLI's own option declarations
//! ([`pipeline::argv::parse`] of `pipeline`'s `SolveArgs`, `CalibrateArgs`, `ValidateArgs`,
//! `MonitorArgs`), their rows gathered as columns ([`Table`]) and their summaries as JSON text
//! (the Python half makes dicts of it). Nothing is written but what the caller asks for.

use anyhow::Context;
use pipeline::calibrate::CalibrateArgs;
use pipeline::monitor::MonitorArgs;
use pipeline::residual_rows::ResidualRow;
use pipeline::rows::OutputRow;
use pipeline::solve::{solve_rows, SolveArgs};
use pipeline::validate::ValidateArgs;
use pyo3::prelude::*;
use pyo3::types::PyList;
use serde_json::{json, Value};

use crate::columns::Table;
use crate::py_error;

/// Runs `work` without the GIL and turns its error into `PvtError`.
fn detached<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> anyhow::Result<T> + Send,
) -> PyResult<T> {
    py.detach(work).map_err(py_error)
}

/// JSON text of a value.
fn text(value: &Value) -> anyhow::Result<String> {
    serde_json::to_string(value).context("encoding the summary")
}

/// `solve` over `argv` (the CLI's options after `solve` that change the solution): the rows
/// of its CSV as columns and the run's summary as JSON. `truth_optional`: a `--truth-csv`
/// without a row for the file's station-day solves without the truth and says so in the notes,
/// as a job of `solve --out-dir` does (else it is refused, as `solve` refuses it).
#[pyfunction]
#[pyo3(signature = (argv, truth_optional=false))]
pub fn solve<'py>(
    py: Python<'py>,
    argv: Vec<String>,
    truth_optional: bool,
) -> PyResult<(Bound<'py, PyList>, String)> {
    let (table, summary) = detached(py, || solve_table(&argv, truth_optional))?;
    Ok((table.into_py(py)?, summary))
}

/// Drops `--truth-csv` when it has no row for the station-day of the (first) observation file,
/// with the batch's note.
fn truth_of_job(args: &mut SolveArgs) -> anyhow::Result<Option<String>> {
    let Some(csv) = &args.run.truth_csv else {
        return Ok(None);
    };
    let rows = pipeline::truth::read_station_csv(csv)?;
    let inputs = pipeline::run::expand_inputs(&args.run.obs, pipeline::run::FileKind::Observation)?;
    let Some(first) = inputs.first() else {
        return Ok(None);
    };
    let stream = pipeline::run::EpochStream::open_inline(first)?;
    match pipeline::truth::row_for(&rows, stream.header()) {
        Ok(_) => Ok(None),
        Err(why) => {
            args.run.truth_csv = None;
            Ok(Some(format!("no truth: {why}")))
        }
    }
}

fn solve_table(argv: &[String], truth_optional: bool) -> anyhow::Result<(Table, String)> {
    let mut args: SolveArgs = pipeline::argv::parse("solve", argv)?;
    let started = std::time::Instant::now();
    let no_truth = if truth_optional {
        truth_of_job(&mut args)?
    } else {
        None
    };
    let mut table = Table::default();
    let mut solution = solve_rows(&args, &mut |row| table.push(&row))?;
    if let Some(note) = no_truth {
        solution.outcome.notes.insert(0, note);
    }
    if solution.outcome.compact.is_empty() {
        let with_truth = solution.outcome.meta.truth_ecef_m.is_some();
        table = Table::with_names(OutputRow::columns(with_truth));
    }
    if let Some(path) = &args.sis_out {
        let sis = solution
            .sis
            .as_ref()
            .context("--sis-out: no σ_SIS estimate")?;
        let json = serde_json::to_string_pretty(&sis.json).context("σ_SIS estimate JSON")?;
        pipeline::output::write_atomically(path, format!("{json}\n").as_bytes())?;
    }
    let mut summary = serde_json::to_value(&solution.summary).context("the run's summary")?;
    let signals: serde_json::Map<String, Value> = (solution.outcome.meta.signals.iter())
        .map(|(sys, label)| (sys.to_string(), label.clone().into()))
        .collect();
    let mut shown = solution.summary.text();
    if let Some(sis) = &solution.sis {
        shown += &sis.text;
    }
    if let Some(map) = summary.as_object_mut() {
        map.insert("notes".into(), solution.outcome.notes.clone().into());
        map.insert("signals".into(), signals.into());
        map.insert(
            "sis".into(),
            solution.sis.as_ref().map(|s| s.json.clone()).into(),
        );
        map.insert("text".into(), shown.into());
    }
    // The file's row of `solve --out-dir`'s summary.csv, cell for cell as the CLI writes it.
    let jobs = pipeline::batch::jobs(&solution.run.obs[..1.min(solution.run.obs.len())])?;
    let report = pipeline::solve::JobReport {
        outcome: solution.outcome,
        output: std::path::PathBuf::new(),
        seconds: started.elapsed().as_secs_f64(),
    };
    let batch = pipeline::solve::summary_table(&jobs, &[Ok(report)]);
    let row: serde_json::Map<String, Value> = match batch.rows.first() {
        Some(cells) => (batch.columns.iter())
            .zip(cells)
            .map(|(c, v)| (c.to_string(), v.clone().into()))
            .collect(),
        None => serde_json::Map::new(),
    };
    if let Some(map) = summary.as_object_mut() {
        map.insert("row".into(), row.into());
    }
    Ok((table, text(&summary)?))
}

/// `calibrate` over `argv`: the calibration table as the CLI writes it (pretty JSON) and the
/// run's report (log text, `--check` cells as `validate --out` writes them, counts) as JSON.
#[pyfunction]
pub fn calibrate(py: Python<'_>, argv: Vec<String>) -> PyResult<(String, String)> {
    detached(py, || {
        let args: CalibrateArgs = pipeline::argv::parse("calibrate", &argv)?;
        let outcome = pipeline::calibrate::calibrate(&args)?;
        let table = serde_json::to_string_pretty(&outcome.calibration.table)
            .context("encoding the table")?;
        let check = outcome
            .check
            .as_ref()
            .map(|c| pipeline::validate::report_json(c, None));
        let under_bound = outcome.check.as_ref().and_then(under_bound);
        let report = json!({
            "log": outcome.log,
            "check": check,
            "under_bound": under_bound,
            "epochs": outcome.epochs,
            "samples": outcome.samples,
            "interval_s": outcome.interval_s,
            "marker": outcome.header.marker_name.trim(),
        });
        Ok((format!("{table}\n"), text(&report)?))
    })
}

/// The CLI's message when judged cells under-bound (its exit 1), `None` when none does.
fn under_bound(check: &smooth::RestartedCheck) -> Option<String> {
    pipeline::validate::verdict_result(check)
        .err()
        .map(|e| format!("{e:#}"))
}

/// `validate` over `argv`: the check as `validate --out` writes it (JSON), with its text
/// report, the lines the CLI prints per file and its under-bounding verdict (its exit 1).
#[pyfunction]
pub fn validate(py: Python<'_>, argv: Vec<String>) -> PyResult<String> {
    detached(py, || {
        let args: ValidateArgs = pipeline::argv::parse("validate", &argv)?;
        let mut log = String::new();
        let done = pipeline::validate::validate(&args, |s| log.push_str(s))?;
        let mut report = pipeline::validate::report_json(&done.check, Some(&args.calibration));
        if let Some(map) = report.as_object_mut() {
            map.insert(
                "text".into(),
                pipeline::validate::report_text(&done.check).into(),
            );
            map.insert("under_bound".into(), under_bound(&done.check).into());
            map.insert("log".into(), log.into());
        }
        text(&report)
    })
}

/// `monitor` over `argv`: the rows of residuals.csv as columns and the summary (as in
/// summary.json: `summary`, skipped lines, epochs, interval, station, notes) as JSON.
#[pyfunction]
pub fn monitor<'py>(py: Python<'py>, argv: Vec<String>) -> PyResult<(Bound<'py, PyList>, String)> {
    let (table, summary) = detached(py, || {
        let args: MonitorArgs = pipeline::argv::parse("monitor", &argv)?;
        let data = pipeline::monitor::monitor(&args)?;
        let mut table = Table::default();
        for r in &data.residuals {
            table.push(&ResidualRow(r))?;
        }
        let summary = json!({
            "k_alarm": args.k_alarm,
            "interval_s": data.interval_s,
            "epochs": data.epochs,
            "residuals": data.residuals.len(),
            "truth_arp_ecef_m": data.truth_ecef_m,
            "skipped_lines": data.skips,
            "notes": data.notes,
            "summary": data.summary,
        });
        Ok((table, text(&summary)?))
    })?;
    Ok((table.into_py(py)?, summary))
}
