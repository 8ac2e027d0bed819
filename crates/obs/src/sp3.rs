//! SP3-c and SP3-d precise orbits and clocks.
//!
//! [`read`] streams an SP3 file into an [`Sp3`]: the epochs and, per satellite, the position
//! (km in the file, metres here) and clock (µs in the file, seconds here) at each epoch. A
//! position of `0.000000` on all three axes and a clock of `999999.999999` mean "missing" and
//! become `None`. Velocity (`V`) and correlation (`EP`/`EV`) records are skipped. A bad header is
//! fatal; a bad record is reported in [`Sp3::skipped`] and skipped: a position record without its
//! three coordinates and clock (60 columns) or with a value cut by the end of the line (a
//! truncated file), an epoch not
//! after the previous one (with its records: [`Sp3::epochs`] is strictly increasing). A stream
//! that fails in the body (cut gzip) ends the file: what was read is kept and the failure is the
//! last entry of [`Sp3::skipped`].
//!
//! ```
//! let text = "#dP2023  1  1  0  0  0.00000000       2 d+D   IGS20 FIT AIUB
//! ## 2243      0.00000000   300.00000000 59945 0.0000000000000
//! %c M  cc GPS ccc cccc cccc cccc cccc ccccc ccccc ccccc ccccc
//! *  2023  1  1  0  0  0.00000000
//! PG01  13294.139155 -16851.109420  15098.239689    230.219510
//! PJ03 -18080.470690  28877.973878 -20279.632755 999999.999999
//! EOF
//! ";
//! let sp3 = obs::sp3::read(text.as_bytes()).unwrap();
//! let g01 = sp3.series(obs::Sat::parse("G01").unwrap()).unwrap();
//! let pos_m = g01[0].pos_m.unwrap();
//! assert!((pos_m[0] - 13_294_139.155).abs() < 1e-6);
//! assert!((g01[0].clock_s.unwrap() - 230.219510e-6).abs() < 1e-15);
//! ```

use std::collections::BTreeMap;
use std::io::BufRead;

use crate::error::{bad_header, unsupported};
use crate::time::{parse_seconds_ns, Calendar, Epoch, TimeSystem};
use crate::{Error, ParseError, ParseErrorKind, Sat};

/// One satellite at one epoch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sp3Point {
    /// Position, ECEF of the file's frame (m).
    pub pos_m: Option<[f64; 3]>,
    /// Clock offset (s).
    pub clock_s: Option<f64>,
}

/// An SP3 file in memory.
#[derive(Debug, Clone)]
pub struct Sp3 {
    /// Format version letter (`c`, `d`).
    pub version: char,
    /// Time system of the epochs.
    pub time_system: TimeSystem,
    /// Coordinate system label (`IGS20`, ...).
    pub coordinate_system: String,
    /// Agency label.
    pub agency: String,
    /// Nominal epoch interval (s).
    pub interval_s: f64,
    /// The epochs, in file order.
    pub epochs: Vec<Epoch>,
    /// Per satellite, one point per epoch (`epochs.len()` long).
    series: BTreeMap<Sat, Vec<Sp3Point>>,
    /// Records that could not be read; they were skipped.
    pub skipped: Vec<ParseError>,
}

impl Sp3 {
    /// The satellites with at least one record.
    pub fn satellites(&self) -> impl Iterator<Item = Sat> + '_ {
        self.series.keys().copied()
    }

    /// The points of `sat`, one per epoch, or `None` when the file has no record of it.
    pub fn series(&self, sat: Sat) -> Option<&[Sp3Point]> {
        self.series.get(&sat).map(Vec::as_slice)
    }
}

fn cols(line: &str, start: usize, width: usize) -> &str {
    let a = start.min(line.len());
    let b = (start + width).min(line.len());
    line.get(a..b).unwrap_or("")
}

fn epoch_line(line: &str, system: TimeSystem) -> Result<Epoch, String> {
    let t: Vec<&str> = cols(line, 2, 40).split_whitespace().collect();
    if t.len() != 6 {
        return Err(format!("epoch line {:?}", line.trim()));
    }
    let int = |i: usize| -> Result<i64, String> {
        t[i].parse::<i64>()
            .map_err(|_| format!("epoch field {:?}", t[i]))
    };
    let small = |x: i64| u32::try_from(x).map_err(|_| format!("epoch field {x}"));
    let cal = Calendar {
        year: i32::try_from(int(0)?).map_err(|_| "epoch year".to_string())?,
        month: small(int(1)?)?,
        day: small(int(2)?)?,
        hour: small(int(3)?)?,
        minute: small(int(4)?)?,
        nanos_of_minute: parse_seconds_ns(t[5]).ok_or_else(|| format!("seconds {:?}", t[5]))?,
    };
    Epoch::from_calendar(cal, system).map_err(|e| e.to_string())
}

/// Magnitude bound of an F14.6 value (7 integer digits): larger numbers are malformed (and km → m
/// scaling of a huge one would overflow to infinity: fuzz finding, issue 9).
const MAX_F14_6: f64 = 1e8;

/// A 14-wide field at `start`. Values are right-aligned, so a line that ends inside a non-blank
/// field was cut there (a truncated file) and the field is an error, not a shorter number.
fn field(line: &str, start: usize, what: &str) -> Result<Option<f64>, String> {
    let text = cols(line, start, 14).trim();
    if text.is_empty() {
        return Ok(None);
    }
    if line.len() < start + 14 {
        return Err(format!(
            "{what}: value {text:?} cut by the end of the line (column {})",
            line.len()
        ));
    }
    match text.parse::<f64>() {
        Ok(x) if x.abs() < MAX_F14_6 => Ok(Some(x)),
        Ok(x) if x.is_finite() => Err(format!("{what}: {text:?} does not fit an F14.6 field")),
        _ => Err(format!("{what}: cannot read {text:?}")),
    }
}

fn position_record(line: &str) -> Result<(Sat, Sp3Point), String> {
    let id = cols(line, 1, 3);
    let sat = Sat::parse(id).ok_or_else(|| format!("satellite {id:?}"))?;
    // The clock field (columns 47-60) is always written (999999.999999 when unknown): a shorter
    // line was cut.
    if line.len() < 60 {
        return Err(format!(
            "{sat}: position record cut short ({} columns, 60 expected)",
            line.len()
        ));
    }
    let coordinate = |start: usize, what: &str| {
        field(line, start, what)?.ok_or_else(|| format!("{sat}: no {what} coordinate"))
    };
    let x = coordinate(4, "x")?;
    let y = coordinate(18, "y")?;
    let z = coordinate(32, "z")?;
    let clk = field(line, 46, "clock")?;
    // All three zero: "no position" (SP3-c/d).
    let pos_m =
        (!(x == 0.0 && y == 0.0 && z == 0.0)).then_some([x * 1000.0, y * 1000.0, z * 1000.0]);
    let clock_s = clk.filter(|c| c.abs() < 999_999.0).map(|c| c * 1e-6);
    Ok((sat, Sp3Point { pos_m, clock_s }))
}

/// Reports a run of lines that are no SP3 record (first line, count).
fn report_stray(sp3: &mut Sp3, stray: &mut Option<(u64, usize)>) {
    if let Some((first, n)) = stray.take() {
        let what = if n == 1 {
            "not an SP3 record".to_string()
        } else {
            format!("{n} lines that are no SP3 record")
        };
        sp3.skipped
            .push(ParseError::new(first, ParseErrorKind::BadRecord(what)));
    }
}

/// Reads an SP3-c/d file (already decompressed; see [`crate::open_decompressed`]).
pub fn read<R: BufRead>(reader: R) -> Result<Sp3, Error> {
    // A failing stream is a `Stream` error naming the last line read.
    let mut lines = crate::text::Lines::new(reader);
    let first = lines
        .next()?
        .ok_or_else(|| ParseError::new(1, ParseErrorKind::MissingHeaderEnd))?;
    let b = first.as_bytes();
    if b.len() < 3 || b[0] != b'#' || !matches!(b[1], b'a' | b'b' | b'c' | b'd') {
        return Err(unsupported(
            1,
            format!("not SP3: {:?}", cols(&first, 0, 20)),
        ));
    }
    let mut sp3 = Sp3 {
        version: char::from(b[1]),
        time_system: TimeSystem::Gpst,
        coordinate_system: cols(&first, 46, 5).trim().to_string(),
        agency: cols(&first, 56, 4).trim().to_string(),
        interval_s: 0.0,
        epochs: Vec::new(),
        series: BTreeMap::new(),
        skipped: Vec::new(),
    };
    let mut time_system_seen = false;
    // Header up to the first epoch line.
    let mut line = loop {
        let Some(line) = lines.next()? else {
            return Err(ParseError::new(lines.number, ParseErrorKind::MissingHeaderEnd).into());
        };
        if line.starts_with('*') {
            break line;
        }
        if line.starts_with("##") {
            sp3.interval_s = cols(&line, 24, 14)
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| bad_header(lines.number, "##", "unreadable epoch interval"))?;
        } else if line.starts_with("%c") && !time_system_seen {
            time_system_seen = true;
            let code = cols(&line, 9, 3).trim();
            sp3.time_system = match code {
                "" | "ccc" => TimeSystem::Gpst,
                c => TimeSystem::from_rinex_code(c)
                    .ok_or_else(|| bad_header(lines.number, "%c", format!("time system {c:?}")))?,
            };
        } else if line.starts_with("EOF") {
            return Err(ParseError::new(lines.number, ParseErrorKind::MissingHeaderEnd).into());
        }
    };
    // Body.
    let mut current: Option<usize> = None;
    let mut stray: Option<(u64, usize)> = None;
    loop {
        let here = lines.number;
        if line.starts_with('*') || line.starts_with('P') {
            report_stray(&mut sp3, &mut stray);
        }
        if line.starts_with('*') {
            let ordered = |t: Epoch| match sp3.epochs.last() {
                Some(last) if t.ns_since(*last) <= 0 => Err(format!(
                    "epoch {} is not after the previous one ({}); its records are skipped",
                    t.iso8601(),
                    last.iso8601()
                )),
                _ => Ok(t),
            };
            match epoch_line(&line, sp3.time_system).and_then(ordered) {
                Ok(t) => {
                    sp3.epochs.push(t);
                    current = Some(sp3.epochs.len() - 1);
                }
                Err(reason) => {
                    current = None;
                    sp3.skipped
                        .push(ParseError::new(here, ParseErrorKind::BadRecord(reason)));
                }
            }
        } else if line.starts_with('P') {
            if let Some(k) = current {
                match position_record(&line) {
                    Ok((sat, point)) => {
                        let s = sp3.series.entry(sat).or_default();
                        if s.len() > k {
                            sp3.skipped.push(ParseError::new(
                                here,
                                ParseErrorKind::BadRecord(format!(
                                    "{sat} again in the same epoch; the first record is kept"
                                )),
                            ));
                        } else {
                            s.resize(k + 1, Sp3Point::default());
                            s[k] = point;
                        }
                    }
                    Err(reason) => sp3
                        .skipped
                        .push(ParseError::new(here, ParseErrorKind::BadRecord(reason))),
                }
            }
        } else if line.starts_with("EOF") {
            break;
        } else if !(line.starts_with('V') || line.starts_with("EP") || line.starts_with("EV"))
            && !line.trim().is_empty()
        {
            // Not an SP3 record: a run of such lines is reported once.
            stray = Some(stray.map_or((here, 1), |(first, n)| (first, n + 1)));
        }
        match lines.next() {
            Ok(Some(l)) => line = l,
            Ok(None) => break,
            // A stream failing in the body (cut gzip): keep what was read, report the tail.
            Err(Error::Parse(p)) => {
                sp3.skipped.push(p);
                break;
            }
            Err(e) => return Err(e),
        }
    }
    report_stray(&mut sp3, &mut stray);
    let n = sp3.epochs.len();
    for s in sp3.series.values_mut() {
        s.resize(n, Sp3Point::default());
    }
    Ok(sp3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_values_and_bad_records() {
        let text = "#cP2023  1  1  0  0  0.00000000       3 d+D   IGS20 FIT AIUB
## 2243      0.00000000   300.00000000 59945 0.0000000000000
%c M  cc GPS ccc cccc cccc cccc cccc ccccc ccccc ccccc ccccc
*  2023  1  1  0  0  0.00000000
PG01  13294.139155 -16851.109420  15098.239689    230.219510
PE05      0.000000      0.000000      0.000000     12.000000
*  2023  1  1  0  5 xx.00000000
PG01  13294.139155 -16851.109420  15098.239689    230.219510
*  2023  1  1  0 10  0.00000000
PG01  13294.139155 -16851.1O9420  15098.239689    230.219510
PE05  13294.139155 -16851.109420  15098.239689 999999.999999
EOF
";
        let sp3 = read(text.as_bytes()).expect("header is fine");
        assert_eq!(sp3.version, 'c');
        assert_eq!(sp3.interval_s, 300.0);
        assert_eq!(sp3.epochs.len(), 2);
        assert_eq!(sp3.skipped.len(), 2);
        assert_eq!(sp3.skipped[0].line, 7);
        assert_eq!(sp3.skipped[1].line, 10);
        let e05 = sp3.series(Sat::parse("E05").expect("id")).expect("E05");
        assert_eq!(e05[0].pos_m, None);
        assert_eq!(e05[0].clock_s, Some(12e-6));
        assert!(e05[1].pos_m.is_some());
        assert_eq!(e05[1].clock_s, None);
        let g01 = sp3.series(Sat::parse("G01").expect("id")).expect("G01");
        assert_eq!(g01[1], Sp3Point::default());
        assert!(read(&b"not sp3\n"[..]).is_err());
        assert!(read(&b"#dP2023\n"[..]).is_err());
    }

    const TWO_EPOCHS: &str = "#dP2023  1  1  0  0  0.00000000       2 d+D   IGS20 FIT AIUB
## 2243      0.00000000   300.00000000 59945 0.0000000000000
%c M  cc GPS ccc cccc cccc cccc cccc ccccc ccccc ccccc ccccc
*  2023  1  1  0  0  0.00000000
PG01  13294.139155 -16851.109420  15098.239689    230.219510
PG02 -18080.470690  28877.973878 -20279.632755    -12.500000
*  2023  1  1  0  5  0.00000000
PG01  13295.139155 -16852.109420  15099.239689    230.219610
PG02 -18081.470690  28878.973878 -20280.632755    -12.500100
EOF
";

    /// Issue 9: a file cut inside a record never yields a shorter number or a half position:
    /// every cut point gives the full file's points, or a missing point at the last epoch (the
    /// cut record reported).
    #[test]
    fn issue_9_cut_anywhere() {
        let full = read(TWO_EPOCHS.as_bytes()).expect("valid");
        assert!(full.skipped.is_empty());
        let header_len = TWO_EPOCHS.find("\n*").expect("first epoch") + 1;
        for at in header_len + 1..TWO_EPOCHS.len() {
            let cut = read(&TWO_EPOCHS.as_bytes()[..at]).expect("header is whole");
            let n = cut.epochs.len();
            assert_eq!(cut.epochs[..], full.epochs[..n], "cut at {at}");
            for sat in full.satellites() {
                let f = full.series(sat).expect("full");
                let Some(c) = cut.series(sat) else { continue };
                for k in 0..n {
                    let whole = c[k] == f[k];
                    let missing_last = c[k] == Sp3Point::default() && k + 1 == n;
                    assert!(
                        whole || missing_last,
                        "cut at {at}: {sat} epoch {k}: {:?}",
                        c[k]
                    );
                }
            }
            let last_line = TWO_EPOCHS[..at].rsplit('\n').next().unwrap_or("");
            if last_line.starts_with('P') && last_line.len() < 60 && last_line.len() > 4 {
                assert_eq!(cut.skipped.len(), 1, "cut at {at}: {last_line:?}");
            }
        }
    }

    /// Issue 9: an epoch repeated (or going back) is reported with its records; the epochs stay
    /// strictly increasing so that interpolation never divides by a zero time step.
    #[test]
    fn issue_9_repeated_epoch_is_skipped() {
        let second = TWO_EPOCHS.find("*  2023  1  1  0  5").expect("epoch 2");
        let (head, rest) = TWO_EPOCHS.split_at(second);
        let first_block = &head[head.find("*  2023").expect("epoch 1")..];
        let text = format!("{head}{first_block}{rest}");
        let sp3 = read(text.as_bytes()).expect("header is fine");
        let full = read(TWO_EPOCHS.as_bytes()).expect("valid");
        assert_eq!(sp3.epochs, full.epochs);
        assert_eq!(sp3.skipped.len(), 1, "{:?}", sp3.skipped);
        assert_eq!(sp3.skipped[0].line, 7);
        let g01 = Sat::parse("G01").expect("id");
        assert_eq!(sp3.series(g01), full.series(g01));
    }

    /// Issue 9, fuzz finding (fuzz_sp3 seed 8, a corrupted gzip stream): a coordinate like
    /// `1e306` km became an infinite position after the km → m scaling.
    #[test]
    fn issue_9_huge_coordinate_is_a_bad_record() {
        let text = TWO_EPOCHS.replace("PG02 -18080.470690", "PG02         1e306");
        let sp3 = read(text.as_bytes()).expect("header is fine");
        assert_eq!(sp3.skipped.len(), 1, "{:?}", sp3.skipped);
        assert_eq!(sp3.skipped[0].line, 6);
        assert!(
            sp3.skipped[0].to_string().contains("F14.6"),
            "{}",
            sp3.skipped[0]
        );
        let g02 = sp3.series(Sat::parse("G02").expect("id")).expect("G02");
        assert_eq!(g02[0], Sp3Point::default());
        assert!(g02[1].pos_m.expect("epoch 2").iter().all(|x| x.is_finite()));
    }

    /// Issue 9: nothing is dropped silently: a run of lines that are no record is reported once,
    /// a satellite twice in an epoch is reported (the first record kept).
    #[test]
    fn issue_9_stray_lines_and_repeated_satellite_are_reported() {
        let text = TWO_EPOCHS
            .replace(
                "*  2023  1  1  0  5",
                "garbage\nmore garbage\n*  2023  1  1  0  5",
            )
            .replace(
                "PG02 -18080.470690  28877.973878 -20279.632755    -12.500000\n",
                "PG02 -18080.470690  28877.973878 -20279.632755    -12.500000\n\
                 PG02 -18080.000000  28877.973878 -20279.632755    -12.500000\n",
            );
        let sp3 = read(text.as_bytes()).expect("header is fine");
        let reasons: Vec<String> = sp3.skipped.iter().map(|p| p.to_string()).collect();
        assert_eq!(
            reasons,
            [
                "line 7: G02 again in the same epoch; the first record is kept",
                "line 8: 2 lines that are no SP3 record"
            ]
        );
        let full = read(TWO_EPOCHS.as_bytes()).expect("valid");
        let g02 = Sat::parse("G02").expect("id");
        assert_eq!(sp3.series(g02), full.series(g02));
    }

    /// Issue 9: a cut gzip body keeps the epochs read and reports the failure last; a
    /// non-finite epoch interval is a bad header.
    #[test]
    fn issue_9_cut_gzip_body_and_nan_interval() {
        use std::io::Write as _;
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(TWO_EPOCHS.as_bytes()).expect("in memory");
        let bytes = gz.finish().expect("in memory");
        let reader = crate::decompress(std::io::Cursor::new(bytes[..bytes.len() - 10].to_vec()))
            .expect("gzip magic");
        let sp3 = read(reader).expect("header is whole");
        let last = sp3.skipped.last().expect("reported");
        assert!(matches!(last.kind, ParseErrorKind::Stream(_)), "{last}");
        assert!(last.line >= 4, "{last}");
        assert!(!sp3.epochs.is_empty());
        let nan = TWO_EPOCHS.replace("  300.00000000", "           NaN");
        let e = read(nan.as_bytes()).expect_err("NaN interval");
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    /// Seeded byte mutations of a valid file: `read` returns, never panics.
    #[test]
    fn mutated_files_never_panic() {
        let text = "#dP2023  1  1  0  0  0.00000000       2 d+D   IGS20 FIT AIUB
## 2243      0.00000000   300.00000000 59945 0.0000000000000
%c M  cc GPS ccc cccc cccc cccc cccc ccccc ccccc ccccc ccccc
*  2023  1  1  0  0  0.00000000
PG01  13294.139155 -16851.109420  15098.239689    230.219510
*  2023  1  1  0  5  0.00000000
PG01  13294.139155 -16851.109420  15098.239689    230.219510
EOF
";
        let alphabet = b" 0123456789.-*PG%#\n\xff";
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n.max(1) as u64) as usize
        };
        for _ in 0..5000 {
            let mut bytes = text.as_bytes().to_vec();
            for _ in 0..1 + next(4) {
                let n = bytes.len();
                if n == 0 {
                    break;
                }
                match next(3) {
                    0 => bytes[next(n)] = alphabet[next(alphabet.len())],
                    1 => {
                        let a = next(n);
                        let b = (a + next(30)).min(n);
                        bytes.drain(a..b);
                    }
                    _ => bytes.truncate(next(n)),
                }
            }
            let _ = read(&bytes[..]);
        }
    }
}
