//! `solve` of one observation file (or one `--continuous` session) as a library call: the
//! options that change the solution ([`SolveArgs`], the CLI's own declaration), the σ_SIS
//! estimate of `--estimate-sis` around the pass, and the rows as data ([`solve_rows`]) or into
//! any [`Output`]s ([`solve_file`]).

use std::path::PathBuf;

use anyhow::bail;
use pvt::engine::Weighting;

use super::{parse_weighting, solve_into, Outcome, Output};
use crate::rows::OutputRow;
use crate::run::{
    engine_config, expand_inputs, protect_inputs, run_streaming, FileKind, Row, RunArgs, RunMeta,
};
use crate::summary::RunSummary;

/// No options: the presentation slot of [`SolveArgs`] for a library caller.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct NoOptions {}

/// The options of `solve` that change its solution (rows, summary, σ_SIS estimate). `P` are
/// the caller's presentation options (the CLI's output format, files, plots, report), declared
/// between `--weighting` and `--estimate-sis` so that `--help` lists them where they have
/// always been; a library caller takes [`NoOptions`].
#[derive(clap::Args, Debug, Clone)]
pub struct SolveArgs<P: clap::Args = NoOptions> {
    /// The positioning run (inputs, engine options, truth).
    #[command(flatten)]
    pub run: RunArgs,
    /// Weighting: propagated (every line of sight from its first epoch with its propagated σ),
    /// elevation (direct calibration, converged filters only), equal.
    #[arg(long, default_value = "propagated", value_parser = ["propagated", "elevation", "equal"])]
    pub weighting: String,
    /// The caller's presentation options.
    #[command(flatten)]
    pub shown: P,
    /// Estimate the signal-in-space σ per constellation (BeiDou per orbit type) from the run's
    /// post-fit residuals (variance components, docs/algorithms/sis-vce.md; propagated
    /// weighting, one observation file): `report` shows it (the run is unchanged), `apply`
    /// estimates in a first pass and weights the run with each estimated group's upper 95 %
    /// bound.
    #[arg(long, value_parser = ["report", "apply"])]
    pub estimate_sis: Option<String>,
    /// Write the σ_SIS estimate as JSON to this file (needs --estimate-sis).
    #[arg(long, requires = "estimate_sis")]
    pub sis_out: Option<PathBuf>,
}

impl<P: clap::Args> SolveArgs<P> {
    /// The weighting, checked against `--estimate-sis` (`batch`: the run is one of many files).
    pub fn checked_weighting(&self, batch: bool) -> anyhow::Result<Weighting> {
        let weighting = parse_weighting(&self.weighting)?;
        if self.estimate_sis.is_some() {
            if batch {
                bail!(
                    "--estimate-sis: one observation file (or --continuous session), not --out-dir"
                );
            }
            if weighting != Weighting::Propagated {
                bail!(
                    "--estimate-sis: needs --weighting propagated (the estimate splits the \
                     weights' variance into the propagated part and σ_SIS)"
                );
            }
        }
        Ok(weighting)
    }

    /// The run of one observation file (or one `--continuous` session) of `inputs` (the `--obs`
    /// paths expanded), its inputs recorded as files no output may replace.
    pub fn single_run(&self, inputs: Vec<PathBuf>) -> anyhow::Result<RunArgs> {
        if inputs.len() != 1 && !self.run.continuous {
            bail!(
                "--obs: {} observation files: give --out-dir DIR for one output each and a \
                 summary, or --continuous when they are consecutive parts of one session",
                inputs.len()
            );
        }
        let mut run = self.run.clone();
        run.obs = inputs;
        // Every input is known before an output is opened: it may replace none of them.
        protect_inputs(&run)?;
        Ok(run)
    }
}

/// The σ_SIS estimate of `--estimate-sis`: the text shown and the JSON of `--sis-out`.
pub struct SisEstimate {
    /// The text after the run's summary (first and second pass for `apply`).
    pub text: String,
    /// The JSON object (`mode`, `first_pass`/`second_pass` or `estimate`).
    pub json: serde_json::Value,
}

/// What [`solve_file`] leaves: the pass, its summary and the σ_SIS estimate when asked.
pub struct Solution {
    /// The run as solved: `--obs` expanded, the σ_SIS of `--estimate-sis apply` in
    /// `sis_sigma`.
    pub run: RunArgs,
    /// The pass (compact records, metadata, warnings).
    pub outcome: Outcome,
    /// The summary of the run.
    pub summary: RunSummary,
    /// The σ_SIS estimate (`--estimate-sis`).
    pub sis: Option<SisEstimate>,
}

/// One solve of `run` (from [`SolveArgs::single_run`]) with the weighting, σ_SIS and options of
/// `args`: the first pass of `--estimate-sis apply`, then `open` gives the outputs (for the run
/// as weighted) and the pass writes its rows to them; `on_start` sees the run's metadata
/// before the first row, `on_row` each row. Nothing is printed but the progress bar
/// (`progress`).
pub fn solve_file<P: clap::Args>(
    args: &SolveArgs<P>,
    mut run: RunArgs,
    open: &mut dyn FnMut(&RunArgs) -> anyhow::Result<Vec<Output>>,
    on_start: &mut dyn FnMut(&RunMeta),
    on_row: &mut dyn FnMut(&RunMeta, &Row) -> anyhow::Result<()>,
    progress: bool,
) -> anyhow::Result<Solution> {
    let weighting = args.checked_weighting(false)?;
    let navs = run
        .nav
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let apply = args.estimate_sis.as_deref() == Some("apply");
    // σ_SIS from the residuals: `apply` estimates in a first pass and reweights.
    let mut sis_text = String::new();
    let mut sis_json = serde_json::Map::new();
    if apply {
        let (text, json, items) = super::sis_first_pass(&run, weighting)?;
        sis_text += &text;
        sis_json.insert("mode".into(), "apply".into());
        sis_json.insert("first_pass".into(), json);
        run.sis_sigma.extend(items);
    }
    let table = engine_config(&run, weighting, None)?.sis;
    let mut estimator = pvt::sis_vce::SisEstimator::new(table);
    let estimating = args.estimate_sis.is_some();
    let outputs = open(&run)?;
    let outcome = solve_into(&run, &navs, outputs, on_start, &mut |on_rows| {
        run_streaming(&run, weighting, progress, &mut |meta, row| {
            if estimating {
                estimator.add_epoch(&row.result);
            }
            on_row(meta, &row)?;
            on_rows(meta, row)
        })
    })?;
    let sis = estimating.then(|| {
        let estimate = estimator.estimate();
        let (title, key) = if apply {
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
        SisEstimate {
            text: sis_text,
            json: serde_json::Value::Object(sis_json),
        }
    });
    let summary = RunSummary::of(&outcome.compact, &outcome.meta);
    Ok(Solution {
        run,
        outcome,
        summary,
        sis,
    })
}

/// One solve of one observation file (or `--continuous` session) as data, no file written:
/// each epoch's row (the columns of `solve`'s CSV and JSON) to `on_row` as it is computed, then
/// the run's [`Solution`] (summary, warnings in `outcome.notes`, σ_SIS estimate). `args.sis_out`
/// is not written (the JSON is `Solution::sis`).
pub fn solve_rows<P: clap::Args>(
    args: &SolveArgs<P>,
    on_row: &mut dyn FnMut(OutputRow) -> anyhow::Result<()>,
) -> anyhow::Result<Solution> {
    let inputs = expand_inputs(&args.run.obs, FileKind::Observation)?;
    args.checked_weighting(false)?;
    let run = args.single_run(inputs)?;
    solve_file(
        args,
        run,
        &mut |_| Ok(Vec::new()),
        &mut |_| {},
        &mut |meta, row| on_row(OutputRow::of(row, meta.truth_ecef_m.is_some())),
        false,
    )
}

/// [`solve_rows`] with the rows collected.
pub fn solve_to_vec<P: clap::Args>(
    args: &SolveArgs<P>,
) -> anyhow::Result<(Vec<OutputRow>, Solution)> {
    let mut rows = Vec::new();
    let solution = solve_rows(args, &mut |row| {
        rows.push(row);
        Ok(())
    })?;
    Ok((rows, solution))
}

#[cfg(test)]
mod tests {

    use super::*;

    fn parse(argv: &[&str]) -> anyhow::Result<SolveArgs> {
        crate::argv::parse("solve", argv)
    }

    #[test]
    fn solve_args_parse_with_the_cli_defaults() {
        let args = parse(&["--obs", "a.rnx", "--nav", "b.rnx"]).expect("parsed");
        assert_eq!(args.weighting, "propagated");
        assert_eq!(args.run.combination, "iono-free");
        assert_eq!(args.run.systems, ["G", "E"]);
        assert_eq!(args.run.ephemeris, "transmitted-first");
        assert_eq!(args.estimate_sis, None);
        assert_eq!(
            args.checked_weighting(false).ok(),
            Some(Weighting::Propagated)
        );
        // The value lists are clap's: a bad name is a usage error.
        assert!(parse(&["--obs", "a", "--nav", "b", "--weighting", "heavy"]).is_err());
        // --sis-out needs --estimate-sis.
        assert!(parse(&["--obs", "a", "--nav", "b", "--sis-out", "s.json"]).is_err());
    }

    #[test]
    fn the_sis_estimate_needs_propagated_weighting_and_one_file() {
        let args = parse(&[
            "--obs",
            "a",
            "--nav",
            "b",
            "--estimate-sis",
            "report",
            "--weighting",
            "elevation",
        ])
        .expect("parsed");
        let why = args
            .checked_weighting(false)
            .expect_err("refused")
            .to_string();
        assert!(why.contains("needs --weighting propagated"), "{why}");
        let args = parse(&["--obs", "a", "--nav", "b", "--estimate-sis", "apply"]).expect("parsed");
        assert!(args.checked_weighting(false).is_ok());
        let why = args
            .checked_weighting(true)
            .expect_err("refused")
            .to_string();
        assert!(why.contains("not --out-dir"), "{why}");
    }

    #[test]
    fn a_single_run_is_one_file_or_a_continuous_session() {
        let args = parse(&["--obs", "a", "--nav", "b"]).expect("parsed");
        let two = vec![PathBuf::from("a"), PathBuf::from("c")];
        let why = args
            .single_run(two.clone())
            .expect_err("refused")
            .to_string();
        assert!(why.starts_with("--obs: 2 observation files"), "{why}");
        let args = parse(&["--obs", "a", "--nav", "b", "--continuous"]).expect("parsed");
        let why = args.single_run(two).map(|r| r.obs.len());
        // Accepted as one session; the (missing) files are refused when they are read.
        assert!(why.is_err() || why.ok() == Some(2));
    }
}
