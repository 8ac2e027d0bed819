//! Bias-SINEX 1.00 code and phase biases (`.BIA`).
//!
//! [`read`] streams a Bias-SINEX file into a [`BiasFile`]: the `+BIAS/SOLUTION` records of type
//! `OSB` (observable-specific: one observation code) and `DSB` (differential: `OBS1` − `OBS2`),
//! each for a satellite (PRN) or a station, with its validity interval and value in ns
//! (`UNIT` `ns`; records in cycles are reported and skipped). Satellite records are queried with
//! [`BiasFile::osb_ns`] and [`BiasFile::dsb_ns`]; station records are kept and listed by
//! [`BiasFile::station_records`]. Other bias types (`ISB`) are counted.
//!
//! Sign convention (Bias-SINEX 1.00): an observation contains its bias, the corrected
//! observation is the observation minus the bias, and a DSB is the difference of the two OSBs,
//! DSB(OBS1−OBS2) = OSB(OBS1) − OSB(OBS2). Applying them is `pvt`'s (docs/algorithms/biases.md).
//!
//! The first line (`%=BIA 1.00 ...`) is required and a file must end its header blocks before
//! records; a bad header line is fatal with the line. A bad record (unreadable field, unknown
//! code or satellite, end before start, a value not finite) is reported in
//! [`BiasFile::skipped`] and skipped. Comment bytes that are not ASCII (latin-1 author names)
//! read as `?`.
//!
//! ```
//! let text = "%=BIA 1.00 COD 2024:228:38093 MGX 2024:223:00000 2024:224:00000 A 00000002
//! +BIAS/SOLUTION
//!  OSB  G073 G10           C1C       2024:223:00000 2024:224:00000 ns                  8.7869      0.0069
//!  DSB  G073 G10           C1C  C1W  2024:223:00000 2024:224:00000 ns                 -0.1808      0.0100
//! -BIAS/SOLUTION
//! %=ENDBIA
//! ";
//! let bia = obs::bias::read(text.as_bytes()).unwrap();
//! let g10 = obs::Sat::parse("G10").unwrap();
//! let t = obs::Epoch::parse_iso8601("2024-08-10T12:00:00", obs::TimeSystem::Gpst).unwrap();
//! let c1c = obs::ObsCode::parse("C1C").unwrap();
//! let c1w = obs::ObsCode::parse("C1W").unwrap();
//! assert_eq!(bia.osb_ns(g10, c1c, t), Some(8.7869));
//! assert_eq!(bia.dsb_ns(g10, c1c, c1w, t), Some(-0.1808));
//! ```

use std::collections::BTreeMap;
use std::io::BufRead;

use crate::error::unsupported;
use crate::time::{Calendar, Epoch, TimeSystem};
use crate::{Error, ObsCode, ParseError, ParseErrorKind, Sat};

/// One bias record.
#[derive(Debug, Clone, PartialEq)]
pub struct BiasRecord {
    /// `OBS1`.
    pub obs1: ObsCode,
    /// `OBS2` (DSB only).
    pub obs2: Option<ObsCode>,
    /// Start of validity (inclusive).
    pub start: Epoch,
    /// End of validity (exclusive); `None` when open.
    pub end: Option<Epoch>,
    /// Value (ns).
    pub value_ns: f64,
    /// 1-σ (ns), when given.
    pub sigma_ns: Option<f64>,
}

impl BiasRecord {
    fn valid_at(&self, t: Epoch) -> bool {
        self.distance_ns(t) == 0
    }

    /// How far `t` is from the validity interval (ns; 0 inside).
    fn distance_ns(&self, t: Epoch) -> i64 {
        let ns = t.gpst_ns();
        let start = self.start.gpst_ns();
        if ns < start {
            return start - ns;
        }
        match self.end.map(Epoch::gpst_ns) {
            Some(end) if ns >= end => ns - end + 1,
            _ => 0,
        }
    }
}

/// The record valid at `t`, or with `nearest` the one whose interval is nearest to it.
fn pick(records: &[BiasRecord], t: Epoch, nearest: bool) -> Option<f64> {
    match records.iter().find(|r| r.valid_at(t)) {
        Some(r) => Some(r.value_ns),
        None if nearest => records
            .iter()
            .min_by_key(|r| r.distance_ns(t))
            .map(|r| r.value_ns),
        None => None,
    }
}

/// A Bias-SINEX file in memory.
#[derive(Debug, Clone, Default)]
pub struct BiasFile {
    /// Format version (`1.00`).
    pub version: String,
    /// Agency of the first line.
    pub agency: String,
    /// Time system of the time tags (`TIME_SYSTEM`; GPS when absent).
    pub time_system: Option<TimeSystem>,
    osb: BTreeMap<(Sat, ObsCode), Vec<BiasRecord>>,
    dsb: BTreeMap<(Sat, ObsCode, ObsCode), Vec<BiasRecord>>,
    stations: BTreeMap<String, Vec<(String, BiasRecord)>>,
    others: BTreeMap<String, u64>,
    /// Records that could not be read; they were skipped.
    pub skipped: Vec<ParseError>,
}

impl BiasFile {
    /// OSB of `code` of `sat` valid at `t` (ns).
    pub fn osb_ns(&self, sat: Sat, code: ObsCode, t: Epoch) -> Option<f64> {
        pick(self.osb.get(&(sat, code))?, t, false)
    }

    /// DSB `obs1` − `obs2` of `sat` valid at `t` (ns), as recorded (not derived from OSBs).
    pub fn dsb_ns(&self, sat: Sat, obs1: ObsCode, obs2: ObsCode, t: Epoch) -> Option<f64> {
        pick(self.dsb.get(&(sat, obs1, obs2))?, t, false)
    }

    /// The bias of `code` relative to `reference` for `sat` at `t` (ns): OSB(code) −
    /// OSB(reference), else the DSB code − reference, else minus the DSB reference − code; 0 when
    /// the two codes are the same; `None` when the file gives neither.
    pub fn relative_ns(
        &self,
        sat: Sat,
        code: ObsCode,
        reference: ObsCode,
        t: Epoch,
    ) -> Option<f64> {
        self.relative(sat, code, reference, t, false)
    }

    /// As [`BiasFile::relative_ns`], but a time outside every validity interval takes the
    /// records of the nearest interval (a bias file of another day, biases drifting slowly: the
    /// caller's choice, never the default).
    pub fn relative_nearest_ns(
        &self,
        sat: Sat,
        code: ObsCode,
        reference: ObsCode,
        t: Epoch,
    ) -> Option<f64> {
        self.relative(sat, code, reference, t, true)
    }

    fn relative(
        &self,
        sat: Sat,
        code: ObsCode,
        reference: ObsCode,
        t: Epoch,
        nearest: bool,
    ) -> Option<f64> {
        if code == reference {
            return Some(0.0);
        }
        let osb = |c: ObsCode| pick(self.osb.get(&(sat, c))?, t, nearest);
        if let (Some(a), Some(b)) = (osb(code), osb(reference)) {
            return Some(a - b);
        }
        let dsb = |a: ObsCode, b: ObsCode| pick(self.dsb.get(&(sat, a, b))?, t, nearest);
        dsb(code, reference).or_else(|| dsb(reference, code).map(|x| -x))
    }

    /// Adds a satellite DSB record `record.obs1 − record.obs2` (biases that come from elsewhere
    /// than a Bias-SINEX file, such as broadcast inter-signal corrections); a record without
    /// `obs2` is an OSB.
    pub fn insert(&mut self, sat: Sat, record: BiasRecord) {
        match record.obs2 {
            Some(obs2) => self
                .dsb
                .entry((sat, record.obs1, obs2))
                .or_default()
                .push(record),
            None => self.osb.entry((sat, record.obs1)).or_default().push(record),
        }
    }

    /// Satellites with at least one OSB or DSB record.
    pub fn satellites(&self) -> Vec<Sat> {
        let mut v: Vec<Sat> = self
            .osb
            .keys()
            .map(|k| k.0)
            .chain(self.dsb.keys().map(|k| k.0))
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// Number of satellite OSB and DSB records.
    pub fn satellite_record_counts(&self) -> (usize, usize) {
        (
            self.osb.values().map(Vec::len).sum(),
            self.dsb.values().map(Vec::len).sum(),
        )
    }

    /// Station records, per station: (bias type, record).
    pub fn station_records(&self) -> &BTreeMap<String, Vec<(String, BiasRecord)>> {
        &self.stations
    }

    /// Records of other bias types (`ISB`), counted per type.
    pub fn other_records(&self) -> &BTreeMap<String, u64> {
        &self.others
    }
}

fn cols(line: &str, start: usize, width: usize) -> &str {
    let a = start.min(line.len());
    let b = (start + width).min(line.len());
    line.get(a..b).unwrap_or("")
}

/// `YYYY:DDD:SSSSS` in `system`; `0000:000:00000` is `None` (open).
fn time_tag(text: &str, system: TimeSystem) -> Result<Option<Epoch>, String> {
    let bad = || format!("time {text:?} (YYYY:DDD:SSSSS)");
    let parts: Vec<&str> = text.split(':').collect();
    let [y, d, s] = parts[..] else {
        return Err(bad());
    };
    let (year, doy, sod) = (
        y.parse::<i32>().map_err(|_| bad())?,
        d.parse::<u32>().map_err(|_| bad())?,
        s.parse::<i64>().map_err(|_| bad())?,
    );
    if year == 0 && doy == 0 && sod == 0 {
        return Ok(None);
    }
    let days = if crate::time::days_in_month(year, 2) == 29 {
        366
    } else {
        365
    };
    if !(1..=days).contains(&doy) || !(0..=86_400).contains(&sod) {
        return Err(bad());
    }
    let jan1 = Epoch::from_calendar(Calendar::midnight(year, 1, 1), system).map_err(|_| bad())?;
    Ok(Some(jan1.add_ns(
        (i64::from(doy) - 1) * 86_400_000_000_000 + sod * 1_000_000_000,
    )))
}

enum Target {
    Sat(Sat),
    Station(String),
}

fn record(line: &str, system: TimeSystem) -> Result<(String, Target, BiasRecord), String> {
    let kind = cols(line, 1, 4).trim().to_string();
    let prn = cols(line, 11, 3).trim();
    let station = cols(line, 15, 9).trim();
    let target = if !station.is_empty() {
        Target::Station(station.to_string())
    } else {
        Target::Sat(Sat::parse(prn).ok_or_else(|| format!("satellite {prn:?}"))?)
    };
    let code = |start: usize| -> Result<Option<ObsCode>, String> {
        let t = cols(line, start, 4).trim();
        if t.is_empty() {
            return Ok(None);
        }
        ObsCode::parse(t)
            .filter(|c| t.len() == 3 && c.to_string() == t)
            .map(Some)
            .ok_or_else(|| format!("observation code {t:?}"))
    };
    let obs1 = code(25)?.ok_or("no OBS1")?;
    let obs2 = code(30)?;
    let start = time_tag(cols(line, 35, 14).trim(), system)?.ok_or("no BIAS_START")?;
    let end = time_tag(cols(line, 50, 14).trim(), system)?;
    if end.is_some_and(|e| e.ns_since(start) <= 0) {
        return Err("BIAS_END not after BIAS_START".into());
    }
    let unit = cols(line, 65, 4).trim();
    if unit != "ns" {
        return Err(format!("unit {unit:?} (ns is read)"));
    }
    let number = |start: usize, width: usize, what: &str| -> Result<Option<f64>, String> {
        let t = cols(line, start, width).trim();
        if t.is_empty() {
            return Ok(None);
        }
        t.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && x.abs() < 1e6)
            .map(Some)
            .ok_or_else(|| format!("{what} {t:?}"))
    };
    let value_ns = number(70, 21, "value")?.ok_or("no value")?;
    let sigma_ns = number(92, 11, "standard deviation")?;
    match (kind.as_str(), obs2) {
        ("OSB", Some(_)) => return Err("OSB with an OBS2".into()),
        ("DSB", None) => return Err("DSB without an OBS2".into()),
        _ => {}
    }
    Ok((
        kind,
        target,
        BiasRecord {
            obs1,
            obs2,
            start,
            end,
            value_ns,
            sigma_ns,
        },
    ))
}

/// Reads a Bias-SINEX 1.00 file (already decompressed; see [`crate::open_decompressed`]).
pub fn read<R: BufRead>(reader: R) -> Result<BiasFile, Error> {
    let mut lines = crate::text::Lines::new(reader);
    let first = lines
        .next()?
        .ok_or_else(|| ParseError::new(1, ParseErrorKind::MissingHeaderEnd))?;
    let t: Vec<&str> = first.split_whitespace().collect();
    if t.first() != Some(&"%=BIA") || t.len() < 3 {
        return Err(unsupported(
            1,
            format!("not Bias-SINEX: {:?}", cols(&first, 0, 30)),
        ));
    }
    if !t[1].starts_with("1.") {
        return Err(unsupported(
            1,
            format!("Bias-SINEX version {} (1.00 is read)", t[1]),
        ));
    }
    let mut bia = BiasFile {
        version: t[1].to_string(),
        agency: t[2].to_string(),
        ..BiasFile::default()
    };
    let mut block = String::new();
    let mut system = TimeSystem::Gpst;
    loop {
        let line = match lines.next() {
            Ok(Some(l)) => l,
            Ok(None) => break,
            Err(Error::Parse(p)) => {
                bia.skipped.push(p);
                break;
            }
            Err(e) => return Err(e),
        };
        let here = lines.number;
        if line.starts_with("%=ENDBIA") {
            break;
        }
        if let Some(name) = line.strip_prefix('+') {
            block = name.trim().to_string();
            continue;
        }
        if line.starts_with('-') {
            block.clear();
            continue;
        }
        if line.starts_with('*') || line.trim().is_empty() {
            continue;
        }
        match block.as_str() {
            "BIAS/DESCRIPTION" => {
                let t: Vec<&str> = line.split_whitespace().collect();
                if t.first() == Some(&"TIME_SYSTEM") {
                    let code = t.get(1).copied().unwrap_or("");
                    system = match code {
                        "G" | "GPS" => TimeSystem::Gpst,
                        "E" | "GAL" => TimeSystem::Gst,
                        "C" | "BDT" => TimeSystem::Bdt,
                        "J" | "QZS" => TimeSystem::Qzsst,
                        "UTC" => TimeSystem::Utc,
                        "TAI" => TimeSystem::Tai,
                        _ => {
                            return Err(ParseError::new(
                                here,
                                ParseErrorKind::BadHeader {
                                    label: "TIME_SYSTEM".into(),
                                    problem: format!("time system {code:?}"),
                                },
                            )
                            .into())
                        }
                    };
                    bia.time_system = Some(system);
                }
            }
            "BIAS/SOLUTION" => match record(&line, system) {
                Ok((kind, Target::Station(name), r)) => {
                    bia.stations.entry(name).or_default().push((kind, r));
                }
                Ok((kind, Target::Sat(sat), r)) => match (kind.as_str(), r.obs2) {
                    ("OSB", _) => bia.osb.entry((sat, r.obs1)).or_default().push(r),
                    ("DSB", Some(o2)) => bia.dsb.entry((sat, r.obs1, o2)).or_default().push(r),
                    _ => *bia.others.entry(kind).or_default() += 1,
                },
                Err(reason) => bia
                    .skipped
                    .push(ParseError::new(here, ParseErrorKind::BadRecord(reason))),
            },
            _ => {}
        }
    }
    Ok(bia)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(iso: &str) -> Epoch {
        Epoch::parse_iso8601(iso, TimeSystem::Gpst).expect("time")
    }

    fn code(c: &str) -> ObsCode {
        ObsCode::parse(c).expect("code")
    }

    /// Hand-made file: OSB and DSB records, two validity intervals, a station record, an ISB
    /// counted, latin-1 bytes in a comment, damaged records reported with their lines.
    #[test]
    fn osb_dsb_intervals_stations_and_skips() {
        let mut text = b"%=BIA 1.00 XYZ 2024:228:38093 XYZ 2024:223:00000 2024:224:00000 A 00000009
+FILE/COMMENT
 A. J\xe4ggi, latin-1 in a comment
-FILE/COMMENT
+BIAS/DESCRIPTION
 TIME_SYSTEM                             G
-BIAS/DESCRIPTION
+BIAS/SOLUTION
*BIAS SVN_ PRN STATION__ OBS1 OBS2 BIAS_START____ BIAS_END______ UNIT __ESTIMATED_VALUE____ _STD_DEV___
 OSB  G073 G10           C1C       2024:223:00000 2024:223:43200 ns                  8.7869      0.0069
 OSB  G073 G10           C1C       2024:223:43200 2024:224:00000 ns                  8.9000      0.0069
 OSB  G073 G10           C1W       2024:223:00000 2024:224:00000 ns                  8.9677      0.0000
 DSB  G073 G10           C1C  C2W  2024:223:00000 2024:224:00000 ns                 -5.9824
 OSB       G19           C1C       2024:223:00000 0000:000:00000 ns                 -7.1182      0.0072
 OSB           TLSE      C1C       2024:223:00000 2024:224:00000 ns                  1.2500      0.0100
 ISB  G        TLSE      C1C  C1C  2024:223:00000 2024:224:00000 ns                  0.0000
 OSB  G073 G10           C1X       2024:223:00000 2024:224:00000 ns                  8.7.69      0.0069
 OSB  G073 G10           C1C       2024:224:00000 2024:223:00000 ns                  8.7869      0.0069
 OSB  G073 G10           C1C       2024:223:00000 2024:224:00000 cyc                 0.1000
 DSB  G073 G10           C1C       2024:223:00000 2024:224:00000 ns                  0.1000
-BIAS/SOLUTION
%=ENDBIA
"
        .to_vec();
        text.retain(|&b| b != b'\r');
        let bia = read(&text[..]).expect("valid header");
        let reasons: Vec<String> = bia.skipped.iter().map(|p| p.to_string()).collect();
        assert_eq!(
            reasons,
            [
                "line 17: value \"8.7.69\"",
                "line 18: BIAS_END not after BIAS_START",
                "line 19: unit \"cyc\" (ns is read)",
                "line 20: DSB without an OBS2",
            ]
        );
        let g10 = Sat::parse("G10").expect("id");
        let g19 = Sat::parse("G19").expect("id");
        // 2024-223 is 2024-08-10; the second interval starts at 12:00.
        assert_eq!(
            bia.osb_ns(g10, code("C1C"), t("2024-08-10T11:59:59")),
            Some(8.7869)
        );
        assert_eq!(
            bia.osb_ns(g10, code("C1C"), t("2024-08-10T12:00:00")),
            Some(8.9)
        );
        assert_eq!(bia.osb_ns(g10, code("C1C"), t("2024-08-11T00:00:00")), None);
        assert_eq!(bia.osb_ns(g10, code("C1C"), t("2024-08-09T23:59:59")), None);
        // Open end.
        assert_eq!(
            bia.osb_ns(g19, code("C1C"), t("2025-01-01T00:00:00")),
            Some(-7.1182)
        );
        // Relative: OSB difference (8.7869 - 8.9677 = -0.1808), DSB as given and reversed.
        let noon = t("2024-08-10T06:00:00");
        let rel = bia
            .relative_ns(g10, code("C1C"), code("C1W"), noon)
            .expect("OSBs");
        assert!((rel - -0.1808).abs() < 1e-12, "{rel}");
        assert_eq!(
            bia.relative_ns(g10, code("C1C"), code("C2W"), noon),
            Some(-5.9824)
        );
        assert_eq!(
            bia.relative_ns(g10, code("C2W"), code("C1C"), noon),
            Some(5.9824)
        );
        assert_eq!(
            bia.relative_ns(g10, code("C1W"), code("C1W"), noon),
            Some(0.0)
        );
        assert_eq!(bia.relative_ns(g19, code("C1C"), code("C1W"), noon), None);
        // Another day: nothing valid; the nearest interval on request (the 12:00-24:00 one).
        let jan = t("2024-01-01T12:00:00");
        assert_eq!(bia.relative_ns(g10, code("C1C"), code("C1W"), jan), None);
        let near = bia
            .relative_nearest_ns(g10, code("C1C"), code("C1W"), jan)
            .expect("near");
        assert!((near - (8.7869 - 8.9677)).abs() < 1e-12, "{near}");
        let sep = t("2024-09-01T00:00:00");
        let near = bia
            .relative_nearest_ns(g10, code("C1C"), code("C1W"), sep)
            .expect("near");
        assert!((near - (8.9 - 8.9677)).abs() < 1e-12, "{near}");
        assert_eq!(bia.satellite_record_counts(), (4, 1));
        assert_eq!(bia.station_records()["TLSE"].len(), 2);
        assert_eq!(bia.other_records().len(), 0);
        assert_eq!(bia.agency, "XYZ");
    }

    #[test]
    fn bad_first_line_and_time_system_are_fatal() {
        let fatal = |text: &str| read(text.as_bytes()).expect_err("fatal").to_string();
        assert!(fatal("").contains("END OF HEADER"));
        assert!(fatal("%=SNX 2.00 XYZ\n").starts_with("line 1: not a supported file"));
        assert!(fatal("%=BIA 2.00 XYZ\n").contains("version 2.00"));
        let ts = "%=BIA 1.00 XYZ\n+BIAS/DESCRIPTION\n TIME_SYSTEM   Q\n";
        assert!(
            fatal(ts).starts_with("line 3: header record \"TIME_SYSTEM\""),
            "{}",
            fatal(ts)
        );
    }
}
