//! `pvt-app validate`: the restarted-filter check of a given calibration table on other data
//! (other days, other stations with the same receiver type; docs/calibration.md): filters
//! started at every epoch of every arc, empirical over propagated σ per constellation, signal
//! pair, elevation bin and filter age, with an asymmetric verdict per cell
//! (`smooth::RestartedCheck`). `calibrate --check` is the same check on the calibration data:
//! both print, write and plot it through this module.
//!
//! Exit status: 1 when a judged cell under-bounds (ratio > 1.15: the model promises a smaller
//! error than the data have), after everything was written; 0 otherwise (over-bounding is a
//! warning with its cost); 2 on bad input.

use std::path::{Path, PathBuf};

use anyhow::Context;
use pipeline::validate::ValidateArgs;
use smooth::{CheckCell, RestartedCheck, OVER_BOUND_RATIO, UNDER_BOUND_RATIO};
use stochastic::AgeClass;

use crate::output::write_atomically;
use crate::plot::{Axis, Chart, Frame, Series};

/// Options of `validate`: the pipeline's [`ValidateArgs`] and the outputs.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    check: ValidateArgs,
    /// The cells as JSON: {"cells": [{"system", "signals", "elev_lo_deg", ...}]}.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder for the ratio plots (one per model).
    #[arg(long)]
    plots: Option<PathBuf>,
}

pub use pipeline::validate::{report_json, verdict_result, UnderBound};

/// Runs `validate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let v = pipeline::validate::validate(&args.check, |s| eprint!("{s}"))?;
    let check = &v.check;
    eprint!("{}", pipeline::validate::report_text(check));
    if let Some(out) = &args.out {
        let json = report_json(check, Some(&args.check.calibration));
        let text = serde_json::to_string_pretty(&json).context("encoding the cells")?;
        write_atomically(out, format!("{text}\n").as_bytes())?;
        eprintln!("pvt-app: wrote {}", out.display());
    }
    if let Some(dir) = &args.plots {
        let h = &v.header;
        let frame = Frame::new(
            h.marker_name.trim(),
            h.time_of_first_obs,
            obs::TimeSystem::Gpst,
        );
        plots(dir, check, &frame)?;
    }
    verdict_result(check)
}

/// Per model `DIR/<system>_<signals>_<combination>_check.svg`: the propagated ratio of the judged
/// cells per age class against elevation (lines), the direct ones (dashed), and the two bounds.
pub fn plots(dir: &Path, check: &RestartedCheck, frame: &Frame) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for m in check.models() {
        let k = m.key();
        let stem = k.file_stem();
        let cells = m.cells();
        let centre = |c: &CheckCell| 0.5 * (c.elevation_min_deg + c.elevation_max_deg);
        let (x0, x1) = cells
            .iter()
            .map(centre)
            .fold((90.0f64, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
        let (x0, x1) = if x0 <= x1 { (x0, x1) } else { (0.0, 90.0) };
        let ratios = |a: AgeClass, direct: bool| -> Vec<(f64, f64)> {
            cells
                .iter()
                .filter(|c| c.judged && c.class == a)
                .filter_map(|c| {
                    if direct { c.direct_ratio } else { c.ratio }.map(|r| (centre(c), r))
                })
                .collect()
        };
        // One colour an age class: solid the propagated model, dashed the direct one.
        let mut series: Vec<Series> = AgeClass::ALL
            .iter()
            .enumerate()
            .map(|(j, &a)| Series::solid(format!("k = {}", a.label()), ratios(a, false)).index(j))
            .collect();
        series.extend(
            AgeClass::ALL
                .iter()
                .enumerate()
                .map(|(j, &a)| Series::dashed("", ratios(a, true)).index(j)),
        );
        for b in [OVER_BOUND_RATIO, UNDER_BOUND_RATIO] {
            series.push(Series::line("", vec![(x0, b), (x1, b)]).index(7));
        }
        Chart::new(
            &format!(
                "{k}: empirical / predicted σ of the smoothed CmC (T = {} s, judged cells)",
                check.config().smoothing_s
            ),
            frame,
            Axis::linear("elevation (deg)"),
            Axis::linear("empirical / predicted σ (ratio, 1)"),
        )
        .series(series)
        .note(&format!(
            "solid: the propagated model; dashed: the direct (elevation-only) σ; grey: \
             over-bound below {OVER_BOUND_RATIO}, under-bound above {UNDER_BOUND_RATIO}"
        ))
        .write(&dir.join(format!("{stem}_check.svg")))?;
    }
    Ok(())
}
