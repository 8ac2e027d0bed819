//! Issue 12: the `read_obs` example runs on the shared TLSE CRINEX file and what it prints
//! matches the plain RINEX that the reference decoder (RNXCMP crx2rnx) made of the same file
//! (`golden/`): epoch count, the first epochs' times and satellites, the number of values.
//!
//! The example binary is the one `cargo test` builds beside this test (`target/<profile>/
//! examples/`); running `cargo` from inside a test would wait on the build lock.

use std::path::{Path, PathBuf};
use std::process::Command;

const CRINEX: &str = "rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz";
const GOLDEN: &str = "golden/TLSE00FRA_R_20240011200_15M_01S_MO.rnx";
/// Epoch records printed and compared.
const PRINTED: usize = 3;

fn data_dir() -> PathBuf {
    match std::env::var_os("PVT_DATA_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    }
}

/// The example executable `cargo test` built for this package: `<profile dir>/examples/NAME`,
/// this test being `<profile dir>/deps/examples-HASH`.
fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("test executable in <target>/<profile>/deps");
    let path = dir
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.is_file(),
        "{} not built: run the whole package's tests (`cargo test -p obs`), which build the \
         examples, not `--test examples` alone",
        path.display()
    );
    path
}

fn run(name: &str, args: &[&str]) -> String {
    let out = Command::new(example(name))
        .args(args)
        .output()
        .expect("example runs");
    let stdout = String::from_utf8(out.stdout).expect("UTF-8 output");
    assert!(
        out.status.success(),
        "{name} failed: {}\n{stdout}{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// What the golden plain RINEX 3 file holds, read here independently of `obs`: per epoch the
/// `>` line's time and the satellites of its record, and the number of non-blank, non-zero
/// values (F14.3 fields at column 3 + 16 i).
struct Golden {
    epochs: Vec<(String, Vec<String>)>,
    values: u64,
}

fn golden(text: &str) -> Golden {
    let mut epochs: Vec<(String, Vec<String>)> = Vec::new();
    let mut values = 0u64;
    let mut in_header = true;
    for line in text.lines() {
        if in_header {
            in_header = !line.contains("END OF HEADER");
            continue;
        }
        if let Some(rest) = line.strip_prefix("> ") {
            // "2024 01 01 12 00  0.0000000  0 44" -> 2024-01-01T12:00:00
            let f: Vec<&str> = rest.split_whitespace().collect();
            let seconds: f64 = f[5].parse().expect("seconds");
            let time = format!(
                "{}-{}-{}T{}:{}:{:02}",
                f[0], f[1], f[2], f[3], f[4], seconds as u32
            );
            epochs.push((time, Vec::new()));
        } else if let Some((_, sats)) = epochs.last_mut() {
            sats.push(line[..3].to_string());
            let mut col = 3;
            while col < line.len() {
                let field = line[col..(col + 14).min(line.len())].trim();
                if !field.is_empty() && field.parse::<f64>().expect("F14.3 value") != 0.0 {
                    values += 1;
                }
                col += 16;
            }
        }
    }
    Golden { epochs, values }
}

#[test]
fn read_obs_prints_the_epochs_of_the_reference_decoding() {
    let data = data_dir();
    let crinex = data.join(CRINEX);
    let text = std::fs::read_to_string(data.join(GOLDEN)).expect("golden TLSE RINEX");
    let want = golden(&text);
    assert_eq!(want.epochs.len(), 900, "15 min at 1 Hz");

    let out = run(
        "read_obs",
        &["--epochs", &PRINTED.to_string(), &crinex.to_string_lossy()],
    );
    print!("{out}");
    let prefix = format!("{}: ", crinex.display());
    let lines: Vec<&str> = out
        .lines()
        .map(|l| {
            l.strip_prefix(&prefix)
                .expect("lines start with the file name")
        })
        .collect();
    assert!(
        lines[0].starts_with("header RINEX 3.04 TLSE time system GPS"),
        "{}",
        lines[0]
    );
    for (i, (time, sats)) in want.epochs.iter().take(PRINTED).enumerate() {
        let want_line = format!(
            "epoch {time} GPS flag 0: {} satellites {}",
            sats.len(),
            sats.join(" ")
        );
        assert_eq!(lines[1 + i], want_line, "epoch {i}");
    }
    let records: usize = want.epochs.iter().map(|(_, s)| s.len()).sum();
    let summary = format!(
        "{} epochs, {records} satellite records, {} values, 0 skipped, ",
        want.epochs.len(),
        want.values
    );
    assert!(
        lines[1 + PRINTED].starts_with(&summary),
        "{}\nwant {summary}",
        lines[1 + PRINTED]
    );
    assert_eq!(lines.len(), 2 + PRINTED);
}

#[test]
fn read_obs_defaults_to_the_shared_tlse_file() {
    let out = run("read_obs", &["--epochs", "0"]);
    assert_eq!(out.lines().count(), 2, "{out}");
    assert!(out.contains("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz: header RINEX 3.04"));
    assert!(out.contains(": 900 epochs, "), "{out}");
}

#[test]
fn read_obs_fails_on_a_missing_file() {
    let missing = std::env::temp_dir().join(format!("obs-example-missing-{}", std::process::id()));
    let out = Command::new(example("read_obs"))
        .arg(&missing)
        .output()
        .expect("example runs");
    assert!(!out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with(&format!("{}: ", missing.display())),
        "{stdout}"
    );
}
