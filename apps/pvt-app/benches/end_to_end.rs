//! End-to-end speed of the command line (issue 10, docs/performance.md): the process as a user
//! runs it, start to exit, output written to a temporary folder.
//!
//! - `e2e/solve_nist_day`: `pvt-app solve` on the NIST day from its compressed file
//!   (CRINEX 3 + gzip, 16 MB of RINEX, 2880 epochs) with its broadcast navigation file;
//!   target ≤ 0.15 s on the 2-core machine.
//! - `e2e/solve_nist_day_all`: the same with `--systems all` (G, R, E, C: NIST has no QZSS);
//!   issue 18's target ≤ 1.6 × `e2e/solve_nist_day`.
//! - `e2e/batch8_one_core` and `e2e/batch8_two_cores`: a batch of 8 station-days (four links
//!   each to the NIST 2023-001 and ZIMM 2021-001 days, with both navigation files merged),
//!   `--jobs 1` pinned to one core with `taskset -c 0`, against `--jobs 2` on both cores;
//!   target: two cores ≥ 1.8 × one core. Skipped when `taskset` is missing.

#![allow(missing_docs)] // criterion_group! generates undocumented items.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

const BIN: &str = env!("CARGO_BIN_EXE_pvt-app");

fn data() -> PathBuf {
    std::env::var_os("PVT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

fn run(cmd: &mut Command) {
    let out = cmd.output().expect("pvt-app runs");
    assert!(
        out.status.success(),
        "{:?}: {}",
        cmd,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A folder with 8 station-days: links to two real days, four each.
fn batch_inputs(dir: &Path) -> PathBuf {
    let obs = dir.join("obs");
    let _ = std::fs::remove_dir_all(&obs);
    std::fs::create_dir_all(&obs).expect("temp dir");
    let rinex = data().join("rinex");
    for k in 0..4 {
        for (src, name) in [
            (
                "NIST00USA_R_20230010000_01D_30S_MO.crx.gz",
                format!("NIST{k}.crx.gz"),
            ),
            ("zimm0010.21o", format!("zim{k}0010.21o")),
        ] {
            std::os::unix::fs::symlink(rinex.join(src), obs.join(name)).expect("link");
        }
    }
    obs
}

fn bench(c: &mut Criterion) {
    let tmp = std::env::temp_dir().join(format!("pvt-e2e-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).expect("temp dir");
    let rinex = data().join("rinex");
    let nist = rinex.join("NIST00USA_R_20230010000_01D_30S_MO.crx.gz");
    let brdc = rinex.join("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
    let cbw = rinex.join("cbw10010.21n.gz");
    let out = tmp.join("nist.csv");

    let mut g = c.benchmark_group("e2e");
    g.sample_size(20);
    g.bench_function("solve_nist_day", |b| {
        b.iter(|| {
            run(Command::new(BIN)
                .args(["solve", "--obs"])
                .arg(&nist)
                .arg("--nav")
                .arg(&brdc)
                .arg("--out")
                .arg(&out))
        })
    });

    g.bench_function("solve_nist_day_all", |b| {
        b.iter(|| {
            run(Command::new(BIN)
                .args(["solve", "--systems", "all", "--obs"])
                .arg(&nist)
                .arg("--nav")
                .arg(&brdc)
                .arg("--out")
                .arg(&out))
        })
    });

    let obs = batch_inputs(&tmp);
    let out_dir = tmp.join("batch");
    let batch = |jobs: &str, pin: bool| {
        let mut cmd = if pin {
            let mut c = Command::new("taskset");
            c.args(["-c", "0", BIN]);
            c
        } else {
            Command::new(BIN)
        };
        cmd.args(["solve", "--obs"])
            .arg(&obs)
            .arg("--nav")
            .arg(&brdc)
            .arg(&cbw)
            .arg("--out-dir")
            .arg(&out_dir)
            .args(["--jobs", jobs]);
        cmd
    };
    let have_taskset = Command::new("taskset")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(20));
    if have_taskset {
        g.bench_function("batch8_one_core", |b| b.iter(|| run(&mut batch("1", true))));
    } else {
        eprintln!("taskset missing: e2e/batch8_one_core skipped");
    }
    g.bench_function("batch8_two_cores", |b| {
        b.iter(|| run(&mut batch("2", false)))
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&tmp);
}

criterion_group!(benches, bench);
criterion_main!(benches);
