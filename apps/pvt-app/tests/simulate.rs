//! `pvt-app simulate` end to end: the files read back with the project's own readers and equal
//! the in-memory simulation, the same seed gives byte-identical files, the truth files agree
//! with the observations, `pvt-app solve` on the simulated data finds the station, bad input
//! exits 2.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use obs::ObsEpoch;
use sim::{SimConfig, Simulator};
use stochastic::CalibrationTable;

/// Default station of `simulate` (TLSE-like).
const STATION: &str = "4627851.6,119640.4,4372993.8";
/// Sub-metre horizontal RMS from iono-free smoothed ranges of the built-in model (the
/// propagated σ gives HPL ≈ 2 m, i.e. σ_H ≈ 0.3 m).
const MAX_H_RMS_M: f64 = 1.0;
const MAX_V_RMS_M: f64 = 1.5;
/// The code/phase rounding of RINEX (1 mm per value) through the iono-free combination.
const IF_ROUNDING_M: f64 = 0.003;

fn pvt_app(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pvt-app"))
        .args(args)
        .output()
        .expect("pvt-app runs")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-sim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn simulate(dir: &Path, extra: &[&str]) {
    let d = dir.to_string_lossy().into_owned();
    let mut args = vec!["simulate", "--out", d.as_str()];
    args.extend_from_slice(extra);
    ok(&pvt_app(&args));
}

const FILES: [&str; 5] = [
    "sim.obs.rnx",
    "sim.nav.rnx",
    "truth.json",
    "truth_errors.csv",
    "truth_clock.csv",
];

#[test]
fn files_read_back_and_equal_the_in_memory_scenario() {
    let dir = temp_dir("readback");
    simulate(&dir, &["--seed", "4", "--duration-s", "300"]);
    // Observations: the project's reader, nothing skipped, every epoch equal to the library's.
    let mut reader = obs::open(&dir.join("sim.obs.rnx")).expect("observation file opens");
    let mut config = SimConfig::new(4);
    config.duration_s = 300.0;
    let sim = Simulator::new(&config, &CalibrationTable::builtin_default()).expect("scenario");
    assert_eq!(
        reader.header().codes(obs::Constellation::Gps),
        sim.header().codes(obs::Constellation::Gps)
    );
    assert_eq!(
        reader.header().approx_position_m,
        sim.header().approx_position_m
    );
    let ephemerides = sim.ephemerides().to_vec();
    let mut e = ObsEpoch::default();
    let mut memory = sim;
    let mut n = 0;
    while reader.next_epoch(&mut e).expect("no read error") {
        let m = memory.next().expect("as many epochs in memory");
        assert_eq!(e, m.obs, "epoch {}", e.epoch().iso8601());
        n += 1;
    }
    assert!(memory.next().is_none());
    assert_eq!(n, 300);
    assert!(reader.skipped().is_empty(), "{:?}", reader.skipped());
    // Navigation: identical records.
    let text = std::fs::read(dir.join("sim.nav.rnx")).expect("nav file");
    let nav = obs::nav::read(text.as_slice()).expect("nav reads");
    assert!(nav.skipped.is_empty(), "{:?}", nav.skipped);
    assert_eq!(nav.duplicates, 0);
    assert_eq!(nav.ephemerides, ephemerides);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn same_seed_gives_identical_files_other_seed_differs() {
    let (a, b, c) = (temp_dir("seed-a"), temp_dir("seed-b"), temp_dir("seed-c"));
    simulate(&a, &["--seed", "9", "--duration-s", "120"]);
    simulate(&b, &["--seed", "9", "--duration-s", "120"]);
    simulate(&c, &["--seed", "10", "--duration-s", "120"]);
    for f in FILES {
        let read = |d: &Path| std::fs::read(d.join(f)).expect("file written");
        assert_eq!(read(&a), read(&b), "{f} differs for the same seed");
        if f != "sim.nav.rnx" {
            assert_ne!(read(&a), read(&c), "{f} equal for another seed");
        }
    }
    // The constellation does not depend on the seed: the navigation files differ only in the
    // comment that names it.
    let nav = |d: &Path| std::fs::read_to_string(d.join("sim.nav.rnx")).expect("nav");
    let (na, nc) = (nav(&a), nav(&c));
    let diff: Vec<(&str, &str)> = na.lines().zip(nc.lines()).filter(|(x, y)| x != y).collect();
    assert_eq!(diff.len(), 1, "{diff:?}");
    assert!(diff[0].0.contains("seed 9"));
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn truth_files_agree_with_the_observations() {
    let dir = temp_dir("truth");
    simulate(
        &dir,
        &["--seed", "2", "--duration-s", "1800", "--systems", "G,E"],
    );
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).expect("truth.json"))
            .expect("JSON");
    assert_eq!(truth["format"], "pvt-sim-truth/1");
    assert_eq!(truth["epochs"], 1800);
    assert_eq!(truth["slips"].as_array().map(Vec::len), Some(3));
    assert_eq!(truth["gaps"].as_array().map(Vec::len), Some(2));
    assert_eq!(truth["model"]["format"], "pvt-calibration/1");
    let csv = std::fs::read_to_string(dir.join("truth_errors.csv")).expect("errors csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect("column");
    let (c_time, c_sat, c_err, c_clean) = (
        col("time_gpst"),
        col("sat"),
        col("code_error_m"),
        col("clean_range_m"),
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(Some(rows.len() as u64), truth["lines_of_sight"].as_u64());
    // Every line of the observation file: iono-free code = clean range + code error.
    let mut reader = obs::open(&dir.join("sim.obs.rnx")).expect("obs");
    let mut e = ObsEpoch::default();
    let mut i = 0;
    let mut sum2 = 0.0;
    while reader.next_epoch(&mut e).expect("epoch") {
        let time = e.epoch().iso8601();
        for so in e.iter() {
            let r = &rows[i];
            i += 1;
            assert_eq!(
                (r[c_time], r[c_sat]),
                (time.as_str(), so.sat.to_string().as_str())
            );
            let pair = match so.sat.system {
                obs::Constellation::Galileo => smooth::FrequencyPair::L1_L5,
                _ => smooth::FrequencyPair::GPS_L1_L2,
            };
            let p1 = so.obs[0].value.expect("code 1");
            let p2 = so.obs[2].value.expect("code 2");
            let err: f64 = r[c_err].parse().expect("number");
            let clean: f64 = r[c_clean].parse().expect("number");
            let d = pair.iono_free(p1, p2) - clean - err;
            assert!(d.abs() < IF_ROUNDING_M, "{time} {}: {d}", so.sat);
            sum2 += err * err;
        }
    }
    assert_eq!(i, rows.len());
    // The errors are the model's size (built-in iono-free: ~0.5-2.5 m), not zero.
    let rms = (sum2 / i as f64).sqrt();
    assert!(rms > 0.3 && rms < 3.0, "{rms}");
    let clock = std::fs::read_to_string(dir.join("truth_clock.csv")).expect("clock csv");
    assert_eq!(clock.lines().count(), 1801);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn solve_on_simulated_data_finds_the_station() {
    let dir = temp_dir("solve");
    simulate(&dir, &["--seed", "6", "--duration-s", "900"]);
    let obs = dir.join("sim.obs.rnx").to_string_lossy().into_owned();
    let nav = dir.join("sim.nav.rnx").to_string_lossy().into_owned();
    let out = pvt_app(&["solve", "--obs", &obs, "--nav", &nav, "--truth", STATION]);
    ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{stderr}");
    let line = stderr
        .lines()
        .find(|l| l.starts_with("against truth:"))
        .expect("summary against truth");
    let number_after = |key: &str| -> f64 {
        let rest = &line[line.find(key).expect(key) + key.len()..];
        rest.split_whitespace()
            .next()
            .and_then(|v| v.parse().ok())
            .expect("a number")
    };
    let (h, v) = (number_after("H rms"), number_after("V rms"));
    assert!(h < MAX_H_RMS_M, "H rms {h}");
    assert!(v < MAX_V_RMS_M, "V rms {v}");
    assert!(stderr.contains("solved 900 (100.0 %)"), "{stderr}");
    assert!(stderr.contains("misleading H 0, V 0"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_exits_2() {
    let dir = temp_dir("bad");
    let d = dir.to_string_lossy().into_owned();
    for args in [
        vec!["simulate", "--out", &d, "--systems", "R"],
        vec!["simulate", "--out", &d, "--duration-s", "0"],
        vec!["simulate", "--out", &d, "--interval-s", "0.0001"],
        vec!["simulate", "--out", &d, "--station", "1,2"],
        vec!["simulate", "--out", &d, "--station", "0,0,0"],
        vec![
            "simulate",
            "--out",
            &d,
            "--model",
            "/nonexistent/table.json",
        ],
        vec!["simulate", "--out", &d, "--start", "yesterday"],
    ] {
        let out = pvt_app(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"));
    }
    // --out naming an existing file.
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").expect("write");
    let out = pvt_app(&["simulate", "--out", &file.to_string_lossy()]);
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn model_option_sets_the_simulated_code_errors() {
    // A constant iono-free model for GPS: σ_WN 0.8, σ_GM 0.4 (τ 10 s), σ_NF 0.05 m.
    use stochastic::{CalibratedModel, CalibrationBin, Combination, ModelKey, ModelParams};
    const WN_M: f64 = 0.8;
    const GM_M: f64 = 0.4;
    const TAU_S: f64 = 10.0;
    const NF_M: f64 = 0.05;
    let params = ModelParams::new(WN_M, GM_M, TAU_S, NF_M).expect("valid");
    let model = CalibratedModel::new(
        ModelKey::new('G', "C1C+C2W", Combination::IonoFree),
        vec![CalibrationBin::new(45.0, params, None)],
    )
    .expect("one bin");
    let table = CalibrationTable::new(100.0, Some(1.0), vec![model]).expect("table");
    let dir = temp_dir("model");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let table_path = dir.join("table.json");
    let json = serde_json::to_string(&stochastic::format::TableFile::from(&table)).expect("json");
    std::fs::write(&table_path, json).expect("write table");
    let out_dir = dir.join("out");
    let table_arg = table_path.to_string_lossy().into_owned();
    simulate(
        &out_dir,
        &[
            "--systems",
            "G",
            "--duration-s",
            "3600",
            "--model",
            &table_arg,
        ],
    );
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("truth.json")).expect("truth.json"),
    )
    .expect("JSON");
    assert_eq!(truth["model_source"], table_arg.as_str());
    // Galileo is not simulated: a G-only table is enough.
    let csv = std::fs::read_to_string(out_dir.join("truth_errors.csv")).expect("errors csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect("column");
    let (c_sat, c_err, c_wn, c_gm, c_tau, c_nf) = (
        col("sat"),
        col("code_error_m"),
        col("sigma_wn_m"),
        col("sigma_gm_m"),
        col("tau_s"),
        col("sigma_nf_m"),
    );
    let mut by_sat: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert!(f[c_sat].starts_with('G'));
        let num = |i: usize| -> f64 { f[i].parse().expect("number") };
        assert_eq!(
            (num(c_wn), num(c_gm), num(c_tau), num(c_nf)),
            (WN_M, GM_M, TAU_S, NF_M)
        );
        by_sat
            .entry(f[c_sat].to_string())
            .or_default()
            .push(num(c_err));
    }
    // The iono-free error has the model's variance and lag-1 autocorrelation
    // (σ_GM² a + σ_NF²)/R(0), a = exp(-1/τ) (ALGORITHM.md §2).
    let total = WN_M * WN_M + GM_M * GM_M + NF_M * NF_M;
    let rho1 = (GM_M * GM_M * (-1.0 / TAU_S).exp() + NF_M * NF_M) / total;
    let (mut n, mut s2, mut lag, mut n_lag) = (0.0, 0.0, 0.0, 0.0);
    for v in by_sat.values() {
        for (i, x) in v.iter().enumerate() {
            n += 1.0;
            s2 += x * x;
            if i > 0 {
                lag += x * v[i - 1];
                n_lag += 1.0;
            }
        }
    }
    let sigma = (s2 / n).sqrt();
    let r1 = (lag / n_lag) / (s2 / n);
    eprintln!(
        "σ {sigma:.4} (model {:.4}), ρ(1 s) {r1:.4} (model {rho1:.4}), {n} samples",
        total.sqrt()
    );
    assert!((sigma / total.sqrt() - 1.0).abs() < 0.03, "{sigma}");
    assert!((r1 - rho1).abs() < 0.03, "{r1} vs {rho1}");
    let _ = std::fs::remove_dir_all(&dir);
}
