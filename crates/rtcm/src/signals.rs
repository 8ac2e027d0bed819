//! The signals of the MSM signal mask (RTCM 10403.3 tables 3.5-91, -96, -99, -105, -108) as
//! RINEX 3 observation-code band and attribute, and their carrier frequencies.

use obs::Constellation;
use pvt::constants::{
    F_B1I_HZ, F_B3I_HZ, F_E5B_HZ, F_E5_HZ, F_E6_HZ, F_G1_HZ, F_G1_STEP_HZ, F_G2_HZ, F_G2_STEP_HZ,
    F_L1_HZ, F_L2_HZ, F_L5_HZ,
};

/// RINEX band digit and attribute letter of MSM signal id 1-32 (`None`: reserved).
pub fn msm_signal(system: Constellation, id: u8) -> Option<(u8, u8)> {
    use Constellation::*;
    let table: &[(u8, &[u8; 2])] = match system {
        Gps => &[
            (2, b"1C"),
            (3, b"1P"),
            (4, b"1W"),
            (8, b"2C"),
            (9, b"2P"),
            (10, b"2W"),
            (15, b"2S"),
            (16, b"2L"),
            (17, b"2X"),
            (22, b"5I"),
            (23, b"5Q"),
            (24, b"5X"),
            (30, b"1S"),
            (31, b"1L"),
            (32, b"1X"),
        ],
        Glonass => &[(2, b"1C"), (3, b"1P"), (8, b"2C"), (9, b"2P")],
        Galileo => &[
            (2, b"1C"),
            (3, b"1A"),
            (4, b"1B"),
            (5, b"1X"),
            (6, b"1Z"),
            (8, b"6C"),
            (9, b"6A"),
            (10, b"6B"),
            (11, b"6X"),
            (12, b"6Z"),
            (14, b"7I"),
            (15, b"7Q"),
            (16, b"7X"),
            (18, b"8I"),
            (19, b"8Q"),
            (20, b"8X"),
            (22, b"5I"),
            (23, b"5Q"),
            (24, b"5X"),
        ],
        Qzss => &[
            (2, b"1C"),
            (9, b"6S"),
            (10, b"6L"),
            (11, b"6X"),
            (15, b"2S"),
            (16, b"2L"),
            (17, b"2X"),
            (22, b"5I"),
            (23, b"5Q"),
            (24, b"5X"),
            (30, b"1S"),
            (31, b"1L"),
            (32, b"1X"),
        ],
        BeiDou => &[
            (2, b"2I"),
            (3, b"2Q"),
            (4, b"2X"),
            (8, b"6I"),
            (9, b"6Q"),
            (10, b"6X"),
            (14, b"7I"),
            (15, b"7Q"),
            (16, b"7X"),
            (22, b"5D"),
            (23, b"5P"),
            (24, b"5X"),
            (25, b"7D"),
            (30, b"1D"),
            (31, b"1P"),
            (32, b"1X"),
        ],
        _ => return None,
    };
    table
        .iter()
        .find(|(i, _)| *i == id)
        .map(|(_, c)| (c[0] - b'0', c[1]))
}

/// Carrier frequency (Hz) of RINEX band `band` of `system`; GLONASS FDMA bands need the
/// frequency channel `k` (-7..+6). `None` when unknown (a GLONASS channel not yet known).
pub fn carrier_hz(system: Constellation, band: u8, k: Option<i8>) -> Option<f64> {
    use Constellation::*;
    Some(match (system, band) {
        (Gps | Qzss | Galileo, 1) => F_L1_HZ,
        (Gps | Qzss, 2) => F_L2_HZ,
        (Gps | Qzss | Galileo | BeiDou, 5) => F_L5_HZ,
        (Qzss | Galileo, 6) => F_E6_HZ,
        (Galileo | BeiDou, 7) => F_E5B_HZ,
        (Galileo | BeiDou, 8) => F_E5_HZ,
        (BeiDou, 1) => F_L1_HZ,
        (BeiDou, 2) => F_B1I_HZ,
        (BeiDou, 6) => F_B3I_HZ,
        (Glonass, 1) => F_G1_HZ + f64::from(k?) * F_G1_STEP_HZ,
        (Glonass, 2) => F_G2_HZ + f64::from(k?) * F_G2_STEP_HZ,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_msm_signal_is_a_rinex_code_with_a_frequency() {
        for sys in [
            Constellation::Gps,
            Constellation::Glonass,
            Constellation::Galileo,
            Constellation::Qzss,
            Constellation::BeiDou,
        ] {
            let mut n = 0;
            for id in 1..=32 {
                if let Some((band, attr)) = msm_signal(sys, id) {
                    n += 1;
                    let code = obs::ObsCode::from_bytes([b'C', b'0' + band, attr]);
                    assert!(code.is_rinex3(sys), "{sys:?} {id} {code}");
                    assert!(carrier_hz(sys, band, Some(0)).is_some(), "{sys:?} {id}");
                }
            }
            assert!(n >= 4, "{sys:?}");
        }
        assert_eq!(msm_signal(Constellation::Gps, 1), None);
        assert_eq!(carrier_hz(Constellation::Glonass, 1, None), None);
    }
}
