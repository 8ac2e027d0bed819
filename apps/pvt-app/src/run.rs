//! The shared positioning run behind `solve`, `compare`, `monitor` and `demo`: load navigation,
//! open observations, build the engine, stream epochs, collect one row per epoch.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::{Constellation, ObsEpoch, ObsHeader};

use pvt::engine::{Engine, EngineConfig, EpochResult, SisSigma, Weighting};
use pvt::{EphemerisStore, OrbitSource, PreciseOrbits, SolverConfig};
use stochastic::{CalibrationTable, Combination};

use crate::truth;

/// Options shared by the positioning commands.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Observation file (RINEX 2/3/4, CRINEX, gzip). `solve` takes many: files, directories
    /// (their observation files) or quoted globs, one independent job each (see --out-dir).
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    pub obs: Vec<PathBuf>,
    /// Navigation files (RINEX 2/3/4, gzip), directories or quoted globs; several days merge
    /// and each epoch takes the ephemeris valid then.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    pub nav: Vec<PathBuf>,
    /// Precise orbits and clocks (SP3-c/d) instead of the broadcast ones.
    #[arg(long)]
    pub sp3: Option<PathBuf>,
    /// RINEX clock files (2.00-3.04, gzip) whose satellite clocks replace the SP3 ones (needs
    /// --sp3; several days merge): linear between records, across at most 2 missing records.
    /// σ_SIS then defaults to the precise products' table (docs/solve.md, "Precise products").
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    pub clk: Vec<PathBuf>,
    /// ANTEX files (igs20.atx, gzip) whose satellite antenna offsets move the SP3 centre of mass
    /// to the phase centre of the signals in use (needs --sp3): precise clocks are consistent
    /// with them (docs/algorithms/orbits.md, "Antenna offsets"). A satellite without an entry
    /// has no state and is reported.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, requires = "sp3")]
    pub antex: Vec<PathBuf>,
    /// Bias-SINEX 1.00 code-bias files (OSB/DSB): each code is referred to the code its
    /// satellite clock is defined for (docs/algorithms/biases.md).
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    pub bias: Vec<PathBuf>,
    /// Apply the --bias values also outside their validity intervals (the nearest interval's
    /// value: a bias file of another day; satellite code biases drift slowly).
    #[arg(long, requires = "bias")]
    pub bias_outside_validity: bool,
    /// The --obs files are consecutive parts of one session (hourly or 15-min files of one
    /// station, in time order): one stream, the filters carried across the file boundaries.
    /// Each file must have the first one's marker, antenna offset and observation codes.
    #[arg(long)]
    pub continuous: bool,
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
    /// Broadcast ephemeris rule: `transmitted-first` (post-processing: the nearest healthy
    /// ephemeris within its fit interval among those already transmitted, else the nearest not
    /// yet transmitted), `nearest` (transmitted or not) or `transmitted` (real time: only
    /// ephemerides already transmitted at the epoch).
    #[arg(long, default_value = "transmitted-first", value_parser = ["transmitted-first", "nearest", "transmitted"])]
    pub ephemeris: String,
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

fn parse_combination(text: &str) -> anyhow::Result<Combination> {
    text.parse::<Combination>()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))
}

/// Merged navigation files: one ephemeris store over all of them (several days, several
/// stations' files), and what each file said of the ionosphere.
pub struct Navigation {
    /// Every ephemeris of the files, by satellite (exact repeats once).
    pub store: EphemerisStore,
    /// Per file: its ephemerides' reference-time span and its GPS Klobuchar coefficients.
    files: Vec<NavSpan>,
    /// The T_GD and ISC terms of the GPS/QZSS CNAV records of the files (RINEX 4).
    pub inter_signal: Vec<obs::nav::InterSignalCorrections>,
}

/// What a navigation file covers.
struct NavSpan {
    first: obs::Epoch,
    last: obs::Epoch,
    klobuchar: Option<([f64; 4], [f64; 4])>,
}

impl Navigation {
    /// Reads and merges navigation files, decoding the ephemerides of `systems` only (the
    /// others are never used by the run; a merged daily file is mostly SBAS and GLONASS).
    pub fn load(paths: &[PathBuf], systems: &[Constellation]) -> anyhow::Result<Navigation> {
        let mut store = EphemerisStore::new();
        let mut files = Vec::new();
        let mut empty = Vec::new();
        let mut inter_signal = Vec::new();
        let options = obs::nav::ReadOptions::systems(systems);
        for p in paths {
            let reader = read_ahead(p).with_context(|| format!("reading {}", p.display()))?;
            let nav = obs::nav::read_with(reader, &options)
                .with_context(|| format!("reading {}", p.display()))?;
            if !nav.skipped.is_empty() {
                let texts: Vec<String> = nav.skipped.iter().map(|e| e.to_string()).collect();
                eprintln!(
                    "pvt-app: {}: {} navigation record(s) skipped: {}",
                    p.display(),
                    nav.skipped.len(),
                    first_of_each_kind(&texts)
                );
            }
            let times = nav
                .ephemerides
                .iter()
                .map(|e| e.reference_time().to_system(obs::TimeSystem::Gpst));
            let (Some(first), Some(last)) = (times.clone().min(), times.max()) else {
                // A file of other constellations (a GLONASS-only RINEX 2 `g` file in a folder
                // of navigation files) is passed over; nothing usable at all is an error.
                empty.push(p.display().to_string());
                continue;
            };
            store.extend(nav.ephemerides.iter());
            inter_signal.extend_from_slice(&nav.inter_signal);
            files.push(NavSpan {
                first,
                last,
                klobuchar: nav.header_klobuchar(Constellation::Gps),
            });
        }
        let wanted: Vec<String> = systems.iter().map(|s| s.to_string()).collect();
        if files.is_empty() {
            bail!(
                "reading {}: no ephemeris of {} in the navigation files",
                empty.join(", "),
                wanted.join(", ")
            );
        }
        for name in &empty {
            eprintln!(
                "pvt-app: {name}: no ephemeris of {}, passed over",
                wanted.join(", ")
            );
        }
        let implausible: Vec<String> = store
            .implausible()
            .iter()
            .map(|(e, why)| format!("{} {}: {why}", e.sat(), e.reference_time().iso8601()))
            .collect();
        if !implausible.is_empty() {
            eprintln!(
                "pvt-app: {} implausible ephemeris record(s) skipped: {}",
                implausible.len(),
                first_of_each_kind(&implausible)
            );
        }
        Ok(Navigation {
            store,
            files,
            inter_signal,
        })
    }

    /// The GPS Klobuchar coefficients for observations starting at `t`: those of the file whose
    /// ephemerides cover `t` (the matching day of a merged set), else of the nearest file, else
    /// of the first file that has them.
    pub fn klobuchar_at(&self, t: Option<obs::Epoch>) -> Option<([f64; 4], [f64; 4])> {
        let with: Vec<&NavSpan> = self
            .files
            .iter()
            .filter(|f| f.klobuchar.is_some())
            .collect();
        let Some(t) = t.map(|t| t.to_system(obs::TimeSystem::Gpst)) else {
            return with.first().and_then(|f| f.klobuchar);
        };
        let distance_s = |f: &NavSpan| {
            if t < f.first {
                f.first.seconds_since(t)
            } else if t > f.last {
                t.seconds_since(f.last)
            } else {
                0.0
            }
        };
        with.iter()
            .min_by(|a, b| distance_s(a).total_cmp(&distance_s(b)))
            .and_then(|f| f.klobuchar)
    }
}

/// `path` decompressed on a thread of its own, a few blocks ahead of the reader: inflating a
/// daily navigation file (9 MB of text) is 40 % of reading it, and runs beside the parsing.
pub fn read_ahead(path: &Path) -> std::io::Result<std::io::BufReader<ReadAhead>> {
    use std::io::Read as _;
    const BLOCK: usize = 256 * 1024;
    let mut source = obs::open_decompressed(path)?;
    let (tx, rx) = std::sync::mpsc::sync_channel::<std::io::Result<Vec<u8>>>(4);
    std::thread::spawn(move || loop {
        let mut block = vec![0; BLOCK];
        let mut filled = 0;
        // Full blocks, so that the parser is woken once per block.
        while filled < BLOCK {
            match source.read(&mut block[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    // A damaged stream: what was decoded before the damage is read first
                    // (issue 16; an empty block would say end of file).
                    block.truncate(filled);
                    if filled > 0 {
                        let _ = tx.send(Ok(block));
                    }
                    let _ = tx.send(Err(e));
                    return;
                }
            }
        }
        block.truncate(filled);
        let end = filled == 0;
        if tx.send(Ok(block)).is_err() || end {
            return;
        }
    });
    Ok(std::io::BufReader::with_capacity(
        BLOCK,
        ReadAhead {
            blocks: rx,
            current: Vec::new(),
            at: 0,
        },
    ))
}

/// The reading end of [`read_ahead`].
pub struct ReadAhead {
    blocks: std::sync::mpsc::Receiver<std::io::Result<Vec<u8>>>,
    current: Vec<u8>,
    at: usize,
}

impl std::io::Read for ReadAhead {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.at == self.current.len() {
            match self.blocks.recv() {
                Ok(Ok(block)) => {
                    self.current = block;
                    self.at = 0;
                }
                Ok(Err(e)) => return Err(e),
                // The thread ended after the empty block: end of file.
                Err(_) => return Ok(0),
            }
        }
        let n = buf.len().min(self.current.len() - self.at);
        buf[..n].copy_from_slice(&self.current[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

/// The constellations a run positions with (their ephemerides are the ones decoded).
pub fn run_systems(args: &RunArgs) -> anyhow::Result<Vec<Constellation>> {
    parse_systems(&args.systems)
}

/// The warning for header observation codes that are not RINEX 3/4 codes (their columns are
/// skipped by the reader), naming each and its file; `None` when there are none.
pub fn skipped_codes_note(path: &Path, header: &ObsHeader) -> Option<String> {
    skipped_codes_text(header).map(|t| format!("{}: {t}", path.display()))
}

/// [`skipped_codes_note`] without the file name.
pub fn skipped_codes_text(header: &ObsHeader) -> Option<String> {
    if header.skipped_codes.is_empty() {
        return None;
    }
    let named: Vec<String> = header
        .skipped_codes
        .iter()
        .map(|c| match header.version_major {
            2 => format!("{} (line {})", c.code, c.line),
            _ => format!("{} {} (line {})", c.system.letter(), c.code, c.line),
        })
        .collect();
    let what = if header.version_major == 2 {
        "RINEX 2 observation types"
    } else {
        "RINEX 3/4 observation codes"
    };
    Some(format!(
        "header codes that are not {what}, their columns skipped: {}",
        named.join(", ")
    ))
}

/// Says on stderr how many SP3 records the reader skipped, and the first; then, per satellite,
/// the epochs it has no position or no clock at (a bad-clock marker 999999.999999, a zero
/// position, a skipped or absent record): the satellite drops out of the run there.
pub fn report_skipped_sp3(path: &Path, sp3: &obs::sp3::Sp3) {
    if let Some(first) = sp3.skipped.first() {
        eprintln!(
            "pvt-app: {}: {} SP3 record(s) skipped, the first at {first}",
            path.display(),
            sp3.skipped.len()
        );
    }
    let gaps = sp3_gaps(sp3);
    if !gaps.is_empty() {
        eprintln!(
            "pvt-app: {}: satellites without a position or clock at some epochs (not used \
             there): {}",
            path.display(),
            gaps.join("; ")
        );
    }
}

/// Per satellite of `sp3` with epochs lacking a position or a clock, satellites with the same
/// gaps together: `G05 G07: 12 of 288 epochs (2023-01-01T10:00:00 to 2023-01-01T10:55:00)`.
pub fn sp3_gaps(sp3: &obs::sp3::Sp3) -> Vec<String> {
    let mut groups: Vec<(String, Vec<String>)> = Vec::new();
    for sat in sp3.satellites() {
        let Some(points) = sp3.series(sat) else {
            continue;
        };
        let missing: Vec<obs::Epoch> = points
            .iter()
            .zip(&sp3.epochs)
            .filter(|(p, _)| p.pos_m.is_none() || p.clock_s.is_none())
            .map(|(_, t)| *t)
            .collect();
        if let (Some(a), Some(b)) = (missing.first(), missing.last()) {
            let when = if a == b {
                a.iso8601()
            } else {
                format!("{} to {}", a.iso8601(), b.iso8601())
            };
            let gaps = format!("{} of {} epochs ({when})", missing.len(), sp3.epochs.len());
            match groups.iter_mut().find(|(g, _)| *g == gaps) {
                Some((_, sats)) => sats.push(sat.to_string()),
                None => groups.push((gaps, vec![sat.to_string()])),
            }
        }
    }
    groups
        .into_iter()
        .map(|(gaps, sats)| format!("{}: {gaps}", sats.join(" ")))
        .collect()
}

/// Reads the SP3 file and the clock files of a run: `None` without `--sp3`; clock files
/// without `--sp3` are a usage error.
pub fn load_precise(sp3: Option<&Path>, clk: &[PathBuf]) -> anyhow::Result<Option<PreciseOrbits>> {
    let Some(p) = sp3 else {
        if let Some(c) = clk.first() {
            bail!(
                "--clk {}: clock files replace the clocks of precise orbits: give --sp3 too",
                c.display()
            );
        }
        return Ok(None);
    };
    // Inputs no output may replace (issue 17).
    crate::output::protect(std::iter::once(p).chain(clk.iter().map(PathBuf::as_path)));
    let r = obs::open_decompressed(p).with_context(|| format!("reading {}", p.display()))?;
    let sp3 = obs::sp3::read(r).with_context(|| format!("reading {}", p.display()))?;
    report_skipped_sp3(p, &sp3);
    let orbits = PreciseOrbits::new(&sp3, pvt::PRECISE_DEFAULT_NODES);
    if clk.is_empty() {
        return Ok(Some(orbits));
    }
    let mut files = Vec::new();
    for c in clk {
        let r = obs::open_decompressed(c).with_context(|| format!("reading {}", c.display()))?;
        let file = obs::clk::read(r).with_context(|| format!("reading {}", c.display()))?;
        if let Some(first) = file.skipped.first() {
            eprintln!(
                "pvt-app: {}: {} clock record(s) skipped, the first at {first}",
                c.display(),
                file.skipped.len()
            );
        }
        if file.satellites().next().is_none() {
            bail!("reading {}: no satellite clock (AS) record", c.display());
        }
        files.push(file);
    }
    Ok(Some(orbits.with_clocks(pvt::PreciseClocks::new(&files))))
}

/// Reads the ANTEX files of `--antex` (`None` without any): a file without a satellite antenna
/// is refused; skipped antennas are reported.
pub fn load_antennas(paths: &[PathBuf]) -> anyhow::Result<Option<pvt::SatelliteAntennas>> {
    if paths.is_empty() {
        return Ok(None);
    }
    crate::output::protect(paths.iter().map(PathBuf::as_path));
    let mut files = Vec::new();
    for p in paths {
        let r = obs::open_decompressed(p).with_context(|| format!("reading {}", p.display()))?;
        let file = obs::antex::read(r).with_context(|| format!("reading {}", p.display()))?;
        if let Some(first) = file.skipped.first() {
            eprintln!(
                "pvt-app: {}: {} satellite antenna(s) skipped, the first at {first}",
                p.display(),
                file.skipped.len()
            );
        }
        if file.satellites.is_empty() {
            bail!(
                "reading {}: no satellite antenna (an ANTEX file with satellite entries, such                  as igs20.atx, is needed)",
                p.display()
            );
        }
        files.push(file);
    }
    Ok(Some(pvt::SatelliteAntennas::new(&files)))
}

/// Reads the Bias-SINEX files of `--bias` (`None` without any).
pub fn load_biases(paths: &[PathBuf]) -> anyhow::Result<Option<pvt::CodeBiases>> {
    if paths.is_empty() {
        return Ok(None);
    }
    let mut files = Vec::new();
    for p in paths {
        let r = obs::open_decompressed(p).with_context(|| format!("reading {}", p.display()))?;
        let file = obs::bias::read(r).with_context(|| format!("reading {}", p.display()))?;
        if let Some(first) = file.skipped.first() {
            eprintln!(
                "pvt-app: {}: {} bias record(s) skipped, the first at {first}",
                p.display(),
                file.skipped.len()
            );
        }
        if file.satellites().is_empty() {
            bail!("reading {}: no satellite OSB or DSB record", p.display());
        }
        files.push(file);
    }
    Ok(Some(pvt::CodeBiases::new(files)))
}

/// Loads a calibration table, or the built-in one.
pub fn load_table(path: Option<&Path>) -> anyhow::Result<CalibrationTable> {
    crate::output::protect(path);
    match path {
        None => Ok(CalibrationTable::builtin_default()),
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            let file: stochastic::format::TableFile = serde_json::from_str(&text)
                .with_context(|| format!("reading {}: not a calibration table", p.display()))?;
            CalibrationTable::try_from(file).with_context(|| format!("reading {}", p.display()))
        }
    }
}

fn parse_kv(list: &[String], what: &str) -> anyhow::Result<Vec<(Constellation, String)>> {
    let mut out = Vec::new();
    for item in list {
        let Some((k, v)) = item.split_once('=') else {
            bail!("{what}: expected SYSTEM=VALUE, got {item:?}")
        };
        let sys = k
            .trim()
            .chars()
            .next()
            .and_then(Constellation::from_letter)
            .filter(|_| k.trim().len() == 1)
            .with_context(|| format!("{what}: unknown constellation {k:?}"))?;
        out.push((sys, v.trim().to_string()));
    }
    Ok(out)
}

/// `--signals` values checked: once per constellation, a constellation of the run, codes valid
/// for it by the RINEX tables ([`pvt::parse_request`]), a pair for iono-free and one code
/// otherwise.
pub fn parse_signals(
    values: &[String],
    systems: &[Constellation],
    combination: Combination,
) -> anyhow::Result<BTreeMap<Constellation, String>> {
    let mut out = BTreeMap::new();
    for (sys, spec) in parse_kv(values, "--signals")? {
        if !systems.contains(&sys) {
            let run: Vec<String> = systems.iter().map(|s| s.to_string()).collect();
            bail!(
                "--signals {sys}={spec}: {sys} is not among the run's constellations ({}; see --systems)",
                run.join(",")
            );
        }
        if out.contains_key(&sys) {
            bail!("--signals: {sys} given twice; one value per constellation");
        }
        let (_, second) =
            pvt::parse_request(sys, &spec).map_err(|e| anyhow::anyhow!("--signals {e}"))?;
        match (combination, second) {
            (Combination::IonoFree, None) => bail!(
                "--signals {sys}={spec}: iono-free needs a pair of codes on two bands; valid {sys} codes: {}",
                pvt::valid_codes_text(sys)
            ),
            (Combination::Single | Combination::DivergenceFree, Some(_)) => bail!(
                "--signals {sys}={spec}: --combination {combination} takes one code, not a pair"
            ),
            _ => {}
        }
        out.insert(sys, spec);
    }
    Ok(out)
}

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
    config.propagator = crate::cmd::validate::parse_form(&args.propagator)?;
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

/// Epochs decoded ahead of the engine (bounded: memory stays flat in file length; large enough
/// that decoding runs on while the navigation files are read).
const EPOCHS_IN_FLIGHT: usize = 512;

/// The epochs of an observation file: decoded on a thread of its own while the caller computes
/// (emptied epoch buffers are handed back for reuse), or in the caller's thread (a batch job,
/// whose parallelism is the other jobs).
pub struct EpochStream {
    header: ObsHeader,
    source: Source,
}

enum Source {
    Thread {
        epochs: std::sync::mpsc::Receiver<anyhow::Result<ObsEpoch>>,
        recycle: std::sync::mpsc::SyncSender<ObsEpoch>,
        skipped: std::sync::Arc<std::sync::atomic::AtomicUsize>,
        handle: Option<std::thread::JoinHandle<()>>,
    },
    Inline {
        reader: Box<obs::ObsReader<obs::TextReader>>,
        spare: Option<ObsEpoch>,
        shown: String,
        done: bool,
    },
}

impl EpochStream {
    /// Opens `path` and starts decoding on a thread of its own.
    pub fn open(path: &Path) -> anyhow::Result<EpochStream> {
        EpochStream::open_ahead(path, EPOCHS_IN_FLIGHT)
    }

    /// [`EpochStream::open`] with up to `in_flight` decoded epochs waiting (a batch's first
    /// jobs decode far ahead while the navigation files are read).
    pub fn open_ahead(path: &Path, in_flight: usize) -> anyhow::Result<EpochStream> {
        EpochStream::open_files(&[path.to_path_buf()], in_flight)
    }

    /// The files of one session (`--continuous`) as one stream, in the order given: each file
    /// must have the first one's marker, antenna offset and observation codes (else the stream
    /// ends with an error naming the file), and its epochs must follow the previous file's.
    pub fn open_session(paths: &[PathBuf]) -> anyhow::Result<EpochStream> {
        EpochStream::open_files(paths, EPOCHS_IN_FLIGHT)
    }

    fn open_files(paths: &[PathBuf], in_flight: usize) -> anyhow::Result<EpochStream> {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let Some(path) = paths.first() else {
            bail!("--obs: no observation file");
        };
        crate::output::protect(paths.iter().map(PathBuf::as_path));
        let mut reader = obs::open(path).with_context(|| format!("reading {}", path.display()))?;
        let header = reader.header().clone();
        let first_header = header.clone();
        let rest: Vec<PathBuf> = paths[1..].to_vec();
        let first_shown = path.display().to_string();
        let (tx, epochs) = std::sync::mpsc::sync_channel(in_flight.max(1));
        let (recycle, spare) = std::sync::mpsc::sync_channel::<ObsEpoch>(in_flight.max(1) + 2);
        let skipped = std::sync::Arc::new(AtomicUsize::new(0));
        let counter = skipped.clone();
        let handle = std::thread::spawn(move || {
            let mut shown = first_shown.clone();
            let mut earlier_skips = 0;
            let mut last: Option<obs::Epoch> = None;
            let mut next_files = rest.into_iter();
            loop {
                let mut epoch = spare.try_recv().unwrap_or_default();
                match reader.next_epoch(&mut epoch) {
                    Ok(true) => {
                        last = Some(epoch.epoch());
                        if tx.send(Ok(epoch)).is_err() {
                            return;
                        }
                    }
                    Ok(false) => {
                        earlier_skips += reader.skipped().len();
                        counter.store(earlier_skips, Ordering::Relaxed);
                        let Some(next) = next_files.next() else {
                            return;
                        };
                        let opened = obs::open(&next)
                            .with_context(|| format!("reading {}", next.display()))
                            .and_then(|r| {
                                session_mismatch(&first_header, r.header(), &first_shown, &next)
                                    .map_or(Ok(r), Err)
                            })
                            .and_then(|r| match (last, r.header().time_of_first_obs) {
                                (Some(a), Some(b)) if b <= a => Err(anyhow::anyhow!(
                                    "--continuous: {} starts at {}, not after the end of \
                                         {shown} ({}): give the files in time order",
                                    next.display(),
                                    b.iso8601(),
                                    a.iso8601()
                                )),
                                _ => Ok(r),
                            });
                        match opened {
                            Ok(r) => {
                                reader = r;
                                shown = next.display().to_string();
                            }
                            Err(e) => {
                                let _ = tx.send(Err(e));
                                return;
                            }
                        }
                    }
                    Err(e) => {
                        counter.store(earlier_skips + reader.skipped().len(), Ordering::Relaxed);
                        let _ = tx.send(Err(
                            anyhow::Error::new(e).context(format!("reading {shown}"))
                        ));
                        return;
                    }
                }
            }
        });
        Ok(EpochStream {
            header,
            source: Source::Thread {
                epochs,
                recycle,
                skipped,
                handle: Some(handle),
            },
        })
    }

    /// Opens `path` to be decoded in the caller's thread, epoch by epoch.
    pub fn open_inline(path: &Path) -> anyhow::Result<EpochStream> {
        crate::output::protect([path]);
        let reader = obs::open(path).with_context(|| format!("reading {}", path.display()))?;
        Ok(EpochStream {
            header: reader.header().clone(),
            source: Source::Inline {
                reader: Box::new(reader),
                spare: None,
                shown: path.display().to_string(),
                done: false,
            },
        })
    }

    /// The observation header.
    pub fn header(&self) -> &ObsHeader {
        &self.header
    }

    /// The next epoch, `None` at the end of the file.
    pub fn next(&mut self) -> Option<anyhow::Result<ObsEpoch>> {
        match &mut self.source {
            Source::Thread { epochs, .. } => epochs.recv().ok(),
            Source::Inline {
                reader,
                spare,
                shown,
                done,
            } => {
                if *done {
                    return None;
                }
                let mut epoch = spare.take().unwrap_or_default();
                match reader.next_epoch(&mut epoch) {
                    Ok(true) => Some(Ok(epoch)),
                    Ok(false) => {
                        *done = true;
                        None
                    }
                    Err(e) => {
                        *done = true;
                        Some(Err(
                            anyhow::Error::new(e).context(format!("reading {shown}"))
                        ))
                    }
                }
            }
        }
    }

    /// Gives a processed epoch's buffers back to the reader.
    pub fn give_back(&mut self, epoch: ObsEpoch) {
        match &mut self.source {
            Source::Thread { recycle, .. } => {
                let _ = recycle.try_send(epoch);
            }
            Source::Inline { spare, .. } => *spare = Some(epoch),
        }
    }

    /// Records the reader reported and skipped (final once `next` has returned `None`).
    pub fn skipped(&mut self) -> usize {
        match &mut self.source {
            Source::Thread {
                skipped, handle, ..
            } => {
                if let Some(h) = handle.take() {
                    let _ = h.join();
                }
                skipped.load(std::sync::atomic::Ordering::Relaxed)
            }
            Source::Inline { reader, .. } => reader.skipped().len(),
        }
    }
}

/// Why `next` cannot continue the session of `first` (`--continuous`): another marker, antenna
/// offset or observation codes would change what the filters and the truth mean.
fn session_mismatch(
    first: &ObsHeader,
    next: &ObsHeader,
    first_shown: &str,
    next_path: &Path,
) -> Option<anyhow::Error> {
    let what = if !first
        .marker_name
        .trim()
        .eq_ignore_ascii_case(next.marker_name.trim())
    {
        format!(
            "marker {:?}, not {:?}",
            next.marker_name.trim(),
            first.marker_name.trim()
        )
    } else if first.antenna_delta_hen_m != next.antenna_delta_hen_m {
        format!(
            "antenna offset {:?}, not {:?}",
            next.antenna_delta_hen_m, first.antenna_delta_hen_m
        )
    } else if let Some(sys) = Constellation::ALL
        .iter()
        .find(|&&sys| first.codes(sys) != next.codes(sys))
    {
        format!("other {sys} observation codes")
    } else {
        return None;
    };
    Some(anyhow::anyhow!(
        "--continuous: {} has {what} than {first_shown}: one session needs one station, \
         antenna offset and set of codes",
        next_path.display()
    ))
}

/// The observation epochs of a stream in time order, the first ones held back until the
/// interval is learnt from them ([`obs::interval`]; at most [`obs::interval::LEARN_SPACINGS`]
/// epochs, so memory stays flat).
///
/// An observation epoch that is not after the previous one is dropped and counted (issue 17):
/// one epoch is held until the next arrives, so that an epoch that jumped ahead (a later
/// minute typed in) is the one dropped rather than every epoch after it. Event records (flags
/// 2-5) pass as they come.
pub struct Epochs {
    stream: EpochStream,
    held: Option<ObsEpoch>,
    previous: Option<obs::Epoch>,
    failure: Option<anyhow::Error>,
    ahead: std::collections::VecDeque<anyhow::Result<ObsEpoch>>,
    /// The first dropped epochs and the epoch each was found next to.
    dropped: Vec<(obs::Epoch, obs::Epoch)>,
    dropped_count: usize,
    observation_epochs: u64,
    interval: obs::interval::NominalInterval,
}

/// Dropped epochs named in the note (the rest are counted).
const DROPPED_SHOWN: usize = 3;

impl Epochs {
    /// Reads the first epochs of `stream` and learns the interval from them.
    pub fn new(stream: EpochStream) -> Epochs {
        let header_s = stream.header().interval_s;
        let mut e = Epochs {
            stream,
            held: None,
            previous: None,
            failure: None,
            ahead: Default::default(),
            dropped: Vec::new(),
            dropped_count: 0,
            observation_epochs: 0,
            interval: obs::interval::nominal_interval(header_s, None),
        };
        let mut learner = obs::interval::IntervalLearner::new();
        while !learner.is_settled() {
            let Some(next) = e.ordered() else { break };
            if let Ok(epoch) = &next {
                if epoch.flag().is_observation() {
                    learner.push(epoch.epoch());
                }
            }
            let failed = next.is_err();
            e.ahead.push_back(next);
            if failed {
                break;
            }
        }
        e.interval = obs::interval::nominal_interval(header_s, learner.interval_ns());
        e
    }

    /// The observation header.
    pub fn header(&self) -> &ObsHeader {
        self.stream.header()
    }

    /// The interval of the run and, when the header disagrees, the warning.
    pub fn interval(&self) -> &obs::interval::NominalInterval {
        &self.interval
    }

    /// The next epoch in time order, `None` at the end of the file.
    pub fn next(&mut self) -> Option<anyhow::Result<ObsEpoch>> {
        let next = match self.ahead.pop_front() {
            Some(n) => Some(n),
            None => self.ordered(),
        };
        if let Some(Ok(e)) = &next {
            if e.flag().is_observation() {
                self.observation_epochs += 1;
            }
        }
        next
    }

    /// Gives a processed epoch's buffers back to the reader.
    pub fn give_back(&mut self, epoch: ObsEpoch) {
        self.stream.give_back(epoch);
    }

    /// Observation epochs handed out so far.
    pub fn observation_epochs(&self) -> u64 {
        self.observation_epochs
    }

    /// Records the reader reported and skipped (final once `next` has returned `None`).
    pub fn skipped(&mut self) -> usize {
        self.stream.skipped()
    }

    /// What to tell about epochs dropped for their time order (`None` when none was).
    pub fn disorder_note(&self) -> Option<String> {
        if self.dropped_count == 0 {
            return None;
        }
        let shown: Vec<String> = self
            .dropped
            .iter()
            .map(|(t, next_to)| format!("{} (next to {})", t.iso8601(), next_to.iso8601()))
            .collect();
        let more = self.dropped_count - self.dropped.len();
        Some(format!(
            "{} epoch(s) out of time order dropped: {}{}",
            self.dropped_count,
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        ))
    }

    fn drop_epoch(&mut self, epoch: ObsEpoch, next_to: obs::Epoch) {
        self.dropped_count += 1;
        if self.dropped.len() < DROPPED_SHOWN {
            self.dropped.push((epoch.epoch(), next_to));
        }
        self.stream.give_back(epoch);
    }

    /// The stream's next epoch, observation epochs in strictly increasing time.
    fn ordered(&mut self) -> Option<anyhow::Result<ObsEpoch>> {
        if let Some(e) = self.failure.take() {
            return Some(Err(e));
        }
        loop {
            let epoch = match self.stream.next() {
                None => return self.release_held().map(Ok),
                Some(Err(e)) => {
                    // What came before the failure first.
                    return match self.release_held() {
                        Some(h) => {
                            self.failure = Some(e);
                            Some(Ok(h))
                        }
                        None => Some(Err(e)),
                    };
                }
                Some(Ok(epoch)) => epoch,
            };
            if !epoch.flag().is_observation() {
                return Some(Ok(epoch));
            }
            let t = epoch.epoch();
            let after_previous = self.previous.map_or(true, |p| t.ns_since(p) > 0);
            match self.held.take() {
                None if after_previous => self.held = Some(epoch),
                None => {
                    let p = self.previous.unwrap_or(t);
                    self.drop_epoch(epoch, p);
                }
                Some(h) if t.ns_since(h.epoch()) > 0 => {
                    self.previous = Some(h.epoch());
                    self.held = Some(epoch);
                    return Some(Ok(h));
                }
                // Not after the held epoch but after the one before: the held epoch is the
                // one out of place (it jumped ahead).
                Some(h) if after_previous => {
                    self.drop_epoch(h, t);
                    self.held = Some(epoch);
                }
                Some(h) => {
                    let after = h.epoch();
                    self.held = Some(h);
                    self.drop_epoch(epoch, after);
                }
            }
        }
    }

    fn release_held(&mut self) -> Option<ObsEpoch> {
        let h = self.held.take()?;
        self.previous = Some(h.epoch());
        Some(h)
    }
}

/// What a run knows besides its rows.
#[derive(Debug, Clone)]
pub struct RunMeta {
    /// The observation header.
    pub header: ObsHeader,
    /// Antenna reference point truth (ECEF, m) if given.
    pub truth_ecef_m: Option<[f64; 3]>,
    /// Signal choice per constellation.
    pub signals: Vec<(Constellation, String)>,
    /// Records the reader skipped (final after the run).
    pub skipped: usize,
    /// Warnings of the run (constellations left out, the header's interval, epochs dropped).
    pub notes: Vec<String>,
    /// The epoch interval of the run (s), learnt from the epochs ([`obs::interval`]).
    pub interval_s: Option<f64>,
}

/// What every job of a run shares: navigation, calibration table, precise orbits.
pub struct Inputs {
    /// The merged navigation files.
    pub nav: Navigation,
    /// The calibration table.
    pub table: CalibrationTable,
    /// Precise orbits, when `--sp3` is given.
    pub precise: Option<PreciseOrbits>,
    /// The rows of `--truth-csv`, when given.
    pub truth_rows: Option<Vec<truth::StationRow>>,
    /// The code biases of `--bias`, when given; else those of the navigation files' CNAV
    /// inter-signal corrections, when they have any (`broadcast_isc`).
    pub biases: Option<pvt::CodeBiases>,
    /// Whether `biases` are the CNAV inter-signal corrections (GPS only).
    pub broadcast_isc: bool,
}

impl Inputs {
    /// Reads the navigation files, the calibration table and the SP3 file of `args`; `nav` are
    /// the navigation paths (directories and globs already expanded).
    pub fn load(args: &RunArgs, nav: &[PathBuf]) -> anyhow::Result<Inputs> {
        let mut nav = Navigation::load(nav, &run_systems(args)?)?;
        nav.store.set_rule(
            args.ephemeris
                .parse::<pvt::EphemerisRule>()
                .map_err(|e| anyhow::anyhow!("--ephemeris: {e}"))?,
        );
        let table = load_table(args.calibration.as_deref())?;
        let precise = match (
            load_precise(args.sp3.as_deref(), &args.clk)?,
            load_antennas(&args.antex)?,
        ) {
            (Some(p), Some(a)) => Some(p.with_antennas(a)),
            (p, _) => p,
        };
        let truth_rows = match &args.truth_csv {
            Some(p) => Some(truth::read_station_csv(p)?),
            None => None,
        };
        let mut biases = load_biases(&args.bias)?.map(|b| {
            if args.bias_outside_validity {
                b.outside_validity()
            } else {
                b
            }
        });
        // Without --bias: the broadcast inter-signal corrections of GPS CNAV records.
        let mut broadcast_isc = false;
        if biases.is_none() {
            biases = pvt::CodeBiases::from_broadcast_isc(&nav.inter_signal);
            broadcast_isc = biases.is_some();
            if broadcast_isc {
                let mut sats: Vec<String> = nav
                    .inter_signal
                    .iter()
                    .filter(|r| r.sat.system == Constellation::Gps)
                    .map(|r| r.sat.to_string())
                    .collect();
                sats.sort();
                sats.dedup();
                eprintln!(
                    "pvt-app: GPS C1C and L2C codes referred to P(Y) by the CNAV inter-signal \
                     corrections of {} satellite(s) in the navigation files (--bias replaces them)",
                    sats.len()
                );
            }
        }
        Ok(Inputs {
            nav,
            table,
            precise,
            truth_rows,
            biases,
            broadcast_isc,
        })
    }

    /// The orbit source: precise orbits when given, else the broadcast ephemerides.
    pub fn orbits(&self) -> &dyn OrbitSource {
        match &self.precise {
            Some(p) => p,
            None => &self.nav.store,
        }
    }
}

/// How a run shows its progress on a terminal.
#[derive(Clone, Copy)]
pub enum Progress<'a> {
    /// Not at all.
    Off,
    /// A bar of its own, epochs of the file.
    Own,
    /// One epoch at a time on a bar shared by the jobs of a batch.
    Shared(&'a indicatif::ProgressBar),
}

/// Runs one positioning pass over the observation file, handing each epoch's row to `on_row`
/// as it is computed (memory stays flat in file length). The file is decoded on a second
/// thread while the navigation files are read and the epochs computed.
pub fn run_streaming(
    args: &RunArgs,
    weighting: Weighting,
    progress: bool,
    on_row: &mut dyn FnMut(&RunMeta, Row) -> anyhow::Result<()>,
) -> anyhow::Result<RunMeta> {
    let obs_path = args.obs_path()?;
    // Decoding starts before the navigation files are read.
    let stream = if args.continuous {
        EpochStream::open_session(&expand_inputs(&args.obs, FileKind::Observation)?)?
    } else {
        EpochStream::open(obs_path)?
    };
    let nav = expand_inputs(&args.nav, FileKind::Navigation)?;
    let inputs = Inputs::load(args, &nav)?;
    let progress = if progress {
        Progress::Own
    } else {
        Progress::Off
    };
    run_stream(args, obs_path, stream, &inputs, weighting, progress, on_row)
}

/// [`run_streaming`] over an opened stream with inputs already loaded (one job of a batch).
pub fn run_stream(
    args: &RunArgs,
    obs_path: &Path,
    stream: EpochStream,
    inputs: &Inputs,
    weighting: Weighting,
    progress: Progress<'_>,
    on_row: &mut dyn FnMut(&RunMeta, Row) -> anyhow::Result<()>,
) -> anyhow::Result<RunMeta> {
    let header = stream.header().clone();
    let truth_ecef_m = resolve_truth(args, &header, inputs.truth_rows.as_deref())?;
    let klobuchar = inputs.nav.klobuchar_at(header.time_of_first_obs);
    let mut config = engine_config(args, weighting, klobuchar)?;
    let mut stream = Epochs::new(stream);
    let mut notes = Vec::new();
    if let Some(w) = &stream.interval().warning {
        notes.push(format!("{}: {w}", obs_path.display()));
    }
    config.interval_s = stream.interval().interval_s;
    let config_interval = config.interval_s;
    let (engine, signals) = build_engine(
        args,
        obs_path,
        &header,
        config,
        inputs.orbits(),
        &inputs.table,
        inputs.biases.as_ref(),
        &mut notes,
    )?;
    let mut engine = engine;
    let mut meta = RunMeta {
        header,
        truth_ecef_m,
        signals,
        skipped: 0,
        notes,
        interval_s: config_interval,
    };
    let own_bar = match progress {
        Progress::Own => progress_bar(true, &meta.header),
        _ => None,
    };
    let bar = match progress {
        Progress::Shared(b) => Some(b),
        _ => own_bar.as_ref(),
    };
    // Lines used without a code bias although --bias was given, per satellite.
    let mut unbiased: BTreeMap<obs::Sat, usize> = BTreeMap::new();
    let mut lli_overruled: BTreeMap<obs::Sat, usize> = BTreeMap::new();
    while let Some(epoch) = stream.next() {
        let epoch = epoch?;
        let result = engine.process(&epoch);
        stream.give_back(epoch);
        let Some(result) = result else { continue };
        if inputs.biases.is_some() {
            // CNAV corrections concern GPS lines only.
            let concerned = |l: &&pvt::engine::LosReport| {
                !inputs.broadcast_isc || l.sat.system == Constellation::Gps
            };
            for l in result
                .lines
                .iter()
                .filter(|l| l.sigma_used_m.is_some())
                .filter(concerned)
            {
                if l.code_bias_m.is_none() {
                    *unbiased.entry(l.sat).or_default() += 1;
                }
            }
        }
        for line in result.lines.iter().filter(|l| l.lli_overruled) {
            *lli_overruled.entry(line.sat).or_default() += 1;
        }
        let error_enu_m = match (truth_ecef_m, &result.solution) {
            (Some(t), Some(s)) => Some(enu_error(t, s.pos_ecef_m)),
            _ => None,
        };
        on_row(
            &meta,
            Row {
                result,
                error_enu_m,
            },
        )?;
        if let Some(b) = bar {
            b.inc(1);
        }
    }
    if let Some(b) = own_bar {
        b.finish_and_clear();
    }
    if !unbiased.is_empty() {
        let sats: Vec<String> = unbiased.keys().map(|s| s.to_string()).collect();
        let files: Vec<String> = if inputs.broadcast_isc {
            vec!["CNAV inter-signal corrections".to_string()]
        } else {
            args.bias.iter().map(|p| p.display().to_string()).collect()
        };
        meta.notes.push(format!(
            "{}: no code bias valid for {} ({} lines used uncorrected{})",
            files.join(", "),
            sats.join(" "),
            unbiased.values().sum::<usize>(),
            if args.bias_outside_validity || inputs.broadcast_isc {
                ""
            } else {
                "; --bias-outside-validity applies a file of another day"
            }
        ));
    }
    if let Some(note) = lli_note(&lli_overruled) {
        meta.notes.push(format!("{}: {note}", obs_path.display()));
    }
    meta.skipped = stream.skipped();
    if stream.observation_epochs() == 0 {
        bail!(
            "reading {}: no observation epoch could be read ({} record(s) skipped by the reader)",
            obs_path.display(),
            meta.skipped
        );
    }
    if let Some(note) = stream.disorder_note() {
        meta.notes.push(format!("{}: {note}", obs_path.display()));
    }
    // Satellites whose values the constellation's signals do not have took another pair.
    let usage = engine.plan_use();
    for (sys, label) in &meta.signals {
        let others: Vec<String> = usage
            .iter()
            .filter(|(s, l, _)| s == sys && l != label)
            .map(|(_, l, n)| format!("{l} for {n} satellite(s)"))
            .collect();
        if !others.is_empty() {
            meta.notes.push(format!(
                "{}: {sys}: {} where {label} has no values",
                obs_path.display(),
                others.join(", ")
            ));
        }
    }
    Ok(meta)
}

/// The satellites whose loss-of-lock flag repeated on consecutive epochs without a jump in the
/// slip tests (the filters continued), with their epoch counts.
fn lli_note(overruled: &BTreeMap<obs::Sat, usize>) -> Option<String> {
    let total: usize = overruled.values().sum();
    (total > 0).then(|| {
        let sats: Vec<String> = overruled.iter().map(|(s, n)| format!("{s} {n}")).collect();
        format!(
            "loss-of-lock flag repeated on consecutive epochs with no jump in the geometry-free \
             and Melbourne-Wübbena tests: filters continued at {total} line-epochs ({}); \
             --lli every-flag restarts at each",
            sats.join(", ")
        )
    })
}

/// The engine of a run on `header`: constellations without signals left out (with a note, as
/// long as another remains), `--signals` checked against the header, the table's interval
/// note; returns it with the signals chosen per constellation. `solve` and `live` build theirs
/// here.
#[allow(clippy::too_many_arguments)]
pub fn build_engine<'a>(
    args: &RunArgs,
    obs_path: &Path,
    header: &ObsHeader,
    mut config: EngineConfig,
    orbits: &'a dyn OrbitSource,
    table: &CalibrationTable,
    biases: Option<&'a pvt::CodeBiases>,
    notes: &mut Vec<String>,
) -> anyhow::Result<(Engine<'a>, Vec<(Constellation, String)>)> {
    // A constellation the file has no signals for (a GPS-only station in a batch with the
    // default G,E) is left out with a note, as long as another one remains; signals named
    // with --signals that are not in the file stay an error.
    let (present, absent): (Vec<Constellation>, Vec<Constellation>) =
        config.systems.iter().partition(|&&sys| {
            let wanted = config.signal_override.get(&sys).map(String::as_str);
            wanted.is_some()
                || pvt::engine::plan_signals(&header, sys, config.combination, None).is_some()
        });
    notes.extend(skipped_codes_note(obs_path, header));
    if !present.is_empty() && !absent.is_empty() {
        for sys in &absent {
            notes.push(format!(
                "{}: no {} signals for {sys} in the file, left out",
                obs_path.display(),
                config.combination
            ));
        }
        config.systems = present;
    }
    for (sys, spec) in &config.signal_override {
        let absent: Vec<&str> = spec
            .split('+')
            .map(str::trim)
            .filter(|c| {
                obs::ObsCode::parse(c)
                    .and_then(|c| header.code_index(*sys, c))
                    .is_none()
            })
            .collect();
        if !absent.is_empty() {
            let codes: Vec<String> = header
                .codes(*sys)
                .iter()
                .filter(|c| c.kind() == obs::ObsKind::Pseudorange)
                .map(|c| c.to_string())
                .collect();
            bail!(
                "--signals {sys}={spec}: {} has no {} for {sys}; its {sys} pseudoranges: {}",
                obs_path.display(),
                absent.join(", "),
                if codes.is_empty() {
                    "none".to_string()
                } else {
                    codes.join(" ")
                }
            );
        }
    }
    let table_name = args
        .calibration
        .as_ref()
        .map_or("the built-in table".to_string(), |p| {
            p.display().to_string()
        });
    if let Some(p) = &args.calibration {
        if let Some(note) = table_interval_note(table, config.interval_s) {
            notes.push(format!("{}: {note}", p.display()));
        }
    }
    let mut engine = Engine::new(header, orbits, table, config)
        .with_context(|| format!("{} with {table_name}", obs_path.display()))?;
    if let Some(b) = biases {
        engine = engine.with_code_biases(b);
    }
    let signals: Vec<(Constellation, String)> = engine
        .plans()
        .map(|p| (p.system, p.label.clone()))
        .collect();
    Ok((engine, signals))
}

/// What [`expand_inputs`] looks for in a directory or a glob.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// RINEX/CRINEX observation files.
    Observation,
    /// RINEX navigation files.
    Navigation,
}

/// Expands files, directories and globs (`*`, `?`, `[...]`; quoted so that the shell leaves
/// them) into a sorted list of files. A named file is kept as it is (a bad one is that job's
/// error); a directory or a glob contributes the files whose first line says they are of
/// `kind`, so a folder holding observation, navigation and SP3 files can be given to both
/// `--obs` and `--nav`.
pub fn expand_inputs(paths: &[PathBuf], kind: FileKind) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        let text = p.to_string_lossy();
        let is_glob = !p.exists() && text.contains(['*', '?', '[']);
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && sniff(f) == Some(kind))
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{}: no {} file in the directory", p.display(), kind.noun());
            }
            out.extend(found);
        } else if is_glob {
            let mut found: Vec<PathBuf> = glob::glob(&text)
                .with_context(|| format!("{text}: not a valid pattern"))?
                .filter_map(Result::ok)
                .filter(|f| f.is_file() && sniff(f) == Some(kind))
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{text}: no {} file matches", kind.noun());
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    crate::output::protect(out.iter().map(PathBuf::as_path));
    Ok(out)
}

impl FileKind {
    fn noun(self) -> &'static str {
        match self {
            FileKind::Observation => "observation",
            FileKind::Navigation => "navigation",
        }
    }
}

/// The kind of a RINEX file from its first line (after any supported compression, detected by
/// content), `None` for anything else.
fn sniff(path: &Path) -> Option<FileKind> {
    use std::io::BufRead as _;
    use std::io::Read as _;
    let reader = obs::open_decompressed(path).ok()?;
    let mut first = Vec::new();
    reader.take(200).read_until(b'\n', &mut first).ok()?;
    let line = String::from_utf8_lossy(&first);
    let label = line.get(60..).unwrap_or("").trim_end();
    if label.starts_with("CRINEX VERS") {
        return Some(FileKind::Observation);
    }
    if !label.starts_with("RINEX VERSION / TYPE") {
        return None;
    }
    match line.as_bytes().get(20) {
        Some(b'O') => Some(FileKind::Observation),
        Some(b'N' | b'G' | b'H' | b'L') => Some(FileKind::Navigation),
        _ => None,
    }
}

/// The ENU error of `pos` against `truth` (m), in the frame of the truth.
pub fn enu_error(truth_ecef_m: [f64; 3], pos_ecef_m: [f64; 3]) -> [f64; 3] {
    let g = pvt::geodesy::ecef_to_geodetic(truth_ecef_m);
    let d = [
        pos_ecef_m[0] - truth_ecef_m[0],
        pos_ecef_m[1] - truth_ecef_m[1],
        pos_ecef_m[2] - truth_ecef_m[2],
    ];
    pvt::geodesy::ecef_to_enu(g, d)
}

fn progress_bar(enabled: bool, header: &ObsHeader) -> Option<indicatif::ProgressBar> {
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let expected = match (
        header.time_of_first_obs,
        header.time_of_last_obs,
        header.interval_s,
    ) {
        (Some(a), Some(b), Some(dt)) if dt > 0.0 => (b.seconds_since(a) / dt).round() as u64 + 1,
        _ => 0,
    };
    let bar = indicatif::ProgressBar::new(expected);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {pos}/{len} epochs [{elapsed_precise}] {wide_bar}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(bar)
}

/// What a run's epochs said of satellites without a usable ephemeris (per satellite: the epochs
/// missing and why), of unhealthy satellites, and which broadcast message served the lines of
/// sight used, per constellation.
#[derive(Default)]
pub struct MissingReport {
    missing: BTreeMap<obs::Sat, MissingSat>,
    unhealthy: BTreeMap<obs::Sat, (obs::Epoch, obs::Epoch, usize)>,
    served: BTreeMap<(Constellation, obs::nav::NavMessage), usize>,
    /// Some satellite was outside the SP3 file.
    precise: bool,
    /// Some satellite had no clock in the clock files.
    precise_clock: bool,
    /// Some satellite had no antenna offset in the ANTEX files.
    antenna: bool,
}

struct MissingSat {
    first: obs::Epoch,
    last: obs::Epoch,
    epochs: usize,
    reason: pvt::MissingReason,
}

impl MissingReport {
    /// Takes one epoch's result.
    pub fn add(&mut self, result: &EpochResult) {
        let t = result.time;
        for (sat, reason) in result.no_ephemeris.iter().zip(&result.missing_reasons) {
            match reason {
                pvt::MissingReason::OutsidePrecise => self.precise = true,
                pvt::MissingReason::NoPreciseClock { .. } => self.precise_clock = true,
                pvt::MissingReason::NoAntennaOffset { .. } => self.antenna = true,
                _ => {}
            }
            let m = self.missing.entry(*sat).or_insert(MissingSat {
                first: t,
                last: t,
                epochs: 0,
                reason: *reason,
            });
            m.last = t;
            m.epochs += 1;
        }
        for sat in &result.unhealthy {
            let u = self.unhealthy.entry(*sat).or_insert((t, t, 0));
            u.1 = t;
            u.2 += 1;
        }
        if let Some(solution) = &result.solution {
            for line in result.lines.iter().take(solution.used.len()) {
                if let Some(m) = line.message {
                    *self.served.entry((line.sat.system, m)).or_default() += 1;
                }
            }
        }
    }

    /// Whether any satellite lacked an ephemeris.
    pub fn has_missing(&self) -> bool {
        !self.missing.is_empty()
    }

    /// Whether any satellite was skipped as unhealthy.
    pub fn has_unhealthy(&self) -> bool {
        !self.unhealthy.is_empty()
    }

    /// Whether the unhealthy satellites are all there was (nothing lacked an ephemeris).
    pub fn all_unhealthy(&self) -> bool {
        self.has_unhealthy() && self.served.is_empty()
    }

    /// The files to blame: the SP3 file when the precise orbits did not cover, the clock files
    /// when they had no clock, else the navigation files.
    pub fn source_name(&self, navs: &str, sp3: Option<&Path>, clk: &[PathBuf]) -> String {
        let mut names = Vec::new();
        if let (true, Some(p)) = (self.precise, sp3) {
            names.push(p.display().to_string());
        }
        if self.precise_clock {
            names.extend(clk.iter().map(|c| c.display().to_string()));
        }
        if self.antenna {
            names.push("the ANTEX files".to_string());
        }
        if names.is_empty() {
            navs.to_string()
        } else {
            names.join(", ")
        }
    }

    /// `G05 G07: none in the navigation files (2880 epochs each, 00:00:00 to 23:59:30); E11:
    /// none within its fit interval, the nearest 4.2 h away (24 epochs, ...)`, grouped by reason.
    pub fn text(&self) -> String {
        let mut groups: Vec<(String, Vec<(obs::Sat, &MissingSat)>)> = Vec::new();
        for (sat, m) in &self.missing {
            let key = m.reason.to_string();
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1.push((*sat, m)),
                None => groups.push((key, vec![(*sat, m)])),
            }
        }
        groups
            .iter()
            .map(|(reason, sats)| {
                let names: Vec<String> = sats.iter().map(|(s, _)| s.to_string()).collect();
                let epochs: Vec<usize> = sats.iter().map(|(_, m)| m.epochs).collect();
                let from = sats.iter().map(|(_, m)| m.first).min();
                let to = sats.iter().map(|(_, m)| m.last).max();
                let count = if epochs.iter().all(|e| *e == epochs[0]) {
                    format!("{} epoch(s) each", epochs[0])
                } else {
                    format!(
                        "{}-{} epochs",
                        epochs.iter().min().unwrap_or(&0),
                        epochs.iter().max().unwrap_or(&0)
                    )
                };
                let span = match (from, to) {
                    (Some(a), Some(b)) => format!(", {} to {}", a.iso8601(), b.iso8601()),
                    _ => String::new(),
                };
                format!("{}: {reason} ({count}{span})", names.join(" "))
            })
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// The unhealthy satellites with their epoch counts.
    pub fn unhealthy_text(&self) -> String {
        self.unhealthy
            .iter()
            .map(|(s, (a, b, n))| format!("{s} ({n} epochs, {} to {})", a.iso8601(), b.iso8601()))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Which message served the lines of sight used, for constellations with more than one
    /// broadcast message (Galileo I/NAV and F/NAV): `E lines of sight used: F/NAV 41230, I/NAV
    /// 1204`.
    pub fn served_text(&self) -> Option<String> {
        let galileo: Vec<String> = self
            .served
            .iter()
            .filter(|((sys, _), _)| *sys == Constellation::Galileo)
            .map(|((_, m), n)| format!("{} {n}", message_name(*m)))
            .collect();
        (!galileo.is_empty()).then(|| {
            format!(
                "E lines of sight used by broadcast message: {}",
                galileo.join(", ")
            )
        })
    }
}

/// `I/NAV`, `F/NAV`, `LNAV`, ...
pub fn message_name(m: obs::nav::NavMessage) -> &'static str {
    match m {
        obs::nav::NavMessage::GalInav => "I/NAV",
        obs::nav::NavMessage::GalFnav => "F/NAV",
        other => other.rinex4_code(),
    }
}

/// The first message of each kind (messages alike but for their numbers count as one kind),
/// joined, with how many of each: a report of hundreds of skips in one line that still names
/// every distinct problem.
pub fn first_of_each_kind(messages: &[String]) -> String {
    let kind = |m: &str| -> String {
        // Past the "line N: " / "G05 2021-..: " prefix, letters only.
        let body = m.rsplit(": ").next().unwrap_or(m);
        body.chars()
            .filter(|c| c.is_alphabetic() || *c == ' ')
            .collect()
    };
    let mut kinds: Vec<(String, &String, usize)> = Vec::new();
    for m in messages {
        let k = kind(m);
        match kinds.iter_mut().find(|e| e.0 == k) {
            Some(e) => e.2 += 1,
            None => kinds.push((k, m, 1)),
        }
    }
    kinds
        .iter()
        .map(|(_, first, n)| {
            if *n > 1 {
                format!("{first} (and {} more like it)", n - 1)
            } else {
                first.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}
