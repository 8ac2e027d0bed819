//! `pvt-app demo`: the embedded default. Simulates the project's own scenario (known truth),
//! calibrates the error model from its raw code-minus-carrier, solves with propagated,
//! elevation-only and equal weighting, and writes the comparison report — each step through the
//! same command line a user would type, so the demo exercises the real paths.

use std::path::PathBuf;

use anyhow::Context;

/// Options of `demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder for the scenario, the calibration and the report (a fresh temporary folder if
    /// absent).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Scenario length (s).
    #[arg(long, default_value_t = 3600)]
    duration_s: u64,
    /// Epoch spacing (s).
    #[arg(long, default_value_t = 1)]
    interval_s: u64,
    /// Random seed of the scenario.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Runs `demo`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let dir = match args.out {
        Some(d) => d,
        None => std::env::temp_dir().join(format!("pvt-demo-{}", std::process::id())),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let p = |name: &str| dir.join(name).display().to_string();
    let station = sim::DEFAULT_STATION_ECEF_M
        .map(|v| format!("{v}"))
        .join(",");
    let started = std::time::Instant::now();

    eprintln!(
        "demo 1/3: simulating {} s at {} s (seed {}) into {}",
        args.duration_s,
        args.interval_s,
        args.seed,
        dir.display()
    );
    crate::run_args([
        "simulate",
        "--out",
        &p(""),
        "--seed",
        &args.seed.to_string(),
        "--duration-s",
        &args.duration_s.to_string(),
        "--interval-s",
        &args.interval_s.to_string(),
        "--systems",
        "G,E",
        "--station",
        &station,
    ])?;

    eprintln!("demo 2/3: calibrating the error model from the raw code-minus-carrier");
    crate::run_args([
        "calibrate",
        "--obs",
        &p("sim.obs.rnx"),
        "--nav",
        &p("sim.nav.rnx"),
        "--out",
        &p("calibration.json"),
        "--plots",
        &p("calibration-plots"),
    ])?;

    eprintln!("demo 3/3: solving with propagated, elevation-only and equal weighting");
    let mut compare = vec![
        "compare".to_string(),
        "--obs".into(),
        p("sim.obs.rnx"),
        "--nav".into(),
        p("sim.nav.rnx"),
        "--calibration".into(),
        p("calibration.json"),
        "--truth".into(),
        station.clone(),
        // The simulated orbits and clocks are exact and its troposphere is the solver's model.
        "--sis-sigma".into(),
        "G=0,E=0".into(),
        "--tropo-zenith-sigma-m".into(),
        "0".into(),
        "--out".into(),
        p("report"),
        // The HTML report (report/report.html) beside report.md.
        "--report".into(),
        p("report"),
    ];
    let errors = dir.join("truth_errors.csv");
    if errors.is_file() {
        compare.push("--truth-errors".into());
        compare.push(errors.display().to_string());
    }
    crate::run_args(compare)?;
    eprintln!(
        "demo finished in {:.1} s; scenario, calibration and report in {}",
        started.elapsed().as_secs_f64(),
        dir.display()
    );
    Ok(())
}
