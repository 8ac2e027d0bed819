//! Issue 12: the `propagate_sigma` example runs and what it prints holds against independent
//! references: the bin parameters of its model (and their linear interpolation), σ at the
//! reset = sqrt(σ_WN² + σ_GM² + σ_NF²), and the steady state against the closed form of
//! ALGORITHM.md §3, written out again here.
//!
//! The example binary is the one `cargo test` builds beside this test (`target/<profile>/
//! examples/`); running `cargo` from inside a test would wait on the build lock.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Printed values carry 6 decimals.
const PRINTED_M: f64 = 2e-6;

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
        "{} not built: run the whole package's tests (`cargo test -p smooth`), which build the \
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

/// The number after `key ` in `line`.
fn value(line: &str, key: &str) -> f64 {
    let rest = &line[line.find(&format!("{key} ")).expect(key) + key.len() + 1..];
    rest.split_whitespace()
        .next()
        .expect("a value")
        .parse()
        .expect("a number")
}

/// σ∞ of ALGORITHM.md §3: white σ_WN² w/(2-w), Gauss-Markov
/// σ_GM² w²(1+(1-w)a)/((1-(1-w)²)(1-(1-w)a)), plus σ_NF²; w = dt/T, a = exp(-dt/τ).
fn closed_form_m(wn: f64, gm: f64, tau_s: f64, nf: f64, dt_s: f64, smoothing_s: f64) -> f64 {
    let w = dt_s / smoothing_s;
    let v = 1.0 - w;
    let a = (-dt_s / tau_s).exp();
    let white = wn * wn * w / (2.0 - w);
    let gauss_markov = gm * gm * w * w * (1.0 + v * a) / ((1.0 - v * v) * (1.0 - v * a));
    (white + gauss_markov + nf * nf).sqrt()
}

fn check(args: &[&str], params: [f64; 4], dt_s: f64, smoothing_s: f64) {
    let out = run("propagate_sigma", args);
    print!("{out}");
    let lines: Vec<&str> = out.lines().collect();
    let [wn, gm, tau, nf] = params;
    let model = lines[0];
    for (key, want) in [
        ("sigma_wn_m", wn),
        ("sigma_gm_m", gm),
        ("tau_s", tau),
        ("sigma_nf_m", nf),
    ] {
        assert!(
            (value(model, key) - want).abs() < 1e-3 * want,
            "{key}: {model}"
        );
    }
    let ages: Vec<(f64, f64)> = lines
        .iter()
        .filter(|l| l.starts_with("k "))
        .map(|l| (value(l, "k"), value(l, "sigma_m")))
        .collect();
    assert_eq!(ages.len(), 12, "{out}");
    assert_eq!(ages[0].0, 1.0);
    let reset = (wn * wn + gm * gm + nf * nf).sqrt();
    assert!(
        (ages[0].1 - reset).abs() < PRINTED_M,
        "σ at k = 1: {ages:?}"
    );
    assert!(
        ages.windows(2).all(|w| w[1].1 <= w[0].1),
        "σ never grows with age (constant model): {ages:?}"
    );
    let want = closed_form_m(wn, gm, tau, nf, dt_s, smoothing_s);
    let last = lines.last().expect("steady-state line");
    assert!(last.starts_with("steady state:"), "{last}");
    let propagated = value(last, "propagated");
    let closed = value(last, "form");
    assert!(
        (propagated - want).abs() < PRINTED_M,
        "{propagated} vs {want}"
    );
    assert!((closed - want).abs() < PRINTED_M, "{closed} vs {want}");
    assert!((ages[ages.len() - 1].1 - want).abs() < PRINTED_M);
}

#[test]
fn propagate_sigma_at_a_bin_centre_reaches_the_closed_form() {
    check(&["10"], [0.60, 0.50, 40.0, 0.05], 1.0, 100.0);
}

#[test]
fn propagate_sigma_between_bins_interpolates_and_reaches_the_closed_form() {
    // 35° is half-way between the 10° and 60° bin centres.
    check(&["35"], [0.40, 0.325, 60.0, 0.05], 1.0, 100.0);
    // Default elevation 30°: 2/5 of the way; T = 60 s, dt = 2 s.
    check(&["30", "60", "2"], [0.44, 0.36, 56.0, 0.05], 2.0, 60.0);
}

#[test]
fn propagate_sigma_rejects_a_bad_interval() {
    let out = Command::new(example("propagate_sigma"))
        .args(["30", "100", "0"])
        .output()
        .expect("example runs");
    assert!(!out.status.success());
}
