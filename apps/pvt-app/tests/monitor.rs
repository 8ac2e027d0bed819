//! `pvt-app monitor` end to end: a simulated scenario (clean, then with a ramp fault injected
//! into one satellite's codes and phases), the shared real data of TLSE 2024-001 and NIST
//! 2023-001 against the station truth, and bad input.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

use obs::{Constellation, Epoch, ObsEpoch, ObsKind, ObsWriter, Sat, TimeSystem};

mod common;
use common::{pvt_app, rinex, truth_csv};

/// Alarm factor (the default of `--k-alarm`).
const K_ALARM: f64 = 5.33;
/// Seconds of simulated data.
const SIM_DURATION_S: &str = "1200";
/// Ramp start after the first epoch (s) and slope (m/s): reaches K·σ (≈ 2-3 m) in a few
/// minutes, well inside the scenario.
const RAMP_START_S: f64 = 300.0;
const RAMP_SLOPE_M_PER_S: f64 = 0.01;
/// Noise allowance of the alarm time: the residual's own noise (σ) may move the crossing by
/// this many σ either way.
const RAMP_NOISE_SIGMAS: f64 = 3.0;
/// The std of the normalised residual per constellation on clean simulated data, where the
/// model is exact (a 1200 s run: ~4 correlation times per pass, so ±20 %).
const CLEAN_STD_RANGE: (f64, f64) = (0.8, 1.2);
/// RMS of (residual − true smoothed error) / σ_clock: the clock estimate's σ is honest. The
/// clock error of a constellation is one series correlated over ~300 s: a 1200 s run holds
/// about 4 independent values per constellation, so the RMS is known to ±30 % or so
/// (measured: 0.84 for seed 21 over 1200 s; 1.05 GPS, 0.97 Galileo for seed 3 over 1800 s).
const CLOCK_RATIO_RANGE: (f64, f64) = (0.6, 1.5);
/// Largest |residual − true smoothed error| (m): the clock error alone (σ_clock ≈ 0.1-0.2 m);
/// a missing Sagnac term (tens of m), troposphere (metres at low elevation) or a wrong
/// antenna reference would exceed it.
const CLOCK_ERROR_MAX_M: f64 = 1.0;

/// A fresh folder under the system temporary directory.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pvt-monitor-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temporary folder");
    dir
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "pvt-app failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// One row of residuals.csv.
#[derive(Debug, Clone)]
struct Row {
    time: String,
    sat: String,
    residual_m: f64,
    sigma_m: f64,
    normalised: f64,
    alarm: bool,
    sigma_clock_m: f64,
    k: u32,
}

fn read_residuals(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).expect("residuals.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(
        header[..9],
        [
            "time_gpst",
            "sat",
            "elevation_deg",
            "azimuth_deg",
            "k",
            "residual_m",
            "sigma_m",
            "normalised",
            "alarm"
        ]
    );
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (ik, ir, is, inn, ia, ic) = (
        col("k"),
        col("residual_m"),
        col("sigma_m"),
        col("normalised"),
        col("alarm"),
        col("sigma_clock_m"),
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |i: usize| f[i].parse::<f64>().expect("a number");
            Row {
                time: f[0].to_string(),
                sat: f[1].to_string(),
                residual_m: num(ir),
                sigma_m: num(is),
                normalised: num(inn),
                alarm: f[ia] == "1",
                sigma_clock_m: num(ic),
                k: f[ik].parse().expect("k"),
            }
        })
        .collect()
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json is JSON")
}

/// Simulates a scenario; returns its folder and the station (`X,Y,Z`).
fn simulate(name: &str, seed: &str) -> (PathBuf, String) {
    let dir = scratch(name);
    let d = dir.display().to_string();
    ok(&pvt_app(&[
        "simulate",
        "--out",
        &d,
        "--seed",
        seed,
        "--duration-s",
        SIM_DURATION_S,
    ]));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).expect("truth.json"))
            .expect("JSON");
    let station = truth
        .get("station_ecef_m")
        .and_then(|v| v.as_array())
        .expect("station_ecef_m in truth.json");
    let xyz: Vec<String> = station
        .iter()
        .map(|v| format!("{:.4}", v.as_f64().expect("coordinate")))
        .collect();
    (dir, xyz.join(","))
}

/// Runs `monitor` on a simulated scenario with the simulator's exact orbits and troposphere
/// (σ_SIS = 0, troposphere σ = 0): the model is then the whole truth.
fn monitor_sim(obs: &Path, nav: &Path, station: &str, out: &Path) -> String {
    ok(&pvt_app(&[
        "monitor",
        "--obs",
        &obs.display().to_string(),
        "--nav",
        &nav.display().to_string(),
        "--truth",
        station,
        "--sis-sigma",
        "G=0,E=0",
        "--tropo-zenith-sigma-m",
        "0",
        "--out",
        &out.display().to_string(),
    ]))
}

/// The true smoothed-range error of each line of sight from the simulator's true iono-free
/// code errors and the filter ages of the residuals (carrier error neglected):
/// e_k = w ε_k + (1 - w) e_{k-1}, w = max(1/k, dt/T), T = 100 s, dt = 1 s.
fn true_smoothed_errors(sim: &Path, rows: &[Row]) -> BTreeMap<(String, String), f64> {
    let text = std::fs::read_to_string(sim.join("truth_errors.csv")).expect("truth_errors.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let ce = header
        .iter()
        .position(|h| *h == "code_error_m")
        .expect("code_error_m");
    let raw: BTreeMap<(String, String), f64> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                (f[0].to_string(), f[1].to_string()),
                f[ce].parse().expect("code error"),
            )
        })
        .collect();
    let mut state: BTreeMap<String, f64> = BTreeMap::new();
    let mut out = BTreeMap::new();
    for r in rows {
        let key = (r.time.clone(), r.sat.clone());
        let Some(eps) = raw.get(&key).copied() else {
            state.remove(&r.sat);
            continue;
        };
        let w = (1.0 / f64::from(r.k.max(1))).max(0.01);
        let e = match (r.k, state.get(&r.sat)) {
            (1, _) => eps,
            (_, Some(prev)) => w * eps + (1.0 - w) * prev,
            (_, None) => continue,
        };
        state.insert(r.sat.clone(), e);
        out.insert(key, e);
    }
    out
}

#[test]
fn monitor_simulated_clean_is_consistent_with_the_model() {
    let (sim, station) = simulate("clean", "21");
    let out = scratch("clean-out");
    let table = monitor_sim(
        &sim.join("sim.obs.rnx"),
        &sim.join("sim.nav.rnx"),
        &station,
        &out,
    );
    println!("{table}");
    let rows = read_residuals(&out.join("residuals.csv"));
    assert!(rows.len() > 10_000, "{} residuals", rows.len());
    assert_eq!(
        rows.iter().filter(|r| r.alarm).count(),
        0,
        "no alarm on clean data"
    );
    for r in &rows {
        assert!((r.normalised - r.residual_m / r.sigma_m).abs() < 2e-3 + 1e-3 * r.normalised.abs());
    }
    let s = summary(&out);
    let systems = s["summary"]["per_constellation"]
        .as_array()
        .expect("per_constellation");
    assert_eq!(systems.len(), 2);
    for c in systems {
        let std = c["std"].as_f64().expect("std");
        assert!(
            (CLEAN_STD_RANGE.0..CLEAN_STD_RANGE.1).contains(&std),
            "{}: std of r/σ {std}",
            c["system"]
        );
        assert_eq!(c["share_above_5_33"].as_f64(), Some(0.0));
    }
    // Independent check of geometry, troposphere and clock: the residual minus the true
    // smoothed error is the clock estimate's error, whose σ the monitor reports.
    let truth = true_smoothed_errors(&sim, &rows);
    let mut ratios = Vec::new();
    for r in &rows {
        if let Some(e) = truth.get(&(r.time.clone(), r.sat.clone())) {
            assert!(
                (r.residual_m - e).abs() < CLOCK_ERROR_MAX_M,
                "{} {}: residual {} m, true smoothed error {e} m",
                r.time,
                r.sat,
                r.residual_m
            );
            ratios.push((r.residual_m - e) / r.sigma_clock_m);
        }
    }
    assert!(ratios.len() > rows.len() * 9 / 10);
    let rms = (ratios.iter().map(|v| v * v).sum::<f64>() / ratios.len() as f64).sqrt();
    println!("RMS (residual - true smoothed error) / sigma_clock = {rms:.3}");
    assert!(
        (CLOCK_RATIO_RANGE.0..CLOCK_RATIO_RANGE.1).contains(&rms),
        "clock error / its σ: RMS {rms}"
    );
}

/// Carrier wavelength (m) of a band digit of the simulated constellations.
fn wavelength_m(system: Constellation, band: u8) -> f64 {
    let f = match (system, band) {
        (_, 1) => pvt::constants::F_L1_HZ,
        (Constellation::Gps, 2) => pvt::constants::F_L2_HZ,
        (_, 5) => pvt::constants::F_L5_HZ,
        (Constellation::Galileo, 7) => pvt::constants::F_E5B_HZ,
        other => panic!("no wavelength for {other:?} in this test"),
    };
    pvt::constants::C_M_PER_S / f
}

/// Copies `from` to `to`, adding `ramp(t)` metres to every code and phase (as metres) of
/// `sat`: a satellite clock running away, seen equally by codes and carriers.
fn inject_ramp(from: &Path, to: &Path, sat: Sat, ramp: impl Fn(f64) -> f64) {
    let mut reader = obs::open(from).expect("simulated observations");
    let header = reader.header().clone();
    let codes = header.codes(sat.system).to_vec();
    let file = std::fs::File::create(to).expect("ramp file");
    let mut writer = ObsWriter::new(std::io::BufWriter::new(file), &header).expect("header");
    let mut epoch = ObsEpoch::default();
    let mut first: Option<Epoch> = None;
    while reader.next_epoch(&mut epoch).expect("epoch") {
        let t0 = *first.get_or_insert(epoch.epoch());
        let add_m = ramp(epoch.epoch().seconds_since(t0));
        let mut out = ObsEpoch::new(epoch.epoch(), epoch.flag());
        out.set_clock_offset_s(epoch.clock_offset_s());
        for so in epoch.iter() {
            let mut values = so.obs.to_vec();
            if so.sat == sat {
                for (v, code) in values.iter_mut().zip(&codes) {
                    let delta = match code.kind() {
                        ObsKind::Pseudorange => add_m,
                        ObsKind::Phase => add_m / wavelength_m(sat.system, code.band()),
                        _ => 0.0,
                    };
                    if let Some(x) = v.value.as_mut() {
                        *x += delta;
                    }
                }
            }
            out.push_sat(so.sat, &values);
        }
        writer.write_epoch(&out).expect("write epoch");
    }
    writer.finish().expect("finish");
}

#[test]
fn monitor_ramp_alarms_the_faulty_satellite_only() {
    let (sim, station) = simulate("ramp", "22");
    // The faulty satellite: the GPS satellite seen at every epoch with the smallest σ (the
    // highest), from a clean run.
    let clean = scratch("ramp-clean");
    monitor_sim(
        &sim.join("sim.obs.rnx"),
        &sim.join("sim.nav.rnx"),
        &station,
        &clean,
    );
    let clean_rows = read_residuals(&clean.join("residuals.csv"));
    let epochs = clean_rows
        .iter()
        .map(|r| r.time.as_str())
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    let mut per_sat: BTreeMap<&str, (usize, f64)> = BTreeMap::new();
    for r in clean_rows.iter().filter(|r| r.sat.starts_with('G')) {
        let e = per_sat.entry(r.sat.as_str()).or_default();
        e.0 += 1;
        e.1 += r.sigma_m;
    }
    let faulty = per_sat
        .iter()
        .filter(|(_, (n, _))| *n == epochs)
        .min_by(|a, b| (a.1 .1).total_cmp(&b.1 .1))
        .map(|(s, _)| (*s).to_string())
        .expect("a GPS satellite seen throughout");
    let sat = Sat::parse(&faulty).expect("satellite id");
    let ramped = sim.join("ramp.obs.rnx");
    inject_ramp(&sim.join("sim.obs.rnx"), &ramped, sat, |t| {
        RAMP_SLOPE_M_PER_S * (t - RAMP_START_S).max(0.0)
    });
    let out = scratch("ramp-out");
    let table = monitor_sim(&ramped, &sim.join("sim.nav.rnx"), &station, &out);
    println!("faulty satellite {faulty}\n{table}");
    let rows = read_residuals(&out.join("residuals.csv"));
    let t0 = Epoch::parse_iso8601(&rows[0].time, TimeSystem::Gpst).expect("time");
    let since = |r: &Row| {
        Epoch::parse_iso8601(&r.time, TimeSystem::Gpst)
            .expect("time")
            .seconds_since(t0)
    };
    let others: Vec<&Row> = rows.iter().filter(|r| r.alarm && r.sat != faulty).collect();
    assert!(
        others.is_empty(),
        "{} alarms on other satellites, first {:?}",
        others.len(),
        others.first()
    );
    let mine: Vec<&Row> = rows.iter().filter(|r| r.sat == faulty).collect();
    // Noise-free crossing: the first epoch where the ramp exceeds K·σ.
    let crossing = mine
        .iter()
        .find(|r| RAMP_SLOPE_M_PER_S * (since(r) - RAMP_START_S) > K_ALARM * r.sigma_m)
        .expect("the ramp reaches K·σ within the scenario");
    let t_cross = since(crossing);
    let allowance_s = RAMP_NOISE_SIGMAS * crossing.sigma_m / RAMP_SLOPE_M_PER_S;
    let first_alarm = mine
        .iter()
        .find(|r| r.alarm)
        .map(|r| since(r))
        .expect("the faulty satellite alarms");
    println!(
        "ramp from {RAMP_START_S} s at {RAMP_SLOPE_M_PER_S} m/s: reaches K·σ = {:.2} m at \
         {t_cross} s, first alarm at {first_alarm} s (allowance ±{allowance_s:.0} s)",
        K_ALARM * crossing.sigma_m
    );
    assert!(
        first_alarm <= t_cross + allowance_s,
        "alarm at {first_alarm} s, ramp at K·σ at {t_cross} s"
    );
    assert!(
        first_alarm >= t_cross - allowance_s,
        "alarm at {first_alarm} s before the ramp could explain it ({t_cross} s)"
    );
    // Once the ramp is far beyond K·σ, every epoch alarms.
    let late: Vec<&&Row> = mine
        .iter()
        .filter(|r| {
            RAMP_SLOPE_M_PER_S * (since(r) - RAMP_START_S)
                > (K_ALARM + 2.0 * RAMP_NOISE_SIGMAS) * r.sigma_m
        })
        .collect();
    assert!(!late.is_empty());
    assert!(late.iter().all(|r| r.alarm));
    let s = summary(&out);
    let far = s["summary"]["far_from_model"]
        .as_array()
        .expect("far_from_model");
    assert!(far.iter().any(|v| v.as_str() == Some(faulty.as_str())));
}

/// The per-satellite table of a real-data run, with the summary.
fn monitor_real(name: &str, obs: &str, nav: &str) -> (String, serde_json::Value, PathBuf) {
    let out = scratch(name);
    let plots = out.join("plots");
    let stdout = ok(&pvt_app(&[
        "monitor",
        "--obs",
        &rinex(obs),
        "--nav",
        &rinex(nav),
        "--truth-csv",
        &truth_csv(),
        "--out",
        &out.display().to_string(),
        "--plots",
        &plots.display().to_string(),
    ]));
    println!("{name}\n{stdout}");
    let s = summary(&out);
    (stdout, s, out)
}

fn constellation<'a>(s: &'a serde_json::Value, letter: &str) -> &'a serde_json::Value {
    s["summary"]["per_constellation"]
        .as_array()
        .expect("per_constellation")
        .iter()
        .find(|c| c["system"] == letter)
        .expect("constellation present")
}

fn sat_means_m(s: &serde_json::Value, letter: char) -> Vec<f64> {
    s["summary"]["per_satellite"]
        .as_array()
        .expect("per_satellite")
        .iter()
        .filter(|p| p["sat"].as_str().is_some_and(|n| n.starts_with(letter)))
        .map(|p| p["mean_m"].as_f64().expect("mean_m"))
        .collect()
}

#[test]
fn monitor_tlse_2024_shows_gps_biases_and_galileo_near_zero() {
    let (stdout, s, out) = monitor_real(
        "tlse",
        "TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz",
        "BRDC00IGS_R_20240010000_01D_MN.rnx.gz",
    );
    assert!(stdout.contains("mean_m"));
    let gps = sat_means_m(&s, 'G');
    let gal = sat_means_m(&s, 'E');
    assert!(gps.len() >= 8 && gal.len() >= 4, "{gps:?} {gal:?}");
    // The issue: GPS satellites carry constant biases of 1-2.5 m, Galileo stays near 0.3 m.
    let big = gps.iter().filter(|m| m.abs() > 1.0).count();
    assert!(big >= gps.len() / 2, "GPS means {gps:?}");
    assert!(gps.iter().all(|m| m.abs() < 3.0), "GPS means {gps:?}");
    assert!(gal.iter().all(|m| m.abs() < 0.6), "Galileo means {gal:?}");
    assert!(
        constellation(&s, "G")["rms_sat_mean_m"]
            .as_f64()
            .expect("rms")
            > 1.0
    );
    assert!(
        constellation(&s, "E")["rms_sat_mean_m"]
            .as_f64()
            .expect("rms")
            < 0.5
    );
    // Beyond the model's σ_SIS for GPS; consistent for Galileo.
    assert_eq!(constellation(&s, "G")["sat_means_far"], true);
    assert_eq!(constellation(&s, "E")["sat_means_far"], false);
    for letter in ["G", "E"] {
        let share = constellation(&s, letter)["share_above_5_33"]
            .as_f64()
            .expect("share");
        println!("TLSE {letter}: share of |r/σ| > 5.33 = {share}");
        assert!(share < 1e-3);
    }
    for f in [
        "histogram.svg",
        "skyplot.svg",
        "normalised_G_1.svg",
        "normalised_E_1.svg",
    ] {
        let len = std::fs::metadata(out.join("plots").join(f)).map_or(0, |m| m.len());
        assert!(len > 1000, "{f}: {len} bytes");
    }
}

#[test]
fn monitor_nist_2023_day() {
    let (stdout, s, out) = monitor_real(
        "nist",
        "NIST00USA_R_20230010000_01D_30S_MO.crx.gz",
        "BRDC00IGS_R_20230010000_01D_MN.rnx.gz",
    );
    let rows = read_residuals(&out.join("residuals.csv"));
    assert!(rows.len() > 40_000, "{} residuals", rows.len());
    let sats = s["summary"]["per_satellite"]
        .as_array()
        .expect("per_satellite");
    assert!(sats.len() >= 50, "{} satellites", sats.len());
    for p in sats {
        assert!(stdout.contains(p["sat"].as_str().expect("sat")));
    }
    for letter in ["G", "E"] {
        let c = constellation(&s, letter);
        let share = c["share_above_5_33"].as_f64().expect("share");
        println!("NIST {letter}: share of |r/σ| > 5.33 = {share}");
        assert!(share < 1e-3);
        // The elevation bins and filter-age classes are filled.
        assert!(c["count"].as_u64().expect("count") > 10_000);
    }
    let bins = s["summary"]["per_elevation_bin"].as_array().expect("bins");
    assert!(bins.len() >= 8);
    let total: u64 = bins
        .iter()
        .map(|b| b["count"].as_u64().expect("count"))
        .sum();
    assert_eq!(total as usize, rows.len());
}

#[test]
fn monitor_without_truth_exits_2_with_one_line() {
    let out = pvt_app(&[
        "monitor",
        "--obs",
        &rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--truth"), "{err}");
}

#[test]
fn monitor_missing_file_exits_2_with_one_line() {
    let out = pvt_app(&[
        "monitor",
        "--obs",
        "/nonexistent/monitor.obs",
        "--nav",
        &rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
        "--truth",
        "4627851.6,119640.4,4372993.8",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("/nonexistent/monitor.obs"), "{err}");
    let bad_k = pvt_app(&[
        "monitor",
        "--obs",
        &rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
        "--truth-csv",
        &truth_csv(),
        "--k-alarm",
        "-1",
    ]);
    assert_eq!(bad_k.status.code(), Some(2));
}
