//! The engine's commands over an argument list parsed by the CLI's own option declarations
//! ([`pipeline::argv::parse`]), their rows gathered as columns ([`Table`]) and their summaries
//! as JSON text (the Python half makes a dict of it).

use anyhow::Context;
use pipeline::rows::OutputRow;
use pipeline::run::{run_streaming, RunArgs};
use pipeline::solve::{parse_weighting, solve_into};
use pipeline::summary::RunSummary;
use pyo3::prelude::*;
use pyo3::types::PyList;

use crate::columns::Table;
use crate::py_error;

/// The options of `solve` that change its rows (not its files: format, out, plots).
#[derive(clap::Args, Debug)]
struct SolveOptions {
    #[command(flatten)]
    run: RunArgs,
    /// Weighting: propagated, elevation, equal.
    #[arg(long, default_value = "propagated", value_parser = ["propagated", "elevation", "equal"])]
    weighting: String,
}

/// `solve` over `argv` (the CLI's options after `solve`): the rows of its CSV as columns and
/// the run's summary as JSON.
#[pyfunction]
pub fn solve<'py>(py: Python<'py>, argv: Vec<String>) -> PyResult<(Bound<'py, PyList>, String)> {
    let (table, summary) = py.detach(|| solve_table(&argv)).map_err(py_error)?;
    Ok((table.into_py(py)?, summary))
}

fn solve_table(argv: &[String]) -> anyhow::Result<(Table, String)> {
    let options: SolveOptions = pipeline::argv::parse("solve", argv)?;
    let weighting = parse_weighting(&options.weighting)?;
    let mut run = options.run;
    run.obs = pipeline::run::expand_inputs(&run.obs, pipeline::run::FileKind::Observation)?;
    run.obs_path()?;
    let navs = run
        .nav
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let mut table = Table::default();
    let outcome = solve_into(&run, &navs, Vec::new(), &mut |_| {}, &mut |on_row| {
        run_streaming(&run, weighting, false, &mut |meta, row| {
            table.push(&OutputRow::of(&row, meta.truth_ecef_m.is_some()))?;
            on_row(meta, row)
        })
    })?;
    if outcome.compact.is_empty() {
        table = Table::with_names(OutputRow::columns(outcome.meta.truth_ecef_m.is_some()));
    }
    let summary = RunSummary::of(&outcome.compact, &outcome.meta);
    let mut json = serde_json::to_value(&summary).context("the run's summary")?;
    if let Some(map) = json.as_object_mut() {
        map.insert("notes".into(), outcome.notes.clone().into());
        let signals: serde_json::Map<String, serde_json::Value> = outcome
            .meta
            .signals
            .iter()
            .map(|(sys, label)| (sys.to_string(), label.clone().into()))
            .collect();
        map.insert("signals".into(), signals.into());
        map.insert("text".into(), summary.text().into());
    }
    Ok((table, json.to_string()))
}
