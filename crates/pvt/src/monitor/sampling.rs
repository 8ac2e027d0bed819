//! The sampling test of one satellite's residuals against the model.

use obs::Sat;

use super::correlation::ArcSplitter;
use super::moments::{sum_start, MomentSums, Moments};
use super::residual::Residual;

/// A satellite is listed when its mean or std lies further than this many standard errors from
/// the value expected under the model.
pub const FAR_Z: f64 = 3.0;
/// The two-sided probability of [`FAR_Z`] under a normal law.
pub const FAR_P: f64 = 0.0027;
/// Samples of one satellite further apart than this belong to different passes, whose
/// signal-in-space and troposphere errors are taken as independent (s).
pub const PASS_GAP_S: f64 = 1800.0;

/// One satellite's summary with the test against (0, 1).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SatSummary {
    /// Satellite.
    pub sat: String,
    /// Moments of its residuals.
    #[cfg_attr(feature = "serde", serde(flatten))]
    pub moments: Moments,
    /// Mean residual without the code-bias correction (m; [`Residual::residual_nobias_m`]):
    /// `mean_m` without bias files.
    pub mean_nobias_m: f64,
    /// Passes (separated by more than 30 min).
    pub passes: usize,
    /// Mean model correlation time of the fast part (samples).
    pub correlation_samples: f64,
    /// Mean slow share of σ² (signal in space, troposphere, noise floor).
    pub slow_share: f64,
    /// Standard error of the mean under the model.
    pub se_mean: f64,
    /// Expected std under the model (below 1 because a pass's slow error is partly in the mean).
    pub expected_std: f64,
    /// Standard error of the std under the model.
    pub se_std: f64,
    /// |mean| > 3 se_mean or |std - expected_std| > 3 se_std.
    pub far: bool,
    /// Which test failed: `mean`, `std high`, `std low` (joined by `, `), empty when none.
    pub far_reason: String,
}

/// What the sampling test of one satellite needs, gathered one residual at a time.
#[derive(Debug, Clone)]
pub struct SatSums {
    /// The moments of its residuals.
    pub moments: MomentSums,
    /// Samples per pass (split at [`PASS_GAP_S`]).
    passes: Vec<usize>,
    split: ArcSplitter,
    sum_slow: f64,
    sum_tau: f64,
    sum_nobias_m: f64,
}

impl Default for SatSums {
    fn default() -> Self {
        SatSums {
            moments: MomentSums::default(),
            passes: Vec::new(),
            split: ArcSplitter::new(PASS_GAP_S),
            sum_slow: sum_start(),
            sum_tau: sum_start(),
            sum_nobias_m: sum_start(),
        }
    }
}

impl SatSums {
    /// One residual, in time order.
    pub fn add(&mut self, r: &Residual) {
        self.moments.add(r);
        if self.split.starts_arc(r.time) {
            self.passes.push(0);
        }
        if let Some(p) = self.passes.last_mut() {
            *p += 1;
        }
        self.sum_slow += r.slow_share;
        self.sum_tau += r.correlation_samples;
        self.sum_nobias_m += r.residual_nobias_m;
    }

    /// The sampling test of the satellite, with the model's correlation time of each sample.
    pub fn summary(&self, sat: Sat) -> SatSummary {
        let m = self.moments.moments();
        let n = self.moments.count().max(1) as f64;
        let slow = self.sum_slow / n;
        // Σ_p (N_p/N)²: the weight of the per-pass constant part in the mean.
        let pass_weight: f64 = self.passes.iter().map(|&p| (p as f64 / n).powi(2)).sum();
        let tau = self.sum_tau / n;
        let fast_weight = (tau / n).min(1.0);
        let var_mean = slow * pass_weight + (1.0 - slow) * fast_weight;
        let expected_var = (1.0 - var_mean).max(1e-6);
        // Variance of the sample variance: fast part 2(1-s)²τ/N; slow part (the spread of the
        // per-pass constants about their mean) 2s²(1 - Σw²)Σw², w = N_p/N, which is
        // 2s²(P-1)/P² for P equal passes and 0 for one pass (its constant is all in the mean).
        let var_var = 2.0 * (1.0 - slow).powi(2) * fast_weight
            + 2.0 * slow.powi(2) * (1.0 - pass_weight) * pass_weight;
        let expected_std = expected_var.sqrt();
        let se_mean = var_mean.sqrt();
        let se_std = var_var.sqrt() / (2.0 * expected_std);
        let mut reasons = Vec::new();
        if m.mean.abs() > FAR_Z * se_mean {
            reasons.push("mean");
        }
        if m.std - expected_std > FAR_Z * se_std {
            reasons.push("std high");
        }
        if expected_std - m.std > FAR_Z * se_std {
            reasons.push("std low");
        }
        let far = !reasons.is_empty();
        SatSummary {
            sat: sat.to_string(),
            moments: m,
            mean_nobias_m: self.sum_nobias_m / n,
            passes: self.passes.len(),
            correlation_samples: tau,
            slow_share: slow,
            se_mean,
            expected_std,
            se_std,
            far,
            far_reason: reasons.join(", "),
        }
    }
}

/// The sampling test of one satellite from its residuals in time order.
pub fn sat_summary(sat: Sat, rs: &[&Residual]) -> SatSummary {
    let mut s = SatSums::default();
    rs.iter().for_each(|r| s.add(r));
    s.moments.start_second_pass();
    rs.iter().for_each(|r| s.moments.add_again(r));
    s.summary(sat)
}

/// The χ² test of a constellation's per-satellite means: under the model each satellite's
/// mean / se_mean is a unit normal, so their squares sum to a χ² with one degree of freedom per
/// satellite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeansChi2 {
    /// Σ (mean / se_mean)² over the satellites with se_mean > 0.
    pub chi2: f64,
    /// Satellites.
    pub dof: usize,
    /// The χ² quantile at 1 - [`FAR_P`] for `dof` degrees of freedom (at least one).
    pub limit: f64,
    /// `chi2` above `limit` (with at least one satellite).
    pub far: bool,
}

/// The [`MeansChi2`] test of the satellites `sats` of one constellation.
pub fn sat_means_chi2(sats: &[&SatSummary]) -> MeansChi2 {
    let dof = sats.len();
    let chi2: f64 = sats
        .iter()
        .filter(|p| p.se_mean > 0.0)
        .map(|p| (p.moments.mean / p.se_mean).powi(2))
        .sum();
    let limit = crate::chi_square_quantile(1.0 - FAR_P, dof.max(1));
    MeansChi2 {
        chi2,
        dof,
        limit,
        far: dof > 0 && chi2 > limit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use obs::{Constellation, Epoch, TimeSystem};

    /// Residuals of one satellite: passes of `len` samples 2 h apart, a constant per pass
    /// (share `slow`) plus an AR(1) with coefficient `a` (the rest), normalised to unit σ.
    fn synthetic(
        rng: &mut rand_chacha::ChaCha8Rng,
        passes: usize,
        len: usize,
        slow: f64,
        a: f64,
    ) -> Vec<Residual> {
        use rand::Rng;
        let normal = rand_distr::StandardNormal;
        let tau = (1.0 + a) / (1.0 - a);
        let mut out = Vec::new();
        for p in 0..passes {
            let bias = slow.sqrt() * rng.sample::<f64, _>(normal);
            let mut x: f64 = rng.sample(normal);
            for i in 0..len {
                x = a * x + (1.0 - a * a).sqrt() * rng.sample::<f64, _>(normal);
                let ns = (p as i64 * 7200 + i as i64) * 1_000_000_000;
                out.push(Residual {
                    time: Epoch::from_week_ns_native(2300, ns, TimeSystem::Gpst),
                    sat: Sat::new(Constellation::Gps, 1),
                    elevation_rad: 0.5,
                    azimuth_rad: 0.0,
                    k: 200,
                    residual_m: bias + (1.0 - slow).sqrt() * x,
                    residual_nobias_m: bias + (1.0 - slow).sqrt() * x,
                    sigma_m: 1.0,
                    sigma_smoothed_m: 1.0,
                    sigma_sis_m: 0.0,
                    sigma_tropo_m: 0.0,
                    sigma_iono_m: 0.0,
                    sigma_clock_m: 0.0,
                    clock_lines: 5,
                    slow_share: slow,
                    correlation_samples: tau,
                    alarm: false,
                });
            }
        }
        out
    }

    #[test]
    fn far_rule_standard_errors_match_a_monte_carlo() {
        use rand::SeedableRng;
        // 1500 satellites drawn from the model: (mean / se_mean) and (std - expected) / se_std
        // must have unit spread and the listing rate must be near 2 × 0.27 %.
        const RUNS: usize = 1500;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut zm, mut zs, mut listed) = (Vec::new(), Vec::new(), 0usize);
        for run in 0..RUNS {
            let passes = 1 + run % 3;
            let rs = synthetic(&mut rng, passes, 400, 0.4, 0.95);
            let refs: Vec<&Residual> = rs.iter().collect();
            let s = sat_summary(Sat::new(Constellation::Gps, 1), &refs);
            assert_eq!(s.passes, passes);
            zm.push(s.moments.mean / s.se_mean);
            if passes > 1 {
                zs.push((s.moments.std - s.expected_std) / s.se_std);
            }
            listed += usize::from(s.far);
        }
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let (m, sd) = (rms(&zm), rms(&zs));
        eprintln!("far rule: mean/se RMS {m:.3}, (std - expected)/se RMS {sd:.3}, listed {listed}");
        // Sampling error of an RMS of n unit values: 1/sqrt(2n) ≈ 0.02 (mean), 0.022 (std).
        assert!((0.9..1.1).contains(&m), "mean/se_mean RMS {m}");
        assert!(
            (0.75..1.25).contains(&sd),
            "(std - expected)/se_std RMS {sd}"
        );
        assert!(listed < RUNS * 3 / 100, "{listed} of {RUNS} listed");
    }

    #[test]
    fn a_biased_satellite_is_listed_by_its_mean() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let mut rs = synthetic(&mut rng, 3, 400, 0.0, 0.9);
        for r in &mut rs {
            r.residual_m += 1.0;
        }
        let refs: Vec<&Residual> = rs.iter().collect();
        let s = sat_summary(Sat::new(Constellation::Gps, 1), &refs);
        assert!(s.far && s.far_reason.contains("mean"), "{s:?}");
    }

    fn sat_with(mean: f64, se_mean: f64) -> SatSummary {
        SatSummary {
            sat: "G01".into(),
            moments: Moments {
                mean,
                ..Moments::default()
            },
            mean_nobias_m: 0.0,
            passes: 1,
            correlation_samples: 1.0,
            slow_share: 0.0,
            se_mean,
            expected_std: 1.0,
            se_std: 0.1,
            far: false,
            far_reason: String::new(),
        }
    }

    #[test]
    fn chi2_of_the_means_against_the_two_dof_closed_form() {
        // Two satellites at 3 and 4 standard errors: χ² = 25; with two degrees of freedom the
        // quantile at 1 - p is -2 ln p (the χ²₂ law is exponential with mean 2).
        let (a, b) = (sat_with(0.3, 0.1), sat_with(-0.8, 0.2));
        let t = sat_means_chi2(&[&a, &b]);
        assert!((t.chi2 - 25.0).abs() < 1e-9, "{t:?}");
        assert_eq!(t.dof, 2);
        let limit = -2.0 * FAR_P.ln();
        assert!(
            (t.limit - limit).abs() < 1e-6 * limit,
            "{} vs {limit}",
            t.limit
        );
        assert!(t.far);
        // Within the limit: 1² + 2² = 5 < 11.8.
        let (c, d) = (sat_with(0.1, 0.1), sat_with(0.4, 0.2));
        assert!(!sat_means_chi2(&[&c, &d]).far);
        // No satellite: not far.
        assert!(!sat_means_chi2(&[]).far);
    }
}
