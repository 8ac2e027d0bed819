//! The epoch interval of an observation file, learnt from its epochs (issue 17).
//!
//! `INTERVAL` is an optional header line and is sometimes wrong; the Hatch weight floor dt/T,
//! the elevation-only convergence test and the calibration's white/Gauss-Markov split all
//! depend on the true sampling. [`IntervalLearner`] takes the times of the first observation
//! epochs and gives the most frequent positive spacing (ties: the shorter): gaps, a repeated
//! or an out-of-order epoch do not move it. [`nominal_interval`] decides between what the
//! epochs and the header say, and words the warning when they disagree. Every command that
//! needs an interval goes through these two.
//!
//! ```
//! use obs::interval::{nominal_interval, IntervalLearner};
//! let t0 = obs::Epoch::from_ns(0, obs::TimeSystem::Gpst);
//! let mut learner = IntervalLearner::new();
//! for k in [0, 30, 60, 150, 180, 210] {
//!     learner.push(t0.add_ns(k * 1_000_000_000));
//! }
//! assert_eq!(learner.interval_ns(), Some(30_000_000_000));
//! let n = nominal_interval(Some(300.0), learner.interval_ns());
//! assert_eq!(n.interval_s, Some(30.0));
//! assert!(n.warning.is_some());
//! ```

use std::collections::BTreeMap;

use crate::time::Epoch;

/// Spacings [`IntervalLearner`] looks at: enough that a few gaps cannot outvote the sampling,
/// few enough that a streaming reader holds the epochs back for a moment only.
pub const LEARN_SPACINGS: usize = 32;

/// Relative difference between the header's INTERVAL and the epochs' spacing that is reported
/// (a header rounded to the millisecond is not).
const AGREE_REL: f64 = 1e-3;

/// Learns the nominal spacing from epoch times given in file order.
#[derive(Debug, Clone, Default)]
pub struct IntervalLearner {
    last: Option<Epoch>,
    counts: BTreeMap<i64, u32>,
    spacings: usize,
}

impl IntervalLearner {
    /// A learner that has seen no epoch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes the next observation epoch's time. Non-increasing times count for nothing (the
    /// spacing after them is measured from the latest time).
    pub fn push(&mut self, t: Epoch) {
        let dt = self.last.map(|last| t.ns_since(last));
        if let Some(dt) = dt.filter(|&dt| dt > 0) {
            *self.counts.entry(dt).or_default() += 1;
            self.spacings += 1;
        }
        if dt.map_or(true, |dt| dt > 0) {
            self.last = Some(t);
        }
    }

    /// Whether [`LEARN_SPACINGS`] spacings have been seen (more would not change the answer
    /// of a regular file).
    pub fn is_settled(&self) -> bool {
        self.spacings >= LEARN_SPACINGS
    }

    /// The most frequent positive spacing (ns; ties go to the shorter), `None` before two
    /// increasing epochs.
    pub fn interval_ns(&self) -> Option<i64> {
        most_frequent_spacing_ns(self.counts.iter().map(|(&dt, &n)| (dt, n)))
    }
}

/// The most frequent positive spacing (ns) of `(spacing_ns, count)` pairs, ties to the shorter:
/// the one rule for an epoch interval from the epochs (the learner's, and a whole file's
/// spacing counts). `None` when no spacing is positive.
pub fn most_frequent_spacing_ns<N: Ord>(counts: impl IntoIterator<Item = (i64, N)>) -> Option<i64> {
    counts
        .into_iter()
        .filter(|(dt, _)| *dt > 0)
        .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
        .map(|(dt, _)| dt)
}

/// The interval of a run before its epochs tell: `given_s` (a setting of the caller) when
/// finite and > 0, else the header's INTERVAL when it is.
pub fn interval_before_epochs_s(given_s: Option<f64>, header_s: Option<f64>) -> Option<f64> {
    given_s
        .filter(|v| v.is_finite() && *v > 0.0)
        .or(nominal_interval(header_s, None).interval_s)
}

/// The interval a run uses, and what to tell the user about it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct NominalInterval {
    /// The interval (s): the epochs' spacing, else the header's; `None` when neither tells
    /// (a file of one epoch).
    pub interval_s: Option<f64>,
    /// Set when the header's INTERVAL differs from the epochs' spacing (the epochs win).
    pub warning: Option<String>,
}

/// Decides the interval from the header's `INTERVAL` (s, if any) and the epochs' spacing (ns,
/// from [`IntervalLearner::interval_ns`]): the epochs when they tell, else the header.
pub fn nominal_interval(header_s: Option<f64>, epochs_ns: Option<i64>) -> NominalInterval {
    let header_s = header_s.filter(|v| v.is_finite() && *v > 0.0);
    match epochs_ns.filter(|&ns| ns > 0) {
        Some(ns) => {
            let data_s = ns as f64 / 1e9;
            let warning = header_s
                .filter(|h| (h - data_s).abs() > AGREE_REL * data_s)
                .map(|h| {
                    format!(
                        "the header's INTERVAL {h} s disagrees with the epochs, spaced {data_s} s: \
                         {data_s} s is used"
                    )
                });
            NominalInterval {
                interval_s: Some(data_s),
                warning,
            }
        }
        None => NominalInterval {
            interval_s: header_s,
            warning: None,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    #[test]
    fn most_frequent_spacing_ties_to_the_shorter_and_skips_non_positive() {
        assert_eq!(
            most_frequent_spacing_ns([(30, 5u32), (1, 5), (0, 9), (-1, 9)]),
            Some(1)
        );
        assert_eq!(most_frequent_spacing_ns([(30, 6u64), (1, 5)]), Some(30));
        assert_eq!(most_frequent_spacing_ns([(0, 6u64), (-30, 5)]), None);
    }

    #[test]
    fn interval_before_epochs_takes_a_valid_setting_else_the_header() {
        assert_eq!(interval_before_epochs_s(Some(5.0), Some(30.0)), Some(5.0));
        assert_eq!(interval_before_epochs_s(Some(0.0), Some(30.0)), Some(30.0));
        assert_eq!(interval_before_epochs_s(Some(f64::NAN), Some(-1.0)), None);
        assert_eq!(interval_before_epochs_s(None, None), None);
    }

    fn learnt(times_s: &[i64]) -> Option<i64> {
        let mut l = IntervalLearner::new();
        for &t in times_s {
            l.push(Epoch::from_ns(t * S, crate::TimeSystem::Gpst));
        }
        l.interval_ns()
    }

    #[test]
    fn the_most_frequent_spacing_wins_over_gaps_repeats_and_disorder() {
        assert_eq!(learnt(&[]), None);
        assert_eq!(learnt(&[5]), None);
        assert_eq!(learnt(&[0, 30]), Some(30 * S));
        // Gaps of 60 and 90 s, a repeated epoch, one earlier than the previous.
        assert_eq!(
            learnt(&[0, 30, 60, 120, 150, 150, 180, 90, 210, 300, 330]),
            Some(30 * S)
        );
        // A tie goes to the shorter spacing.
        assert_eq!(learnt(&[0, 1, 3]), Some(S));
    }

    #[test]
    fn the_epochs_win_over_the_header() {
        let n = nominal_interval(None, Some(30 * S));
        assert_eq!((n.interval_s, n.warning), (Some(30.0), None));
        let n = nominal_interval(Some(30.0), Some(30 * S));
        assert_eq!((n.interval_s, n.warning), (Some(30.0), None));
        let n = nominal_interval(Some(300.0), Some(30 * S));
        assert_eq!(n.interval_s, Some(30.0));
        assert!(n.warning.expect("disagreement").contains("300 s"));
        // One epoch: the header, or nothing.
        assert_eq!(nominal_interval(Some(1.0), None).interval_s, Some(1.0));
        assert_eq!(nominal_interval(None, None).interval_s, None);
        assert_eq!(nominal_interval(Some(f64::NAN), None).interval_s, None);
    }
}
