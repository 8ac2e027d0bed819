//! Every output of every command, byte for byte, against the digests recorded on main before the
//! pipeline refactor (issue 21): stdout, stderr and every file written, for each case below, on
//! the shared files. A change of any output byte fails here, naming the cases.
//!
//! - `PVT_WRITE_DIGESTS=1` records the digests of the current build in
//!   `tests/fixtures/output_digests.txt` (only on purpose: a documented result change).
//! - `PVT_DIGEST_DUMP=DIR` keeps every case's outputs in `DIR/CASE/` (`stdout`, `stderr`, files)
//!   for a `diff -r` between two builds.
//!
//! Paths are written as `{D}` (the data folder) and `{O}` (the case's output folder) before
//! hashing, so the digests do not depend on where the data and the build are; lines that report
//! the wall-clock time or throughput of a run, and the batch's `timings.csv`, are left out (they
//! vary from run to run).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use sha2::{Digest, Sha256};

/// One case: commands run in order in one fresh output folder (`{D}` and `{O}` in the arguments
/// are replaced by the data folder and that output folder).
struct Case {
    name: &'static str,
    commands: Vec<Vec<&'static str>>,
}

const TLSE24: &str = "{D}/rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz";
const NAV24: &str = "{D}/rinex/BRDC00IGS_R_20240010000_01D_MN.rnx.gz";
const NIST: &str = "{D}/rinex/NIST00USA_R_20230010000_01D_30S_MO.crx.gz";
const NAV23: &str = "{D}/rinex/BRDC00IGS_R_20230010000_01D_MN.rnx.gz";
const TRUTH: &str = "{D}/truth/station_coordinates_at_obs_epoch.csv";

#[rustfmt::skip]
fn cases() -> Vec<Case> {
    let c = |name, commands| Case { name, commands };
    vec![
        c(
            "solve_tlse_ge_csv_plots_report_exports",
            vec![vec![
                "solve", "--obs", TLSE24, "--nav", NAV24, "--truth-csv", TRUTH, "--out",
                "{O}/tlse.csv", "--plots", "{O}/plots", "--report", "{O}/report", "--export",
                "kml,geojson,gpx,nmea",
            ]],
        ),
        c(
            "solve_tlse_formats",
            vec![
                vec!["solve", "--obs", TLSE24, "--nav", NAV24, "--format", "json"],
                vec!["solve", "--obs", TLSE24, "--nav", NAV24, "--format", "pos"],
            ],
        ),
        c(
            "solve_tlse_all_systems",
            vec![vec![
                "solve", "--obs", TLSE24, "--nav", NAV24, "--systems", "all", "--truth-csv", TRUTH,
            ]],
        ),
        c(
            "solve_tlse_weightings_and_combinations",
            vec![
                vec!["solve", "--obs", TLSE24, "--nav", NAV24, "--weighting", "elevation"],
                vec!["solve", "--obs", TLSE24, "--nav", NAV24, "--weighting", "equal"],
                vec!["solve", "--obs", TLSE24, "--nav", NAV24, "--combination", "single"],
                vec!["solve", "--obs", TLSE24, "--nav", NAV24, "--combination", "divergence-free"],
            ],
        ),
        c(
            "solve_tlse_bias_and_sis_estimate",
            vec![
                vec![
                    "solve", "--obs", TLSE24, "--nav", NAV24, "--bias",
                    "{D}/bias/COD0MGXFIN_20242230000_01D_01D_OSB.BIA", "--bias-outside-validity",
                    "--truth-csv", TRUTH,
                ],
                vec![
                    "solve", "--obs", TLSE24, "--nav", NAV24, "--estimate-sis", "report",
                    "--sis-out", "{O}/sis.json",
                ],
            ],
        ),
        c(
            "solve_nist_all_systems",
            vec![vec![
                "solve", "--obs", NIST, "--nav", NAV23, "--systems", "all", "--truth-csv", TRUTH,
                "--out", "{O}/nist.csv",
            ]],
        ),
        c(
            "solve_nist_precise_products",
            vec![
                vec![
                    "solve", "--obs", NIST, "--nav", NAV23, "--sp3",
                    "{D}/rinex/COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz", "--truth-csv", TRUTH,
                ],
                vec![
                    "solve", "--obs", NIST, "--nav", NAV23, "--sp3",
                    "{D}/products/WUM0MGXFIN_20230010000_01D_05M_ORB.SP3.gz", "--clk",
                    "{D}/products/WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz", "--truth-csv", TRUTH,
                ],
            ],
        ),
        c(
            "solve_stations",
            vec![
                vec![
                    "solve", "--obs", "{D}/stations/CUT0194M.15O", "--nav",
                    "{D}/stations/BRDC194M.15P", "--systems", "all", "--truth-csv", TRUTH,
                ],
                vec![
                    "solve", "--obs", "{D}/stations/brux350a00.12o", "{D}/stations/brux350a15.12o",
                    "--nav", "{D}/stations/brdc350a.12p", "--continuous", "--systems", "G,R",
                    "--truth-csv", TRUTH,
                ],
            ],
        ),
        c(
            "solve_batch",
            vec![vec![
                "solve", "--obs", "{D}/rinex", "--nav", "{D}/rinex", "--out-dir", "{O}/batch",
                "--jobs", "2",
            ]],
        ),
        c(
            "compare_tlse",
            vec![vec![
                "compare", "--obs", TLSE24, "--nav", NAV24, "--truth-csv", TRUTH, "--out",
                "{O}/compare.csv", "--report", "{O}/report",
            ]],
        ),
        c(
            "monitor_tlse",
            vec![vec![
                "monitor", "--obs", TLSE24, "--nav", NAV24, "--truth-csv", TRUTH, "--out",
                "{O}/monitor.csv", "--plots", "{O}/plots", "--report", "{O}/report",
            ]],
        ),
        c(
            "calibrate_validate_nist",
            vec![
                vec![
                    "calibrate", "--obs", NIST, "--nav", NAV23, "--out", "{O}/table.json",
                    "--plots", "{O}/plots", "--check", "--report", "{O}/report",
                ],
                vec![
                    "validate", "--calibration", "{O}/table.json", "--obs", NIST, "--nav", NAV23,
                    "--out", "{O}/validate.json", "--plots", "{O}/vplots",
                ],
                vec![
                    "solve", "--obs", TLSE24, "--nav", NAV24, "--calibration", "{O}/table.json",
                ],
            ],
        ),
        c(
            "propagate_satpos_inspect_config",
            vec![
                vec![
                    "propagate", "--sigma-wn-m", "0.3", "--sigma-gm-m", "0.4", "--tau-s", "60",
                    "--epochs", "600", "--reset-at", "300", "--monte-carlo", "200", "--seed", "3",
                    "--plot", "{O}/prop.svg",
                ],
                vec!["satpos", "--nav", NAV24, "--time", "2024-01-01T12:00:00", "--systems", "G,R,E,C"],
                vec!["inspect", TLSE24],
                vec!["inspect", "--json", "{D}/stations/CUT0194M.15O"],
                vec!["inspect", "{D}/bad/wrong_obs2_count.10o"],
                vec![
                    "config", "--print", "solve", "--obs", TLSE24, "--nav", NAV24,
                    "--elevation-mask-deg", "15",
                ],
            ],
        ),
        c(
            "simulate_and_demo",
            vec![
                vec!["simulate", "--out", "{O}/sim", "--seed", "7", "--duration-s", "600"],
                vec!["demo", "--out", "{O}/demo"],
            ],
        ),
        c(
            "rtcm_convert_and_live",
            vec![
                vec!["convert", "{D}/rtcm/week-rollover-STR24.rtcm3", "--out", "{O}/rinex"],
                vec![
                    "live", "--source", "{D}/rtcm/week-rollover-STR24.rtcm3", "--marker", "STR2",
                    "--out", "{O}/live.csv",
                ],
                vec!["convert", TLSE24, "--to", "rtcm", "--nav", NAV24, "--out", "{O}/rtcm"],
            ],
        ),
        c(
            "refusals",
            vec![
                vec!["solve", "--obs", TLSE24, "--nav", NAV24, "--signals", "G:C1C+C5X"],
                vec!["solve", "--obs", "{D}/bad/blank3.10o", "--nav", NAV24],
                vec!["solve", "--obs", TLSE24, "--nav", NAV24, "--elevation-mask-deg", "95"],
            ],
        ),
    ]
}

/// Whether a line of stderr reports the wall-clock time or throughput of a run.
fn is_timing(line: &str) -> bool {
    [
        "epochs/s",
        "elapsed",
        "latency",
        " ms ",
        "ms)",
        "wall",
        "finished in",
    ]
    .iter()
    .any(|w| line.contains(w))
}

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/output_digests.txt")
}

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files_under(&path, out);
        } else if path.file_name().is_some_and(|n| n != "timings.csv") {
            // The batch's run times per job vary from run to run.
            out.push(path);
        }
    }
}

/// Runs one case and returns its digest, keeping its outputs under `dump` when given.
fn run_case(case: &Case, data: &str, out_root: &Path, dump: Option<&Path>) -> String {
    let out_dir = out_root.join(case.name);
    let _ = std::fs::remove_dir_all(&out_dir);
    std::fs::create_dir_all(&out_dir).expect("output folder");
    let o = out_dir.display().to_string();
    let neutral = |text: &str| text.replace(&o, "{O}").replace(data, "{D}");
    let mut hasher = Sha256::new();
    let mut transcript = String::new();
    for (i, command) in case.commands.iter().enumerate() {
        let args: Vec<String> = command
            .iter()
            .map(|a| a.replace("{D}", data).replace("{O}", &o))
            .collect();
        let output = Command::new(env!("CARGO_BIN_EXE_pvt-app"))
            .args(&args)
            .current_dir(&out_dir)
            .output()
            .expect("pvt-app runs");
        let stdout = neutral(&String::from_utf8_lossy(&output.stdout));
        let stderr: String = neutral(&String::from_utf8_lossy(&output.stderr))
            .lines()
            .filter(|l| !is_timing(l))
            .map(|l| format!("{l}\n"))
            .collect();
        let code = output
            .status
            .code()
            .map_or("signal".to_string(), |c| c.to_string());
        transcript.push_str(&format!(
            "== command {i}: {}\n== exit {code}\n== stdout\n{stdout}== stderr\n{stderr}",
            command.join(" ")
        ));
    }
    hasher.update(transcript.as_bytes());
    let mut files = Vec::new();
    files_under(&out_dir, &mut files);
    files.sort();
    for file in &files {
        let rel = file
            .strip_prefix(&out_dir)
            .expect("under the folder")
            .display()
            .to_string();
        let bytes = std::fs::read(file).expect("an output file");
        let text = neutral(&String::from_utf8_lossy(&bytes));
        hasher.update(format!("== file {rel} {}\n", text.len()).as_bytes());
        hasher.update(text.as_bytes());
    }
    if let Some(dump) = dump {
        let keep = dump.join(case.name);
        let _ = std::fs::remove_dir_all(&keep);
        std::fs::create_dir_all(&keep).expect("dump folder");
        std::fs::write(keep.join("transcript"), &transcript).expect("dump");
        for file in &files {
            let rel = file.strip_prefix(&out_dir).expect("under the folder");
            let to = keep.join("files").join(rel);
            std::fs::create_dir_all(to.parent().expect("a parent")).expect("dump folder");
            let bytes = std::fs::read(file).expect("an output file");
            std::fs::write(&to, neutral(&String::from_utf8_lossy(&bytes))).expect("dump");
        }
    }
    let _ = std::fs::remove_dir_all(&out_dir);
    format!("{:x}", hasher.finalize())
}

#[test]
fn issue_21_every_output_is_byte_identical_to_main_before_the_refactor() {
    let data = common::data()
        .canonicalize()
        .expect("the shared data folder");
    let data = data.display().to_string();
    let out_root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("byte-identical");
    let dump = std::env::var_os("PVT_DIGEST_DUMP").map(PathBuf::from);
    let digests: BTreeMap<&str, String> = cases()
        .iter()
        .map(|case| (case.name, run_case(case, &data, &out_root, dump.as_deref())))
        .collect();
    if std::env::var_os("PVT_WRITE_DIGESTS").is_some() {
        let text: String = digests.iter().map(|(k, v)| format!("{k} {v}\n")).collect();
        std::fs::create_dir_all(fixture().parent().expect("a parent")).expect("fixtures");
        std::fs::write(fixture(), text).expect("write the digests");
        return;
    }
    let recorded = std::fs::read_to_string(fixture()).expect("tests/fixtures/output_digests.txt");
    let recorded: BTreeMap<&str, &str> =
        recorded.lines().filter_map(|l| l.split_once(' ')).collect();
    let changed: Vec<&str> = digests
        .iter()
        .filter(|(k, v)| recorded.get(*k) != Some(&v.as_str()))
        .map(|(k, _)| *k)
        .collect();
    let missing: Vec<&&str> = recorded
        .keys()
        .filter(|k| !digests.contains_key(*k))
        .collect();
    assert!(
        changed.is_empty() && missing.is_empty(),
        "outputs changed: {changed:?}, cases gone: {missing:?} (PVT_DIGEST_DUMP=DIR keeps them)"
    );
}
