//! Calibration of the error model from raw code-minus-carrier (ALGORITHM.md §4): pure
//! functions and an accumulator that pools arcs from many files into one table.

use std::collections::BTreeMap;

use crate::error::ArcProblem;
use crate::fit::{fit_exponential, FitBounds};
use crate::hatch::hatch_weight;
use crate::table::{AcfPoint, CalibratedModel, CalibrationBin, CalibrationTable, ModelKey};
use crate::{Error, ModelParams};

/// One raw code-minus-carrier sample of a line of sight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CmcSample {
    /// Epoch (ns on any continuous scale, e.g. GPS time since an origin).
    pub t_ns: i64,
    /// Code minus carrier (m), e.g. P_IF - L_IF.
    pub cmc_m: f64,
    /// Satellite elevation (rad).
    pub elevation_rad: f64,
}

/// One converged smoothed code-minus-carrier sample for the direct calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothedSample {
    /// Satellite elevation (rad).
    pub elevation_rad: f64,
    /// Smoothed code minus carrier with the arc's raw mean removed (m).
    pub cmc_m: f64,
}

/// Split a line of sight's samples into uninterrupted arcs: a new arc starts at every sample
/// with `resets[i]` set (the Hatch filter's reset: loss of lock, slip, missing phase) and,
/// with `max_gap_s`, after every gap longer than that. `resets` shorter than `samples`
/// counts as false for the rest.
pub fn split_arcs<'a>(
    samples: &'a [CmcSample],
    resets: &[bool],
    max_gap_s: Option<f64>,
) -> Vec<&'a [CmcSample]> {
    let max_gap_ns = max_gap_s.map(|s| (s * 1e9).round() as i64);
    let mut arcs = Vec::new();
    let mut start = 0;
    for i in 1..samples.len() {
        let reset = resets.get(i).copied().unwrap_or(false);
        let gap =
            max_gap_ns.is_some_and(|g| samples[i].t_ns.saturating_sub(samples[i - 1].t_ns) > g);
        if reset || gap {
            arcs.push(&samples[start..i]);
            start = i;
        }
    }
    if start < samples.len() {
        arcs.push(&samples[start..]);
    }
    arcs
}

/// Smooth an arc's code-minus-carrier as the Hatch filter would and keep the converged part.
///
/// The raw arc mean is removed first. Then ŷ_k = w_k y_k + (1 - w_k) ŷ_{k-1},
/// w_k = max(1/k, dt/T) ([`hatch_weight`]), k = 1 at the arc's first sample: the Hatch recursion of
/// ALGORITHM.md §1 applied to R - Φ, where the phase differences cancel, so the smoothed
/// code-minus-carrier is exactly R̂ - Φ of a Hatch filter reset at the arc start. (The real
/// filter, with its slip detection, is in `smooth`.) Samples with k·dt ≥ `converged_factor`·T
/// are returned (ALGORITHM.md §4.7 uses 3). k counts samples, not elapsed time.
pub fn converged_smoothed_cmc(
    arc: &[CmcSample],
    interval_s: f64,
    smoothing_s: f64,
    converged_factor: f64,
) -> Vec<SmoothedSample> {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if arc.is_empty() || !positive(interval_s) || !positive(smoothing_s) {
        return Vec::new();
    }
    let mean = arc.iter().map(|s| s.cmc_m).sum::<f64>() / arc.len() as f64;
    let mut out = Vec::new();
    let mut s = 0.0;
    for (i, x) in arc.iter().enumerate() {
        let w = hatch_weight(
            u32::try_from(i + 1).unwrap_or(u32::MAX),
            interval_s,
            smoothing_s,
        );
        s = w * (x.cmc_m - mean) + (1.0 - w) * s;
        let k = (i + 1) as f64;
        if k * interval_s >= converged_factor * smoothing_s {
            out.push(SmoothedSample {
                elevation_rad: x.elevation_rad,
                cmc_m: s,
            });
        }
    }
    out
}

/// One output of [`for_each_restarted_smoothing`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestartedSample {
    /// Index in the arc of the epoch the filter was started at.
    pub start: usize,
    /// Index in the arc of this epoch.
    pub index: usize,
    /// Filter age: epochs since the start, 1 at it.
    pub k: u32,
    /// Elevation at this epoch (rad).
    pub elevation_rad: f64,
    /// Smoothed code-minus-carrier, the raw arc mean removed before smoothing (m): its
    /// empirical σ is what the propagated σ must match.
    pub smoothed_cmc_m: f64,
}

/// Start a filter at every epoch of an arc and run each for up to `max_epochs` epochs
/// (ALGORITHM.md §4, "What real data teach": one filter per arc gives too few young-filter
/// samples). The raw arc mean is removed first; each run is the Hatch recursion on the
/// code-minus-carrier, w_k = max(1/k, dt/T), as in [`converged_smoothed_cmc`]. `f` gets every
/// (start, epoch) pair; the caller propagates σ for it (crate `smooth`) and feeds a
/// [`crate::RatioTable`].
pub fn for_each_restarted_smoothing(
    arc: &[CmcSample],
    interval_s: f64,
    smoothing_s: f64,
    max_epochs: u32,
    mut f: impl FnMut(RestartedSample),
) {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if arc.is_empty() || !positive(interval_s) || !positive(smoothing_s) {
        return;
    }
    let mean = arc.iter().map(|s| s.cmc_m).sum::<f64>() / arc.len() as f64;
    for start in 0..arc.len() {
        let mut s = 0.0;
        for (j, x) in arc[start..].iter().take(max_epochs as usize).enumerate() {
            let k = (j + 1) as u32;
            let w = hatch_weight(k, interval_s, smoothing_s);
            s = w * (x.cmc_m - mean) + (1.0 - w) * s;
            f(RestartedSample {
                start,
                index: start + j,
                k,
                elevation_rad: x.elevation_rad,
                smoothed_cmc_m: s,
            });
        }
    }
}

/// Settings of a calibration. Plain values; [`CalibrationConfig::new`] gives the defaults.
/// `#[non_exhaustive]`: start from `new` and assign the fields to change.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CalibrationConfig {
    /// Epoch spacing of the data (s): lags are 1, 2, 4, ... times this, and the table is
    /// stated valid for it.
    pub interval_s: f64,
    /// Elevation bin width (deg). Default 5.
    pub bin_deg: f64,
    /// Lowest elevation used, the lower edge of the first bin (deg). Default 5.
    pub min_elevation_deg: f64,
    /// Largest lag of the de-correlation (s). Default 2000 (30 s data: 30 ... 1920 s).
    pub max_lag_s: f64,
    /// σ_NF, chosen, not estimated (m). Default 0.02.
    pub noise_floor_m: f64,
    /// Arcs shorter than this (last minus first epoch) are dropped (s). Default 900.
    pub min_arc_s: f64,
    /// Hatch time constant of the direct calibration (s). Default 100.
    pub smoothing_s: f64,
    /// Bins with fewer raw samples are left out of the table. Default 200.
    pub min_bin_samples: u64,
    /// Lags with fewer sample pairs in a bin are left out of its fit. Default 50.
    pub min_lag_pairs: u64,
    /// `sigma_smoothed_m` needs at least this many converged samples. Default 100.
    pub min_smoothed_samples: u64,
    /// Lower bound of τ in the fit (s). Default 1.
    pub min_tau_s: f64,
    /// Upper bound of τ in the fit (s). Default 10⁴.
    pub max_tau_s: f64,
}

impl CalibrationConfig {
    /// Defaults (ALGORITHM.md §4) for data at `interval_s`.
    pub fn new(interval_s: f64) -> Self {
        CalibrationConfig {
            interval_s,
            bin_deg: 5.0,
            min_elevation_deg: 5.0,
            max_lag_s: 2000.0,
            noise_floor_m: 0.02,
            min_arc_s: 900.0,
            smoothing_s: 100.0,
            min_bin_samples: 200,
            min_lag_pairs: 50,
            min_smoothed_samples: 100,
            min_tau_s: 1.0,
            max_tau_s: 1e4,
        }
    }

    fn validate(&self) -> Result<(), Error> {
        let bad = |name, value| Err(Error::InvalidConfig { name, value });
        let positive = [
            ("interval_s", self.interval_s),
            ("bin_deg", self.bin_deg),
            ("max_lag_s", self.max_lag_s),
            ("smoothing_s", self.smoothing_s),
            ("min_tau_s", self.min_tau_s),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v);
            }
        }
        for (name, v) in [
            ("noise_floor_m", self.noise_floor_m),
            ("min_arc_s", self.min_arc_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v);
            }
        }
        if !(self.min_elevation_deg.is_finite() && (-90.0..90.0).contains(&self.min_elevation_deg))
        {
            return bad("min_elevation_deg", self.min_elevation_deg);
        }
        if !(self.max_tau_s.is_finite() && self.max_tau_s > self.min_tau_s) {
            return bad("max_tau_s", self.max_tau_s);
        }
        if self.max_lag_s < self.interval_s {
            return bad("max_lag_s", self.max_lag_s);
        }
        Ok(())
    }

    /// The lags: interval × 2^j up to `max_lag_s` (s).
    pub fn lags_s(&self) -> Vec<f64> {
        let mut lags = Vec::new();
        let mut l = self.interval_s;
        while l <= self.max_lag_s * (1.0 + 1e-12) && lags.len() < 40 {
            lags.push(l);
            l *= 2.0;
        }
        lags
    }

    fn bin_count(&self) -> usize {
        ((90.0 - self.min_elevation_deg) / self.bin_deg - 1e-9)
            .ceil()
            .max(1.0) as usize
    }

    fn bin_edges_deg(&self, i: usize) -> (f64, f64) {
        let lo = self.min_elevation_deg + self.bin_deg * i as f64;
        (lo, (lo + self.bin_deg).min(90.0))
    }

    fn bin_of(&self, elevation_rad: f64) -> Option<usize> {
        let e = elevation_rad.to_degrees();
        if e.is_nan() || e < self.min_elevation_deg {
            return None;
        }
        let i = ((e - self.min_elevation_deg) / self.bin_deg).floor() as usize;
        Some(i.min(self.bin_count() - 1))
    }
}

/// What [`CalibrationAccumulator::add_arc`] did with an arc.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArcUse {
    /// Used, with this many samples at or above the elevation mask.
    Used {
        /// Samples binned.
        samples: usize,
    },
    /// Dropped: shorter than `min_arc_s`.
    TooShort,
}

#[derive(Debug, Clone, Default, PartialEq)]
struct BinAcc {
    n: u64,
    sum: f64,
    sum2: f64,
    arcs: u64,
    /// Arc length (samples) → samples this bin received from arcs of that length.
    arc_lengths: BTreeMap<u32, u64>,
    lag_n: Vec<u64>,
    lag_sum_d2: Vec<f64>,
    smoothed_n: u64,
    smoothed_sum: f64,
    smoothed_sum2: f64,
}

/// Sums per (model, elevation bin, lag) from which [`CalibrationAccumulator::finish`] fits
/// the model. Memory is bounded by models × bins × lags (plus one arc-length histogram per
/// bin), not by the number of samples.
///
/// ```
/// use stochastic::{CalibrationAccumulator, CalibrationConfig, CmcSample, Combination, ModelKey};
///
/// let mut acc = CalibrationAccumulator::new(CalibrationConfig::new(30.0)).expect("valid");
/// let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
/// let arc: Vec<CmcSample> = (0..100)
///     .map(|k| CmcSample {
///         t_ns: k * 30_000_000_000,
///         cmc_m: 12.0 + 0.3 * ((k * 7919) % 13) as f64 / 13.0,
///         elevation_rad: 40f64.to_radians(),
///     })
///     .collect();
/// acc.add_arc(&key, &arc).expect("valid arc");
/// // One short arc is too little for the default minimum of 200 samples per bin.
/// assert!(acc.finish().is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationAccumulator {
    config: CalibrationConfig,
    lags_s: Vec<f64>,
    lags_ns: Vec<i64>,
    tolerance_ns: i64,
    models: BTreeMap<ModelKey, Vec<BinAcc>>,
    arcs_used: u64,
    arcs_too_short: u64,
    samples_below_mask: u64,
}

impl CalibrationAccumulator {
    /// An empty accumulator; fails on an invalid configuration.
    pub fn new(config: CalibrationConfig) -> Result<Self, Error> {
        config.validate()?;
        let lags_s = config.lags_s();
        let lags_ns = lags_s.iter().map(|l| (l * 1e9).round() as i64).collect();
        Ok(CalibrationAccumulator {
            config,
            lags_s,
            lags_ns,
            tolerance_ns: (config.interval_s * 0.25e9).round() as i64,
            models: BTreeMap::new(),
            arcs_used: 0,
            arcs_too_short: 0,
            samples_below_mask: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CalibrationConfig {
        &self.config
    }

    fn bins_mut(&mut self, key: &ModelKey) -> &mut Vec<BinAcc> {
        let (nb, nl) = (self.config.bin_count(), self.lags_ns.len());
        self.models.entry(key.clone()).or_insert_with(|| {
            vec![
                BinAcc {
                    lag_n: vec![0; nl],
                    lag_sum_d2: vec![0.0; nl],
                    ..BinAcc::default()
                };
                nb
            ]
        })
    }

    /// Add one uninterrupted arc of one line of sight (times strictly increasing).
    ///
    /// The arc's mean is removed (it holds the ambiguity); samples below the elevation mask
    /// count in the mean but not in the bins. Give arcs as tracked, down to the horizon, not
    /// cut at the mask: samples below it serve as the later ends of pairs, and without them
    /// the lowest bin sees mostly pairs whose later end is higher (smaller σ), which biases its
    /// τ long (+31 % in the sweeping-pass test of tests/recovery.rs). Each sample adds to its bin's variance sums;
    /// each pair (t, t + τ') of the arc (within a quarter interval) adds to the
    /// de-correlation sums of the bin of its earlier sample.
    pub fn add_arc(&mut self, key: &ModelKey, arc: &[CmcSample]) -> Result<ArcUse, Error> {
        for (i, s) in arc.iter().enumerate() {
            if !s.cmc_m.is_finite() {
                return Err(arc_error(i, ArcProblem::NotFinite { field: "cmc_m" }));
            }
            if !s.elevation_rad.is_finite() {
                return Err(arc_error(
                    i,
                    ArcProblem::NotFinite {
                        field: "elevation_rad",
                    },
                ));
            }
            if i > 0 && s.t_ns <= arc[i - 1].t_ns {
                return Err(arc_error(
                    i,
                    ArcProblem::TimeNotIncreasing {
                        t_ns: s.t_ns,
                        previous_ns: arc[i - 1].t_ns,
                    },
                ));
            }
        }
        let long_enough = match (arc.first(), arc.last()) {
            (Some(a), Some(b)) => {
                arc.len() >= 2
                    && b.t_ns.saturating_sub(a.t_ns) as f64 * 1e-9 >= self.config.min_arc_s
            }
            _ => false,
        };
        if !long_enough {
            self.arcs_too_short += 1;
            return Ok(ArcUse::TooShort);
        }
        let n = arc.len();
        let mean = arc.iter().map(|s| s.cmc_m).sum::<f64>() / n as f64;
        let y: Vec<f64> = arc.iter().map(|s| s.cmc_m - mean).collect();
        let bin: Vec<Option<usize>> = arc
            .iter()
            .map(|s| self.config.bin_of(s.elevation_rad))
            .collect();
        let arc_len = u32::try_from(n).unwrap_or(u32::MAX);
        let (lags_ns, tol) = (self.lags_ns.clone(), self.tolerance_ns);
        let bins = self.bins_mut(key);
        let mut touched = vec![false; bins.len()];
        let mut binned = 0;
        for (yi, bi) in y.iter().zip(&bin) {
            if let Some(b) = *bi {
                let acc = &mut bins[b];
                acc.n += 1;
                acc.sum += yi;
                acc.sum2 += yi * yi;
                *acc.arc_lengths.entry(arc_len).or_insert(0) += 1;
                touched[b] = true;
                binned += 1;
            }
        }
        for (acc, t) in bins.iter_mut().zip(&touched) {
            acc.arcs += u64::from(*t);
        }
        for (j, &lag) in lags_ns.iter().enumerate() {
            let mut k = 0;
            for i in 0..n {
                let Some(b) = bin[i] else { continue };
                let target = arc[i].t_ns.saturating_add(lag);
                if k <= i {
                    k = i + 1;
                }
                while k < n && arc[k].t_ns < target.saturating_sub(tol) {
                    k += 1;
                }
                if k >= n {
                    break;
                }
                if arc[k].t_ns.abs_diff(target) <= tol.unsigned_abs() {
                    let d = y[k] - y[i];
                    bins[b].lag_n[j] += 1;
                    bins[b].lag_sum_d2[j] += d * d;
                }
            }
        }
        self.samples_below_mask += (n - binned) as u64;
        self.arcs_used += 1;
        Ok(ArcUse::Used { samples: binned })
    }

    /// Add converged smoothed code-minus-carrier samples for the direct calibration
    /// (`sigma_smoothed_m`: their std per bin). See [`converged_smoothed_cmc`].
    pub fn add_smoothed(
        &mut self,
        key: &ModelKey,
        samples: &[SmoothedSample],
    ) -> Result<(), Error> {
        for (i, s) in samples.iter().enumerate() {
            for (field, v) in [("cmc_m", s.cmc_m), ("elevation_rad", s.elevation_rad)] {
                if !v.is_finite() {
                    return Err(arc_error(i, ArcProblem::NotFinite { field }));
                }
            }
        }
        let config = self.config;
        let bins = self.bins_mut(key);
        for s in samples {
            if let Some(b) = config.bin_of(s.elevation_rad) {
                let acc = &mut bins[b];
                acc.smoothed_n += 1;
                acc.smoothed_sum += s.cmc_m;
                acc.smoothed_sum2 += s.cmc_m * s.cmc_m;
            }
        }
        Ok(())
    }

    /// [`Self::add_arc`], then the arc's own converged smoothed samples (T = `smoothing_s`,
    /// k·dt ≥ 3T) to the direct calibration.
    pub fn add_arc_with_direct(
        &mut self,
        key: &ModelKey,
        arc: &[CmcSample],
    ) -> Result<ArcUse, Error> {
        let used = self.add_arc(key, arc)?;
        if let ArcUse::Used { .. } = used {
            let c = self.config;
            let smoothed = converged_smoothed_cmc(arc, c.interval_s, c.smoothing_s, 3.0);
            self.add_smoothed(key, &smoothed)?;
        }
        Ok(used)
    }

    /// Pool another accumulator's sums into this one (e.g. one per thread or file).
    pub fn merge(&mut self, other: CalibrationAccumulator) -> Result<(), Error> {
        if other.config != self.config {
            return Err(Error::InvalidConfig {
                name: "merge: configurations differ",
                value: other.config.interval_s,
            });
        }
        for (key, bins) in other.models {
            let mine = self.bins_mut(&key);
            for (a, b) in mine.iter_mut().zip(bins) {
                a.n += b.n;
                a.sum += b.sum;
                a.sum2 += b.sum2;
                a.arcs += b.arcs;
                for (len, c) in b.arc_lengths {
                    *a.arc_lengths.entry(len).or_insert(0) += c;
                }
                for (x, y) in a.lag_n.iter_mut().zip(&b.lag_n) {
                    *x += y;
                }
                for (x, y) in a.lag_sum_d2.iter_mut().zip(&b.lag_sum_d2) {
                    *x += y;
                }
                a.smoothed_n += b.smoothed_n;
                a.smoothed_sum += b.smoothed_sum;
                a.smoothed_sum2 += b.smoothed_sum2;
            }
        }
        self.arcs_used += other.arcs_used;
        self.arcs_too_short += other.arcs_too_short;
        self.samples_below_mask += other.samples_below_mask;
        Ok(())
    }

    /// Fit every bin with enough data and build the table (ALGORITHM.md §4, steps 3-7).
    ///
    /// Per bin: R(0) = the variance of the arc-mean-removed samples about the bin mean
    /// (the bin mean is reported as `mean_cmc_m`, a code bias, not noise);
    /// D(τ') = ½·mean of squared pair differences; R(τ') = R(0) - D(τ'); the bounded fit of
    /// R(τ') - σ_NF² = σ_GM² exp(-τ'/τ) ([`fit_exponential`]); σ_WN² = R(0) - σ_GM² - σ_NF²,
    /// clamped at 0 and flagged.
    ///
    /// Arc-mean removal: D is unaffected (the mean cancels in a difference) but R(0) comes
    /// out low by the variance of the arc mean, for an arc of N regular samples
    /// σ_WN²/N + σ_GM² (1/N)[(1+a)/(1-a) - 2a(1-aᴺ)/(N(1-a)²)], a = exp(-dt/τ). This is
    /// computed from the fitted model, averaged over the bin's arc lengths, added to R(0),
    /// and the fit repeated until the correction settles (at most 5 passes); the correction
    /// is reported as `mean_removal_bias_m2`. It assumes regular sampling within an arc and
    /// uses the bin's own parameters for the whole arc; `min_arc_s` bounds what is left.
    pub fn finish(&self) -> Result<Calibration, Error> {
        let c = &self.config;
        let nf2 = c.noise_floor_m * c.noise_floor_m;
        let mut models = Vec::new();
        let mut skipped = Vec::new();
        for (key, bins) in &self.models {
            let mut out = Vec::new();
            for (i, acc) in bins.iter().enumerate() {
                let (lo, hi) = c.bin_edges_deg(i);
                let centre = 0.5 * (lo + hi);
                if acc.n == 0 && acc.smoothed_n == 0 {
                    continue;
                }
                let skip = |reason| SkippedBin {
                    key: key.clone(),
                    elevation_deg: centre,
                    n_samples: acc.n,
                    reason,
                };
                if acc.n < c.min_bin_samples.max(2) {
                    skipped.push(skip(SkipReason::TooFewSamples));
                    continue;
                }
                match self.fit_bin(acc, nf2) {
                    Some(mut bin) => {
                        bin.elevation_deg = centre;
                        bin.elevation_min_deg = Some(lo);
                        bin.elevation_max_deg = Some(hi);
                        out.push(bin);
                    }
                    None => skipped.push(skip(SkipReason::TooFewLags)),
                }
            }
            if !out.is_empty() {
                models.push(CalibratedModel::new(key.clone(), out)?);
            }
        }
        if models.is_empty() {
            return Err(Error::NothingCalibrated {
                min_samples: c.min_bin_samples,
            });
        }
        let table = CalibrationTable::new(c.smoothing_s, Some(c.interval_s), models)?
            .with_description(format!(
                "calibrated from {} arcs of code-minus-carrier at {} s, {} deg bins from {} deg, \
                 sigma_nf {} m",
                self.arcs_used, c.interval_s, c.bin_deg, c.min_elevation_deg, c.noise_floor_m
            ));
        Ok(Calibration {
            table,
            skipped,
            arcs_used: self.arcs_used,
            arcs_too_short: self.arcs_too_short,
            samples_below_mask: self.samples_below_mask,
        })
    }

    fn fit_bin(&self, acc: &BinAcc, nf2: f64) -> Option<CalibrationBin> {
        let c = &self.config;
        let n = acc.n as f64;
        let mean = acc.sum / n;
        let r0_measured = (acc.sum2 / n - mean * mean).max(0.0);
        let usable: Vec<(usize, f64)> = (0..self.lags_s.len())
            .filter(|&j| acc.lag_n[j] >= c.min_lag_pairs.max(1))
            .map(|j| (j, acc.lag_sum_d2[j] / (2.0 * acc.lag_n[j] as f64)))
            .collect();
        let lags: Vec<f64> = usable.iter().map(|(j, _)| self.lags_s[*j]).collect();
        let mut bias = 0.0;
        let mut result = None;
        for _ in 0..5 {
            let r0 = r0_measured + bias;
            let y: Vec<f64> = usable.iter().map(|(_, d)| r0 - d - nf2).collect();
            let bounds = FitBounds {
                max_variance_m2: (r0 - nf2).max(0.0),
                min_tau_s: c.min_tau_s,
                max_tau_s: c.max_tau_s,
            };
            let fit = fit_exponential(&lags, &y, bounds)?;
            let wn2 = (r0 - fit.variance_m2 - nf2).max(0.0);
            let new_bias = mean_variance_m2(acc, wn2, fit.variance_m2, c.interval_s / fit.tau_s);
            let settled = (new_bias - bias).abs() <= 1e-6 * r0.max(f64::MIN_POSITIVE);
            result = Some((r0, fit, bias));
            bias = new_bias;
            if settled {
                break;
            }
        }
        let (r0, fit, bias) = result?;
        let wn2_raw = r0 - fit.variance_m2 - nf2;
        let mut flags = fit.flags;
        flags.white_noise_clamped = wn2_raw < 0.0;
        let params = ModelParams::new(
            wn2_raw.max(0.0).sqrt(),
            fit.variance_m2.sqrt(),
            fit.tau_s,
            c.noise_floor_m,
        )
        .ok()?;
        let sigma_smoothed_m = (acc.smoothed_n >= c.min_smoothed_samples.max(2)).then(|| {
            let m = acc.smoothed_sum / acc.smoothed_n as f64;
            (acc.smoothed_sum2 / acc.smoothed_n as f64 - m * m)
                .max(0.0)
                .sqrt()
        });
        let mut bin = CalibrationBin::new(0.0, params, sigma_smoothed_m);
        bin.sigma_total_m = Some(r0.sqrt());
        bin.n_samples = acc.n;
        bin.n_arcs = acc.arcs;
        bin.n_smoothed = acc.smoothed_n;
        bin.mean_cmc_m = Some(mean);
        bin.mean_removal_bias_m2 = Some(bias);
        bin.fit_rms_m2 = Some(fit.rms_m2);
        bin.first_guess = fit.line;
        bin.flags = flags;
        bin.acf = usable
            .iter()
            .zip(&lags)
            .map(|((j, d), l)| AcfPoint {
                lag_s: *l,
                n_pairs: acc.lag_n[*j],
                decorrelation_m2: *d,
                acf_m2: r0 - d,
            })
            .collect();
        Some(bin)
    }
}

/// Expected variance of the arc mean averaged over the bin's samples (m²), for white noise
/// `wn2` and a Gauss-Markov process `gm2` with dt/τ = `dt_over_tau`.
fn mean_variance_m2(acc: &BinAcc, wn2: f64, gm2: f64, dt_over_tau: f64) -> f64 {
    let a = (-dt_over_tau).exp();
    let mut total = 0.0;
    let mut weight = 0u64;
    for (&len, &count) in &acc.arc_lengths {
        let nn = f64::from(len.max(1));
        let gm_factor = if 1.0 - a < 1e-12 {
            1.0
        } else {
            ((1.0 + a) / (1.0 - a) - 2.0 * a * (1.0 - a.powf(nn)) / (nn * (1.0 - a).powi(2))) / nn
        };
        total += count as f64 * (wn2 / nn + gm2 * gm_factor.clamp(0.0, 1.0));
        weight += count;
    }
    if weight == 0 {
        0.0
    } else {
        total / weight as f64
    }
}

fn arc_error(index: usize, problem: ArcProblem) -> Error {
    Error::InvalidArc { index, problem }
}

/// The result of [`CalibrationAccumulator::finish`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Calibration {
    /// The calibrated table (bins with too little data left out).
    pub table: CalibrationTable,
    /// Bins that had data but were left out, and why.
    pub skipped: Vec<SkippedBin>,
    /// Arcs used.
    pub arcs_used: u64,
    /// Arcs dropped as shorter than `min_arc_s`.
    pub arcs_too_short: u64,
    /// Samples of used arcs below the elevation mask.
    pub samples_below_mask: u64,
}

/// A bin left out of the table.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SkippedBin {
    /// Its model.
    pub key: ModelKey,
    /// Its centre (deg).
    pub elevation_deg: f64,
    /// Raw samples it had.
    pub n_samples: u64,
    /// Why it was left out.
    pub reason: SkipReason,
}

/// Why a bin was left out of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SkipReason {
    /// Fewer raw samples than `min_bin_samples`.
    TooFewSamples,
    /// Fewer than two lags with `min_lag_pairs` pairs.
    TooFewLags,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Combination;

    fn sample(t_s: i64, cmc_m: f64, e_deg: f64) -> CmcSample {
        CmcSample {
            t_ns: t_s * 1_000_000_000,
            cmc_m,
            elevation_rad: e_deg.to_radians(),
        }
    }

    #[test]
    fn splits_on_resets_and_gaps() {
        let s: Vec<CmcSample> = [0, 30, 60, 90, 300, 330]
            .iter()
            .map(|&t| sample(t, 0.0, 30.0))
            .collect();
        let resets = [false, false, true];
        let arcs = split_arcs(&s, &resets, Some(60.0));
        let lens: Vec<usize> = arcs.iter().map(|a| a.len()).collect();
        assert_eq!(lens, vec![2, 2, 2]);
        assert_eq!(split_arcs(&s, &[], None).len(), 1);
        assert!(split_arcs(&[], &[], None).is_empty());
    }

    #[test]
    fn smoothing_matches_the_recursion_and_keeps_converged_samples() {
        // Constant input: the smoothed value is the input minus the arc mean (0) throughout.
        let arc: Vec<CmcSample> = (0..20).map(|k| sample(k, 5.0, 30.0)).collect();
        let out = converged_smoothed_cmc(&arc, 1.0, 4.0, 3.0);
        assert_eq!(out.len(), 20 - 11); // k·1 s ≥ 12 s from k = 12
        assert!(out.iter().all(|s| s.cmc_m.abs() < 1e-12));
        // An alternating ±1 input, T = 2 dt: w = 1, 1/2, then 1/2: ŷ = 1, 0, 0.5, -0.25.
        let arc: Vec<CmcSample> = (0..4)
            .map(|k| sample(k, if k % 2 == 0 { 1.0 } else { -1.0 }, 30.0))
            .collect();
        let out = converged_smoothed_cmc(&arc, 1.0, 2.0, 0.0);
        let v: Vec<f64> = out.iter().map(|s| s.cmc_m).collect();
        assert_eq!(v, vec![1.0, 0.0, 0.5, -0.25]);
    }

    #[test]
    fn restarted_smoothing_runs_one_filter_per_start() {
        let arc: Vec<CmcSample> = (0..30)
            .map(|k| sample(k, ((k * 37) % 11) as f64 * 0.1, 30.0))
            .collect();
        let mut out = Vec::new();
        for_each_restarted_smoothing(&arc, 1.0, 5.0, 10, |s| out.push(s));
        // 21 starts run the full 10 epochs, the last 9 run 9, 8, ..., 1.
        assert_eq!(out.len(), 21 * 10 + (1..10).sum::<usize>());
        let mean = arc.iter().map(|s| s.cmc_m).sum::<f64>() / 30.0;
        for s in out.iter().filter(|s| s.k == 1) {
            assert_eq!(s.start, s.index);
            assert!((s.smoothed_cmc_m - (arc[s.index].cmc_m - mean)).abs() < 1e-15);
        }
        // The run from the first epoch is the one filter of `converged_smoothed_cmc`.
        let first: Vec<f64> = out
            .iter()
            .filter(|s| s.start == 0)
            .map(|s| s.smoothed_cmc_m)
            .collect();
        let one = converged_smoothed_cmc(&arc, 1.0, 5.0, 0.0);
        for (a, b) in first.iter().zip(&one) {
            assert!((a - b.cmc_m).abs() < 1e-15);
        }
    }

    #[test]
    fn rejects_bad_arcs_and_drops_short_ones() {
        let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
        let mut acc = CalibrationAccumulator::new(CalibrationConfig::new(30.0)).expect("valid");
        let back = [sample(0, 0.0, 30.0), sample(0, 0.0, 30.0)];
        assert!(matches!(
            acc.add_arc(&key, &back),
            Err(Error::InvalidArc {
                index: 1,
                problem: ArcProblem::TimeNotIncreasing { .. }
            })
        ));
        let nan = [sample(0, f64::NAN, 30.0)];
        assert!(acc.add_arc(&key, &nan).is_err());
        let short: Vec<CmcSample> = (0..10).map(|k| sample(30 * k, 0.0, 30.0)).collect();
        assert_eq!(acc.add_arc(&key, &short), Ok(ArcUse::TooShort));
        assert!(CalibrationAccumulator::new(CalibrationConfig::new(0.0)).is_err());
    }

    #[test]
    fn merged_accumulators_equal_one() {
        let key = ModelKey::new('E', "C1C+C5Q", Combination::IonoFree);
        let config = CalibrationConfig {
            min_bin_samples: 50,
            min_lag_pairs: 10,
            ..CalibrationConfig::new(30.0)
        };
        let arcs: Vec<Vec<CmcSample>> = (0..6)
            .map(|a| {
                (0..120)
                    .map(|k| {
                        let x = ((k * 7919 + a * 104_729) % 1000) as f64 / 1000.0;
                        sample(
                            30 * (k + 1000 * a),
                            x + 0.01 * k as f64,
                            20.0 + 5.0 * a as f64,
                        )
                    })
                    .collect()
            })
            .collect();
        let mut one = CalibrationAccumulator::new(config).expect("valid");
        let (mut a, mut b) = (one.clone(), one.clone());
        for (i, arc) in arcs.iter().enumerate() {
            one.add_arc_with_direct(&key, arc).expect("valid arc");
            let half = if i % 2 == 0 { &mut a } else { &mut b };
            half.add_arc_with_direct(&key, arc).expect("valid arc");
        }
        a.merge(b).expect("same config");
        // Equal up to the order of floating-point additions.
        let (x, y) = (a.finish().expect("fits"), one.finish().expect("fits"));
        assert_eq!(
            (x.arcs_used, x.skipped.len()),
            (y.arcs_used, y.skipped.len())
        );
        let (mx, my) = (&x.table.models()[0], &y.table.models()[0]);
        assert_eq!(mx.bins().len(), my.bins().len());
        let close = |p: f64, q: f64| (p - q).abs() <= 1e-12 * p.abs().max(1.0);
        for (p, q) in mx.bins().iter().zip(my.bins()) {
            assert_eq!(
                (p.n_samples, p.n_arcs, p.n_smoothed),
                (q.n_samples, q.n_arcs, q.n_smoothed)
            );
            assert!(close(p.params.sigma_wn_m(), q.params.sigma_wn_m()));
            assert!(close(p.params.sigma_gm_m(), q.params.sigma_gm_m()));
            assert!(close(p.params.tau_s(), q.params.tau_s()));
            let (ps, qs) = (
                p.sigma_smoothed_m.unwrap_or(0.0),
                q.sigma_smoothed_m.unwrap_or(0.0),
            );
            assert!(close(ps, qs));
        }
        let other = CalibrationAccumulator::new(CalibrationConfig::new(1.0)).expect("valid");
        assert!(a.merge(other).is_err());
    }

    #[test]
    fn lags_and_bins() {
        let c = CalibrationConfig::new(30.0);
        assert_eq!(
            c.lags_s(),
            vec![30.0, 60.0, 120.0, 240.0, 480.0, 960.0, 1920.0]
        );
        assert_eq!(c.bin_count(), 17);
        assert_eq!(c.bin_of(4.9f64.to_radians()), None);
        assert_eq!(c.bin_of(5.0f64.to_radians()), Some(0));
        assert_eq!(c.bin_of(89.99f64.to_radians()), Some(16));
        assert_eq!(c.bin_of(90.0f64.to_radians()), Some(16));
        assert_eq!(c.bin_edges_deg(16), (85.0, 90.0));
        let odd = CalibrationConfig { bin_deg: 15.0, ..c };
        assert_eq!(odd.bin_count(), 6);
        assert_eq!(odd.bin_edges_deg(5), (80.0, 90.0));
    }

    #[test]
    fn mean_variance_of_white_noise_and_of_a_constant() {
        let mut acc = BinAcc::default();
        acc.arc_lengths.insert(100, 100);
        // White: σ²/N.
        assert!((mean_variance_m2(&acc, 1.0, 0.0, 1.0) - 0.01).abs() < 1e-15);
        // τ → ∞: the whole GM variance is in the mean.
        assert!((mean_variance_m2(&acc, 0.0, 1.0, 1e-14) - 1.0).abs() < 1e-12);
        // Against the double sum (1/N²) Σ_i Σ_j a^|i-j| for N = 100, a = exp(-0.1).
        let a: f64 = (-0.1f64).exp();
        let direct: f64 = (0..100)
            .flat_map(|i: i32| (0..100).map(move |j: i32| a.powi((i - j).abs())))
            .sum::<f64>()
            / 1e4;
        assert!((mean_variance_m2(&acc, 0.0, 1.0, 0.1) - direct).abs() < 1e-12);
    }
}
