//! `pvt-app`: carrier-smoothed GNSS positioning with propagated error bounds.
//!
//! The only place in the workspace with files, stdout, `anyhow` and progress bars. Exit status:
//! 0 on success, 2 on bad input or usage (one line on stderr) and when a batch ran to its end
//! with failed jobs (each in its summary), never a panic on input.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod batch;
mod cmd;
mod output;
mod plot;
mod run;
mod stats;
mod truth;

/// Carrier-smoothed GNSS positioning with propagated error bounds and protection levels.
#[derive(Parser)]
#[command(name = "pvt-app", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print what is in an observation file (RINEX 2/3/4, CRINEX, gzip).
    Inspect(cmd::inspect::Args),
    /// Propagate the smoothed-range σ of one line of sight for a constant error model.
    Propagate(cmd::propagate::Args),
    /// Satellite positions and clocks at one time, from navigation files (and SP3).
    Satpos(cmd::satpos::Args),
    /// Position, protection levels and fault detection per epoch from smoothed ranges.
    Solve(cmd::solve::Args),
    /// Calibrate the error model from raw code-minus-carrier (and check it against the data).
    Calibrate(cmd::calibrate::Args),
    /// Compare propagated, elevation-only and equal weighting on the same data.
    Compare(cmd::compare::Args),
    /// Range-domain integrity monitoring at a known station.
    Monitor(cmd::monitor::Args),
    /// Write a simulated scenario with known truth (RINEX observation + navigation, truth).
    Simulate(cmd::simulate::Args),
    /// The embedded default: simulate, calibrate, solve with both weightings, compare.
    Demo(cmd::demo::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            // Usage errors are one line too: clap's first line, without its "error: ".
            let text = e.to_string();
            let first = text.lines().next().unwrap_or("invalid usage");
            eprintln!("pvt-app: {}", first.trim_start_matches("error: "));
            return ExitCode::from(2);
        }
        Err(e) => {
            // --help, --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
    };
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the context chain joined by ": ".
            eprintln!("pvt-app: {e:#}");
            // Also a batch that ran to its end with failed jobs (listed in its summary).
            ExitCode::from(2)
        }
    }
}

/// Runs the command line `args` (without the program name) in this process, as `demo` does for
/// its steps.
pub fn run_args<I, S>(args: I) -> anyhow::Result<()>
where
    I: IntoIterator<Item = S>,
    S: Into<std::ffi::OsString> + Clone,
{
    let argv = std::iter::once(std::ffi::OsString::from("pvt-app"))
        .chain(args.into_iter().map(Into::into));
    let cli = Cli::try_parse_from(argv).map_err(|e| anyhow::anyhow!("{}", e.to_string().trim()))?;
    dispatch(cli)
}

fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Propagate(a) => cmd::propagate::run(a),
        Command::Satpos(a) => cmd::satpos::run(a),
        Command::Solve(a) => cmd::solve::run_cmd(a),
        Command::Calibrate(a) => cmd::calibrate::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::Monitor(a) => cmd::monitor::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Demo(a) => cmd::demo::run(a),
    }
}
