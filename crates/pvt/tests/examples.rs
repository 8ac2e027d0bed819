//! Issue 12: the `solve_epoch` example runs and its solution holds against independent
//! references: the known receiver position and clocks (exact ranges: within 1 mm; noisy
//! ranges: within 4.5 σ per axis), σ east/north/up and the DOPs against a covariance
//! (HᵀWH)⁻¹ computed here from the printed lines with a plain Gauss-Jordan inverse, and the
//! protection levels against their definition (ALGORITHM.md §5, K_H = 6, K_V = 5.33).
//!
//! The example binary is the one `cargo test` builds beside this test (`target/<profile>/
//! examples/`); running `cargo` from inside a test would wait on the build lock.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Exact ranges: the solution is the truth within this (m; the solver stops at 0.1 mm steps).
const EXACT_M: f64 = 1e-3;
/// Printed σ, PL and DOP values carry 4 decimals; the line-of-sight directions here ignore
/// the Earth rotation during the flight (1.5e-6 rad).
const PRINTED_REL: f64 = 2e-3;

/// The example executable `cargo test` built for this package: `<profile dir>/examples/NAME`,
/// this test being `<profile dir>/deps/examples-HASH`.
fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("test executable in <target>/<profile>/deps");
    let path = dir
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.is_file(),
        "{} not built: run the whole package's tests (`cargo test -p pvt`), which build the \
         examples, not `--test examples` alone",
        path.display()
    );
    path
}

fn run(name: &str, args: &[&str]) -> String {
    let out = Command::new(example(name))
        .args(args)
        .output()
        .expect("example runs");
    let stdout = String::from_utf8(out.stdout).expect("UTF-8 output");
    assert!(
        out.status.success(),
        "{name} failed: {}\n{stdout}{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The `n` numbers after `key ` in `line`.
fn numbers(line: &str, key: &str, n: usize) -> Vec<f64> {
    let rest = &line[line.find(&format!("{key} ")).expect(key) + key.len() + 1..];
    let v: Vec<f64> = rest
        .split_whitespace()
        .take(n)
        .map(|w| w.parse().expect("number"))
        .collect();
    assert_eq!(v.len(), n, "{key} in {line}");
    v
}

fn line_starting<'a>(out: &'a str, prefix: &str) -> &'a str {
    out.lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no `{prefix}` line in\n{out}"))
}

/// Inverse of a small symmetric positive-definite matrix by Gauss-Jordan elimination.
fn inverse(mut a: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let n = a.len();
    let mut inv: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .expect("rows");
        a.swap(c, p);
        inv.swap(c, p);
        let d = a[c][c];
        assert!(d.abs() > 1e-12, "singular normal matrix");
        for j in 0..n {
            a[c][j] /= d;
            inv[c][j] /= d;
        }
        for i in (0..n).filter(|&i| i != c) {
            let f = a[i][c];
            for j in 0..n {
                a[i][j] -= f * a[c][j];
                inv[i][j] -= f * inv[c][j];
            }
        }
    }
    inv
}

/// East, north, up unit vectors at the geodetic latitude/longitude of an ECEF point, the
/// latitude by Bowring's formula (ample for a direction).
fn enu_axes(p: [f64; 3]) -> [[f64; 3]; 3] {
    let (a, f) = (6_378_137.0, 1.0 / 298.257_223_563);
    let e2 = f * (2.0 - f);
    let lon = p[1].atan2(p[0]);
    let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
    let mut lat = p[2].atan2(r * (1.0 - e2));
    for _ in 0..5 {
        let n = a / (1.0 - e2 * lat.sin().powi(2)).sqrt();
        lat = (p[2] + e2 * n * lat.sin()).atan2(r);
    }
    let (sl, cl, so, co) = (lat.sin(), lat.cos(), lon.sin(), lon.cos());
    [
        [-so, co, 0.0],
        [-sl * co, -sl * so, cl],
        [cl * co, cl * so, sl],
    ]
}

/// (covariance ENU+clocks with weights 1/σ², the same unweighted) from the printed lines.
fn covariances(out: &str, rx: [f64; 3]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let axes = enu_axes(rx);
    let mut rows = Vec::new();
    for l in out.lines().filter(|l| l.starts_with("line ")) {
        let group = numbers(l, "group", 1)[0] as usize;
        let sat = numbers(l, "sat_ecef_m", 3);
        let sigma = numbers(l, "sigma_m", 1)[0];
        let d: Vec<f64> = (0..3).map(|i| sat[i] - rx[i]).collect();
        let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut row: Vec<f64> = axes
            .iter()
            .map(|ax| -(0..3).map(|i| ax[i] * d[i]).sum::<f64>() / norm)
            .collect();
        row.extend([
            f64::from(u8::from(group == 0)),
            f64::from(u8::from(group == 1)),
        ]);
        rows.push((row, sigma));
    }
    assert_eq!(rows.len(), 14);
    let normal = |weighted: bool| {
        let mut n = vec![vec![0.0; 5]; 5];
        for (row, sigma) in &rows {
            let w = if weighted { 1.0 / (sigma * sigma) } else { 1.0 };
            for i in 0..5 {
                for j in 0..5 {
                    n[i][j] += w * row[i] * row[j];
                }
            }
        }
        inverse(n)
    };
    (normal(true), normal(false))
}

fn close(got: f64, want: f64, what: &str) {
    assert!(
        ((got - want) / want).abs() < PRINTED_REL,
        "{what}: {got} vs {want}"
    );
}

/// Checks σ, PL and DOP, returns (truth ECEF, solution ECEF, error ENU, σ ENU).
fn check_common(out: &str) -> ([f64; 3], [f64; 3], Vec<f64>, Vec<f64>) {
    let truth = line_starting(out, "truth ");
    let rx: [f64; 3] = numbers(truth, "ecef_m", 3).try_into().expect("3");
    let sol: [f64; 3] = numbers(line_starting(out, "solution "), "ecef_m", 3)
        .try_into()
        .expect("3");
    let (cov, dop) = covariances(out, rx);
    let sigma = numbers(line_starting(out, "sigma_enu_m"), "sigma_enu_m", 3);
    for (k, axis) in ["east", "north", "up"].iter().enumerate() {
        close(sigma[k], cov[k][k].sqrt(), &format!("σ {axis}"));
    }
    let pl = line_starting(out, "hpl_m");
    let (hpl, vpl) = (numbers(pl, "hpl_m", 1)[0], numbers(pl, "vpl_m", 1)[0]);
    let (ee, nn, en) = (cov[0][0], cov[1][1], cov[0][1]);
    let major = (0.5 * (ee + nn) + (0.25 * (ee - nn).powi(2) + en * en).sqrt()).sqrt();
    close(hpl, 6.0 * major, "HPL");
    close(vpl, 5.33 * cov[2][2].sqrt(), "VPL");
    let dops = line_starting(out, "dop ");
    let trace = |n: usize| (0..n).map(|i| dop[i][i]).sum::<f64>().sqrt();
    close(numbers(dops, "gdop", 1)[0], trace(5), "GDOP");
    close(numbers(dops, "pdop", 1)[0], trace(3), "PDOP");
    close(numbers(dops, "hdop", 1)[0], trace(2), "HDOP");
    close(numbers(dops, "vdop", 1)[0], dop[2][2].sqrt(), "VDOP");
    let error = numbers(line_starting(out, "error_enu_m"), "error_enu_m", 3);
    (rx, sol, error, sigma)
}

#[test]
fn solve_epoch_recovers_the_known_position_from_exact_ranges() {
    let out = run("solve_epoch", &[]);
    print!("{out}");
    assert!(out.contains("lines 14 groups 2 noise none"), "{out}");
    let (rx, sol, error, _) = check_common(&out);
    for k in 0..3 {
        assert!(
            (sol[k] - rx[k]).abs() < EXACT_M,
            "axis {k}: {} vs {}",
            sol[k],
            rx[k]
        );
        assert!(error[k].abs() < EXACT_M);
    }
    let truth_clocks = numbers(line_starting(&out, "truth "), "clocks_m", 2);
    let clocks = numbers(line_starting(&out, "solution "), "clocks_m", 2);
    for (c, t) in clocks.iter().zip(&truth_clocks) {
        assert!((c - t).abs() < EXACT_M, "clock {c} vs {t}");
    }
    let test = line_starting(&out, "test ");
    assert!(numbers(test, "statistic", 1)[0] < 1e-3, "{test}");
    assert!(test.ends_with("dof 9 excluded none"), "{test}");
}

#[test]
fn solve_epoch_with_noise_stays_within_its_sigma() {
    for seed in ["1", "2", "3"] {
        let out = run("solve_epoch", &[seed]);
        assert!(out.contains(&format!("noise seed {seed}")), "{out}");
        let (_, _, error, sigma) = check_common(&out);
        for k in 0..3 {
            assert!(
                error[k].abs() < 4.5 * sigma[k],
                "seed {seed}, axis {k}: error {} vs σ {}",
                error[k],
                sigma[k]
            );
        }
    }
}
