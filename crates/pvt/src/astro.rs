//! Low-precision Sun and Moon positions in the Earth-fixed frame (Montenbruck & Gill, Satellite
//! Orbits, 2000, §3.3.2; the series of Montenbruck & Pfleger's MiniSun and MiniMoon).
//!
//! Accuracy of the series: about 0.01° (Sun) and a few arcminutes, 500 km in distance (Moon).
//! The series run on TT (GPST + 51.184 s); the ecliptic longitude is advanced by the general
//! precession (1.3972° per century) to the equinox of date and the position rotated to the
//! Earth-fixed frame by the Greenwich mean sidereal angle of UT1, taken as UTC (|UT1 − UTC| < 0.9
//! s: 0.004° of Earth rotation). Nutation (< 0.005°) and polar motion (< 0.5″) are left out.
//! Users: the satellite yaw frame (`--antex`, [`crate::SatelliteAntennas`]) and the solid Earth
//! tide ([`crate::tides`]).

use obs::time::{TimeSystem, NS_PER_DAY, TAI_MINUS_GPST_NS};
use obs::Epoch;

/// TT − TAI (ns): 32.184 s by definition (IAU 1991).
pub const TT_MINUS_TAI_NS: i64 = 32_184_000_000;

/// J2000.0 (2000-01-01 12:00) on a count of ns from 1980-01-06 00:00 of the same scale: 7300
/// days and a half.
const J2000_FROM_1980_NS: i64 = 7300 * NS_PER_DAY + NS_PER_DAY / 2;

/// Days of 36 525 in a Julian century.
const DAYS_PER_CENTURY: f64 = 36_525.0;

/// General precession in ecliptic longitude (deg per Julian century): J2000 to the equinox of
/// date (Montenbruck & Gill eq. 3.47 and p. 71).
const PRECESSION_DEG_PER_CENTURY: f64 = 1.3972;

/// Obliquity of the J2000 ecliptic (deg).
const OBLIQUITY_J2000_DEG: f64 = 23.439_291_11;

/// Days since J2000.0 of a count of ns from 1980-01-06 (exact integer days, then the fraction).
fn days_since_j2000(ns_from_1980: i64) -> f64 {
    let rel_ns = ns_from_1980 - J2000_FROM_1980_NS;
    rel_ns.div_euclid(NS_PER_DAY) as f64 + rel_ns.rem_euclid(NS_PER_DAY) as f64 / NS_PER_DAY as f64
}

/// Julian centuries of TT since J2000.0 (TT = GPST + 19 s + 32.184 s).
pub(crate) fn centuries_tt(t: Epoch) -> f64 {
    days_since_j2000(t.gpst_ns() + TAI_MINUS_GPST_NS + TT_MINUS_TAI_NS) / DAYS_PER_CENTURY
}

/// Days of UT1 (as UTC) since J2000.0 (2000-01-01 12:00 UT).
pub(crate) fn days_ut(t: Epoch) -> f64 {
    days_since_j2000(t.to_system(TimeSystem::Utc).ns())
}

/// Greenwich mean sidereal angle (rad) at `t` (Montenbruck & Gill eq. 2.85, UT1 as UTC).
pub(crate) fn gmst_rad(t: Epoch) -> f64 {
    (280.460_618_37 + 360.985_647_366_29 * days_ut(t))
        .rem_euclid(360.0)
        .to_radians()
}

/// Earth-fixed position (m) of a body at ecliptic longitude and latitude (deg, J2000 ecliptic
/// and equinox) and distance `r_m`, at `t`.
fn ecliptic_to_ecef_m(lon_j2000_deg: f64, lat_deg: f64, r_m: f64, t: Epoch) -> [f64; 3] {
    let lon = (lon_j2000_deg + PRECESSION_DEG_PER_CENTURY * centuries_tt(t)).to_radians();
    let lat = lat_deg.to_radians();
    let (se, ce) = OBLIQUITY_J2000_DEG.to_radians().sin_cos();
    let ecl = [
        r_m * lon.cos() * lat.cos(),
        r_m * lon.sin() * lat.cos(),
        r_m * lat.sin(),
    ];
    let eq = [ecl[0], ce * ecl[1] - se * ecl[2], se * ecl[1] + ce * ecl[2]];
    let (sg, cg) = gmst_rad(t).sin_cos();
    [cg * eq[0] + sg * eq[1], -sg * eq[0] + cg * eq[1], eq[2]]
}

/// Sine of an angle in degrees.
fn sind(deg: f64) -> f64 {
    deg.to_radians().sin()
}

/// Cosine of an angle in degrees.
fn cosd(deg: f64) -> f64 {
    deg.to_radians().cos()
}

/// Low-precision Sun position (ECEF m) at `t` (Montenbruck & Gill eq. 3.43-3.46).
pub fn sun_ecef_m(t: Epoch) -> [f64; 3] {
    let tc = centuries_tt(t);
    let m = 357.5256 + 35_999.049 * tc;
    let lon = 282.94 + m + (6_892.0 * sind(m) + 72.0 * sind(2.0 * m)) / 3_600.0;
    let r_m = (149.619 - 2.499 * cosd(m) - 0.021 * cosd(2.0 * m)) * 1e9;
    ecliptic_to_ecef_m(lon, 0.0, r_m, t)
}

/// Low-precision Moon position (ECEF m) at `t` (Montenbruck & Gill eq. 3.47-3.51).
pub fn moon_ecef_m(t: Epoch) -> [f64; 3] {
    let tc = centuries_tt(t);
    // Mean longitude (J2000 equinox), mean anomalies of Moon and Sun, argument of latitude,
    // mean elongation (deg).
    let l0 = 218.316_17 + 481_267.880_88 * tc - PRECESSION_DEG_PER_CENTURY * tc;
    let l = 134.962_92 + 477_198.867_53 * tc;
    let lp = 357.525_43 + 35_999.049_44 * tc;
    let f = 93.272_83 + 483_202.018_73 * tc;
    let d = 297.850_27 + 445_267.111_35 * tc;
    let lon = l0
        + (22_640.0 * sind(l) + 769.0 * sind(2.0 * l) - 4_586.0 * sind(l - 2.0 * d)
            + 2_370.0 * sind(2.0 * d)
            - 668.0 * sind(lp)
            - 412.0 * sind(2.0 * f)
            - 212.0 * sind(2.0 * l - 2.0 * d)
            - 206.0 * sind(l + lp - 2.0 * d)
            + 192.0 * sind(l + 2.0 * d)
            - 165.0 * sind(lp - 2.0 * d)
            + 148.0 * sind(l - lp)
            - 125.0 * sind(d)
            - 110.0 * sind(l + lp)
            - 55.0 * sind(2.0 * f - 2.0 * d))
            / 3_600.0;
    let q = (412.0 * sind(2.0 * f) + 541.0 * sind(lp)) / 3_600.0;
    let lat = (18_520.0 * sind(f + lon - l0 + q) - 526.0 * sind(f - 2.0 * d)
        + 44.0 * sind(l + f - 2.0 * d)
        - 31.0 * sind(-l + f - 2.0 * d)
        - 25.0 * sind(-2.0 * l + f)
        - 23.0 * sind(lp + f - 2.0 * d)
        + 21.0 * sind(-l + f)
        + 11.0 * sind(-lp + f - 2.0 * d))
        / 3_600.0;
    let r_km = 385_000.0
        - 20_905.0 * cosd(l)
        - 3_699.0 * cosd(2.0 * d - l)
        - 2_956.0 * cosd(2.0 * d)
        - 570.0 * cosd(2.0 * l)
        + 246.0 * cosd(2.0 * l - 2.0 * d)
        - 205.0 * cosd(lp - 2.0 * d)
        - 171.0 * cosd(l + 2.0 * d)
        - 152.0 * cosd(l + lp - 2.0 * d);
    ecliptic_to_ecef_m(lon, lat, r_km * 1e3, t)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use obs::time::Calendar;

    /// A GPST epoch on the hour.
    pub(crate) fn epoch(y: i32, m: u32, d: u32, h: u32) -> Epoch {
        Epoch::from_calendar(
            Calendar {
                year: y,
                month: m,
                day: d,
                hour: h,
                minute: 0,
                nanos_of_minute: 0,
            },
            TimeSystem::Gpst,
        )
        .expect("test value")
    }

    pub(crate) fn norm(a: [f64; 3]) -> f64 {
        (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
    }

    /// Geocentric latitude and longitude (deg) of a position.
    fn lat_lon_deg(s: [f64; 3]) -> (f64, f64) {
        (
            (s[2] / norm(s)).asin().to_degrees(),
            s[1].atan2(s[0]).to_degrees(),
        )
    }

    /// Tolerance of the Sun direction checks (deg): the series' 0.01° and the almanac values'
    /// rounding, with margin.
    const SUN_TOL_DEG: f64 = 0.1;

    #[test]
    fn sun_is_at_the_equinox_and_solstice_where_it_should_be() {
        // Equinox 2023-03-20 21:24 UTC: 14.6 h later the declination is +0.24° (0.39°/day); the
        // equation of time is -7.2 min, so at 12:00 UTC the Sun has 7.2 min (1.8°) to go to the
        // Greenwich meridian: it stands at 1.8° E (12:00 GPST is 11:59:42 UTC: 0.075° more).
        let (lat, lon) = lat_lon_deg(sun_ecef_m(epoch(2023, 3, 21, 12)));
        assert!((lat - 0.24).abs() < SUN_TOL_DEG, "lat {lat}");
        assert!((lon - 1.875).abs() < SUN_TOL_DEG, "lon {lon}");
        // June solstice: declination +23.44°.
        let (lat, _) = lat_lon_deg(sun_ecef_m(epoch(2023, 6, 21, 12)));
        assert!((lat - 23.44).abs() < SUN_TOL_DEG, "lat {lat}");
        // Distance: 1 AU within 2 % (perihelion early January).
        let au = 149.598e9;
        let r = norm(sun_ecef_m(epoch(2023, 1, 4, 0)));
        assert!((r / au - 0.983).abs() < 0.002, "r {r}");
    }

    #[test]
    fn moon_phases_distances_and_declination_match_the_almanac() {
        // Full Moon 2023-01-06 23:08 UTC: the Moon opposite the Sun in ecliptic longitude, its
        // elongation 180° less its ecliptic latitude (at most the orbit's 5.3° inclination).
        let t = epoch(2023, 1, 6, 23);
        let (s, m) = (sun_ecef_m(t), moon_ecef_m(t));
        let cos = (s[0] * m[0] + s[1] * m[1] + s[2] * m[2]) / (norm(s) * norm(m));
        let elongation = cos.clamp(-1.0, 1.0).acos().to_degrees();
        assert!(elongation > 174.5, "elongation {elongation}");
        // New Moon 2023-01-21 20:53 UTC: elongation within the Moon's 5° orbital inclination.
        let t = epoch(2023, 1, 21, 21);
        let (s, m) = (sun_ecef_m(t), moon_ecef_m(t));
        let cos = (s[0] * m[0] + s[1] * m[1] + s[2] * m[2]) / (norm(s) * norm(m));
        assert!(cos.acos().to_degrees() < 5.5);
        // Perigee 2023-01-21 20:56 UTC at 356 569 km, apogee 2023-01-08 09:19 UTC at 404 913 km
        // (geocentric distances, 1 % from the low-precision series).
        let r = norm(moon_ecef_m(epoch(2023, 1, 21, 21))) / 1e3;
        assert!((r - 356_569.0).abs() < 3_000.0, "perigee {r}");
        let r = norm(moon_ecef_m(epoch(2023, 1, 8, 9))) / 1e3;
        assert!((r - 404_913.0).abs() < 3_000.0, "apogee {r}");
        // The Moon transits Greenwich 38-66 min later each day (50 min on average, less near
        // apogee): 24 h on, its Earth-fixed longitude stands 9.5-16.5° further east.
        let (_, a) = lat_lon_deg(moon_ecef_m(epoch(2023, 1, 10, 0)));
        let (_, b) = lat_lon_deg(moon_ecef_m(epoch(2023, 1, 11, 0)));
        let east = (b - a).rem_euclid(360.0);
        assert!((9.5..16.5).contains(&east), "east {east}");
    }
}
