//! The three-component code error model of ALGORITHM.md §2.

use crate::Error;

/// Model parameters at one elevation: white noise, Gauss-Markov (σ, τ) and noise floor.
///
/// Invariants (checked by [`ModelParams::new`]): every σ finite and ≥ 0, τ finite and > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ModelParams {
    sigma_wn_m: f64,
    sigma_gm_m: f64,
    tau_s: f64,
    sigma_nf_m: f64,
}

impl ModelParams {
    /// Validated parameters.
    pub fn new(
        sigma_wn_m: f64,
        sigma_gm_m: f64,
        tau_s: f64,
        sigma_nf_m: f64,
    ) -> Result<Self, Error> {
        for (name, v) in [
            ("sigma_wn_m", sigma_wn_m),
            ("sigma_gm_m", sigma_gm_m),
            ("sigma_nf_m", sigma_nf_m),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(Error::InvalidParameter { name, value: v });
            }
        }
        if !tau_s.is_finite() || tau_s <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "tau_s",
                value: tau_s,
            });
        }
        Ok(ModelParams {
            sigma_wn_m,
            sigma_gm_m,
            tau_s,
            sigma_nf_m,
        })
    }

    /// White-noise σ (m).
    pub fn sigma_wn_m(&self) -> f64 {
        self.sigma_wn_m
    }
    /// Gauss-Markov σ (m).
    pub fn sigma_gm_m(&self) -> f64 {
        self.sigma_gm_m
    }
    /// Gauss-Markov correlation time τ (s).
    pub fn tau_s(&self) -> f64 {
        self.tau_s
    }
    /// Noise-floor σ (m).
    pub fn sigma_nf_m(&self) -> f64 {
        self.sigma_nf_m
    }
    /// Total raw-error variance R(0) = σ_WN² + σ_GM² + σ_NF² (m²).
    pub fn total_variance_m2(&self) -> f64 {
        self.sigma_wn_m.powi(2) + self.sigma_gm_m.powi(2) + self.sigma_nf_m.powi(2)
    }
    /// Auto-correlation R(lag) of the raw error (m²), ALGORITHM.md §2.
    pub fn autocorrelation_m2(&self, lag_s: f64) -> f64 {
        if lag_s == 0.0 {
            self.total_variance_m2()
        } else {
            self.correlated_m2(lag_s)
        }
    }

    /// The time-correlated part of [`ModelParams::autocorrelation_m2`], without the white
    /// noise: σ_GM² exp(−|lag|/τ) + σ_NF² (m²), its value for every lag ≠ 0 and its limit at
    /// lag → 0 (the fitted curve of the calibration plots).
    pub fn correlated_m2(&self, lag_s: f64) -> f64 {
        self.sigma_gm_m.powi(2) * (-lag_s.abs() / self.tau_s).exp() + self.sigma_nf_m.powi(2)
    }

    /// Converged (k → ∞) σ of a Hatch-smoothed range whose raw error follows these constant
    /// parameters, sampled every `interval_s` with time constant `smoothing_s` (m).
    ///
    /// The closed forms of ALGORITHM.md §3 with w = min(dt/T, 1), a = exp(-dt/τ); the three
    /// components are independent, so their variances add:
    /// σ∞² = σ_WN² w/(2-w) + σ_GM² w²(1+(1-w)a)/((1-(1-w)²)(1-(1-w)a)) + σ_NF².
    /// Returns `None` when `interval_s` or `smoothing_s` is not finite and > 0.
    pub fn converged_smoothed_sigma_m(&self, interval_s: f64, smoothing_s: f64) -> Option<f64> {
        let valid = |x: f64| x.is_finite() && x > 0.0;
        if !valid(interval_s) || !valid(smoothing_s) {
            return None;
        }
        let w = (interval_s / smoothing_s).min(1.0);
        let a = (-interval_s / self.tau_s).exp();
        let white = self.sigma_wn_m.powi(2) * w / (2.0 - w);
        let q = 1.0 - w;
        let gm = self.sigma_gm_m.powi(2) * w * w * (1.0 + q * a) / ((1.0 - q * q) * (1.0 - q * a));
        Some((white + gm + self.sigma_nf_m.powi(2)).sqrt())
    }
}

/// Anything that gives model parameters for a line of sight at an elevation.
pub trait ErrorModel {
    /// Parameters at `elevation_rad`.
    fn params_at(&self, elevation_rad: f64) -> ModelParams;
}

impl ErrorModel for ModelParams {
    /// A constant model: the same parameters at every elevation.
    fn params_at(&self, _elevation_rad: f64) -> ModelParams {
        *self
    }
}

/// Model parameters per elevation bin, linearly interpolated between bin centres and clamped
/// at the ends.
///
/// Invariants: at least one bin; centres finite, strictly increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct ElevationModel {
    centres_deg: Vec<f64>,
    params: Vec<ModelParams>,
}

impl ElevationModel {
    /// From `(bin centre elevation in degrees, parameters)` pairs, sorted by elevation.
    pub fn new(bins: Vec<(f64, ModelParams)>) -> Result<Self, Error> {
        if bins.is_empty() {
            return Err(Error::EmptyModel);
        }
        for w in bins.windows(2) {
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must fail too
            if !(w[1].0 > w[0].0) {
                return Err(Error::UnsortedBins {
                    previous_deg: w[0].0,
                    next_deg: w[1].0,
                });
            }
        }
        if bins.iter().any(|b| !b.0.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "elevation_deg",
                value: f64::NAN,
            });
        }
        let (centres_deg, params) = bins.into_iter().unzip();
        Ok(ElevationModel {
            centres_deg,
            params,
        })
    }

    /// Bin centres (degrees) and their parameters.
    pub fn bins(&self) -> impl Iterator<Item = (f64, &ModelParams)> + '_ {
        self.centres_deg.iter().copied().zip(self.params.iter())
    }

    /// Parameters at an elevation in degrees.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN elevation takes the first bin
    pub fn params_at_deg(&self, elevation_deg: f64) -> ModelParams {
        let c = &self.centres_deg;
        let n = c.len();
        if n == 1 || !(elevation_deg > c[0]) {
            return self.params[0];
        }
        if elevation_deg >= c[n - 1] {
            return self.params[n - 1];
        }
        let i = c.partition_point(|&x| x <= elevation_deg); // c[i-1] <= e < c[i]
        let f = (elevation_deg - c[i - 1]) / (c[i] - c[i - 1]);
        let (a, b) = (&self.params[i - 1], &self.params[i]);
        let lerp = |x: f64, y: f64| x + f * (y - x);
        ModelParams {
            sigma_wn_m: lerp(a.sigma_wn_m, b.sigma_wn_m),
            sigma_gm_m: lerp(a.sigma_gm_m, b.sigma_gm_m),
            tau_s: lerp(a.tau_s, b.tau_s),
            sigma_nf_m: lerp(a.sigma_nf_m, b.sigma_nf_m),
        }
    }
}

impl ErrorModel for ElevationModel {
    fn params_at(&self, elevation_rad: f64) -> ModelParams {
        self.params_at_deg(elevation_rad.to_degrees())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(wn: f64, gm: f64, tau: f64, nf: f64) -> ModelParams {
        ModelParams::new(wn, gm, tau, nf).expect("valid test parameters")
    }

    #[test]
    fn rejects_invalid_parameters() {
        assert!(ModelParams::new(-0.1, 0.1, 10.0, 0.0).is_err());
        assert!(ModelParams::new(0.1, f64::NAN, 10.0, 0.0).is_err());
        assert!(ModelParams::new(0.1, 0.1, 0.0, 0.0).is_err());
        assert!(ModelParams::new(0.1, 0.1, 10.0, f64::INFINITY).is_err());
        assert!(ElevationModel::new(vec![]).is_err());
        assert!(ElevationModel::new(vec![
            (10.0, p(1.0, 1.0, 1.0, 0.0)),
            (10.0, p(1.0, 1.0, 1.0, 0.0))
        ])
        .is_err());
    }

    #[test]
    fn interpolates_between_centres_and_clamps() {
        let m = ElevationModel::new(vec![
            (10.0, p(1.0, 2.0, 100.0, 0.0)),
            (30.0, p(0.5, 1.0, 50.0, 0.2)),
        ])
        .expect("valid bins");
        assert_eq!(m.params_at_deg(0.0), p(1.0, 2.0, 100.0, 0.0));
        assert_eq!(m.params_at_deg(90.0), p(0.5, 1.0, 50.0, 0.2));
        let mid = m.params_at_deg(20.0);
        assert!((mid.sigma_wn_m() - 0.75).abs() < 1e-12);
        assert!((mid.tau_s() - 75.0).abs() < 1e-12);
        assert!((mid.sigma_nf_m() - 0.1).abs() < 1e-12);
        assert_eq!(m.params_at(45f64.to_radians()), p(0.5, 1.0, 50.0, 0.2));
    }

    #[test]
    fn autocorrelation_matches_section_2() {
        let m = p(0.3, 0.5, 50.0, 0.02);
        assert!((m.autocorrelation_m2(0.0) - (0.09 + 0.25 + 0.0004)).abs() < 1e-15);
        assert!((m.autocorrelation_m2(50.0) - (0.25 / std::f64::consts::E + 0.0004)).abs() < 1e-15);
        // Without the white noise: the GM + NF limit at lag 0, symmetric in the lag, and equal
        // to R elsewhere.
        assert!((m.correlated_m2(0.0) - (0.25 + 0.0004)).abs() < 1e-15);
        assert_eq!(m.correlated_m2(-50.0), m.correlated_m2(50.0));
        assert_eq!(m.correlated_m2(25.0), m.autocorrelation_m2(25.0));
        assert!((m.correlated_m2(100.0) - (0.25 * (-2f64).exp() + 0.0004)).abs() < 1e-15);
    }

    #[test]
    fn converged_sigma_matches_section_3_table() {
        // ALGORITHM.md §3, dt = 1 s, T = 100 s.
        const TOL: f64 = 1e-6;
        let white = p(1.0, 0.0, 1.0, 0.0).converged_smoothed_sigma_m(1.0, 100.0);
        assert!((white.expect("valid dt, T") - 0.070888).abs() < TOL);
        let gm = p(0.0, 1.0, 50.0, 0.0).converged_smoothed_sigma_m(1.0, 100.0);
        assert!((gm.expect("valid dt, T") - 0.578336).abs() < TOL);
        // A noise floor passes unchanged; dt >= T means no smoothing at all.
        let nf = p(0.0, 0.0, 1.0, 0.3).converged_smoothed_sigma_m(1.0, 100.0);
        assert!((nf.expect("valid dt, T") - 0.3).abs() < 1e-15);
        let raw = p(0.3, 0.4, 10.0, 0.0).converged_smoothed_sigma_m(200.0, 100.0);
        assert!((raw.expect("valid dt, T") - 0.5).abs() < 1e-12);
        assert_eq!(
            p(1.0, 1.0, 1.0, 0.0).converged_smoothed_sigma_m(0.0, 100.0),
            None
        );
    }
}
