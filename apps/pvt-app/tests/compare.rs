//! `pvt-app compare` end to end: the command of docs/benchmark.md runs, writes report.md,
//! report.json (every key of issue 7) and the plots; and on real data the propagated weighting
//! uses more lines of sight, is at least as available and has no misleading epoch.

use std::path::PathBuf;
use std::process::Command;

const MODE_KEYS: [&str; 13] = [
    "epochs",
    "solved",
    "h_rms_m",
    "v_rms_m",
    "h95_m",
    "v95_m",
    "hpl_mean_m",
    "vpl_mean_m",
    "availability",
    "misleading_h",
    "misleading_v",
    "sats_mean",
    "availability_curve",
];

fn data() -> PathBuf {
    std::env::var_os("PVT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

fn compare(obs: &str, nav: &str, name: &str) -> serde_json::Value {
    let d = data();
    let out = std::env::temp_dir().join(format!("pvt-compare-{name}-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_pvt-app"))
        .args(["compare", "--obs"])
        .arg(d.join("rinex").join(obs))
        .arg("--nav")
        .arg(d.join("rinex").join(nav))
        .arg("--truth-csv")
        .arg(d.join("truth/station_coordinates_at_obs_epoch.csv"))
        .args(["--alert-limits", "40,50", "--out"])
        .arg(&out)
        .output()
        .expect("pvt-app runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "report.md",
        "stanford_h_propagated.svg",
        "stanford_v_elevation.svg",
        "pl_time.svg",
        "los_time.svg",
        "sigma_rising_setting.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} written");
    }
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("report.json")).expect("report.json"),
    )
    .expect("JSON");
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    check_comparatives(&md);
    assert!(
        md.contains("## Restarted-filter check per filter age, both models"),
        "{md}"
    );
    let _ = std::fs::remove_dir_all(&out);
    json
}

/// Issue 20: a comparative never joins two numbers that print the same ("worse on mean HPL
/// (3.11 m against 3.11 m)"), and better/worse follows the order of the numbers.
fn check_comparatives(md: &str) {
    let mut rest = md;
    let mut seen = 0;
    while let Some(at) = rest.find(" against ") {
        let before = &rest[..at];
        let after = &rest[at + " against ".len()..];
        rest = after;
        let Some(open) = before.rfind('(') else {
            continue;
        };
        let a = before[open + 1..].trim_end_matches(" m");
        let b = after.split(" m)").next().unwrap_or_default();
        let (Ok(x), Ok(y)) = (a.parse::<f64>(), b.parse::<f64>()) else {
            continue;
        };
        seen += 1;
        assert_ne!(a, b, "equal numbers compared: {}", &before[open..]);
        let word = &before[..open];
        if word.ends_with("a better H95 ")
            || word.ends_with("a better V95 ")
            || word.ends_with("a better mean HPL ")
            || word.ends_with("a better mean VPL ")
        {
            assert!(x < y, "'better' with {x} against {y}");
        }
        if word.ends_with("a worse H95 ")
            || word.ends_with("a worse V95 ")
            || word.ends_with("a worse mean HPL ")
            || word.ends_with("a worse mean VPL ")
        {
            assert!(x > y, "'worse' with {x} against {y}");
        }
    }
    assert!(
        md.contains("**Stanford counts**") && md.contains("**Availability where both can solve.**"),
        "{md}"
    );
    let _ = seen;
}

fn check_keys_and_claims(json: &serde_json::Value) {
    for mode in ["propagated", "elevation", "equal"] {
        let m = &json["modes"][mode];
        for k in MODE_KEYS {
            assert!(!m[k].is_null(), "modes.{mode}.{k} present");
        }
        let curve = m["availability_curve"].as_array().expect("curve");
        assert_eq!(curve.len(), 46, "VAL 5..=50 m");
    }
    let p = &json["modes"]["propagated"];
    let e = &json["modes"]["elevation"];
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().expect("number");
    assert!(
        f(p, "sats_mean") > f(e, "sats_mean"),
        "propagated uses more lines of sight"
    );
    assert!(
        f(p, "availability") >= f(e, "availability"),
        "HAL 40 / VAL 50"
    );
    assert!(
        f(p, "availability_val35") >= f(e, "availability_val35"),
        "HAL 40 / VAL 35"
    );
    assert_eq!(f(p, "misleading_h") + f(p, "misleading_v"), 0.0);
    // Issue 20: the Stanford counts partition the epochs at both stressing limits, per axis.
    for mode in ["propagated", "elevation", "equal"] {
        let m = &json["modes"][mode];
        let epochs = m["epochs"].as_u64().expect("epochs");
        let st = m["stanford"].as_array().expect("stanford counts");
        assert_eq!(st.len(), 2);
        for c in st {
            for axis in ["h", "v"] {
                let sum: u64 = c[axis]
                    .as_array()
                    .expect("counts")
                    .iter()
                    .map(|x| x.as_u64().expect("count"))
                    .sum();
                assert_eq!(sum, epochs, "{mode} {c}");
            }
        }
        let left_out = m["epochs_not_common"].as_u64().expect("left out");
        assert!(
            left_out >= epochs - m["solved"].as_u64().expect("solved"),
            "{mode}"
        );
        let n = &m["normalised_error"];
        assert!(n["v_rms"].as_f64().is_some_and(|v| v > 0.0), "{mode}: {n}");
    }
}

#[test]
fn issue_7_compare_on_tlse_2024() {
    let json = compare(
        "TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz",
        "BRDC00IGS_R_20240010000_01D_MN.rnx.gz",
        "tlse",
    );
    check_keys_and_claims(&json);
    // 15 min: no arc reaches the check's 900 s.
    assert_eq!(json["restarted_by_age"], serde_json::json!([]), "{json}");
}

#[test]
fn issue_7_compare_on_nist_2023() {
    let json = compare(
        "NIST00USA_R_20230010000_01D_30S_MO.crx.gz",
        "BRDC00IGS_R_20230010000_01D_MN.rnx.gz",
        "nist",
    );
    check_keys_and_claims(&json);
    check_restarted_by_age(&json);
}

/// Issue 20, scope item 5: the restarted-filter ratio per filter age for both models on real
/// data. Each row's judged flag and verdict follow its numbers (≥ 20 arcs, standard error ≤
/// 0.075; ok within [0.80, 1.15]); on GPS at NIST the elevation-only σ under-bounds the
/// youngest filters where the propagated one does not (ALGORITHM.md §4: the direct table
/// under-predicts k = 1 by 1.4-3.5×).
fn check_restarted_by_age(json: &serde_json::Value) {
    let rows = json["restarted_by_age"]
        .as_array()
        .expect("restarted_by_age");
    for model in ["G C1W+C2W", "E C1C+C5Q"] {
        let n = rows
            .iter()
            .filter(|r| r["model"].as_str().is_some_and(|m| m.starts_with(model)))
            .count();
        assert_eq!(n, 4, "{model}: four age classes in {rows:?}");
    }
    for r in rows {
        for side in ["propagated", "elevation"] {
            let a = &r[side];
            let (Some(ratio), Some(se)) = (a["ratio"].as_f64(), a["ratio_se"].as_f64()) else {
                continue;
            };
            let judged = a["arcs"].as_u64().expect("arcs") >= 20 && se <= 0.075;
            assert_eq!(a["judged"].as_bool(), Some(judged), "{r}");
            let verdict = if ratio > 1.15 {
                "under-bound"
            } else if ratio < 0.80 {
                "over-bound"
            } else {
                "ok"
            };
            assert_eq!(a["verdict"].as_str(), Some(verdict), "{r}");
        }
    }
    let g1 = rows
        .iter()
        .find(|r| {
            r["model"]
                .as_str()
                .is_some_and(|m| m.starts_with("G C1W+C2W"))
                && r["age_class"] == "1"
        })
        .expect("G k = 1");
    assert_eq!(g1["elevation"]["verdict"], "under-bound", "{g1}");
    assert_eq!(g1["elevation"]["judged"], true, "{g1}");
    assert_ne!(g1["propagated"]["verdict"], "under-bound", "{g1}");
    let (p, e) = (
        g1["propagated"]["ratio"].as_f64().expect("ratio"),
        g1["elevation"]["ratio"].as_f64().expect("ratio"),
    );
    assert!(
        e > 1.4 * p,
        "k = 1: elevation-only {e} against propagated {p}"
    );
}

/// The simulated scenario of docs/benchmark.md (12 h at 1 Hz, seed 1, built-in table as the
/// true model): the claims above, and the normalised smoothed-range error — propagated σ
/// honest (RMS of error/σ within 0.9-1.1) in every elevation bin and filter age, the
/// elevation-only σ under-bounding young filters.
#[test]
fn issue_7_compare_on_the_simulated_scenario() {
    let dir = std::env::temp_dir().join(format!("pvt-compare-sim-{}", std::process::id()));
    let station = "4627851.6,119640.4,4372993.8";
    let o = Command::new(env!("CARGO_BIN_EXE_pvt-app"))
        .args([
            "simulate",
            "--seed",
            "1",
            "--duration-s",
            "43200",
            "--interval-s",
            "1",
            "--station",
            station,
            "--out",
        ])
        .arg(&dir)
        .output()
        .expect("pvt-app runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = dir.join("report");
    let o = Command::new(env!("CARGO_BIN_EXE_pvt-app"))
        .arg("compare")
        .arg("--obs")
        .arg(dir.join("sim.obs.rnx"))
        .arg("--nav")
        .arg(dir.join("sim.nav.rnx"))
        .args([
            "--truth",
            station,
            "--sis-sigma",
            "G=0,E=0",
            "--tropo-zenith-sigma-m",
            "0",
            "--truth-errors",
        ])
        .arg(dir.join("truth_errors.csv"))
        .arg("--out")
        .arg(&report)
        .output()
        .expect("pvt-app runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(report.join("report.json")).expect("report.json"),
    )
    .expect("JSON");
    let _ = std::fs::remove_dir_all(&dir);
    check_keys_and_claims(&json);
    let cells = json["normalised_smoothed_error"]
        .as_array()
        .expect("normalised table");
    assert!(cells.len() >= 25, "5 age classes in every populated bin");
    for c in cells {
        let (p, e) = (
            c["propagated"].as_f64().expect("number"),
            c["elevation"].as_f64().expect("number"),
        );
        assert!((0.9..=1.1).contains(&p), "propagated σ honest: {c}");
        if c["age"] == "k=1" {
            assert!(e > 1.3, "elevation-only σ under-bounds new filters: {c}");
        }
    }
}
