//! Seeded property tests: the propagated covariance stays symmetric positive semi-definite, and
//! a constant code bias passes every variant of the filter unchanged (resets and gaps included).

use proptest::prelude::*;
use smooth::{
    Form, FrequencyPair, HatchConfig, LineOfSight, Observation, Propagator, SmootherConfig, Variant,
};
use stochastic::ModelParams;

/// Round-off allowed below zero in a principal minor, relative to the product of its diagonal.
const PSD_REL_TOL: f64 = 1e-9;
/// Bias recovered to this (m), ranges of 2e7 m.
const BIAS_TOL_M: f64 = 1e-5;
const NS: i64 = 1_000_000_000;

fn model() -> impl Strategy<Value = ModelParams> {
    (0.0..3.0f64, 0.0..3.0f64, 1.0..1000.0f64, 0.0..1.0f64)
        .prop_map(|(wn, gm, tau, nf)| ModelParams::new(wn, gm, tau, nf).expect("valid ranges"))
}

/// One epoch: reset?, spacing (s), model.
fn epochs() -> impl Strategy<Value = Vec<(bool, f64, ModelParams)>> {
    prop::collection::vec(
        (
            prop::bool::weighted(0.05),
            prop_oneof![4 => Just(1.0f64), 1 => 0.5..120.0f64],
            model(),
        ),
        1..300,
    )
}

fn assert_psd(p: &[[f64; 3]; 3]) {
    for i in 0..3 {
        for j in 0..3 {
            assert_eq!(p[i][j], p[j][i], "asymmetric P: {p:?}");
        }
        assert!(p[i][i] >= 0.0, "negative variance: {p:?}");
    }
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let minor = p[i][i] * p[j][j] - p[i][j] * p[i][j];
        assert!(
            minor >= -PSD_REL_TOL * p[i][i] * p[j][j],
            "2×2 minor {minor}: {p:?}"
        );
    }
    let det = p[0][0] * (p[1][1] * p[2][2] - p[1][2] * p[1][2])
        - p[0][1] * (p[0][1] * p[2][2] - p[1][2] * p[0][2])
        + p[0][2] * (p[0][1] * p[1][2] - p[1][1] * p[0][2]);
    assert!(
        det >= -PSD_REL_TOL * p[0][0] * p[1][1] * p[2][2],
        "det {det}: {p:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_algorithm: prop::test_runner::RngAlgorithm::ChaCha, ..ProptestConfig::default() })]

    #[test]
    fn covariance_stays_symmetric_psd(
        eps in epochs(),
        smoothing_s in 1.0..500.0f64,
        exact in any::<bool>(),
        sigma_phase_m in 0.0..0.5f64,
    ) {
        let form = if exact { Form::Exact } else { Form::Simplified };
        let mut prop = Propagator::new(form, sigma_phase_m).expect("valid form");
        let mut k = 0u32;
        for (i, (reset, dt, p)) in eps.iter().enumerate() {
            let var = if i == 0 || *reset {
                k = 1;
                prop.restart(p)
            } else {
                k += 1;
                prop.advance(smooth::hatch_weight(k, 1.0, smoothing_s), *dt, p)
            };
            prop_assert!(var.is_finite() && var >= 0.0);
            assert_psd(&prop.covariance());
        }
    }

    #[test]
    /// Divergence-free and iono-free filters: R̂ = the variant's clean code + bias, exactly.
    fn constant_bias_passes_unchanged(
        bias_m in -50.0..50.0f64,
        smoothing_s in 2.0..300.0f64,
        variant in prop_oneof![Just(Variant::DivergenceFree), Just(Variant::IonoFree)],
        steps in prop::collection::vec((prop::bool::weighted(0.03), prop_oneof![9 => Just(1i64), 1 => 2i64..60]), 1..400),
    ) {
        let pair = FrequencyPair::GPS_L1_L2;
        let g = pair.gamma();
        let mut config = SmootherConfig::default();
        config.variant = variant;
        config.pair = Some(pair);
        config.hatch = HatchConfig::new(smoothing_s, None).expect("valid T");
        let model = ModelParams::new(0.5, 0.3, 60.0, 0.1).expect("valid");
        let mut los = LineOfSight::new(config).expect("valid configuration");
        let (mut t, mut n1, mut n2) = (0i64, 3.7, -11.2);
        for (i, (lli, dt)) in steps.iter().enumerate() {
            if i > 0 {
                t += dt;
            }
            if *lli {
                n1 += 19.0;
                n2 -= 7.0;
            }
            let ts = t as f64;
            let rho = 2.3e7 - 420.0 * ts + 0.03 * ts * ts;
            let iono = 3.0 + 2.0 * (ts / 2000.0).sin(); // first-frequency delay (m)
            let mut obs = Observation::dual(
                rho + iono + bias_m,
                rho + g * iono + bias_m,
                rho - iono + n1,
                rho - g * iono + n2,
            );
            obs.lli = *lli;
            let out = los.update(t * NS, &obs, 0.5, &model).expect("valid input");
            // The variant's code without bias: P1 (iono included, no divergence) or iono-free.
            let expected = match variant {
                Variant::IonoFree => rho + bias_m,
                _ => rho + iono + bias_m,
            };
            prop_assert!((out.range_m - expected).abs() < BIAS_TOL_M, "epoch {i}: {} vs {expected}", out.range_m);
        }
    }

    #[test]
    fn single_frequency_bias_shifts_output_by_the_bias(
        bias_m in -50.0..50.0f64,
        smoothing_s in 2.0..300.0f64,
        steps in prop::collection::vec((prop::bool::weighted(0.03), prop_oneof![9 => Just(1i64), 1 => 2i64..60]), 1..400),
    ) {
        // With code-carrier divergence R̂ is biased by the filter; a constant code bias adds to it.
        let mut config = SmootherConfig::default();
        config.hatch = HatchConfig::new(smoothing_s, None).expect("valid T");
        let model = ModelParams::new(0.5, 0.3, 60.0, 0.1).expect("valid");
        let mut with_bias = LineOfSight::new(config).expect("valid");
        let mut without = LineOfSight::new(config).expect("valid");
        let mut t = 0i64;
        for (i, (lli, dt)) in steps.iter().enumerate() {
            if i > 0 {
                t += dt;
            }
            let ts = t as f64;
            let rho = 2.3e7 - 420.0 * ts;
            let iono = 3.0 + 2.0 * (ts / 2000.0).sin();
            let mut a = Observation::single(rho + iono + bias_m, rho - iono + 7.0);
            let mut b = Observation::single(rho + iono, rho - iono + 7.0);
            a.lli = *lli;
            b.lli = *lli;
            let ra = with_bias.update(t * NS, &a, 0.5, &model).expect("valid");
            let rb = without.update(t * NS, &b, 0.5, &model).expect("valid");
            prop_assert!((ra.range_m - rb.range_m - bias_m).abs() < BIAS_TOL_M);
            prop_assert_eq!(ra.reset, rb.reset);
        }
    }
}
