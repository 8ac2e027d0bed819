//! The ephemeris store and its selection rules.

use std::collections::BTreeMap;

use obs::nav::{Ephemeris, NavMessage};
use obs::{Constellation, Epoch, Sat};

use crate::orbit::glonass::glonass_state;
use crate::orbit::kepler::kepler_state;
use crate::orbit::signals::{group_delay_s, Signals};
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
    by_sat: BTreeMap<Sat, Vec<Ephemeris>>,
    /// Per satellite, parallel to `by_sat`: the selection keys in integer GPST nanoseconds, so
    /// that selection, run for every line of sight at every epoch, does no time conversion.
    keys: BTreeMap<Sat, SatKeys>,
}

/// The selection keys of one satellite, by reference time, and the largest validity among them
/// (which bounds the window selection has to look at).
#[derive(Debug, Clone, Default)]
struct SatKeys {
    keys: Vec<SelectionKey>,
    max_age_ns: i64,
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
    message: NavMessage,
}

impl SelectionKey {
    fn of(e: &Ephemeris) -> SelectionKey {
        SelectionKey {
            reference_ns: e.reference_time().gpst_ns(),
            transmission_ns: e.transmission().map_or(i64::MIN, |x| x.gpst_ns()),
            max_age_ns: (max_age_s(e) * 1e9) as i64,
            healthy: is_healthy(e),
            message: e.message(),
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
            self.by_sat.entry(e.sat()).or_default().push(e.clone());
            touched.insert(e.sat());
        }
        for sat in touched {
            let Some(list) = self.by_sat.get_mut(&sat) else {
                continue;
            };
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
            let keys: Vec<SelectionKey> = list.iter().map(SelectionKey::of).collect();
            let max_age_ns = keys.iter().map(|k| k.max_age_ns).max().unwrap_or(0);
            self.keys.insert(sat, SatKeys { keys, max_age_ns });
        }
    }

    /// Satellites with at least one ephemeris.
    pub fn satellites(&self) -> impl Iterator<Item = Sat> + '_ {
        self.by_sat.keys().copied()
    }

    /// All ephemerides of `sat`, by reference time.
    pub fn ephemerides(&self, sat: Sat) -> &[Ephemeris] {
        self.by_sat.get(&sat).map(Vec::as_slice).unwrap_or(&[])
    }

    /// The ephemeris to use for `sat` at `t`: of the message the signals need (Galileo), within
    /// its validity (|t - toe| ≤ [`max_age_s`]), already transmitted at `t` when the file says
    /// when it was, healthy (unless allowed), nearest in reference time (ties: latest
    /// transmission, which drops stale repeats of merged files).
    pub fn select(&self, sat: Sat, t: Epoch, sel: Selection) -> Result<&Ephemeris, Error> {
        let list = self.ephemerides(sat);
        let Some(sat_keys) = self.keys.get(&sat) else {
            return Err(Error::NoEphemeris { sat, t });
        };
        let wanted = match (sat.system, sel.signals) {
            (Constellation::Galileo, Some(s)) => Some(s.galileo_message()),
            _ => None,
        };
        let t_ns = t.gpst_ns();
        // Only reference times within the largest validity of t can be usable: a binary search
        // on the sorted keys finds that window (a day of Galileo repeats is ~300 per satellite).
        let all = &sat_keys.keys;
        let from =
            all.partition_point(|k| k.reference_ns < t_ns.saturating_sub(sat_keys.max_age_ns));
        let to =
            all.partition_point(|k| k.reference_ns <= t_ns.saturating_add(sat_keys.max_age_ns));
        let keys = &all[from..to.max(from)];
        let list = &list[from..to.max(from)];
        let usable = |k: &SelectionKey| {
            if wanted.is_some_and(|m| k.message != m) {
                return false;
            }
            if t_ns.abs_diff(k.reference_ns) > k.max_age_ns.unsigned_abs() {
                return false;
            }
            // Not from the future: transmitted at or before t.
            k.transmission_ns <= t_ns
        };
        let score = |k: &SelectionKey| {
            let age_ns = t_ns.abs_diff(k.reference_ns);
            // Prefer I/NAV when no signal is named (Galileo), then nearest, then newest.
            let msg_rank = u8::from(wanted.is_none() && k.message == NavMessage::GalFnav);
            (msg_rank, age_ns, std::cmp::Reverse(k.transmission_ns))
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
            best.map(|(_, i)| &list[i])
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
        let eph = self.select(sat, t, sel)?;
        let mut state = ephemeris_state(eph, t);
        if let (Some(signals), Ephemeris::Kepler(k)) = (sel.signals, eph) {
            let d = group_delay_s(k, signals)?;
            state.group_delay_s = d;
            state.clock_s += d;
        }
        Ok(state)
    }
}

/// State from one ephemeris at `t` (no selection, no group delay).
pub fn ephemeris_state(eph: &Ephemeris, t: Epoch) -> SatState {
    let mut s = match eph {
        Ephemeris::Kepler(k) => kepler_state(k, t),
        Ephemeris::Glonass(g) => glonass_state(g, t),
    };
    s.healthy = is_healthy(eph);
    s
}
