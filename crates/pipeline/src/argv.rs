//! A command's options parsed from an argument list by the same clap declarations as the CLI
//! (the Python package turns keyword options into one): same names, defaults, validation and
//! messages.

use anyhow::anyhow;

/// Parses `argv` (options only, no program or command name) into the options `T` of the
/// command `name`; a usage error is one line, as the CLI shows it ([`usage_error_line`]).
pub fn parse<T: clap::Args + clap::FromArgMatches, S: AsRef<str>>(
    name: &'static str,
    argv: &[S],
) -> anyhow::Result<T> {
    let command = T::augment_args(clap::Command::new(name).no_binary_name(true));
    let line = |e: clap::Error| anyhow!(usage_error_line(&e.to_string()));
    let matches = command
        .try_get_matches_from(argv.iter().map(|a| a.as_ref()))
        .map_err(line)?;
    T::from_arg_matches(&matches).map_err(line)
}

/// The one line of a clap usage error: its message without the usage and the hint lines.
pub fn usage_error_line(text: &str) -> String {
    let kept: Vec<&str> = text
        .lines()
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let line = kept.join(" ");
    let line = line.trim_start_matches("error: ");
    if line.is_empty() {
        "invalid usage (see --help)".into()
    } else {
        format!("{line} (see --help)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::RunArgs;

    fn argv(items: &[&str]) -> Vec<String> {
        items.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn defaults_and_values_as_the_cli_declares_them() {
        let a: RunArgs = parse("solve", &argv(&["--obs", "a.rnx", "--nav", "b", "c"])).unwrap();
        assert_eq!(a.nav.len(), 2);
        assert_eq!(a.smoothing_s, 100.0);
        assert_eq!(a.systems, ["G", "E"]);
        let a: RunArgs = parse(
            "solve",
            &argv(&[
                "--obs",
                "a",
                "--nav",
                "b",
                "--systems",
                "G",
                "--systems",
                "R,E",
            ]),
        )
        .unwrap();
        assert_eq!(a.systems, ["G", "R", "E"]);
    }

    /// The message of a refused command line.
    fn refusal(items: &[&str]) -> String {
        parse::<RunArgs, _>("solve", &argv(items))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_bad_value_is_one_line_naming_the_option() {
        let e = refusal(&["--obs", "a", "--nav", "b", "--smoothing-s", "x"]);
        assert!(
            e.starts_with("invalid value 'x' for '--smoothing-s <SMOOTHING_S>'"),
            "{e}"
        );
        assert!(e.ends_with("(see --help)") && !e.contains('\n'), "{e}");
        let e = refusal(&["--obs", "a", "--nav", "b", "--combination", "x"]);
        assert!(
            e.contains("[possible values: iono-free, divergence-free, single]"),
            "{e}"
        );
        let e = refusal(&["--nav", "b"]);
        assert!(e.contains("--obs"), "{e}");
    }
}
