//! `--config FILE.toml`: the options of a command in a file, for any clap command (the CLI's,
//! the Python package's). Keys are the long option names with
//! `_` for `-` (`elevation_mask_deg = 15`); top-level keys apply to every command that has the
//! option, a `[solve]` (`[compare]`, ...) section only to that command. The command line
//! overrides the file. A key that is no option (of the section's command, or of any command
//! at the top level) is refused, naming it. The file becomes command-line arguments before the
//! command line is parsed: a run with a config file is the run of the equal command line.
//!
//! An RTKLIB `.conf` file (by its extension) is read for the keys that have an equivalent here
//! ([`rtklib_conf`]); the others are named as ignored.
//!
//! [`print()`] writes the effective configuration of a parsed command line (every option,
//! defaults too) as such a file (`pvt-app config --print COMMAND [OPTIONS]`), [`settings`]
//! lists it for a report.

use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context};

/// The commands whose options a config file may set.
const SECTIONS: [&str; 5] = ["solve", "compare", "monitor", "calibrate", "propagate"];

/// Expands `--config FILE` of `argv` (program, subcommand, ...) into the options it sets that
/// the command line does not; returns the new command line and the options taken from the file.
/// `note` receives what is said about the file (an RTKLIB `.conf` file's keys used and
/// ignored).
pub fn expand(
    argv: Vec<OsString>,
    command: &clap::Command,
    note: &mut dyn FnMut(&str),
) -> anyhow::Result<(Vec<OsString>, Vec<String>)> {
    let Some(name) = argv.get(1).and_then(|s| s.to_str()).map(str::to_string) else {
        return Ok((argv, Vec::new()));
    };
    if name == "config" {
        // `config --print COMMAND ...` expands the command line it prints, itself.
        return Ok((argv, Vec::new()));
    }
    let mut path: Option<PathBuf> = None;
    for (i, a) in argv.iter().enumerate().skip(2) {
        let Some(a) = a.to_str() else { continue };
        if a == "--config" {
            path = argv.get(i + 1).map(PathBuf::from);
            if path.is_none() {
                bail!("--config: a value is required (a TOML file)");
            }
        } else if let Some(p) = a.strip_prefix("--config=") {
            path = Some(PathBuf::from(p));
        }
    }
    let Some(path) = path else {
        return Ok((argv, Vec::new()));
    };
    let Some(sub) = command.find_subcommand(&name) else {
        return Ok((argv, Vec::new()));
    };
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let table: toml::Table = if path.extension().is_some_and(|e| e == "conf") {
        let (table, text_note) = rtklib_conf(&text);
        note(&format!("{}: {text_note}", path.display()));
        table
    } else {
        text.parse().map_err(|e: toml::de::Error| {
            anyhow::anyhow!(
                "reading {}: {}",
                path.display(),
                e.to_string().lines().next().unwrap_or("not TOML")
            )
        })?
    };
    let given: Vec<String> = argv
        .iter()
        .skip(2)
        .filter_map(|a| a.to_str())
        .filter(|a| a.starts_with("--"))
        .map(|a| a.split('=').next().unwrap_or(a).to_string())
        .collect();
    let mut extra: Vec<OsString> = Vec::new();
    let mut from_file = Vec::new();
    let mut apply = |key: &str,
                     value: &toml::Value,
                     section: Option<&str>,
                     extra: &mut Vec<OsString>|
     -> anyhow::Result<()> {
        let long = key.replace('_', "-");
        let arg = sub
            .get_arguments()
            .find(|a| a.get_long() == Some(long.as_str()) && long != "config");
        let Some(arg) = arg else {
            let known_elsewhere = section.is_none()
                && SECTIONS.iter().any(|c| {
                    command.find_subcommand(c).is_some_and(|s| {
                        s.get_arguments()
                            .any(|a| a.get_long() == Some(long.as_str()))
                    })
                });
            if known_elsewhere {
                return Ok(());
            }
            let place = section.map_or(String::new(), |s| format!("[{s}] "));
            bail!(
                "reading {}: {place}unknown key `{key}`: not an option of {} (keys are the long \
                 option names with `_` for `-`)",
                path.display(),
                section.unwrap_or(name.as_str())
            );
        };
        if given.iter().any(|g| *g == format!("--{long}")) {
            // The command line overrides the file.
            return Ok(());
        }
        let takes_values = arg.get_action().takes_values();
        let scalar = |v: &toml::Value| -> anyhow::Result<String> {
            Ok(match v {
                toml::Value::String(s) => s.clone(),
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::Float(f) => f.to_string(),
                toml::Value::Boolean(b) => b.to_string(),
                other => bail!(
                    "reading {}: `{key}`: a {} is no option value",
                    path.display(),
                    other.type_str()
                ),
            })
        };
        match value {
            toml::Value::Boolean(b) if !takes_values => {
                if *b {
                    extra.push(format!("--{long}").into());
                }
            }
            toml::Value::Array(items) => {
                let values = items
                    .iter()
                    .map(&scalar)
                    .collect::<anyhow::Result<Vec<_>>>()?;
                if matches!(arg.get_action(), clap::ArgAction::Append) {
                    for v in values {
                        extra.push(format!("--{long}={v}").into());
                    }
                } else {
                    extra.push(format!("--{long}={}", values.join(",")).into());
                }
            }
            v => extra.push(format!("--{long}={}", scalar(v)?).into()),
        }
        from_file.push(format!("--{long}"));
        Ok(())
    };
    for (k, v) in &table {
        match v {
            toml::Value::Table(section) if SECTIONS.contains(&k.as_str()) => {
                if *k == name {
                    for (k2, v2) in section {
                        apply(k2, v2, Some(k), &mut extra)?;
                    }
                } else if let Some(other) = command.find_subcommand(k) {
                    // Another command's section: its keys must be its options all the same.
                    for k2 in section.keys() {
                        let long = k2.replace('_', "-");
                        if !other
                            .get_arguments()
                            .any(|a| a.get_long() == Some(long.as_str()))
                        {
                            bail!(
                                "reading {}: [{k}] unknown key `{k2}`: not an option of {k}",
                                path.display()
                            );
                        }
                    }
                }
            }
            toml::Value::Table(_) => bail!(
                "reading {}: unknown section [{k}] (sections: {})",
                path.display(),
                SECTIONS.join(", ")
            ),
            v => apply(k, v, None, &mut extra)?,
        }
    }
    let mut out: Vec<OsString> = argv[..2].to_vec();
    out.extend(extra);
    out.extend(argv[2..].iter().cloned());
    Ok((out, from_file))
}

/// The options of an RTKLIB `.conf` file that have an equivalent here (elevation mask, systems,
/// frequencies and ionosphere option as the combination; Saastamoinen troposphere and broadcast
/// orbits are what this engine does anyway) and a note naming the keys used and ignored.
pub fn rtklib_conf(text: &str) -> (toml::Table, String) {
    let mut kv: Vec<(String, String)> = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if let Some((k, v)) = line.split_once('=') {
            kv.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    let get = |k: &str| kv.iter().find(|(a, _)| a == k).map(|(_, v)| v.as_str());
    let mut t = toml::Table::new();
    let mut used = Vec::new();
    if let Some(v) = get("pos1-elmask").and_then(|v| v.parse::<f64>().ok()) {
        t.insert("elevation_mask_deg".into(), toml::Value::Float(v));
        used.push("pos1-elmask");
    }
    if let Some(bits) = get("pos1-navsys").and_then(|v| v.parse::<u32>().ok()) {
        let systems: Vec<toml::Value> = [(1, "G"), (4, "R"), (8, "E"), (16, "J"), (32, "C")]
            .iter()
            .filter(|(b, _)| bits & b != 0)
            .map(|(_, l)| toml::Value::String((*l).to_string()))
            .collect();
        if !systems.is_empty() {
            t.insert("systems".into(), toml::Value::Array(systems));
            used.push("pos1-navsys");
        }
    }
    let iono = get("pos1-ionoopt");
    let freq = get("pos1-frequency");
    let combination = match (iono, freq) {
        (Some("dual-freq" | "iflc"), _) => Some("iono-free"),
        (Some("brdc"), _) | (None, Some("l1")) => Some("single"),
        (None, Some(f)) if f.contains('+') => Some("iono-free"),
        _ => None,
    };
    if let Some(c) = combination {
        t.insert("combination".into(), toml::Value::String(c.into()));
        used.extend(
            ["pos1-ionoopt", "pos1-frequency"]
                .iter()
                .filter(|k| get(k).is_some()),
        );
    }
    // Equivalent to what is done anyway: accepted, nothing to set.
    for (k, same) in [
        ("pos1-tropopt", "saas"),
        ("pos1-sateph", "brdc"),
        ("pos1-posmode", "single"),
    ] {
        if get(k) == Some(same) {
            used.push(k);
        }
    }
    let ignored: Vec<&str> = kv
        .iter()
        .map(|(k, _)| k.as_str())
        .filter(|k| !used.contains(k))
        .collect();
    let note = format!(
        "RTKLIB options used: {}; ignored (no equivalent here): {}",
        if used.is_empty() {
            "none".to_string()
        } else {
            used.join(", ")
        },
        if ignored.is_empty() {
            "none".to_string()
        } else {
            ignored.join(", ")
        }
    );
    (t, note)
}

/// The effective configuration of a parsed command line as TOML: a `[command]` section with
/// every option that has a value; `program` (name and version) heads it.
pub fn print(
    program: &str,
    name: &str,
    command: &clap::Command,
    matches: &clap::ArgMatches,
) -> String {
    let mut s = format!("# {program} effective configuration\n[{name}]\n");
    for arg in command.get_arguments() {
        let id = arg.get_id().as_str();
        let Some(long) = arg.get_long() else { continue };
        if matches!(id, "help" | "version" | "config") {
            continue;
        }
        let Some(raw) = matches.get_raw(id) else {
            continue;
        };
        let values: Vec<String> = raw.map(|v| v.to_string_lossy().into_owned()).collect();
        let key = long.replace('-', "_");
        let takes_values = arg.get_action().takes_values();
        let one = |v: &str| -> String {
            if !takes_values && (v == "true" || v == "false") {
                v.to_string()
            } else if v.parse::<f64>().is_ok_and(f64::is_finite) && !v.starts_with('+') {
                v.to_string()
            } else {
                toml::Value::String(v.to_string()).to_string()
            }
        };
        let multiple = arg.get_num_args().is_some_and(|r| r.max_values() > 1)
            || matches!(arg.get_action(), clap::ArgAction::Append)
            || arg.get_value_delimiter().is_some();
        if multiple {
            let items: Vec<String> = values.iter().map(|v| one(v)).collect();
            let _ = writeln!(s, "{key} = [{}]", items.join(", "));
        } else if let Some(v) = values.first() {
            let _ = writeln!(s, "{key} = {}", one(v));
        }
    }
    s
}

/// One option of a command as run: (name, value, "command line" / "config file" / "default").
pub type Setting = (String, String, &'static str);

/// Every option of a subcommand with its value (as given or the default) and its source
/// (`from_file`: the options [`expand`] took from a file).
pub fn settings(
    command: &clap::Command,
    matches: &clap::ArgMatches,
    from_file: &[String],
) -> Vec<Setting> {
    let mut out = Vec::new();
    for arg in command.get_arguments() {
        let id = arg.get_id().as_str();
        let Some(long) = arg.get_long() else { continue };
        if matches!(id, "help" | "version") {
            continue;
        }
        let values: Vec<String> = matches
            .get_raw(id)
            .map(|v| v.map(|x| x.to_string_lossy().into_owned()).collect())
            .unwrap_or_default();
        let source = match matches.value_source(id) {
            Some(_) if from_file.iter().any(|f| *f == format!("--{long}")) => "config file",
            Some(clap::parser::ValueSource::CommandLine) => "command line",
            Some(clap::parser::ValueSource::DefaultValue) => "default",
            Some(_) => "environment",
            None => "not set",
        };
        out.push((format!("--{long}"), values.join(" "), source));
    }
    out
}

#[cfg(test)]
mod tests;
