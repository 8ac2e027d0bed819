//! Issue 12: the `calibrate_cmc` example runs and recovers the parameters it simulated: σ_WN
//! and σ_GM within 3 %, τ within 10 %, and the direct calibration within 10 % of the closed
//! form of ALGORITHM.md §3 (arc-mean removal lowers it a few per cent), for two seeds.
//!
//! The example binary is the one `cargo test` builds beside this test (`target/<profile>/
//! examples/`); running `cargo` from inside a test would wait on the build lock.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Relative tolerance on the recovered σ_WN, σ_GM (sampling error about 1 % with 720 000
/// samples per bin).
const SIGMA_REL: f64 = 0.03;
/// Relative tolerance on the recovered τ (largest of 8 seeds: 4.5 %).
const TAU_REL: f64 = 0.10;
/// Relative tolerance of the direct calibration against the closed form.
const DIRECT_REL: f64 = 0.10;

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
        "{} not built: run the whole package's tests (`cargo test -p stochastic`), which \
         build the examples, not `--test examples` alone",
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

/// The number after `key ` in `line`, and the one in the parentheses after it, if any.
fn values(line: &str, key: &str) -> (f64, Option<f64>) {
    let rest = &line[line.find(&format!(" {key} ")).expect(key) + key.len() + 2..];
    let mut words = rest.split_whitespace();
    let value = words.next().expect("value").parse().expect("number");
    // "(true 0.5000)" or "(closed form 0.2171)": the number that closes the parentheses.
    let truth = words
        .next()
        .filter(|w| w.starts_with('('))
        .and_then(|_| words.find(|w| w.ends_with(')')))
        .map(|w| w.trim_end_matches(')').parse().expect("number"));
    (value, truth)
}

/// The simulated truth, as the example documents it: (bin, σ_WN, σ_GM, τ).
const TRUTH: [(&str, f64, f64, f64); 2] =
    [("15-30", 0.50, 0.40, 40.0), ("60-75", 0.15, 0.10, 80.0)];

fn check(seed: &str) {
    let out = run("calibrate_cmc", &[seed]);
    print!("{out}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines[0], "calibrated 200 arcs, 1440000 samples, 0 bins skipped",
        "{out}"
    );
    assert_eq!(lines.len(), 1 + TRUTH.len(), "one line per simulated bin");
    for ((bin, wn, gm, tau), line) in TRUTH.iter().zip(&lines[1..]) {
        assert!(line.starts_with(&format!("bin {bin} deg: ")), "{line}");
        for (key, want, tol) in [
            ("sigma_wn_m", wn, SIGMA_REL),
            ("sigma_gm_m", gm, SIGMA_REL),
            ("tau_s", tau, TAU_REL),
        ] {
            let (got, printed_truth) = values(line, key);
            assert_eq!(printed_truth, Some(*want), "{key} truth: {line}");
            assert!(
                ((got - want) / want).abs() < tol,
                "seed {seed}, bin {bin}: {key} {got} vs {want}"
            );
        }
        let (direct, closed) = values(line, "smoothed_sigma_m");
        let closed = closed.expect("closed form printed");
        assert!(
            ((direct - closed) / closed).abs() < DIRECT_REL,
            "seed {seed}, bin {bin}: direct {direct} vs {closed}"
        );
        assert!(line.ends_with("samples 720000 arcs 100 flags []"), "{line}");
    }
}

#[test]
fn calibrate_cmc_recovers_the_simulated_parameters() {
    check("1");
    check("2");
}

#[test]
fn calibrate_cmc_rejects_a_bad_seed() {
    let out = Command::new(example("calibrate_cmc"))
        .arg("not-a-number")
        .output()
        .expect("example runs");
    assert!(!out.status.success());
}
