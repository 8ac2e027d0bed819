//! `pvt-app compare`: the same data with propagated, elevation-only and equal weighting;
//! `report.md`, `report.json` and plots in one folder.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::Sat;
use pvt::engine::Weighting;
use serde::Serialize;

use pvt::engine::CONVERGED_T_FACTOR;
use smooth::{OVER_BOUND_RATIO, UNDER_BOUND_RATIO};

use crate::output::write_atomically;
use crate::plot::{Axis, Chart, Frame, Series, Stanford};
use crate::run::{run_streaming, RunArgs};
use crate::spill::{Packer, Spill, Unpacker};
use crate::stats::{percentile, rms};

/// Options of `compare`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub run: RunArgs,
    /// Horizontal and vertical alert limits HAL,VAL (m).
    #[arg(long, default_value = "40,50")]
    pub alert_limits: String,
    /// True code errors of every line of sight (CSV `time_gpst,sat,...,code_error_m`, as the
    /// simulator writes): adds the normalised smoothed-range error table.
    #[arg(long)]
    pub truth_errors: Option<PathBuf>,
    /// Output folder for report.md, report.json and the plots.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub pictures: crate::report::Args,
}

/// The figures of one weighting mode.
#[derive(Debug, Clone, Serialize)]
pub struct ModeReport {
    /// Observation epochs.
    pub epochs: usize,
    /// Epochs with a solution.
    pub solved: usize,
    /// Horizontal RMS error (m), solved epochs with truth.
    pub h_rms_m: Option<f64>,
    /// Vertical RMS error (m).
    pub v_rms_m: Option<f64>,
    /// 95th percentile horizontal error (m).
    pub h95_m: Option<f64>,
    /// 95th percentile vertical error (m).
    pub v95_m: Option<f64>,
    /// Mean HPL over solved epochs (m); `None` (n/a) without a solved epoch.
    pub hpl_mean_m: Option<f64>,
    /// Mean VPL over solved epochs (m); `None` (n/a) without a solved epoch.
    pub vpl_mean_m: Option<f64>,
    /// Share of all epochs with HPL < HAL and VPL < VAL.
    pub availability: f64,
    /// The same at VAL = 35 m.
    pub availability_val35: f64,
    /// Epochs with horizontal error > HPL.
    pub misleading_h: Option<usize>,
    /// Epochs with vertical error > VPL.
    pub misleading_v: Option<usize>,
    /// Mean lines of sight used per solved epoch; `None` (n/a) without a solved epoch.
    pub sats_mean: Option<f64>,
    /// Availability for VAL = 5, 6, ..., 50 m at the HAL given: `[[val_m, availability], ...]`.
    pub availability_curve: Vec<(f64, f64)>,
    /// Stanford counts at stressing alert limits (issue 20), with truth.
    pub stanford: Vec<StanfordCounts>,
    /// Normalised position error |e|/σ (formal σ of the solution) per axis, with truth.
    pub normalised_error: Option<NormalisedPosition>,
    /// Availability at HAL/VAL over the epochs where every mode has a solution (the epochs where
    /// the elevation mode waits for converged filters left out), and how many were left out.
    pub availability_common: Option<f64>,
    /// Epochs left out of `availability_common`.
    pub epochs_not_common: usize,
}

/// The alert limits (HAL, VAL) of the Stanford counts: where code positioning is stressed and
/// where it is not.
pub const STANFORD_LIMITS_M: [(f64, f64); 2] = [(10.0, 15.0), (40.0, 35.0)];

/// Stanford-diagram counts of one mode at one pair of alert limits, per axis: `unavailable`
/// (no solution, or PL ≥ AL), `nominal` (error ≤ PL < AL), `mi` (PL < error < AL: misleading),
/// `hmi` (PL < AL ≤ error: hazardously misleading).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StanfordCounts {
    /// Horizontal alert limit (m), as an integer number of metres.
    pub hal_m: u32,
    /// Vertical alert limit (m).
    pub val_m: u32,
    /// Horizontal: nominal, MI, HMI, unavailable.
    pub h: [usize; 4],
    /// Vertical: nominal, MI, HMI, unavailable.
    pub v: [usize; 4],
}

/// The axis counts [nominal, mi, hmi, unavailable] of one epoch's error and PL at AL.
fn stanford_class(error_m: Option<f64>, pl_m: Option<f64>, al_m: f64) -> usize {
    match (error_m, pl_m) {
        (Some(e), Some(pl)) if pl < al_m => {
            if e <= pl {
                0
            } else if e < al_m {
                1
            } else {
                2
            }
        }
        _ => 3,
    }
}

/// |error| / formal σ of the solved epochs with truth: RMS and the share beyond 2 and 3 (a
/// Gaussian with an honest σ: 1, 0.0455, 0.0027; the horizontal uses σ_H = sqrt(σ_E² + σ_N²)
/// and |e_H|/σ_H, RMS 1 when honest).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct NormalisedPosition {
    /// Epochs.
    pub n: usize,
    /// RMS of e_H / σ_H.
    pub h_rms: f64,
    /// RMS of e_U / σ_U.
    pub v_rms: f64,
    /// Share with |e_U| / σ_U > 2.
    pub v_over_2: f64,
    /// Share with |e_U| / σ_U > 3.
    pub v_over_3: f64,
}

/// Parses `HAL,VAL`.
pub fn parse_alert_limits(text: &str) -> anyhow::Result<(f64, f64)> {
    let v: Vec<&str> = text.split(',').map(str::trim).collect();
    if v.len() != 2 {
        bail!("--alert-limits: expected HAL,VAL in metres, got {text:?}");
    }
    let hal: f64 = v[0]
        .parse()
        .with_context(|| format!("--alert-limits: cannot read {:?}", v[0]))?;
    let val: f64 = v[1]
        .parse()
        .with_context(|| format!("--alert-limits: cannot read {:?}", v[1]))?;
    if !(hal.is_finite() && hal > 0.0 && val.is_finite() && val > 0.0) {
        bail!("--alert-limits: HAL and VAL must be positive, got {text:?}");
    }
    Ok((hal, val))
}

/// What the report keeps of a solved epoch.
#[derive(Debug, Clone, Copy)]
struct Fix {
    hpl_m: f64,
    vpl_m: f64,
    used: usize,
    /// Formal σ: horizontal sqrt(σ_E² + σ_N²) and vertical (m).
    sigma_h_m: f64,
    sigma_v_m: f64,
}

/// What the report keeps of an epoch (a few numbers: the runs stream, memory stays small).
#[derive(Debug, Clone, Copy)]
struct EpochPoint {
    time: obs::Epoch,
    fix: Option<Fix>,
    /// Horizontal and |vertical| error against the truth (m), for a solved epoch with truth.
    error_hv_m: Option<(f64, f64)>,
}

/// One weighting mode's run, as the report needs it.
pub struct ModeRun {
    epochs: Vec<EpochPoint>,
    /// The observation header's marker (plot titles).
    marker: String,
    truth: bool,
    interval_s: Option<f64>,
    signals: Vec<(obs::Constellation, String)>,
}

fn availability(out: &ModeRun, hal: f64, val: f64) -> f64 {
    let n = out.epochs.len().max(1) as f64;
    let ok = out
        .epochs
        .iter()
        .filter(|r| r.fix.is_some_and(|s| s.hpl_m < hal && s.vpl_m < val))
        .count();
    ok as f64 / n
}

/// The figures of one run.
pub fn mode_report(out: &ModeRun, hal: f64, val: f64) -> ModeReport {
    let solved: Vec<Fix> = out.epochs.iter().filter_map(|r| r.fix).collect();
    // No solved epoch: n/a, not 0 (issue 17).
    let mean = |f: fn(&Fix) -> f64| {
        (!solved.is_empty()).then(|| solved.iter().map(f).sum::<f64>() / solved.len() as f64)
    };
    let with_truth: Vec<((f64, f64), Fix)> = out
        .epochs
        .iter()
        .filter_map(|r| Some((r.error_hv_m?, r.fix?)))
        .collect();
    let truth = out.truth;
    let h: Vec<f64> = with_truth.iter().map(|((h, _), _)| *h).collect();
    let v: Vec<f64> = with_truth.iter().map(|((_, v), _)| *v).collect();
    let mis_h = with_truth.iter().filter(|((h, _), s)| *h > s.hpl_m).count();
    let mis_v = with_truth.iter().filter(|((_, v), s)| *v > s.vpl_m).count();
    ModeReport {
        epochs: out.epochs.len(),
        solved: solved.len(),
        // No solved epoch against the truth: n/a, not 0 (issue 17).
        h_rms_m: (truth && !h.is_empty()).then(|| rms(&h)),
        v_rms_m: (truth && !v.is_empty()).then(|| rms(&v)),
        h95_m: (truth && !h.is_empty()).then(|| percentile(&h, 95.0)),
        v95_m: (truth && !v.is_empty()).then(|| percentile(&v, 95.0)),
        hpl_mean_m: mean(|s| s.hpl_m),
        vpl_mean_m: mean(|s| s.vpl_m),
        availability: availability(out, hal, val),
        availability_val35: availability(out, hal, 35.0),
        misleading_h: truth.then_some(mis_h),
        misleading_v: truth.then_some(mis_v),
        sats_mean: mean(|s| s.used as f64),
        availability_curve: (5..=50)
            .map(|val| (f64::from(val), availability(out, hal, f64::from(val))))
            .collect(),
        stanford: if truth {
            STANFORD_LIMITS_M
                .iter()
                .map(|&(al_h, al_v)| {
                    let mut c = StanfordCounts {
                        hal_m: al_h as u32,
                        val_m: al_v as u32,
                        ..StanfordCounts::default()
                    };
                    for r in &out.epochs {
                        let (e_h, e_v) = r.error_hv_m.unzip();
                        c.h[stanford_class(e_h, r.fix.map(|f| f.hpl_m), al_h)] += 1;
                        c.v[stanford_class(e_v, r.fix.map(|f| f.vpl_m), al_v)] += 1;
                    }
                    c
                })
                .collect()
        } else {
            Vec::new()
        },
        normalised_error: normalised_position(&with_truth),
        availability_common: None,
        epochs_not_common: 0,
    }
}

fn normalised_position(with_truth: &[((f64, f64), Fix)]) -> Option<NormalisedPosition> {
    let q: Vec<(f64, f64)> = with_truth
        .iter()
        .filter(|(_, f)| f.sigma_h_m > 0.0 && f.sigma_v_m > 0.0)
        .map(|((h, v), f)| (h / f.sigma_h_m, v / f.sigma_v_m))
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .collect();
    if q.is_empty() {
        return None;
    }
    let n = q.len() as f64;
    let h: Vec<f64> = q.iter().map(|x| x.0).collect();
    let v: Vec<f64> = q.iter().map(|x| x.1).collect();
    Some(NormalisedPosition {
        n: q.len(),
        h_rms: rms(&h),
        v_rms: rms(&v),
        v_over_2: v.iter().filter(|&&x| x > 2.0).count() as f64 / n,
        v_over_3: v.iter().filter(|&&x| x > 3.0).count() as f64 / n,
    })
}

/// Availability of every mode over the epochs where all modes solved; fills
/// `availability_common` and `epochs_not_common`.
fn common_availability<'a>(
    reports: &mut BTreeMap<&'a str, ModeReport>,
    runs: &[(&'a str, ModeRun)],
    hal: f64,
    val: f64,
) {
    let n = runs.iter().map(|(_, r)| r.epochs.len()).min().unwrap_or(0);
    let common: Vec<usize> = (0..n)
        .filter(|&i| runs.iter().all(|(_, r)| r.epochs[i].fix.is_some()))
        .collect();
    for (name, run) in runs {
        let Some(rep) = reports.get_mut(name) else {
            continue;
        };
        rep.epochs_not_common = run.epochs.len() - common.len();
        rep.availability_common = (!common.is_empty()).then(|| {
            common
                .iter()
                .filter(|&&i| {
                    run.epochs[i]
                        .fix
                        .is_some_and(|f| f.hpl_m < hal && f.vpl_m < val)
                })
                .count() as f64
                / common.len() as f64
        });
    }
}

/// Elevation bins (deg) and filter-age classes of the normalised-error table.
const NORM_BIN_DEG: f64 = 15.0;
const AGE_CLASSES: [(&str, u32, u32); 5] = [
    ("k=1", 1, 1),
    ("k=2-4", 2, 4),
    ("k=5-10", 5, 10),
    ("k=11-100", 11, 100),
    ("k>100", 101, u32::MAX),
];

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
const RESTART_EVERY: usize = 10;
/// ... and run for at most this many epochs.
const RESTART_RUN: u32 = 250;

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
fn normalised_table(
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
struct TruthErrors {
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
fn read_truth_errors(path: &Path) -> anyhow::Result<TruthErrors> {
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

/// One weighting mode's run, streamed: a few numbers per epoch, and with `keep_tracks` every
/// line of sight's σ on disk.
fn mode_run(
    args: &RunArgs,
    weighting: Weighting,
    keep_tracks: bool,
) -> anyhow::Result<(ModeRun, Option<Tracks>)> {
    let mut epochs = Vec::new();
    let mut tracks = if keep_tracks {
        Some(Tracks::new()?)
    } else {
        None
    };
    let meta = run_streaming(args, weighting, true, &mut |_, row| {
        epochs.push(EpochPoint {
            time: row.result.time,
            fix: row.result.solution.as_ref().map(|s| {
                let [e, n, u] = s.sigma_enu_m();
                Fix {
                    hpl_m: s.hpl_m,
                    vpl_m: s.vpl_m,
                    used: s.used.len(),
                    sigma_h_m: e.hypot(n),
                    sigma_v_m: u,
                }
            }),
            error_hv_m: row.error_enu_m.map(|e| (e[0].hypot(e[1]), e[2].abs())),
        });
        if let Some(t) = &mut tracks {
            t.add(&row)?;
        }
        Ok(())
    })?;
    for note in &meta.notes {
        eprintln!("pvt-app: {note}");
    }
    let run = ModeRun {
        epochs,
        marker: meta.header.marker_name.trim().to_string(),
        truth: meta.truth_ecef_m.is_some(),
        interval_s: meta.header.interval_s,
        signals: meta.signals,
    };
    Ok((run, tracks))
}

/// One model's ratio of one filter-age class, elevation bins pooled (`smooth::PooledRatio`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AgeRatio {
    /// (start, epoch) samples.
    pub samples: u64,
    /// Arcs contributing (the independent units).
    pub arcs: u64,
    /// Empirical / predicted σ.
    pub ratio: Option<f64>,
    /// Its standard error (arcs as units).
    pub ratio_se: Option<f64>,
    /// Enough arcs and a small enough standard error to judge.
    pub judged: bool,
    /// `ok`, `over-bound` or `under-bound`.
    pub verdict: Option<&'static str>,
}

impl AgeRatio {
    fn of(p: &smooth::PooledRatio) -> AgeRatio {
        AgeRatio {
            samples: p.samples,
            arcs: p.arcs,
            ratio: p.ratio,
            ratio_se: p.ratio_se,
            judged: p.judged,
            verdict: p.verdict.map(|v| v.as_str()),
        }
    }
}

/// The restarted-filter check of one model and filter-age class, for both σ models.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgeRow {
    /// `G C1C+C2W iono-free`: the data's model key.
    pub model: String,
    /// `1`, `2-4`, `5-10`, `>10`.
    pub age_class: String,
    /// Against the propagated σ.
    pub propagated: AgeRatio,
    /// Against the elevation-only σ the `elevation` mode weights with.
    pub elevation: Option<AgeRatio>,
}

/// The restarted-filter check (smooth::RestartedCheck, docs/calibration.md) of this run's table
/// on the run's own observation file, elevation bins pooled per filter age: the propagated σ
/// and the elevation-only σ the `elevation` mode uses (the table's direct calibration when it
/// was made at the run's interval and T, else the model's converged σ, as the engine).
fn restarted_by_age(args: &RunArgs, interval_s: f64) -> anyhow::Result<Vec<AgeRow>> {
    use crate::run::{expand_inputs, FileKind, Navigation};
    let systems = crate::run::run_systems(args)?;
    let combination: stochastic::Combination = args
        .combination
        .parse()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))?;
    let table = crate::run::load_table(args.calibration.as_deref())?;
    let store = Navigation::load(&expand_inputs(&args.nav, FileKind::Navigation)?, &systems)?.store;
    let precise = crate::run::load_precise(args.sp3.as_deref(), &args.clk)?;
    let orbits: &dyn pvt::OrbitSource = match &precise {
        Some(p) => p,
        None => &store,
    };
    let window = super::validate::Window::parse(None, None)?;
    let mut arcs = Vec::new();
    for path in expand_inputs(&args.obs, FileKind::Observation)? {
        let file = super::calibrate::read_arcs(&path, orbits, &systems, combination, window)?;
        arcs.extend(file.arcs);
    }
    let mut config = smooth::CheckConfig::new(interval_s, args.smoothing_s);
    config.form = crate::run::parse_form(&args.propagator)?;
    config.sigma_phase_m = args.sigma_phase_m;
    config.direct_converged =
        !pvt::engine::direct_calibration_applies(&table, interval_s, args.smoothing_s);
    let check = super::validate::check_arcs(&table, &arcs, config)?;
    let mut rows = Vec::new();
    for m in check.models() {
        for c in m.age_classes() {
            rows.push(AgeRow {
                model: m.key().to_string(),
                age_class: c.class.label().to_string(),
                propagated: AgeRatio::of(&c.propagated),
                elevation: c.direct.as_ref().map(AgeRatio::of),
            });
        }
    }
    Ok(rows)
}

/// `1.02 ± 0.05 [34] ok`, `-` without a ratio; not judged: `(not judged)`.
fn age_ratio_text(r: Option<&AgeRatio>) -> String {
    let Some(r) = r else { return "-".into() };
    let Some(x) = r.ratio else { return "-".into() };
    let se = r.ratio_se.map_or(String::new(), |s| format!(" ± {s:.2}"));
    let verdict = if r.judged {
        r.verdict.unwrap_or("-")
    } else {
        "not judged"
    };
    format!("{x:.2}{se} [{}] {verdict}", r.arcs)
}

/// The per-age table and its sentences, every one generated from the table's numbers.
pub fn age_md(rows: &[AgeRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| model | age k | samples | propagated: ratio ± se [arcs] | elevation-only: ratio ± se [arcs] |\n|---|---|---|---|---|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            r.model,
            r.age_class,
            r.propagated.samples,
            age_ratio_text(Some(&r.propagated)),
            age_ratio_text(r.elevation.as_ref())
        );
    }
    let _ = writeln!(s);
    let models: Vec<&str> = {
        let mut m: Vec<&str> = rows.iter().map(|r| r.model.as_str()).collect();
        m.dedup();
        m
    };
    for model in models {
        let of: Vec<&AgeRow> = rows.iter().filter(|r| r.model == model).collect();
        let mut parts = Vec::new();
        for (name, pick) in [
            (
                "propagated",
                (|r: &AgeRow| Some(r.propagated)) as fn(&AgeRow) -> Option<AgeRatio>,
            ),
            ("elevation-only", |r: &AgeRow| r.elevation),
        ] {
            let mut by: BTreeMap<&str, Vec<String>> = BTreeMap::new();
            let mut unjudged = Vec::new();
            for r in &of {
                let Some(a) = pick(r) else { continue };
                let Some(x) = a.ratio else { continue };
                if a.judged {
                    by.entry(a.verdict.unwrap_or("-"))
                        .or_default()
                        .push(format!("k = {} ({x:.2})", r.age_class));
                } else {
                    unjudged.push(format!("k = {}", r.age_class));
                }
            }
            let mut said = Vec::new();
            for (verdict, what) in [
                (
                    "ok",
                    format!("is within [{OVER_BOUND_RATIO:.2}, {UNDER_BOUND_RATIO:.2}]"),
                ),
                (
                    "under-bound",
                    format!("under-bounds (ratio > {UNDER_BOUND_RATIO:.2})"),
                ),
                (
                    "over-bound",
                    format!("over-bounds (ratio < {OVER_BOUND_RATIO:.2})"),
                ),
            ] {
                if let Some(list) = by.get(verdict) {
                    said.push(format!("{what} at {}", list.join(", ")));
                }
            }
            if !unjudged.is_empty() {
                said.push(format!("is not judged at {}", unjudged.join(", ")));
            }
            if !said.is_empty() {
                parts.push(format!("the {name} σ {}", said.join("; ")));
            }
        }
        if !parts.is_empty() {
            let _ = writeln!(s, "{model}: {}.\n", parts.join("; "));
        }
    }
    s
}

/// Runs `compare`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (hal, val) = parse_alert_limits(&args.alert_limits)?;
    let system = args.pictures.time_system()?;
    let mut truth_errors = args
        .truth_errors
        .as_deref()
        .map(read_truth_errors)
        .transpose()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let modes = [
        ("propagated", Weighting::Propagated),
        ("elevation", Weighting::Elevation),
        ("equal", Weighting::Equal),
    ];
    let mut outputs = Vec::new();
    let mut tracks = None;
    for (name, w) in modes {
        eprintln!("pvt-app: compare: {name} weighting");
        // The σ tracks of the propagated run (the first) for its plot.
        let (run, t) = mode_run(&args.run, w, outputs.is_empty())?;
        tracks = tracks.or(t);
        outputs.push((name, run));
    }
    let mut reports: BTreeMap<&str, ModeReport> = outputs
        .iter()
        .map(|(n, o)| (*n, mode_report(o, hal, val)))
        .collect();
    common_availability(&mut reports, &outputs, hal, val);
    // The run's interval, learnt from the epochs (obs::interval); one epoch: any value.
    let dt_s = outputs[0].1.interval_s.unwrap_or(1.0);
    let normalised = match &mut truth_errors {
        Some(t) => {
            let table = crate::run::load_table(args.run.calibration.as_deref())?;
            Some(normalised_table(
                t,
                &table,
                &outputs[0].1.signals,
                args.run.smoothing_s,
                dt_s,
            )?)
        }
        None => None,
    };
    let frame = crate::plot::Frame::new(
        &outputs[0].1.marker,
        outputs[0].1.epochs.first().map(|r| r.time),
        system,
    );
    plots(&args.out, &outputs, tracks.as_mut(), &frame, (hal, val))?;
    eprintln!("pvt-app: compare: restarted-filter check per filter age");
    let ages = restarted_by_age(&args.run, dt_s)?;
    let json = serde_json::json!({
        "format": "pvt-compare/1",
        "observation_file": args.run.obs_path()?.display().to_string(),
        "alert_limits_m": {"hal": hal, "val": val},
        "modes": reports,
        "normalised_smoothed_error": normalised,
        "restarted_by_age": ages,
    });
    let text = serde_json::to_string_pretty(&json).context("serialising the report")?;
    write_atomically(&args.out.join("report.json"), text.as_bytes())?;
    let md = report_md(
        &args,
        &reports,
        normalised.as_deref(),
        &ages,
        dt_s,
        hal,
        val,
        &outputs[0].1,
    );
    write_atomically(&args.out.join("report.md"), md.as_bytes())?;
    // A closed stdout (`compare ... | head`) ends quietly (main maps the broken pipe to exit 0).
    let mut stdout = std::io::stdout().lock();
    write!(stdout, "{}", table(&reports, hal, val))?;
    writeln!(stdout, "report: {}", args.out.join("report.md").display())?;
    if let Some(dir) = &args.pictures.report {
        crate::figures::markdown_report(
            dir,
            &format!("pvt-app compare: {}", args.run.obs_path()?.display()),
            &frame,
            &md,
            crate::figures::run_files(&args.run),
            Some(&args.out),
        )?;
    }
    Ok(())
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.3}"))
}

/// A statistic to 2 decimals, `n/a` when there is none.
fn fmt_opt2(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.2}"))
}

/// The comparison table (Markdown, also printed).
pub fn table(reports: &BTreeMap<&str, ModeReport>, hal: f64, val: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| mode | epochs | solved | LOS/epoch | H rms | V rms | H95 | V95 | HPL mean | VPL mean | avail {hal:.0}/{val:.0} | avail {hal:.0}/35 | misleading H/V |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for name in ["propagated", "elevation", "equal"] {
        let Some(r) = reports.get(name) else { continue };
        let mis = match (r.misleading_h, r.misleading_v) {
            (Some(h), Some(v)) => format!("{h}/{v}"),
            _ => "-".into(),
        };
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.4} | {:.4} | {mis} |",
            r.epochs,
            r.solved,
            fmt_opt2(r.sats_mean),
            fmt_opt(r.h_rms_m),
            fmt_opt(r.v_rms_m),
            fmt_opt(r.h95_m),
            fmt_opt(r.v95_m),
            fmt_opt2(r.hpl_mean_m),
            fmt_opt2(r.vpl_mean_m),
            r.availability,
            r.availability_val35
        );
    }
    s
}

fn report_md(
    args: &Args,
    reports: &BTreeMap<&str, ModeReport>,
    normalised: Option<&[NormalisedCell]>,
    ages: &[AgeRow],
    dt_s: f64,
    hal: f64,
    val: f64,
    _propagated: &ModeRun,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Propagated versus elevation-only weighting\n");
    let _ = writeln!(
        s,
        "Observation file `{}`; alert limits HAL {hal} m, VAL {val} m.\n",
        args.run
            .obs
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" ")
    );
    s.push_str(&table(reports, hal, val));
    let (p, e) = (&reports["propagated"], &reports["elevation"]);
    let _ = writeln!(s);
    s.push_str(&claims_md(p, e, hal, val));
    if let Some(cells) = normalised {
        let _ = writeln!(
            s,
            "\n## Normalised smoothed-range error (true error / σ), RMS per elevation bin and filter age\n\n\
             Hatch filters on the simulator's true iono-free code error of every line of sight, \
             started every {RESTART_EVERY} epochs and run up to {RESTART_RUN} epochs, so every filter \
             age is sampled; σ from this run's table.\n"
        );
        let _ = writeln!(
            s,
            "| elevation | age | n | propagated | elevation-only |\n|---|---|---|---|---|"
        );
        for c in cells {
            let _ = writeln!(
                s,
                "| {:.0}-{:.0}° | {} | {} | {:.3} | {:.3} |",
                c.elevation_from_deg,
                c.elevation_from_deg + NORM_BIN_DEG,
                c.age,
                c.n,
                c.propagated,
                c.elevation
            );
        }
        let _ = writeln!(
            s,
            "\nA value of 1 is an honest σ. Above 1 the model under-bounds (young filters under the \
             elevation-only model), below 1 it over-bounds (its converged σ is conservative)."
        );
    }
    {
        let c = smooth::CheckConfig::new(1.0, 1.0);
        let _ = writeln!(
            s,
            "\n## Restarted-filter check per filter age, both models\n\n\
             A Hatch filter started at every epoch of every code-minus-carrier arc ≥ {} s of this \
             file and run up to {} epochs (raw arc mean removed); empirical σ of its smoothed \
             error over the σ each model predicts for it, the elevation bins pooled per filter \
             age (docs/calibration.md). Judged with ≥ {} arcs and a standard error ≤ {}; \
             ok within [{OVER_BOUND_RATIO:.2}, {UNDER_BOUND_RATIO:.2}].\n",
            c.min_arc_s, c.max_epochs, c.min_arcs, c.max_ratio_se
        );
        let last_s = c.max_epochs as f64 * dt_s;
        let entry_s = CONVERGED_T_FACTOR * args.run.smoothing_s;
        let _ = writeln!(
            s,
            "k > 10 is k = 11-{} here: filters up to {last_s:.0} s old, {} the {entry_s:.0} s \
             (3T) after which the elevation mode uses a line of sight.\n",
            c.max_epochs,
            if last_s < entry_s {
                "younger than"
            } else {
                "reaching"
            }
        );
        if ages.is_empty() {
            let _ = writeln!(
                s,
                "No code-minus-carrier arc of this file is {} s long or longer: nothing to check.",
                c.min_arc_s
            );
        } else {
            s.push_str(&age_md(ages));
        }
    }
    let _ = writeln!(s, "\n## Plots\n");
    if reports.values().all(|r| r.solved == 0) {
        let _ = writeln!(s, "No epoch solved in any mode: no plots.");
        return s;
    }
    for (title, file) in [
        (
            "Stanford diagram, horizontal, propagated",
            "stanford_h_propagated.svg",
        ),
        (
            "Stanford diagram, vertical, propagated",
            "stanford_v_propagated.svg",
        ),
        (
            "Stanford diagram, horizontal, elevation-only",
            "stanford_h_elevation.svg",
        ),
        (
            "Stanford diagram, vertical, elevation-only",
            "stanford_v_elevation.svg",
        ),
        (
            "Stanford diagram, horizontal, equal",
            "stanford_h_equal.svg",
        ),
        ("Stanford diagram, vertical, equal", "stanford_v_equal.svg"),
        ("Protection levels against time", "pl_time.svg"),
        ("Lines of sight used against time", "los_time.svg"),
        (
            "σ of a rising and a setting satellite, both models",
            "sigma_rising_setting.svg",
        ),
    ] {
        let _ = writeln!(s, "![{title}]({file})");
    }
    s
}

fn plots(
    dir: &Path,
    outputs: &[(&str, ModeRun)],
    tracks: Option<&mut Tracks>,
    frame: &Frame,
    (hal, val): (f64, f64),
) -> anyhow::Result<()> {
    if outputs
        .iter()
        .all(|(_, out)| out.epochs.iter().all(|r| r.fix.is_none()))
    {
        // Nothing solved in any mode: no chart has a point (the report says so).
        eprintln!("pvt-app: compare: no epoch solved in any mode, no plots");
        return Ok(());
    }
    let mut pl_series = Vec::new();
    let mut los_series = Vec::new();
    let t0 = frame.t0;
    for (j, (name, out)) in outputs.iter().enumerate() {
        let t = |r: &EpochPoint| t0.map_or(0.0, |t0| r.time.seconds_since(t0));
        if out.truth {
            let mut h = Stanford::new(hal);
            let mut v = Stanford::new(val);
            for r in &out.epochs {
                if let (Some((eh, ev)), Some(s)) = (r.error_hv_m, r.fix) {
                    h.add(s.hpl_m, eh);
                    v.add(s.vpl_m, ev);
                }
            }
            if h.regions().total() > 0 {
                h.write(
                    &dir.join(format!("stanford_h_{name}.svg")),
                    &format!("Stanford-ESA diagram, horizontal, {name} weighting"),
                    frame,
                    "HPL (m)",
                    "horizontal position error (m)",
                    "HAL",
                )?;
                v.write(
                    &dir.join(format!("stanford_v_{name}.svg")),
                    &format!("Stanford-ESA diagram, vertical, {name} weighting"),
                    frame,
                    "VPL (m)",
                    "|vertical position error| (m)",
                    "VAL",
                )?;
            }
        }
        let sol = |f: fn(&Fix) -> f64| -> Vec<(f64, f64)> {
            out.epochs
                .iter()
                .filter_map(|r| r.fix.map(|s| (t(r), f(&s))))
                .collect()
        };
        pl_series.push(Series::line(format!("HPL {name}"), sol(|s| s.hpl_m)).index(j));
        pl_series.push(Series::dashed(format!("VPL {name}"), sol(|s| s.vpl_m)).index(j));
        los_series.push(
            Series::line(
                (*name).to_string(),
                out.epochs
                    .iter()
                    .map(|r| (t(r), r.fix.map_or(0.0, |s| s.used as f64)))
                    .collect(),
            )
            .index(j),
        );
    }
    Chart::new(
        "Protection levels by weighting",
        frame,
        frame.clock_axis(),
        Axis::log("protection level (m, log scale)"),
    )
    .series(pl_series)
    .write(&dir.join("pl_time.svg"))?;
    Chart::new(
        "Lines of sight used by weighting",
        frame,
        frame.clock_axis(),
        Axis::linear("lines of sight used (count)").from_zero(),
    )
    .series(los_series)
    .note("the first weighting is drawn widest: a later one equal to it leaves it visible")
    .write(&dir.join("los_time.svg"))?;
    match tracks {
        Some(t) => sigma_rising_setting(dir, t, frame),
        None => Ok(()),
    }
}

/// Bytes of a spilled track point ([`Tracks::add`]).
const TRACK_BYTES: usize = 40;

/// Of one satellite's track: points, first and last elevation (rad).
#[derive(Debug, Clone, Copy)]
struct TrackStat {
    len: usize,
    first_el_rad: f64,
    last_el_rad: f64,
}

/// Every line of sight of the propagated run as (time since the first epoch, elevation, σ
/// propagated, σ direct), kept on disk; per satellite only its length and end elevations in
/// memory.
pub struct Tracks {
    spill: Spill<TRACK_BYTES>,
    t0: Option<obs::Epoch>,
    stats: BTreeMap<Sat, TrackStat>,
}

impl Tracks {
    fn new() -> anyhow::Result<Tracks> {
        Ok(Tracks {
            spill: Spill::new()?,
            t0: None,
            stats: BTreeMap::new(),
        })
    }

    fn add(&mut self, row: &crate::run::Row) -> anyhow::Result<()> {
        let t0 = *self.t0.get_or_insert(row.result.time);
        let t = row.result.time.seconds_since(t0);
        for l in &row.result.lines {
            let mut rec = [0u8; TRACK_BYTES];
            let system = u8::try_from(l.sat.system.index()).unwrap_or(u8::MAX);
            Packer::new(&mut rec)
                .u8(system)
                .u8(l.sat.prn)
                .u8(u8::from(l.sigma_direct_m.is_some()))
                .u8(0)
                .u32(0)
                .f64(t)
                .f64(l.elevation_rad)
                .f64(l.sigma_propagated_m)
                .f64(l.sigma_direct_m.unwrap_or(0.0));
            self.spill.push(&rec)?;
            self.stats
                .entry(l.sat)
                .and_modify(|s| {
                    s.len += 1;
                    s.last_el_rad = l.elevation_rad;
                })
                .or_insert(TrackStat {
                    len: 1,
                    first_el_rad: l.elevation_rad,
                    last_el_rad: l.elevation_rad,
                });
        }
        Ok(())
    }
}

/// σ against time for one rising and one setting satellite, propagated and elevation-only.
fn sigma_rising_setting(dir: &Path, tracks: &mut Tracks, frame: &Frame) -> anyhow::Result<()> {
    if tracks.t0.is_none() {
        return Ok(());
    }
    // Rising: the track with the largest elevation gain that starts low; setting: the largest loss.
    let gain = |v: &TrackStat| v.last_el_rad - v.first_el_rad;
    let rising = tracks
        .stats
        .iter()
        .filter(|(_, v)| v.len > 10)
        .max_by(|a, b| gain(a.1).total_cmp(&gain(b.1)))
        .map(|(s, _)| *s);
    let setting = tracks
        .stats
        .iter()
        .filter(|(_, v)| v.len > 10)
        .min_by(|a, b| gain(a.1).total_cmp(&gain(b.1)))
        .map(|(s, _)| *s);
    // (t, σ propagated, σ direct) of the two satellites, from the spill.
    let mut points: BTreeMap<Sat, Vec<(f64, f64, Option<f64>)>> = BTreeMap::new();
    for sat in [rising, setting].into_iter().flatten() {
        points.insert(sat, Vec::new());
    }
    for rec in tracks.spill.read()? {
        let rec = rec?;
        let mut u = Unpacker::new(&rec);
        let system = obs::Constellation::ALL[usize::from(u.u8()) % obs::Constellation::ALL.len()];
        let sat = Sat::new(system, u.u8());
        let Some(v) = points.get_mut(&sat) else {
            continue;
        };
        let has_direct = u.u8() == 1;
        let _ = (u.u8(), u.u32());
        let t = u.f64();
        let _elevation_rad = u.f64();
        let propagated = u.f64();
        let direct = u.f64();
        v.push((t, propagated, has_direct.then_some(direct)));
    }
    // The tracks' times are seconds since the propagated run's first epoch, the frame's t0.
    let mut series = Vec::new();
    for (j, (label, track)) in [("rising", rising), ("setting", setting)]
        .into_iter()
        .enumerate()
    {
        let Some(sat) = track else { continue };
        let v = points.get(&sat).map_or(&[][..], Vec::as_slice);
        series.push(
            Series::line(
                format!("{sat} {label}, propagated"),
                v.iter().map(|p| (p.0, p.1)).collect(),
            )
            .index(2 * j),
        );
        series.push(
            Series::dashed(
                format!("{sat} {label}, elevation-only"),
                v.iter().filter_map(|p| p.2.map(|d| (p.0, d))).collect(),
            )
            .index(2 * j + 1),
        );
    }
    if series.is_empty() {
        return Ok(());
    }
    Chart::new(
        "Smoothed-range σ of a rising and a setting satellite",
        frame,
        frame.clock_axis(),
        Axis::linear("σ of the smoothed range (m)").from_zero(),
    )
    .series(series)
    .write(&dir.join("sigma_rising_setting.svg"))
}

/// How two figures compare at the precision they are printed with: the sentence never says
/// "lower" of two numbers that print the same.
fn compare_figure(
    name: &str,
    unit: &str,
    decimals: usize,
    p: Option<f64>,
    e: Option<f64>,
    lower_is_better: bool,
) -> Option<String> {
    let (a, b) = (p?, e?);
    let (sa, sb) = (format!("{a:.decimals$}"), format!("{b:.decimals$}"));
    let word = if sa == sb {
        return Some(format!("the same {name} ({sa}{unit} each)"));
    } else if (a < b) == lower_is_better {
        "a better"
    } else {
        "a worse"
    };
    Some(format!("{word} {name} ({sa}{unit} against {sb}{unit})"))
}

/// The report's claims, propagated against elevation-only, each generated from a number of its
/// tables: figures compared at their printed precision, the Stanford counts, the normalised
/// errors, the availability over common epochs. Nothing here is true by construction.
pub fn claims_md(p: &ModeReport, e: &ModeReport, hal: f64, val: f64) -> String {
    let mut s = String::new();
    let figures: Vec<String> = [
        compare_figure("H95", " m", 3, p.h95_m, e.h95_m, true),
        compare_figure("V95", " m", 3, p.v95_m, e.v95_m, true),
        compare_figure("mean HPL", " m", 2, p.hpl_mean_m, e.hpl_mean_m, true),
        compare_figure("mean VPL", " m", 2, p.vpl_mean_m, e.vpl_mean_m, true),
    ]
    .into_iter()
    .flatten()
    .collect();
    if !figures.is_empty() {
        let _ = writeln!(
            s,
            "**Accuracy and protection levels.** Against the elevation-only model, propagated \
             weighting has {}.\n",
            figures.join(", ")
        );
    }
    let _ =
        writeln!(
        s,
        "**Availability where both can solve.** {} epochs have no solution in at least one mode \
         (the elevation-only model waits for converged filters): they are left out here. Over \
         the other epochs availability at HAL {hal} m / VAL {val} m is {} (propagated) and {} \
         (elevation-only).\n",
        p.epochs_not_common,
        p.availability_common.map_or("n/a".into(), |a| format!("{a:.4}")),
        e.availability_common.map_or("n/a".into(), |a| format!("{a:.4}")),
    );
    if !p.stanford.is_empty() {
        let _ = writeln!(
            s,
            "**Stanford counts** (nominal / MI / HMI / unavailable; unavailable: no solution or PL \
             ≥ AL):\n\n| mode | HAL/VAL (m) | horizontal | vertical |\n|---|---|---|---|"
        );
        for (name, r) in [("propagated", p), ("elevation", e)] {
            for c in &r.stanford {
                let f = |x: &[usize; 4]| format!("{} / {} / {} / {}", x[0], x[1], x[2], x[3]);
                let _ = writeln!(
                    s,
                    "| {name} | {}/{} | {} | {} |",
                    c.hal_m,
                    c.val_m,
                    f(&c.h),
                    f(&c.v)
                );
            }
        }
        let _ = writeln!(s);
        for (name, r) in [("propagated", p), ("elevation", e)] {
            let mi: usize = r
                .stanford
                .iter()
                .map(|c| c.h[1] + c.h[2] + c.v[1] + c.v[2])
                .sum();
            let _ = writeln!(
                s,
                "{name}: {} at these limits.",
                if mi == 0 {
                    "no misleading epoch".to_string()
                } else {
                    format!("{mi} misleading axis-epochs")
                }
            );
        }
        let _ = writeln!(s);
    }
    if let (Some(a), Some(b)) = (p.normalised_error, e.normalised_error) {
        let _ = writeln!(
            s,
            "**Normalised position error** (|error| / formal σ; honest: RMS 1, vertical beyond 2σ \
             4.55 %, beyond 3σ 0.27 %):\n\n| mode | epochs | H RMS | V RMS | V > 2σ | V > 3σ |\n|---|---|---|---|---|---|"
        );
        for (name, x) in [("propagated", a), ("elevation", b)] {
            let _ = writeln!(
                s,
                "| {name} | {} | {:.2} | {:.2} | {:.2} % | {:.2} % |",
                x.n,
                x.h_rms,
                x.v_rms,
                100.0 * x.v_over_2,
                100.0 * x.v_over_3
            );
        }
        let _ = writeln!(s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(h95: f64, vpl: f64) -> ModeReport {
        ModeReport {
            epochs: 10,
            solved: 10,
            h_rms_m: Some(1.0),
            v_rms_m: Some(1.0),
            h95_m: Some(h95),
            v95_m: Some(2.0),
            hpl_mean_m: Some(3.11),
            vpl_mean_m: Some(vpl),
            availability: 1.0,
            availability_val35: 1.0,
            misleading_h: Some(0),
            misleading_v: Some(0),
            sats_mean: Some(13.17),
            availability_curve: Vec::new(),
            stanford: Vec::new(),
            normalised_error: None,
            availability_common: Some(1.0),
            epochs_not_common: 0,
        }
    }

    #[test]
    fn issue_20_comparatives_follow_the_printed_numbers() {
        // Propagated wins H95, loses VPL, ties the HPL at its printed precision.
        let p = report(0.500, 4.00);
        let e = report(0.600, 3.90);
        let text = claims_md(&p, &e, 40.0, 35.0);
        assert!(
            text.contains("a better H95 (0.500 m against 0.600 m)"),
            "{text}"
        );
        assert!(
            text.contains("a worse mean VPL (4.00 m against 3.90 m)"),
            "{text}"
        );
        assert!(text.contains("the same mean HPL (3.11 m each)"), "{text}");
        assert!(text.contains("the same V95 (2.000 m each)"), "{text}");
        // The other way round: the elevation-only model wins H95, propagated the VPL.
        let text = claims_md(&e, &p, 40.0, 35.0);
        assert!(
            text.contains("a worse H95 (0.600 m against 0.500 m)"),
            "{text}"
        );
        assert!(
            text.contains("a better mean VPL (3.90 m against 4.00 m)"),
            "{text}"
        );
        // 3.114 against 3.106 prints 3.11 both: never "worse on mean HPL (3.11 m against 3.11 m)".
        let mut a = report(0.5, 4.0);
        a.hpl_mean_m = Some(3.114);
        let mut b = report(0.5, 4.0);
        b.hpl_mean_m = Some(3.106);
        let text = claims_md(&a, &b, 40.0, 35.0);
        assert!(
            text.contains("the same mean HPL (3.11 m each)")
                && !text.contains("3.11 m against 3.11 m"),
            "{text}"
        );
    }

    fn age(ratio: f64, arcs: u64, judged: bool) -> AgeRatio {
        AgeRatio {
            samples: 1000,
            arcs,
            ratio: Some(ratio),
            ratio_se: Some(0.05),
            judged,
            verdict: Some(smooth::Verdict::of(ratio).as_str()),
        }
    }

    #[test]
    fn issue_20_age_text_follows_the_verdicts_of_each_model() {
        let rows = vec![
            AgeRow {
                model: "G C1W+C2W iono-free".into(),
                age_class: "1".into(),
                propagated: age(1.02, 40, true),
                elevation: Some(age(3.10, 40, true)),
            },
            AgeRow {
                model: "G C1W+C2W iono-free".into(),
                age_class: ">10".into(),
                propagated: age(0.70, 40, true),
                elevation: Some(age(0.95, 12, false)),
            },
        ];
        let text = age_md(&rows);
        assert!(
            text.contains("the propagated σ is within [0.80, 1.15] at k = 1 (1.02); over-bounds (ratio < 0.80) at k = >10 (0.70)"),
            "{text}"
        );
        assert!(
            text.contains("the elevation-only σ under-bounds (ratio > 1.15) at k = 1 (3.10); is not judged at k = >10"),
            "{text}"
        );
        assert!(text.contains("| G C1W+C2W iono-free | 1 | 1000 | 1.02 ± 0.05 [40] ok | 3.10 ± 0.05 [40] under-bound |"), "{text}");
        assert!(text.contains("0.95 ± 0.05 [12] not judged"), "{text}");
        // The other way round: the propagated σ under-bounds, the elevation-only one is ok.
        let swapped: Vec<AgeRow> = rows
            .iter()
            .map(|r| AgeRow {
                propagated: r.elevation.expect("elevation"),
                elevation: Some(r.propagated),
                ..r.clone()
            })
            .collect();
        let text = age_md(&swapped);
        assert!(text.contains("the propagated σ under-bounds (ratio > 1.15) at k = 1 (3.10); is not judged at k = >10"), "{text}");
        assert!(
            text.contains("the elevation-only σ is within [0.80, 1.15] at k = 1 (1.02)"),
            "{text}"
        );
    }

    #[test]
    fn issue_20_stanford_classes() {
        assert_eq!(stanford_class(Some(1.0), Some(2.0), 10.0), 0);
        assert_eq!(stanford_class(Some(3.0), Some(2.0), 10.0), 1);
        assert_eq!(stanford_class(Some(11.0), Some(2.0), 10.0), 2);
        assert_eq!(stanford_class(Some(1.0), Some(10.0), 10.0), 3);
        assert_eq!(stanford_class(None, None, 10.0), 3);
    }
}
