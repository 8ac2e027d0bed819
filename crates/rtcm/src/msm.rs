//! Multiple Signal Messages MSM4, MSM5, MSM6 and MSM7 (RTCM 10403.3 §3.5.12): the header with
//! its satellite, signal and cell masks, then the satellite and signal data, field by field.

use obs::Constellation;

use crate::bits::Bits;
use crate::MessageError;

/// Light-milliseconds in metres: the unit of MSM ranges (c × 1 ms).
pub(crate) fn range_ms_m() -> f64 {
    pvt::constants::C_M_PER_S * 1e-3
}

/// The system of an MSM message number, and its MSM kind (1-7), when it is one.
pub fn msm_kind(message_type: u16) -> Option<(Constellation, u8)> {
    let system = match message_type / 10 {
        107 => Constellation::Gps,
        108 => Constellation::Glonass,
        109 => Constellation::Galileo,
        111 => Constellation::Qzss,
        112 => Constellation::BeiDou,
        _ => return None,
    };
    let kind = (message_type % 10) as u8;
    (1..=7).contains(&kind).then_some((system, kind))
}

/// One cell (satellite × signal) of an MSM message, in physical units; `None` where the message
/// marks the field invalid (or the kind has none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsmCell {
    /// Index into [`MsmMessage::sats`].
    pub sat_index: usize,
    /// Signal id 1-32 of the signal mask.
    pub signal_id: u8,
    /// Pseudorange (m).
    pub pseudorange_m: Option<f64>,
    /// Phase range (m): carrier phase times wavelength.
    pub phase_range_m: Option<f64>,
    /// Phase-range rate (m/s).
    pub phase_range_rate_m_per_s: Option<f64>,
    /// Lock time (ms), from the lock-time indicator.
    pub lock_time_ms: u32,
    /// Half-cycle ambiguity indicator.
    pub half_cycle: bool,
    /// Carrier-to-noise density (dB-Hz); `None` when 0 (not given).
    pub cnr_dbhz: Option<f64>,
}

/// One satellite of an MSM message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsmSat {
    /// Satellite id 1-64 of the satellite mask (QZSS: 1 = J01, PRN 193).
    pub id: u8,
    /// Extended satellite information (MSM5/7; GLONASS: frequency channel + 7).
    pub extended_info: Option<u8>,
}

/// A decoded MSM message.
#[derive(Debug, Clone, PartialEq)]
pub struct MsmMessage {
    /// The constellation.
    pub system: Constellation,
    /// 4, 5, 6 or 7.
    pub kind: u8,
    /// Reference station id.
    pub station_id: u16,
    /// Epoch time field: GPS/Galileo/QZSS ms of week, BeiDou ms of BDT week, GLONASS day of week
    /// (bits 27-29) and ms of GLONASS day (bits 0-26), as sent.
    pub epoch_field: u32,
    /// Multiple-message bit: more MSM messages of this epoch follow.
    pub more_follow: bool,
    /// Issue of data station.
    pub iods: u8,
    /// Clock steering indicator.
    pub clock_steering: u8,
    /// External clock indicator.
    pub external_clock: u8,
    /// Divergence-free smoothing indicator.
    pub smoothing: bool,
    /// Smoothing interval code.
    pub smoothing_interval: u8,
    /// Satellites, in mask order.
    pub sats: Vec<MsmSat>,
    /// Cells, satellite-major in mask order.
    pub cells: Vec<MsmCell>,
}

/// Lock time (ms) of the 4-bit indicator (MSM4, MSM5; DF402).
fn lock_time_4bit_ms(i: u32) -> u32 {
    if i == 0 {
        0
    } else {
        1 << (i + 4)
    }
}

/// Lock time (ms) of the extended 10-bit indicator (MSM6, MSM7; DF407): piecewise linear
/// with the step doubling every 32 values.
pub(crate) fn lock_time_10bit_ms(i: u32) -> u32 {
    if i < 64 {
        return i;
    }
    if i > 704 {
        return 0;
    }
    // Segment s ≥ 1 covers i in [32(s+1), 32(s+2)) with step 2^s.
    let s = (i / 32) - 1;
    let v = (i64::from(i) << s) - lock_offset(s);
    v.clamp(0, i64::from(u32::MAX)) as u32
}

/// Offset of the DF407 segment `s` (table 3.5-75): 64, 256, 768, ... for s = 1, 2, 3, ...
fn lock_offset(s: u32) -> i64 {
    // value(i) = 2^s i - off(s); continuity at i = 32(s+1): 2^(s-1) 32(s+1) - off(s-1)
    // = 2^s 32(s+1) - off(s)  =>  off(s) = off(s-1) + 2^(s-1) 32 (s+1), off(0) = 0.
    (1..=s)
        .map(|k| (1i64 << (k - 1)) * 32 * i64::from(k + 1))
        .sum()
}

/// Decodes an MSM4-7 payload (the message number is in its first 12 bits).
pub fn decode_msm(payload: &[u8]) -> Result<MsmMessage, MessageError> {
    let mut b = Bits::new(payload);
    let message_type = b.u(12)? as u16;
    let (system, kind) = msm_kind(message_type).ok_or(MessageError::Unsupported(message_type))?;
    if !(4..=7).contains(&kind) {
        return Err(MessageError::Unsupported(message_type));
    }
    let station_id = b.u(12)? as u16;
    let epoch_field = b.u32(30)?;
    let more_follow = b.u(1)? == 1;
    let iods = b.u(3)? as u8;
    b.skip(7)?;
    let clock_steering = b.u(2)? as u8;
    let external_clock = b.u(2)? as u8;
    let smoothing = b.u(1)? == 1;
    let smoothing_interval = b.u(3)? as u8;
    let sat_mask = b.u(64)?;
    let sig_mask = b.u(32)?;
    let sat_ids: Vec<u8> = (0..64u8)
        .filter(|i| sat_mask >> (63 - i) & 1 == 1)
        .map(|i| i + 1)
        .collect();
    let sig_ids: Vec<u8> = (0..32u8)
        .filter(|i| sig_mask >> (31 - i) & 1 == 1)
        .map(|i| i + 1)
        .collect();
    let ncell = sat_ids.len() * sig_ids.len();
    if ncell > 64 {
        return Err(MessageError::Invalid(format!(
            "{} satellites × {} signals: more than 64 cells",
            sat_ids.len(),
            sig_ids.len()
        )));
    }
    let mut cell_of = Vec::with_capacity(ncell);
    for (si, _) in sat_ids.iter().enumerate() {
        for &sig in &sig_ids {
            if b.u(1)? == 1 {
                cell_of.push((si, sig));
            }
        }
    }
    let nsat = sat_ids.len();
    let n = cell_of.len();
    let ext = matches!(kind, 5 | 7);
    // Satellite data, field by field.
    let mut rough_ms = vec![None; nsat];
    for r in rough_ms.iter_mut() {
        let v = b.u(8)?;
        *r = (v != 255).then_some(v as f64);
    }
    let mut ext_info = vec![None; nsat];
    if ext {
        for e in ext_info.iter_mut() {
            *e = Some(b.u(4)? as u8);
        }
    }
    let mut rough_mod = vec![0.0; nsat];
    for r in rough_mod.iter_mut() {
        *r = b.u(10)? as f64;
    }
    let mut rough_rate = vec![None; nsat];
    if ext {
        for r in rough_rate.iter_mut() {
            let v = b.s(14)?;
            *r = (v != -8192).then_some(v as f64);
        }
    }
    // Signal data, field by field.
    let (pr_bits, pr_scale, cp_bits, cp_scale, lock_bits, cnr_bits, cnr_scale) = match kind {
        4 | 5 => (15, P2_24, 22, P2_29, 4, 6, 1.0),
        _ => (20, P2_29, 24, P2_31, 10, 10, 0.0625),
    };
    let mut fine_pr = vec![None; n];
    for f in fine_pr.iter_mut() {
        let v = b.s(pr_bits)?;
        *f = (v != -(1 << (pr_bits - 1))).then_some(v as f64 * pr_scale);
    }
    let mut fine_cp = vec![None; n];
    for f in fine_cp.iter_mut() {
        let v = b.s(cp_bits)?;
        *f = (v != -(1 << (cp_bits - 1))).then_some(v as f64 * cp_scale);
    }
    let mut lock = vec![0u32; n];
    for l in lock.iter_mut() {
        let v = b.u32(lock_bits)?;
        *l = if lock_bits == 4 {
            lock_time_4bit_ms(v)
        } else {
            lock_time_10bit_ms(v)
        };
    }
    let mut half = vec![false; n];
    for h in half.iter_mut() {
        *h = b.u(1)? == 1;
    }
    let mut cnr = vec![None; n];
    for c in cnr.iter_mut() {
        let v = b.u(cnr_bits)?;
        *c = (v != 0).then_some(v as f64 * cnr_scale);
    }
    let mut fine_rate = vec![None; n];
    if ext {
        for f in fine_rate.iter_mut() {
            let v = b.s(15)?;
            *f = (v != -16384).then_some(v as f64 * 1e-4);
        }
    }
    let ms = range_ms_m();
    let cells = cell_of
        .iter()
        .enumerate()
        .map(|(j, &(si, sig))| {
            // Rough range: whole ms plus 2^-10 ms; the satellite's range is invalid as a whole
            // when its whole-ms field is 255.
            let rough_m = rough_ms[si].map(|r| r * ms + rough_mod[si] * P2_10 * ms);
            MsmCell {
                sat_index: si,
                signal_id: sig,
                pseudorange_m: rough_m.zip(fine_pr[j]).map(|(r, f)| r + f * ms),
                phase_range_m: rough_m.zip(fine_cp[j]).map(|(r, f)| r + f * ms),
                phase_range_rate_m_per_s: rough_rate[si].zip(fine_rate[j]).map(|(r, f)| r + f),
                lock_time_ms: lock[j],
                half_cycle: half[j],
                cnr_dbhz: cnr[j],
            }
        })
        .collect();
    Ok(MsmMessage {
        system,
        kind,
        station_id,
        epoch_field,
        more_follow,
        iods,
        clock_steering,
        external_clock,
        smoothing,
        smoothing_interval,
        sats: sat_ids
            .iter()
            .zip(&ext_info)
            .map(|(&id, &e)| MsmSat {
                id,
                extended_info: e,
            })
            .collect(),
        cells,
    })
}

const P2_10: f64 = 1.0 / 1024.0;
pub(crate) const P2_24: f64 = 1.0 / 16_777_216.0;
pub(crate) const P2_29: f64 = 1.0 / 536_870_912.0;
pub(crate) const P2_31: f64 = 1.0 / 2_147_483_648.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lock_time_tables() {
        // DF402 (table 3.5-74): 0, 32, 64, ..., 524288 ms.
        assert_eq!(lock_time_4bit_ms(0), 0);
        assert_eq!(lock_time_4bit_ms(1), 32);
        assert_eq!(lock_time_4bit_ms(15), 524_288);
        // DF407 (table 3.5-75), a few rows of the published table.
        for (i, ms) in [
            (0, 0),
            (63, 63),
            (64, 64),
            (95, 126),
            (96, 128),
            (127, 252),
            (128, 256),
            (160, 512),
            (192, 1024),
            (288, 8_192),
            (320, 16_384),
            (352, 32_768),
            (704, 67_108_864),
        ] {
            assert_eq!(lock_time_10bit_ms(i), ms, "indicator {i}");
        }
        assert_eq!(lock_time_10bit_ms(705), 0);
    }

    #[test]
    fn lock_time_10bit_is_monotonic() {
        let mut last = 0;
        for i in 1..=704 {
            let v = lock_time_10bit_ms(i);
            assert!(v > last, "{i}");
            last = v;
        }
    }
}
