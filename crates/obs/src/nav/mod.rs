//! RINEX 2.10/2.11, 3.0x and 4.00-4.02 navigation messages.
//!
//! [`read`] streams a navigation file (any [`BufRead`]) into a [`NavFile`]: broadcast
//! [`Ephemeris`] records (GPS LNAV, Galileo I/NAV and F/NAV, BeiDou D1/D2, QZSS LNAV, NavIC,
//! GLONASS FDMA), ionosphere coefficients ([`IonoMessage`]: Klobuchar, NeQuick-G, BDGIM) from the
//! header and from RINEX 4 `ION` frames, time offsets ([`TimeOffset`]) and Earth orientation
//! ([`EarthOrientation`]).
//!
//! - A bad header is fatal; a bad record is reported in [`NavFile::skipped`] (with its line) and
//!   skipped. A value cut by the end of its line (a truncated file) makes its record bad; a
//!   stream that fails inside the body (cut gzip) ends the file with a last `skipped` entry. Messages that are recognised but not decoded (GPS/QZSS CNAV, CNAV2, BeiDou
//!   CNV1-3, SBAS) are counted in [`NavFile::ignored`]; the T_GD and inter-signal corrections of
//!   GPS/QZSS CNAV records are kept in [`NavFile::inter_signal`].
//! - Merged files (IGS `BRDC`): header lines repeated inside the body are merged into the header;
//!   identical ephemerides are kept once ([`NavFile::duplicates`] counts the others). Stale
//!   ephemerides are kept: choosing among them is the orbit store's job (crate `pvt`).
//!
//! ```
//! let text = "     3.05           N: GNSS NAV DATA    G: GPS              RINEX VERSION / TYPE
//!                                                             END OF HEADER
//! G05 2023 01 01 00 00 00-1.102401874960e-04-1.477928890380e-12 0.000000000000e+00
//!      7.800000000000e+01-1.765625000000e+01 4.385896975930e-09 2.380218446040e+00
//!     -9.685754776000e-07 5.815390497450e-03 8.678063750270e-06 5.153587350850e+03
//!      0.000000000000e+00 6.891787052150e-08-3.965148021470e-01-1.136213541030e-07
//!      9.642199034240e-01 2.149062500000e+02 1.138172278200e+00-7.865327622470e-09
//!      3.285851154600e-10 1.000000000000e+00 2.243000000000e+03 0.000000000000e+00
//!      2.000000000000e+00 0.000000000000e+00-1.117587089540e-08 7.800000000000e+01
//!      0.999900000000e+09 4.000000000000e+00
//! ";
//! let nav = obs::nav::read(text.as_bytes()).unwrap();
//! assert_eq!(nav.ephemerides.len(), 1);
//! assert_eq!(nav.ephemerides[0].sat().to_string(), "G05");
//! ```

use std::collections::{BTreeMap, HashMap};
use std::io::BufRead;

use crate::error::{bad_header, unsupported};
use crate::time::{parse_seconds_ns, Calendar, Epoch, TimeSystem};
use crate::{Constellation, Error, ParseError, ParseErrorKind, Sat};

mod ephemeris;
mod rinex2;
mod rinex3;
mod rinex4;
pub mod writer;

pub use ephemeris::{
    is_beidou_geo, resolve_sow, Ephemeris, GlonassEphemeris, KeplerEphemeris, NavMessage,
};

/// Ionosphere model coefficients.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum IonoCoefficients {
    /// Klobuchar α (s, s/semicircle, ...) and β (s, s/semicircle, ...) (GPS, QZSS, BeiDou, NavIC).
    Klobuchar {
        /// α0..α3.
        alpha: [f64; 4],
        /// β0..β3.
        beta: [f64; 4],
    },
    /// Galileo NeQuick-G effective ionisation level coefficients ai0..ai2 and the disturbance
    /// flags.
    NequickG {
        /// ai0 (sfu), ai1 (sfu/deg), ai2 (sfu/deg²).
        ai: [f64; 3],
        /// Ionospheric disturbance flags (region bits), 0 when absent.
        flags: u32,
    },
    /// BeiDou global ionosphere model (BDGIM) α1..α9 (TECu).
    Bdgim {
        /// α1..α9.
        alpha: [f64; 9],
    },
}

/// One set of ionosphere coefficients, from the header or from a RINEX 4 `ION` frame.
#[derive(Debug, Clone, PartialEq)]
pub struct IonoMessage {
    /// The constellation whose message it is.
    pub system: Constellation,
    /// The transmitting satellite, when known.
    pub source: Option<Sat>,
    /// Transmission time (RINEX 4 frames), when known.
    pub time: Option<Epoch>,
    /// The coefficients.
    pub coefficients: IonoCoefficients,
}

/// A time-scale offset: `a0 + a1 (t - t_ref) + a2 (t - t_ref)²` (s), e.g. `GPUT` (GPS - UTC),
/// `GAGP` (GST - GPST), `BDGA`.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeOffset {
    /// The RINEX code of the pair (`GPUT`, `GAGP`, `GLGP`, `BDUT`, ...).
    pub kind: String,
    /// The transmitting satellite (RINEX 4), when known.
    pub source: Option<Sat>,
    /// Reference time t_ref, when given.
    pub reference: Option<Epoch>,
    /// a0 (s).
    pub a0_s: f64,
    /// a1 (s/s).
    pub a1_s_per_s: f64,
    /// a2 (s/s²).
    pub a2_s_per_s2: f64,
}

/// Earth orientation parameters of a RINEX 4 `EOP` frame.
#[derive(Debug, Clone, PartialEq)]
pub struct EarthOrientation {
    /// The transmitting satellite.
    pub source: Option<Sat>,
    /// Transmission time of the frame.
    pub time: Epoch,
    /// Pole x: value (arcsec), rate (arcsec/day), acceleration (arcsec/day²).
    pub xp_arcsec: [f64; 3],
    /// Pole y: value (arcsec), rate (arcsec/day), acceleration (arcsec/day²).
    pub yp_arcsec: [f64; 3],
    /// UT1 - UTC: value (s), rate (s/day), acceleration (s/day²).
    pub dut1_s: [f64; 3],
    /// Reference time t_EOP as seconds of week of its system.
    pub reference_sow_s: f64,
}

/// The group-delay terms of a GPS or QZSS CNAV message (RINEX 4 `> EPH G01 CNAV` records,
/// broadcast orbit 6 and 7; IS-GPS-200 §30.3.3.3.1.1, IS-GPS-705 §20.3.3.3.1.2). The orbit of
/// such a record is not decoded (the LNAV one serves); these terms are what LNAV lacks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterSignalCorrections {
    /// The satellite.
    pub sat: Sat,
    /// Clock reference time toc (the record's epoch, GPST or QZSST).
    pub toc: Epoch,
    /// T_GD (s).
    pub tgd_s: f64,
    /// ISC_L1C/A (s): t_L1P(Y) − t_L1C/A.
    pub isc_l1ca_s: f64,
    /// ISC_L2C (s): t_L1P(Y) − t_L2C.
    pub isc_l2c_s: f64,
    /// ISC_L5I5 (s).
    pub isc_l5i5_s: f64,
    /// ISC_L5Q5 (s).
    pub isc_l5q5_s: f64,
}

/// Header of a navigation file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NavHeader {
    /// Format version × 100 (210, 211, 304, 305, 400, 401, 402).
    pub version_x100: u32,
    /// The file's constellation, `None` for mixed files.
    pub system: Option<Constellation>,
    /// Leap seconds (GPST - UTC) when the header gives them.
    pub leap_seconds: Option<i32>,
    /// Header lines met again inside the body (merged files) and merged in.
    pub repeated_header_lines: usize,
}

/// Everything read from a navigation file.
#[derive(Debug, Clone, Default)]
pub struct NavFile {
    /// The header.
    pub header: NavHeader,
    /// Decoded ephemerides, in file order (identical repeats removed).
    pub ephemerides: Vec<Ephemeris>,
    /// Ionosphere coefficients from the header (no time) and from `ION` frames.
    pub ionosphere: Vec<IonoMessage>,
    /// Time offsets from `TIME SYSTEM CORR` / `DELTA-UTC` header lines and `STO` frames.
    pub time_offsets: Vec<TimeOffset>,
    /// Earth orientation from `EOP` frames.
    pub earth_orientation: Vec<EarthOrientation>,
    /// Records that could not be read, with their first line and the reason; they were skipped.
    pub skipped: Vec<ParseError>,
    /// Records recognised but not decoded, counted by kind (`EPH G CNAV`, `EPH S SBAS`, ...).
    /// GPS and QZSS CNAV records are counted here too (their orbits are not decoded) and their
    /// group-delay terms kept in [`NavFile::inter_signal`].
    pub ignored: BTreeMap<String, usize>,
    /// The T_GD and ISC terms of GPS and QZSS CNAV records (RINEX 4), in file order.
    pub inter_signal: Vec<InterSignalCorrections>,
    /// Ephemerides dropped because an identical one was already read.
    pub duplicates: usize,
}

impl NavFile {
    /// The header Klobuchar coefficients of `system` (GPS `GPSA/GPSB` or `ION ALPHA/BETA`,
    /// QZSS, the first BeiDou set, NavIC); `None` when absent.
    pub fn header_klobuchar(&self, system: Constellation) -> Option<([f64; 4], [f64; 4])> {
        self.ionosphere.iter().find_map(|m| match m.coefficients {
            IonoCoefficients::Klobuchar { alpha, beta }
                if m.system == system && m.time.is_none() =>
            {
                Some((alpha, beta))
            }
            _ => None,
        })
    }
}

/// Reads a whole navigation file from `reader` (already decompressed; see
/// [`crate::open_decompressed`]). Fatal on a bad header or a stream error inside it (a
/// [`ParseErrorKind::Stream`] error naming the last line read). A stream that fails in the body
/// (a cut gzip file) ends the file: the records read so far are kept and the failure is the last
/// entry of [`NavFile::skipped`].
pub fn read<R: BufRead>(reader: R) -> Result<NavFile, Error> {
    read_with(reader, &ReadOptions::default())
}

/// What [`read_with`] decodes.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct ReadOptions {
    /// Decode the ephemerides of these constellations only (`None`: all). Records of the others
    /// are recognised by their first line and counted in [`NavFile::ignored`] as
    /// `not requested G` (etc.), without being decoded or checked: a merged daily file is
    /// mostly SBAS, GLONASS and BeiDou records that a GPS + Galileo solution never reads.
    /// Ionosphere, time-offset and EOP messages are always decoded.
    pub systems: Option<Vec<Constellation>>,
}

impl ReadOptions {
    /// Decode every constellation.
    pub fn all() -> ReadOptions {
        ReadOptions::default()
    }

    /// Decode the ephemerides of `systems` only.
    pub fn systems(systems: &[Constellation]) -> ReadOptions {
        ReadOptions {
            systems: Some(systems.to_vec()),
        }
    }
}

/// [`read`], decoding only what `options` asks for.
pub fn read_with<R: BufRead>(reader: R, options: &ReadOptions) -> Result<NavFile, Error> {
    let mut lines = Lines::new(reader);
    let mut nav = NavFile::default();
    let mut state = HeaderState::default();
    // Header.
    let first = lines
        .next_line()?
        .ok_or_else(|| ParseError::new(1, ParseErrorKind::MissingHeaderEnd))?;
    nav.header = parse_version_line(&first, 1)?;
    let version = nav.header.version_x100;
    loop {
        let Some(line) = lines.next_line()? else {
            return Err(ParseError::new(lines.number, ParseErrorKind::MissingHeaderEnd).into());
        };
        let label = header_label(&line);
        if label == "END OF HEADER" {
            break;
        }
        apply_header_line(&mut nav, &mut state, &line, label, lines.number, version)?;
    }
    // Body.
    let mut body = Body {
        nav,
        state,
        seen: HashMap::new(),
        version,
        file_system: None,
        orphans: None,
        systems: options.systems.clone(),
    };
    body.file_system = body.nav.header.system;
    let mut pending: Vec<String> = Vec::new();
    let mut pending_line = 0u64;
    // Inside a record of a constellation not asked for: its lines are dropped unread.
    let mut skipping = false;
    loop {
        let line = match lines.next_raw() {
            Ok(true) => {
                if skipping {
                    let raw = &lines.buf;
                    let label = std::str::from_utf8(raw.get(60..).unwrap_or(&[]))
                        .map(|l| l.get(..20).unwrap_or(l).trim())
                        .unwrap_or("");
                    if !body.starts_record_bytes(raw) && !is_known_header_label(label) {
                        continue;
                    }
                    skipping = false;
                }
                lines.text()
            }
            Ok(false) => break,
            // A stream that fails in the body (cut or corrupt gzip): keep what was read, report
            // the tail as skipped after the last good line.
            Err(Error::Parse(p)) => {
                body.flush(&mut pending, pending_line);
                body.nav.skipped.push(p);
                break;
            }
            Err(e) => return Err(e),
        };
        let number = lines.number;
        let label = header_label(&line);
        if is_known_header_label(label) {
            body.flush(&mut pending, pending_line);
            if label == "END OF HEADER" || label == "RINEX VERSION / TYPE" {
                body.nav.header.repeated_header_lines += 1;
                continue;
            }
            body.nav.header.repeated_header_lines += 1;
            // A malformed repeated header line inside the body is a bad record, not fatal.
            if let Err(e) = apply_header_line(
                &mut body.nav,
                &mut body.state,
                &line,
                label,
                number,
                version,
            ) {
                match e {
                    Error::Parse(p) => body.nav.skipped.push(p),
                    other => return Err(other),
                }
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        if body.starts_record(&line) {
            body.flush(&mut pending, pending_line);
            pending_line = number;
            if let Some(system) = body.unrequested_system(&line) {
                *body
                    .nav
                    .ignored
                    .entry(format!("not requested {}", system.letter()))
                    .or_insert(0) += 1;
                skipping = true;
                continue;
            }
        } else if pending.len() >= MAX_RECORD_LINES {
            // A record that does not end (garbage, or a body of another format): reported once,
            // and the lines up to the next record are counted, not kept.
            pending.clear();
            body.nav.skipped.push(ParseError::new(
                pending_line,
                ParseErrorKind::BadRecord(format!("record longer than {MAX_RECORD_LINES} lines")),
            ));
            body.orphans = Some((number, 1));
            continue;
        } else if pending.is_empty() {
            body.orphans = Some(match body.orphans {
                Some((first, n)) => (first, n + 1),
                None => (number, 1),
            });
            continue;
        }
        pending.push(line);
    }
    body.flush(&mut pending, pending_line);
    Ok(body.nav)
}

/// Header information kept while reading (pending Klobuchar α waiting for its β).
#[derive(Default)]
struct HeaderState {
    alpha: HashMap<(String, Option<Sat>), [f64; 4]>,
}

struct Body {
    nav: NavFile,
    state: HeaderState,
    seen: HashMap<DedupKey, usize>,
    version: u32,
    file_system: Option<Constellation>,
    /// A run of continuation lines outside any record: its first line and length.
    orphans: Option<(u64, usize)>,
    /// Constellations whose ephemerides are decoded (`None`: all).
    systems: Option<Vec<Constellation>>,
}

/// Longest record accepted (RINEX 4 BeiDou CNV1 frames have 11 lines with the `>` line).
const MAX_RECORD_LINES: usize = 16;

/// What makes two ephemerides "identical" (bit patterns of the defining values).
#[derive(Hash, PartialEq, Eq)]
struct DedupKey {
    sat: Sat,
    message: NavMessage,
    toc_ns: i64,
    values: [u64; 4],
}

fn dedup_key(e: &Ephemeris) -> DedupKey {
    match e {
        Ephemeris::Kepler(k) => DedupKey {
            sat: k.sat,
            message: k.message,
            toc_ns: k.toc.ns(),
            values: [
                k.af0_s.to_bits(),
                k.m0_rad.to_bits(),
                k.sqrt_a_sqrt_m.to_bits() ^ u64::from(k.iode),
                k.toe.ns() as u64 ^ k.omega0_rad.to_bits(),
            ],
        },
        Ephemeris::Glonass(g) => DedupKey {
            sat: g.sat,
            message: NavMessage::GloFdma,
            toc_ns: g.toc.ns(),
            values: [
                g.pos_m[0].to_bits(),
                g.pos_m[1].to_bits(),
                g.pos_m[2].to_bits(),
                g.minus_tau_n_s.to_bits(),
            ],
        },
    }
}

impl Body {
    fn starts_record(&self, line: &str) -> bool {
        self.starts_record_bytes(line.as_bytes())
    }

    fn starts_record_bytes(&self, b: &[u8]) -> bool {
        if self.version >= 400 {
            b.first() == Some(&b'>')
        } else if self.version >= 300 {
            b.first().is_some_and(|c| c.is_ascii_alphabetic())
        } else {
            b.iter().take(3).any(|c| *c != b' ')
        }
    }

    /// The constellation of an ephemeris record starting with `first` when it was not asked
    /// for (records whose system cannot be told are decoded, and judged, as usual).
    fn unrequested_system(&self, first: &str) -> Option<Constellation> {
        let wanted = self.systems.as_ref()?;
        let letter = if self.version >= 400 {
            if cols(first, 2, 3) != "EPH" {
                return None;
            }
            cols(first, 6, 1)
        } else if self.version >= 300 {
            cols(first, 0, 1)
        } else {
            return self.file_system.filter(|s| !wanted.contains(s));
        };
        let system = letter.chars().next().and_then(Constellation::from_letter)?;
        (!wanted.contains(&system)).then_some(system)
    }

    fn flush(&mut self, pending: &mut Vec<String>, line: u64) {
        if let Some((first, n)) = self.orphans.take() {
            let what = if n == 1 {
                "continuation line outside a record".to_string()
            } else {
                format!("{n} continuation lines outside a record")
            };
            self.nav
                .skipped
                .push(ParseError::new(first, ParseErrorKind::BadRecord(what)));
        }
        if pending.is_empty() {
            return;
        }
        if let Some(system) = self.unrequested_system(&pending[0]) {
            *self
                .nav
                .ignored
                .entry(format!("not requested {}", system.letter()))
                .or_insert(0) += 1;
            pending.clear();
            return;
        }
        let result = if self.version >= 400 {
            rinex4::decode_frame(self, pending, line)
        } else if self.version >= 300 {
            rinex3::decode_record(pending)
        } else {
            rinex2::decode_record(pending, self.file_system).map(|e| e.map(Decoded::Eph))
        };
        match result {
            Ok(Some(Decoded::Eph(eph))) => self.push_ephemeris(eph),
            Ok(Some(Decoded::Ignored(kind))) => *self.nav.ignored.entry(kind).or_insert(0) += 1,
            Ok(None) => {}
            Err(reason) => self
                .nav
                .skipped
                .push(ParseError::new(line, ParseErrorKind::BadRecord(reason))),
        }
        pending.clear();
    }

    fn push_ephemeris(&mut self, eph: Ephemeris) {
        let key = dedup_key(&eph);
        if let Some(&i) = self.seen.get(&key) {
            self.nav.duplicates += 1;
            // Keep the earliest known transmission of identical content.
            let old = &mut self.nav.ephemerides[i];
            let earlier = match (eph.transmission(), old.transmission()) {
                (Some(new), Some(o)) => new < o,
                (Some(_), None) => false,
                _ => false,
            };
            if earlier {
                *old = eph;
            }
            return;
        }
        self.seen.insert(key, self.nav.ephemerides.len());
        self.nav.ephemerides.push(eph);
    }
}

/// The outcome of decoding one record (short-lived: the size difference does not matter).
#[allow(clippy::large_enum_variant)]
pub(crate) enum Decoded {
    /// An ephemeris.
    Eph(Ephemeris),
    /// A recognised record that is not decoded, by kind.
    Ignored(String),
}

/// Line reader: counts lines, strips the end of line, replaces non-ASCII bytes by `?` so that
/// fixed columns stay byte columns.
struct Lines<R> {
    reader: R,
    number: u64,
    buf: Vec<u8>,
}

impl<R: BufRead> Lines<R> {
    fn new(reader: R) -> Self {
        Lines {
            reader,
            number: 0,
            buf: Vec::with_capacity(128),
        }
    }

    /// The next line; a failing stream is a [`ParseErrorKind::Stream`] error naming the last line
    /// read.
    fn next_line(&mut self) -> Result<Option<String>, Error> {
        Ok(if self.next_raw()? {
            Some(self.text())
        } else {
            None
        })
    }

    /// The next line into `buf`, without its line end; `false` at the end of the stream.
    fn next_raw(&mut self) -> Result<bool, Error> {
        self.buf.clear();
        let n = self
            .reader
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| ParseError::new(self.number, ParseErrorKind::Stream(e.to_string())))?;
        if n == 0 {
            return Ok(false);
        }
        self.number += 1;
        while matches!(self.buf.last(), Some(b'\n' | b'\r')) {
            self.buf.pop();
        }
        Ok(true)
    }

    /// The line in `buf` as text.
    fn text(&self) -> String {
        // Navigation files are ASCII: copied as they are (a vectorised check), other bytes
        // shown as `?` (the fixed columns stay where they are).
        match std::str::from_utf8(&self.buf) {
            Ok(text) if self.buf.is_ascii() => text.to_owned(),
            _ => self
                .buf
                .iter()
                .map(|&b| if b.is_ascii() { char::from(b) } else { '?' })
                .collect(),
        }
    }
}

/// Columns `start..start+width` of an ASCII line (clamped; empty past the end).
pub(crate) fn cols(line: &str, start: usize, width: usize) -> &str {
    let len = line.len();
    let a = start.min(len);
    let b = (start + width).min(len);
    line.get(a..b).unwrap_or("")
}

/// Largest magnitude accepted for any navigation value: no broadcast quantity comes near it (the
/// "unknown" marker is 0.9999e9), and everything computed from values below it stays finite.
pub(crate) const MAX_NAV_VALUE: f64 = 1e15;

/// A RINEX floating-point field: blank → `None`; `D`/`d` exponents accepted; non-finite values
/// and values of magnitude ≥ [`MAX_NAV_VALUE`] refused.
pub(crate) fn number(text: &str) -> Result<Option<f64>, String> {
    let t = text.trim_ascii();
    if t.is_empty() {
        return Ok(None);
    }
    // Fortran `D` exponents: swapped for `E` in a stack copy (fields are 19 wide), so the
    // common case allocates nothing.
    let mut buf = [0u8; 32];
    let parsed = if t.len() <= buf.len() && t.bytes().any(|b| b == b'D' || b == b'd') {
        for (dst, b) in buf.iter_mut().zip(t.bytes()) {
            *dst = if b == b'D' || b == b'd' { b'E' } else { b };
        }
        std::str::from_utf8(&buf[..t.len()])
            .map_err(|_| format!("cannot read {t:?} as a number"))?
            .parse::<f64>()
    } else {
        t.replace(['D', 'd'], "E").parse::<f64>()
    };
    match parsed {
        Ok(x) if x.abs() < MAX_NAV_VALUE => Ok(Some(x)),
        Ok(x) if x.is_finite() => Err(format!("value {t:?} out of range")),
        _ => Err(format!("cannot read {t:?} as a number")),
    }
}

/// A 19-wide record field at `start`. Values are right-aligned, so a line that ends inside a
/// non-blank field was cut there (a truncated file): `1.234567890123D+05` cut to `1.2345` would
/// otherwise read as a different number.
pub(crate) fn field19(line: &str, start: usize) -> Result<Option<f64>, String> {
    let text = cols(line, start, 19);
    if line.len() < start + 19 && !text.trim_ascii().is_empty() {
        return Err(format!(
            "value {:?} cut by the end of the line (column {})",
            text.trim(),
            line.len()
        ));
    }
    number(text)
}

/// Values of a record: three on the first line from column `first_col`, then four per
/// continuation line from column `indent`, all 19 wide.
pub(crate) fn record_values(
    lines: &[String],
    first_col: usize,
    indent: usize,
) -> Result<Vec<Option<f64>>, String> {
    let mut v = Vec::with_capacity(3 + 4 * lines.len());
    if let Some(first) = lines.first() {
        for j in 0..3 {
            v.push(field19(first, first_col + 19 * j)?);
        }
    }
    for line in lines.iter().skip(1) {
        for j in 0..4 {
            v.push(field19(line, indent + 19 * j)?);
        }
    }
    Ok(v)
}

/// A calendar epoch from whitespace-separated `year month day hour minute second` tokens, on
/// `system`'s clock; two-digit years map to 1980-2079.
pub(crate) fn epoch_from_tokens(text: &str, system: TimeSystem) -> Result<Epoch, String> {
    let tokens: Vec<&str> = text.split_whitespace().collect();
    if tokens.len() != 6 {
        return Err(format!("epoch {:?}: expected 6 fields", text.trim()));
    }
    let int = |i: usize| -> Result<i64, String> {
        tokens[i]
            .parse::<i64>()
            .map_err(|_| format!("epoch field {:?} is not an integer", tokens[i]))
    };
    let mut year = int(0)?;
    if (0..100).contains(&year) {
        year += if year < 80 { 2000 } else { 1900 };
    }
    let sec_ns =
        parse_seconds_ns(tokens[5]).ok_or_else(|| format!("epoch seconds {:?}", tokens[5]))?;
    let (month, day, hour, minute) = (int(1)?, int(2)?, int(3)?, int(4)?);
    let small = |x: i64| u32::try_from(x).map_err(|_| format!("epoch field {x} out of range"));
    let cal = Calendar {
        year: i32::try_from(year).map_err(|_| "epoch year out of range".to_string())?,
        month: small(month)?,
        day: small(day)?,
        hour: small(hour)?,
        minute: small(minute)?,
        nanos_of_minute: sec_ns,
    };
    Epoch::from_calendar(cal, system).map_err(|e| e.to_string())
}

fn header_label(line: &str) -> &str {
    cols(line, 60, 20).trim()
}

fn is_known_header_label(label: &str) -> bool {
    matches!(
        label,
        "RINEX VERSION / TYPE"
            | "PGM / RUN BY / DATE"
            | "COMMENT"
            | "IONOSPHERIC CORR"
            | "TIME SYSTEM CORR"
            | "LEAP SECONDS"
            | "ION ALPHA"
            | "ION BETA"
            | "DELTA-UTC: A0,A1,T,W"
            | "CORR TO SYSTEM TIME"
            | "D-UTC A0,A1,T,W,S,U"
            | "MERGED FILE"
            | "DOI"
            | "LICENSE OF USE"
            | "STATION INFORMATION"
            | "END OF HEADER"
    )
}

fn parse_version_line(line: &str, number: u64) -> Result<NavHeader, Error> {
    const LABEL: &str = "RINEX VERSION / TYPE";
    if header_label(line).starts_with("CRINEX VERS") {
        return Err(unsupported(
            number,
            "a Hatanaka-compressed (CRINEX) observation file, not navigation".into(),
        ));
    }
    if header_label(line) != LABEL {
        return Err(unsupported(
            number,
            format!("first line is not {LABEL:?}: {:?}", line.trim_end()),
        ));
    }
    let version: f64 = cols(line, 0, 9)
        .trim()
        .parse()
        .map_err(|_| bad_header(number, LABEL, "unreadable version"))?;
    let version_x100 = (version * 100.0).round() as u32;
    let kind = cols(line, 20, 1).chars().next().unwrap_or(' ');
    let system = if version_x100 < 300 {
        match kind {
            // RINEX 2.12 (QZSS draft): `N` with the system letter in column 41.
            'N' => match cols(line, 40, 1).chars().next() {
                Some('J') => Some(Constellation::Qzss),
                _ => Some(Constellation::Gps),
            },
            'G' => Some(Constellation::Glonass),
            'H' => Some(Constellation::Sbas),
            'E' => Some(Constellation::Galileo),
            _ => {
                return Err(unsupported(
                    number,
                    format!("RINEX {version} file type {kind:?} is not navigation"),
                ))
            }
        }
    } else {
        if kind != 'N' {
            return Err(unsupported(
                number,
                format!("RINEX {version} file type {kind:?} is not navigation"),
            ));
        }
        match cols(line, 40, 1).chars().next().unwrap_or('M') {
            'M' | ' ' => None,
            c => Constellation::from_letter(c),
        }
    };
    if !(200..500).contains(&version_x100) {
        return Err(unsupported(number, format!("RINEX version {version}")));
    }
    Ok(NavHeader {
        version_x100,
        system,
        leap_seconds: None,
        repeated_header_lines: 0,
    })
}

fn apply_header_line(
    nav: &mut NavFile,
    state: &mut HeaderState,
    line: &str,
    label: &str,
    number: u64,
    version: u32,
) -> Result<(), Error> {
    match label {
        "LEAP SECONDS" => {
            if let Some(tok) = cols(line, 0, 6).split_whitespace().next() {
                let leap: i32 = tok
                    .parse()
                    .map_err(|_| bad_header(number, label, "unreadable leap seconds"))?;
                nav.header.leap_seconds = Some(leap);
            }
        }
        "ION ALPHA" | "ION BETA" | "DELTA-UTC: A0,A1,T,W" | "CORR TO SYSTEM TIME" => {
            rinex2::header_line(nav, state, line, label)
                .map_err(|p| bad_header(number, label, p))?;
        }
        "IONOSPHERIC CORR" | "TIME SYSTEM CORR" => {
            rinex3::header_line(nav, state, line, label)
                .map_err(|p| bad_header(number, label, p))?;
        }
        _ => {}
    }
    let _ = version;
    Ok(())
}

/// Pushes an iono message unless an identical one is already there (repeated header lines).
fn push_iono(nav: &mut NavFile, m: IonoMessage) {
    if !nav.ionosphere.contains(&m) {
        nav.ionosphere.push(m);
    }
}

/// Pushes a time offset unless an identical one is already there.
fn push_time_offset(nav: &mut NavFile, t: TimeOffset) {
    if !nav.time_offsets.contains(&t) {
        nav.time_offsets.push(t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_with_d_exponent_and_blanks() {
        assert_eq!(number(" 7.874774746600D-04"), Ok(Some(7.874774746600e-4)));
        assert_eq!(number("-5.911715561520d-12"), Ok(Some(-5.911715561520e-12)));
        assert_eq!(number("                   "), Ok(None));
        assert_eq!(number(" .999999999999e+09"), Ok(Some(0.999999999999e9)));
        assert!(number("1.2.3").is_err());
        assert!(number("nan").is_err());
        // Issue 9: huge values would overflow to infinity downstream (af0 · c, squares).
        assert!(number(" 1.0D+300").is_err());
        assert_eq!(number(" 0.999900000000e+09"), Ok(Some(0.9999e9)));
    }

    #[test]
    fn epochs_from_two_and_four_digit_years() {
        let e = epoch_from_tokens(" 5  4  2  2  0  0.0", TimeSystem::Gpst).expect("epoch");
        assert_eq!(e.iso8601(), "2005-04-02T02:00:00");
        let e = epoch_from_tokens("2023 01 01 00 00 00", TimeSystem::Gpst).expect("epoch");
        assert_eq!(e.iso8601(), "2023-01-01T00:00:00");
        assert!(epoch_from_tokens("2023 13 01 00 00 00", TimeSystem::Gpst).is_err());
        assert!(epoch_from_tokens("2023 01 01 00 00", TimeSystem::Gpst).is_err());
    }

    #[test]
    fn empty_and_foreign_files_are_errors() {
        assert!(read(&b""[..]).is_err());
        let obs =
            "     3.04           OBSERVATION DATA    M                   RINEX VERSION / TYPE\n";
        assert!(read(obs.as_bytes()).is_err());
        let crinex =
            "3.0                 COMPACT RINEX FORMAT                    CRINEX VERS   / TYPE\n";
        let e = read(crinex.as_bytes()).expect_err("CRINEX");
        assert!(
            e.to_string().contains("observation file, not navigation"),
            "{e}"
        );
        let unterminated =
            "     3.04           N: GNSS NAV DATA    M                   RINEX VERSION / TYPE\n";
        assert!(read(unterminated.as_bytes()).is_err());
    }

    /// Issue 9: a file cut inside a value must not yield a shorter number. The GPS sample's
    /// first record loses the end of its last value; the record is reported, not decoded.
    #[test]
    fn issue_9_value_cut_by_end_of_file_is_reported() {
        let full = super::rinex2::tests::GPS;
        let at = full
            .find("    4.329780000000D+05")
            .expect("last value of record 1")
            + 10;
        let nav = read(&full.as_bytes()[..at]).expect("header is fine");
        assert!(nav.ephemerides.is_empty(), "{:?}", nav.ephemerides);
        assert_eq!(nav.skipped.len(), 1);
        assert_eq!(nav.skipped[0].line, 5);
        assert!(
            nav.skipped[0]
                .to_string()
                .contains("cut by the end of the line"),
            "{}",
            nav.skipped[0]
        );
        // Cut at the end of that value's line: the record is whole.
        let at = full.find("D+05\n 7").expect("end of record 1") + 5;
        let nav = read(&full.as_bytes()[..at]).expect("header is fine");
        assert_eq!(nav.ephemerides.len(), 1);
        assert!(nav.skipped.is_empty(), "{:?}", nav.skipped);
    }

    /// Issue 9 (fuzz finding class): a reference week that does not fit an epoch is a bad header
    /// line, not an integer overflow.
    #[test]
    fn issue_9_time_offset_week_out_of_range() {
        let text =
            "     3.05           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE
GPUT -1.8626451492E-09 6.217248938E-15 23347299999          TIME SYSTEM CORR
                                                            END OF HEADER
";
        let e = read(text.as_bytes()).expect_err("week 99999");
        assert!(e.to_string().contains("line 2"), "{e}");
        assert!(e.to_string().contains("out of range"), "{e}");
        let v2 = "     2.11           N: GPS NAV DATA                         RINEX VERSION / TYPE
    0.133179128170D-06 0.107469588780D-12   552960999999999 DELTA-UTC: A0,A1,T,W
                                                            END OF HEADER
";
        let e = read(v2.as_bytes()).expect_err("week 999999999");
        assert!(e.to_string().contains("out of range"), "{e}");
    }

    /// Issue 9: a gzip stream cut in the body keeps the records before the cut and reports the
    /// failure, with the last line read, as the last skipped entry.
    #[test]
    fn issue_9_cut_gzip_body_keeps_records_and_reports() {
        use std::io::Write as _;
        let text = super::rinex3::tests::MIXED;
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(text.as_bytes()).expect("in memory");
        let bytes = gz.finish().expect("in memory");
        let cut = &bytes[..bytes.len() - 12];
        let reader = crate::decompress(std::io::Cursor::new(cut.to_vec())).expect("gzip magic");
        let nav = read(reader).expect("the header is whole");
        let last = nav.skipped.last().expect("the cut is reported");
        assert!(matches!(last.kind, ParseErrorKind::Stream(_)), "{last}");
        assert!(last.line > 7, "{last}");
        assert!(!nav.ephemerides.is_empty());
        // Cut inside the header: fatal, naming a line.
        let reader =
            crate::decompress(std::io::Cursor::new(bytes[..30].to_vec())).expect("gzip magic");
        let e = read(reader).expect_err("cut header");
        assert!(
            matches!(
                e,
                Error::Parse(ParseError {
                    kind: ParseErrorKind::Stream(_),
                    ..
                })
            ),
            "{e}"
        );
    }

    /// Issue 9: garbage in the body costs one report per run of bad lines and bounded memory:
    /// a record that never ends is cut at `MAX_RECORD_LINES`, stray lines are reported as one run.
    #[test]
    fn issue_9_runaway_record_and_stray_lines_are_bounded() {
        let gps = super::rinex2::tests::GPS;
        let header_end = gps.find("END OF HEADER").expect("header") + 14;
        let stray = "    1.0\n".repeat(5000);
        let text = format!("{}{stray}{}", &gps[..header_end], &gps[header_end..]);
        let nav = read(text.as_bytes()).expect("header is fine");
        assert_eq!(nav.ephemerides.len(), 1, "{:?}", nav.skipped);
        assert_eq!(nav.skipped.len(), 2, "{:?}", nav.skipped);
        assert_eq!(nav.skipped[0].line, 5);
        assert!(nav.skipped[0]
            .to_string()
            .contains("5000 continuation lines"));
        // The cut second record of the sample, then 5000 lines: one long record reported, then
        // one run of stray lines.
        let text = format!("{gps}{stray}");
        let nav = read(text.as_bytes()).expect("header is fine");
        assert_eq!(nav.ephemerides.len(), 1);
        let reasons: Vec<String> = nav.skipped.iter().map(|p| p.to_string()).collect();
        assert_eq!(reasons.len(), 2, "{reasons:?}");
        assert!(
            reasons[0].starts_with("line 13: record longer than"),
            "{reasons:?}"
        );
        assert!(
            reasons[1].contains("4986 continuation lines"),
            "{reasons:?}"
        );
    }

    /// A small seeded generator (xorshift64*), so the mutation run is reproducible.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }

        fn below(&mut self, n: usize) -> usize {
            (self.next() % n.max(1) as u64) as usize
        }
    }

    /// Mutates valid v2/v3/v4 texts (byte changes, deletions, duplicated lines, truncation):
    /// reading must return (Ok or Err), never panic, and never yield a non-finite value.
    #[test]
    fn mutated_files_never_panic() {
        const RUNS: usize = 20_000;
        let samples = [
            super::rinex2::tests::GPS,
            super::rinex3::tests::MIXED,
            super::rinex4::tests::V4,
        ];
        let alphabet = b" 0123456789.-+DEeG>\n\xff";
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        for run in 0..RUNS {
            let mut bytes = samples[run % samples.len()].as_bytes().to_vec();
            for _ in 0..1 + rng.below(6) {
                let n = bytes.len();
                match rng.below(4) {
                    0 => bytes[rng.below(n)] = alphabet[rng.below(alphabet.len())],
                    1 => {
                        let a = rng.below(n);
                        let b = (a + rng.below(40)).min(n);
                        bytes.drain(a..b);
                    }
                    2 => {
                        let a = rng.below(n);
                        let b = (a + rng.below(200)).min(n);
                        let copy = bytes[a..b].to_vec();
                        let at = rng.below(n);
                        bytes.splice(at..at, copy);
                    }
                    _ => bytes.truncate(rng.below(n)),
                }
                if bytes.is_empty() {
                    break;
                }
            }
            if let Ok(nav) = read(&bytes[..]) {
                for e in &nav.ephemerides {
                    if let Ephemeris::Kepler(k) = e {
                        assert!(k.af0_s.is_finite() && k.sqrt_a_sqrt_m.is_finite());
                    }
                }
            }
        }
    }
}
