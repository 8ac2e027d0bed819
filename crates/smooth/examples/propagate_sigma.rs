//! Propagates the σ of a Hatch-smoothed range against filter age for an elevation-dependent
//! error model, and prints it beside the closed-form steady state (ALGORITHM.md §3).
//!
//! `cargo run --release -p smooth --example propagate_sigma -- [ELEVATION_DEG] [SMOOTHING_S] [DT_S]`
//!
//! Defaults: 30°, T = 100 s, dt = 1 s. The model has two bins (10°: σ_WN 0.60 m, σ_GM 0.50 m,
//! τ 40 s; 60°: σ_WN 0.20 m, σ_GM 0.15 m, τ 80 s; σ_NF 0.05 m), linearly interpolated between
//! their centres. Output (the test `tests/examples.rs` reads these lines):
//!
//! ```text
//! model at 30.0 deg: sigma_wn_m 0.440000 sigma_gm_m 0.360000 tau_s 56.000 sigma_nf_m 0.050000
//! filter: smoothing_s 100 dt_s 1 form simplified
//! k 1 age_s 0 sigma_m 0.570701
//! ...
//! steady state: propagated 0.223938 m, closed form 0.223938 m
//! ```

use smooth::{hatch_weight, Form, Propagator};
use stochastic::{ElevationModel, ErrorModel, ModelParams};

/// Filter ages printed (epochs since the reset, k = 1 at the reset).
const AGES: [u32; 12] = [1, 2, 3, 5, 10, 20, 50, 100, 200, 500, 1000, 2000];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse::<f64>())
        .collect::<Result<_, _>>()?;
    let elevation_deg = args.first().copied().unwrap_or(30.0);
    let smoothing_s = args.get(1).copied().unwrap_or(100.0);
    let dt_s = args.get(2).copied().unwrap_or(1.0);
    if !(dt_s.is_finite() && dt_s > 0.0 && smoothing_s.is_finite() && smoothing_s > 0.0) {
        return Err("SMOOTHING_S and DT_S must be finite and > 0".into());
    }

    let model = ElevationModel::new(vec![
        (10.0, ModelParams::new(0.60, 0.50, 40.0, 0.05)?),
        (60.0, ModelParams::new(0.20, 0.15, 80.0, 0.05)?),
    ])?;
    let p = model.params_at(elevation_deg.to_radians());
    println!(
        "model at {elevation_deg:.1} deg: sigma_wn_m {:.6} sigma_gm_m {:.6} tau_s {:.3} sigma_nf_m {:.6}",
        p.sigma_wn_m(),
        p.sigma_gm_m(),
        p.tau_s(),
        p.sigma_nf_m()
    );
    println!("filter: smoothing_s {smoothing_s} dt_s {dt_s} form simplified");

    // The steady state is reached after many time constants of both the filter and the GM.
    let epochs = AGES[AGES.len() - 1].max((20.0 * (smoothing_s + p.tau_s()) / dt_s) as u32);
    let mut prop = Propagator::new(Form::Simplified, 0.0)?;
    let mut variance_m2 = prop.restart(&p);
    for k in 1..=epochs {
        if k > 1 {
            variance_m2 = prop.advance(hatch_weight(k, dt_s, smoothing_s), dt_s, &p);
        }
        if AGES.contains(&k) {
            let age_s = f64::from(k - 1) * dt_s;
            println!("k {k} age_s {age_s} sigma_m {:.6}", variance_m2.sqrt());
        }
    }
    let closed = p
        .converged_smoothed_sigma_m(dt_s, smoothing_s)
        .ok_or("closed form needs dt and T > 0")?;
    println!(
        "steady state: propagated {:.6} m, closed form {closed:.6} m",
        variance_m2.sqrt()
    );
    Ok(())
}
