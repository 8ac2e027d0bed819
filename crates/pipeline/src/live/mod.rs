//! The engine loop of `pvt-app live`: positions and protection levels from an RTCM 3 stream,
//! one row per epoch as soon as its last message is in.
//!
//! A reader thread ([`read_stream`]) owns the connection: it decodes ([`rtcm::RtcmReader`]),
//! paces a replayed file, reconnects a network source with back-off (the decoder and a cut
//! frame carry over, so a caster that goes on where it stopped loses nothing), and hands the
//! events over a bounded channel. [`run_engine`] runs the engine of `solve`
//! ([`crate::run::build_engine`], smoothing, propagator and calibration table alike) on the
//! ephemerides received so far (rule `transmitted`), hands each row to the caller, reports a
//! stall without data, and on the end of the source or a stop returns the run's summary with
//! the latency (last byte of an epoch → its row handed over).
//!
//! The engine needs a header: the first epochs (until the interval is learnt, 33 at most, as
//! `solve` learns it) are held, then the header is built from their signals and the station
//! messages so far, and they are computed at once; signals that appear later have no column
//! (counted in the summary).

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::bail;
use obs::{Constellation, Epoch, ObsEpoch, ObsHeader, Sat};
use pvt::engine::OrbitSource;
use pvt::EphemerisStore;
use pvt::{MissingReason, SatState, Selection};
use rtcm::rinex::{fill_epoch, header as rinex_header, SignalSet};
use rtcm::{Event, ObsRecord};

mod command;
mod reader;

pub use crate::run::EngineArgs;
pub use command::*;
pub use reader::*;

use crate::rtcm_input::{report_lines, Scan};
use crate::run::{build_engine, resolve_truth, Row, RunArgs, RunMeta};
use crate::summary::{Compact, RunSummary};

/// The broadcast ephemerides received so far: the engine reads them, the stream adds to them
/// between epochs.
pub struct LiveOrbits {
    /// The store the engine reads.
    pub store: RefCell<EphemerisStore>,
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
    pub fn forget_before(&self, t: Epoch) {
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

/// What the engine loop needs besides the stream.
pub struct LiveSetup<'a> {
    /// The `solve` options of the run ([`EngineArgs::run_args`]).
    pub run_args: &'a RunArgs,
    /// `MARKER NAME` of the station (default `RTCMnnnn`).
    pub marker: Option<String>,
    /// The engine configuration, checked before anything is read.
    pub base_config: pvt::engine::EngineConfig,
    /// The calibration table.
    pub table: &'a stochastic::CalibrationTable,
    /// The station truth table (`--truth-csv`).
    pub truth_rows: Option<&'a [crate::truth::StationRow]>,
    /// The source as shown in messages.
    pub source_name: String,
    /// Constellations used.
    pub systems: Vec<Constellation>,
    /// A stall is reported after this long without data.
    pub stall: Duration,
}

/// What the caller does with the run as it goes.
pub trait LiveHooks {
    /// A note to show (a stall, a reconnection, the signals chosen).
    fn note(&mut self, text: &str);
    /// The engine starts: the run's metadata is known (before its first row).
    fn started(&mut self, meta: &RunMeta) -> anyhow::Result<()>;
    /// One row (with the run's metadata).
    fn row(&mut self, row: &Row, meta: &RunMeta) -> anyhow::Result<()>;
    /// Whether to stop now (Ctrl-C).
    fn stop(&self) -> bool;
}

/// What a live run leaves.
pub struct LiveOutcome {
    /// The run's metadata.
    pub meta: RunMeta,
    /// One record an epoch.
    pub compact: Vec<Compact>,
    /// Stopped by the caller.
    pub interrupted: bool,
    /// Why the source ended, when not cleanly.
    pub end_note: Option<String>,
    /// Latency from the last byte of an epoch to its row.
    pub latency: Latency,
    /// Epochs held while the interval was learnt (their latency not counted).
    pub learning_epochs: u64,
    /// Epochs not after the previous one, dropped.
    pub out_of_order: u64,
    /// Values of signals that appeared after the header was fixed, dropped.
    pub dropped_values: usize,
    /// Stalls reported.
    pub stalls: u64,
}

impl LiveOutcome {
    /// `solve`'s summary, then the latency, connections, decoding and drops.
    pub fn text(&self, shared: &Mutex<Shared>) -> String {
        let mut s = RunSummary::of(&self.compact, &self.meta).text();
        if self.interrupted {
            s.insert_str(0, "interrupted (Ctrl-C)\n");
        }
        let (learning_epochs, latency) = (self.learning_epochs, &self.latency);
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
                "connections {}, reconnections {}, stalls {}\n",
                sh.connections.max(1),
                sh.reconnections,
                self.stalls
            ));
            for l in report_lines(&sh.report, &sh.frames) {
                s.push_str(&l);
                s.push('\n');
            }
        }
        if self.out_of_order > 0 {
            s.push_str(&format!(
                "{} epoch(s) not after the previous one dropped\n",
                self.out_of_order
            ));
        }
        if self.dropped_values > 0 {
            s.push_str(&format!(
                "{} value(s) of signals that appeared after the header was fixed were dropped\n",
                self.dropped_values
            ));
        }
        s
    }
}

/// The engine, its metadata and header once started.
type Started<'a> = (pvt::engine::Engine<'a>, RunMeta, ObsHeader);

/// Runs the engine on the events of `rx` until the source ends or `hooks` says stop.
pub fn run_engine(
    setup: &LiveSetup<'_>,
    rx: &Receiver<Msg>,
    shared: &Mutex<Shared>,
    hooks: &mut dyn LiveHooks,
) -> anyhow::Result<LiveOutcome> {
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
    let mut started: Option<Started<'_>> = None;
    let mut epoch = ObsEpoch::default();
    let mut compact: Vec<Compact> = Vec::new();
    let mut latency = Latency::new();
    // Epochs held while the interval was learnt: their latency is the learning, not counted.
    let mut learning_epochs = 0u64;
    let mut t0: Option<Epoch> = None;
    let mut last_time: Option<Epoch> = None;
    let mut pruned: Option<Epoch> = None;
    let (mut dropped_values, mut out_of_order, mut stalls) = (0usize, 0u64, 0u64);
    let mut last_data = Instant::now();
    let mut stall_reported = false;
    let mut end_note: Option<String> = None;
    let source_name = &setup.source_name;
    let interrupted;
    let mut emit = |result: pvt::engine::EpochResult,
                    m: &RunMeta,
                    hooks: &mut dyn LiveHooks,
                    compact: &mut Vec<Compact>|
     -> anyhow::Result<()> {
        let error_enu_m = match (m.truth_ecef_m, &result.solution) {
            (Some(t), Some(s)) => Some(crate::run::enu_error(t, s.pos_ecef_m)),
            _ => None,
        };
        let row = Row {
            result,
            error_enu_m,
        };
        hooks.row(&row, m)?;
        let t0 = *t0.get_or_insert(row.result.time);
        compact.push(Compact::of(&row, t0));
        Ok(())
    };

    loop {
        let msg = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(m) => m,
            Err(RecvTimeoutError::Timeout) => {
                if hooks.stop() {
                    interrupted = true;
                    break;
                }
                if !stall_reported && last_data.elapsed() >= setup.stall {
                    stall_reported = true;
                    stalls += 1;
                    hooks.note(&format!(
                        "{source_name}: stall: no data for {:.0} s",
                        last_data.elapsed().as_secs_f64()
                    ));
                }
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => {
                interrupted = false;
                break;
            }
        };
        if hooks.stop() {
            interrupted = true;
            break;
        }
        let (event, at) = match msg {
            Msg::Event(e, at) => (e, at),
            Msg::Note(n) => {
                hooks.note(&n);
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
                if setup.systems.contains(&e.sat().system)
                    && seen_eph.insert(crate::convert::ephemeris_key(&e))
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
        if started.is_none() {
            scan.take(&Event::Epoch(record.clone()), &mut learner);
            held.push((record, at));
            if !learner.is_settled() {
                continue;
            }
        } else {
            held.push((record, at));
        }
        if started.is_none() {
            let mut note = |t: &str| hooks.note(t);
            let s = start_engine(setup, &mut scan, &learner, station_id, &orbits, &mut note)?;
            hooks.started(&s.1)?;
            started = Some(s);
        }
        let Some((eng, m, h)) = started.as_mut() else {
            continue;
        };
        let learning = held.len() > 1;
        for (rec, at) in held.drain(..) {
            dropped_values += fill_epoch(&rec, h, &mut epoch);
            let Some(result) = eng.process(&epoch) else {
                continue;
            };
            emit(result, m, hooks, &mut compact)?;
            if learning {
                learning_epochs += 1;
            } else {
                latency.add(at.elapsed().as_secs_f64());
            }
        }
    }
    // The end: epochs still held (a stream shorter than the learning) are computed now.
    if started.is_none() && !held.is_empty() {
        let mut note = |t: &str| hooks.note(t);
        let (mut e, m, h) =
            start_engine(setup, &mut scan, &learner, station_id, &orbits, &mut note)?;
        hooks.started(&m)?;
        for (rec, _) in held.drain(..) {
            dropped_values += fill_epoch(&rec, &h, &mut epoch);
            let Some(result) = e.process(&epoch) else {
                continue;
            };
            emit(result, &m, hooks, &mut compact)?;
            learning_epochs += 1;
        }
        started = Some((e, m, h));
    }
    let Some((_, meta, _)) = started else {
        if let Some(n) = end_note {
            bail!("{n}");
        }
        let s = shared.lock().map(|s| (s.report.clone(), s.frames)).ok();
        let detail = s
            .map(|(r, f)| report_lines(&r, &f).join("; "))
            .unwrap_or_default();
        bail!("{source_name}: no observation epoch could be decoded ({detail})");
    };
    Ok(LiveOutcome {
        meta,
        compact,
        interrupted,
        end_note,
        latency,
        learning_epochs,
        out_of_order,
        dropped_values,
        stalls,
    })
}

/// The header from what the first epochs and messages gave, and the engine on it.
fn start_engine<'a>(
    setup: &LiveSetup<'_>,
    scan: &mut Scan,
    learner: &obs::interval::IntervalLearner,
    station_id: Option<u16>,
    orbits: &'a LiveOrbits,
    notes_out: &mut dyn FnMut(&str),
) -> anyhow::Result<(pvt::engine::Engine<'a>, RunMeta, ObsHeader)> {
    let run_args = setup.run_args;
    let mut config = setup.base_config.clone();
    scan.info.marker_name = setup
        .marker
        .clone()
        .unwrap_or_else(|| format!("RTCM{:04}", station_id.unwrap_or(0)));
    let interval_ns = learner.interval_ns();
    scan.info.interval_s = interval_ns.map(|ns| ns as f64 * 1e-9);
    let signals: &SignalSet = &scan.signals;
    let header = rinex_header(signals, &scan.info);
    let truth_ecef_m = resolve_truth(run_args, &header, setup.truth_rows)?;
    let interval = obs::interval::nominal_interval(None, interval_ns);
    config.interval_s = interval.interval_s;
    let mut notes = Vec::new();
    let label = std::path::PathBuf::from(setup.source_name.as_str());
    let (engine, signals) = build_engine(
        run_args,
        &label,
        &header,
        config,
        orbits,
        setup.table,
        None,
        &mut notes,
    )?;
    for (sys, l) in &signals {
        notes_out(&format!("{sys}: {} {l}", run_args.combination));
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
