//! `pvt-app live --source SOURCE`: positions and protection levels from an RTCM 3 stream, one
//! line per epoch as soon as its last message is in. The options, the reader thread, the engine
//! loop and the alarms are `pipeline`'s ([`pipeline::live`]); here: the output file and its
//! layout, Ctrl-C and the summary on screen.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context;
use pipeline::live::{Live, LiveOutput};
use pipeline::rows::{csv_header, csv_line, json_line, Alarms, LiveRow, OutputRow};

use crate::run::RunMeta;

/// Options of `live`: the run's ([`pipeline::live::LiveArgs`]) with the output ones.
pub type Args = pipeline::live::LiveArgs<Shown>;

/// The output options of `live`.
#[derive(clap::Args, Debug)]
pub struct Shown {
    /// Output layout: csv or json (one object a line), the columns of `solve`.
    #[arg(long, default_value = "csv", value_parser = ["csv", "json"])]
    pub format: String,
    /// Output file (stdout if absent), written line by line.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Ctrl-C seen.
static STOP: AtomicBool = AtomicBool::new(false);

/// Runs `live`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // The options are checked and the table read before anything is read from the source.
    let live = Live::prepare(&args)?;
    let out: Box<dyn Write> = match &args.shown.out {
        Some(p) => {
            crate::output::check_writable(p)?;
            Box::new(std::io::BufWriter::new(
                std::fs::File::create(p).with_context(|| format!("writing {}", p.display()))?,
            ))
        }
        None => Box::new(std::io::stdout()),
    };
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst));
    let mut rows = Rows {
        out,
        format: &args.shown.format,
    };
    let (outcome, text) = live.run(&mut rows)?;
    rows.out.flush().context("writing the rows")?;
    drop(rows);
    if let Some(n) = &outcome.end_note {
        eprintln!("pvt-app: {n}");
    }
    for n in &outcome.meta.notes {
        eprintln!("pvt-app: {n}");
    }
    eprint!("{text}");
    Ok(())
}

/// Where the rows go, in `--format`.
struct Rows<'a> {
    out: Box<dyn Write>,
    format: &'a str,
}

impl LiveOutput for Rows<'_> {
    fn note(&mut self, text: &str) {
        eprintln!("pvt-app: {text}");
    }

    fn started(&mut self, meta: &RunMeta) -> anyhow::Result<()> {
        if self.format == "csv" {
            let mut names = OutputRow::columns(meta.truth_ecef_m.is_some());
            names.extend(Alarms::columns());
            self.out
                .write_all(csv_header(&names)?.as_bytes())
                .context("writing the rows")?;
            self.out.flush().context("writing the rows")?;
        }
        Ok(())
    }

    fn row(&mut self, row: &OutputRow, alarms: &Alarms) -> anyhow::Result<()> {
        let live = LiveRow { row, alarms };
        let line = if self.format == "json" {
            json_line(&live)?
        } else {
            csv_line(&live)?
        };
        self.out
            .write_all(line.as_bytes())
            .context("writing the rows")?;
        // As soon as complete: one flush per epoch.
        self.out.flush().context("writing the rows")
    }

    fn stop(&self) -> bool {
        STOP.load(Ordering::SeqCst)
    }
}
