//! Batch mode (issue 10): `solve` and `calibrate` over every observation file of
//! ../shared/data/rinex with every navigation file of it merged; each output must equal the
//! single run of that file with its own day's navigation file, failed files are rows of the
//! summary and do not stop the batch, and the number of jobs changes nothing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod common;
use common::{data, pvt_app, truth_csv};

fn rinex_dir() -> String {
    data().join("rinex").display().to_string()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-batch-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The observation files of shared/data/rinex and the navigation file of their day (the
/// README's table); `None`: no navigation for that day.
fn matching_nav() -> BTreeMap<&'static str, Option<&'static str>> {
    BTreeMap::from([
        ("07590920.05o", Some("07590920.05n")),
        (
            "KMS300DNK_R_20221591000_01H_30S_MO.crx",
            Some("KMS300DNK_R_20221591000_01H_MN.rnx.gz"),
        ),
        (
            "NIST00USA_R_20230010000_01D_30S_MO.crx.gz",
            Some("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        ),
        (
            "TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz",
            Some("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        ),
        (
            "TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz",
            Some("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
        ),
        ("TLSE00FRA_R_20241900000_15M_01S_MO.crx.gz", None),
        ("TLSG00FRA_R_20241900000_15M_01S_MO.crx.gz", None),
        (
            "tlse001b.23o",
            Some("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        ),
        ("zimm0010.21o", Some("cbw10010.21n.gz")),
    ])
}

/// Rows of a summary CSV as column → cell maps (cells may be quoted).
fn read_summary(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).expect("summary.csv written");
    let mut lines = text.lines();
    let columns: Vec<String> = split_csv(lines.next().expect("header"));
    lines
        .map(|l| columns.iter().cloned().zip(split_csv(l)).collect())
        .collect()
}

fn split_csv(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                out.last_mut().expect("cell").push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(String::new()),
            (c, _) => out.last_mut().expect("cell").push(c),
        }
    }
    out
}

fn stem(file: &str) -> String {
    let mut s = file.to_string();
    for suffix in [".gz", ".crx", ".rnx"] {
        if let Some(x) = s.strip_suffix(suffix) {
            s = x.to_string();
        }
    }
    s
}

#[test]
fn solve_batch_over_the_shared_data_equals_single_runs() {
    let out = temp_dir("solve");
    let dir = rinex_dir();
    let truth = truth_csv();
    let out_s = out.display().to_string();
    let run = pvt_app(&[
        "solve",
        "--obs",
        &dir,
        "--nav",
        &dir,
        "--truth-csv",
        &truth,
        "--out-dir",
        &out_s,
        "--jobs",
        "2",
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    // Two files have no navigation for their day: the batch ends, with status 2 (issue 17).
    assert_eq!(run.status.code(), Some(2), "{stdout}\n{stderr}");
    assert!(stderr.contains("2 of 9 jobs failed"), "{stderr}");
    let rows = read_summary(&out.join("summary.csv"));
    let files = matching_nav();
    assert_eq!(rows.len(), files.len(), "one row per observation file");
    for (file, nav) in &files {
        let name = stem(file);
        let row = rows
            .iter()
            .find(|r| r["input"] == name)
            .unwrap_or_else(|| panic!("{name} in the summary"));
        // On screen too.
        assert!(
            stdout.lines().any(|l| l.starts_with(&name)),
            "{name} on screen"
        );
        let Some(nav) = nav else {
            assert_eq!(row["result"], "failed", "{name}");
            assert!(
                row["error"].contains("wrong day"),
                "{name}: {}",
                row["error"]
            );
            assert!(
                !out.join(format!("{name}.csv")).exists(),
                "no output for {name}"
            );
            continue;
        };
        assert_eq!(row["result"], "ok", "{name}: {}", row["error"]);
        let batch_csv = std::fs::read(out.join(format!("{name}.csv"))).expect("job output");
        // The single run, with only its own day's navigation file.
        let single = out.join(format!("single-{name}.csv"));
        let obs = data().join("rinex").join(file).display().to_string();
        let nav = data().join("rinex").join(nav).display().to_string();
        let single_s = single.display().to_string();
        let mut args = vec!["solve", "--obs", &obs, "--nav", &nav, "--out", &single_s];
        let has_truth = !row["notes"].contains("no truth");
        if has_truth {
            args.extend(["--truth-csv", truth.as_str()]);
            assert!(!row["h95_m"].is_empty(), "{name}: accuracy with a truth");
        }
        let s = pvt_app(&args);
        assert!(
            s.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&s.stderr)
        );
        let single_csv = std::fs::read(&single).expect("single output");
        assert!(
            batch_csv == single_csv,
            "{name}: batch output differs from the single run"
        );
        // Lines of sight per constellation (G, E by default) add up to the mean per epoch.
        let by_system: f64 = row["sats_by_system"]
            .split("; ")
            .map(|item| {
                let (sys, n) = item.split_once(' ').expect("letter and count");
                assert!(
                    matches!(sys, "G" | "E"),
                    "{name}: {sys} in {}",
                    row["sats_by_system"]
                );
                n.parse::<f64>().expect("count")
            })
            .sum();
        let sats: f64 = row["sats_mean"].parse().expect("sats_mean");
        assert!(
            (by_system - sats).abs() <= 0.15,
            "{name}: {} vs {sats}",
            row["sats_by_system"]
        );
        let epochs: usize = row["epochs"].parse().expect("epochs");
        assert_eq!(
            epochs + 1,
            single_csv
                .split(|b| *b == b'\n')
                .filter(|l| !l.is_empty())
                .count()
        );
    }
    // The figures of the summary are those of the single runs: NIST 2023-001 as in
    // tests/solve.rs (below RTKLIB's 1.44 / 2.84 m).
    let nist = rows
        .iter()
        .find(|r| r["station"] == "NIST")
        .expect("NIST row");
    let h95: f64 = nist["h95_m"].parse().expect("h95");
    let v95: f64 = nist["v95_m"].parse().expect("v95");
    assert!(h95 < 1.44 && v95 < 2.84, "NIST H95 {h95} V95 {v95}");
    assert_eq!(nist["misleading_h"], "0");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn jobs_count_and_globs_change_nothing() {
    let glob = format!("{}/*.crx*", rinex_dir());
    let nav = format!("{}/BRDC*_MN.rnx.gz", rinex_dir());
    let mut outputs = Vec::new();
    for jobs in ["1", "2"] {
        let out = temp_dir(&format!("jobs{jobs}"));
        let out_s = out.display().to_string();
        let run = pvt_app(&[
            "solve",
            "--obs",
            &glob,
            "--nav",
            &nav,
            "--out-dir",
            &out_s,
            "--jobs",
            jobs,
        ]);
        // KMS3 2022 and the two 2024-190 files have no BRDC of their day.
        assert_eq!(
            run.status.code(),
            Some(2),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let rows = read_summary(&out.join("summary.csv"));
        assert_eq!(rows.len(), 6, "the six CRINEX files match the glob");
        let ok: Vec<_> = rows.iter().filter(|r| r["result"] == "ok").collect();
        assert_eq!(ok.len(), 3, "NIST, TLSE 2023 and TLSE 2024");
        let mut files: BTreeMap<String, Vec<u8>> = BTreeMap::new();
        for r in &ok {
            let name = format!("{}.csv", r["input"]);
            files.insert(
                name.clone(),
                std::fs::read(out.join(&name)).expect("output"),
            );
        }
        outputs.push(files);
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(
        outputs[0] == outputs[1],
        "--jobs 1 and --jobs 2 outputs differ"
    );
}

#[test]
fn calibrate_batch_writes_one_table_per_file_equal_to_single_calibrations() {
    let out = temp_dir("calibrate");
    let out_s = out.display().to_string();
    let nist = data()
        .join("rinex/NIST00USA_R_20230010000_01D_30S_MO.crx.gz")
        .display()
        .to_string();
    let zimm = data().join("rinex/zimm0010.21o").display().to_string();
    let tlse = data()
        .join("rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz")
        .display()
        .to_string();
    let dir = rinex_dir();
    let run = pvt_app(&[
        "calibrate",
        "--obs",
        &nist,
        &zimm,
        &tlse,
        "--nav",
        &dir,
        "--out-dir",
        &out_s,
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    // 15 min of TLSE has no arc of the default 900 s minimum: that job fails, alone.
    assert_eq!(run.status.code(), Some(2), "{stdout}");
    let rows = read_summary(&out.join("summary.csv"));
    assert_eq!(rows.len(), 3);
    for (file, nav, ok) in [
        (&nist, "BRDC00IGS_R_20230010000_01D_MN.rnx.gz", true),
        (&zimm, "cbw10010.21n.gz", true),
        (&tlse, "", false),
    ] {
        let name = stem(
            Path::new(file)
                .file_name()
                .and_then(|n| n.to_str())
                .expect("name"),
        );
        let row = rows.iter().find(|r| r["input"] == name).expect("row");
        if !ok {
            assert_eq!(row["result"], "failed");
            assert!(row["error"].contains("enough data"), "{}", row["error"]);
            continue;
        }
        assert_eq!(row["result"], "ok", "{name}: {}", row["error"]);
        let single = out.join(format!("single-{name}.json"));
        let single_s = single.display().to_string();
        let nav = data().join("rinex").join(nav).display().to_string();
        let s = pvt_app(&[
            "calibrate",
            "--obs",
            file,
            "--nav",
            &nav,
            "--out",
            &single_s,
        ]);
        assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
        let a = std::fs::read(out.join(format!("{name}.json"))).expect("batch table");
        let b = std::fs::read(&single).expect("single table");
        assert!(
            a == b,
            "{name}: batch table differs from the single calibration"
        );
        assert!(out.join(format!("{name}.txt")).exists(), "{name}: report");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn several_files_without_out_dir_is_a_usage_error() {
    let dir = rinex_dir();
    let run = pvt_app(&["solve", "--obs", &dir, "--nav", &dir]);
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("--out-dir"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn a_navigation_file_without_the_runs_constellations_is_passed_over_unless_it_is_the_only_one() {
    let dir = temp_dir("navmix");
    std::fs::create_dir_all(&dir).expect("temp dir");
    // A GLONASS-only RINEX 2 navigation file (no record) beside the day's merged file.
    let glonass = dir.join("empt0010.23g");
    std::fs::write(
        &glonass,
        "     2.11           G: GLONASS NAV DATA                     RINEX VERSION / TYPE\n\
         \x20                                                           END OF HEADER\n",
    )
    .expect("write");
    std::os::unix::fs::symlink(
        data().join("rinex/BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        dir.join("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
    )
    .expect("link");
    let obs = data().join("rinex/tlse001b.23o").display().to_string();
    let out = dir.join("out.csv").display().to_string();
    let nav_dir = dir.display().to_string();
    let run = pvt_app(&["solve", "--obs", &obs, "--nav", &nav_dir, "--out", &out]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("empt0010.23g: no ephemeris of G, E, passed over"),
        "{err}"
    );
    let g = glonass.display().to_string();
    let run = pvt_app(&["solve", "--obs", &obs, "--nav", &g, "--out", &out]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no ephemeris of G, E in the navigation files"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
