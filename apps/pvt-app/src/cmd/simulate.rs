//! `pvt-app simulate`: a simulated scenario with known truth (docs/simulator.md): the options
//! read into a `sim::SimConfig`, the five files written by `sim::scenario::write_scenario`
//! under temporary names and renamed when all are complete. Deterministic: the same options
//! give byte-identical files.

use std::path::PathBuf;

use anyhow::{bail, Context};
use obs::{Epoch, TimeSystem};
use sim::scenario::{Outputs, CLOCK_FILE, ERRORS_FILE, NAV_FILE, OBS_FILE, TRUTH_FILE};
use sim::{FaultKind, SimConfig, SimFault, Simulator};

use crate::output::AtomicFile;
use crate::run::{check_range, load_table, parse_systems, Range};

/// Options of `simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (created if absent).
    #[arg(long)]
    out: PathBuf,
    /// Seed of every random draw: the same seed gives the same files.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Scenario length (s, within (0, 604800]: up to a week).
    #[arg(long, default_value_t = 3600.0)]
    duration_s: f64,
    /// Epoch spacing (s, within [0.001, 3600]), a whole number of milliseconds.
    #[arg(long, default_value_t = 1.0)]
    interval_s: f64,
    /// Constellations, by RINEX letter (G, E).
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    systems: Vec<String>,
    /// Error-model table (JSON, docs/calibration-table.md); the built-in generic table if
    /// absent. The iono-free model of each constellation sets the simulated code errors.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Antenna position `X,Y,Z` (ECEF, m, negative values as they are), within 1 km below and
    /// 10 km above the WGS-84 ellipsoid; default a TLSE-like position.
    #[arg(long, allow_hyphen_values = true)]
    station: Option<String>,
    /// First epoch (GPST, `YYYY-MM-DDTHH:MM:SS`); default 2024-06-01T00:00:00.
    #[arg(long)]
    start: Option<String>,
    /// A ramp fault `SAT:START_S:RATE_M_S` (e.g. `G05:600:0.1`): from START_S seconds after the
    /// first epoch, the satellite's code and carrier grow by RATE_M_S per second (a signal-in-
    /// space fault; `fault_m` in truth_errors.csv). Repeatable.
    #[arg(long, action = clap::ArgAction::Append, allow_hyphen_values = true)]
    fault: Vec<String>,
    /// A step fault `SAT:START_S:STEP_M` (e.g. `E11:600:20`): code and carrier jump by STEP_M.
    /// Repeatable.
    #[arg(long, action = clap::ArgAction::Append, allow_hyphen_values = true)]
    fault_step: Vec<String>,
    /// Signal-in-space error σ per constellation (m, within [0, 100]), e.g. `G=0.8,E=0.3`: per
    /// satellite a Gauss-Markov range error (code and carrier) of that σ and correlation time
    /// --sis-tau-s (`sis_m` in truth_errors.csv). Default none: the orbits and clocks are exact.
    #[arg(long, value_delimiter = ',')]
    sis_sigma: Vec<String>,
    /// Correlation time of the signal-in-space error (s, within (0, 604800]).
    #[arg(long, default_value_t = sim::DEFAULT_SIS_TAU_S)]
    sis_tau_s: f64,
}

/// Runs `simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let week_s = 7.0 * 86_400.0;
    check_range("--duration-s", args.duration_s, Range::above(0.0, week_s))?;
    check_range(
        "--interval-s",
        args.interval_s,
        Range::closed(0.001, 3600.0),
    )?;
    let mut config = SimConfig::new(args.seed);
    (config.duration_s, config.interval_s) = (args.duration_s, args.interval_s);
    config.systems = parse_systems(&args.systems).context("--systems")?;
    if let Some(s) = &args.station {
        let xyz = crate::truth::parse_xyz(s).context("--station")?;
        crate::truth::check_near_surface(xyz).context("--station")?;
        config.station_ecef_m = xyz;
    }
    if let Some(s) = &args.start {
        config.start = Epoch::parse_iso8601(s, TimeSystem::Gpst)
            .with_context(|| format!("--start: cannot read {s:?} as YYYY-MM-DDTHH:MM:SS"))?;
    }
    let ramps = args.fault.iter().map(|f| ("--fault", f, FaultKind::Ramp));
    let steps = args
        .fault_step
        .iter()
        .map(|f| ("--fault-step", f, FaultKind::Step));
    for (option, text, kind) in ramps.chain(steps) {
        let fault = SimFault::parse(option, text, kind, &config.systems, config.duration_s)?;
        config.faults.push(fault);
    }
    for item in &args.sis_sigma {
        let (system, sigma_m) = sim::parse_sis_item("--sis-sigma", item, &config.systems)?;
        let option = format!("--sis-sigma {}", system.letter());
        check_range(&option, sigma_m, Range::closed(0.0, 100.0))?;
        config.sis_sigma_m[system.index()] = sigma_m;
    }
    check_range("--sis-tau-s", args.sis_tau_s, Range::above(0.0, week_s))?;
    config.sis_tau_s = args.sis_tau_s;
    crate::output::protect(args.model.as_deref());
    let table = load_table(args.model.as_deref())?;
    let source = args.model.as_ref().map(|p| p.display().to_string());

    let dir = &args.out;
    if dir.exists() && !dir.is_dir() {
        bail!("--out {}: not a folder", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let simulator = Simulator::new(&config, &table).context("simulate")?;
    let p = |name: &str| dir.join(name).display().to_string();
    let mut out = Outputs::open(|name| AtomicFile::create(&dir.join(name)))?;
    for o in [
        &mut out.nav,
        &mut out.obs,
        &mut out.errors,
        &mut out.clock,
        &mut out.truth,
    ] {
        o.name = p(&o.name);
    }
    let source = source.as_deref().unwrap_or("built-in");
    let w = sim::scenario::write_scenario(simulator, &table, source, &mut out)?;
    // Renamed only when everything is written.
    for o in out.into_array() {
        o.writer.commit()?;
    }
    let (epochs, lines, slips, gaps) = (w.epochs, w.lines, w.slips, w.gaps);
    let [x, y, z] = config.station_ecef_m;
    eprintln!(
        "pvt-app: simulated {epochs} epochs, {lines} lines of sight, {slips} slips, {gaps} gaps: {}",
        dir.display()
    );
    let (truth, errors, clock) = (p(TRUTH_FILE), p(ERRORS_FILE), p(CLOCK_FILE));
    eprintln!("pvt-app: truth in {truth} ({errors}, {clock})");
    let (obs, nav) = (p(OBS_FILE), p(NAV_FILE));
    eprintln!("pvt-app: solve with: pvt-app solve --obs {obs} --nav {nav} --truth {x},{y},{z}");
    Ok(())
}
