//! Solid Earth tide displacement of a station (IERS Conventions 2010, chapter 7.1.1).
//!
//! The truth coordinates of geodetic stations (ITRF) are *conventional tide-free* positions: the
//! whole tidal deformation computed with the nominal Love numbers is removed, the permanent part
//! included (IERS 2010 §7.1.1, the ITRF convention). An antenna on the ground moves with the
//! tide by up to ±0.3 m radially and 0.05 m horizontally over a day; the ranges it measures end
//! at that instantaneous position. [`solid_tide_ecef_m`] gives the displacement, in the same
//! convention: no permanent-tide restoration (step 3 is not applied), so that conventional
//! position + displacement = instantaneous position.
//!
//! - Step 1, in phase (eq. 7.5 and 7.6): degree 2 with the latitude-dependent nominal Love and
//!   Shida numbers h₂ = 0.6078 − 0.0006 (3 sin²φ − 1)/2, l₂ = 0.0847 + 0.0002 (3 sin²φ − 1)/2,
//!   degree 3 with h₃ = 0.292, l₃ = 0.015, for the Moon and the Sun. Left out: the out-of-phase
//!   (mantle anelasticity) and l⁽¹⁾ terms of step 1 (each below 1.2 mm).
//! - Step 2, diurnal band (eq. 7.12, Table 7.3a): the frequency dependence of the Love numbers,
//!   the rows with a radial in-phase term of 0.1 mm or more (K₁ 12.00 mm with its nodal
//!   companion 1.73 mm, P₁, O₁, ψ₁ ...: 8 of 31 rows; the others add below 0.5 mm). The
//!   long-period band (Table 7.3b, below 0.5 mm) is left out.
//!
//! Sun and Moon: the low-precision series of [`crate::astro`] (a few arcminutes for the Moon:
//! below 0.5 mm of tide). Validated against Milbert's `solid.for` (IERS 2010, PyPI `pysolid`)
//! in `apps/pvt-app/tests/tides.rs`.

use obs::Epoch;

use crate::astro::{centuries_tt, gmst_rad, moon_ecef_m, sun_ecef_m};
use crate::constants::{
    GM_EARTH_IERS_M3_PER_S2, GM_SUN_M3_PER_S2, MOON_EARTH_MASS_RATIO, WGS84_A_M,
};

/// Whether the engine corrects the solid Earth tide by default (`--solid-tide`).
pub const DEFAULT_SOLID_TIDE: bool = true;

/// Nominal degree-2 Love number h₂ at the equator-pole mean (IERS 2010 Table 7.2).
pub const H2_NOMINAL: f64 = 0.6078;
/// Nominal degree-2 Shida number l₂ (IERS 2010 Table 7.2).
pub const L2_NOMINAL: f64 = 0.0847;
/// Latitude dependence of h₂: h₂ = H2_NOMINAL + H2_LAT · (3 sin²φ − 1)/2 (IERS 2010 eq. 7.2).
const H2_LAT: f64 = -0.0006;
/// Latitude dependence of l₂: l₂ = L2_NOMINAL + L2_LAT · (3 sin²φ − 1)/2.
const L2_LAT: f64 = 0.0002;
/// Degree-3 Love number h₃ (IERS 2010 §7.1.1).
const H3: f64 = 0.292;
/// Degree-3 Shida number l₃.
const L3: f64 = 0.015;

/// Step-2 diurnal rows of IERS 2010 Table 7.3a with |ΔR_ip| ≥ 0.1 mm: the multipliers of the
/// Doodson arguments (s, h, p, N', p_s; τ is 1) and ΔR_ip, ΔR_op, ΔT_ip, ΔT_op (mm).
const STEP2_DIURNAL: [([f64; 5], [f64; 4]); 8] = [
    ([-1.0, 0.0, 0.0, -1.0, 0.0], [-0.10, 0.00, 0.00, 0.00]), // 145.545
    ([-1.0, 0.0, 0.0, 0.0, 0.0], [-0.51, 0.00, -0.02, 0.03]), // 145.555 O1
    ([1.0, -2.0, 0.0, 0.0, 0.0], [-1.23, -0.07, 0.06, 0.01]), // 163.555 P1
    ([1.0, 0.0, 0.0, -1.0, 0.0], [-0.22, 0.01, 0.01, 0.00]),  // 165.545
    ([1.0, 0.0, 0.0, 0.0, 0.0], [12.00, -0.78, -0.67, -0.03]), // 165.555 K1
    ([1.0, 0.0, 0.0, 1.0, 0.0], [1.73, -0.12, -0.10, 0.00]),  // 165.565
    ([1.0, 1.0, 0.0, 0.0, -1.0], [-0.50, -0.01, 0.03, 0.00]), // 166.554 ψ1
    ([1.0, 2.0, 0.0, 0.0, 0.0], [-0.11, 0.01, 0.01, 0.00]),   // 167.555 φ1
];

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Step 1, in phase: the degree-2 and degree-3 displacement (ECEF m) of a station at
/// `station_ecef_m` by a body at `body_ecef_m` with `mass_ratio` = GM_body / GM_Earth
/// (IERS 2010 eq. 7.5 and 7.6, latitude-dependent h₂ and l₂).
pub fn step1_displacement_m(
    station_ecef_m: [f64; 3],
    body_ecef_m: [f64; 3],
    mass_ratio: f64,
) -> [f64; 3] {
    let (r_sta, r_body) = (norm(station_ecef_m), norm(body_ecef_m));
    if !(r_sta > 0.0 && r_body > 0.0) {
        return [0.0; 3];
    }
    let rhat: [f64; 3] = std::array::from_fn(|i| station_ecef_m[i] / r_sta);
    let bhat: [f64; 3] = std::array::from_fn(|i| body_ecef_m[i] / r_body);
    let c = dot(rhat, bhat);
    let sin_phi = rhat[2];
    let p2_lat = (3.0 * sin_phi * sin_phi - 1.0) / 2.0;
    let h2 = H2_NOMINAL + H2_LAT * p2_lat;
    let l2 = L2_NOMINAL + L2_LAT * p2_lat;
    let re = WGS84_A_M;
    let fac2 = mass_ratio * re * (re / r_body).powi(3);
    let fac3 = fac2 * re / r_body;
    let radial2 = h2 * (1.5 * c * c - 0.5);
    let along2 = 3.0 * l2 * c;
    let radial3 = H3 * (2.5 * c * c * c - 1.5 * c);
    let along3 = L3 * (7.5 * c * c - 1.5);
    std::array::from_fn(|i| {
        let transverse = bhat[i] - c * rhat[i];
        fac2 * (radial2 * rhat[i] + along2 * transverse)
            + fac3 * (radial3 * rhat[i] + along3 * transverse)
    })
}

/// Step 2, diurnal band: the K₁-dominated correction (ECEF m) for the frequency dependence of
/// the Love numbers (IERS 2010 eq. 7.12), at `centuries_tt` Julian centuries of TT since J2000
/// and Greenwich mean sidereal angle `gmst_rad`.
fn step2_diurnal_m(station_ecef_m: [f64; 3], centuries_tt: f64, gmst_rad: f64) -> [f64; 3] {
    let t = centuries_tt;
    // Doodson arguments (deg; IERS 2010 §7.1.1, Simon et al. 1994): τ = θ_g + 180° − s.
    // As in the IERS routine DEHANTTIDEINEL: τ from s before the precession is added to it.
    let s0 = 218.316_645_63 + 481_267.881_94 * t - 0.001_466_388_9 * t * t;
    let tau = gmst_rad.to_degrees() + 180.0 - s0;
    let s = s0 + 1.396_971_278 * t;
    let h = 280.466_45 + 36_000.769_748_9 * t + 0.000_303_222_22 * t * t;
    let p = 83.353_243_12 + 4_069.013_635_25 * t - 0.010_321_722_22 * t * t;
    let n_prime = 234.955_444_99 + 1_934.136_261_97 * t - 0.002_075_611_11 * t * t;
    let ps = 282.937_340_98 + 1.719_457_666_67 * t + 0.000_456_888_89 * t * t;
    let r = norm(station_ecef_m);
    if r <= 0.0 {
        return [0.0; 3];
    }
    let sin_phi = station_ecef_m[2] / r;
    let cos_phi = station_ecef_m[0].hypot(station_ecef_m[1]) / r;
    let lon = station_ecef_m[1].atan2(station_ecef_m[0]);
    let (mut dr, mut dn, mut de) = (0.0, 0.0, 0.0);
    for (k, [r_ip, r_op, t_ip, t_op]) in STEP2_DIURNAL {
        let theta =
            (tau + k[0] * s + k[1] * h + k[2] * p + k[3] * n_prime + k[4] * ps).to_radians() + lon;
        let (sa, ca) = theta.sin_cos();
        dr += (r_ip * sa + r_op * ca) * 2.0 * sin_phi * cos_phi;
        dn += (t_ip * sa + t_op * ca) * (cos_phi * cos_phi - sin_phi * sin_phi);
        de += (t_ip * ca - t_op * sa) * sin_phi;
    }
    let (sl, cl) = lon.sin_cos();
    let up = [cos_phi * cl, cos_phi * sl, sin_phi];
    let east = [-sl, cl, 0.0];
    let north = [-sin_phi * cl, -sin_phi * sl, cos_phi];
    std::array::from_fn(|i| (dr * up[i] + de * east[i] + dn * north[i]) * 1e-3)
}

/// The solid Earth tide displacement (ECEF m) of a station at `station_ecef_m` at `t`:
/// instantaneous position − conventional tide-free position (module documentation).
pub fn solid_tide_ecef_m(station_ecef_m: [f64; 3], t: Epoch) -> [f64; 3] {
    let sun_ratio = GM_SUN_M3_PER_S2 / GM_EARTH_IERS_M3_PER_S2;
    let moon = step1_displacement_m(station_ecef_m, moon_ecef_m(t), MOON_EARTH_MASS_RATIO);
    let sun = step1_displacement_m(station_ecef_m, sun_ecef_m(t), sun_ratio);
    let step2 = step2_diurnal_m(station_ecef_m, centuries_tt(t), gmst_rad(t));
    std::array::from_fn(|i| moon[i] + sun[i] + step2[i])
}

/// The change of the geometric range to a satellite at `sat_ecef_m` when the receiver at
/// `receiver_ecef_m` is displaced by `displacement_ecef_m`, to first order: −û·d, û the unit
/// vector from the receiver to the satellite (the second-order term, |d|²/2ρ, is below 1e-8 m).
pub fn range_change_m(
    receiver_ecef_m: [f64; 3],
    sat_ecef_m: [f64; 3],
    displacement_ecef_m: [f64; 3],
) -> f64 {
    let los: [f64; 3] = std::array::from_fn(|i| sat_ecef_m[i] - receiver_ecef_m[i]);
    let rho = norm(los);
    if rho.is_nan() || rho <= 0.0 {
        return 0.0;
    }
    -dot(los, displacement_ecef_m) / rho
}

/// The solid Earth tide of one epoch at the receiver, for the range model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReceiverTide {
    receiver_ecef_m: [f64; 3],
    displacement_ecef_m: [f64; 3],
}

impl ReceiverTide {
    /// The tide at the (conventional) receiver position `receiver_ecef_m` at `t`; `None` when
    /// tides are off or there is no position yet.
    pub fn at(on: bool, receiver_ecef_m: Option<[f64; 3]>, t: Epoch) -> Option<ReceiverTide> {
        let receiver_ecef_m = receiver_ecef_m.filter(|_| on)?;
        Some(ReceiverTide {
            receiver_ecef_m,
            displacement_ecef_m: solid_tide_ecef_m(receiver_ecef_m, t),
        })
    }

    /// The displacement (ECEF m).
    pub fn displacement_ecef_m(&self) -> [f64; 3] {
        self.displacement_ecef_m
    }

    /// What to add to a range measured at the displaced antenna so that it refers to the
    /// conventional position: −[`range_change_m`] (û·d).
    pub fn range_correction_m(&self, sat_ecef_m: [f64; 3]) -> f64 {
        -range_change_m(self.receiver_ecef_m, sat_ecef_m, self.displacement_ecef_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::astro::tests::epoch;
    use crate::geodesy::{ecef_to_geodetic, enu_rotation, geodetic_to_ecef, Geodetic};

    fn up_of(station: [f64; 3], d: [f64; 3]) -> f64 {
        let r = norm(station);
        dot(station, d) / r
    }

    #[test]
    fn a_body_at_the_zenith_raises_the_station_by_the_closed_form() {
        // A Moon-like body on the station's radius: c = 1, no transverse part; the radial
        // amplitude is h₂ (GM_m/GM_e) R⁴/r³ (3·1 − 1)/2 + h₃ (GM_m/GM_e) R⁵/r⁴ (5 − 3)/2.
        let station = [WGS84_A_M, 0.0, 0.0];
        let r_moon = 384_400e3;
        let d = step1_displacement_m(station, [r_moon, 0.0, 0.0], MOON_EARTH_MASS_RATIO);
        let re = WGS84_A_M;
        let h2 = H2_NOMINAL + H2_LAT * (-0.5);
        let expect = h2 * MOON_EARTH_MASS_RATIO * re.powi(4) / r_moon.powi(3)
            + H3 * MOON_EARTH_MASS_RATIO * re.powi(5) / r_moon.powi(4);
        assert!((d[0] - expect).abs() < 1e-9, "{} vs {expect}", d[0]);
        assert!(d[1].abs() < 1e-12 && d[2].abs() < 1e-12);
        // About 0.22 m: h₂ · 0.358 m (the equilibrium tide of the Moon).
        assert!((expect - 0.2180).abs() < 0.002, "{expect}");
        // At 90° from the body the station sinks by half the degree-2 amplitude (P₂(0) = −1/2).
        let d = step1_displacement_m(station, [0.0, r_moon, 0.0], MOON_EARTH_MASS_RATIO);
        let deg2 = h2 * MOON_EARTH_MASS_RATIO * re.powi(4) / r_moon.powi(3);
        assert!((d[0] + 0.5 * deg2).abs() < 1e-9, "{}", d[0]);
        // At 45° the horizontal displacement is 3 l₂ c √(1−c²) R⁴/r³ (GM_m/GM_e) towards the body,
        // plus degree 3: l₃ (15/2 c² − 3/2) √(1−c²) R⁵/r⁴.
        let c = std::f64::consts::FRAC_1_SQRT_2;
        let body = [r_moon * c, r_moon * c, 0.0];
        let d = step1_displacement_m(station, body, MOON_EARTH_MASS_RATIO);
        let l2 = L2_NOMINAL + L2_LAT * (-0.5);
        let k = MOON_EARTH_MASS_RATIO * re.powi(4) / r_moon.powi(3);
        let horizontal = 3.0 * l2 * c * c * k + L3 * (7.5 * c * c - 1.5) * c * k * re / r_moon;
        assert!((d[1] - horizontal).abs() < 1e-9, "{} vs {horizontal}", d[1]);
    }

    #[test]
    fn the_sun_and_moon_tide_over_a_day_stays_within_its_physical_range() {
        // Toulouse, 2023-01-01: the radial tide swings by 0.2-0.6 m peak to peak, the horizontal
        // stays below 0.1 m.
        let g = Geodetic {
            lat_rad: 43.56_f64.to_radians(),
            lon_rad: 1.48_f64.to_radians(),
            height_m: 200.0,
        };
        let station = geodetic_to_ecef(g);
        let r = enu_rotation(g.lat_rad, g.lon_rad);
        let (mut lo, mut hi, mut horizontal) = (f64::MAX, f64::MIN, 0.0_f64);
        for h in 0..24 {
            let d = solid_tide_ecef_m(station, epoch(2023, 1, 1, h));
            let enu: [f64; 3] = std::array::from_fn(|i| dot(r[i], d));
            assert!((enu[2] - up_of(station, d)).abs() < 0.01);
            lo = lo.min(enu[2]);
            hi = hi.max(enu[2]);
            horizontal = horizontal.max(enu[0].hypot(enu[1]));
        }
        assert!(hi - lo > 0.2 && hi - lo < 0.6, "{lo} .. {hi}");
        assert!(horizontal < 0.1, "{horizontal}");
        let back = ecef_to_geodetic(station);
        assert!((back.height_m - 200.0).abs() < 1e-6);
    }

    #[test]
    fn the_k1_correction_is_zero_at_the_equator_and_pole_and_largest_at_45_degrees() {
        let t = 0.23;
        for lat in [0.0_f64, 90.0] {
            let g = Geodetic {
                lat_rad: lat.to_radians(),
                lon_rad: 0.3,
                height_m: 0.0,
            };
            let s = geodetic_to_ecef(g);
            let d = step2_diurnal_m(s, t, 1.0);
            assert!(up_of(s, d).abs() < 1e-6, "{lat}: {d:?}");
        }
        let s = geodetic_to_ecef(Geodetic {
            lat_rad: 45.0_f64.to_radians(),
            lon_rad: 0.3,
            height_m: 0.0,
        });
        let peak = (0..96)
            .map(|i| {
                up_of(
                    s,
                    step2_diurnal_m(s, t, i as f64 * std::f64::consts::TAU / 96.0),
                )
            })
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        // K1 12.00 mm with its nodal line 1.73 mm and P1 1.23 mm ... at sin 2φ ≈ 1.
        assert!(peak > 0.009 && peak < 0.017, "{peak}");
    }

    #[test]
    fn the_range_change_is_minus_the_displacement_along_the_line_of_sight() {
        let rx = [6_378_137.0, 0.0, 0.0];
        let zenith = [26_000e3, 0.0, 0.0];
        assert!((range_change_m(rx, zenith, [0.3, 0.0, 0.0]) + 0.3).abs() < 1e-12);
        assert!(range_change_m(rx, [6_378_137.0, 20e6, 0.0], [0.3, 0.0, 0.0]).abs() < 1e-12);
        assert_eq!(range_change_m(rx, rx, [0.3, 0.0, 0.0]), 0.0);
    }
}
