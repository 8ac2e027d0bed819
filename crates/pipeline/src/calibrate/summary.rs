//! The batch summary of `calibrate --out-dir`: one row a file.

use smooth::RestartedCheck;
use stochastic::Calibration;

use crate::batch;

/// What one calibration did.
pub struct Outcome {
    /// The report (per-file lines, the table, the check).
    pub log: String,
    /// The calibration.
    pub calibration: Calibration,
    /// The restarted-filter check (`--check`).
    pub check: Option<RestartedCheck>,
    /// Observation epochs read.
    pub epochs: u64,
    /// Code-minus-carrier samples.
    pub samples: u64,
    /// The epoch interval (s).
    pub interval_s: f64,
    /// The first file's observation header.
    pub header: obs::ObsHeader,
}

/// What a batch job reports.
pub struct JobReport {
    /// What the calibration did.
    pub outcome: Outcome,
    /// Wall-clock time of the job (s).
    pub seconds: f64,
}

/// The columns of summary.csv.
pub const SUMMARY_COLUMNS: [&str; 16] = [
    "input",
    "station",
    "day",
    "interval_s",
    "epochs",
    "samples",
    "arcs_used",
    "arcs_short",
    "models",
    "check_judged_cells",
    "check_over_bound_cells",
    "check_under_bound_cells",
    "output",
    "seconds",
    "result",
    "error",
];

/// The batch summary of `calibrate`: one row a file.
pub fn summary_table(
    jobs: &[batch::Job],
    reports: &[anyhow::Result<JobReport>],
    check: bool,
) -> batch::Table {
    fn info(r: &JobReport) -> batch::JobInfo<'_> {
        batch::JobInfo {
            header: &r.outcome.header,
            seconds: r.seconds,
        }
    }
    let rows = batch::summary_rows(jobs, reports, &SUMMARY_COLUMNS, info, |job, r, row| {
        let o = &r.outcome;
        row.set("interval_s", format!("{}", o.interval_s));
        row.set("epochs", o.epochs.to_string());
        row.set("samples", o.samples.to_string());
        row.set("arcs_used", o.calibration.arcs_used.to_string());
        row.set("arcs_short", o.calibration.arcs_too_short.to_string());
        let models: Vec<String> = o
            .calibration
            .table
            .models()
            .iter()
            .map(|m| format!("{}: {} bins", m.key(), m.bins().len()))
            .collect();
        row.set("models", models.join("; "));
        if let (true, Some(c)) = (check, &o.check) {
            let (ok, over, under) = c.verdict_counts();
            row.set("check_judged_cells", (ok + over + under).to_string());
            row.set("check_over_bound_cells", over.to_string());
            row.set("check_under_bound_cells", under.to_string());
        }
        row.set("output", format!("{}.json", job.name));
    });
    let mut screen = vec![
        "input",
        "station",
        "day",
        "interval_s",
        "epochs",
        "arcs_used",
        "models",
    ];
    if check {
        screen.extend(["check_judged_cells", "check_under_bound_cells"]);
    }
    screen.push("result");
    batch::Table {
        columns: SUMMARY_COLUMNS.to_vec(),
        screen,
        rows,
    }
}
