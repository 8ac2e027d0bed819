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

/// How far from its toc a CNAV record's inter-signal corrections apply (s): half the 4 h fit
/// interval of LNAV; GPS CNAV records come every 2 h (BRD400DLR_S_20230710000_01D_MN), so
/// consecutive windows overlap and the inter-signal terms change rarely.
pub const BROADCAST_ISC_HALF_WINDOW_S: f64 = 7200.0;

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

    /// The broadcast inter-signal corrections of GPS CNAV records (RINEX 4 navigation files) as
    /// code biases against the P(Y) codes the LNAV clock refers to (docs/algorithms/biases.md,
    /// "Broadcast inter-signal corrections"): C1C − C1W = −ISC_L1C/A and, for the L2C codes
    /// C2S/C2L/C2X, C2x − C2W = (1 − γ₁₂)·T_GD − ISC_L2C, each valid within
    /// [`BROADCAST_ISC_HALF_WINDOW_S`] of its record's toc. `None` without a GPS record. QZSS
    /// records are left out: the QZSS clock refers to L1C/A and L2C already, its ISC_L1C/A and
    /// ISC_L2C are zero.
    pub fn from_broadcast_isc(records: &[obs::nav::InterSignalCorrections]) -> Option<CodeBiases> {
        let gamma = (crate::constants::F_L1_HZ / crate::constants::F_L2_HZ).powi(2);
        let half_ns = (BROADCAST_ISC_HALF_WINDOW_S * 1e9) as i64;
        let mut file = BiasFile::default();
        let code = |c: &str| ObsCode::parse(c);
        let (Some(c1w), Some(c2w)) = (code("C1W"), code("C2W")) else {
            return None;
        };
        let mut any = false;
        for r in records
            .iter()
            .filter(|r| r.sat.system == Constellation::Gps)
        {
            let start = r.toc.add_ns(-half_ns);
            let end = Some(r.toc.add_ns(half_ns));
            let dsb = |obs1: ObsCode, obs2: ObsCode, value_s: f64| obs::bias::BiasRecord {
                obs1,
                obs2: Some(obs2),
                start,
                end,
                value_ns: value_s * 1e9,
                sigma_ns: None,
            };
            if let Some(c1c) = code("C1C") {
                file.insert(r.sat, dsb(c1c, c1w, -r.isc_l1ca_s));
            }
            for l2c in ["C2S", "C2L", "C2X"].into_iter().filter_map(code) {
                file.insert(r.sat, dsb(l2c, c2w, (1.0 - gamma) * r.tgd_s - r.isc_l2c_s));
            }
            any = true;
        }
        any.then(|| CodeBiases::new(vec![file]))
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

    use crate::constants::C_M_PER_S;

    /// The CNAV inter-signal corrections against IS-GPS-200 §30.3.3.3.1.1.1 by hand: with
    /// T_GD = 5 ns, ISC_L1C/A = +1 ns, ISC_L2C = −2 ns the satellite clock of a C/A user is
    /// dt − T_GD + ISC_L1C/A and of an L2C user dt − T_GD + ISC_L2C. The engine's clock carries
    /// the P(Y) terms (−T_GD on L1, −γ T_GD on L2) and the range adds −c·b: so b(C1C) = −1 ns and
    /// b(C2L) = (1 − γ)·5 − (−2) = −1.234722 ns; a C1W+C2W line is unchanged, and a C1C+C2W
    /// iono-free line moves by −c·γ·b(C1C)/(γ − 1) = +0.7632 m.
    #[test]
    fn cnav_isc_give_the_icd_clocks() {
        let g = Sat::parse("G19").expect("id");
        let t = Epoch::parse_iso8601("2024-01-01T12:00:00", obs::TimeSystem::Gpst).expect("t");
        let rec = obs::nav::InterSignalCorrections {
            sat: g,
            toc: t,
            tgd_s: 5e-9,
            isc_l1ca_s: 1e-9,
            isc_l2c_s: -2e-9,
            isc_l5i5_s: 0.0,
            isc_l5q5_s: 0.0,
        };
        let b = CodeBiases::from_broadcast_isc(&[rec]).expect("GPS record");
        let code = |c: &str| ObsCode::parse(c).expect("code");
        let single = |c: &str, band: Band| {
            b.line_bias_s(g, [(code(c), band), (code(c), band)], false, None, t)
                .expect("bias")
        };
        let gamma = (1575.42f64 / 1227.60).powi(2);
        assert!((single("C1C", Band::L1) - -1e-9).abs() < 1e-18);
        assert!((single("C2L", Band::L2) - -1.234722e-9).abs() < 1e-15);
        // The ICD clocks: P(Y) term minus the bias.
        let tgd = 5e-9;
        assert!(((-tgd - single("C1C", Band::L1)) - (-tgd + 1e-9)).abs() < 1e-18);
        assert!(((-gamma * tgd - single("C2X", Band::L2)) - (-tgd + -2e-9)).abs() < 1e-18);
        assert_eq!(single("C1W", Band::L1), 0.0);
        let pair = |a: &str, bb: &str| {
            b.line_bias_s(
                g,
                [(code(a), Band::L1), (code(bb), Band::L2)],
                true,
                None,
                t,
            )
            .expect("bias")
        };
        assert_eq!(pair("C1W", "C2W"), 0.0);
        let move_m = -C_M_PER_S * pair("C1C", "C2W");
        assert!((move_m - 0.7632).abs() < 1e-4, "{move_m}");
        // Outside the window, and for QZSS, nothing.
        let late = t.add_ns((BROADCAST_ISC_HALF_WINDOW_S * 1e9) as i64 + 1);
        assert!(b
            .line_bias_s(g, [(code("C1C"), Band::L1); 2], false, None, late)
            .is_none());
        let j = obs::nav::InterSignalCorrections {
            sat: Sat::parse("J02").expect("id"),
            ..rec
        };
        assert!(CodeBiases::from_broadcast_isc(&[j]).is_none());
    }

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
