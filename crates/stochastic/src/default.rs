//! The built-in generic calibration table, so that positioning works without a calibration.

use crate::table::{CalibratedModel, CalibrationBin, CalibrationTable, Combination, ModelKey};
use crate::ModelParams;

use gnss_constants::{F_B1I_HZ, F_B3I_HZ, F_G1_HZ, F_G2_HZ, F_L1_HZ, F_L2_HZ, F_L5_HZ};

/// Smoothing constant the built-in `sigma_smoothed_m` is computed for (s).
pub const BUILTIN_SMOOTHING_S: f64 = 100.0;
/// Epoch spacing the built-in table is stated for (s): archive-rate (IGS, NIST) data.
pub const BUILTIN_INTERVAL_S: f64 = 30.0;
/// Noise floor of every built-in model (m): the calibration's default σ_NF.
pub const BUILTIN_NOISE_FLOOR_M: f64 = 0.02;

/// Single-frequency raw code white noise (m) at elevation `e_deg`: 0.10 + 0.25·exp(-e/15°).
fn sigma_wn_single_m(e_deg: f64) -> f64 {
    0.10 + 0.25 * (-e_deg / 15.0).exp()
}

/// Single-frequency raw code multipath (Gauss-Markov) σ (m): 0.15 + 0.55·exp(-e/12°).
fn sigma_gm_single_m(e_deg: f64) -> f64 {
    0.15 + 0.55 * (-e_deg / 12.0).exp()
}

/// Multipath correlation time (s): 20 + 100·(1 - exp(-e/30°)), ≈ 40 s low, ≈ 115 s at zenith.
fn tau_s(e_deg: f64) -> f64 {
    20.0 + 100.0 * (1.0 - (-e_deg / 30.0).exp())
}

/// Noise factor of the iono-free code (γP1 - P2)/(γ - 1) over one frequency's code, for
/// independent errors of equal σ on both: sqrt(γ² + 1)/(γ - 1), γ = (f1/f2)².
/// 2.98 for GPS L1/L2, 2.59 for L1/L5 (E1/E5a).
pub(crate) fn iono_free_noise_factor(f1_hz: f64, f2_hz: f64) -> f64 {
    let g = (f1_hz / f2_hz).powi(2);
    (g * g + 1.0).sqrt() / (g - 1.0)
}

fn model(system: char, signals: &str, combination: Combination, factor: f64) -> CalibratedModel {
    let bins = (0..17)
        .map(|i| {
            let e = 7.5 + 5.0 * f64::from(i);
            let params = ModelParams::new(
                factor * sigma_wn_single_m(e),
                factor * sigma_gm_single_m(e),
                tau_s(e),
                BUILTIN_NOISE_FLOOR_M,
            )
            .expect("built-in parameters are finite and positive");
            let smoothed =
                params.converged_smoothed_sigma_m(BUILTIN_INTERVAL_S, BUILTIN_SMOOTHING_S);
            let mut bin = CalibrationBin::new(e, params, smoothed);
            bin.elevation_min_deg = Some(e - 2.5);
            bin.elevation_max_deg = Some(e + 2.5);
            bin.sigma_total_m = Some(params.total_variance_m2().sqrt());
            bin
        })
        .collect();
    CalibratedModel::new(ModelKey::new(system, signals, combination), bins)
        .expect("built-in bins are sorted and valid")
}

impl CalibrationTable {
    /// The built-in generic table: GPS, Galileo, QZSS, BeiDou and GLONASS, iono-free, divergence-free and
    /// single-frequency, 5° bins centred 7.5°..87.5°. **Generic, not a calibration**: use
    /// `pvt-app calibrate` for a receiver and site.
    ///
    /// Where the numbers come from:
    /// - The shape σ(e) = a + b·exp(-e/e₀) is the one of the aviation code-error models:
    ///   RTCA DO-229 airborne multipath σ = 0.13 + 0.53·exp(-θ/10°) m, and the ICAO Annex 10
    ///   GBAS ground accuracy designators a₀ + a₁·exp(-θ/θ₀) (GAD-C: a₀ = 0.15 m,
    ///   a₁ = 0.84 m, θ₀ = 15.5°). Those bound 100 s-smoothed L1 C/A ranges.
    /// - Raw single-frequency code (GPS L1 C/A, Galileo E1), split into the §2 components:
    ///   white noise 0.10 + 0.25·exp(-e/15°) m (receiver thermal noise: "on the order of a
    ///   decimeter" for modern receivers, Kaplan & Hegarty, *Understanding GPS*, 2nd ed.,
    ///   §7.2.5, growing as C/N₀ falls at low elevation); multipath as Gauss-Markov
    ///   0.15 + 0.55·exp(-e/12°) m with τ = 20 + 100·(1 - exp(-e/30°)) s (tens to a hundred
    ///   seconds; raw code multipath time constants of 10 s to 900 s are used by Joerger &
    ///   Pervan, NAVIGATION). σ_NF = 0.02 m. The same numbers serve Galileo E1 (its BOC
    ///   multipath advantage is not taken: conservative).
    /// - Divergence-free: the code is the single-frequency code, so the same model.
    /// - Iono-free: σ_WN and σ_GM times sqrt(γ² + 1)/(γ - 1), the factor for independent
    ///   equal errors on both codes: 2.98 for GPS L1/L2 (`C1C+C2W`), 2.59 for Galileo E1/E5a
    ///   (`C1C+C5Q`).
    /// - `sigma_smoothed_m`: the converged σ of the §3 closed forms for T = 100 s at
    ///   dt = 30 s ([`ModelParams::converged_smoothed_sigma_m`]). The table is stated for
    ///   30 s data (`interval_s`); at 1 s the white part is over-smoothed by this model.
    ///
    /// The resulting 100 s-smoothed single-frequency σ is 0.12 m at zenith to 0.29 m at
    /// 7.5°, between the DO-229 airborne model and the GAD-C requirement, which carries
    /// margin. Plausible, not fitted to any data set of this project.
    pub fn builtin_default() -> CalibrationTable {
        let gps_if = iono_free_noise_factor(F_L1_HZ, F_L2_HZ);
        let gal_if = iono_free_noise_factor(F_L1_HZ, F_L5_HZ);
        let bds_if = iono_free_noise_factor(F_B1I_HZ, F_B3I_HZ);
        let glo_if = iono_free_noise_factor(F_G1_HZ, F_G2_HZ);
        let models = vec![
            model('G', "C1C+C2W", Combination::IonoFree, gps_if),
            model('G', "C1C+C2W", Combination::DivergenceFree, 1.0),
            model('G', "C1C", Combination::Single, 1.0),
            model('E', "C1C+C5Q", Combination::IonoFree, gal_if),
            model('E', "C1C+C5Q", Combination::DivergenceFree, 1.0),
            model('E', "C1C", Combination::Single, 1.0),
            // QZSS: GPS-like signals; BeiDou B1I/B3I (the D1/D2 clock's pair). Same generic
            // single-code model, the pair's iono-free factor.
            model('J', "C1C+C2L", Combination::IonoFree, gps_if),
            model('J', "C1C+C2L", Combination::DivergenceFree, 1.0),
            model('J', "C1C", Combination::Single, 1.0),
            model('C', "C2I+C6I", Combination::IonoFree, bds_if),
            model('C', "C2I+C6I", Combination::DivergenceFree, 1.0),
            model('C', "C2I", Combination::Single, 1.0),
            // GLONASS G1/G2 (the iono-free factor at channel 0; it varies by < 0.1 % over
            // the channels).
            model('R', "C1C+C2P", Combination::IonoFree, glo_if),
            model('R', "C1C+C2P", Combination::DivergenceFree, 1.0),
            model('R', "C1C", Combination::Single, 1.0),
        ];
        CalibrationTable::new(BUILTIN_SMOOTHING_S, Some(BUILTIN_INTERVAL_S), models)
            .expect("built-in models have distinct keys")
            .with_description(
                "built-in generic default (not a calibration): a + b exp(-e/e0) code noise and \
                 multipath, see docs/calibration-table.md",
            )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ErrorModel;

    #[test]
    fn iono_free_factors_match_the_combination_coefficients() {
        // (γ/(γ-1))² + (1/(γ-1))², γ = (1575.42/1227.6)² = 1.64694: 2.5457² + 1.5457².
        assert!((iono_free_noise_factor(F_L1_HZ, F_L2_HZ) - 2.978255).abs() < 1e-6);
        assert!((iono_free_noise_factor(F_L1_HZ, F_L5_HZ) - 2.588331).abs() < 1e-6);
    }

    #[test]
    fn builtin_table_is_plausible() {
        let t = CalibrationTable::builtin_default();
        // Five constellations, three combinations each.
        assert_eq!(t.models().len(), 15);
        for system in ['G', 'R', 'E', 'C', 'J'] {
            for c in [
                Combination::IonoFree,
                Combination::DivergenceFree,
                Combination::Single,
            ] {
                assert!(t.model(system, None, c).is_some(), "{system} {c:?}");
            }
        }
        for m in t.models() {
            let low = m.params_at(7.5f64.to_radians());
            let high = m.params_at(87.5f64.to_radians());
            assert!(
                low.total_variance_m2() > 2.0 * high.total_variance_m2(),
                "{}",
                m.key()
            );
            assert!(high.tau_s() > low.tau_s());
            let s_low = m.sigma_smoothed_m_at_deg(7.5).expect("direct σ present");
            let s_high = m.sigma_smoothed_m_at_deg(87.5).expect("direct σ present");
            assert!(s_low > s_high && s_high > BUILTIN_NOISE_FLOOR_M);
            assert!(s_low < low.total_variance_m2().sqrt());
        }
        let single = t
            .model('G', Some("C1C"), Combination::Single)
            .expect("GPS single");
        let s = |e: f64| single.sigma_smoothed_m_at_deg(e).expect("direct σ");
        assert!((s(87.5) - 0.125).abs() < 0.005, "{}", s(87.5));
        assert!((s(7.5) - 0.288).abs() < 0.005, "{}", s(7.5));
    }
}
