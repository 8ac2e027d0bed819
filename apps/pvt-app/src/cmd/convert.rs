//! `pvt-app convert FILE.rtcm3 --out DIR`: RINEX 3.05 observation and navigation files from an
//! RTCM 3 capture (as RTKLIB's convbin does), so that a stream is reprocessed like any archive.
//! `pvt-app convert OBS.rnx --nav NAV.rnx --to rtcm --out DIR`: the other way, an archive as the
//! RTCM 3 stream a reference receiver would send (MSM7, MSM4 or legacy 1004/1012), to test a
//! stream consumer (`live`, a receiver) on any archive. The options and the passes are
//! [`pipeline::convert`]'s; here: the report on stderr.

use std::io::Write;

/// Options of `convert`.
pub type Args = pipeline::convert::ConvertArgs;

/// Runs `convert`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let lines = pipeline::convert::convert(&args)?;
    let mut err = std::io::stderr().lock();
    for l in &lines {
        writeln!(err, "{l}")?;
    }
    Ok(())
}
