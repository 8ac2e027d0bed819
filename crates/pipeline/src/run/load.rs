//! Loading the optional inputs of a run: precise orbits and clocks, antenna offsets, code biases, calibration tables; signal and constellation choices.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::{Constellation, ObsHeader};

use pvt::PreciseOrbits;
use stochastic::{CalibrationTable, Combination};

use super::*;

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

pub(crate) fn parse_kv(
    list: &[String],
    what: &str,
) -> anyhow::Result<Vec<(Constellation, String)>> {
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

/// Parses `--propagator`.
pub fn parse_form(s: &str) -> anyhow::Result<smooth::Form> {
    match s {
        "simplified" => Ok(smooth::Form::Simplified),
        "exact" => Ok(smooth::Form::Exact),
        other => bail!("--propagator {other:?}: expected simplified or exact"),
    }
}
