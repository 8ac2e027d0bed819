//! The Hatch filter recursion (ALGORITHM.md §1), one line of sight, no slip logic.

use crate::error::{positive, Error};

/// Default smoothing time constant T (s): the paper's and the usual 100 s.
pub const DEFAULT_SMOOTHING_S: f64 = 100.0;

/// Configuration of the Hatch recursion.
///
/// Invariants (checked by [`HatchConfig::new`]): T finite and > 0, the nominal interval (when
/// given) finite and > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HatchConfig {
    smoothing_s: f64,
    nominal_dt_s: Option<f64>,
}

impl Default for HatchConfig {
    /// T = 100 s, nominal interval taken from the data.
    fn default() -> Self {
        HatchConfig {
            smoothing_s: DEFAULT_SMOOTHING_S,
            nominal_dt_s: None,
        }
    }
}

impl HatchConfig {
    /// Time constant `smoothing_s` (T) and the nominal epoch interval: `None` takes it from the
    /// data (the smallest spacing the filter has seen), `Some(dt)` fixes it.
    pub fn new(smoothing_s: f64, nominal_dt_s: Option<f64>) -> Result<Self, Error> {
        positive("smoothing_s", smoothing_s)?;
        if let Some(dt) = nominal_dt_s {
            positive("nominal_dt_s", dt)?;
        }
        Ok(HatchConfig {
            smoothing_s,
            nominal_dt_s,
        })
    }
    /// Time constant T (s).
    pub fn smoothing_s(&self) -> f64 {
        self.smoothing_s
    }
    /// The fixed nominal interval (s), `None` when taken from the data.
    pub fn nominal_dt_s(&self) -> Option<f64> {
        self.nominal_dt_s
    }
}

// The Hatch weight's one home is `stochastic` (the calibration's recursions use it too).
pub use stochastic::hatch_weight;

/// Nanoseconds to seconds without a division, exact for whole seconds (the integer split is a
/// multiply by a constant; the fraction part carries at most one rounding).
#[inline]
pub(crate) fn ns_to_s(ns: i64) -> f64 {
    const NS_PER_S: i64 = 1_000_000_000;
    (ns / NS_PER_S) as f64 + (ns % NS_PER_S) as f64 * 1e-9
}

/// One step of the Hatch recursion: what the filter produced.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HatchStep {
    /// Smoothed range R̂_k (m).
    pub range_m: f64,
    /// Epochs since the reset, k = 1 at the reset.
    pub k: u32,
    /// Weight w_k of the code at this epoch.
    pub weight: f64,
    /// Time since the previous epoch (s); 0 at a reset.
    pub dt_s: f64,
}

/// Hatch filter of one line of sight: `R̂_k = w_k R_k + (1 - w_k)(R̂_{k-1} + Φ_k - Φ_{k-1})`.
///
/// Time enters as integer nanoseconds of any continuous scale; spacing is not assumed constant.
/// `k` counts updates since the reset. The weight uses the *nominal* interval,
/// `w_k = max(1/k, dt_nom/T)`, also after a gap that did not reset the filter: the carrier
/// bridges the gap exactly, so there is no reason to trust the code more after it, and the time
/// constant in epochs, T/dt_nom, stays the same. (The propagator still decorrelates the
/// Gauss-Markov state over the actual gap.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HatchFilter {
    config: HatchConfig,
    /// Nominal interval in use (s): fixed, or the smallest spacing seen (∞ before the first).
    nominal_dt_s: f64,
    range_m: f64,
    phase_m: f64,
    k: u32,
    t_reset_ns: i64,
    t_prev_ns: i64,
    started: bool,
}

impl HatchFilter {
    /// A filter that has not seen any epoch yet.
    pub fn new(config: HatchConfig) -> Self {
        HatchFilter {
            config,
            nominal_dt_s: config.nominal_dt_s.unwrap_or(f64::INFINITY),
            range_m: 0.0,
            phase_m: 0.0,
            k: 0,
            t_reset_ns: 0,
            t_prev_ns: 0,
            started: false,
        }
    }

    /// The configuration.
    pub fn config(&self) -> HatchConfig {
        self.config
    }

    /// Whether the filter holds a state to continue from.
    pub fn is_started(&self) -> bool {
        self.started
    }

    /// Epochs since the reset (1 at the reset, 0 before the first epoch).
    pub fn k(&self) -> u32 {
        self.k
    }

    /// Latest smoothed range (m).
    pub fn range_m(&self) -> f64 {
        self.range_m
    }

    /// Time of the latest update (ns).
    pub fn last_time_ns(&self) -> i64 {
        self.t_prev_ns
    }

    /// Time of the latest reset (ns).
    pub fn reset_time_ns(&self) -> i64 {
        self.t_reset_ns
    }

    /// The nominal interval in use (s); `None` before the data gave one.
    pub fn nominal_dt_s(&self) -> Option<f64> {
        self.nominal_dt_s.is_finite().then_some(self.nominal_dt_s)
    }

    /// Forgets the state: the next update must be [`HatchFilter::restart`].
    pub fn stop(&mut self) {
        self.started = false;
        self.k = 0;
    }

    /// Reset at time `t_ns`: R̂ = R, k = 1.
    #[inline(always)]
    pub fn restart(&mut self, t_ns: i64, code_m: f64, phase_m: f64) -> HatchStep {
        if self.started && self.config.nominal_dt_s.is_none() && t_ns > self.t_prev_ns {
            self.learn_interval(t_ns);
        }
        self.range_m = code_m;
        self.phase_m = phase_m;
        self.k = 1;
        self.t_reset_ns = t_ns;
        self.t_prev_ns = t_ns;
        self.started = true;
        HatchStep {
            range_m: code_m,
            k: 1,
            weight: 1.0,
            dt_s: 0.0,
        }
    }

    /// R̂_{k-1} + Φ_k - Φ_{k-1}: the range the carrier predicts at this epoch (m).
    #[inline(always)]
    pub fn predict_m(&self, phase_m: f64) -> f64 {
        self.range_m + (phase_m - self.phase_m)
    }

    /// Continues the recursion at `t_ns` (after [`HatchFilter::restart`]; a stopped filter
    /// restarts instead). Errors when `t_ns` does not follow the previous epoch.
    #[inline]
    pub fn step(&mut self, t_ns: i64, code_m: f64, phase_m: f64) -> Result<HatchStep, Error> {
        if !self.started {
            return Ok(self.restart(t_ns, code_m, phase_m));
        }
        if t_ns <= self.t_prev_ns {
            return Err(Error::TimeNotIncreasing {
                previous_ns: self.t_prev_ns,
                t_ns,
            });
        }
        Ok(self.step_unchecked(t_ns, code_m, phase_m))
    }

    /// [`HatchFilter::step`] for a started filter and a checked, later `t_ns`.
    #[inline(always)]
    pub(crate) fn step_unchecked(&mut self, t_ns: i64, code_m: f64, phase_m: f64) -> HatchStep {
        let dt_s = self.learn_interval(t_ns);
        let k = self.k.saturating_add(1);
        let w = hatch_weight(k, self.nominal_dt_s, self.config.smoothing_s);
        self.range_m = w * code_m + (1.0 - w) * self.predict_m(phase_m);
        self.phase_m = phase_m;
        self.k = k;
        self.t_prev_ns = t_ns;
        HatchStep {
            range_m: self.range_m,
            k,
            weight: w,
            dt_s,
        }
    }

    /// Spacing since the previous epoch (s); updates the nominal interval when it is learnt.
    #[inline(always)]
    fn learn_interval(&mut self, t_ns: i64) -> f64 {
        let dt_s = ns_to_s(t_ns.saturating_sub(self.t_prev_ns));
        if self.config.nominal_dt_s.is_none() && dt_s < self.nominal_dt_s {
            self.nominal_dt_s = dt_s;
        }
        dt_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NS: i64 = 1_000_000_000;

    #[test]
    fn gap_keeps_nominal_weight_and_counts_epochs() {
        let mut f = HatchFilter::new(HatchConfig::default());
        f.restart(0, 10.0, 0.0);
        for i in 1..200i64 {
            f.step(i * NS, 10.0, 0.0).expect("increasing time");
        }
        assert_eq!(f.nominal_dt_s(), Some(1.0));
        // 30 s gap: w stays at dt_nom/T, k counts the update.
        let s = f.step(229 * NS, 10.0, 0.0).expect("increasing time");
        assert_eq!(s.k, 201);
        assert_eq!(s.weight, 0.01);
        assert!((s.dt_s - 30.0).abs() < 1e-12);
        assert!(f.step(229 * NS, 10.0, 0.0).is_err());
    }
}
