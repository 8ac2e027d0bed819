//! `calibrate`: the code-minus-carrier arcs of observation files (`pvt::cmc`) and the reports
//! of a calibration (the table, GLONASS's pooled channels); the calibration itself is
//! `stochastic`'s.

mod arcs;
mod args;
mod files;
mod summary;

use std::collections::BTreeMap;
use std::fmt::Write as _;

use pvt::cmc::CmcArc;
use stochastic::{Calibration, CalibrationConfig, ModelKey};

pub use arcs::{read_arcs, FileArcs};
pub(crate) use args::{check_counts, parse_combination};
pub use args::{
    CalibrateArgs, CheckArgs, ModelArgs, WindowArgs, MAX_FIT_TAU_S, MAX_NOISE_FLOOR_M,
    SECONDS_PER_DAY,
};
pub use files::{calibrate, calibrate_files, pool_arcs, Orbits, PooledArcs};
pub use summary::{summary_table, JobReport, Outcome, SUMMARY_COLUMNS};

/// Channels with at least this many arcs are judged by [`glonass_pooling_report`].
const POOLING_MIN_ARCS: usize = 3;
/// A judged channel's noise ratio to the pool within this band: pooling is consistent.
const POOLING_RATIO_BAND: (f64, f64) = (0.80, 1.25);

/// GLONASS's channels pooled under one model: each channel's code-minus-carrier noise against
/// the pool's ([`pvt::cmc::glonass_channel_spread`]); empty without GLONASS arcs.
pub fn glonass_pooling_report(arcs: &[CmcArc], config: &CalibrationConfig) -> String {
    let min_samples = (config.min_arc_s / config.interval_s).ceil().max(2.0) as usize;
    let (pooled_m, channels) = pvt::cmc::glonass_channel_spread(arcs, min_samples);
    if channels.is_empty() {
        return String::new();
    }
    let judged: Vec<_> = channels
        .iter()
        .filter(|c| c.arcs >= POOLING_MIN_ARCS)
        .collect();
    let off: Vec<String> = judged
        .iter()
        .filter(|c| !(POOLING_RATIO_BAND.0..=POOLING_RATIO_BAND.1).contains(&c.ratio))
        .map(|c| format!("k={} ({:.2})", c.channel, c.ratio))
        .collect();
    let list: Vec<String> = channels
        .iter()
        .map(|c| format!("k={} {:.3} m/{} arcs", c.channel, c.rms_m, c.arcs))
        .collect();
    let verdict = if judged.is_empty() {
        format!("no channel has {POOLING_MIN_ARCS} arcs: not judged")
    } else if off.is_empty() {
        format!(
            "consistent: the {} channels with ≥ {POOLING_MIN_ARCS} arcs within [{:.2}, {:.2}] \
             of the pool",
            judged.len(),
            POOLING_RATIO_BAND.0,
            POOLING_RATIO_BAND.1
        )
    } else {
        format!(
            "warning: {} outside [{:.2}, {:.2}] of the pool: one model for every channel \
             misstates them",
            off.join(", "),
            POOLING_RATIO_BAND.0,
            POOLING_RATIO_BAND.1
        )
    };
    format!(
        "R channels pooled under one model (code-minus-carrier RMS about each arc's mean above \
         {}°; pool {pooled_m:.3} m): {}; {verdict}\n",
        pvt::cmc::SPREAD_MIN_ELEVATION_DEG,
        list.join(", ")
    )
}

fn fmt_opt(v: Option<f64>, width: usize, prec: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:>width$.prec$}"),
        _ => format!("{:>width$}", "-"),
    }
}

/// The calibration's report: the settings, then per model its bins and what was left out.
pub fn table_report(
    c: &Calibration,
    per_key: &BTreeMap<ModelKey, (u64, u64)>,
    config: &CalibrationConfig,
) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "calibration: dt {} s, {}° bins from {}°, σ_NF {} m, T {} s (sigma_smoothed), arcs ≥ {} \
         s: {} used, {} dropped as short",
        config.interval_s,
        config.bin_deg,
        config.min_elevation_deg,
        config.noise_floor_m,
        config.smoothing_s,
        config.min_arc_s,
        c.arcs_used,
        c.arcs_too_short
    );
    for m in c.table.models() {
        let (used, short) = per_key.get(m.key()).copied().unwrap_or_default();
        let _ = writeln!(t, "{} ({used} arcs used, {short} short):", m.key());
        let _ = writeln!(
            t,
            "  elev_deg  n_samples  n_arcs  sigma_total_m  sigma_wn_m  sigma_gm_m  tau_s  \
             sigma_smoothed_m  mean_cmc_m  flags"
        );
        for b in m.bins() {
            let flags = b.flags.names().join(",");
            let _ = writeln!(
                t,
                "  {:>8.1}  {:>9}  {:>6}  {}  {}  {}  {}  {}  {}  {}",
                b.elevation_deg,
                b.n_samples,
                b.n_arcs,
                fmt_opt(b.sigma_total_m, 13, 3),
                fmt_opt(Some(b.params.sigma_wn_m()), 10, 3),
                fmt_opt(Some(b.params.sigma_gm_m()), 10, 3),
                fmt_opt(Some(b.params.tau_s()), 5, 0),
                fmt_opt(b.sigma_smoothed_m, 16, 3),
                fmt_opt(b.mean_cmc_m, 10, 3),
                if flags.is_empty() { "-" } else { &flags }
            );
        }
    }
    for s in &c.skipped {
        let _ = writeln!(
            t,
            "  left out: {} bin {:.1}° ({} samples): {:?}",
            s.key, s.elevation_deg, s.n_samples, s.reason
        );
    }
    t
}
