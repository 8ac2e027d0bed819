//! `simulate` as a library: a simulated scenario with known truth (docs/simulator.md), the
//! options ([`SimulateArgs`]) read into a [`sim::SimConfig`] and checked ([`SimulateArgs::config`]),
//! the five files written by [`sim::scenario::write_scenario`] under temporary names and
//! renamed when all are complete ([`simulate`]). Deterministic: the same options give
//! byte-identical files. Also the steps of `demo` ([`DemoArgs::steps`]).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::{Epoch, TimeSystem};
use sim::scenario::{Outputs, Written, CLOCK_FILE, ERRORS_FILE, NAV_FILE, OBS_FILE, TRUTH_FILE};
use sim::{FaultKind, SimConfig, SimFault, Simulator};

use crate::output::AtomicFile;
use crate::run::{check_range, load_table, parse_systems, Range};

/// Options of `simulate`.
#[derive(clap::Args, Debug, Clone)]
pub struct SimulateArgs {
    /// Output folder (created if absent).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of every random draw: the same seed gives the same files.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scenario length (s, within (0, 604800]: up to a week).
    #[arg(long, default_value_t = 3600.0)]
    pub duration_s: f64,
    /// Epoch spacing (s, within [0.001, 3600]), a whole number of milliseconds.
    #[arg(long, default_value_t = 1.0)]
    pub interval_s: f64,
    /// Constellations, by RINEX letter (G, E).
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    pub systems: Vec<String>,
    /// Error-model table (JSON, docs/calibration-table.md); the built-in generic table if
    /// absent. The iono-free model of each constellation sets the simulated code errors.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Antenna position `X,Y,Z` (ECEF, m, negative values as they are), within 1 km below and
    /// 10 km above the WGS-84 ellipsoid; default a TLSE-like position.
    #[arg(long, allow_hyphen_values = true)]
    pub station: Option<String>,
    /// First epoch (GPST, `YYYY-MM-DDTHH:MM:SS`); default 2024-06-01T00:00:00.
    #[arg(long)]
    pub start: Option<String>,
    /// A ramp fault `SAT:START_S:RATE_M_S` (e.g. `G05:600:0.1`): from START_S seconds after the
    /// first epoch, the satellite's code and carrier grow by RATE_M_S per second (a signal-in-
    /// space fault; `fault_m` in truth_errors.csv). Repeatable.
    #[arg(long, action = clap::ArgAction::Append, allow_hyphen_values = true)]
    pub fault: Vec<String>,
    /// A step fault `SAT:START_S:STEP_M` (e.g. `E11:600:20`): code and carrier jump by STEP_M.
    /// Repeatable.
    #[arg(long, action = clap::ArgAction::Append, allow_hyphen_values = true)]
    pub fault_step: Vec<String>,
    /// Signal-in-space error σ per constellation (m, within [0, 100]), e.g. `G=0.8,E=0.3`: per
    /// satellite a Gauss-Markov range error (code and carrier) of that σ and correlation time
    /// --sis-tau-s (`sis_m` in truth_errors.csv). Default none: the orbits and clocks are exact.
    #[arg(long, value_delimiter = ',')]
    pub sis_sigma: Vec<String>,
    /// Correlation time of the signal-in-space error (s, within (0, 604800]).
    #[arg(long, default_value_t = sim::DEFAULT_SIS_TAU_S)]
    pub sis_tau_s: f64,
}

impl SimulateArgs {
    /// The scenario of these options, each refused value named with what is valid.
    pub fn config(&self) -> anyhow::Result<SimConfig> {
        let week_s = 7.0 * 86_400.0;
        check_range("--duration-s", self.duration_s, Range::above(0.0, week_s))?;
        check_range(
            "--interval-s",
            self.interval_s,
            Range::closed(0.001, 3600.0),
        )?;
        let mut config = SimConfig::new(self.seed);
        (config.duration_s, config.interval_s) = (self.duration_s, self.interval_s);
        config.systems = parse_systems(&self.systems).context("--systems")?;
        if let Some(s) = &self.station {
            let xyz = crate::truth::parse_xyz(s).context("--station")?;
            crate::truth::check_near_surface(xyz).context("--station")?;
            config.station_ecef_m = xyz;
        }
        if let Some(s) = &self.start {
            config.start = Epoch::parse_iso8601(s, TimeSystem::Gpst)
                .with_context(|| format!("--start: cannot read {s:?} as YYYY-MM-DDTHH:MM:SS"))?;
        }
        let ramps = self.fault.iter().map(|f| ("--fault", f, FaultKind::Ramp));
        let steps = self
            .fault_step
            .iter()
            .map(|f| ("--fault-step", f, FaultKind::Step));
        for (option, text, kind) in ramps.chain(steps) {
            let fault = SimFault::parse(option, text, kind, &config.systems, config.duration_s)?;
            config.faults.push(fault);
        }
        for item in &self.sis_sigma {
            let (system, sigma_m) = sim::parse_sis_item("--sis-sigma", item, &config.systems)?;
            let option = format!("--sis-sigma {}", system.letter());
            check_range(&option, sigma_m, Range::closed(0.0, 100.0))?;
            config.sis_sigma_m[system.index()] = sigma_m;
        }
        check_range("--sis-tau-s", self.sis_tau_s, Range::above(0.0, week_s))?;
        config.sis_tau_s = self.sis_tau_s;
        Ok(config)
    }
}

/// What [`simulate`] wrote.
pub struct Simulated {
    /// The scenario.
    pub config: SimConfig,
    /// What the files hold.
    pub written: Written,
}

impl Simulated {
    /// The path of the scenario's file `name` (`sim::scenario::OBS_FILE` ...) under `dir`.
    pub fn path(dir: &Path, name: &str) -> String {
        dir.join(name).display().to_string()
    }

    /// The lines said at the end: what was written, where the truth is, how to solve it.
    pub fn report_lines(&self, dir: &Path) -> Vec<String> {
        let w = &self.written;
        let p = |name: &str| Simulated::path(dir, name);
        let [x, y, z] = self.config.station_ecef_m;
        vec![
            format!(
                "simulated {} epochs, {} lines of sight, {} slips, {} gaps: {}",
                w.epochs,
                w.lines,
                w.slips,
                w.gaps,
                dir.display()
            ),
            format!(
                "truth in {} ({}, {})",
                p(TRUTH_FILE),
                p(ERRORS_FILE),
                p(CLOCK_FILE)
            ),
            format!(
                "solve with: pvt-app solve --obs {} --nav {} --truth {x},{y},{z}",
                p(OBS_FILE),
                p(NAV_FILE)
            ),
        ]
    }
}

/// Writes the scenario of `args` into `args.out` (created if absent): the five files under
/// temporary names, renamed when all are complete.
pub fn simulate(args: &SimulateArgs) -> anyhow::Result<Simulated> {
    let config = args.config()?;
    crate::output::protect(args.model.as_deref());
    let table = load_table(args.model.as_deref())?;
    let source = args.model.as_ref().map(|p| p.display().to_string());
    let dir = &args.out;
    if dir.exists() && !dir.is_dir() {
        bail!("--out {}: not a folder", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let simulator = Simulator::new(&config, &table).context("simulate")?;
    let mut out = Outputs::open(|name| AtomicFile::create(&dir.join(name)))?;
    for o in [
        &mut out.nav,
        &mut out.obs,
        &mut out.errors,
        &mut out.clock,
        &mut out.truth,
    ] {
        o.name = Simulated::path(dir, &o.name);
    }
    let source = source.as_deref().unwrap_or("built-in");
    let written = sim::scenario::write_scenario(simulator, &table, source, &mut out)?;
    // Renamed only when everything is written.
    for o in out.into_array() {
        o.writer.commit()?;
    }
    Ok(Simulated { config, written })
}

/// Options of `demo`.
#[derive(clap::Args, Debug, Clone)]
pub struct DemoArgs {
    /// Folder for the scenario, the calibration and the report (a fresh temporary folder if
    /// absent).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Scenario length (s).
    #[arg(long, default_value_t = 3600)]
    pub duration_s: u64,
    /// Epoch spacing (s).
    #[arg(long, default_value_t = 1)]
    pub interval_s: u64,
    /// Random seed of the scenario.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// One step of `demo`: what is said, then the command line run (without the program name).
pub struct DemoStep {
    /// Said before the step.
    pub note: String,
    /// The command line.
    pub argv: Vec<String>,
}

impl DemoArgs {
    /// The demo's folder: `--out`, else a fresh one in the temporary folder.
    pub fn dir(&self) -> PathBuf {
        match &self.out {
            Some(d) => d.clone(),
            None => std::env::temp_dir().join(format!("pvt-demo-{}", std::process::id())),
        }
    }

    /// The steps in `dir`, each the command line a user would type: simulate the default
    /// station, calibrate from its raw code-minus-carrier, compare the weightings against the
    /// truth (with the simulated errors `simulate` writes beside it).
    pub fn steps(&self, dir: &Path) -> Vec<DemoStep> {
        let p = |name: &str| Simulated::path(dir, name);
        let station = sim::DEFAULT_STATION_ECEF_M
            .map(|v| format!("{v}"))
            .join(",");
        let argv = |items: &[&str]| items.iter().map(|s| s.to_string()).collect();
        let (seed, duration, interval) = (
            self.seed.to_string(),
            self.duration_s.to_string(),
            self.interval_s.to_string(),
        );
        let (obs, nav, table) = (p(OBS_FILE), p(NAV_FILE), p("calibration.json"));
        vec![
            DemoStep {
                note: format!(
                    "demo 1/3: simulating {} s at {} s (seed {}) into {}",
                    self.duration_s,
                    self.interval_s,
                    self.seed,
                    dir.display()
                ),
                argv: argv(&[
                    "simulate",
                    "--out",
                    &p(""),
                    "--seed",
                    &seed,
                    "--duration-s",
                    &duration,
                    "--interval-s",
                    &interval,
                    "--systems",
                    "G,E",
                    "--station",
                    &station,
                ]),
            },
            DemoStep {
                note: "demo 2/3: calibrating the error model from the raw code-minus-carrier"
                    .into(),
                argv: argv(&[
                    "calibrate",
                    "--obs",
                    &obs,
                    "--nav",
                    &nav,
                    "--out",
                    &table,
                    "--plots",
                    &p("calibration-plots"),
                ]),
            },
            DemoStep {
                note: "demo 3/3: solving with propagated, elevation-only and equal weighting"
                    .into(),
                argv: argv(&[
                    "compare",
                    "--obs",
                    &obs,
                    "--nav",
                    &nav,
                    "--calibration",
                    &table,
                    "--truth",
                    &station,
                    // The simulated orbits and clocks are exact and its troposphere is the
                    // solver's model.
                    "--sis-sigma",
                    "G=0,E=0",
                    "--tropo-zenith-sigma-m",
                    "0",
                    "--out",
                    &p("report"),
                    // The HTML report (report/report.html) beside report.md.
                    "--report",
                    &p("report"),
                    "--truth-errors",
                    &p(ERRORS_FILE),
                ]),
            },
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse<T: clap::Args>(argv: &[&str]) -> T {
        crate::argv::parse("simulate", argv).expect("parsed")
    }

    #[test]
    fn the_options_become_the_scenario_and_bad_values_are_named() {
        let args: SimulateArgs = parse(&[
            "--out",
            "d",
            "--seed",
            "7",
            "--duration-s",
            "600",
            "--systems",
            "E",
            "--station",
            "4627851.6,119640.4,4372993.8",
            "--start",
            "2024-01-02T03:04:05",
            "--fault",
            "E11:60:0.5",
            "--sis-sigma",
            "E=0.3",
        ]);
        let c = args.config().expect("a scenario");
        assert_eq!((c.duration_s, c.interval_s), (600.0, 1.0));
        assert_eq!(c.systems, [obs::Constellation::Galileo]);
        assert_eq!(c.faults.len(), 1);
        assert_eq!(c.sis_sigma_m[obs::Constellation::Galileo.index()], 0.3);
        let start = Epoch::parse_iso8601("2024-01-02T03:04:05", TimeSystem::Gpst).expect("a time");
        assert_eq!(c.start, start);
        let refused = |argv: &[&str]| {
            let mut all = vec!["--out", "d"];
            all.extend_from_slice(argv);
            parse::<SimulateArgs>(&all)
                .config()
                .expect_err("refused")
                .to_string()
        };
        assert!(refused(&["--duration-s", "0"]).starts_with("--duration-s"));
        assert!(refused(&["--duration-s", "700000"]).starts_with("--duration-s"));
        assert!(refused(&["--interval-s", "0.0001"]).starts_with("--interval-s"));
        assert!(refused(&["--sis-sigma", "G=101"]).starts_with("--sis-sigma G"));
        assert!(refused(&["--start", "yesterday"]).starts_with("--start"));
        // A station in space is refused (1 km below to 10 km above the ellipsoid).
        assert!(refused(&["--station", "0,0,26000000"]).starts_with("--station"));
    }

    #[test]
    fn the_demo_steps_are_simulate_calibrate_compare_on_the_same_files() {
        let args: DemoArgs = parse(&["--duration-s", "600", "--seed", "3"]);
        let dir = Path::new("/tmp/demo");
        let steps = args.steps(dir);
        let commands: Vec<&str> = steps.iter().map(|s| s.argv[0].as_str()).collect();
        assert_eq!(commands, ["simulate", "calibrate", "compare"]);
        let value = |step: &DemoStep, option: &str| {
            let i = step.argv.iter().position(|a| a == option).expect(option);
            step.argv[i + 1].clone()
        };
        assert_eq!(value(&steps[0], "--duration-s"), "600");
        assert_eq!(value(&steps[0], "--seed"), "3");
        // What simulate writes is what the others read, the truth is the simulated station.
        let obs = Simulated::path(dir, OBS_FILE);
        assert_eq!(value(&steps[1], "--obs"), obs);
        assert_eq!(value(&steps[2], "--obs"), obs);
        assert_eq!(value(&steps[1], "--out"), value(&steps[2], "--calibration"));
        assert_eq!(value(&steps[0], "--station"), value(&steps[2], "--truth"));
        assert_eq!(
            value(&steps[2], "--truth-errors"),
            Simulated::path(dir, ERRORS_FILE)
        );
        assert!(steps[0]
            .note
            .starts_with("demo 1/3: simulating 600 s at 1 s (seed 3)"));
    }
}
