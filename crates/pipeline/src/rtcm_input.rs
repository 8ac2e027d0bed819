//! What `convert` and `live` share about RTCM 3 input: the `--date` option, the header of the
//! decoded epochs, and the report of what the decoder met.

use std::collections::BTreeMap;

use anyhow::bail;
use obs::{Epoch, TimeSystem};
use rtcm::rinex::{HeaderInfo, SignalSet};
use rtcm::{DecodeReport, Event, FrameStats, StationEquipment};

/// Parses `--date`: `YYYY-MM-DD` or `YYYY-MM-DDTHH:MM:SS` (GPST), an instant within half a week
/// (GLONASS: half a day) of the stream.
pub fn parse_date(text: &str) -> anyhow::Result<Epoch> {
    let full = if text.len() == 10 {
        format!("{text}T12:00:00")
    } else {
        text.to_string()
    };
    match Epoch::parse_iso8601(&full, TimeSystem::Gpst) {
        Some(e) => Ok(e),
        None => bail!("--date {text}: not a date (valid: YYYY-MM-DD or YYYY-MM-DDTHH:MM:SS)"),
    }
}

/// Keeps the richest equipment description seen (1033 over 1008 over 1007).
pub fn merge_equipment(into: &mut Option<StationEquipment>, e: StationEquipment) {
    match into {
        Some(have) => {
            for (dst, src) in [
                (&mut have.antenna_type, e.antenna_type),
                (&mut have.antenna_serial, e.antenna_serial),
                (&mut have.receiver_type, e.receiver_type),
                (&mut have.receiver_firmware, e.receiver_firmware),
                (&mut have.receiver_serial, e.receiver_serial),
            ] {
                if dst.trim().is_empty() && !src.trim().is_empty() {
                    *dst = src;
                }
            }
        }
        None => *into = Some(e),
    }
}

/// What a pass over a capture learns for the header.
#[derive(Debug, Default)]
pub struct Scan {
    /// Signals seen.
    pub signals: SignalSet,
    /// Header fields.
    pub info: HeaderInfo,
    /// Epochs decoded.
    pub epochs: u64,
}

impl Scan {
    /// Takes one event into the header fields.
    pub fn take(&mut self, event: &Event, learner: &mut obs::interval::IntervalLearner) {
        match event {
            Event::Epoch(r) => {
                self.signals.add(r);
                self.epochs += 1;
                if let Some(t) = r.time {
                    learner.push(t);
                    if self.info.first.is_none() {
                        self.info.first = Some(t);
                    }
                    if self.info.last.is_none_or(|l| t > l) {
                        self.info.last = Some(t);
                    }
                }
            }
            Event::Station(s) => {
                if self.info.station.is_none() {
                    self.info.station = Some(s.clone());
                }
            }
            Event::Equipment(e) => merge_equipment(&mut self.info.equipment, e.clone()),
            _ => {}
        }
    }
}

/// The decoder's report as lines for the user (only what is not zero).
pub fn report_lines(report: &DecodeReport, frames: &FrameStats) -> Vec<String> {
    let mut out = Vec::new();
    let list = |m: &BTreeMap<u16, u64>| {
        m.iter()
            .map(|(t, n)| format!("{t}×{n}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    out.push(format!(
        "frames {} ({} bytes), CRC errors {}, bytes outside frames {}",
        frames.frames, frames.bytes, frames.crc_errors, frames.skipped_bytes
    ));
    out.push(format!("decoded: {}", list(&report.decoded)));
    if !report.ignored.is_empty() {
        out.push(format!(
            "not decoded (message types): {}",
            list(&report.ignored)
        ));
    }
    if !report.failed.is_empty() {
        out.push(format!(
            "failed: {} ({})",
            list(&report.failed),
            report.failures.join("; ")
        ));
    }
    if report.undated > 0 {
        out.push(format!(
            "{} message(s) before any date was known were dropped (give --date YYYY-MM-DD)",
            report.undated
        ));
    }
    if report.beidou_gpst_tagged > 0 {
        out.push(format!(
            "BeiDou time tags are GPS time, not BDT (a pre-standard stream): {} BeiDou MSM \
             message(s) dropped, not shifted",
            report.beidou_gpst_tagged
        ));
    }
    if report.incomplete_epochs > 0 {
        out.push(format!(
            "{} epoch(s) closed without their last MSM message (lost packets)",
            report.incomplete_epochs
        ));
    }
    if report.late_messages > 0 {
        out.push(format!(
            "{} MSM message(s) older than the epoch being assembled were dropped",
            report.late_messages
        ));
    }
    if report.unknown_signals > 0 {
        out.push(format!(
            "{} cell(s) of reserved MSM signal ids were dropped",
            report.unknown_signals
        ));
    }
    out
}
