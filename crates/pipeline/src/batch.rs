//! Batches of station-days (issue 10): many observation files, one independent job each, run on
//! `--jobs` threads (longest job first), one progress bar for the whole batch, one output per input named
//! after it, and a summary table (CSV and on screen) where a failed job is a row with its error.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

/// The error of a batch that ran to the end with failed jobs (exit status 2, as any error:
/// the summary has been written and lists each failure).
#[derive(Debug)]
pub struct JobsFailed {
    /// Failed jobs.
    pub failed: usize,
    /// All jobs.
    pub total: usize,
    /// Where the summary is.
    pub summary: PathBuf,
}

impl std::fmt::Display for JobsFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} of {} jobs failed (their errors are in {})",
            self.failed,
            self.total,
            self.summary.display()
        )
    }
}

impl std::error::Error for JobsFailed {}

/// One input of a batch.
#[derive(Debug, Clone)]
pub struct Job {
    /// The observation file.
    pub input: PathBuf,
    /// Its name without directory and compression/format suffixes: the stem of its outputs.
    pub name: String,
}

/// The output stem of an input: the file name without `.gz`/`.Z` and `.crx`/`.rnx`
/// (`NIST00USA_R_20230010000_01D_30S_MO.crx.gz` → `NIST00USA_R_20230010000_01D_30S_MO`,
/// `zimm0010.21o` stays `zimm0010.21o`).
pub fn output_stem(path: &Path) -> String {
    let mut name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "input".into());
    for suffix in [".gz", ".Z", ".crx", ".rnx", ".CRX", ".RNX"] {
        if let Some(stem) = name.strip_suffix(suffix) {
            if !stem.is_empty() {
                name = stem.to_string();
            }
        }
    }
    name
}

/// Stem of the batch summary in the output folder (`summary.csv`).
pub const SUMMARY_STEM: &str = "summary";
/// Stem of the wall times of the jobs (`timings.csv`).
pub const TIMINGS_STEM: &str = "timings";
/// Names a job's outputs must not take: the batch's own files in the output and plot folders.
const RESERVED: [&str; 3] = [SUMMARY_STEM, TIMINGS_STEM, "batch_summary.svg"];
/// Appended to the stem of an input named like one of the batch's own files.
const RESERVED_SUFFIX: &str = "_input";

/// The output name of an input: its [`output_stem`], with [`RESERVED_SUFFIX`] when the stem
/// is one of the batch's own files (an input `summary.rnx` writes `summary_input.csv`, never
/// over `summary.csv`; compared without case, for case-insensitive file systems).
fn job_name(path: &Path) -> String {
    let stem = output_stem(path);
    if RESERVED.iter().any(|r| r.eq_ignore_ascii_case(&stem)) {
        format!("{stem}{RESERVED_SUFFIX}")
    } else {
        stem
    }
}

/// The jobs of `inputs`, refusing two inputs that would write the same output.
pub fn jobs(inputs: &[PathBuf]) -> anyhow::Result<Vec<Job>> {
    let mut seen: std::collections::BTreeMap<String, &Path> = Default::default();
    let mut out = Vec::with_capacity(inputs.len());
    for p in inputs {
        let name = job_name(p);
        if let Some(other) = seen.insert(name.to_ascii_lowercase(), p) {
            bail!(
                "{} and {} would both write {name}.*: give them to separate runs",
                other.display(),
                p.display()
            );
        }
        out.push(Job {
            input: p.clone(),
            name,
        });
    }
    Ok(out)
}

/// Runs `work(index, job, bar)` for every job on `threads` threads (0: one per core), returning
/// the results in job order. The jobs are handed out longest first (by the size of their decoded text,
/// estimated from the file size and its compression), each thread taking the next one when it
/// is free: the batch then ends at most one short job after the ideal. One bar counts the
/// epochs of the whole batch on a terminal; its length comes from the observation headers
/// (first/last epoch, interval) when they tell.
pub fn run_jobs<T: Send>(
    jobs: &[Job],
    threads: usize,
    work: impl Fn(usize, &Job, &indicatif::ProgressBar) -> T + Sync,
) -> anyhow::Result<Vec<T>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let threads = thread_count(threads, jobs.len());
    let bar = batch_bar(jobs);
    let order = schedule(jobs);
    let next = AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<T>>> =
        jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    // Plain threads taking the next job from a counter: a rayon pool (scope_fifo, same order)
    // made the 8-day batch of benches/end_to_end.rs 0.59 s instead of 0.48 s on 2 cores, its
    // idle workers competing with the jobs' decoding threads.
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = order.get(k) else { break };
                let job = &jobs[i];
                let r = work(i, job, &bar);
                bar.set_message(format!("{} done", job.name));
                if let Ok(mut slot) = slots[i].lock() {
                    *slot = Some(r);
                }
            });
        }
    });
    bar.finish_and_clear();
    slots
        .into_iter()
        .zip(jobs)
        .map(|(slot, job)| {
            slot.into_inner()
                .ok()
                .flatten()
                .with_context(|| format!("{}: the job did not finish", job.input.display()))
        })
        .collect()
}

/// Threads for `jobs` jobs with `--jobs requested` (0: one per core).
pub fn thread_count(requested: usize, jobs: usize) -> usize {
    match requested {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
    .min(jobs.max(1))
}

/// The order [`run_jobs`] starts the jobs in: longest first.
pub fn schedule(jobs: &[Job]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(estimated_work(&jobs[i].input)));
    order
}

/// Bytes of RINEX text a file holds, roughly: its size, × 4 when gzip, × 3.3 when CRINEX
/// (the NIST day: 2.0 MB → 16.1 MB decoded). Only the order of the jobs depends on it.
fn estimated_work(path: &Path) -> u64 {
    let size = std::fs::metadata(path).map_or(0, |m| m.len());
    let name = path.to_string_lossy().to_ascii_lowercase();
    let gz = if name.ends_with(".gz") || name.ends_with(".z") {
        4.0
    } else {
        1.0
    };
    let stem = name.trim_end_matches(".gz").trim_end_matches(".z");
    let crx = if stem.ends_with(".crx") || stem.ends_with('d') {
        3.3
    } else {
        1.0
    };
    (size as f64 * gz * crx) as u64
}

fn batch_bar(jobs: &[Job]) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let expected: u64 = jobs.iter().map(|j| expected_epochs(&j.input)).sum();
    let bar = indicatif::ProgressBar::new(expected);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{spinner}} {} files: {{pos}}/{{len}} epochs [{{elapsed_precise}}, eta {{eta}}] {{wide_bar}} {{msg}}",
            jobs.len()
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// Epochs the header of `path` announces (0 when it does not say).
fn expected_epochs(path: &Path) -> u64 {
    let Ok(reader) = obs::open(path) else {
        return 0;
    };
    let h = reader.header();
    match (h.time_of_first_obs, h.time_of_last_obs, h.interval_s) {
        (Some(a), Some(b), Some(dt)) if dt > 0.0 && b >= a => {
            (b.seconds_since(a) / dt).round() as u64 + 1
        }
        _ => 0,
    }
}

/// A summary table: the CSV file has every column, the screen the `screen` ones.
pub struct Table {
    /// Column names.
    pub columns: Vec<&'static str>,
    /// Columns shown on screen (the rest only in the CSV).
    pub screen: Vec<&'static str>,
    /// One row a job, a cell a column.
    pub rows: Vec<Vec<String>>,
}

/// Columns that change from one run of the same inputs to the next (wall time): kept out of
/// `summary.csv`, which is byte-identical across runs, and written to `timings.csv`.
const VOLATILE: [&str; 1] = ["seconds"];

/// The cell of a statistic that has nothing to be computed from (no solved epoch, no truth).
pub const NOT_AVAILABLE: &str = "n/a";

impl Table {
    /// The CSV text (cells with commas or quotes quoted) of every column but the volatile ones.
    pub fn csv(&self) -> String {
        self.csv_of(|c| !VOLATILE.contains(&c))
    }

    /// `input` and the volatile columns (wall time), `None` when the table has none.
    pub fn timings_csv(&self) -> Option<String> {
        self.columns
            .iter()
            .any(|c| VOLATILE.contains(c))
            .then(|| self.csv_of(|c| c == "input" || VOLATILE.contains(&c)))
    }

    fn csv_of(&self, keep: impl Fn(&str) -> bool) -> String {
        let kept: Vec<usize> = (0..self.columns.len())
            .filter(|&i| keep(self.columns[i]))
            .collect();
        let quote = |c: &str| {
            if c.contains([',', '"', '\n']) {
                format!("\"{}\"", c.replace('"', "\"\"").replace('\n', " "))
            } else {
                c.to_string()
            }
        };
        let names: Vec<&str> = kept.iter().map(|&i| self.columns[i]).collect();
        let mut s = names.join(",");
        s.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = kept
                .iter()
                .map(|&i| quote(row.get(i).map_or("", String::as_str)))
                .collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// The screen columns, aligned; long cells are cut.
    pub fn text(&self) -> String {
        const MAX: usize = 48;
        let idx: Vec<usize> = self
            .screen
            .iter()
            .filter_map(|c| self.columns.iter().position(|x| x == c))
            .collect();
        let cut = |c: &str| {
            if c.chars().count() > MAX {
                format!("{}…", c.chars().take(MAX - 1).collect::<String>())
            } else {
                c.to_string()
            }
        };
        let cells: Vec<Vec<String>> =
            std::iter::once(idx.iter().map(|&i| self.columns[i].to_string()).collect())
                .chain(self.rows.iter().map(|r| {
                    idx.iter()
                        .map(|&i| cut(r.get(i).map_or("", |c| c)))
                        .collect()
                }))
                .collect();
        let widths: Vec<usize> = (0..idx.len())
            .map(|k| {
                cells
                    .iter()
                    .map(|r| r[k].chars().count())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut s = String::new();
        for row in &cells {
            let line: Vec<String> = row
                .iter()
                .zip(&widths)
                .map(|(c, w)| format!("{c:<w$}"))
                .collect();
            let _ = writeln!(s, "{}", line.join("  ").trim_end());
        }
        s
    }
}

/// A number cell: fixed decimals, empty when absent or not finite.
pub fn cell(x: Option<f64>, decimals: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.decimals$}"),
        _ => String::new(),
    }
}

/// `YYYY-DDD` of an epoch (the IGS way of naming a station-day).
pub fn day_of_year(t: obs::Epoch) -> String {
    let c = t.calendar();
    let leap = |y: i32| (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    const BEFORE: [u32; 12] = [0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334];
    let month = c.month.clamp(1, 12) as usize;
    let doy = BEFORE[month - 1] + c.day + u32::from(month > 2 && leap(c.year));
    format!("{:04}-{doy:03}", c.year)
}

/// Ends a batch: `summary.csv` (and `timings.csv`, the wall time of each job) in `dir`, the
/// table and each failure on screen, a closing count (`done` names what the good jobs made),
/// and [`JobsFailed`] when any job failed.
pub fn finish<T>(
    dir: &Path,
    jobs: &[Job],
    reports: &[anyhow::Result<T>],
    table: &Table,
    done: &str,
) -> anyhow::Result<()> {
    let summary = dir.join(format!("{SUMMARY_STEM}.csv"));
    crate::output::write_atomically(&summary, table.csv().as_bytes())?;
    if let Some(timings) = table.timings_csv() {
        crate::output::write_atomically(
            &dir.join(format!("{TIMINGS_STEM}.csv")),
            timings.as_bytes(),
        )?;
    }
    // The screen copy: a reader of stdout that has gone (`| head`) changes nothing written.
    let mut out = std::io::stdout().lock();
    let _ = write!(out, "{}", table.text());
    let mut failed = 0;
    for (job, report) in jobs.iter().zip(reports) {
        if let Err(e) = report {
            let _ = writeln!(out, "failed: {}: {e:#}", job.input.display());
            failed += 1;
        }
    }
    let _ = writeln!(
        out,
        "{} jobs, {} {done}, {failed} failed; summary {}",
        jobs.len(),
        jobs.len() - failed,
        summary.display()
    );
    let _ = out.flush();
    if failed > 0 {
        return Err(JobsFailed {
            failed,
            total: jobs.len(),
            summary,
        }
        .into());
    }
    Ok(())
}

/// Checks the output folder of a batch (created when missing).
pub fn prepare_out_dir(dir: &Path) -> anyhow::Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("--out-dir {}: not a directory", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stems_drop_compression_and_format_suffixes_only() {
        let s = |p: &str| output_stem(Path::new(p));
        assert_eq!(
            s("/d/NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
            "NIST00USA_R_20230010000_01D_30S_MO"
        );
        assert_eq!(
            s("KMS300DNK_R_20221591000_01H_30S_MO.crx"),
            "KMS300DNK_R_20221591000_01H_30S_MO"
        );
        assert_eq!(s("x/zimm0010.21o"), "zimm0010.21o");
        assert_eq!(s("a.rnx.gz"), "a");
        assert_eq!(s(".gz"), ".gz");
    }

    #[test]
    fn two_inputs_with_one_output_name_are_refused() {
        let e = jobs(&[PathBuf::from("a/x.crx.gz"), PathBuf::from("b/x.crx")]);
        assert!(e.is_err());
        assert_eq!(
            jobs(&[PathBuf::from("a/x.crx.gz"), PathBuf::from("b/y.crx")])
                .map(|j| j.len())
                .ok(),
            Some(2)
        );
    }

    #[test]
    fn issue_17_inputs_named_like_the_batch_files_are_renamed() {
        let names = |ps: &[&str]| -> Vec<String> {
            jobs(&ps.iter().map(PathBuf::from).collect::<Vec<_>>())
                .expect("no clash")
                .into_iter()
                .map(|j| j.name)
                .collect()
        };
        assert_eq!(
            names(&["a/summary.rnx", "b/TIMINGS.crx.gz", "c/x.rnx"]),
            ["summary_input", "TIMINGS_input", "x"]
        );
        // Renaming cannot make two jobs share an output: that is refused.
        assert!(jobs(&[
            PathBuf::from("a/summary.rnx"),
            PathBuf::from("b/summary_input.rnx")
        ])
        .is_err());
        assert!(jobs(&[PathBuf::from("a/X.rnx"), PathBuf::from("b/x.rnx")]).is_err());
    }

    #[test]
    fn summary_csv_leaves_the_wall_times_to_timings_csv() {
        let t = Table {
            columns: vec!["input", "seconds", "result"],
            screen: vec!["input"],
            rows: vec![vec!["a".into(), "1.25".into(), "ok".into()]],
        };
        assert_eq!(t.csv(), "input,result\na,ok\n");
        assert_eq!(t.timings_csv().as_deref(), Some("input,seconds\na,1.25\n"));
    }

    #[test]
    fn days_of_year() {
        let t = |y, m, d| {
            obs::Epoch::from_calendar(
                obs::time::Calendar {
                    year: y,
                    month: m,
                    day: d,
                    hour: 0,
                    minute: 0,
                    nanos_of_minute: 0,
                },
                obs::TimeSystem::Gpst,
            )
            .expect("valid")
        };
        assert_eq!(day_of_year(t(2023, 1, 1)), "2023-001");
        assert_eq!(day_of_year(t(2024, 7, 8)), "2024-190");
        assert_eq!(day_of_year(t(2022, 6, 8)), "2022-159");
        assert_eq!(day_of_year(t(2024, 12, 31)), "2024-366");
    }

    #[test]
    fn csv_quotes_and_text_aligns() {
        let t = Table {
            columns: vec!["a", "b", "c"],
            screen: vec!["a", "c"],
            rows: vec![vec!["1".into(), "x,y".into(), "long".into()]],
        };
        assert_eq!(t.csv(), "a,b,c\n1,\"x,y\",long\n");
        assert_eq!(t.text(), "a  c\n1  long\n");
    }
}
