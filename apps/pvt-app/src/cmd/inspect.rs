//! `pvt-app inspect FILE [--json]`: what is in an observation file (the counts, the JSON object
//! and the text are [`pipeline::inspect`]'s; here: the options and the printing).

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use pipeline::inspect::summarize;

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
        write!(
            out,
            "{}",
            pipeline::inspect::text(path, header, &s, &reader)
        )?;
    }
    Ok(())
}
