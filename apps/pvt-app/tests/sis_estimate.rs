//! Issue 20, scope item 4: `solve --estimate-sis`, the variance-component estimate of σ_SIS
//! from post-fit residuals (docs/algorithms/sis-vce.md), through the binary. Validated on
//! simulated data with a known σ_SIS (`simulate --sis-sigma`): over seeds the 95 % interval
//! covers the truth and the estimates are unbiased; without SIS error it finds none.

use std::path::{Path, PathBuf};

mod common;
use common::pvt_app;

const SEEDS: u64 = 20;
/// The simulated σ_SIS (m).
const TRUE_G_M: f64 = 0.8;
const TRUE_E_M: f64 = 0.3;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-sis-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Simulates 4 h at 10 s and solves with `--estimate-sis MODE`; the JSON estimate. The
/// simulated troposphere is removed exactly, so its residual σ is 0 (the fixed part of the
/// variance must be the true one for an unbiased σ_SIS).
fn estimate(dir: &Path, seed: u64, sis: Option<&str>, mode: &str) -> serde_json::Value {
    let sim = dir.join(format!("sim{seed}"));
    let seed_text = seed.to_string();
    let mut args = vec![
        "simulate",
        "--out",
        sim.to_str().expect("utf-8"),
        "--seed",
        &seed_text,
        "--duration-s",
        "14400",
        "--interval-s",
        "10",
    ];
    if let Some(s) = sis {
        args.extend(["--sis-sigma", s]);
    }
    let out = pvt_app(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = sim.join("sis.json");
    let out = pvt_app(&[
        "solve",
        "--obs",
        sim.join("sim.obs.rnx").to_str().expect("utf-8"),
        "--nav",
        sim.join("sim.nav.rnx").to_str().expect("utf-8"),
        "--out",
        sim.join("sol.csv").to_str().expect("utf-8"),
        "--tropo-zenith-sigma-m",
        "0",
        "--estimate-sis",
        mode,
        "--sis-out",
        json.to_str().expect("utf-8"),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("σ_SIS estimate"), "{stderr}");
    let text = std::fs::read_to_string(&json).expect("sis json");
    let _ = std::fs::remove_dir_all(&sim);
    serde_json::from_str(&text).expect("json")
}

fn group<'a>(v: &'a serde_json::Value, key: &str, name: &str) -> &'a serde_json::Value {
    v[key]["groups"]
        .as_array()
        .expect("groups")
        .iter()
        .find(|g| g["group"] == name)
        .unwrap_or_else(|| panic!("group {name} in {v}"))
}

fn f(v: &serde_json::Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"))
}

#[test]
fn issue_20_estimate_sis_recovers_a_known_sis_sigma_within_its_interval() {
    let dir = scratch("known");
    let (mut covered, mut total) = (0, 0);
    let mut theta: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for seed in 1..=SEEDS {
        let v = estimate(&dir, seed, Some("G=0.8,E=0.3"), "report");
        for (k, (name, truth)) in [("G", TRUE_G_M), ("E", TRUE_E_M)].into_iter().enumerate() {
            let g = group(&v, "estimate", name);
            assert_eq!(g["status"], "estimated", "{g}");
            // Satellites are the independent units: 12 per constellation in 4 h.
            assert!(g["satellites"].as_u64().expect("satellites") >= 8, "{g}");
            let (lo, hi) = (f(g, "sigma_lo_m"), f(g, "sigma_hi_m"));
            assert!(lo <= f(g, "sigma_m") && f(g, "sigma_m") <= hi, "{g}");
            total += 1;
            if (lo..=hi).contains(&truth) {
                covered += 1;
            }
            theta[k].push(f(g, "variance_m2"));
        }
    }
    eprintln!("95 % intervals covering the simulated σ_SIS: {covered} of {total}");
    // 95 % intervals: at least 85 % of 40 (binomial: 34 or more with probability > 0.99).
    assert!(
        covered as f64 >= 0.85 * total as f64,
        "{covered} of {total}"
    );
    // Unbiased: the mean θ over the seeds within 3 standard errors of σ².
    for (k, truth) in [TRUE_G_M, TRUE_E_M].into_iter().enumerate() {
        let n = theta[k].len() as f64;
        let mean = theta[k].iter().sum::<f64>() / n;
        let sd = (theta[k].iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        eprintln!(
            "θ mean {mean:.4} m² (sd {sd:.4}) against σ² {:.4}",
            truth * truth
        );
        assert!(
            (mean - truth * truth).abs() <= 3.0 * sd / n.sqrt(),
            "mean θ {mean} against {}",
            truth * truth
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_20_estimate_sis_finds_no_sis_error_where_there_is_none_and_apply_reweights() {
    let dir = scratch("none");
    let v = estimate(&dir, 5, None, "apply");
    for name in ["G", "E"] {
        let first = group(&v, "first_pass", name);
        // No SIS error: the interval reaches (near) zero and lies below the table's σ.
        assert!(f(first, "sigma_lo_m") < 0.05, "{first}");
        assert!(
            f(first, "sigma_hi_m") < f(first, "table_sigma_m"),
            "{first}"
        );
        // Applied: the upper bound of the interval.
        assert_eq!(
            f(first, "applied_sigma_m"),
            f(first, "sigma_hi_m"),
            "{first}"
        );
        // The second pass was weighted with it.
        let second = group(&v, "second_pass", name);
        assert_eq!(
            f(second, "table_sigma_m"),
            f(first, "sigma_hi_m"),
            "{second}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_20_estimate_sis_refuses_what_it_cannot_estimate() {
    let dir = scratch("refuse");
    let out = pvt_app(&[
        "simulate",
        "--out",
        dir.to_str().expect("utf-8"),
        "--duration-s",
        "60",
        "--sis-sigma",
        "R=1",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--sis-sigma") && err.lines().count() <= 2,
        "{err}"
    );
    let out = pvt_app(&[
        "simulate",
        "--out",
        dir.to_str().expect("utf-8"),
        "--duration-s",
        "600",
    ]);
    assert!(out.status.success());
    let obs = dir.join("sim.obs.rnx");
    let nav = dir.join("sim.nav.rnx");
    for (extra, word) in [
        (vec!["--weighting", "elevation"], "--weighting propagated"),
        (vec!["--out-dir", "x"], "--out-dir"),
    ] {
        let mut args = vec![
            "solve",
            "--obs",
            obs.to_str().expect("utf-8"),
            "--nav",
            nav.to_str().expect("utf-8"),
            "--estimate-sis",
            "report",
        ];
        args.extend(extra);
        let out = pvt_app(&args);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--estimate-sis") && err.contains(word),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
