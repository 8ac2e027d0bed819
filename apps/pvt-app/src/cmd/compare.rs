//! `pvt-app compare`: the same data with propagated, elevation-only and equal weighting;
//! `report.md`, `report.json` and plots in one folder.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use obs::Sat;
use pvt::engine::Weighting;

use pvt::engine::CONVERGED_T_FACTOR;
use smooth::{OVER_BOUND_RATIO, UNDER_BOUND_RATIO};

use crate::output::write_atomically;
use crate::plot::{Axis, Chart, Frame, Series, Stanford};
use crate::run::RunArgs;
use crate::spill::Unpacker;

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

pub use pipeline::compare::{
    age_md, common_availability, mode_report, mode_run, normalised_table, parse_alert_limits,
    read_truth_errors, restarted_by_age, AgeRow, EpochPoint, Fix, ModeReport, ModeRun,
    NormalisedCell, TrackStat, Tracks, NORM_BIN_DEG, RESTART_EVERY, RESTART_RUN,
};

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
}
