//! Issue 24: RTCM 3 captures converted to RINEX (`convert`), checked against an independent
//! decoder (RTKLIB's convbin, Debian package `rtklib`; `.ci/run` installs it), and positioned
//! live (`live`) against `solve` on the converted files.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{data, pvt_app};

fn rtcm(name: &str) -> String {
    data().join("rtcm").join(name).display().to_string()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-rtcm-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temporary directory");
    d
}

/// Every observation value of a RINEX file: (epoch GPST ns, satellite, code) → (value, LLI).
type Values = BTreeMap<(i64, String, String), (f64, u8)>;

fn read_values(path: &Path) -> Values {
    let mut reader = obs::open(path).expect("RINEX reads");
    let header = reader.header().clone();
    let mut out = Values::new();
    for epoch in reader.by_ref() {
        let epoch = epoch.expect("epoch");
        let t = epoch.epoch().gpst_ns();
        for s in epoch.iter() {
            for (code, o) in header.codes(s.sat.system).iter().zip(s.obs) {
                if let Some(v) = o.value {
                    out.insert(
                        (t, s.sat.to_string(), code.to_string()),
                        (v, o.lli.unwrap_or(0)),
                    );
                }
            }
        }
    }
    assert!(reader.skipped().is_empty(), "{:?}", reader.skipped());
    out
}

/// convbin is the independent decoder: the test fails when it is absent (CI installs it).
fn convbin(file: &str, start: &str, out: &Path) -> PathBuf {
    let obs = out.join("rtklib.obs");
    let (date, time) = start.split_once(' ').expect("date and time");
    let status = Command::new("convbin")
        .args(["-r", "rtcm3", "-tr", date, time, "-v", "3.03", "-od", "-os", "-f", "5"])
        .arg("-o")
        .arg(&obs)
        .arg(file)
        .output()
        .expect(
            "convbin (RTKLIB) is needed by this test: apt-get install rtklib (.ci/run does it)",
        );
    assert!(status.status.success(), "convbin failed: {status:?}");
    obs
}

fn convert(file: &str, dir: &Path, extra: &[&str]) -> (PathBuf, PathBuf, String) {
    let mut args = vec!["convert", file, "--out", dir.to_str().expect("utf-8 path")];
    args.extend_from_slice(extra);
    let out = pvt_app(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "convert {file}: {stderr}");
    let stem = Path::new(file)
        .file_stem()
        .and_then(|s| s.to_str())
        .expect("file stem")
        .to_string();
    (
        dir.join(format!("{stem}_MO.rnx")),
        dir.join(format!("{stem}_MN.rnx")),
        stderr,
    )
}

/// Per observation type: largest difference allowed against convbin for value `v`. C and L:
/// one unit of the last digit of the RINEX field (0.001; a value at the rounding boundary
/// x.xxx5 may print either way from the same decode), plus the f64 spacing at that magnitude;
/// such last-digit cases are counted and must stay rare. D: RTKLIB 2.4.3 holds Doppler in an
/// f32 (24-bit mantissa: 0.0005 Hz at 5 kHz); S: RTKLIB 2.4.3 holds C/N0 in quarter dB-Hz.
fn tolerance(code: &str, v: f64) -> f64 {
    match code.as_bytes().first() {
        Some(b'C') | Some(b'L') => 1.0e-3 + v.abs() * 1e-15,
        Some(b'D') => 2.0e-3,
        _ => 0.125 + 1e-9,
    }
}

/// Largest share of C/L values that may differ from convbin by the last printed digit.
const LAST_DIGIT_SHARE: f64 = 1e-4;

/// Compares our conversion with convbin's, epoch by epoch, value by value.
fn check_against_convbin(file: &str, start: &str, name: &str, extra: &[&str]) {
    let dir = scratch(name);
    let (ours_path, _, _) = convert(file, &dir, extra);
    let ours = read_values(&ours_path);
    let theirs = read_values(&convbin(file, start, &dir));
    let epochs_theirs: std::collections::BTreeSet<i64> = theirs.keys().map(|k| k.0).collect();
    let epochs_ours: std::collections::BTreeSet<i64> = ours.keys().map(|k| k.0).collect();
    assert!(epochs_theirs.len() > 10, "{name}: convbin decoded {} epochs", epochs_theirs.len());
    // Every epoch convbin writes is ours too (we also keep an epoch cut at the end of a capture).
    let missing: Vec<_> = epochs_theirs.difference(&epochs_ours).collect();
    assert!(missing.is_empty(), "{name}: epochs convbin has and we lack: {missing:?}");
    // The systems each decoder has per epoch: a whole MSM message convbin does not decode
    // (RTKLIB 2.4.3 drops the whole candidate frame when a CRC fails instead of looking for
    // the next preamble inside it, so it can lose the first message of a capture) is
    // counted, not a mismatch.
    let systems = |v: &Values| {
        let mut m: std::collections::BTreeSet<(i64, char)> = Default::default();
        for k in v.keys() {
            m.insert((k.0, k.1.chars().next().unwrap_or(' ')));
        }
        m
    };
    let systems_theirs = systems(&theirs);
    // The loss-of-lock bit is compared where both decoders saw the signal at the epoch before:
    // at the first sight of a signal it is a convention (ours: always set, the start of an arc).
    let previous: BTreeMap<i64, i64> = epochs_ours
        .iter()
        .zip(epochs_ours.iter().skip(1))
        .map(|(&a, &b)| (b, a))
        .collect();
    let mut mismatches = Vec::new();
    let mut compared = 0;
    let mut lli_compared = 0;
    let mut last_digit = Vec::new();
    for (key, &(v, lli)) in &theirs {
        compared += 1;
        match ours.get(key) {
            None => mismatches.push(format!("{key:?}: convbin {v}, ours missing")),
            Some(&(w, our_lli)) => {
                if (v - w).abs() > tolerance(&key.2, v) {
                    mismatches.push(format!("{key:?}: convbin {v}, ours {w}"));
                } else if matches!(key.2.as_bytes().first(), Some(b'C' | b'L'))
                    && (v - w).abs() > 1e-4
                {
                    last_digit.push(format!("{key:?}: convbin {v}, ours {w}"));
                }
                let seen_before = previous.get(&key.0).is_some_and(|&p| {
                    let k = (p, key.1.clone(), key.2.clone());
                    theirs.contains_key(&k) && ours.contains_key(&k)
                });
                if key.2.starts_with('L') && seen_before {
                    lli_compared += 1;
                    if (lli & 1) != (our_lli & 1) {
                        mismatches.push(format!("{key:?}: LLI convbin {lli}, ours {our_lli}"));
                    }
                }
            }
        }
    }
    let mut lost_by_convbin: std::collections::BTreeSet<(i64, char)> = Default::default();
    for (key, &(w, _)) in &ours {
        if epochs_theirs.contains(&key.0) && !theirs.contains_key(key) {
            let sys = (key.0, key.1.chars().next().unwrap_or(' '));
            if systems_theirs.contains(&sys) {
                mismatches.push(format!("{key:?}: ours {w}, convbin missing"));
            } else {
                lost_by_convbin.insert(sys);
            }
        }
    }
    assert!(
        mismatches.is_empty(),
        "{name}: {} of {compared} values differ from convbin, e.g.\n{}",
        mismatches.len(),
        mismatches.iter().take(20).cloned().collect::<Vec<_>>().join("\n")
    );
    assert!(
        (last_digit.len() as f64) <= LAST_DIGIT_SHARE * compared as f64,
        "{name}: {} values differ by the last digit: {last_digit:?}",
        last_digit.len()
    );
    assert!(
        lost_by_convbin.len() <= 1,
        "{name}: convbin lacks whole messages we decode: {lost_by_convbin:?}"
    );
    eprintln!(
        "{name}: {compared} values of {} epochs equal to convbin's, {} by the last printed \
         digit {last_digit:?} ({lli_compared} loss-of-lock bits compared; {} message(s) only \
         we decode)",
        epochs_theirs.len(),
        last_digit.len(),
        lost_by_convbin.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_24_sept_equals_convbin() {
    check_against_convbin(&rtcm("sept.rtcm"), "2018/01/02 19:58:00", "sept", &[]);
}

#[test]
fn issue_24_week_rollover_equals_convbin() {
    check_against_convbin(
        &rtcm("week-rollover-STR24.rtcm3"),
        "2018/07/14 23:50:00",
        "rollover",
        &[],
    );
}
