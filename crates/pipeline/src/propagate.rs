//! `propagate`: the propagated σ of one smoothed line of sight under a constant error model
//! (the paper's Figures 4 and 5), optionally against a Monte Carlo run of the Hatch filter on
//! simulated errors (ALGORITHM.md §2: white + Gauss-Markov + constant floor); rows as data.

use anyhow::{bail, Context};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use smooth::{
    hatch_weight, Form, HatchConfig, LineOfSight, Observation, Propagator, SmootherConfig,
};
use stochastic::ModelParams;

use crate::run::{check_range, Range, MAX_SMOOTHING_S};

/// Propagator form on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormArg {
    /// State [e, g]: carrier noise neglected.
    Simplified,
    /// State [e, g, η]: white carrier noise of --sigma-phase-m.
    Exact,
}

/// Largest code error σ accepted (m).
pub const MAX_CODE_SIGMA_M: f64 = 100.0;
/// Largest Gauss-Markov correlation time accepted (s, about 12 days).
pub const MAX_TAU_S: f64 = 1e6;
/// Largest carrier-phase noise σ accepted (m: several cycles is no phase tracking).
pub const MAX_PHASE_SIGMA_M: f64 = 1.0;

/// Options of `propagate` (all but the plot).
#[derive(clap::Args, Debug, Clone)]
pub struct PropagateArgs {
    /// White-noise σ of the raw code (m, within [0, 100]).
    #[arg(long, allow_negative_numbers = true)]
    pub sigma_wn_m: f64,
    /// Gauss-Markov σ of the raw code (m, within [0, 100]).
    #[arg(long, allow_negative_numbers = true)]
    pub sigma_gm_m: f64,
    /// Gauss-Markov correlation time τ (s, within (0, 10⁶]).
    #[arg(long, allow_negative_numbers = true)]
    pub tau_s: f64,
    /// Noise-floor σ (m, within [0, 100]): a bias no filter removes, added at the output.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub sigma_nf_m: f64,
    /// White carrier-phase noise σ_Φ (m, within [0, 1]), used by --form exact (and the Monte
    /// Carlo run).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub sigma_phase_m: f64,
    /// Hatch filter time constant T (s, within (0, 3600]).
    #[arg(long, default_value_t = smooth::DEFAULT_SMOOTHING_S, allow_negative_numbers = true)]
    pub smoothing_s: f64,
    /// Epoch spacing (s, within (0, 3600]).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub dt_s: f64,
    /// Number of epochs.
    #[arg(long)]
    pub epochs: usize,
    /// 0-based epoch indices where the filter restarts with k = 1 (epoch 0 always does).
    #[arg(long, value_delimiter = ',')]
    pub reset_at: Vec<usize>,
    /// Propagator form.
    #[arg(long, value_enum, default_value_t = FormArg::Simplified)]
    pub form: FormArg,
    /// Also run the Hatch filter on this many simulated error realisations.
    #[arg(long, value_name = "RUNS")]
    pub monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// One epoch of the output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Time since the first epoch (s).
    pub t_s: f64,
    /// The filter's epoch count since its (re)start.
    pub k: u32,
    /// The propagated σ of the smoothed range (m).
    pub sigma_m: f64,
    /// The Monte Carlo σ of the smoothed range (m), with `--monte-carlo`.
    pub sigma_mc_m: Option<f64>,
}

/// A checked `propagate` run: the model, the filter settings and the epochs of a restart.
pub struct Propagation {
    /// The options.
    pub args: PropagateArgs,
    /// The error model of the raw code.
    pub model: ModelParams,
    /// The filter.
    pub config: SmootherConfig,
    /// Per epoch whether the filter restarts there.
    pub reset: Vec<bool>,
}

impl Propagation {
    /// The options checked: each value within its range, the error model, the resets within
    /// the epochs.
    pub fn new(args: &PropagateArgs) -> anyhow::Result<Propagation> {
        let code = Range::closed(0.0, MAX_CODE_SIGMA_M);
        for (name, v, range) in [
            ("--sigma-wn-m", args.sigma_wn_m, code),
            ("--sigma-gm-m", args.sigma_gm_m, code),
            ("--tau-s", args.tau_s, Range::above(0.0, MAX_TAU_S)),
            ("--sigma-nf-m", args.sigma_nf_m, code),
            (
                "--sigma-phase-m",
                args.sigma_phase_m,
                Range::closed(0.0, MAX_PHASE_SIGMA_M),
            ),
            (
                "--smoothing-s",
                args.smoothing_s,
                Range::above(0.0, MAX_SMOOTHING_S),
            ),
            ("--dt-s", args.dt_s, Range::above(0.0, MAX_SMOOTHING_S)),
        ] {
            check_range(name, v, range)?;
        }
        let model = ModelParams::new(
            args.sigma_wn_m,
            args.sigma_gm_m,
            args.tau_s,
            args.sigma_nf_m,
        )
        .context("error model")?;
        if args.epochs == 0 {
            bail!("--epochs must be at least 1");
        }
        if let Some(&bad) = args.reset_at.iter().find(|&&i| i >= args.epochs) {
            bail!(
                "--reset-at {bad} is beyond the last epoch {}",
                args.epochs - 1
            );
        }
        if args.monte_carlo == Some(0) {
            bail!("--monte-carlo needs at least one run");
        }
        let mut config = SmootherConfig::default();
        config.hatch =
            HatchConfig::new(args.smoothing_s, Some(args.dt_s)).context("--smoothing-s")?;
        config.form = match args.form {
            FormArg::Simplified => Form::Simplified,
            FormArg::Exact => Form::Exact,
        };
        config.sigma_phase_m = args.sigma_phase_m;
        // Only the requested resets: no gap or code-carrier test on simulated data.
        config.slips.max_gap_s = f64::MAX;
        config.slips.cmc_threshold_m = f64::MAX;
        LineOfSight::new(config).context("--sigma-phase-m")?;
        let mut reset = vec![false; args.epochs];
        for &i in &args.reset_at {
            reset[i] = true;
        }
        Ok(Propagation {
            args: args.clone(),
            model,
            config,
            reset,
        })
    }

    /// The rows: the propagated σ of every epoch, with the Monte Carlo σ when asked for.
    pub fn rows(&self) -> anyhow::Result<Vec<Row>> {
        let mut rows = self.propagated()?;
        if let Some(runs) = self.args.monte_carlo {
            for (row, s) in rows.iter_mut().zip(self.monte_carlo(runs)?) {
                row.sigma_mc_m = Some(s);
            }
        }
        Ok(rows)
    }

    /// σ of the converged filter (no reset), by running the recursion for 30 T: the paper's
    /// limit line (0.071 m for white noise σ_WN = 1, 0.577 m for Gauss-Markov σ_GM = 1,
    /// τ = 50 s).
    pub fn converged_sigma_m(&self) -> anyhow::Result<f64> {
        let (dt_s, t_s) = (self.args.dt_s, self.args.smoothing_s);
        let mut prop = Propagator::new(self.config.form, self.config.sigma_phase_m)?;
        let n = (30.0 * t_s / dt_s).ceil().clamp(1e3, 1e7) as u32;
        let mut var = prop.restart(&self.model);
        for k in 2..=n {
            var = prop.advance(hatch_weight(k, dt_s, t_s), dt_s, &self.model);
        }
        Ok(var.sqrt())
    }

    fn epoch_ns(&self, i: usize) -> i64 {
        (i as f64 * self.args.dt_s * 1e9).round() as i64
    }

    /// The propagated σ, from the filter run on noise-free data (the σ does not depend on
    /// data).
    fn propagated(&self) -> anyhow::Result<Vec<Row>> {
        let mut los = LineOfSight::new(self.config)?;
        let mut rows = Vec::with_capacity(self.reset.len());
        for (i, &r) in self.reset.iter().enumerate() {
            if r {
                los.request_reset();
            }
            let obs = Observation::single(0.0, 0.0);
            let out = los.update(self.epoch_ns(i), &obs, 0.0, &self.model)?;
            rows.push(Row {
                t_s: i as f64 * self.args.dt_s,
                k: out.k,
                sigma_m: out.sigma_m,
                sigma_mc_m: None,
            });
        }
        Ok(rows)
    }

    /// Empirical σ of R̂ - truth over `runs` simulated realisations of code = truth + ε and
    /// phase = truth + ambiguity + η (ALGORITHM.md §2: white + Gauss-Markov + constant floor).
    fn monte_carlo(&self, runs: usize) -> anyhow::Result<Vec<f64>> {
        let (model, dt_s) = (&self.model, self.args.dt_s);
        let mut rng = ChaCha8Rng::seed_from_u64(self.args.seed);
        let a = (-dt_s / model.tau_s()).exp();
        let b = (1.0 - a * a).sqrt();
        let mut sum_sq = vec![0.0f64; self.reset.len()];
        for _ in 0..runs {
            let mut los = LineOfSight::new(self.config)?;
            let floor: f64 = StandardNormal.sample(&mut rng);
            let mut g: f64 = StandardNormal.sample(&mut rng);
            let mut ambiguity_m = 0.0;
            for (i, &r) in self.reset.iter().enumerate() {
                if i > 0 {
                    let m: f64 = StandardNormal.sample(&mut rng);
                    g = a * g + b * m;
                }
                if r {
                    los.request_reset();
                    ambiguity_m += 1000.0;
                }
                let n: f64 = StandardNormal.sample(&mut rng);
                let eta: f64 = StandardNormal.sample(&mut rng);
                let eps =
                    model.sigma_wn_m() * n + model.sigma_gm_m() * g + model.sigma_nf_m() * floor;
                let truth = 2.2e7 + 600.0 * i as f64 * dt_s;
                let phase = truth + ambiguity_m + self.args.sigma_phase_m * eta;
                let obs = Observation::single(truth + eps, phase);
                let out = los.update(self.epoch_ns(i), &obs, 0.0, model)?;
                let e = out.range_m - truth;
                sum_sq[i] += e * e;
            }
        }
        Ok(sum_sq
            .into_iter()
            .map(|s| (s / runs as f64).sqrt())
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::testing::{assert_refused, parse};

    fn run(argv: &[&str]) -> anyhow::Result<Propagation> {
        Propagation::new(&parse(argv))
    }

    #[test]
    fn converged_sigma_is_the_closed_form_of_algorithm_md() {
        // White only: σ∞² = σ_WN² w/(2 - w), w = dt/T.
        let p = run(&[
            "--sigma-wn-m=1",
            "--sigma-gm-m=0",
            "--tau-s=50",
            "--epochs=1",
        ])
        .expect("valid");
        let w: f64 = 1.0 / 100.0;
        let white = (w / (2.0 - w)).sqrt();
        let got = p.converged_sigma_m().expect("runs");
        assert!((got - white).abs() < 1e-6, "{got} vs {white}");
        // Gauss-Markov only, τ = 50 s: σ∞² = w² (1 + (1-w)a) / ((1 - (1-w)²)(1 - (1-w)a)).
        let p = run(&[
            "--sigma-wn-m=0",
            "--sigma-gm-m=1",
            "--tau-s=50",
            "--epochs=1",
        ])
        .expect("valid");
        let (a, v) = ((-1.0f64 / 50.0).exp(), 1.0 - w);
        let gm = (w * w * (1.0 + v * a) / ((1.0 - v * v) * (1.0 - v * a))).sqrt();
        let got = p.converged_sigma_m().expect("runs");
        assert!((got - gm).abs() < 1e-6, "{got} vs {gm}");
        assert!((gm - 0.578336).abs() < 1e-6);
    }

    #[test]
    fn a_restart_returns_to_the_raw_code_sigma_and_the_monte_carlo_follows() {
        let p = run(&[
            "--sigma-wn-m=0.6",
            "--sigma-gm-m=0.3",
            "--tau-s=20",
            "--sigma-nf-m=0.1",
            "--smoothing-s=10",
            "--epochs=40",
            "--reset-at=25",
            "--monte-carlo=4000",
        ])
        .expect("valid");
        let rows = p.rows().expect("runs");
        let raw = (0.6f64.powi(2) + 0.3f64.powi(2) + 0.1f64.powi(2)).sqrt();
        for i in [0, 25] {
            assert_eq!(rows[i].k, 1);
            assert!((rows[i].sigma_m - raw).abs() < 1e-9, "{:?}", rows[i]);
        }
        assert_eq!(rows[24].k, 25);
        assert!(rows[24].sigma_m < 0.6 * raw);
        // 4000 runs: the σ estimate's relative standard error is about 1/sqrt(2·4000) = 1.1 %.
        for r in &rows {
            let mc = r.sigma_mc_m.expect("asked for");
            assert!((mc / r.sigma_m - 1.0).abs() < 0.05, "{r:?}");
        }
    }

    #[test]
    fn bad_values_are_refused_with_the_option_named() {
        let base = [
            "--sigma-wn-m=1",
            "--sigma-gm-m=0",
            "--tau-s=5",
            "--epochs=5",
        ];
        let bad = [
            ("--tau-s", "0"),
            ("--dt-s", "3601"),
            ("--reset-at", "5"),
            ("--monte-carlo", "0"),
        ];
        assert_refused(&base, &bad, |a: &PropagateArgs| {
            Propagation::new(a).map(|_| ())
        });
    }
}
