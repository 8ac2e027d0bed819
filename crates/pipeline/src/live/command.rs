//! `live` as a library: its options ([`LiveArgs`]), checked and loaded before anything is read
//! ([`Live::prepare`]), and the run ([`Live::run`]): the reader thread, the engine, each row
//! with its alarms (protection levels against the alert limits, `monitor`'s range-domain test
//! at a known position) handed to a [`LiveOutput`].

use std::sync::mpsc::sync_channel;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::bail;
use obs::Sat;
use rtcm::DecoderOptions;

use super::{read_stream, run_engine, LiveHooks, LiveOutcome, LiveSetup, Msg, Shared};
use crate::monitor::LosMonitor;
use crate::rows::{Alarms, LosCheck, OutputRow};
use crate::run::{
    check_range, engine_config, load_table, run_systems, EngineArgs, Range, Row, RunArgs, RunMeta,
    MAX_PL_FACTOR,
};
use crate::solve::{parse_weighting, NoOptions};
use crate::source::Source;

/// The options of `live`. `P` are the caller's presentation options (the CLI's output format
/// and file), declared after `--marker` where `--help` has always listed them; a library
/// caller takes [`NoOptions`].
#[derive(clap::Args, Debug, Clone)]
pub struct LiveArgs<P: clap::Args = NoOptions> {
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
    /// The caller's presentation options.
    #[command(flatten)]
    pub shown: P,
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
    #[arg(long, default_value_t = pvt::monitor::DEFAULT_K_ALARM)]
    pub k_alarm: f64,
    /// Horizontal and vertical alert limits HAL,VAL (m): the `hpl_exceeds_hal` and
    /// `vpl_exceeds_val` columns (as `solve`'s Stanford diagrams).
    #[arg(long, default_value = "40,50")]
    pub alert_limits: String,
    /// Weighting: propagated (every line of sight from its first epoch with its propagated σ),
    /// elevation (direct calibration, converged filters only), equal.
    #[arg(long, default_value = "propagated", value_parser = ["propagated", "elevation", "equal"])]
    pub weighting: String,
    /// The engine options (`solve`'s).
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// Where the rows of a live run go.
pub trait LiveOutput {
    /// A note to show (a stall, a reconnection, the signals chosen, a test left out).
    fn note(&mut self, text: &str);
    /// The engine starts: the run's metadata is known (before its first row).
    fn started(&mut self, meta: &RunMeta) -> anyhow::Result<()>;
    /// One row (the columns of `solve`) and its alarms.
    fn row(&mut self, row: &OutputRow, alarms: &Alarms) -> anyhow::Result<()>;
    /// Whether to stop now (Ctrl-C).
    fn stop(&self) -> bool;
}

/// A live run, its options checked and its files (calibration table, truth) read.
pub struct Live {
    source: Source,
    options: DecoderOptions,
    stall: Duration,
    reconnect_max: Duration,
    replay_speed: Option<f64>,
    max_reconnects: Option<u32>,
    run_args: RunArgs,
    marker: Option<String>,
    base_config: pvt::engine::EngineConfig,
    table: stochastic::CalibrationTable,
    truth_rows: Option<Vec<crate::truth::StationRow>>,
    systems: Vec<obs::Constellation>,
    limits: (f64, f64),
    k_alarm: f64,
}

impl Live {
    /// Checks the options (each refusal names its option and what is valid), records the
    /// capture file and the table as inputs no output may replace, reads the table and the
    /// truth and builds the engine configuration: all before anything is read from the source.
    pub fn prepare<P: clap::Args>(args: &LiveArgs<P>) -> anyhow::Result<Live> {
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
        let date = args
            .date
            .as_deref()
            .map(crate::rtcm_input::parse_date)
            .transpose()?;
        check_range("--k-alarm", args.k_alarm, Range::above(0.0, MAX_PL_FACTOR))?;
        let limits = crate::compare::parse_alert_limits(&args.alert_limits)?;
        let run_args = args.engine.run_args();
        if let Source::File(p) = &source {
            crate::output::protect([p.as_path()]);
        }
        if let Some(p) = &run_args.calibration {
            crate::output::protect([p.as_path()]);
        }
        let table = load_table(run_args.calibration.as_deref())?;
        let truth_rows = match &run_args.truth_csv {
            Some(p) => Some(crate::truth::read_station_csv(p)?),
            None => None,
        };
        let base_config = engine_config(&run_args, weighting, None)?;
        let systems = run_systems(&run_args)?;
        let mut options = DecoderOptions::default();
        options.date = date;
        Ok(Live {
            source,
            options,
            stall: Duration::from_secs_f64(args.stall_s),
            reconnect_max: Duration::from_secs_f64(args.reconnect_max_s),
            replay_speed: args.replay_speed,
            max_reconnects: args.max_reconnects,
            run_args,
            marker: args.marker.clone(),
            base_config,
            table,
            truth_rows,
            systems,
            limits,
            k_alarm: args.k_alarm,
        })
    }

    /// Runs until the source ends or `out` says stop: the reader on a thread of its own, each
    /// row to `out` as soon as its epoch is complete. Returns the outcome and its summary text.
    pub fn run(self, out: &mut dyn LiveOutput) -> anyhow::Result<(LiveOutcome, String)> {
        let (tx, rx) = sync_channel::<Msg>(256);
        let shared = Arc::new(Mutex::new(Shared::default()));
        let thread_shared = shared.clone();
        let (stall, reconnect_max) = (self.stall, self.reconnect_max);
        let (replay, max_reconnects) = (self.replay_speed, self.max_reconnects);
        let (thread_source, options) = (self.source.clone(), self.options.clone());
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
            run_args: &self.run_args,
            marker: self.marker.clone(),
            base_config: self.base_config.clone(),
            table: &self.table,
            truth_rows: self.truth_rows.as_deref(),
            source_name: self.source.shown(),
            systems: self.systems.clone(),
            stall,
        };
        let mut hooks = Alarmed {
            out,
            limits: self.limits,
            run_args: &self.run_args,
            k_alarm: self.k_alarm,
            los: None,
        };
        let outcome = run_engine(&setup, &rx, &shared, &mut hooks)?;
        let text = outcome.text(&shared);
        Ok((outcome, text))
    }
}

/// The engine's hooks of a live run: each row with its alarms to the output.
struct Alarmed<'a> {
    out: &'a mut dyn LiveOutput,
    limits: (f64, f64),
    run_args: &'a RunArgs,
    k_alarm: f64,
    los: Option<LosMonitor>,
}

impl LiveHooks for Alarmed<'_> {
    fn note(&mut self, text: &str) {
        self.out.note(text);
    }

    fn started(&mut self, meta: &RunMeta) -> anyhow::Result<()> {
        self.out.started(meta)?;
        self.los = los_monitor(self.run_args, self.k_alarm, meta, self.out)?;
        Ok(())
    }

    fn row(&mut self, row: &Row, meta: &RunMeta) -> anyhow::Result<()> {
        let los = self.los.as_mut().map(|m| {
            los_check(
                m.epoch(row)
                    .iter()
                    .map(|x| (x.sat, x.alarm, x.normalised())),
            )
        });
        let alarms = Alarms::of(row, self.limits, los);
        let output = OutputRow::of(row, meta.truth_ecef_m.is_some());
        self.out.row(&output, &alarms)
    }

    fn stop(&self) -> bool {
        self.out.stop()
    }
}

/// The range-domain test of one epoch's lines of sight as the `los_*` columns, from each
/// line's (satellite, alarm, r/σ): how many were tested, those that alarm, the largest finite
/// |r/σ|.
pub fn los_check(lines: impl IntoIterator<Item = (Sat, bool, f64)>) -> LosCheck {
    let mut check = LosCheck {
        monitored: 0,
        alarms: Vec::new(),
        max_abs_normalised: None,
    };
    for (sat, alarm, normalised) in lines {
        check.monitored += 1;
        if alarm {
            check.alarms.push(sat);
        }
        let v = normalised.abs();
        if v.is_finite() {
            check.max_abs_normalised = Some(check.max_abs_normalised.map_or(v, |m: f64| m.max(v)));
        }
    }
    check
}

/// `monitor`'s range-domain test at the known position, when there is one. A stream carries
/// no Klobuchar coefficients: with a combination that keeps the ionosphere the lines of sight
/// are not monitored (said once).
fn los_monitor(
    run_args: &RunArgs,
    k_alarm: f64,
    meta: &RunMeta,
    out: &mut dyn LiveOutput,
) -> anyhow::Result<Option<LosMonitor>> {
    if meta.truth_ecef_m.is_none() {
        return Ok(None);
    }
    if run_args.combination != "iono-free" {
        out.note(&format!(
            "--combination {}: the lines of sight are not monitored (los_* columns empty): a \
             stream carries no Klobuchar coefficients for the range-domain test",
            run_args.combination
        ));
        return Ok(None);
    }
    LosMonitor::new(run_args, k_alarm, meta, None)
}

#[cfg(test)]
mod tests {
    use obs::Constellation;

    use super::*;

    #[test]
    fn the_los_columns_count_the_tested_lines_their_alarms_and_the_largest_finite_ratio() {
        let g = |prn| Sat {
            system: Constellation::Gps,
            prn,
        };
        let lines = [
            (g(1), true, -6.5),
            (g(2), false, 4.0),
            // σ = 0: no finite ratio, left out of the maximum (never inf in an output).
            (g(3), false, f64::INFINITY),
            (g(4), false, f64::NAN),
        ];
        let check = los_check(lines);
        assert_eq!(check.monitored, 4);
        assert_eq!(
            check.alarms,
            vec![Sat {
                system: Constellation::Gps,
                prn: 1
            }]
        );
        assert_eq!(check.max_abs_normalised, Some(6.5));
        let none = los_check([]);
        assert_eq!((none.monitored, none.max_abs_normalised), (0, None));
        assert!(none.alarms.is_empty());
    }

    fn parse(argv: &[&str]) -> LiveArgs {
        crate::argv::parse("live", argv).expect("parsed")
    }

    #[test]
    fn live_takes_solves_engine_options_with_the_real_time_rule() {
        let args = parse(&[
            "--source",
            "tcp://localhost:2101",
            "--elevation-mask-deg",
            "15",
        ]);
        let run = args.engine.run_args();
        assert_eq!(run.elevation_mask_deg, 15.0);
        assert_eq!(run.ephemeris, "transmitted");
        assert!(run.obs.is_empty() && run.nav.is_empty() && run.sp3.is_none());
        assert_eq!(args.k_alarm, pvt::monitor::DEFAULT_K_ALARM);
    }

    #[test]
    fn live_options_are_checked_before_the_source_is_opened() {
        let refused = |argv: &[&str]| match Live::prepare(&parse(argv)) {
            Ok(_) => panic!("{argv:?} accepted"),
            Err(e) => e.to_string(),
        };
        let why = refused(&["--source", "tcp://localhost:2101", "--replay-speed", "2"]);
        assert!(
            why.starts_with("--replay-speed: only for a FILE source"),
            "{why}"
        );
        let why = refused(&["--source", "tcp://localhost:2101", "--stall-s", "0"]);
        assert!(why.starts_with("--stall-s"), "{why}");
        let why = refused(&["--source", "tcp://localhost:2101", "--k-alarm", "25"]);
        assert!(why.starts_with("--k-alarm"), "{why}");
        assert!(Live::prepare(&parse(&["--source", "tcp://localhost:2101"])).is_ok());
    }
}
