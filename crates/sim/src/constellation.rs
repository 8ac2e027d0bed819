//! The simulated constellations: a GPS-like Walker 24/6/1 at a = 26 560 km, i = 55°, and a
//! Galileo-like Walker 24/3/1 at a = 29 600 km, i = 56°, with small eccentricities, secular
//! rates and harmonic terms, and broadcast records of that one orbit per satellite.
//!
//! Every record of a satellite describes the *same* orbit and clock: the elements are moved
//! from a reference epoch to each toe exactly (M0 + n Δ, Ω0 + Ω̇ Δ - Ω̇e·weeks, i0 + IDOT Δ,
//! af0 + af1 Δ; the harmonic terms depend only on the argument of latitude), so switching
//! records changes positions by rounding only (< 0.1 mm). Values are rounded to the RINEX
//! `D19.12` field ([`obs::nav::writer::round_to_field`]) before use: what is simulated is what
//! a reader of the written file gets.

use std::f64::consts::PI;

use obs::nav::writer::round_to_field;
use obs::nav::{Ephemeris, KeplerEphemeris, NavMessage};
use obs::time::{NS_PER_S, NS_PER_WEEK};
use obs::{Constellation, Epoch, Sat, TimeSystem};

use pvt::constants::{gm_m3_per_s2, OMEGA_E_GPS_RAD_PER_S};

/// GPS-like semi-major axis (m).
pub const GPS_SEMI_MAJOR_AXIS_M: f64 = 26_560_000.0;
/// Galileo-like semi-major axis (m).
pub const GALILEO_SEMI_MAJOR_AXIS_M: f64 = 29_600_000.0;
/// Spacing of GPS reference times toe (s); fit interval 4 h.
pub const GPS_TOE_SPACING_S: i64 = 7200;
/// Spacing of Galileo reference times toe (s).
pub const GALILEO_TOE_SPACING_S: i64 = 1800;
/// Galileo data-source word of an I/NAV record (E1-B, af for E5b/E1: bits 0, 2, 9).
pub const GALILEO_INAV_DATA_SOURCE: u32 = 517;
/// Galileo data-source word of an F/NAV record (E5a-I, af for E5a/E1: bits 1, 8).
pub const GALILEO_FNAV_DATA_SOURCE: u32 = 258;

/// The elements of one simulated satellite at the reference epoch (the start of the GPS week
/// of the scenario).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitDef {
    /// The satellite.
    pub sat: Sat,
    /// Square root of the semi-major axis (m^½).
    pub sqrt_a_sqrt_m: f64,
    /// Eccentricity.
    pub e: f64,
    /// Inclination at the reference epoch (rad).
    pub i0_rad: f64,
    /// Ω0 of a record whose toe is the reference epoch (rad).
    pub omega0_rad: f64,
    /// Argument of perigee (rad).
    pub omega_rad: f64,
    /// Mean anomaly at the reference epoch (rad).
    pub m0_rad: f64,
    /// Mean-motion difference (rad/s).
    pub delta_n_rad_per_s: f64,
    /// Node rate (rad/s).
    pub omega_dot_rad_per_s: f64,
    /// Inclination rate (rad/s).
    pub idot_rad_per_s: f64,
    /// Harmonic terms Crs, Crc (m).
    pub crs_crc_m: [f64; 2],
    /// Harmonic terms Cus, Cuc, Cis, Cic (rad).
    pub cus_cuc_cis_cic_rad: [f64; 4],
    /// Clock bias at the reference epoch (s).
    pub af0_s: f64,
    /// Clock drift (s/s).
    pub af1_s_per_s: f64,
}

fn wrap_pi(x: f64) -> f64 {
    let y = x.rem_euclid(2.0 * PI);
    if y > PI {
        y - 2.0 * PI
    } else {
        y
    }
}

/// A deterministic pseudo-random number in [0, 1) from a satellite number and a salt (golden
/// ratio sequence): the constellation does not depend on the scenario seed.
fn frac(prn: u8, salt: f64) -> f64 {
    (f64::from(prn) * 0.618_033_988_749_895 + salt).rem_euclid(1.0)
}

/// The orbits of `system` (GPS or Galileo; empty for others).
pub fn orbits(system: Constellation) -> Vec<OrbitDef> {
    let (planes, per_plane, a_m, inc_deg, e_max, node0_deg) = match system {
        Constellation::Gps => (6u8, 4u8, GPS_SEMI_MAJOR_AXIS_M, 55.0, 0.01, 17.0),
        Constellation::Galileo => (3u8, 8u8, GALILEO_SEMI_MAJOR_AXIS_M, 56.0, 0.001, 40.0),
        _ => return Vec::new(),
    };
    let n_sats = f64::from(planes) * f64::from(per_plane);
    let mut out = Vec::new();
    for p in 0..planes {
        for s in 0..per_plane {
            let prn = p * per_plane + s + 1;
            // Walker phasing F = 1: neighbouring planes shifted by 360°/N.
            let u0 = 2.0 * PI * (f64::from(s) / f64::from(per_plane) + f64::from(p) / n_sats);
            let omega = wrap_pi(2.0 * PI * frac(prn, 0.11));
            let e = e_max * (0.2 + 0.8 * frac(prn, 0.37));
            let sgn = |salt: f64| 2.0 * frac(prn, salt) - 1.0;
            out.push(OrbitDef {
                sat: Sat::new(system, prn),
                sqrt_a_sqrt_m: (a_m + 800.0 * sgn(0.53)).sqrt(),
                e,
                i0_rad: (inc_deg + 0.6 * sgn(0.71)).to_radians(),
                omega0_rad: wrap_pi(
                    (node0_deg + 360.0 * f64::from(p) / f64::from(planes) + 0.3 * sgn(0.19))
                        .to_radians(),
                ),
                omega_rad: omega,
                m0_rad: wrap_pi(u0 - omega),
                delta_n_rad_per_s: 4.0e-9 + 1.0e-9 * sgn(0.29),
                omega_dot_rad_per_s: if system == Constellation::Gps {
                    -8.0e-9
                } else {
                    -5.6e-9
                } + 2.0e-10 * sgn(0.83),
                idot_rad_per_s: 2.0e-10 * sgn(0.47),
                crs_crc_m: [25.0 * sgn(0.61), 220.0 + 40.0 * sgn(0.13)],
                cus_cuc_cis_cic_rad: [
                    6.0e-6 * sgn(0.91),
                    1.5e-6 * sgn(0.07),
                    8.0e-8 * sgn(0.41),
                    8.0e-8 * sgn(0.97),
                ],
                af0_s: 3.0e-4 * sgn(0.23),
                af1_s_per_s: 4.0e-12 * sgn(0.67),
            });
        }
    }
    out
}

/// Reference times toe (GPST ns) of `system` from `from_ns` to `to_ns`, one spacing of margin
/// on each side.
fn toe_grid(system: Constellation, from_ns: i64, to_ns: i64) -> Vec<i64> {
    let spacing = match system {
        Constellation::Gps => GPS_TOE_SPACING_S,
        _ => GALILEO_TOE_SPACING_S,
    } * NS_PER_S;
    let first = from_ns.div_euclid(spacing) * spacing - spacing;
    let last = to_ns.div_euclid(spacing) * spacing + 2 * spacing;
    (0..)
        .map(|i| first + i * spacing)
        .take_while(|&t| t <= last)
        .collect()
}

/// The broadcast records of one orbit at reference time `toe_ns` (GPST ns): one LNAV record
/// for GPS; an I/NAV and an F/NAV record (same orbit and clock, zero BGDs) for Galileo.
fn records(def: &OrbitDef, ref_ns: i64, toe_ns: i64, issue: u32) -> Vec<KeplerEphemeris> {
    let system = def.sat.system;
    let r = round_to_field;
    let dt_s = (toe_ns - ref_ns) as f64 / NS_PER_S as f64;
    let sqrt_a = r(def.sqrt_a_sqrt_m);
    let a = sqrt_a * sqrt_a;
    let n = (gm_m3_per_s2(system) / (a * a * a)).sqrt() + r(def.delta_n_rad_per_s);
    let weeks = (toe_ns.div_euclid(NS_PER_WEEK) - ref_ns.div_euclid(NS_PER_WEEK)) as f64;
    let toe_sow_s = (toe_ns.rem_euclid(NS_PER_WEEK) / NS_PER_S) as f64;
    let week = toe_ns.div_euclid(NS_PER_WEEK);
    let time_system = match system {
        Constellation::Galileo => TimeSystem::Gst,
        _ => TimeSystem::Gpst,
    };
    let toe = Epoch::from_ns(toe_ns, time_system);
    let (lead_s, accuracy, fit) = match system {
        Constellation::Gps => (7200, 2.0, 4.0 * 3600.0),
        _ => (1800, 3.12, 4.0 * 3600.0),
    };
    let base = KeplerEphemeris {
        sat: def.sat,
        message: NavMessage::GpsLnav,
        toc: toe,
        toe,
        af0_s: r(def.af0_s + def.af1_s_per_s * dt_s),
        af1_s_per_s: r(def.af1_s_per_s),
        af2_s_per_s2: 0.0,
        iode: issue,
        crs_m: r(def.crs_crc_m[0]),
        delta_n_rad_per_s: r(def.delta_n_rad_per_s),
        m0_rad: r(wrap_pi(def.m0_rad + n * dt_s)),
        cuc_rad: r(def.cus_cuc_cis_cic_rad[1]),
        e: r(def.e),
        cus_rad: r(def.cus_cuc_cis_cic_rad[0]),
        sqrt_a_sqrt_m: sqrt_a,
        toe_sow_s,
        cic_rad: r(def.cus_cuc_cis_cic_rad[3]),
        omega0_rad: r(wrap_pi(
            def.omega0_rad + def.omega_dot_rad_per_s * dt_s
                - OMEGA_E_GPS_RAD_PER_S * weeks * (NS_PER_WEEK / NS_PER_S) as f64,
        )),
        cis_rad: r(def.cus_cuc_cis_cic_rad[2]),
        i0_rad: r(def.i0_rad + def.idot_rad_per_s * dt_s),
        crc_m: r(def.crs_crc_m[1]),
        omega_rad: r(def.omega_rad),
        omega_dot_rad_per_s: r(def.omega_dot_rad_per_s),
        idot_rad_per_s: r(def.idot_rad_per_s),
        data_source: 0,
        week,
        accuracy_m: Some(accuracy),
        health: 0,
        tgd_s: 0.0,
        tgd2_s: None,
        iodc: Some(issue),
        transmission: Some(toe.add_ns(-lead_s * NS_PER_S)),
        fit_interval_s: fit,
    };
    match system {
        Constellation::Galileo => [
            (NavMessage::GalInav, GALILEO_INAV_DATA_SOURCE),
            (NavMessage::GalFnav, GALILEO_FNAV_DATA_SOURCE),
        ]
        .into_iter()
        .map(|(message, data_source)| KeplerEphemeris {
            message,
            data_source,
            tgd2_s: Some(0.0),
            iodc: None,
            ..base.clone()
        })
        .collect(),
        _ => vec![base],
    }
}

/// Broadcast ephemerides of `systems` covering `[start, end]` (GPST): GPS toe every 2 h
/// (transmitted 2 h before toe), Galileo toe every 30 min (transmitted 30 min before), both
/// I/NAV and F/NAV. Sorted by system, satellite, then toe (then message).
pub fn broadcast_ephemerides(
    systems: &[Constellation],
    start: Epoch,
    end: Epoch,
) -> Vec<Ephemeris> {
    let from_ns = start.gpst_ns();
    let to_ns = end.gpst_ns();
    let ref_ns = from_ns.div_euclid(NS_PER_WEEK) * NS_PER_WEEK;
    let mut out = Vec::new();
    for system in Constellation::ALL {
        if !systems.contains(&system) {
            continue;
        }
        for def in orbits(system) {
            for toe_ns in toe_grid(system, from_ns, to_ns) {
                let spacing = match system {
                    Constellation::Gps => GPS_TOE_SPACING_S,
                    _ => GALILEO_TOE_SPACING_S,
                } * NS_PER_S;
                let count = toe_ns.div_euclid(spacing);
                let issue = match system {
                    Constellation::Gps => count.rem_euclid(256),
                    _ => count.rem_euclid(1024),
                } as u32;
                out.extend(
                    records(&def, ref_ns, toe_ns, issue)
                        .into_iter()
                        .map(Ephemeris::Kepler),
                );
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use pvt::kepler_state;

    #[test]
    fn records_of_one_satellite_describe_one_orbit() {
        // Sub-millimetre agreement of consecutive records at the midpoint (rounding only).
        const TOL_M: f64 = 1e-3;
        const TOL_CLOCK_S: f64 = 1e-14;
        let start = Epoch::parse_iso8601("2024-06-01T23:00:00", TimeSystem::Gpst).expect("time");
        let end = start.add_ns(3 * 3600 * NS_PER_S);
        let ephs = broadcast_ephemerides(&[Constellation::Gps, Constellation::Galileo], start, end);
        let kepler: Vec<&KeplerEphemeris> = ephs
            .iter()
            .map(|e| match e {
                Ephemeris::Kepler(k) => k,
                Ephemeris::Glonass(_) => panic!("Kepler only"),
            })
            .collect();
        let mut checked = 0;
        for (i, a) in kepler.iter().enumerate() {
            let Some(b) = kepler[i + 1..]
                .iter()
                .find(|b| b.sat == a.sat && b.message == a.message)
            else {
                continue;
            };
            let mid = a.toe.add_ns(b.toe.ns_since(a.toe) / 2);
            let (sa, sb) = (kepler_state(a, mid), kepler_state(b, mid));
            let d = pvt::distance_m(sa.pos_ecef_m, sb.pos_ecef_m);
            assert!(d < TOL_M, "{} {} {d}", a.sat, mid.iso8601());
            assert!((sa.clock_s - sb.clock_s).abs() < TOL_CLOCK_S);
            let r = (sa.pos_ecef_m.iter().map(|v| v * v).sum::<f64>()).sqrt();
            let a_m = a.sqrt_a_sqrt_m.powi(2);
            assert!((r - a_m).abs() < 0.011 * a_m + 300.0, "{r}");
            checked += 1;
        }
        // GPS toe 20 h .. 6 h (6 records, across the week boundary), Galileo every 30 min
        // from 22:30 to 03:00 (10 records) for both messages.
        assert_eq!(checked, 24 * 5 + 48 * 9);
    }
}
