//! Code biases (Bias-SINEX OSB/DSB) applied to a line's code: each observed code is referred
//! to the code its satellite clock is defined for on the same band (docs/algorithms/biases.md).

use obs::bias::BiasFile;
use obs::nav::NavMessage;
use obs::{Constellation, Epoch, ObsCode, Sat};

use crate::orbit::signals::Band;

/// The code a satellite clock is defined for on `band`, for broadcast clocks (`message` the
/// one that served) and precise (IGS/MGEX) clocks (`message` `None`); `None` for a band the
/// clock does not refer to (its offset is the broadcast group delay's, or nobody's).
///
/// GPS: L1 C1W, L2 C2W (P(Y) iono-free, broadcast and IGS). QZSS: L1 C1C, L2 C2L. Galileo: E1
/// C1C, and E5a C5Q for F/NAV and precise clocks, E5b C7Q for I/NAV. BeiDou: B1I C2I, B3I C6I
/// (the broadcast clock is B3I's, TGD1 gives B1I; MGEX clocks C2I/C6I).
pub fn clock_reference_code(
    system: Constellation,
    band: Band,
    message: Option<NavMessage>,
) -> Option<ObsCode> {
    let code = match (system, band, message) {
        (Constellation::Gps, Band::L1, _) => "C1W",
        (Constellation::Gps, Band::L2, _) => "C2W",
        (Constellation::Qzss, Band::L1, _) => "C1C",
        (Constellation::Qzss, Band::L2, _) => "C2L",
        (Constellation::Galileo, Band::E1, _) => "C1C",
        (Constellation::Galileo, Band::E5a, Some(NavMessage::GalFnav) | None) => "C5Q",
        (Constellation::Galileo, Band::E5b, Some(NavMessage::GalInav)) => "C7Q",
        (Constellation::BeiDou, Band::B1I, _) => "C2I",
        (Constellation::BeiDou, Band::B3I, _) => "C6I",
        _ => return None,
    };
    ObsCode::parse(code)
}

/// The code biases of one or more Bias-SINEX files (the first file with a value wins).
#[derive(Debug, Clone, Default)]
pub struct CodeBiases {
    files: Vec<BiasFile>,
    nearest: bool,
}

impl CodeBiases {
    /// From read Bias-SINEX files; records apply inside their validity intervals only.
    pub fn new(files: Vec<BiasFile>) -> CodeBiases {
        CodeBiases {
            files,
            nearest: false,
        }
    }

    /// The same biases, applied also outside their validity intervals (the nearest interval's
    /// value): for a bias file of another day.
    pub fn outside_validity(mut self) -> CodeBiases {
        self.nearest = true;
        self
    }

    /// Bias of `code` against `reference` for `sat` at `t` (s): OSB(code) − OSB(reference), or
    /// the DSB; 0 when they are the same code; `None` when no file has it.
    pub fn relative_s(&self, sat: Sat, code: ObsCode, reference: ObsCode, t: Epoch) -> Option<f64> {
        self.files
            .iter()
            .find_map(|f| f.relative_ns(sat, code, reference, t))
            .or_else(|| {
                self.nearest.then(|| {
                    self.files
                        .iter()
                        .find_map(|f| f.relative_nearest_ns(sat, code, reference, t))
                })?
            })
            .map(|ns| ns * 1e-9)
    }

    /// The bias (s) to subtract from a line's code combination: for each code on a band with a
    /// clock reference, its bias against the reference, combined as the codes are (one code:
    /// itself; iono-free pair on f1, f2: (f1² b1 − f2² b2) / (f1² − f2²)). `None` when a needed
    /// bias is missing (the line stays uncorrected).
    pub fn line_bias_s(
        &self,
        sat: Sat,
        codes: [(ObsCode, Band); 2],
        pair: bool,
        message: Option<NavMessage>,
        t: Epoch,
    ) -> Option<f64> {
        let one = |(code, band): (ObsCode, Band)| -> Option<f64> {
            match clock_reference_code(sat.system, band, message) {
                Some(reference) => self.relative_s(sat, code, reference, t),
                None => Some(0.0),
            }
        };
        let b1 = one(codes[0])?;
        if !pair {
            return Some(b1);
        }
        let b2 = one(codes[1])?;
        let f1 = codes[0].1.frequency_hz().powi(2);
        let f2 = codes[1].1.frequency_hz().powi(2);
        Some((f1 * b1 - f2 * b2) / (f1 - f2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const C_M_PER_S: f64 = 299_792_458.0;

    /// The documented example (docs/algorithms/biases.md): a DSB C1C−C1W of +x ns changes a
    /// C1C range by −c·x ns (single) and −c·x·f1²/(f1² − f2²) = −2.546·c·x (C1C+C2W iono-free);
    /// a C1W+C2W line is unchanged; the DSB given as C1W−C1C (−x) gives the same.
    #[test]
    fn dsb_c1c_c1w_changes_a_c1c_range_by_the_documented_amount() {
        let x_ns = 1.5;
        let file = |line: &str| {
            let text =
                format!("%=BIA 1.00 XYZ\n+BIAS/SOLUTION\n{line}\n-BIAS/SOLUTION\n%=ENDBIA\n");
            obs::bias::read(text.as_bytes()).expect("valid")
        };
        let direct = CodeBiases::new(vec![file(
            " DSB  G073 G10           C1C  C1W  2024:223:00000 2024:224:00000 ns                  1.5000",
        )]);
        let reversed = CodeBiases::new(vec![file(
            " DSB  G073 G10           C1W  C1C  2024:223:00000 2024:224:00000 ns                 -1.5000",
        )]);
        let g10 = Sat::parse("G10").expect("id");
        let t = Epoch::parse_iso8601("2024-08-10T12:00:00", obs::TimeSystem::Gpst).expect("t");
        let code = |c: &str| ObsCode::parse(c).expect("code");
        for biases in [&direct, &reversed] {
            let single = biases
                .line_bias_s(
                    g10,
                    [(code("C1C"), Band::L1), (code("C1C"), Band::L1)],
                    false,
                    None,
                    t,
                )
                .expect("bias");
            // Range correction = −c · bias.
            let expected_m = -C_M_PER_S * x_ns * 1e-9;
            assert!((-C_M_PER_S * single - expected_m).abs() < 1e-12, "{single}");
            let f1 = 1575.42e6_f64;
            let f2 = 1227.60e6_f64;
            let alpha = f1 * f1 / (f1 * f1 - f2 * f2);
            assert!((alpha - 2.5457).abs() < 1e-4);
            let pair = biases
                .line_bias_s(
                    g10,
                    [(code("C1C"), Band::L1), (code("C2W"), Band::L2)],
                    true,
                    None,
                    t,
                )
                .expect("bias");
            assert!(
                (-C_M_PER_S * pair - alpha * expected_m).abs() < 1e-12,
                "{pair}"
            );
            let reference = biases
                .line_bias_s(
                    g10,
                    [(code("C1W"), Band::L1), (code("C2W"), Band::L2)],
                    true,
                    None,
                    t,
                )
                .expect("bias");
            assert_eq!(reference, 0.0);
        }
        // Outside the validity interval: no bias.
        let later = Epoch::parse_iso8601("2024-08-12T00:00:00", obs::TimeSystem::Gpst).expect("t");
        assert_eq!(
            direct.line_bias_s(
                g10,
                [(code("C1C"), Band::L1), (code("C2W"), Band::L2)],
                true,
                None,
                later
            ),
            None
        );
    }

    #[test]
    fn clock_references_follow_the_message() {
        let code = |c: &str| ObsCode::parse(c);
        use Constellation::*;
        assert_eq!(
            clock_reference_code(Galileo, Band::E5a, Some(NavMessage::GalFnav)),
            code("C5Q")
        );
        assert_eq!(clock_reference_code(Galileo, Band::E5a, None), code("C5Q"));
        assert_eq!(
            clock_reference_code(Galileo, Band::E5a, Some(NavMessage::GalInav)),
            None
        );
        assert_eq!(
            clock_reference_code(Galileo, Band::E5b, Some(NavMessage::GalInav)),
            code("C7Q")
        );
        assert_eq!(clock_reference_code(Galileo, Band::E5b, None), None);
        assert_eq!(clock_reference_code(Gps, Band::L5, None), None);
        assert_eq!(
            clock_reference_code(BeiDou, Band::B3I, Some(NavMessage::BdsD1)),
            code("C6I")
        );
    }
}
