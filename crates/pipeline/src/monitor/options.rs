//! The solution-affecting options of `monitor` (declared once, for the CLI and the library
//! users: same names, defaults and validation messages) and the run of them as data.

use anyhow::bail;
use pvt::monitor::{Residual, Settings, Skips, DEFAULT_K_ALARM, MIN_CLOCK_LINES};

use super::{monitor_run, nominal_interval_s, summarise, MonitorRun, Summary};
use crate::run::{check_range, Range, RunArgs, MAX_PL_FACTOR};

/// The options of `monitor` that change its residuals and statistics (the output folders,
/// plots and report options are the CLI's).
#[derive(clap::Args, Debug, Clone)]
pub struct MonitorArgs {
    /// The run options (files, signals, corrections, error model).
    #[command(flatten)]
    pub run: RunArgs,
    /// Alarm threshold K, within (0, 20]: a line of sight alarms when |residual| > K·σ.
    #[arg(long, default_value_t = DEFAULT_K_ALARM)]
    pub k_alarm: f64,
}

/// The refusal when the station position is missing.
const NO_TRUTH: &str = "monitor needs the station position: give --truth X,Y,Z or --truth-csv FILE";

impl MonitorArgs {
    /// Refuses options out of range (one line naming the option and what is valid) and a run
    /// without the station position.
    pub fn validate(&self) -> anyhow::Result<()> {
        if self.run.truth.is_none() && self.run.truth_csv.is_none() {
            bail!("{NO_TRUTH}");
        }
        check_range("--k-alarm", self.k_alarm, Range::above(0.0, MAX_PL_FACTOR))
    }
}

/// A monitor run gathered: the spilled residuals and their summary.
pub struct Monitored {
    /// The run (metadata, spilled residuals, skips, epochs; its `settings` taken out).
    pub run: MonitorRun,
    /// The residual settings (alarm threshold, mask, error models).
    pub settings: Settings,
    /// The summary of the residuals.
    pub summary: Summary,
    /// The epoch interval the correlation times use (s).
    pub interval_s: f64,
    /// The station position (ARP, ECEF, m).
    pub truth_ecef_m: [f64; 3],
}

impl MonitorRun {
    /// What the run says on the way (the run's notes, the signals per constellation, the
    /// residual and skip counts), one line each, for the caller to print.
    pub fn notes(&self, combination: &str) -> Vec<String> {
        let mut notes = self.meta.notes.clone();
        notes.extend(
            self.meta
                .signals
                .iter()
                .map(|(sys, label)| format!("{sys}: {combination} {label}")),
        );
        notes.push(format!(
            "monitor: {} residuals over {} epochs; lines without a residual: {} below the \
             mask, {} without a clock from {MIN_CLOCK_LINES} other lines, {} invalid",
            self.spilled.count,
            self.epochs,
            self.skips.below_mask,
            self.skips.no_clock,
            self.skips.invalid
        ));
        notes
    }

    /// The summary of the run of options `args`; refused when no line of sight could be
    /// monitored.
    pub fn summarise(mut self, args: &MonitorArgs) -> anyhow::Result<Monitored> {
        let Some(truth_ecef_m) = self.meta.truth_ecef_m else {
            bail!("{NO_TRUTH}");
        };
        let interval_s = nominal_interval_s(&self.meta);
        let settings = match self.settings.take() {
            Some((s, _)) if self.spilled.count > 0 => s,
            _ => bail!(
                "{}: no line of sight could be monitored ({} below the mask, {} without a clock \
                 from at least {MIN_CLOCK_LINES} other lines)",
                args.run.obs_path()?.display(),
                self.skips.below_mask,
                self.skips.no_clock
            ),
        };
        let summary = summarise(&mut self.spilled, &settings.models, interval_s)?;
        Ok(Monitored {
            run: self,
            settings,
            summary,
            interval_s,
            truth_ecef_m,
        })
    }
}

/// `monitor` as data, no file written: every residual in the order computed, the summary and
/// what the run said.
pub struct MonitorData {
    /// Every residual (line of sight and epoch).
    pub residuals: Vec<Residual>,
    /// The summary of the residuals.
    pub summary: Summary,
    /// The lines of sight without a residual, by reason.
    pub skips: Skips,
    /// Epochs of the run.
    pub epochs: usize,
    /// The epoch interval the correlation times use (s).
    pub interval_s: f64,
    /// The station position (ARP, ECEF, m).
    pub truth_ecef_m: [f64; 3],
    /// The notes of the run (what the CLI prints on stderr, without its `pvt-app: ` prefix).
    pub notes: Vec<String>,
}

/// Runs `monitor` with options `args` and returns its residuals and statistics (no file
/// written but the spill, removed when done; for the library users and the Python package).
pub fn monitor(args: &MonitorArgs) -> anyhow::Result<MonitorData> {
    args.validate()?;
    let mut residuals = Vec::new();
    let run = monitor_run(&args.run, args.k_alarm, &mut |r| {
        residuals.push(r.clone());
        Ok(())
    })?;
    let notes = run.notes(&args.run.combination);
    let done = run.summarise(args)?;
    Ok(MonitorData {
        residuals,
        summary: done.summary,
        skips: done.run.skips,
        epochs: done.run.epochs,
        interval_s: done.interval_s,
        truth_ecef_m: done.truth_ecef_m,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    /// The options as the CLI parses them.
    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        monitor: MonitorArgs,
    }

    fn parse(extra: &[&str]) -> MonitorArgs {
        let data = std::env::var("PVT_DATA_DIR").unwrap_or_else(|_| "../../../shared/data".into());
        let mut argv: Vec<String> = vec![
            "t".into(),
            "--obs".into(),
            format!("{data}/rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"),
            "--nav".into(),
            format!("{data}/rinex/BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
        ];
        argv.extend(extra.iter().map(|s| (*s).to_string()));
        Cli::try_parse_from(argv).expect("options").monitor
    }

    #[test]
    fn refuses_a_run_without_the_station_and_k_out_of_range() {
        let e = monitor(&parse(&[])).err().expect("refused").to_string();
        assert!(e.contains("--truth X,Y,Z or --truth-csv"), "{e}");
        let e = parse(&["--truth", "1,2,3", "--k-alarm", "0"]).validate();
        let e = e.err().expect("refused").to_string();
        assert!(e.contains("--k-alarm"), "{e}");
        let e = parse(&["--truth", "1,2,3", "--k-alarm", "20.5"]).validate();
        assert!(e.is_err());
        assert!(parse(&["--truth", "1,2,3", "--k-alarm", "20"])
            .validate()
            .is_ok());
    }

    /// The data function's residuals against its own summary, recounted independently: the
    /// counts, the alarms (|r| > K·σ) and the mean normalised residual per constellation.
    #[test]
    fn monitor_as_data_agrees_with_its_summary() {
        let data = std::env::var("PVT_DATA_DIR").unwrap_or_else(|_| "../../../shared/data".into());
        let truth = format!("{data}/truth/station_coordinates_at_obs_epoch.csv");
        let args = parse(&["--truth-csv", &truth, "--k-alarm", "3"]);
        let out = monitor(&args).expect("monitor");
        assert!(out.residuals.len() > 1000, "{}", out.residuals.len());
        assert!(out.epochs >= 800, "{}", out.epochs);
        assert!((out.interval_s - 1.0).abs() < 1e-9);
        // TLSE's ARP is near Toulouse: |r| of the Earth within 10 km of 6 368 km.
        let r = out.truth_ecef_m.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((r - 6.368e6).abs() < 1e4, "{r}");
        let total: usize = out
            .summary
            .per_constellation
            .iter()
            .map(|c| c.moments.count)
            .sum();
        assert_eq!(total, out.residuals.len());
        for c in &out.summary.per_constellation {
            let of: Vec<&Residual> = out
                .residuals
                .iter()
                .filter(|r| r.sat.system.letter().to_string() == c.system)
                .collect();
            assert_eq!(of.len(), c.moments.count, "{}", c.system);
            let alarms = of
                .iter()
                .filter(|r| r.residual_m.abs() > 3.0 * r.sigma_m)
                .count();
            assert_eq!(alarms, c.moments.alarms, "{}", c.system);
            assert_eq!(
                of.iter().filter(|r| r.alarm).count(),
                alarms,
                "{}",
                c.system
            );
            let mean = of.iter().map(|r| r.normalised()).sum::<f64>() / of.len() as f64;
            assert!((mean - c.moments.mean).abs() < 1e-9, "{} {mean}", c.system);
        }
        assert!(out.notes.iter().any(|n| n.starts_with("monitor: ")));
    }
}
