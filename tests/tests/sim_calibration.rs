//! Issue 8: calibrating the simulated data recovers the simulated model — σ_WN and σ_GM within
//! 5 %, τ within 15 % in every bin with enough samples.
//!
//! The chain is the one `pvt-app calibrate` runs (pvt::cmc arcs split by the Hatch filter's
//! reset rules, then the stochastic accumulator), fed in memory by `sim` with the built-in
//! table as the true model. Several seeds pool into one table, as several days would.

use obs::Constellation;
use pvt::cmc::{CmcArcs, CmcConfig};
use sim::{SimConfig, Simulator};
use stochastic::{CalibrationAccumulator, CalibrationConfig, CalibrationTable, Combination};

/// Relative tolerance on σ_WN and σ_GM (issue 8).
const SIGMA_TOLERANCE: f64 = 0.05;
/// Relative tolerance on τ (issue 8).
const TAU_TOLERANCE: f64 = 0.15;
/// "Enough samples": the sampling error of σ_GM from n samples of a Gauss-Markov process with
/// correlation time τ at spacing dt is ≈ 1/sqrt(2 n_eff), n_eff = n dt / (2τ) independent
/// values. A bin is judged when that error is at most half the tolerance (a 2σ margin), i.e.
/// n ≥ 2τ/dt / (2 (tolerance/2)²) = 1600 τ/dt for 5 %.
const SAMPLES_PER_TAU_S: f64 = 1.0 / (SIGMA_TOLERANCE * SIGMA_TOLERANCE / 4.0);

fn seeds() -> u64 {
    std::env::var("SIM_CAL_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(24)
}

#[test]
fn issue_8_calibration_recovers_the_simulated_model() {
    let truth = CalibrationTable::builtin_default();
    let mut acc =
        CalibrationAccumulator::new(CalibrationConfig::new(1.0)).expect("calibration settings");
    for seed in 1..=seeds() {
        let mut config = SimConfig::new(seed);
        config.duration_s = 3.0 * 3600.0;
        let mut sim = Simulator::new(&config, &truth).expect("simulator");
        let header = sim.header().clone();
        let store = sim.store().clone();
        let cmc = CmcConfig::new(
            vec![Constellation::Gps, Constellation::Galileo],
            Combination::IonoFree,
        );
        let mut arcs =
            CmcArcs::new(&header, &store, Some(config.station_ecef_m), cmc).expect("arcs");
        for epoch in sim.by_ref() {
            arcs.push(&epoch.obs);
        }
        for arc in arcs.finish().arcs {
            acc.add_arc(&arc.key, &arc.samples).expect("a valid arc");
        }
    }
    let calibrated = acc.finish().expect("calibration").table;
    let mut judged = 0;
    let mut failures = Vec::new();
    for model in calibrated.models() {
        let key = model.key();
        let true_model = truth
            .model_or_fallback(key.system, &key.signals, Combination::IonoFree)
            .expect("the simulated model")
            .error_model();
        for bin in model.bins() {
            let t = true_model.params_at_deg(bin.elevation_deg);
            if (bin.n_samples as f64) < SAMPLES_PER_TAU_S * t.tau_s() {
                eprintln!(
                    "{} {:5.1}° n {:7}: not judged (needs {:.0})",
                    key.system,
                    bin.elevation_deg,
                    bin.n_samples,
                    SAMPLES_PER_TAU_S * t.tau_s()
                );
                continue;
            }
            judged += 1;
            let p = &bin.params;
            let rel = |got: f64, want: f64| (got - want) / want;
            let (wn, gm, tau) = (
                rel(p.sigma_wn_m(), t.sigma_wn_m()),
                rel(p.sigma_gm_m(), t.sigma_gm_m()),
                rel(p.tau_s(), t.tau_s()),
            );
            eprintln!(
                "{} {:5.1}° n {:7}: σ_WN {:+.3} σ_GM {:+.3} τ {:+.3}",
                key.system, bin.elevation_deg, bin.n_samples, wn, gm, tau
            );
            if wn.abs() > SIGMA_TOLERANCE || gm.abs() > SIGMA_TOLERANCE || tau.abs() > TAU_TOLERANCE
            {
                failures.push(format!(
                    "{} {}°: σ_WN {wn:+.3} σ_GM {gm:+.3} τ {tau:+.3}",
                    key.system, bin.elevation_deg
                ));
            }
        }
    }
    assert!(judged >= 10, "only {judged} bins with enough samples");
    assert!(failures.is_empty(), "bins outside tolerance: {failures:#?}");
}
