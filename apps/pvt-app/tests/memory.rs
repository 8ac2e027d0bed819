//! Issue 17 item 10: `monitor` and `compare` keep their memory flat in file length. The peak
//! resident memory of the child (`VmHWM` of /proc/PID/status, sampled while it runs: a lower
//! bound of the true peak) on a 2 h file at 1 Hz may exceed that on its first 30 min by
//! little; keeping every epoch's rows or residuals (as before) grows it by tens of MB. Linux
//! only (elsewhere the test says so and checks only that the commands succeed).

mod common;

use std::path::{Path, PathBuf};

/// Largest allowed growth of the peak from 30 min to 2 h at 1 Hz (5 400 more epochs, about
/// 100 000 more residuals): what the per-epoch compact records and the plots' points take,
/// with margin; the former whole-run rows took 38-65 MB here.
const GROWTH_LIMIT_KB: u64 = 16 * 1024;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-memory-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The true-error rows of the first `seconds` of the scenario starting at `start`.
fn cut_truth_errors(text: &str, start: &str, seconds: i64) -> String {
    let t0 = obs::Epoch::parse_iso8601(start, obs::TimeSystem::Gpst).expect("start");
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        let keep = i == 0
            || line
                .split(',')
                .next()
                .and_then(|t| obs::Epoch::parse_iso8601(t, obs::TimeSystem::Gpst))
                .is_some_and(|t| t.ns_since(t0) < seconds * obs::time::NS_PER_S);
        if keep {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

fn arg(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

#[test]
fn issue_17_monitor_and_compare_memory_is_flat_in_file_length() {
    const START: &str = "2024-06-01T00:00:00";
    const LONG_S: i64 = 7200;
    const SHORT_S: i64 = 1800;
    let dir = temp_dir("flat");
    let sim = dir.join("sim");
    let out = common::pvt_app(&[
        "simulate",
        "--out",
        arg(&sim),
        "--start",
        START,
        "--duration-s",
        &LONG_S.to_string(),
        "--interval-s",
        "1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let long_obs = sim.join("sim.obs.rnx");
    let short_obs = dir.join("short.obs.rnx");
    let text = std::fs::read_to_string(&long_obs).expect("simulated file");
    std::fs::write(&short_obs, common::cut_obs(&text, SHORT_S as usize)).expect("write");
    let long_truth = sim.join("truth_errors.csv");
    let short_truth = dir.join("short_truth_errors.csv");
    let errors = std::fs::read_to_string(&long_truth).expect("truth errors");
    std::fs::write(&short_truth, cut_truth_errors(&errors, START, SHORT_S)).expect("write");
    let nav = sim.join("sim.nav.rnx");
    let station = "4627851.6,119640.4,4372993.8";
    let out_dir = dir.join("out");
    let mut report = Vec::new();
    for (name, extra) in [
        ("monitor", vec!["--out", arg(&out_dir)]),
        ("compare", vec!["--out", arg(&out_dir)]),
        ("compare", vec!["--out", arg(&out_dir), "--truth-errors"]),
    ] {
        let mut peaks = Vec::new();
        for (obs, truth) in [(&short_obs, &short_truth), (&long_obs, &long_truth)] {
            let mut args = vec![
                name,
                "--obs",
                arg(obs),
                "--nav",
                arg(&nav),
                "--truth",
                station,
            ];
            args.extend(&extra);
            if extra.contains(&"--truth-errors") {
                args.push(arg(truth));
            }
            peaks.push(common::peak_kb(&args));
        }
        let (Some(short), Some(long)) = (peaks[0], peaks[1]) else {
            eprintln!("no /proc/PID/status here: {name} memory not measured");
            continue;
        };
        report.push(format!(
            "{name} {extra:?}: {short} kB at 30 min, {long} kB at 2 h"
        ));
        assert!(
            long < short + GROWTH_LIMIT_KB,
            "{name} {extra:?}: peak {short} kB at 30 min, {long} kB at 2 h"
        );
    }
    eprintln!("{}", report.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}
