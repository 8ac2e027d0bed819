//! The positioning chain of one receiver: observations → per-line-of-sight Hatch filter and
//! error propagator → corrected smoothed ranges with σ → weighted least squares, protection
//! levels and fault detection (ALGORITHM.md §5). Pure: no I/O.

use std::collections::BTreeMap;

use obs::{Constellation, Epoch, ObsCode, ObsEpoch, ObsHeader, Sat};
use smooth::{FrequencyPair, LineOfSight, Observation, SmootherConfig, Variant};
use stochastic::{CalibrationTable, Combination, ElevationModel, ErrorModel as _};

use crate::constants::{C_M_PER_S, F_L1_HZ};
use crate::corrections::{
    klobuchar_l1_m, saastamoinen_zenith_m, tropo_mapping, troposphere_delay_m,
};
use crate::geodesy::{ecef_to_geodetic, enu_rotation, Geodetic};
use crate::lsq::{solve, Delays, Line, Solution, SolveError, SolverConfig};
use crate::orbit::precise::PreciseOrbits;
use crate::orbit::signals::{Band, Signals};
use crate::orbit::store::{EphemerisStore, MissingReason, Selection};
use crate::orbit::SatState;

/// Default zenith troposphere residual σ after the Saastamoinen standard-atmosphere model (m):
/// the model's typical zenith error without meteorological data (a few cm hydrostatic, up to a
/// decimetre wet); mapped to the line of sight with the elevation.
pub const DEFAULT_TROPO_ZENITH_SIGMA_M: f64 = 0.10;
/// Default single-frequency ionosphere residual as a share of the Klobuchar delay (the model
/// removes about half of the delay in RMS, IS-GPS-200 §20.3.3.5.2.5).
pub const DEFAULT_IONO_RESIDUAL_SHARE: f64 = 0.5;

/// Where satellite positions and clocks come from: broadcast ephemerides or precise orbits.
pub trait OrbitSource {
    /// Position, velocity and clock (with the group delay of `sel.signals` where the source
    /// knows it) of `sat` at transmit time `t`.
    fn state(&self, sat: Sat, t: Epoch, sel: Selection) -> Result<SatState, crate::Error>;

    /// The state at the transmit time of a signal received at `t_rx` with pseudorange
    /// `pseudorange_m`: t_tx = t_rx - P/c - dt_sat (the satellite clock from a first
    /// evaluation).
    fn state_at_transmit(
        &self,
        sat: Sat,
        t_rx: Epoch,
        pseudorange_m: f64,
        sel: Selection,
    ) -> Result<SatState, crate::Error> {
        let t_tx = t_rx.add_ns(-flight_ns(pseudorange_m));
        let first = self.state(sat, t_tx, sel)?;
        self.state(sat, t_tx.add_ns(-seconds_to_ns(first.clock_s)), sel)
    }

    /// The FDMA frequency channel of a GLONASS satellite, when the source knows it.
    fn glonass_channel(&self, _sat: Sat) -> Option<i8> {
        None
    }

    /// Why `state` has nothing for `sat` at `t` (for the run's report); a source that cannot
    /// tell says it has nothing for the satellite.
    fn why_missing(&self, _sat: Sat, _t: Epoch) -> MissingReason {
        MissingReason::NoneInFiles
    }
}

/// The FDMA frequency channel of GLONASS satellite `sat`: the observation header's
/// `GLONASS SLOT / FRQ #` (`slots`, by slot), else the orbit source's navigation records.
pub(crate) fn glonass_channel_of(
    slots: &BTreeMap<u8, i8>,
    orbits: &dyn OrbitSource,
    sat: Sat,
) -> Option<i8> {
    slots
        .get(&sat.prn)
        .copied()
        .or_else(|| orbits.glonass_channel(sat))
}

/// Signal flight time of a pseudorange (ns, rounded).
fn flight_ns(pseudorange_m: f64) -> i64 {
    seconds_to_ns(pseudorange_m / C_M_PER_S)
}

/// Seconds to whole nanoseconds; non-finite or absurd values map to 0 (the state is then
/// evaluated at the uncorrected time, and such a range fails later checks).
fn seconds_to_ns(s: f64) -> i64 {
    let ns = (s * 1e9).round();
    if ns.is_finite() && ns.abs() < 1e15 {
        ns as i64
    } else {
        0
    }
}

impl OrbitSource for EphemerisStore {
    fn state(&self, sat: Sat, t: Epoch, sel: Selection) -> Result<SatState, crate::Error> {
        EphemerisStore::state(self, sat, t, sel)
    }

    /// Selects the ephemeris once (at the receive time less the flight time), evaluates it
    /// there and moves the state by the satellite clock offset (< 1 ms) along its velocity and
    /// clock drift: the second Kepler evaluation this replaces differs by ½·a·Δt² < 1 µm.
    fn state_at_transmit(
        &self,
        sat: Sat,
        t_rx: Epoch,
        pseudorange_m: f64,
        sel: Selection,
    ) -> Result<SatState, crate::Error> {
        let t_tx = t_rx.add_ns(-flight_ns(pseudorange_m));
        let (eph, mut state) = self.select_state(sat, t_tx, sel)?;
        let delay_s = match (sel.signals, eph) {
            (Some(signals), obs::nav::Ephemeris::Kepler(k)) => crate::group_delay_s(k, signals)?,
            _ => 0.0,
        };
        if let (Some(signals), obs::nav::Ephemeris::Kepler(k)) = (sel.signals, eph) {
            state.group_delay_sigma_s = crate::group_delay_sigma_s(k, signals);
        }
        let dt_s = -seconds_to_ns(state.clock_s + delay_s) as f64 * 1e-9;
        for (p, v) in state.pos_ecef_m.iter_mut().zip(state.vel_ecef_m_per_s) {
            *p += v * dt_s;
        }
        state.clock_s += state.clock_drift_s_per_s * dt_s;
        state.group_delay_s = delay_s;
        state.clock_s += delay_s;
        Ok(state)
    }

    fn why_missing(&self, sat: Sat, t: Epoch) -> MissingReason {
        EphemerisStore::why_missing(self, sat, t)
    }

    fn glonass_channel(&self, sat: Sat) -> Option<i8> {
        self.ephemerides(sat).iter().find_map(|e| match e {
            obs::nav::Ephemeris::Glonass(g) => Some(g.frequency_channel),
            _ => None,
        })
    }
}

impl OrbitSource for PreciseOrbits {
    /// SP3 clocks refer to the iono-free pair of the analysis centre (GPS L1/L2 P(Y), Galileo
    /// E1/E5a): no group delay is applied. With antenna offsets the position is the phase
    /// centre of `sel.signals`.
    fn state(&self, sat: Sat, t: Epoch, sel: Selection) -> Result<SatState, crate::Error> {
        PreciseOrbits::state_for(self, sat, t, sel.signals)
    }

    fn why_missing(&self, sat: Sat, t: Epoch) -> MissingReason {
        PreciseOrbits::why_missing(self, sat, t)
    }
}

/// A Hatch filter counts as converged once it is this many time constants old (k·dt ≥ 3T):
/// [`Weighting::Elevation`] uses a line of sight from then on.
pub const CONVERGED_T_FACTOR: f64 = 3.0;

/// How lines of sight are weighted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weighting {
    /// Every line of sight from its first epoch, σ² = propagated smoothed-range σ² +
    /// signal-in-space + troposphere (+ ionosphere for single frequency) residual variances.
    Propagated,
    /// Conventional: σ of the converged smoothed error from the table's direct calibration by
    /// elevation (when the table was calibrated at the run's interval and T; else the model's
    /// converged σ at the run's dt and T); a line of sight enters only once its filter has
    /// converged (k·dt ≥ 3T).
    Elevation,
    /// Equal weights (the protection levels still use the propagated σ, through the sandwich
    /// covariance).
    Equal,
}

/// Signal-in-space σ (m) per constellation: orbit and clock error projected on the line of
/// sight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SisSigma {
    sigma_m: [f64; 7],
    /// BeiDou IGSO and GEO satellites (MEO: `sigma_m`).
    beidou_igso_geo_m: [f64; 2],
}

impl SisSigma {
    /// From per-constellation values (index [`Constellation::index`]); every BeiDou orbit type
    /// takes the BeiDou value.
    pub fn new(sigma_m: [f64; 7]) -> SisSigma {
        let beidou = sigma_m[Constellation::BeiDou.index()];
        SisSigma {
            sigma_m,
            beidou_igso_geo_m: [beidou; 2],
        }
    }
    /// σ for one constellation (m); BeiDou: its MEO satellites.
    pub fn get(&self, system: Constellation) -> f64 {
        self.sigma_m[system.index()]
    }
    /// Sets σ for one constellation (m), BeiDou: every orbit type.
    pub fn set(&mut self, system: Constellation, sigma_m: f64) {
        self.sigma_m[system.index()] = sigma_m;
        if system == Constellation::BeiDou {
            self.beidou_igso_geo_m = [sigma_m; 2];
        }
    }
    /// σ for one BeiDou orbit type (m).
    pub fn beidou(&self, orbit: crate::BeiDouOrbit) -> f64 {
        match orbit {
            crate::BeiDouOrbit::Meo => self.get(Constellation::BeiDou),
            crate::BeiDouOrbit::Igso => self.beidou_igso_geo_m[0],
            crate::BeiDouOrbit::Geo => self.beidou_igso_geo_m[1],
        }
    }
    /// Sets σ for one BeiDou orbit type (m).
    pub fn set_beidou(&mut self, orbit: crate::BeiDouOrbit, sigma_m: f64) {
        match orbit {
            crate::BeiDouOrbit::Meo => self.sigma_m[Constellation::BeiDou.index()] = sigma_m,
            crate::BeiDouOrbit::Igso => self.beidou_igso_geo_m[0] = sigma_m,
            crate::BeiDouOrbit::Geo => self.beidou_igso_geo_m[1] = sigma_m,
        }
    }
    /// σ for the line of sight of `sat` at ECEF position `pos_ecef_m` (m): the constellation's,
    /// for BeiDou its orbit type's ([`crate::BeiDouOrbit::of`]).
    pub fn for_line(&self, sat: obs::Sat, pos_ecef_m: [f64; 3]) -> f64 {
        if sat.system == Constellation::BeiDou {
            self.beidou(crate::BeiDouOrbit::of(sat.prn, pos_ecef_m))
        } else {
            self.get(sat.system)
        }
    }

    /// Broadcast orbits and clocks: the larger SISRE RMS of this project's broadcast-versus-
    /// precise comparisons on 2023-01-01 (CODE SP3, WUM SP3 + clocks; docs/algorithms/orbits.md,
    /// "The σ_SIS table", test `e2e::orbits_sp3`), after removing what a receiver clock per
    /// constellation absorbs, rounded up: GPS 0.65 m, Galileo 0.15 m, BeiDou MEO 1.4 m, IGSO
    /// 4.7 m, GEO 6.0 m, GLONASS 2.6 m, QZSS 1.0 m; 1 m for the others.
    pub fn broadcast_default() -> SisSigma {
        let mut s = SisSigma::measured(&[
            (Constellation::Gps, 0.65),
            (Constellation::Galileo, 0.15),
            (Constellation::BeiDou, 1.4),
            (Constellation::Glonass, 2.6),
            (Constellation::Qzss, 1.0),
        ]);
        s.set_beidou(crate::BeiDouOrbit::Igso, 4.7);
        s.set_beidou(crate::BeiDouOrbit::Geo, 6.0);
        s
    }

    /// Precise orbits and clocks (SP3 + clock files, MGEX final products): the disagreement of
    /// two analysis centres, WUM (SP3 + 30 s clocks) against CODE, on 2023-01-01, SISRE RMS after
    /// removing the per-epoch, per-system median (test `e2e::products_sisre`; docs/solve.md,
    /// "Precise products"): GPS 0.156 m, GLONASS 0.091 m, Galileo 0.027 m, BeiDou 0.793 m, QZSS
    /// 0.021 m, mostly constant per-satellite clock offsets (the centres' code-bias datums),
    /// rounded up: GPS 0.16 m, GLONASS 0.10 m, Galileo 0.05 m, BeiDou 0.80 m, QZSS 0.05 m
    /// (Galileo and QZSS at a 5 cm floor, the products' stated orbit + clock accuracy); 1 m for
    /// the constellations not measured. Taken whole, not divided by √2: conservative.
    pub fn precise_default() -> SisSigma {
        SisSigma::measured(&[
            (Constellation::Gps, 0.16),
            (Constellation::Galileo, 0.05),
            (Constellation::BeiDou, 0.80),
            (Constellation::Glonass, 0.10),
            (Constellation::Qzss, 0.05),
        ])
    }

    /// The σ of the listed constellations, 1 m for the others (the constellations not measured).
    fn measured(values_m: &[(Constellation, f64)]) -> SisSigma {
        let mut s = SisSigma::new([1.0; 7]);
        for &(system, sigma_m) in values_m {
            s.set(system, sigma_m);
        }
        s
    }
}

/// Settings of a positioning run. `#[non_exhaustive]`: start from [`EngineConfig::new`] and
/// assign the fields to change.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct EngineConfig {
    /// Constellations used.
    pub systems: Vec<Constellation>,
    /// Code/phase combination.
    pub combination: Combination,
    /// Weighting mode.
    pub weighting: Weighting,
    /// Hatch time constant T (s).
    pub smoothing_s: f64,
    /// Elevation mask (deg).
    pub elevation_mask_deg: f64,
    /// Signal-in-space σ per constellation.
    pub sis: SisSigma,
    /// Zenith troposphere residual σ after the model (m); mapped with the elevation.
    pub tropo_zenith_sigma_m: f64,
    /// Single-frequency ionosphere residual as a share of the Klobuchar delay.
    pub iono_residual_share: f64,
    /// Solver settings (PL factors, fault detection).
    pub solver: SolverConfig,
    /// Explicit signal choice per constellation (e.g. `C1C+C2W`), overriding the default.
    pub signal_override: BTreeMap<Constellation, String>,
    /// Klobuchar α, β coefficients for single-frequency ionosphere.
    pub klobuchar: Option<([f64; 4], [f64; 4])>,
    /// Whether BeiDou geostationary satellites (C01-C05, C59-C63) are used.
    pub beidou_geo: bool,
    /// The nominal epoch interval (s), as [`obs::interval`] learnt it from the epochs; `None`
    /// takes the header's INTERVAL (and without one, each filter's smallest spacing).
    pub interval_s: Option<f64>,
    /// What a loss-of-lock flag repeated on consecutive epochs means (default
    /// [`smooth::LliRule::FirstOfRun`]).
    pub lli: smooth::LliRule,
    /// Propagator form of every line of sight's σ (ALGORITHM.md §3): `Simplified` (the
    /// default, carrier noise neglected) or `Exact` with [`EngineConfig::sigma_phase_m`].
    pub propagator: smooth::Form,
    /// White carrier noise σ_Φ of the smoothed phase combination (m) for the exact form.
    pub sigma_phase_m: f64,
    /// Whether the ranges are corrected for the solid Earth tide displacement of the receiver
    /// ([`crate::tides`]; default [`crate::tides::DEFAULT_SOLID_TIDE`]).
    pub solid_tide: bool,
}

impl EngineConfig {
    /// The documented defaults for `systems`, `combination` and `weighting`: T = 100 s, 10°
    /// mask, [`SisSigma::broadcast_default`], [`DEFAULT_TROPO_ZENITH_SIGMA_M`],
    /// [`DEFAULT_IONO_RESIDUAL_SHARE`], the default solver, signals chosen from the header and
    /// no Klobuchar coefficients.
    pub fn new(
        systems: Vec<Constellation>,
        combination: Combination,
        weighting: Weighting,
    ) -> EngineConfig {
        EngineConfig {
            systems,
            combination,
            weighting,
            smoothing_s: smooth::DEFAULT_SMOOTHING_S,
            elevation_mask_deg: 10.0,
            sis: SisSigma::broadcast_default(),
            tropo_zenith_sigma_m: DEFAULT_TROPO_ZENITH_SIGMA_M,
            iono_residual_share: DEFAULT_IONO_RESIDUAL_SHARE,
            solver: SolverConfig::default(),
            signal_override: BTreeMap::new(),
            klobuchar: None,
            beidou_geo: false,
            interval_s: None,
            lli: smooth::LliRule::default(),
            propagator: smooth::Form::Simplified,
            sigma_phase_m: 0.0,
            solid_tide: crate::tides::DEFAULT_SOLID_TIDE,
        }
    }

    /// Refuses settings the engine cannot work with ([`Engine::new`] calls it): T not finite
    /// and > 0 ([`crate::Error::Smoothing`]); else [`crate::Error::Setting`] names the first of
    /// these outside its range: the elevation mask within [-90, 90]°, the troposphere σ, the
    /// ionosphere share and σ_Φ finite and ≥ 0, K_H and K_V finite and > 0, P_FA within (0, 1)
    /// when given, every σ_SIS finite and ≥ 0. (The CLI's ranges, narrower, are its own.)
    pub fn validate(&self) -> Result<(), EngineError> {
        if !(self.smoothing_s > 0.0 && self.smoothing_s.is_finite()) {
            return Err(EngineError::Smoothing {
                smoothing_s: self.smoothing_s,
            });
        }
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let mask = self.elevation_mask_deg;
        let pfa = self.solver.p_false_alarm;
        let checks: [(&'static str, f64, bool, &'static str); 7] = [
            (
                "elevation_mask_deg",
                mask,
                (-90.0..=90.0).contains(&mask),
                "[-90, 90]",
            ),
            (
                "tropo_zenith_sigma_m",
                self.tropo_zenith_sigma_m,
                non_negative(self.tropo_zenith_sigma_m),
                "[0, inf)",
            ),
            (
                "iono_residual_share",
                self.iono_residual_share,
                non_negative(self.iono_residual_share),
                "[0, inf)",
            ),
            (
                "sigma_phase_m",
                self.sigma_phase_m,
                non_negative(self.sigma_phase_m),
                "[0, inf)",
            ),
            (
                "solver.k_h",
                self.solver.k_h,
                positive(self.solver.k_h),
                "(0, inf)",
            ),
            (
                "solver.k_v",
                self.solver.k_v,
                positive(self.solver.k_v),
                "(0, inf)",
            ),
            (
                "solver.p_false_alarm",
                pfa.unwrap_or(0.5),
                pfa.is_none_or(|p| p > 0.0 && p < 1.0),
                "(0, 1)",
            ),
        ];
        if let Some(&(setting, value, _, valid)) = checks.iter().find(|c| !c.2) {
            return Err(EngineError::Setting {
                setting,
                value,
                valid,
            });
        }
        let sis = self.sis.sigma_m.iter().chain(&self.sis.beidou_igso_geo_m);
        if let Some(&value) = sis.into_iter().find(|v| !non_negative(**v)) {
            return Err(EngineError::Setting {
                setting: "sis",
                value,
                valid: "[0, inf)",
            });
        }
        Ok(())
    }
}

/// The signals of one constellation: which observation codes feed the filter.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalPlan {
    /// Constellation.
    pub system: Constellation,
    /// Code label used in tables and printouts, e.g. `C1W+C2W` or `C1C`.
    pub label: String,
    /// The combination.
    pub combination: Combination,
    /// Bands, for group delays and the Galileo message.
    pub signals: Signals,
    code1: usize,
    code2: Option<usize>,
    /// The codes (second: the pair's, else the first again), for code biases.
    codes: Option<[(ObsCode, Band); 2]>,
    phase1: usize,
    phase2: Option<usize>,
    lambda1_m: f64,
    lambda2_m: f64,
    pair: Option<FrequencyPair>,
    /// The second band (of the pair, or of the divergence-free phase).
    second_band: Band,
}

impl SignalPlan {
    /// Indices, in the header's observation list of the system, of the first and (for two
    /// frequencies) second code.
    pub fn code_indices(&self) -> (usize, Option<usize>) {
        (self.code1, self.code2)
    }

    /// Indices of the first and (when the header has one) second carrier phase.
    pub fn phase_indices(&self) -> (usize, Option<usize>) {
        (self.phase1, self.phase2)
    }

    /// Carrier wavelengths of the first and second band (m): phase cycles × wavelength = metres.
    pub fn wavelengths_m(&self) -> (f64, f64) {
        (self.lambda1_m, self.lambda2_m)
    }

    /// Frequencies of the two bands, for the dual-frequency combinations and slip tests
    /// (GLONASS: channel 0; see [`SignalPlan::on_channel`]).
    pub fn frequency_pair(&self) -> Option<FrequencyPair> {
        self.pair
    }

    /// The plan of one GLONASS FDMA satellite on frequency channel `k`: its own wavelengths
    /// and frequency pair. Other constellations: the plan itself.
    pub fn on_channel(&self, k: i8) -> SignalPlan {
        if self.system != Constellation::Glonass {
            return self.clone();
        }
        let f1 = self.signals.first.frequency_on_channel_hz(k);
        let f2 = self.second_band.frequency_on_channel_hz(k);
        SignalPlan {
            lambda1_m: C_M_PER_S / f1,
            lambda2_m: C_M_PER_S / f2,
            pair: FrequencyPair::new(f1, f2).ok(),
            ..self.clone()
        }
    }
}

/// The codes tried for a band when the file has several, in order (the first the header has
/// is taken). L1 puts the P(Y) code first: it is taken only as the P(Y) pair C1W+C2W, to which
/// the LNAV clock refers; otherwise the civil code leads.
fn code_preference(band: Band) -> &'static [&'static str] {
    match band {
        // BeiDou B1I: band 2 since RINEX 3.03, band 1 in 3.02 files.
        Band::G1 => &["C1C", "C1P"],
        Band::G2 => &["C2P", "C2C"],
        Band::B1I => &["C2I", "C2Q", "C2X", "C1I", "C1Q"],
        Band::B2I => &["C7I", "C7Q", "C7X"],
        Band::B3I => &["C6I", "C6Q", "C6X"],
        Band::L1 => &["C1W", "C1C", "C1X", "C1L", "C1S"],
        Band::L2 => &["C2W", "C2L", "C2X", "C2S", "C2P", "C2C", "C2D"],
        Band::L5 => &["C5Q", "C5X", "C5I"],
        Band::E1 => &["C1C", "C1X", "C1B"],
        Band::E5a => &["C5Q", "C5X", "C5I"],
        Band::E5b => &["C7Q", "C7X", "C7I"],
        _ => &[],
    }
}

/// The carrier phases tried for a band, in order.
fn phase_preference(band: Band) -> &'static [&'static str] {
    match band {
        Band::G1 => &["L1C", "L1P"],
        Band::G2 => &["L2P", "L2C"],
        Band::B1I => &["L2I", "L2Q", "L2X", "L1I", "L1Q"],
        Band::B2I => &["L7I", "L7Q", "L7X"],
        Band::B3I => &["L6I", "L6Q", "L6X"],
        Band::L1 => &["L1C", "L1W", "L1X", "L1L", "L1S"],
        Band::L2 => &["L2W", "L2L", "L2X", "L2S", "L2P", "L2C", "L2D"],
        Band::L5 | Band::E5a => &["L5Q", "L5X", "L5I"],
        Band::E1 => &["L1C", "L1X", "L1B"],
        Band::E5b => &["L7Q", "L7X", "L7I"],
        _ => &[],
    }
}

/// The default pairs of a constellation, in the order they are tried: GPS/QZSS L1/L2 then L1/L5,
/// Galileo E1/E5a (F/NAV clock) then E1/E5b (I/NAV clock), BeiDou B1I/B3I then B1I/B2I. The
/// first band of each is also the single-frequency band.
fn default_pairs(system: Constellation) -> &'static [(Band, Band)] {
    match system {
        Constellation::Gps | Constellation::Qzss => &[(Band::L1, Band::L2), (Band::L1, Band::L5)],
        Constellation::Galileo => &[(Band::E1, Band::E5a), (Band::E1, Band::E5b)],
        // GLONASS FDMA G1/G2, each satellite on its own channel's frequencies.
        Constellation::Glonass => &[(Band::G1, Band::G2)],
        // BeiDou D1/D2 clocks refer to B3I: B1I/B3I first, then B1I/B2I (BDS-2).
        Constellation::BeiDou => &[(Band::B1I, Band::B3I), (Band::B1I, Band::B2I)],
        _ => &[],
    }
}

/// Chooses the signals of `system` from the header's codes (docs/solve.md, "Signals").
///
/// Iono-free: the first default pair (docs/solve.md, "Signals") whose two bands the file has codes
/// for; on each band the first code of the band's preference list, C1W only together with C2W.
/// Single frequency: the first band's civil code; divergence-free also needs a second band's
/// phase. `wanted` (`"C1C+C5X"`, `"C1C"`; checked by [`crate::parse_request`]) overrides: its
/// codes must be in the header, each on its own band with that band's frequency, wavelength and
/// phase. `None` when the file has no usable signals (or `wanted` is not valid).
pub fn plan_signals(
    header: &ObsHeader,
    system: Constellation,
    combination: Combination,
    wanted: Option<&str>,
) -> Option<SignalPlan> {
    let pairs = default_pairs(system);
    if pairs.is_empty() {
        return None;
    }
    // A code counts when RINEX defines it for the constellation (QZSS has no C1W, whatever a
    // header lists) and the header has it.
    let has = |c: &str| {
        ObsCode::parse(c)
            .filter(|c| obs::codes::is_valid(system, *c))
            .and_then(|c| header.code_index(system, c))
    };
    let first_of = |list: &[&'static str]| -> Option<(String, usize)> {
        list.iter().find_map(|c| has(c).map(|i| (c.to_string(), i)))
    };
    let civil = |band: Band| -> Option<(String, usize)> {
        let list: Vec<&'static str> = code_preference(band)
            .iter()
            .copied()
            .filter(|c| *c != "C1W")
            .collect();
        first_of(&list)
    };
    // (first code, band), optional (second code, band).
    type Pick = ((String, usize), Band, Option<((String, usize), Band)>);
    let pick: Pick = if let Some(w) = wanted {
        let (a, b) = crate::parse_request(system, w).ok()?;
        let band_a = crate::band_of(system, a)?;
        let ca = (a.to_string(), header.code_index(system, a)?);
        let cb = match b {
            Some(b) => Some((
                (b.to_string(), header.code_index(system, b)?),
                crate::band_of(system, b)?,
            )),
            None => None,
        };
        (ca, band_a, cb)
    } else {
        match combination {
            Combination::IonoFree => pairs.iter().find_map(|&(b1, b2)| {
                let c2 = first_of(code_preference(b2))?;
                let p_y = b1 == Band::L1 && c2.0 == "C2W" && has("C1W").is_some();
                let c1 = if p_y {
                    ("C1W".to_string(), has("C1W")?)
                } else {
                    civil(b1)?
                };
                Some((c1, b1, Some((c2, b2))))
            })?,
            _ => {
                let b1 = pairs[0].0;
                let c1 = civil(b1).or_else(|| first_of(code_preference(b1)))?;
                (c1, b1, None)
            }
        }
    };
    let (c1, b1, second) = pick;
    let p1 = first_of(phase_preference(b1))?;
    // The second band: the pair's; for divergence-free smoothing of one code, the first default
    // second band whose phase the file has.
    let (b2, c2) = match second {
        Some((c2, b2)) => (b2, Some(c2)),
        None => {
            let b2 = pairs
                .iter()
                .map(|p| p.1)
                .find(|&b| first_of(phase_preference(b)).is_some())
                .unwrap_or(pairs[0].1);
            (b2, None)
        }
    };
    let p2 = first_of(phase_preference(b2));
    let f1 = b1.frequency_hz();
    let f2 = b2.frequency_hz();
    let pair = FrequencyPair::new(f1, f2).ok();
    let (signals, label) = match (combination, &c2) {
        (Combination::IonoFree, Some((n2, _))) => {
            (Signals::pair(b1, b2), format!("{}+{}", c1.0, n2))
        }
        (Combination::IonoFree, None) => return None,
        (_, Some(_)) => return None,
        (Combination::DivergenceFree, None) => {
            p2.as_ref()?;
            (Signals::single(b1), c1.0.clone())
        }
        (Combination::Single, None) => (Signals::single(b1), c1.0.clone()),
    };
    Some(SignalPlan {
        system,
        label,
        combination,
        signals,
        codes: ObsCode::parse(&c1.0).and_then(|o1| {
            let o2 = match &c2 {
                Some((n2, _)) => ObsCode::parse(n2)?,
                None => o1,
            };
            Some([(o1, b1), (o2, if c2.is_some() { b2 } else { b1 })])
        }),
        code1: c1.1,
        code2: c2.map(|c| c.1),
        phase1: p1.1,
        phase2: p2.map(|p| p.1),
        lambda1_m: C_M_PER_S / f1,
        lambda2_m: C_M_PER_S / f2,
        pair,
        second_band: b2,
    })
}

/// Plan `index` of `primary`'s constellation (0: `primary` itself, i: fallback i - 1).
fn plan_at<'p>(
    fallbacks: &'p BTreeMap<Constellation, Vec<SignalPlan>>,
    primary: &'p SignalPlan,
    index: usize,
) -> &'p SignalPlan {
    match index {
        0 => primary,
        i => fallbacks
            .get(&primary.system)
            .and_then(|f| f.get(i - 1))
            .unwrap_or(primary),
    }
}

/// The plans a satellite may fall back to when the default plan's codes have no values for it
/// (a header listing C1W that the receiver left empty, as BNC writes for CUT0 2015): the other
/// combinations of the header's codes on the default plan's own bands, in preference order (the
/// same rules: C1W only with C2W). Each satellite keeps the first plan that has values at its
/// first epoch.
pub fn fallback_plans(
    header: &ObsHeader,
    system: Constellation,
    combination: Combination,
) -> Vec<SignalPlan> {
    let Some(primary) = plan_signals(header, system, combination, None) else {
        return Vec::new();
    };
    let has = |c: &str| {
        ObsCode::parse(c)
            .filter(|c| obs::codes::is_valid(system, *c))
            .and_then(|c| header.code_index(system, c))
            .is_some()
    };
    let mut specs: Vec<String> = Vec::new();
    for &(b1, b2) in default_pairs(system) {
        for c1 in code_preference(b1).iter().filter(|c| has(c)) {
            match combination {
                Combination::IonoFree => {
                    for c2 in code_preference(b2).iter().filter(|c| has(c)) {
                        if *c1 == "C1W" && *c2 != "C2W" {
                            continue;
                        }
                        specs.push(format!("{c1}+{c2}"));
                    }
                }
                _ => specs.push(c1.to_string()),
            }
        }
    }
    let mut out: Vec<SignalPlan> = Vec::new();
    for spec in specs {
        if spec == primary.label || out.iter().any(|p| p.label == spec) {
            continue;
        }
        // Only plans on the primary's bands: the same clock reference and group-delay terms,
        // another code on a band (C1C for an empty C1W). A fallback to other bands (E5b for
        // E5a) would mix clock models and health bits within a constellation.
        if let Some(p) = plan_signals(header, system, combination, Some(&spec))
            .filter(|p| p.signals == primary.signals)
        {
            out.push(p);
        }
    }
    out
}

/// Why an epoch has no solution.
#[derive(Debug, Clone, PartialEq)]
pub enum EpochStatus {
    /// Solved (with `excluded` telling of a fault exclusion).
    Solved,
    /// Too few lines of sight because satellites in view have no usable ephemeris (wrong-day
    /// or incomplete navigation files).
    NoEphemeris {
        /// Satellites seen without a usable ephemeris.
        missing: usize,
    },
    /// The solver's reason.
    Failed(SolveError),
}

impl EpochStatus {
    /// A short machine-readable status word for output files.
    pub fn word(&self) -> &'static str {
        match self {
            EpochStatus::Solved => "ok",
            EpochStatus::NoEphemeris { .. } => "no-ephemeris",
            EpochStatus::Failed(SolveError::TooFewSatellites { .. }) => "too-few-satellites",
            EpochStatus::Failed(SolveError::SingularGeometry) => "singular-geometry",
            EpochStatus::Failed(SolveError::NotConverged) => "not-converged",
            EpochStatus::Failed(SolveError::FaultNotExcluded { .. }) => "fault-not-excluded",
            EpochStatus::Failed(_) => "invalid-input",
        }
    }
}

/// What happened to one line of sight at one epoch. Built by the [`Engine`]: read its fields.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LosReport {
    /// The satellite.
    pub sat: Sat,
    /// Elevation (rad) from the prior position.
    pub elevation_rad: f64,
    /// Azimuth (rad).
    pub azimuth_rad: f64,
    /// Filter age k.
    pub k: u32,
    /// Smoothed-range σ from the propagator (m).
    pub sigma_propagated_m: f64,
    /// Smoothed-range σ of the direct (elevation-only) calibration (m), when the table has one.
    pub sigma_direct_m: Option<f64>,
    /// σ used to weight the line (m), all components; `None` when the line was not used.
    pub sigma_used_m: Option<f64>,
    /// Signal-in-space σ (m).
    pub sigma_sis_m: f64,
    /// Corrected smoothed range (m) given to the solver.
    pub range_m: f64,
    /// Satellite position at transmit time (ECEF, m).
    pub sat_pos_ecef_m: [f64; 3],
    /// Whether the filter restarted at this epoch.
    pub reset: bool,
    /// The receiver's loss-of-lock flag was set again right after a flagged epoch and the
    /// slip tests saw no jump: the filter continued ([`smooth::LliRule::FirstOfRun`]).
    pub lli_overruled: bool,
    /// The broadcast message whose ephemeris served (`None` for precise orbits).
    pub message: Option<obs::nav::NavMessage>,
    /// Code-bias correction added to the range (m, docs/algorithms/biases.md); `None` without
    /// bias files or when they have no bias for the line's codes (the range is uncorrected).
    pub code_bias_m: Option<f64>,
}

/// The result of one epoch. Built by the [`Engine`]: read its fields.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct EpochResult {
    /// Receive time (the file's time system).
    pub time: Epoch,
    /// Solved or why not.
    pub status: EpochStatus,
    /// The solution.
    pub solution: Option<Solution>,
    /// Lines of sight seen this epoch (used or not), in the solver's input order first.
    pub lines: Vec<LosReport>,
    /// Satellites of the selected systems without a usable ephemeris at this epoch.
    pub no_ephemeris: Vec<Sat>,
    /// Why, for each satellite of `no_ephemeris` (same order).
    pub missing_reasons: Vec<MissingReason>,
    /// Satellites seen whose only usable ephemerides say they are unhealthy (not used).
    pub unhealthy: Vec<Sat>,
}

struct LosState {
    filter: LineOfSight,
    /// 0: the constellation's plan; i > 0: its fallback plan i - 1 ([`fallback_plans`]).
    plan_index: usize,
}

/// Relative tolerance within which a run's interval and time constant are those of a table.
const SAME_SAMPLING_REL: f64 = 1e-3;

/// Whether the table's direct calibration (σ of the converged smoothed range) was made at the
/// interval `interval_s` and time constant `smoothing_s` of a run (a table without an interval
/// is taken at its word).
pub fn direct_calibration_applies(
    table: &CalibrationTable,
    interval_s: f64,
    smoothing_s: f64,
) -> bool {
    let same = |a: f64, b: f64| (a - b).abs() <= SAME_SAMPLING_REL * a.abs().max(b.abs());
    same(table.smoothing_s(), smoothing_s)
        && table.interval_s().map_or(true, |dt| same(dt, interval_s))
}

/// The positioning chain of one receiver.
pub struct Engine<'a> {
    config: EngineConfig,
    store: &'a dyn OrbitSource,
    plans: BTreeMap<Constellation, SignalPlan>,
    models: BTreeMap<Constellation, (ElevationModel, stochastic::CalibratedModel)>,
    los: BTreeMap<Sat, LosState>,
    prior_ecef_m: Option<[f64; 3]>,
    nominal_dt_s: Option<f64>,
    /// `Some((dt, T))` when the table's direct calibration is for another interval or time
    /// constant than the run's: the elevation-only σ is then the model's converged σ at the
    /// run's dt and T.
    direct_from_model: Option<(f64, f64)>,
    /// GLONASS slot → frequency channel, from the observation header.
    glonass_slots: BTreeMap<u8, i8>,
    /// Per constellation, the plans a satellite falls back to (none with `--signals`).
    fallbacks: BTreeMap<Constellation, Vec<SignalPlan>>,
    /// Constellations whose plan has had values for some satellite: no fallback any more.
    primary_seen: std::collections::BTreeSet<Constellation>,
    biases: Option<&'a crate::CodeBiases>,
}

/// Why an engine cannot be built: the crate's one error type, [`crate::Error`] (the engine's
/// variants: `NoSignals`, `NoModel`, `Smoothing`, `Setting`, `Filter`, `Model`).
pub type EngineError = crate::Error;

impl<'a> Engine<'a> {
    /// Builds the chain: chooses signals from the header and models from the table.
    pub fn new(
        header: &ObsHeader,
        store: &'a dyn OrbitSource,
        table: &CalibrationTable,
        config: EngineConfig,
    ) -> Result<Engine<'a>, EngineError> {
        config.validate()?;
        let mut plans = BTreeMap::new();
        let mut models = BTreeMap::new();
        let mut fallbacks = BTreeMap::new();
        for &system in &config.systems {
            let wanted = config.signal_override.get(&system).map(String::as_str);
            // Single frequency smooths with the divergence-free phase where a second frequency's
            // phase exists (no code-carrier divergence), else with its own phase.
            let plan = match config.combination {
                Combination::Single => {
                    plan_signals(header, system, Combination::DivergenceFree, wanted)
                        .or_else(|| plan_signals(header, system, Combination::Single, wanted))
                }
                c => plan_signals(header, system, c, wanted),
            }
            .ok_or(EngineError::NoSignals {
                system: system.letter(),
                combination: config.combination.as_str(),
            })?;
            let model = table
                .model_or_fallback(system.letter(), &plan.label, plan.combination)
                .or_else(|| {
                    table.model_or_fallback(system.letter(), &plan.label, config.combination)
                })
                .ok_or(EngineError::NoModel {
                    system: system.letter(),
                    combination: config.combination.as_str(),
                })?;
            models.insert(system, (model.error_model().clone(), model.clone()));
            if wanted.is_none() {
                fallbacks.insert(system, fallback_plans(header, system, plan.combination));
            }
            plans.insert(system, plan);
        }
        let nominal_dt_s =
            obs::interval::interval_before_epochs_s(config.interval_s, header.interval_s);
        let direct_from_model = nominal_dt_s
            .filter(|&dt| !direct_calibration_applies(table, dt, config.smoothing_s))
            .map(|dt| (dt, config.smoothing_s));
        let prior_ecef_m = header
            .approx_position_m
            .filter(|p| p.iter().map(|v| v * v).sum::<f64>() > 1e12);
        Ok(Engine {
            config,
            store,
            plans,
            models,
            los: BTreeMap::new(),
            prior_ecef_m,
            nominal_dt_s,
            glonass_slots: header.glonass_slots.iter().copied().collect(),
            fallbacks,
            primary_seen: std::collections::BTreeSet::new(),
            direct_from_model,
            biases: None,
        })
    }

    /// Corrects each line's codes with these code biases (docs/algorithms/biases.md): the
    /// range gains −c·b, b the bias of the codes against the ones the clock refers to.
    pub fn with_code_biases(mut self, biases: &'a crate::CodeBiases) -> Engine<'a> {
        self.biases = Some(biases);
        self
    }

    /// The signals chosen per constellation.
    pub fn plans(&self) -> impl Iterator<Item = &SignalPlan> {
        self.plans.values()
    }

    /// Processes one observation epoch (flags 0 and 1; other records give `None`): notes the
    /// plans the receiver tracks, takes a prior position, turns each satellite into a line of
    /// sight (`add_line`), weights the lines (`solver_lines`), solves, and names the outcome
    /// (`epoch_status`).
    pub fn process(&mut self, epoch: &ObsEpoch) -> Option<EpochResult> {
        if !epoch.flag().is_observation() {
            return None;
        }
        let t = epoch.epoch();
        self.note_tracked_plans(epoch);
        if self.prior_ecef_m.is_none() {
            self.prior_ecef_m = self.bootstrap(epoch);
        }
        let prior = self.prior_ecef_m;
        // The receiver's local frame, once per epoch.
        let frame = prior.map(|p| {
            let g = ecef_to_geodetic(p);
            (p, g, enu_rotation(g.lat_rad, g.lon_rad))
        });
        let tow_s = t.gps_week_tow_s().1;
        let mut acc = EpochLines {
            tide: crate::tides::ReceiverTide::at(self.config.solid_tide, prior, t),
            ..EpochLines::default()
        };
        for so in epoch.iter() {
            self.add_line(so, t, prior, frame.as_ref(), tow_s, &mut acc);
        }
        let (solver_lines, model_sigmas) = solver_lines(self.config.weighting, &acc.lines);
        let sandwich =
            (self.config.weighting == Weighting::Equal).then_some(model_sigmas.as_slice());
        let delays = RangeDelays {
            zenith: ZenithCache::default(),
            iono: acc.klob,
            klobuchar: self.config.klobuchar,
            tow_s,
        };
        let result = solve(
            &solver_lines,
            7,
            &delays,
            prior,
            &self.config.solver,
            sandwich,
        );
        if let Ok(s) = &result {
            self.prior_ecef_m = Some(s.pos_ecef_m);
        }
        let (status, solution) = epoch_status(result, acc.no_ephemeris.len());
        Some(EpochResult {
            time: t,
            status,
            solution,
            lines: acc.reports,
            no_ephemeris: acc.no_ephemeris,
            missing_reasons: acc.missing_reasons,
            unhealthy: acc.unhealthy,
        })
    }

    /// Once any satellite of a constellation has shown its plan's values, the plan is what the
    /// receiver tracks: new satellites wait for it instead of falling back.
    fn note_tracked_plans(&mut self, epoch: &ObsEpoch) {
        for so in epoch.iter() {
            if let Some(primary) = self.plans.get(&so.sat.system) {
                if !self.primary_seen.contains(&so.sat.system) && extract(primary, so.obs).is_some()
                {
                    self.primary_seen.insert(so.sat.system);
                }
            }
        }
    }

    /// One satellite of the epoch at `t`: its plan, observation, transmit-time state, elevation,
    /// filter update and σ budget, into `acc` (a line for the solver and its report, or why
    /// it has none).
    fn add_line(
        &mut self,
        so: obs::SatObs<'_>,
        t: Epoch,
        prior: Option<[f64; 3]>,
        frame: Option<&([f64; 3], Geodetic, [[f64; 3]; 3])>,
        tow_s: f64,
        acc: &mut EpochLines,
    ) {
        let t_ns = t.gpst_ns();
        let mask_rad = self.config.elevation_mask_deg.to_radians();
        let converge_s = CONVERGED_T_FACTOR * self.config.smoothing_s;
        let Some(primary) = self.plans.get(&so.sat.system) else {
            return;
        };
        // A satellite keeps the plan it started with; a new one takes the first plan whose
        // codes have values for it.
        let plan_index = match self.los.get(&so.sat) {
            Some(l) => l.plan_index,
            None => self.first_plan_with_values(primary, so.obs),
        };
        let plan = plan_at(&self.fallbacks, primary, plan_index);
        if !self.config.beidou_geo
            && so.sat.system == Constellation::BeiDou
            && obs::nav::is_beidou_geo(so.sat.prn)
        {
            return;
        }
        let channel_plan;
        let plan = if so.sat.system == Constellation::Glonass {
            match self.glonass_channel(so.sat) {
                Some(k) => {
                    channel_plan = plan.on_channel(k);
                    &channel_plan
                }
                None => {
                    acc.no_ephemeris.push(so.sat);
                    acc.missing_reasons.push(MissingReason::NoFrequencyChannel);
                    return;
                }
            }
        } else {
            plan
        };
        let Some(ob) = extract(plan, so.obs) else {
            return;
        };
        let state = match self.sat_state(so.sat, t, ob.code1_m, plan.signals) {
            Ok(state) => state,
            Err(e) => {
                acc.no_ephemeris.push(so.sat);
                acc.missing_reasons.push(match e {
                    crate::Error::UnsupportedSignal { .. } => MissingReason::NoGroupDelay,
                    // Asked at the transmit time, where the selection looked.
                    _ => self
                        .store
                        .why_missing(so.sat, t.add_ns(-flight_ns(ob.code1_m))),
                });
                return;
            }
        };
        if !state.healthy {
            acc.unhealthy.push(so.sat);
            return;
        }
        let (az, el) = match &frame {
            Some((p, _, r)) => azimuth_elevation_in(p, r, state.pos_ecef_m),
            None => (0.0, std::f64::consts::FRAC_PI_2),
        };
        let (model, calibrated) = match self.models.get(&so.sat.system) {
            Some(m) => (&m.0, &m.1),
            None => return,
        };
        let los = match self.los.get_mut(&so.sat) {
            Some(l) => l,
            None => {
                let cfg =
                    smoother_config(&self.config, plan.combination, plan.pair, self.nominal_dt_s);
                let Ok(filter) = LineOfSight::new(cfg) else {
                    return;
                };
                self.los
                    .entry(so.sat)
                    .or_insert(LosState { filter, plan_index })
            }
        };
        let Ok(s) = los.filter.update(t_ns, &ob, el, model) else {
            return;
        };
        // Signal in space: the constellation's σ and what the group delay approximates.
        let sis = self
            .config
            .sis
            .for_line(so.sat, state.pos_ecef_m)
            .hypot(C_M_PER_S * state.group_delay_sigma_s);
        let tropo_sigma = self.config.tropo_zenith_sigma_m * tropo_mapping(el);
        let direct = match self.direct_from_model {
            None => calibrated.sigma_smoothed_m_at(el),
            Some((dt_s, t_s)) => model.params_at(el).converged_smoothed_sigma_m(dt_s, t_s),
        };
        let iono_sigma = match (plan.combination, self.config.klobuchar, &frame) {
            (Combination::IonoFree, _, _) | (_, None, _) | (_, _, None) => 0.0,
            (_, Some((a, b)), Some((_, g, _))) => {
                self.config.iono_residual_share * klobuchar_l1_m(a, b, *g, az, el, tow_s)
            }
        };
        let base2 = sis * sis + tropo_sigma * tropo_sigma + iono_sigma * iono_sigma;
        let converged = s.since_reset_s + self.nominal_dt_s.unwrap_or(0.0) >= converge_s - 1e-6;
        let (model_sigma, weight_sigma) =
            line_sigmas(self.config.weighting, s.sigma_m, base2, direct, converged);
        // Code biases: the codes referred to the ones the satellite clock is defined for.
        let code_bias_m = match (self.biases, plan.codes) {
            (Some(b), Some(codes)) => b
                .line_bias_s(so.sat, codes, plan.code2.is_some(), state.message, t)
                .map(|s| -C_M_PER_S * s),
            _ => None,
        };
        let range_m = s.range_m
            + C_M_PER_S * state.clock_s
            + code_bias_m.unwrap_or(0.0)
            + acc
                .tide
                .map_or(0.0, |d| d.range_correction_m(state.pos_ecef_m));
        let usable =
            prior.is_some() && el >= mask_rad && weight_sigma.is_some() && s.sigma_m.is_finite();
        let report = LosReport {
            sat: so.sat,
            elevation_rad: el,
            azimuth_rad: az,
            k: s.k,
            sigma_propagated_m: s.sigma_m,
            sigma_direct_m: direct,
            sigma_used_m: if usable { weight_sigma } else { None },
            sigma_sis_m: sis,
            range_m,
            sat_pos_ecef_m: state.pos_ecef_m,
            reset: s.reset.is_some(),
            lli_overruled: s.lli_overruled,
            message: state.message,
            code_bias_m,
        };
        if usable {
            let sigma_m = weight_sigma.unwrap_or(model_sigma);
            acc.lines.push((
                Line {
                    clock_group: so.sat.system.index(),
                    sat_pos_ecef_m: state.pos_ecef_m,
                    range_m,
                    sigma_m,
                },
                model_sigma,
            ));
            // Klobuchar gives the L1 delay; another band's is (f_L1 / f)² times it.
            acc.klob.push(klobuchar_scale(
                plan.combination,
                plan.signals.first.frequency_hz(),
            ));
            acc.reports.insert(acc.lines.len() - 1, report);
        } else {
            acc.reports.push(report);
        }
    }

    /// Satellite state at transmit time for a receive time `t` and a pseudorange.
    fn sat_state(
        &self,
        sat: Sat,
        t: Epoch,
        code_m: f64,
        signals: Signals,
    ) -> Result<SatState, crate::Error> {
        let sel = Selection {
            signals: Some(signals),
            allow_unhealthy: true,
        };
        self.store.state_at_transmit(sat, t, code_m, sel)
    }

    /// The index of the first plan of the satellite's constellation (0: `primary`, i: fallback
    /// i - 1) whose codes have values in `obs`; 0 when none has, and 0 once the constellation's
    /// plan has had values for any satellite (a rising satellite not yet tracking C1W waits for
    /// it rather than taking C1C for its whole pass).
    fn first_plan_with_values(&self, primary: &SignalPlan, obs: &[obs::Obs]) -> usize {
        if extract(primary, obs).is_some() || self.primary_seen.contains(&primary.system) {
            return 0;
        }
        self.fallbacks
            .get(&primary.system)
            .and_then(|f| f.iter().position(|p| extract(p, obs).is_some()))
            .map_or(0, |i| i + 1)
    }

    /// The signals in use per constellation, with the number of satellites on each (the
    /// constellation's plan and any fallback a satellite took), in plan order.
    pub fn plan_use(&self) -> Vec<(Constellation, String, usize)> {
        let mut out: Vec<(Constellation, String, usize)> = Vec::new();
        for (sat, l) in &self.los {
            let Some(primary) = self.plans.get(&sat.system) else {
                continue;
            };
            let label = plan_at(&self.fallbacks, primary, l.plan_index)
                .label
                .clone();
            match out.iter_mut().find(|e| e.0 == sat.system && e.1 == label) {
                Some(e) => e.2 += 1,
                None => out.push((sat.system, label, 1)),
            }
        }
        out
    }

    /// The FDMA frequency channel of a GLONASS satellite: the observation header's
    /// `GLONASS SLOT / FRQ #`, else its navigation records.
    fn glonass_channel(&self, sat: Sat) -> Option<i8> {
        glonass_channel_of(&self.glonass_slots, self.store, sat)
    }

    /// A first position from raw codes (equal weights), when there is no prior.
    fn bootstrap(&self, epoch: &ObsEpoch) -> Option<[f64; 3]> {
        let t = epoch.epoch();
        let mut lines = Vec::new();
        for so in epoch.iter() {
            let Some(primary) = self.plans.get(&so.sat.system) else {
                continue;
            };
            let plan = plan_at(
                &self.fallbacks,
                primary,
                self.first_plan_with_values(primary, so.obs),
            );
            let channel_plan;
            let plan = if so.sat.system == Constellation::Glonass {
                let Some(k) = self.glonass_channel(so.sat) else {
                    continue;
                };
                channel_plan = plan.on_channel(k);
                &channel_plan
            } else {
                plan
            };
            let Some(ob) = extract(plan, so.obs) else {
                continue;
            };
            let Ok(state) = self.sat_state(so.sat, t, ob.code1_m, plan.signals) else {
                continue;
            };
            lines.extend(raw_code_line(plan, &ob, so.sat, &state));
        }
        raw_code_fix(&lines, &TropoOnly, &self.config.solver)
    }
}

/// The line of sight of a raw-code first fix: the plan's code (iono-free when the plan
/// combines two), the satellite clock applied, σ 10 m (equal weights); none for an unhealthy
/// satellite.
pub(crate) fn raw_code_line(
    plan: &SignalPlan,
    ob: &Observation,
    sat: Sat,
    state: &SatState,
) -> Option<Line> {
    if !state.healthy {
        return None;
    }
    let code_m = match (plan.combination, plan.pair, ob.code2_m) {
        (Combination::IonoFree, Some(pair), Some(c2)) => pair.iono_free(ob.code1_m, c2),
        _ => ob.code1_m,
    };
    Some(Line {
        clock_group: sat.system.index(),
        sat_pos_ecef_m: state.pos_ecef_m,
        range_m: code_m + C_M_PER_S * state.clock_s,
        sigma_m: 10.0,
    })
}

/// The position of a raw-code first fix from [`raw_code_line`]s: `solver` without its
/// integrity test, a clock per constellation; none when it fails or is not finite.
pub(crate) fn raw_code_fix(
    lines: &[Line],
    delays: &dyn Delays,
    solver: &SolverConfig,
) -> Option<[f64; 3]> {
    let cfg = SolverConfig {
        p_false_alarm: None,
        ..*solver
    };
    solve(lines, 7, delays, None, &cfg, None)
        .ok()
        .map(|s| s.pos_ecef_m)
        .filter(|p| p.iter().all(|v| v.is_finite()))
}

/// What the lines of sight of one epoch gave: the solver's lines with their model σ, the
/// reports (the solver's lines first, in their order), the satellites without an ephemeris
/// and why, the unhealthy ones, and each solver line's Klobuchar scale.
#[derive(Default)]
struct EpochLines {
    /// The solid Earth tide of the epoch at the receiver (none when off or before a position).
    tide: Option<crate::tides::ReceiverTide>,
    lines: Vec<(Line, f64)>,
    reports: Vec<LosReport>,
    no_ephemeris: Vec<Sat>,
    missing_reasons: Vec<MissingReason>,
    unhealthy: Vec<Sat>,
    klob: Vec<Option<f64>>,
}

/// The σ of one line of sight: the model σ, √(σ_propagated² + `base_variance_m2`) (σ_SIS,
/// troposphere and ionosphere residuals in quadrature), and the σ its weight uses: the
/// model σ (propagated and equal weighting) or, for elevation-only weighting, √(σ_direct² +
/// `base_variance_m2`) once the filter has `converged`, else none (the line waits).
fn line_sigmas(
    weighting: Weighting,
    propagated_m: f64,
    base_variance_m2: f64,
    direct_m: Option<f64>,
    converged: bool,
) -> (f64, Option<f64>) {
    let model_sigma = (propagated_m * propagated_m + base_variance_m2).sqrt();
    let weight_sigma = match weighting {
        Weighting::Propagated | Weighting::Equal => Some(model_sigma),
        Weighting::Elevation => match (converged, direct_m) {
            (true, Some(d)) => Some((d * d + base_variance_m2).sqrt()),
            _ => None,
        },
    };
    (model_sigma, weight_sigma)
}

/// The factor of the Klobuchar L1 delay on the first signal of a line, (f_L1 / f)²; `None`
/// for the iono-free combination (no ionosphere left).
fn klobuchar_scale(combination: Combination, first_frequency_hz: f64) -> Option<f64> {
    match combination {
        Combination::IonoFree => None,
        _ => Some((F_L1_HZ / first_frequency_hz).powi(2)),
    }
}

/// The filter settings of a new line of sight: the variant of the combination, the plan's
/// frequency pair, the run's loss-of-lock rule, propagator form, σ_Φ and Hatch constant T
/// (with the run's nominal interval when known).
fn smoother_config(
    config: &EngineConfig,
    combination: Combination,
    pair: Option<FrequencyPair>,
    nominal_dt_s: Option<f64>,
) -> SmootherConfig {
    let mut cfg = SmootherConfig::default();
    cfg.variant = match combination {
        Combination::IonoFree => Variant::IonoFree,
        Combination::DivergenceFree => Variant::DivergenceFree,
        Combination::Single => Variant::SingleFrequency,
    };
    cfg.pair = pair;
    cfg.slips.lli = config.lli;
    cfg.form = config.propagator;
    cfg.sigma_phase_m = config.sigma_phase_m;
    cfg.hatch = smooth::HatchConfig::new(config.smoothing_s, nominal_dt_s).unwrap_or_default();
    cfg
}

/// The solver's lines of an epoch and each one's model σ (for the covariance). Equal
/// weighting gives every line one common σ, the RMS of the model σ, which keeps the test
/// statistic scaled; the covariance then goes through the sandwich
/// (HᵀWH)⁻¹HᵀWΣWH(HᵀWH)⁻¹ with the model σ. Otherwise the weights are the model.
fn solver_lines(weighting: Weighting, lines: &[(Line, f64)]) -> (Vec<Line>, Vec<f64>) {
    let mut solver_lines: Vec<Line> = lines.iter().map(|l| l.0).collect();
    if weighting == Weighting::Equal && !lines.is_empty() {
        let rms = (lines.iter().map(|l| l.1 * l.1).sum::<f64>() / lines.len() as f64).sqrt();
        for l in &mut solver_lines {
            l.sigma_m = rms;
        }
    }
    (solver_lines, lines.iter().map(|l| l.1).collect())
}

/// The status of an epoch from the solver's result: solved, or the failure; missing
/// ephemerides (`missing` satellites) are the reason only when those lines would have
/// sufficed.
fn epoch_status(
    result: Result<Solution, SolveError>,
    missing: usize,
) -> (EpochStatus, Option<Solution>) {
    match result {
        Ok(s) => (EpochStatus::Solved, Some(s)),
        Err(SolveError::TooFewSatellites { n, unknowns })
            if missing > 0 && n + missing >= unknowns =>
        {
            (EpochStatus::NoEphemeris { missing }, None)
        }
        Err(e) => (EpochStatus::Failed(e), None),
    }
}

/// Azimuth (0..2π from north) and elevation (rad) of a satellite from a receiver with its ENU
/// rotation.
fn azimuth_elevation_in(rx: &[f64; 3], r: &[[f64; 3]; 3], sat: [f64; 3]) -> (f64, f64) {
    let d = [sat[0] - rx[0], sat[1] - rx[1], sat[2] - rx[2]];
    let enu = r.map(|row| row[0] * d[0] + row[1] * d[1] + row[2] * d[2]);
    let horiz = enu[0].hypot(enu[1]);
    let az = enu[0].atan2(enu[1]).rem_euclid(std::f64::consts::TAU);
    (az, enu[2].atan2(horiz))
}

/// Codes and phases (m) of one satellite for a plan; `None` when a code of the plan is missing.
pub(crate) fn extract(plan: &SignalPlan, obs: &[obs::Obs]) -> Option<Observation> {
    let v = |i: usize| obs.get(i).and_then(|o| o.value);
    let code1_m = v(plan.code1)?;
    let code2_m = plan.code2.and_then(v);
    if plan.code2.is_some() && code2_m.is_none() {
        return None;
    }
    let p1 = obs.get(plan.phase1);
    let p2 = plan.phase2.and_then(|i| obs.get(i));
    let lli = p1.is_some_and(|o| o.loss_of_lock()) || p2.is_some_and(|o| o.loss_of_lock());
    Some(Observation {
        code1_m,
        code2_m,
        phase1_m: p1.and_then(|o| o.value).map(|c| c * plan.lambda1_m),
        phase2_m: p2.and_then(|o| o.value).map(|c| c * plan.lambda2_m),
        lli,
    })
}

struct TropoOnly;

impl Delays for TropoOnly {
    fn delay_m(&self, _: usize, rx: &Geodetic, el: f64, _: f64) -> f64 {
        troposphere_delay_m(*rx, el)
    }

    fn uses_azimuth(&self, _: usize) -> bool {
        false
    }
}

struct RangeDelays {
    zenith: ZenithCache,
    /// Per solver line: `Some(scale)` when the Klobuchar delay applies (scale for the band).
    iono: Vec<Option<f64>>,
    klobuchar: Option<([f64; 4], [f64; 4])>,
    tow_s: f64,
}

/// The zenith troposphere delay of the last receiver position asked for: every line of an
/// iteration shares it, so the Saastamoinen model runs once per iteration, not once per line.
#[derive(Default)]
struct ZenithCache(std::cell::Cell<Option<(f64, f64, f64)>>);

impl ZenithCache {
    fn slant_m(&self, rx: &Geodetic, el: f64) -> f64 {
        let zenith = match self.0.get() {
            Some((lat, h, z)) if lat == rx.lat_rad && h == rx.height_m => z,
            _ => {
                let (zhd, zwd) = saastamoinen_zenith_m(*rx);
                self.0.set(Some((rx.lat_rad, rx.height_m, zhd + zwd)));
                zhd + zwd
            }
        };
        zenith * tropo_mapping(el)
    }
}

impl Delays for RangeDelays {
    fn delay_m(&self, index: usize, rx: &Geodetic, el: f64, az: f64) -> f64 {
        let tropo = self.zenith.slant_m(rx, el);
        let iono = match (self.iono.get(index).copied().flatten(), self.klobuchar) {
            (Some(scale), Some((a, b))) => scale * klobuchar_l1_m(a, b, *rx, az, el, self.tow_s),
            _ => 0.0,
        };
        tropo + iono
    }

    fn uses_azimuth(&self, index: usize) -> bool {
        self.klobuchar.is_some() && self.iono.get(index).copied().flatten().is_some()
    }
}

#[cfg(test)]
mod tests;
