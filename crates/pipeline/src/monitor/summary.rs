//! The summary of a monitor run: moments per satellite, constellation, elevation bin and
//! filter age, the sampling tests and the correlation times, from the spilled residuals.

use std::collections::BTreeMap;

use obs::{Constellation, Sat};
use pvt::monitor::{
    sat_means_chi2, sum_start, ArcSplitter, Correlation, MomentSums, Moments, Residual, SatSummary,
    SatSums,
};
use serde::Serialize;
use stochastic::ModelParams;

use super::spilled::Spilled;

/// Width of the elevation bins of the summary (deg).
pub const ELEVATION_BIN_DEG: f64 = 10.0;
/// Filter-age classes of the summary.
pub const AGE_CLASSES: [(&str, u32, u32); 5] = [
    ("k=1", 1, 1),
    ("k=2-4", 2, 4),
    ("k=5-10", 5, 10),
    ("k=11-100", 11, 100),
    ("k>100", 101, u32::MAX),
];

/// Per constellation.
#[derive(Debug, Clone, Serialize)]
pub struct SystemSummary {
    /// Constellation letter.
    pub system: String,
    /// Moments.
    #[serde(flatten)]
    pub moments: Moments,
    /// Mean integrated correlation time of the model (s): what the tests use.
    pub correlation_model_s: f64,
    /// Integrated correlation time of the normalised residuals with each arc's mean removed,
    /// measured (s): for comparison (arc-mean removal and the cut at ρ < 0.05 make it short).
    pub correlation_measured_s: f64,
    /// RMS over satellites of the per-satellite mean residual (m).
    pub rms_sat_mean_m: f64,
    /// The same without the code-bias correction ([`SatSummary::mean_nobias_m`]; m).
    pub rms_sat_mean_nobias_m: f64,
    /// What the model expects of it: RMS of the slow σ (signal in space, troposphere, noise
    /// floor) over the samples (m).
    pub model_slow_sigma_m: f64,
    /// Σ over satellites of (mean / se_mean)²: χ² with one degree of freedom per satellite
    /// under the model.
    pub sat_mean_chi2: f64,
    /// Satellites in that sum.
    pub sat_mean_dof: usize,
    /// The χ² quantile at 1 - 0.27 % (the two-sided 3σ of one satellite).
    pub sat_mean_chi2_limit: f64,
    /// The per-satellite means spread more than the model allows (typically: the
    /// signal-in-space σ of the constellation is too small for these data).
    pub sat_means_far: bool,
}

/// Per elevation bin or filter-age class.
#[derive(Debug, Clone, Serialize)]
pub struct BinSummary {
    /// Bin label (`10-20` deg, or `k=2-4`).
    pub bin: String,
    /// Moments.
    #[serde(flatten)]
    pub moments: Moments,
}

/// Everything the summary holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Per constellation.
    pub per_constellation: Vec<SystemSummary>,
    /// Per satellite.
    pub per_satellite: Vec<SatSummary>,
    /// Per elevation bin.
    pub per_elevation_bin: Vec<BinSummary>,
    /// Per filter-age class.
    pub per_filter_age: Vec<BinSummary>,
    /// Satellites whose mean or std is far from the model's expectation.
    pub far_from_model: Vec<String>,
    /// Whether code biases corrected any residual (`--bias`): the table then shows the means
    /// before the correction too.
    pub code_biases: bool,
}

/// Per constellation, gathered one residual at a time.
#[derive(Debug, Clone)]
struct SystemSums {
    moments: MomentSums,
    sum_tau: f64,
    sum_slow_var: f64,
    correlation: Correlation,
}

impl Default for SystemSums {
    fn default() -> Self {
        SystemSums {
            moments: MomentSums::default(),
            sum_tau: sum_start(),
            sum_slow_var: sum_start(),
            correlation: Correlation::default(),
        }
    }
}

fn elevation_bin(r: &Residual) -> i64 {
    (r.elevation_rad.to_degrees() / ELEVATION_BIN_DEG).floor() as i64
}

fn age_class(k: u32) -> Option<usize> {
    AGE_CLASSES
        .iter()
        .position(|(_, lo, hi)| (*lo..=*hi).contains(&k))
}

/// The summary of the spilled residuals: two passes in the order computed (moments of every
/// group), one satellite after the other (the correlation of the fast part per constellation,
/// over arcs of consecutive epochs).
pub fn summarise(
    spilled: &mut Spilled,
    models: &BTreeMap<Constellation, Vec<ModelParams>>,
    dt_s: f64,
) -> anyhow::Result<Summary> {
    let mut sats: BTreeMap<Sat, SatSums> = BTreeMap::new();
    let mut systems: BTreeMap<Constellation, SystemSums> = BTreeMap::new();
    let mut bins: BTreeMap<i64, MomentSums> = BTreeMap::new();
    let mut ages: Vec<MomentSums> = vec![MomentSums::default(); AGE_CLASSES.len()];
    let mut code_biases = false;
    spilled.for_each(models, dt_s, &mut |r| {
        code_biases |= r.residual_nobias_m != r.residual_m;
        sats.entry(r.sat).or_default().add(r);
        let s = systems.entry(r.sat.system).or_default();
        s.moments.add(r);
        s.sum_tau += r.correlation_samples;
        s.sum_slow_var += r.slow_share * r.sigma_m * r.sigma_m;
        bins.entry(elevation_bin(r)).or_default().add(r);
        if let Some(a) = age_class(r.k) {
            ages[a].add(r);
        }
    })?;
    let all_moments = sats
        .values_mut()
        .map(|s| &mut s.moments)
        .chain(systems.values_mut().map(|s| &mut s.moments))
        .chain(bins.values_mut())
        .chain(ages.iter_mut());
    all_moments.for_each(MomentSums::start_second_pass);
    spilled.for_each(models, dt_s, &mut |r| {
        if let Some(s) = sats.get_mut(&r.sat) {
            s.moments.add_again(r);
        }
        if let Some(s) = systems.get_mut(&r.sat.system) {
            s.moments.add_again(r);
        }
        if let Some(b) = bins.get_mut(&elevation_bin(r)) {
            b.add_again(r);
        }
        if let Some(a) = age_class(r.k) {
            ages[a].add_again(r);
        }
    })?;
    // Correlation of the fast part per constellation: arcs of consecutive epochs.
    for sat in spilled.sats() {
        let mut split = ArcSplitter::new(1.5 * dt_s);
        let mut arc: Vec<f64> = Vec::new();
        let Some(sys) = systems.get_mut(&sat.system) else {
            continue;
        };
        spilled.of_sat(sat, models, dt_s, &mut |r| {
            if split.starts_arc(r.time) && !arc.is_empty() {
                sys.correlation.add_arc(&arc);
                arc.clear();
            }
            arc.push(r.normalised());
        })?;
        sys.correlation.add_arc(&arc);
    }
    let per_satellite: Vec<SatSummary> = sats.iter().map(|(sat, s)| s.summary(*sat)).collect();
    let per_constellation = systems
        .iter()
        .map(|(sys, s)| {
            let t = s.correlation.finish().0;
            let sats: Vec<&SatSummary> = per_satellite
                .iter()
                .filter(|p| p.sat.starts_with(sys.letter()))
                .collect();
            let test = sat_means_chi2(&sats);
            let dof = test.dof;
            let n = s.moments.count().max(1) as f64;
            SystemSummary {
                system: sys.letter().to_string(),
                moments: s.moments.moments(),
                correlation_model_s: s.sum_tau / n * dt_s,
                correlation_measured_s: t * dt_s,
                rms_sat_mean_m: (sats.iter().map(|p| p.moments.mean_m.powi(2)).sum::<f64>()
                    / dof.max(1) as f64)
                    .sqrt(),
                rms_sat_mean_nobias_m: (sats.iter().map(|p| p.mean_nobias_m.powi(2)).sum::<f64>()
                    / dof.max(1) as f64)
                    .sqrt(),
                model_slow_sigma_m: (s.sum_slow_var / n).sqrt(),
                sat_mean_chi2: test.chi2,
                sat_mean_dof: dof,
                sat_mean_chi2_limit: test.limit,
                sat_means_far: test.far,
            }
        })
        .collect();
    let per_elevation_bin = bins
        .iter()
        .map(|(b, m)| BinSummary {
            bin: format!(
                "{}-{}",
                *b as f64 * ELEVATION_BIN_DEG,
                (*b + 1) as f64 * ELEVATION_BIN_DEG
            ),
            moments: m.moments(),
        })
        .collect();
    let per_filter_age = AGE_CLASSES
        .iter()
        .zip(&ages)
        .map(|((name, _, _), m)| BinSummary {
            bin: (*name).to_string(),
            moments: m.moments(),
        })
        .filter(|b| b.moments.count > 0)
        .collect();
    let far_from_model = per_satellite
        .iter()
        .filter(|s| s.far)
        .map(|s| s.sat.clone())
        .collect();
    Ok(Summary {
        per_constellation,
        per_satellite,
        per_elevation_bin,
        per_filter_age,
        far_from_model,
        code_biases,
    })
}
