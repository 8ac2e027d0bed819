//! The restarted-filter check of a calibrated error model against code-minus-carrier
//! (ALGORITHM.md §4, "What real data teach"; docs/calibration.md): a Hatch filter started at
//! every epoch of every arc, its smoothed error against the σ the propagator predicts for it, per
//! elevation bin × filter age, with an asymmetric verdict per cell.
//!
//! `pvt-app calibrate --check` runs it on the calibration data, `pvt-app validate` on other
//! data; both through [`RestartedCheck`].
//!
//! Independence: the filters started at the epochs of one arc share its errors, so a cell's
//! sampling error is governed by its arcs, not its epochs. Its ratio's standard error is
//! estimated with the arcs as independent units (ratio estimator, delta method), and a cell is
//! *judged* when at least [`CheckConfig::min_arcs`] arcs contribute to it and that standard
//! error is at most [`CheckConfig::max_ratio_se`].

use std::collections::BTreeMap;

use stochastic::{
    for_each_restarted_smoothing, AgeClass, CalibratedModel, CalibrationTable, CmcSample,
    ErrorModel, ModelKey, RatioTable,
};

use crate::error::{non_negative, positive, Error};
use crate::hatch::hatch_weight;
use crate::propagator::{Form, Propagator};

/// Empirical / predicted σ above this in a judged cell: the model under-bounds the error
/// (issue 20), a failure.
pub const UNDER_BOUND_RATIO: f64 = 1.15;
/// Empirical / predicted σ below this in a judged cell: the model over-bounds the error (issue
/// 20), a warning: protection levels larger than needed by 1/ratio.
pub const OVER_BOUND_RATIO: f64 = 0.80;
/// Arcs a cell needs to be judged (the default of [`CheckConfig::min_arcs`]). With A arcs the
/// ratio's relative sampling error is about 1/sqrt(2·A·m), m the independent samples one arc
/// gives a cell (≥ 1): 20 arcs keep it at or below ≈ 0.16 for converged filters, less for young
/// ones (m ≫ 1).
pub const MIN_JUDGED_ARCS: u64 = 20;
/// Largest standard error of a judged cell's ratio (the default of
/// [`CheckConfig::max_ratio_se`]): an honest ratio of 1 then lies 2 standard errors from the
/// under-bound limit, so that a verdict is a statement of the data, not of their sampling noise.
pub const MAX_JUDGED_RATIO_SE: f64 = 0.075;
/// Epochs each restarted filter runs for (the default of [`CheckConfig::max_epochs`]).
pub const DEFAULT_CHECK_EPOCHS: u32 = 60;

/// Settings of a [`RestartedCheck`]. Plain values; start from [`CheckConfig::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CheckConfig {
    /// Epoch spacing of the data (s): w_k = max(1/k, interval/T).
    pub interval_s: f64,
    /// Hatch time constant T (s).
    pub smoothing_s: f64,
    /// Epochs each restarted filter runs for.
    pub max_epochs: u32,
    /// Elevation bin width (deg).
    pub bin_deg: f64,
    /// Lower edge of the first bin (deg).
    pub min_elevation_deg: f64,
    /// Arcs shorter than this (last minus first epoch, s) are not used: their removed mean is
    /// too uncertain. The calibration's `min_arc_s`.
    pub min_arc_s: f64,
    /// Propagator form of the prediction (the engine's).
    pub form: Form,
    /// σ_Φ of the exact form (m).
    pub sigma_phase_m: f64,
    /// Arcs a cell needs to be judged.
    pub min_arcs: u64,
    /// Largest standard error of the ratio (arcs as units) of a judged cell.
    pub max_ratio_se: f64,
    /// The direct (elevation-only) σ is the model's converged σ at `interval_s` and
    /// `smoothing_s`, not the table's `sigma_smoothed_m`: what the engine's elevation
    /// weighting uses when the table's direct calibration was made at another interval or T.
    pub direct_converged: bool,
}

impl CheckConfig {
    /// Defaults: 60 epochs per filter, 5° bins from 5°, arcs ≥ 900 s, the simplified
    /// propagator, [`MIN_JUDGED_ARCS`].
    pub fn new(interval_s: f64, smoothing_s: f64) -> Self {
        CheckConfig {
            interval_s,
            smoothing_s,
            max_epochs: DEFAULT_CHECK_EPOCHS,
            bin_deg: 5.0,
            min_elevation_deg: 5.0,
            min_arc_s: 900.0,
            form: Form::Simplified,
            sigma_phase_m: 0.0,
            min_arcs: MIN_JUDGED_ARCS,
            max_ratio_se: MAX_JUDGED_RATIO_SE,
            direct_converged: false,
        }
    }

    fn validate(&self) -> Result<(), Error> {
        positive("interval_s", self.interval_s)?;
        positive("smoothing_s", self.smoothing_s)?;
        positive("bin_deg", self.bin_deg)?;
        non_negative("min_arc_s", self.min_arc_s)?;
        non_negative("sigma_phase_m", self.sigma_phase_m)?;
        positive("max_ratio_se", self.max_ratio_se)?;
        if self.max_epochs == 0 {
            return Err(Error::InvalidParameter {
                name: "max_epochs",
                value: 0.0,
            });
        }
        if !(self.min_elevation_deg.is_finite() && (-90.0..90.0).contains(&self.min_elevation_deg))
        {
            return Err(Error::InvalidParameter {
                name: "min_elevation_deg",
                value: self.min_elevation_deg,
            });
        }
        Ok(())
    }
}

/// What a cell's ratio says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Verdict {
    /// Within [[`OVER_BOUND_RATIO`], [`UNDER_BOUND_RATIO`]].
    Ok,
    /// Below [`OVER_BOUND_RATIO`]: the predicted σ is larger than the error's (a warning).
    OverBound,
    /// Above [`UNDER_BOUND_RATIO`]: the predicted σ is smaller than the error's (a failure).
    UnderBound,
}

impl Verdict {
    /// The verdict of an empirical / predicted ratio.
    pub fn of(ratio: f64) -> Verdict {
        if ratio > UNDER_BOUND_RATIO {
            Verdict::UnderBound
        } else if ratio < OVER_BOUND_RATIO {
            Verdict::OverBound
        } else {
            Verdict::Ok
        }
    }

    /// `"ok"`, `"over-bound"`, `"under-bound"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Ok => "ok",
            Verdict::OverBound => "over-bound",
            Verdict::UnderBound => "under-bound",
        }
    }
}

/// What [`RestartedCheck::add_arc`] did with an arc.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArcCheck {
    /// Checked against the table's model.
    Used,
    /// Shorter than [`CheckConfig::min_arc_s`].
    TooShort,
    /// The table has no model of the arc's system and combination.
    NoModel,
}

/// Per-arc sums of one cell, for the arcs-as-units standard error.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct ArcSums {
    arcs: u64,
    /// Σ_a S_a, Σ_a S_a², Σ_a P_a, Σ_a P_a², Σ_a S_a P_a (S = Σ e², P = Σ σ² of an arc).
    s: f64,
    ss: f64,
    p: f64,
    pp: f64,
    sp: f64,
}

/// One (elevation bin, age class) cell of a [`ModelCheck`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct CheckCell {
    /// Bin index.
    pub bin: usize,
    /// Lower bin edge (deg).
    pub elevation_min_deg: f64,
    /// Upper bin edge (deg).
    pub elevation_max_deg: f64,
    /// Filter-age class.
    pub class: AgeClass,
    /// Epochs of the bin: its k = 1 samples (one filter starts at every epoch).
    pub epochs: u64,
    /// (start, epoch) samples of this cell.
    pub samples: u64,
    /// Arcs with samples in this cell.
    pub arcs: u64,
    /// Empirical σ of the smoothed error about the cell mean (m).
    pub empirical_sigma_m: f64,
    /// RMS of the propagated σ (m).
    pub predicted_sigma_m: f64,
    /// Empirical / propagated σ (`None` when the prediction is 0).
    pub ratio: Option<f64>,
    /// Standard error of `ratio` with the arcs as independent units (`None` below 2 arcs).
    pub ratio_se: Option<f64>,
    /// Empirical σ over the direct calibration (`sigma_smoothed_m`, elevation only), when the
    /// table has one.
    pub direct_ratio: Option<f64>,
    /// At least [`CheckConfig::min_arcs`] arcs and a ratio with a standard error of at most
    /// [`CheckConfig::max_ratio_se`].
    pub judged: bool,
    /// What the ratio says (judged or not).
    pub verdict: Option<Verdict>,
}

/// The ratio of one age class pooled over the elevation bins, for one model of σ.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PooledRatio {
    /// (start, epoch) samples.
    pub samples: u64,
    /// Arcs with samples in the class.
    pub arcs: u64,
    /// sqrt(Σ_bins n·σ_emp² / Σ_bins n·σ_pred²): the cells' centred empirical variances (each
    /// about its bin's mean, as the cells) over the predicted ones (`None` without prediction).
    pub ratio: Option<f64>,
    /// Standard error of `ratio` with the arcs as independent units.
    pub ratio_se: Option<f64>,
    /// The judged rule of the cells: at least [`CheckConfig::min_arcs`] arcs and a standard
    /// error of at most [`CheckConfig::max_ratio_se`].
    pub judged: bool,
    /// What the ratio says.
    pub verdict: Option<Verdict>,
}

/// One filter-age class of a [`ModelCheck`], the elevation bins pooled (a coarser cell: it
/// averages the elevations the data have, weighted by their samples): empirical / predicted σ
/// for the propagated σ and for the direct (elevation-only) calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct AgeClassCheck {
    /// Filter-age class.
    pub class: AgeClass,
    /// Against the propagated σ.
    pub propagated: PooledRatio,
    /// Against the direct calibration's σ (`None` when the table has none).
    pub direct: Option<PooledRatio>,
}

/// The check of one model (system, signals, combination of the data).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelCheck {
    key: ModelKey,
    /// The signals of the table's model that served (they differ from the data's when the
    /// table had only another signal pair of the system).
    table_signals: String,
    propagated: RatioTable,
    direct: RatioTable,
    sums: Vec<[ArcSums; 4]>,
    /// Scratch of the current arc: per cell (n, Σe², Σσ²).
    arc: Vec<[(u64, f64, f64); 4]>,
    /// Per age class, bins pooled: arc sums against the propagated and the direct σ, and the
    /// current arc's scratch.
    pooled: [[ArcSums; 4]; 2],
    arc_pooled: [[(u64, f64, f64); 4]; 2],
    arcs: u64,
    min_arcs: u64,
    max_ratio_se: f64,
}

impl ModelCheck {
    /// The data's model key.
    pub fn key(&self) -> &ModelKey {
        &self.key
    }

    /// The signals of the table's model used for it.
    pub fn table_signals(&self) -> &str {
        &self.table_signals
    }

    /// Arcs checked.
    pub fn arcs(&self) -> u64 {
        self.arcs
    }

    /// Empirical / propagated σ.
    pub fn propagated(&self) -> &RatioTable {
        &self.propagated
    }

    /// Empirical / direct (elevation-only) σ.
    pub fn direct(&self) -> &RatioTable {
        &self.direct
    }

    /// Every cell with samples, by bin then age class.
    pub fn cells(&self) -> Vec<CheckCell> {
        let mut out = Vec::new();
        for (i, sums) in self.sums.iter().enumerate() {
            let epochs = self.propagated.cell(i, AgeClass::K1).map_or(0, |c| c.n);
            for class in AgeClass::ALL {
                let Some(c) = self.propagated.cell(i, class) else {
                    continue;
                };
                let a = sums[class as usize];
                let ratio_se = c.ratio.and_then(|r| ratio_standard_error(&a, r));
                let judged = c.ratio.is_some()
                    && a.arcs >= self.min_arcs
                    && ratio_se.is_some_and(|se| se <= self.max_ratio_se);
                out.push(CheckCell {
                    bin: i,
                    elevation_min_deg: c.elevation_min_deg,
                    elevation_max_deg: c.elevation_max_deg,
                    class,
                    epochs,
                    samples: c.n,
                    arcs: a.arcs,
                    empirical_sigma_m: c.empirical_sigma_m,
                    predicted_sigma_m: c.rms_predicted_sigma_m,
                    ratio: c.ratio,
                    ratio_se,
                    direct_ratio: self.direct.cell(i, class).and_then(|d| d.ratio),
                    judged,
                    verdict: c.ratio.map(Verdict::of),
                });
            }
        }
        out
    }

    /// Judged cells with each verdict: (ok, over-bound, under-bound).
    pub fn verdict_counts(&self) -> (usize, usize, usize) {
        let mut n = (0, 0, 0);
        for c in self.cells().iter().filter(|c| c.judged) {
            match c.verdict {
                Some(Verdict::Ok) => n.0 += 1,
                Some(Verdict::OverBound) => n.1 += 1,
                Some(Verdict::UnderBound) => n.2 += 1,
                None => {}
            }
        }
        n
    }

    /// Per age class, the elevation bins pooled, against both models of σ.
    pub fn age_classes(&self) -> Vec<AgeClassCheck> {
        let pooled = |table: &RatioTable, sums: &ArcSums, class: AgeClass| {
            let (mut n, mut emp2, mut pred2) = (0u64, 0.0, 0.0);
            for i in 0..table.bin_count() {
                if let Some(c) = table.cell(i, class) {
                    n += c.n;
                    emp2 += c.n as f64 * c.empirical_sigma_m.powi(2);
                    pred2 += c.n as f64 * c.rms_predicted_sigma_m.powi(2);
                }
            }
            (n > 0).then(|| {
                let ratio = (pred2 > 0.0).then(|| (emp2 / pred2).sqrt());
                let ratio_se = ratio.and_then(|r| ratio_standard_error(sums, r));
                PooledRatio {
                    samples: n,
                    arcs: sums.arcs,
                    ratio,
                    ratio_se,
                    judged: ratio.is_some()
                        && sums.arcs >= self.min_arcs
                        && ratio_se.is_some_and(|se| se <= self.max_ratio_se),
                    verdict: ratio.map(Verdict::of),
                }
            })
        };
        AgeClass::ALL
            .into_iter()
            .filter_map(|class| {
                let i = class as usize;
                Some(AgeClassCheck {
                    class,
                    propagated: pooled(&self.propagated, &self.pooled[0][i], class)?,
                    direct: pooled(&self.direct, &self.pooled[1][i], class),
                })
            })
            .collect()
    }

    fn fold_arc(&mut self) {
        let cells = self.sums.iter_mut().zip(self.arc.iter_mut());
        let pooled = self.pooled.iter_mut().zip(self.arc_pooled.iter_mut());
        for (sums, arc) in cells.chain(pooled) {
            for (s, a) in sums.iter_mut().zip(arc.iter_mut()) {
                let (n, e2, p2) = *a;
                if n > 0 {
                    s.arcs += 1;
                    s.s += e2;
                    s.ss += e2 * e2;
                    s.p += p2;
                    s.pp += p2 * p2;
                    s.sp += e2 * p2;
                }
                *a = (0, 0.0, 0.0);
            }
        }
    }
}

/// Standard error of the ratio r from the per-arc sums: r² ≈ S/P is a ratio estimator over
/// independent arcs, var(S/P) ≈ A/(A-1) Σ_a (S_a - q P_a)² / P² with q = S/P, and
/// se(r) = r · se(q) / (2q). The centred ratio `r` takes the relative error of the uncentred q.
fn ratio_standard_error(a: &ArcSums, r: f64) -> Option<f64> {
    if a.arcs < 2 || !(a.p > 0.0 && a.s > 0.0) {
        return None;
    }
    let q = a.s / a.p;
    let resid = (a.ss - 2.0 * q * a.sp + q * q * a.pp).max(0.0);
    let n = a.arcs as f64;
    let var_q = n / (n - 1.0) * resid / (a.p * a.p);
    let se = r * var_q.sqrt() / (2.0 * q);
    se.is_finite().then_some(se)
}

/// The restarted-filter check of a calibration table against arcs of code-minus-carrier, per
/// model (constellation, signal pair, combination of the data). Sums only: memory is models ×
/// bins × 4, whatever the length of the data.
#[derive(Debug, Clone, PartialEq)]
pub struct RestartedCheck {
    config: CheckConfig,
    models: BTreeMap<ModelKey, ModelCheck>,
    too_short: u64,
    no_model: u64,
}

impl RestartedCheck {
    /// An empty check; the configuration is validated.
    pub fn new(config: CheckConfig) -> Result<Self, Error> {
        config.validate()?;
        Ok(RestartedCheck {
            config,
            models: BTreeMap::new(),
            too_short: 0,
            no_model: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &CheckConfig {
        &self.config
    }

    /// Arcs left out as short, and for want of a model.
    pub fn arcs_left_out(&self) -> (u64, u64) {
        (self.too_short, self.no_model)
    }

    /// The checked models, in key order.
    pub fn models(&self) -> impl Iterator<Item = &ModelCheck> {
        self.models.values()
    }

    /// Judged cells of all models: (ok, over-bound, under-bound).
    pub fn verdict_counts(&self) -> (usize, usize, usize) {
        self.models().fold((0, 0, 0), |t, m| {
            let c = m.verdict_counts();
            (t.0 + c.0, t.1 + c.1, t.2 + c.2)
        })
    }

    /// Judged age classes (elevation bins pooled, [`ModelCheck::age_classes`]) of all models,
    /// against the propagated σ: (ok, over-bound, under-bound).
    pub fn age_class_verdict_counts(&self) -> (usize, usize, usize) {
        let mut n = (0, 0, 0);
        for c in self.models().flat_map(|m| m.age_classes()) {
            match (c.propagated.judged, c.propagated.verdict) {
                (true, Some(Verdict::Ok)) => n.0 += 1,
                (true, Some(Verdict::OverBound)) => n.1 += 1,
                (true, Some(Verdict::UnderBound)) => n.2 += 1,
                _ => {}
            }
        }
        n
    }

    /// Check one arc (time-ordered samples of one line of sight without a reset) of the model
    /// `key` against `table`: its model of the same signals, else the system's model of the same
    /// combination.
    pub fn add_arc(
        &mut self,
        table: &CalibrationTable,
        key: &ModelKey,
        samples: &[CmcSample],
    ) -> Result<ArcCheck, Error> {
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            self.too_short += 1;
            return Ok(ArcCheck::TooShort);
        };
        let span_s = last.t_ns.saturating_sub(first.t_ns) as f64 * 1e-9;
        if span_s < self.config.min_arc_s {
            self.too_short += 1;
            return Ok(ArcCheck::TooShort);
        }
        let Some(model) = table.model_or_fallback(key.system, &key.signals, key.combination) else {
            self.no_model += 1;
            return Ok(ArcCheck::NoModel);
        };
        let c = self.config;
        let check = match self.models.get_mut(key) {
            Some(m) => m,
            None => {
                let propagated = RatioTable::new(c.bin_deg, c.min_elevation_deg).map_err(|_| {
                    Error::InvalidParameter {
                        name: "bin_deg",
                        value: c.bin_deg,
                    }
                })?;
                let bins = propagated.bin_count();
                let new = ModelCheck {
                    key: key.clone(),
                    table_signals: model.key().signals.clone(),
                    direct: propagated.clone(),
                    propagated,
                    sums: vec![[ArcSums::default(); 4]; bins],
                    arc: vec![[(0, 0.0, 0.0); 4]; bins],
                    pooled: [[ArcSums::default(); 4]; 2],
                    arc_pooled: [[(0, 0.0, 0.0); 4]; 2],
                    arcs: 0,
                    min_arcs: c.min_arcs,
                    max_ratio_se: c.max_ratio_se,
                };
                self.models.entry(key.clone()).or_insert(new)
            }
        };
        check_arc(model, samples, &c, check)?;
        check.fold_arc();
        check.arcs += 1;
        Ok(ArcCheck::Used)
    }
}

fn check_arc(
    model: &CalibratedModel,
    samples: &[CmcSample],
    c: &CheckConfig,
    out: &mut ModelCheck,
) -> Result<(), Error> {
    let elevation_model = model.error_model();
    let mut prop = Propagator::new(c.form, c.sigma_phase_m)?;
    for_each_restarted_smoothing(samples, c.interval_s, c.smoothing_s, c.max_epochs, |s| {
        let params = elevation_model.params_at(s.elevation_rad);
        let var = if s.k == 1 {
            prop.restart(&params)
        } else {
            let w = hatch_weight(s.k, c.interval_s, c.smoothing_s);
            let step_s = (samples[s.index].t_ns - samples[s.index - 1].t_ns) as f64 * 1e-9;
            prop.advance(w, step_s, &params)
        };
        let sigma_m = var.sqrt();
        if out
            .propagated
            .add(s.elevation_rad, s.k, s.smoothed_cmc_m, sigma_m)
        {
            if let (Some(i), Some(class)) =
                (out.propagated.bin_of(s.elevation_rad), AgeClass::of(s.k))
            {
                let e2 = s.smoothed_cmc_m * s.smoothed_cmc_m;
                for a in [
                    &mut out.arc[i][class as usize],
                    &mut out.arc_pooled[0][class as usize],
                ] {
                    a.0 += 1;
                    a.1 += e2;
                    a.2 += var;
                }
            }
        }
        let direct = if c.direct_converged {
            params.converged_smoothed_sigma_m(c.interval_s, c.smoothing_s)
        } else {
            model.sigma_smoothed_m_at(s.elevation_rad)
        };
        if let Some(d) = direct {
            if out.direct.add(s.elevation_rad, s.k, s.smoothed_cmc_m, d) {
                if let Some(class) = AgeClass::of(s.k) {
                    let a = &mut out.arc_pooled[1][class as usize];
                    a.0 += 1;
                    a.1 += s.smoothed_cmc_m * s.smoothed_cmc_m;
                    a.2 += d * d;
                }
            }
        }
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use stochastic::{CalibrationBin, Combination, ModelParams};

    const DT_S: f64 = 1.0;
    const T_S: f64 = 100.0;

    fn table(sigma_wn_m: f64) -> CalibrationTable {
        let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
        let params = ModelParams::new(sigma_wn_m, 0.0, 50.0, 0.0).expect("valid");
        let model = CalibratedModel::new(key, vec![CalibrationBin::new(45.0, params, None)])
            .expect("valid model");
        CalibrationTable::new(T_S, Some(DT_S), vec![model]).expect("valid table")
    }

    /// `arcs` arcs of `len` epochs of white code noise σ (seeded LCG + Box-Muller).
    fn white_arcs(
        sigma_m: f64,
        arcs: usize,
        len: usize,
        elevation_deg: f64,
    ) -> Vec<Vec<CmcSample>> {
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let mut uniform = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..arcs)
            .map(|a| {
                (0..len)
                    .map(|k| {
                        let (u, v) = (uniform(), uniform());
                        let n = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
                        CmcSample {
                            t_ns: ((a * 10 * len + k) as i64) * 1_000_000_000,
                            cmc_m: 100.0 * a as f64 + sigma_m * n,
                            elevation_rad: elevation_deg.to_radians(),
                        }
                    })
                    .collect()
            })
            .collect()
    }

    fn run(true_sigma_m: f64, model_sigma_m: f64, arcs: usize) -> RestartedCheck {
        let mut config = CheckConfig::new(DT_S, T_S);
        config.min_arc_s = 100.0;
        let mut check = RestartedCheck::new(config).expect("valid config");
        let t = table(model_sigma_m);
        let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
        for arc in white_arcs(true_sigma_m, arcs, 300, 47.0) {
            assert_eq!(check.add_arc(&t, &key, &arc), Ok(ArcCheck::Used));
        }
        check
    }

    #[test]
    fn verdicts_are_asymmetric() {
        assert_eq!(Verdict::of(1.0), Verdict::Ok);
        assert_eq!(Verdict::of(1.15), Verdict::Ok);
        assert_eq!(Verdict::of(0.80), Verdict::Ok);
        assert_eq!(Verdict::of(1.16), Verdict::UnderBound);
        assert_eq!(Verdict::of(0.79), Verdict::OverBound);
    }

    #[test]
    fn an_honest_model_is_ok_in_every_judged_cell() {
        let check = run(0.5, 0.5, 30);
        let m = check.models().next().expect("one model");
        assert_eq!(m.arcs(), 30);
        let cells: Vec<CheckCell> = m.cells();
        assert_eq!(cells.len(), 4, "one bin, four age classes");
        for c in &cells {
            assert!(c.judged, "{c:?}");
            assert_eq!(c.arcs, 30);
            assert_eq!(c.verdict, Some(Verdict::Ok), "{c:?}");
            let se = c.ratio_se.expect("30 arcs");
            // The arcs-as-units error is what the spread of an honest ratio allows.
            assert!(se > 0.0 && se < 0.1, "{c:?}");
            assert!((c.ratio.expect("ratio") - 1.0).abs() < 4.0 * se, "{c:?}");
        }
        assert_eq!(check.verdict_counts(), (4, 0, 0));
    }

    #[test]
    fn the_standard_error_matches_the_spread_of_independent_replicates() {
        // 40 independent data sets of 25 arcs each (another seed per replicate through the
        // arc times): the reported standard error against the replicates' observed spread.
        const REPLICATES: usize = 40;
        let mut config = CheckConfig::new(DT_S, T_S);
        config.min_arc_s = 100.0;
        let t = table(0.5);
        let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
        let all = white_arcs(0.5, 25 * REPLICATES, 300, 47.0);
        let mut ratios = vec![Vec::new(); 4];
        let mut ses = vec![Vec::new(); 4];
        for chunk in all.chunks(25) {
            let mut check = RestartedCheck::new(config).expect("valid");
            for arc in chunk {
                check.add_arc(&t, &key, arc).expect("checks");
            }
            let m = check.models().next().expect("model");
            for c in m.cells() {
                ratios[c.class as usize].push(c.ratio.expect("ratio"));
                ses[c.class as usize].push(c.ratio_se.expect("se"));
            }
        }
        for class in AgeClass::ALL {
            let (ratios, ses) = (&ratios[class as usize], &ses[class as usize]);
            assert_eq!(ratios.len(), REPLICATES);
            let n = ratios.len() as f64;
            let mean = ratios.iter().sum::<f64>() / n;
            let spread =
                (ratios.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let se = ses.iter().sum::<f64>() / n;
            // The spread of 40 replicates is itself uncertain by ≈ 1/sqrt(2·39) ≈ 11 %.
            assert!(
                (se / spread - 1.0).abs() < 0.35,
                "k={}: reported {se:.4} against observed {spread:.4}",
                class.label()
            );
        }
    }

    #[test]
    fn a_model_too_small_under_bounds_and_too_large_over_bounds() {
        let under = run(0.5, 0.35, 30);
        assert_eq!(under.verdict_counts(), (0, 0, 4));
        let over = run(0.5, 0.8, 30);
        assert_eq!(over.verdict_counts(), (0, 4, 0));
    }

    /// Twelve arcs in each of two elevation bins: no cell has the 20 arcs to be judged, the
    /// age classes pooled over the bins have 24 and are judged, with the cells' verdicts.
    #[test]
    fn age_classes_pool_the_elevation_bins_and_are_judged_by_their_arcs() {
        let mut config = CheckConfig::new(DT_S, T_S);
        config.min_arc_s = 100.0;
        let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
        for (model_sigma_m, verdict) in [(0.5, Verdict::Ok), (0.35, Verdict::UnderBound)] {
            let t = table(model_sigma_m);
            let mut check = RestartedCheck::new(config).expect("valid");
            for (i, elevation_deg) in [17.0, 47.0].into_iter().enumerate() {
                for (a, mut arc) in white_arcs(0.5, 12, 300, elevation_deg)
                    .into_iter()
                    .enumerate()
                {
                    // Arcs of the second bin later in time than the first's.
                    for s in &mut arc {
                        s.t_ns += (i * 1000 + a) as i64 * 1_000_000_000_000;
                    }
                    check.add_arc(&t, &key, &arc).expect("checks");
                }
            }
            let m = check.models().next().expect("model");
            assert!(m.cells().iter().all(|c| !c.judged && c.arcs == 12));
            let classes = m.age_classes();
            assert_eq!(classes.len(), 4);
            for c in &classes {
                let p = c.propagated;
                assert_eq!(p.arcs, 24, "{c:?}");
                assert!(p.judged, "{c:?}");
                assert_eq!(p.verdict, Some(verdict), "{c:?}");
                let expected = 0.5 / model_sigma_m;
                let r = p.ratio.expect("ratio");
                assert!(
                    (r - expected).abs() < 4.0 * p.ratio_se.expect("se"),
                    "{c:?}"
                );
                // The table has no direct calibration.
                assert!(c.direct.is_none());
            }
        }
    }

    #[test]
    fn cells_with_few_arcs_are_not_judged() {
        let check = run(0.5, 0.35, 5);
        let m = check.models().next().expect("one model");
        assert!(m.cells().iter().all(|c| !c.judged && c.arcs == 5));
        assert_eq!(check.verdict_counts(), (0, 0, 0));
    }

    #[test]
    fn short_arcs_and_unknown_systems_are_counted_not_checked() {
        let mut check = RestartedCheck::new(CheckConfig::new(DT_S, T_S)).expect("valid");
        let t = table(0.5);
        let arcs = white_arcs(0.5, 2, 300, 47.0);
        let gps = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
        assert_eq!(check.add_arc(&t, &gps, &arcs[0]), Ok(ArcCheck::TooShort));
        let mut config = CheckConfig::new(DT_S, T_S);
        config.min_arc_s = 0.0;
        let mut check2 = RestartedCheck::new(config).expect("valid");
        let gal = ModelKey::new('E', "C1C+C5Q", Combination::IonoFree);
        assert_eq!(check2.add_arc(&t, &gal, &arcs[1]), Ok(ArcCheck::NoModel));
        // Another GPS signal pair falls back to the system's model and says which served.
        let other = ModelKey::new('G', "C1W+C2W", Combination::IonoFree);
        assert_eq!(check2.add_arc(&t, &other, &arcs[1]), Ok(ArcCheck::Used));
        let m = check2.models().next().expect("one model");
        assert_eq!((m.key(), m.table_signals()), (&other, "C1C+C2W"));
        assert_eq!(check.arcs_left_out(), (1, 0));
        assert_eq!(check2.arcs_left_out(), (0, 1));
    }

    #[test]
    fn invalid_settings_are_refused() {
        let mut c = CheckConfig::new(DT_S, T_S);
        c.max_epochs = 0;
        assert!(RestartedCheck::new(c).is_err());
        let c = CheckConfig::new(f64::NAN, T_S);
        assert!(RestartedCheck::new(c).is_err());
    }
}
