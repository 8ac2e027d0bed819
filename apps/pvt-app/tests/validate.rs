//! `pvt-app validate` (issue 20): a table calibrated on the first half of the NIST day checked on
//! the second half (out of sample, the same receiver): no judged cell under-bounds, the JSON
//! cells carry the issue's fields with verdicts that follow from their ratios, the plots are
//! written; bad options exit 2 with one line.

use std::path::PathBuf;
use std::sync::OnceLock;

mod common;
use common::{pvt_app, rinex};

/// Issue 20's verdict limits.
const UNDER_BOUND: f64 = 1.15;
const OVER_BOUND: f64 = 0.80;
const NOON: &str = "2023-01-01T12:00:00";

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-validate-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn nist_obs() -> String {
    rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz")
}

fn nist_nav() -> String {
    rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz")
}

/// The table of the morning (T = 300 s).
fn morning_table() -> &'static PathBuf {
    static TABLE: OnceLock<PathBuf> = OnceLock::new();
    TABLE.get_or_init(|| {
        let path = scratch("morning").join("table.json");
        let o = pvt_app(&[
            "calibrate",
            "--obs",
            &nist_obs(),
            "--nav",
            &nist_nav(),
            "--smoothing-s",
            "300",
            "--to",
            NOON,
            "--out",
            path.to_str().expect("UTF-8 path"),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        path
    })
}

struct Afternoon {
    cells: serde_json::Value,
    stderr: String,
    dir: PathBuf,
}

fn afternoon() -> &'static Afternoon {
    static RUN: OnceLock<Afternoon> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = scratch("afternoon");
        let out = dir.join("cells.json");
        let o = pvt_app(&[
            "validate",
            "--calibration",
            morning_table().to_str().expect("UTF-8 path"),
            "--obs",
            &nist_obs(),
            "--nav",
            &nist_nav(),
            "--from",
            NOON,
            "--out",
            out.to_str().expect("UTF-8 path"),
            "--plots",
            dir.join("plots").to_str().expect("UTF-8 path"),
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "validate failed: {stderr}");
        let text = std::fs::read_to_string(&out).expect("cells written");
        Afternoon {
            cells: serde_json::from_str(&text).expect("valid JSON"),
            stderr,
            dir,
        }
    })
}

#[test]
fn issue_20_morning_table_does_not_under_bound_the_afternoon() {
    let a = afternoon();
    let cells = a.cells["cells"].as_array().expect("cells");
    let judged: Vec<&serde_json::Value> = cells.iter().filter(|c| c["judged"] == true).collect();
    for system in ["G", "E"] {
        let n = judged.iter().filter(|c| c["system"] == system).count();
        assert!(n >= 8, "{system}: {n} judged cells");
    }
    for c in &judged {
        let r = c["ratio"].as_f64().expect("a judged cell has a ratio");
        assert!(r <= UNDER_BOUND, "under-bound out of sample: {c}");
    }
    // Young filters (k = 1), the propagated model's point, are within the band out of sample.
    for c in judged.iter().filter(|c| c["age_class"] == "1") {
        let r = c["ratio"].as_f64().expect("ratio");
        assert!(r >= OVER_BOUND, "{c}");
    }
    assert_eq!(a.cells["pass"], true);
    assert!(a.stderr.contains("check: pass"), "{}", a.stderr);
}

/// The verdict a ratio must have (issue 20's asymmetric limits).
fn verdict_of(r: f64) -> &'static str {
    if r > UNDER_BOUND {
        "under-bound"
    } else if r < OVER_BOUND {
        "over-bound"
    } else {
        "ok"
    }
}

#[test]
fn issue_20_cells_carry_their_fields_and_verdicts_follow_from_ratios() {
    let a = afternoon();
    let v = &a.cells;
    let min_arcs = v["min_arcs"].as_u64().expect("min_arcs");
    let max_se = v["max_ratio_se"].as_f64().expect("max_ratio_se");
    let cells = v["cells"].as_array().expect("cells");
    assert!(!cells.is_empty());
    let (mut under, mut over) = (0, 0);
    for c in cells {
        for key in [
            "system",
            "signals",
            "elev_lo_deg",
            "elev_hi_deg",
            "age_class",
            "epochs",
            "arcs",
            "ratio",
            "judged",
            "verdict",
        ] {
            assert!(c.get(key).is_some(), "{key} missing in {c}");
        }
        let (lo, hi) = (
            c["elev_lo_deg"].as_f64().expect("lo"),
            c["elev_hi_deg"].as_f64().expect("hi"),
        );
        assert!(lo < hi && hi <= 90.0, "{c}");
        let Some(r) = c["ratio"].as_f64() else {
            assert_eq!(c["judged"], false);
            continue;
        };
        let want = verdict_of(r);
        assert_eq!(c["verdict"], want, "{c}");
        let arcs = c["arcs"].as_u64().expect("arcs");
        let se = c["ratio_se"].as_f64();
        let judgeable = arcs >= min_arcs && se.is_some_and(|s| s <= max_se);
        assert_eq!(c["judged"], judgeable, "{c}");
        if judgeable && want == "under-bound" {
            under += 1;
        }
        if judgeable && want == "over-bound" {
            over += 1;
            let inflation = c["pl_inflation"].as_f64().expect("cost of over-bounding");
            assert!((inflation * r - 1.0).abs() < 1e-9, "{c}");
        }
    }
    assert_eq!(v["under_bound_cells"], under);
    assert_eq!(v["over_bound_cells"], over);
    // The age classes, elevation bins pooled: judged by the same rule, for both models; at
    // least as many arcs as any of their cells.
    let classes = v["age_classes"].as_array().expect("age_classes");
    assert!(!classes.is_empty());
    let mut pooled_over = 0;
    for c in classes {
        for side in ["propagated", "direct"] {
            let p = &c[side];
            let Some(r) = p["ratio"].as_f64() else {
                continue;
            };
            let arcs = p["arcs"].as_u64().expect("arcs");
            let judged = arcs >= min_arcs && p["ratio_se"].as_f64().is_some_and(|s| s <= max_se);
            assert_eq!(p["judged"], judged, "{c}");
            let want = verdict_of(r);
            assert_eq!(p["verdict"], want, "{c}");
            if side == "propagated" && judged && want == "over-bound" {
                pooled_over += 1;
            }
            let most = cells
                .iter()
                .filter(|x| x["system"] == c["system"] && x["age_class"] == c["age_class"])
                .filter_map(|x| x["arcs"].as_u64())
                .max()
                .unwrap_or(0);
            assert!(arcs >= most, "{c}");
        }
    }
    assert_eq!(v["over_bound_age_classes"], pooled_over);
    // Every over-bound judged cell and age class is warned about on screen with its cost.
    assert_eq!(
        a.stderr.matches("over-bound, ratio").count(),
        over + pooled_over,
        "{}",
        a.stderr
    );
}

#[test]
fn issue_20_validate_plots_one_figure_per_model() {
    let a = afternoon();
    for stem in ["G_C1W-C2W_iono-free", "E_C1C-C5Q_iono-free"] {
        let p = a.dir.join("plots").join(format!("{stem}_check.svg"));
        let text = std::fs::read_to_string(&p).unwrap_or_else(|_| panic!("{}", p.display()));
        assert!(text.starts_with("<svg") && text.contains("</svg>"));
    }
}

fn one_line_error(args: &[&str], names: &str) {
    let o = pvt_app(args);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    assert!(
        e.starts_with("pvt-app: ") && e.contains(names),
        "{names}: {e}"
    );
}

#[test]
fn issue_20_bad_options_exit_2_with_one_line() {
    let table = morning_table().to_str().expect("UTF-8 path").to_string();
    let (obs, nav) = (nist_obs(), nist_nav());
    let not_table = scratch("bad").join("cells.json");
    std::fs::write(&not_table, "{\"cells\": []}\n").expect("written");
    let not_table = not_table.to_str().expect("UTF-8 path").to_string();
    let base = ["validate", "--obs", &obs, "--nav", &nav];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter().chain(extra).map(|s| s.to_string()).collect()
    };
    for (extra, names) in [
        (
            vec!["--calibration", "/nonexistent/table.json"],
            "/nonexistent/table.json",
        ),
        (
            vec!["--calibration", &table, "--min-arcs", "1"],
            "--min-arcs",
        ),
        (vec!["--calibration", &table, "--from", "noon"], "--from"),
        (
            vec!["--calibration", &table, "--from", NOON, "--to", NOON],
            "--to",
        ),
        (
            vec!["--calibration", &table, "--propagator", "fast"],
            "--propagator",
        ),
        (
            vec!["--calibration", &table, "--sigma-phase-m", "2"],
            "--sigma-phase-m",
        ),
        (vec!["--calibration", &table, "--bin-deg", "0"], "--bin-deg"),
        (vec!["--calibration", &not_table], "not a calibration table"),
    ] {
        let args = with(&extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        one_line_error(&args, names);
    }
}
