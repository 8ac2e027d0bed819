//! Unit tests of `config_file`.
use super::*;

/// A CLI of two commands: `solve` (`--elevation-mask-deg`, `--systems`, `--signals`
/// repeatable, `--combination`, `--beidou-geo`) and `inspect` (`--json`).
fn cli() -> clap::Command {
    use clap::{Arg, ArgAction};
    let solve = clap::Command::new("solve")
        .arg(
            Arg::new("elevation_mask_deg")
                .long("elevation-mask-deg")
                .default_value("10"),
        )
        .arg(
            Arg::new("systems")
                .long("systems")
                .value_delimiter(',')
                .default_value("G,E"),
        )
        .arg(
            Arg::new("signals")
                .long("signals")
                .action(ArgAction::Append),
        )
        .arg(Arg::new("combination").long("combination"))
        .arg(
            Arg::new("beidou_geo")
                .long("beidou-geo")
                .action(ArgAction::SetTrue),
        );
    let inspect =
        clap::Command::new("inspect").arg(Arg::new("json").long("json").action(ArgAction::SetTrue));
    clap::Command::new("pvt-app")
        .arg(Arg::new("config").long("config").global(true))
        .subcommand(solve)
        .subcommand(inspect)
}

fn file(name: &str, text: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("pipeline-config-{}-{name}", std::process::id()));
    std::fs::write(&p, text).expect("a temporary file");
    p
}

fn expanded(args: &[&str]) -> anyhow::Result<(Vec<String>, Vec<String>, Vec<String>)> {
    let argv: Vec<OsString> = args.iter().map(OsString::from).collect();
    let mut notes = Vec::new();
    let (argv, from_file) = expand(argv, &cli(), &mut |n| notes.push(n.to_string()))?;
    let argv = argv
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    Ok((argv, from_file, notes))
}

#[test]
fn a_toml_file_becomes_options_before_the_command_line_which_overrides_it() {
    let p = file(
        "a.toml",
        "systems = [\"G\", \"R\"]\nbeidou_geo = true\n[solve]\nelevation_mask_deg = 15\nsignals = [\"G=C1C+C5X\", \"E=C1X+C7X\"]\n",
    );
    let config = p.display().to_string();
    let (argv, from_file, notes) =
        expanded(&["pvt-app", "solve", "--config", &config, "--systems", "E"]).expect("read");
    assert_eq!(
        argv[2..6],
        [
            "--beidou-geo",
            "--elevation-mask-deg=15",
            "--signals=G=C1C+C5X",
            "--signals=E=C1X+C7X"
        ]
    );
    // `--systems` is on the command line: the file's value is not used.
    assert!(!argv.iter().any(|a| a.starts_with("--systems=")));
    assert_eq!(
        from_file,
        ["--beidou-geo", "--elevation-mask-deg", "--signals"]
    );
    assert!(notes.is_empty());
    // A top-level key of another command is accepted; a key of no command is refused.
    let (argv, _, _) = expanded(&["pvt-app", "inspect", "--config", &config]).expect("read");
    assert_eq!(argv.len(), 4);
    let bad = file("b.toml", "[solve]\nelevation_mask = 5\n");
    let why = expanded(&["pvt-app", "solve", "--config", &bad.display().to_string()])
        .expect_err("refused")
        .to_string();
    assert!(
        why.contains("[solve] unknown key `elevation_mask`"),
        "{why}"
    );
    let _ = (std::fs::remove_file(p), std::fs::remove_file(bad));
}

#[test]
fn an_rtklib_conf_gives_the_keys_with_an_equivalent_and_names_the_others() {
    let text = "pos1-elmask  =15 # deg\npos1-navsys =9\npos1-ionoopt=dual-freq\npos1-tropopt=saas\nout-solformat=llh\n";
    let (t, note) = rtklib_conf(text);
    assert_eq!(t["elevation_mask_deg"].as_float(), Some(15.0));
    // navsys bits: 1 GPS, 8 Galileo.
    let systems: Vec<&str> = t["systems"]
        .as_array()
        .expect("a list")
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    assert_eq!(systems, ["G", "E"]);
    assert_eq!(t["combination"].as_str(), Some("iono-free"));
    assert_eq!(
        note,
        "RTKLIB options used: pos1-elmask, pos1-navsys, pos1-ionoopt, pos1-tropopt; ignored \
         (no equivalent here): out-solformat"
    );
    let (t, _) = rtklib_conf("pos1-frequency=l1\n");
    assert_eq!(t["combination"].as_str(), Some("single"));
    // Through expand: the note is said, the keys become options.
    let p = file("c.conf", text);
    let (argv, _, notes) =
        expanded(&["pvt-app", "solve", "--config", &p.display().to_string()]).expect("read");
    assert!(
        argv.contains(&"--elevation-mask-deg=15".to_string()),
        "{argv:?}"
    );
    assert!(notes[0].ends_with(&note_of(text)), "{notes:?}");
    let _ = std::fs::remove_file(p);
}

fn note_of(text: &str) -> String {
    rtklib_conf(text).1
}

#[test]
fn the_printed_configuration_and_the_settings_list_every_option_with_its_source() {
    let command = cli();
    let matches = command
        .clone()
        .try_get_matches_from([
            "pvt-app",
            "solve",
            "--elevation-mask-deg=15",
            "--signals",
            "G=C1C+C5X",
        ])
        .expect("parsed");
    let (name, sub) = matches.subcommand().expect("a command");
    let sub_command = command.find_subcommand(name).expect("solve");
    assert_eq!(
        print("pvt-app 9.9", name, sub_command, sub),
        "# pvt-app 9.9 effective configuration\n[solve]\nelevation_mask_deg = 15\n\
         systems = [\"G\", \"E\"]\nsignals = [\"G=C1C+C5X\"]\nbeidou_geo = false\n"
    );
    let from_file = vec!["--signals".to_string()];
    let s = settings(sub_command, sub, &from_file);
    let line = |n: &str| s.iter().find(|x| x.0 == n).cloned().expect("listed");
    assert_eq!(
        line("--elevation-mask-deg"),
        ("--elevation-mask-deg".into(), "15".into(), "command line")
    );
    assert_eq!(
        line("--systems"),
        ("--systems".into(), "G E".into(), "default")
    );
    assert_eq!(line("--signals").2, "config file");
}
