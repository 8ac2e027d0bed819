//! Exact GNSS time: integer nanoseconds with a time system.
//!
//! An [`Epoch`] is a count of nanoseconds since 1980-01-06T00:00:00 *as read on the clock of its
//! own time system* (no leap seconds inside a scale), tagged with that [`TimeSystem`]. Calendar
//! fields map to that count without leap seconds; leap seconds only enter when converting between
//! a continuous scale (GPST, GST, BDT, QZSST, IRNSST, TAI) and UTC or GLONASST.
//!
//! A UTC or GLONASST count has no room for an inserted leap second (23:59:60 UTC, 02:59:60
//! GLONASST): such an epoch keeps the count of the second before and a flag
//! ([`Epoch::in_leap_second`]), so that it stays a distinct, correct instant, printed as
//! second 60 and converted to the continuous scales with the second it lasts.
//!
//! `i64` nanoseconds span ±292 years around 1980, which covers every GNSS file.

use std::fmt;

/// Nanoseconds in one second.
pub const NS_PER_S: i64 = 1_000_000_000;
/// Nanoseconds in one day.
pub const NS_PER_DAY: i64 = 86_400 * NS_PER_S;
/// Nanoseconds in one week.
pub const NS_PER_WEEK: i64 = 7 * NS_PER_DAY;
/// BDT = GPST - 14 s (BeiDou time started on 2006-01-01 UTC, 14 leap seconds after GPST).
pub const BDT_MINUS_GPST_NS: i64 = -14 * NS_PER_S;
/// TAI = GPST + 19 s.
pub const TAI_MINUS_GPST_NS: i64 = 19 * NS_PER_S;
/// GLONASST = UTC(SU) + 3 h.
pub const GLONASST_MINUS_UTC_NS: i64 = 3 * 3600 * NS_PER_S;

/// A GNSS time scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum TimeSystem {
    /// GPS time.
    Gpst,
    /// Galileo system time (steered to GPST's seconds; same count since 1980 here).
    Gst,
    /// BeiDou time (GPST - 14 s).
    Bdt,
    /// GLONASS time (UTC(SU) + 3 h, with leap seconds).
    Glonasst,
    /// Coordinated universal time.
    Utc,
    /// QZSS time (aligned to GPST).
    Qzsst,
    /// NavIC/IRNSS time (aligned to GPST).
    Irnsst,
    /// International atomic time (GPST + 19 s).
    Tai,
}

impl TimeSystem {
    /// The RINEX 3 "TIME OF FIRST OBS" / SP3 spelling (`GPS`, `GAL`, `BDT`, `GLO`, `UTC`, `QZS`,
    /// `IRN`, `TAI`).
    pub fn rinex_code(self) -> &'static str {
        match self {
            TimeSystem::Gpst => "GPS",
            TimeSystem::Gst => "GAL",
            TimeSystem::Bdt => "BDT",
            TimeSystem::Glonasst => "GLO",
            TimeSystem::Utc => "UTC",
            TimeSystem::Qzsst => "QZS",
            TimeSystem::Irnsst => "IRN",
            TimeSystem::Tai => "TAI",
        }
    }

    /// Parses a RINEX/SP3 time-system code (also accepts `GPST`, `GST`, `BDS`, `GLONASST`).
    pub fn from_rinex_code(code: &str) -> Option<TimeSystem> {
        Some(match code.trim() {
            "GPS" | "GPST" => TimeSystem::Gpst,
            "GAL" | "GST" => TimeSystem::Gst,
            "BDT" | "BDS" => TimeSystem::Bdt,
            "GLO" | "GLONASST" => TimeSystem::Glonasst,
            "UTC" => TimeSystem::Utc,
            "QZS" | "QZSST" => TimeSystem::Qzsst,
            "IRN" | "IRNSST" => TimeSystem::Irnsst,
            "TAI" => TimeSystem::Tai,
            _ => return None,
        })
    }

    /// The native time system of a RINEX constellation letter (G, E, C, R, J, I, S).
    pub fn of_constellation(letter: char) -> Option<TimeSystem> {
        Some(match letter {
            'G' | 'S' => TimeSystem::Gpst,
            'E' => TimeSystem::Gst,
            'C' => TimeSystem::Bdt,
            'R' => TimeSystem::Glonasst,
            'J' => TimeSystem::Qzsst,
            'I' => TimeSystem::Irnsst,
            _ => return None,
        })
    }
}

impl fmt::Display for TimeSystem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.rinex_code())
    }
}

/// GPST - UTC in whole seconds, from the first UTC instant it applies (as `(year, month, day)`).
const LEAP_TABLE: &[((i32, u32, u32), i64)] = &[
    ((1981, 7, 1), 1),
    ((1982, 7, 1), 2),
    ((1983, 7, 1), 3),
    ((1985, 7, 1), 4),
    ((1988, 1, 1), 5),
    ((1990, 1, 1), 6),
    ((1991, 1, 1), 7),
    ((1992, 7, 1), 8),
    ((1993, 7, 1), 9),
    ((1994, 7, 1), 10),
    ((1996, 1, 1), 11),
    ((1997, 7, 1), 12),
    ((1999, 1, 1), 13),
    ((2006, 1, 1), 14),
    ((2009, 1, 1), 15),
    ((2012, 7, 1), 16),
    ((2015, 7, 1), 17),
    ((2017, 1, 1), 18),
];

/// Days from 1980-01-06 to the civil date (proleptic Gregorian).
fn days_since_gps_epoch(year: i32, month: u32, day: u32) -> i64 {
    days_from_civil(year, month, day) - days_from_civil(1980, 1, 6)
}

/// Days since 1970-01-01 of a civil date (Howard Hinnant's algorithm).
fn days_from_civil(year: i32, month: u32, day: u32) -> i64 {
    let y = i64::from(year) - i64::from(month <= 2);
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let m = i64::from(month);
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Civil date of a day count since 1970-01-01.
fn civil_from_days(z: i64) -> (i32, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    ((y + i64::from(m <= 2)) as i32, m, d)
}

/// GPST - UTC (ns) at a UTC instant given as ns since 1980-01-06 on the UTC scale.
fn leap_ns_at_utc(utc_ns: i64) -> i64 {
    let mut leap = 0;
    for &((y, m, d), s) in LEAP_TABLE {
        if utc_ns >= days_since_gps_epoch(y, m, d) * NS_PER_DAY {
            leap = s;
        } else {
            break;
        }
    }
    leap * NS_PER_S
}

/// Whether a UTC count `utc_ns` (second 59 of a minute) is in the last second of a UTC day
/// that ends with an inserted leap second.
fn precedes_leap_second(utc_ns: i64) -> bool {
    let next = utc_ns.div_euclid(NS_PER_S) * NS_PER_S + NS_PER_S;
    LEAP_TABLE
        .iter()
        .any(|&((y, m, d), _)| days_since_gps_epoch(y, m, d) * NS_PER_DAY == next)
}

/// For a GPST instant inside an inserted leap second: GPST - UTC after it (ns).
fn leap_second_at_gpst(gpst_ns: i64) -> Option<i64> {
    LEAP_TABLE.iter().find_map(|&((y, m, d), s)| {
        let step = days_since_gps_epoch(y, m, d) * NS_PER_DAY + s * NS_PER_S;
        (gpst_ns >= step - NS_PER_S && gpst_ns < step).then_some(s * NS_PER_S)
    })
}

/// GPST - UTC (ns) at a GPST instant.
fn leap_ns_at_gpst(gpst_ns: i64) -> i64 {
    let mut leap = 0;
    for &((y, m, d), s) in LEAP_TABLE {
        // The step happens at UTC midnight, i.e. at GPST midnight + the new offset.
        if gpst_ns >= days_since_gps_epoch(y, m, d) * NS_PER_DAY + s * NS_PER_S {
            leap = s;
        } else {
            break;
        }
    }
    leap * NS_PER_S
}

/// A calendar date and time of day, as written in RINEX epoch lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Calendar {
    /// Full year (e.g. 2024).
    pub year: i32,
    /// Month 1-12.
    pub month: u32,
    /// Day of month 1-31.
    pub day: u32,
    /// Hour 0-23.
    pub hour: u32,
    /// Minute 0-59.
    pub minute: u32,
    /// Nanoseconds within the minute (0 ≤ ns < 61 s, to allow a leap second label).
    pub nanos_of_minute: i64,
}

impl Calendar {
    /// 00:00:00 of a day.
    pub fn midnight(year: i32, month: u32, day: u32) -> Calendar {
        Calendar {
            year,
            month,
            day,
            hour: 0,
            minute: 0,
            nanos_of_minute: 0,
        }
    }
}

/// Why a calendar could not become an [`Epoch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum TimeError {
    /// A field is outside its calendar range.
    #[error("calendar field out of range: {field} = {value}")]
    OutOfRange {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: i64,
    },
    /// Second 60 where no leap second was inserted (a continuous scale has none; UTC and
    /// GLONASST only at the end of a UTC day with one).
    #[error(
        "second 60 at {year:04}-{month:02}-{day:02}T{hour:02}:{minute:02} {system}: \
         no leap second was inserted then"
    )]
    NoLeapSecond {
        /// Year as written.
        year: i32,
        /// Month.
        month: u32,
        /// Day.
        day: u32,
        /// Hour.
        hour: u32,
        /// Minute.
        minute: u32,
        /// The time system.
        system: TimeSystem,
    },
}

/// An instant: nanoseconds since 1980-01-06T00:00:00 on the clock of `system`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Epoch {
    ns: i64,
    system: TimeSystem,
    /// Inside an inserted leap second of UTC or GLONASST: `ns` is the count of the second
    /// before (23:59:59.f for 23:59:60.f).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "std::ops::Not::not")
    )]
    leap: bool,
}

impl Epoch {
    /// From a nanosecond count since 1980-01-06 on `system`'s own clock.
    pub const fn from_ns(ns: i64, system: TimeSystem) -> Epoch {
        Epoch {
            ns,
            system,
            leap: false,
        }
    }

    /// From calendar fields read on `system`'s clock. Validates ranges; second 60 (up to
    /// 60.999...) only inside an inserted leap second of UTC or GLONASST
    /// ([`TimeError::NoLeapSecond`] elsewhere).
    pub fn from_calendar(cal: Calendar, system: TimeSystem) -> Result<Epoch, TimeError> {
        let check = |field, value: i64, lo: i64, hi: i64| {
            if value < lo || value > hi {
                Err(TimeError::OutOfRange { field, value })
            } else {
                Ok(())
            }
        };
        check("year", i64::from(cal.year), 1900, 2200)?;
        check("month", i64::from(cal.month), 1, 12)?;
        let mdays = days_in_month(cal.year, cal.month);
        check("day", i64::from(cal.day), 1, i64::from(mdays))?;
        check("hour", i64::from(cal.hour), 0, 23)?;
        check("minute", i64::from(cal.minute), 0, 59)?;
        check(
            "nanoseconds of minute",
            cal.nanos_of_minute,
            0,
            61 * NS_PER_S - 1,
        )?;
        let days = days_since_gps_epoch(cal.year, cal.month, cal.day);
        let leap = cal.nanos_of_minute >= 60 * NS_PER_S;
        // A leap second keeps the count of second 59.
        let ns = days * NS_PER_DAY
            + i64::from(cal.hour) * 3600 * NS_PER_S
            + i64::from(cal.minute) * 60 * NS_PER_S
            + cal.nanos_of_minute
            - if leap { NS_PER_S } else { 0 };
        if leap {
            let utc_ns = match system {
                TimeSystem::Utc => Some(ns),
                TimeSystem::Glonasst => Some(ns - GLONASST_MINUS_UTC_NS),
                _ => None,
            };
            if !utc_ns.is_some_and(precedes_leap_second) {
                return Err(TimeError::NoLeapSecond {
                    year: cal.year,
                    month: cal.month,
                    day: cal.day,
                    hour: cal.hour,
                    minute: cal.minute,
                    system,
                });
            }
        }
        Ok(Epoch { ns, system, leap })
    }

    /// From a GPS week and nanoseconds of week, on `system`'s clock (for GST/BDT weeks use
    /// [`Epoch::from_week_ns_native`]).
    pub const fn from_gps_week_ns(week: i64, ns_of_week: i64, system: TimeSystem) -> Epoch {
        Epoch::from_ns(week * NS_PER_WEEK + ns_of_week, system)
    }

    /// From a week and nanoseconds of week counted from the system's own week origin: GST weeks
    /// from 1999-08-22 (GPS week 1024), BDT weeks from 2006-01-01 (GPS week 1356); others as GPS.
    pub fn from_week_ns_native(week: i64, ns_of_week: i64, system: TimeSystem) -> Epoch {
        let gps_week = match system {
            TimeSystem::Gst => week + 1024,
            TimeSystem::Bdt => week + 1356,
            _ => week,
        };
        // 2006-01-01 (BDT week 0) and 1999-08-22 (GST week 0) are Sundays: whole GPS weeks.
        Epoch::from_ns(gps_week * NS_PER_WEEK + ns_of_week, system)
    }

    /// Nanoseconds since 1980-01-06 on this epoch's own clock (inside a leap second: the count
    /// of the second before, see [`Epoch::in_leap_second`]).
    pub const fn ns(self) -> i64 {
        self.ns
    }

    /// Whether this UTC or GLONASST epoch lies in an inserted leap second (23:59:60 UTC).
    pub const fn in_leap_second(self) -> bool {
        self.leap
    }

    /// The time system.
    pub const fn system(self) -> TimeSystem {
        self.system
    }

    /// The same instant on another clock (leap seconds applied for UTC and GLONASST).
    pub fn to_system(self, target: TimeSystem) -> Epoch {
        if target == self.system {
            return self;
        }
        let gpst = self.gpst_ns();
        let utc = || match leap_second_at_gpst(gpst) {
            // Second 60: the count of second 59 (GPST - UTC was one second less before it).
            Some(after_ns) => (gpst - after_ns, true),
            None => (gpst - leap_ns_at_gpst(gpst), false),
        };
        let (ns, leap) = match target {
            TimeSystem::Gpst | TimeSystem::Gst | TimeSystem::Qzsst | TimeSystem::Irnsst => {
                (gpst, false)
            }
            TimeSystem::Bdt => (gpst + BDT_MINUS_GPST_NS, false),
            TimeSystem::Tai => (gpst + TAI_MINUS_GPST_NS, false),
            TimeSystem::Utc => utc(),
            TimeSystem::Glonasst => {
                let (ns, leap) = utc();
                (ns + GLONASST_MINUS_UTC_NS, leap)
            }
        };
        Epoch {
            ns,
            system: target,
            leap,
        }
    }

    /// This instant in GPST nanoseconds since 1980-01-06.
    pub fn gpst_ns(self) -> i64 {
        match self.system {
            TimeSystem::Gpst | TimeSystem::Gst | TimeSystem::Qzsst | TimeSystem::Irnsst => self.ns,
            TimeSystem::Bdt => self.ns - BDT_MINUS_GPST_NS,
            TimeSystem::Tai => self.ns - TAI_MINUS_GPST_NS,
            TimeSystem::Utc | TimeSystem::Glonasst => {
                let utc = match self.system {
                    TimeSystem::Glonasst => self.ns - GLONASST_MINUS_UTC_NS,
                    _ => self.ns,
                };
                // Inside a leap second the count is that of second 59, one second earlier.
                utc + leap_ns_at_utc(utc) + if self.leap { NS_PER_S } else { 0 }
            }
        }
    }

    /// GPS week and nanoseconds of week of this instant's own count (not converted).
    pub fn week_ns(self) -> (i64, i64) {
        (
            self.ns.div_euclid(NS_PER_WEEK),
            self.ns.rem_euclid(NS_PER_WEEK),
        )
    }

    /// GPS week and seconds of week in GPST.
    pub fn gps_week_tow_s(self) -> (i64, f64) {
        let g = self.gpst_ns();
        (
            g.div_euclid(NS_PER_WEEK),
            g.rem_euclid(NS_PER_WEEK) as f64 / NS_PER_S as f64,
        )
    }

    /// Calendar fields on this epoch's own clock (second 60 inside a leap second).
    pub fn calendar(self) -> Calendar {
        let days = self.ns.div_euclid(NS_PER_DAY);
        let rem = self.ns.rem_euclid(NS_PER_DAY);
        let (year, month, day) = civil_from_days(days + days_from_civil(1980, 1, 6));
        let hour = (rem / (3600 * NS_PER_S)) as u32;
        let minute = ((rem / (60 * NS_PER_S)) % 60) as u32;
        Calendar {
            year,
            month,
            day,
            hour,
            minute,
            nanos_of_minute: rem % (60 * NS_PER_S) + if self.leap { NS_PER_S } else { 0 },
        }
    }

    /// Day of year (1-366) on this epoch's own clock.
    pub fn day_of_year(self) -> u32 {
        let c = self.calendar();
        (days_from_civil(c.year, c.month, c.day) - days_from_civil(c.year, 1, 1) + 1) as u32
    }

    /// Seconds (with fraction) from `earlier` to `self`, both converted to GPST.
    pub fn seconds_since(self, earlier: Epoch) -> f64 {
        (self.gpst_ns() - earlier.gpst_ns()) as f64 / NS_PER_S as f64
    }

    /// Nanoseconds from `earlier` to `self`, both converted to GPST.
    pub fn ns_since(self, earlier: Epoch) -> i64 {
        self.gpst_ns() - earlier.gpst_ns()
    }

    /// The instant `ns` nanoseconds later, on the same clock. On UTC and GLONASST the elapsed
    /// time counts an inserted leap second: across one the clock reading moves by a second
    /// less.
    pub fn add_ns(self, ns: i64) -> Epoch {
        match self.system {
            TimeSystem::Utc | TimeSystem::Glonasst => {
                Epoch::from_ns(self.gpst_ns() + ns, TimeSystem::Gpst).to_system(self.system)
            }
            _ => Epoch::from_ns(self.ns + ns, self.system),
        }
    }

    /// ISO 8601 on its own clock, whole seconds when the fraction is zero
    /// (`2024-01-01T12:00:00`, else `2024-01-01T12:00:00.005`).
    pub fn iso8601(self) -> String {
        let c = self.calendar();
        let sec = c.nanos_of_minute / NS_PER_S;
        let frac = c.nanos_of_minute % NS_PER_S;
        let mut s = format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
            c.year, c.month, c.day, c.hour, c.minute, sec
        );
        if frac != 0 {
            let f = format!("{frac:09}");
            s.push('.');
            s.push_str(f.trim_end_matches('0'));
        }
        s
    }

    /// Parses `YYYY-MM-DDTHH:MM:SS[.fff]` (a `Z` or space separator accepted) on `system`'s clock.
    pub fn parse_iso8601(text: &str, system: TimeSystem) -> Option<Epoch> {
        let t = text.trim().trim_end_matches('Z');
        let (date, time) = t.split_once(['T', ' '])?;
        let mut d = date.split('-');
        let year: i32 = d.next()?.parse().ok()?;
        let month: u32 = d.next()?.parse().ok()?;
        let day: u32 = d.next()?.parse().ok()?;
        let mut h = time.split(':');
        let hour: u32 = h.next()?.parse().ok()?;
        let minute: u32 = h.next()?.parse().ok()?;
        let sec_text = h.next().unwrap_or("0");
        let nanos = parse_seconds_ns(sec_text)?;
        Epoch::from_calendar(
            Calendar {
                year,
                month,
                day,
                hour,
                minute,
                nanos_of_minute: nanos,
            },
            system,
        )
        .ok()
    }
}

impl PartialOrd for Epoch {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Epoch {
    /// Ordered as instants (both converted to GPST), then by system for a total order.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.gpst_ns()
            .cmp(&other.gpst_ns())
            .then(self.system.cmp(&other.system))
    }
}

impl fmt::Display for Epoch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.iso8601(), self.system)
    }
}

/// Days in a month of the proleptic Gregorian calendar.
pub fn days_in_month(year: i32, month: u32) -> u32 {
    match month {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if (year % 4 == 0 && year % 100 != 0) || year % 400 == 0 => 29,
        2 => 28,
        _ => 0,
    }
}

/// Parses a decimal seconds field (`30.0050000`, `0`, `59.9999999`) exactly into nanoseconds;
/// digits beyond the ninth decimal are rounded half up. `None` on anything but digits and one dot.
pub fn parse_seconds_ns(text: &str) -> Option<i64> {
    let t = text.trim();
    if t.is_empty() {
        return None;
    }
    let (int_part, frac_part) = match t.split_once('.') {
        Some((i, f)) => (i, f),
        None => (t, ""),
    };
    if !int_part.bytes().all(|b| b.is_ascii_digit())
        || !frac_part.bytes().all(|b| b.is_ascii_digit())
        || (int_part.is_empty() && frac_part.is_empty())
        || int_part.len() > 6
    {
        return None;
    }
    let whole: i64 = if int_part.is_empty() {
        0
    } else {
        int_part.parse().ok()?
    };
    let mut frac: i64 = 0;
    for (i, b) in frac_part.bytes().enumerate() {
        if i < 9 {
            frac = frac * 10 + i64::from(b - b'0');
        } else {
            if i == 9 && b >= b'5' {
                frac += 1;
            }
            break;
        }
    }
    for _ in frac_part.len()..9 {
        frac *= 10;
    }
    Some(whole * NS_PER_S + frac)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cal(year: i32, month: u32, day: u32, hour: u32, minute: u32, sec_ns: i64) -> Calendar {
        Calendar {
            year,
            month,
            day,
            hour,
            minute,
            nanos_of_minute: sec_ns,
        }
    }

    #[test]
    fn gps_epoch_is_zero() {
        let e = Epoch::from_calendar(cal(1980, 1, 6, 0, 0, 0), TimeSystem::Gpst).unwrap();
        assert_eq!(e.ns(), 0);
        assert_eq!(Calendar::midnight(1980, 1, 6), cal(1980, 1, 6, 0, 0, 0));
        let day2 = Epoch::from_calendar(Calendar::midnight(1980, 1, 7), TimeSystem::Gpst).unwrap();
        assert_eq!(day2.ns(), NS_PER_DAY);
    }

    #[test]
    fn known_week_and_tow() {
        // RTKLIB reference header: 2024/01/01 12:00:00 GPST = week 2295, 129600 s.
        let e = Epoch::from_calendar(cal(2024, 1, 1, 12, 0, 0), TimeSystem::Gpst).unwrap();
        assert_eq!(e.gps_week_tow_s(), (2295, 129_600.0));
    }

    #[test]
    fn calendar_round_trip_over_decades() {
        let mut ns = -5 * NS_PER_DAY;
        while ns < 60 * 366 * NS_PER_DAY {
            let e = Epoch::from_ns(ns + 12_345_678_901, TimeSystem::Gpst);
            let back = Epoch::from_calendar(e.calendar(), TimeSystem::Gpst).unwrap();
            assert_eq!(back, e);
            ns += 7 * NS_PER_DAY + 3_600 * NS_PER_S;
        }
    }

    #[test]
    fn leap_seconds_2017() {
        let utc = Epoch::from_calendar(cal(2024, 1, 1, 0, 0, 0), TimeSystem::Utc).unwrap();
        let gps = utc.to_system(TimeSystem::Gpst);
        assert_eq!(gps.ns() - utc.ns(), 18 * NS_PER_S);
        assert_eq!(gps.to_system(TimeSystem::Utc), utc);
        let before = Epoch::from_calendar(cal(2016, 12, 31, 23, 59, 0), TimeSystem::Utc).unwrap();
        assert_eq!(before.gpst_ns() - before.ns(), 17 * NS_PER_S);
    }

    #[test]
    fn bdt_and_glonass_offsets() {
        let g = Epoch::from_calendar(cal(2023, 1, 1, 12, 0, 0), TimeSystem::Gpst).unwrap();
        assert_eq!(g.to_system(TimeSystem::Bdt).ns(), g.ns() - 14 * NS_PER_S);
        let r = g.to_system(TimeSystem::Glonasst);
        assert_eq!(r.ns(), g.ns() - 18 * NS_PER_S + 3 * 3600 * NS_PER_S);
        assert_eq!(r.to_system(TimeSystem::Gpst), g);
    }

    #[test]
    fn native_weeks() {
        // BDT week 0 starts 2006-01-01 00:00:00 BDT; GST week 0 at 1999-08-22 00:00 GST.
        let b = Epoch::from_week_ns_native(0, 0, TimeSystem::Bdt);
        assert_eq!(b.calendar(), cal(2006, 1, 1, 0, 0, 0));
        let e = Epoch::from_week_ns_native(0, 0, TimeSystem::Gst);
        assert_eq!(e.calendar(), cal(1999, 8, 22, 0, 0, 0));
    }

    #[test]
    fn seconds_field_is_exact() {
        assert_eq!(parse_seconds_ns("30.0050000"), Some(30_005_000_000));
        assert_eq!(parse_seconds_ns(" 0.0000000"), Some(0));
        assert_eq!(parse_seconds_ns("59.9999999"), Some(59_999_999_900));
        assert_eq!(parse_seconds_ns("1.0000000005"), Some(1_000_000_001));
        assert_eq!(parse_seconds_ns("1.2.3"), None);
        assert_eq!(parse_seconds_ns("-1"), None);
        assert_eq!(parse_seconds_ns(""), None);
    }

    #[test]
    fn iso_round_trip() {
        let e = Epoch::parse_iso8601("2005-04-02T00:00:30.005", TimeSystem::Gpst).unwrap();
        assert_eq!(e.iso8601(), "2005-04-02T00:00:30.005");
        let e = Epoch::parse_iso8601("2024-01-01T12:00:00", TimeSystem::Gpst).unwrap();
        assert_eq!(e.iso8601(), "2024-01-01T12:00:00");
        assert_eq!(e.day_of_year(), 1);
    }

    #[test]
    fn leap_second_is_its_own_instant() {
        // 2016-12-31T23:59:60 UTC was inserted: GPST - UTC went from 17 to 18 s, so UTC
        // 23:59:59, 23:59:60 and 00:00:00 are GPST 00:00:16, 00:00:17 and 00:00:18
        // (IERS Bulletin C 52; GPST = UTC + 17 s before, + 18 s after).
        let gps = |sec| {
            Epoch::from_calendar(cal(2017, 1, 1, 0, 0, sec * NS_PER_S), TimeSystem::Gpst)
                .expect("valid")
        };
        let s59 = Epoch::from_calendar(cal(2016, 12, 31, 23, 59, 59 * NS_PER_S), TimeSystem::Utc);
        let s60 = Epoch::from_calendar(
            cal(2016, 12, 31, 23, 59, 60 * NS_PER_S + 250_000_000),
            TimeSystem::Utc,
        );
        let s00 = Epoch::from_calendar(cal(2017, 1, 1, 0, 0, 0), TimeSystem::Utc);
        let (s59, s60, s00) = (s59.unwrap(), s60.unwrap(), s00.unwrap());
        assert_eq!(s59.gpst_ns(), gps(16).ns());
        assert_eq!(s60.gpst_ns(), gps(17).ns() + 250_000_000);
        assert_eq!(s00.gpst_ns(), gps(18).ns());
        assert!(s60.in_leap_second() && !s59.in_leap_second() && !s00.in_leap_second());
        assert!(s59 < s60 && s60 < s00);
        assert_ne!(s60, s00);
        assert_eq!(s60.iso8601(), "2016-12-31T23:59:60.25");
        assert_eq!(s60.calendar().nanos_of_minute, 60_250_000_000);
        assert_eq!(s00.ns_since(s59), 2 * NS_PER_S);
        // Back and forth through GPST, at every quarter second around the step.
        for q in -8..12 {
            let g = Epoch::from_ns(gps(16).ns() + q * NS_PER_S / 4, TimeSystem::Gpst);
            for sys in [TimeSystem::Utc, TimeSystem::Glonasst] {
                let u = g.to_system(sys);
                assert_eq!(u.gpst_ns(), g.ns(), "{q} {sys}");
                assert_eq!(u.in_leap_second(), (4..8).contains(&q), "{q} {sys}");
                let again = Epoch::from_calendar(u.calendar(), sys).expect("round trip");
                assert_eq!(again, u, "{q} {sys}");
            }
        }
        // GLONASST (UTC(SU) + 3 h): the same second is 02:59:60 on 2017-01-01.
        let r60 = Epoch::from_calendar(cal(2017, 1, 1, 2, 59, 60 * NS_PER_S), TimeSystem::Glonasst)
            .expect("GLONASST leap second");
        assert_eq!(r60.gpst_ns(), gps(17).ns());
        // Elapsed time across the leap second: 2 s after 23:59:59 is 00:00:00.
        assert_eq!(s59.add_ns(2 * NS_PER_S), s00);
        assert_eq!(s59.add_ns(NS_PER_S).iso8601(), "2016-12-31T23:59:60");
    }

    #[test]
    fn second_60_outside_a_leap_second_is_an_error() {
        for (c, sys) in [
            // A continuous scale has none.
            (cal(2016, 12, 31, 23, 59, 60 * NS_PER_S), TimeSystem::Gpst),
            (cal(2016, 12, 31, 23, 59, 60 * NS_PER_S), TimeSystem::Gst),
            // No leap second at the end of 2017, nor at 22:59 UTC.
            (cal(2017, 12, 31, 23, 59, 60 * NS_PER_S), TimeSystem::Utc),
            (cal(2016, 12, 31, 22, 59, 60 * NS_PER_S), TimeSystem::Utc),
            // GLONASST's leap second is at 02:59 Moscow time, not at 23:59.
            (
                cal(2016, 12, 31, 23, 59, 60 * NS_PER_S),
                TimeSystem::Glonasst,
            ),
        ] {
            let e = Epoch::from_calendar(c, sys).expect_err("no leap second");
            assert!(e.to_string().contains("no leap second"), "{e}");
        }
        // Every leap second of the table is accepted (1981-07-01 ... 2017-01-01).
        for &((y, m, d), _) in LEAP_TABLE {
            let (py, pm, pd) = civil_from_days(days_from_civil(y, m, d) - 1);
            let c = cal(py, pm, pd, 23, 59, 60 * NS_PER_S);
            assert!(
                Epoch::from_calendar(c, TimeSystem::Utc).is_ok(),
                "{py}-{pm}-{pd}"
            );
        }
    }

    #[test]
    fn bad_calendar_is_error() {
        assert!(Epoch::from_calendar(cal(2023, 2, 29, 0, 0, 0), TimeSystem::Gpst).is_err());
        assert!(Epoch::from_calendar(cal(2024, 2, 29, 0, 0, 0), TimeSystem::Gpst).is_ok());
        assert!(Epoch::from_calendar(cal(2024, 13, 1, 0, 0, 0), TimeSystem::Gpst).is_err());
    }
}
