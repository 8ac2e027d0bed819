//! The reader thread of `live`: connection, reconnection, pacing, decoding; and the latency
//! histogram of the rows.

use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use obs::Epoch;
use rtcm::{DecodeReport, DecoderOptions, Event, FrameStats, RtcmReader};

use crate::source::Source;

/// What the reader thread sends.
pub enum Msg {
    /// A decoded event and when its last byte arrived.
    Event(Event, Instant),
    /// A note to show (a reconnection).
    Note(String),
    /// The end of the stream, with why when not a clean end.
    End(Option<String>),
}

/// Shared between the threads for the summary.
#[derive(Default)]
pub struct Shared {
    /// The decoder's report.
    pub report: DecodeReport,
    /// The framing statistics.
    pub frames: FrameStats,
    /// Connections made.
    pub connections: u64,
    /// Of which reconnections.
    pub reconnections: u64,
}

/// Latencies in 1 % bins from 1 µs to 1000 s: median and 99 % with flat memory.
pub struct Latency {
    bins: Vec<u64>,
    /// Latencies counted.
    pub n: u64,
}

const LATENCY_MIN_S: f64 = 1e-6;
const LATENCY_STEP: f64 = 1.01;

impl Latency {
    /// No latency yet.
    pub fn new() -> Latency {
        let n = ((1e3 / LATENCY_MIN_S).ln() / LATENCY_STEP.ln()).ceil() as usize + 2;
        Latency {
            bins: vec![0; n],
            n: 0,
        }
    }
    /// Counts a latency `s` (s).
    pub fn add(&mut self, s: f64) {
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
    pub fn quantile_s(&self, q: f64) -> Option<f64> {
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

/// The reader thread: connection, reconnection, pacing, decoding.
pub fn read_stream(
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
