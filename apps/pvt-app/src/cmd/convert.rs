//! `pvt-app convert FILE.rtcm3 --out DIR`: RINEX 3.05 observation and navigation files from an
//! RTCM 3 capture (as RTKLIB's convbin does), so that a stream is reprocessed like any archive.
//! `pvt-app convert OBS.rnx --nav NAV.rnx --to rtcm --out DIR`: the other way, an archive as the
//! RTCM 3 stream a reference receiver would send (MSM7, MSM4 or legacy 1004/1012), to test a
//! stream consumer (`live`, a receiver) on any archive. The passes are
//! [`pipeline::convert`]'s; here: the options and the report on stderr.

use std::io::Write;
use std::path::PathBuf;

use anyhow::bail;

use crate::rtcm_input::parse_date;

/// Options of `convert`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// RTCM 3 capture (MSM4/5/6/7, legacy 1004/1012, ephemerides, station messages); with
    /// `--to rtcm`, a RINEX observation file (CRINEX and gzip accepted).
    pub file: PathBuf,
    /// Output directory (created if absent): FILE's name with `_MO.rnx` (observations) and
    /// `_MN.rnx` (navigation); with `--to rtcm`, FILE's name with `.rtcm3`.
    #[arg(long)]
    pub out: PathBuf,
    /// What to write: `rinex` (from an RTCM 3 capture) or `rtcm` (from a RINEX observation file
    /// and its navigation files).
    #[arg(long, default_value = "rinex", value_parser = ["rinex", "rtcm"])]
    pub to: String,
    /// With `--to rtcm`: broadcast navigation files (RINEX 2/3/4) whose ephemerides the stream
    /// carries (1019, 1020, 1042, 1044, 1045, 1046), each sent once, at its transmission time.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append)]
    pub nav: Vec<PathBuf>,
    /// With `--to rtcm`: observation messages `msm7`, `msm4`, or `legacy` (1004 GPS and 1012
    /// GLONASS L1/L2; the other constellations as MSM7).
    #[arg(long, default_value = "msm7", value_parser = ["msm7", "msm4", "legacy"])]
    pub messages: String,
    /// With `--to rtcm`: the reference station id of the messages, within [0, 4095].
    #[arg(long, default_value_t = 0)]
    pub station_id: u16,
    /// A date near the capture (YYYY-MM-DD, GPST) when it has no 1013 message nor a Galileo or
    /// BeiDou ephemeris to date it.
    #[arg(long)]
    pub date: Option<String>,
    /// `MARKER NAME` of the observation file (RTCM carries only a station number); default
    /// the station number as `RTCMnnnn`.
    #[arg(long)]
    pub marker: Option<String>,
}

/// Runs `convert`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.to == "rtcm" {
        return to_rtcm(&args);
    }
    if !args.nav.is_empty() {
        bail!("--nav: only with --to rtcm (an RTCM 3 capture carries its own ephemerides)");
    }
    let date = args.date.as_deref().map(parse_date).transpose()?;
    let path = &args.file;
    let w = pipeline::convert::rtcm_to_rinex(path, &args.out, date, args.marker.as_deref())?;
    let mut err = std::io::stderr().lock();
    writeln!(
        err,
        "{}: {} epochs {} to {}, {} ephemerides",
        path.display(),
        w.epochs,
        w.first.iso8601(),
        w.last.iso8601(),
        w.ephemerides
    )?;
    writeln!(
        err,
        "wrote {} and {}",
        w.obs_path.display(),
        w.nav_path.display()
    )?;
    for l in &w.report {
        writeln!(err, "{l}")?;
    }
    if w.dropped > 0 {
        writeln!(err, "{} value(s) without a column were dropped", w.dropped)?;
    }
    if w.refused > 0 {
        writeln!(
            err,
            "{} ephemeris record(s) could not be written in RINEX 3.05",
            w.refused
        )?;
    }
    Ok(())
}

/// `--to rtcm` ([`pipeline::convert::rinex_to_rtcm`]).
pub fn to_rtcm(args: &Args) -> anyhow::Result<()> {
    if args.date.is_some() || args.marker.is_some() {
        bail!("--date and --marker: only for an RTCM 3 capture (without --to rtcm)");
    }
    if args.station_id > 4095 {
        bail!(
            "--station-id {}: out of range (valid: 0 to 4095)",
            args.station_id
        );
    }
    let path = &args.file;
    let w = pipeline::convert::rinex_to_rtcm(
        path,
        &args.nav,
        &args.out,
        &args.messages,
        args.station_id,
    )?;
    let mut err = std::io::stderr().lock();
    writeln!(
        err,
        "{}: {} epochs {} to {}, {} ephemerides, {} bytes",
        path.display(),
        w.epochs,
        w.first.iso8601(),
        w.last.iso8601(),
        w.ephemerides,
        w.bytes
    )?;
    writeln!(err, "wrote {}", w.out_path.display())?;
    for l in w.report_lines() {
        writeln!(err, "{l}")?;
    }
    Ok(())
}
