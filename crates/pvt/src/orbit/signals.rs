//! Signals and the broadcast group delays that relate a signal's clock to the ephemeris clock.
//!
//! Broadcast clocks refer to an iono-free pair: GPS/QZSS LNAV to L1/L2 P(Y), Galileo I/NAV to
//! E1/E5b and F/NAV to E1/E5a, BeiDou D1/D2 to B3I. For one signal the clock is `dt + d`. The
//! terms d, their sources and what is approximated are derived in `docs/algorithms/orbits.md`
//! ("Group delays"):
//! - GPS/QZSS: d(L1) = -TGD, d(L2) = -γ₁₂ TGD (every L1 or L2 code: the C/A-P(Y) and L2C-P(Y)
//!   inter-signal corrections are not in LNAV); d(L5) = -TGD + ISC_L5 with ISC_L5 taken as 0
//!   (IS-GPS-705 §20.3.3.3.1.2), an approximation of σ [`GPS_L5_ISC_SIGMA_S`].
//! - Galileo, from a message whose pair is (E1, X) with BGD_X: d(E1) = -BGD_X and, for Y in
//!   {E5a, E5b}, d(Y) = -BGD_X + (1 - γ_Y) BGD_Y, with γ_Y = (f_E1/f_Y)². I/NAV carries both
//!   BGD(E1,E5a) and BGD(E1,E5b), so every E1/E5a/E5b signal is exact from I/NAV; F/NAV carries
//!   BGD(E1,E5a) only, so E5b from F/NAV takes BGD(E1,E5b) = BGD(E1,E5a), an approximation of σ
//!   [`GALILEO_BGD_E5B_SIGMA_S`]. E6 has no broadcast group delay.
//! - BeiDou: d(B1I) = -TGD1, d(B2I) = -TGD2, d(B3I) = 0.
//!
//! For an iono-free pair (a, b) the term is (γ d_a - d_b) / (γ - 1), γ = (fa/fb)² (zero for the
//! message's own pair).
//!
//! Which observation codes are on which band is [`band_of`]; [`parse_request`] checks a
//! `--signals` value (`C1C+C5X`) against the RINEX 3.05/4.01 code tables of `obs::codes`.

use obs::codes::{attributes, bands, is_valid};
use obs::nav::{KeplerEphemeris, NavMessage};
use obs::{Constellation, ObsCode, ObsKind};

use crate::constants::*;
use crate::Error;

/// 1-σ of the GPS L5 inter-signal correction ISC_L5 that LNAV does not carry (s): the RMS of the
/// CNAV ISC_L5I5 values of the L5 satellites in the DLR RINEX 4 file of 2023-071 (5.0 ns, 25
/// satellites; docs/algorithms/orbits.md).
pub const GPS_L5_ISC_SIGMA_S: f64 = 5.0e-9;

/// 1-σ of BGD(E1,E5b) - BGD(E1,E5a) (s), the error of taking one for the other from F/NAV: RMS
/// over the 119 I/NAV records of the IGS merged file of 2023-001 (0.60 ns, max 1.16 ns).
pub const GALILEO_BGD_E5B_SIGMA_S: f64 = 0.6e-9;

/// A carrier band, by its common name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Band {
    /// GPS/QZSS L1.
    L1,
    /// GPS/QZSS L2.
    L2,
    /// GPS/QZSS/NavIC L5.
    L5,
    /// Galileo E1.
    E1,
    /// Galileo E5a.
    E5a,
    /// Galileo E5b.
    E5b,
    /// Galileo E6.
    E6,
    /// BeiDou B1I.
    B1I,
    /// BeiDou B2I.
    B2I,
    /// BeiDou B3I.
    B3I,
    /// GLONASS G1.
    G1,
    /// GLONASS G2.
    G2,
}

impl Band {
    /// Carrier frequency (Hz); GLONASS at channel 0.
    pub fn frequency_hz(self) -> f64 {
        match self {
            Band::L1 | Band::E1 => F_L1_HZ,
            Band::L2 => F_L2_HZ,
            Band::L5 | Band::E5a => F_L5_HZ,
            Band::E5b | Band::B2I => F_E5B_HZ,
            Band::E6 => F_E6_HZ,
            Band::B1I => F_B1I_HZ,
            Band::B3I => F_B3I_HZ,
            Band::G1 => F_G1_HZ,
            Band::G2 => F_G2_HZ,
        }
    }

    /// Carrier frequency (Hz) of a GLONASS FDMA satellite on frequency channel `k` (-7..+6);
    /// other bands ignore `k`.
    pub fn frequency_on_channel_hz(self, k: i8) -> f64 {
        match self {
            Band::G1 => F_G1_HZ + f64::from(k) * F_G1_STEP_HZ,
            Band::G2 => F_G2_HZ + f64::from(k) * F_G2_STEP_HZ,
            other => other.frequency_hz(),
        }
    }

    /// The common name (`L1`, `E5a`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Band::L1 => "L1",
            Band::L2 => "L2",
            Band::L5 => "L5",
            Band::E1 => "E1",
            Band::E5a => "E5a",
            Band::E5b => "E5b",
            Band::E6 => "E6",
            Band::B1I => "B1I",
            Band::B2I => "B2I",
            Band::B3I => "B3I",
            Band::G1 => "G1",
            Band::G2 => "G2",
        }
    }
}

/// The band of an observation code of `system` (any type: `C1C` and `L1C` are both on L1), as
/// far as this engine computes ranges on it; `None` for a band it does not (GLONASS G3, Galileo
/// E5 AltBOC, BeiDou B1C/B2a/B2b, QZSS L6, SBAS) or a code RINEX does not define.
pub fn band_of(system: Constellation, code: ObsCode) -> Option<Band> {
    use Constellation::*;
    let attr = code.attribute();
    if !attributes(system, code.band()).contains(&attr) {
        return None;
    }
    let iqx = matches!(attr, b'I' | b'Q' | b'X');
    Some(match (system, code.band()) {
        (Gps | Qzss, 1) => Band::L1,
        (Gps | Qzss, 2) => Band::L2,
        (Gps | Qzss | Navic, 5) => Band::L5,
        (Galileo, 1) => Band::E1,
        (Galileo, 5) => Band::E5a,
        (Galileo, 7) => Band::E5b,
        (Galileo, 6) => Band::E6,
        (BeiDou, 2) => Band::B1I,
        // RINEX 3.02 wrote B1I as band 1 (C1I/C1Q); B1C (C1D/C1P/C1X) is not B1I.
        (BeiDou, 1) if matches!(attr, b'I' | b'Q') => Band::B1I,
        (BeiDou, 7) if iqx => Band::B2I,
        (BeiDou, 6) if iqx => Band::B3I,
        (Glonass, 1) => Band::G1,
        (Glonass, 2) => Band::G2,
        _ => return None,
    })
}

/// The signal(s) a range is made of: one band, or an iono-free pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Signals {
    /// The first (or only) band.
    pub first: Band,
    /// The second band of an iono-free pair.
    pub second: Option<Band>,
}

impl Signals {
    /// One band.
    pub const fn single(band: Band) -> Signals {
        Signals {
            first: band,
            second: None,
        }
    }

    /// An iono-free pair.
    pub const fn pair(first: Band, second: Band) -> Signals {
        Signals {
            first,
            second: Some(second),
        }
    }

    fn uses(self, band: Band) -> bool {
        self.first == band || self.second == Some(band)
    }

    /// The Galileo message whose clock matches exactly: F/NAV when E5a is used, I/NAV
    /// otherwise. The other message serves too when this one is missing ([`group_delay_s`]).
    pub fn galileo_message(self) -> NavMessage {
        if self.uses(Band::E5a) {
            NavMessage::GalFnav
        } else {
            NavMessage::GalInav
        }
    }

    /// Text for messages: `E1+E5a`, `L1`.
    pub fn name(self) -> String {
        match self.second {
            Some(b) => format!("{}+{}", self.first.name(), b.name()),
            None => self.first.name().to_string(),
        }
    }
}

/// BGD of a Galileo message's own pair (s), BGD(E1,E5a), and BGD(E1,E5b) when the message
/// carries it (I/NAV; the E5b field of F/NAV is spare).
fn galileo_bgds(eph: &KeplerEphemeris) -> (f64, f64, Option<f64>) {
    match eph.message {
        NavMessage::GalFnav => (eph.tgd_s, eph.tgd_s, None),
        _ => (eph.tgd2_s.unwrap_or(eph.tgd_s), eph.tgd_s, eph.tgd2_s),
    }
}

/// Single-signal group-delay term d (s) of `band` for ephemeris `eph`.
fn single_delay_s(eph: &KeplerEphemeris, band: Band) -> Result<f64, Error> {
    let unsupported = || Error::UnsupportedSignal { sat: eph.sat, band };
    let gamma = |a: Band, b: Band| (a.frequency_hz() / b.frequency_hz()).powi(2);
    match eph.sat.system {
        Constellation::Gps | Constellation::Qzss => match band {
            Band::L1 | Band::L5 => Ok(-eph.tgd_s),
            Band::L2 => Ok(-gamma(Band::L1, Band::L2) * eph.tgd_s),
            _ => Err(unsupported()),
        },
        Constellation::Navic => match band {
            Band::L5 => Ok(-eph.tgd_s),
            _ => Err(unsupported()),
        },
        Constellation::Galileo => {
            let (bgd_ref, bgd_a, bgd_b) = galileo_bgds(eph);
            if eph.message == NavMessage::GalInav && eph.tgd2_s.is_none() {
                return Err(unsupported());
            }
            // BGD(E1,E5b) from F/NAV: approximated by BGD(E1,E5a).
            let bgd_b = bgd_b.unwrap_or(bgd_a);
            let d_e1 = -bgd_ref;
            match band {
                Band::E1 => Ok(d_e1),
                Band::E5a => Ok(d_e1 + (1.0 - gamma(Band::E1, Band::E5a)) * bgd_a),
                Band::E5b => Ok(d_e1 + (1.0 - gamma(Band::E1, Band::E5b)) * bgd_b),
                _ => Err(unsupported()),
            }
        }
        Constellation::BeiDou => match band {
            Band::B1I => Ok(-eph.tgd_s),
            Band::B2I => Ok(-eph.tgd2_s.ok_or_else(unsupported)?),
            Band::B3I => Ok(0.0),
            _ => Err(unsupported()),
        },
        _ => Err(unsupported()),
    }
}

/// Group-delay term (s) to add to the ephemeris clock for `signals`.
pub fn group_delay_s(eph: &KeplerEphemeris, signals: Signals) -> Result<f64, Error> {
    let da = single_delay_s(eph, signals.first)?;
    match signals.second {
        None => Ok(da),
        Some(b) => {
            let db = single_delay_s(eph, b)?;
            let g = (signals.first.frequency_hz() / b.frequency_hz()).powi(2);
            Ok((g * da - db) / (g - 1.0))
        }
    }
}

/// 1-σ (s) of what [`group_delay_s`] approximates for `signals` from `eph`'s message: 0 where the
/// broadcast terms are exact. GPS/QZSS L5 (ISC_L5 not in LNAV) and Galileo E5b from F/NAV.
pub fn group_delay_sigma_s(eph: &KeplerEphemeris, signals: Signals) -> f64 {
    let coefficient = |band: Band| -> f64 {
        // How much of a band's delay reaches the range: 1 alone; in a pair (γ, -1)/(γ - 1).
        match signals.second {
            None => f64::from(u8::from(signals.first == band)),
            Some(b) => {
                let g = (signals.first.frequency_hz() / b.frequency_hz()).powi(2);
                if signals.first == band {
                    g / (g - 1.0)
                } else if b == band {
                    1.0 / (g - 1.0)
                } else {
                    0.0
                }
            }
        }
    };
    match (eph.sat.system, eph.message) {
        (Constellation::Gps | Constellation::Qzss, _) => coefficient(Band::L5) * GPS_L5_ISC_SIGMA_S,
        (Constellation::Galileo, NavMessage::GalFnav) => {
            let g = (F_L1_HZ / F_E5B_HZ).powi(2);
            coefficient(Band::E5b) * (g - 1.0) * GALILEO_BGD_E5B_SIGMA_S
        }
        _ => 0.0,
    }
}

/// Why a `--signals` value cannot be used for a constellation: the crate's one error type,
/// [`crate::Error::SignalRequest`].
pub type SignalRequestError = crate::Error;

/// What is wrong with a `--signals` value ([`crate::Error::SignalRequest`]).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum SignalProblem {
    /// More than two codes.
    TooManyCodes(usize),
    /// Not a RINEX 3 observation code (as given).
    NotACode(String),
    /// An observation code that is not a pseudorange.
    NotPseudorange(ObsCode),
    /// Not a code of the constellation in the RINEX 3.05/4.01 tables.
    NotInTables(ObsCode, Constellation),
    /// A band this engine has no broadcast clock model for.
    NoClockModel(ObsCode),
    /// E6: no broadcast group delay.
    E6(ObsCode),
    /// Two codes on one band.
    SameBand(ObsCode, ObsCode, Band),
    /// Nothing given.
    NoCode,
}

impl std::fmt::Display for SignalProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SignalProblem::TooManyCodes(n) => {
                write!(f, "{n} codes given; one code or an iono-free pair of two")
            }
            SignalProblem::NotACode(p) => write!(f, "{p:?} is not a RINEX 3 observation code"),
            SignalProblem::NotPseudorange(p) => write!(f, "{p} is not a pseudorange code (C..)"),
            SignalProblem::NotInTables(p, system) => {
                write!(f, "{p} is not a {} code in RINEX 3.05/4.01", system.name())
            }
            SignalProblem::NoClockModel(p) => {
                write!(
                    f,
                    "{p}: this engine has no broadcast clock model for that band"
                )
            }
            SignalProblem::E6(p) => write!(
                f,
                "{p}: E6 has no broadcast group delay, so its range cannot be referred to the \
                 broadcast clock"
            ),
            SignalProblem::SameBand(a, b, band) => write!(
                f,
                "{a} and {b} are both on {}; an iono-free pair needs two bands",
                band.name()
            ),
            SignalProblem::NoCode => write!(f, "no code given"),
        }
    }
}

/// The pseudorange codes this engine computes ranges for, by band (`L1 C1C C1S ..., L2 ...`).
pub fn valid_codes_text(system: Constellation) -> String {
    let mut parts = Vec::new();
    for band in bands(system) {
        let codes: Vec<String> = attributes(system, band)
            .iter()
            .map(|&a| ObsCode::from_bytes([b'C', b'0' + band, a]))
            .filter(|c| band_of(system, *c).is_some_and(|b| b != Band::E6))
            .map(|c| c.to_string())
            .collect();
        if let (Some(first), false) = (codes.first(), codes.is_empty()) {
            if let Some(b) = ObsCode::parse(first).and_then(|c| band_of(system, c)) {
                parts.push(format!("{} {}", b.name(), codes.join(" ")));
            }
        }
    }
    if parts.is_empty() {
        "none (not positioned)".to_string()
    } else {
        parts.join(", ")
    }
}

/// Checks a signal choice (`"C1C+C5X"` or `"C1C"`) for `system` against the RINEX 3.05/4.01
/// code tables and the bands this engine has group delays for: one or two pseudorange codes of
/// the constellation, on two different bands. Whether the file has them is checked later.
pub fn parse_request(
    system: Constellation,
    spec: &str,
) -> Result<(ObsCode, Option<ObsCode>), SignalRequestError> {
    let fail = |problem: SignalProblem| crate::Error::SignalRequest {
        system: system.letter(),
        spec: spec.to_string(),
        problem,
        valid: valid_codes_text(system),
    };
    let parts: Vec<&str> = spec.split('+').map(str::trim).collect();
    if parts.len() > 2 {
        return Err(fail(SignalProblem::TooManyCodes(parts.len())));
    }
    let mut codes = Vec::new();
    for p in &parts {
        let code = ObsCode::parse(p)
            .filter(|c| c.bytes()[2] != b' ')
            .ok_or_else(|| fail(SignalProblem::NotACode(p.to_string())))?;
        if code.kind() != ObsKind::Pseudorange {
            return Err(fail(SignalProblem::NotPseudorange(code)));
        }
        if !is_valid(system, code) {
            return Err(fail(SignalProblem::NotInTables(code, system)));
        }
        let band = band_of(system, code).ok_or_else(|| fail(SignalProblem::NoClockModel(code)))?;
        if band == Band::E6 {
            return Err(fail(SignalProblem::E6(code)));
        }
        codes.push((code, band));
    }
    match codes.as_slice() {
        [(a, _)] => Ok((*a, None)),
        [(a, ba), (b, bb)] => {
            if ba == bb {
                Err(fail(SignalProblem::SameBand(*a, *b, *ba)))
            } else {
                Ok((*a, Some(*b)))
            }
        }
        _ => Err(fail(SignalProblem::NoCode)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn code(s: &str) -> ObsCode {
        ObsCode::parse(s).expect("code")
    }

    #[test]
    fn bands_follow_the_code_tables() {
        use Constellation::*;
        assert_eq!(band_of(Gps, code("C5X")), Some(Band::L5));
        assert_eq!(band_of(Gps, code("L2L")), Some(Band::L2));
        assert_eq!(band_of(Galileo, code("C7Q")), Some(Band::E5b));
        assert_eq!(band_of(Galileo, code("C5Q")), Some(Band::E5a));
        assert_eq!(band_of(Galileo, code("C8X")), None);
        assert_eq!(band_of(BeiDou, code("C2I")), Some(Band::B1I));
        assert_eq!(band_of(BeiDou, code("C1I")), Some(Band::B1I));
        assert_eq!(band_of(BeiDou, code("C1P")), None);
        assert_eq!(band_of(BeiDou, code("C7D")), None);
        assert_eq!(band_of(Gps, code("C7Q")), None);
        assert_eq!(band_of(Glonass, code("C2P")), Some(Band::G2));
    }

    #[test]
    fn requests_are_checked() {
        use Constellation::*;
        assert!(parse_request(Gps, "C1C+C5X").is_ok());
        assert!(parse_request(Gps, "C1C").is_ok());
        assert!(parse_request(Galileo, "C1X+C7X").is_ok());
        for (sys, bad) in [
            (Gps, "C1C+C1C"),
            (Gps, "C1C+C1W"),
            (Gps, "C1C+C2W+C5X"),
            (Gps, "C1C+C7Q"),
            (Galileo, "C1C+C2W"),
            (Galileo, "C1C+C6C"),
            (Gps, "L1C+L2W"),
            (Gps, "C1"),
            (Gps, ""),
            (Gps, "C1C+"),
        ] {
            let e = parse_request(sys, bad).expect_err(bad);
            assert!(e.to_string().contains("valid"), "{e}");
        }
        let e = parse_request(Gps, "C1C+C1C").expect_err("one band");
        assert!(e.to_string().contains("L1 C1C"), "{e}");
        assert!(e.to_string().contains("L5 C5I C5Q C5X"), "{e}");
    }
}
