//! `compare`: the same data with propagated, elevation-only and equal weighting. The runs
//! streamed to a few numbers per epoch ([`ModeRun`]), their integrity statistics
//! ([`mode_report`]), the normalised errors against true code errors ([`normalised_table`]),
//! the restarted-filter check per filter age ([`restarted_by_age`]) and the σ tracks of the
//! propagated run ([`Tracks`]), as data the app formats and plots.

mod ages;
mod integrity;
mod truth_errors;

use std::collections::BTreeMap;

use obs::Sat;
use pvt::engine::Weighting;

use crate::run::{load_table, run_streaming, RunArgs};
use crate::spill::{Packer, Spill, Unpacker};

pub use ages::{restarted_by_age, AgeRatio, AgeRow};
pub use integrity::{
    availability, common_availability, mode_report, normalised_position, parse_alert_limits,
    stanford_class, EpochPoint, Fix, ModeReport, ModeRun, NormalisedPosition, StanfordCounts,
    STANFORD_LIMITS_M,
};
pub use truth_errors::{
    normalised_table, read_truth_errors, NormalisedCell, TruthErrors, NORM_BIN_DEG, RESTART_EVERY,
    RESTART_RUN,
};

/// One weighting mode's run, streamed: a few numbers per epoch, and with `keep_tracks` every
/// line of sight's σ on disk.
pub fn mode_run(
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
    let run = ModeRun {
        epochs,
        marker: meta.header.marker_name.trim().to_string(),
        truth: meta.truth_ecef_m.is_some(),
        interval_s: meta.header.interval_s,
        signals: meta.signals,
        notes: meta.notes,
    };
    Ok((run, tracks))
}

/// The weightings `compare` runs, in order (the first keeps its σ tracks).
pub const MODES: [(&str, Weighting); 3] = [
    ("propagated", Weighting::Propagated),
    ("elevation", Weighting::Elevation),
    ("equal", Weighting::Equal),
];

/// The three weightings of one run's options, gathered: each mode's run and report, the σ
/// tracks of the propagated run, the normalised smoothed-range errors.
pub struct Comparison {
    /// Each mode's run, in [`MODES`] order.
    pub runs: Vec<(&'static str, ModeRun)>,
    /// The σ tracks of the propagated run.
    pub tracks: Option<Tracks>,
    /// Each mode's integrity statistics, with the availability over common epochs.
    pub reports: BTreeMap<&'static str, ModeReport>,
    /// The horizontal and vertical alert limits (m).
    pub alert_limits_m: (f64, f64),
    /// The run's interval, learnt from the epochs (s; one epoch: any value).
    pub interval_s: f64,
    /// The normalised smoothed-range errors against the true code errors, when given.
    pub normalised: Option<Vec<NormalisedCell>>,
}

/// Runs the [`MODES`] over run options `args` at alert limits `alert_limits_m` (HAL, VAL; m),
/// with the true code errors `truth_errors` when given; `on_note` hears what the runs say, in
/// order (each mode as it starts, then that run's notes).
pub fn compare_modes(
    args: &RunArgs,
    alert_limits_m: (f64, f64),
    truth_errors: Option<&mut TruthErrors>,
    on_note: &mut dyn FnMut(&str),
) -> anyhow::Result<Comparison> {
    let (hal, val) = alert_limits_m;
    let mut runs = Vec::new();
    let mut tracks = None;
    for (name, w) in MODES {
        on_note(&format!("compare: {name} weighting"));
        // The σ tracks of the propagated run (the first) for its plot.
        let (run, t) = mode_run(args, w, runs.is_empty())?;
        for note in &run.notes {
            on_note(note);
        }
        tracks = tracks.or(t);
        runs.push((name, run));
    }
    let mut reports: BTreeMap<&str, ModeReport> = runs
        .iter()
        .map(|(n, o)| (*n, mode_report(o, hal, val)))
        .collect();
    common_availability(&mut reports, &runs, hal, val);
    // The run's interval, learnt from the epochs (obs::interval); one epoch: any value.
    let interval_s = runs[0].1.interval_s.unwrap_or(1.0);
    let normalised = match truth_errors {
        Some(t) => {
            let table = load_table(args.calibration.as_deref())?;
            let signals = &runs[0].1.signals;
            Some(normalised_table(
                t,
                &table,
                signals,
                args.smoothing_s,
                interval_s,
            )?)
        }
        None => None,
    };
    Ok(Comparison {
        runs,
        tracks,
        reports,
        alert_limits_m,
        interval_s,
        normalised,
    })
}

impl Comparison {
    /// Whether any mode solved an epoch (else no chart has a point).
    pub fn solved_any(&self) -> bool {
        self.runs
            .iter()
            .any(|(_, out)| out.epochs.iter().any(|r| r.fix.is_some()))
    }
}

/// Bytes of a spilled track point ([`Tracks::add`]).
pub const TRACK_BYTES: usize = 40;

/// Of one satellite's track: points, first and last elevation (rad).
#[derive(Debug, Clone, Copy)]
pub struct TrackStat {
    /// Points.
    pub len: usize,
    /// First elevation (rad).
    pub first_el_rad: f64,
    /// Last elevation (rad).
    pub last_el_rad: f64,
}

/// Per satellite, its track points: (time since the first epoch (s), σ propagated (m), σ
/// direct (m) when the line has one).
pub type TrackPoints = BTreeMap<Sat, Vec<(f64, f64, Option<f64>)>>;

/// Every line of sight of the propagated run as (time since the first epoch, elevation, σ
/// propagated, σ direct), kept on disk; per satellite only its length and end elevations in
/// memory.
pub struct Tracks {
    /// The points, in the order met.
    pub spill: Spill<TRACK_BYTES>,
    /// The first epoch.
    pub t0: Option<obs::Epoch>,
    /// Per satellite.
    pub stats: BTreeMap<Sat, TrackStat>,
}

impl Tracks {
    /// No track yet.
    pub fn new() -> anyhow::Result<Tracks> {
        Ok(Tracks {
            spill: Spill::new()?,
            t0: None,
            stats: BTreeMap::new(),
        })
    }

    /// The lines of sight of one epoch.
    pub fn add(&mut self, row: &crate::run::Row) -> anyhow::Result<()> {
        let t0 = *self.t0.get_or_insert(row.result.time);
        let t = row.result.time.seconds_since(t0);
        for l in &row.result.lines {
            self.push(
                l.sat,
                t,
                l.elevation_rad,
                l.sigma_propagated_m,
                l.sigma_direct_m,
            )?;
        }
        Ok(())
    }

    /// One point of satellite `sat` at `t_s` since the first epoch: elevation (rad), σ
    /// propagated and σ direct (m).
    fn push(
        &mut self,
        sat: Sat,
        t_s: f64,
        elevation_rad: f64,
        sigma_propagated_m: f64,
        sigma_direct_m: Option<f64>,
    ) -> anyhow::Result<()> {
        let mut rec = [0u8; TRACK_BYTES];
        let system = u8::try_from(sat.system.index()).unwrap_or(u8::MAX);
        Packer::new(&mut rec)
            .u8(system)
            .u8(sat.prn)
            .u8(u8::from(sigma_direct_m.is_some()))
            .u8(0)
            .u32(0)
            .f64(t_s)
            .f64(elevation_rad)
            .f64(sigma_propagated_m)
            .f64(sigma_direct_m.unwrap_or(0.0));
        self.spill.push(&rec)?;
        self.stats
            .entry(sat)
            .and_modify(|s| {
                s.len += 1;
                s.last_el_rad = elevation_rad;
            })
            .or_insert(TrackStat {
                len: 1,
                first_el_rad: elevation_rad,
                last_el_rad: elevation_rad,
            });
        Ok(())
    }

    /// One rising and one setting satellite of more than 10 points: the tracks of the largest
    /// elevation gain and of the largest loss.
    pub fn rising_setting(&self) -> (Option<Sat>, Option<Sat>) {
        let gain = |v: &TrackStat| v.last_el_rad - v.first_el_rad;
        let long = || self.stats.iter().filter(|(_, v)| v.len > 10);
        let rising = long()
            .max_by(|a, b| gain(a.1).total_cmp(&gain(b.1)))
            .map(|(s, _)| *s);
        let setting = long()
            .min_by(|a, b| gain(a.1).total_cmp(&gain(b.1)))
            .map(|(s, _)| *s);
        (rising, setting)
    }

    /// The points of satellites `sats` from the spill: (time since the first epoch (s), σ
    /// propagated (m), σ direct (m) when the line has one), in time order.
    pub fn points(&mut self, sats: &[Sat]) -> anyhow::Result<TrackPoints> {
        let mut points: TrackPoints = sats.iter().map(|s| (*s, Vec::new())).collect();
        for rec in self.spill.read()? {
            let rec = rec?;
            let mut u = Unpacker::new(&rec);
            let system =
                obs::Constellation::ALL[usize::from(u.u8()) % obs::Constellation::ALL.len()];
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
        Ok(points)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use obs::Constellation;

    /// Three satellites: G01 rises 10° to 60° over 20 points, G02 sets 70° to 20°, G03 rises
    /// most but has only 5 points (too short); G02 has no direct σ after its 10th point.
    fn tracks() -> Tracks {
        let mut t = Tracks::new().expect("spill");
        let (g1, g2, g3) = (
            Sat::new(Constellation::Gps, 1),
            Sat::new(Constellation::Gps, 2),
            Sat::new(Constellation::Gps, 3),
        );
        for i in 0..20 {
            let x = f64::from(i);
            let deg = |a: f64| a.to_radians();
            t.push(g1, x, deg(10.0 + 50.0 * x / 19.0), 1.0 + x, Some(2.0 + x))
                .expect("push");
            let direct = (i < 10).then_some(3.0 * x);
            t.push(g2, x, deg(70.0 - 50.0 * x / 19.0), 0.5 * x, direct)
                .expect("push");
            if i < 5 {
                t.push(g3, x, deg(5.0 + 20.0 * x), 9.0, None).expect("push");
            }
        }
        t
    }

    #[test]
    fn rising_and_setting_are_the_longest_gain_and_loss() {
        let t = tracks();
        assert_eq!(t.stats[&Sat::new(Constellation::Gps, 3)].len, 5);
        let (rising, setting) = t.rising_setting();
        assert_eq!(rising, Some(Sat::new(Constellation::Gps, 1)));
        assert_eq!(setting, Some(Sat::new(Constellation::Gps, 2)));
        assert_eq!(Tracks::new().expect("spill").rising_setting(), (None, None));
    }

    #[test]
    fn track_points_come_back_from_the_spill_per_satellite() {
        let mut t = tracks();
        let g2 = Sat::new(Constellation::Gps, 2);
        let p = t.points(&[g2]).expect("points");
        assert_eq!(p.len(), 1);
        let v = &p[&g2];
        assert_eq!(v.len(), 20);
        assert_eq!(v[4], (4.0, 2.0, Some(12.0)));
        assert_eq!(v[15], (15.0, 7.5, None));
        assert_eq!(v.iter().filter(|q| q.2.is_some()).count(), 10);
    }
}
