//! The options of a positioning run (the CLI arguments of `solve`, `compare`, `monitor`), checked.

use std::path::{Path, PathBuf};

use anyhow::bail;
use obs::Constellation;

use pvt::engine::EpochResult;
use stochastic::Combination;

use super::*;

/// Declares the options of a positioning run once, as two clap structs: [`RunArgs`] (files,
/// engine options, the broadcast ephemeris rule) and [`EngineArgs`] (the engine options alone,
/// `live`'s: no files, the rule `transmitted`), in the same order, so that `--help` of `solve`
/// and `live` list them as they always have (`--ephemeris` between `--signals` and `--lli`).
macro_rules! run_options {
    (
        files { $( $(#[$fm:meta])* $f:ident : $ft:ty, )* }
        engine { $( $(#[$hm:meta])* $h:ident : $ht:ty, )* }
        rule { $(#[$em:meta])* $e:ident : $et:ty = $stream_rule:expr, }
        engine { $( $(#[$tm:meta])* $t:ident : $tt:ty, )* }
    ) => {
        /// Options shared by the positioning commands.
        #[derive(clap::Args, Debug, Clone)]
        pub struct RunArgs {
            $( $(#[$fm])* pub $f: $ft, )*
            $( $(#[$hm])* pub $h: $ht, )*
            $(#[$em])* pub $e: $et,
            $( $(#[$tm])* pub $t: $tt, )*
        }

        /// The engine options of `solve` that apply to a stream (no files of observations,
        /// navigation or precise products: those come in the stream), with `solve`'s names,
        /// help and defaults (one declaration with [`RunArgs`]).
        #[derive(clap::Args, Debug, Clone)]
        pub struct EngineArgs {
            $( $(#[$hm])* pub $h: $ht, )*
            $( $(#[$tm])* pub $t: $tt, )*
        }

        impl EngineArgs {
            /// The `solve` options these are (no files; the real-time ephemeris rule).
            #[allow(clippy::clone_on_copy)]
            pub fn run_args(&self) -> RunArgs {
                RunArgs {
                    $( $f: Default::default(), )*
                    $( $h: self.$h.clone(), )*
                    $e: $stream_rule,
                    $( $t: self.$t.clone(), )*
                }
            }
        }
    };
}

run_options! {
    files {
    /// Observation file (RINEX 2/3/4, CRINEX, gzip). `solve` takes many: files, directories
    /// (their observation files) or quoted globs, one independent job each (see --out-dir).
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    obs: Vec<PathBuf>,
    /// Navigation files (RINEX 2/3/4, gzip), directories or quoted globs; several days merge
    /// and each epoch takes the ephemeris valid then.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    nav: Vec<PathBuf>,
    /// Precise orbits and clocks (SP3-c/d) instead of the broadcast ones.
    #[arg(long)]
    sp3: Option<PathBuf>,
    /// RINEX clock files (2.00-3.04, gzip) whose satellite clocks replace the SP3 ones (needs
    /// --sp3; several days merge): linear between records, across at most 2 missing records.
    /// σ_SIS then defaults to the precise products' table (docs/solve.md, "Precise products").
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    clk: Vec<PathBuf>,
    /// ANTEX files (igs20.atx, gzip) whose satellite antenna offsets move the SP3 centre of mass
    /// to the phase centre of the signals in use (needs --sp3): precise clocks are consistent
    /// with them (docs/algorithms/orbits.md, "Antenna offsets"). A satellite without an entry
    /// has no state and is reported.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, requires = "sp3")]
    antex: Vec<PathBuf>,
    /// Bias-SINEX 1.00 code-bias files (OSB/DSB): each code is referred to the code its
    /// satellite clock is defined for (docs/algorithms/biases.md).
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    bias: Vec<PathBuf>,
    /// Apply the --bias values also outside their validity intervals (the nearest interval's
    /// value: a bias file of another day; satellite code biases drift slowly).
    #[arg(long, requires = "bias")]
    bias_outside_validity: bool,
    /// The --obs files are consecutive parts of one session (hourly or 15-min files of one
    /// station, in time order): one stream, the filters carried across the file boundaries.
    /// Each file must have the first one's marker, antenna offset and observation codes.
    #[arg(long)]
    continuous: bool,
    }
    engine {
    /// Calibration table (JSON, docs/calibration-table.md); the built-in generic table if absent.
    #[arg(long)]
    calibration: Option<PathBuf>,
    /// Code/phase combination.
    #[arg(long, default_value = "iono-free", value_parser = ["iono-free", "divergence-free", "single"])]
    combination: String,
    /// Constellations, by RINEX letter (G, R, E, C, J) or `all`.
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    systems: Vec<String>,
    /// Use BeiDou geostationary satellites (C01-C05, C59-C63); off by default.
    #[arg(long)]
    beidou_geo: bool,
    /// Hatch filter time constant T (s), within (0, 3600].
    #[arg(long, default_value_t = 100.0)]
    smoothing_s: f64,
    /// Elevation mask (deg), within [-5, 90).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    elevation_mask_deg: f64,
    /// Signal choice per constellation, e.g. `G=C1C+C5X`, `E=C1X+C7X` (repeatable, once per
    /// constellation): an iono-free pair of pseudorange codes on two bands, or one code for
    /// single/divergence-free, as RINEX 3.05/4.01 define them (docs/solve.md, "Signals").
    #[arg(long = "signals", num_args = 1.., action = clap::ArgAction::Append)]
    signals: Vec<String>,
    }
    rule {
    /// Broadcast ephemeris rule: `transmitted-first` (post-processing: the nearest healthy
    /// ephemeris within its fit interval among those already transmitted, else the nearest not
    /// yet transmitted), `nearest` (transmitted or not) or `transmitted` (real time: only
    /// ephemerides already transmitted at the epoch).
    #[arg(long, default_value = "transmitted-first", value_parser = ["transmitted-first", "nearest", "transmitted"])]
    ephemeris: String = "transmitted".into(),
    }
    engine {
    /// Loss-of-lock flags (LLI): `first-of-run` restarts a filter at the first flagged epoch of a
    /// run and, on the epochs right after, only when the geometry-free or Melbourne-Wübbena test
    /// sees a jump (some converters flag every epoch of long arcs); `every-flag` restarts at
    /// each flag (docs/solve.md, "Loss-of-lock flags").
    #[arg(long, default_value = "first-of-run", value_parser = ["first-of-run", "every-flag"])]
    lli: String,
    /// Signal-in-space σ per constellation (m, within [0, 100]), e.g. `G=0.6,E=0.25`; BeiDou per
    /// orbit type with `C:MEO=`, `C:IGSO=`, `C:GEO=` (`C=` sets all three).
    #[arg(long, value_delimiter = ',')]
    sis_sigma: Vec<String>,
    /// Single-frequency ionosphere residual σ as a share of the Klobuchar delay, within [0, 2].
    #[arg(long, default_value_t = pvt::engine::DEFAULT_IONO_RESIDUAL_SHARE)]
    iono_residual_share: f64,
    /// Zenith troposphere residual σ after the model (m, within [0, 2.5]: the whole zenith
    /// delay), mapped with the elevation.
    #[arg(long, default_value_t = pvt::engine::DEFAULT_TROPO_ZENITH_SIGMA_M)]
    tropo_zenith_sigma_m: f64,
    /// Horizontal protection-level factor K_H, within (0, 20].
    #[arg(long, default_value_t = 6.0)]
    k_h: f64,
    /// Vertical protection-level factor K_V, within (0, 20].
    #[arg(long, default_value_t = 5.33)]
    k_v: f64,
    /// False-alarm probability of the residual fault test, within [0, 0.5) (0 turns detection
    /// off).
    #[arg(long, default_value_t = 1e-5)]
    pfa: f64,
    /// Fault-mode protection levels (solution separation, docs/algorithms/fault-mode-pl.md):
    /// `after-exclusion` (on the solution left after an exclusion), `always` (every epoch; the
    /// separation test also detects) or `off`.
    #[arg(long, default_value = "after-exclusion", value_parser = ["off", "after-exclusion", "always"])]
    fault_mode_pl: String,
    /// Prior probability of a fault on one satellite per epoch, per constellation, within
    /// (0, 0.5), e.g. `G=1e-5,E=3e-5` (default 1e-5 each).
    #[arg(long, value_delimiter = ',')]
    p_sat: Vec<String>,
    /// Propagator of the smoothed-range σ: `simplified` (carrier noise neglected) or `exact`
    /// (with --sigma-phase-m).
    #[arg(long, default_value = "simplified", value_parser = ["simplified", "exact"])]
    propagator: String,
    /// White carrier noise σ_Φ of the smoothed phase combination (m, within [0, 1]) for
    /// `--propagator exact`.
    #[arg(long, default_value_t = 0.0)]
    sigma_phase_m: f64,
    /// Solid Earth tide (IERS 2010, docs/solve.md "Solid Earth tide"): `on` corrects the
    /// ranges for the antenna's tidal displacement, so that the solution is the conventional
    /// tide-free position of the truth coordinates; `off` gives the instantaneous one.
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    solid_tide: String,
    /// Truth: the marker's ECEF position `X,Y,Z` (m, negative values as they are:
    /// `--truth -1288398.574,...`), within 1 km below and 10 km above the WGS-84 ellipsoid; the
    /// header antenna offset is added.
    #[arg(long, conflicts_with = "truth_csv", allow_hyphen_values = true)]
    truth: Option<String>,
    /// Truth from a station CSV (station,obs_date,X_m,Y_m,Z_m,...), matched by marker and date.
    #[arg(long)]
    truth_csv: Option<PathBuf>,
    }
}

/// One epoch of output.
#[derive(Debug, Clone)]
pub struct Row {
    /// The engine's result.
    pub result: EpochResult,
    /// ENU error against the truth (m).
    pub error_enu_m: Option<[f64; 3]>,
}

impl RunArgs {
    /// The one observation file of a command that takes one.
    pub fn obs_path(&self) -> anyhow::Result<&Path> {
        match self.obs.as_slice() {
            [one] => Ok(one),
            [first, ..] if self.continuous => Ok(first),
            _ => bail!(
                "--obs: this command takes one observation file, got {} (batches of files: \
                 solve and calibrate)",
                self.obs.len()
            ),
        }
    }
}

/// The constellations the engine positions with (`--systems all`).
pub const POSITIONED: [Constellation; 5] = [
    Constellation::Gps,
    Constellation::Glonass,
    Constellation::Galileo,
    Constellation::BeiDou,
    Constellation::Qzss,
];
/// Records every input file of a run (observation and navigation files as expanded, SP3,
/// calibration table, truth CSV) as one that no output may replace ([`crate::output`]).
pub fn protect_inputs(args: &RunArgs) -> anyhow::Result<()> {
    expand_inputs(&args.obs, FileKind::Observation)?;
    expand_inputs(&args.nav, FileKind::Navigation)?;
    crate::output::protect(
        args.sp3
            .iter()
            .chain(&args.calibration)
            .chain(&args.truth_csv)
            .map(PathBuf::as_path),
    );
    Ok(())
}

/// Parses `G,E` into constellations.
pub fn parse_systems(list: &[String]) -> anyhow::Result<Vec<Constellation>> {
    let mut out = Vec::new();
    for s in list {
        let s = s.trim();
        let mut chars = s.chars();
        if s.eq_ignore_ascii_case("all") {
            for sys in POSITIONED {
                if !out.contains(&sys) {
                    out.push(sys);
                }
            }
            continue;
        }
        let (Some(c), None) = (chars.next(), chars.next()) else {
            bail!("unknown constellation {s:?}: use RINEX letters G, R, E, C, J or all");
        };
        match Constellation::from_letter(c) {
            Some(sys) if POSITIONED.contains(&sys) => {
                if out.contains(&sys) {
                    bail!("--systems: {sys} given twice");
                }
                out.push(sys)
            }
            _ => bail!(
                "constellation {s:?} is not positioned by this engine: use G, R, E, C, J or all"
            ),
        }
    }
    if out.is_empty() {
        bail!("no constellation given");
    }
    out.dedup();
    Ok(out)
}

pub(crate) fn parse_combination(text: &str) -> anyhow::Result<Combination> {
    text.parse::<Combination>()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))
}
