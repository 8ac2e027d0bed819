//! The options of `calibrate` that change its table and its check, declared once (the CLI
//! flattens the three parts among its output options; the Python package parses
//! [`CalibrateArgs`] whole), with their ranges and the settings they make.

use std::path::PathBuf;

use anyhow::bail;
use smooth::CheckConfig;
use stochastic::{CalibrationConfig, Combination};

use crate::run::{check_range, parse_systems, Range, MAX_SMOOTHING_S};
use crate::validate::Window;

/// A day (s): the longest arc or lag of a calibration.
pub const SECONDS_PER_DAY: f64 = 86_400.0;
/// Largest noise floor accepted (m): a code bias of 10 m is a fault, not a floor.
pub const MAX_NOISE_FLOOR_M: f64 = 10.0;
/// Largest Gauss-Markov τ bound of the fit accepted (s).
pub const MAX_FIT_TAU_S: f64 = 1e5;

/// Everything a calibration depends on: [`ModelArgs`], [`CheckArgs`], [`WindowArgs`].
#[derive(clap::Args, Debug, Clone)]
pub struct CalibrateArgs {
    /// The inputs and the model's settings.
    #[command(flatten)]
    pub model: ModelArgs,
    /// `--check`.
    #[command(flatten)]
    pub check: CheckArgs,
    /// `--from` / `--to`.
    #[command(flatten)]
    pub window: WindowArgs,
}

/// The inputs of a calibration and the settings of its model.
#[derive(clap::Args, Debug, Clone)]
pub struct ModelArgs {
    /// Observation files (RINEX 2/3/4, CRINEX, gzip); several files (days, stations) pool into
    /// one table. Repeat or list several.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    pub obs: Vec<PathBuf>,
    /// Navigation files (RINEX 2/3/4, gzip), for the elevations; repeat or list several.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    pub nav: Vec<PathBuf>,
    /// Precise orbits (SP3-c/d) for the elevations instead of the broadcast ones.
    #[arg(long)]
    pub sp3: Option<PathBuf>,
    /// RINEX clock files replacing the SP3 clocks (needs --sp3; the elevations do not depend on
    /// them, but a satellite without a clock has no state).
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    pub clk: Vec<PathBuf>,
    /// Elevation bin width (deg), within (0, 90].
    #[arg(long, default_value_t = 5.0)]
    pub bin_deg: f64,
    /// Lowest elevation reported (deg, within [0, 90)): the lower edge of the first bin. Arcs are still used
    /// down to the horizon, below it only as the later ends of sample pairs.
    #[arg(long, default_value_t = 5.0)]
    pub elevation_mask_deg: f64,
    /// Noise floor σ_NF (m, within [0, 10]): chosen, not estimated (arc-mean removal hides it).
    #[arg(long, default_value_t = 0.02)]
    pub noise_floor_m: f64,
    /// Hatch time constant T (s, within (0, 3600]) of the direct calibration `sigma_smoothed_m`
    /// and of `--check`.
    #[arg(long, default_value_t = 100.0)]
    pub smoothing_s: f64,
    /// Constellations, by RINEX letter.
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    pub systems: Vec<String>,
    /// Code/phase combination.
    #[arg(long, default_value = "iono-free", value_parser = ["iono-free", "divergence-free", "single"])]
    pub combination: String,
    /// Arcs shorter than this (s, within [0, 86400]) are dropped: their mean, which is removed,
    /// is too uncertain.
    #[arg(long, default_value_t = 900.0)]
    pub min_arc_s: f64,
    /// Largest lag of the de-correlation (s, within (0, 86400]); lags are 1, 2, 4, ... × the
    /// epoch interval.
    #[arg(long, default_value_t = 2000.0)]
    pub max_lag_s: f64,
    /// Upper bound of the Gauss-Markov τ in the fit (s, within (1, 100000]); ALGORITHM.md §4's
    /// 10⁴ s by default. `--max-tau-s 1000` (about the shortest arc used) keeps the fit from a
    /// τ the arcs cannot resolve (docs/calibration.md, ZIMM).
    #[arg(long, default_value_t = 1e4)]
    pub max_tau_s: f64,
}

/// `--check`: the restarted-filter check on the calibration data.
#[derive(clap::Args, Debug, Clone)]
pub struct CheckArgs {
    /// Check the calibrated model against the data: smoothed code-minus-carrier of filters
    /// started at every epoch against the propagated σ, per constellation, signal pair,
    /// elevation bin and filter age (the check of `validate`, on the calibration data). Exit
    /// status 1 when a judged cell under-bounds.
    #[arg(long)]
    pub check: bool,
    /// Epochs each filter of --check runs for.
    #[arg(long, default_value_t = smooth::DEFAULT_CHECK_EPOCHS)]
    pub check_epochs: u32,
    /// Arcs a cell of --check needs to be judged (at least 2).
    #[arg(long, default_value_t = smooth::MIN_JUDGED_ARCS)]
    pub check_min_arcs: u64,
}

/// The epochs a calibration uses.
#[derive(clap::Args, Debug, Clone)]
pub struct WindowArgs {
    /// Only epochs at or after this time (ISO 8601, GPST).
    #[arg(long)]
    pub from: Option<String>,
    /// Only epochs before this time (ISO 8601, GPST).
    #[arg(long)]
    pub to: Option<String>,
}

impl WindowArgs {
    /// The window of `--from` / `--to`.
    pub fn window(&self) -> anyhow::Result<Window> {
        Window::parse(self.from.as_deref(), self.to.as_deref())
    }
}

impl ModelArgs {
    /// The constellations of `--systems`.
    pub fn systems(&self) -> anyhow::Result<Vec<obs::Constellation>> {
        parse_systems(&self.systems)
    }

    /// The combination of `--combination`.
    pub fn combination(&self) -> anyhow::Result<Combination> {
        parse_combination(&self.combination)
    }

    /// The settings of the calibration of data at `interval_s`.
    pub fn config(&self, interval_s: f64) -> CalibrationConfig {
        let mut config = CalibrationConfig::new(interval_s);
        config.bin_deg = self.bin_deg;
        config.min_elevation_deg = self.elevation_mask_deg;
        config.max_lag_s = self.max_lag_s.max(interval_s);
        config.max_tau_s = self.max_tau_s;
        config.noise_floor_m = self.noise_floor_m;
        config.min_arc_s = self.min_arc_s;
        config.smoothing_s = self.smoothing_s;
        config
    }
}

impl CheckArgs {
    /// The settings of `--check` on data calibrated with `config`.
    pub fn config(&self, config: &CalibrationConfig) -> CheckConfig {
        let mut c = CheckConfig::new(config.interval_s, config.smoothing_s);
        c.max_epochs = self.check_epochs;
        c.bin_deg = config.bin_deg;
        c.min_elevation_deg = config.min_elevation_deg;
        c.min_arc_s = config.min_arc_s;
        c.min_arcs = self.check_min_arcs;
        c
    }
}

impl CalibrateArgs {
    /// Refuses a value outside its range, naming the option.
    pub fn check_ranges(&self) -> anyhow::Result<()> {
        let m = &self.model;
        for (name, v, range) in [
            ("--bin-deg", m.bin_deg, Range::above(0.0, 90.0)),
            (
                "--smoothing-s",
                m.smoothing_s,
                Range::above(0.0, MAX_SMOOTHING_S),
            ),
            (
                "--max-lag-s",
                m.max_lag_s,
                Range::above(0.0, SECONDS_PER_DAY),
            ),
            ("--max-tau-s", m.max_tau_s, Range::above(1.0, MAX_FIT_TAU_S)),
            (
                "--noise-floor-m",
                m.noise_floor_m,
                Range::closed(0.0, MAX_NOISE_FLOOR_M),
            ),
            (
                "--min-arc-s",
                m.min_arc_s,
                Range::closed(0.0, SECONDS_PER_DAY),
            ),
            (
                "--elevation-mask-deg",
                m.elevation_mask_deg,
                Range::below(0.0, 90.0),
            ),
        ] {
            check_range(name, v, range)?;
        }
        check_counts(
            ("--check-epochs", self.check.check_epochs),
            ("--check-min-arcs", self.check.check_min_arcs),
        )
    }
}

/// Refuses restarted filters of no epoch and cells judged on fewer than two arcs.
pub(crate) fn check_counts(epochs: (&str, u32), min_arcs: (&str, u64)) -> anyhow::Result<()> {
    if epochs.1 == 0 {
        bail!("{} must be at least 1", epochs.0);
    }
    if min_arcs.1 < 2 {
        bail!(
            "{} must be at least 2 (a standard error needs two arcs)",
            min_arcs.0
        );
    }
    Ok(())
}

/// `--combination`.
pub(crate) fn parse_combination(s: &str) -> anyhow::Result<Combination> {
    s.parse().map_err(|e| anyhow::anyhow!("--combination: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: CalibrateArgs,
    }

    fn parse(extra: &[&str]) -> CalibrateArgs {
        let base = ["calibrate", "--obs", "a.rnx", "--nav", "b.rnx"];
        Cli::try_parse_from(base.iter().chain(extra))
            .expect("parses")
            .args
    }

    #[test]
    fn ranges_are_refused_with_the_option_named() {
        assert!(parse(&[]).check_ranges().is_ok());
        for (opt, bad) in [
            ("--bin-deg", "0"),
            ("--max-tau-s", "1"),
            ("--noise-floor-m", "10.5"),
            ("--elevation-mask-deg", "90"),
            ("--check-epochs", "0"),
            ("--check-min-arcs", "1"),
        ] {
            let e = parse(&[opt, bad]).check_ranges().expect_err(opt);
            assert!(e.to_string().starts_with(opt), "{opt}: {e}");
        }
        assert!(parse(&["--max-tau-s", "100000"]).check_ranges().is_ok());
    }

    #[test]
    fn the_lag_reaches_at_least_one_interval_and_the_check_follows_the_model() {
        let a = parse(&["--max-lag-s", "10", "--bin-deg", "2", "--check-epochs", "7"]);
        let c = a.model.config(30.0);
        assert_eq!(c.max_lag_s, 30.0);
        assert_eq!(a.model.config(1.0).max_lag_s, 10.0);
        let k = a.check.config(&c);
        assert_eq!((k.max_epochs, k.bin_deg, k.interval_s), (7, 2.0, 30.0));
        assert_eq!(k.smoothing_s, 100.0);
    }
}
