//! `pvt-app live --source SOURCE`: positions and protection levels from an RTCM 3 stream, one
//! line per epoch as soon as its last message is in.
//!
//! A reader thread owns the connection: it decodes ([`rtcm::RtcmReader`]), paces a replayed
//! file (`--replay-speed`), reconnects a network source with back-off (the decoder and a cut
//! frame carry over, so a caster that goes on where it stopped loses nothing), and hands the
//! events over a bounded channel. The main thread runs the engine of `solve`
//! ([`crate::run::build_engine`], smoothing, propagator and calibration table alike) on the
//! ephemerides received so far (rule `transmitted`), writes the rows with `solve`'s columns,
//! reports a stall after `--stall-s` without data, and on the end of the source or Ctrl-C
//! prints `solve`'s summary with the latency (last byte of an epoch → its line written).
//!
//! The engine needs a header: the first epochs (until the interval is learnt, 33 at most, as
//! `solve` learns it) are held, then the header is built from their signals and the station
//! messages so far, and they are computed at once; signals that appear later have no column
//! (counted in the summary).

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use obs::{Epoch, ObsEpoch, ObsHeader, Sat};
use pvt::engine::OrbitSource;
use pvt::EphemerisStore;
use pvt::{MissingReason, SatState, Selection};
use rtcm::rinex::{fill_epoch, header as rinex_header, SignalSet};
use rtcm::{DecodeReport, DecoderOptions, Event, FrameStats, ObsRecord, RtcmReader};

use crate::cmd::monitor::LosMonitor;
use crate::cmd::solve::{csv_header, csv_line, json_line, parse_weighting, summary, Compact};
use crate::rtcm_input::{parse_date, report_lines, Scan};
use crate::run::{
    build_engine, check_range, engine_config, resolve_truth, Range, Row, RunArgs, RunMeta,
};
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

/// The engine options of `solve` that apply to a stream (no files of observations, navigation or
/// precise products: those come in the stream), with `solve`'s names, help and defaults
/// (copied from [`RunArgs`]; `tests/rtcm.rs::issue_24_live_takes_solves_engine_options`
/// compares the two helps option by option).
#[derive(clap::Args, Debug, Clone)]
pub struct EngineArgs {
    /// Calibration table (JSON, docs/calibration-table.md); the built-in generic table if absent.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Code/phase combination.
    #[arg(long, default_value = "iono-free", value_parser = ["iono-free", "divergence-free", "single"])]
    pub combination: String,
    /// Constellations, by RINEX letter (G, R, E, C, J) or `all`.
    #[arg(long, default_value = "G,E", value_delimiter = ',')]
    pub systems: Vec<String>,
    /// Use BeiDou geostationary satellites (C01-C05, C59-C63); off by default.
    #[arg(long)]
    pub beidou_geo: bool,
    /// Hatch filter time constant T (s), within (0, 3600].
    #[arg(long, default_value_t = 100.0)]
    pub smoothing_s: f64,
    /// Elevation mask (deg), within [-5, 90).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub elevation_mask_deg: f64,
    /// Signal choice per constellation, e.g. `G=C1C+C5X`, `E=C1X+C7X` (repeatable, once per
    /// constellation): an iono-free pair of pseudorange codes on two bands, or one code for
    /// single/divergence-free, as RINEX 3.05/4.01 define them (docs/solve.md, "Signals").
    #[arg(long = "signals", num_args = 1.., action = clap::ArgAction::Append)]
    pub signals: Vec<String>,
    /// Loss-of-lock flags (LLI): `first-of-run` restarts a filter at the first flagged epoch of a
    /// run and, on the epochs right after, only when the geometry-free or Melbourne-Wübbena test
    /// sees a jump (some converters flag every epoch of long arcs); `every-flag` restarts at
    /// each flag (docs/solve.md, "Loss-of-lock flags").
    #[arg(long, default_value = "first-of-run", value_parser = ["first-of-run", "every-flag"])]
    pub lli: String,
    /// Signal-in-space σ per constellation (m, within [0, 100]), e.g. `G=0.6,E=0.25`; BeiDou per
    /// orbit type with `C:MEO=`, `C:IGSO=`, `C:GEO=` (`C=` sets all three).
    #[arg(long, value_delimiter = ',')]
    pub sis_sigma: Vec<String>,
    /// Single-frequency ionosphere residual σ as a share of the Klobuchar delay, within [0, 2].
    #[arg(long, default_value_t = pvt::engine::DEFAULT_IONO_RESIDUAL_SHARE)]
    pub iono_residual_share: f64,
    /// Zenith troposphere residual σ after the model (m, within [0, 2.5]: the whole zenith
    /// delay), mapped with the elevation.
    #[arg(long, default_value_t = pvt::engine::DEFAULT_TROPO_ZENITH_SIGMA_M)]
    pub tropo_zenith_sigma_m: f64,
    /// Horizontal protection-level factor K_H, within (0, 20].
    #[arg(long, default_value_t = 6.0)]
    pub k_h: f64,
    /// Vertical protection-level factor K_V, within (0, 20].
    #[arg(long, default_value_t = 5.33)]
    pub k_v: f64,
    /// False-alarm probability of the residual fault test, within [0, 0.5) (0 turns detection
    /// off).
    #[arg(long, default_value_t = 1e-5)]
    pub pfa: f64,
    /// Fault-mode protection levels (solution separation, docs/algorithms/fault-mode-pl.md):
    /// `after-exclusion` (on the solution left after an exclusion), `always` (every epoch; the
    /// separation test also detects) or `off`.
    #[arg(long, default_value = "after-exclusion", value_parser = ["off", "after-exclusion", "always"])]
    pub fault_mode_pl: String,
    /// Prior probability of a fault on one satellite per epoch, per constellation, within
    /// (0, 0.5), e.g. `G=1e-5,E=3e-5` (default 1e-5 each).
    #[arg(long, value_delimiter = ',')]
    pub p_sat: Vec<String>,
    /// Propagator of the smoothed-range σ: `simplified` (carrier noise neglected) or `exact`
    /// (with --sigma-phase-m).
    #[arg(long, default_value = "simplified", value_parser = ["simplified", "exact"])]
    pub propagator: String,
    /// White carrier noise σ_Φ of the smoothed phase combination (m, within [0, 1]) for
    /// `--propagator exact`.
    #[arg(long, default_value_t = 0.0)]
    pub sigma_phase_m: f64,
    /// Solid Earth tide (IERS 2010, docs/solve.md "Solid Earth tide"): `on` corrects the
    /// ranges for the antenna's tidal displacement, so that the solution is the conventional
    /// tide-free position of the truth coordinates; `off` gives the instantaneous one.
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    pub solid_tide: String,
    /// Truth: the marker's ECEF position `X,Y,Z` (m, negative values as they are:
    /// `--truth -1288398.574,...`), within 1 km below and 10 km above the WGS-84 ellipsoid; the
    /// header antenna offset is added.
    #[arg(long, conflicts_with = "truth_csv", allow_hyphen_values = true)]
    pub truth: Option<String>,
    /// Truth from a station CSV (station,obs_date,X_m,Y_m,Z_m,...), matched by marker and date.
    #[arg(long)]
    pub truth_csv: Option<PathBuf>,
}

impl EngineArgs {
    /// The `solve` options these are (no files; the real-time ephemeris rule).
    fn run_args(&self) -> RunArgs {
        RunArgs {
            obs: Vec::new(),
            nav: Vec::new(),
            sp3: None,
            clk: Vec::new(),
            bias: Vec::new(),
            bias_outside_validity: false,
            continuous: false,
            antex: Vec::new(),
            lli: self.lli.clone(),
            fault_mode_pl: self.fault_mode_pl.clone(),
            p_sat: self.p_sat.clone(),
            propagator: self.propagator.clone(),
            sigma_phase_m: self.sigma_phase_m,
            solid_tide: self.solid_tide.clone(),
            calibration: self.calibration.clone(),
            combination: self.combination.clone(),
            systems: self.systems.clone(),
            beidou_geo: self.beidou_geo,
            smoothing_s: self.smoothing_s,
            elevation_mask_deg: self.elevation_mask_deg,
            signals: self.signals.clone(),
            ephemeris: "transmitted".into(),
            sis_sigma: self.sis_sigma.clone(),
            iono_residual_share: self.iono_residual_share,
            tropo_zenith_sigma_m: self.tropo_zenith_sigma_m,
            k_h: self.k_h,
            k_v: self.k_v,
            pfa: self.pfa,
            truth: self.truth.clone(),
            truth_csv: self.truth_csv.clone(),
        }
    }
}

/// The broadcast ephemerides received so far: the engine reads them, the stream adds to them
/// between epochs.
struct LiveOrbits {
    store: RefCell<EphemerisStore>,
}

impl OrbitSource for LiveOrbits {
    fn state(&self, sat: Sat, t: Epoch, sel: Selection) -> Result<SatState, pvt::Error> {
        OrbitSource::state(&*self.store.borrow(), sat, t, sel)
    }
    fn state_at_transmit(
        &self,
        sat: Sat,
        t_rx: Epoch,
        pseudorange_m: f64,
        sel: Selection,
    ) -> Result<SatState, pvt::Error> {
        OrbitSource::state_at_transmit(&*self.store.borrow(), sat, t_rx, pseudorange_m, sel)
    }
    fn glonass_channel(&self, sat: Sat) -> Option<i8> {
        OrbitSource::glonass_channel(&*self.store.borrow(), sat)
    }
    fn why_missing(&self, sat: Sat, t: Epoch) -> MissingReason {
        OrbitSource::why_missing(&*self.store.borrow(), sat, t)
    }
}

/// Data time between two prunings of the ephemerides ([`LiveOrbits::forget_before`]).
const PRUNE_EVERY_NS: i64 = 3600 * obs::time::NS_PER_S;

/// The longest validity of any ephemeris kept in the duplicate filter (ns): keys of records
/// whose reference time is further behind the stream are dropped with them.
const SEEN_WINDOW_NS: i64 = 24 * 3600 * obs::time::NS_PER_S;

impl LiveOrbits {
    /// Drops the ephemerides that can no longer serve at `t` or later (reference time more
    /// than their largest age, [`pvt::max_age_s`], behind `t`): a stream of days keeps memory
    /// flat (Galileo alone sends a new issue of data every 10 minutes). The stream only goes
    /// forward, so no later selection changes.
    fn forget_before(&self, t: Epoch) {
        let mut store = self.store.borrow_mut();
        let keep: Vec<obs::nav::Ephemeris> = store
            .satellites()
            .flat_map(|sat| store.ephemerides(sat).iter())
            .filter(|e| (t.ns_since(e.reference_time()) as f64) <= pvt::max_age_s(e) * 1e9)
            .cloned()
            .collect();
        let mut fresh = EphemerisStore::new();
        fresh.set_rule(store.rule());
        fresh.extend(&keep);
        *store = fresh;
    }
}

/// What the reader thread sends.
enum Msg {
    Event(Event, Instant),
    Note(String),
    End(Option<String>),
}

/// Shared between the threads for the summary.
#[derive(Default)]
struct Shared {
    report: DecodeReport,
    frames: FrameStats,
    connections: u64,
    reconnections: u64,
}

/// Latencies in 1 % bins from 1 µs to 1000 s: median and 99 % with flat memory.
struct Latency {
    bins: Vec<u64>,
    n: u64,
}

const LATENCY_MIN_S: f64 = 1e-6;
const LATENCY_STEP: f64 = 1.01;

impl Latency {
    fn new() -> Latency {
        let n = ((1e3 / LATENCY_MIN_S).ln() / LATENCY_STEP.ln()).ceil() as usize + 2;
        Latency {
            bins: vec![0; n],
            n: 0,
        }
    }
    fn add(&mut self, s: f64) {
        let i = if s <= LATENCY_MIN_S {
            0
        } else {
            ((s / LATENCY_MIN_S).ln() / LATENCY_STEP.ln()).ceil() as usize
        };
        let last = self.bins.len() - 1;
        self.bins[i.min(last)] += 1;
        self.n += 1;
    }
    /// The upper edge of the bin holding quantile `q` (s).
    fn quantile_s(&self, q: f64) -> Option<f64> {
        if self.n == 0 {
            return None;
        }
        let want = ((q * self.n as f64).ceil() as u64).max(1);
        let mut acc = 0;
        for (i, &c) in self.bins.iter().enumerate() {
            acc += c;
            if acc >= want {
                return Some(LATENCY_MIN_S * LATENCY_STEP.powi(i as i32));
            }
        }
        None
    }
}

/// A replayed file whose next epoch is this far (s of data) ahead of the pace starts a new
/// pace there instead of waiting.
const REPLAY_GAP_S: f64 = 60.0;

/// Ctrl-C seen.
static STOP: AtomicBool = AtomicBool::new(false);

/// The reader thread: connection, reconnection, pacing, decoding.
fn read_stream(
    source: Source,
    options: DecoderOptions,
    stall: Duration,
    replay_speed: Option<f64>,
    reconnect_max: Duration,
    max_reconnects: Option<u32>,
    tx: SyncSender<Msg>,
    shared: Arc<Mutex<Shared>>,
) {
    let shown = source.shown();
    let network = source.is_network();
    let mut reader: Option<RtcmReader<Box<dyn std::io::Read + Send>>> = None;
    let mut failures: u32 = 0;
    let mut wait = Duration::from_millis(500).min(reconnect_max);
    let mut pace: Option<(Epoch, Instant)> = None;
    let mut open_needed = true;
    let update = |r: &RtcmReader<Box<dyn std::io::Read + Send>>| {
        if let Ok(mut s) = shared.lock() {
            s.report = r.decoder().report().clone();
            s.frames = r.frame_stats();
        }
    };
    loop {
        if open_needed {
            match source.open(stall) {
                Ok(src) => {
                    open_needed = false;
                    failures = 0;
                    wait = Duration::from_millis(500).min(reconnect_max);
                    if let Ok(mut s) = shared.lock() {
                        s.connections += 1;
                        if s.connections > 1 {
                            s.reconnections += 1;
                        }
                    }
                    match reader.as_mut() {
                        Some(r) => r.replace_source(src),
                        None => {
                            let mut r = RtcmReader::new(src, options.clone());
                            r.set_reconnectable(network);
                            reader = Some(r);
                        }
                    }
                }
                Err(e) => {
                    if !network || e.downcast_ref::<crate::source::Refused>().is_some() {
                        let _ = tx.send(Msg::End(Some(format!("{e:#}"))));
                        return;
                    }
                    failures += 1;
                    if max_reconnects.is_some_and(|m| failures > m) {
                        // Give up: close the epoch being assembled and end.
                        if let Some(r) = reader.as_mut() {
                            r.finish();
                            while let Ok(Some((ev, at))) = r.next_event() {
                                if tx.send(Msg::Event(ev, at)).is_err() {
                                    return;
                                }
                            }
                            update(r);
                        }
                        let _ = tx.send(Msg::End(Some(format!(
                            "{shown}: gave up after {} failed connection attempt(s): {e:#}",
                            failures - 1
                        ))));
                        return;
                    }
                    let _ = tx.send(Msg::Note(format!(
                        "{shown}: {e:#}; retrying in {:.1} s",
                        wait.as_secs_f64()
                    )));
                    std::thread::sleep(wait);
                    wait = (wait * 2).min(reconnect_max);
                    continue;
                }
            }
        }
        let Some(r) = reader.as_mut() else { continue };
        // Read until the connection ends.
        let end: Option<String> = loop {
            match r.next_event() {
                Ok(Some((ev, mut at))) => {
                    if let (Event::Epoch(rec), Some(speed)) = (&ev, replay_speed) {
                        if let Some(t) = rec.time {
                            // A gap in the data (another capture appended) is not waited out.
                            if pace.is_some_and(|(t0, w0)| {
                                t.seconds_since(t0) - w0.elapsed().as_secs_f64() * speed
                                    > REPLAY_GAP_S
                            }) {
                                pace = None;
                            }
                            let (t0, w0) = *pace.get_or_insert((t, Instant::now()));
                            let due = w0
                                + Duration::from_secs_f64((t.seconds_since(t0) / speed).max(0.0));
                            let now = Instant::now();
                            if due > now {
                                std::thread::sleep(due - now);
                            }
                            // A replayed epoch's bytes are released now.
                            at = Instant::now();
                        }
                    }
                    let is_epoch = matches!(ev, Event::Epoch(_));
                    if tx.send(Msg::Event(ev, at)).is_err() {
                        return;
                    }
                    if is_epoch {
                        update(r);
                    }
                }
                Ok(None) => break None,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    break Some(format!("no data for {:.0} s", stall.as_secs_f64()));
                }
                Err(e) => break Some(e.to_string()),
            }
        };
        update(r);
        if !network {
            let _ = tx.send(Msg::End(end.map(|e| format!("{shown}: {e}"))));
            return;
        }
        let _ = tx.send(Msg::Note(format!(
            "{shown}: {}; reconnecting",
            end.unwrap_or_else(|| "connection closed".into())
        )));
        // Reopen on the next turn of the loop; the decoder (and a cut frame) carry over.
        open_needed = true;
    }
}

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
    let mut out: Box<dyn Write> = match &args.out {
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

    let orbits = LiveOrbits {
        store: RefCell::new(EphemerisStore::new()),
    };
    orbits
        .store
        .borrow_mut()
        .set_rule(pvt::EphemerisRule::Transmitted);
    let mut seen_eph: BTreeSet<(Sat, i64, u32, Option<obs::nav::NavMessage>)> = BTreeSet::new();
    let mut scan = Scan::default();
    let mut learner = obs::interval::IntervalLearner::new();
    let mut held: Vec<(ObsRecord, Instant)> = Vec::new();
    let mut station_id: Option<u16> = None;
    let mut engine = None;
    let mut meta: Option<RunMeta> = None;
    let mut header: Option<ObsHeader> = None;
    let mut epoch = ObsEpoch::default();
    let mut compact: Vec<Compact> = Vec::new();
    let mut latency = Latency::new();
    // Epochs held while the interval was learnt: their latency is the learning, not counted.
    let mut learning_epochs = 0u64;
    let mut t0: Option<Epoch> = None;
    let mut last_time: Option<Epoch> = None;
    let mut pruned: Option<Epoch> = None;
    let mut los: Option<LosMonitor> = None;
    let (mut dropped_values, mut out_of_order, mut stalls) = (0usize, 0u64, 0u64);
    let mut last_data = Instant::now();
    let mut stall_reported = false;
    let mut end_note: Option<String> = None;
    let source_name = source.shown();
    let interrupted;

    loop {
        let msg = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(m) => m,
            Err(RecvTimeoutError::Timeout) => {
                if STOP.load(Ordering::SeqCst) {
                    interrupted = true;
                    break;
                }
                if !stall_reported && last_data.elapsed() >= stall {
                    stall_reported = true;
                    stalls += 1;
                    eprintln!(
                        "pvt-app: {source_name}: stall: no data for {:.0} s",
                        last_data.elapsed().as_secs_f64()
                    );
                }
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => {
                interrupted = false;
                break;
            }
        };
        if STOP.load(Ordering::SeqCst) {
            interrupted = true;
            break;
        }
        let (event, at) = match msg {
            Msg::Event(e, at) => (e, at),
            Msg::Note(n) => {
                eprintln!("pvt-app: {n}");
                continue;
            }
            Msg::End(note) => {
                end_note = note;
                interrupted = false;
                break;
            }
        };
        last_data = Instant::now();
        stall_reported = false;
        let record = match event {
            Event::Ephemeris(e) => {
                if systems.contains(&e.sat().system)
                    && seen_eph.insert(crate::cmd::convert::ephemeris_key(&e))
                {
                    orbits.store.borrow_mut().extend([&e]);
                }
                continue;
            }
            Event::Epoch(r) => r,
            other => {
                if let Event::Station(s) = &other {
                    station_id.get_or_insert(s.station_id);
                }
                scan.take(&other, &mut learner);
                continue;
            }
        };
        if record.time.is_none() || record.time <= last_time {
            out_of_order += 1;
            continue;
        }
        last_time = record.time;
        if let Some(t) = record.time {
            if pruned.is_none_or(|p| t.ns_since(p) >= PRUNE_EVERY_NS) {
                pruned = Some(t);
                orbits.forget_before(t);
                let t_ns = t.gpst_ns();
                seen_eph.retain(|k| t_ns - k.1 <= SEEN_WINDOW_NS);
            }
        }
        if engine.is_none() {
            scan.take(&Event::Epoch(record.clone()), &mut learner);
            held.push((record, at));
            if !learner.is_settled() {
                continue;
            }
        } else {
            held.push((record, at));
        }
        if engine.is_none() {
            let (e, m, h) = start_engine(
                &run_args,
                &args,
                &mut scan,
                &learner,
                station_id,
                base_config.clone(),
                &orbits,
                &table,
                truth_rows.as_deref(),
                &source_name,
            )?;
            write_header(&mut out, &args.format, m.truth_ecef_m.is_some())?;
            los = los_monitor(&run_args, args.k_alarm, &m)?;
            engine = Some(e);
            meta = Some(m);
            header = Some(h);
        }
        let (Some(eng), Some(m), Some(h)) = (engine.as_mut(), meta.as_ref(), header.as_ref())
        else {
            continue;
        };
        let learning = held.len() > 1;
        for (rec, at) in held.drain(..) {
            dropped_values += fill_epoch(&rec, h, &mut epoch);
            let Some(result) = eng.process(&epoch) else {
                continue;
            };
            let mut sink = RowSink {
                out: &mut out,
                format: &args.format,
                limits,
                los: los.as_mut(),
                t0: &mut t0,
                compact: &mut compact,
            };
            sink.emit(result, m)?;
            if learning {
                learning_epochs += 1;
            } else {
                latency.add(at.elapsed().as_secs_f64());
            }
        }
    }
    // The end: epochs still held (a stream shorter than the learning) are computed now.
    if engine.is_none() && !held.is_empty() {
        let (mut e, m, h) = start_engine(
            &run_args,
            &args,
            &mut scan,
            &learner,
            station_id,
            base_config.clone(),
            &orbits,
            &table,
            truth_rows.as_deref(),
            &source_name,
        )?;
        write_header(&mut out, &args.format, m.truth_ecef_m.is_some())?;
        los = los_monitor(&run_args, args.k_alarm, &m)?;
        for (rec, at) in held.drain(..) {
            dropped_values += fill_epoch(&rec, &h, &mut epoch);
            let Some(result) = e.process(&epoch) else {
                continue;
            };
            let mut sink = RowSink {
                out: &mut out,
                format: &args.format,
                limits,
                los: los.as_mut(),
                t0: &mut t0,
                compact: &mut compact,
            };
            sink.emit(result, &m)?;
            let _ = at;
            learning_epochs += 1;
        }
        meta = Some(m);
    }
    out.flush().context("writing the rows")?;
    drop(out);
    let Some(meta) = meta else {
        if let Some(n) = end_note {
            bail!("{n}");
        }
        let s = shared.lock().map(|s| (s.report.clone(), s.frames)).ok();
        let detail = s
            .map(|(r, f)| report_lines(&r, &f).join("; "))
            .unwrap_or_default();
        bail!("{source_name}: no observation epoch could be decoded ({detail})");
    };
    if let Some(n) = &end_note {
        eprintln!("pvt-app: {n}");
    }
    for n in &meta.notes {
        eprintln!("pvt-app: {n}");
    }
    let mut s = summary(&compact, &meta);
    if interrupted {
        s.insert_str(0, "interrupted (Ctrl-C)\n");
    }
    match (latency.quantile_s(0.5), latency.quantile_s(0.99)) {
        (Some(a), Some(b)) => s.push_str(&format!(
            "latency (last byte of an epoch to its line): median {:.3} ms, 99 % {:.3} ms ({} \
             epochs; the first {learning_epochs}, held while the interval was learnt, not \
             counted)\n",
            a * 1e3,
            b * 1e3,
            latency.n
        )),
        _ => s.push_str(&format!(
            "latency n/a (no epoch after the first {learning_epochs}, held while the interval \
             was learnt)\n"
        )),
    }
    if let Ok(sh) = shared.lock() {
        s.push_str(&format!(
            "connections {}, reconnections {}, stalls {stalls}\n",
            sh.connections.max(1),
            sh.reconnections
        ));
        for l in report_lines(&sh.report, &sh.frames) {
            s.push_str(&l);
            s.push('\n');
        }
    }
    if out_of_order > 0 {
        s.push_str(&format!(
            "{out_of_order} epoch(s) not after the previous one dropped\n"
        ));
    }
    if dropped_values > 0 {
        s.push_str(&format!(
            "{dropped_values} value(s) of signals that appeared after the header was fixed were dropped\n"
        ));
    }
    eprint!("{s}");
    Ok(())
}

/// The integrity columns `live` adds after `solve`'s (docs/realtime.md).
const ALARM_COLUMNS: &str = "fault_detected,test_statistic,test_threshold,hpl_exceeds_hal,\
                             vpl_exceeds_val,los_monitored,los_alarms,max_abs_normalised";

fn write_header(out: &mut Box<dyn Write>, format: &str, with_truth: bool) -> anyhow::Result<()> {
    if format == "csv" {
        let h = csv_header(with_truth);
        let line = format!("{},{ALARM_COLUMNS}\n", h.trim_end());
        out.write_all(line.as_bytes()).context("writing the rows")?;
        out.flush().context("writing the rows")?;
    }
    Ok(())
}

/// The alarms of one epoch: the residual test of the position solution (fault detected: a
/// satellite excluded, or a fault not excluded), the protection levels against the alert
/// limits, and, at a known position, `monitor`'s range-domain test of every line of sight.
#[derive(Debug, Default, PartialEq)]
struct Alarms {
    fault_detected: Option<bool>,
    test_statistic: Option<f64>,
    test_threshold: Option<f64>,
    hpl_exceeds_hal: Option<bool>,
    vpl_exceeds_val: Option<bool>,
    los_monitored: Option<usize>,
    los_alarms: Vec<Sat>,
    max_abs_normalised: Option<f64>,
}

impl Alarms {
    fn of(row: &Row, (hal_m, val_m): (f64, f64), los: Option<&mut LosMonitor>) -> Alarms {
        let r = &row.result;
        let not_excluded = matches!(
            r.status,
            pvt::engine::EpochStatus::Failed(pvt::SolveError::FaultNotExcluded { .. })
        );
        let mut a = Alarms::default();
        match &r.solution {
            Some(sol) => {
                a.fault_detected = Some(sol.excluded.is_some() || not_excluded);
                a.test_statistic = Some(sol.test.statistic).filter(|v| v.is_finite());
                a.test_threshold = sol.test.threshold.filter(|v| v.is_finite());
                a.hpl_exceeds_hal = Some(sol.hpl_m > hal_m);
                a.vpl_exceeds_val = Some(sol.vpl_m > val_m);
            }
            None => a.fault_detected = not_excluded.then_some(true),
        }
        if let Some(m) = los {
            let residuals = m.epoch(row);
            a.los_monitored = Some(residuals.len());
            a.los_alarms = residuals
                .iter()
                .filter(|x| x.alarm)
                .map(|x| x.sat)
                .collect();
            a.max_abs_normalised = residuals
                .iter()
                .map(|x| x.normalised().abs())
                .filter(|v| v.is_finite())
                .reduce(f64::max);
        }
        a
    }

    /// The CSV fields (no leading comma); satellites separated by `;`.
    fn csv(&self) -> String {
        let b = |v: Option<bool>| v.map_or(String::new(), |v| u8::from(v).to_string());
        let f = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.3}"));
        format!(
            "{},{},{},{},{},{},{},{}",
            b(self.fault_detected),
            f(self.test_statistic),
            f(self.test_threshold),
            b(self.hpl_exceeds_hal),
            b(self.vpl_exceeds_val),
            self.los_monitored.map_or(String::new(), |n| n.to_string()),
            self.sats(),
            f(self.max_abs_normalised)
        )
    }

    fn sats(&self) -> String {
        self.los_alarms
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(";")
    }

    /// The JSON members (the satellites as an array; the flags as booleans).
    fn json(&self, obj: &mut serde_json::Map<String, serde_json::Value>) {
        use serde_json::Value;
        let num = |v: Option<f64>| {
            v.and_then(serde_json::Number::from_f64)
                .map_or(Value::Null, Value::Number)
        };
        let flag = |v: Option<bool>| v.map_or(Value::Null, Value::Bool);
        obj.insert("fault_detected".into(), flag(self.fault_detected));
        obj.insert("test_statistic".into(), num(self.test_statistic));
        obj.insert("test_threshold".into(), num(self.test_threshold));
        obj.insert("hpl_exceeds_hal".into(), flag(self.hpl_exceeds_hal));
        obj.insert("vpl_exceeds_val".into(), flag(self.vpl_exceeds_val));
        obj.insert(
            "los_monitored".into(),
            self.los_monitored
                .map_or(Value::Null, |n| Value::from(n as u64)),
        );
        obj.insert(
            "los_alarms".into(),
            Value::Array(
                self.los_alarms
                    .iter()
                    .map(|s| Value::String(s.to_string()))
                    .collect(),
            ),
        );
        obj.insert("max_abs_normalised".into(), num(self.max_abs_normalised));
    }
}

/// Where an engine result goes: its row (with its alarms) out, its compact record kept for
/// the summary.
struct RowSink<'a> {
    out: &'a mut Box<dyn Write>,
    format: &'a str,
    limits: (f64, f64),
    los: Option<&'a mut LosMonitor>,
    t0: &'a mut Option<Epoch>,
    compact: &'a mut Vec<Compact>,
}

impl RowSink<'_> {
    fn emit(&mut self, result: pvt::engine::EpochResult, m: &RunMeta) -> anyhow::Result<()> {
        let error_enu_m = match (m.truth_ecef_m, &result.solution) {
            (Some(t), Some(s)) => Some(crate::run::enu_error(t, s.pos_ecef_m)),
            _ => None,
        };
        let row = Row {
            result,
            error_enu_m,
        };
        let alarms = Alarms::of(&row, self.limits, self.los.as_deref_mut());
        write_row(
            self.out,
            self.format,
            &row,
            m.truth_ecef_m.is_some(),
            &alarms,
        )?;
        let t0 = *self.t0.get_or_insert(row.result.time);
        self.compact.push(Compact::of(&row, t0));
        Ok(())
    }
}

fn write_row(
    out: &mut Box<dyn Write>,
    format: &str,
    row: &Row,
    with_truth: bool,
    alarms: &Alarms,
) -> anyhow::Result<()> {
    let line = if format == "json" {
        let mut obj: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(&json_line(row, with_truth)?).context("a row")?;
        alarms.json(&mut obj);
        let mut s = serde_json::to_string(&obj).context("serialising a row")?;
        s.push('\n');
        s
    } else {
        let l = csv_line(row, with_truth);
        format!("{},{}\n", l.trim_end(), alarms.csv())
    };
    out.write_all(line.as_bytes()).context("writing the rows")?;
    // As soon as complete: one flush per epoch.
    out.flush().context("writing the rows")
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

/// The header from what the first epochs and messages gave, and the engine on it.
#[allow(clippy::too_many_arguments)]
fn start_engine<'a>(
    run_args: &RunArgs,
    args: &Args,
    scan: &mut Scan,
    learner: &obs::interval::IntervalLearner,
    station_id: Option<u16>,
    mut config: pvt::engine::EngineConfig,
    orbits: &'a LiveOrbits,
    table: &stochastic::CalibrationTable,
    truth_rows: Option<&[crate::truth::StationRow]>,
    source_name: &str,
) -> anyhow::Result<(pvt::engine::Engine<'a>, RunMeta, ObsHeader)> {
    scan.info.marker_name = args
        .marker
        .clone()
        .unwrap_or_else(|| format!("RTCM{:04}", station_id.unwrap_or(0)));
    let interval_ns = learner.interval_ns();
    scan.info.interval_s = interval_ns.map(|ns| ns as f64 * 1e-9);
    let signals: &SignalSet = &scan.signals;
    let header = rinex_header(signals, &scan.info);
    let truth_ecef_m = resolve_truth(run_args, &header, truth_rows)?;
    let interval = obs::interval::nominal_interval(None, interval_ns);
    config.interval_s = interval.interval_s;
    let mut notes = Vec::new();
    let label = std::path::PathBuf::from(source_name);
    let (engine, signals) = build_engine(
        run_args, &label, &header, config, orbits, table, None, &mut notes,
    )?;
    for (sys, l) in &signals {
        eprintln!("pvt-app: {sys}: {} {l}", run_args.combination);
    }
    let meta = RunMeta {
        header: header.clone(),
        truth_ecef_m,
        signals,
        skipped: 0,
        notes,
        interval_s: interval.interval_s,
    };
    Ok((engine, meta, header))
}
