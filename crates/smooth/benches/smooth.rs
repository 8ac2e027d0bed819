//! Criterion benchmarks of the per-epoch cost (issue 4: filter + propagator ≤ 25 ns per line of
//! sight and epoch; a 24 h, 1 Hz, 40-satellite day well under a second).

#![allow(missing_docs)] // criterion_group! generates an undocumented function

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use smooth::{Form, LineOfSight, Observation, Propagator, SmootherConfig};
use stochastic::{ElevationModel, ModelParams};

const NS: i64 = 1_000_000_000;
const DAY_EPOCHS: usize = 86_400;

/// One day of single-frequency observations at 1 Hz (geometry + small deterministic noise).
fn day() -> Vec<Observation> {
    (0..DAY_EPOCHS)
        .map(|i| {
            let t = i as f64;
            let rho = 2.2e7 + 600.0 * t - 0.004 * t * t;
            let noise = 0.4 * (0.37 * t).sin() + 0.2 * (1.9 * t).cos();
            Observation::single(rho + noise, rho + 5.0 + 0.003 * (2.3 * t).sin())
        })
        .collect()
}

fn model() -> ModelParams {
    ModelParams::new(0.5, 0.3, 60.0, 0.05).expect("valid")
}

fn update_per_los(c: &mut Criterion) {
    let obs = day();
    let m = model();
    let mut g = c.benchmark_group("smooth");
    for (name, form) in [
        ("update_per_los", Form::Simplified),
        ("update_per_los_exact", Form::Exact),
    ] {
        let mut config = SmootherConfig::default();
        config.form = form;
        config.sigma_phase_m = 0.003;
        let mut los = LineOfSight::new(config).expect("valid");
        let mut i = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                let out = los
                    .update(i as i64 * NS, &obs[i % DAY_EPOCHS], 0.7, &m)
                    .expect("valid input");
                i += 1;
                black_box(out)
            })
        });
    }
    // Elevation-interpolated model: τ changes every epoch, so exp(-dt/τ) is paid every epoch.
    let elev = ElevationModel::new(vec![
        (5.0, ModelParams::new(1.2, 0.9, 30.0, 0.1).expect("valid")),
        (
            60.0,
            ModelParams::new(0.3, 0.2, 120.0, 0.05).expect("valid"),
        ),
    ])
    .expect("valid bins");
    let mut los = LineOfSight::new(SmootherConfig::default()).expect("valid");
    let mut i = 0usize;
    g.bench_function("update_per_los_elevation_model", |b| {
        b.iter(|| {
            let e = 0.1 + 1e-5 * (i % DAY_EPOCHS) as f64;
            let out = los
                .update(i as i64 * NS, &obs[i % DAY_EPOCHS], e, &elev)
                .expect("valid input");
            i += 1;
            black_box(out)
        })
    });
    let mut prop = Propagator::new(Form::Simplified, 0.0).expect("valid");
    prop.restart(&m);
    g.bench_function("propagator_advance", |b| {
        b.iter(|| black_box(prop.advance(black_box(0.01), 1.0, &m)))
    });
    g.finish();
}

/// CPU time of this thread (Linux /proc/thread-self/schedstat, ns; scheduler-tick resolution).
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// `update_per_los` measured in CPU time of the thread instead of wall-clock time: on a shared,
/// loaded machine wall-clock time includes waiting for a core. Batches of `BATCH` updates per
/// iteration keep the scheduler-tick resolution (≤ 4 ms) small against a sample (≥ 100 ms).
/// Falls back to wall-clock time where schedstat is absent.
fn update_per_los_cpu_time(c: &mut Criterion) {
    const BATCH: usize = 100_000;
    let obs = day();
    let m = model();
    let mut g = c.benchmark_group("smooth");
    g.sample_size(10);
    g.throughput(Throughput::Elements(BATCH as u64));
    let mut los = LineOfSight::new(SmootherConfig::default()).expect("valid");
    let mut i = 0usize;
    g.bench_function("update_per_los_cpu_time", |b| {
        b.iter_custom(|iters| {
            let (wall, cpu) = (Instant::now(), thread_cpu_ns());
            for _ in 0..iters {
                for _ in 0..BATCH {
                    let out = los
                        .update(i as i64 * NS, &obs[i % DAY_EPOCHS], 0.7, &m)
                        .expect("valid input");
                    i += 1;
                    black_box(out);
                }
            }
            match (cpu, thread_cpu_ns()) {
                (Some(a), Some(b)) => Duration::from_nanos(b - a),
                _ => wall.elapsed(),
            }
        })
    });
    g.finish();
}

fn propagate_day(c: &mut Criterion) {
    let obs = day();
    let m = model();
    let mut g = c.benchmark_group("smooth");
    g.sample_size(10);
    g.throughput(Throughput::Elements((40 * DAY_EPOCHS) as u64));
    g.bench_function("propagate_24h_1hz_40sats", |b| {
        b.iter(|| {
            let mut sats: Vec<LineOfSight> = (0..40)
                .map(|_| LineOfSight::new(SmootherConfig::default()).expect("valid"))
                .collect();
            let mut acc = 0.0;
            for (i, o) in obs.iter().enumerate() {
                for (s, los) in sats.iter_mut().enumerate() {
                    let mut o = *o;
                    o.code1_m += s as f64;
                    o.phase1_m = o.phase1_m.map(|p| p + s as f64);
                    acc += los
                        .update(i as i64 * NS, &o, 0.7, &m)
                        .expect("valid")
                        .sigma_m;
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    update_per_los,
    update_per_los_cpu_time,
    propagate_day
);
criterion_main!(benches);
