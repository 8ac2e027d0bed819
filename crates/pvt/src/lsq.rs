//! Iterated weighted least squares on smoothed ranges, protection levels (ALGORITHM.md §5) and
//! residual-based fault detection and exclusion.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::constants::{C_M_PER_S, OMEGA_E_GPS_RAD_PER_S};
use crate::corrections::earth_rotation;
use crate::fault_mode::{fault_mode_levels, FaultModeConfig, FaultModeLevels, FaultModeUse};
use crate::geodesy::{ecef_to_geodetic, enu_rotation, Geodetic};

/// Iterations stop when the position update is smaller than this (m).
pub const CONVERGED_M: f64 = 1e-4;
/// At most this many Gauss-Newton iterations per solve.
pub const MAX_ITERATIONS: usize = 12;

/// One line of sight prepared for the solver: everything that does not depend on the receiver
/// position is already applied to `range_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Index of the receiver clock this range shares (one per constellation).
    pub clock_group: usize,
    /// Satellite position at transmit time, in the ECEF frame of the transmit time (m).
    pub sat_pos_ecef_m: [f64; 3],
    /// Pseudorange corrected for the satellite clock (with relativity) and group delays (m).
    pub range_m: f64,
    /// σ of the range error used for its weight (m); must be finite and > 0.
    pub sigma_m: f64,
}

/// Position-dependent delays (troposphere, single-frequency ionosphere), evaluated at each
/// iteration's receiver position.
pub trait Delays {
    /// Delay (m) to add to the geometric range of line `index` seen from `rx`.
    fn delay_m(&self, index: usize, rx: &Geodetic, elevation_rad: f64, azimuth_rad: f64) -> f64;

    /// Whether `delay_m` of line `index` depends on its azimuth (when not, the solver passes
    /// 0 and saves an `atan2` per line and iteration).
    fn uses_azimuth(&self, _index: usize) -> bool {
        true
    }
}

/// No position-dependent delays.
pub struct NoDelays;

impl Delays for NoDelays {
    fn delay_m(&self, _: usize, _: &Geodetic, _: f64, _: f64) -> f64 {
        0.0
    }

    fn uses_azimuth(&self, _: usize) -> bool {
        false
    }
}

/// Settings of the solver and its integrity outputs. `#[non_exhaustive]`: start from
/// `SolverConfig::default()` and assign the fields to change.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SolverConfig {
    /// Horizontal protection-level factor (6.0 precision approach, 6.18 en route).
    pub k_h: f64,
    /// Vertical protection-level factor (5.33).
    pub k_v: f64,
    /// False-alarm probability of the chi-square residual test; `None` turns detection off.
    pub p_false_alarm: Option<f64>,
    /// Try to exclude one faulty line of sight when the test fails.
    pub exclude: bool,
    /// When to compute the fault-mode protection levels (solution separation,
    /// docs/algorithms/fault-mode-pl.md).
    pub fault_mode: FaultModeUse,
    /// Their integrity allocation and prior fault probabilities.
    pub fault_model: FaultModeConfig,
}

impl Default for SolverConfig {
    /// K_H = 6.0, K_V = 5.33, P_FA = 1e-5, exclusion of one faulty line on, fault-mode
    /// protection levels after an exclusion with the default allocation.
    fn default() -> Self {
        SolverConfig {
            k_h: 6.0,
            k_v: 5.33,
            p_false_alarm: Some(1e-5),
            exclude: true,
            fault_mode: FaultModeUse::AfterExclusion,
            fault_model: FaultModeConfig::default(),
        }
    }
}

/// Why an epoch has no solution: the crate's one error type, [`crate::Error`] (the
/// solver's variants: `TooFewSatellites`, `SingularGeometry`, `NotConverged`, `InvalidInput`,
/// `FaultModeUnmonitorable`, `FaultNotExcluded`).
pub type SolveError = crate::Error;

/// Result of the residual (chi-square) consistency test.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FaultTest {
    /// Weighted sum of squared residuals (dimensionless).
    pub statistic: f64,
    /// Threshold at the configured false-alarm probability; `None` with no redundancy.
    pub threshold: Option<f64>,
    /// Degrees of freedom (lines - unknowns).
    pub dof: usize,
}

/// A position solution.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Solution {
    /// Receiver position (ECEF, m).
    pub pos_ecef_m: [f64; 3],
    /// Geodetic position (WGS-84).
    pub geodetic: Geodetic,
    /// Receiver clock per clock group (m); `None` for groups without a line of sight.
    pub clocks_m: Vec<Option<f64>>,
    /// Lines used (indices into the input), after any exclusion.
    pub used: Vec<usize>,
    /// Post-fit residual per used line (m), same order as `used`.
    pub residuals_m: Vec<f64>,
    /// The line excluded by fault detection, if any.
    pub excluded: Option<usize>,
    /// Formal (weighted) covariance of the east, north, up errors (m²).
    pub cov_enu_m2: [[f64; 3]; 3],
    /// Geometric dilution of precision (unweighted).
    pub gdop: f64,
    /// Position DOP (unweighted).
    pub pdop: f64,
    /// Horizontal DOP (unweighted).
    pub hdop: f64,
    /// Vertical DOP (unweighted).
    pub vdop: f64,
    /// Horizontal protection level (m).
    pub hpl_m: f64,
    /// Vertical protection level (m).
    pub vpl_m: f64,
    /// The residual test of the final solution.
    pub test: FaultTest,
    /// Fault-mode levels (solution separation) when computed: then `hpl_m` and `vpl_m` are
    /// the larger of the fault-free and the fault-mode levels.
    pub fault_mode: Option<FaultModeLevels>,
    /// Iterations of the final solve.
    pub iterations: usize,
}

impl Solution {
    /// Formal σ of the east, north and up errors (m).
    pub fn sigma_enu_m(&self) -> [f64; 3] {
        [
            self.cov_enu_m2[0][0].sqrt(),
            self.cov_enu_m2[1][1].sqrt(),
            self.cov_enu_m2[2][2].sqrt(),
        ]
    }
}

/// Horizontal and vertical protection levels from an ENU covariance (ALGORITHM.md §5).
pub fn protection_levels(cov_enu_m2: &[[f64; 3]; 3], k_h: f64, k_v: f64) -> (f64, f64) {
    let d_major = error_ellipse(cov_enu_m2).semi_major_m;
    (k_h * d_major, k_v * cov_enu_m2[2][2].max(0.0).sqrt())
}

/// The horizontal error ellipse of an ENU covariance (1 σ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorEllipse {
    /// σ along the semi-major axis (m): `d_major` of the protection levels.
    pub semi_major_m: f64,
    /// σ along the semi-minor axis (m).
    pub semi_minor_m: f64,
    /// Direction of the major axis, from true north clockwise (deg, in [0, 180)).
    pub orientation_deg: f64,
}

/// The horizontal error ellipse of the east/north block of an ENU covariance (m²): the
/// eigenvalues `(σe² + σn²)/2 ± √(((σe² − σn²)/2)² + σen²)` and the major axis at
/// θ = ½·atan2(2σen, σe² − σn²) from east counter-clockwise, 90° − θ from north clockwise.
pub fn error_ellipse(cov_enu_m2: &[[f64; 3]; 3]) -> ErrorEllipse {
    let (de2, dn2, den) = (cov_enu_m2[0][0], cov_enu_m2[1][1], cov_enu_m2[0][1]);
    let mean = (de2 + dn2) / 2.0;
    let d = (((de2 - dn2) / 2.0).powi(2) + den * den).sqrt();
    let theta = 0.5 * (2.0 * den).atan2(de2 - dn2);
    ErrorEllipse {
        semi_major_m: (mean + d).max(0.0).sqrt(),
        semi_minor_m: (mean - d).max(0.0).sqrt(),
        orientation_deg: (90.0 - theta.to_degrees()).rem_euclid(180.0),
    }
}

/// Solves one epoch: iterated weighted least squares from `prior_ecef_m` (Earth centre if
/// `None`), then the residual test and, when it fails, exclusion of the one line whose removal
/// passes with the smallest statistic.
///
/// The covariance (and so the protection levels) is `(HᵀWH)⁻¹` with W = diag(1/σ²) of the
/// lines; with `model_sigmas_m` (one per line) the weights stay as given and the covariance is
/// the sandwich `A Σ Aᵀ`, A = (HᵀWH)⁻¹HᵀW, Σ = diag(model σ²): the honest covariance of a
/// solution whose weights are not the error model (equal weighting).
pub fn solve(
    lines: &[Line],
    n_groups: usize,
    delays: &dyn Delays,
    prior_ecef_m: Option<[f64; 3]>,
    config: &SolverConfig,
    model_sigmas_m: Option<&[f64]>,
) -> Result<Solution, SolveError> {
    if let Some(m) = model_sigmas_m {
        if m.len() != lines.len() {
            return Err(SolveError::InvalidInput {
                index: m.len().min(lines.len()),
                what: "one model sigma per line",
            });
        }
        if let Some(index) = m.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(SolveError::InvalidInput {
                index,
                what: "model sigma must be finite and > 0",
            });
        }
    }
    for (index, l) in lines.iter().enumerate() {
        if !(l.sigma_m.is_finite() && l.sigma_m > 0.0) {
            return Err(SolveError::InvalidInput {
                index,
                what: "sigma must be finite and > 0",
            });
        }
        if !l.range_m.is_finite() || l.sat_pos_ecef_m.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::InvalidInput {
                index,
                what: "range or position not finite",
            });
        }
        if l.clock_group >= n_groups {
            return Err(SolveError::InvalidInput {
                index,
                what: "clock group out of range",
            });
        }
    }
    let all: Vec<usize> = (0..lines.len()).collect();
    let always = config.fault_mode == FaultModeUse::Always;
    let first = solve_subset(
        lines,
        &all,
        n_groups,
        delays,
        prior_ecef_m,
        config,
        model_sigmas_m,
        always,
    )?;
    if config.p_false_alarm.is_none() {
        return Ok(first);
    }
    let Some(threshold) = first.test.threshold else {
        return Ok(first);
    };
    let separated = first.fault_mode.is_some_and(|f| f.detected);
    if first.test.statistic <= threshold && !separated {
        return Ok(first);
    }
    let fail = SolveError::FaultNotExcluded {
        statistic: first.test.statistic,
        threshold,
    };
    if !config.exclude {
        return Err(fail);
    }
    let mut best: Option<Solution> = None;
    for skip in 0..lines.len() {
        let subset: Vec<usize> = all.iter().copied().filter(|&i| i != skip).collect();
        let Ok(mut s) = solve_subset(
            lines,
            &subset,
            n_groups,
            delays,
            Some(first.pos_ecef_m),
            config,
            model_sigmas_m,
            config.fault_mode != FaultModeUse::Off,
        ) else {
            continue;
        };
        let passes = match s.test.threshold {
            Some(t) => s.test.statistic <= t,
            None => false,
        } && !s.fault_mode.is_some_and(|f| f.detected);
        if passes
            && best
                .as_ref()
                .map_or(true, |b| s.test.statistic < b.test.statistic)
        {
            s.excluded = Some(skip);
            best = Some(s);
        }
    }
    best.ok_or(fail)
}

#[allow(clippy::too_many_arguments)]
fn solve_subset(
    lines: &[Line],
    subset: &[usize],
    n_groups: usize,
    delays: &dyn Delays,
    prior_ecef_m: Option<[f64; 3]>,
    config: &SolverConfig,
    model_sigmas_m: Option<&[f64]>,
    with_fault_mode: bool,
) -> Result<Solution, SolveError> {
    // Unknowns: x, y, z, then one clock per group that has a line.
    let mut group_col: Vec<Option<usize>> = vec![None; n_groups];
    let mut n_clk = 0;
    for &i in subset {
        let g = lines[i].clock_group;
        if group_col[g].is_none() {
            group_col[g] = Some(3 + n_clk);
            n_clk += 1;
        }
    }
    let m = 3 + n_clk;
    let n = subset.len();
    if n < m {
        return Err(SolveError::TooFewSatellites { n, unknowns: m });
    }
    let mut x = DVector::<f64>::zeros(m);
    if let Some(p) = prior_ecef_m {
        x[0] = p[0];
        x[1] = p[1];
        x[2] = p[2];
    }
    let mut h = DMatrix::<f64>::zeros(n, m);
    let mut r = DVector::<f64>::zeros(n);
    let w = DVector::<f64>::from_iterator(n, subset.iter().map(|&i| lines[i].sigma_m.powi(-2)));
    let mut iterations = 0;
    let mut converged = false;
    let mut geodetic;
    let mut normal = vec![0.0; m * m];
    let mut rhs = vec![0.0; m];
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let rx = Vector3::new(x[0], x[1], x[2]);
        geodetic = ecef_to_geodetic([x[0], x[1], x[2]]);
        let rot = rotation(&geodetic);
        let near_surface = rx.norm() > 6.0e6;
        h.fill(0.0);
        for (row, &i) in subset.iter().enumerate() {
            let l = &lines[i];
            let sat = sagnac(l.sat_pos_ecef_m, rx);
            let los = sat - rx;
            let rho = los.norm();
            let e = los / rho;
            let (el, az) = if near_surface {
                let enu = rot * e;
                let az = if delays.uses_azimuth(i) {
                    enu[0].atan2(enu[1])
                } else {
                    0.0
                };
                (enu[2].clamp(-1.0, 1.0).asin(), az)
            } else {
                (std::f64::consts::FRAC_PI_2, 0.0)
            };
            let delay = if near_surface {
                delays.delay_m(i, &geodetic, el, az)
            } else {
                0.0
            };
            let col = group_col[l.clock_group].unwrap_or(3);
            let predicted = rho + x[col] + delay;
            r[row] = l.range_m - predicted;
            h[(row, 0)] = -e[0];
            h[(row, 1)] = -e[1];
            h[(row, 2)] = -e[2];
            h[(row, col)] = 1.0;
        }
        // HᵀWH and HᵀWr from the rows' four non-zeros (three direction cosines and the
        // clock), solved by Cholesky in buffers kept across iterations.
        normal.fill(0.0);
        rhs.fill(0.0);
        for (row, &i) in subset.iter().enumerate() {
            let col = group_col[lines[i].clock_group].unwrap_or(3);
            let nz = [
                (0, h[(row, 0)]),
                (1, h[(row, 1)]),
                (2, h[(row, 2)]),
                (col, 1.0),
            ];
            for &(a, ha) in &nz {
                rhs[a] += w[row] * ha * r[row];
                for &(b, hb) in &nz {
                    normal[a * m + b] += w[row] * ha * hb;
                }
            }
        }
        if !cholesky_solve(&mut normal, &mut rhs, m) {
            return Err(SolveError::SingularGeometry);
        }
        let dx = DVector::from_column_slice(&rhs);
        if !dx.iter().all(|v| v.is_finite()) {
            return Err(SolveError::SingularGeometry);
        }
        x += &dx;
        let step = (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt();
        if step < CONVERGED_M {
            converged = true;
            // Residuals at the updated state (linear model): r - H dx.
            r -= &h * &dx;
            break;
        }
    }
    if !converged {
        return Err(SolveError::NotConverged);
    }
    geodetic = ecef_to_geodetic([x[0], x[1], x[2]]);
    let rot = rotation(&geodetic);
    // Covariance in ENU: rotate the position block of (HᵀWH)⁻¹.
    let ht_w = weighted_transpose(&h, &w);
    let Some(mut cov) = (&ht_w * &h).try_inverse() else {
        return Err(SolveError::SingularGeometry);
    };
    if let Some(model) = model_sigmas_m {
        let a = &cov * &ht_w;
        let mut a_sigma = a.clone();
        for (col, &i) in subset.iter().enumerate() {
            let var = model[i] * model[i];
            for row in 0..a_sigma.nrows() {
                a_sigma[(row, col)] *= var;
            }
        }
        cov = &a_sigma * a.transpose();
    }
    let cov_xyz = Matrix3::from_fn(|i, j| cov[(i, j)]);
    let cov_enu = rot * cov_xyz * rot.transpose();
    let cov_enu_m2 = [
        [cov_enu[(0, 0)], cov_enu[(0, 1)], cov_enu[(0, 2)]],
        [cov_enu[(1, 0)], cov_enu[(1, 1)], cov_enu[(1, 2)]],
        [cov_enu[(2, 0)], cov_enu[(2, 1)], cov_enu[(2, 2)]],
    ];
    // DOPs: unweighted.
    let Some(q) = (h.transpose() * &h).try_inverse() else {
        return Err(SolveError::SingularGeometry);
    };
    let q_xyz = Matrix3::from_fn(|i, j| q[(i, j)]);
    let q_enu = rot * q_xyz * rot.transpose();
    let trace_all: f64 = (0..m).map(|i| q[(i, i)]).sum();
    let gdop = trace_all.max(0.0).sqrt();
    let pdop = q_xyz.trace().max(0.0).sqrt();
    let hdop = (q_enu[(0, 0)] + q_enu[(1, 1)]).max(0.0).sqrt();
    let vdop = q_enu[(2, 2)].max(0.0).sqrt();
    let (mut hpl_m, mut vpl_m) = protection_levels(&cov_enu_m2, config.k_h, config.k_v);
    let fault_mode = if with_fault_mode {
        let var_m2: Vec<f64> = subset
            .iter()
            .map(|&i| match model_sigmas_m {
                Some(model) => model[i] * model[i],
                None => lines[i].sigma_m * lines[i].sigma_m,
            })
            .collect();
        let groups: Vec<usize> = subset.iter().map(|&i| lines[i].clock_group).collect();
        let levels = fault_mode_levels(
            &h,
            &w,
            &var_m2,
            &r,
            &rot,
            &groups,
            subset,
            &config.fault_model,
        )
        .map_err(|index| SolveError::FaultModeUnmonitorable { index })?;
        hpl_m = hpl_m.max(levels.hpl_m);
        vpl_m = vpl_m.max(levels.vpl_m);
        Some(levels)
    } else {
        None
    };
    let statistic: f64 = r.iter().zip(w.iter()).map(|(ri, wi)| ri * ri * wi).sum();
    let dof = n - m;
    let threshold = match (config.p_false_alarm, dof) {
        (Some(pfa), d) if d > 0 => Some(cached_threshold(pfa, d)),
        _ => None,
    };
    let clocks_m = group_col.iter().map(|c| c.map(|col| x[col])).collect();
    Ok(Solution {
        pos_ecef_m: [x[0], x[1], x[2]],
        geodetic,
        clocks_m,
        used: subset.to_vec(),
        residuals_m: r.iter().copied().collect(),
        excluded: None,
        cov_enu_m2,
        gdop,
        pdop,
        hdop,
        vdop,
        hpl_m,
        vpl_m,
        test: FaultTest {
            statistic,
            threshold,
            dof,
        },
        iterations,
        fault_mode,
    })
}

/// Solves `a x = b` in place (`b` becomes `x`) for a symmetric positive-definite `m × m`
/// matrix `a` stored by rows (overwritten by its Cholesky factor); `false` when `a` is not
/// positive definite (a singular geometry).
fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut v = a[i * m + j];
            for k in 0..j {
                v -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = v / d;
        }
    }
    // L y = b, then Lᵀ x = y.
    for i in 0..m {
        let mut v = b[i];
        for k in 0..i {
            v -= a[i * m + k] * b[k];
        }
        b[i] = v / a[i * m + i];
    }
    for i in (0..m).rev() {
        let mut v = b[i];
        for k in i + 1..m {
            v -= a[k * m + i] * b[k];
        }
        b[i] = v / a[i * m + i];
    }
    true
}

fn weighted_transpose(h: &DMatrix<f64>, w: &DVector<f64>) -> DMatrix<f64> {
    let mut ht = h.transpose();
    for (j, wj) in w.iter().enumerate() {
        for i in 0..ht.nrows() {
            ht[(i, j)] *= wj;
        }
    }
    ht
}

/// The Sagnac correction of the solver's range model, its one home: the satellite position at
/// transmit time `sat_ecef_m` (ECEF of the transmit time) rotated by Ω̇e τ about Z into the
/// frame of reception at `receiver_ecef_m`, τ = |sat - receiver| / c the flight time of the
/// unrotated distance (one step; [`crate::corrections::corrected_range_m`] iterates τ on the
/// rotated distance). The range the solver models is then |rotated - receiver|.
pub fn sagnac_rotated_m(sat_ecef_m: [f64; 3], receiver_ecef_m: [f64; 3]) -> [f64; 3] {
    let tau_s = crate::orbit::distance_m(sat_ecef_m, receiver_ecef_m) / C_M_PER_S;
    earth_rotation(sat_ecef_m, tau_s, OMEGA_E_GPS_RAD_PER_S)
}

/// [`sagnac_rotated_m`] on the solver's vectors.
pub(crate) fn sagnac(sat: [f64; 3], rx: Vector3<f64>) -> Vector3<f64> {
    let r = sagnac_rotated_m(sat, [rx[0], rx[1], rx[2]]);
    Vector3::new(r[0], r[1], r[2])
}

fn rotation(g: &Geodetic) -> Matrix3<f64> {
    let r = enu_rotation(g.lat_rad, g.lon_rad);
    Matrix3::from_fn(|i, j| r[i][j])
}

/// ln Γ(x) for x > 0 (Lanczos approximation, g = 7, 9 terms; ≈ 1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma P(a, x).
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        // Series.
        let mut sum = 1.0 / a;
        let mut del = sum;
        let mut ap = a;
        for _ in 0..500 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() - x + a * x.ln() - gln).exp()
    } else {
        // Continued fraction (modified Lentz) for Q, then P = 1 - Q.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut hh = d;
        for i in 1..500 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            hh *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        1.0 - (-x + a * x.ln() - gln).exp() * hh
    }
}

/// The chi-square threshold at false-alarm probability `pfa` for `dof`, memoised per thread
/// (every epoch asks for the same few values).
fn cached_threshold(pfa: f64, dof: usize) -> f64 {
    use std::cell::RefCell;
    use std::collections::HashMap;
    thread_local! {
        static CACHE: RefCell<HashMap<(u64, usize), f64>> = RefCell::new(HashMap::new());
    }
    CACHE.with(|c| {
        *c.borrow_mut()
            .entry((pfa.to_bits(), dof))
            .or_insert_with(|| chi_square_quantile(1.0 - pfa, dof))
    })
}

/// The `p`-quantile of the chi-square distribution with `dof` degrees of freedom (bisection on
/// the regularised incomplete gamma function; 1e-10 relative).
pub fn chi_square_quantile(p: f64, dof: usize) -> f64 {
    let k = dof as f64 / 2.0;
    let cdf = |x: f64| gamma_p(k, x / 2.0);
    let (mut lo, mut hi) = (0.0, dof as f64 + 10.0);
    while cdf(hi) < p {
        hi *= 2.0;
        if hi > 1e7 {
            break;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-10 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Sagnac rotation by hand: a satellite 20 000 km straight above the equator point on
    /// the X axis (x = 6 378 137 m) turns, over τ = 20 000 km / c = 66.7 ms, by Ω̇e τ = 4.86 µrad
    /// towards -y: 26 378 137 m × 4.86 µrad ≈ 128.3 m, z untouched.
    #[test]
    fn sagnac_rotation_by_hand() {
        let rx = [6_378_137.0, 0.0, 0.0];
        let sat = [26_378_137.0, 0.0, 0.0];
        let r = sagnac_rotated_m(sat, rx);
        let angle = OMEGA_E_GPS_RAD_PER_S * 20_000_000.0 / C_M_PER_S;
        assert!((r[1] + sat[0] * angle.sin()).abs() < 1e-9, "{r:?}");
        assert!((r[0] - sat[0] * angle.cos()).abs() < 1e-9);
        assert!((r[1] + 128.3).abs() < 0.05);
        assert_eq!(r[2], 0.0);
    }
    use crate::geodesy::geodetic_to_ecef;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Tolerance on positions recovered from noiseless ranges (m).
    const EXACT_M: f64 = 1e-6;

    /// A receiver near Toulouse and satellites at GPS-like distances spread over the sky.
    fn scene(n: usize, groups: usize) -> ([f64; 3], Vec<Line>) {
        let rx = geodetic_to_ecef(Geodetic {
            lat_rad: 43.56f64.to_radians(),
            lon_rad: 1.48f64.to_radians(),
            height_m: 200.0,
        });
        let g = ecef_to_geodetic(rx);
        let rot = rotation(&g);
        let mut lines = Vec::new();
        for i in 0..n {
            let az = (i as f64) * 2.4;
            let el = (15.0 + 70.0 * ((i * 7 % n) as f64 / n as f64)).to_radians();
            let enu = Vector3::new(el.cos() * az.sin(), el.cos() * az.cos(), el.sin());
            let dir = rot.transpose() * enu;
            // Satellite ~20 200 km above: solve |rx + s·dir| = 26 560 km.
            let p = Vector3::new(rx[0], rx[1], rx[2]);
            let b = p.dot(&dir);
            let s = -b + (b * b - p.norm_squared() + 26_560e3f64.powi(2)).sqrt();
            let sat_now = p + s * dir;
            // Undo the Sagnac rotation so that the solver's rotation lands on sat_now.
            // The solver takes the flight time from |sat_tx - rx|: iterate to that fixed point.
            let mut sat_tx = [sat_now[0], sat_now[1], sat_now[2]];
            for _ in 0..5 {
                let d = Vector3::new(sat_tx[0], sat_tx[1], sat_tx[2]) - p;
                let a = -OMEGA_E_GPS_RAD_PER_S * d.norm() / C_M_PER_S;
                let (sa, ca) = a.sin_cos();
                sat_tx = [
                    ca * sat_now[0] + sa * sat_now[1],
                    -sa * sat_now[0] + ca * sat_now[1],
                    sat_now[2],
                ];
            }
            let group = i % groups;
            let clock = 1000.0 * (group as f64 + 1.0);
            lines.push(Line {
                clock_group: group,
                sat_pos_ecef_m: sat_tx,
                range_m: s + clock,
                sigma_m: 1.0,
            });
        }
        (rx, lines)
    }

    fn enu_error(s: &Solution, rx: [f64; 3]) -> [f64; 3] {
        let rot = rotation(&ecef_to_geodetic(rx));
        let d = Vector3::new(
            s.pos_ecef_m[0] - rx[0],
            s.pos_ecef_m[1] - rx[1],
            s.pos_ecef_m[2] - rx[2],
        );
        let e = rot * d;
        [e[0], e[1], e[2]]
    }

    #[test]
    fn fault_mode_levels_bound_every_undetected_bias_brute_force() {
        // Noise-free ranges with a bias b on one line, b swept from 0 to 60 m in 5 cm steps:
        // whenever the epoch is solved without a detection, the position error is within the
        // fault-mode levels (the worst undetected bias is the one just below detection).
        let (rx, clean) = scene(9, 2);
        let mut config = SolverConfig::default();
        config.fault_mode = FaultModeUse::Always;
        config.exclude = false;
        for faulty in 0..clean.len() {
            let mut worst_v: f64 = 0.0;
            let mut detected_at = None;
            for step in 0..=1200 {
                let b = 0.05 * step as f64;
                let mut lines = clean.clone();
                lines[faulty].range_m += b;
                match solve(&lines, 2, &NoDelays, None, &config, None) {
                    Ok(s) => {
                        let f = s.fault_mode.expect("fault mode asked for");
                        assert!(!f.detected && s.excluded.is_none());
                        let e = enu_error(&s, rx);
                        let h = (e[0] * e[0] + e[1] * e[1]).sqrt();
                        assert!(
                            h <= s.hpl_m && e[2].abs() <= s.vpl_m,
                            "line {faulty} b {b}: {e:?} {s:?}"
                        );
                        assert!(s.hpl_m >= f.hpl_m && s.vpl_m >= f.vpl_m);
                        worst_v = worst_v.max(e[2].abs() / s.vpl_m);
                    }
                    Err(SolveError::FaultNotExcluded { .. }) => {
                        detected_at.get_or_insert(b);
                    }
                    Err(e) => panic!("line {faulty} b {b}: {e}"),
                }
            }
            // A large bias is detected: the test is not vacuous.
            assert!(detected_at.is_some(), "line {faulty}: 60 m never detected");
            assert!(worst_v > 0.0);
        }
    }

    #[test]
    fn fault_mode_levels_exceed_the_fault_free_ones_and_name_a_mode() {
        let (_, lines) = scene(10, 2);
        let mut config = SolverConfig::default();
        let ff = solve(&lines, 2, &NoDelays, None, &config, None).expect("solvable");
        assert!(
            ff.fault_mode.is_none(),
            "off without an exclusion by default"
        );
        config.fault_mode = FaultModeUse::Always;
        let fm = solve(&lines, 2, &NoDelays, None, &config, None).expect("solvable");
        let f = fm.fault_mode.expect("computed");
        assert!(
            f.hpl_m > ff.hpl_m && f.vpl_m > ff.vpl_m,
            "{f:?} vs {} {}",
            ff.hpl_m,
            ff.vpl_m
        );
        assert!(f.vpl_mode.is_some());
        assert!(f.max_test_ratio < 1e-6, "noise-free: no separation");
        // Five lines for five unknowns: no subset can be solved, no fault can be bounded.
        let few = &lines[..5];
        assert!(matches!(
            solve(few, 2, &NoDelays, None, &config, None),
            Err(SolveError::FaultModeUnmonitorable { .. })
        ));
    }

    #[test]
    fn fault_mode_monte_carlo_no_misleading_epoch_with_noise_and_faults() {
        // 4000 trials of unit white noise plus a bias of 0-15 m on each line in turn: the solutions
        // that pass both tests are within the fault-mode levels.
        let (rx, clean) = scene(10, 2);
        let mut config = SolverConfig::default();
        config.fault_mode = FaultModeUse::Always;
        config.exclude = false;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20);
        let noise = Normal::new(0.0, 1.0).expect("normal");
        let (mut solved, mut misleading, mut detected) = (0, 0, 0);
        for trial in 0..4000 {
            let mut lines = clean.clone();
            for l in &mut lines {
                l.range_m += noise.sample(&mut rng);
            }
            let faulty = trial % lines.len();
            lines[faulty].range_m += 15.0 * trial as f64 / 4000.0;
            match solve(&lines, 2, &NoDelays, None, &config, None) {
                Ok(s) => {
                    solved += 1;
                    let e = enu_error(&s, rx);
                    if (e[0] * e[0] + e[1] * e[1]).sqrt() > s.hpl_m || e[2].abs() > s.vpl_m {
                        misleading += 1;
                    }
                }
                Err(SolveError::FaultNotExcluded { .. }) => detected += 1,
                Err(e) => panic!("{e}"),
            }
        }
        assert_eq!(misleading, 0, "{solved} solved, {detected} detected");
        assert!(
            solved > 1000 && detected > 1000,
            "{solved} solved, {detected} detected"
        );
    }

    #[test]
    fn recovers_position_and_clocks_from_exact_ranges() {
        let (rx, lines) = scene(12, 2);
        let s =
            solve(&lines, 2, &NoDelays, None, &SolverConfig::default(), None).expect("solvable");
        for k in 0..3 {
            assert!(
                (s.pos_ecef_m[k] - rx[k]).abs() < EXACT_M,
                "axis {k}: {}",
                s.pos_ecef_m[k] - rx[k]
            );
        }
        assert!((s.clocks_m[0].expect("group 0") - 1000.0).abs() < EXACT_M);
        assert!((s.clocks_m[1].expect("group 1") - 2000.0).abs() < EXACT_M);
        assert!(s.test.statistic < 1e-9);
        assert_eq!(s.excluded, None);
    }

    #[test]
    fn too_few_lines_is_typed_error() {
        let (_, lines) = scene(4, 2);
        assert_eq!(
            solve(&lines, 2, &NoDelays, None, &SolverConfig::default(), None),
            Err(SolveError::TooFewSatellites { n: 4, unknowns: 5 })
        );
    }

    #[test]
    fn protection_levels_bound_k_sigma() {
        // PL ≥ K·σ along each axis: the major axis is at least the larger of σ_E, σ_N.
        let (_, mut lines) = scene(9, 1);
        for (i, l) in lines.iter_mut().enumerate() {
            l.sigma_m = 0.3 + 0.2 * i as f64;
        }
        let s =
            solve(&lines, 1, &NoDelays, None, &SolverConfig::default(), None).expect("solvable");
        let [se, sn, su] = s.sigma_enu_m();
        assert!(s.hpl_m >= 6.0 * se.max(sn) - 1e-12);
        assert!((s.vpl_m - 5.33 * su).abs() < 1e-12);
    }

    #[test]
    fn error_ellipse_recovers_the_axes_it_was_built_from() {
        // Σ = a² u uᵀ + b² v vᵀ for a major axis u at azimuth az (east = sin az, north = cos az)
        // and v ⊥ u: the ellipse gives back a, b and az (mod 180°).
        for (a, b, az_deg) in [
            (2.0, 1.0, 90.0),
            (2.0, 1.0, 0.0),
            (3.0, 1.0, 45.0),
            (1.5, 0.2, 120.0),
        ] {
            let az = f64::to_radians(az_deg);
            let (u, v) = ([az.sin(), az.cos()], [az.cos(), -az.sin()]);
            let mut cov = [[0.0; 3]; 3];
            for i in 0..2 {
                for j in 0..2 {
                    cov[i][j] = a * a * u[i] * u[j] + b * b * v[i] * v[j];
                }
            }
            cov[2][2] = 9.0;
            let e = error_ellipse(&cov);
            assert!((e.semi_major_m - a).abs() < 1e-12, "{e:?}");
            assert!((e.semi_minor_m - b).abs() < 1e-12, "{e:?}");
            let d = (e.orientation_deg - az_deg).rem_euclid(180.0);
            assert!(d.min(180.0 - d) < 1e-9, "{e:?} for {az_deg}");
            // The protection levels scale the same major axis.
            assert_eq!(
                protection_levels(&cov, 6.0, 5.33),
                (6.0 * e.semi_major_m, 5.33 * 3.0)
            );
        }
    }

    #[test]
    fn formal_covariance_matches_monte_carlo() {
        // The weighted formal σ must match the scatter of solutions under noise drawn with the
        // weights' σ (N runs: relative sampling error ≈ 1/sqrt(2N) ≈ 1.6 %).
        let (rx, lines) = scene(10, 2);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let unit = Normal::new(0.0, 1.0).expect("unit normal");
        let runs = 2000;
        let g = ecef_to_geodetic(rx);
        let rot = rotation(&g);
        let mut sum2 = [0.0; 3];
        let mut formal = [0.0; 3];
        for _ in 0..runs {
            let noisy: Vec<Line> = lines
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    let sigma = 0.5 + 0.1 * i as f64;
                    Line {
                        range_m: l.range_m + sigma * unit.sample(&mut rng),
                        sigma_m: sigma,
                        ..*l
                    }
                })
                .collect();
            let cfg = SolverConfig {
                p_false_alarm: None,
                ..SolverConfig::default()
            };
            let s = solve(&noisy, 2, &NoDelays, Some(rx), &cfg, None).expect("solvable");
            let d = Vector3::new(
                s.pos_ecef_m[0] - rx[0],
                s.pos_ecef_m[1] - rx[1],
                s.pos_ecef_m[2] - rx[2],
            );
            let enu = rot * d;
            for k in 0..3 {
                sum2[k] += enu[k] * enu[k];
            }
            formal = s.sigma_enu_m();
        }
        for k in 0..3 {
            let emp = (sum2[k] / runs as f64).sqrt();
            assert!(
                (emp / formal[k] - 1.0).abs() < 0.06,
                "axis {k}: empirical {emp} formal {}",
                formal[k]
            );
        }
    }

    #[test]
    fn a_20_m_fault_is_detected_and_excluded() {
        let (rx, mut lines) = scene(10, 1);
        lines[3].range_m += 20.0;
        let s = solve(
            &lines,
            1,
            &NoDelays,
            Some(rx),
            &SolverConfig::default(),
            None,
        )
        .expect("excluded");
        assert_eq!(s.excluded, Some(3));
        assert!(!s.used.contains(&3));
        for k in 0..3 {
            assert!((s.pos_ecef_m[k] - rx[k]).abs() < EXACT_M);
        }
        let cfg = SolverConfig {
            exclude: false,
            ..SolverConfig::default()
        };
        assert!(matches!(
            solve(&lines, 1, &NoDelays, Some(rx), &cfg, None),
            Err(SolveError::FaultNotExcluded { .. })
        ));
    }

    #[test]
    fn sandwich_equals_weighted_covariance_when_weights_are_the_model() {
        let (rx, mut lines) = scene(9, 2);
        for (i, l) in lines.iter_mut().enumerate() {
            l.sigma_m = 0.4 + 0.15 * i as f64;
        }
        let model: Vec<f64> = lines.iter().map(|l| l.sigma_m).collect();
        let a = solve(
            &lines,
            2,
            &NoDelays,
            Some(rx),
            &SolverConfig::default(),
            None,
        )
        .expect("solvable");
        let b = solve(
            &lines,
            2,
            &NoDelays,
            Some(rx),
            &SolverConfig::default(),
            Some(&model),
        )
        .expect("solvable");
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (a.cov_enu_m2[i][j] - b.cov_enu_m2[i][j]).abs()
                        < 1e-9 * a.cov_enu_m2[i][i].abs()
                );
            }
        }
        // Equal weights cannot beat the optimal weights: the sandwich covariance is larger.
        let equal: Vec<Line> = lines.iter().map(|l| Line { sigma_m: 1.0, ..*l }).collect();
        let c = solve(
            &equal,
            2,
            &NoDelays,
            Some(rx),
            &SolverConfig::default(),
            Some(&model),
        )
        .expect("solvable");
        for k in 0..3 {
            assert!(c.cov_enu_m2[k][k] >= a.cov_enu_m2[k][k] * (1.0 - 1e-12));
        }
    }

    #[test]
    fn chi_square_quantiles_match_tables() {
        // Standard table values (e.g. Abramowitz & Stegun table 26.8).
        for (p, dof, q) in [
            (0.95, 1, 3.841_459),
            (0.99, 5, 15.086_27),
            (0.999, 10, 29.588_30),
            (0.5, 2, 1.386_294),
        ] {
            let got = chi_square_quantile(p, dof);
            assert!((got - q).abs() < 1e-4 * q, "p={p} dof={dof}: {got} vs {q}");
        }
    }
}
