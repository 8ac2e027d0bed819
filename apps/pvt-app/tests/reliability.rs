//! Issue 9 through the CLI binary: bad paths and option values exit 2 with one line naming the
//! file (or option) and the problem, nothing panics (exit 101 never appears), no output holds
//! NaN or infinity, every epoch has one output row, outputs are byte-identical across runs, a
//! killed run leaves no partial file under the final name, and the acceptance test: TLSE
//! 2024-001 cut at 200 points gives one row per epoch read.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

mod common;
use common::{data, pvt_app, rinex};

/// Cut points of the acceptance test.
const CUTS: usize = 200;
/// Solves run at once in the acceptance test.
const WORKERS: usize = 3;

const TLSE_2024: &str = "TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz";
const NAV_2024: &str = "BRDC00IGS_R_20240010000_01D_MN.rnx.gz";
const NIST_2023: &str = "NIST00USA_R_20230010000_01D_30S_MO.crx.gz";
const NAV_2023: &str = "BRDC00IGS_R_20230010000_01D_MN.rnx.gz";
const SP3_2023: &str = "COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz";

/// A fresh temporary folder for one test.
fn temp_dir(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "pvt-reliability-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Exit 2, no panic, and the last stderr line is one `pvt-app: ` line holding every `needle`.
fn assert_fails(out: &Output, needles: &[&str], case: &str) {
    let err = stderr(out);
    assert_ne!(out.status.code(), Some(101), "{case}: panic: {err}");
    assert!(!err.contains("panicked"), "{case}: {err}");
    assert_eq!(out.status.code(), Some(2), "{case}: {err}");
    let last = err.lines().last().unwrap_or("");
    assert!(last.starts_with("pvt-app: "), "{case}: {err}");
    for n in needles {
        assert!(last.contains(n), "{case}: {n:?} not in {last:?}");
    }
    println!("{case}: exit 2: {last}");
}

/// The fields of a CSV or JSON output that spell a non-finite number.
fn non_finite(text: &str) -> Vec<String> {
    text.split([',', '\n', ':', '{', '}'])
        .map(|f| f.trim().trim_matches('"').to_ascii_lowercase())
        .filter(|f| f == "nan" || f == "inf" || f == "-inf" || f == "+inf" || f == "infinity")
        .collect()
}

/// Observation epochs as `pvt-app inspect --json` counts them.
fn inspect_epochs(path: &str) -> u64 {
    let out = pvt_app(&["inspect", "--json", path]);
    assert!(out.status.success(), "inspect {path}: {}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("inspect JSON");
    v["epochs"].as_u64().expect("epochs")
}

/// Checks a successful solve's CSV: one row per epoch, no non-finite value, known statuses.
fn check_csv(out: &Output, epochs: u64, case: &str) -> String {
    assert!(out.status.success(), "{case}: {}", stderr(out));
    let text = String::from_utf8(out.stdout.clone()).expect("UTF-8");
    let rows = text.lines().count().saturating_sub(1) as u64;
    assert_eq!(rows, epochs, "{case}: rows vs epochs read");
    assert!(
        non_finite(&text).is_empty(),
        "{case}: {:?}",
        non_finite(&text)
    );
    text
}

#[test]
fn issue_9_bad_paths_exit_2_naming_the_file() {
    let dir = temp_dir("paths");
    let empty = dir.join("empty.rnx");
    std::fs::write(&empty, b"").expect("write");
    let folder = dir.join("a-folder");
    std::fs::create_dir_all(&folder).expect("mkdir");
    let missing = dir.join("missing.rnx");
    // Unreadable even for root: reading /proc/self/mem at offset 0 fails with EIO.
    let unreadable = "/proc/self/mem";
    let (obs, nav) = (rinex(TLSE_2024), rinex(NAV_2024));
    let e = empty.display().to_string();
    let f = folder.display().to_string();
    let m = missing.display().to_string();
    let t_json = dir.join("t.json").display().to_string();
    let cmp_dir = dir.join("cmp").display().to_string();
    let cases: Vec<(String, Vec<&str>, Vec<&str>)> = vec![
        (
            "obs missing".into(),
            vec!["solve", "--obs", &m, "--nav", &nav],
            vec![&m, "No such file"],
        ),
        (
            "obs empty".into(),
            vec!["solve", "--obs", &e, "--nav", &nav],
            vec![&e, "line 1", "END OF HEADER"],
        ),
        (
            "obs folder".into(),
            vec!["solve", "--obs", &f, "--nav", &nav],
            vec![&f, "directory"],
        ),
        (
            "obs unreadable".into(),
            vec!["solve", "--obs", unreadable, "--nav", &nav],
            vec![unreadable, "error"],
        ),
        (
            "nav missing".into(),
            vec!["solve", "--obs", &obs, "--nav", &m],
            vec![&m, "No such file"],
        ),
        (
            "nav empty".into(),
            vec!["solve", "--obs", &obs, "--nav", &e],
            vec![&e, "line 1"],
        ),
        (
            "nav folder".into(),
            vec!["solve", "--obs", &obs, "--nav", &f],
            vec![&f, "directory"],
        ),
        (
            "nav unreadable".into(),
            vec!["solve", "--obs", &obs, "--nav", unreadable],
            vec![unreadable],
        ),
        (
            "nav is an observation file".into(),
            vec!["solve", "--obs", &obs, "--nav", &obs],
            vec![TLSE_2024, "line 1", "not a supported file"],
        ),
        (
            "obs is a navigation file".into(),
            vec!["solve", "--obs", &nav, "--nav", &nav],
            vec![NAV_2024, "line 1", "not an observation file"],
        ),
        (
            "sp3 missing".into(),
            vec!["solve", "--obs", &obs, "--nav", &nav, "--sp3", &m],
            vec![&m],
        ),
        (
            "sp3 empty".into(),
            vec!["solve", "--obs", &obs, "--nav", &nav, "--sp3", &e],
            vec![&e, "line 1"],
        ),
        (
            "sp3 folder".into(),
            vec!["solve", "--obs", &obs, "--nav", &nav, "--sp3", &f],
            vec![&f, "directory"],
        ),
        (
            "sp3 is navigation".into(),
            vec!["solve", "--obs", &obs, "--nav", &nav, "--sp3", &nav],
            vec![NAV_2024, "not SP3"],
        ),
        (
            "calibration missing".into(),
            vec!["solve", "--obs", &obs, "--nav", &nav, "--calibration", &m],
            vec![&m],
        ),
        (
            "calibration empty".into(),
            vec!["solve", "--obs", &obs, "--nav", &nav, "--calibration", &e],
            vec![&e, "not a calibration table"],
        ),
        (
            "calibration folder".into(),
            vec!["solve", "--obs", &obs, "--nav", &nav, "--calibration", &f],
            vec![&f, "directory"],
        ),
        (
            "out is a folder".into(),
            vec!["solve", "--obs", &obs, "--nav", &nav, "--out", &f],
            vec![&f, "directory"],
        ),
        ("inspect missing".into(), vec!["inspect", &m], vec![&m]),
        ("inspect folder".into(), vec!["inspect", &f], vec![&f]),
        (
            "inspect empty".into(),
            vec!["inspect", &e],
            vec![&e, "line 1"],
        ),
        (
            "satpos nav folder".into(),
            vec!["satpos", "--nav", &f, "--time", "2024-01-01T12:00:00"],
            vec![&f],
        ),
        (
            "satpos nav empty".into(),
            vec!["satpos", "--nav", &e, "--time", "2024-01-01T12:00:00"],
            vec![&e],
        ),
        (
            "calibrate obs missing".into(),
            vec!["calibrate", "--obs", &m, "--nav", &nav, "--out", &t_json],
            vec![&m],
        ),
        (
            "calibrate nav folder".into(),
            vec!["calibrate", "--obs", &obs, "--nav", &f, "--out", &t_json],
            vec![&f],
        ),
        (
            "compare obs empty".into(),
            vec!["compare", "--obs", &e, "--nav", &nav, "--out", &cmp_dir],
            vec![&e],
        ),
    ];
    for (case, args, needles) in &cases {
        assert_fails(&pvt_app(args), needles, case);
    }
    // chmod 000: only meaningful when not running as root (root reads it anyway).
    let locked = dir.join("locked.rnx");
    std::fs::copy(data().join("rinex").join("tlse001b.23o"), &locked).expect("copy");
    let mut perms = std::fs::metadata(&locked).expect("meta").permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o000);
    std::fs::set_permissions(&locked, perms).expect("chmod 000");
    if std::fs::read(&locked).is_ok() {
        println!("chmod 000: still readable (running as root): case covered by /proc/self/mem");
    } else {
        let l = locked.display().to_string();
        assert_fails(
            &pvt_app(&["solve", "--obs", &l, "--nav", &nav]),
            &[&l, "ermission"],
            "obs chmod 000",
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_9_bad_option_values_exit_2() {
    let (obs, nav) = (rinex(TLSE_2024), rinex(NAV_2024));
    let base = ["solve", "--obs", obs.as_str(), "--nav", nav.as_str()];
    // Values clap refuses: exit 2, the first line names the option and the value.
    for (extra, needle) in [
        (&["--format", "xml"][..], "'xml'"),
        (&["--weighting", "foo"][..], "'foo'"),
        (&["--combination", "iono"][..], "'iono'"),
        (&["--smoothing-s", "ten"][..], "'ten'"),
        (&["--bogus"][..], "--bogus"),
    ] {
        let out = pvt_app(&[&base[..], extra].concat());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert!(
            err.lines().next().unwrap_or("").contains(needle),
            "{extra:?}: {err}"
        );
        println!("{extra:?}: exit 2: {}", err.lines().next().unwrap_or(""));
    }
    // Values the app checks: one line.
    for (extra, needles) in [
        (&["--systems", "G,X"][..], &["\"X\""][..]),
        (&["--systems", ""][..], &["constellation"][..]),
        (&["--smoothing-s", "nan"][..], &["--smoothing-s", "NaN"][..]),
        (&["--smoothing-s=-5"][..], &["--smoothing-s"][..]),
        (&["--k-h", "inf"][..], &["--k-h", "inf"][..]),
        (&["--pfa", "0.7"][..], &["--pfa", "0.7"][..]),
        (
            &["--elevation-mask-deg", "95"][..],
            &["--elevation-mask-deg", "95"][..],
        ),
        (&["--sis-sigma", "G=-1"][..], &["--sis-sigma", "-1"][..]),
        (&["--sis-sigma", "G=inf"][..], &["--sis-sigma", "inf"][..]),
        (&["--sis-sigma", "Q=1"][..], &["--sis-sigma", "Q"][..]),
        (&["--signals", "G=C9Z+C2W"][..], &["G"][..]),
        (&["--truth", "1,2"][..], &["--truth", "1,2"][..]),
        (&["--truth", "nan,1,2"][..], &["--truth", "nan"][..]),
    ] {
        assert_fails(
            &pvt_app(&[&base[..], extra].concat()),
            needles,
            &format!("{extra:?}"),
        );
    }
}

/// A table file written into `dir`.
fn table(dir: &Path, name: &str, format: &str, sigma_wn: &str, systems: &[&str]) -> String {
    let models: Vec<String> = systems
        .iter()
        .map(|s| {
            let signals = if *s == "E" { "C1X+C5X" } else { "C1C+C2W" };
            format!(
                r#"{{"system": "{s}", "signals": "{signals}", "combination": "iono-free", "bins": [
  {{"elevation_deg": 10.0, "sigma_wn_m": {sigma_wn}, "sigma_gm_m": 0.5, "tau_s": 60.0, "sigma_nf_m": 0.02}},
  {{"elevation_deg": 60.0, "sigma_wn_m": 0.1, "sigma_gm_m": 0.2, "tau_s": 60.0, "sigma_nf_m": 0.01}}]}}"#
            )
        })
        .collect();
    let text = format!(
        r#"{{"format": "{format}", "smoothing_s": 100.0, "models": [{}]}}"#,
        models.join(",")
    );
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write table");
    path.display().to_string()
}

#[test]
fn issue_9_inconsistent_calibration_tables_exit_2() {
    let dir = temp_dir("tables");
    let (obs, nav) = (rinex(TLSE_2024), rinex(NAV_2024));
    let good = table(&dir, "good.json", "pvt-calibration/1", "0.3", &["G", "E"]);
    let solve = |cal: &str, systems: &str| {
        pvt_app(&[
            "solve",
            "--obs",
            &obs,
            "--nav",
            &nav,
            "--calibration",
            cal,
            "--systems",
            systems,
        ])
    };
    let out = solve(&good, "G,E");
    assert!(out.status.success(), "{}", stderr(&out));
    let v2 = table(&dir, "v2.json", "pvt-calibration/2", "0.3", &["G"]);
    assert_fails(
        &solve(&v2, "G"),
        &["v2.json", "pvt-calibration/2"],
        "format version 2",
    );
    let neg = table(&dir, "neg.json", "pvt-calibration/1", "-0.3", &["G"]);
    assert_fails(
        &solve(&neg, "G"),
        &["neg.json", "sigma_wn_m", "-0.3"],
        "negative σ",
    );
    let huge = table(&dir, "huge.json", "pvt-calibration/1", "1e999", &["G"]);
    assert_fails(
        &solve(&huge, "G"),
        &["huge.json", "line"],
        "σ 1e999 (infinite)",
    );
    let cut = dir.join("cut.json");
    std::fs::write(&cut, &std::fs::read(&good).expect("read")[..200]).expect("write");
    let c = cut.display().to_string();
    assert_fails(
        &solve(&c, "G"),
        &["cut.json", "not a calibration table"],
        "truncated table",
    );
    // Only G in the table, G and E asked for: exit 2 naming the missing model (the file named
    // is not checked here: see reliability_pending.rs).
    let only_g = table(&dir, "only_g.json", "pvt-calibration/1", "0.3", &["G"]);
    assert_fails(
        &solve(&only_g, "G,E"),
        &["no iono-free model for system E"],
        "no E model",
    );
    let out = solve(&only_g, "G");
    assert!(out.status.success(), "{}", stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_9_real_runs_one_row_per_epoch_and_no_non_finite_value() {
    let (tlse, nav24) = (rinex(TLSE_2024), rinex(NAV_2024));
    let (nist, nav23, sp3) = (rinex(NIST_2023), rinex(NAV_2023), rinex(SP3_2023));
    let tlse_epochs = inspect_epochs(&tlse);
    let nist_epochs = inspect_epochs(&nist);
    let runs: Vec<(&str, Vec<&str>, u64)> = vec![
        (
            "TLSE iono-free",
            vec!["solve", "--obs", &tlse, "--nav", &nav24],
            tlse_epochs,
        ),
        (
            "TLSE single",
            vec![
                "solve",
                "--obs",
                &tlse,
                "--nav",
                &nav24,
                "--combination",
                "single",
            ],
            tlse_epochs,
        ),
        (
            "TLSE divergence-free G",
            vec![
                "solve",
                "--obs",
                &tlse,
                "--nav",
                &nav24,
                "--combination",
                "divergence-free",
                "--systems",
                "G",
            ],
            tlse_epochs,
        ),
        (
            "TLSE elevation weighting",
            vec![
                "solve",
                "--obs",
                &tlse,
                "--nav",
                &nav24,
                "--weighting",
                "elevation",
            ],
            tlse_epochs,
        ),
        (
            "NIST iono-free",
            vec!["solve", "--obs", &nist, "--nav", &nav23],
            nist_epochs,
        ),
        (
            "NIST SP3",
            vec!["solve", "--obs", &nist, "--nav", &nav23, "--sp3", &sp3],
            nist_epochs,
        ),
    ];
    for (case, args, epochs) in &runs {
        let out = pvt_app(args);
        let text = check_csv(&out, *epochs, case);
        let json = pvt_app(&[&args[..], &["--format", "json"]].concat());
        assert!(json.status.success(), "{case} json: {}", stderr(&json));
        let jtext = String::from_utf8(json.stdout.clone()).expect("UTF-8");
        assert_eq!(jtext.lines().count() as u64, *epochs, "{case}: JSON rows");
        assert!(
            non_finite(&jtext).is_empty(),
            "{case}: JSON {:?}",
            non_finite(&jtext)
        );
        for line in jtext.lines() {
            let v: serde_json::Value = serde_json::from_str(line).expect("one JSON object a line");
            assert!(v["status"].is_string());
        }
        let statuses: std::collections::BTreeSet<&str> = text
            .lines()
            .skip(1)
            .filter_map(|l| l.split(',').nth(3))
            .collect();
        println!("{case}: {epochs} epochs, {epochs} rows, statuses {statuses:?}");
    }
}

#[test]
fn issue_9_outputs_are_byte_identical_across_runs() {
    let (tlse, nav24) = (rinex(TLSE_2024), rinex(NAV_2024));
    let (nist, nav23) = (rinex(NIST_2023), rinex(NAV_2023));
    for (case, obs, nav) in [("TLSE", &tlse, &nav24), ("NIST", &nist, &nav23)] {
        for format in ["csv", "json", "pos"] {
            let first = pvt_app(&["solve", "--obs", obs, "--nav", nav, "--format", format]);
            assert!(first.status.success(), "{}", stderr(&first));
            for _ in 0..2 {
                let again = pvt_app(&["solve", "--obs", obs, "--nav", nav, "--format", format]);
                assert!(
                    again.stdout == first.stdout,
                    "{case} {format}: outputs differ"
                );
                assert_eq!(
                    again.stderr, first.stderr,
                    "{case} {format}: summaries differ"
                );
            }
            println!(
                "{case} {format}: 3 runs, {} bytes, identical",
                first.stdout.len()
            );
        }
    }
}

#[test]
fn issue_9_killed_run_leaves_no_partial_output() {
    let dir = temp_dir("kill");
    let (nist, nav23) = (rinex(NIST_2023), rinex(NAV_2023));
    let complete = pvt_app(&["solve", "--obs", &nist, "--nav", &nav23]);
    assert!(complete.status.success());
    for delay_ms in [5u64, 20, 50, 100, 200, 300, 450, 600, 800, 1500] {
        let out = dir.join(format!("killed-{delay_ms}.csv"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_pvt-app"))
            .args(["solve", "--obs", &nist, "--nav", &nav23, "--out"])
            .arg(&out)
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn");
        std::thread::sleep(Duration::from_millis(delay_ms));
        let finished = child.try_wait().expect("wait").is_some();
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        match std::fs::read(&out) {
            Ok(bytes) => assert!(
                bytes == complete.stdout,
                "killed after {delay_ms} ms: {} holds {} bytes, complete is {}",
                out.display(),
                bytes.len(),
                complete.stdout.len()
            ),
            Err(e) => assert_eq!(e.kind(), std::io::ErrorKind::NotFound),
        }
        println!(
            "killed after {delay_ms} ms (finished before: {finished}): final name {}",
            if out.exists() { "complete" } else { "absent" }
        );
    }
    // What a kill leaves: at most hidden temporaries, never a partial file under a final name.
    let left: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect();
    for name in &left {
        assert!(
            name.starts_with('.') || name.starts_with("killed-"),
            "{name}"
        );
    }
    println!("left in the folder: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Byte offsets of the line starts at or after each of `CUTS` evenly spaced points (a cut at a
/// line start and a cut mid-line are both covered: odd points are moved 17 bytes into the line).
fn cut_offsets(text: &[u8]) -> Vec<usize> {
    (1..=CUTS)
        .map(|i| {
            let p = i * text.len() / (CUTS + 1);
            let start = text[p..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(p, |k| p + k + 1);
            if i % 2 == 1 {
                (start + 17).min(text.len())
            } else {
                start
            }
        })
        .collect()
}

/// Acceptance (issue 9): TLSE 2024-001 (decoded text) cut at 200 points, each solved with the
/// day's navigation: no panic, and as many rows as `inspect` counts epochs in the cut file.
#[test]
fn issue_9_tlse_truncated_at_200_points_one_row_per_epoch() {
    let golden = data().join("golden/TLSE00FRA_R_20240011200_15M_01S_MO.rnx");
    let text = std::fs::read(&golden).expect("golden TLSE 2024 text");
    let nav = rinex(NAV_2024);
    let dir = temp_dir("cuts");
    let offsets = cut_offsets(&text);
    let next = AtomicUsize::new(0);
    let started = Instant::now();
    let results: Vec<(usize, u64, u64, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..WORKERS)
            .map(|w| {
                let (text, offsets, next, dir, nav) = (&text, &offsets, &next, &dir, &nav);
                s.spawn(move || {
                    let mut mine = Vec::new();
                    let path = dir.join(format!("cut-{w}.rnx"));
                    let p = path.display().to_string();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&at) = offsets.get(i) else { break };
                        std::fs::write(&path, &text[..at]).expect("write cut");
                        let epochs = inspect_epochs(&p);
                        let t = Instant::now();
                        let out = pvt_app(&["solve", "--obs", &p, "--nav", nav]);
                        let took = t.elapsed().as_secs_f64();
                        let case = format!("cut at byte {at}");
                        assert_ne!(out.status.code(), Some(101), "{case}: {}", stderr(&out));
                        let body = check_csv(&out, epochs, &case);
                        let rows = body.lines().count() as u64 - 1;
                        mine.push((at, epochs, rows, took));
                    }
                    mine
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("worker"))
            .collect()
    });
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(results.len(), CUTS);
    let total_epochs: u64 = results.iter().map(|r| r.1).sum();
    let slowest = results.iter().map(|r| r.3).fold(0.0, f64::max);
    println!(
        "{CUTS} cuts: {total_epochs} epochs, rows equal everywhere; {:.1} s wall with {WORKERS} \
         workers, slowest solve {slowest:.2} s",
        started.elapsed().as_secs_f64()
    );
}

fn temp_file(name: &str) -> PathBuf {
    temp_dir("files").join(name)
}

/// Wrong-day navigation: no epoch can be solved because no satellite has an ephemeris: exit 2
/// with one line naming the navigation file(s), the satellites and the time span of the
/// observations.
#[test]
fn issue_9_wrong_day_navigation_is_a_clear_error() {
    let out = pvt_app(&[
        "solve",
        "--obs",
        &rinex(TLSE_2024),
        "--nav",
        &rinex(NAV_2023),
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let last = err.lines().last().unwrap_or("");
    for needle in [
        "ephemeris",
        NAV_2023,
        "G1",
        "E0",
        "2024-01-01T12:00:00",
        "2024-01-01T12:14:59",
    ] {
        assert!(last.contains(needle), "{needle:?} not in {last:?}");
    }
}

/// Partial navigation: a GPS-only navigation file with `--systems G,E`: the run succeeds on GPS
/// and warns once, naming the Galileo satellites without ephemeris and the span.
#[test]
fn issue_9_partial_navigation_warns_naming_satellites_and_span() {
    let text = obs::read_decompressed(&data().join("rinex").join(NAV_2024)).expect("nav");
    let text = String::from_utf8(text).expect("ASCII");
    let end = text.find("END OF HEADER").expect("header");
    let end = end + text[end..].find('\n').expect("eol") + 1;
    let mut gps_only = text[..end].to_string();
    let mut keep = false;
    for line in text[end..].lines() {
        if line
            .as_bytes()
            .first()
            .is_some_and(|c| c.is_ascii_alphabetic())
        {
            keep = line.starts_with('G');
        }
        if keep {
            gps_only.push_str(line);
            gps_only.push('\n');
        }
    }
    let path = temp_file("gps_only.rnx");
    std::fs::write(&path, gps_only).expect("write");
    let out = pvt_app(&[
        "solve",
        "--obs",
        &rinex(TLSE_2024),
        "--nav",
        &path.display().to_string(),
    ]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    let warning = err
        .lines()
        .find(|l| l.contains("ephemeris"))
        .unwrap_or_else(|| panic!("no warning in {err}"));
    for needle in ["E0", "2024-01-01T12:00:00", "2024-01-01T12:14:59"] {
        assert!(warning.contains(needle), "{needle:?} not in {warning:?}");
    }
    assert!(!warning.contains("G0"), "{warning}");
}

/// Records the navigation reader skipped are reported on stderr with the file and the first bad
/// line.
#[test]
fn issue_9_skipped_navigation_records_are_reported() {
    let text = obs::read_decompressed(&data().join("rinex").join(NAV_2024)).expect("nav");
    let mut text = String::from_utf8(text).expect("ASCII");
    let i = text.find("G05 2024 01 01 11 59 44").expect("record");
    let j = text[i..].find('\n').expect("eol") + i + 1;
    text.replace_range(j + 23..j + 42, " not-a-number-here ");
    let line = text[..i].lines().count() + 1;
    let path = temp_file("nav_bad_record.rnx");
    std::fs::write(&path, text).expect("write");
    let out = pvt_app(&[
        "solve",
        "--obs",
        &rinex(TLSE_2024),
        "--nav",
        &path.display().to_string(),
    ]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    let report = err
        .lines()
        .find(|l| l.contains("nav_bad_record.rnx"))
        .unwrap_or_else(|| panic!("no report of the skipped record in {err}"));
    assert!(report.contains(&format!("line {line}")), "{report}");
    assert!(report.contains("skipped"), "{report}");
}

/// A table without a model for an asked constellation: the message names the table file.
#[test]
fn issue_9_missing_model_names_the_table_file() {
    let path = temp_file("only_g.json");
    std::fs::write(
        &path,
        r#"{"format": "pvt-calibration/1", "smoothing_s": 100.0, "models": [
 {"system": "G", "signals": "C1C+C2W", "combination": "iono-free", "bins": [
  {"elevation_deg": 10.0, "sigma_wn_m": 0.3, "sigma_gm_m": 0.5, "tau_s": 60.0, "sigma_nf_m": 0.02}]}]}"#,
    )
    .expect("write");
    let out = pvt_app(&[
        "solve",
        "--obs",
        &rinex(TLSE_2024),
        "--nav",
        &rinex(NAV_2024),
        "--calibration",
        &path.display().to_string(),
        "--systems",
        "G,E",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let last = err.lines().last().unwrap_or("");
    assert!(last.contains("only_g.json"), "{last}");
    assert!(last.contains("system E"), "{last}");
}

/// Usage errors are one line too (clap's own rendering takes 3-4).
#[test]
fn issue_9_usage_errors_are_one_line() {
    let (obs, nav) = (rinex(TLSE_2024), rinex(NAV_2024));
    for extra in [&["--format", "xml"][..], &["--bogus"][..]] {
        let out = pvt_app(&[&["solve", "--obs", &obs, "--nav", &nav][..], extra].concat());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{err}");
        assert!(lines[0].starts_with("pvt-app: "), "{err}");
        assert!(lines[0].contains(extra[extra.len() - 1]), "{err}");
    }
}

/// With elevation weighting the first 3T of filter convergence have too few usable lines; one
/// satellite without ephemeris in view must not turn that into `no-ephemeris` (it did: 299
/// epochs): that status only when the lines missing an ephemeris would have sufficed.
#[test]
fn issue_9_converging_filters_are_not_no_ephemeris() {
    let out = pvt_app(&[
        "solve",
        "--obs",
        &rinex(TLSE_2024),
        "--nav",
        &rinex(NAV_2024),
        "--weighting",
        "elevation",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    let no_eph = text
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(3) == Some("no-ephemeris"))
        .count();
    assert_eq!(no_eph, 0, "epochs with status no-ephemeris");
}

/// Peak resident memory (kB) and user CPU time (s) of one `pvt-app` run, from
/// `/usr/bin/time -v`; `None` without that tool.
fn measured(args: &[&str]) -> Option<(u64, f64, Output)> {
    if !Path::new("/usr/bin/time").exists() {
        return None;
    }
    let out = Command::new("/usr/bin/time")
        .arg("-v")
        .arg(env!("CARGO_BIN_EXE_pvt-app"))
        .args(args)
        .output()
        .expect("time runs");
    let err = stderr(&out);
    let field = |label: &str| {
        err.lines()
            .find_map(|l| l.trim().strip_prefix(label))
            .map(|v| v.trim().to_string())
    };
    let kb = field("Maximum resident set size (kbytes): ")?
        .parse()
        .ok()?;
    let user_s = field("User time (seconds): ")?.parse().ok()?;
    Some((kb, user_s, out))
}

/// Peak memory allowed for a 24 h solve (kB).
const PEAK_24H_KB: u64 = 50 * 1024;

/// Long input: a simulated 24 h, 1 Hz, GPS + Galileo file solves in under 50 MB of peak resident
/// memory with one row per epoch, in a time linear in the epoch count (user CPU per epoch at
/// 24 h within twice that of 1 h). Before streaming (d648fde) the peak was 347 MB. Measured with
/// `/usr/bin/time -v`; skipped with a note where that tool is absent. Needs ≈ 450 MB of
/// temporary disk for the simulated files, removed at the end.
#[test]
fn issue_9_24h_solve_memory_flat_time_linear() {
    let dir = temp_dir("24h");
    let mut per_epoch_s = Vec::new();
    for duration_s in [3600u32, 86_400] {
        let sim_dir = dir.join(format!("d{duration_s}"));
        let d = sim_dir.display().to_string();
        let duration = duration_s.to_string();
        let sim = pvt_app(&[
            "simulate",
            "--out",
            &d,
            "--duration-s",
            &duration,
            "--interval-s",
            "1",
        ]);
        assert!(sim.status.success(), "{}", stderr(&sim));
        // The simulator's truth files are not needed here; free the disk early.
        let _ = std::fs::remove_file(sim_dir.join("truth_errors.csv"));
        let obs = sim_dir.join("sim.obs.rnx").display().to_string();
        let nav = sim_dir.join("sim.nav.rnx").display().to_string();
        let out = sim_dir.join("solve.csv").display().to_string();
        let Some((kb, user_s, run)) =
            measured(&["solve", "--obs", &obs, "--nav", &nav, "--out", &out])
        else {
            println!("no /usr/bin/time: memory and time not measured");
            let _ = std::fs::remove_dir_all(&dir);
            return;
        };
        assert!(run.status.success(), "{}", stderr(&run));
        let text = std::fs::read_to_string(&out).expect("csv");
        assert_eq!(
            text.lines().count() - 1,
            duration_s as usize,
            "one row per epoch"
        );
        assert!(non_finite(&text).is_empty());
        let _ = std::fs::remove_dir_all(&sim_dir);
        println!("{duration_s} epochs: peak {kb} kB, user {user_s:.2} s");
        if duration_s == 86_400 {
            assert!(kb < PEAK_24H_KB, "24 h peak {kb} kB");
        }
        per_epoch_s.push(user_s / f64::from(duration_s));
    }
    let _ = std::fs::remove_dir_all(&dir);
    // 1 h user time is a fraction of a second (coarse clock): compare with a floor of 20 µs.
    let (short, long) = (per_epoch_s[0].max(20e-6), per_epoch_s[1]);
    assert!(
        long < 2.0 * short,
        "per epoch: 1 h {short:.2e} s, 24 h {long:.2e} s"
    );
}

/// Tokens of any text output that spell a non-finite number (`NaN`, `inf`, `infinity`).
fn non_finite_tokens(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '+' || c == '-'))
        .map(|t| t.trim_start_matches(['+', '-']).to_ascii_lowercase())
        .filter(|t| t == "nan" || t == "inf" || t == "infinity")
        .collect()
}

/// `compare` and `monitor` on real data: every JSON, CSV and Markdown file they write (and their
/// stdout) is free of non-finite numbers.
#[test]
fn issue_9_compare_and_monitor_outputs_are_finite() {
    assert_eq!(
        non_finite_tokens("x 1.5 NaN,-inf |Infinity| info 2e5"),
        ["nan", "inf", "infinity"]
    );
    let dir = temp_dir("reports");
    let (obs, nav) = (rinex(TLSE_2024), rinex(NAV_2024));
    let truth = data()
        .join("truth/station_coordinates_at_obs_epoch.csv")
        .display()
        .to_string();
    for command in ["compare", "monitor"] {
        let out_dir = dir.join(command);
        let o = out_dir.display().to_string();
        let out = pvt_app(&[
            command,
            "--obs",
            &obs,
            "--nav",
            &nav,
            "--truth-csv",
            &truth,
            "--out",
            &o,
        ]);
        assert!(out.status.success(), "{command}: {}", stderr(&out));
        let mut checked = vec![String::from("stdout")];
        assert!(non_finite_tokens(&String::from_utf8_lossy(&out.stdout)).is_empty());
        for entry in std::fs::read_dir(&out_dir).expect("output folder") {
            let path = entry.expect("entry").path();
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
            if !matches!(ext, "json" | "csv" | "md") {
                continue;
            }
            let text = std::fs::read_to_string(&path).expect("text output");
            let bad = non_finite_tokens(&text);
            assert!(bad.is_empty(), "{}: {bad:?}", path.display());
            checked.push(
                path.file_name()
                    .expect("name")
                    .to_string_lossy()
                    .into_owned(),
            );
        }
        println!("{command}: no non-finite value in {checked:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
