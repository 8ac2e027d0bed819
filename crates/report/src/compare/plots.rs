//! The plots of `compare`: Stanford-ESA diagrams per mode, protection levels and lines of
//! sight against time, the σ of a rising and a setting satellite.

use std::path::Path;

use pipeline::compare::{Comparison, EpochPoint, Fix, ModeRun, Tracks};

use crate::plot::{write_position_stanford, Axis, Chart, Frame, Series, Stanford};

/// The plots of comparison `c` into `dir` (call it when some mode solved an epoch,
/// [`Comparison::solved_any`]: else no chart has a point).
pub fn plots(dir: &Path, c: &mut Comparison, frame: &Frame) -> anyhow::Result<()> {
    let (hal, val) = c.alert_limits_m;
    let outputs: &[(&str, ModeRun)] = &c.runs;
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
                write_position_stanford(
                    (&h, &v),
                    [
                        &dir.join(format!("stanford_h_{name}.svg")),
                        &dir.join(format!("stanford_v_{name}.svg")),
                    ],
                    &format!(", {name} weighting"),
                    frame,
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
    match &mut c.tracks {
        Some(t) => sigma_rising_setting(dir, t, frame),
        None => Ok(()),
    }
}

/// σ against time for one rising and one setting satellite, propagated and elevation-only.
fn sigma_rising_setting(dir: &Path, tracks: &mut Tracks, frame: &Frame) -> anyhow::Result<()> {
    if tracks.t0.is_none() {
        return Ok(());
    }
    let (rising, setting) = tracks.rising_setting();
    let sats: Vec<_> = [rising, setting].into_iter().flatten().collect();
    // (t, σ propagated, σ direct) of the two satellites, from the spill.
    let points = tracks.points(&sats)?;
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
