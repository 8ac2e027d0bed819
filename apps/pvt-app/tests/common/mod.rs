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
