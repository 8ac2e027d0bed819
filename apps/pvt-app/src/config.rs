//! `pvt-app config --print COMMAND [OPTIONS]`: the effective configuration of that command line
//! (every option, defaults too) as a `--config` file. Reading config files (TOML, RTKLIB
//! `.conf`) and printing them is [`pipeline::config_file`]'s.

use std::io::Write as _;

pub use pipeline::config_file::expand;

/// Options of `config`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Write the effective configuration (TOML) of the command line that follows, e.g.
    /// `pvt-app config --print solve --obs A --nav B --config base.toml`.
    #[arg(long)]
    pub print: bool,
    /// The command line whose configuration is printed.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
    pub command: Vec<String>,
}

/// Runs `config --print` for the CLI `command`.
pub fn run(a: Args, command: clap::Command) -> anyhow::Result<()> {
    if !a.print || a.command.is_empty() {
        anyhow::bail!("config: give --print COMMAND [OPTIONS], e.g. `pvt-app config --print solve --obs A --nav B`");
    }
    let argv: Vec<std::ffi::OsString> = std::iter::once("pvt-app".to_string())
        .chain(a.command)
        .map(Into::into)
        .collect();
    let (argv, _) = expand(argv, &command, &mut |note| eprintln!("pvt-app: {note}"))?;
    let matches = command
        .clone()
        .try_get_matches_from(argv)
        .map_err(|e| anyhow::anyhow!("{}", pipeline::argv::usage_error_line(&e.to_string())))?;
    let Some((name, sub)) = matches.subcommand() else {
        anyhow::bail!("config --print: name a command");
    };
    let sub_command = command
        .find_subcommand(name)
        .ok_or_else(|| anyhow::anyhow!("config --print: unknown command {name}"))?;
    let program = concat!("pvt-app ", env!("CARGO_PKG_VERSION"));
    let text = pipeline::config_file::print(program, name, sub_command, sub);
    write!(std::io::stdout().lock(), "{text}")?;
    Ok(())
}
