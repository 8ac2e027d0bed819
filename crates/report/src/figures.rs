//! What the commands put into their HTML reports ([`crate::html`]) and the frame of their
//! plots: kept here so that each command only hands over what it computed.

use std::path::{Path, PathBuf};

use obs::{Epoch, TimeSystem};

use crate::html::Report;
use crate::plot::Frame;
use pipeline::run::RunMeta;

/// The frame of a run's plots: its marker, its first epoch's date, the chosen time system.
pub fn run_frame(meta: &RunMeta, t0: Option<Epoch>, system: TimeSystem) -> Frame {
    Frame::new(
        meta.header.marker_name.trim(),
        t0.or(meta.header.time_of_first_obs),
        system,
    )
}

/// The input files of a positioning run, as given.
pub fn run_files(run: &pipeline::run::RunArgs) -> Vec<(String, String)> {
    let join = |v: &[PathBuf]| {
        v.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = vec![
        ("observation".to_string(), join(&run.obs)),
        ("navigation".to_string(), join(&run.nav)),
    ];
    for (k, v) in [
        ("precise orbits (SP3)", run.sp3.as_ref()),
        ("calibration table", run.calibration.as_ref()),
        ("truth CSV", run.truth_csv.as_ref()),
    ] {
        if let Some(p) = v {
            out.push((k.to_string(), p.display().to_string()));
        }
    }
    if !run.clk.is_empty() {
        out.push(("clock files".into(), join(&run.clk)));
    }
    if !run.bias.is_empty() {
        out.push(("code biases".into(), join(&run.bias)));
    }
    if let Some(t) = &run.truth {
        out.push(("truth (ECEF, m)".into(), t.clone()));
    }
    out
}

/// Rows (quantity, value) of a command's screen summary: a line's `label:` prefixes its parts,
/// parts are separated by `;` or `,`, and each part splits before its first number
/// ("HPL mean 2.52 m (max 3.28)" → "HPL mean", "2.52 m (max 3.28)").
pub fn summary_rows(text: &str) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let (prefix, rest) = match line.split_once(':') {
            Some((k, v)) if k.len() < 40 => (format!("{} ", k.trim()), v.trim()),
            _ => (String::new(), line),
        };
        for part in rest
            .split(|c| c == ';' || c == ',')
            .map(str::trim)
            .filter(|p| !p.is_empty())
        {
            let at = part
                .char_indices()
                .find(|&(i, c)| c.is_ascii_digit() && (i == 0 || part[..i].ends_with(' ')))
                .map(|(i, _)| i);
            let (k, v) = match at {
                Some(i) if i > 0 => (part[..i].trim(), part[i..].trim()),
                _ => ("", part),
            };
            let key = format!("{prefix}{k}").trim().to_string();
            rows.push(vec![
                if key.is_empty() {
                    "—".to_string()
                } else {
                    key
                },
                v.to_string(),
            ]);
        }
    }
    rows
}

/// Finishes a report: settings, plots (from `plot_dir`), written to `dir`; its path on stderr.
pub fn finish(mut report: Report, dir: &Path, plot_dir: Option<&Path>) -> anyhow::Result<()> {
    report.settings();
    if let Some(p) = plot_dir {
        report.figures_from(p)?;
    }
    let path = report.write(dir)?;
    eprintln!("pvt-app: report {}", path.display());
    Ok(())
}

/// The report of one `solve` run.
pub fn solve_report(
    dir: &Path,
    frame: &Frame,
    meta: &RunMeta,
    run: &pipeline::run::RunArgs,
    summary_text: &str,
    stanford: Option<(&crate::plot::Stanford, &crate::plot::Stanford)>,
    plot_dir: Option<&Path>,
) -> anyhow::Result<()> {
    let name = run
        .obs
        .first()
        .and_then(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut r = Report::new(&format!("pvt-app solve: {name}"), frame);
    r.heading("Summary");
    r.table(
        "Summary of the run",
        &["quantity", "value"],
        &summary_rows(summary_text),
    );
    if let Some((h, v)) = stanford {
        stanford_table(&mut r, h, v);
    }
    r.inputs(meta, &run_files(run));
    finish(r, dir, plot_dir)
}

/// The table of the Stanford-ESA region counts (H and V).
pub fn stanford_table(r: &mut Report, h: &crate::plot::Stanford, v: &crate::plot::Stanford) {
    let rows: Vec<Vec<String>> = pipeline::stats::Region::ALL
        .iter()
        .map(|reg| {
            vec![
                reg.name().to_string(),
                h.regions().of(*reg).to_string(),
                v.regions().of(*reg).to_string(),
            ]
        })
        .collect();
    r.table(
        "Stanford-ESA regions (epochs)",
        &["region", "horizontal", "vertical"],
        &rows,
    );
}

/// The report of a batch: its summary table, the settings and the plots of every job.
pub fn batch_report(
    dir: &Path,
    command: &str,
    table: &pipeline::batch::Table,
    stanford: Option<(&crate::plot::Stanford, &crate::plot::Stanford)>,
    plot_dir: Option<&Path>,
    system: TimeSystem,
) -> anyhow::Result<()> {
    let frame = Frame {
        subtitle: format!(
            "batch of {} files · {}",
            table.rows.len(),
            crate::plot::axis::system_name(system)
        ),
        t0: None,
        system,
    };
    let mut r = Report::new(&format!("pvt-app {command}: batch"), &frame);
    r.heading("Summary");
    let header: Vec<&str> = table.columns.to_vec();
    r.table("One row a file (summary.csv)", &header, &table.rows);
    if let Some((h, v)) = stanford {
        stanford_table(&mut r, h, v);
    }
    finish(r, dir, plot_dir)
}

/// A report from a command's Markdown text (compare's report.md, monitor's table, calibrate's
/// log).
pub fn markdown_report(
    dir: &Path,
    title: &str,
    frame: &Frame,
    markdown: &str,
    files: Vec<(String, String)>,
    plot_dir: Option<&Path>,
) -> anyhow::Result<()> {
    let mut r = Report::new(title, frame);
    r.heading("Summary");
    r.markdown(markdown);
    r.heading("Inputs");
    let rows: Vec<Vec<String>> = files.into_iter().map(|(k, v)| vec![k, v]).collect();
    r.table("Input files", &["input", "file"], &rows);
    finish(r, dir, plot_dir)
}

/// The report of one `calibrate` run: per model its bins' parameters, the log, the plots.
pub fn calibrate_report(
    dir: &Path,
    frame: &Frame,
    table: &stochastic::CalibrationTable,
    log: &str,
    obs_files: &[PathBuf],
    plot_dir: Option<&Path>,
) -> anyhow::Result<()> {
    let mut r = Report::new("pvt-app calibrate", frame);
    r.heading("Summary");
    let cell =
        |v: Option<f64>, d: usize| v.map_or_else(|| "n/a".to_string(), |v| format!("{v:.d$}"));
    for m in table.models() {
        let rows: Vec<Vec<String>> = m
            .bins()
            .iter()
            .map(|b| {
                vec![
                    format!("{:.1}", b.elevation_deg),
                    cell(b.sigma_total_m, 3),
                    format!("{:.3}", b.params.sigma_wn_m()),
                    format!("{:.3}", b.params.sigma_gm_m()),
                    format!("{:.0}", b.params.tau_s()),
                    format!("{:.3}", b.params.sigma_nf_m()),
                    cell(b.sigma_smoothed_m, 3),
                ]
            })
            .collect();
        r.table(
            &format!("{}: calibrated model per elevation bin", m.key()),
            &[
                "elevation (deg)",
                "σ_total (m)",
                "σ_WN (m)",
                "σ_GM (m)",
                "τ (s)",
                "σ_NF (m)",
                "σ smoothed, direct (m)",
            ],
            &rows,
        );
    }
    r.heading("Log");
    r.preformatted(log);
    r.heading("Inputs");
    let rows: Vec<Vec<String>> = obs_files
        .iter()
        .map(|p| vec!["observation".to_string(), p.display().to_string()])
        .collect();
    r.table("Input files", &["input", "file"], &rows);
    finish(r, dir, plot_dir)
}
