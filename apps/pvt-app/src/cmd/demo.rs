//! `pvt-app demo`: the embedded default. Simulates the project's own scenario (known truth),
//! calibrates the error model from its raw code-minus-carrier, solves with propagated,
//! elevation-only and equal weighting, and writes the comparison report — each step through the
//! same command line a user would type ([`pipeline::simulate::DemoArgs::steps`]), so the demo
//! exercises the real paths.

use anyhow::Context;

/// Options of `demo`.
pub type Args = pipeline::simulate::DemoArgs;

/// Runs `demo`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let dir = args.dir();
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let started = std::time::Instant::now();
    for step in args.steps(&dir) {
        eprintln!("{}", step.note);
        crate::run_args(step.argv)?;
    }
    eprintln!(
        "demo finished in {:.1} s; scenario, calibration and report in {}",
        started.elapsed().as_secs_f64(),
        dir.display()
    );
    Ok(())
}
