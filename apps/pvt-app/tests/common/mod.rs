//! Helpers shared by the CLI tests: where the shared data is, and running the binary.

#![allow(dead_code)] // Each test file uses some of them.

use std::path::PathBuf;
use std::process::{Command, Output};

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
