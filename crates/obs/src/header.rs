//! The header of an observation file, and its line-by-line parser.

use crate::codes::{rinex2_to_3, ObsCode};
use crate::time::parse_seconds_ns;
use crate::{Calendar, Constellation, Epoch, ParseError, ParseErrorKind, Sat, TimeSystem};

/// Receiver or antenna identification (`REC # / TYPE / VERS`, `ANT # / TYPE`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Equipment {
    /// Serial number.
    pub number: String,
    /// Type (model).
    pub kind: String,
    /// Firmware version (receivers only).
    pub version: String,
}

/// One `SYS / PHASE SHIFT` record.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PhaseShift {
    /// The system.
    pub system: Constellation,
    /// The phase code it applies to; `None` for a record with only the system letter.
    pub code: Option<ObsCode>,
    /// The correction applied (cycles); `None` when blank.
    pub correction_cycles: Option<f64>,
    /// The satellites it applies to (empty: all of the system).
    pub sats: Vec<Sat>,
}

/// One `SYS / SCALE FACTOR` record: the listed codes (all when empty) were multiplied by
/// `factor` before writing; the reader divides them back.
#[derive(Debug, Clone, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ScaleFactor {
    /// The system.
    pub system: Constellation,
    /// 1, 10, 100 or 1000.
    pub factor: u32,
    /// The codes it applies to; empty means all codes of the system.
    pub codes: Vec<ObsCode>,
}

/// An observation code of the header that is not a RINEX 3/4 code for its system (`SX1` as
/// BNC writes, a band the system does not have): its column is read past in every record and
/// never returned, so [`ObsHeader::codes`] holds only codes the format defines.
#[derive(Debug, Clone, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SkippedCode {
    /// The system whose list named it (RINEX 2: the code's column is skipped for every
    /// system, and this is GPS).
    pub system: Constellation,
    /// The code as written.
    pub code: String,
    /// The header line.
    pub line: u64,
}

/// The header of a RINEX 2/3/4 observation file.
///
/// Observation codes are RINEX 3 codes for every version (RINEX 2 types are mapped with
/// [`crate::rinex2_to_3`]); [`ObsHeader::codes`] gives, per system, the order of the values in
/// each satellite's record of an [`crate::ObsEpoch`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct ObsHeader {
    /// Format version as written (2.11, 3.04, 4.00).
    pub version: f64,
    /// Major version: 2, 3 or 4.
    pub version_major: u8,
    /// Satellite system letter of the file (`M` for mixed; `G` when blank).
    pub system_letter: char,
    /// `PGM / RUN BY / DATE` of the first such record: program, agency, date.
    pub program: [String; 3],
    /// `MARKER NAME`.
    pub marker_name: String,
    /// `MARKER NUMBER`.
    pub marker_number: Option<String>,
    /// `MARKER TYPE`.
    pub marker_type: Option<String>,
    /// `OBSERVER / AGENCY`.
    pub observer_agency: [String; 2],
    /// `REC # / TYPE / VERS`.
    pub receiver: Equipment,
    /// `ANT # / TYPE`.
    pub antenna: Equipment,
    /// `APPROX POSITION XYZ` (m, ECEF); approximate, never a truth.
    pub approx_position_m: Option<[f64; 3]>,
    /// `ANTENNA: DELTA H/E/N` (m): antenna reference point above the marker, east, north.
    pub antenna_delta_hen_m: Option<[f64; 3]>,
    /// Observation codes per system, indexed by [`Constellation::index`].
    codes: [Vec<ObsCode>; 7],
    /// Per system: the record columns (0-based, in file order) of [`ObsHeader::skipped_codes`].
    skipped_columns: [Vec<usize>; 7],
    /// Codes of the header that are not RINEX 3/4 observation codes, in header order: their
    /// columns are skipped (the caller warns).
    pub skipped_codes: Vec<SkippedCode>,
    /// RINEX 2 only: the two-character types in file order (same order as [`ObsHeader::codes`]).
    pub rinex2_types: Vec<String>,
    /// `INTERVAL` (s).
    pub interval_s: Option<f64>,
    /// `TIME OF FIRST OBS`, in [`ObsHeader::time_system`].
    pub time_of_first_obs: Option<Epoch>,
    /// `TIME OF LAST OBS`, in [`ObsHeader::time_system`].
    pub time_of_last_obs: Option<Epoch>,
    /// The time system of every epoch in the file: the system of TIME OF FIRST OBS; when blank,
    /// that of a single-system file, else GPST. `GLO` is UTC (RINEX: GLONASS time tags are
    /// UTC(SU)).
    pub time_system: TimeSystem,
    /// `RCV CLOCK OFFS APPL`: whether epochs and observations are corrected by the receiver
    /// clock offset.
    pub rcv_clock_offset_applied: Option<bool>,
    /// `GLONASS SLOT / FRQ #`: slot and frequency number (-7..+6).
    pub glonass_slots: Vec<(u8, i8)>,
    /// `SYS / PHASE SHIFT` records.
    pub phase_shifts: Vec<PhaseShift>,
    /// `SYS / SCALE FACTOR` records.
    pub scale_factors: Vec<ScaleFactor>,
    /// `LEAP SECONDS` (current number, GPST - UTC in s).
    pub leap_seconds: Option<i32>,
    /// `SIGNAL STRENGTH UNIT`.
    pub signal_strength_unit: Option<String>,
    /// `# OF SATELLITES`.
    pub num_satellites: Option<u32>,
    /// `WAVELENGTH FACT L1/2` (RINEX 2 default factors).
    pub wavelength_factors: Option<[u8; 2]>,
    /// `COMMENT` lines of the header, in order.
    pub comments: Vec<String>,
    /// Other records, kept verbatim as (label, content): e.g. `GLONASS COD/PHS/BIS`, `DOI`,
    /// `LICENSE OF USE`, `STATION INFORMATION` of RINEX 4.
    pub other_records: Vec<(String, String)>,
}

impl ObsHeader {
    /// An empty RINEX 3.05 header in GPST (no codes): a start for the writer.
    pub fn new_v3() -> ObsHeader {
        ObsHeader {
            version: 3.05,
            version_major: 3,
            system_letter: 'M',
            program: Default::default(),
            marker_name: String::new(),
            marker_number: None,
            marker_type: None,
            observer_agency: Default::default(),
            receiver: Equipment::default(),
            antenna: Equipment::default(),
            approx_position_m: None,
            antenna_delta_hen_m: None,
            codes: Default::default(),
            skipped_columns: Default::default(),
            skipped_codes: Vec::new(),
            rinex2_types: Vec::new(),
            interval_s: None,
            time_of_first_obs: None,
            time_of_last_obs: None,
            time_system: TimeSystem::Gpst,
            rcv_clock_offset_applied: None,
            glonass_slots: Vec::new(),
            phase_shifts: Vec::new(),
            scale_factors: Vec::new(),
            leap_seconds: None,
            signal_strength_unit: None,
            num_satellites: None,
            wavelength_factors: None,
            comments: Vec::new(),
            other_records: Vec::new(),
        }
    }

    /// The observation codes of `system`, in record order (empty if the system has none).
    pub fn codes(&self, system: Constellation) -> &[ObsCode] {
        &self.codes[system.index()]
    }

    /// Sets the observation codes of `system` (for building a header to write).
    pub fn set_codes(&mut self, system: Constellation, codes: Vec<ObsCode>) {
        self.codes[system.index()] = codes;
        self.skipped_columns[system.index()].clear();
        self.skipped_codes.retain(|c| c.system != system);
    }

    /// Columns of a satellite record of `system` in the file: [`ObsHeader::codes`] and the
    /// skipped ones.
    pub fn column_count(&self, system: Constellation) -> usize {
        self.codes[system.index()].len() + self.skipped_columns[system.index()].len()
    }

    /// Per record column of `system` (file order): whether its value is returned (its code is
    /// in [`ObsHeader::codes`]) or skipped.
    pub(crate) fn kept_columns(&self, system: Constellation) -> Vec<bool> {
        let mut kept = vec![true; self.column_count(system)];
        for &c in &self.skipped_columns[system.index()] {
            if let Some(k) = kept.get_mut(c) {
                *k = false;
            }
        }
        kept
    }

    /// Systems that have observation codes, in [`Constellation::ALL`] order.
    pub fn systems(&self) -> impl Iterator<Item = Constellation> + '_ {
        Constellation::ALL
            .into_iter()
            .filter(|s| !self.codes[s.index()].is_empty())
    }

    /// Index of `code` in the record of a satellite of `system`.
    pub fn code_index(&self, system: Constellation, code: ObsCode) -> Option<usize> {
        self.codes[system.index()].iter().position(|&c| c == code)
    }

    /// The GLONASS frequency number of slot `slot`, from `GLONASS SLOT / FRQ #`.
    pub fn glonass_frequency(&self, slot: u8) -> Option<i8> {
        self.glonass_slots
            .iter()
            .find(|&&(s, _)| s == slot)
            .map(|&(_, f)| f)
    }
}

/// Maximum number of header lines accepted (keeps memory bounded on garbage input).
pub(crate) const MAX_HEADER_LINES: u64 = 100_000;

/// Text of columns `a..b` (clipped to the line), as `&str` (non-UTF-8 becomes empty).
pub(crate) fn cols(line: &[u8], a: usize, b: usize) -> &str {
    let b = b.min(line.len());
    if a >= b {
        return "";
    }
    std::str::from_utf8(&line[a..b]).unwrap_or("")
}

/// Columns `a..b` as trimmed text; bytes that are not UTF-8 become U+FFFD.
fn text(line: &[u8], a: usize, b: usize) -> String {
    lossy(line, a, b).trim().to_string()
}

/// Columns `a..b` with trailing blanks cut; bytes that are not UTF-8 become U+FFFD.
fn text_end(line: &[u8], a: usize, b: usize) -> String {
    lossy(line, a, b).trim_end().to_string()
}

fn lossy(line: &[u8], a: usize, b: usize) -> std::borrow::Cow<'_, str> {
    let b = b.min(line.len());
    if a >= b {
        return std::borrow::Cow::Borrowed("");
    }
    String::from_utf8_lossy(&line[a..b])
}

/// [`Sat::parse`] on ASCII text only (it slices by bytes: non-ASCII text is no satellite).
pub(crate) fn parse_sat(text: &str) -> Option<Sat> {
    if text.is_ascii() {
        Sat::parse(text)
    } else {
        None
    }
}

/// Multi-line records in progress.
#[derive(Debug)]
enum Pending {
    None,
    /// `SYS / # / OBS TYPES`: system and number still to read.
    SysTypes(Constellation, usize),
    /// `# / TYPES OF OBSERV`: number still to read.
    Rinex2Types(usize),
    /// `GLONASS SLOT / FRQ #`: number still to read.
    Slots(usize),
    /// `SYS / PHASE SHIFT`: satellites still to read for the last record.
    PhaseSats(usize),
    /// `SYS / SCALE FACTOR`: codes still to read for the last record.
    ScaleCodes(usize),
}

/// Builds an [`ObsHeader`] from its lines, one at a time.
pub(crate) struct HeaderParser {
    h: ObsHeader,
    pending: Pending,
    pending_label: &'static str,
    first_obs: Option<(Calendar, String)>,
    last_obs: Option<(Calendar, String)>,
    seen_version: bool,
    seen_pgm: bool,
    rinex2_codes: Vec<String>,
    /// RINEX 2: columns of types that are not RINEX 2 types.
    rinex2_skipped: Vec<usize>,
}

/// The outcome of feeding one line.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Feed {
    /// More header lines follow.
    More,
    /// `END OF HEADER` was read.
    End,
}

fn bad(line: u64, label: &str, problem: impl Into<String>) -> ParseError {
    ParseError::new(
        line,
        ParseErrorKind::BadHeader {
            label: label.to_string(),
            problem: problem.into(),
        },
    )
}

/// A blank-allowed float field.
fn opt_f64(line_no: u64, label: &str, text: &str, what: &str) -> Result<Option<f64>, ParseError> {
    let t = text.trim();
    if t.is_empty() {
        return Ok(None);
    }
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        _ => Err(bad(line_no, label, format!("{what}: cannot read {t:?}"))),
    }
}

/// A blank-allowed integer field.
fn opt_i64(line_no: u64, label: &str, text: &str, what: &str) -> Result<Option<i64>, ParseError> {
    let t = text.trim();
    if t.is_empty() {
        return Ok(None);
    }
    t.parse::<i64>()
        .map(Some)
        .map_err(|_| bad(line_no, label, format!("{what}: cannot read {t:?}")))
}

fn xyz(line_no: u64, label: &str, line: &[u8]) -> Result<Option<[f64; 3]>, ParseError> {
    let mut v = [0.0; 3];
    let mut any = false;
    for (i, out) in v.iter_mut().enumerate() {
        if let Some(x) = opt_f64(
            line_no,
            label,
            cols(line, 14 * i, 14 * i + 14),
            "coordinate",
        )? {
            *out = x;
            any = true;
        }
    }
    Ok(any.then_some(v))
}

/// Calendar fields of `TIME OF FIRST/LAST OBS` (5I6, F13.7, 5X, A3).
fn time_record(line_no: u64, label: &str, line: &[u8]) -> Result<(Calendar, String), ParseError> {
    let mut f = [0i64; 5];
    for (i, out) in f.iter_mut().enumerate() {
        *out = opt_i64(line_no, label, cols(line, 6 * i, 6 * i + 6), "date field")?
            .ok_or_else(|| bad(line_no, label, "blank date field"))?;
    }
    // Seconds and time system: read as words, as some writers shift them by a column.
    let mut words = cols(line, 30, 60).split_whitespace();
    let sec_text = words.next().unwrap_or("");
    let system = words.next().unwrap_or("").to_string();
    if words.next().is_some() {
        let text = cols(line, 30, 60).trim();
        return Err(bad(
            line_no,
            label,
            format!("cannot read seconds and time system {text:?}"),
        ));
    }
    let nanos = parse_seconds_ns(sec_text)
        .ok_or_else(|| bad(line_no, label, format!("cannot read seconds {sec_text:?}")))?;
    let in_range = |v: i64, lo: i64, hi: i64| v >= lo && v <= hi;
    if !(in_range(f[0], 1900, 2200)
        && in_range(f[1], 1, 12)
        && in_range(f[2], 1, 31)
        && in_range(f[3], 0, 23)
        && in_range(f[4], 0, 59))
    {
        return Err(bad(line_no, label, "date or time out of range"));
    }
    let cal = Calendar {
        year: f[0] as i32,
        month: f[1] as u32,
        day: f[2] as u32,
        hour: f[3] as u32,
        minute: f[4] as u32,
        nanos_of_minute: nanos,
    };
    Ok((cal, system))
}

/// The time system a `TIME OF FIRST OBS` code stands for in an observation file.
fn obs_time_system(code: &str) -> Option<TimeSystem> {
    match code {
        // RINEX 3.05 §5.7: "GLO (= UTC time system)": GLONASS time tags are UTC(SU).
        "GLO" => Some(TimeSystem::Utc),
        c => TimeSystem::from_rinex_code(c),
    }
}

impl HeaderParser {
    pub(crate) fn new() -> HeaderParser {
        HeaderParser {
            h: ObsHeader::new_v3(),
            pending: Pending::None,
            pending_label: "",
            first_obs: None,
            last_obs: None,
            seen_version: false,
            seen_pgm: false,
            rinex2_codes: Vec::new(),
            rinex2_skipped: Vec::new(),
        }
    }

    /// Feeds one line (without line ending); `line_no` is 1-based.
    pub(crate) fn feed(&mut self, line: &[u8], line_no: u64) -> Result<Feed, ParseError> {
        let label_full = cols(line, 60, line.len());
        let label = label_full.trim();
        if !self.seen_version {
            return self.first_line(line, line_no, label);
        }
        // A multi-line record must continue with the same label.
        if !matches!(self.pending, Pending::None) && label != self.pending_label {
            return Err(self.unfinished(line_no));
        }
        match label {
            "END OF HEADER" => return Ok(Feed::End),
            "COMMENT" => self.h.comments.push(text_end(line, 0, 60)),
            "PGM / RUN BY / DATE" => {
                if !self.seen_pgm {
                    self.seen_pgm = true;
                    self.h.program = [0, 20, 40].map(|a| text(line, a, a + 20));
                }
            }
            "MARKER NAME" => self.h.marker_name = text(line, 0, 60),
            "MARKER NUMBER" => self.h.marker_number = Some(text(line, 0, 20)),
            "MARKER TYPE" => self.h.marker_type = Some(text(line, 0, 20)),
            "OBSERVER / AGENCY" => self.h.observer_agency = [text(line, 0, 20), text(line, 20, 60)],
            "REC # / TYPE / VERS" => {
                self.h.receiver = Equipment {
                    number: text(line, 0, 20),
                    kind: text(line, 20, 40),
                    version: text(line, 40, 60),
                }
            }
            "ANT # / TYPE" => {
                self.h.antenna = Equipment {
                    number: text(line, 0, 20),
                    kind: text(line, 20, 40),
                    version: String::new(),
                }
            }
            "APPROX POSITION XYZ" => self.h.approx_position_m = xyz(line_no, label, line)?,
            "ANTENNA: DELTA H/E/N" => self.h.antenna_delta_hen_m = xyz(line_no, label, line)?,
            "SYS / # / OBS TYPES" => self.sys_obs_types(line, line_no, label)?,
            "# / TYPES OF OBSERV" => self.rinex2_types(line, line_no, label)?,
            "INTERVAL" => {
                self.h.interval_s =
                    opt_f64(line_no, label, cols(line, 0, 10), "interval")?.filter(|&v| v > 0.0)
            }
            "TIME OF FIRST OBS" => self.first_obs = Some(time_record(line_no, label, line)?),
            "TIME OF LAST OBS" => self.last_obs = Some(time_record(line_no, label, line)?),
            "RCV CLOCK OFFS APPL" => {
                self.h.rcv_clock_offset_applied =
                    opt_i64(line_no, label, cols(line, 0, 6), "flag")?.map(|v| v == 1)
            }
            "GLONASS SLOT / FRQ #" => self.glonass_slots(line, line_no, label)?,
            "SYS / PHASE SHIFT" | "SYS / PHASE SHIFTS" => self.phase_shift(line, line_no, label)?,
            "SYS / SCALE FACTOR" => self.scale_factor(line, line_no, label)?,
            "LEAP SECONDS" => {
                self.h.leap_seconds = opt_i64(line_no, label, cols(line, 0, 6), "leap seconds")?
                    .and_then(|v| i32::try_from(v).ok())
            }
            "SIGNAL STRENGTH UNIT" => self.h.signal_strength_unit = Some(text(line, 0, 20)),
            "# OF SATELLITES" => {
                self.h.num_satellites = opt_i64(line_no, label, cols(line, 0, 6), "count")?
                    .and_then(|v| v.try_into().ok())
            }
            "WAVELENGTH FACT L1/2" => {
                // Only the default record (no satellite list) sets the file default.
                let n = opt_i64(line_no, label, cols(line, 12, 18), "count")?.unwrap_or(0);
                if n == 0 {
                    let l1 = opt_i64(line_no, label, cols(line, 0, 6), "factor")?.unwrap_or(1);
                    let l2 = opt_i64(line_no, label, cols(line, 6, 12), "factor")?.unwrap_or(1);
                    self.h.wavelength_factors = Some([l1.clamp(0, 9) as u8, l2.clamp(0, 9) as u8]);
                }
            }
            // Per-satellite counts are recomputed from the data by whoever needs them.
            "PRN / # OF OBS" => {}
            "" if line.iter().all(|b| b.is_ascii_whitespace()) => {}
            _ => {
                if self.h.other_records.len() < 10_000 {
                    self.h
                        .other_records
                        .push((label.to_string(), text_end(line, 0, 60)));
                }
            }
        }
        Ok(Feed::More)
    }

    fn unfinished(&self, line_no: u64) -> ParseError {
        let what = match self.pending {
            Pending::SysTypes(_, n) | Pending::Rinex2Types(n) => {
                format!("{n} more observation types announced than listed")
            }
            Pending::Slots(n) => format!("{n} more GLONASS slots announced than listed"),
            Pending::PhaseSats(n) => format!("{n} more satellites announced than listed"),
            Pending::ScaleCodes(n) => format!("{n} more codes announced than listed"),
            Pending::None => "record incomplete".to_string(),
        };
        bad(line_no, self.pending_label, what)
    }

    fn first_line(&mut self, line: &[u8], line_no: u64, label: &str) -> Result<Feed, ParseError> {
        let unsupported =
            |what: String| ParseError::new(line_no, ParseErrorKind::UnsupportedFormat(what));
        if label.starts_with("CRINEX VERS") {
            return Err(unsupported(
                "Hatanaka-compressed (CRINEX) text: decode it first (obs::open does)".into(),
            ));
        }
        if label != "RINEX VERSION / TYPE" {
            let shown: String = cols(line, 0, 80).trim().chars().take(60).collect();
            return Err(unsupported(format!(
                "first line is not RINEX VERSION / TYPE: {shown:?}"
            )));
        }
        let version = opt_f64(line_no, label, cols(line, 0, 9), "version")?
            .ok_or_else(|| bad(line_no, label, "blank version"))?;
        let major = version.floor();
        if !(2.0..5.0).contains(&major) {
            return Err(unsupported(format!("RINEX version {version}")));
        }
        let file_type = cols(line, 20, 21);
        if file_type != "O" {
            return Err(unsupported(format!(
                "file type {:?} (not an observation file)",
                cols(line, 20, 40).trim()
            )));
        }
        let letter = cols(line, 40, 41).chars().next().unwrap_or(' ');
        let letter = if letter == ' ' { 'G' } else { letter };
        if letter != 'M' && Constellation::from_letter(letter).is_none() {
            return Err(bad(
                line_no,
                label,
                format!("unknown satellite system {letter:?}"),
            ));
        }
        self.h.version = version;
        self.h.version_major = major as u8;
        self.h.system_letter = letter;
        self.seen_version = true;
        Ok(Feed::More)
    }

    fn sys_obs_types(&mut self, line: &[u8], line_no: u64, label: &str) -> Result<(), ParseError> {
        let (system, mut remaining) = match self.pending {
            Pending::SysTypes(s, n) => {
                if !cols(line, 0, 6).trim().is_empty() {
                    return Err(self.unfinished(line_no));
                }
                (s, n)
            }
            _ => {
                let letter = cols(line, 0, 1).chars().next().unwrap_or(' ');
                let system = Constellation::from_letter(letter)
                    .filter(|_| letter != ' ')
                    .ok_or_else(|| bad(line_no, label, format!("unknown system {letter:?}")))?;
                let n = opt_i64(line_no, label, cols(line, 3, 6), "number of types")?
                    .ok_or_else(|| bad(line_no, label, "blank number of types"))?;
                if !(0..=999).contains(&n) {
                    return Err(bad(line_no, label, format!("{n} observation types")));
                }
                self.h.codes[system.index()].clear();
                self.h.skipped_columns[system.index()].clear();
                self.h.skipped_codes.retain(|c| c.system != system);
                (system, n as usize)
            }
        };
        for k in 0..13 {
            let text = cols(line, 7 + 4 * k, 10 + 4 * k).trim();
            if remaining == 0 {
                if !text.is_empty() {
                    return Err(bad(
                        line_no,
                        label,
                        "more observation types listed than announced",
                    ));
                }
                continue;
            }
            if text.is_empty() {
                break;
            }
            let i = system.index();
            match ObsCode::parse(text).filter(|c| text.len() == 3 && c.is_rinex3(system)) {
                Some(code) => self.h.codes[i].push(code),
                None => {
                    let column = self.h.codes[i].len() + self.h.skipped_columns[i].len();
                    self.h.skipped_columns[i].push(column);
                    self.h.skipped_codes.push(SkippedCode {
                        system,
                        code: text.to_string(),
                        line: line_no,
                    });
                }
            }
            remaining -= 1;
        }
        self.set_pending(
            if remaining > 0 {
                Pending::SysTypes(system, remaining)
            } else {
                Pending::None
            },
            "SYS / # / OBS TYPES",
        );
        Ok(())
    }

    fn rinex2_types(&mut self, line: &[u8], line_no: u64, label: &str) -> Result<(), ParseError> {
        let mut remaining = match self.pending {
            Pending::Rinex2Types(n) => {
                if !cols(line, 0, 6).trim().is_empty() {
                    return Err(self.unfinished(line_no));
                }
                n
            }
            _ => {
                let n = opt_i64(line_no, label, cols(line, 0, 6), "number of types")?
                    .ok_or_else(|| bad(line_no, label, "blank number of types"))?;
                if !(0..=999).contains(&n) {
                    return Err(bad(line_no, label, format!("{n} observation types")));
                }
                self.rinex2_codes.clear();
                self.rinex2_skipped.clear();
                self.h.skipped_codes.clear();
                n as usize
            }
        };
        for k in 0..9 {
            let text = cols(line, 6 + 6 * k, 12 + 6 * k).trim();
            if remaining == 0 {
                if !text.is_empty() {
                    return Err(bad(
                        line_no,
                        label,
                        format!(
                            "more observation types listed than the {} announced",
                            self.rinex2_codes.len() + self.rinex2_skipped.len()
                        ),
                    ));
                }
                continue;
            }
            if text.is_empty() {
                break;
            }
            let b = text.as_bytes();
            if b.len() == 2 && b[0].is_ascii_uppercase() && b[1].is_ascii_digit() {
                self.rinex2_codes.push(text.to_string());
            } else {
                // Not a RINEX 2 type: its column is skipped (for every system).
                self.rinex2_skipped
                    .push(self.rinex2_codes.len() + self.rinex2_skipped.len());
                self.h.skipped_codes.push(SkippedCode {
                    system: Constellation::Gps,
                    code: text.to_string(),
                    line: line_no,
                });
            }
            remaining -= 1;
        }
        self.set_pending(
            if remaining > 0 {
                Pending::Rinex2Types(remaining)
            } else {
                Pending::None
            },
            "# / TYPES OF OBSERV",
        );
        Ok(())
    }

    fn glonass_slots(&mut self, line: &[u8], line_no: u64, label: &str) -> Result<(), ParseError> {
        let mut remaining = match self.pending {
            Pending::Slots(n) => n,
            _ => {
                let n =
                    opt_i64(line_no, label, cols(line, 0, 3), "number of satellites")?.unwrap_or(0);
                n.clamp(0, 999) as usize
            }
        };
        for k in 0..8 {
            let a = 4 + 7 * k;
            let sat_text = cols(line, a, a + 3).trim();
            if sat_text.is_empty() {
                continue;
            }
            let sat = parse_sat(sat_text)
                .filter(|s| s.system == Constellation::Glonass)
                .ok_or_else(|| bad(line_no, label, format!("bad satellite {sat_text:?}")))?;
            let f = opt_i64(line_no, label, cols(line, a + 4, a + 6), "frequency number")?
                .ok_or_else(|| bad(line_no, label, "blank frequency number"))?;
            if !(-7..=13).contains(&f) {
                return Err(bad(line_no, label, format!("frequency number {f}")));
            }
            self.h.glonass_slots.push((sat.prn, f as i8));
            remaining = remaining.saturating_sub(1);
        }
        self.set_pending(
            if remaining > 0 {
                Pending::Slots(remaining)
            } else {
                Pending::None
            },
            "GLONASS SLOT / FRQ #",
        );
        Ok(())
    }

    fn phase_shift(&mut self, line: &[u8], line_no: u64, label: &str) -> Result<(), ParseError> {
        let this_label = if label == "SYS / PHASE SHIFTS" {
            "SYS / PHASE SHIFTS"
        } else {
            "SYS / PHASE SHIFT"
        };
        let (mut remaining, first_col) = match self.pending {
            Pending::PhaseSats(n) => (n, 19),
            _ => {
                let letter = cols(line, 0, 1).chars().next().unwrap_or(' ');
                let system = Constellation::from_letter(letter)
                    .filter(|_| letter != ' ')
                    .ok_or_else(|| bad(line_no, label, format!("unknown system {letter:?}")))?;
                let code_text = cols(line, 2, 5).trim();
                let code =
                    if code_text.is_empty() {
                        None
                    } else {
                        Some(ObsCode::parse(code_text).ok_or_else(|| {
                            bad(line_no, label, format!("bad code {code_text:?}"))
                        })?)
                    };
                let correction_cycles = opt_f64(line_no, label, cols(line, 6, 14), "correction")?;
                let n = opt_i64(line_no, label, cols(line, 16, 18), "number of satellites")?
                    .unwrap_or(0)
                    .clamp(0, 999) as usize;
                self.h.phase_shifts.push(PhaseShift {
                    system,
                    code,
                    correction_cycles,
                    sats: Vec::new(),
                });
                (n, 19)
            }
        };
        for k in 0..10 {
            let a = first_col + 4 * k;
            let t = cols(line, a, a + 3).trim();
            if t.is_empty() {
                continue;
            }
            let sat =
                parse_sat(t).ok_or_else(|| bad(line_no, label, format!("bad satellite {t:?}")))?;
            if let Some(last) = self.h.phase_shifts.last_mut() {
                last.sats.push(sat);
            }
            remaining = remaining.saturating_sub(1);
        }
        self.set_pending(
            if remaining > 0 {
                Pending::PhaseSats(remaining)
            } else {
                Pending::None
            },
            this_label,
        );
        Ok(())
    }

    fn scale_factor(&mut self, line: &[u8], line_no: u64, label: &str) -> Result<(), ParseError> {
        let mut remaining = match self.pending {
            Pending::ScaleCodes(n) => n,
            _ => {
                let letter = cols(line, 0, 1).chars().next().unwrap_or(' ');
                let system = Constellation::from_letter(letter)
                    .filter(|_| letter != ' ')
                    .ok_or_else(|| bad(line_no, label, format!("unknown system {letter:?}")))?;
                let factor = opt_i64(line_no, label, cols(line, 2, 6), "factor")?.unwrap_or(1);
                if ![1, 10, 100, 1000].contains(&factor) {
                    return Err(bad(line_no, label, format!("scale factor {factor}")));
                }
                let n = opt_i64(line_no, label, cols(line, 8, 10), "number of codes")?
                    .unwrap_or(0)
                    .clamp(0, 999) as usize;
                self.h.scale_factors.push(ScaleFactor {
                    system,
                    factor: factor as u32,
                    codes: Vec::new(),
                });
                n
            }
        };
        for k in 0..12 {
            let a = 11 + 4 * k;
            let t = cols(line, a, a + 3).trim();
            if t.is_empty() {
                continue;
            }
            let code =
                ObsCode::parse(t).ok_or_else(|| bad(line_no, label, format!("bad code {t:?}")))?;
            if let Some(last) = self.h.scale_factors.last_mut() {
                last.codes.push(code);
            }
            remaining = remaining.saturating_sub(1);
        }
        self.set_pending(
            if remaining > 0 {
                Pending::ScaleCodes(remaining)
            } else {
                Pending::None
            },
            "SYS / SCALE FACTOR",
        );
        Ok(())
    }

    fn set_pending(&mut self, p: Pending, label: &'static str) {
        self.pending = p;
        self.pending_label = label;
    }

    /// Checks completeness and returns the header (`line_no`: the END OF HEADER line).
    pub(crate) fn finish(mut self, line_no: u64) -> Result<ObsHeader, ParseError> {
        if !matches!(self.pending, Pending::None) {
            return Err(self.unfinished(line_no));
        }
        let h = &mut self.h;
        if h.version_major == 2 {
            if self.rinex2_codes.is_empty() {
                return Err(bad(
                    line_no,
                    "# / TYPES OF OBSERV",
                    "no observation types in the header",
                ));
            }
            for sys in Constellation::ALL {
                h.codes[sys.index()] = self
                    .rinex2_codes
                    .iter()
                    .map(|c| {
                        rinex2_to_3(sys, c).unwrap_or_else(|| {
                            let b = c.as_bytes();
                            ObsCode::from_bytes([b[0], b[1], b' '])
                        })
                    })
                    .collect();
            }
            h.rinex2_types = std::mem::take(&mut self.rinex2_codes);
            for sys in Constellation::ALL {
                h.skipped_columns[sys.index()] = self.rinex2_skipped.clone();
            }
        } else if h.codes.iter().all(Vec::is_empty) {
            let problem = if h.skipped_codes.is_empty() {
                "no observation types in the header".to_string()
            } else {
                let shown: Vec<&str> = h.skipped_codes.iter().map(|c| c.code.as_str()).collect();
                format!(
                    "no RINEX 3/4 observation code in the header (only {})",
                    shown.join(" ")
                )
            };
            return Err(bad(line_no, "SYS / # / OBS TYPES", problem));
        }
        // Time system: TIME OF FIRST OBS, else that of a single-system file, else GPST.
        let default_system = match h.system_letter {
            'R' => TimeSystem::Utc,
            c => TimeSystem::of_constellation(c).unwrap_or(TimeSystem::Gpst),
        };
        h.time_system = match &self.first_obs {
            Some((_, code)) if !code.is_empty() => obs_time_system(code).ok_or_else(|| {
                bad(
                    line_no,
                    "TIME OF FIRST OBS",
                    format!("unknown time system {code:?}"),
                )
            })?,
            _ => default_system,
        };
        let ts = h.time_system;
        let to_epoch =
            |rec: &Option<(Calendar, String)>, label: &str| -> Result<Option<Epoch>, ParseError> {
                match rec {
                    None => Ok(None),
                    Some((cal, _)) => Epoch::from_calendar(*cal, ts)
                        .map(Some)
                        .map_err(|e| bad(line_no, label, e.to_string())),
                }
            };
        h.time_of_first_obs = to_epoch(&self.first_obs, "TIME OF FIRST OBS")?;
        h.time_of_last_obs = to_epoch(&self.last_obs, "TIME OF LAST OBS")?;
        Ok(self.h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ObsHeader, ParseError> {
        let mut p = HeaderParser::new();
        for (i, line) in text.lines().enumerate() {
            if p.feed(line.as_bytes(), i as u64 + 1)? == Feed::End {
                return p.finish(i as u64 + 1);
            }
        }
        Err(ParseError::new(0, ParseErrorKind::MissingHeaderEnd))
    }

    const V3: &str =
        "     3.04           OBSERVATION DATA    M                   RINEX VERSION / TYPE
G   20 C1C C1X C2W C2X C5X D1C D1X D2W D2X D5X L1C L1X L2W  SYS / # / OBS TYPES
       L2X L5X S1C S1X S2W S2X S5X                          SYS / # / OBS TYPES
  9 R03  5 R04  6 R05  1 R13 -2 R14 -7 R15  0 R22 -3 R23  3 GLONASS SLOT / FRQ #
    R24  2                                                  GLONASS SLOT / FRQ #
G L1X  0.25000                                              SYS / PHASE SHIFT
  2024     1     1    12     0    0.0000000     GPS         TIME OF FIRST OBS
    18                                                      LEAP SECONDS
                                                            END OF HEADER
";

    #[test]
    fn rinex3_header_fields() {
        let h = parse(V3).expect("valid header");
        assert_eq!(h.version_major, 3);
        assert_eq!(h.codes(Constellation::Gps).len(), 20);
        assert_eq!(h.codes(Constellation::Gps)[19].to_string(), "S5X");
        assert_eq!(h.glonass_slots.len(), 9);
        assert_eq!(h.glonass_frequency(14), Some(-7));
        assert_eq!(h.phase_shifts[0].correction_cycles, Some(0.25));
        assert_eq!(h.leap_seconds, Some(18));
        assert_eq!(h.time_system, TimeSystem::Gpst);
        assert_eq!(
            h.time_of_first_obs.map(|e| e.iso8601()).as_deref(),
            Some("2024-01-01T12:00:00")
        );
    }

    #[test]
    fn announced_type_count_must_match() {
        let short = V3.replace("G   20", "G   21");
        let e = parse(&short).expect_err("21 announced, 20 listed");
        assert_eq!(e.line, 4, "{e}");
        let long = V3.replace("G   20", "G   19");
        let e = parse(&long).expect_err("19 announced, 20 listed");
        assert_eq!(e.line, 3, "{e}");
    }

    #[test]
    fn rinex2_types_are_mapped() {
        let text =
            "     2.11           OBSERVATION DATA    G (GPS)             RINEX VERSION / TYPE
    10    C1    L1    S1    C2    L2    S2    P2    C5    L5# / TYPES OF OBSERV
          S5                                                # / TYPES OF OBSERV
                                                            END OF HEADER
";
        let h = parse(text).expect("valid header");
        let shown: Vec<String> = h
            .codes(Constellation::Gps)
            .iter()
            .map(|c| c.to_string())
            .collect();
        assert_eq!(
            shown,
            ["C1C", "L1C", "S1C", "C2X", "L2W", "S2W", "C2W", "C5X", "L5X", "S5X"]
        );
        assert_eq!(h.rinex2_types.len(), 10);
    }

    #[test]
    fn bad_first_lines() {
        for text in [
            "",
            "garbage\n",
            "     3.04           NAVIGATION DATA     M                   RINEX VERSION / TYPE\n",
        ] {
            let mut p = HeaderParser::new();
            let r = text.lines().next().map(|l| p.feed(l.as_bytes(), 1));
            if let Some(r) = r {
                assert!(r.is_err(), "{text:?}");
            }
        }
    }
}
