//! RINEX 4.00-4.02 navigation frames: `> EPH`, `> ION`, `> STO`, `> EOP`.

use super::ephemeris::{record_time_system, resolve_sow, NavMessage};
use super::{
    cols, epoch_from_tokens, field19, record_values, rinex3, Body, Decoded, EarthOrientation,
    InterSignalCorrections, IonoCoefficients, IonoMessage, TimeOffset,
};
use crate::{Constellation, Sat};

/// The decoded message of an `EPH` frame, `None` for messages that are read and ignored.
fn eph_message(system: Constellation, code: &str) -> Option<NavMessage> {
    Some(match (system, code) {
        (Constellation::Gps, "LNAV") => NavMessage::GpsLnav,
        (Constellation::Qzss, "LNAV") => NavMessage::QzssLnav,
        (Constellation::Navic, "LNAV") => NavMessage::NavicLnav,
        (Constellation::Galileo, "INAV") => NavMessage::GalInav,
        (Constellation::Galileo, "FNAV") => NavMessage::GalFnav,
        (Constellation::BeiDou, "D1") => NavMessage::BdsD1,
        (Constellation::BeiDou, "D2") => NavMessage::BdsD2,
        (Constellation::Glonass, "FDMA") => NavMessage::GloFdma,
        _ => return None,
    })
}

/// Decodes one frame (its `>` line and the lines up to the next `>`).
pub(super) fn decode_frame(
    body: &mut Body,
    lines: &[String],
    _line: u64,
) -> Result<Option<Decoded>, String> {
    let head = &lines[0];
    let kind = cols(head, 2, 3).trim();
    let sat_text = cols(head, 6, 3);
    let system = sat_text
        .chars()
        .next()
        .and_then(Constellation::from_letter)
        .ok_or_else(|| format!("frame {:?}: unknown system", head.trim()))?;
    let source = Sat::parse(sat_text.trim());
    let code = cols(head, 10, 4).trim();
    let rest = &lines[1..];
    if rest.is_empty() {
        return Err(format!("frame {:?} has no data lines", head.trim()));
    }
    match kind {
        "EPH" => match eph_message(system, code) {
            Some(m) => rinex3::decode_body(rest, Some(m)),
            None => {
                if matches!(system, Constellation::Gps | Constellation::Qzss) && code == "CNAV" {
                    body.nav.inter_signal.push(cnav_group_delays(rest, system)?);
                }
                Ok(Some(Decoded::Ignored(format!(
                    "EPH {} {code}",
                    system.letter()
                ))))
            }
        },
        "ION" => {
            let time = epoch_from_tokens(cols(&rest[0], 4, 19), record_time_system(system))?;
            let v = record_values(rest, 23, 4)?;
            let at = |i: usize| v.get(i).copied().flatten().unwrap_or(0.0);
            let coefficients = if system == Constellation::Galileo {
                IonoCoefficients::NequickG {
                    ai: [at(0), at(1), at(2)],
                    flags: at(3).max(0.0) as u32,
                }
            } else if system == Constellation::BeiDou && code == "CNVX" {
                let mut alpha = [0.0; 9];
                for (i, a) in alpha.iter_mut().enumerate() {
                    *a = at(i);
                }
                IonoCoefficients::Bdgim { alpha }
            } else {
                if v.len() < 8 {
                    return Err(format!(
                        "ION {}: Klobuchar frame too short",
                        system.letter()
                    ));
                }
                IonoCoefficients::Klobuchar {
                    alpha: [at(0), at(1), at(2), at(3)],
                    beta: [at(4), at(5), at(6), at(7)],
                }
            };
            body.nav.ionosphere.push(IonoMessage {
                system,
                source,
                time: Some(time),
                coefficients,
            });
            Ok(None)
        }
        "STO" => {
            if rest.len() < 2 {
                return Err("STO frame too short".into());
            }
            let time = epoch_from_tokens(cols(&rest[0], 4, 19), record_time_system(system))?;
            let pair = cols(&rest[0], 24, 4).trim().to_string();
            let mut v = [0.0; 4];
            for (j, x) in v.iter_mut().enumerate() {
                *x = field19(&rest[1], 4 + 19 * j)?.unwrap_or(0.0);
            }
            body.nav.time_offsets.push(TimeOffset {
                kind: pair,
                source,
                reference: resolve_sow(time, v[0]).ok(),
                a0_s: v[1],
                a1_s_per_s: v[2],
                a2_s_per_s2: v[3],
            });
            Ok(None)
        }
        "EOP" => {
            let time = epoch_from_tokens(cols(&rest[0], 4, 19), record_time_system(system))?;
            let v = record_values(rest, 23, 4)?;
            if v.len() < 11 {
                return Err("EOP frame too short".into());
            }
            let at = |i: usize| v.get(i).copied().flatten().unwrap_or(0.0);
            body.nav.earth_orientation.push(EarthOrientation {
                source,
                time,
                xp_arcsec: [at(0), at(1), at(2)],
                yp_arcsec: [at(4), at(5), at(6)],
                dut1_s: [at(8), at(9), at(10)],
                reference_sow_s: at(7),
            });
            Ok(None)
        }
        other => Ok(Some(Decoded::Ignored(format!("frame {other}")))),
    }
}

/// The largest |T_GD| or |ISC| accepted (s): the broadcast fields span ±2^-35·2^12 s ≈ 119 ns.
const MAX_GROUP_DELAY_S: f64 = 1.2e-7;

/// T_GD (orbit 6, third field) and ISC_L1C/A, ISC_L2C, ISC_L5I5, ISC_L5Q5 (orbit 7) of a GPS or
/// QZSS CNAV record; a record without them, or with values that are no group delay, is a
/// reported skip.
fn cnav_group_delays(
    rest: &[String],
    system: Constellation,
) -> Result<InterSignalCorrections, String> {
    let sat = Sat::parse(cols(&rest[0], 0, 3).trim())
        .ok_or_else(|| format!("CNAV record {:?}: no satellite", rest[0].trim()))?;
    let toc = epoch_from_tokens(cols(&rest[0], 4, 19), record_time_system(system))?;
    let v = record_values(rest, 23, 4)?;
    // af0-af2, then four per orbit line: orbit 6 starts at 23, orbit 7 at 27.
    let at = |i: usize, what: &str| -> Result<f64, String> {
        let x = v
            .get(i)
            .copied()
            .flatten()
            .ok_or_else(|| format!("CNAV record of {sat}: no {what}"))?;
        if x.is_finite() && x.abs() < MAX_GROUP_DELAY_S {
            Ok(x)
        } else {
            Err(format!(
                "CNAV record of {sat}: {what} {x:e} s is no group delay (|x| < {MAX_GROUP_DELAY_S:e} s)"
            ))
        }
    };
    Ok(InterSignalCorrections {
        sat,
        toc,
        tgd_s: at(25, "T_GD")?,
        isc_l1ca_s: at(27, "ISC_L1CA")?,
        isc_l2c_s: at(28, "ISC_L2C")?,
        isc_l5i5_s: at(29, "ISC_L5I5")?,
        isc_l5q5_s: at(30, "ISC_L5Q5")?,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::nav::{read, IonoCoefficients, NavMessage};

    pub(crate) const V4: &str =
        "     4.00           NAVIGATION DATA     M                   RINEX VERSION / TYPE
    18    18  1929     7                                    LEAP SECONDS
                                                            END OF HEADER
> STO C21 CNVX
    2023 03 12 00 20 00 BDGA
     2.286000000000e+03-2.502929419279e-08 2.664535259100e-14 6.776263578034e-21
> EPH G01 LNAV
G01 2023 03 12 00 00 00 2.037500962615e-04-3.865352482535e-12 0.000000000000e+00
     5.900000000000e+01-6.681250000000e+01 3.651580674421e-09 2.337063183399e+00
    -3.580003976822e-06 1.249682181515e-02 1.121312379837e-05 5.153656053543e+03
     0.000000000000e+00-2.980232238770e-08-2.635778779840e+00-2.421438694000e-07
     9.898042779154e-01 1.769375000000e+02 9.395220485102e-01-7.465310960167e-09
    -2.000083311498e-11 1.000000000000e+00 2.253000000000e+03 0.000000000000e+00
     2.000000000000e+00 0.000000000000e+00 4.656612873077e-09 5.900000000000e+01
    -7.182000000000e+03 4.000000000000e+00
> EPH G01 CNAV
G01 2023 03 12 01 30 00 2.037292579189e-04-3.829825345747e-12 0.000000000000e+00
     1.004886627197e-02-7.072656250000e+01 3.657473777035e-09 3.125034792323e+00
    -3.700144588947e-06 1.249689736869e-02 1.198053359985e-05 5.153655571344e+03
     5.427000000000e+05 3.539025783539e-08-2.635818870379e+00-1.955777406693e-07
     9.898042815727e-01 1.578281250000e+02 9.391968103684e-01-7.430610178219e-09
    -1.892935991239e-11-1.056170179553e-13-6.000000000000e+00 2.000000000000e+00
    -1.000000000000e+00 1.000000000000e+00 4.656612873077e-09 7.000000000000e+00
    -3.492459654808e-10-2.532033249736e-09 7.188646122813e-09 7.275957614183e-09
     6.000000000000e+00 2.252000000000e+03
> ION G12 LNAV
    2023 03 12 00 08 54 3.259629011154e-08 7.450580596924e-09-1.788139343262e-07
     0.000000000000e+00 1.351680000000e+05 0.000000000000e+00-2.621440000000e+05
     1.310720000000e+05
> ION E02 IFNV
    2023 03 12 00 11 25 1.607500000000e+02 3.710937500000e-01 9.063720703125e-03
     0.000000000000e+00
> ION C30 CNVX
    2023 03 12 00 00 00 3.550000000000e+01 2.000000000000e+00 1.200000000000e+01
     1.337500000000e+01-1.725000000000e+01 1.125000000000e+00 1.000000000000e+00
     3.000000000000e+00 3.750000000000e-01
> EOP G27 CNVX
    2023 03 14 16 51 12-4.024982452393e-02 3.957748413086e-05 0.000000000000e+00
                        3.562908172607e-01 2.602100372314e-03 0.000000000000e+00
     4.392000000000e+03-1.940387487411e-02-1.411736011505e-04 0.000000000000e+00
> STO R   FDMA
    2023 03 13 00 00 00 GLGP
     7.591600000000e+04-4.284083843231e-08 0.000000000000e+00 0.000000000000e+00
> EPH R01 FDMA
R01 2023 03 12 00 15 00 2.458319067955e-05 0.000000000000e+00 3.000000000000e+01
     1.422012255859e+04-4.938831329346e-01-9.313225746155e-10 0.000000000000e+00
    -2.043351660156e+04 5.933942794800e-01 9.313225746155e-10 1.000000000000e+00
     5.539755371094e+03 3.461606979370e+00 0.000000000000e+00 0.000000000000e+00
     1.790000000000e+02 8.381903171539e-09 2.000000000000e+00 3.000000000000e+00
> EPH G02 LNAV
G02 2023 03 12 00 00 00 2.037500962615e-04
";

    #[test]
    fn frames_of_every_kind() {
        let nav = read(V4.as_bytes()).expect("header is fine");
        assert_eq!(nav.ephemerides.len(), 2);
        assert_eq!(nav.ephemerides[0].message(), NavMessage::GpsLnav);
        assert_eq!(nav.ephemerides[1].message(), NavMessage::GloFdma);
        assert_eq!(nav.ignored.get("EPH G CNAV"), Some(&1));
        // Its group delays are kept (BRD400DLR_S_20230710000_01D_MN, G01 at 01:30).
        assert_eq!(nav.inter_signal.len(), 1);
        let isc = nav.inter_signal[0];
        assert_eq!(isc.sat.to_string(), "G01");
        assert_eq!(
            (
                isc.tgd_s,
                isc.isc_l1ca_s,
                isc.isc_l2c_s,
                isc.isc_l5i5_s,
                isc.isc_l5q5_s
            ),
            (
                4.656612873077e-9,
                -3.492459654808e-10,
                -2.532033249736e-09,
                7.188646122813e-09,
                7.275957614183e-09
            )
        );
        // The cut G02 frame is reported with the line of its '>'.
        assert_eq!(nav.skipped.len(), 1, "{:?}", nav.skipped);
        assert_eq!(nav.skipped[0].line, 50);
        assert_eq!(nav.ionosphere.len(), 3);
        assert!(matches!(
            nav.ionosphere[0].coefficients,
            IonoCoefficients::Klobuchar { beta, .. } if beta[3] == 1.31072e5
        ));
        assert!(matches!(
            nav.ionosphere[2].coefficients,
            IonoCoefficients::Bdgim { alpha } if alpha[8] == 0.375
        ));
        assert_eq!(nav.time_offsets.len(), 2);
        assert_eq!(nav.time_offsets[0].kind, "BDGA");
        assert_eq!(nav.time_offsets[1].kind, "GLGP");
        assert!(nav.time_offsets[1].source.is_none());
        let eop = &nav.earth_orientation[0];
        assert_eq!(eop.yp_arcsec[0], 3.562908172607e-01);
        assert_eq!(eop.dut1_s[0], -1.940387487411e-02);
        let crate::nav::Ephemeris::Glonass(r01) = &nav.ephemerides[1] else {
            panic!("GLONASS")
        };
        assert_eq!(r01.group_delay_l1_l2_s, Some(8.381903171539e-09));
    }
}
