//! The calibration table: per (system, signals, combination) an elevation model plus, per
//! elevation bin, the direct calibration of the converged smoothed error and the diagnostics
//! of the fit. JSON layout: docs/calibration-table.md.

use std::fmt;
use std::str::FromStr;

use crate::error::{TableLocation, TableProblem};
use crate::{ElevationModel, Error, ErrorModel, ModelParams};

/// The `format` string of the table layout this version reads and writes.
pub const FORMAT: &str = "pvt-calibration/1";

/// Which code/phase combination a model describes (ALGORITHM.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Combination {
    /// Iono-free code and phase (`"iono-free"`).
    IonoFree,
    /// Single-frequency code with the divergence-free dual-frequency phase
    /// (`"divergence-free"`).
    DivergenceFree,
    /// Single-frequency code and phase (`"single"`).
    Single,
}

impl Combination {
    /// Every combination, in table order.
    pub const ALL: [Combination; 3] = [
        Combination::IonoFree,
        Combination::DivergenceFree,
        Combination::Single,
    ];

    /// The JSON name: `"iono-free"`, `"divergence-free"` or `"single"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Combination::IonoFree => "iono-free",
            Combination::DivergenceFree => "divergence-free",
            Combination::Single => "single",
        }
    }
}

impl fmt::Display for Combination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Combination {
    type Err = TableProblem;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Combination::ALL
            .into_iter()
            .find(|c| c.as_str() == s)
            .ok_or_else(|| TableProblem::UnknownCombination(s.to_string()))
    }
}

/// Identifies one model of a table: constellation, signals and combination.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ModelKey {
    /// RINEX constellation letter (`'G'`, `'E'`, ...).
    pub system: char,
    /// The RINEX 3 observation codes used, joined by `+` (`"C1C+C2W"`; `"C1C"` single).
    pub signals: String,
    /// The combination.
    pub combination: Combination,
}

impl ModelKey {
    /// A key.
    pub fn new(system: char, signals: impl Into<String>, combination: Combination) -> Self {
        ModelKey {
            system,
            signals: signals.into(),
            combination,
        }
    }

    /// The key as a file-name stem, `<system>_<signals with - for +>_<combination>`
    /// (`G_C1C-C2W_iono-free`: the calibration and validation plots' names).
    pub fn file_stem(&self) -> String {
        format!(
            "{}_{}_{}",
            self.system,
            self.signals.replace('+', "-"),
            self.combination.as_str()
        )
    }
}

impl fmt::Display for ModelKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {} {}", self.system, self.signals, self.combination)
    }
}

/// Which bounds a bin's fit ended on, and whether σ_WN² had to be clamped (ALGORITHM.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FitFlags {
    /// σ_GM² ended at 0 (`"sigma_gm_min"`): no correlated part seen.
    pub sigma_gm_at_min: bool,
    /// σ_GM² ended at R(0) - σ_NF² (`"sigma_gm_max"`): the ACF falls faster than one
    /// exponential allows at this sampling.
    pub sigma_gm_at_max: bool,
    /// τ ended at its lower bound (`"tau_min"`).
    pub tau_at_min: bool,
    /// τ ended at its upper bound (`"tau_max"`).
    pub tau_at_max: bool,
    /// R(0) - σ_GM² - σ_NF² was negative and σ_WN was set to 0 (`"white_noise_clamped"`).
    pub white_noise_clamped: bool,
}

impl FitFlags {
    const NAMES: [&'static str; 5] = [
        "sigma_gm_min",
        "sigma_gm_max",
        "tau_min",
        "tau_max",
        "white_noise_clamped",
    ];

    fn bits(&self) -> [bool; 5] {
        [
            self.sigma_gm_at_min,
            self.sigma_gm_at_max,
            self.tau_at_min,
            self.tau_at_max,
            self.white_noise_clamped,
        ]
    }

    /// True if the fit ended on any bound (σ_GM² or τ).
    pub fn on_bound(&self) -> bool {
        self.sigma_gm_at_min || self.sigma_gm_at_max || self.tau_at_min || self.tau_at_max
    }

    /// True if any flag is set.
    pub fn any(&self) -> bool {
        self.bits().iter().any(|&b| b)
    }

    /// The set flags by their JSON names.
    pub fn names(&self) -> Vec<&'static str> {
        Self::NAMES
            .iter()
            .zip(self.bits())
            .filter(|(_, b)| *b)
            .map(|(n, _)| *n)
            .collect()
    }

    /// From JSON names; the unknown name is the error.
    pub fn from_names<'a>(names: impl IntoIterator<Item = &'a str>) -> Result<Self, String> {
        let mut f = FitFlags::default();
        for n in names {
            match n {
                "sigma_gm_min" => f.sigma_gm_at_min = true,
                "sigma_gm_max" => f.sigma_gm_at_max = true,
                "tau_min" => f.tau_at_min = true,
                "tau_max" => f.tau_at_max = true,
                "white_noise_clamped" => f.white_noise_clamped = true,
                other => return Err(other.to_string()),
            }
        }
        Ok(f)
    }
}

/// One point of a bin's reconstructed auto-correlation (the paper's Figure 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcfPoint {
    /// The lag τ' (s).
    pub lag_s: f64,
    /// Number of sample pairs at this lag in the bin.
    pub n_pairs: u64,
    /// De-correlation D(τ') = ½ E[(y(t+τ') - y(t))²] (m²).
    pub decorrelation_m2: f64,
    /// Reconstructed auto-correlation R(τ') = R(0) - D(τ') (m², R(0) bias-corrected).
    pub acf_m2: f64,
}

/// The straight-line first guess through R(τ') - σ_NF² at the smallest lags (the paper's
/// Figure 3): R ≈ intercept + slope·τ', so σ_GM² ≈ intercept and τ ≈ -intercept/slope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Intercept (m²).
    pub intercept_m2: f64,
    /// Slope (m²/s).
    pub slope_m2_s: f64,
    /// Largest lag the line was fitted through (s).
    pub max_lag_s: f64,
}

/// One elevation bin of a calibrated model.
///
/// Only [`ElevationModel`]-relevant fields (`elevation_deg`, `params`) are required; the rest
/// are what a calibration measured (`None` / 0 in hand-written or built-in tables).
/// Validated when the bins become a [`CalibratedModel`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CalibrationBin {
    /// Bin centre: the elevation the parameters belong to (deg).
    pub elevation_deg: f64,
    /// Lower bin edge (deg), if the bin came from data.
    pub elevation_min_deg: Option<f64>,
    /// Upper bin edge (deg), if the bin came from data.
    pub elevation_max_deg: Option<f64>,
    /// The fitted model parameters σ_WN, σ_GM, τ, σ_NF.
    pub params: ModelParams,
    /// Direct calibration: std of the converged (k·dt ≥ 3T) smoothed code-minus-carrier for
    /// the table's smoothing constant (m).
    pub sigma_smoothed_m: Option<f64>,
    /// Measured sqrt(R(0)) of the arc-mean-removed code-minus-carrier, bias-corrected (m).
    pub sigma_total_m: Option<f64>,
    /// Raw samples in the bin.
    pub n_samples: u64,
    /// Arcs with at least one sample in the bin.
    pub n_arcs: u64,
    /// Converged smoothed samples behind `sigma_smoothed_m`.
    pub n_smoothed: u64,
    /// Mean of the arc-mean-removed code-minus-carrier in the bin: an elevation-dependent
    /// code bias, not noise (m).
    pub mean_cmc_m: Option<f64>,
    /// Expected variance of the arc means under the fitted model, i.e. how much arc-mean
    /// removal lowered the sample variance; added back to R(0) (m²).
    pub mean_removal_bias_m2: Option<f64>,
    /// RMS of the exponential fit's residuals over the lags (m²).
    pub fit_rms_m2: Option<f64>,
    /// The straight-line first guess.
    pub first_guess: Option<LineFit>,
    /// The reconstructed auto-correlation per lag.
    pub acf: Vec<AcfPoint>,
    /// Bound and clamp flags of the fit.
    pub flags: FitFlags,
}

impl CalibrationBin {
    /// A bin with only the model and, optionally, the direct calibration.
    pub fn new(elevation_deg: f64, params: ModelParams, sigma_smoothed_m: Option<f64>) -> Self {
        CalibrationBin {
            elevation_deg,
            elevation_min_deg: None,
            elevation_max_deg: None,
            params,
            sigma_smoothed_m,
            sigma_total_m: None,
            n_samples: 0,
            n_arcs: 0,
            n_smoothed: 0,
            mean_cmc_m: None,
            mean_removal_bias_m2: None,
            fit_rms_m2: None,
            first_guess: None,
            acf: Vec::new(),
            flags: FitFlags::default(),
        }
    }
}

/// A validated model of one (system, signals, combination): an [`ElevationModel`] plus the
/// per-bin direct calibration and diagnostics.
///
/// Invariants: at least one bin; centres finite in [-90, 90] and strictly increasing; every
/// σ finite and ≥ 0; edges, when given, around their centre.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedModel {
    key: ModelKey,
    bins: Vec<CalibrationBin>,
    model: ElevationModel,
    smoothed: Vec<(f64, f64)>,
    mean_cmc: Vec<(f64, f64)>,
}

impl CalibratedModel {
    /// Validated model.
    pub fn new(key: ModelKey, bins: Vec<CalibrationBin>) -> Result<Self, Error> {
        Self::validated(None, key, bins)
    }

    pub(crate) fn validated(
        index: Option<usize>,
        key: ModelKey,
        bins: Vec<CalibrationBin>,
    ) -> Result<Self, Error> {
        let name = key.to_string();
        let at = |bin: Option<(usize, f64)>, field: &'static str| TableLocation {
            model_index: index,
            model: Some(name.clone()),
            bin,
            field,
        };
        let fail = |bin, field, problem| Error::InvalidTable {
            at: at(bin, field),
            problem,
        };
        if !key.system.is_ascii_uppercase() {
            return Err(fail(
                None,
                "system",
                TableProblem::BadSystem(key.system.to_string()),
            ));
        }
        if key.signals.trim().is_empty() {
            return Err(fail(None, "signals", TableProblem::EmptySignals));
        }
        if bins.is_empty() {
            return Err(fail(None, "bins", TableProblem::NoBins));
        }
        for (j, b) in bins.iter().enumerate() {
            let e = b.elevation_deg;
            if !e.is_finite() {
                return Err(fail(
                    Some((j, e)),
                    "elevation_deg",
                    TableProblem::NotFinite(e),
                ));
            }
            let here = Some((j, e));
            if !(-90.0..=90.0).contains(&e) {
                return Err(fail(
                    here,
                    "elevation_deg",
                    TableProblem::ElevationOutOfRange(e),
                ));
            }
            for (field, v, below) in [
                ("elevation_min_deg", b.elevation_min_deg, true),
                ("elevation_max_deg", b.elevation_max_deg, false),
            ] {
                if let Some(x) = v {
                    if !x.is_finite() {
                        return Err(fail(here, field, TableProblem::NotFinite(x)));
                    }
                    let ok = if below {
                        x <= e && x >= -90.0
                    } else {
                        x >= e && x <= 90.0
                    };
                    if !ok {
                        return Err(fail(here, field, TableProblem::ElevationOutOfRange(x)));
                    }
                }
            }
            for (field, v) in [
                ("sigma_smoothed_m", b.sigma_smoothed_m),
                ("sigma_total_m", b.sigma_total_m),
                ("mean_removal_bias_m2", b.mean_removal_bias_m2),
                ("fit_rms_m2", b.fit_rms_m2),
            ] {
                if let Some(x) = v {
                    non_negative(x).map_err(|p| fail(here, field, p))?;
                }
            }
            if let Some(x) = b.mean_cmc_m {
                if !x.is_finite() {
                    return Err(fail(here, "mean_cmc_m", TableProblem::NotFinite(x)));
                }
            }
            if let Some(l) = &b.first_guess {
                for (field, x) in [
                    ("first_guess.intercept_m2", l.intercept_m2),
                    ("first_guess.slope_m2_s", l.slope_m2_s),
                    ("first_guess.max_lag_s", l.max_lag_s),
                ] {
                    if !x.is_finite() {
                        return Err(fail(here, field, TableProblem::NotFinite(x)));
                    }
                }
            }
            for p in &b.acf {
                if !p.lag_s.is_finite() || p.lag_s <= 0.0 {
                    return Err(fail(here, "acf.lag_s", TableProblem::NotPositive(p.lag_s)));
                }
                non_negative(p.decorrelation_m2)
                    .map_err(|q| fail(here, "acf.decorrelation_m2", q))?;
                if !p.acf_m2.is_finite() {
                    return Err(fail(here, "acf.acf_m2", TableProblem::NotFinite(p.acf_m2)));
                }
            }
            if j > 0 {
                let prev = bins[j - 1].elevation_deg;
                if e <= prev {
                    return Err(fail(
                        here,
                        "elevation_deg",
                        TableProblem::Unsorted {
                            previous_deg: prev,
                            next_deg: e,
                        },
                    ));
                }
            }
        }
        let model =
            ElevationModel::new(bins.iter().map(|b| (b.elevation_deg, b.params)).collect())?;
        let smoothed = bins
            .iter()
            .filter_map(|b| b.sigma_smoothed_m.map(|s| (b.elevation_deg, s)))
            .collect();
        let mean_cmc = bins
            .iter()
            .filter_map(|b| b.mean_cmc_m.map(|s| (b.elevation_deg, s)))
            .collect();
        Ok(CalibratedModel {
            key,
            bins,
            model,
            smoothed,
            mean_cmc,
        })
    }

    /// System, signals and combination.
    pub fn key(&self) -> &ModelKey {
        &self.key
    }

    /// The bins, sorted by elevation.
    pub fn bins(&self) -> &[CalibrationBin] {
        &self.bins
    }

    /// The error model (σ_WN, σ_GM, τ, σ_NF by elevation) for the propagator.
    pub fn error_model(&self) -> &ElevationModel {
        &self.model
    }

    /// Direct calibration: σ of the converged smoothed range at an elevation (m), linearly
    /// interpolated between the centres of the bins that have one, clamped at the ends.
    /// `None` when no bin has it.
    pub fn sigma_smoothed_m_at_deg(&self, elevation_deg: f64) -> Option<f64> {
        interpolate(&self.smoothed, elevation_deg)
    }

    /// [`Self::sigma_smoothed_m_at_deg`] with the elevation in radians.
    pub fn sigma_smoothed_m_at(&self, elevation_rad: f64) -> Option<f64> {
        self.sigma_smoothed_m_at_deg(elevation_rad.to_degrees())
    }

    /// The elevation-dependent mean of the arc-mean-removed code-minus-carrier (m),
    /// interpolated like the model. `None` when no bin has it.
    pub fn mean_cmc_m_at_deg(&self, elevation_deg: f64) -> Option<f64> {
        interpolate(&self.mean_cmc, elevation_deg)
    }
}

impl ErrorModel for CalibratedModel {
    fn params_at(&self, elevation_rad: f64) -> ModelParams {
        self.model.params_at(elevation_rad)
    }
}

/// A validated calibration table: models for several (system, signals, combination), the
/// smoothing constant the direct calibration is for, and the sampling interval the model's
/// white/Gauss-Markov split is valid for.
///
/// Invariants: at least one model; no two with the same key; `smoothing_s` > 0;
/// `interval_s` > 0 when given.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationTable {
    smoothing_s: f64,
    interval_s: Option<f64>,
    description: Option<String>,
    models: Vec<CalibratedModel>,
}

impl CalibrationTable {
    /// Validated table. `interval_s` is the epoch spacing the table was calibrated at
    /// (`None`: not tied to one).
    pub fn new(
        smoothing_s: f64,
        interval_s: Option<f64>,
        models: Vec<CalibratedModel>,
    ) -> Result<Self, Error> {
        let fail = |field, problem| Error::InvalidTable {
            at: TableLocation::top(field),
            problem,
        };
        positive(smoothing_s).map_err(|p| fail("smoothing_s", p))?;
        if let Some(dt) = interval_s {
            positive(dt).map_err(|p| fail("interval_s", p))?;
        }
        if models.is_empty() {
            return Err(fail("models", TableProblem::NoModels));
        }
        for (i, m) in models.iter().enumerate() {
            if let Some(first) = models[..i].iter().position(|o| o.key == m.key) {
                return Err(Error::InvalidTable {
                    at: TableLocation {
                        model_index: Some(i),
                        model: Some(m.key.to_string()),
                        bin: None,
                        field: "system",
                    },
                    problem: TableProblem::Duplicate { first },
                });
            }
        }
        Ok(CalibrationTable {
            smoothing_s,
            interval_s,
            description: None,
            models,
        })
    }

    /// The same table with a free-text description (where it came from).
    pub fn with_description(mut self, description: impl Into<String>) -> Self {
        self.description = Some(description.into());
        self
    }

    /// The format string written with the table ([`FORMAT`]).
    pub fn format(&self) -> &'static str {
        FORMAT
    }

    /// Hatch time constant T the direct calibration `sigma_smoothed_m` is for (s).
    pub fn smoothing_s(&self) -> f64 {
        self.smoothing_s
    }

    /// Epoch spacing the table was calibrated at (s): the white/Gauss-Markov split holds for
    /// filters at this spacing. `None`: not tied to one.
    pub fn interval_s(&self) -> Option<f64> {
        self.interval_s
    }

    /// Free-text description, if any.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// All models, in table order.
    pub fn models(&self) -> &[CalibratedModel] {
        &self.models
    }

    /// The model for `system` and `combination`: with `Some(signals)` the exact match only,
    /// with `None` the first model of that system and combination.
    pub fn model(
        &self,
        system: char,
        signals: Option<&str>,
        combination: Combination,
    ) -> Option<&CalibratedModel> {
        self.models.iter().find(|m| {
            m.key.system == system
                && m.key.combination == combination
                && signals.map_or(true, |s| m.key.signals == s)
        })
    }

    /// The exact model if there is one, else the first of the same system and combination
    /// (the built-in table names one signal pair per system; a receiver may track others).
    pub fn model_or_fallback(
        &self,
        system: char,
        signals: &str,
        combination: Combination,
    ) -> Option<&CalibratedModel> {
        self.model(system, Some(signals), combination)
            .or_else(|| self.model(system, None, combination))
    }
}

fn non_negative(x: f64) -> Result<(), TableProblem> {
    if !x.is_finite() {
        Err(TableProblem::NotFinite(x))
    } else if x < 0.0 {
        Err(TableProblem::Negative(x))
    } else {
        Ok(())
    }
}

fn positive(x: f64) -> Result<(), TableProblem> {
    if !x.is_finite() {
        Err(TableProblem::NotFinite(x))
    } else if x <= 0.0 {
        Err(TableProblem::NotPositive(x))
    } else {
        Ok(())
    }
}

/// Linear interpolation through (x, y) points sorted by x, clamped at the ends (a NaN `x`
/// takes the first point).
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn interpolate(points: &[(f64, f64)], x: f64) -> Option<f64> {
    let (first, last) = (points.first()?, points.last()?);
    if !(x > first.0) {
        return Some(first.1);
    }
    if x >= last.0 {
        return Some(last.1);
    }
    let i = points.partition_point(|p| p.0 <= x);
    let (a, b) = (points[i - 1], points[i]);
    Some(a.1 + (x - a.0) / (b.0 - a.0) * (b.1 - a.1))
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_key_names_its_files() {
        let k = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
        assert_eq!(
            k.file_stem(),
            format!("G_C1C-C2W_{}", Combination::IonoFree.as_str())
        );
        let single = ModelKey::new('E', "C1C", Combination::Single);
        assert_eq!(
            single.file_stem(),
            format!("E_C1C_{}", Combination::Single.as_str())
        );
    }

    use super::*;

    fn p(wn: f64, gm: f64, tau: f64, nf: f64) -> ModelParams {
        ModelParams::new(wn, gm, tau, nf).expect("valid test parameters")
    }

    fn two_bins() -> Vec<CalibrationBin> {
        vec![
            CalibrationBin::new(10.0, p(0.4, 0.6, 50.0, 0.02), Some(0.3)),
            CalibrationBin::new(30.0, p(0.2, 0.3, 100.0, 0.02), Some(0.1)),
        ]
    }

    #[test]
    fn lookup_by_key_and_fallback() {
        let g = CalibratedModel::new(
            ModelKey::new('G', "C1C+C2W", Combination::IonoFree),
            two_bins(),
        )
        .expect("valid model");
        let table = CalibrationTable::new(100.0, Some(30.0), vec![g]).expect("valid table");
        assert!(table
            .model('G', Some("C1C+C2W"), Combination::IonoFree)
            .is_some());
        assert!(table.model('G', None, Combination::IonoFree).is_some());
        assert!(table
            .model('G', Some("C1W+C2W"), Combination::IonoFree)
            .is_none());
        assert!(table.model('E', None, Combination::IonoFree).is_none());
        assert!(table.model('G', None, Combination::Single).is_none());
        let m = table
            .model_or_fallback('G', "C1W+C2W", Combination::IonoFree)
            .expect("fallback to the G iono-free model");
        assert!((m.sigma_smoothed_m_at_deg(20.0).expect("has direct σ") - 0.2).abs() < 1e-12);
        assert_eq!(m.sigma_smoothed_m_at_deg(0.0), Some(0.3));
        assert_eq!(m.sigma_smoothed_m_at_deg(90.0), Some(0.1));
        assert_eq!(
            m.params_at(20f64.to_radians()),
            m.error_model().params_at_deg(20.0)
        );
        assert_eq!(m.mean_cmc_m_at_deg(20.0), None);
    }

    #[test]
    fn rejects_unsorted_duplicate_and_bad_values() {
        let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
        let mut bins = two_bins();
        bins.swap(0, 1);
        match CalibratedModel::new(key.clone(), bins) {
            Err(Error::InvalidTable { at, problem }) => {
                assert_eq!(at.bin.map(|b| b.0), Some(1));
                assert!(matches!(problem, TableProblem::Unsorted { .. }));
            }
            other => panic!("expected unsorted bins, got {other:?}"),
        }
        let mut bins = two_bins();
        bins[1].sigma_smoothed_m = Some(-0.1);
        let err = CalibratedModel::new(key.clone(), bins).expect_err("negative σ");
        assert_eq!(
            err.to_string(),
            "model G C1C+C2W iono-free bins[1] (elevation 30 deg) sigma_smoothed_m: negative value -0.1"
        );
        let m = CalibratedModel::new(key, two_bins()).expect("valid model");
        let dup = CalibrationTable::new(100.0, None, vec![m.clone(), m]).expect_err("duplicate");
        assert!(matches!(
            dup,
            Error::InvalidTable {
                problem: TableProblem::Duplicate { first: 0 },
                ..
            }
        ));
        assert!(CalibrationTable::new(0.0, None, vec![]).is_err());
    }

    #[test]
    fn flags_round_trip_through_names() {
        let f = FitFlags {
            sigma_gm_at_max: true,
            tau_at_min: true,
            ..FitFlags::default()
        };
        assert_eq!(f.names(), vec!["sigma_gm_max", "tau_min"]);
        assert_eq!(FitFlags::from_names(f.names()), Ok(f));
        assert_eq!(FitFlags::from_names(["nope"]), Err("nope".to_string()));
        assert!(f.on_bound());
    }
}
