//! From decoded epochs to RINEX 3 records: the observation codes of the signals seen, a header,
//! and [`ObsEpoch`]s in the header's column order.

use std::collections::{BTreeMap, BTreeSet};

use obs::{Constellation, Epoch, EpochFlag, Obs, ObsCode, ObsEpoch, ObsHeader};

use crate::decoder::ObsRecord;
use crate::station::{StationEquipment, StationPosition};

/// The signals (band, attribute) seen per constellation.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SignalSet {
    signals: BTreeMap<Constellation, BTreeSet<(u8, u8)>>,
}

impl SignalSet {
    /// An empty set.
    pub fn new() -> SignalSet {
        SignalSet::default()
    }

    /// Adds the signals of an epoch.
    pub fn add(&mut self, record: &ObsRecord) {
        for s in &record.signals {
            self.signals
                .entry(s.sat.system)
                .or_default()
                .insert((s.band, s.attribute));
        }
    }

    /// Whether every signal of `record` is in the set.
    pub fn covers(&self, record: &ObsRecord) -> bool {
        record.signals.iter().all(|s| {
            self.signals
                .get(&s.sat.system)
                .is_some_and(|set| set.contains(&(s.band, s.attribute)))
        })
    }

    /// Whether no signal was seen.
    pub fn is_empty(&self) -> bool {
        self.signals.is_empty()
    }

    /// The observation codes of `system`: per signal (band, then attribute order) its C, L, D
    /// and S codes.
    pub fn codes(&self, system: Constellation) -> Vec<ObsCode> {
        let mut out = Vec::new();
        for &(band, attr) in self.signals.get(&system).into_iter().flatten() {
            for kind in [b'C', b'L', b'D', b'S'] {
                out.push(ObsCode::from_bytes([kind, b'0' + band, attr]));
            }
        }
        out
    }
}

/// What a header is made of besides the codes.
#[derive(Debug, Clone, Default)]
pub struct HeaderInfo {
    /// `MARKER NAME`.
    pub marker_name: String,
    /// Antenna reference point (1005/1006).
    pub station: Option<StationPosition>,
    /// Antenna and receiver (1007/1008/1033).
    pub equipment: Option<StationEquipment>,
    /// GLONASS slot → frequency channel.
    pub glonass_channels: BTreeMap<u8, i8>,
    /// The epoch interval (s), when known.
    pub interval_s: Option<f64>,
    /// Time of the first epoch (GPST).
    pub first: Option<Epoch>,
    /// Time of the last epoch (GPST).
    pub last: Option<Epoch>,
    /// `PGM / RUN BY / DATE`.
    pub program: [String; 3],
    /// `COMMENT` lines.
    pub comments: Vec<String>,
}

/// A RINEX 3.05 observation header (GPST) for `signals` and `info`.
pub fn header(signals: &SignalSet, info: &HeaderInfo) -> ObsHeader {
    let mut h = ObsHeader::new_v3();
    for sys in Constellation::ALL {
        let codes = signals.codes(sys);
        if !codes.is_empty() {
            h.set_codes(sys, codes);
        }
    }
    let systems: Vec<Constellation> = h.systems().collect();
    h.system_letter = match systems.as_slice() {
        [one] => one.letter(),
        _ => 'M',
    };
    h.marker_name = info.marker_name.clone();
    h.program = info.program.clone();
    h.comments = info.comments.clone();
    if let Some(s) = &info.station {
        h.approx_position_m = Some(s.arp_ecef_m);
        h.antenna_delta_hen_m = Some([s.antenna_height_m.unwrap_or(0.0), 0.0, 0.0]);
    }
    if let Some(e) = &info.equipment {
        h.antenna.kind = e.antenna_type.clone();
        h.antenna.number = e.antenna_serial.clone();
        h.receiver.kind = e.receiver_type.clone();
        h.receiver.version = e.receiver_firmware.clone();
        h.receiver.number = e.receiver_serial.clone();
    }
    h.glonass_slots = info
        .glonass_channels
        .iter()
        .map(|(&s, &k)| (s, k))
        .collect();
    h.interval_s = info.interval_s;
    h.time_of_first_obs = info.first;
    h.time_of_last_obs = info.last;
    h.signal_strength_unit = Some("DBHZ".to_string());
    h
}

/// Fills `out` with `record` in the column order of `header`; returns the number of values
/// whose code the header lacks (dropped). `out` keeps its allocations.
pub fn fill_epoch(record: &ObsRecord, header: &ObsHeader, out: &mut ObsEpoch) -> usize {
    let time = record
        .time
        .unwrap_or(Epoch::from_ns(0, obs::TimeSystem::Gpst));
    out.reset(time, EpochFlag::Ok);
    let mut dropped = 0;
    let mut row: Vec<Obs> = Vec::new();
    let signals = &record.signals;
    // Satellites in first-seen order; a satellite's signals may come from one message only.
    let mut order: Vec<obs::Sat> = Vec::new();
    for s in signals {
        if !order.contains(&s.sat) {
            order.push(s.sat);
        }
    }
    order.sort_by_key(|s| (s.system.index(), s.prn));
    for sat in order {
        let codes = header.codes(sat.system);
        if codes.is_empty() {
            dropped += signals.iter().filter(|s| s.sat == sat).count();
            continue;
        }
        row.clear();
        row.resize(codes.len(), Obs::default());
        let mut any = false;
        for s in signals.iter().filter(|s| s.sat == sat) {
            let values = [
                (b'C', s.pseudorange_m, None),
                (b'L', s.phase_cycles, Some(s.lli)),
                (b'D', s.doppler_hz, None),
                (b'S', s.cnr_dbhz, None),
            ];
            for (kind, v, lli) in values {
                let Some(v) = v.filter(|v| v.is_finite()) else {
                    continue;
                };
                let code = ObsCode::from_bytes([kind, b'0' + s.band, s.attribute]);
                match codes.iter().position(|&c| c == code) {
                    Some(k) => {
                        row[k] = Obs {
                            value: Some(v),
                            lli: lli.filter(|&l| l != 0),
                            ssi: None,
                        };
                        any = true;
                    }
                    None => dropped += 1,
                }
            }
        }
        if any {
            out.push_sat(sat, &row);
        }
    }
    dropped
}
