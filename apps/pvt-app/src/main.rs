//! `pvt-app`: carrier-smoothed GNSS positioning with propagated error bounds.
//!
//! The only place in the workspace with files, stdout, `anyhow` and progress bars. Exit status:
//! 0 on success, 2 on bad input or usage (one line on stderr) and when a batch ran to its end
//! with failed jobs (each in its summary), 1 when `validate` or `calibrate --check` finds a judged
//! cell where the error model under-bounds the data, never a panic on input.

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use pipeline::argv::usage_error_line;
use pipeline::{batch, output, run, truth};
// `::report`: the crate, not the module `report` this line names.
use ::report::{export, figures, html as report, plot};

mod cmd;
mod config;

/// Carrier-smoothed GNSS positioning with propagated error bounds and protection levels.
#[derive(Parser)]
#[command(name = "pvt-app", version, about, arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Options from a TOML file (keys: the long option names with `_` for `-`, top level or in a
    /// `[solve]`/`[compare]`/`[monitor]`/`[calibrate]` section); the command line overrides it
    /// (docs/config.md).
    #[arg(long, global = true)]
    config: Option<std::path::PathBuf>,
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
    /// Check a calibration table on other data: restarted filters, empirical / propagated σ
    /// per constellation, signal pair, elevation bin and filter age (exit 1 on under-bounding).
    Validate(cmd::validate::Args),
    /// Compare propagated, elevation-only and equal weighting on the same data.
    Compare(cmd::compare::Args),
    /// Range-domain integrity monitoring at a known station.
    Monitor(cmd::monitor::Args),
    /// Write a simulated scenario with known truth (RINEX observation + navigation, truth).
    Simulate(cmd::simulate::Args),
    /// The embedded default: simulate, calibrate, solve with both weightings, compare.
    Demo(cmd::demo::Args),
    /// Configuration files: `config --print COMMAND [OPTIONS]` writes the effective one.
    Config(config::Args),
    /// RINEX 3.05 observation and navigation files from an RTCM 3 capture.
    Convert(cmd::convert::Args),
    /// Positions and protection levels from an RTCM 3 stream (file, stdin, TCP, NTRIP), epoch by
    /// epoch.
    Live(cmd::live::Args),
}

fn main() -> ExitCode {
    let cli = match parse(std::env::args_os().collect()) {
        Err(Parsed::Config(e)) => {
            eprintln!("pvt-app: {e:#}");
            return ExitCode::from(2);
        }
        Err(Parsed::Clap(e)) => Err(e),
        Ok(cli) => Ok(cli),
    };
    let cli = match cli {
        Ok(cli) => cli,
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            // `pvt-app` alone: the help, on stderr (a usage error all the same).
            let _ = e.print();
            return ExitCode::from(2);
        }
        Err(e) if e.use_stderr() => {
            eprintln!("pvt-app: {}", usage_error_line(&e.to_string()));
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
        // The reader of stdout left (`pvt-app inspect --json | head`): a quiet end, as other
        // Unix tools make it.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        // A check that ran and found under-bounding cells: a verdict, not bad input.
        Err(e) if e.downcast_ref::<cmd::validate::UnderBound>().is_some() => {
            eprintln!("pvt-app: {e:#}");
            ExitCode::from(1)
        }
        Err(e) => {
            // One line: the context chain joined by ": ".
            eprintln!("pvt-app: {e:#}");
            // Also a batch that ran to its end with failed jobs (listed in its summary).
            ExitCode::from(2)
        }
    }
}

/// Whether an error comes from writing to a pipe whose reader has gone.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            || c.downcast_ref::<serde_json::Error>()
                .and_then(serde_json::Error::io_error_kind)
                == Some(std::io::ErrorKind::BrokenPipe)
    })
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
    let cli = parse(argv.collect()).map_err(|e| match e {
        Parsed::Clap(e) => anyhow::anyhow!("{}", e.to_string().trim()),
        Parsed::Config(e) => e,
    })?;
    dispatch(cli)
}

/// Parses a command line (with the program name) and records its options for the report
/// ([`report::record_settings`]).
fn parse(argv: Vec<std::ffi::OsString>) -> Result<Cli, Parsed> {
    let command = Cli::command();
    let (argv, from_file) =
        config::expand(argv, &command, &mut |note| eprintln!("pvt-app: {note}"))
            .map_err(Parsed::Config)?;
    let matches = command
        .clone()
        .try_get_matches_from(argv)
        .map_err(Parsed::Clap)?;
    if let Some((name, sub)) = matches.subcommand() {
        if let Some(sub_command) = command.find_subcommand(name) {
            report::record_settings(pipeline::config_file::settings(
                sub_command,
                sub,
                &from_file,
            ));
        }
    }
    Cli::from_arg_matches(&matches).map_err(Parsed::Clap)
}

/// Why a command line was not parsed.
enum Parsed {
    /// A usage error.
    Clap(clap::Error),
    /// A bad `--config` file (one line, exit 2).
    Config(anyhow::Error),
}

fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Propagate(a) => cmd::propagate::run(a),
        Command::Satpos(a) => cmd::satpos::run(a),
        Command::Solve(a) => cmd::solve::run_cmd(a),
        Command::Calibrate(a) => cmd::calibrate::run(a),
        Command::Validate(a) => cmd::validate::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::Monitor(a) => cmd::monitor::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Config(a) => config::run(a, Cli::command()),
        Command::Convert(a) => cmd::convert::run(a),
        Command::Live(a) => cmd::live::run(a),
    }
}
