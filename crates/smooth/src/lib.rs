//! Hatch filters, cycle-slip detection and the recursive error propagator of carrier-smoothed
//! pseudoranges (ALGORITHM.md §1 and §3).
//!
//! Main types: [`LineOfSight`] (one satellite and signal pair: filter + reset rules +
//! propagator, the type a positioning engine holds per line of sight), [`HatchFilter`] (the bare
//! recursion), [`Propagator`] (the covariance recursion, [`Form::Simplified`] 2-state or
//! [`Form::Exact`] 3-state with carrier noise), [`FrequencyPair`] (iono-free, divergence-free,
//! geometry-free and Melbourne-Wübbena combinations), [`ResetReason`]; [`RestartedCheck`] (a
//! calibration table against code-minus-carrier: filters restarted at every epoch, empirical over
//! propagated σ per elevation bin × filter age, an asymmetric [`Verdict`] per cell).
//!
//! What it deliberately does not do: no RINEX or time types (time is `i64` nanoseconds of any
//! continuous scale), no I/O, no printing, no allocation per epoch. The error model comes from
//! `stochastic` through the [`stochastic::ErrorModel`] trait.
//!
//! ```
//! use smooth::{LineOfSight, Observation, SmootherConfig};
//! use stochastic::ModelParams;
//!
//! // White 0.5 m, Gauss-Markov 0.3 m with τ = 60 s, floor 0.05 m; T = 100 s (the default).
//! let model = ModelParams::new(0.5, 0.3, 60.0, 0.05)?;
//! let mut los = LineOfSight::new(SmootherConfig::default())?;
//! let mut last = None;
//! for i in 0..300i64 {
//!     let range_m = 2.2e7 + 500.0 * i as f64; // geometry; the carrier adds an ambiguity
//!     let obs = Observation::single(range_m, range_m + 1234.5);
//!     last = Some(los.update(i * 1_000_000_000, &obs, 0.6, &model)?);
//! }
//! let out = last.expect("300 epochs");
//! assert_eq!(out.k, 300);
//! assert!(out.reset.is_none());
//! assert!((out.range_m - (2.2e7 + 500.0 * 299.0)).abs() < 1e-6); // noise-free: exact
//! assert!(out.sigma_m < 0.3 && out.sigma_m > 0.05);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod check;
mod combination;
mod detect;
mod error;
mod hatch;
mod los;
mod propagator;

pub use check::{
    AgeClassCheck, ArcCheck, CheckCell, CheckConfig, ModelCheck, PooledRatio, RestartedCheck,
    Verdict, DEFAULT_CHECK_EPOCHS, MAX_JUDGED_RATIO_SE, MIN_JUDGED_ARCS, OVER_BOUND_RATIO,
    UNDER_BOUND_RATIO,
};
pub use combination::FrequencyPair;
pub use detect::{LliRule, ResetReason, SlipConfig};
pub use error::Error;
pub use gnss_constants::{C_M_PER_S, F_L1_HZ, F_L2_HZ, F_L5_HZ};
pub use hatch::{hatch_weight, HatchConfig, HatchFilter, HatchStep, DEFAULT_SMOOTHING_S};
pub use los::{LineOfSight, Observation, Smoothed, SmootherConfig, Variant};
pub use propagator::{Form, Propagator};
