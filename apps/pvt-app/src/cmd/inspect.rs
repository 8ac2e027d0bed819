//! `pvt-app inspect FILE [--json]`: what is in an observation file (the counts are
//! [`pipeline::inspect`]'s; here: the options and the text).

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use obs::{Constellation, ObsHeader};
use pipeline::inspect::{interval_s, missing_share, summarize, Summary};

/// Options of `inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// Observation file: RINEX 2/3/4, Hatanaka-compressed (CRINEX) or not, gzip or not
    /// (detected by content).
    pub file: PathBuf,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// Runs `inspect`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let path = &args.file;
    let mut reader = obs::open(path).with_context(|| format!("reading {}", path.display()))?;
    let s = summarize(&mut reader, path)?;
    let header = reader.header();
    let mut out = std::io::stdout().lock();
    if args.json {
        let v = pipeline::inspect::json(path, header, &s, &reader);
        serde_json::to_writer_pretty(&mut out, &v)?;
        writeln!(out)?;
    } else {
        write_summary(&mut out, path, header, &s, &reader)?;
    }
    Ok(())
}

/// The text summary.
fn write_summary(
    out: &mut impl Write,
    path: &std::path::Path,
    header: &ObsHeader,
    s: &Summary,
    reader: &obs::ObsReader<obs::TextReader>,
) -> anyhow::Result<()> {
    writeln!(out, "{}", path.display())?;
    writeln!(
        out,
        "  RINEX {:.2} observations, marker {:?}, receiver {:?}, antenna {:?}",
        header.version, header.marker_name, header.receiver.kind, header.antenna.kind
    )?;
    let span = match (s.first, s.last) {
        (Some(a), Some(b)) => format!(
            "{} to {} {} ({:.0} s)",
            a.iso8601(),
            b.iso8601(),
            header.time_system,
            b.seconds_since(a)
        ),
        _ => "no observation epochs".to_string(),
    };
    writeln!(out, "  {span}")?;
    if let Some(text) = crate::run::skipped_codes_text(header) {
        writeln!(out, "  {text}")?;
    }
    let interval = interval_s(header, s).map_or("unknown".to_string(), |i| format!("{i} s"));
    writeln!(
        out,
        "  {} epochs at {interval}, {} gaps between epochs, {} events, {} cycle-slip records",
        s.epochs, s.epoch_gaps, s.events, s.cycle_slip_records
    )?;
    if let Some(w) = obs::interval::nominal_interval(header.interval_s, s.spacing_ns).warning {
        writeln!(out, "  warning: {w}")?;
    }
    writeln!(
        out,
        "  {} satellite records, {} observation values",
        s.satellite_epochs, s.observations
    )?;
    for (letter, st) in &s.systems {
        let Some(sys) = Constellation::from_letter(*letter) else {
            continue;
        };
        let codes = header.codes(sys);
        writeln!(
            out,
            "  {letter}: {} satellites, {} records, {} values, {:.1}% missing, {} arc gaps, {} loss-of-lock flags",
            st.sats.len(),
            st.satellite_epochs,
            st.observations,
            100.0 * missing_share(st),
            st.gaps,
            st.loss_of_lock.values().sum::<u64>()
        )?;
        let mut line = String::from("     ");
        for (i, c) in codes.iter().enumerate() {
            let present = st.per_code.get(i).copied().unwrap_or(0);
            let share = if st.satellite_epochs == 0 {
                0.0
            } else {
                100.0 * (1.0 - present as f64 / st.satellite_epochs as f64)
            };
            let lol = st.loss_of_lock.get(&i).copied().unwrap_or(0);
            let item = if lol > 0 {
                format!(" {c} {share:.0}% missing, {lol} LLI;")
            } else {
                format!(" {c} {share:.0}% missing;")
            };
            if line.len() + item.len() > 100 {
                writeln!(out, "{line}")?;
                line = String::from("     ");
            }
            line.push_str(&item);
        }
        if !line.trim().is_empty() {
            writeln!(out, "{line}")?;
        }
    }
    let n_skipped = reader.skipped_count();
    if n_skipped == 0 {
        writeln!(out, "  no record skipped")?;
    } else {
        writeln!(out, "  {n_skipped} records reported and skipped:")?;
        for k in reader.skipped().iter().take(20) {
            writeln!(out, "    line {}: {}", k.line, k.reason)?;
        }
        if n_skipped > 20 {
            writeln!(out, "    ... and {} more (see --json)", n_skipped - 20)?;
        }
    }
    Ok(())
}
