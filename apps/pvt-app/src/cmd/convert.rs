//! `pvt-app convert FILE.rtcm3 --out DIR`: RINEX 3.05 observation and navigation files from an
//! RTCM 3 capture (as RTKLIB's convbin does), so that a stream is reprocessed like any archive.
//!
//! Two passes over the file: the first learns the signals (the header's codes), the station,
//! the GLONASS channels, the interval and the date; the second writes, epoch by epoch (memory
//! flat in file length). Ephemerides repeated by the stream are written once, with the time
//! their first copy arrived (the last epoch before it) as transmission time.

use std::collections::BTreeSet;
use std::io::{BufReader, Write};
use std::path::PathBuf;

use anyhow::{bail, Context};
use obs::nav::writer::{NavWriter, NavWriterConfig};
use obs::nav::Ephemeris;
use obs::{ObsEpoch, ObsWriter};
use rtcm::rinex::{fill_epoch, header};
use rtcm::{DecoderOptions, Event, RtcmReader};

use crate::output::AtomicFile;
use crate::rtcm_input::{parse_date, report_lines, Scan};

/// Options of `convert`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// RTCM 3 capture (MSM4/5/6/7, ephemerides, station messages).
    pub file: PathBuf,
    /// Output directory (created if absent): FILE's name with `_MO.rnx` (observations) and
    /// `_MN.rnx` (navigation).
    #[arg(long)]
    pub out: PathBuf,
    /// A date near the capture (YYYY-MM-DD, GPST) when it has no 1013 message nor a Galileo or
    /// BeiDou ephemeris to date it.
    #[arg(long)]
    pub date: Option<String>,
    /// `MARKER NAME` of the observation file (RTCM carries only a station number); default
    /// the station number as `RTCMnnnn`.
    #[arg(long)]
    pub marker: Option<String>,
}

/// The key under which a repeated ephemeris is the same record.
fn ephemeris_key(e: &Ephemeris) -> (obs::Sat, i64, u32) {
    match e {
        Ephemeris::Kepler(k) => (k.sat, k.toe.gpst_ns(), k.iode),
        Ephemeris::Glonass(g) => (g.sat, g.toc.gpst_ns(), 0),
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

/// Runs `convert`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let date = args.date.as_deref().map(parse_date).transpose()?;
    let path = &args.file;
    crate::output::protect([path.as_path()]);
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
    scan.info.marker_name = args
        .marker
        .clone()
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

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating --out {}", args.out.display()))?;
    let stem = path
        .file_name()
        .map_or("rtcm".to_string(), |n| n.to_string_lossy().into_owned());
    let stem = stem
        .rsplit_once('.')
        .map_or(stem.as_str(), |(a, _)| a)
        .to_string();
    let obs_path = args.out.join(format!("{stem}_MO.rnx"));
    let nav_path = args.out.join(format!("{stem}_MN.rnx"));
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
    let mut seen: BTreeSet<(obs::Sat, i64, u32)> = BTreeSet::new();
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
    let mut err = std::io::stderr().lock();
    writeln!(
        err,
        "{}: {epochs} epochs {} to {}, {ephemerides} ephemerides",
        path.display(),
        first.iso8601(),
        scan.info.last.unwrap_or(first).iso8601()
    )?;
    writeln!(
        err,
        "wrote {} and {}",
        obs_path.display(),
        nav_path.display()
    )?;
    for l in report_lines(reader.decoder().report(), &reader.frame_stats()) {
        writeln!(err, "{l}")?;
    }
    if dropped > 0 {
        writeln!(err, "{dropped} value(s) without a column were dropped")?;
    }
    if refused > 0 {
        writeln!(
            err,
            "{refused} ephemeris record(s) could not be written in RINEX 3.05"
        )?;
    }
    Ok(())
}
