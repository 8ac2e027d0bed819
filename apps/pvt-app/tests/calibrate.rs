//! `pvt-app calibrate` end to end on the NIST day (issue 5 acceptance): the table fills every
//! bin with data and σ falls with elevation; `--check` finds no judged cell where the propagated
//! model under-bounds (> 1.15) and young filters within [0.80, 1.15], while the direct
//! calibration under-predicts young filters; a table scaled down fails with exit 1; the table
//! loads into `solve`; bad input exits 2.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

mod common;
use common::{pvt_app, rinex};

/// Issue 20: empirical / propagated σ above this under-bounds (a failure), below the other
/// over-bounds (a warning).
const UNDER_BOUND: f64 = 1.15;
const OVER_BOUND: f64 = 0.80;
/// Issue 20: a judged cell has at least this many arcs.
const MIN_ARCS: u64 = 20;
/// Bins with at least this many samples are expected to be filled.
const MIN_EPOCHS: u64 = 2000;
/// Issue 5: σ_total of the lowest bin ≥ this × the highest.
const LOW_OVER_HIGH: f64 = 1.5;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-calibrate-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).expect("output written");
    serde_json::from_str(&text).expect("valid JSON")
}

/// One calibration of the NIST day with `--check` (T = 300 s) and plots, shared by the tests.
struct Nist {
    dir: PathBuf,
    table: serde_json::Value,
    check: serde_json::Value,
    stderr: String,
}

fn nist() -> &'static Nist {
    static RUN: OnceLock<Nist> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = scratch("nist");
        let out = dir.join("table.json");
        let check = dir.join("check.json");
        let plots = dir.join("plots");
        let o = pvt_app(&[
            "calibrate",
            "--obs",
            &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
            "--nav",
            &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
            "--systems",
            "G,E",
            "--bin-deg",
            "5",
            "--elevation-mask-deg",
            "5",
            "--smoothing-s",
            "300",
            "--out",
            out.to_str().expect("UTF-8 path"),
            "--check",
            "--check-out",
            check.to_str().expect("UTF-8 path"),
            "--plots",
            plots.to_str().expect("UTF-8 path"),
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "calibrate failed: {stderr}");
        Nist {
            table: read_json(&out),
            check: read_json(&check),
            dir,
            stderr,
        }
    })
}

fn f(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

fn model<'a>(v: &'a serde_json::Value, system: &str) -> &'a serde_json::Value {
    v["models"]
        .as_array()
        .expect("models")
        .iter()
        .find(|m| m["system"] == system)
        .unwrap_or_else(|| panic!("no {system} model"))
}

#[test]
fn nist_table_fills_the_bins_and_sigma_falls_with_elevation() {
    let n = nist();
    let t = &n.table;
    assert_eq!(t["format"], "pvt-calibration/1");
    assert_eq!(f(t, "smoothing_s"), 300.0);
    assert_eq!(f(t, "interval_s"), 30.0);
    for (system, signals) in [("G", "C1W+C2W"), ("E", "C1C+C5Q")] {
        let m = model(t, system);
        assert_eq!(m["signals"], signals);
        assert_eq!(m["combination"], "iono-free");
        let bins = m["bins"].as_array().expect("bins");
        // 5° bins from 5°: centres 7.5, 12.5, ... without a hole up to the last filled one.
        for (i, b) in bins.iter().enumerate() {
            assert_eq!(
                f(b, "elevation_deg"),
                7.5 + 5.0 * i as f64,
                "{system} bin {i}"
            );
        }
        let big: Vec<&serde_json::Value> = bins
            .iter()
            .filter(|b| f(b, "n_samples") >= MIN_EPOCHS as f64)
            .collect();
        assert!(
            big.len() >= 4,
            "{system}: only {} bins ≥ 2000 samples",
            big.len()
        );
        for b in &big {
            for key in [
                "sigma_total_m",
                "sigma_wn_m",
                "sigma_gm_m",
                "tau_s",
                "sigma_nf_m",
                "sigma_smoothed_m",
                "mean_cmc_m",
                "mean_removal_bias_m2",
            ] {
                let v = f(b, key);
                assert!(v.is_finite() && v >= -1.0, "{system} {key} = {v}");
            }
            assert!(f(b, "tau_s") > 0.0);
            assert!(b["acf"].as_array().is_some_and(|a| a.len() >= 5));
            assert!(b["first_guess"].is_object());
        }
        let low = f(&bins[0], "sigma_total_m");
        let high = f(bins.last().expect("a bin"), "sigma_total_m");
        assert!(
            low >= LOW_OVER_HIGH * high,
            "{system}: σ_total {low} at the lowest bin vs {high} at the highest"
        );
        // σ_smoothed < σ_total everywhere: the filter removes noise.
        for b in bins {
            assert!(f(b, "sigma_smoothed_m") < f(b, "sigma_total_m"));
        }
    }
    assert!(
        n.stderr.contains("sigma_total_m"),
        "table printed: {}",
        n.stderr
    );
}

/// The judged cells of one system in a check's JSON: (bin lower edge, class, ratio, direct).
fn judged(check: &serde_json::Value, system: &str) -> Vec<(f64, String, f64, Option<f64>)> {
    let mut out = Vec::new();
    for c in check["cells"].as_array().expect("cells") {
        if c["system"] != system || c["judged"] != true {
            continue;
        }
        assert!(c["arcs"].as_u64().expect("arcs") >= MIN_ARCS, "{c}");
        out.push((
            f(c, "elev_lo_deg"),
            c["age_class"].as_str().expect("class").to_string(),
            f(c, "ratio"),
            c["direct_ratio"].as_f64(),
        ));
    }
    out
}

#[test]
fn nist_check_propagated_model_never_under_bounds_direct_under_predicts_young_filters() {
    let n = nist();
    let c = &n.check;
    assert_eq!(f(c, "smoothing_s"), 300.0);
    assert_eq!(c["max_epochs"], 60);
    assert_eq!(f(c, "under_bound_above"), UNDER_BOUND);
    assert_eq!(f(c, "over_bound_below"), OVER_BOUND);
    for system in ["G", "E"] {
        let prop = judged(c, system);
        assert!(prop.len() >= 4 * 4, "{system}: {} judged cells", prop.len());
        // Issue 20: under-bounding (> 1.15) is a failure in any judged cell.
        for (e, class, r, _) in &prop {
            assert!(
                *r <= UNDER_BOUND,
                "{system} {e}° k={class}: propagated ratio {r}"
            );
        }
        // The young filters, where the propagated model matters, are within the band.
        for (e, class, r, d) in prop.iter().filter(|p| p.1 == "1" || p.1 == "2-4") {
            assert!(
                *r >= OVER_BOUND,
                "{system} {e}° k={class}: propagated ratio {r}"
            );
            if class == "1" {
                let d = d.expect("direct ratio");
                assert!(d > UNDER_BOUND, "{system} {e}°: direct ratio at k=1 {d}");
            }
        }
    }
    assert_eq!(c["pass"], true);
    assert_eq!(c["under_bound_cells"], 0);
    assert!(n.stderr.contains("check: pass"), "{}", n.stderr);
}

#[test]
fn issue_20_calibrate_check_fails_with_exit_1_when_the_model_under_bounds() {
    // The NIST table with every σ scaled by 0.7, on its own data: `validate` (the code of
    // --check) must find under-bounding cells and exit 1, after writing its cells.
    let n = nist();
    let dir = scratch("scaled");
    let mut table = n.table.clone();
    for m in table["models"].as_array_mut().expect("models") {
        for b in m["bins"].as_array_mut().expect("bins") {
            for key in ["sigma_wn_m", "sigma_gm_m", "sigma_nf_m", "sigma_smoothed_m"] {
                if let Some(v) = b[key].as_f64() {
                    b[key] = serde_json::json!(v * 0.7);
                }
            }
        }
    }
    let path = dir.join("small.json");
    std::fs::write(&path, table.to_string()).expect("table written");
    let out = dir.join("cells.json");
    let o = pvt_app(&[
        "validate",
        "--calibration",
        path.to_str().expect("UTF-8 path"),
        "--obs",
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("check: FAIL") && stderr.contains("under-bound"),
        "{stderr}"
    );
    let v = read_json(&out);
    assert_eq!(v["pass"], false);
    let under = v["cells"]
        .as_array()
        .expect("cells")
        .iter()
        .filter(|c| c["judged"] == true && c["verdict"] == "under-bound")
        .count();
    assert!(under > 0 && v["under_bound_cells"] == under, "{under}");
}

#[test]
fn nist_plots_are_written() {
    let n = nist();
    for stem in ["G_C1W-C2W_iono-free", "E_C1C-C5Q_iono-free"] {
        for kind in ["acf", "first_guess", "sigma", "tau", "mean_cmc", "check"] {
            let p = n.dir.join("plots").join(format!("{stem}_{kind}.svg"));
            let text = std::fs::read_to_string(&p).unwrap_or_else(|_| panic!("{}", p.display()));
            assert!(
                text.starts_with("<svg") && text.contains("</svg>"),
                "{}",
                p.display()
            );
        }
    }
}

#[test]
fn table_loads_into_solve_on_tlse() {
    let n = nist();
    let table = n.dir.join("table.json");
    let out = scratch("solve").join("tlse.csv");
    let o = pvt_app(&[
        "solve",
        "--obs",
        &rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
        "--calibration",
        table.to_str().expect("UTF-8 path"),
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "solve with the table: {stderr}");
    let csv = std::fs::read_to_string(&out).expect("solve output");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 900);
    let ok = rows.iter().filter(|r| r.contains(",ok,")).count();
    assert!(ok >= 850, "{ok} of 900 epochs solved");
}

fn one_line_error(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    assert!(e.starts_with("pvt-app: "), "{e}");
    e
}

#[test]
fn bad_observation_path_exits_2_with_one_line() {
    let dir = scratch("bad");
    let out = dir.join("table.json");
    let o = pvt_app(&[
        "calibrate",
        "--obs",
        "/nonexistent/NIST.crx.gz",
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    let e = one_line_error(&o);
    assert!(e.contains("/nonexistent/NIST.crx.gz"), "{e}");
    assert!(!out.exists(), "no table on failure");
}

#[test]
fn bad_navigation_path_and_bad_numbers_exit_2() {
    let dir = scratch("badnav");
    let out = dir.join("table.json");
    let o = pvt_app(&[
        "calibrate",
        "--obs",
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        "--nav",
        "/nonexistent/brdc.rnx",
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    assert!(one_line_error(&o).contains("/nonexistent/brdc.rnx"));
    let o = pvt_app(&[
        "calibrate",
        "--obs",
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--bin-deg",
        "0",
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    assert!(one_line_error(&o).contains("--bin-deg"));
    assert!(!out.exists());
}

#[test]
fn files_at_different_intervals_are_refused() {
    let dir = scratch("mixed");
    let out = dir.join("table.json");
    let o = pvt_app(&[
        "calibrate",
        "--obs",
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        &rinex("TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    let last = e.trim_end().lines().last().unwrap_or_default();
    assert!(last.contains("interval") && last.contains("30"), "{e}");
    assert!(!out.exists());
}

#[test]
fn the_same_day_twice_pools_into_the_same_model_with_double_counts() {
    let n = nist();
    let dir = scratch("twice");
    let out = dir.join("table.json");
    let day = rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz");
    let o = pvt_app(&[
        "calibrate",
        "--obs",
        &day,
        "--obs",
        &day,
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--smoothing-s",
        "300",
        "--out",
        out.to_str().expect("UTF-8 path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let twice = read_json(&out);
    // Sums doubled: every count doubles, every estimate stays (up to summation order).
    const SAME: f64 = 1e-6;
    for system in ["G", "E"] {
        let (a, b) = (model(&n.table, system), model(&twice, system));
        let (a, b) = (
            a["bins"].as_array().expect("bins"),
            b["bins"].as_array().expect("bins"),
        );
        // The top bin may pass the 200-sample minimum only with both copies.
        assert!(b.len() == a.len() || b.len() == a.len() + 1);
        for (x, y) in a.iter().zip(b) {
            assert_eq!(f(x, "elevation_deg"), f(y, "elevation_deg"));
            for key in ["n_samples", "n_arcs", "n_smoothed"] {
                assert_eq!(2.0 * f(x, key), f(y, key), "{system} {key}");
            }
            for key in ["sigma_total_m", "sigma_gm_m", "tau_s", "sigma_smoothed_m"] {
                let (p, q) = (f(x, key), f(y, key));
                assert!(
                    (p - q).abs() <= SAME * p.abs().max(1.0),
                    "{system} {key}: {p} vs {q}"
                );
            }
        }
    }
}

/// ZIMM with `--check`, `--check-out` and `extra` options: (table, check).
fn zimm(name: &str, extra: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let dir = scratch(name);
    let (table, check) = (dir.join("zimm.json"), dir.join("check.json"));
    let mut args = vec![
        "calibrate".to_string(),
        "--obs".into(),
        rinex("zimm0010.21o"),
        "--nav".into(),
        rinex("cbw10010.21n.gz"),
        "--systems".into(),
        "G".into(),
        "--smoothing-s".into(),
        "300".into(),
        "--check".into(),
        "--out".into(),
        table.display().to_string(),
        "--check-out".into(),
        check.display().to_string(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = pvt_app(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = (read_json(&table), read_json(&check));
    let _ = std::fs::remove_dir_all(&dir);
    out
}

/// Issue 20, ZIMM's converged cells (docs/calibration.md): with the default τ bound (10⁴ s)
/// its lowest bins end on the bound and their converged filters over-bound at 0.50-0.53;
/// `--max-tau-s 1000` (about the shortest arc used) lifts every judged k > 10 cell below 20° by
/// more than 0.1 and leaves no cell under-bound; a bound ≤ 1 s is refused.
#[test]
fn issue_20_zimm_tau_bound_lifts_the_converged_cells() {
    let worst_converged = |check: &serde_json::Value| -> Vec<(f64, f64)> {
        check["cells"]
            .as_array()
            .expect("cells")
            .iter()
            .filter(|c| c["judged"] == true && c["age_class"] == ">10")
            .filter(|c| f(c, "elev_hi_deg") <= 20.0)
            .map(|c| (f(c, "elev_lo_deg"), f(c, "ratio")))
            .collect()
    };
    let (table, check) = zimm("zimm-default", &[]);
    let bins = model(&table, "G")["bins"].as_array().expect("bins");
    assert!(
        bins.iter()
            .any(|b| f(b, "elevation_deg") < 15.0 && (f(b, "tau_s") - 1e4).abs() < 1.0),
        "a low bin on the 10⁴ s bound"
    );
    let (table_t, check_t) = zimm("zimm-tau", &["--max-tau-s", "1000"]);
    let bins = model(&table_t, "G")["bins"].as_array().expect("bins");
    assert!(bins.iter().all(|b| f(b, "tau_s") <= 1000.0 + 1e-6));
    let (before, after) = (worst_converged(&check), worst_converged(&check_t));
    assert!(
        !before.is_empty() && before.len() == after.len(),
        "{before:?} {after:?}"
    );
    for ((lo, b), (lo_t, a)) in before.iter().zip(&after) {
        assert_eq!(lo, lo_t);
        assert!(a > &(b + 0.1), "{lo}°: {b} → {a}");
    }
    for c in [&check, &check_t] {
        assert_eq!(c["under_bound_cells"], 0, "{c}");
    }
    let o = pvt_app(&[
        "calibrate",
        "--obs",
        &rinex("zimm0010.21o"),
        "--nav",
        &rinex("cbw10010.21n.gz"),
        "--out",
        "/tmp/never.json",
        "--max-tau-s",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--max-tau-s") && e.lines().count() == 1, "{e}");
}
