//! `pvt-app propagate`: the propagated σ of one smoothed line of sight under a constant error
//! model (the paper's Figures 4 and 5), optionally against a Monte Carlo run of the Hatch filter
//! (both [`pipeline::propagate`]'s; here: the CSV and the plot).
//!
//! CSV on stdout: `epoch,t_s,k,sigma_m` (+ `sigma_mc_m` with `--monte-carlo`), one row per epoch.

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use pipeline::propagate::{PropagateArgs, Propagation};

use crate::plot::{self, Series};

/// Options of `propagate`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    run: PropagateArgs,
    /// Draw σ against time into this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
}

/// Runs `propagate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let p = Propagation::new(&args.run)?;
    let rows = p.rows()?;
    let stdout = std::io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    let mc = args.run.monte_carlo.is_some();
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
        let a = &args.run;
        let mut series = vec![Series::line(
            format!("propagated ({:?})", a.form).to_lowercase(),
            rows.iter().map(|r| (r.t_s, r.sigma_m)).collect(),
        )];
        let t_end = rows.last().map_or(0.0, |r| r.t_s);
        let limit = p.converged_sigma_m()?;
        series.push(Series::dashed(
            format!("converged σ∞ = {limit:.3} m"),
            vec![(0.0, limit), (t_end, limit)],
        ));
        if let Some(runs) = a.monte_carlo {
            series.push(Series::points(
                format!("Monte Carlo, {runs} runs"),
                rows.iter()
                    .filter_map(|r| Some((r.t_s, r.sigma_mc_m?)))
                    .collect(),
            ));
        }
        let subtitle = format!(
            "closed model, no station: T = {} s, σ_WN = {} m, σ_GM = {} m, τ = {} s, σ_NF = {} m, Δt = {} s",
            a.smoothing_s, a.sigma_wn_m, a.sigma_gm_m, a.tau_s, a.sigma_nf_m, a.dt_s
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
