//! Satellite orbits and clocks: broadcast ephemerides (Kepler and GLONASS), the ephemeris store
//! with its selection rules, group delays per signal, SP3 interpolation and clock files.

pub(crate) mod antenna;
pub(crate) mod clocks;
pub(crate) mod glonass;
pub(crate) mod kepler;
pub(crate) mod precise;
pub(crate) mod signals;
pub(crate) mod store;

/// Position, velocity and clock of a satellite at one instant (transmit time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SatState {
    /// Position, ECEF at the instant itself (no Earth-rotation correction) (m).
    pub pos_ecef_m: [f64; 3],
    /// Velocity in the ECEF frame (m/s).
    pub vel_ecef_m_per_s: [f64; 3],
    /// Clock offset (s): broadcast polynomial (or SP3 clock) + relativistic term + the group delay
    /// of the signals asked for (0 when none were given).
    pub clock_s: f64,
    /// Clock drift (s/s).
    pub clock_drift_s_per_s: f64,
    /// The relativistic term included in `clock_s` (s).
    pub relativistic_s: f64,
    /// The group-delay term included in `clock_s` (s).
    pub group_delay_s: f64,
    /// Whether the ephemeris used says the satellite is healthy (SP3: always true).
    pub healthy: bool,
    /// 1-σ of what the group delay approximates (s; 0 where the broadcast terms are exact, see
    /// [`crate::group_delay_sigma_s`]).
    pub group_delay_sigma_s: f64,
    /// The broadcast message the state came from (`None` for precise orbits).
    pub message: Option<obs::nav::NavMessage>,
}

/// Distance between two ECEF points (m).
pub fn distance_m(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The periodic relativistic clock term -2 r·v / c² (s), for orbits without Kepler elements
/// (SP3, GLONASS). Equals F e √A sin E on a Keplerian orbit.
pub fn relativistic_from_state_s(pos_ecef_m: [f64; 3], vel_ecef_m_per_s: [f64; 3]) -> f64 {
    let c = crate::constants::C_M_PER_S;
    let rv = pos_ecef_m[0] * vel_ecef_m_per_s[0]
        + pos_ecef_m[1] * vel_ecef_m_per_s[1]
        + pos_ecef_m[2] * vel_ecef_m_per_s[2];
    -2.0 * rv / (c * c)
}

/// The orbit type of a BeiDou satellite, whose broadcast signal-in-space errors differ
/// (docs/algorithms/orbits.md, "Measured against precise orbits").
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum BeiDouOrbit {
    /// Medium Earth orbit (radius ≈ 27 900 km).
    Meo,
    /// Inclined geosynchronous orbit (radius ≈ 42 160 km, inclination ≈ 55°).
    Igso,
    /// Geostationary (C01-C05, C59-C63 in the BDS ICDs).
    Geo,
}

impl BeiDouOrbit {
    /// The type of BeiDou satellite `prn` at ECEF position `pos_ecef_m`: GEO by PRN (the
    /// ICD's numbering), IGSO and MEO by the orbit radius (above or below 35 000 km, halfway
    /// between the two families).
    pub fn of(prn: u8, pos_ecef_m: [f64; 3]) -> BeiDouOrbit {
        const IGSO_MIN_RADIUS_M: f64 = 35.0e6;
        let r = (pos_ecef_m[0].powi(2) + pos_ecef_m[1].powi(2) + pos_ecef_m[2].powi(2)).sqrt();
        if obs::nav::is_beidou_geo(prn) {
            BeiDouOrbit::Geo
        } else if r > IGSO_MIN_RADIUS_M {
            BeiDouOrbit::Igso
        } else {
            BeiDouOrbit::Meo
        }
    }

    /// `MEO`, `IGSO`, `GEO`.
    pub fn name(self) -> &'static str {
        match self {
            BeiDouOrbit::Meo => "MEO",
            BeiDouOrbit::Igso => "IGSO",
            BeiDouOrbit::Geo => "GEO",
        }
    }
}
