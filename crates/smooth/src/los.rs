//! One line of sight: Hatch filter + reset rules + error propagator.

use stochastic::ErrorModel;

use crate::combination::FrequencyPair;
use crate::detect::{LliRule, ResetReason, SlipConfig, SlipDetector};
use crate::error::Error;
use crate::hatch::{ns_to_s, HatchConfig, HatchFilter};
use crate::propagator::{Form, Propagator};

/// Which code and phase the filter smooths (ALGORITHM.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Variant {
    /// R = P1, Φ = L1. Code-carrier divergence (2× the ionospheric rate) biases R̂.
    #[default]
    SingleFrequency,
    /// R = P1, Φ = L1 + 2(L1 - L2)/(γ - 1): no divergence, single-frequency code noise.
    DivergenceFree,
    /// R = P_IF, Φ = L_IF: no ionosphere, noise ×≈3.
    IonoFree,
}

impl Variant {
    fn name(self) -> &'static str {
        match self {
            Variant::SingleFrequency => "single-frequency",
            Variant::DivergenceFree => "divergence-free",
            Variant::IonoFree => "iono-free",
        }
    }
}

/// Configuration of a [`LineOfSight`]. `Default`: single frequency without a frequency pair,
/// T = 100 s with the interval from the data, the [`SlipConfig`] defaults, simplified form,
/// σ_Φ = 0. `#[non_exhaustive]`: start from `SmootherConfig::default()` and assign the fields
/// to change.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct SmootherConfig {
    /// The filter variant.
    pub variant: Variant,
    /// Frequencies of the two signals: required by the divergence-free and iono-free variants,
    /// optional for single frequency (then only used by the geometry-free and MW slip tests).
    pub pair: Option<FrequencyPair>,
    /// Hatch time constant and nominal interval.
    pub hatch: HatchConfig,
    /// Reset thresholds.
    pub slips: SlipConfig,
    /// Propagator form.
    pub form: Form,
    /// White carrier noise σ_Φ of the smoothed *phase combination* (m), used by the exact form.
    pub sigma_phase_m: f64,
}

/// Observables of one line of sight at one epoch, all in metres (phase = cycles × wavelength).
/// `None` marks an absent observable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Code on the first frequency P1 (m).
    pub code1_m: f64,
    /// Code on the second frequency P2 (m).
    pub code2_m: Option<f64>,
    /// Carrier phase on the first frequency L1 (m).
    pub phase1_m: Option<f64>,
    /// Carrier phase on the second frequency L2 (m).
    pub phase2_m: Option<f64>,
    /// Loss-of-lock indicator set on any phase used.
    pub lli: bool,
}

impl Observation {
    /// Single-frequency code and phase.
    pub fn single(code1_m: f64, phase1_m: f64) -> Self {
        Observation {
            code1_m,
            code2_m: None,
            phase1_m: Some(phase1_m),
            phase2_m: None,
            lli: false,
        }
    }
    /// Dual-frequency codes and phases.
    pub fn dual(code1_m: f64, code2_m: f64, phase1_m: f64, phase2_m: f64) -> Self {
        Observation {
            code1_m,
            code2_m: Some(code2_m),
            phase1_m: Some(phase1_m),
            phase2_m: Some(phase2_m),
            lli: false,
        }
    }
    /// The same with the loss-of-lock indicator set.
    pub fn with_lli(mut self) -> Self {
        self.lli = true;
        self
    }
}

/// What the filter gives at one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Smoothed {
    /// Smoothed range R̂_k (m) of the variant's code (P1 or P_IF).
    pub range_m: f64,
    /// Epochs since the reset (k = 1 at the reset).
    pub k: u32,
    /// Time since the reset (s).
    pub since_reset_s: f64,
    /// Propagated σ of R̂_k (m), noise floor included.
    pub sigma_m: f64,
    /// `Some` when this epoch restarted the filter.
    pub reset: Option<ResetReason>,
    /// The loss-of-lock flag was set, repeated from the previous epoch, and the slip tests saw
    /// no jump: the filter continued ([`LliRule::FirstOfRun`]).
    pub lli_overruled: bool,
}

/// Hatch filter, reset rules and error propagator of one line of sight (satellite, signal pair).
///
/// Each update takes the epoch time (ns, any continuous scale), the observables, the elevation
/// and an error model; the model is evaluated at the current elevation every epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineOfSight {
    config: SmootherConfig,
    filter: HatchFilter,
    detector: SlipDetector,
    propagator: Propagator,
    /// Time of the latest accepted update (ns), phase or not.
    t_prev_ns: Option<i64>,
    /// [`SlipConfig::max_gap_s`] in ns (the gap test stays in integers).
    max_gap_ns: i64,
    /// Reset requested by the caller for the next epoch.
    requested: bool,
    /// Time and reason of the latest reset.
    last_reset: Option<(i64, ResetReason)>,
    /// The previous update's loss-of-lock flag.
    prev_lli: bool,
}

impl LineOfSight {
    /// Validates the configuration.
    pub fn new(config: SmootherConfig) -> Result<Self, Error> {
        config.slips.validate()?;
        if config.pair.is_none() && config.variant != Variant::SingleFrequency {
            return Err(Error::MissingFrequencyPair {
                variant: config.variant.name(),
            });
        }
        Ok(LineOfSight {
            config,
            filter: HatchFilter::new(config.hatch),
            detector: SlipDetector::default(),
            propagator: Propagator::new(config.form, config.sigma_phase_m)?,
            t_prev_ns: None,
            max_gap_ns: (config.slips.max_gap_s * 1e9).min(i64::MAX as f64) as i64,
            requested: false,
            last_reset: None,
            prev_lli: false,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SmootherConfig {
        &self.config
    }

    /// The propagator (its state covariance, for inspection).
    pub fn propagator(&self) -> &Propagator {
        &self.propagator
    }

    /// Time (ns) and reason of the latest reset, `None` before the first epoch.
    pub fn last_reset(&self) -> Option<(i64, ResetReason)> {
        self.last_reset
    }

    /// Makes the next update a reset with [`ResetReason::Requested`] (unless it resets anyway).
    pub fn request_reset(&mut self) {
        self.requested = true;
    }

    /// Filters one epoch. Errors (state unchanged): non-finite observables, a code the variant
    /// needs is absent, time not after the previous update.
    #[inline]
    pub fn update<M: ErrorModel + ?Sized>(
        &mut self,
        t_ns: i64,
        obs: &Observation,
        elevation_rad: f64,
        model: &M,
    ) -> Result<Smoothed, Error> {
        let (code_m, phase_m, gf_m, mw_m) = self.combine(obs)?;
        let gap_ns = match self.t_prev_ns {
            Some(prev) if t_ns <= prev => {
                return Err(Error::TimeNotIncreasing {
                    previous_ns: prev,
                    t_ns,
                })
            }
            Some(prev) => t_ns.saturating_sub(prev),
            None => 0,
        };
        let params = model.params_at(elevation_rad);
        self.t_prev_ns = Some(t_ns);
        let repeated_flag = obs.lli && self.prev_lli;
        self.prev_lli = obs.lli;

        let Some(phase_m) = phase_m else {
            // No carrier: the raw code, a reset, and nothing to continue from next epoch.
            self.filter.stop();
            self.requested = false;
            let var = self.propagator.restart(&params);
            self.last_reset = Some((t_ns, ResetReason::MissingPhase));
            return Ok(Smoothed {
                range_m: code_m,
                k: 1,
                since_reset_s: 0.0,
                sigma_m: var.sqrt(),
                reset: Some(ResetReason::MissingPhase),
                lli_overruled: false,
            });
        };

        let slips = &self.config.slips;
        // A flag stands unless it repeats the previous epoch's and both slip tests can judge it.
        let flag_stands = obs.lli
            && (slips.lli == LliRule::EveryFlag
                || !repeated_flag
                || gf_m.is_none()
                || mw_m.is_none());
        let reason = if !self.filter.is_started() {
            Some(ResetReason::Start)
        } else if self.requested {
            Some(ResetReason::Requested)
        } else if flag_stands {
            Some(ResetReason::LossOfLock)
        } else if gap_ns > self.max_gap_ns {
            Some(ResetReason::Gap {
                gap_s: gap_ns as f64 / 1e9,
            })
        } else if let Some(r) = self.detector.test(slips, t_ns, gf_m, mw_m, obs.lli) {
            Some(r)
        } else {
            let jump_m = (code_m - self.filter.predict_m(phase_m)).abs();
            (jump_m > slips.cmc_threshold_m).then_some(ResetReason::CodeCarrier { jump_m })
        };
        self.requested = false;

        let (step, var) = if let Some(r) = reason {
            self.last_reset = Some((t_ns, r));
            self.detector.restart(t_ns, gf_m, mw_m);
            let step = self.filter.restart(t_ns, code_m, phase_m);
            (step, self.propagator.restart(&params))
        } else {
            self.detector.push(t_ns, gf_m, mw_m);
            // Started, and t_ns checked against the previous update above.
            let step = self.filter.step_unchecked(t_ns, code_m, phase_m);
            let var = self.propagator.advance(step.weight, step.dt_s, &params);
            (step, var)
        };
        Ok(Smoothed {
            range_m: step.range_m,
            k: step.k,
            since_reset_s: ns_to_s(t_ns.saturating_sub(self.filter.reset_time_ns())),
            sigma_m: var.sqrt(),
            reset: reason,
            lli_overruled: obs.lli && reason.is_none(),
        })
    }

    /// The variant's code, phase (None when a needed phase is absent), geometry-free phase and
    /// MW value (None when not available).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn combine(
        &self,
        obs: &Observation,
    ) -> Result<(f64, Option<f64>, Option<f64>, Option<f64>), Error> {
        finite("code1_m", Some(obs.code1_m))?;
        finite("code2_m", obs.code2_m)?;
        finite("phase1_m", obs.phase1_m)?;
        finite("phase2_m", obs.phase2_m)?;
        let (gf, mw) = match (self.config.pair, obs.phase1_m, obs.phase2_m) {
            (Some(pair), Some(l1), Some(l2)) => (
                Some(pair.geometry_free(l1, l2)),
                obs.code2_m
                    .map(|p2| pair.melbourne_wubbena(obs.code1_m, p2, l1, l2)),
            ),
            _ => (None, None),
        };
        let both = obs.phase1_m.zip(obs.phase2_m);
        let out = match (self.config.variant, self.config.pair) {
            (Variant::SingleFrequency, _) => (obs.code1_m, obs.phase1_m, gf, mw),
            (Variant::DivergenceFree, Some(pair)) => (
                obs.code1_m,
                both.map(|(l1, l2)| pair.divergence_free_phase(l1, l2)),
                gf,
                mw,
            ),
            (Variant::IonoFree, Some(pair)) => {
                let p2 = obs
                    .code2_m
                    .ok_or(Error::MissingObservable { what: "code2_m" })?;
                (
                    pair.iono_free(obs.code1_m, p2),
                    both.map(|(l1, l2)| pair.iono_free(l1, l2)),
                    gf,
                    mw,
                )
            }
            (variant, None) => {
                return Err(Error::MissingFrequencyPair {
                    variant: variant.name(),
                })
            }
        };
        Ok(out)
    }
}

#[inline(always)]
fn finite(what: &'static str, value: Option<f64>) -> Result<(), Error> {
    match value {
        Some(v) if !v.is_finite() => Err(Error::NonFinite { what, value: v }),
        _ => Ok(()),
    }
}
