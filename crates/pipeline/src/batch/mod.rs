//! Batches of station-days (issue 10): many observation files, one independent job each, run on
//! `--jobs` threads (longest job first), one progress bar for the whole batch, one output per input named
//! after it, and a summary table (CSV and on screen) where a failed job is a row with its error.

use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

mod table;

pub use table::{cell, day_of_year, summary_rows, JobInfo, Row, Table, NOT_AVAILABLE};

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
}
