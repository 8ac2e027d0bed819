//! Satellite orbits and clocks, range corrections, weighted least squares and protection levels.
//!
//! Orbits: [`EphemerisStore`] holds broadcast ephemerides (from `obs::nav`) and selects one per
//! satellite and time ([`Selection`]: the signals used choose the Galileo message and the group
//! delay); [`EphemerisStore::state`] gives a [`SatState`] (ECEF position, velocity, clock with
//! the relativistic term) at transmit time. Kepler orbits for GPS, Galileo, BeiDou (GEO
//! included), QZSS and NavIC, Runge-Kutta integration for GLONASS. [`PreciseOrbits`] interpolates
//! SP3, with the clocks of RINEX clock files when given ([`PreciseClocks`]) and at the satellite
//! antenna phase centres of ANTEX files when given ([`SatelliteAntennas`]). [`CodeBiases`]
//! refers each code to the one its satellite clock is defined for (Bias-SINEX OSB/DSB,
//! [`clock_reference_code`]). Corrections ([`corrections`]): Earth rotation, troposphere, Klobuchar; [`tides`]: the solid
//! Earth tide displacement of the receiver (IERS 2010, Sun and Moon from [`astro`]); [`geodesy`]:
//! WGS-84, ENU, azimuth/elevation.
//!
//! Positioning: [`solve`] takes prepared [`Line`]s (satellite position at transmit time,
//! pseudorange with satellite clock and group delays removed, σ) and gives a [`Solution`]
//! (position, receiver clock per constellation, ENU covariance, DOPs, protection levels, the
//! residual test and any exclusion). [`engine::Engine`] runs the whole chain epoch by epoch
//! (orbits, corrections, `smooth` line-of-sight filters, weights, [`solve`]); [`cmc`]
//! extracts code-minus-carrier arcs for `stochastic`'s calibration. The simulator is the `sim`
//! crate.
//!
//! What it does not do: no I/O, no printing; no NeQuick-G or BDGIM ionosphere; no antenna
//! phase-centre variations, satellite or receiver, and no receiver antenna offsets (the receiver
//! position is that of the antenna reference point the caller adds). Its public API uses plain arrays (`[f64; 3]` ECEF metres, `[[f64; 3]; 3]`
//! covariances), never `nalgebra` types; `obs`, `smooth` and `stochastic` types appear where
//! they are the input (epochs, ephemerides, models).
//!
//! Solve one epoch from prepared ranges (six satellites 20 200 km up, exact ranges plus a
//! 150 m receiver clock):
//!
//! ```
//! use pvt::corrections::corrected_range_m;
//! use pvt::geodesy::{geodetic_to_ecef, Geodetic};
//! use pvt::{solve, Line, NoDelays, SolverConfig};
//!
//! let deg = f64::to_radians;
//! let at = |lat: f64, lon: f64, height_m| Geodetic { lat_rad: deg(lat), lon_rad: deg(lon), height_m };
//! let rx = geodetic_to_ecef(at(43.56, 1.48, 200.0));
//! let lines: Vec<Line> = [(0.0, 0.0), (30.0, 20.0), (-25.0, 35.0), (10.0, -40.0), (-35.0, -30.0), (40.0, -5.0)]
//!     .into_iter()
//!     .map(|(dlat, dlon)| {
//!         let sat = geodetic_to_ecef(at(43.56 + dlat, 1.48 + dlon, 20.2e6)); // ECEF at transmit time
//!         Line { clock_group: 0, sat_pos_ecef_m: sat, range_m: corrected_range_m(rx, sat) + 150.0, sigma_m: 0.5 }
//!     })
//!     .collect();
//! let fix = solve(&lines, 1, &NoDelays, None, &SolverConfig::default(), None)?;
//! assert!((0..3).all(|i| (fix.pos_ecef_m[i] - rx[i]).abs() < 1e-3));
//! assert!((fix.clocks_m[0].expect("one clock group") - 150.0).abs() < 1e-3);
//! let [east_m, north_m, up_m] = fix.sigma_enu_m();
//! assert!(fix.hpl_m >= 6.0 * east_m.max(north_m) && (fix.vpl_m - 5.33 * up_m).abs() < 1e-9);
//! # Ok::<(), pvt::SolveError>(())
//! ```
//!
//! Geodesy:
//!
//! ```
//! use pvt::geodesy::{azimuth_elevation, geodetic_to_ecef, Geodetic};
//! let rx = geodetic_to_ecef(Geodetic { lat_rad: 0.7, lon_rad: 0.1, height_m: 100.0 });
//! let sat = geodetic_to_ecef(Geodetic { lat_rad: 0.7, lon_rad: 0.1, height_m: 20.0e6 });
//! let (_az, el) = azimuth_elevation(rx, sat);
//! assert!((el - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod astro;
mod biases;
pub mod cmc;
pub mod constants;
pub mod corrections;
pub mod engine;
mod error;
mod fault_mode;
pub mod geodesy;
mod lsq;
pub mod monitor;
mod orbit;
pub mod sis_vce;
pub mod tides;

pub use astro::{moon_ecef_m, sun_ecef_m};
pub use biases::{clock_reference_code, CodeBiases, BROADCAST_ISC_HALF_WINDOW_S};
pub use engine::OrbitSource;
pub use error::Error;
pub use fault_mode::{q_inverse, FaultModeConfig, FaultModeLevels, FaultModeUse, FAULT_GROUPS};
pub use lsq::{
    chi_square_quantile, error_ellipse, protection_levels, sagnac_rotated_m, solve, Delays,
    ErrorEllipse, FaultTest, Line, NoDelays, Solution, SolveError, SolverConfig,
};
pub use orbit::antenna::{antex_frequency, body_axes, SatelliteAntennas};
pub use orbit::clocks::{PreciseClocks, MAX_BRIDGED_SAMPLES as CLOCK_MAX_BRIDGED_SAMPLES};
pub use orbit::glonass::{glonass_state, MAX_STEP_S as GLONASS_MAX_STEP_S};
pub use orbit::kepler::{eccentric_anomaly_rad, kepler_state};
pub use orbit::precise::{PreciseOrbits, DEFAULT_NODES as PRECISE_DEFAULT_NODES};
pub use orbit::signals::{
    band_of, group_delay_s, group_delay_sigma_s, parse_request, valid_codes_text, Band,
    SignalProblem, SignalRequestError, Signals, GALILEO_BGD_E5B_SIGMA_S, GPS_L5_ISC_SIGMA_S,
};
pub use orbit::store::{
    ephemeris_state, implausibility, is_healthy, max_age_s, EphemerisRule, EphemerisStore,
    MissingReason, Selection, BEIDOU_MAX_AGE_S, GALILEO_MAX_AGE_S, GLONASS_MAX_AGE_S,
    MAX_CLOCK_OFFSET_S, NAVIC_MAX_AGE_S, ORBIT_RADIUS_RANGE_M,
};
pub use orbit::{distance_m, relativistic_from_state_s, BeiDouOrbit, SatState};
