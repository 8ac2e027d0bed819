//! The crate's one error type: orbits, signal choice, the engine's settings and the solver.
//! `SolveError`, `EngineError` and `SignalRequestError` are other names of it, kept for the
//! callers that name what they handle.

use obs::{Epoch, Sat};

use crate::lsq::MAX_ITERATIONS;
use crate::orbit::signals::{Band, SignalProblem};

/// What went wrong in orbit computation, signal choice, the engine's settings or positioning.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// No usable broadcast ephemeris (healthy, valid, transmitted, of the right message).
    #[error("{sat}: no usable ephemeris at {t}")]
    NoEphemeris {
        /// The satellite.
        sat: Sat,
        /// The time asked for.
        t: Epoch,
    },
    /// The broadcast message has no group delay for this signal.
    #[error("{sat}: no broadcast group delay for {band:?}")]
    UnsupportedSignal {
        /// The satellite.
        sat: Sat,
        /// The band.
        band: Band,
    },
    /// The clock files have no clock of this satellite at this time (see
    /// [`crate::PreciseClocks::clock`]).
    #[error("{sat}: no precise clock at {t}")]
    NoPreciseClock {
        /// The satellite.
        sat: Sat,
        /// The time asked for.
        t: Epoch,
    },
    /// The precise orbit does not cover this satellite and time (or a node is missing).
    #[error("{sat}: precise orbit does not cover {t}")]
    OutsidePrecise {
        /// The satellite.
        sat: Sat,
        /// The time asked for.
        t: Epoch,
    },
    /// Satellite antenna offsets are applied and none is known for this satellite and its
    /// signals at this time.
    #[error("{sat}: no satellite antenna offset at {t}")]
    NoAntennaOffset {
        /// The satellite.
        sat: Sat,
        /// The time asked for.
        t: Epoch,
    },
    /// A `--signals` value that cannot be used for a constellation.
    #[error("{system}={spec}: {problem}; valid {system} codes: {valid}")]
    SignalRequest {
        /// The constellation letter.
        system: char,
        /// The value as given.
        spec: String,
        /// What is wrong.
        problem: SignalProblem,
        /// The valid pseudorange codes of the constellation by band, for the message.
        valid: String,
    },
    /// The observation file has none of the signals needed for a constellation.
    #[error("no usable {combination} signals for system {system} in the observation header")]
    NoSignals {
        /// The constellation.
        system: char,
        /// The combination asked for.
        combination: &'static str,
    },
    /// The calibration table has no model for a constellation asked for.
    #[error("calibration table has no {combination} model for system {system}")]
    NoModel {
        /// The constellation.
        system: char,
        /// The combination.
        combination: &'static str,
    },
    /// The Hatch time constant is not finite and > 0.
    #[error("invalid setting: smoothing time {smoothing_s} s")]
    Smoothing {
        /// The time constant asked for (s).
        smoothing_s: f64,
    },
    /// A setting of [`crate::engine::EngineConfig`] outside its range
    /// ([`crate::engine::EngineConfig::validate`]).
    #[error("invalid setting: {setting} {value} is not within {valid}")]
    Setting {
        /// The field (`elevation_mask_deg`, `solver.k_h`, ...).
        setting: &'static str,
        /// The value given.
        value: f64,
        /// The range accepted.
        valid: &'static str,
    },
    /// The filter settings (`smooth`) refused.
    #[error("invalid setting: {0}")]
    Filter(smooth::Error),
    /// The model parameters (`stochastic`) refused.
    #[error("invalid setting: {0}")]
    Model(stochastic::Error),

    /// Fewer lines of sight than unknowns.
    #[error("too few satellites: {n} lines of sight for {unknowns} unknowns")]
    TooFewSatellites {
        /// Lines of sight available.
        n: usize,
        /// Unknowns (3 + one clock per constellation).
        unknowns: usize,
    },
    /// The normal matrix cannot be inverted (degenerate geometry).
    #[error("singular geometry")]
    SingularGeometry,
    /// The iteration did not converge.
    #[error("least squares did not converge in {MAX_ITERATIONS} iterations")]
    NotConverged,
    /// An input value is not finite or a σ is not positive.
    #[error("invalid input on line of sight {index}: {what}")]
    InvalidInput {
        /// Which line.
        index: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// Fault-mode protection levels were asked for and the subset without line `index` cannot
    /// be solved: a fault on it could not be bounded.
    #[error(
        "fault mode of line of sight {index} cannot be monitored (its subset has too few lines)"
    )]
    FaultModeUnmonitorable {
        /// The line whose subset is singular.
        index: usize,
    },
    /// The residual test failed and no single exclusion restored consistency.
    #[error("fault detected (test statistic {statistic:.1} > threshold {threshold:.1}), no exclusion passes")]
    FaultNotExcluded {
        /// Weighted sum of squared residuals.
        statistic: f64,
        /// Chi-square threshold.
        threshold: f64,
    },
}
