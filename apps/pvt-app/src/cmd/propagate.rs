//! `pvt-app propagate`: the propagated σ of one smoothed line of sight under a constant error
//! model (the paper's Figures 4 and 5), optionally against a Monte Carlo run of the Hatch filter.
//!
//! CSV on stdout: `epoch,t_s,k,sigma_m` (+ `sigma_mc_m` with `--monte-carlo`), one row per epoch.

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{bail, Context};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use smooth::{
    hatch_weight, Form, HatchConfig, LineOfSight, Observation, Propagator, SmootherConfig,
};
use stochastic::ModelParams;

use crate::plot::{self, Series};

/// Propagator form on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormArg {
    /// State [e, g]: carrier noise neglected.
    Simplified,
    /// State [e, g, η]: white carrier noise of --sigma-phase-m.
    Exact,
}

/// Largest code error σ accepted (m).
const MAX_CODE_SIGMA_M: f64 = 100.0;
/// Largest Gauss-Markov correlation time accepted (s, about 12 days).
const MAX_TAU_S: f64 = 1e6;
/// Largest carrier-phase noise σ accepted (m: several cycles is no phase tracking).
const MAX_PHASE_SIGMA_M: f64 = 1.0;

/// Options of `propagate`.
#[derive(clap::Args)]
pub struct Args {
    /// White-noise σ of the raw code (m, within [0, 100]).
    #[arg(long, allow_negative_numbers = true)]
    sigma_wn_m: f64,
    /// Gauss-Markov σ of the raw code (m, within [0, 100]).
    #[arg(long, allow_negative_numbers = true)]
    sigma_gm_m: f64,
    /// Gauss-Markov correlation time τ (s, within (0, 10⁶]).
    #[arg(long, allow_negative_numbers = true)]
    tau_s: f64,
    /// Noise-floor σ (m, within [0, 100]): a bias no filter removes, added at the output.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    sigma_nf_m: f64,
    /// White carrier-phase noise σ_Φ (m, within [0, 1]), used by --form exact (and the Monte
    /// Carlo run).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    sigma_phase_m: f64,
    /// Hatch filter time constant T (s, within (0, 3600]).
    #[arg(long, default_value_t = smooth::DEFAULT_SMOOTHING_S, allow_negative_numbers = true)]
    smoothing_s: f64,
    /// Epoch spacing (s, within (0, 3600]).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    dt_s: f64,
    /// Number of epochs.
    #[arg(long)]
    epochs: usize,
    /// 0-based epoch indices where the filter restarts with k = 1 (epoch 0 always does).
    #[arg(long, value_delimiter = ',')]
    reset_at: Vec<usize>,
    /// Propagator form.
    #[arg(long, value_enum, default_value_t = FormArg::Simplified)]
    form: FormArg,
    /// Also run the Hatch filter on this many simulated error realisations.
    #[arg(long, value_name = "RUNS")]
    monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo simulation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Draw σ against time into this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
}

/// One epoch of the output.
struct Row {
    t_s: f64,
    k: u32,
    sigma_m: f64,
    sigma_mc_m: Option<f64>,
}

/// Runs `propagate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    use crate::run::{check_range, Range, MAX_SMOOTHING_S};
    for (name, v, range) in [
        (
            "--sigma-wn-m",
            args.sigma_wn_m,
            Range::closed(0.0, MAX_CODE_SIGMA_M),
        ),
        (
            "--sigma-gm-m",
            args.sigma_gm_m,
            Range::closed(0.0, MAX_CODE_SIGMA_M),
        ),
        ("--tau-s", args.tau_s, Range::above(0.0, MAX_TAU_S)),
        (
            "--sigma-nf-m",
            args.sigma_nf_m,
            Range::closed(0.0, MAX_CODE_SIGMA_M),
        ),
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
    if !(args.dt_s.is_finite() && args.dt_s > 0.0) {
        bail!(
            "--dt-s must be a positive number of seconds, got {}",
            args.dt_s
        );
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
    config.hatch = HatchConfig::new(args.smoothing_s, Some(args.dt_s)).context("--smoothing-s")?;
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

    let mut rows = propagate(&args, config, &model, &reset)?;
    if let Some(runs) = args.monte_carlo {
        let mc = monte_carlo(&args, config, &model, &reset, runs)?;
        for (row, s) in rows.iter_mut().zip(mc) {
            row.sigma_mc_m = Some(s);
        }
    }

    let stdout = std::io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    let mc = args.monte_carlo.is_some();
    writeln!(
        out,
        "epoch,t_s,k,sigma_m{}",
        if mc { ",sigma_mc_m" } else { "" }
    )?;
    for (i, r) in rows.iter().enumerate() {
        write!(out, "{i},{},{},{}", r.t_s, r.k, r.sigma_m)?;
        if let Some(s) = r.sigma_mc_m {
            write!(out, ",{s}")?;
        }
        writeln!(out)?;
    }
    out.flush()?;

    if let Some(path) = &args.plot {
        let mut series = vec![Series::line(
            format!("propagated ({:?})", args.form).to_lowercase(),
            rows.iter().map(|r| (r.t_s, r.sigma_m)).collect(),
        )];
        let t_end = rows.last().map_or(0.0, |r| r.t_s);
        let limit = converged_sigma_m(&args, config, &model)?;
        series.push(Series::dashed(
            format!("converged σ∞ = {limit:.3} m"),
            vec![(0.0, limit), (t_end, limit)],
        ));
        if let Some(runs) = args.monte_carlo {
            series.push(Series::points(
                format!("Monte Carlo, {runs} runs"),
                rows.iter()
                    .filter_map(|r| Some((r.t_s, r.sigma_mc_m?)))
                    .collect(),
            ));
        }
        let subtitle = format!(
            "closed model, no station: T = {} s, σ_WN = {} m, σ_GM = {} m, τ = {} s, σ_NF = {} m, Δt = {} s",
            args.smoothing_s, args.sigma_wn_m, args.sigma_gm_m, args.tau_s, args.sigma_nf_m, args.dt_s
        );
        plot::Chart::new(
            "Smoothed-range σ against filter age",
            &plot::Frame::plain(&subtitle),
            plot::Axis::linear("filter age (s)"),
            plot::Axis::linear("σ of the smoothed range (m)").from_zero(),
        )
        .series(series)
        .write(path)?;
    }
    Ok(())
}

/// σ of the converged filter (no reset), by running the recursion for 30 T: the paper's limit
/// line (0.071 m for white noise σ_WN = 1, 0.577 m for Gauss-Markov σ_GM = 1, τ = 50 s).
fn converged_sigma_m(
    args: &Args,
    config: SmootherConfig,
    model: &ModelParams,
) -> anyhow::Result<f64> {
    let mut prop = Propagator::new(config.form, config.sigma_phase_m)?;
    let n = (30.0 * args.smoothing_s / args.dt_s).ceil().clamp(1e3, 1e7) as u32;
    let mut var = prop.restart(model);
    for k in 2..=n {
        var = prop.advance(
            hatch_weight(k, args.dt_s, args.smoothing_s),
            args.dt_s,
            model,
        );
    }
    Ok(var.sqrt())
}

fn epoch_ns(i: usize, dt_s: f64) -> i64 {
    (i as f64 * dt_s * 1e9).round() as i64
}

/// The propagated σ, from the filter run on noise-free data (the σ does not depend on data).
fn propagate(
    args: &Args,
    config: SmootherConfig,
    model: &ModelParams,
    reset: &[bool],
) -> anyhow::Result<Vec<Row>> {
    let mut los = LineOfSight::new(config)?;
    let mut rows = Vec::with_capacity(args.epochs);
    for (i, &r) in reset.iter().enumerate() {
        if r {
            los.request_reset();
        }
        let out = los.update(
            epoch_ns(i, args.dt_s),
            &Observation::single(0.0, 0.0),
            0.0,
            model,
        )?;
        rows.push(Row {
            t_s: i as f64 * args.dt_s,
            k: out.k,
            sigma_m: out.sigma_m,
            sigma_mc_m: None,
        });
    }
    Ok(rows)
}

/// Empirical σ of R̂ - truth over `runs` simulated realisations of code = truth + ε and
/// phase = truth + ambiguity + η (ALGORITHM.md §2: white + Gauss-Markov + constant floor).
fn monte_carlo(
    args: &Args,
    config: SmootherConfig,
    model: &ModelParams,
    reset: &[bool],
    runs: usize,
) -> anyhow::Result<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let a = (-args.dt_s / model.tau_s()).exp();
    let b = (1.0 - a * a).sqrt();
    let mut sum_sq = vec![0.0f64; reset.len()];
    for _ in 0..runs {
        let mut los = LineOfSight::new(config)?;
        let floor: f64 = StandardNormal.sample(&mut rng);
        let mut g: f64 = StandardNormal.sample(&mut rng);
        let mut ambiguity_m = 0.0;
        for (i, &r) in reset.iter().enumerate() {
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
            let eps = model.sigma_wn_m() * n + model.sigma_gm_m() * g + model.sigma_nf_m() * floor;
            let truth = 2.2e7 + 600.0 * i as f64 * args.dt_s;
            let obs =
                Observation::single(truth + eps, truth + ambiguity_m + args.sigma_phase_m * eta);
            let out = los.update(epoch_ns(i, args.dt_s), &obs, 0.0, model)?;
            let e = out.range_m - truth;
            sum_sq[i] += e * e;
        }
    }
    Ok(sum_sq
        .into_iter()
        .map(|s| (s / runs as f64).sqrt())
        .collect())
}
