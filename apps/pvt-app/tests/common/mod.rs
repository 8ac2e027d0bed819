//! Helpers shared by the CLI tests: where the shared data is, and running the binary.

#![allow(dead_code)] // Each test file uses some of them.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

/// The shared GNSS data folder: `$PVT_DATA_DIR`, else `../shared/data` beside the project.
pub fn data() -> PathBuf {
    std::env::var_os("PVT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

/// A file of `rinex/`, as a command-line argument.
pub fn rinex(name: &str) -> String {
    data().join("rinex").join(name).display().to_string()
}

/// The station truth CSV, as a command-line argument.
pub fn truth_csv() -> String {
    data()
        .join("truth/station_coordinates_at_obs_epoch.csv")
        .display()
        .to_string()
}

/// Runs `pvt-app` with `args`, to its end.
pub fn pvt_app(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pvt-app"))
        .args(args)
        .output()
        .expect("pvt-app runs")
}

/// The number after `key` in the run summary a command prints on stderr (the summary starts at
/// its `epochs N, solved M` line; notes before it may say "epochs"). Panics naming the key.
pub fn summary_number(stderr: &str, key: &str) -> f64 {
    let summary = &stderr[stderr.find("\nepochs ").map_or(0, |i| i + 1)..];
    let at = summary
        .find(key)
        .unwrap_or_else(|| panic!("{key:?} in {summary}"))
        + key.len();
    summary[at..]
        .trim_start()
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("number after {key:?} in {summary}"))
}

fn vm_hwm_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Runs `pvt-app args` to its end; the largest `VmHWM` (peak resident memory, kB, of
/// /proc/PID/status) seen while it ran, sampled every 2 ms: a lower bound of the true peak
/// (None off Linux).
pub fn peak_kb(args: &[&str]) -> Option<u64> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pvt-app"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("pvt-app runs");
    let mut peak = None;
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            assert!(status.success(), "pvt-app {args:?}: {status}");
            return peak;
        }
        if let Some(kb) = vm_hwm_kb(child.id()) {
            peak = Some(peak.map_or(kb, |p: u64| p.max(kb)));
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// The first `epochs` epochs of an observation file (header kept).
pub fn cut_obs(text: &str, epochs: usize) -> String {
    let mut out = String::new();
    let mut seen = 0;
    let mut in_header = true;
    for line in text.lines() {
        if in_header {
            in_header = !line.contains("END OF HEADER");
        } else if line.starts_with('>') {
            seen += 1;
            if seen > epochs {
                break;
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}
