//! Constellations and satellite identifiers (`G05`, `E11`, `R24`).

use std::fmt;

/// A GNSS constellation, by its RINEX letter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Constellation {
    /// GPS (`G`).
    Gps,
    /// GLONASS (`R`).
    Glonass,
    /// Galileo (`E`).
    Galileo,
    /// BeiDou (`C`).
    BeiDou,
    /// QZSS (`J`).
    Qzss,
    /// NavIC/IRNSS (`I`).
    Navic,
    /// SBAS payloads (`S`).
    Sbas,
}

impl Constellation {
    /// All constellations, in RINEX letter order G, R, E, C, J, I, S.
    pub const ALL: [Constellation; 7] = [
        Constellation::Gps,
        Constellation::Glonass,
        Constellation::Galileo,
        Constellation::BeiDou,
        Constellation::Qzss,
        Constellation::Navic,
        Constellation::Sbas,
    ];

    /// From the RINEX system letter; a blank means GPS (RINEX 2 convention).
    pub fn from_letter(c: char) -> Option<Constellation> {
        Some(match c {
            'G' | ' ' => Constellation::Gps,
            'R' => Constellation::Glonass,
            'E' => Constellation::Galileo,
            'C' => Constellation::BeiDou,
            'J' => Constellation::Qzss,
            'I' => Constellation::Navic,
            'S' => Constellation::Sbas,
            _ => return None,
        })
    }

    /// The constellation's name (`GPS`, `Galileo`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Constellation::Gps => "GPS",
            Constellation::Glonass => "GLONASS",
            Constellation::Galileo => "Galileo",
            Constellation::BeiDou => "BeiDou",
            Constellation::Qzss => "QZSS",
            Constellation::Navic => "NavIC",
            Constellation::Sbas => "SBAS",
        }
    }

    /// The RINEX system letter.
    pub fn letter(self) -> char {
        match self {
            Constellation::Gps => 'G',
            Constellation::Glonass => 'R',
            Constellation::Galileo => 'E',
            Constellation::BeiDou => 'C',
            Constellation::Qzss => 'J',
            Constellation::Navic => 'I',
            Constellation::Sbas => 'S',
        }
    }

    /// Index 0..7 in [`Constellation::ALL`] order, for small per-system arrays.
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Constellation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.letter())
    }
}

/// A satellite: constellation and PRN/slot number (as written in RINEX, 1-99; SBAS PRN - 100).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sat {
    /// The constellation.
    pub system: Constellation,
    /// PRN as written after the letter.
    pub prn: u8,
}

impl Sat {
    /// A satellite.
    pub const fn new(system: Constellation, prn: u8) -> Sat {
        Sat { system, prn }
    }

    /// Parses `G05`, `E 5`, ` 5` (RINEX 2, blank = GPS), `G5`. `None` on anything else.
    pub fn parse(text: &str) -> Option<Sat> {
        let b = text.as_bytes();
        if b.is_empty() || b.len() > 3 || !text.is_ascii() {
            return None;
        }
        let (letter, digits) = if b[0].is_ascii_digit() {
            (' ', text)
        } else {
            (char::from(b[0]), &text[1..])
        };
        let system = Constellation::from_letter(letter)?;
        let digits = digits.trim();
        if digits.is_empty() || !digits.bytes().all(|c| c.is_ascii_digit()) {
            return None;
        }
        let prn: u8 = digits.parse().ok()?;
        if prn == 0 {
            return None;
        }
        Some(Sat { system, prn })
    }
}

impl fmt::Display for Sat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{:02}", self.system.letter(), self.prn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_display() {
        for (text, shown) in [
            ("G05", "G05"),
            ("E 5", "E05"),
            (" 5", "G05"),
            ("R24", "R24"),
            ("C5", "C05"),
        ] {
            assert_eq!(
                Sat::parse(text).map(|s| s.to_string()).as_deref(),
                Some(shown),
                "{text}"
            );
        }
        for bad in ["", "X01", "G", "G0", "Gab", "G123", "é1", "Gé"] {
            assert_eq!(Sat::parse(bad), None, "{bad}");
        }
    }
}
