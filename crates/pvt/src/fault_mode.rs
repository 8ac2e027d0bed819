//! Fault-mode protection levels: solution separation over the subsets without each line of
//! sight, in the simplified (conservative) ARAIM multiple-hypothesis form
//! (docs/algorithms/fault-mode-pl.md, where the equations and the bound are derived).
//!
//! For the all-in-view solution x₀ and the subset solution x_k without line k, both from the
//! same linearisation, the separation Δ_k = x_k − x₀ has the fault-free σ_ss,k per axis; the
//! test |Δ_k,q| ≤ T_k,q = K_fa,q σ_ss,k,q on every subset and axis is the detector. When it
//! passes, the error of x₀ along axis q is bounded, for a fault on line k, by T_k,q + |e_k,q|
//! with e_k the (fault-free) error of x_k, which gives
//!
//! ```text
//! PL_q = max( K_ff,q σ₀,q ,  max_k ( T_k,q + K_md,k,q σ_k,q ) ),
//! K_ff,q = Q⁻¹(P_HMI,q / (2 (n + 1))),   K_md,k,q = Q⁻¹(P_HMI,q / (2 p_k (n + 1))),
//! ```
//!
//! p_k the prior probability of a fault on line k (per constellation). Horizontal: east and north
//! each with half of P_HMI,H, HPL = sqrt(PL_E² + PL_N²).

use nalgebra::{DMatrix, DVector, Matrix3};

/// Clock groups (constellations) the prior fault probabilities are given for.
pub const FAULT_GROUPS: usize = 7;

/// When the solver computes fault-mode protection levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FaultModeUse {
    /// Never: the fault-free K·σ levels only.
    Off,
    /// On the solution after an exclusion (the excluded line may not have been the only fault
    /// candidate): its levels bound a single undetected fault among the lines left, and an
    /// exclusion is accepted only when the subset's separation test passes.
    #[default]
    AfterExclusion,
    /// At every epoch: the separation test is a detector next to the chi-square test, and the
    /// protection levels are the fault-mode ones.
    Always,
}

/// Integrity allocation of the fault-mode protection levels. `#[non_exhaustive]`: start from
/// `FaultModeConfig::default()`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FaultModeConfig {
    /// Vertical integrity risk per epoch (the ARAIM LPV-200 allocation 9.8e-8).
    pub p_hmi_v: f64,
    /// Horizontal integrity risk per epoch (2e-9), half to east, half to north.
    pub p_hmi_h: f64,
    /// Vertical false-alarm probability of the separation tests per epoch (3.9e-6), shared by
    /// the n subsets, two-sided.
    pub p_fa_v: f64,
    /// Horizontal false-alarm probability (9e-8), half to east, half to north.
    pub p_fa_h: f64,
    /// Prior probability of a fault on one satellite per epoch, per clock group
    /// (`Constellation::index`); 1e-5 each (the ARAIM P_sat).
    pub p_sat: [f64; FAULT_GROUPS],
}

impl Default for FaultModeConfig {
    fn default() -> Self {
        FaultModeConfig {
            p_hmi_v: 9.8e-8,
            p_hmi_h: 2e-9,
            p_fa_v: 3.9e-6,
            p_fa_h: 9e-8,
            p_sat: [1e-5; FAULT_GROUPS],
        }
    }
}

impl FaultModeConfig {
    /// Whether every probability is within (0, 0.5).
    pub fn is_valid(&self) -> bool {
        let ok = |p: f64| p.is_finite() && p > 0.0 && p < 0.5;
        [self.p_hmi_v, self.p_hmi_h, self.p_fa_v, self.p_fa_h]
            .into_iter()
            .chain(self.p_sat)
            .all(ok)
    }
}

/// The fault-mode levels of one solution.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FaultModeLevels {
    /// Horizontal protection level bounding a single undetected fault (m).
    pub hpl_m: f64,
    /// Vertical protection level bounding a single undetected fault (m).
    pub vpl_m: f64,
    /// Whether a separation test failed (a detection).
    pub detected: bool,
    /// Largest |Δ_k,q| / T_k,q over subsets and axes (> 1: detected).
    pub max_test_ratio: f64,
    /// Index (into the solver's input lines) of the subset's missing line that sets the VPL, or
    /// `None` when the fault-free term does.
    pub vpl_mode: Option<usize>,
}

/// Q⁻¹(p): the upper-tail standard normal quantile, Q(x) = P(N(0,1) > x), for p in (0, 1)
/// (Acklam's rational approximation, relative error < 1.2e-9).
pub fn q_inverse(p: f64) -> f64 {
    -normal_quantile(p)
}

/// Φ⁻¹(p), the standard normal quantile (Acklam).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const LOW: f64 = 0.02425;
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    if p < LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -normal_quantile(1.0 - p)
    }
}

/// The fault-mode levels of the solution whose last linearisation is `h` (rows = lines used,
/// columns x, y, z and one clock per used group), weights `w` (1/σ², the solver's), `var_m2`
/// the error variance of each row (the model's: 1/w, or the sandwich's model σ²), `r` the
/// post-fit residuals, `rot` the ECEF → ENU rotation, `groups` each row's clock group and
/// `lines` each row's index into the solver input. `Err(line)` when the subset without that
/// line cannot be solved (its fault mode cannot be monitored).
#[allow(clippy::too_many_arguments)]
pub(crate) fn fault_mode_levels(
    h: &DMatrix<f64>,
    w: &DVector<f64>,
    var_m2: &[f64],
    r: &DVector<f64>,
    rot: &Matrix3<f64>,
    groups: &[usize],
    lines: &[usize],
    config: &FaultModeConfig,
) -> Result<FaultModeLevels, usize> {
    let (n, m) = (h.nrows(), h.ncols());
    let first = lines.first().copied().unwrap_or(0);
    // Position rows of S = (HᵀWH)⁻¹HᵀW in ENU, for a given row mask and column set.
    let enu_gain = |skip: Option<usize>| -> Option<DMatrix<f64>> {
        let cols: Vec<usize> = (0..m)
            .filter(|&c| c < 3 || (0..n).any(|row| Some(row) != skip && h[(row, c)] != 0.0))
            .collect();
        let rows = n - usize::from(skip.is_some());
        if rows < cols.len() {
            return None;
        }
        let mut hk = DMatrix::<f64>::zeros(n, cols.len());
        for row in (0..n).filter(|&row| Some(row) != skip) {
            for (j, &c) in cols.iter().enumerate() {
                hk[(row, j)] = h[(row, c)];
            }
        }
        let mut htw = hk.transpose();
        for row in 0..n {
            let wk = if Some(row) == skip { 0.0 } else { w[row] };
            for j in 0..cols.len() {
                htw[(j, row)] *= wk;
            }
        }
        let inv = (&htw * &hk).try_inverse()?;
        let s = inv * htw;
        let mut g = DMatrix::<f64>::zeros(3, n);
        for q in 0..3 {
            for row in 0..n {
                g[(q, row)] = (0..3).map(|a| rot[(q, a)] * s[(a, row)]).sum();
            }
        }
        g.iter().all(|v| v.is_finite()).then_some(g)
    };
    let axis_var = |g: &DMatrix<f64>, q: usize| -> f64 {
        (0..n).map(|j| g[(q, j)] * g[(q, j)] * var_m2[j]).sum()
    };
    let g0 = enu_gain(None).ok_or(first)?;
    let modes = n as f64 + 1.0;
    // Per axis (E, N, U): integrity and false-alarm budgets.
    let p_hmi = [config.p_hmi_h / 2.0, config.p_hmi_h / 2.0, config.p_hmi_v];
    let p_fa = [config.p_fa_h / 2.0, config.p_fa_h / 2.0, config.p_fa_v];
    let k_fa: Vec<f64> = p_fa
        .iter()
        .map(|p| q_inverse(p / (2.0 * n as f64)))
        .collect();
    let mut pl = [0.0f64; 3];
    for q in 0..3 {
        pl[q] = q_inverse(p_hmi[q] / (2.0 * modes)) * axis_var(&g0, q).max(0.0).sqrt();
    }
    let mut vpl_mode = None;
    let mut detected = false;
    let mut max_ratio = 0.0f64;
    for k in 0..n {
        let gk = enu_gain(Some(k)).ok_or(lines[k])?;
        let dg = &gk - &g0;
        let delta = &dg * r;
        let p_k = config.p_sat.get(groups[k]).copied().unwrap_or(1e-5);
        for q in 0..3 {
            let sigma_ss = axis_var(&dg, q).max(0.0).sqrt();
            let t = k_fa[q] * sigma_ss;
            if t > 0.0 {
                let ratio = delta[q].abs() / t;
                max_ratio = max_ratio.max(ratio);
                detected |= ratio > 1.0;
            }
            let arg = p_hmi[q] / (2.0 * p_k * modes);
            let k_md = if arg < 0.5 { q_inverse(arg) } else { 0.0 };
            let level = t + k_md * axis_var(&gk, q).max(0.0).sqrt();
            if level > pl[q] {
                pl[q] = level;
                if q == 2 {
                    vpl_mode = Some(lines[k]);
                }
            }
        }
    }
    let hpl_m = (pl[0] * pl[0] + pl[1] * pl[1]).sqrt();
    if !(hpl_m.is_finite() && pl[2].is_finite() && max_ratio.is_finite()) {
        return Err(first);
    }
    Ok(FaultModeLevels {
        hpl_m,
        vpl_m: pl[2],
        detected,
        max_test_ratio: max_ratio,
        vpl_mode,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q_inverse_matches_tabulated_quantiles() {
        // Abramowitz & Stegun 26.2 / any normal table.
        for (p, x) in [
            (0.5, 0.0),
            (0.025, 1.959_963_985),
            (1e-3, 3.090_232_306),
            (1e-7, 5.199_337_582),
            (1e-9, 5.997_807_015),
        ] {
            assert!((q_inverse(p) - x).abs() < 1e-8 * x.max(1.0), "Q⁻¹({p})");
        }
        assert!((q_inverse(0.975) + 1.959_963_985).abs() < 1e-8);
    }

    #[test]
    fn default_allocation_is_valid() {
        assert!(FaultModeConfig::default().is_valid());
        let mut c = FaultModeConfig::default();
        c.p_sat[2] = 0.0;
        assert!(!c.is_valid());
    }
}
