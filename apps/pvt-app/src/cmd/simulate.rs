//! `pvt-app simulate`: a simulated scenario with known truth (docs/simulator.md).
//!
//! Writes `sim.obs.rnx` (RINEX 3.05 observations), `sim.nav.rnx` (RINEX 3.05 broadcast
//! ephemerides), `truth.json` (station, receiver clock, the model used, every slip and gap),
//! `truth_errors.csv` (every line of sight at every epoch: the true iono-free code error and
//! the terms of the range) and `truth_clock.csv` (receiver clock per epoch). Deterministic:
//! the same options give byte-identical files. [`write_scenario`] is the entry point for other
//! commands (`demo`).

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::nav::writer::{NavWriter, NavWriterConfig};
use obs::{Epoch, ObsWriter, TimeSystem};
use serde_json::json;
use sim::{SimConfig, Simulator, DEFAULT_STATION_ECEF_M};
use stochastic::CalibrationTable;

use crate::run::{load_table, parse_systems};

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

/// Largest fault accepted: a step of 10 km or a ramp of 100 m/s is far beyond any test's need.
const MAX_FAULT_STEP_M: f64 = 1e4;
const MAX_FAULT_RATE_M_S: f64 = 100.0;

/// Parses `SAT:START_S:VALUE` of `--fault` / `--fault-step`.
fn parse_fault(
    option: &str,
    text: &str,
    systems: &[obs::Constellation],
    duration_s: f64,
    ramp: bool,
) -> anyhow::Result<sim::SimFault> {
    let what = if ramp { "RATE_M_S" } else { "STEP_M" };
    let usage = || {
        format!(
            "{option} {text:?}: expected SAT:START_S:{what}, e.g. G05:600:{}",
            if ramp { "0.1" } else { "20" }
        )
    };
    let parts: Vec<&str> = text.split(':').collect();
    let [sat, start, value] = parts.as_slice() else {
        bail!("{}", usage());
    };
    let sat = obs::Sat::parse(sat.trim()).with_context(usage)?;
    if !systems.contains(&sat.system) {
        bail!(
            "{option} {text:?}: {} is not among the simulated constellations",
            sat.system
        );
    }
    let start_s: f64 = start
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .with_context(usage)?;
    if !(0.0..duration_s).contains(&start_s) {
        bail!("{option} {text:?}: START_S {start_s} is not within [0, {duration_s}) s");
    }
    let value: f64 = value
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .with_context(usage)?;
    let max = if ramp {
        MAX_FAULT_RATE_M_S
    } else {
        MAX_FAULT_STEP_M
    };
    if value.abs() > max {
        bail!("{option} {text:?}: {what} {value} is not within [-{max}, {max}]");
    }
    Ok(sim::SimFault {
        sat,
        start_ns: (start_s * 1e3).round() as i64 * 1_000_000,
        step_m: if ramp { 0.0 } else { value },
        rate_m_s: if ramp { value } else { 0.0 },
    })
}

/// Paths and counts of a written scenario.
#[derive(Debug, Clone)]
pub struct Written {
    /// RINEX 3.05 observation file.
    pub obs: PathBuf,
    /// RINEX 3.05 navigation file.
    pub nav: PathBuf,
    /// truth.json.
    pub truth: PathBuf,
    /// Per line of sight and epoch truth (CSV).
    pub errors_csv: PathBuf,
    /// Receiver clock per epoch (CSV).
    pub clock_csv: PathBuf,
    /// The station (ECEF, m): the `--truth` for `solve`.
    pub station_ecef_m: [f64; 3],
    /// Epochs written.
    pub epochs: u64,
    /// Lines of sight written (satellite-epochs).
    pub lines: u64,
    /// Cycle slips injected.
    pub slips: usize,
    /// Gaps injected.
    pub gaps: usize,
}

/// Runs `simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    use crate::run::{check_range, Range};
    check_range(
        "--duration-s",
        args.duration_s,
        Range::above(0.0, 7.0 * 86_400.0),
    )?;
    check_range(
        "--interval-s",
        args.interval_s,
        Range::closed(0.001, 3600.0),
    )?;
    let mut config = SimConfig::new(args.seed);
    config.duration_s = args.duration_s;
    config.interval_s = args.interval_s;
    config.systems = parse_systems(&args.systems).context("--systems")?;
    config.station_ecef_m = match &args.station {
        Some(s) => {
            let xyz = crate::truth::parse_xyz(s).context("--station")?;
            crate::truth::check_near_surface(xyz).context("--station")?;
            xyz
        }
        None => DEFAULT_STATION_ECEF_M,
    };
    if let Some(s) = &args.start {
        config.start = Epoch::parse_iso8601(s, TimeSystem::Gpst)
            .with_context(|| format!("--start: cannot read {s:?} as YYYY-MM-DDTHH:MM:SS"))?;
    }
    for f in &args.fault {
        let fault = parse_fault("--fault", f, &config.systems, config.duration_s, true)?;
        config.faults.push(fault);
    }
    for f in &args.fault_step {
        let fault = parse_fault("--fault-step", f, &config.systems, config.duration_s, false)?;
        config.faults.push(fault);
    }
    for item in &args.sis_sigma {
        let usage = || format!("--sis-sigma {item:?}: expected SYSTEM=METRES, e.g. G=0.8");
        let (k, v) = item.split_once('=').with_context(usage)?;
        let k = k.trim();
        let system = k
            .chars()
            .next()
            .filter(|_| k.len() == 1)
            .and_then(obs::Constellation::from_letter)
            .filter(|s| config.systems.contains(s))
            .with_context(|| {
                format!("--sis-sigma {item:?}: {k:?} is not among the simulated constellations")
            })?;
        let sigma_m: f64 = v.trim().parse().ok().with_context(usage)?;
        check_range(
            &format!("--sis-sigma {}", system.letter()),
            sigma_m,
            Range::closed(0.0, 100.0),
        )?;
        config.sis_sigma_m[system.index()] = sigma_m;
    }
    check_range(
        "--sis-tau-s",
        args.sis_tau_s,
        Range::above(0.0, 7.0 * 86_400.0),
    )?;
    config.sis_tau_s = args.sis_tau_s;
    crate::output::protect(args.model.as_deref());
    let table = load_table(args.model.as_deref())?;
    let source = match &args.model {
        Some(p) => p.display().to_string(),
        None => "built-in".to_string(),
    };
    let w = write_scenario(&args.out, &config, &table, &source)?;
    eprintln!(
        "pvt-app: simulated {} epochs, {} lines of sight, {} slips, {} gaps: {}",
        w.epochs,
        w.lines,
        w.slips,
        w.gaps,
        args.out.display()
    );
    eprintln!(
        "pvt-app: truth in {} ({}, {})",
        w.truth.display(),
        w.errors_csv.display(),
        w.clock_csv.display()
    );
    let [x, y, z] = w.station_ecef_m;
    eprintln!(
        "pvt-app: solve with: pvt-app solve --obs {} --nav {} --truth {x},{y},{z}",
        w.obs.display(),
        w.nav.display()
    );
    Ok(())
}

/// A file written under a temporary sibling name and renamed when complete.
struct Partial {
    tmp: PathBuf,
    path: PathBuf,
}

impl Partial {
    fn create(path: PathBuf) -> anyhow::Result<(Partial, BufWriter<File>)> {
        crate::output::check_writable(&path)?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
        let f = File::create(&tmp).with_context(|| format!("writing {}", path.display()))?;
        Ok((Partial { tmp, path }, BufWriter::new(f)))
    }

    fn commit(self, w: BufWriter<File>) -> anyhow::Result<PathBuf> {
        let f = w
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("writing {}", self.path.display()))?;
        f.sync_all()
            .with_context(|| format!("writing {}", self.path.display()))?;
        std::fs::rename(&self.tmp, &self.path)
            .with_context(|| format!("writing {}", self.path.display()))?;
        Ok(self.path.clone())
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        // After a successful rename the temporary name no longer exists.
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// Simulates `config` with the iono-free models of `table` (named `model_source` in
/// truth.json) and writes the scenario files into `dir` (created if absent).
pub fn write_scenario(
    dir: &Path,
    config: &SimConfig,
    table: &CalibrationTable,
    model_source: &str,
) -> anyhow::Result<Written> {
    if dir.exists() && !dir.is_dir() {
        bail!("--out {}: not a folder", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut sim = Simulator::new(config, table).context("simulate")?;
    let io = |p: &Path| {
        let p = p.display().to_string();
        move |e: std::io::Error| anyhow::anyhow!("writing {p}: {e}")
    };

    // Navigation.
    let nav_path = dir.join("sim.nav.rnx");
    let (nav_partial, nav_file) = Partial::create(nav_path.clone())?;
    let start = sim.config().start;
    let cal = start.calendar();
    let date = format!(
        "{:04}{:02}{:02} {:02}{:02}{:02} GPS",
        cal.year,
        cal.month,
        cal.day,
        cal.hour,
        cal.minute,
        cal.nanos_of_minute / 1_000_000_000
    );
    let mut nav_config = NavWriterConfig::default();
    nav_config.system = None;
    nav_config.program = ["pvt-app simulate".into(), "pvt".into(), date];
    nav_config.comments = vec![
        format!("simulated broadcast ephemerides, seed {}", config.seed),
        "GPS-like 24 sats a=26560 km i=55; Galileo-like 24 sats".into(),
        "a=29600 km i=56; healthy, zero group delays".into(),
    ];
    nav_config.leap_seconds = Some(18);
    let mut nav = NavWriter::new(nav_file, &nav_config).map_err(io(&nav_path))?;
    for e in sim.ephemerides() {
        nav.write_ephemeris(e).map_err(io(&nav_path))?;
    }
    let nav_file = nav.finish().map_err(io(&nav_path))?;

    // Observations, errors and clock, streamed.
    let obs_path = dir.join("sim.obs.rnx");
    let errors_path = dir.join("truth_errors.csv");
    let clock_path = dir.join("truth_clock.csv");
    let (obs_partial, obs_file) = Partial::create(obs_path.clone())?;
    let (err_partial, mut err_file) = Partial::create(errors_path.clone())?;
    let (clk_partial, mut clk_file) = Partial::create(clock_path.clone())?;
    let mut writer = ObsWriter::new(obs_file, sim.header()).map_err(io(&obs_path))?;
    err_file
        .write_all(ERRORS_HEADER.as_bytes())
        .map_err(io(&errors_path))?;
    clk_file
        .write_all(b"time_gpst,receiver_clock_gps_s,receiver_clock_galileo_s\n")
        .map_err(io(&clock_path))?;
    let galileo_bias_s = sim.receiver_clock().galileo_bias_s;
    let (mut epochs, mut lines) = (0u64, 0u64);
    let mut text = String::with_capacity(8192);
    for e in sim.by_ref() {
        writer.write_epoch(&e.obs).map_err(io(&obs_path))?;
        let time = e.truth.time.iso8601();
        text.clear();
        for l in &e.truth.lines {
            let p = &l.params;
            let _ = writeln!(
                text,
                "{time},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.4},{:.15e},{:.4},{:.4},{:.4},{:.4},{},{},{:.6},{:.6},{:.3},{:.6},{:.4},{:.4}",
                l.sat,
                l.elevation_rad.to_degrees(),
                l.azimuth_rad.to_degrees(),
                l.code_error_m,
                l.code_errors_m[0],
                l.code_errors_m[1],
                l.phase_errors_m[0],
                l.phase_errors_m[1],
                l.geometric_range_m,
                l.sat_clock_s,
                l.receiver_clock_m,
                l.troposphere_m,
                l.iono_first_m,
                l.clean_range_m,
                l.ambiguities_cycles[0],
                l.ambiguities_cycles[1],
                p.sigma_wn_m(),
                p.sigma_gm_m(),
                p.tau_s(),
                p.sigma_nf_m(),
                l.fault_m,
                l.sis_m,
            );
        }
        err_file
            .write_all(text.as_bytes())
            .map_err(io(&errors_path))?;
        let clk = e.truth.receiver_clock_s;
        writeln!(clk_file, "{time},{clk:.15e},{:.15e}", clk + galileo_bias_s)
            .map_err(io(&clock_path))?;
        epochs += 1;
        lines += e.truth.lines.len() as u64;
    }
    let obs_file = writer.finish().map_err(io(&obs_path))?;

    // truth.json.
    let truth_path = dir.join("truth.json");
    let truth = truth_json(&sim, config, table, model_source, epochs, lines);
    let text = serde_json::to_string_pretty(&truth).context("truth.json")?;
    let (truth_partial, mut truth_file) = Partial::create(truth_path.clone())?;
    truth_file
        .write_all(text.as_bytes())
        .and_then(|()| truth_file.write_all(b"\n"))
        .map_err(io(&truth_path))?;

    // Rename only when everything is written.
    let nav = nav_partial.commit(nav_file)?;
    let obs = obs_partial.commit(obs_file)?;
    let errors_csv = err_partial.commit(err_file)?;
    let clock_csv = clk_partial.commit(clk_file)?;
    let truth = truth_partial.commit(truth_file)?;
    Ok(Written {
        obs,
        nav,
        truth,
        errors_csv,
        clock_csv,
        station_ecef_m: config.station_ecef_m,
        epochs,
        lines,
        slips: sim.slips().len(),
        gaps: sim.gaps().len(),
    })
}

/// Columns of truth_errors.csv (described in truth.json and docs/simulator.md).
pub const ERRORS_HEADER: &str = "time_gpst,sat,elevation_deg,azimuth_deg,code_error_m,\
code_error_1_m,code_error_2_m,phase_error_1_m,phase_error_2_m,geometric_range_m,sat_clock_s,\
receiver_clock_m,troposphere_m,iono_1_m,clean_range_m,ambiguity_1_cycles,ambiguity_2_cycles,\
sigma_wn_m,sigma_gm_m,tau_s,sigma_nf_m,fault_m,sis_m\n";

fn truth_json(
    sim: &Simulator,
    config: &SimConfig,
    table: &CalibrationTable,
    model_source: &str,
    epochs: u64,
    lines: u64,
) -> serde_json::Value {
    let c = sim.config();
    let clock = sim.receiver_clock();
    let signals: Vec<serde_json::Value> = sim
        .signals()
        .iter()
        .map(|s| {
            json!({
                "system": s.system.letter().to_string(),
                "codes": s.codes,
                "iono_free_pair": s.label,
                "frequencies_hz": s.frequencies_hz,
                "model_key": s.model.key().to_string(),
                "iono_free_noise_factor": s.iono_free_factor(),
            })
        })
        .collect();
    let slips: Vec<serde_json::Value> = sim
        .slips()
        .iter()
        .map(|s| {
            json!({
                "sat": s.sat.to_string(),
                "time_gpst": s.time.iso8601(),
                "cycles": s.cycles,
                "lli": s.lli,
            })
        })
        .collect();
    let gaps: Vec<serde_json::Value> = sim
        .gaps()
        .iter()
        .map(|g| {
            json!({
                "sat": g.sat.to_string(),
                "first_missing_gpst": g.first_missing.iso8601(),
                "last_missing_gpst": g.last_missing.iso8601(),
                "epochs": g.epochs,
            })
        })
        .collect();
    let last = c
        .start
        .add_ns((sim.epoch_count() as i64 - 1) * (c.interval_s * 1e9).round() as i64);
    json!({
        "format": "pvt-sim-truth/1",
        "seed": config.seed,
        "start_gpst": c.start.iso8601(),
        "last_epoch_gpst": last.iso8601(),
        "interval_s": c.interval_s,
        "epochs": epochs,
        "lines_of_sight": lines,
        "station_ecef_m": c.station_ecef_m,
        "antenna_delta_hen_m": [0.0, 0.0, 0.0],
        "elevation_mask_deg": c.elevation_mask_deg,
        "files": {
            "observations": "sim.obs.rnx",
            "navigation": "sim.nav.rnx",
            "errors": "truth_errors.csv",
            "receiver_clock": "truth_clock.csv",
        },
        "receiver_clock": {
            "model": "dt_r = bias + drift (t - start) + random walk; Galileo adds a constant bias",
            "bias_s": clock.bias_s,
            "drift_s_per_s": clock.drift_s_per_s,
            "random_walk_s_per_sqrt_s": clock.random_walk_s_per_sqrt_s,
            "galileo_minus_gps_s": clock.galileo_bias_s,
        },
        "signals": signals,
        "model_source": model_source,
        "model": stochastic::format::TableFile::from(table),
        "code_errors": "per frequency: 3-component model with the iono-free parameters divided by \
            iono_free_noise_factor (same tau), independent draws; code_error_m is the error of the \
            iono-free pseudorange (gamma P1 - P2)/(gamma - 1) and follows the iono-free model exactly",
        "carrier_sigma_m": c.carrier_sigma_m,
        "troposphere": "pvt::corrections::troposphere_delay_m (Saastamoinen, standard atmosphere, \
            DO-229 mapping), at the elevation of the Earth-rotated satellite position",
        "ionosphere": {
            "model": "single layer, VTEC = s (4 + 16 (1 + cos(2 pi (h_local - 14)/24))/2 \
                (0.55 + 0.45 cos lat_ipp)) TECU, thin-shell obliquity; code +I, phase -I, (f1/f)^2",
            "layer_height_m": sim::IONO_LAYER_HEIGHT_M,
            "vtec_scale": sim.iono_scale(),
        },
        "orbits": "broadcast ephemerides are exact; zero group delays; signal-in-space error: \
            per satellite a Gauss-Markov range error (code and carrier) of sis_sigma_m and \
            sis_tau_s (sis_m in truth_errors.csv)",
        "sis_sigma_m": c.systems.iter().map(|s| (s.letter().to_string(), json!(c.sis_sigma_m[s.index()]))).collect::<serde_json::Map<_, _>>(),
        "sis_tau_s": c.sis_tau_s,
        "slips": slips,
        "gaps": gaps,
        "faults": c.faults.iter().map(|f| json!({
            "sat": f.sat.to_string(),
            "start_gpst": c.start.add_ns(f.start_ns).iso8601(),
            "step_m": f.step_m,
            "rate_m_s": f.rate_m_s,
        })).collect::<Vec<_>>(),
    })
}
