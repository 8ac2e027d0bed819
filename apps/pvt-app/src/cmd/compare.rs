//! `pvt-app compare`: the same data with propagated, elevation-only and equal weighting;
//! `report.md`, `report.json` and plots in one folder.

use std::io::Write as _;
use std::path::PathBuf;

use ::report::compare;
use anyhow::Context;
use pipeline::compare::{compare_modes, read_truth_errors, restarted_by_age};

use crate::output::write_atomically;
use crate::plot::Frame;
use crate::run::RunArgs;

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

pub use pipeline::compare::parse_alert_limits;

/// Runs `compare`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let limits = parse_alert_limits(&args.alert_limits)?;
    let system = args.pictures.time_system()?;
    let mut truth_errors = args
        .truth_errors
        .as_deref()
        .map(read_truth_errors)
        .transpose()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut c = compare_modes(&args.run, limits, truth_errors.as_mut(), &mut |note| {
        eprintln!("pvt-app: {note}");
    })?;
    let first = &c.runs[0].1;
    let frame = Frame::new(&first.marker, first.epochs.first().map(|r| r.time), system);
    if c.solved_any() {
        compare::plots(&args.out, &mut c, &frame)?;
    } else {
        // Nothing solved in any mode: no chart has a point (the report says so).
        eprintln!("pvt-app: compare: no epoch solved in any mode, no plots");
    }
    eprintln!("pvt-app: compare: restarted-filter check per filter age");
    let (ages, notes) = restarted_by_age(&args.run, c.interval_s)?;
    for note in notes {
        eprintln!("pvt-app: {note}");
    }
    let obs = args.run.obs_path()?;
    let json = compare::report_json(&c, obs, &ages);
    let text = serde_json::to_string_pretty(&json).context("serialising the report")?;
    write_atomically(&args.out.join("report.json"), text.as_bytes())?;
    let md = compare::report_md(
        &args.run.obs,
        args.run.smoothing_s,
        &c.reports,
        c.normalised.as_deref(),
        &ages,
        c.interval_s,
        limits,
    );
    write_atomically(&args.out.join("report.md"), md.as_bytes())?;
    // A closed stdout (`compare ... | head`) ends quietly (main maps the broken pipe to exit 0).
    let mut stdout = std::io::stdout().lock();
    write!(stdout, "{}", compare::table(&c.reports, limits.0, limits.1))?;
    writeln!(stdout, "report: {}", args.out.join("report.md").display())?;
    if let Some(dir) = &args.pictures.report {
        crate::figures::markdown_report(
            dir,
            &format!("pvt-app compare: {}", obs.display()),
            &frame,
            &md,
            crate::figures::run_files(&args.run),
            Some(&args.out),
        )?;
    }
    Ok(())
}
