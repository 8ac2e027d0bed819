//! `pvt-app solve` end to end on the shared real data, against the RTKLIB 2.5.1 reference
//! solutions of ../shared/data/reference (same files, GPS + Galileo iono-free; figures in
//! ../shared/data/README.md) and the truth coordinates of ../shared/data/truth.

use std::process::Output;

mod common;
use common::{pvt_app, rinex, truth_csv};

/// RTKLIB on TLSE 2024-001 1 Hz, GPS + Galileo iono-free: H95, V95 (m).
const RTKLIB_TLSE_IF_95_M: (f64, f64) = (1.01, 3.12);
/// RTKLIB on NIST 2023-001, GPS + Galileo iono-free: H95, V95 (m).
const RTKLIB_NIST_IF_95_M: (f64, f64) = (1.44, 2.84);
/// RTKLIB on NIST 2023-001, GPS L1 with Klobuchar: H95, V95 (m).
const RTKLIB_NIST_L1_95_M: (f64, f64) = (2.15, 5.53);
/// RTKLIB on TLSE 2024-001, GPS L1 with Klobuchar, its 15° mask: H95, V95 (m).
const RTKLIB_TLSE_L1_95_M: (f64, f64) = (1.02, 2.64);

/// Rows of a solve CSV as (column name → text) lookups.
struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn parse(out: &Output) -> Csv {
        assert!(
            out.status.success(),
            "solve failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout.clone()).expect("UTF-8 CSV");
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .expect("header")
            .split(',')
            .map(String::from)
            .collect();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        for r in &rows {
            assert_eq!(r.len(), header.len(), "every row has every column");
        }
        Csv { header, rows }
    }
    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }
    fn values(&self, name: &str) -> Vec<Option<f64>> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c].parse::<f64>().ok()).collect()
    }
    fn statuses(&self) -> Vec<String> {
        let c = self.col("status");
        self.rows.iter().map(|r| r[c].clone()).collect()
    }
}

/// (H95, V95, misleading epochs) of the solved epochs (nearest-rank 95th percentile).
fn figures(csv: &Csv) -> (f64, f64, usize) {
    let (e, n, u) = (
        csv.values("err_e_m"),
        csv.values("err_n_m"),
        csv.values("err_u_m"),
    );
    let (hpl, vpl) = (csv.values("hpl_m"), csv.values("vpl_m"));
    let mut h = Vec::new();
    let mut v = Vec::new();
    let mut misleading = 0;
    for i in 0..csv.rows.len() {
        if let (Some(e), Some(n), Some(u), Some(hp), Some(vp)) = (e[i], n[i], u[i], hpl[i], vpl[i])
        {
            let he = e.hypot(n);
            if he > hp || u.abs() > vp {
                misleading += 1;
            }
            h.push(he);
            v.push(u.abs());
        }
    }
    let p95 = |mut x: Vec<f64>| {
        x.sort_by(f64::total_cmp);
        x[((0.95 * x.len() as f64).ceil() as usize).max(1) - 1]
    };
    (p95(h), p95(v), misleading)
}

fn solve(obs: &str, nav: &str, extra: &[&str]) -> Csv {
    let mut args = vec!["solve", "--obs", obs, "--nav", nav];
    let truth = truth_csv();
    args.extend_from_slice(&["--truth-csv", &truth]);
    args.extend_from_slice(extra);
    Csv::parse(&pvt_app(&args))
}

#[test]
fn tlse_2024_iono_free_beats_rtklib_with_no_misleading_epoch() {
    let csv = solve(
        &rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"),
        &rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
        &[],
    );
    assert_eq!(csv.rows.len(), 900, "one row per epoch");
    assert!(
        csv.statuses().iter().all(|s| s == "ok"),
        "every epoch solved"
    );
    let (h95, v95, misleading) = figures(&csv);
    eprintln!("TLSE IF: H95 {h95:.3} m V95 {v95:.3} m (RTKLIB {RTKLIB_TLSE_IF_95_M:?})");
    assert!(h95 < RTKLIB_TLSE_IF_95_M.0 && v95 < RTKLIB_TLSE_IF_95_M.1);
    assert_eq!(misleading, 0);
}

#[test]
fn nist_2023_iono_free_beats_rtklib_with_no_misleading_epoch() {
    let csv = solve(
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        &[],
    );
    assert_eq!(csv.rows.len(), 2880);
    assert!(
        csv.statuses().iter().all(|s| s == "ok"),
        "every epoch solved"
    );
    let (h95, v95, misleading) = figures(&csv);
    eprintln!("NIST IF: H95 {h95:.3} m V95 {v95:.3} m (RTKLIB {RTKLIB_NIST_IF_95_M:?})");
    assert!(h95 < RTKLIB_NIST_IF_95_M.0 && v95 < RTKLIB_NIST_IF_95_M.1);
    assert_eq!(misleading, 0);
}

#[test]
fn nist_2023_gps_l1_beats_rtklib_l1() {
    let csv = solve(
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        &["--systems", "G", "--combination", "single"],
    );
    let (h95, v95, misleading) = figures(&csv);
    eprintln!("NIST L1: H95 {h95:.3} m V95 {v95:.3} m (RTKLIB {RTKLIB_NIST_L1_95_M:?})");
    assert!(h95 < RTKLIB_NIST_L1_95_M.0 && v95 < RTKLIB_NIST_L1_95_M.1);
    assert_eq!(misleading, 0);
}

#[test]
fn tlse_2024_gps_l1_at_rtklib_mask_beats_rtklib_l1() {
    let csv = solve(
        &rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"),
        &rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
        &[
            "--systems",
            "G",
            "--combination",
            "single",
            "--elevation-mask-deg",
            "15",
        ],
    );
    let (h95, v95, misleading) = figures(&csv);
    eprintln!("TLSE L1 (15° mask): H95 {h95:.3} m V95 {v95:.3} m (RTKLIB {RTKLIB_TLSE_L1_95_M:?})");
    assert!(h95 < RTKLIB_TLSE_L1_95_M.0 && v95 < RTKLIB_TLSE_L1_95_M.1);
    assert_eq!(misleading, 0);
}

#[test]
fn zimm_rinex2_solves_every_epoch_that_has_ephemerides() {
    let csv = solve(
        &rinex("zimm0010.21o"),
        &rinex("cbw10010.21n.gz"),
        &["--systems", "G"],
    );
    assert_eq!(csv.rows.len(), 2880);
    let statuses = csv.statuses();
    let solved = statuses.iter().filter(|s| *s == "ok").count();
    // cbw1 carries ephemerides for most satellites only from about 04:00: epochs before say
    // so, and none fails for another reason.
    assert!(
        statuses.iter().all(|s| s == "ok" || s == "no-ephemeris"),
        "{statuses:?}"
    );
    assert!(solved > 2300, "solved {solved} of 2880");
    let (h95, v95, misleading) = figures(&csv);
    eprintln!("ZIMM GPS IF: solved {solved}, H95 {h95:.3} m V95 {v95:.3} m");
    assert!(h95 < 2.0 && v95 < 4.0);
    assert_eq!(misleading, 0);
}

#[test]
fn nist_precise_orbit_mode_runs_and_is_reported() {
    let sp3 = rinex("COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz");
    let csv = solve(
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        &["--sp3", &sp3],
    );
    let (h95, v95, misleading) = figures(&csv);
    let solved = csv.statuses().iter().filter(|s| *s == "ok").count();
    eprintln!("NIST IF with CODE SP3: solved {solved}, H95 {h95:.3} m V95 {v95:.3} m");
    assert!(solved > 2800);
    assert!(h95 < RTKLIB_NIST_IF_95_M.0 && v95 < RTKLIB_NIST_IF_95_M.1);
    assert_eq!(misleading, 0);
}

#[test]
fn pos_and_json_formats_hold_every_solved_epoch() {
    let dir = std::env::temp_dir().join(format!("pvt-solve-formats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let obs = rinex("TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
    for format in ["pos", "json"] {
        let out_path = dir.join(format!("out.{format}"));
        let out = out_path.display().to_string();
        let o = pvt_app(&[
            "solve", "--obs", &obs, "--nav", &nav, "--format", format, "--out", &out,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(&out_path).expect("output written");
        let data_lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('%')).collect();
        assert_eq!(
            data_lines.len(),
            10,
            "{format}: one line per epoch of the 10-epoch file"
        );
        if format == "json" {
            for l in data_lines {
                let v: serde_json::Value = serde_json::from_str(l).expect("one JSON object a line");
                assert!(v["x_m"].as_f64().is_some_and(f64::is_finite));
            }
        } else {
            for l in data_lines {
                assert_eq!(
                    l.split_whitespace().count(),
                    15,
                    "RTKLIB ECEF .pos columns: {l}"
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_observation_file_is_one_line_exit_2() {
    let o = pvt_app(&[
        "solve",
        "--obs",
        "/nonexistent/x.obs",
        "--nav",
        &rinex("cbw10010.21n.gz"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("/nonexistent/x.obs"), "{err}");
}
