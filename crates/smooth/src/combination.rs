//! Dual-frequency combinations of code and carrier (all in metres), ALGORITHM.md §1.

use crate::error::{positive, Error};

// The speed of light and the frequencies: their one home is `gnss-constants`.
use gnss_constants::{C_M_PER_S, F_L1_HZ, F_L2_HZ, F_L5_HZ};

/// Two carrier frequencies f1 > f2 and the combinations formed from them.
///
/// Invariants (checked by [`FrequencyPair::new`]): both finite and > 0, f1 ≠ f2.
/// γ = (f1/f2)². Every input is in metres (phase already multiplied by its wavelength).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyPair {
    f1_hz: f64,
    f2_hz: f64,
    gamma: f64,
}

impl FrequencyPair {
    /// GPS L1/L2.
    pub const GPS_L1_L2: FrequencyPair = FrequencyPair {
        f1_hz: F_L1_HZ,
        f2_hz: F_L2_HZ,
        gamma: (F_L1_HZ / F_L2_HZ) * (F_L1_HZ / F_L2_HZ),
    };
    /// GPS L1/L5 and Galileo E1/E5a.
    pub const L1_L5: FrequencyPair = FrequencyPair {
        f1_hz: F_L1_HZ,
        f2_hz: F_L5_HZ,
        gamma: (F_L1_HZ / F_L5_HZ) * (F_L1_HZ / F_L5_HZ),
    };

    /// A validated pair.
    pub fn new(f1_hz: f64, f2_hz: f64) -> Result<Self, Error> {
        positive("f1_hz", f1_hz)?;
        positive("f2_hz", f2_hz)?;
        if f1_hz == f2_hz {
            return Err(Error::InvalidParameter {
                name: "f2_hz",
                value: f2_hz,
            });
        }
        Ok(FrequencyPair {
            f1_hz,
            f2_hz,
            gamma: (f1_hz / f2_hz) * (f1_hz / f2_hz),
        })
    }

    /// First frequency (Hz).
    pub fn f1_hz(&self) -> f64 {
        self.f1_hz
    }
    /// Second frequency (Hz).
    pub fn f2_hz(&self) -> f64 {
        self.f2_hz
    }
    /// γ = (f1/f2)².
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Iono-free combination (γ X1 - X2)/(γ - 1) of two codes or two phases (m).
    pub fn iono_free(&self, x1_m: f64, x2_m: f64) -> f64 {
        (self.gamma * x1_m - x2_m) / (self.gamma - 1.0)
    }

    /// Divergence-free phase L1 + 2(L1 - L2)/(γ - 1) (m): carries the ionospheric delay of the
    /// first-frequency code with the sign of a code, so P1 minus it has no code-carrier divergence.
    pub fn divergence_free_phase(&self, l1_m: f64, l2_m: f64) -> f64 {
        l1_m + 2.0 * (l1_m - l2_m) / (self.gamma - 1.0)
    }

    /// σ of the iono-free combination of two independent inputs of equal σ, per unit σ:
    /// sqrt(γ² + 1)/(γ - 1) (2.98 for GPS L1/L2). Scales code or carrier noise.
    pub fn iono_free_noise_factor(&self) -> f64 {
        (self.gamma * self.gamma + 1.0).sqrt() / (self.gamma - 1.0)
    }

    /// σ of the divergence-free phase of two independent phases of equal σ, per unit σ:
    /// sqrt(((γ + 1)/(γ - 1))² + (2/(γ - 1))²) (5.128 for GPS L1/L2): the σ_Φ to give the exact
    /// propagator for that variant.
    pub fn divergence_free_noise_factor(&self) -> f64 {
        let g = self.gamma;
        (((g + 1.0) / (g - 1.0)).powi(2) + (2.0 / (g - 1.0)).powi(2)).sqrt()
    }

    /// Geometry-free phase L1 - L2 (m).
    pub fn geometry_free(&self, l1_m: f64, l2_m: f64) -> f64 {
        l1_m - l2_m
    }

    /// Wide-lane wavelength c/(f1 - f2) (m), 0.862 m for GPS L1/L2.
    pub fn wide_lane_wavelength_m(&self) -> f64 {
        C_M_PER_S / (self.f1_hz - self.f2_hz)
    }

    /// Melbourne-Wübbena combination (m): wide-lane phase minus narrow-lane code,
    /// (f1 L1 - f2 L2)/(f1 - f2) - (f1 P1 + f2 P2)/(f1 + f2). Free of geometry, clocks and
    /// first-order ionosphere; a constant (the wide-lane ambiguity) plus code noise along an arc.
    pub fn melbourne_wubbena(&self, p1_m: f64, p2_m: f64, l1_m: f64, l2_m: f64) -> f64 {
        let (f1, f2) = (self.f1_hz, self.f2_hz);
        (f1 * l1_m - f2 * l2_m) / (f1 - f2) - (f1 * p1_m + f2 * p2_m) / (f1 + f2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL_M: f64 = 1e-6;

    #[test]
    fn combinations_remove_what_they_claim() {
        let pair = FrequencyPair::GPS_L1_L2;
        assert!((pair.gamma() - (77.0f64 / 60.0).powi(2)).abs() < 1e-12);
        assert!((pair.wide_lane_wavelength_m() - 0.861_918).abs() < 1e-6);
        // Geometry rho, first-frequency iono I: P1 = rho + I, P2 = rho + γI, L1 = rho - I + N1,
        // L2 = rho - γI + N2.
        let (rho, iono, n1, n2) = (2.1e7, 5.3, 3.0, -7.0);
        let g = pair.gamma();
        let (p1, p2) = (rho + iono, rho + g * iono);
        let (l1, l2) = (rho - iono + n1, rho - g * iono + n2);
        assert!((pair.iono_free(p1, p2) - rho).abs() < TOL_M);
        // Divergence-free phase carries +I like P1 (plus a constant ambiguity combination).
        let df = pair.divergence_free_phase(l1, l2);
        let df_amb = n1 + 2.0 * (n1 - n2) / (g - 1.0);
        assert!((df - (rho + iono + df_amb)).abs() < TOL_M);
        // MW: geometry and iono cancel.
        let mw = pair.melbourne_wubbena(p1, p2, l1, l2);
        let f1 = pair.f1_hz();
        let f2 = pair.f2_hz();
        assert!((mw - (f1 * n1 - f2 * n2) / (f1 - f2)).abs() < TOL_M);
        // Noise factors: the combination's coefficients, squared and summed.
        let c_if = [g / (g - 1.0), -1.0 / (g - 1.0)];
        let c_df = [1.0 + 2.0 / (g - 1.0), -2.0 / (g - 1.0)];
        let norm = |c: [f64; 2]| (c[0] * c[0] + c[1] * c[1]).sqrt();
        assert!((pair.iono_free_noise_factor() - norm(c_if)).abs() < 1e-12);
        assert!((pair.divergence_free_noise_factor() - norm(c_df)).abs() < 1e-12);
        assert!((pair.iono_free_noise_factor() - 2.978).abs() < 1e-3);
        assert!(FrequencyPair::new(1.0, 1.0).is_err());
        assert!(FrequencyPair::new(-1.0, 1.0).is_err());
        assert_eq!(
            FrequencyPair::new(F_L1_HZ, F_L5_HZ).expect("valid pair"),
            FrequencyPair::L1_L5
        );
    }
}
