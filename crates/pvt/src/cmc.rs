//! Code-minus-carrier arcs for the calibration of the error model (ALGORITHM.md §4, steps 1-2):
//! from observation epochs, an orbit source (for the elevation) and a station position to
//! per-line-of-sight arcs of [`stochastic::CmcSample`], split where the Hatch filter resets.
//!
//! Glue only: the signals come from [`crate::engine::plan_signals`] (GPS iono-free prefers
//! C1W+C2W, Galileo E1+E5a), the arcs from the reset rules of [`smooth::LineOfSight`] (loss of
//! lock, geometry-free extrapolation and Melbourne-Wübbena slip tests, gaps, missing phase,
//! code-carrier jumps), the fitting from `stochastic`. A sample is y = P − Φ of the
//! combination (iono-free: P_IF − L_IF, phase cycles × wavelength), at the elevation of the
//! broadcast (or precise) orbit seen from the station. Arcs are kept down to the horizon: the
//! elevation mask belongs to the calibration's bins, not to the arcs.
//!
//! ```no_run
//! # fn demo(header: &obs::ObsHeader, epochs: &[obs::ObsEpoch], orbits: &pvt::EphemerisStore)
//! # -> Result<(), Box<dyn std::error::Error>> {
//! use pvt::cmc::{CmcArcs, CmcConfig};
//! use stochastic::{CalibrationAccumulator, CalibrationConfig, Combination};
//!
//! let config = CmcConfig::new(vec![obs::Constellation::Gps], Combination::IonoFree);
//! let mut arcs = CmcArcs::new(header, orbits, None, config)?;
//! for e in epochs {
//!     arcs.push(e);
//! }
//! let out = arcs.finish();
//! let mut acc = CalibrationAccumulator::new(CalibrationConfig::new(30.0))?;
//! for arc in &out.arcs {
//!     acc.add_arc_with_direct(&arc.key, &arc.samples)?;
//! }
//! let table = acc.finish()?.table;
//! # let _ = table; Ok(()) }
//! ```

use std::collections::BTreeMap;

use obs::{Constellation, ObsEpoch, ObsHeader, Sat};
use smooth::{LineOfSight, Observation, ResetReason, SlipConfig, SmootherConfig, Variant};
use stochastic::{CmcSample, Combination, ModelKey, ModelParams};

use crate::constants::C_M_PER_S;
use crate::engine::{
    extract, plan_signals, raw_code_fix, raw_code_line, EngineError, OrbitSource, SignalPlan,
};
use crate::geodesy::azimuth_elevation;
use crate::lsq::{NoDelays, SolverConfig};
use crate::orbit::store::Selection;

/// Settings of the arc builder. [`CmcConfig::new`] gives the defaults.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CmcConfig {
    /// Constellations (GPS and Galileo have signal plans).
    pub systems: Vec<Constellation>,
    /// Code/phase combination. Iono-free and divergence-free have no code-carrier divergence;
    /// single frequency carries twice the ionospheric rate in y (a trend, not noise).
    pub combination: Combination,
    /// Explicit signal choice per constellation (`"C1C+C2W"`), overriding the default plan.
    pub signal_override: BTreeMap<Constellation, String>,
    /// Reset thresholds: the same as the positioning filter's ([`SlipConfig::default`]).
    pub slips: SlipConfig,
    /// The nominal epoch interval (s) learnt from the epochs ([`obs::interval`]); `None` takes
    /// the header's INTERVAL (and without one, each filter's smallest spacing).
    pub interval_s: Option<f64>,
}

impl CmcConfig {
    /// Default plans and reset thresholds for these constellations and combination.
    pub fn new(systems: Vec<Constellation>, combination: Combination) -> Self {
        CmcConfig {
            systems,
            combination,
            signal_override: BTreeMap::new(),
            slips: SlipConfig::default(),
            interval_s: None,
        }
    }
}

/// One uninterrupted arc of one line of sight.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CmcArc {
    /// The satellite.
    pub sat: Sat,
    /// System, signals (the plan's label, e.g. `C1W+C2W`) and combination.
    pub key: ModelKey,
    /// Why the arc started (the filter reset at its first sample).
    pub start: ResetReason,
    /// GLONASS: the satellite's FDMA frequency channel (its arcs pool with the other
    /// channels' under one model; [`glonass_channel_spread`] checks that).
    pub channel: Option<i8>,
    /// Samples, times strictly increasing (GPS time in ns).
    pub samples: Vec<CmcSample>,
}

/// Counts of what the builder saw and did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct CmcStats {
    /// Observation epochs processed.
    pub epochs: u64,
    /// Epochs skipped because no station position was known yet (no header position and no
    /// raw-code solution so far).
    pub epochs_without_position: u64,
    /// Code-minus-carrier samples produced.
    pub samples: u64,
    /// Satellite records of a planned system without the plan's codes.
    pub missing_code: u64,
    /// Records without a usable (healthy) orbit at that time.
    pub no_orbit: u64,
    /// Records with the codes but not the phases the combination needs (each also resets).
    pub missing_phase: u64,
    /// Arc starts by reason: first sight (or first phase after epochs without one).
    pub starts: u64,
    /// Arc starts on the receiver's loss-of-lock indicator.
    pub loss_of_lock: u64,
    /// Arc starts on a gap longer than [`SlipConfig::max_gap_s`].
    pub gaps: u64,
    /// Arc starts on the geometry-free extrapolation test.
    pub geometry_free_slips: u64,
    /// Arc starts on the Melbourne-Wübbena test.
    pub melbourne_wubbena_slips: u64,
    /// Arc starts on a code-carrier jump.
    pub code_carrier_jumps: u64,
    /// GLONASS records of satellites whose frequency channel neither the header's
    /// `GLONASS SLOT / FRQ #` nor the navigation records give.
    pub no_frequency_channel: u64,
}

/// What [`CmcArcs::finish`] returns.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CmcOutput {
    /// Every arc, by satellite then time.
    pub arcs: Vec<CmcArc>,
    /// Counts.
    pub stats: CmcStats,
    /// The station position used for the elevations (ECEF, m), if one was known.
    pub station_ecef_m: Option<[f64; 3]>,
}

struct Track {
    filter: LineOfSight,
    current: Option<CmcArc>,
    /// The satellite's plan: its constellation's, for GLONASS on its frequency channel.
    plan: SignalPlan,
    /// GLONASS: the frequency channel.
    channel: Option<i8>,
}

/// Builds code-minus-carrier arcs from a stream of observation epochs of one receiver.
pub struct CmcArcs<'a> {
    /// The header's GLONASS frequency channels by slot (the navigation records' otherwise).
    glonass_slots: BTreeMap<u8, i8>,
    orbits: &'a dyn OrbitSource,
    plans: BTreeMap<Constellation, SignalPlan>,
    smoother: BTreeMap<Constellation, SmootherConfig>,
    combination: Combination,
    station_ecef_m: Option<[f64; 3]>,
    tracks: BTreeMap<Sat, Track>,
    arcs: Vec<CmcArc>,
    stats: CmcStats,
    /// Reset decisions do not depend on the error model; the filter still wants one.
    model: ModelParams,
}

impl<'a> CmcArcs<'a> {
    /// Chooses the signals of every system from the header. `station_ecef_m` positions the
    /// elevations; `None` takes the header's APPROX POSITION XYZ (metre-level, enough for an
    /// elevation), or, without one, a raw-code least-squares position from the first epoch
    /// that gives one. Fails when a system has no usable signals.
    pub fn new(
        header: &ObsHeader,
        orbits: &'a dyn OrbitSource,
        station_ecef_m: Option<[f64; 3]>,
        config: CmcConfig,
    ) -> Result<Self, EngineError> {
        config.slips.validate().map_err(EngineError::Filter)?;
        let nominal_dt_s =
            obs::interval::interval_before_epochs_s(config.interval_s, header.interval_s);
        let hatch = smooth::HatchConfig::new(smooth::DEFAULT_SMOOTHING_S, nominal_dt_s)
            .map_err(EngineError::Filter)?;
        let mut plans = BTreeMap::new();
        let mut smoother = BTreeMap::new();
        for &system in &config.systems {
            let wanted = config.signal_override.get(&system).map(String::as_str);
            let plan = plan_signals(header, system, config.combination, wanted).ok_or(
                EngineError::NoSignals {
                    system: system.letter(),
                    combination: config.combination.as_str(),
                },
            )?;
            let variant = match config.combination {
                Combination::IonoFree => Variant::IonoFree,
                Combination::DivergenceFree => Variant::DivergenceFree,
                Combination::Single => Variant::SingleFrequency,
            };
            let mut smoother_config = SmootherConfig::default();
            smoother_config.variant = variant;
            smoother_config.pair = plan.frequency_pair();
            smoother_config.hatch = hatch;
            smoother_config.slips = config.slips;
            smoother.insert(system, smoother_config);
            plans.insert(system, plan);
        }
        let station_ecef_m = station_ecef_m.or(header
            .approx_position_m
            .filter(|p| p.iter().map(|v| v * v).sum::<f64>() > 1e12));
        Ok(CmcArcs {
            orbits,
            glonass_slots: header.glonass_slots.iter().copied().collect(),
            plans,
            smoother,
            combination: config.combination,
            station_ecef_m,
            tracks: BTreeMap::new(),
            arcs: Vec::new(),
            stats: CmcStats::default(),
            model: ModelParams::new(1.0, 0.0, 1.0, 0.0).map_err(EngineError::Model)?,
        })
    }

    /// The signals chosen per constellation.
    pub fn plans(&self) -> impl Iterator<Item = &SignalPlan> {
        self.plans.values()
    }

    /// The station position in use (ECEF, m).
    pub fn station_ecef_m(&self) -> Option<[f64; 3]> {
        self.station_ecef_m
    }

    /// Processes one epoch (flags 0 and 1; other records are ignored).
    pub fn push(&mut self, epoch: &ObsEpoch) {
        if !epoch.flag().is_observation() {
            return;
        }
        self.stats.epochs += 1;
        if self.station_ecef_m.is_none() {
            self.station_ecef_m = self.raw_position(epoch);
        }
        let Some(rx) = self.station_ecef_m else {
            self.stats.epochs_without_position += 1;
            return;
        };
        let t = epoch.epoch();
        let t_ns = t.gpst_ns();
        let model = self.model;
        let sel = Selection {
            signals: None,
            allow_unhealthy: false,
        };
        for so in epoch.iter() {
            let (Some(plan), Some(cfg)) = (
                self.plans.get(&so.sat.system),
                self.smoother.get(&so.sat.system),
            ) else {
                continue;
            };
            let Some(ob) = extract(plan, so.obs) else {
                self.stats.missing_code += 1;
                continue;
            };
            // Transmit time from the code; the light-time Earth rotation (~1e-5 rad of
            // elevation) and the satellite clock (< 1 ms) do not matter for a 5° bin.
            let t_tx = t.add_ns(-((ob.code1_m / C_M_PER_S) * 1e9).round() as i64);
            let state = match self.orbits.state(so.sat, t_tx, sel) {
                Ok(s) if s.healthy => s,
                _ => {
                    self.stats.no_orbit += 1;
                    continue;
                }
            };
            let (_, el) = azimuth_elevation(rx, state.pos_ecef_m);
            let track = match self.tracks.get_mut(&so.sat) {
                Some(t) => t,
                None => {
                    // GLONASS FDMA: the satellite's own wavelengths and frequency pair; its
                    // arcs pool with the other channels' under the constellation's signals.
                    let mut cfg = *cfg;
                    let mut channel = None;
                    let plan = if so.sat.system == Constellation::Glonass {
                        let known = crate::engine::glonass_channel_of(
                            &self.glonass_slots,
                            self.orbits,
                            so.sat,
                        );
                        let Some(k) = known else {
                            self.stats.no_frequency_channel += 1;
                            continue;
                        };
                        let on = plan.on_channel(k);
                        cfg.pair = on.frequency_pair();
                        channel = Some(k);
                        on
                    } else {
                        plan.clone()
                    };
                    let Ok(filter) = LineOfSight::new(cfg) else {
                        continue;
                    };
                    self.tracks.entry(so.sat).or_insert(Track {
                        filter,
                        current: None,
                        plan,
                        channel,
                    })
                }
            };
            // GLONASS: the phases again in the satellite's own wavelengths (the codes, read
            // above, are the same).
            let ob = match track.channel {
                Some(_) => extract(&track.plan, so.obs).unwrap_or(ob),
                None => ob,
            };
            let Ok(out) = track.filter.update(t_ns, &ob, el, &model) else {
                continue;
            };
            let Some(cmc_m) = code_minus_carrier(self.combination, &track.plan, &ob) else {
                // Missing phase: the filter reset and gave the raw code; the arc ends here.
                self.stats.missing_phase += 1;
                if let Some(a) = track.current.take() {
                    self.arcs.push(a);
                }
                continue;
            };
            if let Some(reason) = out.reset {
                count_reset(&mut self.stats, reason);
                if let Some(a) = track.current.take() {
                    self.arcs.push(a);
                }
                track.current = Some(CmcArc {
                    sat: so.sat,
                    key: ModelKey::new(
                        so.sat.system.letter(),
                        plan.label.clone(),
                        plan.combination,
                    ),
                    start: reason,
                    channel: track.channel,
                    samples: Vec::new(),
                });
            }
            if let Some(a) = track.current.as_mut() {
                a.samples.push(CmcSample {
                    t_ns,
                    cmc_m,
                    elevation_rad: el,
                });
                self.stats.samples += 1;
            }
        }
    }

    /// Closes every open arc and returns all arcs (by satellite, then time) with the counts.
    pub fn finish(mut self) -> CmcOutput {
        for (_, t) in std::mem::take(&mut self.tracks) {
            if let Some(a) = t.current {
                self.arcs.push(a);
            }
        }
        let mut arcs = self.arcs;
        arcs.sort_by_key(|a| (a.sat, a.samples.first().map_or(0, |s| s.t_ns)));
        CmcOutput {
            arcs,
            stats: self.stats,
            station_ecef_m: self.station_ecef_m,
        }
    }

    /// A position from the epoch's raw codes (equal weights, no delays: metre-level at best,
    /// plenty for elevations).
    fn raw_position(&self, epoch: &ObsEpoch) -> Option<[f64; 3]> {
        let t = epoch.epoch();
        let sel = Selection {
            signals: None,
            allow_unhealthy: false,
        };
        let mut lines = Vec::new();
        for so in epoch.iter() {
            let Some(plan) = self.plans.get(&so.sat.system) else {
                continue;
            };
            let Some(ob) = extract(plan, so.obs) else {
                continue;
            };
            let Ok(state) = self.orbits.state_at_transmit(so.sat, t, ob.code1_m, sel) else {
                continue;
            };
            lines.extend(raw_code_line(plan, &ob, so.sat, &state));
        }
        raw_code_fix(&lines, &NoDelays, &SolverConfig::default())
    }
}

/// y = code − phase of the combination (m); `None` when a phase it needs is absent.
/// How one GLONASS frequency channel's code-minus-carrier noise compares with the pool of all
/// channels ([`glonass_channel_spread`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ChannelSpread {
    /// The FDMA channel k.
    pub channel: i8,
    /// Arcs of at least the minimum length.
    pub arcs: usize,
    /// Their samples above [`SPREAD_MIN_ELEVATION_DEG`].
    pub samples: usize,
    /// RMS of code-minus-carrier about each arc's mean, those samples (m).
    pub rms_m: f64,
    /// `rms_m` over the pooled channels' RMS.
    pub ratio: f64,
}

/// Elevation above which [`glonass_channel_spread`] compares the channels: the noise there
/// changes little with elevation, so channels seen at different elevations compare fairly.
pub const SPREAD_MIN_ELEVATION_DEG: f64 = 30.0;

/// Whether pooling GLONASS's channels under one model is consistent: per channel, the RMS of
/// code-minus-carrier about each arc's mean (arcs of at least `min_samples` samples, samples
/// above [`SPREAD_MIN_ELEVATION_DEG`]) and its ratio to the pooled RMS. Returns the pooled RMS
/// (m) and the channels in increasing order; empty without GLONASS arcs. The inter-frequency
/// code biases are constant per channel and leave the arcs' means, not this spread.
pub fn glonass_channel_spread(arcs: &[CmcArc], min_samples: usize) -> (f64, Vec<ChannelSpread>) {
    let min_el = SPREAD_MIN_ELEVATION_DEG.to_radians();
    // Per channel: arcs, samples, sum of squares.
    let mut per: BTreeMap<i8, (usize, usize, f64)> = BTreeMap::new();
    for arc in arcs {
        let Some(k) = arc.channel else {
            continue;
        };
        if arc.samples.len() < min_samples.max(2) {
            continue;
        }
        let n = arc.samples.len() as f64;
        let mean = arc.samples.iter().map(|s| s.cmc_m).sum::<f64>() / n;
        let high: Vec<f64> = arc
            .samples
            .iter()
            .filter(|s| s.elevation_rad >= min_el)
            .map(|s| s.cmc_m - mean)
            .collect();
        if high.is_empty() {
            continue;
        }
        let e = per.entry(k).or_insert((0, 0, 0.0));
        e.0 += 1;
        e.1 += high.len();
        e.2 += high.iter().map(|d| d * d).sum::<f64>();
    }
    let (n_all, ss_all) = per
        .values()
        .fold((0usize, 0.0), |(n, ss), e| (n + e.1, ss + e.2));
    if n_all == 0 {
        return (0.0, Vec::new());
    }
    let pooled = (ss_all / n_all as f64).sqrt();
    let channels = per
        .into_iter()
        .map(|(channel, (arcs, samples, ss))| {
            let rms_m = (ss / samples as f64).sqrt();
            ChannelSpread {
                channel,
                arcs,
                samples,
                rms_m,
                ratio: if pooled > 0.0 { rms_m / pooled } else { 1.0 },
            }
        })
        .collect();
    (pooled, channels)
}

fn code_minus_carrier(
    combination: Combination,
    plan: &SignalPlan,
    ob: &Observation,
) -> Option<f64> {
    let pair = plan.frequency_pair();
    let l1 = ob.phase1_m?;
    match combination {
        Combination::Single => Some(ob.code1_m - l1),
        Combination::DivergenceFree => {
            let (pair, l2) = (pair?, ob.phase2_m?);
            Some(ob.code1_m - pair.divergence_free_phase(l1, l2))
        }
        Combination::IonoFree => {
            let (pair, l2, p2) = (pair?, ob.phase2_m?, ob.code2_m?);
            Some(pair.iono_free(ob.code1_m, p2) - pair.iono_free(l1, l2))
        }
    }
}

fn count_reset(stats: &mut CmcStats, reason: ResetReason) {
    let slot = match reason {
        ResetReason::LossOfLock => &mut stats.loss_of_lock,
        ResetReason::Gap { .. } => &mut stats.gaps,
        ResetReason::GeometryFree { .. } => &mut stats.geometry_free_slips,
        ResetReason::MelbourneWubbena { .. } => &mut stats.melbourne_wubbena_slips,
        ResetReason::CodeCarrier { .. } => &mut stats.code_carrier_jumps,
        _ => &mut stats.starts,
    };
    *slot += 1;
}

#[cfg(test)]
mod tests {
    use super::*;
    use obs::{Epoch, EpochFlag, Obs};

    /// A tiny header: GPS with C1C C2W L1C L2W.
    fn header() -> ObsHeader {
        let text =
            "     3.04           OBSERVATION DATA    M                   RINEX VERSION / TYPE
test                                                        MARKER NAME
  1283000.0000 -4716000.0000  4085000.0000                  APPROX POSITION XYZ
G    4 C1C C2W L1C L2W                                      SYS / # / OBS TYPES
    30.000                                                  INTERVAL
  2023     1     1     0     0    0.0000000     GPS         TIME OF FIRST OBS
                                                            END OF HEADER
";
        obs::ObsReader::new(std::io::Cursor::new(text.as_bytes().to_vec()))
            .expect("valid header")
            .header()
            .clone()
    }

    /// A satellite straight above the station, whatever the time.
    struct Overhead([f64; 3]);

    impl OrbitSource for Overhead {
        fn state(
            &self,
            _sat: Sat,
            _t: obs::Epoch,
            _sel: Selection,
        ) -> Result<crate::SatState, crate::Error> {
            let mut g = crate::geodesy::ecef_to_geodetic(self.0);
            g.height_m += 2.0e7;
            Ok(crate::SatState {
                pos_ecef_m: crate::geodesy::geodetic_to_ecef(g),
                vel_ecef_m_per_s: [0.0; 3],
                clock_s: 0.0,
                clock_drift_s_per_s: 0.0,
                relativistic_s: 0.0,
                group_delay_s: 0.0,
                group_delay_sigma_s: 0.0,
                message: None,
                healthy: true,
            })
        }
    }

    fn epoch(t_s: i64, values: [Option<f64>; 4], lli: bool) -> ObsEpoch {
        let t0 = Epoch::from_ns(1_356_566_418_000_000_000, obs::TimeSystem::Gpst);
        let mut e = ObsEpoch::new(t0.add_ns(t_s * 1_000_000_000), EpochFlag::Ok);
        let obs: Vec<Obs> = values
            .iter()
            .enumerate()
            .map(|(i, v)| Obs {
                value: *v,
                lli: (lli && i >= 2).then_some(1),
                ssi: None,
            })
            .collect();
        e.push_sat(Sat::new(Constellation::Gps, 5), &obs);
        e
    }

    #[test]
    fn splits_on_lli_and_missing_phase_and_computes_iono_free_cmc() {
        let h = header();
        let orbits = Overhead(h.approx_position_m.expect("header position"));
        let config = CmcConfig::new(vec![Constellation::Gps], Combination::IonoFree);
        let mut arcs = CmcArcs::new(&h, &orbits, None, config).expect("GPS plan");
        let (l1, l2) = (
            smooth::C_M_PER_S / smooth::F_L1_HZ,
            smooth::C_M_PER_S / smooth::F_L2_HZ,
        );
        // Range 2.2e7 m growing 100 m per epoch; the phases carry ambiguities of 1000 and
        // 2000 cycles; no ionosphere: y = P_IF - L_IF = -(γ·1000 λ1 - 2000 λ2)/(γ - 1).
        let obs_at = |k: i64| {
            let r = 2.2e7 + 100.0 * k as f64;
            [
                Some(r),
                Some(r),
                Some(r / l1 + 1000.0),
                Some(r / l2 + 2000.0),
            ]
        };
        for k in 0..10 {
            arcs.push(&epoch(30 * k, obs_at(k), k == 4));
        }
        let mut no_phase = obs_at(10);
        no_phase[3] = None;
        arcs.push(&epoch(300, no_phase, false));
        for k in 11..14 {
            arcs.push(&epoch(30 * k, obs_at(k), false));
        }
        let out = arcs.finish();
        let lens: Vec<usize> = out.arcs.iter().map(|a| a.samples.len()).collect();
        assert_eq!(lens, vec![4, 6, 3]);
        assert_eq!(out.arcs[1].start, ResetReason::LossOfLock);
        assert_eq!(out.stats.missing_phase, 1);
        assert_eq!(out.arcs[0].key.signals, "C1C+C2W");
        let gamma = (smooth::F_L1_HZ / smooth::F_L2_HZ).powi(2);
        let want = -(gamma * 1000.0 * l1 - 2000.0 * l2) / (gamma - 1.0);
        for s in out.arcs.iter().flat_map(|a| &a.samples) {
            assert!((s.cmc_m - want).abs() < 1e-6, "{} vs {want}", s.cmc_m);
            assert!((s.elevation_rad.to_degrees() - 90.0).abs() < 1e-6);
        }
    }

    /// Arcs of GLONASS satellites on channels `k`, each with white noise σ `sigma_m(k)` about
    /// an arc-specific offset (an inter-frequency bias, which the spread must ignore).
    fn glonass_arcs(sigma_m: impl Fn(i8) -> f64) -> Vec<CmcArc> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut arcs = Vec::new();
        for k in -3i8..=3 {
            for a in 0..4u8 {
                let noise = Normal::new(0.0, sigma_m(k)).expect("valid σ");
                let offset = 3.0 * f64::from(k) + f64::from(a);
                arcs.push(CmcArc {
                    sat: Sat::new(Constellation::Glonass, (k + 4) as u8 * 3 + a),
                    key: ModelKey::new('R', "C1C+C2P".to_string(), Combination::IonoFree),
                    start: ResetReason::Start,
                    channel: Some(k),
                    samples: (0..60)
                        .map(|i| CmcSample {
                            t_ns: i64::from(i) * 30_000_000_000,
                            cmc_m: offset + noise.sample(&mut rng),
                            // Half the arc below the 30° the comparison starts at.
                            elevation_rad: (10.0 + f64::from(i)).to_radians(),
                        })
                        .collect(),
                });
            }
        }
        arcs
    }

    #[test]
    fn glonass_channel_spread_finds_the_channel_that_does_not_pool() {
        let (pooled, even) = glonass_channel_spread(&glonass_arcs(|_| 0.5), 30);
        assert!((pooled - 0.5).abs() < 0.05, "{pooled}");
        assert_eq!(even.len(), 7);
        assert!(
            even.iter().all(|c| (0.85..1.15).contains(&c.ratio)),
            "{even:?}"
        );
        assert!(
            even.iter().all(|c| c.arcs == 4 && c.samples == 4 * 40),
            "{even:?}"
        );
        let (_, odd) =
            glonass_channel_spread(&glonass_arcs(|k| if k == 2 { 1.0 } else { 0.5 }), 30);
        let k2 = odd.iter().find(|c| c.channel == 2).expect("k = 2");
        assert!(k2.ratio > 1.4, "{k2:?}");
        // Arcs shorter than the minimum are left out.
        assert!(glonass_channel_spread(&glonass_arcs(|_| 0.5), 61)
            .1
            .is_empty());
    }
}
