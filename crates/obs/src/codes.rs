//! Observation codes (`C1C`, `L2W`, ...) and the RINEX 2 → RINEX 3 code map.
//!
//! The map is documented, with its sources, in `docs/obs-codes.md`; the table there and
//! [`rinex2_to_3`] must agree (a unit test below walks the same table).

use std::fmt;

use crate::Constellation;

/// What an observation measures (the first letter of its code).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ObsKind {
    /// `C`: pseudorange (m).
    Pseudorange,
    /// `L`: carrier phase (cycles).
    Phase,
    /// `D`: Doppler (Hz).
    Doppler,
    /// `S`: signal strength (dB-Hz, or the receiver's unit).
    SignalStrength,
    /// `I`: ionosphere phase delay, `X`: channel number, or anything else.
    Other,
}

/// A RINEX 3 observation code: type, band and attribute, as three ASCII bytes (`C1C`).
///
/// Codes read from RINEX 2 files are mapped to RINEX 3 codes with [`rinex2_to_3`]; a RINEX 2
/// code without a RINEX 3 meaning for a system keeps its two characters and a blank attribute.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObsCode([u8; 3]);

impl ObsCode {
    /// A code from its three ASCII bytes (not validated beyond being printable ASCII).
    pub const fn from_bytes(bytes: [u8; 3]) -> ObsCode {
        ObsCode(bytes)
    }

    /// Parses a 3-character code (`C1C`), or a 2-character one (`L1`, blank attribute). `None`
    /// on anything that is not an uppercase letter, a band digit and an attribute.
    pub fn parse(text: &str) -> Option<ObsCode> {
        let b = text.as_bytes();
        if !(b.len() == 2 || b.len() == 3) {
            return None;
        }
        if !b[0].is_ascii_uppercase() || !b[1].is_ascii_digit() {
            return None;
        }
        let attr = if b.len() == 3 { b[2] } else { b' ' };
        if !(attr.is_ascii_alphanumeric() || attr == b' ') {
            return None;
        }
        Some(ObsCode([b[0], b[1], attr]))
    }

    /// Whether this is an observation code RINEX 3.05/4.01 could mean for `system`: a type `C`,
    /// `L`, `D`, `S`, `I` (ionosphere) or `X` (channel number), a frequency band of that
    /// system ([`bands`]: GPS 1 2 5, GLONASS 1 2 3 4 6, Galileo 1 5 6 7 8, BeiDou 1 2 5 6 7 8,
    /// QZSS 1 2 5 6, NavIC 1 5 9, SBAS 1 5) and an upper-case attribute letter (the strict
    /// per-band attribute check is [`is_valid`]). Codes some programs
    /// write for their own use (BNC's `SX1`) are not.
    pub fn is_rinex3(self, system: Constellation) -> bool {
        let [kind, band, attribute] = self.0;
        // The bands are those of the RINEX tables ([`bands`]); the attribute letter is not held
        // to the band's list here (a reader keeps a column a receiver labels loosely).
        matches!(kind, b'C' | b'L' | b'D' | b'S' | b'I' | b'X')
            && bands(system).contains(&band.wrapping_sub(b'0'))
            && attribute.is_ascii_uppercase()
    }

    /// The three bytes.
    pub const fn bytes(self) -> [u8; 3] {
        self.0
    }

    /// The code as text (`"C1C"`; a blank attribute stays a trailing blank).
    pub fn as_str(&self) -> &str {
        // Built only from ASCII bytes (checked in `parse`, constants in this file).
        std::str::from_utf8(&self.0).unwrap_or("???")
    }

    /// What it measures.
    pub fn kind(self) -> ObsKind {
        match self.0[0] {
            b'C' => ObsKind::Pseudorange,
            b'L' => ObsKind::Phase,
            b'D' => ObsKind::Doppler,
            b'S' => ObsKind::SignalStrength,
            _ => ObsKind::Other,
        }
    }

    /// The band/frequency digit (`1` for `C1C`).
    pub fn band(self) -> u8 {
        self.0[1].wrapping_sub(b'0')
    }

    /// The tracking-mode attribute (`C` for `C1C`, `b' '` when unknown).
    pub fn attribute(self) -> u8 {
        self.0[2]
    }
}

impl fmt::Display for ObsCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str().trim_end())
    }
}

impl fmt::Debug for ObsCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ObsCode({:?})", self.as_str())
    }
}

#[cfg(feature = "serde")]
impl serde::Serialize for ObsCode {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str().trim_end())
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for ObsCode {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<ObsCode, D::Error> {
        let s = <String as serde::Deserialize>::deserialize(d)?;
        ObsCode::parse(&s).ok_or_else(|| serde::de::Error::custom("not an observation code"))
    }
}

/// The tracking attributes RINEX 3.05 / 4.01 define for a constellation's band digit (the
/// observation-code tables of RINEX 3.05 §5.1 and 4.01 Table 11), as ASCII letters; empty for a
/// band the constellation does not have. BeiDou band 1 also keeps `I`/`Q`, the B1I spelling of
/// RINEX 3.02 files (3.03 and later write B1I as band 2).
pub fn attributes(system: Constellation, band: u8) -> &'static [u8] {
    use Constellation::*;
    match (system, band) {
        (Gps, 1) => b"CSLXPWYMN",
        (Gps, 2) => b"CDSLXPWYMN",
        (Gps, 5) => b"IQX",
        (Glonass, 1 | 2) => b"CP",
        (Glonass, 3) => b"IQX",
        (Glonass, 4 | 6) => b"ABX",
        (Galileo, 1 | 6) => b"ABCXZ",
        (Galileo, 5 | 7 | 8) => b"IQX",
        (Sbas, 1) => b"C",
        (Sbas, 5) => b"IQX",
        (Qzss, 1) => b"CSLXZEB",
        (Qzss, 2) => b"SLX",
        (Qzss, 5) => b"IQXDPZ",
        (Qzss, 6) => b"SLXEZ",
        (BeiDou, 1) => b"DPXANIQ",
        (BeiDou, 2) => b"IQX",
        (BeiDou, 5 | 8) => b"DPX",
        (BeiDou, 6) => b"IQXADPZ",
        (BeiDou, 7) => b"IQXDPZ",
        (Navic, 1) => b"DPX",
        (Navic, 5 | 9) => b"ABCX",
        _ => b"",
    }
}

/// The band digits a constellation has in RINEX 3.05 / 4.01, in ascending order.
pub fn bands(system: Constellation) -> Vec<u8> {
    (1..=9)
        .filter(|&b| !attributes(system, b).is_empty())
        .collect()
}

/// Whether `code` is an observation code RINEX 3.05 / 4.01 defines for `system`: a pseudorange,
/// phase, Doppler or signal-strength type (`C`, `L`, `D`, `S`) on one of the system's bands with
/// one of that band's attributes. Ionosphere (`I`) and channel (`X`) types are not signals and
/// are not accepted here.
pub fn is_valid(system: Constellation, code: ObsCode) -> bool {
    matches!(
        code.kind(),
        ObsKind::Pseudorange | ObsKind::Phase | ObsKind::Doppler | ObsKind::SignalStrength
    ) && attributes(system, code.band()).contains(&code.attribute())
}

/// The valid pseudorange codes of `system` on `band`, as text (`["C1C", "C1S", ...]`).
pub fn pseudorange_codes(system: Constellation, band: u8) -> Vec<String> {
    attributes(system, band)
        .iter()
        .map(|&a| format!("C{band}{}", char::from(a)))
        .collect()
}

/// The RINEX 3 attribute a RINEX 2.10/2.11 observation type of `system` stands for, as
/// documented in `docs/obs-codes.md` (after RINEX 2.11 §10.1 and the conventions of RTKLIB's
/// `convcode` and gfzrnx). `None` when the type has no meaning for that system (e.g. `P1` for
/// Galileo).
///
/// `code2` is the two-character RINEX 2 type (`C1`, `P2`, `L5`, `S1`, ...).
pub fn rinex2_to_3(system: Constellation, code2: &str) -> Option<ObsCode> {
    let b = code2.as_bytes();
    if b.len() != 2 {
        return None;
    }
    let (kind, band) = (b[0], b[1]);
    // P1/P2 are the P(Y) pseudoranges; they keep their band and become type C.
    let (out_kind, attr) = match (kind, band) {
        (b'P', b'1') | (b'P', b'2') => (
            b'C',
            match system {
                Constellation::Gps => b'W',
                Constellation::Glonass => b'P',
                _ => return None,
            },
        ),
        // C2 in RINEX 2.11 is the civil L2C pseudorange (L2 P(Y) is P2).
        (b'C', b'2') => (
            b'C',
            match system {
                Constellation::Gps | Constellation::Qzss => b'X',
                Constellation::Glonass => b'C',
                Constellation::BeiDou => b'I',
                _ => return None,
            },
        ),
        (b'C' | b'L' | b'D' | b'S', _) => (kind, attribute_of_band(system, band)?),
        _ => return None,
    };
    Some(ObsCode([out_kind, band, attr]))
}

/// The attribute of L/D/S (and C for bands other than 2) by system and band.
fn attribute_of_band(system: Constellation, band: u8) -> Option<u8> {
    use Constellation::*;
    Some(match (system, band) {
        // GPS: L1 and its D/S are C/A; L2, D2, S2 come with P2, i.e. the semi-codeless P(Y)
        // tracking (W); L5 is I+Q (X).
        (Gps, b'1') => b'C',
        (Gps, b'2') => b'W',
        (Gps, b'5') => b'X',
        // GLONASS: C/A on G1, P on G2 (RINEX 2.11 has no L2 C/A type).
        (Glonass, b'1') => b'C',
        (Glonass, b'2') => b'P',
        // Galileo (RINEX 2.11 §10.1: E1, E5a, E5b, E5, E6), SBAS, QZSS: combined tracking.
        (Galileo, b'1' | b'5' | b'6' | b'7' | b'8') => b'X',
        (Sbas, b'1') => b'C',
        (Sbas, b'5') => b'X',
        (Qzss, b'1') => b'C',
        (Qzss, b'2' | b'5' | b'6') => b'X',
        // BeiDou in RINEX 2.12 style files: B1I, B2I, B3I.
        (BeiDou, b'2' | b'7' | b'6') => b'I',
        (Navic, b'5') => b'A',
        _ => return None,
    })
}

/// The table of `docs/obs-codes.md`: (system, RINEX 2 type, RINEX 3 code or "-").
#[cfg(test)]
pub(crate) const DOC_TABLE: &[(char, &str, &str)] = &[
    ('G', "C1", "C1C"),
    ('G', "P1", "C1W"),
    ('G', "L1", "L1C"),
    ('G', "D1", "D1C"),
    ('G', "S1", "S1C"),
    ('G', "C2", "C2X"),
    ('G', "P2", "C2W"),
    ('G', "L2", "L2W"),
    ('G', "D2", "D2W"),
    ('G', "S2", "S2W"),
    ('G', "C5", "C5X"),
    ('G', "L5", "L5X"),
    ('G', "D5", "D5X"),
    ('G', "S5", "S5X"),
    ('R', "C1", "C1C"),
    ('R', "P1", "C1P"),
    ('R', "L1", "L1C"),
    ('R', "D1", "D1C"),
    ('R', "S1", "S1C"),
    ('R', "C2", "C2C"),
    ('R', "P2", "C2P"),
    ('R', "L2", "L2P"),
    ('R', "D2", "D2P"),
    ('R', "S2", "S2P"),
    ('E', "C1", "C1X"),
    ('E', "L1", "L1X"),
    ('E', "C5", "C5X"),
    ('E', "L5", "L5X"),
    ('E', "C6", "C6X"),
    ('E', "C7", "C7X"),
    ('E', "L7", "L7X"),
    ('E', "C8", "C8X"),
    ('E', "S8", "S8X"),
    ('E', "P1", "-"),
    ('S', "C1", "C1C"),
    ('S', "L1", "L1C"),
    ('S', "C5", "C5X"),
    ('S', "P2", "-"),
    ('J', "C1", "C1C"),
    ('J', "C2", "C2X"),
    ('J', "L5", "L5X"),
    ('C', "C2", "C2I"),
    ('C', "L7", "L7I"),
    ('C', "C6", "C6I"),
    ('I', "C5", "C5A"),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn check(system: char, code2: &str, expected: &str) {
        let sys = Constellation::from_letter(system).expect("system letter");
        let got = rinex2_to_3(sys, code2).map(|c| c.to_string());
        let want = (expected != "-").then(|| expected.to_string());
        assert_eq!(got, want, "{system} {code2}");
    }

    #[test]
    fn documented_table_holds() {
        for &(s, c2, c3) in DOC_TABLE {
            check(s, c2, c3);
        }
    }

    #[test]
    fn doc_file_lists_the_same_table() {
        // Every row of the code table in docs/obs-codes.md is checked against the map.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/obs-codes.md");
        let text = std::fs::read_to_string(path).expect("docs/obs-codes.md exists");
        let mut rows = 0;
        for line in text.lines() {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            // | system letter | RINEX 2 | RINEX 3 | ...
            if cells.len() < 4 || cells[1].len() != 1 || cells[2].len() != 2 {
                continue;
            }
            let Some(system) = cells[1].chars().next() else {
                continue;
            };
            if Constellation::from_letter(system).is_none() || system == ' ' {
                continue;
            }
            let want = cells[3].trim_matches('`');
            check(system, cells[2].trim_matches('`'), want);
            rows += 1;
        }
        assert!(
            rows >= 30,
            "only {rows} table rows found in docs/obs-codes.md"
        );
    }

    #[test]
    fn rinex_tables_accept_and_refuse() {
        let ok = |s: char, c: &str| {
            let sys = Constellation::from_letter(s).expect("system");
            is_valid(sys, ObsCode::parse(c).expect("code"))
        };
        for (s, c) in [
            ('G', "C1C"),
            ('G', "C1W"),
            ('G', "C2L"),
            ('G', "C5X"),
            ('G', "L2W"),
            ('E', "C1X"),
            ('E', "C7Q"),
            ('E', "C6C"),
            ('E', "C8X"),
            ('R', "C1P"),
            ('R', "C2C"),
            ('C', "C2I"),
            ('C', "C6I"),
            ('C', "C1P"),
            ('C', "C1I"),
            ('J', "C5Q"),
            ('J', "C2L"),
            ('I', "C5A"),
            ('S', "C1C"),
        ] {
            assert!(ok(s, c), "{s} {c} is valid");
        }
        for (s, c) in [
            ('G', "C7Q"),
            ('G', "C6C"),
            ('G', "C5C"),
            ('G', "C2I"),
            ('E', "C2W"),
            ('E', "C1W"),
            ('E', "C5C"),
            ('R', "C5X"),
            ('R', "C1W"),
            ('J', "C2W"),
            ('S', "C2W"),
            ('C', "C2C"),
            ('G', "X1C"),
            ('G', "I1C"),
        ] {
            assert!(!ok(s, c), "{s} {c} is not valid");
        }
        assert_eq!(bands(Constellation::Gps), vec![1, 2, 5]);
        assert_eq!(bands(Constellation::Galileo), vec![1, 5, 6, 7, 8]);
        assert_eq!(
            pseudorange_codes(Constellation::Gps, 5),
            ["C5I", "C5Q", "C5X"]
        );
    }

    #[test]
    fn parse_and_show() {
        let c = ObsCode::parse("C1C").expect("valid");
        assert_eq!(c.to_string(), "C1C");
        assert_eq!(c.kind(), ObsKind::Pseudorange);
        assert_eq!(c.band(), 1);
        assert_eq!(
            ObsCode::parse("L1").map(|c| c.as_str().to_string()),
            Some("L1 ".into())
        );
        for bad in ["", "c1c", "CC1", "C1CC", "C1-"] {
            assert_eq!(ObsCode::parse(bad), None, "{bad}");
        }
    }

    #[test]
    fn rinex3_codes_by_system() {
        let check = |system: char, code: &str, want: bool| {
            let sys = Constellation::from_letter(system).expect("system letter");
            let got = ObsCode::parse(code).is_some_and(|c| c.is_rinex3(sys));
            assert_eq!(got, want, "{system} {code}");
        };
        // RINEX 3.05 / 4.01 tables (section 5.1): one band of each system, and the edges.
        for (sys, code) in [
            ('G', "C1C"),
            ('G', "L2W"),
            ('G', "C5X"),
            ('R', "C1P"),
            ('R', "L4A"),
            ('R', "C3Q"),
            ('R', "L6B"),
            ('E', "C1X"),
            ('E', "L8Q"),
            ('E', "C6Z"),
            ('E', "S7I"),
            ('C', "C2I"),
            ('C', "C1P"),
            ('C', "L5D"),
            ('C', "C6I"),
            ('C', "L7Z"),
            ('C', "C8X"),
            ('J', "C1Z"),
            ('J', "L6E"),
            ('J', "C5Q"),
            ('I', "C5A"),
            ('I', "L9C"),
            ('I', "C1D"),
            ('S', "C1C"),
            ('S', "L5Q"),
            ('G', "D1C"),
            ('E', "X1X"),
            ('G', "I2W"),
        ] {
            check(sys, code, true);
        }
        // BNC's private signal-strength codes, a band the system does not have, a lower-case
        // or digit attribute, an unknown type.
        for (sys, code) in [
            ('E', "SX1"),
            ('E', "SX5"),
            ('G', "C6C"),
            ('E', "C2X"),
            ('R', "C5X"),
            ('S', "C2C"),
            ('J', "C7X"),
            ('G', "C1c"),
            ('G', "C11"),
            ('G', "P1C"),
            ('G', "T1C"),
        ] {
            check(sys, code, false);
        }
    }
}
