//! Monte Carlo check of the propagator (issue 4): simulate the three-component code error and
//! the carrier noise, run the real filter ([`LineOfSight`], resets through its own rules) on
//! code = truth + ε and phase = truth + ambiguity + η, and compare the empirical σ of R̂ - truth
//! with the propagated σ at every epoch. Sampling error of σ from N runs ≈ 1/sqrt(2N) = 0.5 %
//! for N = 20 000; the tolerance is 3 %.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use smooth::{Form, HatchConfig, LineOfSight, Observation, ResetReason, SmootherConfig};
use stochastic::{ElevationModel, ErrorModel, ModelParams};

const RUNS: usize = 20_000;
/// Largest accepted |σ_MC/σ_propagated - 1| at any epoch.
const MC_REL_TOL: f64 = 0.03;

fn params(wn: f64, gm: f64, tau: f64, nf: f64) -> ModelParams {
    ModelParams::new(wn, gm, tau, nf).expect("valid test parameters")
}

struct Scenario<'a> {
    model: &'a dyn ErrorModel,
    /// Epoch times (s).
    t_s: Vec<f64>,
    /// Epochs with the loss-of-lock flag set (and a new ambiguity).
    lli_at: Vec<usize>,
    smoothing_s: f64,
    form: Form,
    sigma_phase_m: f64,
    /// Rng seed (the noise floor is a per-run constant bias, σ_NF from the model).
    seed: u64,
}

fn elevation_rad(t_s: f64) -> f64 {
    (5.0 + 60.0 * (t_s / 9000.0).min(1.0)).to_radians()
}

/// Returns per epoch (propagated σ, Monte Carlo σ, reset reason) and the worst relative deviation.
fn run(sc: &Scenario) -> (Vec<(f64, f64, Option<ResetReason>)>, f64) {
    let n = sc.t_s.len();
    let mut config = SmootherConfig::default();
    config.hatch = HatchConfig::new(sc.smoothing_s, None).expect("valid T");
    config.form = sc.form;
    config.sigma_phase_m = sc.sigma_phase_m;
    let p: Vec<ModelParams> = sc
        .t_s
        .iter()
        .map(|&t| sc.model.params_at(elevation_rad(t)))
        .collect();
    let a: Vec<f64> = (0..n)
        .map(|i| {
            if i == 0 {
                0.0
            } else {
                (-(sc.t_s[i] - sc.t_s[i - 1]) / p[i].tau_s()).exp()
            }
        })
        .collect();
    let t_ns: Vec<i64> = sc.t_s.iter().map(|&t| (t * 1e9).round() as i64).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(sc.seed);
    let mut sum_sq = vec![0.0f64; n];
    let mut propagated: Vec<(f64, Option<ResetReason>)> = Vec::with_capacity(n);
    for run in 0..RUNS {
        let mut los = LineOfSight::new(config).expect("valid configuration");
        let floor: f64 = StandardNormal.sample(&mut rng);
        let mut g: f64 = StandardNormal.sample(&mut rng);
        let mut ambiguity_m = 12.3;
        for i in 0..n {
            if i > 0 {
                let m: f64 = StandardNormal.sample(&mut rng);
                g = a[i] * g + (1.0 - a[i] * a[i]).sqrt() * m;
            }
            let white: f64 = StandardNormal.sample(&mut rng);
            let eta: f64 = StandardNormal.sample(&mut rng);
            let eps = p[i].sigma_wn_m() * white + p[i].sigma_gm_m() * g + p[i].sigma_nf_m() * floor;
            let t = sc.t_s[i];
            let truth = 2.2e7 + 650.0 * t - 0.02 * t * t;
            let lli = sc.lli_at.contains(&i);
            if lli {
                ambiguity_m += 1234.56; // the slip the LLI announces
            }
            let mut obs =
                Observation::single(truth + eps, truth + ambiguity_m + sc.sigma_phase_m * eta);
            obs.lli = lli;
            let out = los
                .update(t_ns[i], &obs, elevation_rad(t), sc.model)
                .expect("valid simulated input");
            let e = out.range_m - truth;
            sum_sq[i] += e * e;
            if run == 0 {
                propagated.push((out.sigma_m, out.reset));
            } else {
                assert_eq!(
                    out.sigma_m, propagated[i].0,
                    "σ must not depend on the data"
                );
            }
        }
    }
    let mut worst = 0.0f64;
    let rows = propagated
        .iter()
        .zip(&sum_sq)
        .map(|(&(sigma, reset), &s2)| {
            let mc = (s2 / RUNS as f64).sqrt();
            worst = worst.max((mc / sigma - 1.0).abs());
            (sigma, mc, reset)
        })
        .collect();
    (rows, worst)
}

fn assert_within(name: &str, rows: &[(f64, f64, Option<ResetReason>)], worst: f64) {
    for (i, (sigma, mc, _)) in rows.iter().enumerate() {
        assert!(
            (mc / sigma - 1.0).abs() < MC_REL_TOL,
            "{name}: epoch {i}: Monte Carlo σ {mc} vs propagated {sigma}"
        );
    }
    println!(
        "{name}: {} epochs, {RUNS} runs, worst |σ_MC/σ - 1| = {:.2} %",
        rows.len(),
        100.0 * worst
    );
}

fn resets(rows: &[(f64, f64, Option<ResetReason>)]) -> Vec<(usize, ResetReason)> {
    rows.iter()
        .enumerate()
        .filter_map(|(i, r)| r.2.map(|reason| (i, reason)))
        .collect()
}

/// Set A: simplified form, white + GM + floor, 1 Hz, T = 100 s, LLI resets, a 10 s gap bridged.
#[test]
fn monte_carlo_simplified_with_resets_and_gap() {
    let model = params(0.8, 0.5, 40.0, 0.1);
    let t_s: Vec<f64> = (0..600)
        .map(|i| if i < 300 { i as f64 } else { i as f64 + 9.0 })
        .collect();
    let sc = Scenario {
        model: &model,
        t_s,
        lli_at: vec![200, 420],
        smoothing_s: 100.0,
        form: Form::Simplified,
        sigma_phase_m: 0.0,
        seed: 1,
    };
    let (rows, worst) = run(&sc);
    assert_eq!(
        resets(&rows),
        vec![
            (0, ResetReason::Start),
            (200, ResetReason::LossOfLock),
            (420, ResetReason::LossOfLock)
        ]
    );
    assert_within("A simplified", &rows, worst);
}

/// Set B: exact form with carrier noise that dominates the converged σ, T = 50 s, a 25 s gap.
#[test]
fn monte_carlo_exact_with_carrier_noise() {
    let model = params(0.3, 0.2, 20.0, 0.0);
    let t_s: Vec<f64> = (0..400)
        .map(|i| if i < 250 { i as f64 } else { i as f64 + 24.0 })
        .collect();
    let sc = Scenario {
        model: &model,
        t_s,
        lli_at: vec![150],
        smoothing_s: 50.0,
        form: Form::Exact,
        sigma_phase_m: 0.05,
        seed: 2,
    };
    let (rows, worst) = run(&sc);
    assert_eq!(
        resets(&rows),
        vec![(0, ResetReason::Start), (150, ResetReason::LossOfLock)]
    );
    // The carrier noise matters here: the simplified form would be far below.
    let last = rows[rows.len() - 1];
    assert!(last.0 > 0.06, "converged σ {}", last.0);
    assert_within("B exact σ_Φ = 5 cm", &rows, worst);
}

/// Set C: exact form, elevation-dependent model rising from 5° to 65°, 30 s data, T = 300 s,
/// LLI reset and a 60 s gap (one missing epoch) that resets by the gap rule.
#[test]
fn monte_carlo_elevation_model_30s_with_gap_reset() {
    let model = ElevationModel::new(vec![
        (5.0, params(1.5, 1.0, 60.0, 0.2)),
        (30.0, params(0.6, 0.5, 120.0, 0.2)),
        (70.0, params(0.3, 0.25, 200.0, 0.2)),
    ])
    .expect("valid bins");
    let t_s: Vec<f64> = (0..300)
        .map(|i| 30.0 * if i < 180 { i as f64 } else { i as f64 + 1.0 })
        .collect();
    let sc = Scenario {
        model: &model,
        t_s,
        lli_at: vec![60],
        smoothing_s: 300.0,
        form: Form::Exact,
        sigma_phase_m: 0.01,
        seed: 3,
    };
    let (rows, worst) = run(&sc);
    assert_eq!(
        resets(&rows),
        vec![
            (0, ResetReason::Start),
            (60, ResetReason::LossOfLock),
            (180, ResetReason::Gap { gap_s: 60.0 })
        ]
    );
    assert_within("C elevation model, 30 s", &rows, worst);
}
