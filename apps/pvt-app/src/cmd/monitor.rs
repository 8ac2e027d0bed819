//! `pvt-app monitor`: range-domain integrity monitoring at a known station.
//!
//! Every line of sight at every epoch: the smoothed-range residual at the known position after
//! removing the receiver clock of its constellation (estimated robustly from the *other* lines
//! of sight of that constellation), its σ from the propagator and the error model, the
//! normalised residual r/σ and an alarm when |r| > K·σ. The statistic and its assumptions are
//! written out in docs/monitor.md.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::{Constellation, Epoch, Sat, TimeSystem};
use pvt::constants::{C_M_PER_S, OMEGA_E_GPS_RAD_PER_S};
use pvt::corrections::{earth_rotation, klobuchar_l1_m, tropo_mapping, troposphere_delay_m};
use pvt::engine::Weighting;
use pvt::geodesy::{azimuth_elevation, ecef_to_geodetic};
use serde::Serialize;
use stochastic::{Combination, ModelParams};

use crate::output::{write_atomically, AtomicFile};
use crate::plot::{Axis, Chart, Frame, Series, SkyPlot, Stanford};
use crate::run::{
    expand_inputs, load_table, parse_systems, run_streaming, FileKind, Navigation, Row, RunArgs,
    RunMeta,
};
use crate::spill::{Packer, Spill, SpillReader, Unpacker};

/// Options of `monitor`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    run: RunArgs,
    /// Alarm threshold K, within (0, 20]: a line of sight alarms when |residual| > K·σ.
    #[arg(long, default_value_t = DEFAULT_K_ALARM)]
    k_alarm: f64,
    /// Output folder for residuals.csv and summary.json (nothing is written without it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder for plots (normalised residual against time, histogram, sky plot, range-domain
    /// Stanford-ESA diagram).
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Range-domain alert limit of the Stanford-ESA diagram (|residual| against K·σ), m,
    /// within (0, 1000].
    #[arg(long, default_value_t = 10.0)]
    range_alert_limit_m: f64,
    #[command(flatten)]
    pictures: crate::report::Args,
}

/// The default alarm threshold K of the range-domain test (`--k-alarm`): the K_V of
/// ALGORITHM.md §5.
pub const DEFAULT_K_ALARM: f64 = 5.33;

/// Fewest other lines of sight of a constellation from which a clock is estimated: with three
/// the median survives one outlier.
const MIN_CLOCK_LINES: usize = 3;
/// A line whose pre-clock residual is further than this many σ from the clock estimate is left
/// out of that estimate (below the alarm K, so that a growing fault leaves the other lines'
/// clocks before it alarms).
const CLOCK_REJECT_K: f64 = 4.0;
/// Iterations of the reject-and-reweight loop (it stops earlier once the set is stable).
const CLOCK_MAX_ITERATIONS: usize = 10;
/// Width of the elevation bins of the summary (deg).
const ELEVATION_BIN_DEG: f64 = 10.0;
/// A satellite is listed when its mean or std lies further than this many standard errors from
/// the value expected under the model.
const FAR_Z: f64 = 3.0;
/// The two-sided probability of [`FAR_Z`] under a normal law.
const FAR_P: f64 = 0.0027;
/// Samples of one satellite further apart than this belong to different passes, whose
/// signal-in-space and troposphere errors are taken as independent (s).
const PASS_GAP_S: f64 = 1800.0;
/// The auto-correlation sum of the integrated correlation time stops at the first lag whose
/// correlation falls below this.
const ACF_CUTOFF: f64 = 0.05;
/// Largest lag of the auto-correlation sum (samples).
const ACF_MAX_LAG: usize = 300;
/// The fixed threshold of the per-constellation share (the K_V of ALGORITHM.md §5).
const SHARE_THRESHOLD: f64 = 5.33;
/// Satellites per time-series chart (one palette colour each, the ±K band takes the next).
const SATS_PER_CHART: usize = 5;
/// Histogram bin width of the normalised residual.
const HISTOGRAM_BIN: f64 = 0.25;
/// Histogram range ±.
const HISTOGRAM_HALF_RANGE: f64 = 8.0;
/// Filter-age classes of the summary.
const AGE_CLASSES: [(&str, u32, u32); 5] = [
    ("k=1", 1, 1),
    ("k=2-4", 2, 4),
    ("k=5-10", 5, 10),
    ("k=11-100", 11, 100),
    ("k>100", 101, u32::MAX),
];

/// One line of sight at one epoch, monitored.
#[derive(Debug, Clone, PartialEq)]
pub struct Residual {
    /// Receive time.
    pub time: Epoch,
    /// The satellite.
    pub sat: Sat,
    /// Elevation at the known position (rad).
    pub elevation_rad: f64,
    /// Azimuth at the known position (rad).
    pub azimuth_rad: f64,
    /// Filter age k.
    pub k: u32,
    /// Smoothed-range residual after the clock (m).
    pub residual_m: f64,
    /// The same residual without the code-bias correction (`--bias`): the range less its
    /// `code_bias_m`, the clock estimated from the other lines likewise uncorrected (m);
    /// `residual_m` without bias files.
    pub residual_nobias_m: f64,
    /// Total σ of the residual (m).
    pub sigma_m: f64,
    /// Propagated smoothed-range σ (m).
    pub sigma_smoothed_m: f64,
    /// Signal-in-space σ (m).
    pub sigma_sis_m: f64,
    /// Troposphere residual σ (m).
    pub sigma_tropo_m: f64,
    /// Ionosphere residual σ (m; 0 for iono-free).
    pub sigma_iono_m: f64,
    /// σ of the clock estimate (m).
    pub sigma_clock_m: f64,
    /// Lines of sight in the clock estimate.
    pub clock_lines: usize,
    /// Share of σ² in errors that stay nearly constant over a pass (signal in space,
    /// troposphere, noise floor): what averaging over time does not remove.
    pub slow_share: f64,
    /// Integrated correlation time (samples) of the rest, from the error model: the variance
    /// of a long mean of the smoothed error is S(0)/N with S(0) = σ_WN² + σ_GM² (1+a)/(1-a)
    /// the raw error's spectral density at zero (the Hatch filter has unit gain at zero
    /// frequency), so the time is S(0) / (σ_smoothed² - σ_NF²).
    pub correlation_samples: f64,
    /// |residual| > K·σ.
    pub alarm: bool,
}

impl Residual {
    /// r/σ.
    pub fn normalised(&self) -> f64 {
        self.residual_m / self.sigma_m
    }
}

/// A line of sight of one epoch, before the clock.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    sat: Sat,
    elevation_rad: f64,
    azimuth_rad: f64,
    k: u32,
    /// range − geometry − troposphere (− ionosphere): clock + error (m).
    pre_clock_m: f64,
    /// The code-bias correction in `pre_clock_m` (m; 0 without one).
    code_bias_m: f64,
    sigma_smoothed_m: f64,
    sigma_sis_m: f64,
    sigma_tropo_m: f64,
    sigma_iono_m: f64,
    sigma_nf_m: f64,
}

impl Candidate {
    fn variance_m2(&self) -> f64 {
        self.sigma_smoothed_m.powi(2)
            + self.sigma_sis_m.powi(2)
            + self.sigma_tropo_m.powi(2)
            + self.sigma_iono_m.powi(2)
    }
}

/// A robust clock estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockEstimate {
    /// The clock (m).
    pub clock_m: f64,
    /// Its variance (m²): 1/Σw over the lines kept.
    pub variance_m2: f64,
    /// Lines kept.
    pub used: usize,
}

/// The clock from (pre-clock residual, σ) pairs: start at the median, then repeat a weighted
/// mean (w = 1/σ²) over the lines within [`CLOCK_REJECT_K`]·σ of the current estimate until
/// the set is stable. `None` with fewer than [`MIN_CLOCK_LINES`] lines or fewer than two kept.
pub fn robust_clock(lines: &[(f64, f64)]) -> Option<ClockEstimate> {
    if lines.len() < MIN_CLOCK_LINES
        || lines
            .iter()
            .any(|(y, s)| !(y.is_finite() && s.is_finite() && *s > 0.0))
    {
        return None;
    }
    let mut ys: Vec<f64> = lines.iter().map(|l| l.0).collect();
    ys.sort_by(f64::total_cmp);
    let n = ys.len();
    let mut clock = if n % 2 == 1 {
        ys[n / 2]
    } else {
        0.5 * (ys[n / 2 - 1] + ys[n / 2])
    };
    let mut variance = 0.0;
    let mut kept: Vec<bool> = Vec::new();
    for _ in 0..CLOCK_MAX_ITERATIONS {
        let now: Vec<bool> = lines
            .iter()
            .map(|(y, s)| (y - clock).abs() <= CLOCK_REJECT_K * (s * s + variance).sqrt())
            .collect();
        let (mut sw, mut swy) = (0.0, 0.0);
        for ((y, s), k) in lines.iter().zip(&now) {
            if *k {
                sw += 1.0 / (s * s);
                swy += y / (s * s);
            }
        }
        if now.iter().filter(|k| **k).count() < 2 || sw <= 0.0 {
            return None;
        }
        clock = swy / sw;
        variance = 1.0 / sw;
        if now == kept {
            break;
        }
        kept = now;
    }
    Some(ClockEstimate {
        clock_m: clock,
        variance_m2: variance,
        used: kept.iter().filter(|k| **k).count(),
    })
}

/// Why a line of sight got no residual.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct Skips {
    /// Below the elevation mask at the known position.
    pub below_mask: usize,
    /// σ or range not finite.
    pub invalid: usize,
    /// Fewer than [`MIN_CLOCK_LINES`] other lines of its constellation (or too many rejected).
    pub no_clock: usize,
}

/// Settings of the residual computation.
#[derive(Debug, Clone)]
struct Settings {
    k_alarm: f64,
    mask_rad: f64,
    tropo_zenith_sigma_m: f64,
    iono_residual_share: f64,
    /// Klobuchar α, β when the combination carries ionosphere.
    klobuchar: Option<([f64; 4], [f64; 4])>,
    /// Error-model parameters per constellation at 0, 1, ..., 90° elevation.
    models: BTreeMap<Constellation, Vec<ModelParams>>,
}

/// Residuals of every line of sight of one epoch at the known position `truth_ecef_m`,
/// appended to `result`. Their `correlation_samples` are left at 1: they depend on the epoch
/// spacing, known once the run is over ([`correlation_samples`]).
fn row_residuals(
    row: &Row,
    truth_ecef_m: [f64; 3],
    s: &Settings,
    skips: &mut Skips,
    result: &mut Vec<Residual>,
) {
    let g = ecef_to_geodetic(truth_ecef_m);
    let t = row.result.time;
    let tow_s = t.gps_week_tow_s().1;
    let mut by_system: BTreeMap<Constellation, Vec<Candidate>> = BTreeMap::new();
    for l in &row.result.lines {
        // The solver's range model (pvt::lsq): the transmit-time position rotated by the
        // Earth's rotation over the flight time, then the troposphere at the elevation.
        let d = [
            l.sat_pos_ecef_m[0] - truth_ecef_m[0],
            l.sat_pos_ecef_m[1] - truth_ecef_m[1],
            l.sat_pos_ecef_m[2] - truth_ecef_m[2],
        ];
        let tau_s = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() / C_M_PER_S;
        let sat = earth_rotation(l.sat_pos_ecef_m, tau_s, OMEGA_E_GPS_RAD_PER_S);
        let rho = pvt::distance_m(truth_ecef_m, sat);
        let (az, el) = azimuth_elevation(truth_ecef_m, sat);
        if el < s.mask_rad {
            skips.below_mask += 1;
            continue;
        }
        let (iono_m, sigma_iono_m) = match s.klobuchar {
            Some((a, b)) => {
                let d = klobuchar_l1_m(a, b, g, az, el, tow_s);
                (d, s.iono_residual_share * d)
            }
            None => (0.0, 0.0),
        };
        let c = Candidate {
            sat: l.sat,
            elevation_rad: el,
            azimuth_rad: az,
            k: l.k,
            pre_clock_m: l.range_m - rho - troposphere_delay_m(g, el) - iono_m,
            code_bias_m: l.code_bias_m.unwrap_or(0.0),
            sigma_smoothed_m: l.sigma_propagated_m,
            sigma_sis_m: l.sigma_sis_m,
            sigma_tropo_m: s.tropo_zenith_sigma_m * tropo_mapping(el),
            sigma_iono_m,
            sigma_nf_m: 0.0,
        };
        let c = with_model(c, model_at(&s.models, l.sat.system, el));
        let v = c.variance_m2();
        if !(c.pre_clock_m.is_finite() && v.is_finite() && v > 0.0) {
            skips.invalid += 1;
            continue;
        }
        by_system.entry(l.sat.system).or_default().push(c);
    }
    for lines in by_system.values() {
        for (i, c) in lines.iter().enumerate() {
            let others: Vec<(f64, f64)> = lines
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, o)| (o.pre_clock_m, o.variance_m2().sqrt()))
                .collect();
            let Some(clock) = robust_clock(&others) else {
                skips.no_clock += 1;
                continue;
            };
            // Before the code biases: the same estimate on the uncorrected ranges (the
            // corrected clock when that one keeps too few lines).
            let uncorrected: Vec<(f64, f64)> = lines
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, o)| (o.pre_clock_m - o.code_bias_m, o.variance_m2().sqrt()))
                .collect();
            let clock_nobias_m = if lines.iter().any(|o| o.code_bias_m != 0.0) {
                robust_clock(&uncorrected).map_or(clock.clock_m, |c| c.clock_m)
            } else {
                clock.clock_m
            };
            let line_var = c.variance_m2();
            let var = line_var + clock.variance_m2;
            let sigma_m = var.sqrt();
            let residual_m = c.pre_clock_m - clock.clock_m;
            let residual_nobias_m = c.pre_clock_m - c.code_bias_m - clock_nobias_m;
            let slow = c.sigma_sis_m.powi(2) + c.sigma_tropo_m.powi(2) + c.sigma_nf_m.powi(2);
            result.push(Residual {
                time: t,
                sat: c.sat,
                elevation_rad: c.elevation_rad,
                azimuth_rad: c.azimuth_rad,
                k: c.k,
                residual_m,
                residual_nobias_m,
                sigma_m,
                sigma_smoothed_m: c.sigma_smoothed_m,
                sigma_sis_m: c.sigma_sis_m,
                sigma_tropo_m: c.sigma_tropo_m,
                sigma_iono_m: c.sigma_iono_m,
                sigma_clock_m: clock.variance_m2.sqrt(),
                clock_lines: clock.used,
                slow_share: (slow / var).clamp(0.0, 1.0),
                // Set from the spill once the epoch spacing is known.
                correlation_samples: 1.0,
                alarm: residual_m.abs() > s.k_alarm * sigma_m,
            });
        }
    }
}

fn model_at(
    table: &BTreeMap<Constellation, Vec<ModelParams>>,
    sys: Constellation,
    el: f64,
) -> Option<ModelParams> {
    table.get(&sys).and_then(|v| {
        let i = el.to_degrees().round().clamp(0.0, 90.0) as usize;
        v.get(i).copied()
    })
}

/// The noise floor of a candidate (its correlation time: [`correlation_samples`]).
fn with_model(mut c: Candidate, model: Option<ModelParams>) -> Candidate {
    if let Some(m) = model {
        c.sigma_nf_m = m.sigma_nf_m().min(c.sigma_smoothed_m);
    }
    c
}

/// The model's integrated correlation time (samples) of a line of sight's fast error at epoch
/// spacing `dt_s` (see [`Residual::correlation_samples`]); 1 without a model.
fn correlation_samples(model: Option<ModelParams>, sigma_smoothed_m: f64, dt_s: f64) -> f64 {
    let Some(m) = model else {
        return 1.0;
    };
    let sigma_nf_m = m.sigma_nf_m().min(sigma_smoothed_m);
    let a = (-dt_s / m.tau_s()).exp();
    let s0 = m.sigma_wn_m().powi(2) + m.sigma_gm_m().powi(2) * (1.0 + a) / (1.0 - a).max(1e-12);
    let fast = sigma_smoothed_m.powi(2) - sigma_nf_m.powi(2);
    if fast > 0.0 && s0.is_finite() {
        (s0 / fast).max(1.0)
    } else {
        1.0
    }
}

/// count, mean, std (divisor n), rms, 99.9th percentile of |x|, alarms.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Moments {
    /// Samples.
    pub count: usize,
    /// Mean of the normalised residual.
    pub mean: f64,
    /// Standard deviation of the normalised residual (divisor n).
    pub std: f64,
    /// RMS of the normalised residual (about 0).
    pub rms: f64,
    /// 99.9th percentile of |normalised| (nearest rank).
    pub p999_abs: f64,
    /// Mean residual (m).
    pub mean_m: f64,
    /// Standard deviation of the residual (m).
    pub std_m: f64,
    /// Mean σ (m).
    pub mean_sigma_m: f64,
    /// Alarms (|r| > K·σ).
    pub alarms: usize,
    /// Share with |normalised| > 5.33.
    pub share_above_5_33: f64,
}

/// The 99.9th percentile of |normalised| in [`Moments::p999_abs`].
const P999: f64 = 99.9;

/// `f64`'s `Sum` starts from its neutral element; the running sums below start from the same,
/// so that they are bit for bit the `iter().sum()` of the values in the same order.
fn sum_start() -> f64 {
    std::iter::empty::<f64>().sum()
}

/// An `f64` ordered by `total_cmp` (as [`crate::stats::percentile`] sorts).
#[derive(Debug, Clone, Copy)]
struct Total(f64);

impl PartialEq for Total {
    fn eq(&self, other: &Self) -> bool {
        self.0.total_cmp(&other.0).is_eq()
    }
}
impl Eq for Total {}
impl PartialOrd for Total {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Total {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// [`Moments`] of a group of residuals met one at a time, in two passes over the same
/// sequence: [`MomentSums::add`] on all, [`MomentSums::start_second_pass`], then
/// [`MomentSums::add_again`] on all. Memory: the largest 0.1 % of |normalised| (the 99.9th
/// percentile, nearest rank), not the samples.
#[derive(Debug, Clone)]
struct MomentSums {
    n: usize,
    sum_z: f64,
    sum_z2: f64,
    sum_m: f64,
    sum_sigma: f64,
    alarms: usize,
    above: usize,
    mean: f64,
    mean_m: f64,
    sum_dz2: f64,
    sum_dm2: f64,
    /// The `keep` largest |normalised| (a min-heap).
    top: std::collections::BinaryHeap<std::cmp::Reverse<Total>>,
    keep: usize,
}

impl Default for MomentSums {
    fn default() -> Self {
        MomentSums {
            n: 0,
            sum_z: sum_start(),
            sum_z2: sum_start(),
            sum_m: sum_start(),
            sum_sigma: sum_start(),
            alarms: 0,
            above: 0,
            mean: 0.0,
            mean_m: 0.0,
            sum_dz2: sum_start(),
            sum_dm2: sum_start(),
            top: std::collections::BinaryHeap::new(),
            keep: 0,
        }
    }
}

impl MomentSums {
    fn add(&mut self, r: &Residual) {
        let z = r.normalised();
        self.n += 1;
        self.sum_z += z;
        self.sum_z2 += z * z;
        self.sum_m += r.residual_m;
        self.sum_sigma += r.sigma_m;
        self.alarms += usize::from(r.alarm);
        self.above += usize::from(z.abs() > SHARE_THRESHOLD);
    }

    fn start_second_pass(&mut self) {
        if self.n == 0 {
            return;
        }
        let nf = self.n as f64;
        self.mean = self.sum_z / nf;
        self.mean_m = self.sum_m / nf;
        // Nearest rank r of n ascending values: the (n - r + 1)-th largest.
        let rank = ((P999 / 100.0) * nf).ceil() as usize;
        self.keep = self.n - rank.clamp(1, self.n) + 1;
    }

    fn add_again(&mut self, r: &Residual) {
        let z = r.normalised();
        self.sum_dz2 += (z - self.mean).powi(2);
        self.sum_dm2 += (r.residual_m - self.mean_m).powi(2);
        self.top.push(std::cmp::Reverse(Total(z.abs())));
        if self.top.len() > self.keep {
            self.top.pop();
        }
    }

    fn moments(&self) -> Moments {
        let n = self.n;
        if n == 0 {
            return Moments::default();
        }
        let nf = n as f64;
        Moments {
            count: n,
            mean: self.mean,
            std: (self.sum_dz2 / nf).sqrt(),
            rms: (self.sum_z2 / nf).sqrt(),
            p999_abs: self.top.peek().map_or(0.0, |t| t.0 .0),
            mean_m: self.mean_m,
            std_m: (self.sum_dm2 / nf).sqrt(),
            mean_sigma_m: self.sum_sigma / nf,
            alarms: self.alarms,
            share_above_5_33: self.above as f64 / nf,
        }
    }
}

/// Splits a satellite's samples, met in time order, into arcs where two samples are more than
/// `gap_s` apart: [`ArcSplitter::starts_arc`] says whether a sample opens a new one.
#[derive(Debug, Clone, Copy)]
struct ArcSplitter {
    gap_s: f64,
    last: Option<Epoch>,
}

impl ArcSplitter {
    fn new(gap_s: f64) -> ArcSplitter {
        ArcSplitter { gap_s, last: None }
    }

    fn starts_arc(&mut self, t: Epoch) -> bool {
        let new = match self.last {
            Some(p) => t.seconds_since(p) > self.gap_s,
            None => true,
        };
        self.last = Some(t);
        new
    }
}

/// Integrated correlation time (samples) 1 + 2 Σ ρ_k of the normalised residual with each
/// arc's mean removed (the slow, per-pass part), pooled over arcs given one at a time
/// ([`Correlation::add_arc`]); the sum stops at the first lag below [`ACF_CUTOFF`]. Each lag's
/// sum runs over the arcs in the order given, as one loop over all of them would.
#[derive(Debug, Clone)]
struct Correlation {
    c0: f64,
    n0: usize,
    /// Per lag 1..=ACF_MAX_LAG (index 0 unused): Σ `a[i]·a[i-lag]` and its count.
    lag_sums: Vec<(f64, usize)>,
}

impl Default for Correlation {
    fn default() -> Self {
        Correlation {
            c0: sum_start(),
            n0: 0,
            lag_sums: vec![(0.0, 0); ACF_MAX_LAG + 1],
        }
    }
}

impl Correlation {
    fn add_arc(&mut self, arc: &[f64]) {
        if arc.len() < 2 {
            return;
        }
        let m = arc.iter().sum::<f64>() / arc.len() as f64;
        let centred: Vec<f64> = arc.iter().map(|v| v - m).collect();
        for v in &centred {
            self.c0 += v * v;
        }
        self.n0 += centred.len();
        for (lag, (s, n)) in self.lag_sums.iter_mut().enumerate().skip(1) {
            for i in lag..centred.len() {
                *s += centred[i] * centred[i - lag];
                *n += 1;
            }
        }
    }

    fn finish(&self) -> (f64, usize) {
        if self.n0 == 0 || self.c0 <= 0.0 {
            return (1.0, 0);
        }
        let var0 = self.c0 / self.n0 as f64;
        let mut tau = 1.0;
        let mut last = 0;
        for (lag, &(s, n)) in self.lag_sums.iter().enumerate().skip(1) {
            if n < 10 {
                break;
            }
            let rho = s / n as f64 / var0;
            if rho < ACF_CUTOFF {
                break;
            }
            tau += 2.0 * rho;
            last = lag;
        }
        (tau, last)
    }
}

/// [`Correlation`] of arcs given at once.
#[cfg(test)]
fn integrated_correlation(arcs: &[Vec<f64>]) -> (f64, usize) {
    let mut c = Correlation::default();
    for a in arcs {
        c.add_arc(a);
    }
    c.finish()
}

/// One satellite's summary with the test against (0, 1).
#[derive(Debug, Clone, Serialize)]
pub struct SatSummary {
    /// Satellite.
    pub sat: String,
    /// Moments of its residuals.
    #[serde(flatten)]
    pub moments: Moments,
    /// Mean residual without the code-bias correction (m; [`Residual::residual_nobias_m`]):
    /// `mean_m` without bias files.
    pub mean_nobias_m: f64,
    /// Passes (separated by more than 30 min).
    pub passes: usize,
    /// Mean model correlation time of the fast part (samples).
    pub correlation_samples: f64,
    /// Mean slow share of σ² (signal in space, troposphere, noise floor).
    pub slow_share: f64,
    /// Standard error of the mean under the model.
    pub se_mean: f64,
    /// Expected std under the model (below 1 because a pass's slow error is partly in the mean).
    pub expected_std: f64,
    /// Standard error of the std under the model.
    pub se_std: f64,
    /// |mean| > 3 se_mean or |std - expected_std| > 3 se_std.
    pub far: bool,
    /// Which test failed: `mean`, `std high`, `std low` (joined by `, `), empty when none.
    pub far_reason: String,
}

/// Per constellation.
#[derive(Debug, Clone, Serialize)]
pub struct SystemSummary {
    /// Constellation letter.
    pub system: String,
    /// Moments.
    #[serde(flatten)]
    pub moments: Moments,
    /// Mean integrated correlation time of the model (s): what the tests use.
    pub correlation_model_s: f64,
    /// Integrated correlation time of the normalised residuals with each arc's mean removed,
    /// measured (s): for comparison (arc-mean removal and the cut at ρ < 0.05 make it short).
    pub correlation_measured_s: f64,
    /// RMS over satellites of the per-satellite mean residual (m).
    pub rms_sat_mean_m: f64,
    /// The same without the code-bias correction ([`SatSummary::mean_nobias_m`]; m).
    pub rms_sat_mean_nobias_m: f64,
    /// What the model expects of it: RMS of the slow σ (signal in space, troposphere, noise
    /// floor) over the samples (m).
    pub model_slow_sigma_m: f64,
    /// Σ over satellites of (mean / se_mean)²: χ² with one degree of freedom per satellite
    /// under the model.
    pub sat_mean_chi2: f64,
    /// Satellites in that sum.
    pub sat_mean_dof: usize,
    /// The χ² quantile at 1 - 0.27 % (the two-sided 3σ of one satellite).
    pub sat_mean_chi2_limit: f64,
    /// The per-satellite means spread more than the model allows (typically: the
    /// signal-in-space σ of the constellation is too small for these data).
    pub sat_means_far: bool,
}

/// Per elevation bin or filter-age class.
#[derive(Debug, Clone, Serialize)]
pub struct BinSummary {
    /// Bin label (`10-20` deg, or `k=2-4`).
    pub bin: String,
    /// Moments.
    #[serde(flatten)]
    pub moments: Moments,
}

/// What the sampling test of one satellite needs, gathered one residual at a time.
#[derive(Debug, Clone)]
struct SatSums {
    moments: MomentSums,
    /// Samples per pass (split at [`PASS_GAP_S`]).
    passes: Vec<usize>,
    split: ArcSplitter,
    sum_slow: f64,
    sum_tau: f64,
    sum_nobias_m: f64,
}

impl Default for SatSums {
    fn default() -> Self {
        SatSums {
            moments: MomentSums::default(),
            passes: Vec::new(),
            split: ArcSplitter::new(PASS_GAP_S),
            sum_slow: sum_start(),
            sum_tau: sum_start(),
            sum_nobias_m: sum_start(),
        }
    }
}

impl SatSums {
    fn add(&mut self, r: &Residual) {
        self.moments.add(r);
        if self.split.starts_arc(r.time) {
            self.passes.push(0);
        }
        if let Some(p) = self.passes.last_mut() {
            *p += 1;
        }
        self.sum_slow += r.slow_share;
        self.sum_tau += r.correlation_samples;
        self.sum_nobias_m += r.residual_nobias_m;
    }

    /// The sampling test of the satellite, with the model's correlation time of each sample.
    fn summary(&self, sat: Sat) -> SatSummary {
        let m = self.moments.moments();
        let n = self.moments.n.max(1) as f64;
        let slow = self.sum_slow / n;
        // Σ_p (N_p/N)²: the weight of the per-pass constant part in the mean.
        let pass_weight: f64 = self.passes.iter().map(|&p| (p as f64 / n).powi(2)).sum();
        let tau = self.sum_tau / n;
        let fast_weight = (tau / n).min(1.0);
        let var_mean = slow * pass_weight + (1.0 - slow) * fast_weight;
        let expected_var = (1.0 - var_mean).max(1e-6);
        // Variance of the sample variance: fast part 2(1-s)²τ/N; slow part (the spread of the
        // per-pass constants about their mean) 2s²(1 - Σw²)Σw², w = N_p/N, which is
        // 2s²(P-1)/P² for P equal passes and 0 for one pass (its constant is all in the mean).
        let var_var = 2.0 * (1.0 - slow).powi(2) * fast_weight
            + 2.0 * slow.powi(2) * (1.0 - pass_weight) * pass_weight;
        let expected_std = expected_var.sqrt();
        let se_mean = var_mean.sqrt();
        let se_std = var_var.sqrt() / (2.0 * expected_std);
        let mut reasons = Vec::new();
        if m.mean.abs() > FAR_Z * se_mean {
            reasons.push("mean");
        }
        if m.std - expected_std > FAR_Z * se_std {
            reasons.push("std high");
        }
        if expected_std - m.std > FAR_Z * se_std {
            reasons.push("std low");
        }
        let far = !reasons.is_empty();
        SatSummary {
            sat: sat.to_string(),
            moments: m,
            mean_nobias_m: self.sum_nobias_m / n,
            passes: self.passes.len(),
            correlation_samples: tau,
            slow_share: slow,
            se_mean,
            expected_std,
            se_std,
            far,
            far_reason: reasons.join(", "),
        }
    }
}

/// The sampling test of one satellite from its residuals in time order.
#[cfg(test)]
fn sat_summary(sat: Sat, rs: &[&Residual]) -> SatSummary {
    let mut s = SatSums::default();
    rs.iter().for_each(|r| s.add(r));
    s.moments.start_second_pass();
    rs.iter().for_each(|r| s.moments.add_again(r));
    s.summary(sat)
}

/// Everything the summary holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Per constellation.
    pub per_constellation: Vec<SystemSummary>,
    /// Per satellite.
    pub per_satellite: Vec<SatSummary>,
    /// Per elevation bin.
    pub per_elevation_bin: Vec<BinSummary>,
    /// Per filter-age class.
    pub per_filter_age: Vec<BinSummary>,
    /// Satellites whose mean or std is far from the model's expectation.
    pub far_from_model: Vec<String>,
    /// Whether code biases corrected any residual (`--bias`): the table then shows the means
    /// before the correction too.
    pub code_biases: bool,
}

/// Bytes of one spilled residual ([`pack`]).
const RECORD_BYTES: usize = 80;

/// One residual as a spill record, numbered `seq` in the order computed. Only what the summary
/// and the plots read is kept (the CSV is written as the residuals are computed).
fn pack(seq: u64, r: &Residual) -> [u8; RECORD_BYTES] {
    let mut b = [0u8; RECORD_BYTES];
    let system = u8::try_from(r.sat.system.index()).unwrap_or(u8::MAX);
    Packer::new(&mut b)
        .u64(seq)
        .i64(r.time.gpst_ns())
        .u8(system)
        .u8(r.sat.prn)
        .u8(u8::from(r.alarm))
        .u8(0)
        .u32(r.k)
        .f64(r.elevation_rad)
        .f64(r.azimuth_rad)
        .f64(r.residual_m)
        .f64(r.sigma_m)
        .f64(r.slow_share)
        .f64(r.sigma_smoothed_m)
        .f64(r.residual_nobias_m);
    b
}

/// The residual of a [`pack`]ed record (time in GPST), with its model correlation time at
/// epoch spacing `dt_s`.
fn unpack(
    b: &[u8; RECORD_BYTES],
    models: &BTreeMap<Constellation, Vec<ModelParams>>,
    dt_s: f64,
) -> (u64, Residual) {
    let mut u = Unpacker::new(b);
    let seq = u.u64();
    let time = Epoch::from_ns(u.i64(), TimeSystem::Gpst);
    let system = Constellation::ALL[usize::from(u.u8()) % Constellation::ALL.len()];
    let sat = Sat::new(system, u.u8());
    let alarm = u.u8() == 1;
    let _ = u.u8();
    let k = u.u32();
    let elevation_rad = u.f64();
    let azimuth_rad = u.f64();
    let residual_m = u.f64();
    let sigma_m = u.f64();
    let slow_share = u.f64();
    let sigma_smoothed_m = u.f64();
    let residual_nobias_m = u.f64();
    let model = model_at(models, system, elevation_rad);
    let r = Residual {
        time,
        sat,
        elevation_rad,
        azimuth_rad,
        k,
        residual_m,
        residual_nobias_m,
        sigma_m,
        sigma_smoothed_m,
        sigma_sis_m: 0.0,
        sigma_tropo_m: 0.0,
        sigma_iono_m: 0.0,
        sigma_clock_m: 0.0,
        clock_lines: 0,
        slow_share,
        correlation_samples: correlation_samples(model, sigma_smoothed_m, dt_s),
        alarm,
    };
    (seq, r)
}

/// The residuals of a run, kept on disk: one spill per satellite, records in time order and
/// numbered in the order computed. Memory: one buffer per satellite.
#[derive(Default)]
struct Spilled {
    by_sat: BTreeMap<Sat, Spill<RECORD_BYTES>>,
    count: u64,
    /// The earliest residual time.
    t0: Option<Epoch>,
}

impl Spilled {
    fn push(&mut self, r: &Residual) -> anyhow::Result<()> {
        let spill = match self.by_sat.entry(r.sat) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => e.insert(Spill::new()?),
        };
        spill.push(&pack(self.count, r))?;
        self.count += 1;
        self.t0 = Some(self.t0.map_or(r.time, |t| t.min(r.time)));
        Ok(())
    }

    /// Every residual in the order computed (time, then constellation, then line of sight).
    fn for_each(
        &mut self,
        models: &BTreeMap<Constellation, Vec<ModelParams>>,
        dt_s: f64,
        f: &mut dyn FnMut(&Residual),
    ) -> anyhow::Result<()> {
        use std::cmp::Reverse;
        let mut readers: Vec<SpillReader<RECORD_BYTES>> = self
            .by_sat
            .values_mut()
            .map(Spill::read)
            .collect::<anyhow::Result<_>>()?;
        let mut current: Vec<Option<Residual>> = vec![None; readers.len()];
        let mut next = std::collections::BinaryHeap::new();
        for (i, reader) in readers.iter_mut().enumerate() {
            if let Some(rec) = reader.next() {
                let (seq, r) = unpack(&rec?, models, dt_s);
                current[i] = Some(r);
                next.push(Reverse((seq, i)));
            }
        }
        while let Some(Reverse((_, i))) = next.pop() {
            if let Some(r) = current[i].take() {
                f(&r);
            }
            if let Some(rec) = readers[i].next() {
                let (seq, r) = unpack(&rec?, models, dt_s);
                current[i] = Some(r);
                next.push(Reverse((seq, i)));
            }
        }
        Ok(())
    }

    /// The residuals of `sat`, in time order.
    fn of_sat(
        &mut self,
        sat: Sat,
        models: &BTreeMap<Constellation, Vec<ModelParams>>,
        dt_s: f64,
        f: &mut dyn FnMut(&Residual),
    ) -> anyhow::Result<()> {
        if let Some(spill) = self.by_sat.get_mut(&sat) {
            for rec in spill.read()? {
                f(&unpack(&rec?, models, dt_s).1);
            }
        }
        Ok(())
    }

    fn sats(&self) -> Vec<Sat> {
        self.by_sat.keys().copied().collect()
    }
}

/// Per constellation, gathered one residual at a time.
#[derive(Debug, Clone)]
struct SystemSums {
    moments: MomentSums,
    sum_tau: f64,
    sum_slow_var: f64,
    correlation: Correlation,
}

impl Default for SystemSums {
    fn default() -> Self {
        SystemSums {
            moments: MomentSums::default(),
            sum_tau: sum_start(),
            sum_slow_var: sum_start(),
            correlation: Correlation::default(),
        }
    }
}

fn elevation_bin(r: &Residual) -> i64 {
    (r.elevation_rad.to_degrees() / ELEVATION_BIN_DEG).floor() as i64
}

fn age_class(k: u32) -> Option<usize> {
    AGE_CLASSES
        .iter()
        .position(|(_, lo, hi)| (*lo..=*hi).contains(&k))
}

/// The summary of the spilled residuals: two passes in the order computed (moments of every
/// group), one satellite after the other (the correlation of the fast part per constellation,
/// over arcs of consecutive epochs).
fn summarise(
    spilled: &mut Spilled,
    models: &BTreeMap<Constellation, Vec<ModelParams>>,
    dt_s: f64,
) -> anyhow::Result<Summary> {
    let mut sats: BTreeMap<Sat, SatSums> = BTreeMap::new();
    let mut systems: BTreeMap<Constellation, SystemSums> = BTreeMap::new();
    let mut bins: BTreeMap<i64, MomentSums> = BTreeMap::new();
    let mut ages: Vec<MomentSums> = vec![MomentSums::default(); AGE_CLASSES.len()];
    let mut code_biases = false;
    spilled.for_each(models, dt_s, &mut |r| {
        code_biases |= r.residual_nobias_m != r.residual_m;
        sats.entry(r.sat).or_default().add(r);
        let s = systems.entry(r.sat.system).or_default();
        s.moments.add(r);
        s.sum_tau += r.correlation_samples;
        s.sum_slow_var += r.slow_share * r.sigma_m * r.sigma_m;
        bins.entry(elevation_bin(r)).or_default().add(r);
        if let Some(a) = age_class(r.k) {
            ages[a].add(r);
        }
    })?;
    let all_moments = sats
        .values_mut()
        .map(|s| &mut s.moments)
        .chain(systems.values_mut().map(|s| &mut s.moments))
        .chain(bins.values_mut())
        .chain(ages.iter_mut());
    all_moments.for_each(MomentSums::start_second_pass);
    spilled.for_each(models, dt_s, &mut |r| {
        if let Some(s) = sats.get_mut(&r.sat) {
            s.moments.add_again(r);
        }
        if let Some(s) = systems.get_mut(&r.sat.system) {
            s.moments.add_again(r);
        }
        if let Some(b) = bins.get_mut(&elevation_bin(r)) {
            b.add_again(r);
        }
        if let Some(a) = age_class(r.k) {
            ages[a].add_again(r);
        }
    })?;
    // Correlation of the fast part per constellation: arcs of consecutive epochs.
    for sat in spilled.sats() {
        let mut split = ArcSplitter::new(1.5 * dt_s);
        let mut arc: Vec<f64> = Vec::new();
        let Some(sys) = systems.get_mut(&sat.system) else {
            continue;
        };
        spilled.of_sat(sat, models, dt_s, &mut |r| {
            if split.starts_arc(r.time) && !arc.is_empty() {
                sys.correlation.add_arc(&arc);
                arc.clear();
            }
            arc.push(r.normalised());
        })?;
        sys.correlation.add_arc(&arc);
    }
    let per_satellite: Vec<SatSummary> = sats.iter().map(|(sat, s)| s.summary(*sat)).collect();
    let per_constellation = systems
        .iter()
        .map(|(sys, s)| {
            let t = s.correlation.finish().0;
            let sats: Vec<&SatSummary> = per_satellite
                .iter()
                .filter(|p| p.sat.starts_with(sys.letter()))
                .collect();
            let dof = sats.len();
            let chi2: f64 = sats
                .iter()
                .filter(|p| p.se_mean > 0.0)
                .map(|p| (p.moments.mean / p.se_mean).powi(2))
                .sum();
            let limit = pvt::chi_square_quantile(1.0 - FAR_P, dof.max(1));
            let n = s.moments.n.max(1) as f64;
            SystemSummary {
                system: sys.letter().to_string(),
                moments: s.moments.moments(),
                correlation_model_s: s.sum_tau / n * dt_s,
                correlation_measured_s: t * dt_s,
                rms_sat_mean_m: (sats.iter().map(|p| p.moments.mean_m.powi(2)).sum::<f64>()
                    / dof.max(1) as f64)
                    .sqrt(),
                rms_sat_mean_nobias_m: (sats.iter().map(|p| p.mean_nobias_m.powi(2)).sum::<f64>()
                    / dof.max(1) as f64)
                    .sqrt(),
                model_slow_sigma_m: (s.sum_slow_var / n).sqrt(),
                sat_mean_chi2: chi2,
                sat_mean_dof: dof,
                sat_mean_chi2_limit: limit,
                sat_means_far: dof > 0 && chi2 > limit,
            }
        })
        .collect();
    let per_elevation_bin = bins
        .iter()
        .map(|(b, m)| BinSummary {
            bin: format!(
                "{}-{}",
                *b as f64 * ELEVATION_BIN_DEG,
                (*b + 1) as f64 * ELEVATION_BIN_DEG
            ),
            moments: m.moments(),
        })
        .collect();
    let per_filter_age = AGE_CLASSES
        .iter()
        .zip(&ages)
        .map(|((name, _, _), m)| BinSummary {
            bin: (*name).to_string(),
            moments: m.moments(),
        })
        .filter(|b| b.moments.count > 0)
        .collect();
    let far_from_model = per_satellite
        .iter()
        .filter(|s| s.far)
        .map(|s| s.sat.clone())
        .collect();
    Ok(Summary {
        per_constellation,
        per_satellite,
        per_elevation_bin,
        per_filter_age,
        far_from_model,
        code_biases,
    })
}

/// The header of residuals.csv.
const CSV_HEADER: &str =
    "time_gpst,sat,elevation_deg,azimuth_deg,k,residual_m,sigma_m,normalised,alarm,\
     sigma_smoothed_m,sigma_sis_m,sigma_tropo_m,sigma_iono_m,sigma_clock_m,clock_lines\n";

/// One row of residuals.csv.
fn write_csv_row(w: &mut impl std::io::Write, r: &Residual) -> std::io::Result<()> {
    writeln!(
        w,
        "{},{},{:.3},{:.3},{},{:.4},{:.4},{:.3},{},{:.4},{:.4},{:.4},{:.4},{:.4},{}",
        r.time.to_system(TimeSystem::Gpst).iso8601(),
        r.sat,
        r.elevation_rad.to_degrees(),
        r.azimuth_rad.to_degrees(),
        r.k,
        r.residual_m,
        r.sigma_m,
        r.normalised(),
        u8::from(r.alarm),
        r.sigma_smoothed_m,
        r.sigma_sis_m,
        r.sigma_tropo_m,
        r.sigma_iono_m,
        r.sigma_clock_m,
        r.clock_lines
    )
}

/// The per-satellite table printed on stdout.
fn table(summary: &Summary, k_alarm: f64) -> String {
    let mut s = String::new();
    // With code biases, the mean before the correction beside the mean after it.
    let nobias = summary.code_biases;
    let _ = writeln!(
        s,
        "sat      n   mean_m{}  std_m  sigma_m  mean_n  std_n  exp_std  p99.9|n|  alarms  far",
        if nobias { " nobias_m" } else { "" }
    );
    for p in &summary.per_satellite {
        let m = &p.moments;
        let before = if nobias {
            format!(" {:>8.3}", p.mean_nobias_m)
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "{:<4} {:>6} {:>8.3}{before} {:>6.3} {:>8.3} {:>7.2} {:>6.2} {:>8.2} {:>9.2} {:>7}  {}",
            p.sat,
            m.count,
            m.mean_m,
            m.std_m,
            m.mean_sigma_m,
            m.mean,
            m.std,
            p.expected_std,
            m.p999_abs,
            m.alarms,
            p.far_reason
        );
    }
    let _ = writeln!(
        s,
        "\nsys      n   mean_m  std_m  mean_n  std_n  p99.9|n|  share|n|>5.33  alarms(K={k_alarm})  corr_model_s  corr_measured_s"
    );
    for c in &summary.per_constellation {
        let m = &c.moments;
        let _ = writeln!(
            s,
            "{:<4} {:>6} {:>8.3} {:>6.3} {:>7.2} {:>6.2} {:>9.2} {:>14.2e} {:>15}  {:>12.0}  {:>15.0}",
            c.system,
            m.count,
            m.mean_m,
            m.std_m,
            m.mean,
            m.std,
            m.p999_abs,
            m.share_above_5_33,
            m.alarms,
            c.correlation_model_s,
            c.correlation_measured_s
        );
    }
    let _ = writeln!(
        s,
        "\nbin           n   mean_m  std_m  sigma_m  mean_n  std_n  p99.9|n|  alarms"
    );
    for b in summary
        .per_elevation_bin
        .iter()
        .map(|b| (format!("{} deg", b.bin), b))
        .chain(summary.per_filter_age.iter().map(|b| (b.bin.clone(), b)))
    {
        let m = &b.1.moments;
        let _ = writeln!(
            s,
            "{:<10} {:>6} {:>8.3} {:>6.3} {:>8.3} {:>7.2} {:>6.2} {:>9.2} {:>7}",
            b.0, m.count, m.mean_m, m.std_m, m.mean_sigma_m, m.mean, m.std, m.p999_abs, m.alarms
        );
    }
    let _ = writeln!(s);
    for c in &summary.per_constellation {
        let _ = writeln!(
            s,
            "{}: per-satellite mean residuals RMS {:.2} m{}, model slow σ {:.2} m; \
             Σ(mean/se)² = {:.1} for {} satellites (limit {:.1}): {}",
            c.system,
            c.rms_sat_mean_m,
            if nobias {
                format!(" ({:.2} m before the code biases)", c.rms_sat_mean_nobias_m)
            } else {
                String::new()
            },
            c.model_slow_sigma_m,
            c.sat_mean_chi2,
            c.sat_mean_dof,
            c.sat_mean_chi2_limit,
            if c.sat_means_far {
                "biases larger than the model allows"
            } else {
                "consistent"
            }
        );
    }
    let _ = writeln!(
        s,
        "far from the model (|mean| > {FAR_Z} se or |std - expected| > {FAR_Z} se): {}",
        if summary.far_from_model.is_empty() {
            "none".to_string()
        } else {
            summary.far_from_model.join(" ")
        }
    );
    s
}

/// The error model per constellation at 0..=90° (1° steps) from the calibration table, as
/// the engine chooses it.
fn error_models(
    args: &RunArgs,
    signals: &[(Constellation, String)],
) -> anyhow::Result<BTreeMap<Constellation, Vec<ModelParams>>> {
    let table = load_table(args.calibration.as_deref())?;
    let combination: Combination = args
        .combination
        .parse()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))?;
    let mut out = BTreeMap::new();
    for (sys, label) in signals {
        let model = table
            .model_or_fallback(sys.letter(), label, combination)
            .or_else(|| table.model_or_fallback(sys.letter(), label, Combination::DivergenceFree));
        if let Some(m) = model {
            let em = m.error_model();
            let v = (0..=90).map(|d| em.params_at_deg(f64::from(d))).collect();
            out.insert(*sys, v);
        }
    }
    Ok(out)
}

/// Runs `monitor`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.run.truth.is_none() && args.run.truth_csv.is_none() {
        bail!("monitor needs the station position: give --truth X,Y,Z or --truth-csv FILE");
    }
    crate::run::check_range(
        "--k-alarm",
        args.k_alarm,
        crate::run::Range::above(0.0, crate::run::MAX_PL_FACTOR),
    )?;
    crate::run::check_range(
        "--range-alert-limit-m",
        args.range_alert_limit_m,
        crate::run::Range::above(0.0, 1000.0),
    )?;
    let system = args.pictures.time_system()?;
    let plot_dir = args.pictures.plot_dir(args.plots.as_deref());
    for dir in [&args.out, &plot_dir].into_iter().flatten() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    // The residuals stream to residuals.csv and to the spill as the epochs are computed: memory
    // stays flat in file length (the summary takes its passes over the spill).
    let mut csv = match &args.out {
        Some(dir) => {
            let mut f = AtomicFile::create(&dir.join("residuals.csv"))?;
            f.write_all(CSV_HEADER.as_bytes())
                .context("writing residuals.csv")?;
            Some(f)
        }
        None => None,
    };
    let mut settings: Option<(Settings, [f64; 3])> = None;
    let mut spilled = Spilled::default();
    let mut skips = Skips::default();
    let mut epoch_times_gpst_ns: Vec<i64> = Vec::new();
    let mut of_epoch: Vec<Residual> = Vec::new();
    let meta = run_streaming(&args.run, Weighting::Propagated, true, &mut |meta, row| {
        epoch_times_gpst_ns.push(row.result.time.gpst_ns());
        if settings.is_none() {
            settings = Some(monitor_settings(&args, meta)?);
        }
        let Some((s, truth)) = &settings else {
            return Ok(());
        };
        of_epoch.clear();
        row_residuals(&row, *truth, s, &mut skips, &mut of_epoch);
        for r in &of_epoch {
            if let Some(f) = &mut csv {
                write_csv_row(f, r).context("writing residuals.csv")?;
            }
            spilled.push(r)?;
        }
        Ok(())
    })?;
    for note in &meta.notes {
        eprintln!("pvt-app: {note}");
    }
    let Some(truth) = meta.truth_ecef_m else {
        bail!("monitor needs the station position: give --truth X,Y,Z or --truth-csv FILE");
    };
    let dt_s = nominal_interval_s(&meta);
    for (sys, label) in &meta.signals {
        eprintln!("pvt-app: {sys}: {} {label}", args.run.combination);
    }
    eprintln!(
        "pvt-app: monitor: {} residuals over {} epochs; lines without a residual: {} below the \
         mask, {} without a clock from {MIN_CLOCK_LINES} other lines, {} invalid",
        spilled.count,
        epoch_times_gpst_ns.len(),
        skips.below_mask,
        skips.no_clock,
        skips.invalid
    );
    let models = match &settings {
        Some((s, _)) if spilled.count > 0 => &s.models,
        _ => bail!(
            "{}: no line of sight could be monitored ({} below the mask, {} without a clock \
             from at least {MIN_CLOCK_LINES} other lines)",
            args.run.obs_path()?.display(),
            skips.below_mask,
            skips.no_clock
        ),
    };
    let summary = summarise(&mut spilled, models, dt_s)?;
    if let (Some(dir), Some(f)) = (&args.out, csv.take()) {
        f.commit()?;
        let json = serde_json::json!({
            "format": "pvt-monitor/1",
            "observation_file": args.run.obs_path()?.display().to_string(),
            "marker": meta.header.marker_name.trim(),
            "truth_arp_ecef_m": truth,
            "signals": meta.signals.iter().map(|(s, l)| format!("{}: {l}", s.letter())).collect::<Vec<_>>(),
            "combination": args.run.combination,
            "k_alarm": args.k_alarm,
            "interval_s": dt_s,
            "epochs": epoch_times_gpst_ns.len(),
            "residuals": spilled.count,
            "skipped_lines": skips,
            "normalised_percentile_of": "|normalised|",
            "far_rule": format!(
                "|mean| > {FAR_Z} se_mean or |std - expected_std| > {FAR_Z} se_std (docs/monitor.md)"
            ),
            "summary": summary,
        });
        let text = serde_json::to_string_pretty(&json).context("serialising the summary")?;
        write_atomically(&dir.join("summary.json"), text.as_bytes())?;
    }
    let frame = crate::figures::run_frame(&meta, spilled.t0, system);
    if let Some(dir) = &plot_dir {
        let limits = (args.k_alarm, args.range_alert_limit_m);
        plots(dir, &mut spilled, models, dt_s, limits, &frame)?;
    }
    let text = table(&summary, args.k_alarm);
    // A closed stdout (`monitor ... | head`) ends quietly (main maps the broken pipe to exit 0).
    write!(std::io::stdout().lock(), "{text}")?;
    if let Some(dir) = &args.pictures.report {
        crate::figures::markdown_report(
            dir,
            &format!("pvt-app monitor: {}", args.run.obs_path()?.display()),
            &frame,
            &text,
            crate::figures::run_files(&args.run),
            plot_dir.as_deref(),
        )?;
    }
    Ok(())
}

/// The residual settings, from the first epoch's run metadata, and the station position.
fn monitor_settings(args: &Args, meta: &RunMeta) -> anyhow::Result<(Settings, [f64; 3])> {
    let Some(truth) = meta.truth_ecef_m else {
        bail!("monitor needs the station position: give --truth X,Y,Z or --truth-csv FILE");
    };
    let combination: Combination = args
        .run
        .combination
        .parse()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))?;
    let klobuchar = match combination {
        Combination::IonoFree => None,
        _ => Navigation::load(
            &expand_inputs(&args.run.nav, FileKind::Navigation)?,
            &parse_systems(&args.run.systems)?,
        )?
        .klobuchar_at(meta.header.time_of_first_obs),
    };
    Ok((settings(&args.run, args.k_alarm, meta, klobuchar)?, truth))
}

/// The residual settings of run options `run`, alarm threshold `k_alarm` and the signals of
/// `meta`.
fn settings(
    run: &RunArgs,
    k_alarm: f64,
    meta: &RunMeta,
    klobuchar: Option<([f64; 4], [f64; 4])>,
) -> anyhow::Result<Settings> {
    Ok(Settings {
        k_alarm,
        mask_rad: run.elevation_mask_deg.to_radians(),
        tropo_zenith_sigma_m: run.tropo_zenith_sigma_m,
        iono_residual_share: run.iono_residual_share,
        klobuchar,
        models: error_models(run, &meta.signals)?,
    })
}

/// The range-domain statistic of `monitor` epoch by epoch, for another command (`live`): the
/// same residuals, σ and alarms ([`row_residuals`]) as `monitor` computes, at the known
/// position.
pub struct LosMonitor {
    settings: Settings,
    truth_ecef_m: [f64; 3],
    skips: Skips,
    residuals: Vec<Residual>,
}

impl LosMonitor {
    /// The monitor of a run with options `run`, alarm threshold `k_alarm` (|r| > K·σ), the
    /// signals and truth of `meta`, and the Klobuchar coefficients when the combination
    /// carries ionosphere. `None` without a known position.
    pub fn new(
        run: &RunArgs,
        k_alarm: f64,
        meta: &RunMeta,
        klobuchar: Option<([f64; 4], [f64; 4])>,
    ) -> anyhow::Result<Option<LosMonitor>> {
        let Some(truth_ecef_m) = meta.truth_ecef_m else {
            return Ok(None);
        };
        Ok(Some(LosMonitor {
            settings: settings(run, k_alarm, meta, klobuchar)?,
            truth_ecef_m,
            skips: Skips::default(),
            residuals: Vec::new(),
        }))
    }

    /// The residuals of the lines of sight of one epoch (those monitored).
    pub fn epoch(&mut self, row: &Row) -> &[Residual] {
        self.residuals.clear();
        row_residuals(
            row,
            self.truth_ecef_m,
            &self.settings,
            &mut self.skips,
            &mut self.residuals,
        );
        &self.residuals
    }
}

/// The run's interval, learnt from the epochs ([`obs::interval`]); a file of one epoch has no
/// spacing, and any value does.
fn nominal_interval_s(meta: &RunMeta) -> f64 {
    meta.interval_s.unwrap_or(1.0)
}

/// Normalised residual against clock time (five satellites a chart), histogram against the
/// unit normal (log density: integrity lives in the tails), sky plot by class of
/// |normalised|, the range-domain Stanford-ESA diagram (|residual| against K·σ).
fn plots(
    dir: &Path,
    spilled: &mut Spilled,
    models: &BTreeMap<Constellation, Vec<ModelParams>>,
    dt_s: f64,
    (k_alarm, alert_limit_m): (f64, f64),
    frame: &Frame,
) -> anyhow::Result<()> {
    let Some(t0) = spilled.t0 else {
        return Ok(());
    };
    let mut by_sys: BTreeMap<Constellation, Vec<Sat>> = BTreeMap::new();
    for sat in spilled.sats() {
        by_sys.entry(sat.system).or_default().push(sat);
    }
    for (sys, sats) in &by_sys {
        for (part, chunk_sats) in sats.chunks(SATS_PER_CHART).enumerate() {
            // Five satellites' points at a time.
            let mut chunk: Vec<(Sat, Vec<(f64, f64)>)> = Vec::new();
            for &sat in chunk_sats {
                let mut pts = Vec::new();
                spilled.of_sat(sat, models, dt_s, &mut |r| {
                    pts.push((r.time.seconds_since(t0), r.normalised()));
                })?;
                chunk.push((sat, pts));
            }
            let (x0, x1) = chunk
                .iter()
                .flat_map(|(_, p)| p.iter().map(|q| q.0))
                .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
            let mut series: Vec<Series> = chunk
                .iter()
                .enumerate()
                .map(|(j, (sat, pts))| Series::points(sat.to_string(), pts.clone()).index(j + 1))
                .collect();
            // The ±K band: two dashed lines, one legend entry.
            series.push(
                Series::dashed(
                    format!("±K = {k_alarm}"),
                    vec![(x0, k_alarm), (x1, k_alarm)],
                )
                .index(0),
            );
            series.push(Series::dashed("", vec![(x0, -k_alarm), (x1, -k_alarm)]).index(0));
            Chart::new(
                &format!(
                    "Normalised smoothed-range residual, {} to {}",
                    chunk[0].0,
                    chunk[chunk.len() - 1].0
                ),
                frame,
                frame.clock_axis(),
                Axis::linear("normalised residual r/σ (1)"),
            )
            .series(series)
            .write(&dir.join(format!(
                "normalised_{}_{}.svg",
                sys.letter(),
                part + 1
            )))?;
        }
    }
    // Sky plot classes, least severe first (the rarest drawn last, on top).
    let classes: [(String, f64, f64); 4] = [
        ("|r/σ| < 1".to_string(), 0.0, 1.0),
        ("1 ≤ |r/σ| < 3".to_string(), 1.0, 3.0),
        (format!("3 ≤ |r/σ| ≤ K = {k_alarm}"), 3.0, k_alarm),
        (format!("|r/σ| > K = {k_alarm}"), k_alarm, f64::INFINITY),
    ];
    let names: Vec<String> = classes.iter().map(|c| c.0.clone()).collect();
    let mut sky = SkyPlot::new(&names);
    let mut stanford = Stanford::new(alert_limit_m);
    // Histogram as a density, against N(0, 1).
    let bins = (2.0 * HISTOGRAM_HALF_RANGE / HISTOGRAM_BIN).round() as usize;
    let mut counts = vec![0usize; bins];
    spilled.for_each(models, dt_s, &mut |r| {
        let z = r.normalised();
        let i = ((z + HISTOGRAM_HALF_RANGE) / HISTOGRAM_BIN).floor();
        if i >= 0.0 && (i as usize) < bins {
            counts[i as usize] += 1;
        }
        let a = z.abs();
        let class = classes
            .iter()
            .position(|(_, lo, hi)| {
                if *hi == f64::INFINITY {
                    a > *lo
                } else {
                    a >= *lo && a < *hi
                }
            })
            .unwrap_or(classes.len() - 1);
        sky.add(class, &r.sat.to_string(), r.azimuth_rad, r.elevation_rad);
        stanford.add(k_alarm * r.sigma_m, r.residual_m.abs());
    })?;
    let n_residuals = spilled.count as usize;
    let total = n_residuals as f64 * HISTOGRAM_BIN;
    let density: Vec<(f64, f64)> = counts
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(i, c)| {
            let centre = -HISTOGRAM_HALF_RANGE + (i as f64 + 0.5) * HISTOGRAM_BIN;
            (centre, *c as f64 / total)
        })
        .collect();
    // The unit normal down to a tenth of one residual's density (the lowest drawable bin).
    let floor = 0.1 / total.max(1.0);
    let pdf: Vec<(f64, f64)> = (0..=400)
        .map(|i| {
            let x = -HISTOGRAM_HALF_RANGE + i as f64 * (2.0 * HISTOGRAM_HALF_RANGE / 400.0);
            (
                x,
                (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt(),
            )
        })
        .filter(|p| p.1 >= floor)
        .collect();
    Chart::new(
        "Normalised residual against the unit normal",
        frame,
        Axis::linear("normalised residual r/σ (1)")
            .range(-HISTOGRAM_HALF_RANGE, HISTOGRAM_HALF_RANGE),
        Axis::log("density (1/unit of r/σ, log scale)"),
    )
    .series(vec![
        Series::points(
            format!("residuals (n = {n_residuals}), bins of {HISTOGRAM_BIN}"),
            density,
        )
        .index(2),
        Series::dashed("N(0, 1)", pdf).index(0),
    ])
    .write(&dir.join("histogram.svg"))?;
    sky.write(
        &dir.join("skyplot.svg"),
        "Sky plot by |normalised residual|",
        frame,
    )?;
    stanford.write(
        &dir.join("stanford_range.svg"),
        "Stanford-ESA diagram, range domain (every line of sight and epoch)",
        frame,
        &format!("K·σ, K = {k_alarm} (m)"),
        "|smoothed-range residual| (m)",
        "range AL",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f64 = 1e-12;

    #[test]
    fn clock_is_weighted_mean_without_outlier() {
        // Four consistent lines and one 50σ outlier: the outlier leaves, the rest average.
        let lines = [
            (10.0, 1.0),
            (10.5, 1.0),
            (9.5, 1.0),
            (10.0, 0.5),
            (60.0, 1.0),
        ];
        let c = robust_clock(&lines).expect("enough lines");
        let w = [1.0, 1.0, 1.0, 4.0];
        let y = [10.0, 10.5, 9.5, 10.0];
        let expect = w.iter().zip(&y).map(|(w, y)| w * y).sum::<f64>() / 7.0;
        assert!((c.clock_m - expect).abs() < TOL);
        assert!((c.variance_m2 - 1.0 / 7.0).abs() < TOL);
        assert_eq!(c.used, 4);
    }

    #[test]
    fn clock_needs_three_lines() {
        assert!(robust_clock(&[(1.0, 1.0), (1.0, 1.0)]).is_none());
        assert!(robust_clock(&[(1.0, 1.0), (1.0, 1.0), (1.0, f64::NAN)]).is_none());
        assert!(robust_clock(&[(1.0, 1.0), (1.1, 1.0), (0.9, 1.0)]).is_some());
    }

    /// Residuals of one satellite: passes of `len` samples 2 h apart, a constant per pass
    /// (share `slow`) plus an AR(1) with coefficient `a` (the rest), normalised to unit σ.
    fn synthetic(
        rng: &mut rand_chacha::ChaCha8Rng,
        passes: usize,
        len: usize,
        slow: f64,
        a: f64,
    ) -> Vec<Residual> {
        use rand::Rng;
        let normal = rand_distr::StandardNormal;
        let tau = (1.0 + a) / (1.0 - a);
        let mut out = Vec::new();
        for p in 0..passes {
            let bias = slow.sqrt() * rng.sample::<f64, _>(normal);
            let mut x: f64 = rng.sample(normal);
            for i in 0..len {
                x = a * x + (1.0 - a * a).sqrt() * rng.sample::<f64, _>(normal);
                let ns = (p as i64 * 7200 + i as i64) * 1_000_000_000;
                out.push(Residual {
                    time: Epoch::from_week_ns_native(2300, ns, TimeSystem::Gpst),
                    sat: Sat::new(Constellation::Gps, 1),
                    elevation_rad: 0.5,
                    azimuth_rad: 0.0,
                    k: 200,
                    residual_m: bias + (1.0 - slow).sqrt() * x,
                    residual_nobias_m: bias + (1.0 - slow).sqrt() * x,
                    sigma_m: 1.0,
                    sigma_smoothed_m: 1.0,
                    sigma_sis_m: 0.0,
                    sigma_tropo_m: 0.0,
                    sigma_iono_m: 0.0,
                    sigma_clock_m: 0.0,
                    clock_lines: 5,
                    slow_share: slow,
                    correlation_samples: tau,
                    alarm: false,
                });
            }
        }
        out
    }

    #[test]
    fn far_rule_standard_errors_match_a_monte_carlo() {
        use rand::SeedableRng;
        // 1500 satellites drawn from the model: (mean / se_mean) and (std - expected) / se_std
        // must have unit spread and the listing rate must be near 2 × 0.27 %.
        const RUNS: usize = 1500;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut zm, mut zs, mut listed) = (Vec::new(), Vec::new(), 0usize);
        for run in 0..RUNS {
            let passes = 1 + run % 3;
            let rs = synthetic(&mut rng, passes, 400, 0.4, 0.95);
            let refs: Vec<&Residual> = rs.iter().collect();
            let s = sat_summary(Sat::new(Constellation::Gps, 1), &refs);
            assert_eq!(s.passes, passes);
            zm.push(s.moments.mean / s.se_mean);
            if passes > 1 {
                zs.push((s.moments.std - s.expected_std) / s.se_std);
            }
            listed += usize::from(s.far);
        }
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let (m, sd) = (rms(&zm), rms(&zs));
        eprintln!("far rule: mean/se RMS {m:.3}, (std - expected)/se RMS {sd:.3}, listed {listed}");
        // Sampling error of an RMS of n unit values: 1/sqrt(2n) ≈ 0.02 (mean), 0.022 (std).
        assert!((0.9..1.1).contains(&m), "mean/se_mean RMS {m}");
        assert!(
            (0.75..1.25).contains(&sd),
            "(std - expected)/se_std RMS {sd}"
        );
        assert!(listed < RUNS * 3 / 100, "{listed} of {RUNS} listed");
    }

    #[test]
    fn a_biased_satellite_is_listed_by_its_mean() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let mut rs = synthetic(&mut rng, 3, 400, 0.0, 0.9);
        for r in &mut rs {
            r.residual_m += 1.0;
        }
        let refs: Vec<&Residual> = rs.iter().collect();
        let s = sat_summary(Sat::new(Constellation::Gps, 1), &refs);
        assert!(s.far && s.far_reason.contains("mean"), "{s:?}");
    }

    #[test]
    fn correlation_time_of_white_and_ar1() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let normal = rand_distr::StandardNormal;
        let white: Vec<Vec<f64>> = (0..20)
            .map(|_| (0..500).map(|_| rng.sample::<f64, _>(normal)).collect())
            .collect();
        let (tau, _) = integrated_correlation(&white);
        assert!((tau - 1.0).abs() < 0.1, "white: {tau}");
        // AR(1), a = 0.9: 1 + 2 Σ a^k = (1 + a)/(1 - a) = 19 (the cut at ρ < 0.05 loses
        // Σ_{k>28} 2·0.9^k ≈ 0.9).
        let a: f64 = 0.9;
        let ar: Vec<Vec<f64>> = (0..40)
            .map(|_| {
                let mut x = 0.0;
                (0..2000)
                    .map(|_| {
                        x = a * x + (1.0 - a * a).sqrt() * rng.sample::<f64, _>(normal);
                        x
                    })
                    .collect()
            })
            .collect();
        let (tau, _) = integrated_correlation(&ar);
        assert!((15.5..19.5).contains(&tau), "AR(1): {tau}");
    }
}
