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
    let mut rows = Vec::with_capacity(jobs.len());
    for (job, report) in jobs.iter().zip(reports) {
        let mut row = vec![String::new(); SUMMARY_COLUMNS.len()];
        let mut set = |col: &str, v: String| {
            if let Some(i) = SUMMARY_COLUMNS.iter().position(|c| *c == col) {
                row[i] = v;
            }
        };
        set("input", job.name.clone());
        let station = |marker: &str| {
            if marker.trim().is_empty() {
                job.name.chars().take(4).collect::<String>().to_uppercase()
            } else {
                marker.trim().to_uppercase()
            }
        };
        match report {
            Err(e) => {
                set("station", station(""));
                set("result", "failed".into());
                set("error", format!("{e:#}"));
            }
            Ok(r) => {
                let o = &r.outcome;
                set("station", station(&o.header.marker_name));
                if let Some(t) = o.header.time_of_first_obs {
                    set("day", batch::day_of_year(t));
                }
                set("interval_s", format!("{}", o.interval_s));
                set("epochs", o.epochs.to_string());
                set("samples", o.samples.to_string());
                set("arcs_used", o.calibration.arcs_used.to_string());
                set("arcs_short", o.calibration.arcs_too_short.to_string());
                let models: Vec<String> = o
                    .calibration
                    .table
                    .models()
                    .iter()
                    .map(|m| format!("{}: {} bins", m.key(), m.bins().len()))
                    .collect();
                set("models", models.join("; "));
                if let (true, Some(c)) = (check, &o.check) {
                    let (ok, over, under) = c.verdict_counts();
                    set("check_judged_cells", (ok + over + under).to_string());
                    set("check_over_bound_cells", over.to_string());
                    set("check_under_bound_cells", under.to_string());
                }
                set("output", format!("{}.json", job.name));
                set("seconds", batch::cell(Some(r.seconds), 2));
                set("result", "ok".into());
            }
        }
        rows.push(row);
    }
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
