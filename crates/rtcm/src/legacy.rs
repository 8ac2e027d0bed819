//! Legacy RTK observables 1004 (GPS) and 1012 (GLONASS) L1/L2 extended (RTCM 10403.3 §3.5.2,
//! §3.5.3, DF009-DF050), into the decoder's observation messages: one L1 and one L2 signal
//! per satellite, code and phase, lock time, C/N0 (no Doppler).

use obs::Constellation;

use crate::bits::Bits;
use crate::decoder::{ObsCell, ObsMessage};
use crate::encode::legacy_lock_ms;
use crate::msm::range_ms_m;
use crate::MessageError;

/// The invalid mark of a 20-bit phase-range − pseudorange field (DF012, DF018, DF042, DF048).
const INVALID_PPR: i64 = -(1 << 19);
/// The invalid mark of the 14-bit L2 − L1 pseudorange difference (DF017, DF047).
const INVALID_PR21: i64 = -(1 << 13);

/// Decodes a 1004 or 1012 payload.
pub(crate) fn decode_legacy(payload: &[u8]) -> Result<ObsMessage, MessageError> {
    let mut b = Bits::new(payload);
    let t = b.u(12)? as u16;
    let glonass = match t {
        1004 => false,
        1012 => true,
        other => return Err(MessageError::Unsupported(other)),
    };
    b.skip(12)?; // station id
    let epoch_field = if glonass { b.u32(27)? } else { b.u32(30)? };
    let more_follow = b.u(1)? == 1;
    let nsat = b.u(5)? as usize;
    b.skip(4)?; // smoothing indicator and interval
    let (system, modulus_m) = if glonass {
        (Constellation::Glonass, 2.0 * range_ms_m())
    } else {
        (Constellation::Gps, range_ms_m())
    };
    let mut m = ObsMessage {
        system,
        epoch_field,
        more_follow,
        glonass_channels: Vec::new(),
        cells: Vec::with_capacity(2 * nsat),
    };
    for _ in 0..nsat {
        let prn = b.u(6)? as u8;
        let code1 = b.u(1)?;
        if glonass {
            let channel = b.u(5)? as u8;
            m.glonass_channels.push((prn, channel));
        }
        let pr1 = b.u(if glonass { 25 } else { 24 })? as f64 * 0.02;
        let ppr1 = b.s(20)?;
        let lock1 = legacy_lock_ms(b.u32(7)?);
        let amb = b.u(if glonass { 7 } else { 8 })? as f64;
        let cnr1 = b.u(8)? as f64 * 0.25;
        let code2 = b.u(2)?;
        let pr21 = b.s(14)?;
        let ppr2 = b.s(20)?;
        let lock2 = legacy_lock_ms(b.u32(7)?);
        let cnr2 = b.u(8)? as f64 * 0.25;
        // GPS ids 40-63 are SBAS in RTCM 3 (not carried here); 0 is no satellite.
        if prn == 0 || (!glonass && prn > 32) || (glonass && prn > 27) {
            continue;
        }
        let pr1_m = pr1 + amb * modulus_m;
        let a1 = if code1 == 1 { b'P' } else { b'C' };
        // DF016: 0 C/A or L2C, 1 P(Y), 2 cross-correlated, 3 correlated P(Y) (RTKLIB's reading:
        // X, P, D, W); DF046: 0 C/A, 1 P.
        let a2 = match (glonass, code2) {
            (true, 0) => b'C',
            (true, _) => b'P',
            (false, 0) => b'X',
            (false, 1) => b'P',
            (false, 2) => b'D',
            (false, _) => b'W',
        };
        let cnr = |c: f64| (c > 0.0).then_some(c);
        m.cells.push(ObsCell {
            sat_id: prn,
            signal: Some((1, a1)),
            pseudorange_m: Some(pr1_m),
            phase_range_m: (ppr1 != INVALID_PPR).then(|| pr1_m + ppr1 as f64 * 0.0005),
            phase_range_rate_m_per_s: None,
            lock_time_ms: lock1,
            half_cycle: false,
            cnr_dbhz: cnr(cnr1),
        });
        let pr2 = (pr21 != INVALID_PR21).then(|| pr1_m + pr21 as f64 * 0.02);
        let cp2 = (ppr2 != INVALID_PPR).then(|| pr1_m + ppr2 as f64 * 0.0005);
        if pr2.is_some() || cp2.is_some() {
            m.cells.push(ObsCell {
                sat_id: prn,
                signal: Some((2, a2)),
                pseudorange_m: pr2,
                phase_range_m: cp2,
                phase_range_rate_m_per_s: None,
                lock_time_ms: lock2,
                half_cycle: false,
                cnr_dbhz: cnr(cnr2),
            });
        }
    }
    Ok(m)
}
