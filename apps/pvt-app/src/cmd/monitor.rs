//! `pvt-app monitor`: range-domain integrity monitoring at a known station.
//!
//! Every line of sight at every epoch: the smoothed-range residual at the known position after
//! removing the receiver clock of its constellation (estimated robustly from the *other* lines
//! of sight of that constellation), its σ from the propagator and the error model, the
//! normalised residual r/σ and an alarm when |r| > K·σ. The statistic and its assumptions are
//! written out in docs/monitor.md; the statistics are `pvt::monitor`'s, the run over files
//! `pipeline::monitor`'s, the table, summary.json and the plots `report::monitor`'s; this file
//! keeps the presentation options, the files and residuals.csv.

use std::io::Write as _;
use std::path::PathBuf;

use ::report::monitor;
use anyhow::Context;
use obs::TimeSystem;
use pipeline::monitor::{monitor_run, MonitorArgs};
use pvt::monitor::Residual;

use crate::output::{write_atomically, AtomicFile};

/// Options of `monitor`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    monitor: MonitorArgs,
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

/// Runs `monitor`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let margs = &args.monitor;
    let k_alarm = margs.k_alarm;
    let run_args = &margs.run;
    margs.validate()?;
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
    let monitored = monitor_run(run_args, k_alarm, &mut |r| {
        if let Some(f) = &mut csv {
            write_csv_row(f, r).context("writing residuals.csv")?;
        }
        Ok(())
    })?;
    for note in monitored.notes(&run_args.combination) {
        eprintln!("pvt-app: {note}");
    }
    let mut m = monitored.summarise(margs)?;
    if let (Some(dir), Some(f)) = (&args.out, csv.take()) {
        f.commit()?;
        let json = monitor::summary_json(&m, run_args.obs_path()?, &run_args.combination);
        let text = serde_json::to_string_pretty(&json).context("serialising the summary")?;
        write_atomically(&dir.join("summary.json"), text.as_bytes())?;
    }
    let frame = crate::figures::run_frame(&m.run.meta, m.run.spilled.t0, system);
    if let Some(dir) = &plot_dir {
        let limits = (k_alarm, args.range_alert_limit_m);
        let models = &m.settings.models;
        monitor::plots(
            dir,
            &mut m.run.spilled,
            models,
            m.interval_s,
            limits,
            &frame,
        )?;
    }
    let text = monitor::table(&m.summary, k_alarm);
    // A closed stdout (`monitor ... | head`) ends quietly (main maps the broken pipe to exit 0).
    write!(std::io::stdout().lock(), "{text}")?;
    if let Some(dir) = &args.pictures.report {
        crate::figures::markdown_report(
            dir,
            &format!("pvt-app monitor: {}", run_args.obs_path()?.display()),
            &frame,
            &text,
            crate::figures::run_files(run_args),
            plot_dir.as_deref(),
        )?;
    }
    Ok(())
}
