//! RTCM 3 encoding: a RINEX observation and navigation archive as the stream a reference
//! receiver would send (RTCM 10403.3): MSM4 or MSM7 observations of GPS, GLONASS, Galileo,
//! BeiDou and QZSS (1074/1077, 1084/1087, 1094/1097, 1124/1127, 1114/1117), legacy 1004/1012
//! (GPS/GLONASS L1/L2), ephemerides 1019, 1020, 1042, 1044, 1045 and 1046, station 1006 and the
//! date 1013. The inverse of the decoder, field by field, to the resolution of each field.
//!
//! What a message cannot carry is counted in [`EncodeReport`], never silently changed: signals
//! without an MSM signal id, values outside a field's range, GLONASS phases before the
//! satellite's frequency channel is known, epochs off the millisecond.
//!
//! Carrier phase: MSM sends the phase range relative to the satellite's rough range, within
//! ±2⁻⁸ light-ms (±1171 m; legacy messages: ±262 m of the L1 pseudorange); RINEX phases carry arbitrary integer ambiguities. As
//! RTKLIB's encoder does, each phase arc (first sight, or a RINEX loss-of-lock bit) is shifted
//! by a whole number of cycles fixed at its start, so that it lies near the pseudorange; the
//! decoded phase is the RINEX phase less that integer, constant over the arc. An arc whose
//! phase drifts out of the field's range restarts (lock time zero: the decoder flags the slip).

use std::collections::{BTreeMap, HashMap};

use obs::nav::{Ephemeris, GlonassEphemeris, KeplerEphemeris, NavMessage};
use obs::time::{NS_PER_DAY, NS_PER_S};
use obs::{Constellation, Epoch, ObsEpoch, ObsHeader, ObsKind, Sat, TimeSystem};

use crate::bits::BitWriter;
use crate::msm::range_ms_m;
use crate::signals::{carrier_hz, msm_signal};

/// Which observation messages to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObsMessages {
    /// MSM4: full pseudorange and phase range, C/N0 (1 dB-Hz), no Doppler.
    Msm4,
    /// MSM7: extended resolution, C/N0 (1/16 dB-Hz), Doppler.
    Msm7,
    /// Legacy 1004 (GPS) and 1012 (GLONASS) L1/L2 extended observables; the other
    /// constellations as MSM7.
    Legacy,
}

/// Settings of an [`ObsEncoder`].
#[derive(Debug, Clone, PartialEq)]
pub struct EncoderOptions {
    /// The observation messages.
    pub messages: ObsMessages,
    /// Reference station id (12 bits).
    pub station_id: u16,
}

impl Default for EncoderOptions {
    fn default() -> Self {
        EncoderOptions {
            messages: ObsMessages::Msm7,
            station_id: 0,
        }
    }
}

/// Counts of what could not be sent as it was.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EncodeReport {
    /// Epochs encoded.
    pub epochs: u64,
    /// Observation messages written.
    pub messages: u64,
    /// Values of signals without an MSM signal id (or legacy slot), or of constellations RTCM
    /// MSM does not carry (SBAS, NavIC), by RINEX code: not sent.
    pub unsupported: BTreeMap<String, u64>,
    /// Values outside the range of their field: sent as invalid.
    pub out_of_range: u64,
    /// GLONASS phases and Dopplers of satellites whose frequency channel is unknown: not sent.
    pub no_channel: u64,
    /// Phase arcs restarted because the phase drifted out of the field's range.
    pub arcs_restarted: u64,
    /// Epochs whose time is not a whole millisecond (rounded to the nearest).
    pub rounded_epochs: u64,
    /// Epochs with an event flag (not observations): not sent.
    pub event_epochs: u64,
}

/// One signal of one satellite at one epoch, in RINEX units.
#[derive(Debug, Clone, Copy, Default)]
struct SigValues {
    band: u8,
    attribute: u8,
    pseudorange_m: Option<f64>,
    phase_cycles: Option<f64>,
    doppler_hz: Option<f64>,
    cnr_dbhz: Option<f64>,
    lli: u8,
}

/// A phase arc: its start and its whole-cycle shift.
#[derive(Debug, Clone, Copy)]
struct Arc {
    start: Epoch,
    shift_cycles: f64,
}

/// Encodes RINEX observation epochs as MSM (or legacy) messages; keeps the phase arcs.
#[derive(Debug)]
pub struct ObsEncoder {
    options: EncoderOptions,
    arcs: HashMap<(Sat, u8, u8), Arc>,
    glonass_channels: BTreeMap<u8, i8>,
    report: EncodeReport,
}

/// Cells of one MSM message at most (RTCM 10403.3 §3.5.12.3: satellites × signals ≤ 64).
const MAX_CELLS: usize = 64;

impl ObsEncoder {
    /// An encoder with `options`.
    pub fn new(options: EncoderOptions) -> ObsEncoder {
        ObsEncoder {
            options,
            arcs: HashMap::new(),
            glonass_channels: BTreeMap::new(),
            report: EncodeReport::default(),
        }
    }

    /// The GLONASS frequency channel of `slot` (from the header or a 1020), for phases and
    /// Dopplers in metres.
    pub fn set_glonass_channel(&mut self, slot: u8, channel: i8) {
        self.glonass_channels.insert(slot, channel);
    }

    /// The counts so far.
    pub fn report(&self) -> &EncodeReport {
        &self.report
    }

    /// The framed messages of one epoch read with `header`: every message but the last has its
    /// multiple-message bit set. Empty for an event epoch or one without a supported signal.
    pub fn encode_epoch(&mut self, epoch: &ObsEpoch, header: &ObsHeader) -> Vec<Vec<u8>> {
        if !epoch.flag().is_observation() {
            self.report.event_epochs += 1;
            return Vec::new();
        }
        let t = epoch.epoch().to_system(TimeSystem::Gpst);
        let ms_ns = 1_000_000;
        let rem = t.ns().rem_euclid(ms_ns);
        let t = if rem == 0 {
            t
        } else {
            self.report.rounded_epochs += 1;
            let up = if rem >= ms_ns / 2 { ms_ns - rem } else { -rem };
            t.add_ns(up)
        };
        // The values of each satellite, by constellation.
        let mut by_system: BTreeMap<Constellation, Vec<(Sat, Vec<SigValues>)>> = BTreeMap::new();
        for so in epoch.iter() {
            let codes = header.codes(so.sat.system);
            let mut sigs: Vec<SigValues> = Vec::new();
            for (code, o) in codes.iter().zip(so.obs) {
                let Some(v) = o.value.filter(|v| v.is_finite()) else {
                    continue;
                };
                let (band, attribute) = (code.band(), code.attribute());
                if msm_id(so.sat.system, band, attribute).is_none() {
                    *self
                        .report
                        .unsupported
                        .entry(format!("{}:{}", so.sat.system.letter(), code.as_str()))
                        .or_default() += 1;
                    continue;
                }
                let i = match sigs
                    .iter()
                    .position(|s| s.band == band && s.attribute == attribute)
                {
                    Some(i) => i,
                    None => {
                        sigs.push(SigValues {
                            band,
                            attribute,
                            ..SigValues::default()
                        });
                        sigs.len() - 1
                    }
                };
                let s = &mut sigs[i];
                match code.kind() {
                    ObsKind::Pseudorange => s.pseudorange_m = Some(v),
                    ObsKind::Phase => {
                        s.phase_cycles = Some(v);
                        s.lli = o.lli.unwrap_or(0);
                    }
                    ObsKind::Doppler => s.doppler_hz = Some(v),
                    ObsKind::SignalStrength => s.cnr_dbhz = Some(v),
                    _ => {}
                }
            }
            if !sigs.is_empty() {
                by_system
                    .entry(so.sat.system)
                    .or_default()
                    .push((so.sat, sigs));
            }
        }
        let mut payloads: Vec<BitWriter> = Vec::new();
        for (system, mut sats) in by_system {
            sats.sort_by_key(|(s, _)| s.prn);
            let legacy = self.options.messages == ObsMessages::Legacy
                && matches!(system, Constellation::Gps | Constellation::Glonass);
            if legacy {
                payloads.extend(self.legacy(system, t, &sats));
            } else {
                let kind = if self.options.messages == ObsMessages::Msm4 {
                    4
                } else {
                    7
                };
                payloads.extend(self.msm(system, kind, t, &sats));
            }
        }
        self.report.epochs += u64::from(!payloads.is_empty());
        self.report.messages += payloads.len() as u64;
        let n = payloads.len();
        payloads
            .into_iter()
            .enumerate()
            .map(|(i, mut w)| {
                // The multiple-message bit sits at a fixed position of each kind.
                w.set_sync(i + 1 < n);
                w.frame()
            })
            .collect()
    }

    /// The wavelength (m) of `band` of `sat`, when its frequency is known.
    fn wavelength_m(&mut self, sat: Sat, band: u8) -> Option<f64> {
        let channel = self.glonass_channels.get(&sat.prn).copied();
        carrier_hz(sat.system, band, channel).map(|f| pvt::constants::C_M_PER_S / f)
    }

    /// The phase range (m) of a signal for a message whose reference range is `reference_m`,
    /// within `limit_m` of it: the phase shifted by its arc's whole cycles. Returns the range
    /// and the lock time (ms).
    fn phase_range(
        &mut self,
        sat: Sat,
        s: &SigValues,
        t: Epoch,
        reference_m: f64,
        limit_m: f64,
    ) -> Option<(f64, i64)> {
        let phase = s.phase_cycles?;
        let Some(wl) = self.wavelength_m(sat, s.band) else {
            self.report.no_channel += 1;
            return None;
        };
        let key = (sat, s.band, s.attribute);
        let new_arc = |near_m: f64| Arc {
            start: t,
            shift_cycles: (phase - near_m / wl).round(),
        };
        let near_m = s.pseudorange_m.unwrap_or(reference_m);
        let arc = match self.arcs.get(&key) {
            Some(a) if s.lli & 1 == 0 => *a,
            _ => new_arc(near_m),
        };
        let mut arc = arc;
        let mut range = (phase - arc.shift_cycles) * wl;
        if (range - reference_m).abs() > limit_m {
            self.report.arcs_restarted += 1;
            arc = new_arc(near_m);
            range = (phase - arc.shift_cycles) * wl;
        }
        self.arcs.insert(key, arc);
        Some((range, t.ns_since(arc.start) / 1_000_000))
    }

    /// MSM messages of one constellation at one epoch (several when the cells exceed 64).
    fn msm(
        &mut self,
        system: Constellation,
        kind: u8,
        t: Epoch,
        sats: &[(Sat, Vec<SigValues>)],
    ) -> Vec<BitWriter> {
        // The signal ids of the constellation at this epoch, in mask order.
        let mut ids: Vec<u8> = sats
            .iter()
            .flat_map(|(_, sigs)| {
                sigs.iter()
                    .filter_map(|s| msm_id(system, s.band, s.attribute))
            })
            .collect();
        ids.sort_unstable();
        ids.dedup();
        let per_message = (MAX_CELLS / ids.len().max(1)).max(1);
        let ms = range_ms_m();
        let ext = kind == 7;
        let (pr_bits, pr_scale, cp_bits, cp_scale) = if ext {
            (20, P2_29, 24, P2_31)
        } else {
            (15, P2_24, 22, P2_29)
        };
        let cp_limit_m = ((1i64 << (cp_bits - 1)) - 1) as f64 * cp_scale * ms;
        let mut out = Vec::new();
        for chunk in sats.chunks(per_message) {
            // Signal mask of this message: the ids its satellites have.
            let mut mids: Vec<u8> = chunk
                .iter()
                .flat_map(|(_, sigs)| {
                    sigs.iter()
                        .filter_map(|s| msm_id(system, s.band, s.attribute))
                })
                .collect();
            mids.sort_unstable();
            mids.dedup();
            struct Cell {
                pr: Option<i64>,
                cp: Option<i64>,
                lock: u32,
                half: bool,
                cnr: u32,
                rate: Option<i64>,
            }
            struct SatData {
                id: u8,
                ext_info: u8,
                rough_ms: Option<(u32, u32)>,
                rough_rate: Option<i64>,
                cells: Vec<Option<Cell>>,
            }
            let mut data: Vec<SatData> = Vec::new();
            for (sat, sigs) in chunk {
                let by_id = |id: u8| {
                    sigs.iter()
                        .find(|s| msm_id(system, s.band, s.attribute) == Some(id))
                };
                // Rough range: the first pseudorange (else phase range) to 2^-10 ms.
                let first_pr = mids
                    .iter()
                    .filter_map(|&id| by_id(id))
                    .find_map(|s| s.pseudorange_m);
                let first_cp = || {
                    mids.iter().filter_map(|&id| by_id(id)).find_map(|s| {
                        let wl = self_wavelength(&self.glonass_channels, *sat, s.band)?;
                        s.phase_cycles.map(|p| p * wl)
                    })
                };
                let rough_units = first_pr
                    .or_else(first_cp)
                    .map(|r| (r / ms * 1024.0).round() as i64)
                    .filter(|u| (0..255 * 1024).contains(u));
                let rough_m = rough_units.map(|u| u as f64 / 1024.0 * ms);
                let first_rate = mids.iter().filter_map(|&id| by_id(id)).find_map(|s| {
                    let wl = self_wavelength(&self.glonass_channels, *sat, s.band)?;
                    s.doppler_hz.map(|d| -d * wl)
                });
                let rough_rate = if ext {
                    first_rate
                        .map(|r| r.round() as i64)
                        .filter(|r| (-8191..=8191).contains(r))
                } else {
                    None
                };
                let mut cells = Vec::with_capacity(mids.len());
                for &id in &mids {
                    let Some(s) = by_id(id) else {
                        cells.push(None);
                        continue;
                    };
                    let mut cell = Cell {
                        pr: None,
                        cp: None,
                        lock: 0,
                        half: s.lli & 2 != 0,
                        cnr: 0,
                        rate: None,
                    };
                    if let Some(rough) = rough_m {
                        if let Some(pr) = s.pseudorange_m {
                            cell.pr = self.fine(pr - rough, pr_scale * ms, pr_bits);
                        }
                        if let Some((range, lock_ms)) =
                            self.phase_range(*sat, s, t, rough, cp_limit_m)
                        {
                            cell.cp = self.fine(range - rough, cp_scale * ms, cp_bits);
                            cell.lock = if ext {
                                lock_indicator_10bit(lock_ms)
                            } else {
                                lock_indicator_4bit(lock_ms)
                            };
                        }
                    }
                    if let Some(c) = s.cnr_dbhz {
                        let (scale, max) = if ext { (16.0, 1023.0) } else { (1.0, 63.0) };
                        let v = (c * scale).round();
                        if (0.0..=max).contains(&v) {
                            cell.cnr = v as u32;
                        } else {
                            self.report.out_of_range += 1;
                        }
                    }
                    if ext {
                        if let (Some(d), Some(rr)) = (s.doppler_hz, rough_rate) {
                            match self_wavelength(&self.glonass_channels, *sat, s.band) {
                                Some(wl) => cell.rate = self.fine(-d * wl - rr as f64, 1e-4, 15),
                                None => self.report.no_channel += 1,
                            }
                        }
                    }
                    cells.push(Some(cell));
                }
                let ext_info = match system {
                    Constellation::Glonass => self
                        .glonass_channels
                        .get(&sat.prn)
                        .map_or(0, |k| (*k + 7) as u8),
                    _ => 0,
                };
                data.push(SatData {
                    id: sat.prn,
                    ext_info,
                    rough_ms: rough_units.map(|u| ((u / 1024) as u32, (u % 1024) as u32)),
                    rough_rate,
                    cells,
                });
            }
            let mut w = BitWriter::new();
            w.put(12, message_number(system, kind));
            w.put(12, i64::from(self.options.station_id));
            w.put(30, msm_epoch_field(system, t));
            w.mark_sync_bit();
            w.put(1, 0); // multiple-message bit, set by encode_epoch
            w.put(3, 0)
                .put(7, 0)
                .put(2, 0)
                .put(2, 0)
                .put(1, 0)
                .put(3, 0);
            let mut sat_mask: u64 = 0;
            for d in &data {
                sat_mask |= 1 << (64 - u32::from(d.id));
            }
            w.put(64, sat_mask as i64);
            let mut sig_mask: u32 = 0;
            for &id in &mids {
                sig_mask |= 1 << (32 - u32::from(id));
            }
            w.put(32, i64::from(sig_mask));
            for d in &data {
                for c in &d.cells {
                    w.put(1, i64::from(c.is_some()));
                }
            }
            for d in &data {
                w.put(8, d.rough_ms.map_or(255, |(i, _)| i64::from(i)));
            }
            if ext {
                for d in &data {
                    w.put(4, i64::from(d.ext_info));
                }
            }
            for d in &data {
                w.put(10, d.rough_ms.map_or(0, |(_, f)| i64::from(f)));
            }
            if ext {
                for d in &data {
                    w.put(14, d.rough_rate.unwrap_or(-8192));
                }
            }
            let cells: Vec<&Cell> = data.iter().flat_map(|d| d.cells.iter().flatten()).collect();
            for c in &cells {
                w.put(pr_bits, c.pr.unwrap_or(-(1 << (pr_bits - 1))));
            }
            for c in &cells {
                w.put(cp_bits, c.cp.unwrap_or(-(1 << (cp_bits - 1))));
            }
            for c in &cells {
                w.put(if ext { 10 } else { 4 }, i64::from(c.lock));
            }
            for c in &cells {
                w.put(1, i64::from(c.half));
            }
            for c in &cells {
                w.put(if ext { 10 } else { 6 }, i64::from(c.cnr));
            }
            if ext {
                for c in &cells {
                    w.put(15, c.rate.unwrap_or(-16384));
                }
            }
            out.push(w);
        }
        out
    }

    /// `value / scale` rounded, when it fits `bits` signed bits with the most negative value
    /// (the invalid mark) left out.
    fn fine(&mut self, value: f64, scale: f64, bits: usize) -> Option<i64> {
        let v = (value / scale).round();
        let max = ((1i64 << (bits - 1)) - 1) as f64;
        if v.is_finite() && v.abs() <= max {
            Some(v as i64)
        } else {
            self.report.out_of_range += 1;
            None
        }
    }

    /// Legacy 1004 (GPS) or 1012 (GLONASS): L1 and L2 code, phase, lock and C/N0 per satellite.
    fn legacy(
        &mut self,
        system: Constellation,
        t: Epoch,
        sats: &[(Sat, Vec<SigValues>)],
    ) -> Vec<BitWriter> {
        let glonass = system == Constellation::Glonass;
        let mut rows: Vec<BitWriter> = Vec::new();
        for (sat, sigs) in sats {
            let (l1, l2) = legacy_pair(system, sigs);
            // One L1 and one L2 signal a satellite: the others are not sent.
            for s in sigs {
                let chosen = [l1, l2]
                    .iter()
                    .flatten()
                    .any(|c| c.band == s.band && c.attribute == s.attribute);
                if !chosen {
                    *self
                        .report
                        .unsupported
                        .entry(format!(
                            "{}:{}{} (legacy: one L1 and one L2 signal)",
                            system.letter(),
                            s.band,
                            s.attribute as char
                        ))
                        .or_default() += 1;
                }
            }
            let Some(l1) = l1 else {
                if let Some(s) = l2 {
                    *self
                        .report
                        .unsupported
                        .entry(format!(
                            "{}:{}{} (legacy: no L1)",
                            system.letter(),
                            s.band,
                            s.attribute as char
                        ))
                        .or_default() += 1;
                }
                continue;
            };
            let Some(pr1) = l1.pseudorange_m else {
                continue;
            };
            let channel = self.glonass_channels.get(&sat.prn).copied();
            if glonass && channel.is_none() {
                self.report.no_channel += 1;
                continue;
            }
            // L1 pseudorange: modulus (light-ms for GPS, 2 light-ms for GLONASS) and 0.02 m.
            let modulus_m = if glonass {
                2.0 * range_ms_m()
            } else {
                range_ms_m()
            };
            let ambiguity = (pr1 / modulus_m).floor();
            if !(0.0..=255.0).contains(&ambiguity) {
                self.report.out_of_range += 1;
                continue;
            }
            let pr1_units = ((pr1 - ambiguity * modulus_m) / 0.02).round() as i64;
            let max_pr1 = if glonass {
                (1 << 25) - 1
            } else {
                (1 << 24) - 1
            };
            if pr1_units > max_pr1 {
                self.report.out_of_range += 1;
                continue;
            }
            let pr1_sent = ambiguity * modulus_m + pr1_units as f64 * 0.02;
            let limit_m = ((1i64 << 19) - 1) as f64 * 0.0005;
            let mut w = BitWriter::new();
            w.put(6, i64::from(sat.prn));
            let code1 = i64::from(l1.attribute == b'P');
            if glonass {
                w.put(1, code1);
                w.put(5, i64::from(channel.unwrap_or(0)) + 7);
                w.put(25, pr1_units);
            } else {
                w.put(1, code1);
                w.put(24, pr1_units);
            }
            let phase1 = self.phase_range(*sat, l1, t, pr1_sent, limit_m);
            match phase1.and_then(|(r, _)| self.fine(r - pr1_sent, 0.0005, 20)) {
                Some(v) => w.put(20, v),
                None => w.put(20, -(1 << 19)),
            };
            w.put(7, phase1.map_or(0, |(_, l)| lock_indicator_legacy(l)));
            w.put(if glonass { 7 } else { 8 }, ambiguity as i64);
            w.put(
                8,
                l1.cnr_dbhz
                    .map_or(0, |c| (c * 4.0).round().clamp(0.0, 255.0) as i64),
            );
            match l2 {
                Some(l2) => {
                    // DF016 (GPS): 0 C/A or L2C, 1 P(Y), 2 cross-correlated, 3 correlated P(Y);
                    // DF046 (GLONASS): 0 C/A, 1 P.
                    let code2 = match (glonass, l2.attribute) {
                        (false, b'P') => 1,
                        (false, b'D') => 2,
                        (false, b'W') => 3,
                        (false, _) | (true, b'C') => 0,
                        (true, _) => 1,
                    };
                    w.put(2, code2);
                    let pr2 = l2
                        .pseudorange_m
                        .and_then(|p| self.fine(p - pr1_sent, 0.02, 14));
                    w.put(14, pr2.unwrap_or(-(1 << 13)));
                    let phase2 = self.phase_range(*sat, l2, t, pr1_sent, limit_m);
                    match phase2.and_then(|(r, _)| self.fine(r - pr1_sent, 0.0005, 20)) {
                        Some(v) => w.put(20, v),
                        None => w.put(20, -(1 << 19)),
                    };
                    w.put(7, phase2.map_or(0, |(_, l)| lock_indicator_legacy(l)));
                    w.put(
                        8,
                        l2.cnr_dbhz
                            .map_or(0, |c| (c * 4.0).round().clamp(0.0, 255.0) as i64),
                    );
                }
                None => {
                    w.put(2, 0)
                        .put(14, -(1 << 13))
                        .put(20, -(1 << 19))
                        .put(7, 0)
                        .put(8, 0);
                }
            }
            rows.push(w);
        }
        // Satellites per message: the 5-bit count allows 31.
        let mut out = Vec::new();
        for chunk in rows.chunks(31) {
            let mut w = BitWriter::new();
            w.put(12, if glonass { 1012 } else { 1004 });
            w.put(12, i64::from(self.options.station_id));
            if glonass {
                let g = t.to_system(TimeSystem::Glonasst);
                w.put(27, g.ns().rem_euclid(NS_PER_DAY) / 1_000_000);
            } else {
                w.put(30, t.ns().rem_euclid(obs::time::NS_PER_WEEK) / 1_000_000);
            }
            w.mark_sync_bit();
            w.put(1, 0);
            w.put(5, chunk.len() as i64);
            w.put(1, 0).put(3, 0);
            for r in chunk {
                w.append(r);
            }
            out.push(w);
        }
        out
    }
}

/// The wavelength (m) of `band` of `sat` with the channels known.
fn self_wavelength(channels: &BTreeMap<u8, i8>, sat: Sat, band: u8) -> Option<f64> {
    let channel = channels.get(&sat.prn).copied();
    carrier_hz(sat.system, band, channel).map(|f| pvt::constants::C_M_PER_S / f)
}

/// The L1 and L2 signals a legacy message carries: GPS L1 C/A or P(Y), L2 C, P(Y) or other;
/// GLONASS L1 C/A or P, L2 C/A or P. The first of each band in RINEX order.
fn legacy_pair(
    system: Constellation,
    sigs: &[SigValues],
) -> (Option<&SigValues>, Option<&SigValues>) {
    let ok1 = |s: &&SigValues| s.band == 1 && matches!(s.attribute, b'C' | b'P' | b'W');
    let ok2 = |s: &&SigValues| {
        s.band == 2
            && match system {
                Constellation::Glonass => matches!(s.attribute, b'C' | b'P'),
                _ => matches!(s.attribute, b'C' | b'P' | b'W' | b'D' | b'L' | b'S' | b'X'),
            }
    };
    (sigs.iter().find(ok1), sigs.iter().find(ok2))
}

/// The MSM signal id of a RINEX band and attribute (inverse of [`msm_signal`]).
pub fn msm_id(system: Constellation, band: u8, attribute: u8) -> Option<u8> {
    (1..=32).find(|&id| msm_signal(system, id) == Some((band, attribute)))
}

fn message_number(system: Constellation, kind: u8) -> i64 {
    let base = match system {
        Constellation::Gps => 1070,
        Constellation::Glonass => 1080,
        Constellation::Galileo => 1090,
        Constellation::Qzss => 1110,
        _ => 1120,
    };
    base + i64::from(kind)
}

/// The MSM epoch time field of GPST instant `t` for `system`.
fn msm_epoch_field(system: Constellation, t: Epoch) -> i64 {
    match system {
        Constellation::Glonass => {
            let g = t.to_system(TimeSystem::Glonasst);
            let day = g.ns().div_euclid(NS_PER_DAY);
            let tod_ms = g.ns().rem_euclid(NS_PER_DAY) / 1_000_000;
            // 1980-01-06 was a Sunday: day 0 of the week.
            (day.rem_euclid(7) << 27) | tod_ms
        }
        Constellation::BeiDou => {
            let b = t.to_system(TimeSystem::Bdt);
            b.week_ns().1 / 1_000_000
        }
        _ => t.week_ns().1 / 1_000_000,
    }
}

/// DF402 (MSM4/5): the largest indicator whose minimum lock time ≤ `ms`.
fn lock_indicator_4bit(ms: i64) -> u32 {
    (1..=15u32).rev().find(|i| ms >= 1 << (i + 4)).unwrap_or(0)
}

/// DF407 (MSM6/7): the largest indicator whose minimum lock time ≤ `ms`.
fn lock_indicator_10bit(ms: i64) -> u32 {
    if ms < 64 {
        return ms.max(0) as u32;
    }
    // Segments of 32 values with step 2^s: i in [32(s+1), 32(s+2)) covers
    // [2^s i - off(s), ...); off as in the decoder.
    let mut best = 63;
    for i in 64..=704u32 {
        if crate::msm::lock_time_10bit_ms(i) as i64 <= ms {
            best = i;
        } else {
            break;
        }
    }
    best
}

/// DF013/DF019 (legacy, 7 bits): the indicator of lock time `ms` (RTCM 10403.3 table 3.4-2).
fn lock_indicator_legacy(ms: i64) -> i64 {
    let s = ms / 1000;
    if s < 24 {
        s
    } else if s < 72 {
        (s + 24) / 2
    } else if s < 168 {
        (s + 120) / 4
    } else if s < 360 {
        (s + 408) / 8
    } else if s < 744 {
        (s + 1176) / 16
    } else if s < 937 {
        (s + 3096) / 32
    } else {
        127
    }
}

/// The time (ms) a legacy lock indicator stands for (its lower bound; the inverse of
/// [`lock_indicator_legacy`]).
pub(crate) fn legacy_lock_ms(i: u32) -> u32 {
    let i = i64::from(i);
    let s = match i {
        0..=23 => i,
        24..=47 => 2 * i - 24,
        48..=71 => 4 * i - 120,
        72..=95 => 8 * i - 408,
        96..=119 => 16 * i - 1176,
        120..=126 => 32 * i - 3096,
        _ => 937,
    };
    (s * 1000) as u32
}

// The decoder's scale factors and π, one home each.
use crate::eph::SC2RAD;
use crate::msm::{P2_24, P2_29, P2_31};

fn p2(n: i32) -> f64 {
    2f64.powi(n)
}

/// `v / scale` rounded, as a field value.
fn q(v: f64, scale: f64) -> i64 {
    (v / scale).round() as i64
}

/// GPS/QZSS/BeiDou URA index of an accuracy (m): the smallest whose value covers it.
fn ura_index(accuracy_m: Option<f64>) -> i64 {
    const URA_M: [f64; 15] = [
        2.4, 3.4, 4.85, 6.85, 9.65, 13.65, 24.0, 48.0, 96.0, 192.0, 384.0, 768.0, 1536.0, 3072.0,
        6144.0,
    ];
    match accuracy_m {
        Some(a) => URA_M.iter().position(|&u| a <= u + 1e-9).unwrap_or(15) as i64,
        None => 15,
    }
}

/// Galileo SISA index of an accuracy (m) (Galileo OS SIS ICD §5.1.12); 255 unknown.
fn sisa_index(accuracy_m: Option<f64>) -> i64 {
    let Some(a) = accuracy_m.filter(|a| a.is_finite() && *a >= 0.0) else {
        return 255;
    };
    let i = if a < 0.5 {
        a / 0.01
    } else if a < 1.0 {
        50.0 + (a - 0.5) / 0.02
    } else if a < 2.0 {
        75.0 + (a - 1.0) / 0.04
    } else if a <= 6.0 {
        100.0 + (a - 2.0) / 0.16
    } else {
        return 255;
    };
    i.round() as i64
}

/// The orbit fields crs ... √A (1019, 1042, 1044, 1045, 1046 share them; BeiDou wider).
fn put_orbit1(w: &mut BitWriter, k: &KeplerEphemeris, beidou: bool) {
    let (hb, hs, rb, rs) = if beidou {
        (18, p2(-31), 18, p2(-6))
    } else {
        (16, p2(-29), 16, p2(-5))
    };
    w.put(rb, q(k.crs_m, rs));
    w.put(16, q(k.delta_n_rad_per_s / SC2RAD, p2(-43)));
    w.put(32, q(k.m0_rad / SC2RAD, p2(-31)));
    w.put(hb, q(k.cuc_rad, hs));
    w.put(32, q(k.e, p2(-33)));
    w.put(hb, q(k.cus_rad, hs));
    w.put(32, q(k.sqrt_a_sqrt_m, p2(-19)));
}

/// The orbit fields cic ... Ω̇.
fn put_orbit2(w: &mut BitWriter, k: &KeplerEphemeris, beidou: bool) {
    let (hb, hs, rb, rs) = if beidou {
        (18, p2(-31), 18, p2(-6))
    } else {
        (16, p2(-29), 16, p2(-5))
    };
    w.put(hb, q(k.cic_rad, hs));
    w.put(32, q(k.omega0_rad / SC2RAD, p2(-31)));
    w.put(hb, q(k.cis_rad, hs));
    w.put(32, q(k.i0_rad / SC2RAD, p2(-31)));
    w.put(rb, q(k.crc_m, rs));
    w.put(32, q(k.omega_rad / SC2RAD, p2(-31)));
    w.put(24, q(k.omega_dot_rad_per_s / SC2RAD, p2(-43)));
}

/// Seconds of week of an epoch on its own clock.
fn sow_s(t: Epoch) -> f64 {
    t.week_ns().1 as f64 / NS_PER_S as f64
}

/// The framed ephemeris message of a record: 1019 (GPS LNAV), 1044 (QZSS), 1045 (Galileo
/// F/NAV), 1046 (I/NAV), 1042 (BeiDou), 1020 (GLONASS). `None` for a kind RTCM has no message
/// for (NavIC).
pub fn encode_ephemeris(e: &Ephemeris) -> Option<Vec<u8>> {
    let mut w = BitWriter::new();
    match e {
        Ephemeris::Kepler(k) => match k.message {
            NavMessage::GpsLnav => {
                w.put(12, 1019).put(6, i64::from(k.sat.prn));
                w.put(10, k.toc.week_ns().0.rem_euclid(1024));
                w.put(4, ura_index(k.accuracy_m)).put(2, 0);
                w.put(14, q(k.idot_rad_per_s / SC2RAD, p2(-43)));
                w.put(8, i64::from(k.iode));
                w.put(16, q(sow_s(k.toc), 16.0));
                w.put(8, q(k.af2_s_per_s2, p2(-55)));
                w.put(16, q(k.af1_s_per_s, p2(-43)));
                w.put(22, q(k.af0_s, p2(-31)));
                w.put(10, i64::from(k.iodc.unwrap_or(k.iode)));
                put_orbit1(&mut w, k, false);
                w.put(16, q(k.toe_sow_s, 16.0));
                put_orbit2(&mut w, k, false);
                w.put(8, q(k.tgd_s, p2(-31)));
                w.put(6, i64::from(k.health)).put(1, 0);
                w.put(1, i64::from(k.fit_interval_s > 4.0 * 3600.0));
            }
            NavMessage::QzssLnav => {
                w.put(12, 1044).put(4, i64::from(k.sat.prn));
                w.put(16, q(sow_s(k.toc), 16.0));
                w.put(8, q(k.af2_s_per_s2, p2(-55)));
                w.put(16, q(k.af1_s_per_s, p2(-43)));
                w.put(22, q(k.af0_s, p2(-31)));
                w.put(8, i64::from(k.iode));
                put_orbit1(&mut w, k, false);
                w.put(16, q(k.toe_sow_s, 16.0));
                put_orbit2(&mut w, k, false);
                w.put(14, q(k.idot_rad_per_s / SC2RAD, p2(-43)));
                w.put(2, 0);
                w.put(10, k.toc.week_ns().0.rem_euclid(1024));
                w.put(4, ura_index(k.accuracy_m));
                w.put(6, i64::from(k.health));
                w.put(8, q(k.tgd_s, p2(-31)));
                w.put(10, i64::from(k.iodc.unwrap_or(k.iode)));
                w.put(1, i64::from(k.fit_interval_s > 2.0 * 3600.0));
            }
            NavMessage::GalInav | NavMessage::GalFnav => {
                let inav = k.message == NavMessage::GalInav;
                w.put(12, if inav { 1046 } else { 1045 });
                w.put(6, i64::from(k.sat.prn));
                w.put(12, (k.toc.week_ns().0 - 1024).rem_euclid(4096));
                w.put(10, i64::from(k.iode));
                w.put(8, sisa_index(k.accuracy_m));
                w.put(14, q(k.idot_rad_per_s / SC2RAD, p2(-43)));
                w.put(14, q(sow_s(k.toc), 60.0));
                w.put(6, q(k.af2_s_per_s2, p2(-59)));
                w.put(21, q(k.af1_s_per_s, p2(-46)));
                w.put(31, q(k.af0_s, p2(-34)));
                put_orbit1(&mut w, k, false);
                w.put(14, q(k.toe_sow_s, 60.0));
                put_orbit2(&mut w, k, false);
                w.put(10, q(k.tgd_s, p2(-32)));
                let h = i64::from(k.health);
                if inav {
                    w.put(10, q(k.tgd2_s.unwrap_or(0.0), p2(-32)));
                    w.put(2, (h >> 7) & 3).put(1, (h >> 6) & 1);
                    w.put(2, (h >> 1) & 3).put(1, h & 1);
                    w.put(2, 0);
                } else {
                    w.put(2, (h >> 4) & 3).put(1, (h >> 3) & 1);
                    w.put(7, 0);
                }
            }
            NavMessage::BdsD1 | NavMessage::BdsD2 => {
                w.put(12, 1042).put(6, i64::from(k.sat.prn));
                // BDT week from 2006-01-01 (GPS week 1356).
                w.put(13, (k.toc.week_ns().0 - 1356).rem_euclid(8192));
                w.put(4, ura_index(k.accuracy_m));
                w.put(14, q(k.idot_rad_per_s / SC2RAD, p2(-43)));
                w.put(5, i64::from(k.iode));
                w.put(17, q(sow_s(k.toc), 8.0));
                w.put(11, q(k.af2_s_per_s2, p2(-66)));
                w.put(22, q(k.af1_s_per_s, p2(-50)));
                w.put(24, q(k.af0_s, p2(-33)));
                w.put(5, i64::from(k.iodc.unwrap_or(0)));
                put_orbit1(&mut w, k, true);
                w.put(17, q(k.toe_sow_s, 8.0));
                put_orbit2(&mut w, k, true);
                w.put(10, q(k.tgd_s, 1e-10));
                w.put(10, q(k.tgd2_s.unwrap_or(0.0), 1e-10));
                w.put(1, i64::from(k.health & 1));
            }
            _ => return None,
        },
        Ephemeris::Glonass(g) => put_glonass(&mut w, g),
    }
    Some(w.frame())
}

/// 1020 (RTCM 10403.3 §3.5.4, DF038-DF136).
fn put_glonass(w: &mut BitWriter, g: &GlonassEphemeris) {
    let tod_s = |t: Epoch| {
        t.to_system(TimeSystem::Glonasst)
            .ns()
            .rem_euclid(NS_PER_DAY)
            / NS_PER_S
    };
    let tb_s = tod_s(g.toc);
    let tk_s = tod_s(g.transmission.unwrap_or(g.toc));
    w.put(12, 1020).put(6, i64::from(g.sat.prn));
    w.put(5, i64::from(g.frequency_channel) + 7);
    w.put(1, 0).put(1, 0).put(2, 0);
    w.put(5, tk_s / 3600)
        .put(6, (tk_s % 3600) / 60)
        .put(1, i64::from(tk_s % 60 >= 30));
    w.put(1, i64::from(g.health & 1)).put(1, 0);
    w.put(7, tb_s / 900);
    for i in 0..3 {
        w.put_sm(24, q(g.vel_m_per_s[i] * 1e-3, p2(-20)));
        w.put_sm(27, q(g.pos_m[i] * 1e-3, p2(-11)));
        w.put_sm(5, q(g.acc_m_per_s2[i] * 1e-3, p2(-30)));
    }
    w.put(1, 0);
    w.put_sm(11, q(g.gamma_n, p2(-40)));
    w.put(2, 0).put(1, 0);
    w.put_sm(22, q(-g.minus_tau_n_s, p2(-30)));
    w.put_sm(5, q(g.group_delay_l1_l2_s.unwrap_or(0.0), p2(-30)));
    w.put(5, g.age_days.round().clamp(0.0, 31.0) as i64);
    // P4, FT, NT, M, availability, NA, τc, N4, τGPS, ln: not in RINEX.
    w.put(1, 0)
        .put(4, 15)
        .put(11, 0)
        .put(2, 1)
        .put(1, 0)
        .put(11, 0);
    w.put(32, 0).put(5, 0).put_sm(22, 0).put(1, 0).put(7, 0);
}

/// The framed 1006 of an antenna reference point (ECEF, m) and antenna height (m).
pub fn encode_station(station_id: u16, arp_ecef_m: [f64; 3], antenna_height_m: f64) -> Vec<u8> {
    let mut w = BitWriter::new();
    w.put(12, 1006).put(12, i64::from(station_id)).put(6, 0);
    w.put(1, 1).put(1, 1).put(1, 1).put(1, 0);
    w.put(38, q(arp_ecef_m[0], 1e-4)).put(1, 0).put(1, 0);
    w.put(38, q(arp_ecef_m[1], 1e-4)).put(2, 0);
    w.put(38, q(arp_ecef_m[2], 1e-4));
    w.put(16, q(antenna_height_m, 1e-4).clamp(0, 65_535));
    w.frame()
}

/// The framed 1013 of a GPST instant: MJD and seconds of the UTC day, leap seconds, no
/// message announcements.
pub fn encode_date(station_id: u16, t: Epoch) -> Vec<u8> {
    let gpst = t.to_system(TimeSystem::Gpst);
    let utc = gpst.to_system(TimeSystem::Utc);
    let days = utc.ns().div_euclid(NS_PER_DAY);
    let sod = utc.ns().rem_euclid(NS_PER_DAY) / NS_PER_S;
    let leap = (gpst.ns() - utc.ns()) / NS_PER_S;
    let mut w = BitWriter::new();
    w.put(12, 1013).put(12, i64::from(station_id));
    w.put(16, days + 44_244).put(17, sod).put(5, 0).put(8, leap);
    w.frame()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msm::lock_time_10bit_ms;

    #[test]
    fn lock_indicators_invert_the_decoder_tables() {
        for ms in [
            0i64,
            1,
            31,
            32,
            33,
            63,
            64,
            100,
            1000,
            30_000,
            600_000,
            100_000_000,
        ] {
            let i = lock_indicator_10bit(ms);
            assert!(lock_time_10bit_ms(i) as i64 <= ms, "{ms}: {i}");
            if i < 704 {
                assert!(lock_time_10bit_ms(i + 1) as i64 > ms, "{ms}: {i}");
            }
            let j = lock_indicator_4bit(ms);
            let min = if j == 0 { 0 } else { 1i64 << (j + 4) };
            assert!(min <= ms && (j == 15 || ms < 1i64 << (j + 5)), "{ms}: {j}");
        }
        for s in [0i64, 23, 24, 71, 72, 200, 500, 800, 936, 2000] {
            let i = lock_indicator_legacy(s * 1000);
            assert!(i64::from(legacy_lock_ms(i as u32)) <= s * 1000, "{s}: {i}");
        }
    }

    #[test]
    fn msm_ids_invert_the_signal_tables() {
        for sys in [
            Constellation::Gps,
            Constellation::Glonass,
            Constellation::Galileo,
            Constellation::BeiDou,
            Constellation::Qzss,
        ] {
            for id in 1..=32 {
                if let Some((b, a)) = msm_signal(sys, id) {
                    assert_eq!(msm_id(sys, b, a), Some(id));
                }
            }
        }
    }
}
