//! The speed of light and the GNSS carrier frequencies: their one definition for every crate
//! of the engine. Below `stochastic` and `smooth` (which take no `obs`), so it knows no
//! constellation type; `pvt::constants` re-exports everything here beside the orbit constants
//! (μ, Ω̇e, ellipsoids) and the per-constellation functions.
//!
//! Sources: IS-GPS-200, Galileo OS SIS ICD §2, BeiDou B1I/B3I/B1C/B2a ICDs, GLONASS ICD 2008.
//!
//! ```
//! use gnss_constants::{C_M_PER_S, F_L1_HZ, F_L2_HZ};
//! let gamma = (F_L1_HZ / F_L2_HZ).powi(2);
//! assert!((gamma - 1.646_944).abs() < 1e-6);
//! assert!((C_M_PER_S / F_L1_HZ - 0.190_294).abs() < 1e-6);
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![no_std]

/// Speed of light in vacuum (m/s).
pub const C_M_PER_S: f64 = 299_792_458.0;

/// GPS L1 / Galileo E1 / BeiDou B1C frequency (Hz).
pub const F_L1_HZ: f64 = 1_575.42e6;
/// GPS L2 frequency (Hz).
pub const F_L2_HZ: f64 = 1_227.60e6;
/// GPS L5 / Galileo E5a / BeiDou B2a frequency (Hz).
pub const F_L5_HZ: f64 = 1_176.45e6;
/// Galileo E5b / BeiDou B2I frequency (Hz).
pub const F_E5B_HZ: f64 = 1_207.14e6;
/// Galileo E5 (AltBOC, E5a + E5b) / BeiDou B2 (B2a + B2b) centre frequency (Hz).
pub const F_E5_HZ: f64 = 1_191.795e6;
/// Galileo E6 frequency (Hz).
pub const F_E6_HZ: f64 = 1_278.75e6;
/// BeiDou B1I frequency (Hz).
pub const F_B1I_HZ: f64 = 1_561.098e6;
/// BeiDou B3I frequency (Hz).
pub const F_B3I_HZ: f64 = 1_268.52e6;
/// GLONASS G1 centre frequency for channel 0 (Hz).
pub const F_G1_HZ: f64 = 1_602.0e6;
/// GLONASS G2 centre frequency for channel 0 (Hz).
pub const F_G2_HZ: f64 = 1_246.0e6;

/// GLONASS G1 channel spacing (Hz): f = 1602 MHz + k · 562.5 kHz.
pub const F_G1_STEP_HZ: f64 = 562.5e3;
/// GLONASS G2 channel spacing (Hz): f = 1246 MHz + k · 437.5 kHz.
pub const F_G2_STEP_HZ: f64 = 437.5e3;
