//! Broadcast ephemeris messages: 1019 (GPS LNAV), 1020 (GLONASS), 1042 (BeiDou D1/D2), 1044
//! (QZSS), 1045 (Galileo F/NAV) and 1046 (Galileo I/NAV), decoded into the records of
//! `obs::nav` with the scale factors of RTCM 10403.3 §3.5.

use obs::nav::{
    is_beidou_geo, resolve_sow, Ephemeris, GlonassEphemeris, KeplerEphemeris, NavMessage,
};
use obs::time::{NS_PER_DAY, NS_PER_S, NS_PER_WEEK};
use obs::{Constellation, Epoch, Sat, TimeSystem};

use crate::bits::Bits;
use crate::MessageError;

/// Semicircles to radians, as the ICDs define π (IS-GPS-200 §20.3.3.4.3.1): deliberately not
/// `std::f64::consts::PI`, the broadcast values are scaled with this one.
#[allow(clippy::approx_constant)]
pub(crate) const SC2RAD: f64 = 3.141_592_653_589_8;

fn p2(n: i32) -> f64 {
    2f64.powi(n)
}

/// GPS/QZSS/BeiDou URA index to metres (IS-GPS-200 §20.3.3.3.1.3); 15 = no prediction.
fn ura_m(index: u32) -> Option<f64> {
    const URA_M: [f64; 15] = [
        2.4, 3.4, 4.85, 6.85, 9.65, 13.65, 24.0, 48.0, 96.0, 192.0, 384.0, 768.0, 1536.0, 3072.0,
        6144.0,
    ];
    URA_M.get(index as usize).copied()
}

/// Galileo SISA index to metres (Galileo OS SIS ICD §5.1.12); 255 = no accuracy prediction.
fn sisa_m(i: u32) -> Option<f64> {
    let i = f64::from(i);
    Some(match i as u32 {
        0..=49 => i * 0.01,
        50..=74 => 0.5 + (i - 50.0) * 0.02,
        75..=99 => 1.0 + (i - 75.0) * 0.04,
        100..=125 => 2.0 + (i - 100.0) * 0.16,
        _ => return None,
    })
}

/// What dates an ephemeris whose week (GPS 10-bit) or day (GLONASS) is ambiguous: an instant
/// near its transmission (GPST).
pub type Reference = Option<Epoch>;

/// Why an ephemeris message cannot be dated yet.
fn needs_reference() -> MessageError {
    MessageError::NoTime
}

/// The full GPS week of a 10-bit week number nearest to the week of `near`.
fn full_gps_week(week10: i64, near: Epoch) -> i64 {
    let (w, _) = near.to_system(TimeSystem::Gpst).week_ns();
    let k = (w - week10 + 512).div_euclid(1024);
    week10 + 1024 * k
}

/// Fields shared by the Keplerian messages, in the order each message sends them.
#[derive(Default)]
struct Kepler {
    prn: u32,
    week: i64,
    accuracy_m: Option<f64>,
    idot: f64,
    iode: u32,
    toc_s: f64,
    af2: f64,
    af1: f64,
    af0: f64,
    iodc: Option<u32>,
    crs: f64,
    delta_n: f64,
    m0: f64,
    cuc: f64,
    e: f64,
    cus: f64,
    sqrt_a: f64,
    toe_s: f64,
    cic: f64,
    omega0: f64,
    cis: f64,
    i0: f64,
    crc: f64,
    omega: f64,
    omega_dot: f64,
    tgd: f64,
    tgd2: Option<f64>,
    health: u32,
    fit_interval_s: f64,
    data_source: u32,
}

/// Bit width and scale of the angular (cuc, cus, cic, cis) and radial (crs, crc) harmonic
/// corrections: (angular bits, angular scale, radial bits, radial scale); BeiDou's are 18 bits
/// at 2^-31 rad and 2^-6 m, the others' 16 bits at 2^-29 rad and 2^-5 m.
fn harmonic_fields(small_harmonics: bool) -> (usize, f64, usize, f64) {
    if small_harmonics {
        (16, p2(-29), 16, p2(-5))
    } else {
        (18, p2(-31), 18, p2(-6))
    }
}

fn orbit_block(
    b: &mut Bits<'_>,
    k: &mut Kepler,
    small_harmonics: bool,
) -> Result<(), MessageError> {
    // crs, Δn, M0, cuc, e, cus, √A, toe, cic, Ω0, cis, i0, crc, ω, Ω̇ — widths differ for BeiDou.
    let (hb, hs, rb, rs) = harmonic_fields(small_harmonics);
    k.crs = b.s(rb)? as f64 * rs;
    k.delta_n = b.s(16)? as f64 * p2(-43) * SC2RAD;
    k.m0 = b.s(32)? as f64 * p2(-31) * SC2RAD;
    k.cuc = b.s(hb)? as f64 * hs;
    k.e = b.u(32)? as f64 * p2(-33);
    k.cus = b.s(hb)? as f64 * hs;
    k.sqrt_a = b.u(32)? as f64 * p2(-19);
    Ok(())
}

fn orbit_block2(
    b: &mut Bits<'_>,
    k: &mut Kepler,
    small_harmonics: bool,
) -> Result<(), MessageError> {
    let (hb, hs, rb, rs) = harmonic_fields(small_harmonics);
    k.cic = b.s(hb)? as f64 * hs;
    k.omega0 = b.s(32)? as f64 * p2(-31) * SC2RAD;
    k.cis = b.s(hb)? as f64 * hs;
    k.i0 = b.s(32)? as f64 * p2(-31) * SC2RAD;
    k.crc = b.s(rb)? as f64 * rs;
    k.omega = b.s(32)? as f64 * p2(-31) * SC2RAD;
    k.omega_dot = b.s(24)? as f64 * p2(-43) * SC2RAD;
    Ok(())
}

/// Decodes 1019 (GPS) or 1044 (QZSS).
fn decode_gps_like(payload: &[u8], qzss: bool, near: Reference) -> Result<Ephemeris, MessageError> {
    let mut b = Bits::new(payload);
    b.skip(12)?;
    let mut k = Kepler::default();
    if qzss {
        k.prn = b.u32(4)?;
        k.toc_s = b.u(16)? as f64 * 16.0;
        k.af2 = b.s(8)? as f64 * p2(-55);
        k.af1 = b.s(16)? as f64 * p2(-43);
        k.af0 = b.s(22)? as f64 * p2(-31);
        k.iode = b.u32(8)?;
        orbit_block(&mut b, &mut k, true)?;
        k.toe_s = b.u(16)? as f64 * 16.0;
        orbit_block2(&mut b, &mut k, true)?;
        k.idot = b.s(14)? as f64 * p2(-43) * SC2RAD;
        b.skip(2)?; // codes on L2
        k.week = b.u(10)? as i64;
        k.accuracy_m = ura_m(b.u32(4)?);
        k.health = b.u32(6)?;
        k.tgd = b.s(8)? as f64 * p2(-31);
        k.iodc = Some(b.u32(10)?);
        k.fit_interval_s = if b.u(1)? == 0 { 2.0 } else { 4.0 } * 3600.0;
    } else {
        k.prn = b.u32(6)?;
        k.week = b.u(10)? as i64;
        k.accuracy_m = ura_m(b.u32(4)?);
        b.skip(2)?; // codes on L2
        k.idot = b.s(14)? as f64 * p2(-43) * SC2RAD;
        k.iode = b.u32(8)?;
        k.toc_s = b.u(16)? as f64 * 16.0;
        k.af2 = b.s(8)? as f64 * p2(-55);
        k.af1 = b.s(16)? as f64 * p2(-43);
        k.af0 = b.s(22)? as f64 * p2(-31);
        k.iodc = Some(b.u32(10)?);
        orbit_block(&mut b, &mut k, true)?;
        k.toe_s = b.u(16)? as f64 * 16.0;
        orbit_block2(&mut b, &mut k, true)?;
        k.tgd = b.s(8)? as f64 * p2(-31);
        k.health = b.u32(6)?;
        b.skip(1)?; // L2 P data flag
        k.fit_interval_s = if b.u(1)? == 0 { 4.0 } else { 6.0 } * 3600.0;
    }
    let near = near.ok_or_else(needs_reference)?;
    let week = full_gps_week(k.week, near);
    let (system, message, ts, prn) = if qzss {
        (
            Constellation::Qzss,
            NavMessage::QzssLnav,
            TimeSystem::Qzsst,
            k.prn,
        )
    } else {
        (
            Constellation::Gps,
            NavMessage::GpsLnav,
            TimeSystem::Gpst,
            k.prn,
        )
    };
    if prn == 0 {
        return Err(MessageError::Invalid("satellite id 0".into()));
    }
    k.week = week;
    kepler(Sat::new(system, prn as u8), message, ts, week, k, near)
}

/// Builds the record: toc from the week, toe the nearest to it, transmission at `near`.
fn kepler(
    sat: Sat,
    message: NavMessage,
    ts: TimeSystem,
    week_gps: i64,
    k: Kepler,
    near: Epoch,
) -> Result<Ephemeris, MessageError> {
    let toc_ns = (k.toc_s * 1e9).round() as i64;
    let toc = Epoch::from_ns(week_gps * NS_PER_WEEK + toc_ns, ts);
    let toe = resolve_sow(toc, k.toe_s).map_err(MessageError::Invalid)?;
    let transmission = near.to_system(ts);
    Ok(Ephemeris::Kepler(KeplerEphemeris {
        sat,
        message,
        toc,
        toe,
        af0_s: k.af0,
        af1_s_per_s: k.af1,
        af2_s_per_s2: k.af2,
        iode: k.iode,
        crs_m: k.crs,
        delta_n_rad_per_s: k.delta_n,
        m0_rad: k.m0,
        cuc_rad: k.cuc,
        e: k.e,
        cus_rad: k.cus,
        sqrt_a_sqrt_m: k.sqrt_a,
        toe_sow_s: k.toe_s,
        cic_rad: k.cic,
        omega0_rad: k.omega0,
        cis_rad: k.cis,
        i0_rad: k.i0,
        crc_m: k.crc,
        omega_rad: k.omega,
        omega_dot_rad_per_s: k.omega_dot,
        idot_rad_per_s: k.idot,
        data_source: k.data_source,
        week: k.week,
        accuracy_m: k.accuracy_m,
        health: k.health,
        tgd_s: k.tgd,
        tgd2_s: k.tgd2,
        iodc: k.iodc,
        transmission: Some(transmission),
        fit_interval_s: k.fit_interval_s,
    }))
}

/// Decodes 1045 (F/NAV) or 1046 (I/NAV). The 12-bit GST week dates it by itself.
fn decode_galileo(payload: &[u8], inav: bool, near: Reference) -> Result<Ephemeris, MessageError> {
    let mut b = Bits::new(payload);
    b.skip(12)?;
    let mut k = Kepler::default();
    k.prn = b.u32(6)?;
    let gst_week = b.u(12)? as i64;
    k.iode = b.u32(10)?;
    k.accuracy_m = sisa_m(b.u32(8)?);
    k.idot = b.s(14)? as f64 * p2(-43) * SC2RAD;
    k.toc_s = b.u(14)? as f64 * 60.0;
    k.af2 = b.s(6)? as f64 * p2(-59);
    k.af1 = b.s(21)? as f64 * p2(-46);
    k.af0 = b.s(31)? as f64 * p2(-34);
    orbit_block(&mut b, &mut k, true)?;
    k.toe_s = b.u(14)? as f64 * 60.0;
    orbit_block2(&mut b, &mut k, true)?;
    k.tgd = b.s(10)? as f64 * p2(-32);
    if inav {
        k.tgd2 = Some(b.s(10)? as f64 * p2(-32));
        let e5b_hs = b.u32(2)?;
        let e5b_dvs = b.u32(1)?;
        let e1_hs = b.u32(2)?;
        let e1_dvs = b.u32(1)?;
        k.health = (e5b_hs << 7) | (e5b_dvs << 6) | (e1_hs << 1) | e1_dvs;
        // Data sources: I/NAV E1-B (bit 0), clock for E5b/E1 (bit 9).
        k.data_source = (1 << 0) | (1 << 9);
    } else {
        let e5a_hs = b.u32(2)?;
        let e5a_dvs = b.u32(1)?;
        k.health = (e5a_hs << 4) | (e5a_dvs << 3);
        // Data sources: F/NAV E5a-I (bit 1), clock for E5a/E1 (bit 8).
        k.data_source = (1 << 1) | (1 << 8);
    }
    k.fit_interval_s = 4.0 * 3600.0;
    if k.prn == 0 {
        return Err(MessageError::Invalid("satellite id 0".into()));
    }
    let week_gps = gst_week + 1024;
    k.week = week_gps;
    let toc_ns = (k.toc_s * 1e9).round() as i64;
    let toc = Epoch::from_ns(week_gps * NS_PER_WEEK + toc_ns, TimeSystem::Gst);
    let near = near.unwrap_or(toc);
    let message = if inav {
        NavMessage::GalInav
    } else {
        NavMessage::GalFnav
    };
    kepler(
        Sat::new(Constellation::Galileo, k.prn as u8),
        message,
        TimeSystem::Gst,
        week_gps,
        k,
        near,
    )
}

/// Decodes 1042 (BeiDou). The 13-bit BDT week dates it by itself.
fn decode_beidou(payload: &[u8], near: Reference) -> Result<Ephemeris, MessageError> {
    let mut b = Bits::new(payload);
    b.skip(12)?;
    let mut k = Kepler::default();
    k.prn = b.u32(6)?;
    let bdt_week = b.u(13)? as i64;
    k.accuracy_m = ura_m(b.u32(4)?);
    k.idot = b.s(14)? as f64 * p2(-43) * SC2RAD;
    k.iode = b.u32(5)?;
    k.toc_s = b.u(17)? as f64 * 8.0;
    k.af2 = b.s(11)? as f64 * p2(-66);
    k.af1 = b.s(22)? as f64 * p2(-50);
    k.af0 = b.s(24)? as f64 * p2(-33);
    k.iodc = Some(b.u32(5)?);
    orbit_block(&mut b, &mut k, false)?;
    k.toe_s = b.u(17)? as f64 * 8.0;
    orbit_block2(&mut b, &mut k, false)?;
    k.tgd = b.s(10)? as f64 * 1e-10;
    k.tgd2 = Some(b.s(10)? as f64 * 1e-10);
    k.health = b.u32(1)?;
    k.fit_interval_s = 2.0 * 3600.0;
    if k.prn == 0 {
        return Err(MessageError::Invalid("satellite id 0".into()));
    }
    k.week = bdt_week;
    // BDT weeks count from 2006-01-01, GPS week 1356.
    let toc = Epoch::from_week_ns_native(bdt_week, (k.toc_s * 1e9).round() as i64, TimeSystem::Bdt);
    let near = near.unwrap_or(toc);
    let prn = k.prn as u8;
    let message = if is_beidou_geo(prn) {
        NavMessage::BdsD2
    } else {
        NavMessage::BdsD1
    };
    let (w, _) = toc.week_ns();
    kepler(
        Sat::new(Constellation::BeiDou, prn),
        message,
        TimeSystem::Bdt,
        w,
        k,
        near,
    )
}

/// Decodes 1020 (GLONASS). Its times are of the GLONASS day (UTC(SU) + 3 h): `near` dates them.
fn decode_glonass(payload: &[u8], near: Reference) -> Result<Ephemeris, MessageError> {
    let mut b = Bits::new(payload);
    b.skip(12)?;
    let slot = b.u32(6)?;
    let channel = b.u(5)? as i64 - 7;
    b.skip(4)?; // almanac health, its availability, P1
    let tk_h = b.u(5)? as i64;
    let tk_m = b.u(6)? as i64;
    let tk_s = b.u(1)? as i64 * 30;
    let bn = b.u32(1)?;
    b.skip(1)?; // P2
    let tb = b.u(7)? as i64;
    let mut vel = [0.0; 3];
    let mut pos = [0.0; 3];
    let mut acc = [0.0; 3];
    for i in 0..3 {
        vel[i] = b.sm(24)? as f64 * p2(-20) * 1e3;
        pos[i] = b.sm(27)? as f64 * p2(-11) * 1e3;
        acc[i] = b.sm(5)? as f64 * p2(-30) * 1e3;
    }
    b.skip(1)?; // P3
    let gamma_n = b.sm(11)? as f64 * p2(-40);
    b.skip(3)?; // P, ln (third string)
    let tau_n = b.sm(22)? as f64 * p2(-30);
    let _delta_tau_n = b.sm(5)? as f64 * p2(-30);
    let age_days = b.u(5)? as f64;
    if slot == 0 || slot > 63 {
        return Err(MessageError::Invalid(format!("GLONASS slot {slot}")));
    }
    if !(-7..=6).contains(&channel) {
        return Err(MessageError::Invalid(format!(
            "GLONASS frequency channel {channel}"
        )));
    }
    let near = near.ok_or_else(needs_reference)?;
    // The UTC day of `near`, then tk and tb (GLONASS time of day) nearest to it.
    let utc = near.to_system(TimeSystem::Utc);
    let day_start = utc.ns().div_euclid(NS_PER_DAY) * NS_PER_DAY;
    let tod = utc.ns() - day_start;
    let nearest = |glonass_tod_s: i64| {
        let mut t = (glonass_tod_s - 10_800) * NS_PER_S;
        if t < tod - NS_PER_DAY / 2 {
            t += NS_PER_DAY;
        } else if t > tod + NS_PER_DAY / 2 {
            t -= NS_PER_DAY;
        }
        Epoch::from_ns(day_start + t, TimeSystem::Utc)
    };
    let toc = nearest(tb * 900);
    let tof = nearest(tk_h * 3600 + tk_m * 60 + tk_s);
    Ok(Ephemeris::Glonass(GlonassEphemeris {
        sat: Sat::new(Constellation::Glonass, slot as u8),
        toc,
        minus_tau_n_s: -tau_n,
        gamma_n,
        transmission: Some(tof),
        pos_m: pos,
        vel_m_per_s: vel,
        acc_m_per_s2: acc,
        health: bn,
        frequency_channel: channel as i8,
        age_days,
        group_delay_l1_l2_s: None,
    }))
}

/// Decodes an ephemeris message (1019, 1020, 1042, 1044, 1045, 1046). `near` is an instant
/// near the message's transmission (GPST): needed to date GPS/QZSS 10-bit weeks and GLONASS
/// days, and taken as the transmission time.
pub fn decode_ephemeris(payload: &[u8], near: Reference) -> Result<Ephemeris, MessageError> {
    let mut b = Bits::new(payload);
    let t = b.u(12)? as u16;
    match t {
        1019 => decode_gps_like(payload, false, near),
        1044 => decode_gps_like(payload, true, near),
        1045 => decode_galileo(payload, false, near),
        1046 => decode_galileo(payload, true, near),
        1042 => decode_beidou(payload, near),
        1020 => decode_glonass(payload, near),
        other => Err(MessageError::Unsupported(other)),
    }
}

/// The GPS week of an ephemeris message whose week is complete (1042, 1045, 1046), with the
/// seconds of week of its toe: a date anchor for a stream without `--date`.
pub fn unambiguous_toe(payload: &[u8]) -> Option<Epoch> {
    match decode_ephemeris(payload, None).ok()? {
        Ephemeris::Kepler(k) => Some(k.toe.to_system(TimeSystem::Gpst)),
        Ephemeris::Glonass(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ten_bit_weeks_resolve_to_the_nearest() {
        let near = Epoch::from_gps_week_ns(2010, 0, TimeSystem::Gpst);
        assert_eq!(full_gps_week(2010 % 1024, near), 2010);
        assert_eq!(full_gps_week(2011 % 1024, near), 2011);
        assert_eq!(full_gps_week(2009 % 1024, near), 2009);
        let near = Epoch::from_gps_week_ns(2047, 0, TimeSystem::Gpst);
        assert_eq!(full_gps_week(0, near), 2048, "across the 2019 rollover");
    }

    #[test]
    fn accuracy_tables() {
        assert_eq!(ura_m(0), Some(2.4));
        assert_eq!(ura_m(15), None);
        assert_eq!(sisa_m(49), Some(0.49));
        assert_eq!(sisa_m(255), None);
        assert!(sisa_m(107).is_some_and(|v| (v - 3.12).abs() < 1e-12));
    }
}
