//! The honesty of both σ models against true code errors (`compare --truth-errors`).

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use obs::Sat;
use serde::Serialize;

use crate::monitor::AGE_CLASSES;
use crate::spill::{Packer, Spill, Unpacker};

/// Elevation bins (deg) of the normalised-error table (its filter-age classes are the
/// monitor's).
pub const NORM_BIN_DEG: f64 = 15.0;

/// Normalised smoothed-range errors per (elevation bin, age class): (count, rms of e/σ) for the
/// propagated σ and for the direct (elevation-only) σ.
#[derive(Debug, Clone, Default, Serialize)]
pub struct NormalisedCell {
    /// Elevation bin lower edge (deg).
    pub elevation_from_deg: f64,
    /// Filter-age class.
    pub age: String,
    /// Samples.
    pub n: usize,
    /// RMS of error / propagated σ.
    pub propagated: f64,
    /// RMS of error / direct σ.
    pub elevation: f64,
}

/// Filters are started every this many epochs of a true-error series ...
pub const RESTART_EVERY: usize = 10;
/// ... and run for at most this many epochs.
pub const RESTART_RUN: u32 = 250;

/// One sample of the true raw code error of a line of sight.
#[derive(Debug, Clone, Copy)]
struct TrueError {
    t_ns: i64,
    error_m: f64,
    elevation_rad: f64,
}

/// The honesty of both σ models against the truth: Hatch filters on the true iono-free code
/// error ε of every line of sight (code = ε, carrier exact: then R̂ - ρ is the filter applied
/// to ε), started every [`RESTART_EVERY`] epochs and run up to [`RESTART_RUN`] epochs so that
/// every filter age is sampled often, each with its propagated σ (the run's table at the
/// current elevation, `smooth::LineOfSight` with the run's T and interval) and the table's
/// direct σ. Per elevation bin and age class: RMS of error/σ for both.
pub fn normalised_table(
    truth: &mut TruthErrors,
    table: &stochastic::CalibrationTable,
    signals: &[(obs::Constellation, String)],
    smoothing_s: f64,
    dt_s: f64,
) -> anyhow::Result<Vec<NormalisedCell>> {
    let hatch = smooth::HatchConfig::new(smoothing_s, Some(dt_s)).context("smoothing settings")?;
    let mut config = smooth::SmootherConfig::default();
    config.hatch = hatch;
    let mut cells: BTreeMap<(i64, usize), (usize, f64, f64)> = BTreeMap::new();
    let sats: Vec<Sat> = truth.by_sat.keys().copied().collect();
    for sat in sats {
        // One satellite's series in memory at a time.
        let series = truth.series(sat)?;
        let Some(label) = signals
            .iter()
            .find(|(s, _)| *s == sat.system)
            .map(|(_, l)| l.as_str())
        else {
            continue;
        };
        let Some(model) = table.model_or_fallback(
            sat.system.letter(),
            label,
            stochastic::Combination::IonoFree,
        ) else {
            continue;
        };
        let mut active: Vec<smooth::LineOfSight> = Vec::new();
        let mut index_in_arc = 0usize;
        let mut prev_ns: Option<i64> = None;
        for s in &series {
            // A gap longer than the reset limit ends the arc and its filters.
            if prev_ns.is_some_and(|p| (s.t_ns - p) as f64 * 1e-9 > config.slips.max_gap_s) {
                active.clear();
                index_in_arc = 0;
            }
            prev_ns = Some(s.t_ns);
            if index_in_arc % RESTART_EVERY == 0 {
                active.push(smooth::LineOfSight::new(config).context("filter")?);
            }
            index_in_arc += 1;
            let ob = smooth::Observation::single(s.error_m, 0.0);
            let direct = model.sigma_smoothed_m_at(s.elevation_rad);
            let bin = (s.elevation_rad.to_degrees() / NORM_BIN_DEG).floor() as i64;
            active.retain_mut(|f| {
                let Ok(out) = f.update(s.t_ns, &ob, s.elevation_rad, model) else {
                    return false;
                };
                if let (Some(age), Some(d)) = (
                    AGE_CLASSES
                        .iter()
                        .position(|(_, lo, hi)| (*lo..=*hi).contains(&out.k)),
                    direct,
                ) {
                    if bin >= 0 && out.sigma_m > 0.0 && d > 0.0 {
                        let c = cells.entry((bin, age)).or_default();
                        c.0 += 1;
                        c.1 += (out.range_m / out.sigma_m).powi(2);
                        c.2 += (out.range_m / d).powi(2);
                    }
                }
                out.k < RESTART_RUN
            });
        }
    }
    Ok(cells
        .into_iter()
        .map(|((bin, age), (n, p, d))| NormalisedCell {
            elevation_from_deg: bin as f64 * NORM_BIN_DEG,
            age: AGE_CLASSES[age].0.to_string(),
            n,
            propagated: (p / n as f64).sqrt(),
            elevation: (d / n as f64).sqrt(),
        })
        .collect())
}

/// Bytes of a spilled [`TrueError`].
const TRUE_ERROR_BYTES: usize = 24;

/// The true error series of every line of sight, kept on disk: one spill per satellite.
pub struct TruthErrors {
    by_sat: BTreeMap<Sat, Spill<TRUE_ERROR_BYTES>>,
}

impl TruthErrors {
    /// The series of `sat`, by time (a stable sort of the file's order).
    fn series(&mut self, sat: Sat) -> anyhow::Result<Vec<TrueError>> {
        let mut out = Vec::new();
        if let Some(spill) = self.by_sat.get_mut(&sat) {
            for rec in spill.read()? {
                let rec = rec?;
                let mut u = Unpacker::new(&rec);
                out.push(TrueError {
                    t_ns: u.i64(),
                    error_m: u.f64(),
                    elevation_rad: u.f64(),
                });
            }
        }
        out.sort_by_key(|s| s.t_ns);
        Ok(out)
    }
}

/// Reads `time_gpst,sat,elevation_deg,...,code_error_m` (the header names the columns), as
/// the simulator writes it, line by line: the true error series of every line of sight.
pub fn read_truth_errors(path: &Path) -> anyhow::Result<TruthErrors> {
    use std::io::BufRead;
    let reading = || format!("reading {}", path.display());
    let file = std::fs::File::open(path).with_context(reading)?;
    let mut lines = std::io::BufReader::new(file).lines();
    let first = lines
        .next()
        .transpose()
        .with_context(reading)?
        .with_context(|| format!("{}: empty file", path.display()))?;
    let header: Vec<&str> = first.split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("{}: no column {name}", path.display()))
    };
    let (ct, cs, ce, cel) = (
        col("time_gpst")?,
        col("sat")?,
        col("code_error_m")?,
        col("elevation_deg")?,
    );
    let mut out = TruthErrors {
        by_sat: BTreeMap::new(),
    };
    for (i, line) in lines.enumerate() {
        let line = line.with_context(reading)?;
        let f: Vec<&str> = line.split(',').collect();
        let bad = || format!("{}: line {}: malformed row", path.display(), i + 2);
        let t = f
            .get(ct)
            .and_then(|t| obs::Epoch::parse_iso8601(t, obs::TimeSystem::Gpst))
            .with_context(bad)?;
        let sat = f.get(cs).and_then(|s| Sat::parse(s)).with_context(bad)?;
        let error_m: f64 = f
            .get(ce)
            .and_then(|v| v.parse().ok())
            .filter(|v: &f64| v.is_finite())
            .with_context(bad)?;
        let el: f64 = f
            .get(cel)
            .and_then(|v| v.parse().ok())
            .filter(|v: &f64| v.is_finite())
            .with_context(bad)?;
        let spill = match out.by_sat.entry(sat) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => e.insert(Spill::new()?),
        };
        let mut rec = [0u8; TRUE_ERROR_BYTES];
        Packer::new(&mut rec)
            .i64(t.gpst_ns())
            .f64(error_m)
            .f64(el.to_radians());
        spill.push(&rec)?;
    }
    Ok(out)
}
