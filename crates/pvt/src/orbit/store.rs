//! The ephemeris store and its selection rules.

use std::collections::BTreeMap;

use obs::nav::{Ephemeris, NavMessage};
use obs::{Constellation, Epoch, Sat};

use crate::orbit::glonass::{glonass_state, GlonassNodes};
use crate::orbit::kepler::kepler_state;
use crate::orbit::signals::{group_delay_s, group_delay_sigma_s, Signals};
use crate::orbit::SatState;
use crate::Error;

/// Largest |t - tb| for a GLONASS ephemeris (s): tb is every 30 min, so the nearest is within
/// 15 min; allow one missing update.
pub const GLONASS_MAX_AGE_S: f64 = 1800.0;
/// Largest |t - toe| for Galileo (s): the nominal 4 h validity.
pub const GALILEO_MAX_AGE_S: f64 = 4.0 * 3600.0;
/// Largest |t - toe| for BeiDou (s): hourly uploads, allow a few missing.
pub const BEIDOU_MAX_AGE_S: f64 = 3.0 * 3600.0;
/// Largest |t - toe| for NavIC (s).
pub const NAVIC_MAX_AGE_S: f64 = 2.0 * 3600.0;

/// Galileo health bits (RINEX 3.05 table A8): E1-B DVS/HS bits 0-2, E5a 3-5, E5b 6-8.
const GAL_HEALTH_INAV: u32 = 0b1_1100_0111;
const GAL_HEALTH_FNAV: u32 = 0b0_0011_1000;

/// What a selection asks for.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Selection {
    /// The signals the range is made of: they choose the Galileo message and the group delay.
    /// `None`: no group delay, Galileo I/NAV preferred (F/NAV when no I/NAV is usable).
    pub signals: Option<Signals>,
    /// Return an unhealthy ephemeris when no healthy one is usable (flagged in the state).
    pub allow_unhealthy: bool,
}

/// Broadcast ephemerides by satellite, with selection by time and signal.
#[derive(Debug, Clone, Default)]
pub struct EphemerisStore {
    /// Per satellite: its ephemerides and their selection keys in integer GPST nanoseconds, so
    /// that selection, run for every line of sight at every epoch, does no time conversion
    /// (one map lookup per line of sight).
    keys: BTreeMap<Sat, SatKeys>,
    /// Which ephemerides may serve before their transmission time.
    rule: EphemerisRule,
}

/// How the transmission time of an ephemeris counts in its selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EphemerisRule {
    /// Post-processing (default): the nearest healthy ephemeris within its fit interval among
    /// those already transmitted at the time asked for; when there is none, the nearest one not
    /// yet transmitted (the start of a day, a station file that begins late).
    #[default]
    TransmittedFirst,
    /// Post-processing, nearest only: the nearest healthy ephemeris within its fit interval,
    /// transmitted or not.
    Nearest,
    /// Real time: only ephemerides already transmitted at the time asked for, where the file
    /// says when.
    Transmitted,
}

impl std::str::FromStr for EphemerisRule {
    type Err = String;
    fn from_str(s: &str) -> Result<EphemerisRule, String> {
        match s {
            "transmitted-first" => Ok(EphemerisRule::TransmittedFirst),
            "nearest" => Ok(EphemerisRule::Nearest),
            "transmitted" => Ok(EphemerisRule::Transmitted),
            _ => Err(format!(
                "unknown ephemeris rule {s:?}: transmitted-first, nearest or transmitted"
            )),
        }
    }
}

/// The selection keys of one satellite, by reference time, and the largest validity among them
/// (which bounds the window selection has to look at).
#[derive(Debug, Clone, Default)]
struct SatKeys {
    /// The ephemerides, by reference time.
    ephemerides: Vec<Ephemeris>,
    /// Their selection keys (same index).
    keys: Vec<SelectionKey>,
    max_age_ns: i64,
    /// GLONASS: the integration nodes of each ephemeris (same index); empty otherwise.
    glonass: Vec<GlonassNodes>,
}

/// What selection needs of one ephemeris, precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SelectionKey {
    /// Reference time (GPST ns).
    reference_ns: i64,
    /// Transmission time (GPST ns), `i64::MIN` when unknown.
    transmission_ns: i64,
    /// Largest |t - reference| (ns) at which it is used.
    max_age_ns: i64,
    healthy: bool,
    /// Whether the orbit at its reference time is where satellites are ([`implausibility`]).
    plausible: bool,
    message: NavMessage,
}

impl SelectionKey {
    fn of(e: &Ephemeris) -> SelectionKey {
        SelectionKey {
            reference_ns: e.reference_time().gpst_ns(),
            transmission_ns: e.transmission().map_or(i64::MIN, |x| x.gpst_ns()),
            max_age_ns: (max_age_s(e) * 1e9) as i64,
            healthy: is_healthy(e),
            plausible: implausibility(e).is_none(),
            message: e.message(),
        }
    }
}

/// Smallest and largest orbit radius of a navigation satellite (m): MEO (GLONASS 25 500 km) to
/// GEO (42 164 km), with margin. A broadcast orbit outside is a damaged record.
pub const ORBIT_RADIUS_RANGE_M: (f64, f64) = (15.0e6, 50.0e6);

/// Largest |clock offset| a broadcast clock can state (s); real ones are below 1 ms.
pub const MAX_CLOCK_OFFSET_S: f64 = 1.0;

/// Why an ephemeris is not physically plausible, or `None`: its orbit radius at the reference
/// time is outside [`ORBIT_RADIUS_RANGE_M`], or its clock offset there beyond
/// [`MAX_CLOCK_OFFSET_S`]. Such a record is never selected, and reported.
pub fn implausibility(eph: &Ephemeris) -> Option<String> {
    let state = ephemeris_state(eph, eph.reference_time());
    let r = state.pos_ecef_m.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (lo, hi) = ORBIT_RADIUS_RANGE_M;
    if !(r >= lo && r <= hi) {
        return Some(format!(
            "orbit radius {:.0} km at the reference time, outside {:.0}-{:.0} km",
            r / 1e3,
            lo / 1e3,
            hi / 1e3
        ));
    }
    if !(state.clock_s.abs() <= MAX_CLOCK_OFFSET_S) {
        return Some(format!(
            "clock offset {:e} s beyond {MAX_CLOCK_OFFSET_S} s",
            state.clock_s
        ));
    }
    None
}

/// Why no ephemeris of a satellite could be used at a time (see [`EphemerisStore::why_missing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum MissingReason {
    /// The navigation files have no ephemeris of the satellite.
    NoneInFiles,
    /// Ephemerides exist but none within its fit interval; the nearest reference time is
    /// `nearest_s` away.
    OutsideFit {
        /// |t - reference time| of the nearest ephemeris (s).
        nearest_s: f64,
    },
    /// Within the fit interval only ephemerides not yet transmitted (real-time rule).
    NotYetTransmitted,
    /// Every ephemeris within its fit interval says the satellite is unhealthy.
    Unhealthy,
    /// Every ephemeris within its fit interval failed the plausibility checks.
    Implausible,
    /// The ephemeris has no broadcast group delay for the signals.
    NoGroupDelay,
    /// The precise orbit (SP3) does not cover the satellite at that time.
    OutsidePrecise,
    /// A GLONASS satellite whose frequency channel neither the observation header nor the
    /// navigation records give.
    NoFrequencyChannel,
    /// The clock files have no clock of the satellite then: no record around that time
    /// (`gap_s` `None`), or the time is inside a gap of `gap_s` seconds between two records,
    /// wider than interpolation bridges ([`crate::CLOCK_MAX_BRIDGED_SAMPLES`]).
    NoPreciseClock {
        /// Spacing of the two records around the time (s), when there are two.
        gap_s: Option<f64>,
    },
    /// Satellite antenna offsets are applied (`--antex`) and the ANTEX files have no entry
    /// valid for the PRN at that time (`entry` false) or the entry lacks a frequency of the
    /// signals (`entry` true).
    NoAntennaOffset {
        /// Whether an entry is valid then (it lacks a frequency).
        entry: bool,
    },
}

impl std::fmt::Display for MissingReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MissingReason::NoneInFiles => f.write_str("none in the navigation files"),
            MissingReason::OutsideFit { nearest_s } => {
                let h = nearest_s / 3600.0;
                if h >= 48.0 {
                    write!(
                        f,
                        "none within its fit interval, the nearest {:.1} days away (wrong day?)",
                        h / 24.0
                    )
                } else {
                    write!(f, "none within its fit interval, the nearest {h:.1} h away")
                }
            }
            MissingReason::NotYetTransmitted => {
                f.write_str("only ephemerides not yet transmitted (--ephemeris transmitted)")
            }
            MissingReason::Unhealthy => f.write_str("unhealthy"),
            MissingReason::Implausible => f.write_str("only implausible ephemerides"),
            MissingReason::NoGroupDelay => f.write_str("no broadcast group delay for the signals"),
            MissingReason::OutsidePrecise => f.write_str("not covered by the precise orbits"),
            MissingReason::NoFrequencyChannel => {
                f.write_str("no GLONASS frequency channel in the header or navigation records")
            }
            MissingReason::NoPreciseClock { gap_s: None } => {
                f.write_str("no record in the clock files")
            }
            MissingReason::NoPreciseClock { gap_s: Some(g) } => write!(
                f,
                "in a {g:.0} s gap of the clock files (at most {} missing records are bridged)",
                crate::CLOCK_MAX_BRIDGED_SAMPLES
            ),
            MissingReason::NoAntennaOffset { entry: false } => {
                f.write_str("no entry valid then in the ANTEX files")
            }
            MissingReason::NoAntennaOffset { entry: true } => {
                f.write_str("its ANTEX entry has no offset for a frequency of the signals")
            }
        }
    }
}

/// Whether a broadcast ephemeris says the satellite is healthy for its message's signals.
pub fn is_healthy(eph: &Ephemeris) -> bool {
    match eph {
        Ephemeris::Glonass(g) => g.health == 0,
        Ephemeris::Kepler(k) => match k.message {
            NavMessage::GalInav => k.health & GAL_HEALTH_INAV == 0,
            NavMessage::GalFnav => k.health & GAL_HEALTH_FNAV == 0,
            _ => k.health == 0,
        },
    }
}

/// Largest |t - reference time| at which an ephemeris is used (s).
pub fn max_age_s(eph: &Ephemeris) -> f64 {
    match eph {
        Ephemeris::Glonass(_) => GLONASS_MAX_AGE_S,
        Ephemeris::Kepler(k) => match k.sat.system {
            Constellation::Gps | Constellation::Qzss => k.fit_interval_s / 2.0,
            Constellation::Galileo => GALILEO_MAX_AGE_S,
            Constellation::BeiDou => BEIDOU_MAX_AGE_S,
            _ => NAVIC_MAX_AGE_S,
        },
    }
}

impl EphemerisStore {
    /// An empty store.
    pub fn new() -> EphemerisStore {
        EphemerisStore::default()
    }

    /// Adds ephemerides (from any number of files, e.g. several days); exact repeats are kept
    /// once.
    pub fn extend<'a>(&mut self, ephemerides: impl IntoIterator<Item = &'a Ephemeris>) {
        let mut touched = std::collections::BTreeSet::new();
        for e in ephemerides {
            self.keys
                .entry(e.sat())
                .or_default()
                .ephemerides
                .push(e.clone());
            touched.insert(e.sat());
        }
        for sat in touched {
            let Some(entry) = self.keys.get_mut(&sat) else {
                continue;
            };
            let list = &mut entry.ephemerides;
            // Stable: equal reference times keep file order. Exact repeats share a reference
            // time, so they are looked for among that run only (merging many days stays linear).
            list.sort_by_key(|e| e.reference_time());
            let mut kept: Vec<Ephemeris> = Vec::with_capacity(list.len());
            let mut run_start = 0;
            for e in list.drain(..) {
                if kept
                    .get(run_start)
                    .is_some_and(|first| first.reference_time() != e.reference_time())
                {
                    run_start = kept.len();
                }
                if !kept[run_start..].contains(&e) {
                    kept.push(e);
                }
            }
            *list = kept;
            entry.keys = list.iter().map(SelectionKey::of).collect();
            entry.max_age_ns = entry.keys.iter().map(|k| k.max_age_ns).max().unwrap_or(0);
            entry.glonass = if sat.system == Constellation::Glonass {
                vec![GlonassNodes::default(); list.len()]
            } else {
                Vec::new()
            };
        }
    }

    /// Sets the selection rule ([`EphemerisRule`]; default transmitted-first).
    pub fn set_rule(&mut self, rule: EphemerisRule) {
        self.rule = rule;
    }

    /// The selection rule in force.
    pub fn rule(&self) -> EphemerisRule {
        self.rule
    }

    /// The ephemerides that fail the plausibility checks ([`implausibility`]), with why: they are
    /// never selected.
    pub fn implausible(&self) -> Vec<(&Ephemeris, String)> {
        let mut out = Vec::new();
        for (sat, keys) in &self.keys {
            for (k, e) in keys.keys.iter().zip(self.ephemerides(*sat)) {
                if !k.plausible {
                    out.push((e, implausibility(e).unwrap_or_default()));
                }
            }
        }
        out
    }

    /// Why [`EphemerisStore::select`] finds nothing for `sat` at `t`: the first of none in the
    /// files, none within fit interval, only future ones, only implausible ones, only unhealthy
    /// ones that applies.
    pub fn why_missing(&self, sat: Sat, t: Epoch) -> MissingReason {
        let Some(sat_keys) = self.keys.get(&sat).filter(|k| !k.keys.is_empty()) else {
            return MissingReason::NoneInFiles;
        };
        let t_ns = t.gpst_ns();
        let within: Vec<&SelectionKey> = sat_keys
            .keys
            .iter()
            .filter(|k| t_ns.abs_diff(k.reference_ns) <= k.max_age_ns.unsigned_abs())
            .collect();
        if within.is_empty() {
            let nearest_ns = sat_keys
                .keys
                .iter()
                .map(|k| t_ns.abs_diff(k.reference_ns))
                .min()
                .unwrap_or(0);
            return MissingReason::OutsideFit {
                nearest_s: nearest_ns as f64 * 1e-9,
            };
        }
        let sent: Vec<&&SelectionKey> = within
            .iter()
            .filter(|k| self.rule != EphemerisRule::Transmitted || k.transmission_ns <= t_ns)
            .collect();
        if sent.is_empty() {
            return MissingReason::NotYetTransmitted;
        }
        if sent.iter().all(|k| !k.plausible) {
            return MissingReason::Implausible;
        }
        if sent.iter().all(|k| !k.healthy) {
            return MissingReason::Unhealthy;
        }
        // A usable one exists at `t`: the selection asked at another instant (the edge of a fit
        // interval between transmit and receive time) found none there.
        let nearest_ns = sent
            .iter()
            .map(|k| t_ns.abs_diff(k.reference_ns))
            .min()
            .unwrap_or(0);
        MissingReason::OutsideFit {
            nearest_s: nearest_ns as f64 * 1e-9,
        }
    }

    /// Satellites with at least one ephemeris.
    pub fn satellites(&self) -> impl Iterator<Item = Sat> + '_ {
        self.keys.keys().copied()
    }

    /// All ephemerides of `sat`, by reference time.
    pub fn ephemerides(&self, sat: Sat) -> &[Ephemeris] {
        self.keys
            .get(&sat)
            .map(|k| k.ephemerides.as_slice())
            .unwrap_or(&[])
    }

    /// The ephemeris to use for `sat` at `t`: within its validity (|t - toe| ≤ [`max_age_s`]),
    /// plausible, healthy (unless allowed), already transmitted at `t` under the real-time rule
    /// only ([`EphemerisStore::set_rule`]); for Galileo of the message whose clock
    /// matches the signals, and of the other message when none of that one is usable (its group
    /// delays then refer the clock to the signals, [`crate::group_delay_s`]); nearest in
    /// reference time (ties: latest transmission, which drops stale repeats of merged files).
    pub fn select(&self, sat: Sat, t: Epoch, sel: Selection) -> Result<&Ephemeris, Error> {
        self.chosen(sat, t, sel).map(|(eph, _)| eph)
    }

    /// The ephemeris [`EphemerisStore::select`] chooses and its state at `t` (no group
    /// delay; GLONASS from the ephemeris' kept integration nodes, equal to
    /// [`ephemeris_state`] bit for bit).
    pub fn select_state(
        &self,
        sat: Sat,
        t: Epoch,
        sel: Selection,
    ) -> Result<(&Ephemeris, SatState), Error> {
        let (eph, nodes) = self.chosen(sat, t, sel)?;
        let state = match (eph, nodes) {
            (Ephemeris::Glonass(g), Some(nodes)) => stamp(eph, nodes.state(g, t, max_age_s(eph))),
            _ => ephemeris_state(eph, t),
        };
        Ok((eph, state))
    }

    /// The ephemeris [`EphemerisStore::select`] chooses, with its GLONASS integration nodes.
    fn chosen(
        &self,
        sat: Sat,
        t: Epoch,
        sel: Selection,
    ) -> Result<(&Ephemeris, Option<&GlonassNodes>), Error> {
        let entry = self.keys.get(&sat).ok_or(Error::NoEphemeris { sat, t })?;
        let i = self.select_in(entry, sat, t, sel)?;
        let eph = entry
            .ephemerides
            .get(i)
            .ok_or(Error::NoEphemeris { sat, t })?;
        Ok((eph, entry.glonass.get(i)))
    }

    /// The index in `sat_keys` of the ephemeris [`EphemerisStore::select`] chooses.
    fn select_in(
        &self,
        sat_keys: &SatKeys,
        sat: Sat,
        t: Epoch,
        sel: Selection,
    ) -> Result<usize, Error> {
        // The message preferred: the one the signals' clock refers to, I/NAV when no signal
        // is named; the other one ranks after it.
        let preferred = match (sat.system, sel.signals) {
            (Constellation::Galileo, Some(s)) => Some(s.galileo_message()),
            (Constellation::Galileo, None) => Some(NavMessage::GalInav),
            _ => None,
        };
        let rule = self.rule;
        let t_ns = t.gpst_ns();
        // Only reference times within the largest validity of t can be usable: a binary search
        // on the sorted keys finds that window (a day of Galileo repeats is ~300 per satellite).
        let all = &sat_keys.keys;
        let from =
            all.partition_point(|k| k.reference_ns < t_ns.saturating_sub(sat_keys.max_age_ns));
        let to =
            all.partition_point(|k| k.reference_ns <= t_ns.saturating_add(sat_keys.max_age_ns));
        let keys = &all[from..to.max(from)];
        let usable = |k: &SelectionKey| {
            if !k.plausible || t_ns.abs_diff(k.reference_ns) > k.max_age_ns.unsigned_abs() {
                return false;
            }
            // Real time: not from the future, transmitted at or before t.
            rule != EphemerisRule::Transmitted || k.transmission_ns <= t_ns
        };
        let score = |k: &SelectionKey| {
            let age_ns = t_ns.abs_diff(k.reference_ns);
            // The preferred message first, then (transmitted-first) one already transmitted,
            // then nearest, then newest.
            let msg_rank = u8::from(preferred.is_some_and(|m| k.message != m));
            let future_rank =
                u8::from(rule == EphemerisRule::TransmittedFirst && k.transmission_ns > t_ns);
            (
                2 * msg_rank + future_rank,
                age_ns,
                std::cmp::Reverse(k.transmission_ns),
            )
        };
        // The minimum of (score, index) over the usable keys, visited nearest reference time
        // first (outward from t on both sides): once an I/NAV-ranked best is found, keys further
        // away can only score worse, so the walk stops there. Equal to a full scan's first
        // minimum (tests/tests/orbits_merge.rs compares the two over two merged days).
        let best = |healthy_only: bool| {
            let p = keys.partition_point(|k| k.reference_ns < t_ns);
            let (mut left, mut right) = (p, p);
            let mut best: Option<((u8, u64, std::cmp::Reverse<i64>), usize)> = None;
            loop {
                let left_age = (left > 0).then(|| t_ns.abs_diff(keys[left - 1].reference_ns));
                let right_age = keys.get(right).map(|k| t_ns.abs_diff(k.reference_ns));
                let (i, age_ns) = match (left_age, right_age) {
                    (None, None) => break,
                    (Some(a), Some(b)) if a <= b => {
                        left -= 1;
                        (left, a)
                    }
                    (Some(a), None) => {
                        left -= 1;
                        (left, a)
                    }
                    (_, Some(b)) => {
                        right += 1;
                        (right - 1, b)
                    }
                };
                if best.is_some_and(|(s, _)| s.0 == 0 && age_ns > s.1) {
                    break;
                }
                let k = &keys[i];
                if !usable(k) || (healthy_only && !k.healthy) {
                    continue;
                }
                let candidate = (score(k), i);
                if best.map_or(true, |b| candidate < b) {
                    best = Some(candidate);
                }
            }
            best.map(|(_, i)| from + i)
        };
        best(true)
            .or_else(|| {
                if sel.allow_unhealthy {
                    best(false)
                } else {
                    None
                }
            })
            .ok_or(Error::NoEphemeris { sat, t })
    }

    /// Position, velocity and clock of `sat` at transmit time `t` (GPST or any system), with the
    /// group delay of `sel.signals` when given.
    pub fn state(&self, sat: Sat, t: Epoch, sel: Selection) -> Result<SatState, Error> {
        let (eph, mut state) = self.select_state(sat, t, sel)?;
        if let (Some(signals), Ephemeris::Kepler(k)) = (sel.signals, eph) {
            let d = group_delay_s(k, signals)?;
            state.group_delay_s = d;
            state.group_delay_sigma_s = group_delay_sigma_s(k, signals);
            state.clock_s += d;
        }
        Ok(state)
    }
}

/// State from one ephemeris at `t` (no selection, no group delay).
pub fn ephemeris_state(eph: &Ephemeris, t: Epoch) -> SatState {
    stamp(
        eph,
        match eph {
            Ephemeris::Kepler(k) => kepler_state(k, t),
            Ephemeris::Glonass(g) => glonass_state(g, t),
        },
    )
}

/// The ephemeris' health and message on a state computed from it.
fn stamp(eph: &Ephemeris, mut s: SatState) -> SatState {
    s.healthy = is_healthy(eph);
    s.message = Some(eph.message());
    s
}
