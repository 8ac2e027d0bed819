//! Signal-in-space σ from the data: a variance-component estimate (Helmert / MINQUE form) of
//! the per-constellation σ_SIS² from the post-fit residuals of a run (docs/algorithms/sis-vce.md).
//!
//! Each line of sight i of an epoch has the variance the solver weighted it with,
//! σ_i² = Σ0_i + θ_g(i), where Σ0_i (propagated smoothed-range σ², troposphere, ionosphere,
//! group delay) stays fixed and θ_g is the σ_SIS² of the line's group g (a constellation;
//! BeiDou per orbit type). With the epoch's weighted least squares (unknowns: position and one
//! receiver clock per constellation), W = diag(1/σ_i²) and the residual operator
//! R = I - A (AᵀWA)⁻¹ AᵀW, the residuals v = R e of the true errors e have
//!
//! ```text
//! E[v_i²] = Σ_j R_ij² Var(e_j) = Σ_j R_ij² Σ0_j + Σ_g θ_g Σ_{j∈g} R_ij²
//! ```
//!
//! whatever the weights, so the quadratic forms c_h = Σ_{i∈h} w_i² v_i² summed over the run
//! give the linear system N θ = d, N_hg = Σ_{i∈h} w_i² Σ_{j∈g} R_ij², d_h = Σ_{i∈h} w_i²
//! (v_i² - Σ_j R_ij² Σ0_j): unbiased for θ in one pass (no iteration needed; iterating the
//! weights only makes it more efficient). The receiver clocks are in A, so what a clock per
//! constellation absorbs (the common part of the SIS errors at an epoch) is taken out of the
//! estimate as it is out of the SP3-derived table. The redundancy numbers r_i = R_ii are in the
//! summary.
//!
//! Uncertainty: residuals are correlated in time (the smoothed errors over T, the SIS errors
//! over hours), so epochs are not independent samples. The satellites are: the standard error
//! is the delete-one-satellite jackknife of θ (each satellite's sums removed in turn), which
//! assumes nothing about the correlation along a satellite's track. A group is estimated only
//! with at least [`MIN_SATELLITES`] satellites.

use std::collections::BTreeMap;

use nalgebra::DMatrix;
use obs::{Constellation, Sat};

use crate::engine::{EpochResult, SisSigma};
use crate::lsq::chi_square_quantile;
use crate::BeiDouOrbit;

/// Fewest satellites of a group for an estimate: the jackknife's standard error from fewer
/// units is itself too uncertain to state.
pub const MIN_SATELLITES: usize = 8;
/// Groups: the seven constellations (BeiDou: its MEO satellites), BeiDou IGSO, BeiDou GEO.
pub const GROUPS: usize = 9;
/// Two-sided probability outside the stated interval (a 95 % interval).
pub const INTERVAL_OUTSIDE: f64 = 0.05;

/// The group of a line of sight: its constellation, BeiDou by orbit type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct SisGroup {
    /// Constellation.
    pub system: Constellation,
    /// BeiDou orbit type (`None` for the other constellations).
    pub beidou: Option<BeiDouOrbit>,
}

impl SisGroup {
    /// The group of `sat` at ECEF position `pos_ecef_m`.
    pub fn of(sat: Sat, pos_ecef_m: [f64; 3]) -> SisGroup {
        SisGroup {
            system: sat.system,
            beidou: (sat.system == Constellation::BeiDou)
                .then(|| BeiDouOrbit::of(sat.prn, pos_ecef_m)),
        }
    }

    fn index(self) -> usize {
        match self.beidou {
            Some(BeiDouOrbit::Igso) => 7,
            Some(BeiDouOrbit::Geo) => 8,
            _ => self.system.index(),
        }
    }

    fn from_index(i: usize) -> SisGroup {
        match i {
            7 => SisGroup {
                system: Constellation::BeiDou,
                beidou: Some(BeiDouOrbit::Igso),
            },
            8 => SisGroup {
                system: Constellation::BeiDou,
                beidou: Some(BeiDouOrbit::Geo),
            },
            _ => {
                let system = Constellation::ALL[i];
                SisGroup {
                    system,
                    beidou: (system == Constellation::BeiDou).then_some(BeiDouOrbit::Meo),
                }
            }
        }
    }

    /// `G`, `E`, `C:MEO`, `C:IGSO`, ...: the names `--sis-sigma` takes.
    pub fn name(self) -> String {
        match self.beidou {
            Some(o) => format!("{}:{}", self.system.letter(), o.name()),
            None => self.system.letter().to_string(),
        }
    }

    /// The table's σ for this group (m).
    pub fn table_sigma_m(self, table: &SisSigma) -> f64 {
        match self.beidou {
            Some(o) => table.beidou(o),
            None => table.get(self.system),
        }
    }
}

/// One used line of sight of an epoch, as the estimator needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VceLine {
    /// The satellite.
    pub sat: Sat,
    /// Satellite position (ECEF, m).
    pub sat_pos_ecef_m: [f64; 3],
    /// Receiver clock group (the solver's).
    pub clock_group: usize,
    /// σ the solver weighted the line with (m).
    pub sigma_m: f64,
    /// The fixed part Σ0 of its variance (m²): σ² less the table's σ_SIS².
    pub fixed_var_m2: f64,
    /// Post-fit residual (m).
    pub residual_m: f64,
}

/// What one satellite contributes over the run.
#[derive(Debug, Clone, Copy)]
struct SatSums {
    group: usize,
    lines: u64,
    /// Σ w_i² v_i².
    wvv: f64,
    /// Σ w_i² Σ_j R_ij² Σ0_j.
    w_fixed: f64,
    /// Σ w_i² Σ_{j∈g} R_ij², per group g.
    w_q: [f64; GROUPS],
    /// Σ r_i (redundancy numbers R_ii).
    redundancy: f64,
}

/// Accumulates the run's epochs and gives the estimate. Memory: one small record per satellite.
#[derive(Debug, Clone)]
pub struct SisEstimator {
    table: SisSigma,
    sats: BTreeMap<Sat, SatSums>,
    epochs: u64,
    epochs_with_exclusion: u64,
}

/// Whether a group has an estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstimateStatus {
    /// Estimated (enough satellites).
    Estimated,
    /// Fewer than [`MIN_SATELLITES`] satellites: the table's value is kept.
    TooFewSatellites,
}

/// The estimate of one group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupEstimate {
    /// The group.
    pub group: SisGroup,
    /// Satellites (the independent units of the uncertainty).
    pub satellites: usize,
    /// Line-epochs used.
    pub lines: u64,
    /// Mean redundancy number r_i = R_ii of its lines.
    pub mean_redundancy: f64,
    /// The table's σ_SIS (m).
    pub table_sigma_m: f64,
    /// Estimated or not.
    pub status: EstimateStatus,
    /// θ = σ_SIS² (m²; may be negative: the residuals are smaller than the fixed part alone).
    pub variance_m2: f64,
    /// Jackknife standard error of θ (m²).
    pub variance_se_m2: f64,
}

impl GroupEstimate {
    /// σ_SIS = sqrt(max(θ, 0)) (m).
    pub fn sigma_m(&self) -> f64 {
        self.variance_m2.max(0.0).sqrt()
    }
    /// Degrees of freedom of the estimate: the Satterthwaite ν = 2 θ² / SE², at most the
    /// satellites less one (a variance from n independent units has no more).
    pub fn dof(&self) -> usize {
        let nu = 2.0 * self.variance_m2.powi(2) / self.variance_se_m2.powi(2);
        let cap = self.satellites.saturating_sub(1);
        if nu.is_finite() {
            (nu.floor() as usize).clamp(1, cap.max(1))
        } else {
            cap.max(1)
        }
    }
    /// The 95 % interval of θ (m²): θ ν / χ²_ν quantiles when θ > 0 (a variance estimate's
    /// scaled chi-square distribution, whose spread grows with θ); else θ ± 1.96 SE.
    pub fn variance_interval_m2(&self) -> (f64, f64) {
        if self.variance_m2 > 0.0 && self.variance_se_m2 > 0.0 {
            let nu = self.dof();
            let t = self.variance_m2 * nu as f64;
            (
                t / chi_square_quantile(1.0 - INTERVAL_OUTSIDE / 2.0, nu),
                t / chi_square_quantile(INTERVAL_OUTSIDE / 2.0, nu),
            )
        } else {
            let d = crate::fault_mode::q_inverse(INTERVAL_OUTSIDE / 2.0) * self.variance_se_m2;
            (self.variance_m2 - d, self.variance_m2 + d)
        }
    }
    /// The 95 % interval of σ_SIS (m): the square roots of [`Self::variance_interval_m2`]'s
    /// ends, clipped at 0.
    pub fn sigma_interval_m(&self) -> (f64, f64) {
        let (lo, hi) = self.variance_interval_m2();
        (lo.max(0.0).sqrt(), hi.max(0.0).sqrt())
    }
}

/// The run's estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct SisEstimate {
    /// Groups that had lines, in group order.
    pub groups: Vec<GroupEstimate>,
    /// Epochs used.
    pub epochs: u64,
    /// Of them, epochs solved after a fault exclusion (the excluded line has no residual).
    pub epochs_with_exclusion: u64,
}

impl SisEstimate {
    /// The table with each estimated group's σ replaced by the upper end of its interval (the
    /// value `solve --estimate-sis apply` weights with); the others keep the table's value.
    pub fn applied(&self, table: &SisSigma) -> SisSigma {
        let mut s = *table;
        for g in self
            .groups
            .iter()
            .filter(|g| g.status == EstimateStatus::Estimated)
        {
            let v = g.sigma_interval_m().1;
            match g.group.beidou {
                Some(o) => s.set_beidou(o, v),
                None => s.set(g.group.system, v),
            }
        }
        s
    }
}

impl SisEstimator {
    /// An estimator for runs weighted with `table`'s σ_SIS.
    pub fn new(table: SisSigma) -> SisEstimator {
        SisEstimator {
            table,
            sats: BTreeMap::new(),
            epochs: 0,
            epochs_with_exclusion: 0,
        }
    }

    /// Adds an engine epoch (propagated weighting): its used lines, their weights and the
    /// solution's residuals. Unsolved epochs add nothing.
    pub fn add_epoch(&mut self, result: &EpochResult) {
        let Some(sol) = &result.solution else {
            return;
        };
        // The used lines' reports come first, in the solver's line order.
        let mut lines = Vec::with_capacity(sol.used.len());
        for (&i, &v) in sol.used.iter().zip(&sol.residuals_m) {
            let Some(r) = result.lines.get(i) else {
                return;
            };
            let Some(sigma_m) = r.sigma_used_m else {
                return;
            };
            let sis = self.table.for_line(r.sat, r.sat_pos_ecef_m);
            lines.push(VceLine {
                sat: r.sat,
                sat_pos_ecef_m: r.sat_pos_ecef_m,
                clock_group: r.sat.system.index(),
                sigma_m,
                fixed_var_m2: (sigma_m * sigma_m - sis * sis).max(0.0),
                residual_m: v,
            });
        }
        if self.add_lines(sol.pos_ecef_m, &lines) && sol.excluded.is_some() {
            self.epochs_with_exclusion += 1;
        }
    }

    /// Adds one epoch's used lines seen from receiver position `rx_ecef_m`; `false` (nothing
    /// added) when the epoch has no redundancy or a value is not finite.
    pub fn add_lines(&mut self, rx_ecef_m: [f64; 3], lines: &[VceLine]) -> bool {
        let Some(r) = residual_operator(rx_ecef_m, lines) else {
            return false;
        };
        let n = lines.len();
        let groups: Vec<usize> = lines
            .iter()
            .map(|l| SisGroup::of(l.sat, l.sat_pos_ecef_m).index())
            .collect();
        for i in 0..n {
            let w = lines[i].sigma_m.powi(-2);
            let w2 = w * w;
            let mut fixed = 0.0;
            let mut q = [0.0; GROUPS];
            for j in 0..n {
                let r2 = r[(i, j)] * r[(i, j)];
                fixed += r2 * lines[j].fixed_var_m2;
                q[groups[j]] += r2;
            }
            let e = self.sats.entry(lines[i].sat).or_insert(SatSums {
                group: groups[i],
                lines: 0,
                wvv: 0.0,
                w_fixed: 0.0,
                w_q: [0.0; GROUPS],
                redundancy: 0.0,
            });
            e.lines += 1;
            e.wvv += w2 * lines[i].residual_m * lines[i].residual_m;
            e.w_fixed += w2 * fixed;
            for (a, b) in e.w_q.iter_mut().zip(q) {
                *a += w2 * b;
            }
            e.redundancy += r[(i, i)];
        }
        self.epochs += 1;
        true
    }

    /// The estimate per group, with its jackknife standard error.
    pub fn estimate(&self) -> SisEstimate {
        let mut count = [0usize; GROUPS];
        let mut lines = [0u64; GROUPS];
        let mut redundancy = [0.0; GROUPS];
        for s in self.sats.values() {
            count[s.group] += 1;
            lines[s.group] += s.lines;
            redundancy[s.group] += s.redundancy;
        }
        let free: Vec<usize> = (0..GROUPS)
            .filter(|&g| count[g] >= MIN_SATELLITES)
            .collect();
        let table_var: Vec<f64> = (0..GROUPS)
            .map(|g| SisGroup::from_index(g).table_sigma_m(&self.table).powi(2))
            .collect();
        let all = self.solve_without(None, &free, &table_var);
        // Delete-one-satellite jackknife.
        let units: Vec<Sat> = self.sats.keys().copied().collect();
        let n_units = units.len();
        let mut jack: Vec<Vec<f64>> = Vec::new();
        for sat in &units {
            if let Some(t) = self.solve_without(Some(*sat), &free, &table_var) {
                jack.push(t);
            }
        }
        let mut groups = Vec::new();
        for g in (0..GROUPS).filter(|&g| count[g] > 0) {
            let group = SisGroup::from_index(g);
            let k = free.iter().position(|&f| f == g);
            let (status, variance_m2, variance_se_m2) = match (k, &all) {
                (Some(k), Some(theta)) if jack.len() == n_units && n_units > 1 => {
                    let mean = jack.iter().map(|t| t[k]).sum::<f64>() / n_units as f64;
                    let ss: f64 = jack.iter().map(|t| (t[k] - mean).powi(2)).sum();
                    let se = ((n_units - 1) as f64 / n_units as f64 * ss).sqrt();
                    (EstimateStatus::Estimated, theta[k], se)
                }
                _ => (EstimateStatus::TooFewSatellites, table_var[g], f64::NAN),
            };
            groups.push(GroupEstimate {
                group,
                satellites: count[g],
                lines: lines[g],
                mean_redundancy: redundancy[g] / lines[g].max(1) as f64,
                table_sigma_m: table_var[g].sqrt(),
                status,
                variance_m2,
                variance_se_m2,
            });
        }
        SisEstimate {
            groups,
            epochs: self.epochs,
            epochs_with_exclusion: self.epochs_with_exclusion,
        }
    }

    /// θ of the `free` groups from the sums of every satellite but `skip` (the other groups at
    /// the table's variance); `None` when the system is singular.
    fn solve_without(
        &self,
        skip: Option<Sat>,
        free: &[usize],
        table_var: &[f64],
    ) -> Option<Vec<f64>> {
        let m = free.len();
        if m == 0 {
            return Some(Vec::new());
        }
        let mut n = DMatrix::<f64>::zeros(m, m);
        let mut d = nalgebra::DVector::<f64>::zeros(m);
        for (sat, s) in &self.sats {
            if Some(*sat) == skip {
                continue;
            }
            let Some(h) = free.iter().position(|&f| f == s.group) else {
                continue;
            };
            let mut rhs = s.wvv - s.w_fixed;
            for (g, (&q, &var)) in s.w_q.iter().zip(table_var).enumerate() {
                match free.iter().position(|&f| f == g) {
                    Some(k) => n[(h, k)] += q,
                    None => rhs -= q * var,
                }
            }
            d[h] += rhs;
        }
        let theta = n.lu().solve(&d)?;
        theta
            .iter()
            .all(|v| v.is_finite())
            .then(|| theta.iter().copied().collect())
    }
}

/// R = I - A (AᵀWA)⁻¹ AᵀW of one epoch (A: direction cosines and one clock column per clock
/// group present); `None` without redundancy or with a singular geometry.
fn residual_operator(rx_ecef_m: [f64; 3], lines: &[VceLine]) -> Option<DMatrix<f64>> {
    let mut cols: Vec<usize> = lines.iter().map(|l| l.clock_group).collect();
    cols.sort_unstable();
    cols.dedup();
    let n = lines.len();
    let m = 3 + cols.len();
    if n <= m {
        return None;
    }
    let mut a = DMatrix::<f64>::zeros(n, m);
    let mut w = vec![0.0; n];
    for (i, l) in lines.iter().enumerate() {
        let d: Vec<f64> = (0..3).map(|k| l.sat_pos_ecef_m[k] - rx_ecef_m[k]).collect();
        let rho = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let ok = [l.sigma_m, l.fixed_var_m2, l.residual_m, rho]
            .iter()
            .all(|v| v.is_finite())
            && l.sigma_m > 0.0
            && rho > 0.0;
        if !ok {
            return None;
        }
        for k in 0..3 {
            a[(i, k)] = -d[k] / rho;
        }
        let c = cols.iter().position(|&g| g == l.clock_group)?;
        a[(i, 3 + c)] = 1.0;
        w[i] = l.sigma_m.powi(-2);
    }
    let mut atw = a.transpose();
    for (j, wj) in w.iter().enumerate() {
        for i in 0..m {
            atw[(i, j)] *= wj;
        }
    }
    let c = (&atw * &a).try_inverse()?;
    let h = &a * c * atw;
    Some(DMatrix::<f64>::identity(n, n) - h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    fn sat(system: Constellation, prn: u8) -> Sat {
        Sat { system, prn }
    }

    /// Satellites on a sky grid 20 200 km up, moving slowly (one position per epoch).
    fn geometry(n: usize, k: usize) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let az = (i as f64 * 2.4 + k as f64 * 1e-3) % std::f64::consts::TAU;
                let el = 0.25 + 1.2 * ((i * 7 % n) as f64 / n as f64);
                let r = 26.0e6;
                let rx = 6.37e6;
                [
                    rx + r * el.sin(),
                    r * el.cos() * az.sin(),
                    r * el.cos() * az.cos(),
                ]
            })
            .collect()
    }

    /// Residuals of a weighted least-squares fit of e (the true errors) for a static receiver:
    /// v = R e, with R from the same operator.
    fn epoch_lines(
        sats: &[Sat],
        pos: &[[f64; 3]],
        sigma_fixed: f64,
        sis: &[f64],
        table_sis: f64,
        noise: &mut ChaCha8Rng,
    ) -> Vec<VceLine> {
        let rx = [6.37e6, 0.0, 0.0];
        let mut lines: Vec<VceLine> = sats
            .iter()
            .zip(pos)
            .map(|(s, p)| VceLine {
                sat: *s,
                sat_pos_ecef_m: *p,
                clock_group: s.system.index(),
                sigma_m: (sigma_fixed * sigma_fixed + table_sis * table_sis).sqrt(),
                fixed_var_m2: sigma_fixed * sigma_fixed,
                residual_m: 0.0,
            })
            .collect();
        let r = residual_operator(rx, &lines).expect("redundant");
        let e: Vec<f64> = (0..lines.len())
            .map(|i| {
                let n: f64 = StandardNormal.sample(noise);
                sigma_fixed * n + sis[i]
            })
            .collect();
        for i in 0..lines.len() {
            lines[i].residual_m = (0..lines.len()).map(|j| r[(i, j)] * e[j]).sum();
        }
        lines
    }

    #[test]
    fn residual_operator_annihilates_the_design_and_its_trace_is_the_redundancy() {
        let sats: Vec<Sat> = (1..=9).map(|p| sat(Constellation::Gps, p)).collect();
        let pos = geometry(9, 0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let lines = epoch_lines(&sats, &pos, 0.5, &[0.0; 9], 0.5, &mut rng);
        let r = residual_operator([6.37e6, 0.0, 0.0], &lines).expect("redundant");
        let trace: f64 = (0..9).map(|i| r[(i, i)]).sum();
        // n - m = 9 - 4 redundant observations.
        assert!((trace - 5.0).abs() < 1e-9, "{trace}");
        // R applied to a constant (a clock) is zero.
        for i in 0..9 {
            let s: f64 = (0..9).map(|j| r[(i, j)]).sum();
            assert!(s.abs() < 1e-9);
        }
    }

    /// Monte Carlo: a constant SIS error per satellite of known σ, fixed noise of known σ; the
    /// estimate recovers σ_SIS² within its jackknife uncertainty in most seeds and is unbiased
    /// over the seeds.
    #[test]
    fn recovers_a_known_sis_variance_within_its_uncertainty() {
        let true_sis = 0.8;
        let (mut inside, mut sum, seeds) = (0, 0.0, 60);
        for seed in 0..seeds {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let n_sats = 24;
            let all: Vec<Sat> = (1..=n_sats as u8)
                .map(|p| sat(Constellation::Gps, p))
                .collect();
            let bias: Vec<f64> = (0..n_sats)
                .map(|_| {
                    let n: f64 = StandardNormal.sample(&mut rng);
                    true_sis * n
                })
                .collect();
            let mut est = SisEstimator::new(SisSigma::new([0.3; 7]));
            // 40 epochs, 10 satellites in view at a time, the set moving through all 24.
            for k in 0..40 {
                let idx: Vec<usize> = (0..10).map(|i| (k / 4 + i * 2) % n_sats).collect();
                let sats: Vec<Sat> = idx.iter().map(|&i| all[i]).collect();
                let sis: Vec<f64> = idx.iter().map(|&i| bias[i]).collect();
                let pos = geometry(10, k);
                let lines = epoch_lines(&sats, &pos, 0.4, &sis, 0.3, &mut rng);
                assert!(est.add_lines([6.37e6, 0.0, 0.0], &lines));
            }
            let e = est.estimate();
            let g = e.groups[0];
            assert_eq!(g.status, EstimateStatus::Estimated);
            assert!(g.variance_se_m2 > 0.0);
            let (lo, hi) = g.variance_interval_m2();
            if (lo..=hi).contains(&(true_sis * true_sis)) {
                inside += 1;
            }
            sum += g.variance_m2;
        }
        let mean = sum / seeds as f64;
        assert!(inside as f64 >= 0.85 * seeds as f64, "{inside} of {seeds}");
        assert!((mean - 0.64).abs() < 0.08, "mean θ {mean}");
    }

    #[test]
    fn no_sis_error_gives_an_estimate_near_zero_and_few_satellites_are_not_estimated() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let gps: Vec<Sat> = (1..=10).map(|p| sat(Constellation::Gps, p)).collect();
        let gal: Vec<Sat> = (1..=5).map(|p| sat(Constellation::Galileo, p)).collect();
        let mut est = SisEstimator::new(SisSigma::new([0.5; 7]));
        for k in 0..200 {
            let sats: Vec<Sat> = gps.iter().chain(&gal).copied().collect();
            let pos = geometry(sats.len(), k);
            let lines = epoch_lines(&sats, &pos, 0.3, &[0.0; 15], 0.5, &mut rng);
            est.add_lines([6.37e6, 0.0, 0.0], &lines);
        }
        let e = est.estimate();
        let g = e
            .groups
            .iter()
            .find(|g| g.group.system == Constellation::Gps)
            .expect("G");
        assert_eq!(g.status, EstimateStatus::Estimated);
        assert!(g.variance_m2.abs() < 3.0 * g.variance_se_m2 + 0.01, "{g:?}");
        let e5 = e
            .groups
            .iter()
            .find(|g| g.group.system == Constellation::Galileo)
            .expect("E");
        assert_eq!(e5.status, EstimateStatus::TooFewSatellites);
        assert_eq!(e5.satellites, 5);
        // The applied table keeps Galileo's value and takes GPS's upper bound.
        let applied = e.applied(&SisSigma::new([0.5; 7]));
        assert_eq!(applied.get(Constellation::Galileo), 0.5);
        assert!((applied.get(Constellation::Gps) - g.sigma_interval_m().1).abs() < 1e-12);
    }
}
