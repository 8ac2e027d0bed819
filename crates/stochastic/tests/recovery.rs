//! Issue 5 acceptance: on simulated code-minus-carrier with known elevation-dependent
//! parameters (ALGORITHM.md §2 model), the calibration of §4 recovers σ_WN and σ_GM within
//! 5 % and τ within 15 % in every bin. Seeded, so a failure is reproducible.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use stochastic::{
    CalibrationAccumulator, CalibrationConfig, CmcSample, Combination, ErrorModel, ModelKey,
    ModelParams,
};

/// Relative tolerance on σ_WN and σ_GM (issue 5).
const SIGMA_TOL: f64 = 0.05;
/// Relative tolerance on τ (issue 5).
const TAU_TOL: f64 = 0.15;
/// σ_NF used in simulation (an arc constant: removed with the arc mean) and calibration (m).
const NOISE_FLOOR_M: f64 = 0.02;

/// Simulate `arcs` arcs of `len` samples per bin at constant elevation (uniform within the
/// bin, per arc); raw error σ_WN n + σ_GM g + ε_NF plus an ambiguity, g unit Gauss-Markov
/// started stationary.
fn simulate(
    acc: &mut CalibrationAccumulator,
    key: &ModelKey,
    bins: &[(f64, f64, ModelParams)],
    arcs: usize,
    len: usize,
    dt_s: f64,
    seed: u64,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dt_ns = (dt_s * 1e9) as i64;
    let mut arc = Vec::with_capacity(len);
    for (lo, hi, p) in bins {
        let a = (-dt_s / p.tau_s()).exp();
        let q = (1.0 - a * a).sqrt();
        for n in 0..arcs {
            let e_deg = rng.gen_range(*lo..*hi);
            let offset =
                rng.gen_range(-1e3..1e3) + NOISE_FLOOR_M * rng.sample::<f64, _>(StandardNormal);
            let t0 = (n as i64) * (len as i64 + 10) * dt_ns;
            let mut g: f64 = rng.sample(StandardNormal);
            arc.clear();
            for k in 0..len {
                if k > 0 {
                    g = a * g + q * rng.sample::<f64, _>(StandardNormal);
                }
                let w: f64 = rng.sample(StandardNormal);
                arc.push(CmcSample {
                    t_ns: t0 + k as i64 * dt_ns,
                    cmc_m: offset + p.sigma_wn_m() * w + p.sigma_gm_m() * g,
                    elevation_rad: e_deg.to_radians(),
                });
            }
            acc.add_arc_with_direct(key, &arc)
                .expect("simulated arcs are valid");
        }
    }
}

/// The simulated truth: σ_WN = 0.10 + 0.40 exp(-e/20°), σ_GM = 0.20 + 0.60 exp(-e/15°),
/// τ = tau_low + (tau_high - tau_low)(1 - exp(-e/30°)), at the centres of 15° bins from 5°.
fn truth(tau_low_s: f64, tau_high_s: f64) -> Vec<(f64, f64, ModelParams)> {
    (0..6)
        .map(|i| {
            let lo = 5.0 + 15.0 * f64::from(i);
            let hi = (lo + 15.0_f64).min(90.0);
            let e = 0.5 * (lo + hi);
            let p = ModelParams::new(
                0.10 + 0.40 * (-e / 20.0).exp(),
                0.20 + 0.60 * (-e / 15.0).exp(),
                tau_low_s + (tau_high_s - tau_low_s) * (1.0 - (-e / 30.0).exp()),
                NOISE_FLOOR_M,
            )
            .expect("valid truth");
            (lo, hi, p)
        })
        .collect()
}

fn calibrate_simulated(
    bins: &[(f64, f64, ModelParams)],
    dt_s: f64,
    arcs: usize,
    len: usize,
) -> stochastic::Calibration {
    let mut config = CalibrationConfig::new(dt_s);
    config.bin_deg = 15.0;
    config.noise_floor_m = NOISE_FLOOR_M;
    let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
    let mut acc = CalibrationAccumulator::new(config).expect("valid config");
    simulate(&mut acc, &key, bins, arcs, len, dt_s, 0x5eed ^ dt_s as u64);
    acc.finish().expect("every bin has data")
}

fn check_recovery(dt_s: f64, tau_low_s: f64, tau_high_s: f64, arcs: usize, len: usize) {
    let bins = truth(tau_low_s, tau_high_s);
    let cal = calibrate_simulated(&bins, dt_s, arcs, len);
    let model = cal
        .table
        .model('G', Some("C1C+C2W"), Combination::IonoFree)
        .expect("model calibrated");
    assert_eq!(model.bins().len(), bins.len(), "every bin calibrated");
    let mut failures = Vec::new();
    eprintln!("dt = {dt_s} s: bin, σ_WN true/fit, σ_GM true/fit, τ true/fit, flags, bias/R0");
    for ((lo, hi, p), b) in bins.iter().zip(model.bins()) {
        assert_eq!(
            (b.elevation_min_deg, b.elevation_max_deg),
            (Some(*lo), Some(*hi))
        );
        let f = b.params;
        let rel = |fit: f64, truth: f64| (fit - truth) / truth;
        let (ew, eg, et) = (
            rel(f.sigma_wn_m(), p.sigma_wn_m()),
            rel(f.sigma_gm_m(), p.sigma_gm_m()),
            rel(f.tau_s(), p.tau_s()),
        );
        let bias =
            b.mean_removal_bias_m2.expect("reported") / b.sigma_total_m.expect("reported").powi(2);
        eprintln!(
            "  {lo:>4}-{hi:<4} {:.4}/{:.4} ({:+.1}%)  {:.4}/{:.4} ({:+.1}%)  {:.1}/{:.1} ({:+.1}%) {:?} {:.3}",
            p.sigma_wn_m(),
            f.sigma_wn_m(),
            100.0 * ew,
            p.sigma_gm_m(),
            f.sigma_gm_m(),
            100.0 * eg,
            p.tau_s(),
            f.tau_s(),
            100.0 * et,
            b.flags.names(),
            bias
        );
        if ew.abs() > SIGMA_TOL || eg.abs() > SIGMA_TOL || et.abs() > TAU_TOL || b.flags.any() {
            failures.push(format!(
                "bin {lo}-{hi}: {ew:+.3} {eg:+.3} {et:+.3} {:?}",
                b.flags
            ));
        }
        // The direct calibration matches the §3 closed form of the true model.
        let want = p
            .converged_smoothed_sigma_m(dt_s, 100.0)
            .expect("valid dt, T");
        // The simulated ε_NF is an arc constant, removed with the mean: compare without it.
        let want = (want * want - NOISE_FLOOR_M * NOISE_FLOOR_M).sqrt();
        let got = b.sigma_smoothed_m.expect("converged samples in every bin");
        assert!(
            ((got - want) / want).abs() < 0.1,
            "direct σ {got} vs closed form {want}"
        );
        let _ = model.params_at(b.elevation_deg.to_radians());
    }
    assert!(failures.is_empty(), "recovery failed: {failures:#?}");
}

#[test]
fn recovers_parameters_at_1_s() {
    // τ 40-200 s; 120 two-hour arcs per bin: 864 000 samples per bin, about 2300 τ-long
    // independent stretches, so σ_GM² has a sampling error near 3 % (σ_GM 1.5 %).
    check_recovery(1.0, 40.0, 200.0, 120, 7200);
}

#[test]
fn recovers_parameters_at_30_s() {
    // At 30 s, τ must be well above dt to be seen: 150-400 s. 300 four-hour arcs per bin
    // (144 000 samples).
    check_recovery(30.0, 150.0, 400.0, 300, 480);
}

#[cfg(feature = "serde")]
#[test]
fn calibrated_table_survives_json() {
    let table = calibrate_simulated(&truth(150.0, 400.0), 30.0, 40, 480).table;
    let json = serde_json::to_string(&table).expect("serialises");
    let back: stochastic::CalibrationTable = serde_json::from_str(&json).expect("reads back");
    let (a, b) = (&table.models()[0], &back.models()[0]);
    assert_eq!(a.key(), b.key());
    for (x, y) in a.bins().iter().zip(b.bins()) {
        assert_eq!(
            (x.n_samples, x.n_arcs, x.flags),
            (y.n_samples, y.n_arcs, y.flags)
        );
        assert_eq!(x.acf.len(), y.acf.len());
        assert!((x.params.tau_s() - y.params.tau_s()).abs() < 1e-9);
        assert!(x.first_guess.is_some() && y.first_guess.is_some());
    }
    assert_eq!(back.interval_s(), Some(30.0));
}

#[test]
fn acf_falling_faster_than_an_exponential_is_flagged_not_diverged() {
    // y_k = (n_k + n_{k-1})/sqrt(2): R(dt) = R(0)/2, R(2 dt) = 0. No exponential does that.
    let dt_s = 30.0;
    let mut config = CalibrationConfig::new(dt_s);
    config.bin_deg = 15.0;
    let key = ModelKey::new('E', "C1C+C5Q", Combination::IonoFree);
    let mut acc = CalibrationAccumulator::new(config).expect("valid config");
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for n in 0..200i64 {
        let e_deg = rng.gen_range(5.0..90.0);
        let mut prev: f64 = rng.sample(StandardNormal);
        let arc: Vec<CmcSample> = (0..480i64)
            .map(|k| {
                let w: f64 = rng.sample(StandardNormal);
                let y = 0.5 * (w + prev) / 2f64.sqrt();
                prev = w;
                CmcSample {
                    t_ns: (n * 500 + k) * 30_000_000_000,
                    cmc_m: y,
                    elevation_rad: f64::to_radians(e_deg),
                }
            })
            .collect();
        acc.add_arc(&key, &arc).expect("valid arc");
    }
    let cal = acc.finish().expect("bins filled");
    let model = cal
        .table
        .model('E', None, Combination::IonoFree)
        .expect("model");
    for b in model.bins() {
        let p = b.params;
        assert!(b.flags.on_bound(), "bin {}: {:?}", b.elevation_deg, b.flags);
        assert!(
            b.flags.sigma_gm_at_max,
            "bin {}: {:?}",
            b.elevation_deg, b.flags
        );
        assert!(p.tau_s() >= 1.0 && p.tau_s() <= 1e4);
        let r0 = b.sigma_total_m.expect("measured").powi(2);
        assert!(p.sigma_gm_m().powi(2) <= r0 + 1e-12);
        assert!((r0 - 0.25).abs() < 0.02, "R(0) = {r0}");
    }
}

/// Passes that sweep elevation from the horizon, with σ_WN, σ_GM, τ varying continuously
/// along the arc (the §2 model evaluated at every epoch). A 15° bin then mixes neighbouring
/// parameters, so the tolerances are wider; the truth is taken at the bin centre.
///
/// The passes start and end at 0°, below the 5° mask: the samples below the mask stay in the
/// arcs as the later ends of pairs. Arcs cut at the mask instead bias the lowest bin (there
/// the later sample of a pair is mostly higher, with a smaller σ): measured τ +31 %,
/// σ_WN +10 % in the 5-20° bin with this seed.
#[test]
fn recovers_parameters_on_sweeping_passes_at_30_s() {
    const EDGE: f64 = 0.0;
    let dt_s = 30.0;
    let truth = |e_deg: f64| {
        ModelParams::new(
            0.10 + 0.40 * (-e_deg / 20.0).exp(),
            0.20 + 0.60 * (-e_deg / 15.0).exp(),
            150.0 + 250.0 * (1.0 - (-e_deg / 30.0).exp()),
            NOISE_FLOOR_M,
        )
        .expect("valid truth")
    };
    let mut config = CalibrationConfig::new(dt_s);
    config.bin_deg = 15.0;
    config.noise_floor_m = NOISE_FLOOR_M;
    let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
    let mut acc = CalibrationAccumulator::new(config).expect("valid config");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let len = 960; // 8 h passes
    for n in 0..1500i64 {
        let top_deg = rng.gen_range(30.0..90.0);
        let mut g: f64 = rng.sample(StandardNormal);
        let arc: Vec<CmcSample> = (0..len)
            .map(|k| {
                let phase = std::f64::consts::PI * k as f64 / (len - 1) as f64;
                let e_deg = EDGE + (top_deg - EDGE) * phase.sin();
                let p = truth(e_deg);
                let a = (-dt_s / p.tau_s()).exp();
                if k > 0 {
                    g = a * g + (1.0 - a * a).sqrt() * rng.sample::<f64, _>(StandardNormal);
                }
                let w: f64 = rng.sample(StandardNormal);
                CmcSample {
                    t_ns: (n * (len as i64 + 10) + k as i64) * 30_000_000_000,
                    cmc_m: 50.0 + p.sigma_wn_m() * w + p.sigma_gm_m() * g,
                    elevation_rad: e_deg.to_radians(),
                }
            })
            .collect();
        acc.add_arc(&key, &arc).expect("valid arc");
    }
    let cal = acc.finish().expect("bins filled");
    let model = cal
        .table
        .model('G', None, Combination::IonoFree)
        .expect("model");
    /// Relative tolerances with the within-bin mixing.
    const SWEEP_SIGMA_TOL: f64 = 0.075;
    const SWEEP_TAU_TOL: f64 = 0.2;
    let mut failures = Vec::new();
    eprintln!("sweeping passes, dt = 30 s: bin, n, σ_WN, σ_GM, τ relative errors");
    for b in model.bins() {
        let (p, f) = (truth(b.elevation_deg), b.params);
        let rel = |fit: f64, truth: f64| (fit - truth) / truth;
        let (ew, eg, et) = (
            rel(f.sigma_wn_m(), p.sigma_wn_m()),
            rel(f.sigma_gm_m(), p.sigma_gm_m()),
            rel(f.tau_s(), p.tau_s()),
        );
        eprintln!(
            "  {:>5.1} {:>7} {:+.3} {:+.3} {:+.3} {:?}",
            b.elevation_deg,
            b.n_samples,
            ew,
            eg,
            et,
            b.flags.names()
        );
        if ew.abs() > SWEEP_SIGMA_TOL || eg.abs() > SWEEP_SIGMA_TOL || et.abs() > SWEEP_TAU_TOL {
            failures.push((b.elevation_deg, ew, eg, et));
        }
    }
    assert_eq!(model.bins().len(), 6);
    assert!(failures.is_empty(), "{failures:?}");
}
