//! Smooths and propagates a synthetic 24 h, 1 Hz, 40-satellite day, three ways (simplified and
//! exact form with a constant model, simplified with an elevation model), and prints wall-clock
//! and CPU time per update. CPU time comes from /proc/thread-self/schedstat (Linux) and is what
//! to quote on a loaded machine, where wall-clock time includes waiting for a core.
//!
//! `cargo run --release -p smooth --example day`

use std::time::Instant;

use smooth::{Form, LineOfSight, Observation, SmootherConfig};
use stochastic::{ElevationModel, ErrorModel, ModelParams};

const NS: i64 = 1_000_000_000;
const EPOCHS: i64 = 86_400;
const SATS: usize = 40;

/// CPU time of this thread (ns), if the kernel tells.
fn cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn day<M: ErrorModel + ?Sized>(
    name: &str,
    config: SmootherConfig,
    model: &M,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut sats = vec![LineOfSight::new(config)?; SATS];
    let (wall, cpu) = (Instant::now(), cpu_ns());
    let mut sum_sigma_m = 0.0;
    for i in 0..EPOCHS {
        let t = i as f64;
        let noise = 0.4 * (0.37 * t).sin();
        for (s, los) in sats.iter_mut().enumerate() {
            let rho = 2.2e7 + 600.0 * t + 1e5 * s as f64;
            let obs = Observation::single(rho + noise, rho + 5.0);
            let elevation_rad = 0.1 + 0.02 * s as f64 + 1e-5 * t;
            sum_sigma_m += los.update(i * NS, &obs, elevation_rad, model)?.sigma_m;
        }
    }
    let n = (SATS as i64 * EPOCHS) as f64;
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu = match (cpu, cpu_ns()) {
        (Some(a), Some(b)) => format!(", CPU {:.1} ns per update", (b - a) as f64 / n),
        _ => String::new(),
    };
    println!(
        "{name}: {SATS} lines of sight × {EPOCHS} epochs in {:.1} ms wall ({:.1} ns per update{cpu}); mean σ {:.4} m",
        wall_s * 1e3,
        wall_s * 1e9 / n,
        sum_sigma_m / n
    );
    Ok(())
}

/// The same number of updates on one line of sight: every update waits for the previous one
/// (the latency of the recursion, not its throughput).
fn single(model: &ModelParams) -> Result<(), Box<dyn std::error::Error>> {
    let mut los = LineOfSight::new(SmootherConfig::default())?;
    let n = SATS as i64 * EPOCHS;
    let (wall, cpu) = (Instant::now(), cpu_ns());
    let mut sum_sigma_m = 0.0;
    for i in 0..n {
        let t = i as f64;
        let rho = 2.2e7 + 600.0 * t;
        let obs = Observation::single(rho + 0.4 * (0.37 * t).sin(), rho + 5.0);
        sum_sigma_m += los.update(i * NS, &obs, 0.7, model)?.sigma_m;
    }
    let cpu = match (cpu, cpu_ns()) {
        (Some(a), Some(b)) => format!(", CPU {:.1} ns per update", (b - a) as f64 / n as f64),
        _ => String::new(),
    };
    println!(
        "one line of sight, {n} epochs: {:.1} ns per update wall{cpu} (mean σ {:.4} m)",
        wall.elapsed().as_secs_f64() * 1e9 / n as f64,
        sum_sigma_m / n as f64
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let constant = ModelParams::new(0.5, 0.3, 60.0, 0.05)?;
    let elevation = ElevationModel::new(vec![
        (5.0, ModelParams::new(1.2, 0.9, 30.0, 0.1)?),
        (60.0, ModelParams::new(0.3, 0.2, 120.0, 0.05)?),
    ])?;
    let mut exact = SmootherConfig::default();
    exact.form = Form::Exact;
    exact.sigma_phase_m = 0.003;
    day(
        "simplified, constant model",
        SmootherConfig::default(),
        &constant,
    )?;
    day("exact, constant model", exact, &constant)?;
    day(
        "simplified, elevation model",
        SmootherConfig::default(),
        &elevation,
    )?;
    single(&constant)?;
    Ok(())
}
