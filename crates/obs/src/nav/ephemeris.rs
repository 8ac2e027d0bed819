//! Broadcast ephemeris records, decoded from the RINEX "broadcast orbit" values.
//!
//! The values of one record are indexed as RINEX lays them out: 0-2 are the three clock values of
//! the first line, then four per "BROADCAST ORBIT" line (3-6 line 1, 7-10 line 2, ...).

use crate::time::{Epoch, TimeSystem, NS_PER_S, NS_PER_WEEK};
use crate::{Constellation, Sat};

/// The navigation message a record was decoded from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum NavMessage {
    /// GPS legacy navigation message (L1 C/A).
    GpsLnav,
    /// QZSS legacy navigation message.
    QzssLnav,
    /// Galileo I/NAV (E1-B and/or E5b-I); clock for the E1/E5b pair.
    GalInav,
    /// Galileo F/NAV (E5a-I); clock for the E1/E5a pair.
    GalFnav,
    /// BeiDou D1 (MEO/IGSO).
    BdsD1,
    /// BeiDou D2 (GEO).
    BdsD2,
    /// NavIC/IRNSS L5/S navigation message.
    NavicLnav,
    /// GLONASS FDMA navigation message.
    GloFdma,
}

impl NavMessage {
    /// The RINEX 4 spelling (`LNAV`, `INAV`, `FNAV`, `D1`, `D2`, `FDMA`).
    pub fn rinex4_code(self) -> &'static str {
        match self {
            NavMessage::GpsLnav | NavMessage::QzssLnav | NavMessage::NavicLnav => "LNAV",
            NavMessage::GalInav => "INAV",
            NavMessage::GalFnav => "FNAV",
            NavMessage::BdsD1 => "D1",
            NavMessage::BdsD2 => "D2",
            NavMessage::GloFdma => "FDMA",
        }
    }
}

/// True for the BeiDou geostationary PRNs (C01-C05, C59-C63), which use the D2 message and the
/// GEO orbit rotation.
pub fn is_beidou_geo(prn: u8) -> bool {
    (1..=5).contains(&prn) || (59..=63).contains(&prn)
}

/// A Keplerian broadcast ephemeris (GPS, Galileo, BeiDou, QZSS, NavIC). Angles in radians,
/// times as exact epochs on the satellite system's own clock.
#[derive(Debug, Clone, PartialEq)]
pub struct KeplerEphemeris {
    /// The satellite.
    pub sat: Sat,
    /// The message it came from.
    pub message: NavMessage,
    /// Clock reference time toc.
    pub toc: Epoch,
    /// Ephemeris reference time toe (week resolved to within half a week of toc).
    pub toe: Epoch,
    /// Clock bias af0 (s).
    pub af0_s: f64,
    /// Clock drift af1 (s/s).
    pub af1_s_per_s: f64,
    /// Clock drift rate af2 (s/s²).
    pub af2_s_per_s2: f64,
    /// Issue of data: IODE (GPS/QZSS), IODnav (Galileo), AODE (BeiDou), IODEC (NavIC).
    pub iode: u32,
    /// Crs (m).
    pub crs_m: f64,
    /// Mean motion difference Δn (rad/s).
    pub delta_n_rad_per_s: f64,
    /// Mean anomaly at toe (rad).
    pub m0_rad: f64,
    /// Cuc (rad).
    pub cuc_rad: f64,
    /// Eccentricity.
    pub e: f64,
    /// Cus (rad).
    pub cus_rad: f64,
    /// Square root of the semi-major axis (m^½).
    pub sqrt_a_sqrt_m: f64,
    /// Seconds of week of toe, as written.
    pub toe_sow_s: f64,
    /// Cic (rad).
    pub cic_rad: f64,
    /// Longitude of the ascending node at the weekly epoch Ω0 (rad).
    pub omega0_rad: f64,
    /// Cis (rad).
    pub cis_rad: f64,
    /// Inclination at toe i0 (rad).
    pub i0_rad: f64,
    /// Crc (m).
    pub crc_m: f64,
    /// Argument of perigee ω (rad).
    pub omega_rad: f64,
    /// Rate of right ascension Ω̇ (rad/s).
    pub omega_dot_rad_per_s: f64,
    /// Rate of inclination IDOT (rad/s).
    pub idot_rad_per_s: f64,
    /// Galileo data-source bits (0 for other systems).
    pub data_source: u32,
    /// Week number as written (GPS weeks for GPS/Galileo/QZSS/NavIC, BDT weeks for BeiDou).
    pub week: i64,
    /// SV accuracy / SISA (m); `None` when the message says "no accuracy prediction".
    pub accuracy_m: Option<f64>,
    /// Health word as written (0 = healthy for GPS/QZSS/BeiDou/NavIC; Galileo: signal bits).
    pub health: u32,
    /// GPS/QZSS/NavIC TGD, Galileo BGD(E1,E5a), BeiDou TGD1 (B1I/B3I), in seconds.
    pub tgd_s: f64,
    /// Galileo BGD(E1,E5b), BeiDou TGD2 (B2I/B3I), in seconds (`None` where the message has none).
    pub tgd2_s: Option<f64>,
    /// GPS/QZSS IODC, BeiDou AODC.
    pub iodc: Option<u32>,
    /// Transmission time of the message, when the file gives one.
    pub transmission: Option<Epoch>,
    /// Fit interval (s), from the record where it is given, else the system's nominal value.
    pub fit_interval_s: f64,
}

impl KeplerEphemeris {
    /// Clock polynomial af0 + af1 dt + af2 dt² at `t` (no relativistic term, no group delay).
    pub fn clock_polynomial_s(&self, t: Epoch) -> f64 {
        let dt = t.seconds_since(self.toc);
        self.af0_s + dt * (self.af1_s_per_s + dt * self.af2_s_per_s2)
    }
}

/// A GLONASS FDMA broadcast ephemeris: the PZ-90 state at tb and the clock terms.
#[derive(Debug, Clone, PartialEq)]
pub struct GlonassEphemeris {
    /// The satellite (slot number as PRN).
    pub sat: Sat,
    /// Reference time tb (read as UTC in RINEX; held as a UTC epoch).
    pub toc: Epoch,
    /// Clock bias -τn (s), as written in RINEX.
    pub minus_tau_n_s: f64,
    /// Relative frequency bias +γn.
    pub gamma_n: f64,
    /// Message frame time (transmission time), when it is usable.
    pub transmission: Option<Epoch>,
    /// Position at tb, PZ-90 ECEF (m).
    pub pos_m: [f64; 3],
    /// Velocity at tb (m/s).
    pub vel_m_per_s: [f64; 3],
    /// Luni-solar acceleration at tb (m/s²).
    pub acc_m_per_s2: [f64; 3],
    /// Health Bn (0 = healthy).
    pub health: u32,
    /// Frequency channel number k (-7..+6).
    pub frequency_channel: i8,
    /// Age of operational information (days).
    pub age_days: f64,
    /// L1/L2 group delay difference Δτn (s), when given (RINEX 3.05+/4).
    pub group_delay_l1_l2_s: Option<f64>,
}

/// One broadcast ephemeris.
#[derive(Debug, Clone, PartialEq)]
pub enum Ephemeris {
    /// A Keplerian ephemeris.
    Kepler(KeplerEphemeris),
    /// A GLONASS state-vector ephemeris.
    Glonass(GlonassEphemeris),
}

impl Ephemeris {
    /// The satellite.
    pub fn sat(&self) -> Sat {
        match self {
            Ephemeris::Kepler(k) => k.sat,
            Ephemeris::Glonass(g) => g.sat,
        }
    }

    /// The message.
    pub fn message(&self) -> NavMessage {
        match self {
            Ephemeris::Kepler(k) => k.message,
            Ephemeris::Glonass(_) => NavMessage::GloFdma,
        }
    }

    /// Reference time of the orbit (toe, or tb for GLONASS).
    pub fn reference_time(&self) -> Epoch {
        match self {
            Ephemeris::Kepler(k) => k.toe,
            Ephemeris::Glonass(g) => g.toc,
        }
    }

    /// Transmission time, when known.
    pub fn transmission(&self) -> Option<Epoch> {
        match self {
            Ephemeris::Kepler(k) => k.transmission,
            Ephemeris::Glonass(g) => g.transmission,
        }
    }
}

/// Largest |af0| of a plausible broadcast clock (s): real clocks are steered within 1 ms.
pub const MAX_AF0_S: f64 = 1.0;
/// Largest |af1| of a plausible broadcast clock (s/s): real drifts are below 1e-9.
pub const MAX_AF1_S_PER_S: f64 = 1.0e-6;

/// Why a record's values do not make an ephemeris.
pub(crate) type DecodeResult<T> = Result<T, String>;

fn get(v: &[Option<f64>], i: usize) -> f64 {
    v.get(i).copied().flatten().unwrap_or(0.0)
}

fn need(v: &[Option<f64>], i: usize, what: &str) -> DecodeResult<f64> {
    v.get(i)
        .copied()
        .flatten()
        .ok_or_else(|| format!("missing {what} (value {i})"))
}

/// A value that is an integer count (IODE, health, week); rejects absurd values.
fn int(v: &[Option<f64>], i: usize, what: &str) -> DecodeResult<i64> {
    let x = get(v, i);
    if x.is_nan() || x.abs() >= 1e12 {
        return Err(format!("{what} out of range: {x}"));
    }
    Ok(x.round() as i64)
}

/// Seconds (f64, from the file) to integer nanoseconds, rounded to the microsecond: RINEX times of
/// week are integers or short decimals, and this keeps them exact.
fn sow_to_ns(sow: f64) -> DecodeResult<i64> {
    if sow.is_nan() || sow.abs() >= 1e9 {
        return Err(format!("time of week out of range: {sow}"));
    }
    Ok(((sow * 1e6).round() as i64) * 1000)
}

/// The epoch with seconds-of-week `sow` nearest to `near` (within half a week), on `near`'s clock;
/// an error for a time of week beyond ±1e9 s or NaN.
pub fn resolve_sow(near: Epoch, sow: f64) -> Result<Epoch, String> {
    let sow_ns = sow_to_ns(sow)?;
    let (week, _) = near.week_ns();
    let mut ns = week * NS_PER_WEEK + sow_ns;
    let half = NS_PER_WEEK / 2;
    while ns - near.ns() > half {
        ns -= NS_PER_WEEK;
    }
    while near.ns() - ns > half {
        ns += NS_PER_WEEK;
    }
    Ok(Epoch::from_ns(ns, near.system()))
}

/// "Unknown" markers: RINEX writes 0.9999e9 for an unknown transmission time.
fn known_time(x: Option<f64>) -> Option<f64> {
    x.filter(|t| t.abs() < 9.0e8)
}

/// Decodes a Keplerian record. `toc` is on the system's clock; `message` already chosen.
pub(crate) fn decode_kepler(
    sat: Sat,
    message: NavMessage,
    toc: Epoch,
    v: &[Option<f64>],
) -> DecodeResult<KeplerEphemeris> {
    let sqrt_a = need(v, 10, "sqrt(A)")?;
    if !(sqrt_a > 1000.0 && sqrt_a < 10_000.0) {
        return Err(format!("sqrt(A) = {sqrt_a} m^0.5 is not an orbit"));
    }
    let e = need(v, 8, "eccentricity")?;
    if !(0.0..0.9).contains(&e) {
        return Err(format!("eccentricity {e} out of range"));
    }
    let toe_sow = need(v, 11, "toe")?;
    if !(0.0..604_800.0).contains(&toe_sow) {
        return Err(format!("toe {toe_sow} s outside the week [0, 604800)"));
    }
    let toe = resolve_sow(toc, toe_sow)?;
    let af0_s = get(v, 0);
    if !(af0_s.abs() <= MAX_AF0_S) {
        return Err(format!("clock bias af0 {af0_s:e} s beyond ±{MAX_AF0_S} s"));
    }
    let af1_s_per_s = get(v, 1);
    if !(af1_s_per_s.abs() <= MAX_AF1_S_PER_S) {
        return Err(format!(
            "clock drift af1 {af1_s_per_s:e} s/s beyond ±{MAX_AF1_S_PER_S:e} s/s"
        ));
    }
    let week = int(v, 21, "week")?;
    let health = int(v, 24, "health")?;
    let system = sat.system;
    let (tgd2_s, iodc) = match system {
        Constellation::Galileo | Constellation::BeiDou => (
            v.get(26).copied().flatten(),
            if system == Constellation::BeiDou {
                Some(int(v, 28, "AODC")?.max(0) as u32)
            } else {
                None
            },
        ),
        Constellation::Gps | Constellation::Qzss => (None, Some(int(v, 26, "IODC")?.max(0) as u32)),
        _ => (None, None),
    };
    let transmission = match known_time(v.get(27).copied().flatten()) {
        Some(sow) => Some(resolve_sow(toe, sow)?),
        None => None,
    };
    let fit_field = v.get(28).copied().flatten();
    let fit_interval_s = match system {
        Constellation::Gps => match fit_field {
            // A fit-interval "flag" of 0 means 4 h; RINEX 3/4 write hours.
            Some(h) if h > 1.5 && h < 1000.0 => h * 3600.0,
            Some(h) if h > 0.5 => 6.0 * 3600.0,
            _ => 4.0 * 3600.0,
        },
        // QZSS: flag 0 = 2 h; hours when larger.
        Constellation::Qzss => match fit_field {
            Some(h) if h > 1.5 && h < 1000.0 => h * 3600.0,
            _ => 2.0 * 3600.0,
        },
        // Galileo: 4 h nominal validity; BeiDou and NavIC: hourly/two-hourly uploads.
        Constellation::Galileo => 4.0 * 3600.0,
        Constellation::BeiDou => 2.0 * 3600.0,
        _ => 4.0 * 3600.0,
    };
    let accuracy = get(v, 23);
    let accuracy_m = if (0.0..9000.0).contains(&accuracy) {
        Some(accuracy)
    } else {
        None
    };
    Ok(KeplerEphemeris {
        sat,
        message,
        toc,
        toe,
        af0_s,
        af1_s_per_s,
        af2_s_per_s2: get(v, 2),
        iode: int(v, 3, "IODE")?.max(0) as u32,
        crs_m: get(v, 4),
        delta_n_rad_per_s: get(v, 5),
        m0_rad: need(v, 6, "M0")?,
        cuc_rad: get(v, 7),
        e,
        cus_rad: get(v, 9),
        sqrt_a_sqrt_m: sqrt_a,
        toe_sow_s: toe_sow,
        cic_rad: get(v, 12),
        omega0_rad: need(v, 13, "OMEGA0")?,
        cis_rad: get(v, 14),
        i0_rad: need(v, 15, "i0")?,
        crc_m: get(v, 16),
        omega_rad: need(v, 17, "omega")?,
        omega_dot_rad_per_s: get(v, 18),
        idot_rad_per_s: get(v, 19),
        data_source: if system == Constellation::Galileo {
            int(v, 20, "data sources")?.max(0) as u32
        } else {
            0
        },
        week,
        accuracy_m,
        health: health.clamp(0, i64::from(u32::MAX)) as u32,
        tgd_s: get(v, 25),
        tgd2_s,
        iodc,
        transmission,
        fit_interval_s,
    })
}

/// Decodes a GLONASS record. `toc` is the reference time tb as a UTC epoch.
pub(crate) fn decode_glonass(
    sat: Sat,
    toc: Epoch,
    v: &[Option<f64>],
) -> DecodeResult<GlonassEphemeris> {
    let km = |i: usize, what: &str| need(v, i, what).map(|x| x * 1000.0);
    let pos_m = [km(3, "X")?, km(7, "Y")?, km(11, "Z")?];
    let r = (pos_m[0] * pos_m[0] + pos_m[1] * pos_m[1] + pos_m[2] * pos_m[2]).sqrt();
    if !(r > 2.0e7 && r < 3.0e7) {
        return Err(format!("GLONASS position radius {r} m is not an orbit"));
    }
    let vel_m_per_s = [km(4, "VX")?, km(8, "VY")?, km(12, "VZ")?];
    let acc_m_per_s2 = [get(v, 5) * 1000.0, get(v, 9) * 1000.0, get(v, 13) * 1000.0];
    // Message frame time tk: seconds of the UTC week (RINEX 3/4) or of the UTC day (some RINEX 2
    // writers). Resolved near tb; kept only when it is within a day before tb + 15 min.
    let transmission = match known_time(v.get(2).copied().flatten()) {
        Some(tk) => {
            let t = resolve_sow(toc, tk)?;
            let dt = t.ns() - toc.ns();
            (-86_400 * NS_PER_S..=900 * NS_PER_S)
                .contains(&dt)
                .then_some(t)
        }
        None => None,
    };
    let channel = int(v, 10, "frequency number")?;
    let group_delay = known_time(v.get(16).copied().flatten());
    Ok(GlonassEphemeris {
        sat,
        toc,
        minus_tau_n_s: get(v, 0),
        gamma_n: get(v, 1),
        transmission,
        pos_m,
        vel_m_per_s,
        acc_m_per_s2,
        health: int(v, 6, "health")?.clamp(0, i64::from(u32::MAX)) as u32,
        frequency_channel: channel.clamp(-20, 20) as i8,
        age_days: get(v, 14),
        group_delay_l1_l2_s: group_delay,
    })
}

/// The message of a RINEX 3 Keplerian record (no message type in the file): Galileo by its
/// data-source bits (bit 1 = F/NAV), BeiDou by PRN (GEO = D2).
pub(crate) fn rinex3_message(sat: Sat, v: &[Option<f64>]) -> Option<NavMessage> {
    Some(match sat.system {
        Constellation::Gps => NavMessage::GpsLnav,
        Constellation::Qzss => NavMessage::QzssLnav,
        Constellation::Navic => NavMessage::NavicLnav,
        Constellation::Glonass => NavMessage::GloFdma,
        Constellation::BeiDou => {
            if is_beidou_geo(sat.prn) {
                NavMessage::BdsD2
            } else {
                NavMessage::BdsD1
            }
        }
        Constellation::Galileo => {
            let bits = get(v, 20).max(0.0) as u64;
            if bits & 2 != 0 {
                NavMessage::GalFnav
            } else {
                NavMessage::GalInav
            }
        }
        Constellation::Sbas => return None,
    })
}

/// The native clock of a constellation's navigation records (GLONASS: UTC, as RINEX writes tb).
pub(crate) fn record_time_system(system: Constellation) -> TimeSystem {
    match system {
        Constellation::Gps | Constellation::Sbas => TimeSystem::Gpst,
        Constellation::Galileo => TimeSystem::Gst,
        Constellation::BeiDou => TimeSystem::Bdt,
        Constellation::Glonass => TimeSystem::Utc,
        Constellation::Qzss => TimeSystem::Qzsst,
        Constellation::Navic => TimeSystem::Irnsst,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sow_resolves_across_week_boundary() {
        // toc Saturday 23:30 of week 2242; toe sow 0 belongs to week 2243.
        let toc = Epoch::from_gps_week_ns(2242, 604_200 * NS_PER_S, TimeSystem::Gst);
        let toe = resolve_sow(toc, 0.0).expect("valid sow");
        assert_eq!(toe.week_ns(), (2243, 0));
        // A transmission time of -7182 s means before the week start.
        let t = resolve_sow(toe, -7182.0).expect("valid sow");
        assert_eq!(t.ns(), toe.ns() - 7182 * NS_PER_S);
        let t = resolve_sow(toe, 604_000.0).expect("valid sow");
        assert_eq!(t.ns(), toe.ns() - 800 * NS_PER_S);
    }

    #[test]
    fn beidou_geo_prns() {
        for prn in [1, 5, 59, 63] {
            assert!(is_beidou_geo(prn));
        }
        for prn in [6, 19, 46, 58] {
            assert!(!is_beidou_geo(prn));
        }
    }
}
