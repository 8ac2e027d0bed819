//! Physical constants per interface control document.
//!
//! Sources: IS-GPS-200 (GPS, QZSS IS-QZSS-PNT, NavIC ICD use the same values), Galileo OS SIS ICD
//! §5.1.1, BeiDou B1I ICD (CGCS2000), GLONASS ICD 2008 (PZ-90).

use obs::Constellation;

// The speed of light and the carrier frequencies have their one home in `gnss-constants`,
// below every crate that needs them (stochastic, smooth).
pub use gnss_constants::*;

/// GPS/QZSS/NavIC Earth gravitational constant μ (m³/s², WGS-84 value of IS-GPS-200).
pub const GM_GPS_M3_PER_S2: f64 = 3.986005e14;
/// Galileo μ (m³/s²).
pub const GM_GALILEO_M3_PER_S2: f64 = 3.986004418e14;
/// BeiDou μ (CGCS2000, m³/s²).
pub const GM_BEIDOU_M3_PER_S2: f64 = 3.986004418e14;
/// GLONASS μ (PZ-90.11 / GLONASS ICD 2008 edition 5.1, m³/s²).
pub const GM_GLONASS_M3_PER_S2: f64 = 3.986004418e14;

/// Geocentric gravitational constant of the IERS Conventions 2010 (Table 1.1, TCG-compatible),
/// for the solid Earth tide.
pub const GM_EARTH_IERS_M3_PER_S2: f64 = 3.986004418e14;
/// Heliocentric gravitational constant (IERS Conventions 2010 Table 1.1, TCB-compatible).
pub const GM_SUN_M3_PER_S2: f64 = 1.32712442099e20;
/// Moon-Earth mass ratio (IERS Conventions 2010 Table 1.1).
pub const MOON_EARTH_MASS_RATIO: f64 = 0.0123000371;

/// GPS/QZSS/NavIC/Galileo Earth rotation rate Ω̇e (rad/s).
pub const OMEGA_E_GPS_RAD_PER_S: f64 = 7.2921151467e-5;
/// BeiDou Earth rotation rate (CGCS2000, rad/s).
pub const OMEGA_E_BEIDOU_RAD_PER_S: f64 = 7.292115e-5;
/// GLONASS Earth rotation rate (PZ-90, rad/s).
pub const OMEGA_E_GLONASS_RAD_PER_S: f64 = 7.292115e-5;

/// GLONASS semi-major axis of the PZ-90 ellipsoid (m).
pub const AE_GLONASS_M: f64 = 6_378_136.0;
/// GLONASS second zonal harmonic J2 (= -C20), PZ-90.
pub const J2_GLONASS: f64 = 1.082_625_75e-3;

/// WGS-84 semi-major axis (m).
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// μ of a constellation's broadcast orbits.
pub fn gm_m3_per_s2(system: Constellation) -> f64 {
    match system {
        Constellation::Galileo => GM_GALILEO_M3_PER_S2,
        Constellation::BeiDou => GM_BEIDOU_M3_PER_S2,
        Constellation::Glonass => GM_GLONASS_M3_PER_S2,
        _ => GM_GPS_M3_PER_S2,
    }
}

/// Ω̇e of a constellation's broadcast orbits.
pub fn omega_e_rad_per_s(system: Constellation) -> f64 {
    match system {
        Constellation::BeiDou => OMEGA_E_BEIDOU_RAD_PER_S,
        Constellation::Glonass => OMEGA_E_GLONASS_RAD_PER_S,
        _ => OMEGA_E_GPS_RAD_PER_S,
    }
}

/// Relativistic clock constant F = -2 √μ / c² (s/m^½) of a constellation (IS-GPS-200:
/// -4.442807633e-10).
pub fn relativistic_f(system: Constellation) -> f64 {
    -2.0 * gm_m3_per_s2(system).sqrt() / (C_M_PER_S * C_M_PER_S)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relativistic_constant_matches_icd() {
        // IS-GPS-200 §20.3.3.3.3.1: F = -4.442807633e-10 s/m^½.
        assert!((relativistic_f(Constellation::Gps) + 4.442807633e-10).abs() < 1e-18);
        // Galileo OS SIS ICD §5.1.4: F = -4.442807309e-10 s/m^½.
        assert!((relativistic_f(Constellation::Galileo) + 4.442807309e-10).abs() < 1e-18);
    }
}
