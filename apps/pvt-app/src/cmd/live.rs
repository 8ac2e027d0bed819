//! `pvt-app live --source SOURCE`: positions and protection levels from an RTCM 3 stream, one
//! line per epoch as soon as its last message is in. The reader thread and the engine loop are
//! `pipeline`'s ([`pipeline::live`]); here: the options, the output file, Ctrl-C, the
//! range-domain monitor of `monitor` and the summary on screen.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::sync_channel;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{bail, Context};
use pipeline::live::{read_stream, run_engine, LiveHooks, LiveSetup, Msg, Shared};
use pipeline::rows::{csv_header, csv_line, json_line, Alarms, LiveRow, LosCheck, OutputRow};
use rtcm::DecoderOptions;

pub use pipeline::live::EngineArgs;

use crate::cmd::monitor::LosMonitor;
use crate::cmd::solve::parse_weighting;
use crate::rtcm_input::parse_date;
use crate::run::{check_range, engine_config, Range, Row, RunArgs, RunMeta};
use crate::source::Source;

/// Options of `live`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The stream: an RTCM 3 capture FILE (replayed), `-` (stdin), `tcp://HOST:PORT`, or an NTRIP
    /// 1/2 caster `ntrip://[USER:PASS@]HOST:PORT/MOUNT`.
    #[arg(long)]
    pub source: String,
    /// Replay a FILE at this many times real time, within (0, 10000] (default: as fast as it
    /// reads).
    #[arg(long)]
    pub replay_speed: Option<f64>,
    /// A date near the stream (YYYY-MM-DD, GPST) when it sends no 1013 nor a Galileo/BeiDou
    /// ephemeris before its first epochs.
    #[arg(long)]
    pub date: Option<String>,
    /// `MARKER NAME` of the station (RTCM carries only a number): the key of --truth-csv.
    #[arg(long)]
    pub marker: Option<String>,
    /// Output layout: csv or json (one object a line), the columns of `solve`.
    #[arg(long, default_value = "csv", value_parser = ["csv", "json"])]
    pub format: String,
    /// Output file (stdout if absent), written line by line.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A stall is reported after this many seconds without data, within (0, 3600]; a network
    /// source is then reconnected.
    #[arg(long, default_value_t = 10.0)]
    pub stall_s: f64,
    /// Longest wait between reconnection attempts (s), within [0.01, 3600]; the wait doubles
    /// from 0.5 s (or this value if smaller).
    #[arg(long, default_value_t = 30.0)]
    pub reconnect_max_s: f64,
    /// Give up after this many failed connection attempts in a row (default: never).
    #[arg(long)]
    pub max_reconnects: Option<u32>,
    /// Range-domain alarm threshold K, within (0, 20] (as `monitor`): with the station position
    /// (--truth/--truth-csv), a line of sight alarms when its residual |r| > K·σ
    /// (docs/monitor.md); its satellites are listed in the `los_alarms` column.
    #[arg(long, default_value_t = crate::cmd::monitor::DEFAULT_K_ALARM)]
    pub k_alarm: f64,
    /// Horizontal and vertical alert limits HAL,VAL (m): the `hpl_exceeds_hal` and
    /// `vpl_exceeds_val` columns (as `solve`'s Stanford diagrams).
    #[arg(long, default_value = "40,50")]
    pub alert_limits: String,
    /// Weighting: propagated (every line of sight from its first epoch with its propagated σ),
    /// elevation (direct calibration, converged filters only), equal.
    #[arg(long, default_value = "propagated", value_parser = ["propagated", "elevation", "equal"])]
    pub weighting: String,
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// Ctrl-C seen.
static STOP: AtomicBool = AtomicBool::new(false);

/// Runs `live`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let source = Source::parse(&args.source)?;
    let weighting = parse_weighting(&args.weighting)?;
    check_range("--stall-s", args.stall_s, Range::above(0.0, 3600.0))?;
    check_range(
        "--reconnect-max-s",
        args.reconnect_max_s,
        Range::closed(0.01, 3600.0),
    )?;
    if let Some(x) = args.replay_speed {
        check_range("--replay-speed", x, Range::above(0.0, 10_000.0))?;
        if !matches!(source, Source::File(_)) {
            bail!("--replay-speed: only for a FILE source (valid: a capture file)");
        }
    }
    let date = args.date.as_deref().map(parse_date).transpose()?;
    check_range(
        "--k-alarm",
        args.k_alarm,
        Range::above(0.0, crate::run::MAX_PL_FACTOR),
    )?;
    let limits = crate::cmd::compare::parse_alert_limits(&args.alert_limits)?;
    let run_args = args.engine.run_args();
    if let Source::File(p) = &source {
        crate::output::protect([p.as_path()]);
    }
    if let Some(p) = &run_args.calibration {
        crate::output::protect([p.as_path()]);
    }
    let table = crate::run::load_table(run_args.calibration.as_deref())?;
    let truth_rows = match &run_args.truth_csv {
        Some(p) => Some(crate::truth::read_station_csv(p)?),
        None => None,
    };
    // The configuration is checked before anything is read.
    let base_config = engine_config(&run_args, weighting, None)?;
    let systems = crate::run::run_systems(&run_args)?;
    let out: Box<dyn Write> = match &args.out {
        Some(p) => {
            crate::output::check_writable(p)?;
            Box::new(std::io::BufWriter::new(
                std::fs::File::create(p).with_context(|| format!("writing {}", p.display()))?,
            ))
        }
        None => Box::new(std::io::stdout()),
    };
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst));

    let mut options = DecoderOptions::default();
    options.date = date;
    let (tx, rx) = sync_channel::<Msg>(256);
    let shared = Arc::new(Mutex::new(Shared::default()));
    let thread_shared = shared.clone();
    let stall = Duration::from_secs_f64(args.stall_s);
    let reconnect_max = Duration::from_secs_f64(args.reconnect_max_s);
    let (replay, max_reconnects) = (args.replay_speed, args.max_reconnects);
    let thread_source = source.clone();
    std::thread::spawn(move || {
        read_stream(
            thread_source,
            options,
            stall,
            replay,
            reconnect_max,
            max_reconnects,
            tx,
            thread_shared,
        )
    });

    let setup = LiveSetup {
        run_args: &run_args,
        marker: args.marker.clone(),
        base_config,
        table: &table,
        truth_rows: truth_rows.as_deref(),
        source_name: source.shown(),
        systems,
        stall,
    };
    let mut hooks = Hooks {
        out,
        format: &args.format,
        limits,
        run_args: &run_args,
        k_alarm: args.k_alarm,
        los: None,
    };
    let outcome = run_engine(&setup, &rx, &shared, &mut hooks)?;
    hooks.out.flush().context("writing the rows")?;
    drop(hooks);
    if let Some(n) = &outcome.end_note {
        eprintln!("pvt-app: {n}");
    }
    for n in &outcome.meta.notes {
        eprintln!("pvt-app: {n}");
    }
    eprint!("{}", outcome.text(&shared));
    Ok(())
}

/// Where the rows go, with their alarms.
struct Hooks<'a> {
    out: Box<dyn Write>,
    format: &'a str,
    limits: (f64, f64),
    run_args: &'a RunArgs,
    k_alarm: f64,
    los: Option<LosMonitor>,
}

impl LiveHooks for Hooks<'_> {
    fn note(&mut self, text: &str) {
        eprintln!("pvt-app: {text}");
    }

    fn started(&mut self, meta: &RunMeta) -> anyhow::Result<()> {
        if self.format == "csv" {
            let with_truth = meta.truth_ecef_m.is_some();
            let mut names = OutputRow::columns(with_truth);
            names.extend(Alarms::columns());
            self.out
                .write_all(csv_header(&names)?.as_bytes())
                .context("writing the rows")?;
            self.out.flush().context("writing the rows")?;
        }
        self.los = los_monitor(self.run_args, self.k_alarm, meta)?;
        Ok(())
    }

    fn row(&mut self, row: &Row, meta: &RunMeta) -> anyhow::Result<()> {
        let los = self.los.as_mut().map(|m| {
            let residuals = m.epoch(row);
            LosCheck {
                monitored: residuals.len(),
                alarms: residuals
                    .iter()
                    .filter(|x| x.alarm)
                    .map(|x| x.sat)
                    .collect(),
                max_abs_normalised: residuals
                    .iter()
                    .map(|x| x.normalised().abs())
                    .filter(|v| v.is_finite())
                    .reduce(f64::max),
            }
        });
        let alarms = Alarms::of(row, self.limits, los);
        let output = OutputRow::of(row, meta.truth_ecef_m.is_some());
        let live = LiveRow {
            row: &output,
            alarms: &alarms,
        };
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

/// `monitor`'s range-domain test at the known position, when there is one. A stream carries
/// no Klobuchar coefficients: with a combination that keeps the ionosphere the lines of sight
/// are not monitored (said once).
fn los_monitor(
    run_args: &RunArgs,
    k_alarm: f64,
    meta: &RunMeta,
) -> anyhow::Result<Option<LosMonitor>> {
    if meta.truth_ecef_m.is_none() {
        return Ok(None);
    }
    if run_args.combination != "iono-free" {
        eprintln!(
            "pvt-app: --combination {}: the lines of sight are not monitored (los_* columns \
             empty): a stream carries no Klobuchar coefficients for the range-domain test",
            run_args.combination
        );
        return Ok(None);
    }
    LosMonitor::new(run_args, k_alarm, meta, None)
}
