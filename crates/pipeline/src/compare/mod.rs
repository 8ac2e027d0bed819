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

use crate::run::{run_streaming, RunArgs};
use crate::spill::{Packer, Spill};

pub use ages::{age_md, restarted_by_age, AgeRatio, AgeRow};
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
