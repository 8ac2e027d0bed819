//! `solve` as a library: one pass over an observation file with its rows written as they come
//! ([`solve_into`], any [`Layout`]: CSV, JSON, RTKLIB `.pos`, or a caller's export), the σ_SIS
//! first pass of `--estimate-sis apply`, and the batch summary table of `--out-dir`.

use std::path::PathBuf;

use anyhow::bail;
use obs::Epoch;
use pvt::engine::Weighting;

use crate::batch;
use crate::output::Sink;
use crate::rows::{csv_header, csv_line, json_line, OutputRow};
use crate::run::{MissingReport, Row, RunArgs, RunMeta};
use crate::summary::{errors_and_pls, used_by_system_means, used_by_system_text, Compact};

mod single;
pub use single::*;

/// Parses a weighting name.
pub fn parse_weighting(text: &str) -> anyhow::Result<Weighting> {
    Ok(match text {
        "propagated" => Weighting::Propagated,
        "elevation" => Weighting::Elevation,
        "equal" => Weighting::Equal,
        other => bail!("unknown weighting {other:?}: use propagated, elevation or equal"),
    })
}

/// The layout of an output file: its header, one text per row, its footer.
pub trait Layout {
    /// The lines before the first row (`first`: the first epoch, `None` without any).
    fn header(&self, meta: &RunMeta, first: Option<Epoch>) -> String;
    /// The text of one row.
    fn row(&mut self, meta: &RunMeta, row: &Row) -> anyhow::Result<String>;
    /// The lines after the last row.
    fn footer(&self) -> String {
        String::new()
    }
    /// A header known only at the end (the first and last solved epochs), put before the rows
    /// of a complete file.
    fn header_at_end(
        &self,
        _meta: &RunMeta,
        _first_solved: Option<Epoch>,
        _last_solved: Option<Epoch>,
    ) -> Option<String> {
        None
    }
}

/// `solve`'s own layouts: `csv`, `json` (one object a line) and `pos` (RTKLIB).
pub struct RowLayout {
    format: String,
    /// The run (the `.pos` header names its files and options).
    run: RunArgs,
    /// The `.pos` header is written when the file is complete.
    deferred: bool,
}

impl RowLayout {
    /// The layout of `format` (`csv`, `json`, `pos`) for rows going to `sink`.
    pub fn new(format: &str, run: &RunArgs, sink: &Sink) -> RowLayout {
        RowLayout {
            format: format.to_string(),
            run: run.clone(),
            deferred: format == "pos" && sink.is_file(),
        }
    }
}

impl Layout for RowLayout {
    fn header(&self, meta: &RunMeta, first: Option<Epoch>) -> String {
        match self.format.as_str() {
            "json" => String::new(),
            "pos" if self.deferred => String::new(),
            "pos" => {
                let end = first.and(meta.header.time_of_last_obs);
                crate::pos::header(meta, &self.run, first, end)
            }
            _ => csv_header(&OutputRow::columns(meta.truth_ecef_m.is_some())).unwrap_or_default(),
        }
    }
    fn row(&mut self, meta: &RunMeta, row: &Row) -> anyhow::Result<String> {
        let with_truth = meta.truth_ecef_m.is_some();
        match self.format.as_str() {
            "pos" => Ok(crate::pos::line(row)),
            "json" => json_line(&OutputRow::of(row, with_truth)),
            _ => csv_line(&OutputRow::of(row, with_truth)),
        }
    }
    fn header_at_end(
        &self,
        meta: &RunMeta,
        first_solved: Option<Epoch>,
        last_solved: Option<Epoch>,
    ) -> Option<String> {
        self.deferred
            .then(|| crate::pos::header(meta, &self.run, first_solved, last_solved))
    }
}

/// The file extension of a `--format` of [`RowLayout`].
pub fn extension(format: &str) -> &'static str {
    match format {
        "pos" => "pos",
        "json" => "jsonl",
        _ => "csv",
    }
}

/// An output: its layout and where it goes.
pub type Output = (Box<dyn Layout>, Sink);

/// What a pass over one observation file leaves: the compact records (summary, plots), the
/// run's metadata and the warnings to show.
pub struct Outcome {
    /// One record an epoch.
    pub compact: Vec<Compact>,
    /// The first epoch.
    pub t0: Option<Epoch>,
    /// The run's metadata.
    pub meta: RunMeta,
    /// Warnings to show.
    pub notes: Vec<String>,
}

/// The driver of a pass: streams the rows into the callback, returns the run's metadata.
pub type Drive<'a> =
    dyn FnMut(&mut dyn FnMut(&RunMeta, Row) -> anyhow::Result<()>) -> anyhow::Result<RunMeta> + 'a;

/// One pass: rows written to the outputs (the main one first) as `drive` produces them, the
/// compact records kept; `on_start` sees the run's metadata before the first row. A run whose
/// epochs all lack an ephemeris, or see only unhealthy satellites, is refused and leaves no
/// file.
pub fn solve_into(
    run: &RunArgs,
    navs: &str,
    mut outputs: Vec<Output>,
    on_start: &mut dyn FnMut(&RunMeta),
    drive: &mut Drive<'_>,
) -> anyhow::Result<Outcome> {
    let mut compact: Vec<Compact> = Vec::new();
    let mut t0: Option<Epoch> = None;
    let mut started = false;
    let mut first_solved: Option<Epoch> = None;
    let mut last_solved: Option<Epoch> = None;
    let mut missing = MissingReport::default();
    let result = drive(&mut |meta, row| {
        if !started {
            started = true;
            on_start(meta);
            for (layout, sink) in &mut outputs {
                sink.write(&layout.header(meta, Some(row.result.time)))?;
            }
        }
        if row.result.solution.is_some() {
            first_solved.get_or_insert(row.result.time);
            last_solved = Some(row.result.time);
        }
        for (layout, sink) in &mut outputs {
            sink.write(&layout.row(meta, &row)?)?;
        }
        missing.add(&row.result);
        let t0 = *t0.get_or_insert(row.result.time);
        compact.push(Compact::of(&row, t0));
        Ok(())
    });
    let abandon = |outputs: &[Output]| outputs.iter().for_each(|(_, s)| s.abandon());
    let meta = match result {
        Ok(m) => m,
        Err(e) => {
            abandon(&outputs);
            return Err(e);
        }
    };
    if !started {
        for (layout, sink) in &mut outputs {
            sink.write(&layout.header(&meta, None))?;
        }
    }
    for (layout, sink) in &mut outputs {
        sink.write(&layout.footer())?;
    }
    let sp3 = run.sp3.as_deref();
    if !compact.is_empty() && compact.iter().all(|r| r.status == "no-ephemeris") {
        abandon(&outputs);
        bail!(
            "{}: no usable ephemeris for the observations: {}",
            missing.source_name(navs, sp3, &run.clk),
            missing.text()
        );
    }
    if !compact.is_empty()
        && compact.iter().all(|r| r.solution.is_none())
        && missing.all_unhealthy()
    {
        abandon(&outputs);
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
            missing.source_name(navs, sp3, &run.clk),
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
    for (layout, sink) in outputs {
        match layout.header_at_end(&meta, first_solved, last_solved) {
            Some(prefix) => sink.finish_with_prefix(&prefix)?,
            None => sink.finish()?,
        }
    }
    Ok(Outcome {
        compact,
        t0,
        meta,
        notes,
    })
}

/// `--estimate-sis apply`'s first pass: the σ_SIS estimated with the table's weights, its
/// text and JSON, and the `--sis-sigma` items that weight the second pass.
pub fn sis_first_pass(
    run: &RunArgs,
    weighting: Weighting,
) -> anyhow::Result<(String, serde_json::Value, Vec<String>)> {
    let table = crate::run::engine_config(run, weighting, None)?.sis;
    let mut first = pvt::sis_vce::SisEstimator::new(table);
    crate::run::run_streaming(run, weighting, true, &mut |_, row| {
        first.add_epoch(&row.result);
        Ok(())
    })?;
    let estimate = first.estimate();
    let applied = estimate.applied(&table);
    let text = crate::sis_report::text("σ_SIS estimate, first pass (table weights)", &estimate);
    let json = crate::sis_report::json_value(&estimate, Some(&applied));
    let items = crate::sis_report::sis_sigma_items(&estimate, &applied);
    Ok((text, json, items))
}

/// What one job of a batch reports.
pub struct JobReport {
    /// The pass.
    pub outcome: Outcome,
    /// The output file.
    pub output: PathBuf,
    /// Wall-clock time of the job (s).
    pub seconds: f64,
}

/// The columns of the batch summary (`summary.csv`).
pub const SUMMARY_COLUMNS: [&str; 25] = [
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

/// The columns of the batch summary that are statistics over the epochs (`sats_mean` to
/// `exclusions`, indices into [`SUMMARY_COLUMNS`]): "n/a" when they have nothing to be computed
/// from.
const STATISTICS: std::ops::Range<usize> = 6..19;

/// The batch summary: one row a job, failed ones with their error.
pub fn summary_table(jobs: &[batch::Job], reports: &[anyhow::Result<JobReport>]) -> batch::Table {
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
                    if let Some(a) = crate::stats::accuracy(&errors, &pls) {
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
                for cell in &mut row[STATISTICS] {
                    if cell.is_empty() {
                        *cell = batch::NOT_AVAILABLE.into();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_statistics_are_the_columns_from_sats_mean_to_exclusions() {
        assert_eq!(SUMMARY_COLUMNS[STATISTICS.start], "sats_mean");
        assert_eq!(SUMMARY_COLUMNS[STATISTICS.end - 1], "exclusions");
        assert_eq!(STATISTICS.len(), 13);
    }
}
