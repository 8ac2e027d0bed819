//! The options of `validate` (everything its check depends on; the CLI adds `--out` and
//! `--plots`) and `validate` as a library call.

use std::path::PathBuf;

use smooth::{CheckConfig, RestartedCheck, DEFAULT_CHECK_EPOCHS, MIN_JUDGED_ARCS};

use crate::calibrate::{check_counts, parse_combination, pool_arcs, Orbits, SECONDS_PER_DAY};
use crate::run::{check_range, expand_inputs, parse_systems, FileKind, Range, MAX_SMOOTHING_S};

use super::Window;

/// Largest white carrier noise σ_Φ of the exact form accepted (m).
pub const MAX_SIGMA_PHASE_M: f64 = 1.0;

/// Options of `validate` that change its check.
#[derive(clap::Args, Debug, Clone)]
pub struct ValidateArgs {
    /// The calibration table to validate (JSON, docs/calibration-table.md).
    #[arg(long)]
    pub calibration: PathBuf,
    /// Observation files (RINEX 2/3/4, CRINEX, gzip), pooled; they must share one interval.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    pub obs: Vec<PathBuf>,
    /// Navigation files, for the elevations.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    pub nav: Vec<PathBuf>,
    /// Precise orbits (SP3) for the elevations instead of the broadcast ones.
    #[arg(long)]
    pub sp3: Option<PathBuf>,
    /// RINEX clock files replacing the SP3 clocks (needs --sp3).
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    pub clk: Vec<PathBuf>,
    /// Constellations, by RINEX letter (G, R, E, C, J).
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    pub systems: Vec<String>,
    /// Code/phase combination.
    #[arg(long, default_value = "iono-free", value_parser = ["iono-free", "divergence-free", "single"])]
    pub combination: String,
    /// Hatch time constant T (s, within (0, 3600]); default the table's `smoothing_s`.
    #[arg(long)]
    pub smoothing_s: Option<f64>,
    /// Epochs each restarted filter runs for (at least 1).
    #[arg(long, default_value_t = DEFAULT_CHECK_EPOCHS)]
    pub check_epochs: u32,
    /// Elevation bin width (deg), within (0, 90].
    #[arg(long, default_value_t = 5.0)]
    pub bin_deg: f64,
    /// Lower edge of the first bin (deg), within [0, 90).
    #[arg(long, default_value_t = 5.0)]
    pub elevation_mask_deg: f64,
    /// Arcs shorter than this (s, within [0, 86400]) are not used.
    #[arg(long, default_value_t = 900.0)]
    pub min_arc_s: f64,
    /// Arcs a cell needs to be judged (at least 2).
    #[arg(long, default_value_t = MIN_JUDGED_ARCS)]
    pub min_arcs: u64,
    /// Propagator form of the prediction: the engine's `simplified` (carrier noise neglected)
    /// or `exact` (with --sigma-phase-m).
    #[arg(long, default_value = "simplified", value_parser = ["simplified", "exact"])]
    pub propagator: String,
    /// White carrier noise σ_Φ of the combination (m, within [0, 1]) for the exact form.
    #[arg(long, default_value_t = 0.0)]
    pub sigma_phase_m: f64,
    /// Only epochs at or after this time (ISO 8601, GPST, e.g. 2024-01-01T12:07:30).
    #[arg(long)]
    pub from: Option<String>,
    /// Only epochs before this time (ISO 8601, GPST).
    #[arg(long)]
    pub to: Option<String>,
}

/// What `validate` found.
pub struct Validation {
    /// The check: per model, elevation bin and filter age its cells, their ratios and
    /// verdicts (`RestartedCheck::models`, `verdict_counts`).
    pub check: RestartedCheck,
    /// The first observation file's header.
    pub header: obs::ObsHeader,
}

/// `validate`'s refusal of a second interval.
const VALIDATE_REMEDY: &str = ": validate each interval separately";

impl ValidateArgs {
    /// Refuses a value outside its range, naming the option.
    pub fn check_ranges(&self) -> anyhow::Result<()> {
        for (name, v, range) in [
            ("--bin-deg", self.bin_deg, Range::above(0.0, 90.0)),
            (
                "--elevation-mask-deg",
                self.elevation_mask_deg,
                Range::below(0.0, 90.0),
            ),
            (
                "--min-arc-s",
                self.min_arc_s,
                Range::closed(0.0, SECONDS_PER_DAY),
            ),
            (
                "--sigma-phase-m",
                self.sigma_phase_m,
                Range::closed(0.0, MAX_SIGMA_PHASE_M),
            ),
        ] {
            check_range(name, v, range)?;
        }
        if let Some(t) = self.smoothing_s {
            check_range("--smoothing-s", t, Range::above(0.0, MAX_SMOOTHING_S))?;
        }
        check_counts(
            ("--check-epochs", self.check_epochs),
            ("--min-arcs", self.min_arcs),
        )
    }

    /// The settings of the check of a table with Hatch constant `table_smoothing_s` on data at
    /// `interval_s`.
    pub fn config(&self, interval_s: f64, table_smoothing_s: f64) -> anyhow::Result<CheckConfig> {
        let mut config =
            CheckConfig::new(interval_s, self.smoothing_s.unwrap_or(table_smoothing_s));
        config.max_epochs = self.check_epochs;
        config.bin_deg = self.bin_deg;
        config.min_elevation_deg = self.elevation_mask_deg;
        config.min_arc_s = self.min_arc_s;
        config.form = crate::run::parse_form(&self.propagator)?;
        config.sigma_phase_m = self.sigma_phase_m;
        config.min_arcs = self.min_arcs;
        Ok(config)
    }
}

/// `validate` as a library call: the table checked on the pooled arcs of the observation
/// files, nothing written; `on_file` gets each file's report lines as it is read.
pub fn validate(args: &ValidateArgs, on_file: impl FnMut(&str)) -> anyhow::Result<Validation> {
    args.check_ranges()?;
    crate::run::parse_form(&args.propagator)?;
    let window = Window::parse(args.from.as_deref(), args.to.as_deref())?;
    let systems = parse_systems(&args.systems)?;
    let combination = parse_combination(&args.combination)?;
    let table = crate::run::load_table(Some(&args.calibration))?;
    let obs_files = expand_inputs(&args.obs, FileKind::Observation)?;
    let orbits = Orbits::load(&args.nav, args.sp3.as_deref(), &args.clk, &systems)?;
    let pooled = pool_arcs(
        &obs_files,
        orbits.source(),
        &systems,
        combination,
        window,
        VALIDATE_REMEDY,
        on_file,
    )?;
    let interval_s = pooled.interval_s;
    if let Some(t) = table.interval_s() {
        if (t - interval_s).abs() > 1e-6 * t {
            eprintln!(
                "pvt-app: warning: {} was calibrated at {t} s, the data are at {interval_s} s: the \
                 white/Gauss-Markov split depends on the interval",
                args.calibration.display()
            );
        }
    }
    let config = args.config(interval_s, table.smoothing_s())?;
    let check = super::check_arcs_noting(&table, &pooled.arcs, config)?;
    Ok(Validation {
        check,
        header: pooled.header,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: ValidateArgs,
    }

    fn parse(extra: &[&str]) -> ValidateArgs {
        let base = [
            "validate",
            "--calibration",
            "t.json",
            "--obs",
            "a",
            "--nav",
            "b",
        ];
        Cli::try_parse_from(base.iter().chain(extra))
            .expect("parses")
            .args
    }

    #[test]
    fn ranges_are_refused_with_the_option_named() {
        assert!(parse(&[]).check_ranges().is_ok());
        for (opt, bad) in [
            ("--bin-deg", "91"),
            ("--min-arc-s", "86401"),
            ("--sigma-phase-m", "1.5"),
            ("--smoothing-s", "0"),
            ("--check-epochs", "0"),
            ("--min-arcs", "1"),
        ] {
            let e = parse(&[opt, bad]).check_ranges().expect_err(opt);
            assert!(e.to_string().starts_with(opt), "{opt}: {e}");
        }
    }

    #[test]
    fn the_table_smoothing_applies_unless_given() {
        let c = parse(&["--propagator", "exact"])
            .config(1.0, 60.0)
            .expect("valid");
        assert_eq!((c.smoothing_s, c.form), (60.0, smooth::Form::Exact));
        let c = parse(&["--smoothing-s", "30"])
            .config(1.0, 60.0)
            .expect("valid");
        assert_eq!((c.smoothing_s, c.form), (30.0, smooth::Form::Simplified));
    }
}
