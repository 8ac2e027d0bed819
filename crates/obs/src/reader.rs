//! The streaming observation reader: header, then epoch records one at a time.
//!
//! Hot path: records are parsed from bytes at fixed columns; an `F14.3` value is read as an
//! integer count of its last decimal and scaled by one division (exactly what `str::parse`
//! gives, see `exact_scaling_matches_std_parse`). No allocation per line or per epoch once the
//! reused buffers are warm.

use std::io::{self, BufRead, Read};

use crate::header::{cols, parse_sat, Feed, HeaderParser, MAX_HEADER_LINES};
use crate::observation::{EpochFlag, Obs, ObsEpoch, Skipped};
use crate::time::parse_seconds_ns;
use crate::{Calendar, Constellation, Epoch, Error, ObsHeader, ParseError, ParseErrorKind, Sat};

/// Longest line accepted; longer lines are cut there and reported.
const MAX_LINE_BYTES: usize = 1 << 16;
/// At most this many skip reports are kept (the count goes on: [`ObsReader::skipped_count`]).
const MAX_SKIPPED_KEPT: usize = 10_000;

/// Decoding errors recovered from without a record in between before giving up.
const MAX_RECOVERIES_IN_A_ROW: u32 = 1000;

/// The parse error inside a recoverable decoding error (CRINEX record errors).
fn recoverable(e: &io::Error) -> Option<ParseError> {
    if e.kind() != io::ErrorKind::InvalidData {
        return None;
    }
    e.get_ref()
        .and_then(|inner| inner.downcast_ref::<ParseError>())
        .cloned()
}

/// A fatal I/O error in the data section, as a parse error naming the last line read.
fn stream_error(line: u64, e: io::Error) -> ParseError {
    ParseError::new(line, ParseErrorKind::Stream(e.to_string()))
}

/// Exact powers of ten (all representable in f64).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Lines of a `BufRead`, one reused buffer, with one line of look-back.
struct Lines<R> {
    inner: R,
    buf: Vec<u8>,
    /// 1-based number of the line in `buf`.
    no: u64,
    held: bool,
    eof: bool,
    overlong: bool,
}

impl<R: BufRead> Lines<R> {
    fn new(inner: R) -> Lines<R> {
        Lines {
            inner,
            buf: Vec::with_capacity(512),
            no: 0,
            held: false,
            eof: false,
            overlong: false,
        }
    }

    /// Moves to the next line (or re-delivers a held one); `false` at the end of the stream.
    fn advance(&mut self) -> io::Result<bool> {
        if self.held {
            self.held = false;
            return Ok(true);
        }
        if self.eof {
            return Ok(false);
        }
        self.buf.clear();
        let n = (&mut self.inner)
            .take(MAX_LINE_BYTES as u64)
            .read_until(b'\n', &mut self.buf)?;
        if n == 0 {
            self.eof = true;
            return Ok(false);
        }
        self.no += 1;
        self.overlong = false;
        if self.buf.last() == Some(&b'\n') {
            self.buf.pop();
        } else if n == MAX_LINE_BYTES {
            self.overlong = true;
            self.discard_rest_of_line()?;
        }
        if self.buf.last() == Some(&b'\r') {
            self.buf.pop();
        }
        Ok(true)
    }

    fn discard_rest_of_line(&mut self) -> io::Result<()> {
        loop {
            let avail = self.inner.fill_buf()?;
            if avail.is_empty() {
                return Ok(());
            }
            if let Some(p) = avail.iter().position(|&b| b == b'\n') {
                self.inner.consume(p + 1);
                return Ok(());
            }
            let l = avail.len();
            self.inner.consume(l);
        }
    }

    /// After a recoverable read error: forget the partial line.
    fn after_error(&mut self) {
        self.buf.clear();
        self.held = false;
    }

    /// The current line is delivered again by the next [`Lines::advance`].
    fn hold(&mut self) {
        self.held = true;
    }

    fn line(&self) -> &[u8] {
        &self.buf
    }
}

/// Byte at column `i`, blank past the end of the line (short lines are blank-padded).
#[inline]
fn at(line: &[u8], i: usize) -> u8 {
    line.get(i).copied().unwrap_or(b' ')
}

fn is_blank(line: &[u8]) -> bool {
    line.iter().all(|&b| b == b' ' || b == b'\t')
}

/// An unsigned integer in columns `a..b` (blanks around allowed); `None` when blank or bad.
fn uint(line: &[u8], a: usize, b: usize) -> Option<u32> {
    let t = cols(line, a, b).trim();
    if t.is_empty() || t.len() > 9 || !t.bytes().all(|c| c.is_ascii_digit()) {
        return None;
    }
    t.parse().ok()
}

/// Parses an `F14.3`-style field (any number of decimals, optional sign, blanks around).
/// `Ok(None)` for blank or exactly zero (missing), `Err` for anything else than a number.
#[inline]
fn parse_value(f: &[u8]) -> Result<Option<f64>, ()> {
    let n = f.len();
    let mut i = 0;
    while i < n && f[i] == b' ' {
        i += 1;
    }
    if i == n {
        return Ok(None);
    }
    let neg = f[i] == b'-';
    if neg || f[i] == b'+' {
        i += 1;
    }
    let mut mant: u64 = 0;
    let mut digits = 0u32;
    let mut decimals = 0usize;
    let mut dot = false;
    while i < n {
        let b = f[i];
        let d = b.wrapping_sub(b'0');
        if d < 10 {
            mant = mant * 10 + u64::from(d);
            digits += 1;
            decimals += usize::from(dot);
        } else if b == b'.' && !dot {
            dot = true;
        } else {
            break;
        }
        i += 1;
    }
    while i < n {
        if f[i] != b' ' {
            return Err(());
        }
        i += 1;
    }
    // At most 14 digits fit the field: mant < 10^14 < 2^53 is exact, and so is 10^decimals;
    // one correctly rounded division then equals the correctly rounded decimal.
    if digits == 0 || digits > 15 || decimals >= POW10.len() {
        return Err(());
    }
    if mant == 0 {
        return Ok(None);
    }
    let v = mant as f64 / POW10[decimals];
    Ok(Some(if neg { -v } else { v }))
}

/// A digit 0-9 or blank.
#[inline]
fn flag_digit(b: u8) -> Result<Option<u8>, ()> {
    match b {
        b' ' => Ok(None),
        b'0'..=b'9' => Ok(Some(b - b'0')),
        _ => Err(()),
    }
}

/// One 16-column observation field starting at `a` (value F14.3, LLI, SSI).
#[inline]
fn parse_field(line: &[u8], a: usize) -> Result<Obs, ()> {
    if a >= line.len() {
        return Ok(Obs::default());
    }
    let end = (a + 14).min(line.len());
    let value = parse_value(&line[a..end])?;
    let lli = flag_digit(at(line, a + 14))?;
    let ssi = flag_digit(at(line, a + 15))?;
    Ok(Obs { value, lli, ssi })
}

/// Calendar from RINEX epoch-line fields; `year` already has four digits.
fn calendar(
    year: u32,
    month: u32,
    day: u32,
    hour: u32,
    minute: u32,
    sec: &str,
) -> Result<Calendar, String> {
    let nanos = parse_seconds_ns(sec).ok_or_else(|| format!("bad seconds {:?}", sec.trim()))?;
    Ok(Calendar {
        year: year as i32,
        month,
        day,
        hour,
        minute,
        nanos_of_minute: nanos,
    })
}

/// What an epoch line says.
struct EpochLine {
    /// `None` when the time field is blank (allowed for events).
    cal: Option<Calendar>,
    flag: EpochFlag,
    count: usize,
    clock_offset_s: Option<f64>,
}

fn clock_field(text: &str) -> Result<Option<f64>, String> {
    let t = text.trim();
    if t.is_empty() {
        return Ok(None);
    }
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        _ => Err(format!("bad receiver clock offset {t:?}")),
    }
}

/// RINEX 3/4: `> yyyy mm dd hh mm ss.sssssss  f nnn      clock`.
fn parse_epoch_v3(line: &[u8]) -> Result<EpochLine, String> {
    let fd = at(line, 31);
    let flag = fd.checked_sub(b'0').and_then(EpochFlag::from_digit);
    let time_text = cols(line, 2, 29);
    let cal = if time_text.trim().is_empty() && flag.is_some_and(EpochFlag::is_event) {
        None
    } else {
        let f = |a, b, what: &str| {
            uint(line, a, b).ok_or_else(|| format!("bad {what} {:?}", cols(line, a, b).trim()))
        };
        if at(line, 1) != b' ' {
            return Err("epoch line does not have a blank in column 2".into());
        }
        Some(calendar(
            f(2, 6, "year")?,
            f(7, 9, "month")?,
            f(10, 12, "day")?,
            f(13, 15, "hour")?,
            f(16, 18, "minute")?,
            cols(line, 18, 29),
        )?)
    };
    let flag = flag.ok_or_else(|| format!("bad epoch flag {:?}", char::from(fd)))?;
    let count = uint(line, 32, 35).ok_or_else(|| {
        format!(
            "bad number of satellites/records {:?}",
            cols(line, 32, 35).trim()
        )
    })? as usize;
    let clock_offset_s = clock_field(cols(line, 41, 56))?;
    Ok(EpochLine {
        cal,
        flag,
        count,
        clock_offset_s,
    })
}

/// RINEX 2: ` yy mm dd hh mm ss.sssssss  f nnnG01G02...clock`.
fn parse_epoch_v2(line: &[u8]) -> Result<EpochLine, String> {
    let fd = at(line, 28);
    let flag = fd.checked_sub(b'0').and_then(EpochFlag::from_digit);
    let time_text = cols(line, 0, 26);
    let cal = if time_text.trim().is_empty() && flag.is_some_and(EpochFlag::is_event) {
        None
    } else {
        let f = |a, b, what: &str| {
            uint(line, a, b).ok_or_else(|| format!("bad {what} {:?}", cols(line, a, b).trim()))
        };
        let yy = f(0, 3, "year")?;
        if yy > 99 {
            return Err(format!("bad year {yy}"));
        }
        // RINEX 2 two-digit years: 80-99 are 1980-1999, 00-79 are 2000-2079.
        let year = if yy >= 80 { 1900 + yy } else { 2000 + yy };
        Some(calendar(
            year,
            f(3, 6, "month")?,
            f(6, 9, "day")?,
            f(9, 12, "hour")?,
            f(12, 15, "minute")?,
            cols(line, 15, 26),
        )?)
    };
    let flag = flag.ok_or_else(|| format!("bad epoch flag {:?}", char::from(fd)))?;
    let count = uint(line, 29, 32).ok_or_else(|| {
        format!(
            "bad number of satellites/records {:?}",
            cols(line, 29, 32).trim()
        )
    })? as usize;
    let clock_offset_s = clock_field(cols(line, 68, 80))?;
    Ok(EpochLine {
        cal,
        flag,
        count,
        clock_offset_s,
    })
}

/// Whether a RINEX 2 line has the shape of an epoch line (never true of an observation line:
/// an `F14.3` value cannot leave a blank right after two digits at columns 2-3).
fn looks_like_v2_epoch(line: &[u8]) -> bool {
    let flag_ok = matches!(at(line, 28), b'0'..=b'6') && at(line, 27) == b' ';
    if !flag_ok {
        return false;
    }
    if line.len() >= 29 && is_blank(&line[..26]) {
        // Event with a blank time.
        return matches!(at(line, 28), b'2'..=b'5');
    }
    let two = |a: usize| {
        (at(line, a) == b' ' || at(line, a).is_ascii_digit()) && at(line, a + 1).is_ascii_digit()
    };
    at(line, 0) == b' '
        && two(1)
        && [3, 6, 9, 12].iter().all(|&i| at(line, i) == b' ')
        && two(4)
        && two(7)
        && two(10)
        && two(13)
}

/// A streaming reader of RINEX 2.10-2.11, 3.00-3.05 and 4.00-4.02 observation files.
///
/// [`ObsReader::new`] reads the header (a bad header is fatal); epochs are then read one at a
/// time with [`ObsReader::next_epoch`] (reusing one [`ObsEpoch`]) or the [`Iterator`]. A
/// malformed epoch record, or a malformed satellite record in it, is reported in
/// [`ObsReader::skipped`] and skipped; only I/O errors end the iteration with an error.
/// Memory does not grow with the file (at most 10 000 skip reports are kept).
///
/// Event records (flags 2-5) are returned as epochs without satellites, with their special
/// records in [`ObsEpoch::event_lines`]; header changes they announce are not applied. Cycle-slip
/// records (flag 6) are returned like observation records.
pub struct ObsReader<R> {
    lines: Lines<R>,
    header: ObsHeader,
    skipped: Vec<Skipped>,
    skipped_count: u64,
    /// Time of the last record read (for events with a blank time).
    last_epoch: Option<Epoch>,
    /// Per system: divisors of `SYS / SCALE FACTOR` by code index (empty: none).
    divisors: [Vec<f64>; 7],
    /// Per system and record column: whether the value is returned (false: a header code
    /// that is not a RINEX 3/4 code, [`ObsHeader::skipped_codes`]).
    kept: [Vec<bool>; 7],
    /// RINEX 2 satellite list of the record being read.
    sat_list: Vec<Sat>,
    done: bool,
}

impl<R: BufRead> ObsReader<R> {
    /// Reads the header from `reader` (plain RINEX text; use [`crate::open`] or
    /// [`crate::decode`] for gzip/CRINEX).
    pub fn new(reader: R) -> Result<ObsReader<R>, Error> {
        let mut lines = Lines::new(reader);
        let mut parser = HeaderParser::new();
        loop {
            let more = lines.advance().map_err(|e| stream_error(lines.no, e))?;
            if !more {
                return Err(ParseError::new(lines.no + 1, ParseErrorKind::MissingHeaderEnd).into());
            }
            if lines.no > MAX_HEADER_LINES {
                return Err(ParseError::new(
                    lines.no,
                    ParseErrorKind::BadRecord(format!(
                        "no END OF HEADER in the first {MAX_HEADER_LINES} lines"
                    )),
                )
                .into());
            }
            if parser.feed(lines.line(), lines.no)? == Feed::End {
                break;
            }
        }
        let header = parser.finish(lines.no)?;
        let mut divisors: [Vec<f64>; 7] = Default::default();
        for sf in &header.scale_factors {
            let codes = header.codes(sf.system);
            let d = &mut divisors[sf.system.index()];
            d.resize(codes.len(), 1.0);
            for (i, c) in codes.iter().enumerate() {
                if sf.codes.is_empty() || sf.codes.contains(c) {
                    d[i] = f64::from(sf.factor);
                }
            }
        }
        let kept = Constellation::ALL.map(|sys| header.kept_columns(sys));
        Ok(ObsReader {
            kept,
            lines,
            last_epoch: header.time_of_first_obs,
            header,
            skipped: Vec::new(),
            skipped_count: 0,
            divisors,
            sat_list: Vec::new(),
            done: false,
        })
    }

    /// The header.
    pub fn header(&self) -> &ObsHeader {
        &self.header
    }

    /// Records reported and skipped so far (the first 10 000).
    pub fn skipped(&self) -> &[Skipped] {
        &self.skipped
    }

    /// Number of records skipped so far (may exceed `skipped().len()`).
    pub fn skipped_count(&self) -> u64 {
        self.skipped_count
    }

    /// Number of lines read so far.
    pub fn lines_read(&self) -> u64 {
        self.lines.no
    }

    fn skip(&mut self, line: u64, reason: String) {
        self.skipped_count += 1;
        if self.skipped.len() < MAX_SKIPPED_KEPT {
            self.skipped.push(Skipped { line, reason });
        }
    }

    /// Reads the next record into `out` (its buffers are reused). `Ok(false)` at the end.
    ///
    /// A CRINEX decoding error in a record (an `InvalidData` I/O error wrapping a
    /// [`ParseError`], see [`crate::crinex`]) is reported in [`ObsReader::skipped`] with the line
    /// of the compressed file, and reading goes on; other I/O errors end the reading.
    pub fn next_epoch(&mut self, out: &mut ObsEpoch) -> Result<bool, Error> {
        let mut recovered = 0;
        loop {
            if self.done {
                return Ok(false);
            }
            let r = if self.header.version_major == 2 {
                self.next_v2(out)
            } else {
                self.next_v3(out)
            };
            match r {
                Ok(true) => {
                    self.last_epoch = Some(out.epoch());
                    return Ok(true);
                }
                Ok(false) => {
                    self.done = true;
                    return Ok(false);
                }
                Err(e) => match recoverable(&e) {
                    Some(pe) if recovered < MAX_RECOVERIES_IN_A_ROW => {
                        recovered += 1;
                        self.lines.after_error();
                        self.skip(
                            pe.line,
                            format!(
                                "compressed (CRINEX) record at line {} of the compressed file: {}; \
                                 skipped to the next re-initialised epoch",
                                pe.line, pe.kind
                            ),
                        );
                    }
                    _ => {
                        self.done = true;
                        return Err(stream_error(self.lines.no, e).into());
                    }
                },
            }
        }
    }

    fn to_epoch(&self, cal: Option<Calendar>) -> Result<Epoch, String> {
        match cal {
            Some(c) => Epoch::from_calendar(c, self.header.time_system).map_err(|e| e.to_string()),
            None => Ok(self
                .last_epoch
                .unwrap_or(Epoch::from_ns(0, self.header.time_system))),
        }
    }

    /// Skips lines up to (not including) the next one for which `is_start` holds; one report.
    fn resync(
        &mut self,
        first_line: u64,
        reason: String,
        is_start: fn(&[u8]) -> bool,
    ) -> io::Result<()> {
        let mut n = 0u64;
        while self.lines.advance()? {
            if is_start(self.lines.line()) {
                self.lines.hold();
                break;
            }
            n += 1;
        }
        let what = if n == 0 {
            reason
        } else {
            format!("{reason} (record skipped with its {n} following lines)")
        };
        self.skip(first_line, what);
        Ok(())
    }

    // ---------------------------------------------------------------- RINEX 3 and 4

    fn next_v3(&mut self, out: &mut ObsEpoch) -> io::Result<bool> {
        fn is_epoch(l: &[u8]) -> bool {
            l.first() == Some(&b'>')
        }
        loop {
            if !self.lines.advance()? {
                return Ok(false);
            }
            let no = self.lines.no;
            let line = self.lines.line();
            if !is_epoch(line) {
                let reason = if is_blank(line) {
                    "blank line between epoch records".to_string()
                } else {
                    format!(
                        "expected an epoch line starting with '>', found {:?}",
                        shown(line)
                    )
                };
                self.resync(no, reason, is_epoch)?;
                continue;
            }
            if self.lines.overlong {
                self.resync(no, "epoch line longer than 64 KiB".into(), is_epoch)?;
                continue;
            }
            let parsed = parse_epoch_v3(line).and_then(|el| Ok((self.to_epoch(el.cal)?, el)));
            let (epoch, el) = match parsed {
                Ok(v) => v,
                Err(reason) => {
                    self.resync(no, format!("bad epoch line: {reason}"), is_epoch)?;
                    continue;
                }
            };
            out.reset(epoch, el.flag);
            out.set_line(no);
            out.set_clock_offset_s(el.clock_offset_s);
            if el.flag.is_event() {
                if self.read_event_lines(out, el.count, is_epoch)? {
                    return Ok(true);
                }
                continue;
            }
            let mut complete = true;
            for k in 0..el.count {
                if !self.lines.advance()? {
                    self.skip(
                        no,
                        format!(
                            "file ends inside the epoch record: {} satellites announced, {k} found",
                            el.count
                        ),
                    );
                    return Ok(false);
                }
                if is_epoch(self.lines.line()) {
                    self.lines.hold();
                    self.skip(
                        no,
                        format!(
                            "epoch record announces {} satellites, found {k}; record skipped",
                            el.count
                        ),
                    );
                    complete = false;
                    break;
                }
                self.sat_line_v3(out);
            }
            if complete {
                return Ok(true);
            }
        }
    }

    /// Reads one RINEX 3 satellite line into `out`; a bad one is reported and dropped.
    fn sat_line_v3(&mut self, out: &mut ObsEpoch) {
        let no = self.lines.no;
        let line = self.lines.line();
        let id = cols(line, 0, 3);
        let Some(sat) = parse_sat(id.trim_end()).filter(|_| !self.lines.overlong) else {
            let reason = format!("bad satellite {:?}: satellite record dropped", id);
            self.skip(no, reason);
            return;
        };
        let codes_len = self.header.codes(sat.system).len();
        let kept = &self.kept[sat.system.index()];
        let columns = kept.len();
        if codes_len == 0 {
            self.skip(
                no,
                format!("{sat}: no observation types for its system in the header; dropped"),
            );
            return;
        }
        out.begin_sat(sat);
        let divisors = &self.divisors[sat.system.index()];
        // (column in the record, index among the returned codes) of an unreadable value.
        let mut bad_at = None;
        let kept_columns = kept.iter().enumerate().filter(|(_, &k)| k);
        for (i, (j, _)) in kept_columns.enumerate() {
            match parse_field(line, 3 + 16 * j) {
                Ok(mut o) => {
                    if let (Some(v), Some(&d)) = (o.value, divisors.get(i)) {
                        o.value = Some(v / d);
                    }
                    out.push_obs(o);
                }
                Err(()) => {
                    bad_at = Some((j, i));
                    break;
                }
            }
        }
        let end = 3 + 16 * columns;
        if bad_at.is_none() && line.len() > end && !is_blank(&line[end..]) {
            out.abandon_sat();
            self.skip(
                no,
                format!("{sat}: more values than its {columns} observation types; dropped"),
            );
            return;
        }
        match bad_at {
            None => out.close_sat(),
            Some((j, i)) => {
                out.abandon_sat();
                let a = 3 + 16 * j;
                let text = cols(line, a, a + 16).to_string();
                let code = self.header.codes(sat.system)[i];
                self.skip(
                    no,
                    format!(
                        "{sat} {code}: cannot read {text:?} (column {}); dropped",
                        a + 1
                    ),
                );
            }
        }
    }

    /// Reads `count` special records of an event; `false` if the record was cut short.
    fn read_event_lines(
        &mut self,
        out: &mut ObsEpoch,
        count: usize,
        is_start: fn(&[u8]) -> bool,
    ) -> io::Result<bool> {
        let no = out.line();
        for k in 0..count {
            if !self.lines.advance()? {
                self.skip(
                    no,
                    format!("file ends inside an event record: {count} special records announced, {k} found"),
                );
                return Ok(false);
            }
            let line = self.lines.line();
            // A special record is a header line: it has a label from column 61.
            if self.header.version_major >= 3 && is_start(line) {
                self.lines.hold();
                self.skip(
                    no,
                    format!("event record announces {count} special records, found {k}; skipped"),
                );
                return Ok(false);
            }
            let text = String::from_utf8_lossy(line).trim_end().to_string();
            out.push_event_line(text);
        }
        Ok(true)
    }

    // ---------------------------------------------------------------- RINEX 2

    fn next_v2(&mut self, out: &mut ObsEpoch) -> io::Result<bool> {
        loop {
            if !self.lines.advance()? {
                return Ok(false);
            }
            let no = self.lines.no;
            let line = self.lines.line();
            if !looks_like_v2_epoch(line) {
                let reason = if is_blank(line) {
                    "blank line between epoch records".to_string()
                } else {
                    format!("expected an epoch line, found {:?}", shown(line))
                };
                self.resync(no, reason, looks_like_v2_epoch)?;
                continue;
            }
            let parsed = parse_epoch_v2(line).and_then(|el| Ok((self.to_epoch(el.cal)?, el)));
            let (epoch, el) = match parsed {
                Ok(v) => v,
                Err(reason) => {
                    self.resync(no, format!("bad epoch line: {reason}"), looks_like_v2_epoch)?;
                    continue;
                }
            };
            out.reset(epoch, el.flag);
            out.set_line(no);
            out.set_clock_offset_s(el.clock_offset_s);
            if el.flag.is_event() {
                if self.read_event_lines(out, el.count, looks_like_v2_epoch)? {
                    return Ok(true);
                }
                continue;
            }
            // Satellite list: 12 per line from column 33, continuation lines below.
            self.sat_list.clear();
            let mut bad_sat = None;
            let mut k = 0;
            while k < el.count {
                if k > 0 && k % 12 == 0 {
                    if !self.lines.advance()? {
                        self.skip(no, "file ends inside the satellite list".into());
                        return Ok(false);
                    }
                    if looks_like_v2_epoch(self.lines.line()) {
                        self.lines.hold();
                        bad_sat = Some(format!("satellite list of {} ends after {k}", el.count));
                        break;
                    }
                }
                let line = self.lines.line();
                let a = 32 + 3 * (k % 12);
                let id = cols(line, a, a + 3);
                match parse_sat(id) {
                    Some(s) => self.sat_list.push(s),
                    None => {
                        bad_sat = Some(format!("bad satellite {id:?} in the satellite list"));
                        break;
                    }
                }
                k += 1;
            }
            if let Some(reason) = bad_sat {
                self.resync(
                    no,
                    format!("bad epoch record: {reason}"),
                    looks_like_v2_epoch,
                )?;
                continue;
            }
            let n_obs = self.header.column_count(Constellation::Gps);
            let lines_per_sat = n_obs.div_ceil(5).max(1);
            let mut complete = true;
            'sats: for s in 0..self.sat_list.len() {
                let sat = self.sat_list[s];
                out.begin_sat(sat);
                let mut bad: Option<(u64, String)> = None;
                let divisors = &self.divisors[sat.system.index()];
                let kept = &self.kept[sat.system.index()];
                // Index among the returned codes of the next kept column.
                let mut i = 0;
                for l in 0..lines_per_sat {
                    if !self.lines.advance()? {
                        out.abandon_sat();
                        self.skip(
                            no,
                            format!(
                                "file ends inside the epoch record: {} satellites announced, {s} complete",
                                self.sat_list.len()
                            ),
                        );
                        return Ok(false);
                    }
                    let line = self.lines.line();
                    if looks_like_v2_epoch(line) {
                        self.lines.hold();
                        out.abandon_sat();
                        self.skip(
                            no,
                            format!(
                                "epoch record announces {} satellites with {lines_per_sat} lines each, found an epoch line at line {}; record skipped",
                                self.sat_list.len(),
                                self.lines.no
                            ),
                        );
                        complete = false;
                        break 'sats;
                    }
                    if bad.is_some() {
                        continue;
                    }
                    let first = 5 * l;
                    let last = (first + 5).min(n_obs);
                    for j in first..last {
                        if !kept.get(j).copied().unwrap_or(true) {
                            continue;
                        }
                        let a = 16 * (j - first);
                        match parse_field(line, a) {
                            Ok(mut o) => {
                                if let (Some(v), Some(&d)) = (o.value, divisors.get(i)) {
                                    o.value = Some(v / d);
                                }
                                out.push_obs(o);
                                i += 1;
                            }
                            Err(()) => {
                                let code =
                                    self.header.rinex2_types.get(i).cloned().unwrap_or_default();
                                bad = Some((
                                    self.lines.no,
                                    format!(
                                        "{sat} {code}: cannot read {:?} (column {}); dropped",
                                        cols(line, a, a + 16),
                                        a + 1
                                    ),
                                ));
                                break;
                            }
                        }
                    }
                    if bad.is_none() && line.len() > 80 && !is_blank(&line[80..]) {
                        bad = Some((
                            self.lines.no,
                            format!("{sat}: text beyond column 80 in an observation line; dropped"),
                        ));
                    }
                }
                match bad {
                    None => out.close_sat(),
                    Some((line_no, reason)) => {
                        out.abandon_sat();
                        self.skip(line_no, reason);
                    }
                }
            }
            if complete {
                return Ok(true);
            }
        }
    }
}

/// A line for an error message: at most 40 characters.
fn shown(line: &[u8]) -> String {
    String::from_utf8_lossy(&line[..line.len().min(40)])
        .trim_end()
        .to_string()
}

impl<R: BufRead> Iterator for ObsReader<R> {
    type Item = Result<ObsEpoch, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        let mut e = ObsEpoch::default();
        match self.next_epoch(&mut e) {
            Ok(true) => Some(Ok(e)),
            Ok(false) => None,
            Err(err) => Some(Err(err)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TimeSystem;
    use rand::{Rng, SeedableRng};

    #[test]
    fn exact_scaling_matches_std_parse() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for i in 0..200_000u64 {
            let mant: u64 = match i % 4 {
                0 => rng.gen_range(0..100_000_000_000_000),
                1 => rng.gen_range(0..1_000_000),
                2 => i,
                _ => rng.gen_range(0..10_000_000_000),
            };
            let decimals = [3usize, 3, 3, 0, 1, 2, 5, 7][(i % 8) as usize];
            let mut text = mant.to_string();
            if decimals > 0 {
                while text.len() <= decimals {
                    text.insert(0, '0');
                }
                text.insert(text.len() - decimals, '.');
            }
            if i % 3 == 0 {
                text.insert(0, '-');
            }
            if text.len() > 14 {
                continue;
            }
            let field = format!("{text:>14}");
            let want: f64 = text.parse().expect("valid decimal");
            let got = parse_value(field.as_bytes()).expect("valid field");
            if want == 0.0 {
                assert_eq!(got, None, "{field}");
            } else {
                assert_eq!(got.map(f64::to_bits), Some(want.to_bits()), "{field}");
            }
        }
    }

    #[test]
    fn field_rules() {
        let check = |f: &str, want: Result<Option<f64>, ()>| {
            assert_eq!(parse_value(f.as_bytes()), want, "{f:?}")
        };
        check("              ", Ok(None));
        check("         0.000", Ok(None));
        check("        -0.000", Ok(None));
        check("  24551564.867", Ok(Some(24551564.867)));
        check("     -1883.832", Ok(Some(-1883.832)));
        check("   39.", Ok(Some(39.0)));
        check("   1.5  ", Ok(Some(1.5)));
        check("  1.2.3", Err(()));
        check("   1 2", Err(()));
        check("   1e5", Err(()));
        check("   -", Err(()));
        check("   .", Err(()));
        check("   nan", Err(()));
    }

    const V3_FILE: &str =
        "     3.04           OBSERVATION DATA    M                   RINEX VERSION / TYPE
G    4 C1C L1C D1C S1C                                      SYS / # / OBS TYPES
E    2 C1X L1X                                              SYS / # / OBS TYPES
  2024     1     1    12     0    0.0000000     GPS         TIME OF FIRST OBS
                                                            END OF HEADER
> 2024 01 01 12 00  0.0000000  0  2       0.000000123456
G01  20520514.852 8 107836021.75718      1305.738 8        50.300
E05  25885143.031 6         0.000
> 2024 01 01 12 00  1.0000000  0  1
G01  20520515.852 8
>                              4  1
MORE INFO                                                   COMMENT
> 2024 01 01 12 00  2.0000000  0  1
";

    fn read_all(text: &str) -> (ObsHeader, Vec<ObsEpoch>, Vec<Skipped>) {
        let mut r = ObsReader::new(text.as_bytes()).expect("header");
        let mut v = Vec::new();
        for e in r.by_ref() {
            v.push(e.expect("no I/O error"));
        }
        (r.header().clone(), v, r.skipped().to_vec())
    }

    #[test]
    fn rinex3_records() {
        let (h, epochs, skipped) = read_all(V3_FILE);
        assert_eq!(h.time_system, TimeSystem::Gpst);
        assert_eq!(epochs.len(), 3, "{epochs:?}");
        let e = &epochs[0];
        assert_eq!(e.len(), 2);
        assert_eq!(e.clock_offset_s(), Some(0.000000123456));
        let g = e.get(0).expect("G01");
        assert_eq!(g.sat.to_string(), "G01");
        assert_eq!(
            g.obs[1],
            Obs {
                value: Some(107836021.757),
                lli: Some(1),
                ssi: Some(8)
            }
        );
        assert_eq!(g.obs[3].value, Some(50.3));
        let e5 = e.get(1).expect("E05");
        assert_eq!(
            e5.obs,
            &[
                Obs {
                    value: Some(25885143.031),
                    lli: None,
                    ssi: Some(6)
                },
                Obs::default()
            ]
        );
        // Short line: the missing fields are blank.
        assert_eq!(epochs[1].get(0).map(|s| s.obs[2]), Some(Obs::default()));
        // Event with blank time: time of the previous record, special record kept.
        assert_eq!(epochs[2].flag(), EpochFlag::HeaderInfo);
        assert_eq!(epochs[2].epoch(), epochs[1].epoch());
        assert_eq!(epochs[2].event_lines().len(), 1);
        // The last record is cut: reported, not returned.
        assert_eq!(skipped.len(), 1, "{skipped:?}");
        assert_eq!(skipped[0].line, 13);
    }

    #[test]
    fn windows_line_endings_and_trailing_spaces() {
        let crlf = V3_FILE.replace('\n', "   \r\n");
        let (_, a, _) = read_all(V3_FILE);
        let (_, b, _) = read_all(&crlf);
        assert_eq!(a, b);
    }

    #[test]
    fn bad_satellite_is_dropped_not_the_epoch() {
        let text = V3_FILE.replace("E05  25885143.031 6", "E05  25885x43.031 6");
        let (_, epochs, skipped) = read_all(&text);
        assert_eq!(epochs[0].len(), 1);
        assert_eq!(skipped[0].line, 8, "{skipped:?}");
        assert!(skipped[0].reason.contains("E05 C1X"), "{skipped:?}");
    }

    #[test]
    fn wrong_satellite_count_skips_the_epoch() {
        let text = V3_FILE.replace("0  2       0.000000123456", "0  3       0.000000123456");
        let (_, epochs, skipped) = read_all(&text);
        assert_eq!(epochs.len(), 2);
        assert!(
            skipped[0]
                .reason
                .contains("announces 3 satellites, found 2"),
            "{skipped:?}"
        );
        assert_eq!(skipped[0].line, 6);
    }

    const V2_FILE: &str =
        "     2.11           OBSERVATION DATA    M (MIXED)           RINEX VERSION / TYPE
     6    C1    L1    L2    P2    S1    S2                  # / TYPES OF OBSERV
                                                            END OF HEADER
 05  4  2  0 57  0.0050000  0 13G 1G 4G 7G11G19G20G23G24G28R01R02E11 0.000123456
                                S20
  20520514.852   107836021.757 8  84028127.02747  20520522.281 7        50.300
        44.400
";

    fn v2_file() -> String {
        // 13 satellites with the same two observation lines.
        let mut s = V2_FILE.to_string();
        let obs = "  20520514.852   107836021.757 8  84028127.02747  20520522.281 7        50.300\n        44.400\n";
        for _ in 0..12 {
            s.push_str(obs);
        }
        s
    }

    #[test]
    fn rinex2_continuation_lines() {
        let (h, epochs, skipped) = read_all(&v2_file());
        assert!(skipped.is_empty(), "{skipped:?}");
        assert_eq!(epochs.len(), 1);
        let e = &epochs[0];
        assert_eq!(e.len(), 13);
        assert_eq!(e.sats()[12].to_string(), "S20");
        assert_eq!(e.sats()[11].to_string(), "E11");
        assert_eq!(e.clock_offset_s(), Some(0.000123456));
        assert_eq!(e.epoch().iso8601(), "2005-04-02T00:57:00.005");
        let g = e.get(0).expect("first");
        let l2 = h.code_index(
            Constellation::Gps,
            crate::ObsCode::parse("L2W").expect("code"),
        );
        assert_eq!(
            l2.map(|i| g.obs[i]),
            Some(Obs {
                value: Some(84028127.027),
                lli: Some(4),
                ssi: Some(7)
            })
        );
        assert_eq!(g.obs[5].value, Some(44.4));
    }

    #[test]
    fn rinex2_two_digit_years() {
        for (yy, year) in [("80", 1980), ("99", 1999), ("00", 2000), ("79", 2079)] {
            let line = format!(" {yy}  1  1  0  0  0.0000000  0  1G01");
            let el = parse_epoch_v2(line.as_bytes()).expect("valid");
            assert_eq!(el.cal.map(|c| c.year), Some(year));
        }
    }

    #[test]
    fn rinex2_observation_lines_never_look_like_epochs() {
        for l in [
            "  20520514.852   107836021.757 8  84028127.02747  20520522.281 7        50.300",
            "        44.400",
            "                                                  20520522.281          50.300",
            "",
            "     -2874.504   143760377.752 7                 107353529.714 7 116688587.173 7",
        ] {
            assert!(!looks_like_v2_epoch(l.as_bytes()), "{l}");
        }
        assert!(looks_like_v2_epoch(
            b" 21  1  1  0  0  0.0000000  0 11G21G23"
        ));
        assert!(looks_like_v2_epoch(b"                            2  1"));
    }

    #[test]
    fn non_ascii_satellite_ids_are_skipped_not_a_panic() {
        // Fuzzing finding: `Sat::parse("é1")` slices inside the 2-byte 'é' and panics.
        let text = V3_FILE.replace("E05  25885143.031 6", "é5  25885143.031 6");
        let (_, epochs, skipped) = read_all(&text);
        assert_eq!(epochs[0].len(), 1);
        assert!(skipped[0].reason.contains("bad satellite"), "{skipped:?}");
        let v2 = v2_file().replace("G 1G 4", "é1G 4");
        let (_, _, skipped) = read_all(&v2);
        assert!(skipped[0].reason.contains("bad satellite"), "{skipped:?}");
    }

    /// A stream that fails once with a recoverable decoding error after `first`, then goes on
    /// with `rest` (as the CRINEX decoder does after a bad record).
    struct FailsOnce {
        first: std::io::Cursor<Vec<u8>>,
        rest: std::io::Cursor<Vec<u8>>,
        failed: bool,
    }

    impl Read for FailsOnce {
        fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
            let n = self.fill_buf()?.len().min(out.len());
            out[..n].copy_from_slice(&self.fill_buf()?[..n]);
            self.consume(n);
            Ok(n)
        }
    }

    impl BufRead for FailsOnce {
        fn fill_buf(&mut self) -> io::Result<&[u8]> {
            if (self.first.position() as usize) < self.first.get_ref().len() {
                return self.first.fill_buf();
            }
            if !self.failed {
                self.failed = true;
                let pe = ParseError::new(77, ParseErrorKind::BadRecord("bad arc".into()));
                return Err(io::Error::new(io::ErrorKind::InvalidData, pe));
            }
            self.rest.fill_buf()
        }
        fn consume(&mut self, n: usize) {
            if (self.first.position() as usize) < self.first.get_ref().len() {
                self.first.consume(n)
            } else {
                self.rest.consume(n)
            }
        }
    }

    #[test]
    fn recoverable_decoding_errors_become_skips() {
        let split = V3_FILE
            .find("> 2024 01 01 12 00  1.0")
            .expect("second epoch");
        let input = FailsOnce {
            first: std::io::Cursor::new(V3_FILE[..split].as_bytes().to_vec()),
            rest: std::io::Cursor::new(V3_FILE[split..].as_bytes().to_vec()),
            failed: false,
        };
        let mut r = ObsReader::new(input).expect("header");
        let n = r.by_ref().map(|e| e.expect("not fatal")).count();
        assert_eq!(n, 3);
        assert_eq!(r.skipped()[0].line, 77);
        assert!(
            r.skipped()[0].reason.contains("bad arc"),
            "{:?}",
            r.skipped()
        );
        // Any other I/O error is fatal, and names the last line read.
        struct Broken;
        impl Read for Broken {
            fn read(&mut self, _: &mut [u8]) -> io::Result<usize> {
                Err(io::Error::other("disk on fire"))
            }
        }
        let text = V3_FILE[..split].as_bytes().chain(Broken);
        let mut r = ObsReader::new(std::io::BufReader::new(text)).expect("header");
        assert!(r.next().is_some_and(|e| e.is_ok()));
        let e = r.next().expect("an error").expect_err("fatal");
        assert!(e.to_string().contains("disk on fire"), "{e}");
        assert!(r.next().is_none());
    }

    /// A BNC-style header: `SX1` and `SX5` are not RINEX 3 codes.
    const BNC_FILE: &str =
        "     3.03           OBSERVATION DATA    M                   RINEX VERSION / TYPE
E    6 C1X L1X SX1 C5X L5X SX5                              SYS / # / OBS TYPES
G    2 C1C L1C                                              SYS / # / OBS TYPES
  2015     7    13    12     0    0.0000000     GPS         TIME OF FIRST OBS
                                                            END OF HEADER
> 2015 07 13 12 00  0.0000000  0  2
E11  23329946.203   122599046.445          45.375  23329949.938    95532735.493          43.375
G05  20520514.852   107836021.757
";

    #[test]
    fn issue_17_unknown_header_code_column_is_skipped() {
        let (h, epochs, skipped) = read_all(BNC_FILE);
        assert!(skipped.is_empty(), "{skipped:?}");
        let shown: Vec<String> = h
            .codes(Constellation::Galileo)
            .iter()
            .map(|c| c.to_string())
            .collect();
        assert_eq!(shown, ["C1X", "L1X", "C5X", "L5X"]);
        assert_eq!(h.column_count(Constellation::Galileo), 6);
        let names: Vec<(&str, u64)> = h
            .skipped_codes
            .iter()
            .map(|c| (c.code.as_str(), c.line))
            .collect();
        assert_eq!(names, [("SX1", 2), ("SX5", 2)]);
        // The values after a skipped column keep their codes: C5X is the 4th field.
        let e = epochs[0].get(0).expect("E11");
        let values: Vec<Option<f64>> = e.obs.iter().map(|o| o.value).collect();
        assert_eq!(
            values,
            [
                Some(23329946.203),
                Some(122599046.445),
                Some(23329949.938),
                Some(95532735.493)
            ]
        );
        assert_eq!(epochs[0].get(1).map(|g| g.obs.len()), Some(2));
        // Garbage in a skipped column is not read; text past the last column still is a skip.
        let junk = BNC_FILE.replace("         45.375", "      not-a-num");
        let (_, epochs, skipped) = read_all(&junk);
        assert!(skipped.is_empty(), "{skipped:?}");
        assert_eq!(
            epochs[0].get(0).map(|e| e.obs[2].value),
            Some(Some(23329949.938))
        );
    }

    #[test]
    fn issue_17_unknown_rinex2_type_column_is_skipped() {
        // `1X` is not a RINEX 2 type (a letter, then a digit): its column is skipped.
        let text = V2_FILE.replace(
            "     6    C1    L1    L2    P2    S1    S2",
            "     6    C1    L1    L2    1X    S1    S2",
        );
        let mut s = text.clone();
        for _ in 0..12 {
            s.push_str("  20520514.852   107836021.757 8  84028127.02747  20520522.281 7        50.300\n        44.400\n");
        }
        let (h, epochs, skipped) = read_all(&s);
        assert!(skipped.is_empty(), "{skipped:?}");
        assert_eq!(h.rinex2_types, ["C1", "L1", "L2", "S1", "S2"]);
        assert_eq!(h.skipped_codes.len(), 1);
        assert_eq!(h.skipped_codes[0].code, "1X");
        let g = epochs[0].get(0).expect("first");
        let values: Vec<Option<f64>> = g.obs.iter().map(|o| o.value).collect();
        assert_eq!(
            values,
            [
                Some(20520514.852),
                Some(107836021.757),
                Some(84028127.027),
                Some(50.3),
                Some(44.4)
            ]
        );
    }

    #[test]
    fn issue_17_leap_second_epochs_stay_distinct() {
        let text =
            "     3.04           OBSERVATION DATA    G                   RINEX VERSION / TYPE
G    1 C1C                                                  SYS / # / OBS TYPES
  2016    12    31    23    59   59.0000000     UTC         TIME OF FIRST OBS
                                                            END OF HEADER
> 2016 12 31 23 59 59.0000000  0  1
G01  20520514.852
> 2016 12 31 23 59 60.0000000  0  1
G01  20520515.852
> 2017 01 01 00 00  0.0000000  0  1
G01  20520516.852
> 2017 12 31 23 59 60.0000000  0  1
G01  20520517.852
";
        let (h, epochs, skipped) = read_all(text);
        assert_eq!(h.time_system, TimeSystem::Utc);
        let shown: Vec<String> = epochs.iter().map(|e| e.epoch().iso8601()).collect();
        assert_eq!(
            shown,
            [
                "2016-12-31T23:59:59",
                "2016-12-31T23:59:60",
                "2017-01-01T00:00:00"
            ]
        );
        let steps: Vec<i64> = epochs
            .windows(2)
            .map(|w| w[1].epoch().ns_since(w[0].epoch()))
            .collect();
        assert_eq!(steps, [1_000_000_000, 1_000_000_000]);
        // A second 60 where none was inserted is a bad epoch, reported.
        assert_eq!(skipped.len(), 1, "{skipped:?}");
        assert_eq!(skipped[0].line, 11);
        assert!(skipped[0].reason.contains("no leap second"), "{skipped:?}");
    }

    #[test]
    fn truncation_anywhere_never_panics() {
        for text in [V3_FILE.to_string(), v2_file(), BNC_FILE.to_string()] {
            for cut in 0..text.len() {
                if let Ok(r) = ObsReader::new(&text.as_bytes()[..cut]) {
                    for e in r {
                        e.expect("no I/O error from a slice");
                    }
                }
            }
        }
    }
}
