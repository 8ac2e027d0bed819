//! Range-domain integrity monitoring at a known station (`pvt-app monitor`, docs/monitor.md).
//!
//! Every line of sight at every epoch: the smoothed-range residual at the known position after
//! removing the receiver clock of its constellation (estimated robustly from the *other* lines
//! of sight of that constellation, [`robust_clock`]), its σ from the propagator and the error
//! model, the normalised residual r/σ and an alarm when |r| > K·σ ([`epoch_residuals`]). Then
//! the statistics of many residuals: [`Moments`] gathered in two passes ([`MomentSums`]), the
//! integrated correlation time of a series ([`Correlation`]), the sampling test of one
//! satellite against the model ([`SatSums`]) and the χ² test of a constellation's
//! per-satellite means ([`sat_means_chi2`]). No I/O: the pipeline streams epochs in and
//! writes the results.

mod clock;
mod correlation;
mod moments;
mod residual;
mod sampling;

pub use clock::{robust_clock, ClockEstimate, CLOCK_REJECT_K, MIN_CLOCK_LINES};
pub use correlation::{integrated_correlation, ArcSplitter, Correlation, ACF_CUTOFF, ACF_MAX_LAG};
pub use moments::{sum_start, MomentSums, Moments, SHARE_THRESHOLD};
pub use residual::{
    correlation_samples, epoch_residuals, model_at, rotated_range_m, Residual, Settings, Skips,
};
pub use sampling::{
    sat_means_chi2, sat_summary, MeansChi2, SatSummary, SatSums, FAR_P, FAR_Z, PASS_GAP_S,
};

/// The default alarm threshold K of the range-domain test (`--k-alarm`): the K_V of
/// ALGORITHM.md §5.
pub const DEFAULT_K_ALARM: f64 = 5.33;
