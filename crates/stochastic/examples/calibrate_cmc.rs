//! Calibrates the error model from code-minus-carrier: simulates arcs of CmC with known
//! white-noise + Gauss-Markov parameters in two elevation bins (seeded, so reproducible),
//! calibrates them and prints the recovered parameters beside the truth.
//!
//! `cargo run --release -p stochastic --example calibrate_cmc -- [SEED]`
//!
//! Truth, 1 s data: 15-30° σ_WN 0.50 m, σ_GM 0.40 m, τ 40 s; 60-75° σ_WN 0.15 m, σ_GM 0.10 m,
//! τ 80 s; no noise floor. 100 two-hour arcs per bin. Output (the test `tests/examples.rs`
//! reads these lines):
//!
//! ```text
//! calibrated 200 arcs, 1440000 samples, 0 bins skipped
//! bin 15-30 deg: sigma_wn_m 0.5002 (true 0.5000) sigma_gm_m 0.4010 (true 0.4000) tau_s 41.1 (true 40.0) smoothed_sigma_m 0.2156 (closed form 0.2171) samples 720000 arcs 100 flags []
//! bin 60-75 deg: sigma_wn_m 0.1502 (true 0.1500) sigma_gm_m 0.0993 (true 0.1000) tau_s 80.4 (true 80.0) smoothed_sigma_m 0.0655 (closed form 0.0676) samples 720000 arcs 100 flags []
//! ```
//!
//! σ_NF is chosen, not estimated: it cannot be seen in code-minus-carrier once the arc mean is
//! removed, and the σ_NF given in the configuration is taken out of R(τ') at every lag. Here
//! the simulation has none and the configuration says so; simulating a 0.02 m arc-constant
//! floor while configuring 0.02 m lowers the fitted τ of the 60-75° bin by about 10 %.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use stochastic::{
    CalibrationAccumulator, CalibrationConfig, CmcSample, Combination, ModelKey, ModelParams,
};

const DT_S: f64 = 1.0;
const ARCS_PER_BIN: usize = 100;
const ARC_SAMPLES: usize = 7200;
/// σ_NF of the simulation and of the configuration (m): none (see above).
const NOISE_FLOOR_M: f64 = 0.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed = match std::env::args().nth(1) {
        Some(s) => s.parse::<u64>()?,
        None => 1,
    };
    // (lower edge, upper edge, truth) per simulated bin.
    let truth: [(f64, f64, ModelParams); 2] = [
        (
            15.0,
            30.0,
            ModelParams::new(0.50, 0.40, 40.0, NOISE_FLOOR_M)?,
        ),
        (
            60.0,
            75.0,
            ModelParams::new(0.15, 0.10, 80.0, NOISE_FLOOR_M)?,
        ),
    ];
    // Bins of 15° from 15° (the three without data are simply absent from the table).
    let mut config = CalibrationConfig::new(DT_S);
    config.bin_deg = 15.0;
    config.min_elevation_deg = 15.0;
    config.noise_floor_m = NOISE_FLOOR_M;
    let key = ModelKey::new('G', "C1C+C2W", Combination::IonoFree);
    let mut acc = CalibrationAccumulator::new(config)?;

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dt_ns = (DT_S * 1e9) as i64;
    let mut arc = Vec::with_capacity(ARC_SAMPLES);
    let mut samples = 0;
    for (lo, hi, p) in &truth {
        let a = (-DT_S / p.tau_s()).exp();
        let q = (1.0 - a * a).sqrt();
        for n in 0..ARCS_PER_BIN {
            // One elevation per arc; the ambiguity is the arc's offset.
            let elevation_rad = rng.gen_range(*lo..*hi).to_radians();
            let offset_m: f64 = rng.gen_range(-1e3..1e3);
            let t0_ns = n as i64 * (ARC_SAMPLES as i64 + 60) * dt_ns;
            let mut g: f64 = rng.sample(StandardNormal); // unit Gauss-Markov, stationary
            arc.clear();
            for k in 0..ARC_SAMPLES {
                if k > 0 {
                    g = a * g + q * rng.sample::<f64, _>(StandardNormal);
                }
                let white: f64 = rng.sample(StandardNormal);
                arc.push(CmcSample {
                    t_ns: t0_ns + k as i64 * dt_ns,
                    cmc_m: offset_m + p.sigma_wn_m() * white + p.sigma_gm_m() * g,
                    elevation_rad,
                });
            }
            samples += arc.len();
            acc.add_arc_with_direct(&key, &arc)?;
        }
    }

    let calibration = acc.finish()?;
    println!(
        "calibrated {} arcs, {samples} samples, {} bins skipped",
        calibration.arcs_used,
        calibration.skipped.len()
    );
    let model = calibration
        .table
        .model('G', Some("C1C+C2W"), Combination::IonoFree)
        .ok_or("no GPS model calibrated")?;
    for b in model.bins() {
        let (Some(lo), Some(hi), Some(smoothed)) =
            (b.elevation_min_deg, b.elevation_max_deg, b.sigma_smoothed_m)
        else {
            return Err("a calibrated bin without edges or direct σ".into());
        };
        let Some((_, _, t)) = truth
            .iter()
            .find(|(l, h, _)| (*l..*h).contains(&b.elevation_deg))
        else {
            return Err(format!("bin {lo}-{hi} deg calibrated without simulated data").into());
        };
        let f = b.params;
        // The direct calibration (std of the converged smoothed CmC) against the closed form.
        let want_smoothed = t
            .converged_smoothed_sigma_m(DT_S, config.smoothing_s)
            .ok_or("closed form needs dt and T > 0")?;
        println!(
            "bin {lo:.0}-{hi:.0} deg: sigma_wn_m {:.4} (true {:.4}) sigma_gm_m {:.4} (true {:.4}) \
             tau_s {:.1} (true {:.1}) smoothed_sigma_m {smoothed:.4} (closed form {want_smoothed:.4}) \
             samples {} arcs {} flags {:?}",
            f.sigma_wn_m(),
            t.sigma_wn_m(),
            f.sigma_gm_m(),
            t.sigma_gm_m(),
            f.tau_s(),
            t.tau_s(),
            b.n_samples,
            b.n_arcs,
            b.flags.names()
        );
    }
    Ok(())
}
