//! The plots of `solve`: errors and protection levels of a run, its Stanford-ESA diagrams and
//! horizontal scatter, and a batch's per-station-day summary.

use std::path::Path;

use anyhow::Context;
use obs::TimeSystem;
use pipeline::batch;
use pipeline::solve::JobReport;
use pipeline::stats::accuracy;
use pipeline::summary::{errors_and_pls, Compact, RunSummary};

use crate::plot::{write_position_stanford, Axis, Chart, Frame, Series, Stanford};

/// Per job: 95 % errors (where a truth exists) and mean protection levels, one category a
/// station-day; and the Stanford-ESA diagrams of every job pooled.
pub fn batch_plot(
    dir: &Path,
    jobs: &[batch::Job],
    reports: &[anyhow::Result<JobReport>],
    (hal_m, val_m): (f64, f64),
    system: TimeSystem,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut series: Vec<Series> = ["H95", "V95", "HPL mean", "VPL mean"]
        .iter()
        .map(|n| Series::points(*n, Vec::new()))
        .collect();
    let mut names = Vec::new();
    let (pooled_h, pooled_v) = pooled_stanford(reports, (hal_m, val_m));
    for (i, (job, r)) in jobs.iter().zip(reports).enumerate() {
        let x = i as f64;
        let Ok(r) = r else {
            names.push(format!(
                "{} (failed)",
                job.name.chars().take(4).collect::<String>()
            ));
            continue;
        };
        let h = &r.outcome.meta.header;
        let marker = h.marker_name.trim();
        let station = if marker.is_empty() {
            job.name.chars().take(4).collect::<String>()
        } else {
            marker.chars().take(9).collect()
        }
        .to_uppercase();
        names.push(match h.time_of_first_obs {
            Some(t) => format!("{station} {}", batch::day_of_year(t)),
            None => station,
        });
        let summary = RunSummary::of(&r.outcome.compact, &r.outcome.meta);
        if let Some(o) = &summary.over_solved {
            series[2].points.push((x, o.hpl_mean_m));
            series[3].points.push((x, o.vpl_mean_m));
        }
        if let Some(Some(a)) = summary.accuracy {
            series[0].points.push((x, a.h95_m));
            series[1].points.push((x, a.v95_m));
        }
    }
    let frame = Frame {
        subtitle: format!(
            "batch of {} files · {}",
            jobs.len(),
            crate::plot::axis::system_name(system)
        ),
        t0: None,
        system,
    };
    write_stanford_pair(dir, "_pooled", &pooled_h, &pooled_v, &frame)?;
    if series.iter().all(|s| s.points.is_empty()) {
        return Ok(());
    }
    Chart::new(
        "Batch: 95 % errors and mean protection levels per station-day (summary.csv order)",
        &frame,
        Axis::categories("station, day (year-day of year)", names),
        Axis::log("95 % error, mean protection level (m)"),
    )
    .series(series)
    .write(&dir.join("batch_summary.svg"))
}

/// The Stanford-ESA diagrams of every job with a truth, pooled.
pub fn pooled_stanford(
    reports: &[anyhow::Result<JobReport>],
    (hal_m, val_m): (f64, f64),
) -> (Stanford, Stanford) {
    let mut pooled_h = Stanford::new(hal_m);
    let mut pooled_v = Stanford::new(val_m);
    for r in reports.iter().flatten() {
        if r.outcome.meta.truth_ecef_m.is_some() {
            let (errors, pls) = errors_and_pls(&r.outcome.compact);
            let (h, v) = stanford_pair(&errors, &pls, hal_m, val_m);
            pooled_h.merge(&h);
            pooled_v.merge(&v);
        }
    }
    (pooled_h, pooled_v)
}

/// The plots of one run: errors and protection levels against clock time, the Stanford-ESA
/// diagrams (H and V), the horizontal scatter with its 95 % circle.
pub fn plots(
    dir: &Path,
    rows: &[Compact],
    with_truth: bool,
    frame: &Frame,
    (hal_m, val_m): (f64, f64),
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let pl = |k: usize| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| r.solution.map(|s| (r.t_s, if k == 0 { s.0 } else { s.1 })))
            .collect()
    };
    let mut series = vec![Series::line("HPL", pl(0)), Series::dashed("VPL", pl(1))];
    if with_truth {
        let err = |k: usize| -> Vec<(f64, f64)> {
            rows.iter()
                .filter_map(|r| {
                    r.error_enu_m
                        .map(|e| (r.t_s, if k == 0 { e[0].hypot(e[1]) } else { e[2].abs() }))
                })
                .collect()
        };
        series.push(Series::points("horizontal error", err(0)));
        series.push(Series::points("|vertical error|", err(1)));
        let (errors, pls) = errors_and_pls(rows);
        let (h, v) = stanford_pair(&errors, &pls, hal_m, val_m);
        write_stanford_pair(dir, "", &h, &v, frame)?;
        let r95 = accuracy(&errors, &pls).map_or(0.0, |a| a.h95_m);
        if !errors.is_empty() {
            Chart::new(
                "Horizontal error against the truth",
                frame,
                Axis::linear("east error (m)"),
                Axis::linear("north error (m)"),
            )
            .equal_aspect()
            .series(vec![Series::points(
                format!("epochs (n = {})", errors.len()),
                errors.iter().map(|e| (e[0], e[1])).collect(),
            )
            .index(2)])
            .circle(r95, &format!("95 % of the epochs: radius {r95:.2} m"))
            .write(&dir.join("horizontal_scatter.svg"))?;
        }
    }
    Chart::new(
        "Position errors and protection levels",
        frame,
        frame.clock_axis(),
        Axis::linear("error, protection level (m)").from_zero(),
    )
    .series(series)
    .write(&dir.join("errors_and_pl.svg"))
}

/// The horizontal and vertical Stanford-ESA diagrams of epochs with a truth.
pub fn stanford_pair(
    errors: &[[f64; 3]],
    pls: &[(f64, f64)],
    hal_m: f64,
    val_m: f64,
) -> (Stanford, Stanford) {
    let mut h = Stanford::new(hal_m);
    let mut v = Stanford::new(val_m);
    for (e, p) in errors.iter().zip(pls) {
        h.add(p.0, e[0].hypot(e[1]));
        v.add(p.1, e[2].abs());
    }
    (h, v)
}

/// Writes `stanford_horizontal{suffix}.svg` and `stanford_vertical{suffix}.svg` (nothing when
/// no epoch has a truth).
pub fn write_stanford_pair(
    dir: &Path,
    suffix: &str,
    h: &Stanford,
    v: &Stanford,
    frame: &Frame,
) -> anyhow::Result<()> {
    if h.regions().total() == 0 {
        return Ok(());
    }
    let what = if suffix.is_empty() {
        String::new()
    } else {
        format!(", {}", suffix.trim_start_matches('_'))
    };
    write_position_stanford(
        (h, v),
        [
            &dir.join(format!("stanford_horizontal{suffix}.svg")),
            &dir.join(format!("stanford_vertical{suffix}.svg")),
        ],
        &what,
        frame,
    )
}
