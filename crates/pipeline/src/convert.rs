//! `convert`'s two passes, without the printing: an RTCM 3 capture to RINEX 3.05 observation
//! and navigation files ([`rtcm_to_rinex`], as RTKLIB's convbin), and a RINEX observation file
//! with its navigation files to the RTCM 3 stream a reference receiver would send
//! ([`rinex_to_rtcm`]).
//!
//! RTCM to RINEX: the first pass learns the signals (the header's codes), the station, the
//! GLONASS channels, the interval and the date; the second writes, epoch by epoch (memory flat
//! in file length). Ephemerides repeated by the stream are written once.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufReader, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::nav::writer::{NavWriter, NavWriterConfig};
use obs::nav::Ephemeris;
use obs::{ObsEpoch, ObsWriter};
use rtcm::rinex::{fill_epoch, header};
use rtcm::{DecoderOptions, Event, RtcmReader};

use crate::output::AtomicFile;
use crate::rtcm_input::{report_lines, Scan};

mod args;
pub use args::*;

/// The key under which a repeated ephemeris is the same record: satellite, toe, issue of data
/// and message (a Galileo I/NAV and F/NAV record of one toe and IODnav differ in their clocks).
pub fn ephemeris_key(e: &Ephemeris) -> (obs::Sat, i64, u32, Option<obs::nav::NavMessage>) {
    match e {
        Ephemeris::Kepler(k) => (k.sat, k.toe.gpst_ns(), k.iode, Some(k.message)),
        Ephemeris::Glonass(g) => (g.sat, g.toc.gpst_ns(), 0, None),
    }
}

type Scanned<R> = (
    RtcmReader<R>,
    Scan,
    obs::interval::IntervalLearner,
    Option<u16>,
);

/// Pass 1: what the header needs.
fn scan_file<R: std::io::Read>(source: R, options: &DecoderOptions) -> anyhow::Result<Scanned<R>> {
    let mut reader = RtcmReader::new(source, options.clone());
    let mut scan = Scan::default();
    let mut learner = obs::interval::IntervalLearner::new();
    let mut station_id = None;
    while let Some((event, _)) = reader.next_event()? {
        if let Event::Station(s) = &event {
            station_id.get_or_insert(s.station_id);
        }
        scan.take(&event, &mut learner);
    }
    Ok((reader, scan, learner, station_id))
}

/// What [`rtcm_to_rinex`] wrote.
pub struct RinexWritten {
    /// The observation file.
    pub obs_path: PathBuf,
    /// The navigation file.
    pub nav_path: PathBuf,
    /// Epochs written.
    pub epochs: u64,
    /// Ephemerides written (each once).
    pub ephemerides: u64,
    /// First and last epoch of the capture.
    pub first: obs::Epoch,
    /// Last epoch of the capture.
    pub last: obs::Epoch,
    /// The decoder's report (one line a fact).
    pub report: Vec<String>,
    /// Values without a column, dropped.
    pub dropped: usize,
    /// Ephemerides RINEX 3.05 cannot hold.
    pub refused: u64,
}

/// An RTCM 3 capture `path` as `STEM_MO.rnx` and `STEM_MN.rnx` in `out_dir`; `date` dates a
/// capture without a 1013 nor a Galileo/BeiDou ephemeris, `marker` names the station
/// (default `RTCMnnnn`).
pub fn rtcm_to_rinex(
    path: &Path,
    out_dir: &Path,
    date: Option<obs::Epoch>,
    marker: Option<&str>,
) -> anyhow::Result<RinexWritten> {
    crate::output::protect([path]);
    let open = || -> anyhow::Result<BufReader<std::fs::File>> {
        let f = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
        Ok(BufReader::with_capacity(1 << 16, f))
    };
    if path.is_dir() {
        bail!(
            "reading {}: is a directory (an RTCM 3 capture is a file)",
            path.display()
        );
    }
    // Pass 1: the header.
    let mut options = DecoderOptions::default();
    options.date = date;
    options.hold_epochs = true;
    let (mut reader, mut scan, mut learner, mut station_id) =
        scan_file(open()?, &options).with_context(|| format!("reading {}", path.display()))?;
    if date.is_none() && reader.decoder().report().undated > 0 {
        // Dated late (a 1013 or a complete-week ephemeris after the first epochs): once more,
        // from the date found, so that the header has every epoch's signals.
        if let Some(first) = scan.info.first {
            options.date = Some(first);
            (reader, scan, learner, station_id) = scan_file(open()?, &options)
                .with_context(|| format!("reading {}", path.display()))?;
        }
    }
    let Some(first) = scan.info.first else {
        let mut lines = report_lines(reader.decoder().report(), &reader.frame_stats());
        lines.truncate(3);
        bail!(
            "reading {}: no observation epoch could be decoded ({})",
            path.display(),
            lines.join("; ")
        );
    };
    // Pass 2 dates the messages before the first date the stream gave, and knows every
    // GLONASS channel from the start.
    options.date = Some(date.unwrap_or(first));
    options.glonass_channels = reader.decoder().glonass_channels().clone();
    scan.info.glonass_channels = options.glonass_channels.clone();
    scan.info.interval_s = learner.interval_ns().map(|ns| ns as f64 * 1e-9);
    scan.info.marker_name = marker
        .map(str::to_string)
        .unwrap_or_else(|| format!("RTCM{:04}", station_id.unwrap_or(0)));
    scan.info.program = [
        format!("pvt-app {}", env!("CARGO_PKG_VERSION")),
        String::new(),
        String::new(),
    ];
    scan.info.comments = vec![format!(
        "converted from RTCM 3: {}",
        path.file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned())
    )];
    let obs_header = header(&scan.signals, &scan.info);

    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("creating --out {}", out_dir.display()))?;
    let stem = path
        .file_name()
        .map_or("rtcm".to_string(), |n| n.to_string_lossy().into_owned());
    let stem = stem
        .rsplit_once('.')
        .map_or(stem.as_str(), |(a, _)| a)
        .to_string();
    let obs_path = out_dir.join(format!("{stem}_MO.rnx"));
    let nav_path = out_dir.join(format!("{stem}_MN.rnx"));
    let obs_file = AtomicFile::create(&obs_path)?;
    let nav_file = AtomicFile::create(&nav_path)?;
    let mut obs_out = ObsWriter::new(obs_file, &obs_header)
        .with_context(|| format!("writing {}", obs_path.display()))?;
    let mut config = NavWriterConfig::default();
    config.program = scan.info.program.clone();
    config.comments = scan.info.comments.clone();
    let mut nav_out = NavWriter::new(nav_file, &config)
        .with_context(|| format!("writing {}", nav_path.display()))?;

    // Pass 2: the records.
    let mut reader = RtcmReader::new(open()?, options);
    let mut epoch = ObsEpoch::default();
    let mut seen: BTreeSet<(obs::Sat, i64, u32, Option<obs::nav::NavMessage>)> = BTreeSet::new();
    let (mut epochs, mut ephemerides, mut dropped, mut refused) = (0u64, 0u64, 0usize, 0u64);
    let mut last: Option<obs::Epoch> = None;
    while let Some((event, _)) = reader
        .next_event()
        .with_context(|| format!("reading {}", path.display()))?
    {
        match event {
            Event::Epoch(r) => {
                if r.time.is_none() || r.time <= last {
                    continue;
                }
                last = r.time;
                dropped += fill_epoch(&r, &obs_header, &mut epoch);
                if epoch.is_empty() {
                    continue;
                }
                obs_out
                    .write_epoch(&epoch)
                    .with_context(|| format!("writing {}", obs_path.display()))?;
                epochs += 1;
            }
            Event::Ephemeris(e) => {
                if seen.insert(ephemeris_key(&e)) {
                    match nav_out.write_ephemeris(&e) {
                        Ok(()) => ephemerides += 1,
                        Err(_) => refused += 1,
                    }
                }
            }
            _ => {}
        }
    }
    let mut obs_file = obs_out
        .finish()
        .with_context(|| format!("writing {}", obs_path.display()))?;
    obs_file.flush()?;
    obs_file.commit()?;
    let nav_file = nav_out
        .finish()
        .with_context(|| format!("writing {}", nav_path.display()))?;
    nav_file.commit()?;
    Ok(RinexWritten {
        obs_path,
        nav_path,
        epochs,
        ephemerides,
        first,
        last: scan.info.last.unwrap_or(first),
        report: report_lines(reader.decoder().report(), &reader.frame_stats()),
        dropped,
        refused,
    })
}

/// What [`rinex_to_rtcm`] wrote.
pub struct RtcmWritten {
    /// The stream file.
    pub out_path: PathBuf,
    /// Epochs sent.
    pub epochs: u64,
    /// Ephemerides sent.
    pub ephemerides: u64,
    /// Bytes written.
    pub bytes: u64,
    /// First epoch.
    pub first: obs::Epoch,
    /// Last epoch.
    pub last: obs::Epoch,
    /// The encoder's report.
    pub report: rtcm::encode::EncodeReport,
    /// Ephemerides without an RTCM message (NavIC).
    pub refused: u64,
}

impl RtcmWritten {
    /// What could not be sent as it was, one line a fact.
    pub fn report_lines(&self) -> Vec<String> {
        let r = &self.report;
        let mut lines = Vec::new();
        if !r.unsupported.is_empty() {
            let list: Vec<String> = r
                .unsupported
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect();
            lines.push(format!(
                "values without an RTCM signal, not sent: {}",
                list.join(", ")
            ));
        }
        for (n, what) in [
            (
                r.out_of_range,
                "value(s) outside their field's range sent as invalid",
            ),
            (
                r.no_channel,
                "GLONASS phase/Doppler value(s) without a frequency channel not sent",
            ),
            (
                r.arcs_restarted,
                "phase arc(s) restarted (phase drifted out of the field's range)",
            ),
            (
                r.rounded_epochs,
                "epoch(s) off the millisecond rounded to it",
            ),
            (r.event_epochs, "event epoch(s) not sent"),
            (
                self.refused,
                "ephemeris record(s) without an RTCM message (NavIC) not sent",
            ),
        ] {
            if n > 0 {
                lines.push(format!("{n} {what}"));
            }
        }
        lines
    }
}

/// `--to rtcm`: the observation file epoch by epoch (memory flat), each epoch as the
/// observation messages of [`rtcm::encode::ObsEncoder`] (`messages`: msm7, msm4, legacy);
/// before the first, a 1013 (the date) and a 1006 (the header's position and antenna height,
/// when it has one); the ephemerides of the navigation files in order of transmission time (the
/// record's own, else its toc), each just before the first epoch at or after it, and at the
/// start the latest one of each satellite transmitted by then.
pub fn rinex_to_rtcm(
    path: &Path,
    nav: &[PathBuf],
    out_dir: &Path,
    messages: &str,
    station_id: u16,
) -> anyhow::Result<RtcmWritten> {
    use rtcm::encode::{encode_date, encode_ephemeris, encode_station, EncoderOptions};
    use rtcm::encode::{ObsEncoder, ObsMessages};
    if path.is_dir() {
        bail!(
            "reading {}: is a directory (a RINEX observation file)",
            path.display()
        );
    }
    crate::output::protect([path]);
    crate::output::protect(nav.iter().map(|p| p.as_path()));
    let mut reader = obs::open(path).with_context(|| format!("reading {}", path.display()))?;
    let header = reader.header().clone();
    let mut ephemerides: Vec<(obs::Epoch, Ephemeris)> = Vec::new();
    for nav in nav {
        let text =
            obs::open_decompressed(nav).with_context(|| format!("reading {}", nav.display()))?;
        let file = obs::nav::read(text).with_context(|| format!("reading {}", nav.display()))?;
        for e in file.ephemerides {
            let sent = match &e {
                Ephemeris::Kepler(k) => k.transmission.unwrap_or(k.toc),
                Ephemeris::Glonass(g) => g.transmission.unwrap_or(g.toc),
            };
            ephemerides.push((sent.to_system(obs::TimeSystem::Gpst), e));
        }
    }
    ephemerides.sort_by_key(|(t, _)| t.gpst_ns());
    let messages = match messages {
        "msm4" => ObsMessages::Msm4,
        "legacy" => ObsMessages::Legacy,
        _ => ObsMessages::Msm7,
    };
    let mut options = EncoderOptions::default();
    options.messages = messages;
    options.station_id = station_id;
    let mut encoder = ObsEncoder::new(options);
    for &(slot, k) in &header.glonass_slots {
        encoder.set_glonass_channel(slot, k);
    }
    for (_, e) in &ephemerides {
        if let Ephemeris::Glonass(g) = e {
            encoder.set_glonass_channel(g.sat.prn, g.frequency_channel);
        }
    }

    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("creating --out {}", out_dir.display()))?;
    let name = path
        .file_name()
        .map_or("obs".to_string(), |n| n.to_string_lossy().into_owned());
    let mut stem = name.as_str();
    for ext in [".gz", ".Z", ".crx", ".rnx", ".CRX", ".RNX"] {
        stem = stem.strip_suffix(ext).unwrap_or(stem);
    }
    let out_path = out_dir.join(format!("{stem}.rtcm3"));
    let mut out = AtomicFile::create(&out_path)?;
    let mut epoch = ObsEpoch::default();
    let mut next_eph = 0usize;
    let (mut epochs, mut sent_eph, mut bytes, mut refused) = (0u64, 0u64, 0u64, 0u64);
    let mut first: Option<obs::Epoch> = None;
    let mut last: Option<obs::Epoch> = None;
    let write = |out: &mut AtomicFile, frame: &[u8], bytes: &mut u64| -> anyhow::Result<()> {
        *bytes += frame.len() as u64;
        out.write_all(frame)
            .with_context(|| format!("writing {}", out_path.display()))
    };
    while reader
        .next_epoch(&mut epoch)
        .with_context(|| format!("reading {}", path.display()))?
    {
        let t = epoch.epoch().to_system(obs::TimeSystem::Gpst);
        if first.is_none() {
            first = Some(t);
            write(&mut out, &encode_date(station_id, t), &mut bytes)?;
            if let Some(p) = header.approx_position_m {
                let h = header.antenna_delta_hen_m.map_or(0.0, |d| d[0]);
                write(&mut out, &encode_station(station_id, p, h), &mut bytes)?;
            }
            // What a receiver holds at the start: the latest record of each satellite and
            // message transmitted by then.
            let mut latest: BTreeMap<(obs::Sat, String), usize> = BTreeMap::new();
            while next_eph < ephemerides.len() && ephemerides[next_eph].0 <= t {
                let e = &ephemerides[next_eph].1;
                latest.insert((e.sat(), format!("{:?}", message_of(e))), next_eph);
                next_eph += 1;
            }
            let mut start: Vec<usize> = latest.into_values().collect();
            start.sort_unstable();
            for i in start {
                match encode_ephemeris(&ephemerides[i].1) {
                    Some(f) => {
                        write(&mut out, &f, &mut bytes)?;
                        sent_eph += 1;
                    }
                    None => refused += 1,
                }
            }
        }
        while next_eph < ephemerides.len() && ephemerides[next_eph].0 <= t {
            match encode_ephemeris(&ephemerides[next_eph].1) {
                Some(f) => {
                    write(&mut out, &f, &mut bytes)?;
                    sent_eph += 1;
                }
                None => refused += 1,
            }
            next_eph += 1;
        }
        let frames = encoder.encode_epoch(&epoch, &header);
        if frames.is_empty() {
            continue;
        }
        for f in &frames {
            write(&mut out, f, &mut bytes)?;
        }
        epochs += 1;
        last = Some(t);
    }
    out.flush()?;
    out.commit()?;
    let Some(first) = first else {
        bail!("reading {}: no observation epoch", path.display());
    };
    Ok(RtcmWritten {
        out_path,
        epochs,
        ephemerides: sent_eph,
        bytes,
        first,
        last: last.unwrap_or(first),
        report: encoder.report().clone(),
        refused,
    })
}

/// The navigation message of a record (GLONASS: its own).
fn message_of(e: &Ephemeris) -> Option<obs::nav::NavMessage> {
    match e {
        Ephemeris::Kepler(k) => Some(k.message),
        Ephemeris::Glonass(_) => None,
    }
}
