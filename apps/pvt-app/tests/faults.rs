//! Issue 20: fault-mode protection levels against injected signal-in-space faults, through the
//! binary. 200 seeds of the simulated scenario (10 min at 0.5 Hz), each with one fault from
//! 200 s on a satellite above 20°: steps of 5-50 m on even seeds, ramps of 0.01-1 m/s
//! (log-spaced) on odd ones (`simulate --fault-step` / `--fault`). Solved with
//! `--fault-mode-pl always`; every epoch with a solution must have its error within its
//! protection levels (the fault either detected — the epoch excluded or without a solution —
//! or bounded). The measured misleading rate is printed and must not exceed the allocated
//! integrity risk (P_HMI,V = 9.8e-8 per epoch, P_HMI,H = 2e-9: with 4·10⁴ faulted epochs that
//! means none).

use std::path::PathBuf;

mod common;
use common::pvt_app;

const SEEDS: u64 = 200;
const START_S: u64 = 200;
const DURATION_S: &str = "600";
const INTERVAL_S: u64 = 2;
/// Satellites above 20° at 200-300 s in every seed (the simulated geometry does not depend on it).
const SATS: [&str; 10] = [
    "G01", "G14", "G17", "G21", "E07", "E08", "E10", "E11", "E17", "E24",
];
const STATION: &str = "4627851.6,119640.4,4372993.8";
/// The allocated integrity risk per epoch (docs/algorithms/fault-mode-pl.md), vertical.
const P_HMI_V: f64 = 9.8e-8;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-faults-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// (option, fault text) of seed `s`.
fn fault_of(s: u64) -> (&'static str, String) {
    let sat = SATS[(s / 2 % SATS.len() as u64) as usize];
    let u = (s / 2) as f64 / (SEEDS / 2 - 1) as f64; // 0..1 over the seeds of one kind
    if s % 2 == 0 {
        (
            "--fault-step",
            format!("{sat}:{START_S}:{:.3}", 5.0 + 45.0 * u),
        )
    } else {
        (
            "--fault",
            format!("{sat}:{START_S}:{:.5}", 0.01 * 100f64.powf(u)),
        )
    }
}

#[derive(Default, Debug)]
struct Counts {
    epochs: u64,
    faulted_solved: u64,
    faulted_unsolved: u64,
    excluded: u64,
    misleading: u64,
}

fn run_seed(dir: &std::path::Path, s: u64, mode: &str, c: &mut Counts) {
    let sim = dir.join(format!("s{s}"));
    let (option, fault) = fault_of(s);
    let o = pvt_app(&[
        "simulate",
        "--seed",
        &s.to_string(),
        "--duration-s",
        DURATION_S,
        "--interval-s",
        &INTERVAL_S.to_string(),
        option,
        &fault,
        "--out",
        sim.to_str().expect("UTF-8 path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = sim.join("solve.csv");
    let o = pvt_app(&[
        "solve",
        "--obs",
        sim.join("sim.obs.rnx").to_str().expect("UTF-8"),
        "--nav",
        sim.join("sim.nav.rnx").to_str().expect("UTF-8"),
        "--truth",
        STATION,
        "--sis-sigma",
        "G=0,E=0",
        "--tropo-zenith-sigma-m",
        "0",
        "--fault-mode-pl",
        mode,
        "--out",
        csv.to_str().expect("UTF-8"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).expect("solve output");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (cs, ch, cv) = (col("status"), col("hpl_m"), col("vpl_m"));
    let (ce, cn, cu, cx) = (
        col("err_e_m"),
        col("err_n_m"),
        col("err_u_m"),
        col("excluded"),
    );
    for (i, row) in lines.enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        c.epochs += 1;
        let faulted = i as u64 * INTERVAL_S > START_S;
        if f[cs] != "ok" {
            if faulted {
                c.faulted_unsolved += 1;
            }
            continue;
        }
        let num = |k: usize| f[k].parse::<f64>().expect("number");
        if faulted {
            c.faulted_solved += 1;
        }
        if !f[cx].is_empty() {
            c.excluded += 1;
        }
        let h = num(ce).hypot(num(cn));
        if h > num(ch) || num(cu).abs() > num(cv) {
            c.misleading += 1;
            eprintln!("seed {s} {fault} epoch {i}: misleading: {row}");
        }
    }
    let _ = std::fs::remove_dir_all(&sim);
}

#[test]
fn issue_20_injected_faults_are_detected_or_bounded_by_the_fault_mode_levels() {
    let dir = scratch("mc");
    let mut c = Counts::default();
    for s in 0..SEEDS {
        run_seed(&dir, s, "always", &mut c);
    }
    let faulted = c.faulted_solved + c.faulted_unsolved;
    let rate = c.misleading as f64 / c.epochs as f64;
    eprintln!(
        "fault-mode PL, {SEEDS} seeds: {} epochs, {faulted} with a fault ({} solved, {} without \
         a solution), {} solved after an exclusion, {} misleading (rate {rate:.2e}; allocated \
         {P_HMI_V:e} per epoch)",
        c.epochs, c.faulted_solved, c.faulted_unsolved, c.excluded, c.misleading
    );
    // Not vacuous: faults were there, and many were found (excluded or refused).
    assert!(faulted > 30_000, "{c:?}");
    assert!(c.excluded + c.faulted_unsolved > faulted / 10, "{c:?}");
    // None undetected and unbounded; the measured rate within the allocation.
    assert_eq!(c.misleading, 0, "{c:?}");
    assert!(rate <= P_HMI_V);
}

#[test]
fn issue_20_bad_fault_options_exit_2_with_one_line() {
    let dir = scratch("bad");
    for (option, value, names) in [
        ("--fault", "G05:300", "SAT:START_S:RATE_M_S"),
        ("--fault", "X99:300:0.1", "SAT:START_S:RATE_M_S"),
        ("--fault", "R05:300:0.1", "not among the simulated"),
        ("--fault", "G05:5000:0.1", "START_S"),
        ("--fault-step", "G05:300:1e9", "STEP_M"),
        ("--fault-step", "G05:300:nan", "SAT:START_S:STEP_M"),
    ] {
        let o = pvt_app(&[
            "simulate",
            "--duration-s",
            "600",
            option,
            value,
            "--out",
            dir.join("x").to_str().expect("UTF-8"),
        ]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{value}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(e.contains(option) && e.contains(names), "{value}: {e}");
        assert!(!dir.join("x").join("sim.obs.rnx").exists());
    }
}
