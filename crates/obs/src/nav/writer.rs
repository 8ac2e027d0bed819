//! A RINEX 3.05 navigation writer for broadcast ephemerides (GPS LNAV, QZSS LNAV, Galileo
//! I/NAV and F/NAV, BeiDou D1/D2, GLONASS FDMA).
//!
//! Values are written as `D19.12` (13 significant digits, `e` exponent). A value read from
//! RINEX, or passed through [`round_to_field`], is written back unchanged, so for such
//! ephemerides write → [`crate::nav::read`] gives records equal to the ones written (tested).
//! NavIC and SBAS records are refused (`InvalidInput`): nothing in the project writes them yet.
//! GLONASS values in km come back as km × 1000, equal to the metres written within 1e-12
//! relative.
//!
//! ```
//! use obs::nav::writer::{NavWriter, NavWriterConfig};
//! let w = NavWriter::new(Vec::new(), &NavWriterConfig::default())?;
//! let bytes = w.finish()?;
//! let nav = obs::nav::read(bytes.as_slice()).expect("a valid (empty) file");
//! assert_eq!(nav.header.version_x100, 305);
//! assert!(nav.ephemerides.is_empty());
//! # Ok::<(), std::io::Error>(())
//! ```

use std::fmt::Write as _;
use std::io::{self, Write};

use crate::nav::Ephemeris;
use crate::time::NS_PER_S;
use crate::{Constellation, Epoch};

/// What goes into the header of a written navigation file. `Default`: a mixed file, empty
/// program fields, no comments, leap seconds unknown. `#[non_exhaustive]`: start from
/// `NavWriterConfig::default()` and assign the fields to change.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct NavWriterConfig {
    /// The file's constellation; `None` writes a mixed (`M`) file.
    pub system: Option<Constellation>,
    /// `PGM / RUN BY / DATE`: program, agency, date (each clipped to 20 characters).
    pub program: [String; 3],
    /// `COMMENT` lines (each clipped to 60 characters).
    pub comments: Vec<String>,
    /// `LEAP SECONDS` (GPST - UTC), when known.
    pub leap_seconds: Option<i32>,
}

/// Writes a RINEX 3.05 navigation file: the header at [`NavWriter::new`], then one record per
/// [`NavWriter::write_ephemeris`].
pub struct NavWriter<W: Write> {
    out: W,
    line: String,
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn clip(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}

/// `x` formatted as RINEX `D19.12` (`-1.234567890123e+05`, 19 characters). Magnitudes below
/// 1e-99 are written as zero; non-finite values and magnitudes of 1e100 or more are an error.
pub fn format_d19(x: f64) -> io::Result<String> {
    if !x.is_finite() {
        return Err(invalid(format!("value {x} is not finite")));
    }
    let x = if x.abs() < 1e-99 { 0.0 } else { x };
    let s = format!("{:.12e}", x.abs());
    let (mantissa, exp) = s
        .split_once('e')
        .ok_or_else(|| invalid(format!("cannot format {x}")))?;
    let exp: i32 = exp
        .parse()
        .map_err(|_| invalid(format!("cannot format {x}")))?;
    if exp.abs() > 99 {
        return Err(invalid(format!("value {x} does not fit D19.12")));
    }
    let sign = if x < 0.0 { '-' } else { ' ' };
    let esign = if exp < 0 { '-' } else { '+' };
    Ok(format!("{sign}{mantissa}e{esign}{:02}", exp.abs()))
}

/// The value a reader gets back after `x` is written as `D19.12` (13 significant digits):
/// build ephemerides from rounded values and they survive write → read bit for bit.
/// Non-finite values are returned unchanged.
pub fn round_to_field(x: f64) -> f64 {
    match format_d19(x) {
        Ok(s) => s.trim().parse().unwrap_or(x),
        Err(_) => x,
    }
}

impl<W: Write> NavWriter<W> {
    /// Writes the header and returns the writer for the records.
    pub fn new(out: W, config: &NavWriterConfig) -> io::Result<NavWriter<W>> {
        let mut w = NavWriter {
            out,
            line: String::with_capacity(1024),
        };
        let letter = config.system.map_or('M', Constellation::letter);
        let name = match config.system {
            None => "MIXED",
            Some(Constellation::Gps) => "GPS",
            Some(Constellation::Galileo) => "GALILEO",
            Some(Constellation::Qzss) => "QZSS",
            Some(other) => {
                return Err(invalid(format!(
                    "navigation files of system {} are not written",
                    other.letter()
                )))
            }
        };
        w.record(
            &format!(
                "{:9.2}{:11}{:<20}{}: {:<17}",
                3.05, "", "N: GNSS NAV DATA", letter, name
            ),
            "RINEX VERSION / TYPE",
        )?;
        let [p, r, d] = &config.program;
        w.record(
            &format!("{:<20}{:<20}{:<20}", clip(p, 20), clip(r, 20), clip(d, 20)),
            "PGM / RUN BY / DATE",
        )?;
        for c in &config.comments {
            w.record(&clip(c, 60), "COMMENT")?;
        }
        if let Some(l) = config.leap_seconds {
            w.record(&format!("{l:6}"), "LEAP SECONDS")?;
        }
        w.record("", "END OF HEADER")?;
        Ok(w)
    }

    fn record(&mut self, content: &str, label: &str) -> io::Result<()> {
        writeln!(self.out, "{content:<60}{label}")
    }

    /// Writes one ephemeris record. Refused: NavIC and SBAS records, a reference time with a fraction of a second, values that do not fit.
    pub fn write_ephemeris(&mut self, eph: &Ephemeris) -> io::Result<()> {
        let k = match eph {
            Ephemeris::Kepler(k) => k,
            Ephemeris::Glonass(g) => return self.write_glonass(g),
        };
        let system = k.sat.system;
        if !matches!(
            system,
            Constellation::Gps
                | Constellation::Qzss
                | Constellation::Galileo
                | Constellation::BeiDou
        ) {
            return Err(invalid(format!(
                "{}: records of this system are not written",
                k.sat
            )));
        }
        self.line.clear();
        let toc = epoch_text(k.toc).ok_or_else(|| {
            invalid(format!(
                "{}: toc {} is not a whole second",
                k.sat,
                k.toc.iso8601()
            ))
        })?;
        let _ = write!(self.line, "{}{toc}", k.sat);
        for v in [k.af0_s, k.af1_s_per_s, k.af2_s_per_s2] {
            self.line.push_str(&format_d19(v)?);
        }
        let galileo = system == Constellation::Galileo;
        let beidou = system == Constellation::BeiDou;
        let tx = match k.transmission {
            // Seconds of the week of toe (negative before its start, as in broadcast files).
            Some(t) => k.toe_sow_s + t.seconds_since(k.toe),
            None => 0.9999e9,
        };
        let accuracy = k.accuracy_m.unwrap_or(-1.0);
        let rows: [&[f64]; 7] = [
            &[f64::from(k.iode), k.crs_m, k.delta_n_rad_per_s, k.m0_rad],
            &[k.cuc_rad, k.e, k.cus_rad, k.sqrt_a_sqrt_m],
            &[k.toe_sow_s, k.cic_rad, k.omega0_rad, k.cis_rad],
            &[k.i0_rad, k.crc_m, k.omega_rad, k.omega_dot_rad_per_s],
            &[
                k.idot_rad_per_s,
                if galileo {
                    f64::from(k.data_source)
                } else {
                    0.0
                },
                k.week as f64,
                0.0,
            ],
            &[
                accuracy,
                f64::from(k.health),
                k.tgd_s,
                if galileo || beidou {
                    k.tgd2_s.unwrap_or(0.0)
                } else {
                    f64::from(k.iodc.unwrap_or(0))
                },
            ],
            if galileo {
                &[tx][..]
            } else if beidou {
                // BeiDou: transmission time, AODC.
                &[tx, f64::from(k.iodc.unwrap_or(0))][..]
            } else {
                &[tx, k.fit_interval_s / 3600.0][..]
            },
        ];
        for row in rows {
            self.line.push_str("\n    ");
            for &v in row {
                self.line.push_str(&format_d19(v)?);
            }
        }
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())
    }

    /// A GLONASS record (RINEX 3.04 layout, three orbit lines; tb and the frame time on UTC):
    /// -τn, +γn, tk as seconds of the UTC week; positions in km; health, channel, age.
    fn write_glonass(&mut self, g: &crate::nav::GlonassEphemeris) -> io::Result<()> {
        self.line.clear();
        let toc = epoch_text(g.toc).ok_or_else(|| {
            invalid(format!(
                "{}: tb {} is not a whole second",
                g.sat,
                g.toc.iso8601()
            ))
        })?;
        let tk = match g.transmission {
            Some(t) => {
                let (_, ns) = t.to_system(crate::TimeSystem::Utc).week_ns();
                ns as f64 / NS_PER_S as f64
            }
            None => 0.9999e9,
        };
        let _ = write!(self.line, "{}{toc}", g.sat);
        for v in [g.minus_tau_n_s, g.gamma_n, tk] {
            self.line.push_str(&format_d19(v)?);
        }
        let km = |v: f64| v / 1000.0;
        let rows: [[f64; 4]; 3] = [
            [
                km(g.pos_m[0]),
                km(g.vel_m_per_s[0]),
                km(g.acc_m_per_s2[0]),
                f64::from(g.health),
            ],
            [
                km(g.pos_m[1]),
                km(g.vel_m_per_s[1]),
                km(g.acc_m_per_s2[1]),
                f64::from(g.frequency_channel),
            ],
            [
                km(g.pos_m[2]),
                km(g.vel_m_per_s[2]),
                km(g.acc_m_per_s2[2]),
                g.age_days,
            ],
        ];
        for row in rows {
            self.line.push_str("\n    ");
            for v in row {
                self.line.push_str(&format_d19(v)?);
            }
        }
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())
    }

    /// Flushes and returns the underlying writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// ` 2024 01 01 00 00 00` of a whole-second epoch on its own clock; `None` with a fraction.
fn epoch_text(t: Epoch) -> Option<String> {
    let c = t.calendar();
    if c.nanos_of_minute % NS_PER_S != 0 {
        return None;
    }
    Some(format!(
        " {:04} {:02} {:02} {:02} {:02} {:02}",
        c.year,
        c.month,
        c.day,
        c.hour,
        c.minute,
        c.nanos_of_minute / NS_PER_S
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::{read, KeplerEphemeris, NavMessage};
    use crate::time::TimeSystem;
    use crate::Sat;

    #[test]
    fn d19_format_and_rounding() {
        assert_eq!(format_d19(0.0).expect("zero"), " 0.000000000000e+00");
        assert_eq!(format_d19(-1.5e-9).expect("small"), "-1.500000000000e-09");
        assert_eq!(format_d19(5153.5).expect("sqrt a"), " 5.153500000000e+03");
        // Rounds up across a decade.
        assert_eq!(
            format_d19(9.9999999999999).expect("decade"),
            " 1.000000000000e+01"
        );
        assert!(format_d19(f64::NAN).is_err());
        assert!(format_d19(1e120).is_err());
        let x = std::f64::consts::PI * 1e-7;
        let r = round_to_field(x);
        assert_eq!(r, 3.141592653590e-7);
        assert_eq!(round_to_field(r), r);
    }

    fn kepler(sat: Sat, message: NavMessage) -> KeplerEphemeris {
        let system = match sat.system {
            Constellation::Galileo => TimeSystem::Gst,
            _ => TimeSystem::Gpst,
        };
        let toe = Epoch::from_gps_week_ns(2295, 7200 * NS_PER_S, system);
        let galileo = sat.system == Constellation::Galileo;
        let r = round_to_field;
        KeplerEphemeris {
            sat,
            message,
            toc: toe,
            toe,
            af0_s: r(-1.234_567_890_123_4e-4),
            af1_s_per_s: r(3.1e-12),
            af2_s_per_s2: 0.0,
            iode: 42,
            crs_m: r(12.345_678),
            delta_n_rad_per_s: r(4.5e-9),
            m0_rad: r(-2.417_281_828_459),
            cuc_rad: r(1.1e-6),
            e: r(0.004_321),
            cus_rad: r(-2.2e-6),
            sqrt_a_sqrt_m: r(5_153.712_345_6),
            toe_sow_s: 7200.0,
            cic_rad: r(3.3e-8),
            omega0_rad: r(1.234_567),
            cis_rad: r(-4.4e-8),
            i0_rad: r(0.959_931_088_6),
            crc_m: r(-150.25),
            omega_rad: r(0.5),
            omega_dot_rad_per_s: r(-8.1e-9),
            idot_rad_per_s: r(1.0e-10),
            data_source: if galileo {
                if message == NavMessage::GalFnav {
                    258
                } else {
                    517
                }
            } else {
                0
            },
            week: 2295,
            accuracy_m: Some(if galileo { 3.12 } else { 2.0 }),
            health: 0,
            tgd_s: r(-5.1e-9),
            tgd2_s: galileo.then_some(r(-5.7e-9)),
            iodc: (!galileo).then_some(42),
            transmission: Some(toe.add_ns(-7210 * NS_PER_S)),
            fit_interval_s: 4.0 * 3600.0,
        }
    }

    #[test]
    fn round_trip_gps_and_galileo() {
        let ephs = vec![
            Ephemeris::Kepler(kepler(Sat::new(Constellation::Gps, 7), NavMessage::GpsLnav)),
            Ephemeris::Kepler(kepler(
                Sat::new(Constellation::Galileo, 11),
                NavMessage::GalInav,
            )),
            Ephemeris::Kepler(kepler(
                Sat::new(Constellation::Galileo, 11),
                NavMessage::GalFnav,
            )),
            Ephemeris::Kepler(KeplerEphemeris {
                transmission: None,
                accuracy_m: None,
                ..kepler(Sat::new(Constellation::Gps, 30), NavMessage::GpsLnav)
            }),
        ];
        let config = NavWriterConfig {
            program: [
                "pvt-test".into(),
                "pvt".into(),
                "20240101 000000 UTC".into(),
            ],
            comments: vec!["a comment".into()],
            leap_seconds: Some(18),
            ..NavWriterConfig::default()
        };
        let mut w = NavWriter::new(Vec::new(), &config).expect("header");
        for e in &ephs {
            w.write_ephemeris(e).expect("record");
        }
        let bytes = w.finish().expect("flush");
        let text = String::from_utf8(bytes.clone()).expect("ASCII");
        for line in text.lines() {
            assert!(line.len() <= 80, "{line:?}");
        }
        let nav = read(bytes.as_slice()).expect("reads back");
        assert!(nav.skipped.is_empty(), "{:?}", nav.skipped);
        assert_eq!(nav.header.version_x100, 305);
        assert_eq!(nav.header.system, None);
        assert_eq!(nav.header.leap_seconds, Some(18));
        assert_eq!(nav.ephemerides, ephs);
    }

    #[test]
    fn refuses_what_it_cannot_write() {
        let mut w = NavWriter::new(Vec::new(), &NavWriterConfig::default()).expect("header");
        let mut k = kepler(Sat::new(Constellation::Navic, 7), NavMessage::NavicLnav);
        assert!(w.write_ephemeris(&Ephemeris::Kepler(k.clone())).is_err());
        k.sat = Sat::new(Constellation::Gps, 7);
        k.toc = k.toc.add_ns(1);
        assert!(w.write_ephemeris(&Ephemeris::Kepler(k)).is_err());
    }
}
