//! One epoch record of an observation file, stored flat for speed.

use crate::{Epoch, Sat, TimeSystem};

/// One observation value with its loss-of-lock indicator and signal strength.
///
/// A blank field, or a value of exactly 0.000, is a missing value (`value == None`); the LLI and
/// SSI digits are kept even then.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Obs {
    /// The value in the unit of its code (m, cycles, Hz, dB-Hz); `None` when missing.
    pub value: Option<f64>,
    /// Loss-of-lock indicator 0-9 (bit 0: loss of lock, bit 1: half-cycle ambiguity, bit 2:
    /// anti-spoofing / BOC tracking); `None` when blank.
    pub lli: Option<u8>,
    /// Signal-strength indicator 1-9; `None` when blank.
    pub ssi: Option<u8>,
}

impl Obs {
    /// A present value without LLI or SSI.
    pub const fn value(value: f64) -> Obs {
        Obs {
            value: Some(value),
            lli: None,
            ssi: None,
        }
    }

    /// Whether the LLI says loss of lock (bit 0) since the previous epoch.
    pub fn loss_of_lock(&self) -> bool {
        self.lli.is_some_and(|l| l & 1 != 0)
    }
}

/// The epoch flag of a record (RINEX column "epoch flag").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum EpochFlag {
    /// 0: observations, OK.
    #[default]
    Ok,
    /// 1: observations after a power failure.
    PowerFailure,
    /// 2: start moving antenna (special records follow).
    StartMoving,
    /// 3: new site occupation (kinematic), header records follow.
    NewSite,
    /// 4: header information follows.
    HeaderInfo,
    /// 5: external event (the epoch is the event time).
    ExternalEvent,
    /// 6: cycle-slip records follow (same layout as observations: the slips).
    CycleSlip,
}

impl EpochFlag {
    /// From the RINEX digit 0-6.
    pub fn from_digit(d: u8) -> Option<EpochFlag> {
        Some(match d {
            0 => EpochFlag::Ok,
            1 => EpochFlag::PowerFailure,
            2 => EpochFlag::StartMoving,
            3 => EpochFlag::NewSite,
            4 => EpochFlag::HeaderInfo,
            5 => EpochFlag::ExternalEvent,
            6 => EpochFlag::CycleSlip,
            _ => return None,
        })
    }

    /// The RINEX digit 0-6.
    pub fn digit(self) -> u8 {
        self as u8
    }

    /// Flags 0 and 1: a record of observations.
    pub fn is_observation(self) -> bool {
        matches!(self, EpochFlag::Ok | EpochFlag::PowerFailure)
    }

    /// Flags 2-5: an event with special records (header lines) instead of observations.
    pub fn is_event(self) -> bool {
        matches!(
            self,
            EpochFlag::StartMoving
                | EpochFlag::NewSite
                | EpochFlag::HeaderInfo
                | EpochFlag::ExternalEvent
        )
    }
}

/// One epoch record: time, flag, receiver clock offset, and per satellite the observations in
/// the order of the header's code list for its system ([`crate::ObsHeader::codes`]).
///
/// Storage is flat (one vector of [`Obs`] plus per-satellite offsets) and is reused by
/// [`crate::ObsReader::next_epoch`], so reading allocates nothing once warm.
///
/// Equality compares the content (time, flag, clock, satellites, observations, special
/// records), not the line where the record was read.
#[derive(Debug, Clone)]
pub struct ObsEpoch {
    epoch: Epoch,
    flag: EpochFlag,
    clock_offset_s: Option<f64>,
    sats: Vec<Sat>,
    /// `starts[i]..starts[i + 1]` are the observations of `sats[i]`; `starts.len() == sats.len() + 1`.
    starts: Vec<u32>,
    obs: Vec<Obs>,
    events: Vec<String>,
    line: u64,
}

impl PartialEq for ObsEpoch {
    fn eq(&self, other: &ObsEpoch) -> bool {
        self.epoch == other.epoch
            && self.flag == other.flag
            && self.clock_offset_s == other.clock_offset_s
            && self.sats == other.sats
            && self.starts == other.starts
            && self.obs == other.obs
            && self.events == other.events
    }
}

impl Default for ObsEpoch {
    fn default() -> ObsEpoch {
        ObsEpoch::new(Epoch::from_ns(0, TimeSystem::Gpst), EpochFlag::Ok)
    }
}

/// The observations of one satellite in an epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SatObs<'a> {
    /// The satellite.
    pub sat: Sat,
    /// Its observations, in the order of the header's codes for `sat.system`.
    pub obs: &'a [Obs],
}

impl ObsEpoch {
    /// An empty record at `epoch` with `flag`.
    pub fn new(epoch: Epoch, flag: EpochFlag) -> ObsEpoch {
        ObsEpoch {
            epoch,
            flag,
            clock_offset_s: None,
            sats: Vec::new(),
            starts: vec![0],
            obs: Vec::new(),
            events: Vec::new(),
            line: 0,
        }
    }

    /// Empties the record (keeps its allocations) and sets time and flag.
    pub fn reset(&mut self, epoch: Epoch, flag: EpochFlag) {
        self.epoch = epoch;
        self.flag = flag;
        self.clock_offset_s = None;
        self.sats.clear();
        self.starts.clear();
        self.starts.push(0);
        self.obs.clear();
        self.events.clear();
        self.line = 0;
    }

    /// The epoch, in the file's time system. For event records (flags 2-5) whose time field is
    /// blank, the time of the previous record (or of TIME OF FIRST OBS).
    pub fn epoch(&self) -> Epoch {
        self.epoch
    }

    /// The epoch flag.
    pub fn flag(&self) -> EpochFlag {
        self.flag
    }

    /// Receiver clock offset (s), when the record gives one.
    pub fn clock_offset_s(&self) -> Option<f64> {
        self.clock_offset_s
    }

    /// Sets the receiver clock offset (s).
    pub fn set_clock_offset_s(&mut self, offset_s: Option<f64>) {
        self.clock_offset_s = offset_s.filter(|v| v.is_finite());
    }

    /// The 1-based line of the epoch line in the (decoded) text; 0 for records built in code.
    pub fn line(&self) -> u64 {
        self.line
    }

    pub(crate) fn set_line(&mut self, line: u64) {
        self.line = line;
    }

    /// Number of satellites.
    pub fn len(&self) -> usize {
        self.sats.len()
    }

    /// Whether there is no satellite (always so for events).
    pub fn is_empty(&self) -> bool {
        self.sats.is_empty()
    }

    /// The satellites, in file order.
    pub fn sats(&self) -> &[Sat] {
        &self.sats
    }

    /// All observations, satellite after satellite.
    pub fn all_obs(&self) -> &[Obs] {
        &self.obs
    }

    /// The `i`-th satellite and its observations (`None` past the end).
    pub fn get(&self, i: usize) -> Option<SatObs<'_>> {
        let sat = *self.sats.get(i)?;
        let a = *self.starts.get(i)? as usize;
        let b = *self.starts.get(i + 1)? as usize;
        Some(SatObs {
            sat,
            obs: self.obs.get(a..b)?,
        })
    }

    /// The observations of `sat`, if it is in the record.
    pub fn obs_of(&self, sat: Sat) -> Option<&[Obs]> {
        let i = self.sats.iter().position(|&s| s == sat)?;
        self.get(i).map(|s| s.obs)
    }

    /// Satellites with their observations, in file order.
    pub fn iter(&self) -> impl Iterator<Item = SatObs<'_>> + '_ {
        (0..self.sats.len()).filter_map(move |i| self.get(i))
    }

    /// Appends a satellite with its observations (in the header's code order for its system).
    pub fn push_sat(&mut self, sat: Sat, obs: &[Obs]) {
        self.sats.push(sat);
        self.obs.extend_from_slice(obs);
        self.close_sat();
    }

    /// Starts a satellite whose observations are then pushed with [`ObsEpoch::push_obs`].
    pub(crate) fn begin_sat(&mut self, sat: Sat) {
        self.sats.push(sat);
    }

    pub(crate) fn push_obs(&mut self, o: Obs) {
        self.obs.push(o);
    }

    /// Ends the satellite begun last.
    pub(crate) fn close_sat(&mut self) {
        self.starts.push(self.obs.len() as u32);
    }

    /// Drops the satellite begun last and its observations.
    pub(crate) fn abandon_sat(&mut self) {
        if self.sats.len() + 1 > self.starts.len() {
            self.sats.pop();
        }
        let start = self.starts.last().copied().unwrap_or(0) as usize;
        self.obs.truncate(start);
    }

    /// Special records (header lines) of an event record (flags 2-5), verbatim without line
    /// ending.
    pub fn event_lines(&self) -> &[String] {
        &self.events
    }

    /// Appends a special record line.
    pub fn push_event_line(&mut self, line: String) {
        self.events.push(line);
    }
}

/// A record that was read, found malformed, reported and skipped.
#[derive(Debug, Clone, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Skipped {
    /// 1-based line in the (decoded) text where the problem is.
    pub line: u64,
    /// What is wrong, and what was dropped.
    pub reason: String,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Constellation;

    #[test]
    fn flat_storage_round_trip() {
        let mut e = ObsEpoch::default();
        let g1 = Sat::new(Constellation::Gps, 1);
        let e5 = Sat::new(Constellation::Galileo, 5);
        e.push_sat(g1, &[Obs::value(1.0), Obs::default()]);
        e.push_sat(e5, &[Obs::value(3.0)]);
        assert_eq!(e.len(), 2);
        assert_eq!(e.obs_of(e5), Some(&[Obs::value(3.0)][..]));
        assert_eq!(e.get(0).map(|s| s.obs.len()), Some(2));
        assert_eq!(e.get(2), None);
        e.begin_sat(Sat::new(Constellation::Gps, 9));
        e.push_obs(Obs::value(7.0));
        e.abandon_sat();
        assert_eq!(e.len(), 2);
        assert_eq!(e.all_obs().len(), 3);
        let t = e.epoch();
        e.reset(t, EpochFlag::CycleSlip);
        assert!(e.is_empty() && e.all_obs().is_empty());
    }
}
