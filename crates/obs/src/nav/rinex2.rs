//! RINEX 2.10/2.11/2.12 navigation records (GPS `N`, QZSS `N`+`J` of 2.12, GLONASS `G` files)
//! and header lines.

use super::ephemeris::{decode_glonass, decode_kepler, record_time_system, NavMessage};
use super::{
    cols, epoch_from_tokens, number, push_iono, push_time_offset, record_values, HeaderState,
    IonoCoefficients, IonoMessage, NavFile, TimeOffset,
};
use crate::nav::Ephemeris;
use crate::time::{Epoch, TimeSystem, NS_PER_S};
use crate::{Constellation, Sat};

/// Decodes one RINEX 2 record (first line + continuation lines). `Ok(None)` for SBAS files.
pub(super) fn decode_record(
    lines: &[String],
    system: Option<Constellation>,
) -> Result<Option<Ephemeris>, String> {
    let system = system.unwrap_or(Constellation::Gps);
    let first = &lines[0];
    // RINEX 2.12 QZSS files write the satellite as `J 1` (letter + I2) and shift every field
    // one column right (values from column 24, continuation lines 4X,4D19.12).
    let lettered = first.starts_with(|c: char| c.is_ascii_alphabetic());
    let shift = usize::from(lettered);
    let prn: u8 = cols(first, shift, 2)
        .trim()
        .parse()
        .map_err(|_| format!("satellite number {:?}", cols(first, 0, 2 + shift)))?;
    if prn == 0 {
        return Err("satellite number 0".into());
    }
    let sat = Sat::new(system, prn);
    let needed = match system {
        Constellation::Gps | Constellation::Galileo | Constellation::Qzss => 8,
        _ => 4,
    };
    if lines.len() < needed {
        return Err(format!(
            "{sat}: record has {} lines, expected {needed}",
            lines.len()
        ));
    }
    let toc = epoch_from_tokens(cols(first, 2 + shift, 20), record_time_system(system))?;
    let values = record_values(lines, 22 + shift, 3 + shift)?;
    match system {
        Constellation::Gps => decode_kepler(sat, NavMessage::GpsLnav, toc, &values)
            .map(|k| Some(Ephemeris::Kepler(k)))
            .map_err(|e| format!("{sat}: {e}")),
        Constellation::Qzss => decode_kepler(sat, NavMessage::QzssLnav, toc, &values)
            .map(|k| Some(Ephemeris::Kepler(k)))
            .map_err(|e| format!("{sat}: {e}")),
        Constellation::Glonass => decode_glonass(sat, toc, &values)
            .map(|g| Some(Ephemeris::Glonass(g)))
            .map_err(|e| format!("{sat}: {e}")),
        _ => Ok(None),
    }
}

/// RINEX 2 header lines: `ION ALPHA`, `ION BETA`, `DELTA-UTC: A0,A1,T,W`, `CORR TO SYSTEM TIME`.
pub(super) fn header_line(
    nav: &mut NavFile,
    state: &mut HeaderState,
    line: &str,
    label: &str,
) -> Result<(), String> {
    let four = |start: usize, width: usize| -> Result<[f64; 4], String> {
        let mut out = [0.0; 4];
        for (j, o) in out.iter_mut().enumerate() {
            *o = number(cols(line, start + width * j, width))?.unwrap_or(0.0);
        }
        Ok(out)
    };
    match label {
        "ION ALPHA" => {
            state.alpha.insert(("GPS".into(), None), four(2, 12)?);
        }
        "ION BETA" => {
            let beta = four(2, 12)?;
            if let Some(alpha) = state.alpha.get(&("GPS".to_string(), None)).copied() {
                push_iono(
                    nav,
                    IonoMessage {
                        system: Constellation::Gps,
                        source: None,
                        time: None,
                        coefficients: IonoCoefficients::Klobuchar { alpha, beta },
                    },
                );
            }
        }
        "DELTA-UTC: A0,A1,T,W" => {
            let a0 = number(cols(line, 3, 19))?.unwrap_or(0.0);
            let a1 = number(cols(line, 22, 19))?.unwrap_or(0.0);
            let t: i64 = cols(line, 41, 9).trim().parse().unwrap_or(0);
            let w: i64 = cols(line, 50, 9).trim().parse().unwrap_or(0);
            super::rinex3::check_reference(w, t)?;
            push_time_offset(
                nav,
                TimeOffset {
                    kind: "GPUT".into(),
                    source: None,
                    reference: (w > 0)
                        .then(|| Epoch::from_gps_week_ns(w, t * NS_PER_S, TimeSystem::Gpst)),
                    a0_s: a0,
                    a1_s_per_s: a1,
                    a2_s_per_s2: 0.0,
                },
            );
        }
        "CORR TO SYSTEM TIME" => {
            // GLONASS: reference date, then -TauC (s).
            let tau = number(cols(line, 21, 19))?.unwrap_or(0.0);
            push_time_offset(
                nav,
                TimeOffset {
                    kind: "GLUT".into(),
                    source: None,
                    reference: None,
                    a0_s: tau,
                    a1_s_per_s: 0.0,
                    a2_s_per_s2: 0.0,
                },
            );
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::nav::{read, Ephemeris};

    pub(crate) const GPS: &str =
        "     2.11           N: GPS NAV DATA                         RINEX VERSION / TYPE
    0.7451D-08 -0.1490D-07 -0.5960D-07  0.1192D-06          ION ALPHA
    0.9011D+05 -0.6554D+05 -0.1311D+06  0.4588D+06          ION BETA
                                                            END OF HEADER
 1 21  1  1  2  0  0.0 7.874774746600D-04-5.911715561520D-12 0.000000000000D+00
    5.200000000000D+01-7.362500000000D+01 4.318037039040D-09 2.893520298160D-02
   -3.784894943240D-06 1.022444642150D-02 1.076608896260D-06 5.153693731310D+03
    4.392000000000D+05-2.048909664150D-08-8.087355908090D-01 1.639127731320D-07
    9.827409334590D-01 3.673750000000D+02 8.219747770630D-01-8.439637433360D-09
   -3.007268045700D-10 1.000000000000D+00 2.138000000000D+03 0.000000000000D+00
    0.000000000000D+00 0.000000000000D+00 5.122274160390D-09 5.200000000000D+01
    4.329780000000D+05
 7 20 12 31 23 59 44.0 4.204921424390D-06 1.477928890380D-11 0.000000000000D+00
    0.000000000000D+00-1.509375000000D+01 5.043781392540D-09-1.673144695710D+00
";

    #[test]
    fn gps_record_and_truncated_record() {
        let nav = read(GPS.as_bytes()).expect("header is fine");
        assert_eq!(nav.ephemerides.len(), 1);
        let Ephemeris::Kepler(k) = &nav.ephemerides[0] else {
            panic!("GPS record is Keplerian")
        };
        assert_eq!(k.sat.to_string(), "G01");
        assert_eq!(k.toc.iso8601(), "2021-01-01T02:00:00");
        assert_eq!(k.af0_s, 7.874774746600e-4);
        assert_eq!(k.iode, 52);
        assert_eq!(k.toe.week_ns().0, 2138);
        assert_eq!(k.tgd_s, 5.122274160390e-9);
        assert_eq!(k.fit_interval_s, 4.0 * 3600.0);
        // The second record is cut short: reported with its first line, not decoded.
        assert_eq!(nav.skipped.len(), 1);
        assert_eq!(nav.skipped[0].line, 13);
        let (alpha, beta) = nav
            .header_klobuchar(crate::Constellation::Gps)
            .expect("ION ALPHA/BETA");
        assert_eq!(alpha[0], 0.7451e-8);
        assert_eq!(beta[3], 0.4588e6);
    }

    /// The 2023-01-01 R05 record of the IGS merged file, rewritten in the RINEX 2 layout.
    const GLONASS: &str =
        "     2.11           G: GLONASS NAV DATA                     RINEX VERSION / TYPE
                                                            END OF HEADER
 5 23  1  1  0 15  0.0 1.054750755429D-04 9.094947017729D-13 0.000000000000D+00
   -1.880853417969D+04-2.272194862366D+00 0.000000000000D+00 0.000000000000D+00
    3.961640136719D+03-3.519315719604D-01 9.313225746155D-10 1.000000000000D+00
    1.676125048828D+04-2.470417022705D+00-2.793967723846D-09 0.000000000000D+00
";

    #[test]
    fn glonass_record() {
        let nav = read(GLONASS.as_bytes()).expect("valid file");
        assert!(nav.skipped.is_empty(), "{:?}", nav.skipped);
        let Ephemeris::Glonass(g) = &nav.ephemerides[0] else {
            panic!("GLONASS record")
        };
        assert_eq!(g.sat.to_string(), "R05");
        assert_eq!(g.toc.system(), crate::TimeSystem::Utc);
        assert_eq!(g.toc.iso8601(), "2023-01-01T00:15:00");
        assert_eq!(g.minus_tau_n_s, 1.054750755429e-04);
        assert_eq!(g.vel_m_per_s[2], -2.470417022705e3);
        assert_eq!(g.frequency_channel, 1);
        assert_eq!(g.health, 0);
    }
}
