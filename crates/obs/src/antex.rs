//! ANTEX 1.3/1.4 antenna files: satellite antenna phase-centre offsets.
//!
//! [`read`] streams an ANTEX file (the IGS `igs20.atx`, an analysis centre's own) into an
//! [`AntexFile`]: per satellite antenna its PRN, SVN, block, validity interval and, per
//! frequency (`G01`, `E05`, ...), the phase-centre offset from the centre of mass in the
//! satellite body frame (x, y, z; ANTEX writes them in mm in the `NORTH / EAST / UP` record,
//! read here in m). Receiver antennas are read past and counted
//! ([`AntexFile::receiver_antennas`]); phase-centre variations (`NOAZI` and azimuth rows) and
//! RMS blocks are read past: the offsets are what a code range needs (the variations are below
//! 2 cm within a GPS satellite's 14° of nadir).
//!
//! A bad header is fatal (the version line, a file ending before `END OF HEADER`); a bad
//! satellite antenna (unreadable PRN/SVN, validity or offset, an offset of 10 m or more, no
//! frequency, a file ending inside it) is reported in [`AntexFile::skipped`] with the line of its
//! `START OF ANTENNA` and skipped. Times are GPS time, as ANTEX states.
//!
//! ```
//! let text = "     1.4            M                                       ANTEX VERSION / SYST
//! A                                                           PCV TYPE / REFANT
//!                                                             END OF HEADER
//!                                                             START OF ANTENNA
//! BLOCK IIF           G01                 G063      2011-036A TYPE / SERIAL NO
//!      2                                                      # OF FREQUENCIES
//!   2011     7    16     0     0    0.0000000                 VALID FROM
//!    G01                                                      START OF FREQUENCY
//!     394.00      0.00   1421.47                              NORTH / EAST / UP
//!    NOAZI    6.10    4.40
//!    G01                                                      END OF FREQUENCY
//!                                                             END OF ANTENNA
//! ";
//! let atx = obs::antex::read(text.as_bytes()).unwrap();
//! let a = &atx.satellites[0];
//! assert_eq!((a.sat.to_string().as_str(), a.svn.as_str()), ("G01", "G063"));
//! let g01 = a.offset_m("G01").unwrap();
//! assert!((g01[2] - 1.42147).abs() < 1e-12);
//! assert!(atx.skipped.is_empty());
//! ```

use std::io::BufRead;

use crate::error::unsupported;
use crate::time::{parse_seconds_ns, Calendar, Epoch, TimeSystem};
use crate::{Error, ParseError, ParseErrorKind, Sat};

/// The largest offset component accepted (m): satellite antennas sit within a few metres of
/// the centre of mass (GPS Block IIA z 2.8 m, the largest), so more is a damaged record.
pub const MAX_OFFSET_M: f64 = 10.0;

/// The phase-centre offset of one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyOffset {
    /// ANTEX frequency code: system letter and RINEX band number (`G01`, `E05`, `C06`).
    pub frequency: String,
    /// Offset from the centre of mass in the satellite body frame, x, y, z (m).
    pub offset_m: [f64; 3],
}

/// One satellite antenna entry.
#[derive(Debug, Clone, PartialEq)]
pub struct SatelliteAntenna {
    /// The PRN (slot) the entry applies to.
    pub sat: Sat,
    /// The space vehicle number (`G063`): the satellite itself.
    pub svn: String,
    /// Antenna (block) type, `BLOCK IIF`, `GALILEO-2`, ...
    pub antenna_type: String,
    /// Start of validity (GPS time).
    pub valid_from: Epoch,
    /// End of validity (GPS time), `None` while the entry is current.
    pub valid_until: Option<Epoch>,
    /// Offsets per frequency, in file order.
    pub offsets: Vec<FrequencyOffset>,
}

impl SatelliteAntenna {
    /// The offset (x, y, z m) of an ANTEX frequency code, when the entry has it.
    pub fn offset_m(&self, frequency: &str) -> Option<[f64; 3]> {
        self.offsets
            .iter()
            .find(|o| o.frequency == frequency)
            .map(|o| o.offset_m)
    }

    /// Whether the entry is valid at `t` (from ≤ t ≤ until).
    pub fn valid_at(&self, t: Epoch) -> bool {
        let tn = t.gpst_ns();
        self.valid_from.gpst_ns() <= tn && self.valid_until.is_none_or(|u| tn <= u.gpst_ns())
    }
}

/// An ANTEX file's satellite antennas.
#[derive(Debug, Clone)]
pub struct AntexFile {
    /// Format version (1.3, 1.4).
    pub version: f64,
    /// Satellite antenna entries in file order.
    pub satellites: Vec<SatelliteAntenna>,
    /// Receiver antennas read past.
    pub receiver_antennas: usize,
    /// Antenna entries that could not be read; they were skipped.
    pub skipped: Vec<ParseError>,
}

impl AntexFile {
    /// The entry valid for `sat` at `t` (the last in the file when entries overlap).
    pub fn satellite(&self, sat: Sat, t: Epoch) -> Option<&SatelliteAntenna> {
        self.satellites
            .iter()
            .rev()
            .find(|a| a.sat == sat && a.valid_at(t))
    }
}

fn cols(line: &str, start: usize, width: usize) -> &str {
    let a = start.min(line.len());
    let b = (start + width).min(line.len());
    line.get(a..b).unwrap_or("")
}

fn label_of(line: &str) -> &str {
    cols(line, 60, 20).trim()
}

/// `VALID FROM` / `VALID UNTIL`: year, month, day, hour, minute, seconds (GPS time).
fn validity(line: &str) -> Result<Epoch, String> {
    let t: Vec<&str> = cols(line, 0, 60).split_whitespace().collect();
    if t.len() != 6 {
        return Err(format!("validity with {} fields, 6 expected", t.len()));
    }
    let int = |i: usize| -> Result<u32, String> {
        t[i].parse::<u32>()
            .map_err(|_| format!("cannot read {:?} in the validity", t[i]))
    };
    let cal = Calendar {
        year: i32::try_from(int(0)?).map_err(|_| format!("year {:?}", t[0]))?,
        month: int(1)?,
        day: int(2)?,
        hour: int(3)?,
        minute: int(4)?,
        nanos_of_minute: parse_seconds_ns(t[5]).ok_or_else(|| format!("seconds {:?}", t[5]))?,
    };
    Epoch::from_calendar(cal, TimeSystem::Gpst).map_err(|e| e.to_string())
}

fn offset(line: &str) -> Result<[f64; 3], String> {
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        let text = cols(line, i * 10, 10).trim();
        let mm = text
            .parse::<f64>()
            .map_err(|_| format!("cannot read {text:?} as an offset (mm)"))?;
        let m = mm * 1e-3;
        if !m.is_finite() || m.abs() >= MAX_OFFSET_M {
            return Err(format!(
                "offset {text} mm is no satellite antenna offset (|x| < {MAX_OFFSET_M} m)"
            ));
        }
        *o = m;
    }
    Ok(out)
}

/// What the body reader is inside.
enum State {
    /// Between antennas.
    Outside,
    /// In a receiver antenna, or in a satellite antenna already found bad: read to its end.
    Skipping,
    /// In a satellite antenna being read (the line of its `START OF ANTENNA`).
    Satellite(u64, Partial),
}

#[derive(Default)]
struct Partial {
    ids: Option<(Sat, String, String)>,
    from: Option<Epoch>,
    until: Option<Epoch>,
    frequency: Option<String>,
    offsets: Vec<FrequencyOffset>,
}

impl Partial {
    fn finish(self) -> Result<SatelliteAntenna, String> {
        let (sat, svn, antenna_type) = self.ids.ok_or("no TYPE / SERIAL NO record")?;
        let valid_from = self.from.ok_or("no VALID FROM record")?;
        if self.offsets.is_empty() {
            return Err(format!("{sat} {svn}: no frequency with an offset"));
        }
        Ok(SatelliteAntenna {
            sat,
            svn,
            antenna_type,
            valid_from,
            valid_until: self.until,
            offsets: self.offsets,
        })
    }
}

/// `TYPE / SERIAL NO` of a satellite: the PRN in columns 21-23 and an SVN (a system letter and
/// three digits) in columns 41-44; `None` for a receiver antenna.
fn satellite_ids(line: &str) -> Option<(Sat, String, String)> {
    let svn = cols(line, 40, 10).trim();
    let b = svn.as_bytes();
    let is_svn = b.len() == 4 && b[0].is_ascii_uppercase() && b[1..].iter().all(u8::is_ascii_digit);
    if !is_svn {
        return None;
    }
    let sat = Sat::parse(cols(line, 20, 3))?;
    Some((sat, svn.to_string(), cols(line, 0, 20).trim().to_string()))
}

/// Reads an ANTEX file (already decompressed; see [`crate::open_decompressed`]).
pub fn read<R: BufRead>(reader: R) -> Result<AntexFile, Error> {
    let mut lines = crate::text::Lines::new(reader);
    let first = lines
        .next()?
        .ok_or_else(|| ParseError::new(1, ParseErrorKind::MissingHeaderEnd))?;
    let version = cols(&first, 0, 8).trim().parse::<f64>().ok();
    let version = match (version, label_of(&first)) {
        (Some(v), "ANTEX VERSION / SYST") if (1.0..2.0).contains(&v) => v,
        _ => {
            return Err(unsupported(
                1,
                format!("not an ANTEX 1.x file: {:?}", first.trim_end()),
            ))
        }
    };
    loop {
        let Some(line) = lines.next()? else {
            return Err(ParseError::new(lines.number, ParseErrorKind::MissingHeaderEnd).into());
        };
        if label_of(&line) == "END OF HEADER" {
            break;
        }
    }
    let mut atx = AntexFile {
        version,
        satellites: Vec::new(),
        receiver_antennas: 0,
        skipped: Vec::new(),
    };
    let bad = |at: u64, problem: String| {
        ParseError::new(
            at,
            ParseErrorKind::BadRecord(format!("satellite antenna skipped: {problem}")),
        )
    };
    let mut state = State::Outside;
    loop {
        let line = match lines.next() {
            Ok(Some(l)) => l,
            Ok(None) => break,
            Err(Error::Parse(p)) => {
                atx.skipped.push(p);
                break;
            }
            Err(e) => return Err(e),
        };
        let label = label_of(&line);
        state = match (state, label) {
            (State::Satellite(at, _), "START OF ANTENNA") => {
                atx.skipped
                    .push(bad(at, "no END OF ANTENNA before the next antenna".into()));
                State::Satellite(lines.number, Partial::default())
            }
            (_, "START OF ANTENNA") => State::Satellite(lines.number, Partial::default()),
            (State::Satellite(at, p), "END OF ANTENNA") => {
                match p.finish() {
                    Ok(a) => atx.satellites.push(a),
                    Err(problem) => atx.skipped.push(bad(at, problem)),
                }
                State::Outside
            }
            (_, "END OF ANTENNA") => State::Outside,
            (State::Satellite(at, mut p), _) => match apply(&mut p, label, &line) {
                Ok(true) => State::Satellite(at, p),
                Ok(false) => {
                    atx.receiver_antennas += 1;
                    State::Skipping
                }
                Err(problem) => {
                    atx.skipped.push(bad(lines.number, problem));
                    State::Skipping
                }
            },
            (s, _) => s,
        };
    }
    if let State::Satellite(at, _) = state {
        atx.skipped
            .push(bad(at, "the file ends inside the antenna".into()));
    }
    Ok(atx)
}

/// Applies one record to a satellite antenna being read: `Ok(false)` when the antenna turns
/// out to be a receiver antenna.
fn apply(p: &mut Partial, label: &str, line: &str) -> Result<bool, String> {
    match label {
        "TYPE / SERIAL NO" => match satellite_ids(line) {
            Some(ids) => p.ids = Some(ids),
            None => return Ok(false),
        },
        "VALID FROM" => p.from = Some(validity(line)?),
        "VALID UNTIL" => p.until = Some(validity(line)?),
        "START OF FREQUENCY" => p.frequency = Some(cols(line, 3, 3).trim().to_string()),
        "END OF FREQUENCY" => p.frequency = None,
        "NORTH / EAST / UP" => {
            let f = p
                .frequency
                .clone()
                .ok_or("NORTH / EAST / UP outside a frequency")?;
            p.offsets.push(FrequencyOffset {
                frequency: f,
                offset_m: offset(line)?,
            });
        }
        _ => {}
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str =
        "     1.4            M                                       ANTEX VERSION / SYST
                                                            END OF HEADER
";

    fn entry(prn: &str, svn: &str, from: &str, until: Option<&str>, z_mm: &str) -> String {
        let mut s = String::new();
        s += &format!("{:60}START OF ANTENNA\n", "");
        s += &format!(
            "{:<20}{:<20}{:<10}{:<10}TYPE / SERIAL NO\n",
            "BLOCK IIF", prn, svn, ""
        );
        s += &format!("{from:<60}VALID FROM\n");
        if let Some(u) = until {
            s += &format!("{u:<60}VALID UNTIL\n");
        }
        for f in ["G01", "G02"] {
            s += &format!("   {f:<57}START OF FREQUENCY\n");
            s += &format!(
                "{:>10}{:>10}{:>10}{:30}NORTH / EAST / UP\n",
                "394.00", "0.00", z_mm, ""
            );
            s += "   NOAZI    6.10    4.40\n";
            s += &format!("   {f:<57}END OF FREQUENCY\n");
        }
        s += &format!("{:60}END OF ANTENNA\n", "");
        s
    }

    fn receiver() -> String {
        let mut s = String::new();
        s += &format!("{:60}START OF ANTENNA\n", "");
        s += &format!("{:<20}{:<40}TYPE / SERIAL NO\n", "TRM59800.00     NONE", "");
        s += &format!("   {:<57}START OF FREQUENCY\n", "G01");
        s += &format!(
            "{:>10}{:>10}{:>10}{:30}NORTH / EAST / UP\n",
            "1.0", "0.5", "66.0", ""
        );
        s += &format!("   {:<57}END OF FREQUENCY\n", "G01");
        s += &format!("{:60}END OF ANTENNA\n", "");
        s
    }

    fn t(y: i32, m: u32, d: u32) -> Epoch {
        Epoch::from_calendar(Calendar::midnight(y, m, d), TimeSystem::Gpst).expect("test value")
    }

    #[test]
    fn satellites_are_read_receivers_counted_and_validity_selects() {
        let text = format!(
            "{HEADER}{}{}{}",
            entry(
                "G01",
                "G049",
                "  2009     3    24     0     0    0.0000000",
                Some("  2011     5     6    23    59   59.9999999"),
                "865.42"
            ),
            receiver(),
            entry(
                "G01",
                "G063",
                "  2011     7    16     0     0    0.0000000",
                None,
                "1421.47"
            ),
        );
        let atx = read(text.as_bytes()).expect("test value");
        assert!(atx.skipped.is_empty(), "{:?}", atx.skipped);
        assert_eq!(atx.satellites.len(), 2);
        assert_eq!(atx.receiver_antennas, 1);
        let g01 = Sat::parse("G01").expect("test value");
        assert_eq!(
            atx.satellite(g01, t(2010, 1, 1)).expect("test value").svn,
            "G049"
        );
        let now = atx.satellite(g01, t(2023, 1, 1)).expect("test value");
        assert_eq!(now.svn, "G063");
        let o = now.offset_m("G02").expect("test value");
        assert!((o[0] - 0.394).abs() < 1e-12 && (o[2] - 1.42147).abs() < 1e-12);
        assert!(atx.satellite(g01, t(2011, 6, 1)).is_none());
        assert!(atx
            .satellite(Sat::parse("G02").expect("test value"), t(2023, 1, 1))
            .is_none());
    }

    #[test]
    fn a_damaged_antenna_is_a_reported_skip_and_the_next_one_reads() {
        let good = entry(
            "G03",
            "G069",
            "  2014    10    29     0     0    0.0000000",
            None,
            "1482.26",
        );
        for damaged in [
            entry(
                "G01",
                "G063",
                "  2011     7    16     0     0    0.0000000",
                None,
                "14x1.47",
            ),
            entry(
                "G01",
                "G063",
                "  2011    13    16     0     0    0.0000000",
                None,
                "1421.47",
            ),
            entry(
                "G01",
                "G063",
                "  2011     7    16     0     0    0.0000000",
                None,
                "99999.0",
            ),
            entry(
                "G01",
                "G063",
                "  2011     7    16     0     0    0.0000000",
                None,
                "NaN",
            ),
            entry("G01", "G063", "", None, "1421.47"),
        ] {
            let text = format!("{HEADER}{damaged}{good}");
            let atx = read(text.as_bytes()).expect("test value");
            assert_eq!(atx.skipped.len(), 1, "{damaged}");
            assert_eq!(atx.satellites.len(), 1);
            assert_eq!(atx.satellites[0].svn, "G069");
        }
        // Cut inside an antenna: the complete ones are kept, the cut one reported.
        let text = format!("{HEADER}{good}{}", &good[..good.len() / 2]);
        let atx = read(text.as_bytes()).expect("test value");
        assert_eq!((atx.satellites.len(), atx.skipped.len()), (1, 1));
    }

    /// Seeded mutations of a three-antenna file (byte flips, cut lines, deleted, repeated and
    /// swapped lines): reading never panics, every entry kept has finite offsets below
    /// [`MAX_OFFSET_M`] and a frequency, every skip names a line of the input.
    #[test]
    fn mutated_files_never_panic() {
        let base = format!(
            "{HEADER}{}{}{}",
            entry(
                "G01",
                "G063",
                "  2011     7    16     0     0    0.0000000",
                None,
                "1421.47"
            ),
            receiver(),
            entry(
                "G04",
                "G074",
                "  2019    10    21     0     0    0.0000000",
                Some("  2030     1     1    23    59   59.9999999"),
                "1179.80"
            ),
        );
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = move |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n.max(1) as u64) as usize
        };
        let special = b" \n-+.0123456789GEVASTXN\x00\xff";
        for _ in 0..3000 {
            let mut lines: Vec<Vec<u8>> = base.lines().map(|l| l.as_bytes().to_vec()).collect();
            for _ in 0..1 + next(6) {
                let i = next(lines.len());
                match next(6) {
                    0 => {
                        let l = &mut lines[i];
                        if !l.is_empty() {
                            let j = next(l.len());
                            l[j] = special[next(special.len())];
                        }
                    }
                    1 => {
                        let cut = next(lines[i].len() + 1);
                        lines[i].truncate(cut);
                    }
                    2 if lines.len() > 1 => {
                        lines.remove(i);
                    }
                    3 => {
                        let l = lines[i].clone();
                        lines.insert(i, l);
                    }
                    4 => {
                        let j = next(lines.len());
                        lines.swap(i, j);
                    }
                    _ => {
                        let l = &mut lines[i];
                        let j = next(l.len() + 1);
                        l.insert(j, special[next(special.len())]);
                    }
                }
            }
            let text = lines.join(&b'\n');
            let n_lines = lines.len() as u64 + 1;
            let Ok(atx) = read(&text[..]) else { continue };
            for a in &atx.satellites {
                assert!(!a.offsets.is_empty());
                for o in &a.offsets {
                    assert!(o
                        .offset_m
                        .iter()
                        .all(|x| x.is_finite() && x.abs() < MAX_OFFSET_M));
                }
            }
            for s in &atx.skipped {
                assert!(s.line >= 1 && s.line <= n_lines, "{s}");
            }
        }
    }

    #[test]
    fn a_file_that_is_no_antex_is_refused() {
        assert!(read("     3.04           OBSERVATION DATA    M\n".as_bytes()).is_err());
        assert!(read("".as_bytes()).is_err());
        assert!(read(
            "     1.4            M                                       ANTEX VERSION / SYST\n"
                .as_bytes()
        )
        .is_err());
    }
}
