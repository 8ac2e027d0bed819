//! The range-domain residual of one line of sight at a known position: the solver's range
//! model, the robust clock of its constellation from the other lines, its σ from the
//! propagator and the error model, and the alarm |r| > K·σ (docs/monitor.md).

use std::collections::BTreeMap;

use obs::{Constellation, Epoch, Sat};
use stochastic::ModelParams;

use super::clock::robust_clock;
use crate::corrections::{klobuchar_l1_m, tropo_mapping, troposphere_delay_m};
use crate::engine::EpochResult;
use crate::geodesy::{azimuth_elevation, ecef_to_geodetic};

/// One line of sight at one epoch, monitored.
#[derive(Debug, Clone, PartialEq)]
pub struct Residual {
    /// Receive time.
    pub time: Epoch,
    /// The satellite.
    pub sat: Sat,
    /// Elevation at the known position (rad).
    pub elevation_rad: f64,
    /// Azimuth at the known position (rad).
    pub azimuth_rad: f64,
    /// Filter age k.
    pub k: u32,
    /// Smoothed-range residual after the clock (m).
    pub residual_m: f64,
    /// The same residual without the code-bias correction (`--bias`): the range less its
    /// `code_bias_m`, the clock estimated from the other lines likewise uncorrected (m);
    /// `residual_m` without bias files.
    pub residual_nobias_m: f64,
    /// Total σ of the residual (m).
    pub sigma_m: f64,
    /// Propagated smoothed-range σ (m).
    pub sigma_smoothed_m: f64,
    /// Signal-in-space σ (m).
    pub sigma_sis_m: f64,
    /// Troposphere residual σ (m).
    pub sigma_tropo_m: f64,
    /// Ionosphere residual σ (m; 0 for iono-free).
    pub sigma_iono_m: f64,
    /// σ of the clock estimate (m).
    pub sigma_clock_m: f64,
    /// Lines of sight in the clock estimate.
    pub clock_lines: usize,
    /// Share of σ² in errors that stay nearly constant over a pass (signal in space,
    /// troposphere, noise floor): what averaging over time does not remove.
    pub slow_share: f64,
    /// Integrated correlation time (samples) of the rest, from the error model: the variance
    /// of a long mean of the smoothed error is S(0)/N with S(0) = σ_WN² + σ_GM² (1+a)/(1-a)
    /// the raw error's spectral density at zero (the Hatch filter has unit gain at zero
    /// frequency), so the time is S(0) / (σ_smoothed² - σ_NF²).
    pub correlation_samples: f64,
    /// |residual| > K·σ.
    pub alarm: bool,
}

impl Residual {
    /// r/σ.
    pub fn normalised(&self) -> f64 {
        self.residual_m / self.sigma_m
    }
}

/// A line of sight of one epoch, before the clock.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    sat: Sat,
    elevation_rad: f64,
    azimuth_rad: f64,
    k: u32,
    /// range − geometry − troposphere (− ionosphere): clock + error (m).
    pre_clock_m: f64,
    /// The code-bias correction in `pre_clock_m` (m; 0 without one).
    code_bias_m: f64,
    sigma_smoothed_m: f64,
    sigma_sis_m: f64,
    sigma_tropo_m: f64,
    sigma_iono_m: f64,
    sigma_nf_m: f64,
}

impl Candidate {
    fn variance_m2(&self) -> f64 {
        self.sigma_smoothed_m.powi(2)
            + self.sigma_sis_m.powi(2)
            + self.sigma_tropo_m.powi(2)
            + self.sigma_iono_m.powi(2)
    }
}

/// Why a line of sight got no residual.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Skips {
    /// Below the elevation mask at the known position.
    pub below_mask: usize,
    /// σ or range not finite.
    pub invalid: usize,
    /// Fewer than [`super::MIN_CLOCK_LINES`] other lines of its constellation (or too many rejected).
    pub no_clock: usize,
}

/// Settings of the residual computation.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Alarm threshold K: a line alarms when |residual| > K·σ.
    pub k_alarm: f64,
    /// Elevation mask at the known position (rad).
    pub mask_rad: f64,
    /// Zenith σ of the troposphere residual (m), mapped by [`tropo_mapping`].
    pub tropo_zenith_sigma_m: f64,
    /// Share of the Klobuchar delay taken as the ionosphere residual's σ.
    pub iono_residual_share: f64,
    /// Klobuchar α, β when the combination carries ionosphere.
    pub klobuchar: Option<([f64; 4], [f64; 4])>,
    /// Error-model parameters per constellation at 0, 1, ..., 90° elevation.
    pub models: BTreeMap<Constellation, Vec<ModelParams>>,
}

/// The solver's range model at receiver `rx_ecef_m` (the one of `pvt::solve`): the satellite's
/// transmit-time position `sat_pos_ecef_m` rotated by the Earth's rotation over the flight
/// time, and the geometric range to it (m).
pub fn rotated_range_m(sat_pos_ecef_m: [f64; 3], rx_ecef_m: [f64; 3]) -> ([f64; 3], f64) {
    let rx = nalgebra::Vector3::from(rx_ecef_m);
    let sat = crate::lsq::sagnac(sat_pos_ecef_m, rx);
    ([sat[0], sat[1], sat[2]], (sat - rx).norm())
}

/// Residuals of every line of sight of one epoch at the known position `truth_ecef_m`,
/// appended to `result`, lines that get none counted in `skips`. Their `correlation_samples`
/// are left at 1: they depend on the epoch spacing, known once the run is over
/// ([`correlation_samples`]).
pub fn epoch_residuals(
    epoch: &EpochResult,
    truth_ecef_m: [f64; 3],
    s: &Settings,
    skips: &mut Skips,
    result: &mut Vec<Residual>,
) {
    let g = ecef_to_geodetic(truth_ecef_m);
    let t = epoch.time;
    let tow_s = t.gps_week_tow_s().1;
    let mut by_system: BTreeMap<Constellation, Vec<Candidate>> = BTreeMap::new();
    for l in &epoch.lines {
        // The solver's range model, then the troposphere at the elevation (geodesy's
        // azimuth and elevation of the rotated position).
        let (sat, rho) = rotated_range_m(l.sat_pos_ecef_m, truth_ecef_m);
        let (az, el) = azimuth_elevation(truth_ecef_m, sat);
        if el < s.mask_rad {
            skips.below_mask += 1;
            continue;
        }
        let (iono_m, sigma_iono_m) = match s.klobuchar {
            Some((a, b)) => {
                let d = klobuchar_l1_m(a, b, g, az, el, tow_s);
                (d, s.iono_residual_share * d)
            }
            None => (0.0, 0.0),
        };
        let c = Candidate {
            sat: l.sat,
            elevation_rad: el,
            azimuth_rad: az,
            k: l.k,
            pre_clock_m: l.range_m - rho - troposphere_delay_m(g, el) - iono_m,
            code_bias_m: l.code_bias_m.unwrap_or(0.0),
            sigma_smoothed_m: l.sigma_propagated_m,
            sigma_sis_m: l.sigma_sis_m,
            sigma_tropo_m: s.tropo_zenith_sigma_m * tropo_mapping(el),
            sigma_iono_m,
            sigma_nf_m: 0.0,
        };
        let c = with_model(c, model_at(&s.models, l.sat.system, el));
        let v = c.variance_m2();
        if !(c.pre_clock_m.is_finite() && v.is_finite() && v > 0.0) {
            skips.invalid += 1;
            continue;
        }
        by_system.entry(l.sat.system).or_default().push(c);
    }
    for lines in by_system.values() {
        for (i, c) in lines.iter().enumerate() {
            let others: Vec<(f64, f64)> = lines
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, o)| (o.pre_clock_m, o.variance_m2().sqrt()))
                .collect();
            let Some(clock) = robust_clock(&others) else {
                skips.no_clock += 1;
                continue;
            };
            // Before the code biases: the same estimate on the uncorrected ranges (the
            // corrected clock when that one keeps too few lines).
            let uncorrected: Vec<(f64, f64)> = lines
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, o)| (o.pre_clock_m - o.code_bias_m, o.variance_m2().sqrt()))
                .collect();
            let clock_nobias_m = if lines.iter().any(|o| o.code_bias_m != 0.0) {
                robust_clock(&uncorrected).map_or(clock.clock_m, |c| c.clock_m)
            } else {
                clock.clock_m
            };
            let line_var = c.variance_m2();
            let var = line_var + clock.variance_m2;
            let sigma_m = var.sqrt();
            let residual_m = c.pre_clock_m - clock.clock_m;
            let residual_nobias_m = c.pre_clock_m - c.code_bias_m - clock_nobias_m;
            let slow = c.sigma_sis_m.powi(2) + c.sigma_tropo_m.powi(2) + c.sigma_nf_m.powi(2);
            result.push(Residual {
                time: t,
                sat: c.sat,
                elevation_rad: c.elevation_rad,
                azimuth_rad: c.azimuth_rad,
                k: c.k,
                residual_m,
                residual_nobias_m,
                sigma_m,
                sigma_smoothed_m: c.sigma_smoothed_m,
                sigma_sis_m: c.sigma_sis_m,
                sigma_tropo_m: c.sigma_tropo_m,
                sigma_iono_m: c.sigma_iono_m,
                sigma_clock_m: clock.variance_m2.sqrt(),
                clock_lines: clock.used,
                slow_share: (slow / var).clamp(0.0, 1.0),
                // Set from the spill once the epoch spacing is known.
                correlation_samples: 1.0,
                alarm: residual_m.abs() > s.k_alarm * sigma_m,
            });
        }
    }
}

/// The error-model parameters of constellation `sys` at elevation `el` (rad) from a table of
/// 0, 1, ..., 90° (nearest degree).
pub fn model_at(
    table: &BTreeMap<Constellation, Vec<ModelParams>>,
    sys: Constellation,
    el: f64,
) -> Option<ModelParams> {
    table.get(&sys).and_then(|v| {
        let i = el.to_degrees().round().clamp(0.0, 90.0) as usize;
        v.get(i).copied()
    })
}

/// The noise floor of a candidate (its correlation time: [`correlation_samples`]).
fn with_model(mut c: Candidate, model: Option<ModelParams>) -> Candidate {
    if let Some(m) = model {
        c.sigma_nf_m = m.sigma_nf_m().min(c.sigma_smoothed_m);
    }
    c
}

/// The model's integrated correlation time (samples) of a line of sight's fast error at epoch
/// spacing `dt_s` (see [`Residual::correlation_samples`]); 1 without a model.
pub fn correlation_samples(model: Option<ModelParams>, sigma_smoothed_m: f64, dt_s: f64) -> f64 {
    let Some(m) = model else {
        return 1.0;
    };
    let sigma_nf_m = m.sigma_nf_m().min(sigma_smoothed_m);
    let a = (-dt_s / m.tau_s()).exp();
    let s0 = m.sigma_wn_m().powi(2) + m.sigma_gm_m().powi(2) * (1.0 + a) / (1.0 - a).max(1e-12);
    let fast = sigma_smoothed_m.powi(2) - sigma_nf_m.powi(2);
    if fast > 0.0 && s0.is_finite() {
        (s0 / fast).max(1.0)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::{C_M_PER_S, OMEGA_E_GPS_RAD_PER_S};
    use crate::engine::{EpochStatus, LosReport};
    use obs::TimeSystem;

    #[test]
    fn rotated_range_about_the_polar_axis() {
        // A receiver on the rotation axis: the Earth's rotation turns the satellite about it,
        // the range is unchanged and the turn is ω·range/c.
        let rx = [0.0, 0.0, 6_356_752.0];
        let sat = [20_000_000.0, 0.0, 15_000_000.0];
        let range = crate::distance_m(rx, sat);
        let (rot, rho) = rotated_range_m(sat, rx);
        assert!((rho - range).abs() < 1e-6, "{rho} vs {range}");
        let angle = (-rot[1]).atan2(rot[0]);
        let expect = OMEGA_E_GPS_RAD_PER_S * range / C_M_PER_S;
        assert!((angle - expect).abs() < 1e-15, "{angle} vs {expect}");
        assert_eq!(rot[2], sat[2]);
    }

    fn line(sat: Sat, sat_pos_ecef_m: [f64; 3], range_m: f64) -> LosReport {
        LosReport {
            sat,
            elevation_rad: 0.0,
            azimuth_rad: 0.0,
            k: 100,
            sigma_propagated_m: 0.5,
            sigma_direct_m: None,
            sigma_used_m: None,
            sigma_sis_m: 0.4,
            range_m,
            sat_pos_ecef_m,
            reset: false,
            lli_overruled: false,
            message: None,
            code_bias_m: None,
        }
    }

    #[test]
    fn residuals_are_the_range_error_less_the_clock_of_the_others() {
        // Exact ranges through the solver's model plus a receiver clock of 100 m; one line
        // carries a 3 m error and one satellite is below the horizon.
        let rx = crate::geodesy::geodetic_to_ecef(crate::geodesy::Geodetic {
            lat_rad: 0.7,
            lon_rad: 0.2,
            height_m: 100.0,
        });
        let g = ecef_to_geodetic(rx);
        let dirs: [[f64; 3]; 6] = [
            [0.0, 0.0, 1.0],
            [0.5, 0.0, 0.8],
            [0.0, 0.6, 0.6],
            [-0.5, -0.3, 0.7],
            [0.3, -0.6, 0.5],
            [0.0, 0.0, -1.0],
        ];
        let enu_to_ecef = |d: [f64; 3]| {
            let r = crate::geodesy::enu_rotation(g.lat_rad, g.lon_rad);
            [0, 1, 2].map(|j| (0..3).map(|i| r[i][j] * d[i]).sum::<f64>())
        };
        let clock_m = 100.0;
        let mut lines = Vec::new();
        for (i, d) in dirs.iter().enumerate() {
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let u = enu_to_ecef([d[0] / n, d[1] / n, d[2] / n]);
            let pos = [0, 1, 2].map(|j| rx[j] + 2.2e7 * u[j]);
            let (rot, rho) = rotated_range_m(pos, rx);
            let (_, el) = azimuth_elevation(rx, rot);
            let error_m = if i == 1 { 3.0 } else { 0.0 };
            let range = rho + troposphere_delay_m(g, el) + clock_m + error_m;
            lines.push(line(Sat::new(Constellation::Gps, i as u8 + 1), pos, range));
        }
        let epoch = EpochResult {
            time: Epoch::from_week_ns_native(2300, 0, TimeSystem::Gpst),
            status: EpochStatus::Solved,
            solution: None,
            lines,
            no_ephemeris: Vec::new(),
            missing_reasons: Vec::new(),
            unhealthy: Vec::new(),
        };
        let settings = Settings {
            k_alarm: 4.0,
            mask_rad: 5f64.to_radians(),
            tropo_zenith_sigma_m: 0.0,
            iono_residual_share: 0.0,
            klobuchar: None,
            models: BTreeMap::new(),
        };
        let (mut skips, mut out) = (Skips::default(), Vec::new());
        epoch_residuals(&epoch, rx, &settings, &mut skips, &mut out);
        assert_eq!(skips.below_mask, 1);
        assert_eq!(out.len(), 5);
        // Equal σ (0.41 m²): the clean lines' clocks leave the 3 m line out (3 m > 4·0.64 m
        // from the median), so their residual is 0 over three lines; the faulty line's clock
        // is the mean of the four clean ones, its residual the 3 m, above K·σ = 4·0.716 m.
        for r in &out {
            let faulty = r.sat.prn == 2;
            let (own, lines) = if faulty { (3.0, 4) } else { (0.0, 3) };
            assert!((r.residual_m - own).abs() < 1e-6, "{r:?}");
            let sigma = (0.41_f64 + 0.41 / lines as f64).sqrt();
            assert!((r.sigma_m - sigma).abs() < 1e-12, "{r:?}");
            assert_eq!(r.clock_lines, lines);
            assert_eq!(r.alarm, faulty);
        }
    }

    #[test]
    fn correlation_time_of_an_exponential_smoother_of_white_noise() {
        // x_k = (1 - w) x_{k-1} + w ε_k of white ε (σ): variance σ² w / (2 - w), spectral
        // density at zero σ², integrated correlation time (2 - w) / w = 2T - 1 for w = 1/T.
        let (sigma, t) = (0.8_f64, 100.0_f64);
        let w = 1.0 / t;
        let m = ModelParams::new(sigma, 0.0, 60.0, 0.0).expect("model");
        let smoothed = sigma * (w / (2.0 - w)).sqrt();
        let n = correlation_samples(Some(m), smoothed, 1.0);
        assert!((n - (2.0 * t - 1.0)).abs() < 1e-9, "{n}");
        assert_eq!(correlation_samples(None, smoothed, 1.0), 1.0);
    }
}
