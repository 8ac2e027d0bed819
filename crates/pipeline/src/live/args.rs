//! The engine options of `solve` that apply to a stream.

use std::path::PathBuf;

use crate::run::RunArgs;

/// The engine options of `solve` that apply to a stream (no files of observations, navigation or
/// precise products: those come in the stream), with `solve`'s names, help and defaults
/// (copied from [`RunArgs`]; `tests/rtcm.rs::issue_24_live_takes_solves_engine_options`
/// compares the two helps option by option).
#[derive(clap::Args, Debug, Clone)]
pub struct EngineArgs {
    /// Calibration table (JSON, docs/calibration-table.md); the built-in generic table if absent.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Code/phase combination.
    #[arg(long, default_value = "iono-free", value_parser = ["iono-free", "divergence-free", "single"])]
    pub combination: String,
    /// Constellations, by RINEX letter (G, R, E, C, J) or `all`.
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    pub systems: Vec<String>,
    /// Use BeiDou geostationary satellites (C01-C05, C59-C63); off by default.
    #[arg(long)]
    pub beidou_geo: bool,
    /// Hatch filter time constant T (s), within (0, 3600].
    #[arg(long, default_value_t = 100.0)]
    pub smoothing_s: f64,
    /// Elevation mask (deg), within [-5, 90).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub elevation_mask_deg: f64,
    /// Signal choice per constellation, e.g. `G=C1C+C5X`, `E=C1X+C7X` (repeatable, once per
    /// constellation): an iono-free pair of pseudorange codes on two bands, or one code for
    /// single/divergence-free, as RINEX 3.05/4.01 define them (docs/solve.md, "Signals").
    #[arg(long = "signals", num_args = 1.., action = clap::ArgAction::Append)]
    pub signals: Vec<String>,
    /// Loss-of-lock flags (LLI): `first-of-run` restarts a filter at the first flagged epoch of a
    /// run and, on the epochs right after, only when the geometry-free or Melbourne-Wübbena test
    /// sees a jump (some converters flag every epoch of long arcs); `every-flag` restarts at
    /// each flag (docs/solve.md, "Loss-of-lock flags").
    #[arg(long, default_value = "first-of-run", value_parser = ["first-of-run", "every-flag"])]
    pub lli: String,
    /// Signal-in-space σ per constellation (m, within [0, 100]), e.g. `G=0.6,E=0.25`; BeiDou per
    /// orbit type with `C:MEO=`, `C:IGSO=`, `C:GEO=` (`C=` sets all three).
    #[arg(long, value_delimiter = ',')]
    pub sis_sigma: Vec<String>,
    /// Single-frequency ionosphere residual σ as a share of the Klobuchar delay, within [0, 2].
    #[arg(long, default_value_t = pvt::engine::DEFAULT_IONO_RESIDUAL_SHARE)]
    pub iono_residual_share: f64,
    /// Zenith troposphere residual σ after the model (m, within [0, 2.5]: the whole zenith
    /// delay), mapped with the elevation.
    #[arg(long, default_value_t = pvt::engine::DEFAULT_TROPO_ZENITH_SIGMA_M)]
    pub tropo_zenith_sigma_m: f64,
    /// Horizontal protection-level factor K_H, within (0, 20].
    #[arg(long, default_value_t = 6.0)]
    pub k_h: f64,
    /// Vertical protection-level factor K_V, within (0, 20].
    #[arg(long, default_value_t = 5.33)]
    pub k_v: f64,
    /// False-alarm probability of the residual fault test, within [0, 0.5) (0 turns detection
    /// off).
    #[arg(long, default_value_t = 1e-5)]
    pub pfa: f64,
    /// Fault-mode protection levels (solution separation, docs/algorithms/fault-mode-pl.md):
    /// `after-exclusion` (on the solution left after an exclusion), `always` (every epoch; the
    /// separation test also detects) or `off`.
    #[arg(long, default_value = "after-exclusion", value_parser = ["off", "after-exclusion", "always"])]
    pub fault_mode_pl: String,
    /// Prior probability of a fault on one satellite per epoch, per constellation, within
    /// (0, 0.5), e.g. `G=1e-5,E=3e-5` (default 1e-5 each).
    #[arg(long, value_delimiter = ',')]
    pub p_sat: Vec<String>,
    /// Propagator of the smoothed-range σ: `simplified` (carrier noise neglected) or `exact`
    /// (with --sigma-phase-m).
    #[arg(long, default_value = "simplified", value_parser = ["simplified", "exact"])]
    pub propagator: String,
    /// White carrier noise σ_Φ of the smoothed phase combination (m, within [0, 1]) for
    /// `--propagator exact`.
    #[arg(long, default_value_t = 0.0)]
    pub sigma_phase_m: f64,
    /// Solid Earth tide (IERS 2010, docs/solve.md "Solid Earth tide"): `on` corrects the
    /// ranges for the antenna's tidal displacement, so that the solution is the conventional
    /// tide-free position of the truth coordinates; `off` gives the instantaneous one.
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    pub solid_tide: String,
    /// Truth: the marker's ECEF position `X,Y,Z` (m, negative values as they are:
    /// `--truth -1288398.574,...`), within 1 km below and 10 km above the WGS-84 ellipsoid; the
    /// header antenna offset is added.
    #[arg(long, conflicts_with = "truth_csv", allow_hyphen_values = true)]
    pub truth: Option<String>,
    /// Truth from a station CSV (station,obs_date,X_m,Y_m,Z_m,...), matched by marker and date.
    #[arg(long)]
    pub truth_csv: Option<PathBuf>,
}

impl EngineArgs {
    /// The `solve` options these are (no files; the real-time ephemeris rule).
    pub fn run_args(&self) -> RunArgs {
        RunArgs {
            obs: Vec::new(),
            nav: Vec::new(),
            sp3: None,
            clk: Vec::new(),
            bias: Vec::new(),
            bias_outside_validity: false,
            continuous: false,
            antex: Vec::new(),
            lli: self.lli.clone(),
            fault_mode_pl: self.fault_mode_pl.clone(),
            p_sat: self.p_sat.clone(),
            propagator: self.propagator.clone(),
            sigma_phase_m: self.sigma_phase_m,
            solid_tide: self.solid_tide.clone(),
            calibration: self.calibration.clone(),
            combination: self.combination.clone(),
            systems: self.systems.clone(),
            beidou_geo: self.beidou_geo,
            smoothing_s: self.smoothing_s,
            elevation_mask_deg: self.elevation_mask_deg,
            signals: self.signals.clone(),
            ephemeris: "transmitted".into(),
            sis_sigma: self.sis_sigma.clone(),
            iono_residual_share: self.iono_residual_share,
            tropo_zenith_sigma_m: self.tropo_zenith_sigma_m,
            k_h: self.k_h,
            k_v: self.k_v,
            pfa: self.pfa,
            truth: self.truth.clone(),
            truth_csv: self.truth_csv.clone(),
        }
    }
}
