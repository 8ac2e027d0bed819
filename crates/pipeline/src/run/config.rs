//! The engine configuration from the options: ranges of valid values and the checks that name the option.

use anyhow::{bail, Context};
use obs::ObsHeader;

use pvt::engine::{EngineConfig, SisSigma, Weighting};
use pvt::SolverConfig;
use stochastic::CalibrationTable;

use crate::truth;

use super::*;

/// Largest Hatch time constant accepted (s): an hour (T is 100 s in common use, a few hundred
/// at most).
pub const MAX_SMOOTHING_S: f64 = 3600.0;
/// Largest protection-level or alarm factor K accepted (K = 6.1 is a 10⁻⁹ two-sided normal
/// tail; 20 leaves room for any integrity requirement).
pub const MAX_PL_FACTOR: f64 = 20.0;
/// Largest signal-in-space σ accepted (m): a broadcast orbit/clock 100 m off is a fault, not
/// a σ.
pub const MAX_SIS_SIGMA_M: f64 = 100.0;
/// Largest zenith troposphere residual σ (m): the whole zenith delay is about 2.3 m.
pub const MAX_TROPO_ZENITH_SIGMA_M: f64 = 2.5;
/// Largest single-frequency ionosphere residual as a share of the Klobuchar delay.
pub const MAX_IONO_RESIDUAL_SHARE: f64 = 2.0;

/// The physical range of a numeric option (issue 17: a value outside it is refused, never
/// turned into inf, NaN or invalid epochs).
#[derive(Debug, Clone, Copy)]
pub struct Range {
    lo: f64,
    hi: f64,
    lo_open: bool,
    hi_open: bool,
}

impl Range {
    /// [lo, hi].
    pub fn closed(lo: f64, hi: f64) -> Range {
        Range {
            lo,
            hi,
            lo_open: false,
            hi_open: false,
        }
    }
    /// (lo, hi].
    pub fn above(lo: f64, hi: f64) -> Range {
        Range {
            lo,
            hi,
            lo_open: true,
            hi_open: false,
        }
    }
    /// [lo, hi).
    pub fn below(lo: f64, hi: f64) -> Range {
        Range {
            lo,
            hi,
            lo_open: false,
            hi_open: true,
        }
    }
    fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        v.is_finite() && above && below
    }
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (l, r) = (
            if self.lo_open { '(' } else { '[' },
            if self.hi_open { ')' } else { ']' },
        );
        write!(f, "{l}{}, {}{r}", self.lo, self.hi)
    }
}

/// Refuses `value` of `option` outside `range`: one line naming both.
pub fn check_range(option: &str, value: f64, range: Range) -> anyhow::Result<()> {
    if !range.contains(value) {
        // 1e308 as the user typed it, not as 309 digits.
        let shown = if value.is_finite() && value != 0.0 && !(1e-4..1e6).contains(&value.abs()) {
            format!("{value:e}")
        } else {
            format!("{value}")
        };
        bail!("{option} {shown}: outside its range {range}");
    }
    Ok(())
}

/// Builds the engine configuration from the options.
pub fn engine_config(
    args: &RunArgs,
    weighting: Weighting,
    klobuchar: Option<([f64; 4], [f64; 4])>,
) -> anyhow::Result<EngineConfig> {
    // With clock files the precise products' σ_SIS; SP3 alone keeps the broadcast table (its
    // 5-15 min clocks are interpolated).
    let mut sis = if args.clk.is_empty() {
        SisSigma::broadcast_default()
    } else {
        SisSigma::precise_default()
    };
    // `C:IGSO=4.7` sets one BeiDou orbit type; `C=...` every type.
    let (orbit_items, system_items): (Vec<String>, Vec<String>) = args
        .sis_sigma
        .iter()
        .cloned()
        .partition(|item| item.split_once('=').is_some_and(|(k, _)| k.contains(':')));
    let sis_value = |key: &str, v: &str| -> anyhow::Result<f64> {
        let x: f64 = v
            .parse()
            .with_context(|| format!("--sis-sigma: cannot read {v:?} as metres"))?;
        check_range(
            &format!("--sis-sigma {key}"),
            x,
            Range::closed(0.0, MAX_SIS_SIGMA_M),
        )?;
        Ok(x)
    };
    for (s, v) in parse_kv(&system_items, "--sis-sigma")? {
        sis.set(s, sis_value(&s.to_string(), &v)?);
    }
    for item in &orbit_items {
        let (k, v) = item.split_once('=').unwrap_or((item, ""));
        let orbit = match k.trim() {
            "C:MEO" => pvt::BeiDouOrbit::Meo,
            "C:IGSO" => pvt::BeiDouOrbit::Igso,
            "C:GEO" => pvt::BeiDouOrbit::Geo,
            other => bail!(
                "--sis-sigma: unknown orbit type {other:?} (valid: C:MEO, C:IGSO, C:GEO, or a \
                 constellation letter)"
            ),
        };
        sis.set_beidou(orbit, sis_value(k.trim(), v)?);
    }
    let systems = parse_systems(&args.systems)?;
    let combination = parse_combination(&args.combination)?;
    let signal_override = parse_signals(&args.signals, &systems, combination)?;
    for (name, v, range) in [
        (
            "--smoothing-s",
            args.smoothing_s,
            Range::above(0.0, MAX_SMOOTHING_S),
        ),
        ("--k-h", args.k_h, Range::above(0.0, MAX_PL_FACTOR)),
        ("--k-v", args.k_v, Range::above(0.0, MAX_PL_FACTOR)),
        (
            "--tropo-zenith-sigma-m",
            args.tropo_zenith_sigma_m,
            Range::closed(0.0, MAX_TROPO_ZENITH_SIGMA_M),
        ),
        (
            "--iono-residual-share",
            args.iono_residual_share,
            Range::closed(0.0, MAX_IONO_RESIDUAL_SHARE),
        ),
        (
            "--elevation-mask-deg",
            args.elevation_mask_deg,
            Range::below(-5.0, 90.0),
        ),
        ("--pfa", args.pfa, Range::below(0.0, 0.5)),
    ] {
        check_range(name, v, range)?;
    }
    let mut config = EngineConfig::new(systems, combination, weighting);
    config.smoothing_s = args.smoothing_s;
    config.elevation_mask_deg = args.elevation_mask_deg;
    config.sis = sis;
    config.tropo_zenith_sigma_m = args.tropo_zenith_sigma_m;
    config.iono_residual_share = args.iono_residual_share;
    let mut solver = SolverConfig::default();
    solver.k_h = args.k_h;
    solver.k_v = args.k_v;
    solver.p_false_alarm = (args.pfa > 0.0).then_some(args.pfa);
    solver.exclude = true;
    solver.fault_mode = match args.fault_mode_pl.as_str() {
        "off" => pvt::FaultModeUse::Off,
        "always" => pvt::FaultModeUse::Always,
        _ => pvt::FaultModeUse::AfterExclusion,
    };
    for (s, v) in parse_kv(&args.p_sat, "--p-sat")? {
        let p: f64 = v
            .parse()
            .with_context(|| format!("--p-sat: cannot read {v:?} as a probability"))?;
        if !(p.is_finite() && p > 0.0 && p < 0.5) {
            bail!("--p-sat {s}: {p} is not within (0, 0.5)");
        }
        if let Some(slot) = solver.fault_model.p_sat.get_mut(s.index()) {
            *slot = p;
        }
    }
    config.solver = solver;
    config.propagator = parse_form(&args.propagator)?;
    check_range(
        "--sigma-phase-m",
        args.sigma_phase_m,
        Range::closed(0.0, 1.0),
    )?;
    config.sigma_phase_m = args.sigma_phase_m;
    // The value parser admits only `on` and `off`.
    config.solid_tide = args.solid_tide == "on";
    config.signal_override = signal_override;
    config.klobuchar = klobuchar;
    config.beidou_geo = args.beidou_geo;
    // The value parser admits only the rules' names.
    config.lli = smooth::LliRule::from_name(&args.lli).unwrap_or_default();
    Ok(config)
}

/// The truth at the antenna reference point, from `--truth` or `--truth-csv` (whose rows
/// [`Inputs::load`] has read).
pub fn resolve_truth(
    args: &RunArgs,
    header: &ObsHeader,
    rows: Option<&[truth::StationRow]>,
) -> anyhow::Result<Option<[f64; 3]>> {
    let marker = if let Some(t) = &args.truth {
        let xyz = truth::parse_xyz(t).context("--truth")?;
        truth::check_near_surface(xyz).context("--truth")?;
        Some(xyz)
    } else if let (Some(p), Some(rows)) = (&args.truth_csv, rows) {
        // A header without a first epoch is the observation file's problem, a missing row the
        // CSV's.
        let row = truth::row_for(rows, header).map_err(|why| match header.time_of_first_obs {
            None => anyhow::anyhow!(
                "{}: {why}",
                args.obs_path().map_or_else(
                    |_| "the observation file".into(),
                    |p| p.display().to_string()
                )
            ),
            Some(_) => anyhow::anyhow!("{}: {why}", p.display()),
        })?;
        Some(row.ecef_m)
    } else {
        None
    };
    Ok(marker.map(|m| truth::add_antenna_delta(m, header.antenna_delta_hen_m.unwrap_or([0.0; 3]))))
}

/// What to say when a calibration table was made at another interval than the data's: its
/// white/Gauss-Markov split holds for its own sampling, and the elevation-only σ is then the
/// model's at the run's interval ([`pvt::engine::direct_calibration_applies`]).
pub fn table_interval_note(
    table: &CalibrationTable,
    run_interval_s: Option<f64>,
) -> Option<String> {
    let (Some(table_s), Some(run_s)) = (table.interval_s(), run_interval_s) else {
        return None;
    };
    if pvt::engine::direct_calibration_applies(table, run_s, table.smoothing_s()) {
        return None;
    }
    Some(format!(
        "the table was calibrated at {table_s} s, the data are at {run_s} s: its model is used as \
         it is and the elevation-only σ is the model's at {run_s} s (calibrate at {run_s} s for \
         a table of this sampling)"
    ))
}
