//! The elevation-dependent error model of carrier-smoothing inputs (white noise + Gauss-Markov +
//! noise floor, ALGORITHM.md §2) and its calibration from raw code-minus-carrier (§4).
//!
//! Main types: [`ModelParams`], [`ElevationModel`], the [`ErrorModel`] trait;
//! [`CalibrationTable`] (models per system, signals and combination, with the direct
//! calibration of the smoothed error; JSON via the `serde` feature);
//! [`CalibrationAccumulator`] (pools arcs of code-minus-carrier from many files into a
//! table); [`RatioTable`] (empirical over predicted σ per elevation bin and filter age).
//!
//! What it does not do: no file reading, no Hatch filtering of ranges (see `smooth`), no
//! printing.
//!
//! ```
//! use stochastic::{CalibrationTable, Combination, ErrorModel};
//!
//! let table = CalibrationTable::builtin_default();
//! let gps = table
//!     .model('G', Some("C1C+C2W"), Combination::IonoFree)
//!     .expect("built-in GPS iono-free model");
//! let p = gps.params_at(30f64.to_radians());
//! assert!(p.sigma_gm_m() > 0.0 && p.tau_s() > 0.0);
//! assert!(gps.sigma_smoothed_m_at_deg(30.0).expect("direct σ") < p.total_variance_m2().sqrt());
//! ```
//!
//! Calibrating from code-minus-carrier: arcs of [`CmcSample`] (time, CmC, elevation) go into a
//! [`CalibrationAccumulator`]; `finish` fits a [`CalibrationTable`]. Here 40 half-hour arcs of
//! simulated 1 s data at 40-50° elevation, white σ_WN 0.3 m plus Gauss-Markov σ_GM 0.2 m with
//! τ = 30 s (the runnable `examples/calibrate_cmc.rs` does the same with more data and checks
//! the recovery):
//!
//! ```
//! use rand::{Rng, SeedableRng};
//! use rand_distr::StandardNormal;
//! use stochastic::*;
//!
//! let mut config = CalibrationConfig::new(1.0);
//! config.bin_deg = 10.0;
//! config.min_elevation_deg = 40.0;
//! config.noise_floor_m = 0.0;
//! let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
//! let mut acc = CalibrationAccumulator::new(config)?;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let a = (-1.0f64 / 30.0).exp();
//! for arc in 0..40i64 {
//!     let (elevation_rad, ambiguity_m) = (rng.gen_range(40f64..50.0).to_radians(), rng.gen_range(-1e3..1e3));
//!     let mut g: f64 = rng.sample(StandardNormal);
//!     let samples: Vec<CmcSample> = (0..1800i64)
//!         .map(|k| {
//!             g = a * g + (1.0 - a * a).sqrt() * rng.sample::<f64, _>(StandardNormal);
//!             let cmc_m = ambiguity_m + 0.3 * rng.sample::<f64, _>(StandardNormal) + 0.2 * g;
//!             CmcSample { t_ns: (arc * 2000 + k) * 1_000_000_000, cmc_m, elevation_rad }
//!         })
//!         .collect();
//!     acc.add_arc_with_direct(&key, &samples)?;
//! }
//! let Calibration { table, .. } = acc.finish()?;
//! let bin = &table.model('G', Some("C1C+C2W"), Combination::IonoFree).expect("calibrated").bins()[0];
//! assert_eq!((bin.elevation_min_deg, bin.elevation_max_deg), (Some(40.0), Some(50.0)));
//! assert!((bin.params.sigma_wn_m() - 0.3).abs() < 0.03 && (bin.params.sigma_gm_m() - 0.2).abs() < 0.04);
//! # Ok::<(), stochastic::Error>(())
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod calibrate;
mod default;
mod error;
mod fit;
#[cfg(feature = "serde")]
pub mod format;
mod hatch;
mod model;
mod ratio;
mod table;

pub use calibrate::{
    converged_smoothed_cmc, for_each_restarted_smoothing, split_arcs, ArcUse, Calibration,
    CalibrationAccumulator, CalibrationConfig, CmcSample, RestartedSample, SkipReason, SkippedBin,
    SmoothedSample,
};
pub use default::{BUILTIN_INTERVAL_S, BUILTIN_NOISE_FLOOR_M, BUILTIN_SMOOTHING_S};
pub use error::{ArcProblem, Error, TableLocation, TableProblem};
pub use fit::{fit_exponential, ExponentialFit, FitBounds};
pub use hatch::hatch_weight;
pub use model::{ElevationModel, ErrorModel, ModelParams};
pub use ratio::{AgeClass, RatioCell, RatioTable};
pub use table::{
    AcfPoint, CalibratedModel, CalibrationBin, CalibrationTable, Combination, FitFlags, LineFit,
    ModelKey, FORMAT,
};
