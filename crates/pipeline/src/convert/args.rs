//! `convert`'s options ([`ConvertArgs`]), checked, and the one call that runs either way
//! ([`convert`]) with the lines it reports.

use std::path::PathBuf;

use anyhow::bail;

use crate::rtcm_input::parse_date;

/// Options of `convert`.
#[derive(clap::Args, Debug, Clone)]
pub struct ConvertArgs {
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

/// Runs `convert` (either way) and returns the lines to report.
pub fn convert(args: &ConvertArgs) -> anyhow::Result<Vec<String>> {
    if args.to == "rtcm" {
        return to_rtcm(args);
    }
    if !args.nav.is_empty() {
        bail!("--nav: only with --to rtcm (an RTCM 3 capture carries its own ephemerides)");
    }
    let date = args.date.as_deref().map(parse_date).transpose()?;
    let path = &args.file;
    let w = super::rtcm_to_rinex(path, &args.out, date, args.marker.as_deref())?;
    let mut lines = vec![
        format!(
            "{}: {} epochs {} to {}, {} ephemerides",
            path.display(),
            w.epochs,
            w.first.iso8601(),
            w.last.iso8601(),
            w.ephemerides
        ),
        format!(
            "wrote {} and {}",
            w.obs_path.display(),
            w.nav_path.display()
        ),
    ];
    lines.extend(w.report.iter().cloned());
    if w.dropped > 0 {
        lines.push(format!(
            "{} value(s) without a column were dropped",
            w.dropped
        ));
    }
    if w.refused > 0 {
        lines.push(format!(
            "{} ephemeris record(s) could not be written in RINEX 3.05",
            w.refused
        ));
    }
    Ok(lines)
}

/// `--to rtcm` ([`super::rinex_to_rtcm`]).
fn to_rtcm(args: &ConvertArgs) -> anyhow::Result<Vec<String>> {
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
    let w = super::rinex_to_rtcm(path, &args.nav, &args.out, &args.messages, args.station_id)?;
    let mut lines = vec![
        format!(
            "{}: {} epochs {} to {}, {} ephemerides, {} bytes",
            path.display(),
            w.epochs,
            w.first.iso8601(),
            w.last.iso8601(),
            w.ephemerides,
            w.bytes
        ),
        format!("wrote {}", w.out_path.display()),
    ];
    lines.extend(w.report_lines());
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(argv: &[&str]) -> String {
        let mut all = vec!["in.rtcm3", "--out", "/nonexistent/d"];
        all.extend_from_slice(argv);
        let args: ConvertArgs = crate::argv::parse("convert", &all).expect("parsed");
        convert(&args).expect_err("refused").to_string()
    }

    #[test]
    fn options_of_the_other_direction_are_refused_before_any_file_is_read() {
        assert!(refused(&["--nav", "n.rnx"]).starts_with("--nav: only with --to rtcm"));
        let why = refused(&["--to", "rtcm", "--date", "2024-01-01"]);
        assert!(why.starts_with("--date and --marker"), "{why}");
        let why = refused(&["--to", "rtcm", "--station-id", "4096"]);
        assert_eq!(why, "--station-id 4096: out of range (valid: 0 to 4095)");
        assert!(refused(&["--date", "2024-13-01"]).contains("2024-13-01"));
    }
}
