//! The stateful decoder: dates MSM messages, assembles the messages of one epoch into an
//! [`ObsRecord`], tracks lock times into loss-of-lock indicators and GLONASS frequency
//! channels, and hands out [`Event`]s.

use std::collections::{BTreeMap, HashMap, VecDeque};

use obs::nav::Ephemeris;
use obs::time::{NS_PER_DAY, NS_PER_S, NS_PER_WEEK};
use obs::{Constellation, Epoch, Sat, TimeSystem};

use crate::eph::decode_ephemeris;
use crate::msm::{decode_msm, msm_kind, MsmMessage};
use crate::signals::{carrier_hz, msm_signal};
use crate::station::{
    decode_equipment, decode_station_position, decode_system_date, StationEquipment,
    StationPosition, SystemDate,
};
use crate::MessageError;

/// An observation message (MSM or legacy) in the decoder's terms.
pub(crate) struct ObsMessage {
    pub(crate) system: Constellation,
    /// The time field as sent (GLONASS: day of week in bits 27-29, ms of day below).
    pub(crate) epoch_field: u32,
    pub(crate) more_follow: bool,
    /// Satellite id → extended satellite information (GLONASS: channel + 7).
    pub(crate) glonass_channels: Vec<(u8, u8)>,
    pub(crate) cells: Vec<ObsCell>,
}

/// One signal of one satellite of an [`ObsMessage`].
pub(crate) struct ObsCell {
    pub(crate) sat_id: u8,
    /// RINEX band and attribute; `None`: a reserved signal id.
    pub(crate) signal: Option<(u8, u8)>,
    pub(crate) pseudorange_m: Option<f64>,
    pub(crate) phase_range_m: Option<f64>,
    pub(crate) phase_range_rate_m_per_s: Option<f64>,
    pub(crate) lock_time_ms: u32,
    pub(crate) half_cycle: bool,
    pub(crate) cnr_dbhz: Option<f64>,
}

/// Modified Julian day of 1980-01-06, the origin of [`Epoch`] counts.
const MJD_GPS_ORIGIN: i64 = 44_244;

/// The observations of one signal of one satellite in an epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalObs {
    /// The satellite.
    pub sat: Sat,
    /// RINEX band digit (1, 2, 5, 6, 7, 8).
    pub band: u8,
    /// RINEX attribute letter (`C`, `W`, `X`, ...).
    pub attribute: u8,
    /// Pseudorange (m).
    pub pseudorange_m: Option<f64>,
    /// Carrier phase (cycles); `None` also when the carrier frequency is unknown (a GLONASS
    /// satellite whose channel has not been sent yet).
    pub phase_cycles: Option<f64>,
    /// Doppler (Hz).
    pub doppler_hz: Option<f64>,
    /// Carrier-to-noise density (dB-Hz).
    pub cnr_dbhz: Option<f64>,
    /// RINEX loss-of-lock indicator of the phase: bit 0 lock lost (the lock time went down, or
    /// stayed zero), bit 1 half-cycle ambiguity.
    pub lli: u8,
}

/// One epoch of observations: every MSM message of that time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObsRecord {
    /// The epoch (GPST, exact).
    pub time: Option<Epoch>,
    /// Signals, satellite by satellite in the order the messages sent them.
    pub signals: Vec<SignalObs>,
    /// False when the epoch ended without a message whose multiple-message bit said it was
    /// the last (a lost message).
    pub complete: bool,
    /// MSM messages in the epoch.
    pub messages: u32,
}

/// What the decoder hands out.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Event {
    /// A complete (or closed) epoch of observations.
    Epoch(ObsRecord),
    /// A broadcast ephemeris.
    Ephemeris(Ephemeris),
    /// Antenna reference point (1005/1006).
    Station(StationPosition),
    /// Antenna and receiver descriptors (1007/1008/1033).
    Equipment(StationEquipment),
    /// The date of a 1013.
    Date(SystemDate),
}

/// Settings of a [`Decoder`].
#[derive(Debug, Clone, Default, PartialEq)]
#[non_exhaustive]
pub struct DecoderOptions {
    /// An instant within half a week (GLONASS: half a day) of the stream's start: dates the
    /// epochs before any 1013 or ephemeris with a complete week is seen.
    pub date: Option<Epoch>,
    /// Close an epoch only when a message of another time arrives (or at the end), also after
    /// a message that says it is the last: for files, where latency does not matter and a
    /// receiver that sets the bit per constellation would otherwise split its epochs.
    pub hold_epochs: bool,
    /// GLONASS frequency channels known beforehand (slot → channel), e.g. from a first pass
    /// over a file: the phases of MSM4/MSM6 GLONASS before the first 1020 of a satellite.
    pub glonass_channels: BTreeMap<u8, i8>,
}

/// Counts of what was decoded, skipped and why.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DecodeReport {
    /// Messages decoded, by number.
    pub decoded: BTreeMap<u16, u64>,
    /// Messages of numbers not decoded, by number.
    pub ignored: BTreeMap<u16, u64>,
    /// Messages that failed to decode, by number.
    pub failed: BTreeMap<u16, u64>,
    /// The first failures, with their reason.
    pub failures: Vec<String>,
    /// MSM messages and ephemerides dropped because no date was known yet.
    pub undated: u64,
    /// BeiDou MSM messages whose time tags are GPS time, not BDT (a pre-standard stream):
    /// reported and dropped, never shifted.
    pub beidou_gpst_tagged: u64,
    /// Epochs handed out complete.
    pub epochs: u64,
    /// Epochs closed without their last message.
    pub incomplete_epochs: u64,
    /// MSM messages older than the epoch being assembled (dropped).
    pub late_messages: u64,
    /// Cells of a signal id the MSM tables leave reserved.
    pub unknown_signals: u64,
}

/// Failures named in [`DecodeReport::failures`] (the rest are counted).
const FAILURES_SHOWN: usize = 10;

/// The stateful RTCM 3 decoder (see the module docs).
#[derive(Debug, Default)]
pub struct Decoder {
    options: DecoderOptions,
    /// The latest instant known (GPST): dates the next messages.
    reference: Option<Epoch>,
    pending: Option<ObsRecord>,
    last_epoch: Option<Epoch>,
    locks: HashMap<(Sat, u8, u8), u32>,
    glonass_channels: BTreeMap<u8, i8>,
    beidou_gpst: bool,
    events: VecDeque<Event>,
    report: DecodeReport,
}

impl Decoder {
    /// A decoder with `options`.
    pub fn new(options: DecoderOptions) -> Decoder {
        Decoder {
            reference: options.date.map(|d| d.to_system(TimeSystem::Gpst)),
            glonass_channels: options.glonass_channels.clone(),
            options,
            ..Decoder::default()
        }
    }

    /// The counts so far.
    pub fn report(&self) -> &DecodeReport {
        &self.report
    }

    /// The GLONASS frequency channels known so far, by slot.
    pub fn glonass_channels(&self) -> &BTreeMap<u8, i8> {
        &self.glonass_channels
    }

    /// The latest instant the stream has dated (GPST).
    pub fn reference(&self) -> Option<Epoch> {
        self.reference
    }

    /// The next event, if any.
    pub fn next_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    /// Closes the epoch being assembled (end of stream).
    pub fn finish(&mut self) {
        self.close_pending();
    }

    fn fail(&mut self, t: u16, e: MessageError) {
        match e {
            MessageError::NoTime => self.report.undated += 1,
            MessageError::Unsupported(_) => *self.report.ignored.entry(t).or_default() += 1,
            e => {
                *self.report.failed.entry(t).or_default() += 1;
                if self.report.failures.len() < FAILURES_SHOWN {
                    self.report.failures.push(format!("message {t}: {e}"));
                }
            }
        }
    }

    /// Decodes one frame payload (its CRC already checked).
    pub fn decode(&mut self, payload: &[u8]) {
        let t = match payload {
            [a, b, ..] => (u16::from(*a) << 4) | (u16::from(*b) >> 4),
            _ => 0,
        };
        let result = match t {
            _ if msm_kind(t).is_some_and(|(_, k)| (4..=7).contains(&k)) => {
                decode_msm(payload).and_then(|m| self.on_msm(m))
            }
            1004 | 1012 => crate::legacy::decode_legacy(payload).and_then(|m| self.on_obs(m)),
            1019 | 1020 | 1042 | 1044 | 1045 | 1046 => {
                let near = self.reference.or_else(|| self.anchor_from(payload));
                decode_ephemeris(payload, near).map(|e| {
                    if let Ephemeris::Glonass(g) = &e {
                        self.glonass_channels.insert(g.sat.prn, g.frequency_channel);
                    }
                    if self.reference.is_none() {
                        self.reference = near;
                    }
                    self.events.push_back(Event::Ephemeris(e));
                })
            }
            1005 | 1006 => {
                decode_station_position(payload).map(|p| self.events.push_back(Event::Station(p)))
            }
            1007 | 1008 | 1033 => {
                decode_equipment(payload).map(|e| self.events.push_back(Event::Equipment(e)))
            }
            1013 => decode_system_date(payload).map(|d| {
                if self.reference.is_none() {
                    self.reference = Some(date_epoch(&d));
                }
                self.events.push_back(Event::Date(d));
            }),
            other => Err(MessageError::Unsupported(other)),
        };
        match result {
            Ok(()) => *self.report.decoded.entry(t).or_default() += 1,
            Err(e) => self.fail(t, e),
        }
    }

    /// A date from an ephemeris with a complete week (Galileo, BeiDou), for a stream that has
    /// given none yet.
    fn anchor_from(&self, payload: &[u8]) -> Option<Epoch> {
        crate::eph::unambiguous_toe(payload)
    }

    /// The GPST epoch of an observation message's time field, nearest to the reference.
    fn msm_time(&self, m: &ObsMessage) -> Result<Epoch, MessageError> {
        let near = self.reference.ok_or(MessageError::NoTime)?;
        let field = i64::from(m.epoch_field);
        Ok(match m.system {
            Constellation::Glonass => {
                let tod_ms = field & ((1 << 27) - 1);
                if tod_ms >= 86_400_000 {
                    return Err(MessageError::Invalid(format!(
                        "GLONASS time of day {tod_ms} ms"
                    )));
                }
                let g = near.to_system(TimeSystem::Glonasst);
                Epoch::from_ns(
                    nearest(g.ns(), tod_ms * 1_000_000, NS_PER_DAY),
                    TimeSystem::Glonasst,
                )
                .to_system(TimeSystem::Gpst)
            }
            sys => {
                if field >= 604_800_000 {
                    return Err(MessageError::Invalid(format!("time of week {field} ms")));
                }
                let ts = if sys == Constellation::BeiDou {
                    TimeSystem::Bdt
                } else {
                    TimeSystem::Gpst
                };
                let own = near.to_system(ts);
                Epoch::from_ns(nearest(own.ns(), field * 1_000_000, NS_PER_WEEK), ts)
                    .to_system(TimeSystem::Gpst)
            }
        })
    }

    fn close_pending(&mut self) {
        if let Some(p) = self.pending.take() {
            if p.complete {
                self.report.epochs += 1;
            } else {
                self.report.incomplete_epochs += 1;
            }
            self.last_epoch = p.time;
            self.events.push_back(Event::Epoch(p));
        }
    }

    fn on_msm(&mut self, m: MsmMessage) -> Result<(), MessageError> {
        let cells = m
            .cells
            .iter()
            .filter_map(|c| {
                let sat = m.sats.get(c.sat_index)?;
                Some(ObsCell {
                    sat_id: sat.id,
                    signal: msm_signal(m.system, c.signal_id),
                    pseudorange_m: c.pseudorange_m,
                    phase_range_m: c.phase_range_m,
                    phase_range_rate_m_per_s: c.phase_range_rate_m_per_s,
                    lock_time_ms: c.lock_time_ms,
                    half_cycle: c.half_cycle,
                    cnr_dbhz: c.cnr_dbhz,
                })
            })
            .collect();
        self.on_obs(ObsMessage {
            system: m.system,
            epoch_field: m.epoch_field,
            more_follow: m.more_follow,
            glonass_channels: m
                .sats
                .iter()
                .filter_map(|s| s.extended_info.map(|x| (s.id, x)))
                .collect(),
            cells,
        })
    }

    fn on_obs(&mut self, m: ObsMessage) -> Result<(), MessageError> {
        let t = self.msm_time(&m)?;
        if m.system == Constellation::BeiDou {
            // A pre-standard stream tags BeiDou with GPS time: read as BDT, its epoch is then
            // 14 s after the one the other systems are assembling (or just closed).
            let others = self
                .pending
                .as_ref()
                .and_then(|p| p.time)
                .or(self.last_epoch);
            if others.is_some_and(|o| o.add_ns(14 * NS_PER_S) == t) {
                self.beidou_gpst = true;
            }
            if self.beidou_gpst {
                self.report.beidou_gpst_tagged += 1;
                // Its multiple-message bit still closes the epoch of the other systems.
                if !m.more_follow {
                    if let Some(p) = self.pending.as_mut() {
                        p.complete = true;
                        if !self.options.hold_epochs {
                            self.close_pending();
                        }
                    }
                }
                return Ok(());
            }
        }
        if let Some(p) = &self.pending {
            if p.time != Some(t) {
                if p.time.is_some_and(|pt| t < pt) {
                    self.report.late_messages += 1;
                    return Ok(());
                }
                self.close_pending();
            }
        } else if self.last_epoch.is_some_and(|l| t < l) {
            self.report.late_messages += 1;
            return Ok(());
        }
        self.reference = Some(t);
        let pending = self.pending.get_or_insert_with(|| ObsRecord {
            time: Some(t),
            ..ObsRecord::default()
        });
        pending.messages += 1;
        let mut unknown = 0;
        if m.system == Constellation::Glonass {
            for &(id, x) in &m.glonass_channels {
                if x <= 13 {
                    self.glonass_channels.insert(id, x as i8 - 7);
                }
            }
        }
        for c in &m.cells {
            let Some((band, attribute)) = c.signal else {
                unknown += 1;
                continue;
            };
            let sat = Sat::new(m.system, c.sat_id);
            let channel = self.glonass_channels.get(&c.sat_id).copied();
            let wavelength_m =
                carrier_hz(m.system, band, channel).map(|f| pvt::constants::C_M_PER_S / f);
            // Lock lost: the first sight of the signal (no history: the start of an arc, as
            // RTKLIB flags it too), a lock time that went down, or one that stays zero.
            let lost = match self.locks.insert((sat, band, attribute), c.lock_time_ms) {
                None => true,
                Some(prev) => (c.lock_time_ms == 0 && prev == 0) || c.lock_time_ms < prev,
            };
            pending.signals.push(SignalObs {
                sat,
                band,
                attribute,
                pseudorange_m: c.pseudorange_m.filter(|v| *v != 0.0),
                phase_cycles: c
                    .phase_range_m
                    .filter(|v| *v != 0.0)
                    .zip(wavelength_m)
                    .map(|(r, wl)| r / wl),
                doppler_hz: c
                    .phase_range_rate_m_per_s
                    .zip(wavelength_m)
                    .map(|(r, wl)| -r / wl),
                cnr_dbhz: c.cnr_dbhz,
                lli: u8::from(lost) | if c.half_cycle { 2 } else { 0 },
            });
        }
        self.report.unknown_signals += unknown;
        if !m.more_follow {
            pending.complete = true;
            if !self.options.hold_epochs {
                self.close_pending();
            }
        }
        Ok(())
    }
}

/// The count with `part` (ns) within its `period` nearest to `near` (ns).
fn nearest(near: i64, part: i64, period: i64) -> i64 {
    let start = near.div_euclid(period) * period;
    let mut t = start + part;
    if t - near > period / 2 {
        t -= period;
    } else if near - t > period / 2 {
        t += period;
    }
    t
}

/// The GPST instant of a 1013 date.
fn date_epoch(d: &SystemDate) -> Epoch {
    let ns =
        (i64::from(d.mjd) - MJD_GPS_ORIGIN) * NS_PER_DAY + i64::from(d.seconds_of_day) * NS_PER_S;
    Epoch::from_ns(ns, TimeSystem::Utc).to_system(TimeSystem::Gpst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_period() {
        let week = NS_PER_WEEK;
        // Near the end of week 10, a time of week of 1 s is in week 11.
        let near = 11 * week - NS_PER_S;
        assert_eq!(nearest(near, NS_PER_S, week), 11 * week + NS_PER_S);
        // Just after the start of week 11, a time of week near its end is in week 10.
        let near = 11 * week + NS_PER_S;
        assert_eq!(nearest(near, week - NS_PER_S, week), 11 * week - NS_PER_S);
        assert_eq!(nearest(near, 5 * NS_PER_S, week), 11 * week + 5 * NS_PER_S);
    }

    #[test]
    fn date_of_1013() {
        // MJD 58313 = 2018-07-14; 23:50:00 UTC = GPST 23:50:18.
        let e = date_epoch(&SystemDate {
            station_id: 0,
            mjd: 58_313,
            seconds_of_day: 85_800,
            leap_seconds: 18,
        });
        assert_eq!(e.iso8601(), "2018-07-14T23:50:18");
    }
}
