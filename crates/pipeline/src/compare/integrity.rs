//! The position-domain integrity statistics of one weighting mode's run: availability at alert
//! limits, misleading epochs, Stanford-diagram regions, normalised position errors.

use std::collections::BTreeMap;

use anyhow::{bail, Context};
use serde::Serialize;

use crate::stats::{misleading, percentile, rms, Region};

/// The figures of one weighting mode.
#[derive(Debug, Clone, Serialize)]
pub struct ModeReport {
    /// Observation epochs.
    pub epochs: usize,
    /// Epochs with a solution.
    pub solved: usize,
    /// Horizontal RMS error (m), solved epochs with truth.
    pub h_rms_m: Option<f64>,
    /// Vertical RMS error (m).
    pub v_rms_m: Option<f64>,
    /// 95th percentile horizontal error (m).
    pub h95_m: Option<f64>,
    /// 95th percentile vertical error (m).
    pub v95_m: Option<f64>,
    /// Mean HPL over solved epochs (m); `None` (n/a) without a solved epoch.
    pub hpl_mean_m: Option<f64>,
    /// Mean VPL over solved epochs (m); `None` (n/a) without a solved epoch.
    pub vpl_mean_m: Option<f64>,
    /// Share of all epochs with HPL < HAL and VPL < VAL.
    pub availability: f64,
    /// The same at VAL = 35 m.
    pub availability_val35: f64,
    /// Epochs with horizontal error > HPL.
    pub misleading_h: Option<usize>,
    /// Epochs with vertical error > VPL.
    pub misleading_v: Option<usize>,
    /// Mean lines of sight used per solved epoch; `None` (n/a) without a solved epoch.
    pub sats_mean: Option<f64>,
    /// Availability for VAL = 5, 6, ..., 50 m at the HAL given: `[[val_m, availability], ...]`.
    pub availability_curve: Vec<(f64, f64)>,
    /// Stanford counts at stressing alert limits (issue 20), with truth.
    pub stanford: Vec<StanfordCounts>,
    /// Normalised position error |e|/σ (formal σ of the solution) per axis, with truth.
    pub normalised_error: Option<NormalisedPosition>,
    /// Availability at HAL/VAL over the epochs where every mode has a solution (the epochs where
    /// the elevation mode waits for converged filters left out), and how many were left out.
    pub availability_common: Option<f64>,
    /// Epochs left out of `availability_common`.
    pub epochs_not_common: usize,
}

/// The alert limits (HAL, VAL) of the Stanford counts: where code positioning is stressed and
/// where it is not.
pub const STANFORD_LIMITS_M: [(f64, f64); 2] = [(10.0, 15.0), (40.0, 35.0)];

/// Stanford-diagram counts of one mode at one pair of alert limits, per axis: `unavailable`
/// (no solution, or PL ≥ AL), `nominal` (error ≤ PL < AL), `mi` (PL < error < AL: misleading),
/// `hmi` (PL < AL ≤ error: hazardously misleading).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StanfordCounts {
    /// Horizontal alert limit (m), as an integer number of metres.
    pub hal_m: u32,
    /// Vertical alert limit (m).
    pub val_m: u32,
    /// Horizontal: nominal, MI, HMI, unavailable.
    pub h: [usize; 4],
    /// Vertical: nominal, MI, HMI, unavailable.
    pub v: [usize; 4],
}

/// The axis counts [nominal, mi, hmi, unavailable] of one epoch's error and PL at AL.
pub fn stanford_class(error_m: Option<f64>, pl_m: Option<f64>, al_m: f64) -> usize {
    match (error_m, pl_m) {
        (Some(e), Some(pl)) => Region::ALL
            .iter()
            .position(|r| *r == Region::of(pl, e, al_m))
            .unwrap_or(3),
        _ => 3,
    }
}

/// |error| / formal σ of the solved epochs with truth: RMS and the share beyond 2 and 3 (a
/// Gaussian with an honest σ: 1, 0.0455, 0.0027; the horizontal uses σ_H = sqrt(σ_E² + σ_N²)
/// and |e_H|/σ_H, RMS 1 when honest).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct NormalisedPosition {
    /// Epochs.
    pub n: usize,
    /// RMS of e_H / σ_H.
    pub h_rms: f64,
    /// RMS of e_U / σ_U.
    pub v_rms: f64,
    /// Share with |e_U| / σ_U > 2.
    pub v_over_2: f64,
    /// Share with |e_U| / σ_U > 3.
    pub v_over_3: f64,
}

/// Parses `HAL,VAL`.
pub fn parse_alert_limits(text: &str) -> anyhow::Result<(f64, f64)> {
    let v: Vec<&str> = text.split(',').map(str::trim).collect();
    if v.len() != 2 {
        bail!("--alert-limits: expected HAL,VAL in metres, got {text:?}");
    }
    let hal: f64 = v[0]
        .parse()
        .with_context(|| format!("--alert-limits: cannot read {:?}", v[0]))?;
    let val: f64 = v[1]
        .parse()
        .with_context(|| format!("--alert-limits: cannot read {:?}", v[1]))?;
    if !(hal.is_finite() && hal > 0.0 && val.is_finite() && val > 0.0) {
        bail!("--alert-limits: HAL and VAL must be positive, got {text:?}");
    }
    Ok((hal, val))
}

/// What the report keeps of a solved epoch.
#[derive(Debug, Clone, Copy)]
pub struct Fix {
    /// HPL (m).
    pub hpl_m: f64,
    /// VPL (m).
    pub vpl_m: f64,
    /// Lines of sight used.
    pub used: usize,
    /// Formal σ: horizontal sqrt(σ_E² + σ_N²) (m).
    pub sigma_h_m: f64,
    /// Formal vertical σ (m).
    pub sigma_v_m: f64,
}

/// What the report keeps of an epoch (a few numbers: the runs stream, memory stays small).
#[derive(Debug, Clone, Copy)]
pub struct EpochPoint {
    /// Receive time.
    pub time: obs::Epoch,
    /// The solution, when solved.
    pub fix: Option<Fix>,
    /// Horizontal and |vertical| error against the truth (m), for a solved epoch with truth.
    pub error_hv_m: Option<(f64, f64)>,
}

/// One weighting mode's run, as the report needs it.
pub struct ModeRun {
    /// Every epoch, in time order.
    pub epochs: Vec<EpochPoint>,
    /// The observation header's marker (plot titles).
    pub marker: String,
    /// Whether the run had a truth.
    pub truth: bool,
    /// The run's interval, learnt from the epochs (s).
    pub interval_s: Option<f64>,
    /// The signals per constellation.
    pub signals: Vec<(obs::Constellation, String)>,
    /// What the run said (one line each, for the caller to print).
    pub notes: Vec<String>,
}

/// Share of all epochs of `out` with HPL < `hal` and VPL < `val` (unsolved epochs count as
/// unavailable).
pub fn availability(out: &ModeRun, hal: f64, val: f64) -> f64 {
    let n = out.epochs.len().max(1) as f64;
    let ok = out
        .epochs
        .iter()
        .filter(|r| r.fix.is_some_and(|s| s.hpl_m < hal && s.vpl_m < val))
        .count();
    ok as f64 / n
}

/// The figures of one run.
pub fn mode_report(out: &ModeRun, hal: f64, val: f64) -> ModeReport {
    let solved: Vec<Fix> = out.epochs.iter().filter_map(|r| r.fix).collect();
    // No solved epoch: n/a, not 0 (issue 17).
    let mean = |f: fn(&Fix) -> f64| {
        (!solved.is_empty()).then(|| solved.iter().map(f).sum::<f64>() / solved.len() as f64)
    };
    let with_truth: Vec<((f64, f64), Fix)> = out
        .epochs
        .iter()
        .filter_map(|r| Some((r.error_hv_m?, r.fix?)))
        .collect();
    let truth = out.truth;
    let h: Vec<f64> = with_truth.iter().map(|((h, _), _)| *h).collect();
    let v: Vec<f64> = with_truth.iter().map(|((_, v), _)| *v).collect();
    let mis_h = with_truth
        .iter()
        .filter(|((h, _), s)| misleading(*h, s.hpl_m))
        .count();
    let mis_v = with_truth
        .iter()
        .filter(|((_, v), s)| misleading(*v, s.vpl_m))
        .count();
    ModeReport {
        epochs: out.epochs.len(),
        solved: solved.len(),
        // No solved epoch against the truth: n/a, not 0 (issue 17).
        h_rms_m: (truth && !h.is_empty()).then(|| rms(&h)),
        v_rms_m: (truth && !v.is_empty()).then(|| rms(&v)),
        h95_m: (truth && !h.is_empty()).then(|| percentile(&h, 95.0)),
        v95_m: (truth && !v.is_empty()).then(|| percentile(&v, 95.0)),
        hpl_mean_m: mean(|s| s.hpl_m),
        vpl_mean_m: mean(|s| s.vpl_m),
        availability: availability(out, hal, val),
        availability_val35: availability(out, hal, 35.0),
        misleading_h: truth.then_some(mis_h),
        misleading_v: truth.then_some(mis_v),
        sats_mean: mean(|s| s.used as f64),
        availability_curve: (5..=50)
            .map(|val| (f64::from(val), availability(out, hal, f64::from(val))))
            .collect(),
        stanford: if truth {
            STANFORD_LIMITS_M
                .iter()
                .map(|&(al_h, al_v)| {
                    let mut c = StanfordCounts {
                        hal_m: al_h as u32,
                        val_m: al_v as u32,
                        ..StanfordCounts::default()
                    };
                    for r in &out.epochs {
                        let (e_h, e_v) = r.error_hv_m.unzip();
                        c.h[stanford_class(e_h, r.fix.map(|f| f.hpl_m), al_h)] += 1;
                        c.v[stanford_class(e_v, r.fix.map(|f| f.vpl_m), al_v)] += 1;
                    }
                    c
                })
                .collect()
        } else {
            Vec::new()
        },
        normalised_error: normalised_position(&with_truth),
        availability_common: None,
        epochs_not_common: 0,
    }
}

/// [`NormalisedPosition`] of the (horizontal, vertical) errors and fixes of the solved epochs
/// with truth; `None` without a finite ratio.
pub fn normalised_position(with_truth: &[((f64, f64), Fix)]) -> Option<NormalisedPosition> {
    let q: Vec<(f64, f64)> = with_truth
        .iter()
        .filter(|(_, f)| f.sigma_h_m > 0.0 && f.sigma_v_m > 0.0)
        .map(|((h, v), f)| (h / f.sigma_h_m, v / f.sigma_v_m))
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .collect();
    if q.is_empty() {
        return None;
    }
    let n = q.len() as f64;
    let h: Vec<f64> = q.iter().map(|x| x.0).collect();
    let v: Vec<f64> = q.iter().map(|x| x.1).collect();
    Some(NormalisedPosition {
        n: q.len(),
        h_rms: rms(&h),
        v_rms: rms(&v),
        v_over_2: v.iter().filter(|&&x| x > 2.0).count() as f64 / n,
        v_over_3: v.iter().filter(|&&x| x > 3.0).count() as f64 / n,
    })
}

/// Availability of every mode over the epochs where all modes solved; fills
/// `availability_common` and `epochs_not_common`.
pub fn common_availability<'a>(
    reports: &mut BTreeMap<&'a str, ModeReport>,
    runs: &[(&'a str, ModeRun)],
    hal: f64,
    val: f64,
) {
    let n = runs.iter().map(|(_, r)| r.epochs.len()).min().unwrap_or(0);
    let common: Vec<usize> = (0..n)
        .filter(|&i| runs.iter().all(|(_, r)| r.epochs[i].fix.is_some()))
        .collect();
    for (name, run) in runs {
        let Some(rep) = reports.get_mut(name) else {
            continue;
        };
        rep.epochs_not_common = run.epochs.len() - common.len();
        rep.availability_common = (!common.is_empty()).then(|| {
            common
                .iter()
                .filter(|&&i| {
                    run.epochs[i]
                        .fix
                        .is_some_and(|f| f.hpl_m < hal && f.vpl_m < val)
                })
                .count() as f64
                / common.len() as f64
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix(hpl_m: f64, vpl_m: f64) -> Fix {
        Fix {
            hpl_m,
            vpl_m,
            used: 6,
            sigma_h_m: 1.0,
            sigma_v_m: 2.0,
        }
    }

    fn epoch(s: i64, fix: Option<Fix>, error_hv_m: Option<(f64, f64)>) -> EpochPoint {
        EpochPoint {
            time: obs::Epoch::from_week_ns_native(2300, s * 1_000_000_000, obs::TimeSystem::Gpst),
            fix,
            error_hv_m,
        }
    }

    fn run(epochs: Vec<EpochPoint>) -> ModeRun {
        ModeRun {
            epochs,
            marker: String::new(),
            truth: true,
            interval_s: Some(1.0),
            signals: Vec::new(),
            notes: Vec::new(),
        }
    }

    #[test]
    fn stanford_regions_of_constructed_epochs() {
        // AL 10 m: error ≤ PL < AL nominal; PL < error < AL misleading; PL < AL ≤ error
        // hazardously misleading; PL ≥ AL or no solution unavailable.
        assert_eq!(stanford_class(Some(3.0), Some(5.0), 10.0), 0);
        assert_eq!(stanford_class(Some(5.0), Some(5.0), 10.0), 0);
        assert_eq!(stanford_class(Some(7.0), Some(5.0), 10.0), 1);
        assert_eq!(stanford_class(Some(10.0), Some(5.0), 10.0), 2);
        assert_eq!(stanford_class(Some(1.0), Some(10.0), 10.0), 3);
        assert_eq!(stanford_class(None, Some(5.0), 10.0), 3);
        assert_eq!(stanford_class(Some(1.0), None, 10.0), 3);
    }

    #[test]
    fn availability_misleading_and_normalised_errors_of_a_constructed_run() {
        // Four epochs: one unsolved, one with HPL above the HAL, two available; one of those
        // misleading in both axes (error above PL).
        let r = run(vec![
            epoch(0, None, None),
            epoch(1, Some(fix(50.0, 20.0)), Some((3.0, 4.0))),
            epoch(2, Some(fix(20.0, 20.0)), Some((1.0, 2.0))),
            epoch(3, Some(fix(20.0, 20.0)), Some((25.0, 30.0))),
        ]);
        assert_eq!(availability(&r, 40.0, 50.0), 0.5);
        assert_eq!(availability(&r, 60.0, 50.0), 0.75);
        assert_eq!(availability(&r, 60.0, 10.0), 0.0);
        let m = mode_report(&r, 40.0, 50.0);
        assert_eq!((m.epochs, m.solved), (4, 3));
        assert_eq!((m.misleading_h, m.misleading_v), (Some(1), Some(1)));
        assert_eq!(m.hpl_mean_m, Some(30.0));
        // At 40/35 m the third solved epoch is misleading (20 < 25 < 40, 20 < 30 < 35); the
        // unsolved epoch and, horizontally, the one with HPL 50 m are unavailable.
        let c = m
            .stanford
            .iter()
            .find(|c| c.hal_m == 40)
            .expect("40 m counts");
        assert_eq!(c.h, [1, 1, 0, 2]);
        assert_eq!(c.v, [2, 1, 0, 1]);
        // |e|/σ with σ_H = 1, σ_V = 2: h = 3, 1, 25; v = 2, 1, 15.
        let n = m.normalised_error.expect("normalised errors");
        assert_eq!(n.n, 3);
        assert!((n.h_rms - ((9.0 + 1.0 + 625.0) / 3.0_f64).sqrt()).abs() < 1e-12);
        assert!((n.v_rms - ((4.0 + 1.0 + 225.0) / 3.0_f64).sqrt()).abs() < 1e-12);
        assert!((n.v_over_2 - 1.0 / 3.0).abs() < 1e-12);
        assert!((n.v_over_3 - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn no_solved_epoch_gives_no_figure_not_zero() {
        let m = mode_report(&run(vec![epoch(0, None, None)]), 40.0, 50.0);
        assert_eq!(m.availability, 0.0);
        assert_eq!((m.h_rms_m, m.hpl_mean_m, m.sats_mean), (None, None, None));
        assert!(m.normalised_error.is_none());
    }
}
