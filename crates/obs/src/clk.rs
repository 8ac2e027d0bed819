//! RINEX clock files (2.00-3.04): precise satellite clocks.
//!
//! [`read`] streams a clock file into a [`ClockFile`]: per satellite the `AS` records (clock bias
//! and, when given, its σ, in seconds) in time order. `AR` records (receiver clocks) are read and
//! checked like `AS` ones and counted per station ([`ClockFile::station_records`]), not kept: the
//! positioning needs satellite clocks only. `CR`, `DR` and `MS` records are counted
//! ([`ClockFile::other_records`]).
//!
//! Versions 2.00-3.02 name a clock in 4 columns, 3.04 in 9 and moves the header labels from
//! column 61 to 66; data records are read by fields (type, name, six epoch fields, the number of
//! values, the values), which both layouts share, and header labels are looked for at both
//! columns. A value count above 2 announces a continuation line (values 3-6), which is read and
//! checked.
//!
//! A bad header is fatal (the version line, an unreadable `TIME SYSTEM ID` or `INTERVAL`, a file
//! ending before `END OF HEADER`); a bad record is reported in [`ClockFile::skipped`] and skipped:
//! unreadable fields, a value that is no clock (not finite, or a second or more), a record not
//! after the previous one of the same clock (so each series is strictly increasing in time), a
//! run of lines that are no clock record. A stream that fails in the body (cut gzip) ends the
//! file: what was read is kept and the failure is the last entry of [`ClockFile::skipped`].
//!
//! ```
//! let text = "     3.00           C                   M                   RINEX VERSION / TYPE
//!    GPS                                                      TIME SYSTEM ID
//!                                                             END OF HEADER
//! AS G01  2023  1  1  0  0  0.000000  2    0.230218024731E-03  0.125000000000E-10
//! AS G01  2023  1  1  0  0 30.000000  1    0.230218536211E-03
//! ";
//! let clk = obs::clk::read(text.as_bytes()).unwrap();
//! let g01 = clk.series(obs::Sat::parse("G01").unwrap()).unwrap();
//! assert_eq!(g01.len(), 2);
//! assert!((g01[0].bias_s - 0.230218024731e-3).abs() < 1e-18);
//! assert_eq!(g01[0].sigma_s, Some(0.125e-10));
//! assert_eq!(g01[1].time.seconds_since(g01[0].time), 30.0);
//! ```

use std::collections::BTreeMap;
use std::io::BufRead;

use crate::error::{bad_header, unsupported};
use crate::time::{parse_seconds_ns, Calendar, Epoch, TimeSystem};
use crate::{Error, ParseError, ParseErrorKind, Sat};

/// One clock value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockSample {
    /// Epoch of the record (the file's time system).
    pub time: Epoch,
    /// Clock bias (s).
    pub bias_s: f64,
    /// Its 1-σ (s), when the record gives it.
    pub sigma_s: Option<f64>,
}

/// A clock file in memory: its satellite clocks.
#[derive(Debug, Clone)]
pub struct ClockFile {
    /// Format version (2.00 ... 3.04).
    pub version: f64,
    /// Time system of the epochs (`TIME SYSTEM ID`; GPS when absent).
    pub time_system: TimeSystem,
    /// `INTERVAL` of the header (s), when given.
    pub interval_s: Option<f64>,
    /// The 3-letter analysis centre (`ANALYSIS CENTER`), empty when absent.
    pub agency: String,
    series: BTreeMap<Sat, Vec<ClockSample>>,
    stations: BTreeMap<String, u64>,
    others: BTreeMap<String, u64>,
    /// Records that could not be read; they were skipped.
    pub skipped: Vec<ParseError>,
}

impl ClockFile {
    /// The satellites with at least one clock record.
    pub fn satellites(&self) -> impl Iterator<Item = Sat> + '_ {
        self.series.keys().copied()
    }

    /// The clock records of `sat`, strictly increasing in time, or `None` when there is none.
    pub fn series(&self, sat: Sat) -> Option<&[ClockSample]> {
        self.series.get(&sat).map(Vec::as_slice)
    }

    /// Receiver (`AR`) records read, per station name.
    pub fn station_records(&self) -> &BTreeMap<String, u64> {
        &self.stations
    }

    /// Records of the other types (`CR`, `DR`, `MS`), counted per type.
    pub fn other_records(&self) -> &BTreeMap<String, u64> {
        &self.others
    }

    /// The most frequent spacing between consecutive records of one satellite (ns): the file's
    /// sampling, whatever the header says; `None` without two records of a satellite.
    pub fn sampling_ns(&self) -> Option<i64> {
        let mut counts: BTreeMap<i64, usize> = BTreeMap::new();
        for s in self.series.values() {
            for w in s.windows(2) {
                *counts.entry(w[1].time.ns_since(w[0].time)).or_default() += 1;
            }
        }
        counts
            .into_iter()
            .max_by_key(|&(dt, n)| (n, -dt))
            .map(|(dt, _)| dt)
    }
}

/// The largest magnitude accepted for a clock value (s): no GNSS clock is a second off, so such
/// a value is a damaged record.
pub const MAX_CLOCK_S: f64 = 1.0;

fn cols(line: &str, start: usize, width: usize) -> &str {
    let a = start.min(line.len());
    let b = (start + width).min(line.len());
    line.get(a..b).unwrap_or("")
}

/// The header label: columns 61-80 (2.00-3.02) or 66-85 (3.04).
fn label_of(line: &str) -> &str {
    const KNOWN: [&str; 5] = [
        "RINEX VERSION / TYPE",
        "END OF HEADER",
        "TIME SYSTEM ID",
        "INTERVAL",
        "ANALYSIS CENTER",
    ];
    let at60 = cols(line, 60, 25).trim();
    if KNOWN.contains(&at60) {
        return at60;
    }
    let at65 = cols(line, 65, 25).trim();
    if KNOWN.contains(&at65) {
        return at65;
    }
    at60
}

fn value(text: &str) -> Result<f64, String> {
    let x = text
        .replace(['D', 'd'], "E")
        .parse::<f64>()
        .map_err(|_| format!("cannot read {text:?} as a clock value"))?;
    if x.is_finite() && x.abs() < MAX_CLOCK_S {
        Ok(x)
    } else {
        Err(format!(
            "{text:?} is no clock value (|x| < {MAX_CLOCK_S} s)"
        ))
    }
}

/// A data record (after its 2-letter type): name, epoch, number of values, the values on this
/// line (at most 2).
struct Record {
    name: String,
    time: Epoch,
    n_values: usize,
    values: Vec<f64>,
}

fn data_record(line: &str, system: TimeSystem) -> Result<Record, String> {
    let t: Vec<&str> = cols(line, 3, usize::MAX / 2).split_whitespace().collect();
    if t.len() < 9 {
        return Err(format!(
            "clock record with {} fields, at least 9 expected (name, epoch, count, value)",
            t.len()
        ));
    }
    let int = |i: usize, what: &str| -> Result<u32, String> {
        t[i].parse::<u32>()
            .map_err(|_| format!("{what} {:?}", t[i]))
    };
    let year = i32::try_from(int(1, "year")?).map_err(|_| format!("year {:?}", t[1]))?;
    let cal = Calendar {
        year,
        month: int(2, "month")?,
        day: int(3, "day")?,
        hour: int(4, "hour")?,
        minute: int(5, "minute")?,
        nanos_of_minute: parse_seconds_ns(t[6]).ok_or_else(|| format!("seconds {:?}", t[6]))?,
    };
    let time = Epoch::from_calendar(cal, system).map_err(|e| e.to_string())?;
    let n_values = t[7]
        .parse::<usize>()
        .ok()
        .filter(|n| (1..=6).contains(n))
        .ok_or_else(|| format!("number of values {:?} (1 to 6)", t[7]))?;
    let on_line = n_values.min(2);
    if t.len() != 8 + on_line {
        return Err(format!(
            "{} announces {n_values} value(s), {} on its line ({on_line} expected)",
            t[0],
            t.len() - 8
        ));
    }
    let values = t[8..].iter().map(|v| value(v)).collect::<Result<_, _>>()?;
    Ok(Record {
        name: t[0].to_string(),
        time,
        n_values,
        values,
    })
}

/// Reports a run of lines that are no clock record (first line, count).
fn report_stray(skipped: &mut Vec<ParseError>, stray: &mut Option<(u64, usize)>) {
    if let Some((first, n)) = stray.take() {
        let what = if n == 1 {
            "not a clock record".to_string()
        } else {
            format!("{n} lines that are no clock record")
        };
        skipped.push(ParseError::new(first, ParseErrorKind::BadRecord(what)));
    }
}

/// Reads a RINEX clock file (already decompressed; see [`crate::open_decompressed`]).
pub fn read<R: BufRead>(reader: R) -> Result<ClockFile, Error> {
    let mut lines = crate::text::Lines::new(reader);
    let first = lines
        .next()?
        .ok_or_else(|| ParseError::new(1, ParseErrorKind::MissingHeaderEnd))?;
    let version = cols(&first, 0, 9).trim().parse::<f64>().ok();
    let kind = cols(&first, 20, 1);
    let version = match (version, kind, label_of(&first)) {
        (Some(v), "C", "RINEX VERSION / TYPE") if (2.0..3.05).contains(&v) => v,
        (Some(v), "C", "RINEX VERSION / TYPE") => {
            return Err(unsupported(
                1,
                format!("RINEX clock version {v:.2} (2.00 to 3.04 are read)"),
            ))
        }
        _ => {
            return Err(unsupported(
                1,
                format!("not a RINEX clock file: {:?}", first.trim_end()),
            ))
        }
    };
    let mut clk = ClockFile {
        version,
        time_system: TimeSystem::Gpst,
        interval_s: None,
        agency: String::new(),
        series: BTreeMap::new(),
        stations: BTreeMap::new(),
        others: BTreeMap::new(),
        skipped: Vec::new(),
    };
    loop {
        let Some(line) = lines.next()? else {
            return Err(ParseError::new(lines.number, ParseErrorKind::MissingHeaderEnd).into());
        };
        match label_of(&line) {
            "END OF HEADER" => break,
            "TIME SYSTEM ID" => {
                let code = cols(&line, 0, 60).trim();
                clk.time_system = TimeSystem::from_rinex_code(code).ok_or_else(|| {
                    bad_header(
                        lines.number,
                        "TIME SYSTEM ID",
                        format!("time system {code:?}"),
                    )
                })?;
            }
            "INTERVAL" => {
                let text = cols(&line, 0, 60).trim();
                clk.interval_s = Some(
                    text.parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite() && *x > 0.0)
                        .ok_or_else(|| {
                            bad_header(lines.number, "INTERVAL", format!("interval {text:?}"))
                        })?,
                );
            }
            "ANALYSIS CENTER" => clk.agency = cols(&line, 0, 3).trim().to_string(),
            _ => {}
        }
    }
    let mut stray: Option<(u64, usize)> = None;
    // A record announcing more than 2 values: its continuation line comes next.
    let mut continuation: Option<(u64, usize)> = None;
    loop {
        let line = match lines.next() {
            Ok(Some(l)) => l,
            Ok(None) => break,
            Err(Error::Parse(p)) => {
                report_stray(&mut clk.skipped, &mut stray);
                clk.skipped.push(p);
                break;
            }
            Err(e) => return Err(e),
        };
        let here = lines.number;
        if let Some((of, n)) = continuation.take() {
            let t: Vec<&str> = line.split_whitespace().collect();
            if t.len() == n - 2 && t.iter().all(|v| value(v).is_ok()) {
                continue;
            }
            clk.skipped.push(ParseError::new(
                here,
                ParseErrorKind::BadRecord(format!(
                    "the continuation line of the record on line {of} ({} values) is missing \
                     or unreadable; the record is kept",
                    n - 2
                )),
            ));
        }
        let kind = cols(&line, 0, 3);
        let kind = match kind {
            "AS " | "AR " | "CR " | "DR " | "MS " => &kind[..2],
            _ => {
                if !line.trim().is_empty() {
                    stray = Some(stray.map_or((here, 1), |(first, n)| (first, n + 1)));
                }
                continue;
            }
        };
        report_stray(&mut clk.skipped, &mut stray);
        if kind != "AS" && kind != "AR" {
            *clk.others.entry(kind.to_string()).or_default() += 1;
            continue;
        }
        let record = match data_record(&line, clk.time_system) {
            Ok(r) => r,
            Err(reason) => {
                clk.skipped
                    .push(ParseError::new(here, ParseErrorKind::BadRecord(reason)));
                continue;
            }
        };
        if record.n_values > 2 {
            continuation = Some((here, record.n_values));
        }
        if kind == "AR" {
            *clk.stations.entry(record.name).or_default() += 1;
            continue;
        }
        let Some(sat) = Sat::parse(&record.name) else {
            clk.skipped.push(ParseError::new(
                here,
                ParseErrorKind::BadRecord(format!("satellite {:?}", record.name)),
            ));
            continue;
        };
        let series = clk.series.entry(sat).or_default();
        if let Some(last) = series.last() {
            if record.time.ns_since(last.time) <= 0 {
                clk.skipped.push(ParseError::new(
                    here,
                    ParseErrorKind::BadRecord(format!(
                        "{sat} at {} is not after its previous record ({})",
                        record.time.iso8601(),
                        last.time.iso8601()
                    )),
                ));
                continue;
            }
        }
        series.push(ClockSample {
            time: record.time,
            bias_s: record.values[0],
            sigma_s: record.values.get(1).copied(),
        });
    }
    report_stray(&mut clk.skipped, &mut stray);
    if let Some((of, n)) = continuation {
        clk.skipped.push(ParseError::new(
            of,
            ParseErrorKind::Truncated(format!(
                "the continuation line ({} values) is missing; the record is kept",
                n - 2
            )),
        ));
    }
    Ok(clk)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER_300: &str =
        "     3.00           C                   M                   RINEX VERSION / TYPE
    30.00                                                   INTERVAL
   GPS                                                      TIME SYSTEM ID
     2    AR    AS                                          # / TYPES OF DATA
WHU  GNSS RESEARCH CENTER, WUHAN UNIVERSITY, P.R.CHINA      ANALYSIS CENTER
                                                            END OF HEADER
";

    fn sat(id: &str) -> Sat {
        Sat::parse(id).expect("id")
    }

    /// Hand-made 3.00 file: values, σ, station records counted, other types counted, the
    /// continuation line of a 4-value record consumed.
    #[test]
    fn reads_a_300_file() {
        let text = format!(
            "{HEADER_300}\
AR ALGO 2023  1  1  0  0  0.000000  1    0.123456789012E-06
AS G01  2023  1  1  0  0  0.000000  2    0.230218024731E-03  0.125000000000E-10
AS E05  2023  1  1  0  0  0.000000  4   -0.110240894386E-03  0.100000000000E-10
    0.100000000000E-11  0.000000000000E+00
AS G01  2023  1  1  0  0 30.000000  1    0.230218536211D-03
CR G01  2023  1  1  0  0  0.000000  1    0.1E-10
"
        );
        let clk = read(text.as_bytes()).expect("valid");
        assert!(clk.skipped.is_empty(), "{:?}", clk.skipped);
        assert_eq!(clk.version, 3.0);
        assert_eq!(clk.interval_s, Some(30.0));
        assert_eq!(clk.agency, "WHU");
        assert_eq!(clk.time_system, TimeSystem::Gpst);
        let g01 = clk.series(sat("G01")).expect("G01");
        assert_eq!(g01.len(), 2);
        assert_eq!(g01[0].bias_s, 0.230218024731e-3);
        assert_eq!(g01[0].sigma_s, Some(0.125e-10));
        assert_eq!(g01[1].bias_s, 0.230218536211e-3);
        assert_eq!(g01[1].sigma_s, None);
        assert_eq!(g01[1].time.ns_since(g01[0].time), 30_000_000_000);
        assert_eq!(
            g01[0].time,
            Epoch::parse_iso8601("2023-01-01T00:00:00", TimeSystem::Gpst).expect("time")
        );
        let e05 = clk.series(sat("E05")).expect("E05");
        assert_eq!(e05[0].bias_s, -0.110240894386e-3);
        assert_eq!(clk.station_records().get("ALGO"), Some(&1));
        assert_eq!(clk.other_records().get("CR"), Some(&1));
        assert_eq!(clk.sampling_ns(), Some(30_000_000_000));
    }

    /// 3.04: 9-character names and labels from column 66.
    #[test]
    fn reads_a_304_file() {
        let text =
            "     3.04           C                   M                        RINEX VERSION / TYPE
   GAL                                                           TIME SYSTEM ID
                                                                 END OF HEADER
AR ALGO00CAN 2023 01 01 00 00  0.000000  1   -0.123456789012E-06
AS G01       2023 01 01 00 00  0.000000  2    0.230218024731E-03  0.125000000000E-10
AS G01       2023 01 01 00 00  5.000000  1    0.230218100000E-03
";
        let clk = read(text.as_bytes()).expect("valid");
        assert!(clk.skipped.is_empty(), "{:?}", clk.skipped);
        assert_eq!(clk.version, 3.04);
        assert_eq!(clk.time_system, TimeSystem::Gst);
        assert_eq!(clk.station_records().get("ALGO00CAN"), Some(&1));
        let g01 = clk.series(sat("G01")).expect("G01");
        assert_eq!(g01.len(), 2);
        assert_eq!(g01[1].time.ns_since(g01[0].time), 5_000_000_000);
        assert_eq!(clk.sampling_ns(), Some(5_000_000_000));
    }

    fn check_skips(body: &str, expected: &[&str]) {
        let clk = read(format!("{HEADER_300}{body}").as_bytes()).expect("header is fine");
        let got: Vec<String> = clk.skipped.iter().map(|p| p.to_string()).collect();
        assert_eq!(got, expected);
    }

    /// Damaged records are reported with their line (the header is 6 lines) and skipped.
    #[test]
    fn damaged_records_are_reported_skips() {
        check_skips(
            "AS G01  2023  1  1  0  0  0.000000  1    0.2302180X4731E-03
AS G01  2023  1 32  0  0  0.000000  1    0.230218024731E-03
AS G01  2023  1  1  0  0  0.000000  2    0.230218024731E-03
AS G01  2023  1  1  0  0  0.000000  1    0.230218024731E+03
AS X01  2023  1  1  0  0  0.000000  1    0.230218024731E-03
AS G01  2023  1  1  0  0 30.000000  1    0.230218024731E-03
AS G01  2023  1  1  0  0 30.000000  1    0.230218024731E-03
garbage
more garbage
AS G01  2023  1  1  0  1  0.000000  3    0.230218024731E-03  0.1E-10
AS G02  2023  1  1  0  1  0.000000  1    0.230218024731E-03
",
            &[
                "line 7: cannot read \"0.2302180X4731E-03\" as a clock value",
                "line 8: calendar field out of range: day = 32",
                "line 9: G01 announces 2 value(s), 1 on its line (2 expected)",
                "line 10: \"0.230218024731E+03\" is no clock value (|x| < 1 s)",
                "line 11: satellite \"X01\"",
                "line 13: G01 at 2023-01-01T00:00:30 is not after its previous record \
                 (2023-01-01T00:00:30)",
                "line 14: 2 lines that are no clock record",
                "line 17: the continuation line of the record on line 16 (1 values) is missing \
                 or unreadable; the record is kept",
            ],
        );
    }

    #[test]
    fn bad_headers_are_fatal_with_the_line() {
        let fatal = |text: &str| read(text.as_bytes()).expect_err("fatal").to_string();
        assert!(fatal("").contains("END OF HEADER"));
        assert!(fatal("not a clock file\n").contains("line 1: not a supported file"));
        let v4 = HEADER_300.replace("     3.00", "     4.00");
        assert!(fatal(&v4).contains("version 4.00"), "{}", fatal(&v4));
        let obs = HEADER_300.replace("     3.00           C", "     3.00           O");
        assert!(fatal(&obs).contains("line 1"));
        let ts = HEADER_300.replace("   GPS   ", "   XYZ   ");
        assert!(fatal(&ts).starts_with("line 3: header record \"TIME SYSTEM ID\""));
        let iv = HEADER_300.replace("    30.00", "    -1.00");
        assert!(fatal(&iv).starts_with("line 2: header record \"INTERVAL\""));
        let cut = &HEADER_300[..HEADER_300.find("     2    AR").expect("line 4")];
        assert!(fatal(cut).contains("END OF HEADER"));
    }

    /// A cut gzip body keeps what was read and reports the failure last.
    #[test]
    fn cut_gzip_body_is_the_last_skip() {
        use std::io::Write as _;
        let mut text = HEADER_300.to_string();
        for k in 0..200 {
            text += &format!(
                "AS G01  2023  1  1  0 {:2} {:2}.000000  1    0.230218024731E-03\n",
                k / 2,
                (k % 2) * 30
            );
        }
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(text.as_bytes()).expect("in memory");
        let bytes = gz.finish().expect("in memory");
        let reader = crate::decompress(std::io::Cursor::new(bytes[..bytes.len() - 10].to_vec()))
            .expect("gzip magic");
        let clk = read(reader).expect("header is whole");
        let last = clk.skipped.last().expect("reported");
        assert!(matches!(last.kind, ParseErrorKind::Stream(_)), "{last}");
        assert!(clk.series(sat("G01")).is_some_and(|s| !s.is_empty()));
    }
}
