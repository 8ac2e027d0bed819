//! `pvt-app simulate`: a simulated scenario with known truth (docs/simulator.md). The options,
//! the scenario and its files are [`pipeline::simulate`]'s; here: the report on stderr.

/// Options of `simulate`.
pub type Args = pipeline::simulate::SimulateArgs;

/// Runs `simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let simulated = pipeline::simulate::simulate(&args)?;
    for line in simulated.report_lines(&args.out) {
        eprintln!("pvt-app: {line}");
    }
    Ok(())
}
