//! A simulated scenario with known truth: broadcast ephemerides of a GPS-like and a
//! Galileo-like constellation, dual-frequency code and carrier observations of one static
//! receiver, and the truth of every line of sight at every epoch. Pure: no I/O; the CLI
//! (`pvt-app simulate`) writes what this produces (docs/simulator.md).
//!
//! What goes into each observation (first frequency f1, second f2, γ = (f1/f2)²):
//!
//! ```text
//! P_f = ρ + c (dt_r + isb_sys - dt_s) + T + I1 (f1/f)² + ε_f
//! L_f = [ρ + c (dt_r + isb_sys - dt_s) + T - I1 (f1/f)² + η_f] / λ_f + N_f     (cycles)
//! ```
//!
//! - ρ: geometric range from the broadcast ephemeris, with the light time solved exactly and
//!   the transmit-time position rotated by Ω̇e τ into the reception frame (as `lsq::solve`).
//! - dt_s: broadcast clock with the relativistic term, of the record the engine would select
//!   (iono-free signals; Galileo F/NAV); group delays are zero. The orbits and clocks are
//!   exact; a signal-in-space error is added only with [`SimConfig::sis_sigma_m`]: per
//!   satellite a first-order Gauss-Markov range error of that σ and correlation time
//!   [`SimConfig::sis_tau_s`] (stationary from the first epoch, stepped every epoch whether the
//!   satellite is in view or not), on code and carrier alike ([`LosTruth::sis_m`]).
//! - dt_r: receiver clock (bias + drift + random walk) and a constant Galileo inter-system
//!   bias; the epoch time tags are the receiver's clock readings.
//! - T: the troposphere of [`pvt::corrections::troposphere_delay_m`] (the solver removes it
//!   exactly). I1: first-order ionosphere of a smooth single-layer VTEC model (350 km, diurnal
//!   cosine), code +, phase -, scaled by (f1/f)²: the iono-free combinations are free of it.
//! - ε_f: the three-component error of ALGORITHM.md §2 per line of sight and frequency, with
//!   the parameters of the table's iono-free model divided by the iono-free noise factor
//!   sqrt(γ² + 1)/(γ - 1), the same Gauss-Markov τ and independent draws on both frequencies:
//!   the iono-free error (γ ε_1 - ε_2)/(γ - 1) then follows the iono-free model *exactly*
//!   (white σ_WN n, Gauss-Markov σ_GM g with the same a = exp(-dt/τ(e)), floor σ_NF). That
//!   iono-free error is [`LosTruth::code_error_m`]. The floor is drawn once per pass.
//! - η_f: white carrier noise; N_f: a random integer ambiguity per pass, changed by the
//!   injected cycle slips ([`SlipEvent`], LLI set on half of them); [`GapEvent`]s remove one
//!   satellite for a few epochs (the noise processes run on through the gap).
//!
//! Values are rounded to the RINEX resolution (1 mm, 0.001 cycle) in memory, so the epochs
//! are what a reader of the written file gets. Determinism: ChaCha8 streams per satellite
//! (seeded by `seed`), no hash-map order; the same seed gives the same numbers on the same
//! platform; across platforms the libm transcendental functions may differ in the last bit,
//! which can move a value across a rounding boundary (rare: ~1e-6 per value).
//!
//! ```
//! use sim::{SimConfig, Simulator};
//! let table = stochastic::CalibrationTable::builtin_default();
//! let mut config = SimConfig::new(7);
//! config.duration_s = 10.0;
//! let mut sim = Simulator::new(&config, &table)?;
//! let header = sim.header().clone();
//! let epochs: Vec<_> = sim.by_ref().collect();
//! assert_eq!(epochs.len(), 10);
//! assert!(epochs[0].obs.len() >= 10); // GPS + Galileo above the horizon
//! assert_eq!(epochs[0].obs.len(), epochs[0].truth.lines.len());
//! assert_eq!(header.codes(obs::Constellation::Gps).len(), 4);
//! # Ok::<(), sim::SimError>(())
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod constellation;
mod error;
mod parse;
pub mod scenario;

use std::f64::consts::PI;

use obs::nav::Ephemeris;
use obs::time::NS_PER_S;
use obs::Epoch;
use obs::{Constellation, EpochFlag, Obs, ObsCode, ObsEpoch, ObsHeader, Sat, TimeSystem};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use stochastic::{CalibratedModel, CalibrationTable, Combination, ErrorModel, ModelParams};

pub use constellation::{
    broadcast_ephemerides, orbits, OrbitDef, GALILEO_FNAV_DATA_SOURCE, GALILEO_INAV_DATA_SOURCE,
    GALILEO_SEMI_MAJOR_AXIS_M, GALILEO_TOE_SPACING_S, GPS_SEMI_MAJOR_AXIS_M, GPS_TOE_SPACING_S,
};
pub use error::{FaultKind, SimError};
pub use parse::{parse_sis_item, MAX_FAULT_RATE_M_S, MAX_FAULT_STEP_M};

use pvt::constants::{C_M_PER_S, OMEGA_E_GPS_RAD_PER_S};
use pvt::corrections::{earth_rotation, troposphere_delay_m};
use pvt::geodesy::{ecef_to_geodetic, enu_rotation, Geodetic};
use pvt::{Band, Signals};
use pvt::{EphemerisStore, Selection};

/// Default station: a TLSE-like position (Toulouse), ECEF (m).
pub const DEFAULT_STATION_ECEF_M: [f64; 3] = [4_627_851.6, 119_640.4, 4_372_993.8];
/// Default white carrier noise per frequency (m).
pub const DEFAULT_CARRIER_SIGMA_M: f64 = 0.002;
/// Default number of cycle slips per hour of scenario.
pub const DEFAULT_SLIPS_PER_HOUR: f64 = 6.0;
/// Default number of data gaps per hour of scenario.
pub const DEFAULT_GAPS_PER_HOUR: f64 = 4.0;
/// Height of the single ionospheric layer (m).
pub const IONO_LAYER_HEIGHT_M: f64 = 350_000.0;
/// Gap lengths used in turn (s): two shorter than the default 40 s reset limit, two longer.
pub const GAP_LENGTHS_S: [f64; 4] = [5.0, 20.0, 60.0, 150.0];
/// Slip sizes (cycles on the first, second frequency) used in turn; each moves the
/// geometry-free phase by more than 0.15 m.
pub const SLIP_CYCLES: [[i64; 2]; 6] = [[1, 0], [0, 1], [-2, 3], [3, 1], [10, -7], [-4, -4]];
/// Earth radius of the ionospheric thin-shell geometry (m).
const EARTH_RADIUS_M: f64 = 6_371_000.0;
/// 40.3 × 10¹⁶: first-order ionospheric delay (m) per TECU at 1 Hz² (I = 40.3 TEC / f²).
const IONO_M_HZ2_PER_TECU: f64 = 40.3e16;

/// Settings of a simulated scenario. [`SimConfig::new`] gives the defaults.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SimConfig {
    /// Seed of every random draw.
    pub seed: u64,
    /// First epoch (GPST receiver time).
    pub start: Epoch,
    /// Length (s): epochs at start + k·interval for k = 0 .. round(duration/interval) - 1.
    pub duration_s: f64,
    /// Epoch spacing (s), a whole number of milliseconds.
    pub interval_s: f64,
    /// Constellations: GPS and/or Galileo.
    pub systems: Vec<Constellation>,
    /// Antenna position (ECEF, m): the conventional (tide-free) position, the truth.
    pub station_ecef_m: [f64; 3],
    /// Whether the antenna moves with the solid Earth tide (`pvt::tides`, up to ±0.3 m), as a
    /// real one does; the ranges are simulated to the displaced antenna (default on, as the
    /// engine's correction).
    pub solid_tide: bool,
    /// Observations only above this elevation (deg).
    pub elevation_mask_deg: f64,
    /// White carrier noise per frequency (m).
    pub carrier_sigma_m: f64,
    /// Cycle slips per hour (rounded to a count; at least one when > 0 and the scenario is
    /// 5 min or longer).
    pub slips_per_hour: f64,
    /// Data gaps per hour (same rounding).
    pub gaps_per_hour: f64,
    /// Signal-in-space faults injected (a step or ramp on one satellite's range, code and
    /// carrier alike): what fault detection and the fault-mode protection levels must handle.
    pub faults: Vec<SimFault>,
    /// Signal-in-space error σ per constellation (m, index [`Constellation::index`]; 0: none,
    /// the default): a known σ_SIS for `solve --estimate-sis` to recover.
    pub sis_sigma_m: [f64; 7],
    /// Correlation time of the signal-in-space error (s); default [`DEFAULT_SIS_TAU_S`].
    pub sis_tau_s: f64,
}

/// Default correlation time of the simulated signal-in-space error (s): broadcast orbit and
/// clock errors change over hours (new ephemerides every 2 h for GPS).
pub const DEFAULT_SIS_TAU_S: f64 = 3600.0;
/// Stream numbers of the signal-in-space error generators: this plus the satellite's stream.
const STREAM_SIS_BASE: u64 = 20_000;

/// A range fault on one satellite from `start_ns` (since the scenario's first epoch) on: the
/// same error on code and carrier of both frequencies (a satellite clock or orbit fault, which
/// carrier smoothing and code-minus-carrier tests cannot see).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimFault {
    /// The faulty satellite.
    pub sat: Sat,
    /// Onset, ns after the first epoch.
    pub start_ns: i64,
    /// Step at the onset (m).
    pub step_m: f64,
    /// Ramp rate from the onset (m/s).
    pub rate_m_s: f64,
}

impl SimFault {
    /// The range error (m) at `since_start_ns` after the first epoch.
    pub fn error_m(&self, since_start_ns: i64) -> f64 {
        if since_start_ns < self.start_ns {
            return 0.0;
        }
        self.step_m + self.rate_m_s * (since_start_ns - self.start_ns) as f64 * 1e-9
    }
}

impl SimConfig {
    /// Defaults: 1 h at 1 s from 2024-06-01T00:00:00 GPST, GPS + Galileo, the TLSE-like
    /// station, mask 0°, 2 mm carrier noise, 6 slips and 4 gaps per hour.
    pub fn new(seed: u64) -> SimConfig {
        SimConfig {
            seed,
            start: Epoch::from_ns(default_start_ns(), TimeSystem::Gpst),
            duration_s: 3600.0,
            interval_s: 1.0,
            systems: vec![Constellation::Gps, Constellation::Galileo],
            station_ecef_m: DEFAULT_STATION_ECEF_M,
            solid_tide: pvt::tides::DEFAULT_SOLID_TIDE,
            elevation_mask_deg: 0.0,
            carrier_sigma_m: DEFAULT_CARRIER_SIGMA_M,
            slips_per_hour: DEFAULT_SLIPS_PER_HOUR,
            gaps_per_hour: DEFAULT_GAPS_PER_HOUR,
            faults: Vec::new(),
            sis_sigma_m: [0.0; 7],
            sis_tau_s: DEFAULT_SIS_TAU_S,
        }
    }
}

/// 2024-06-01T00:00:00 GPST in ns since the GPS epoch (GPS week 2316, Saturday).
fn default_start_ns() -> i64 {
    // 2024-06-01 is 16 218 days after 1980-01-06.
    16_218 * 86_400 * NS_PER_S
}

/// A cycle slip injected into the carrier phases of one satellite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipEvent {
    /// The satellite.
    pub sat: Sat,
    /// First epoch with the new ambiguities.
    pub time: Epoch,
    /// Cycles added on the first and second frequency.
    pub cycles: [i64; 2],
    /// Whether the loss-of-lock indicator is set on both phases at that epoch.
    pub lli: bool,
}

/// Epochs removed for one satellite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapEvent {
    /// The satellite.
    pub sat: Sat,
    /// First missing epoch.
    pub first_missing: Epoch,
    /// Last missing epoch.
    pub last_missing: Epoch,
    /// Number of missing epochs.
    pub epochs: u32,
}

/// The receiver clock model: dt_r(t) = bias + drift (t - start) + random walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReceiverClock {
    /// Offset at the first epoch (s).
    pub bias_s: f64,
    /// Drift (s/s).
    pub drift_s_per_s: f64,
    /// Random-walk density (s/√s).
    pub random_walk_s_per_sqrt_s: f64,
    /// Galileo receiver clock minus GPS receiver clock (s), constant.
    pub galileo_bias_s: f64,
}

/// The truth of one line of sight at one written epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LosTruth {
    /// The satellite.
    pub sat: Sat,
    /// Elevation (rad) of the transmit-time position seen from the station (as the engine).
    pub elevation_rad: f64,
    /// Azimuth (rad, 0..2π from north through east).
    pub azimuth_rad: f64,
    /// Geometric range with light time and Earth rotation (m).
    pub geometric_range_m: f64,
    /// Satellite clock with the relativistic term (s), as `pvt` computes it.
    pub sat_clock_s: f64,
    /// Receiver clock of the satellite's constellation, c (dt_r + isb) (m).
    pub receiver_clock_m: f64,
    /// Troposphere delay (m).
    pub troposphere_m: f64,
    /// First-order ionospheric code delay on the first frequency (m).
    pub iono_first_m: f64,
    /// Noise-free iono-free pseudorange ρ + c (dt_r + isb - dt_s) + T (m): the iono-free code
    /// minus [`LosTruth::code_error_m`], and the iono-free phase without ambiguity and noise.
    pub clean_range_m: f64,
    /// Error of the iono-free pseudorange (γ P1 - P2)/(γ - 1) (m), before the 1 mm rounding.
    pub code_error_m: f64,
    /// Errors of the two codes (m).
    pub code_errors_m: [f64; 2],
    /// Carrier noise of the two phases (m).
    pub phase_errors_m: [f64; 2],
    /// Integer ambiguities of the two phases (cycles), slips included.
    pub ambiguities_cycles: [i64; 2],
    /// Model parameters of the iono-free error at this epoch.
    pub params: ModelParams,
    /// Injected fault on this range at this epoch ([`SimFault`], m; 0 without one).
    pub fault_m: f64,
    /// Signal-in-space error on this range at this epoch ([`SimConfig::sis_sigma_m`], m).
    pub sis_m: f64,
}

/// The truth of one epoch.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct EpochTruth {
    /// Epoch (receiver clock reading, GPST).
    pub time: Epoch,
    /// Receiver clock offset dt_r (s) (GPS; Galileo adds [`ReceiverClock::galileo_bias_s`]).
    pub receiver_clock_s: f64,
    /// One line per satellite written, in the order of the observation record.
    pub lines: Vec<LosTruth>,
}

/// One simulated epoch: the record and its truth.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SimEpoch {
    /// The observation record (values rounded as RINEX writes them).
    pub obs: ObsEpoch,
    /// Its truth.
    pub truth: EpochTruth,
}

/// The signals of one simulated constellation.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemSignals {
    /// The constellation.
    pub system: Constellation,
    /// Codes and phases in record order (`C1C L1C C2W L2W`, `C1C L1C C5Q L5Q`).
    pub codes: [&'static str; 4],
    /// The iono-free pair label used to find the model (`C1C+C2W`, `C1C+C5Q`).
    pub label: &'static str,
    /// First and second frequency (Hz).
    pub frequencies_hz: [f64; 2],
    /// The iono-free model the errors follow (from the table).
    pub model: CalibratedModel,
}

impl SystemSignals {
    fn gamma(&self) -> f64 {
        (self.frequencies_hz[0] / self.frequencies_hz[1]).powi(2)
    }

    /// Noise factor sqrt(γ² + 1)/(γ - 1) of the iono-free code: per-frequency parameters are
    /// the iono-free ones divided by it.
    pub fn iono_free_factor(&self) -> f64 {
        let g = self.gamma();
        (g * g + 1.0).sqrt() / (g - 1.0)
    }

    fn signals(&self) -> Signals {
        match self.system {
            Constellation::Galileo => Signals::pair(Band::E1, Band::E5a),
            _ => Signals::pair(Band::L1, Band::L2),
        }
    }
}

fn signals_of(system: Constellation, table: &CalibrationTable) -> Result<SystemSignals, SimError> {
    let (codes, label, f2) = match system {
        Constellation::Gps => (["C1C", "L1C", "C2W", "L2W"], "C1C+C2W", Band::L2),
        Constellation::Galileo => (["C1C", "L1C", "C5Q", "L5Q"], "C1C+C5Q", Band::E5a),
        other => {
            return Err(SimError::NotSimulated {
                system: other.letter(),
            })
        }
    };
    let model = table
        .model_or_fallback(system.letter(), label, Combination::IonoFree)
        .ok_or(SimError::NoModel {
            system: system.letter(),
            signals: label,
        })?
        .clone();
    Ok(SystemSignals {
        system,
        codes,
        label,
        frequencies_hz: [Band::L1.frequency_hz(), f2.frequency_hz()],
        model,
    })
}

/// State of one satellite's pass (above the mask).
#[derive(Debug, Clone, Copy)]
struct Pass {
    /// Unit Gauss-Markov states per frequency.
    g: [f64; 2],
    /// Unit noise-floor draws per frequency.
    nf: [f64; 2],
    /// Ambiguities (cycles).
    amb: [i64; 2],
}

#[derive(Debug, Clone)]
struct SatSim {
    sat: Sat,
    plan: usize,
    rng: ChaCha8Rng,
    pass: Option<Pass>,
    tau_s: f64,
    /// Signal-in-space error generator and its current value (m).
    sis_rng: ChaCha8Rng,
    sis_m: f64,
}

/// Geometry of one line of sight at one epoch.
struct Geometry {
    range_m: f64,
    clock_s: f64,
    el_rad: f64,
    az_rad: f64,
    el_rotated_rad: f64,
}

/// The simulator: built from a [`SimConfig`] and an error-model table, it yields one
/// [`SimEpoch`] per epoch (an iterator; memory does not grow with the scenario length).
pub struct Simulator {
    config: SimConfig,
    header: ObsHeader,
    ephemerides: Vec<Ephemeris>,
    store: EphemerisStore,
    plans: Vec<SystemSignals>,
    sats: Vec<SatSim>,
    slips: Vec<SlipEvent>,
    gaps: Vec<GapEvent>,
    clock: ReceiverClock,
    clock_rng: ChaCha8Rng,
    clock_walk_s: f64,
    iono_scale: f64,
    station: Geodetic,
    enu: [[f64; 3]; 3],
    interval_ns: i64,
    n_epochs: u64,
    k: u64,
}

/// Stream numbers of the ChaCha8 generators (satellites use 1 + their index in
/// [`Constellation::ALL`] × 100 + PRN).
const STREAM_EVENTS: u64 = 10_001;
const STREAM_CLOCK: u64 = 10_002;

fn stream_of(sat: Sat) -> u64 {
    1 + sat.system.index() as u64 * 100 + u64::from(sat.prn)
}

fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

fn normal(r: &mut ChaCha8Rng) -> f64 {
    r.sample(StandardNormal)
}

/// Rounds to the 3 decimals of RINEX `F14.3` (exactly what a reader gets back).
fn rinex3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

impl Simulator {
    /// Validates the settings, builds the ephemerides, finds the models in `table` (the
    /// iono-free model of each constellation, as the engine does) and plans the slips and gaps.
    pub fn new(config: &SimConfig, table: &CalibrationTable) -> Result<Simulator, SimError> {
        let c = config;
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !ok(c.duration_s) || !ok(c.interval_s) {
            return Err(SimError::Length {
                duration_s: c.duration_s,
                interval_s: c.interval_s,
            });
        }
        let interval_ms = (c.interval_s * 1000.0).round();
        if (interval_ms - c.interval_s * 1000.0).abs() > 1e-6 || interval_ms < 1.0 {
            return Err(SimError::Interval {
                interval_s: c.interval_s,
            });
        }
        let interval_ns = interval_ms as i64 * 1_000_000;
        let n_epochs = (c.duration_s / c.interval_s).round().max(1.0);
        if n_epochs > 1e8 {
            return Err(SimError::TooManyEpochs { epochs: n_epochs });
        }
        let n_epochs = n_epochs as u64;
        if c.systems.is_empty() {
            return Err(SimError::NoConstellation);
        }
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        let mask_ok =
            c.elevation_mask_deg.is_finite() && (-5.0..90.0).contains(&c.elevation_mask_deg);
        if !(c
            .sis_sigma_m
            .iter()
            .all(|v| v.is_finite() && (0.0..=100.0).contains(v))
            && c.sis_tau_s.is_finite()
            && c.sis_tau_s > 0.0)
        {
            return Err(SimError::SisSetting);
        }
        if !(non_negative(c.carrier_sigma_m)
            && non_negative(c.slips_per_hour)
            && non_negative(c.gaps_per_hour)
            && mask_ok)
        {
            return Err(SimError::NoiseSetting);
        }
        let r = c.station_ecef_m.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(6.0e6..7.0e6).contains(&r) {
            return Err(SimError::Station {
                station_ecef_m: c.station_ecef_m,
            });
        }
        let start = c.start.to_system(TimeSystem::Gpst);
        if start.ns() % 1_000_000 != 0 {
            return Err(SimError::Start);
        }
        let mut plans = Vec::new();
        for system in Constellation::ALL {
            if c.systems.contains(&system) {
                plans.push(signals_of(system, table)?);
            }
        }
        if let Some(s) = c
            .systems
            .iter()
            .find(|s| !plans.iter().any(|p| p.system == **s))
        {
            return Err(SimError::NotSimulated { system: s.letter() });
        }
        let systems: Vec<Constellation> = plans.iter().map(|p| p.system).collect();
        let last = start.add_ns((n_epochs as i64 - 1) * interval_ns);
        let ephemerides = broadcast_ephemerides(&systems, start, last);
        let mut store = EphemerisStore::new();
        store.extend(ephemerides.iter());
        let station = ecef_to_geodetic(c.station_ecef_m);
        let enu = enu_rotation(station.lat_rad, station.lon_rad);
        let mut sats = Vec::new();
        for (i, p) in plans.iter().enumerate() {
            for def in orbits(p.system) {
                let mut sis_rng = rng(c.seed, STREAM_SIS_BASE + stream_of(def.sat));
                let sis_m = c.sis_sigma_m[def.sat.system.index()] * normal(&mut sis_rng);
                sats.push(SatSim {
                    sat: def.sat,
                    plan: i,
                    rng: rng(c.seed, stream_of(def.sat)),
                    pass: None,
                    tau_s: 0.075,
                    sis_rng,
                    sis_m,
                });
            }
        }
        let mut clock_rng = rng(c.seed, STREAM_CLOCK);
        let clock = ReceiverClock {
            bias_s: clock_rng.gen_range(-1.0e-4..1.0e-4),
            drift_s_per_s: clock_rng.gen_range(-2.0e-9..2.0e-9),
            random_walk_s_per_sqrt_s: 1.0e-11,
            galileo_bias_s: clock_rng.gen_range(-30.0e-9..30.0e-9),
        };
        let iono_scale = clock_rng.gen_range(0.5..1.5);
        let header = build_header(c, &plans, start, last, interval_ns);
        let mut sim = Simulator {
            config: SimConfig { start, ..c.clone() },
            header,
            ephemerides,
            store,
            plans,
            sats,
            slips: Vec::new(),
            gaps: Vec::new(),
            clock,
            clock_rng,
            clock_walk_s: 0.0,
            iono_scale,
            station,
            enu,
            interval_ns,
            n_epochs,
            k: 0,
        };
        sim.plan_events();
        Ok(sim)
    }

    /// The settings (start in GPST).
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The observation header (RINEX 3.05, GPST, codes per constellation, station as approx
    /// position, antenna delta 0).
    pub fn header(&self) -> &ObsHeader {
        &self.header
    }

    /// The broadcast ephemerides the observations were made from (rounded to the RINEX field,
    /// so writing and reading them back gives the same records).
    pub fn ephemerides(&self) -> &[Ephemeris] {
        &self.ephemerides
    }

    /// The ephemerides as a store (the orbits the truth uses).
    pub fn store(&self) -> &EphemerisStore {
        &self.store
    }

    /// The signals and error models per constellation.
    pub fn signals(&self) -> &[SystemSignals] {
        &self.plans
    }

    /// The injected cycle slips, by time.
    pub fn slips(&self) -> &[SlipEvent] {
        &self.slips
    }

    /// The injected data gaps, by time.
    pub fn gaps(&self) -> &[GapEvent] {
        &self.gaps
    }

    /// The receiver clock model.
    pub fn receiver_clock(&self) -> ReceiverClock {
        self.clock
    }

    /// The ionosphere scale of this seed (VTEC multiplier, 0.5-1.5).
    pub fn iono_scale(&self) -> f64 {
        self.iono_scale
    }

    /// Number of epochs the simulator yields in all.
    pub fn epoch_count(&self) -> u64 {
        self.n_epochs
    }

    fn epoch_time(&self, k: u64) -> Epoch {
        self.config.start.add_ns(k as i64 * self.interval_ns)
    }

    /// Elevation (rad) of `sat` at `t` without light time: for planning only.
    fn rough_elevation(&self, sat: Sat, plan: usize, t: Epoch) -> Option<f64> {
        let sel = Selection {
            signals: Some(self.plans[plan].signals()),
            allow_unhealthy: false,
        };
        let s = self.store.state(sat, t, sel).ok()?;
        Some(self.az_el(s.pos_ecef_m).1)
    }

    fn az_el(&self, pos: [f64; 3]) -> (f64, f64) {
        let rx = self.config.station_ecef_m;
        let d = [pos[0] - rx[0], pos[1] - rx[1], pos[2] - rx[2]];
        let mut v = [0.0; 3];
        for (o, row) in v.iter_mut().zip(self.enu.iter()) {
            *o = row[0] * d[0] + row[1] * d[1] + row[2] * d[2];
        }
        let horiz = (v[0] * v[0] + v[1] * v[1]).sqrt();
        let el = v[2].atan2(horiz);
        let az = v[0].atan2(v[1]).rem_euclid(2.0 * PI);
        (az, el)
    }

    /// Chooses slip and gap times on a coarse visibility grid (every ≥ 30 s): slips at least
    /// 60 s into a pass above 10°, gaps inside a pass, no two events of one satellite within
    /// 3 min.
    fn plan_events(&mut self) {
        let c = &self.config;
        let hours = self.n_epochs as f64 * self.interval_ns as f64 / 1e9 / 3600.0;
        let count = |rate: f64| -> usize {
            if rate <= 0.0 {
                0
            } else {
                let n = (rate * hours).round() as usize;
                if n == 0 && hours * 3600.0 >= 300.0 {
                    1
                } else {
                    n
                }
            }
        };
        let (n_slips, n_gaps) = (count(c.slips_per_hour), count(c.gaps_per_hour));
        if n_slips + n_gaps == 0 {
            return;
        }
        let step_epochs = ((30e9 / self.interval_ns as f64).ceil() as u64).max(1);
        let n_grid = self.n_epochs / step_epochs;
        let mask = 10f64.to_radians();
        let vis: Vec<Vec<bool>> = self
            .sats
            .iter()
            .map(|s| {
                (0..n_grid)
                    .map(|j| {
                        let t = self.epoch_time(j * step_epochs);
                        self.rough_elevation(s.sat, s.plan, t)
                            .is_some_and(|e| e > mask)
                    })
                    .collect()
            })
            .collect();
        let mut r = rng(self.config.seed, STREAM_EVENTS);
        let mut taken: Vec<(usize, u64)> = Vec::new(); // (sat index, epoch)
        let min_sep = (180e9 / self.interval_ns as f64).ceil() as u64;
        let free = |taken: &[(usize, u64)], i: usize, k: u64| {
            taken
                .iter()
                .all(|&(j, kk)| j != i || kk.abs_diff(k) > min_sep)
        };
        for n in 0..n_slips + n_gaps {
            let is_slip = n < n_slips;
            let len_epochs = if is_slip {
                0
            } else {
                let len_s = GAP_LENGTHS_S[(n - n_slips) % GAP_LENGTHS_S.len()];
                ((len_s * 1e9 / self.interval_ns as f64).round() as u64).max(1)
            };
            let need_after = len_epochs.div_ceil(step_epochs) + 1;
            for _attempt in 0..200 {
                let i = r.gen_range(0..self.sats.len());
                if n_grid < 4 + need_after {
                    break;
                }
                let j = r.gen_range(2..n_grid - need_after);
                let visible = (j - 2..=j + need_after).all(|jj| vis[i][jj as usize]);
                let k = j * step_epochs;
                if !visible || !free(&taken, i, k) {
                    continue;
                }
                taken.push((i, k));
                let sat = self.sats[i].sat;
                if is_slip {
                    self.slips.push(SlipEvent {
                        sat,
                        time: self.epoch_time(k),
                        cycles: SLIP_CYCLES[n % SLIP_CYCLES.len()],
                        lli: n % 2 == 0,
                    });
                } else {
                    self.gaps.push(GapEvent {
                        sat,
                        first_missing: self.epoch_time(k),
                        last_missing: self.epoch_time(k + len_epochs - 1),
                        epochs: len_epochs as u32,
                    });
                }
                break;
            }
        }
        self.slips.sort_by_key(|s| (s.time, s.sat));
        self.gaps.sort_by_key(|g| (g.first_missing, g.sat));
    }

    /// Light time solved with the transmit-time position rotated into the reception frame.
    /// A satellite more than 3° below `mask_rad` after the first evaluation is returned at that
    /// rough elevation without iterating (it is not observed either way).
    fn geometry(
        &self,
        i: usize,
        t_rx: Epoch,
        rx_clock_s: f64,
        mask_rad: f64,
    ) -> Option<(Geometry, f64)> {
        let s = &self.sats[i];
        let sel = Selection {
            signals: Some(self.plans[s.plan].signals()),
            allow_unhealthy: false,
        };
        let station = self.config.station_ecef_m;
        let rx: [f64; 3] = if self.config.solid_tide {
            let d = pvt::tides::solid_tide_ecef_m(station, t_rx);
            std::array::from_fn(|k| station[k] + d[k])
        } else {
            station
        };
        let mut tau = s.tau_s;
        let mut state = None;
        for _ in 0..6 {
            let t_tx = t_rx.add_ns(-((rx_clock_s + tau) * 1e9).round() as i64);
            let st = self.store.state(s.sat, t_tx, sel).ok()?;
            if state.is_none() {
                let (az, el) = self.az_el(st.pos_ecef_m);
                if el < mask_rad - 3f64.to_radians() {
                    let far = Geometry {
                        range_m: 0.0,
                        clock_s: st.clock_s,
                        el_rad: el,
                        az_rad: az,
                        el_rotated_rad: el,
                    };
                    return Some((far, s.tau_s));
                }
            }
            let rot = earth_rotation(st.pos_ecef_m, tau, OMEGA_E_GPS_RAD_PER_S);
            let d = pvt::distance_m(rot, rx);
            let new_tau = d / C_M_PER_S;
            let change = (new_tau - tau).abs();
            tau = new_tau;
            state = Some((st, rot, d));
            if change < 1e-13 {
                break;
            }
        }
        let (st, rot, d) = state?;
        let (az, el) = self.az_el(st.pos_ecef_m);
        let (_, el_rot) = self.az_el(rot);
        Some((
            Geometry {
                range_m: d,
                clock_s: st.clock_s,
                el_rad: el,
                az_rad: az,
                el_rotated_rad: el_rot,
            },
            tau,
        ))
    }

    fn receiver_clock_at(&mut self, k: u64) -> f64 {
        if k > 0 {
            let dt = self.interval_ns as f64 / 1e9;
            self.clock_walk_s +=
                self.clock.random_walk_s_per_sqrt_s * dt.sqrt() * normal(&mut self.clock_rng);
        }
        let t = k as f64 * self.interval_ns as f64 / 1e9;
        self.clock.bias_s + self.clock.drift_s_per_s * t + self.clock_walk_s
    }

    /// First-order ionospheric delay on L1/E1 (m): a single-layer VTEC model (TECU)
    /// VTEC = s (4 + 16 (1 + cos(2π (h_local - 14)/24))/2 · (0.55 + 0.45 cos φ_ipp)),
    /// times the thin-shell obliquity 1/sqrt(1 - (R cos e/(R + h))²).
    fn iono_l1_m(&self, az: f64, el: f64, t: Epoch) -> f64 {
        let ratio = EARTH_RADIUS_M / (EARTH_RADIUS_M + IONO_LAYER_HEIGHT_M);
        let ce = ratio * el.cos();
        let psi = PI / 2.0 - el - ce.asin();
        let (lat, lon) = (self.station.lat_rad, self.station.lon_rad);
        let lat_ipp = (lat.sin() * psi.cos() + lat.cos() * psi.sin() * az.cos()).asin();
        let lon_ipp = lon + (psi.sin() * az.sin() / lat_ipp.cos()).asin();
        let sod = t.gpst_ns().rem_euclid(86_400 * NS_PER_S) as f64 / 1e9;
        let local_h = (sod / 3600.0 + lon_ipp.to_degrees() / 15.0).rem_euclid(24.0);
        let diurnal = 0.5 * (1.0 + (2.0 * PI * (local_h - 14.0) / 24.0).cos());
        let vtec = self.iono_scale * (4.0 + 16.0 * diurnal * (0.55 + 0.45 * lat_ipp.cos()));
        let obliquity = 1.0 / (1.0 - ce * ce).sqrt();
        let f1 = Band::L1.frequency_hz();
        IONO_M_HZ2_PER_TECU * vtec * obliquity / (f1 * f1)
    }

    fn simulate_epoch(&mut self, k: u64) -> SimEpoch {
        let t = self.epoch_time(k);
        let dt_s = self.interval_ns as f64 / 1e9;
        let rx_clock_s = self.receiver_clock_at(k);
        let mask = self.config.elevation_mask_deg.to_radians();
        let sigma_phi = self.config.carrier_sigma_m;
        let mut obs = ObsEpoch::new(t, EpochFlag::Ok);
        let mut lines = Vec::new();
        if k > 0 {
            let a = (-dt_s / self.config.sis_tau_s).exp();
            let q = (1.0 - a * a).max(0.0).sqrt();
            for s in &mut self.sats {
                let sigma = self.config.sis_sigma_m[s.sat.system.index()];
                if sigma > 0.0 {
                    s.sis_m = a * s.sis_m + sigma * q * normal(&mut s.sis_rng);
                }
            }
        }
        for i in 0..self.sats.len() {
            let geo = self.geometry(i, t, rx_clock_s, mask);
            let Some((g, tau)) = geo.filter(|(g, _)| g.el_rad >= mask) else {
                self.sats[i].pass = None;
                continue;
            };
            let plan = &self.plans[self.sats[i].plan];
            let gamma = plan.gamma();
            let factor = plan.iono_free_factor();
            let p_if = plan.model.error_model().params_at(g.el_rad);
            let [f1, f2] = plan.frequencies_hz;
            let isb_s = if plan.system == Constellation::Galileo {
                self.clock.galileo_bias_s
            } else {
                0.0
            };
            let tropo = troposphere_delay_m(self.station, g.el_rotated_rad);
            let iono1 = self.iono_l1_m(g.az_rad, g.el_rad, t);
            let sat = self.sats[i].sat;
            let s = &mut self.sats[i];
            s.tau_s = tau;
            let pass = match s.pass {
                Some(mut p) => {
                    let a = (-dt_s / p_if.tau_s()).exp();
                    let q = (1.0 - a * a).max(0.0).sqrt();
                    for f in 0..2 {
                        p.g[f] = a * p.g[f] + q * normal(&mut s.rng);
                    }
                    p
                }
                None => {
                    let g0 = [normal(&mut s.rng), normal(&mut s.rng)];
                    let nf = [normal(&mut s.rng), normal(&mut s.rng)];
                    let amb = [
                        s.rng.gen_range(-200_000i64..=200_000),
                        s.rng.gen_range(-200_000i64..=200_000),
                    ];
                    Pass { g: g0, nf, amb }
                }
            };
            let mut pass = pass;
            let mut eps = [0.0; 2];
            let mut eta = [0.0; 2];
            for f in 0..2 {
                let n = normal(&mut s.rng);
                eps[f] = (p_if.sigma_wn_m() * n
                    + p_if.sigma_gm_m() * pass.g[f]
                    + p_if.sigma_nf_m() * pass.nf[f])
                    / factor;
                eta[f] = sigma_phi * normal(&mut s.rng);
            }
            let slip = self
                .slips
                .iter()
                .find(|e| e.sat == sat && e.time == t)
                .copied();
            if let Some(e) = slip {
                pass.amb[0] += e.cycles[0];
                pass.amb[1] += e.cycles[1];
            }
            self.sats[i].pass = Some(pass);
            let in_gap = self
                .gaps
                .iter()
                .any(|e| e.sat == sat && e.first_missing <= t && t <= e.last_missing);
            if in_gap {
                continue;
            }
            let clock_m = C_M_PER_S * (rx_clock_s + isb_s);
            let since_ns = t.ns_since(self.config.start);
            let fault_m: f64 = self
                .config
                .faults
                .iter()
                .filter(|f| f.sat == sat)
                .map(|f| f.error_m(since_ns))
                .sum();
            let sis_m = self.sats[i].sis_m;
            let range_error_m = fault_m + sis_m;
            let clean = g.range_m + clock_m - C_M_PER_S * g.clock_s + tropo;
            let lli = slip.filter(|e| e.lli).map(|_| 1u8);
            let mut values = [Obs::default(); 4];
            for (f, freq) in [f1, f2].into_iter().enumerate() {
                let scale = (f1 / freq).powi(2);
                let lambda = C_M_PER_S / freq;
                let code = clean + range_error_m + iono1 * scale + eps[f];
                let phase =
                    (clean + range_error_m - iono1 * scale + eta[f]) / lambda + pass.amb[f] as f64;
                values[2 * f] = Obs::value(rinex3(code));
                values[2 * f + 1] = Obs {
                    value: Some(rinex3(phase)),
                    lli,
                    ssi: None,
                };
            }
            obs.push_sat(sat, &values);
            lines.push(LosTruth {
                sat,
                elevation_rad: g.el_rad,
                azimuth_rad: g.az_rad,
                geometric_range_m: g.range_m,
                sat_clock_s: g.clock_s,
                receiver_clock_m: clock_m,
                troposphere_m: tropo,
                iono_first_m: iono1,
                clean_range_m: clean,
                code_error_m: (gamma * eps[0] - eps[1]) / (gamma - 1.0),
                code_errors_m: eps,
                phase_errors_m: eta,
                ambiguities_cycles: pass.amb,
                params: p_if,
                fault_m,
                sis_m,
            });
        }
        SimEpoch {
            obs,
            truth: EpochTruth {
                time: t,
                receiver_clock_s: rx_clock_s,
                lines,
            },
        }
    }
}

impl Iterator for Simulator {
    type Item = SimEpoch;

    fn next(&mut self) -> Option<SimEpoch> {
        if self.k >= self.n_epochs {
            return None;
        }
        let k = self.k;
        self.k += 1;
        Some(self.simulate_epoch(k))
    }
}

/// The RINEX `PGM / RUN BY / DATE` of the scenario's files: dated at the scenario start (not
/// the wall clock, so the files are the same on every run).
fn program(start: Epoch) -> [String; 3] {
    let cal = start.calendar();
    let date = format!(
        "{:04}{:02}{:02} {:02}{:02}{:02} GPS",
        cal.year,
        cal.month,
        cal.day,
        cal.hour,
        cal.minute,
        cal.nanos_of_minute / NS_PER_S
    );
    ["pvt-app simulate".into(), "pvt".into(), date]
}

fn build_header(
    c: &SimConfig,
    plans: &[SystemSignals],
    first: Epoch,
    last: Epoch,
    interval_ns: i64,
) -> ObsHeader {
    let mut h = ObsHeader::new_v3();
    h.program = program(first);
    h.comments = vec![
        format!("simulated scenario, seed {}", c.seed),
        "truth: truth.json (docs/simulator.md)".into(),
    ];
    h.marker_name = "SIMU".into();
    h.marker_type = Some("GEODETIC".into());
    h.observer_agency = ["simulator".into(), "pvt".into()];
    h.receiver.kind = "SIMULATED".into();
    h.antenna.kind = "SIMULATED".into();
    h.approx_position_m = Some(c.station_ecef_m.map(|v| (v * 1e4).round() / 1e4));
    h.antenna_delta_hen_m = Some([0.0; 3]);
    for p in plans {
        let codes = p.codes.iter().filter_map(|s| ObsCode::parse(s)).collect();
        h.set_codes(p.system, codes);
    }
    h.interval_s = Some(interval_ns as f64 / 1e9);
    h.time_of_first_obs = Some(first);
    h.time_of_last_obs = Some(last);
    h.time_system = TimeSystem::Gpst;
    h.leap_seconds = Some(18);
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use pvt::ephemeris_state;

    fn short(seed: u64, duration_s: f64) -> Simulator {
        let mut c = SimConfig::new(seed);
        c.duration_s = duration_s;
        Simulator::new(&c, &CalibrationTable::builtin_default()).expect("valid config")
    }

    #[test]
    fn observations_close_on_the_truth() {
        // Code = clean + iono + error to the 1 mm rounding; the iono-free code error is the
        // combination of the two; phase carries the ambiguity.
        const ROUND_M: f64 = 0.0005 + 1e-9;
        let mut sim = short(3, 30.0);
        let header = sim.header().clone();
        for e in sim.by_ref() {
            for (so, l) in e.obs.iter().zip(&e.truth.lines) {
                assert_eq!(so.sat, l.sat);
                let codes = header.codes(so.sat.system);
                assert_eq!(codes.len(), 4);
                let f1 = Band::L1.frequency_hz();
                let f2 = if so.sat.system == Constellation::Gps {
                    Band::L2.frequency_hz()
                } else {
                    Band::E5a.frequency_hz()
                };
                let gamma = (f1 / f2).powi(2);
                let p1 = so.obs[0].value.expect("code 1");
                let p2 = so.obs[2].value.expect("code 2");
                assert!(
                    (p1 - (l.clean_range_m + l.iono_first_m + l.code_errors_m[0])).abs() < ROUND_M
                );
                let p_if = (gamma * p1 - p2) / (gamma - 1.0);
                assert!((p_if - l.clean_range_m - l.code_error_m).abs() < 0.003);
                let lam1 = C_M_PER_S / f1;
                let l1 = so.obs[1].value.expect("phase 1");
                let expect = (l.clean_range_m - l.iono_first_m + l.phase_errors_m[0]) / lam1
                    + l.ambiguities_cycles[0] as f64;
                assert!((l1 - expect).abs() < 0.0005 + 1e-6);
                assert!(l.elevation_rad >= 0.0);
            }
        }
    }

    #[test]
    fn geometry_is_consistent_with_light_time() {
        // ρ = |R(Ω̇e τ) x(t_rx - dt_r - τ) - rx| with τ = ρ/c, checked independently.
        let mut sim = short(5, 3.0);
        let e = sim.next().expect("an epoch");
        // The antenna the ranges are simulated to: displaced by the solid Earth tide.
        let tide = pvt::tides::solid_tide_ecef_m(DEFAULT_STATION_ECEF_M, e.truth.time);
        let rx: [f64; 3] = std::array::from_fn(|k| DEFAULT_STATION_ECEF_M[k] + tide[k]);
        assert!(
            tide.iter().map(|v| v * v).sum::<f64>() > 1e-6,
            "a tide of {tide:?}"
        );
        let engine_tide =
            pvt::tides::ReceiverTide::at(true, Some(DEFAULT_STATION_ECEF_M), e.truth.time)
                .expect("a tide");
        for l in &e.truth.lines {
            let tau = l.geometric_range_m / C_M_PER_S;
            let t_tx = e
                .truth
                .time
                .add_ns(-((e.truth.receiver_clock_s + tau) * 1e9).round() as i64);
            let eph = sim
                .store()
                .ephemerides(l.sat)
                .iter()
                .min_by_key(|x| t_tx.ns_since(x.reference_time()).unsigned_abs())
                .expect("ephemeris");
            let s = ephemeris_state(eph, t_tx);
            let rot = earth_rotation(s.pos_ecef_m, tau, OMEGA_E_GPS_RAD_PER_S);
            let d = pvt::distance_m(rot, rx);
            assert!((d - l.geometric_range_m).abs() < 1e-3, "{} {d}", l.sat);
            // The engine's tide correction takes the simulated range back to the conventional
            // (tide-free) station: the sign conventions of simulator and engine agree.
            let rigid = pvt::distance_m(rot, DEFAULT_STATION_ECEF_M);
            let corrected = l.geometric_range_m + engine_tide.range_correction_m(rot);
            assert!(
                (corrected - rigid).abs() < 1e-3,
                "{} {corrected} {rigid}",
                l.sat
            );
        }
    }

    #[test]
    fn same_seed_same_numbers_other_seed_differs() {
        let a: Vec<SimEpoch> = short(11, 20.0).collect();
        let b: Vec<SimEpoch> = short(11, 20.0).collect();
        let c: Vec<SimEpoch> = short(12, 20.0).collect();
        assert_eq!(a, b);
        assert_ne!(a[5].obs, c[5].obs);
    }

    #[test]
    fn events_are_planned_and_applied() {
        let mut sim = short(21, 3600.0);
        assert_eq!(sim.slips().len(), 6);
        assert_eq!(sim.gaps().len(), 4);
        let slips = sim.slips().to_vec();
        let gaps = sim.gaps().to_vec();
        let mut seen_lli = 0;
        let mut missing = 0u32;
        for e in sim.by_ref() {
            for g in &gaps {
                if g.first_missing <= e.obs.epoch() && e.obs.epoch() <= g.last_missing {
                    assert!(e.obs.obs_of(g.sat).is_none());
                    missing += 1;
                }
            }
            for s in slips.iter().filter(|s| s.time == e.obs.epoch()) {
                let o = e.obs.obs_of(s.sat).expect("slipping satellite is observed");
                assert_eq!(o[1].loss_of_lock(), s.lli);
                seen_lli += usize::from(s.lli);
            }
        }
        assert_eq!(seen_lli, 3);
        assert_eq!(missing, gaps.iter().map(|g| g.epochs).sum::<u32>());
    }

    #[test]
    fn rejects_bad_settings() {
        let t = CalibrationTable::builtin_default();
        let mut c = SimConfig::new(1);
        c.interval_s = 0.0;
        assert!(Simulator::new(&c, &t).is_err());
        let mut c = SimConfig::new(1);
        c.systems = vec![Constellation::Glonass];
        assert!(Simulator::new(&c, &t).is_err());
        let mut c = SimConfig::new(1);
        c.station_ecef_m = [0.0; 3];
        assert!(Simulator::new(&c, &t).is_err());
        let mut c = SimConfig::new(1);
        c.interval_s = 0.0001;
        assert!(Simulator::new(&c, &t).is_err());
    }
}
