//! Moments of normalised residuals met one at a time.

use super::residual::Residual;

/// The fixed threshold of the per-constellation share (the K_V of ALGORITHM.md §5).
pub const SHARE_THRESHOLD: f64 = 5.33;

/// count, mean, std (divisor n), rms, 99.9th percentile of |x|, alarms.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Moments {
    /// Samples.
    pub count: usize,
    /// Mean of the normalised residual.
    pub mean: f64,
    /// Standard deviation of the normalised residual (divisor n).
    pub std: f64,
    /// RMS of the normalised residual (about 0).
    pub rms: f64,
    /// 99.9th percentile of |normalised| (nearest rank).
    pub p999_abs: f64,
    /// Mean residual (m).
    pub mean_m: f64,
    /// Standard deviation of the residual (m).
    pub std_m: f64,
    /// Mean σ (m).
    pub mean_sigma_m: f64,
    /// Alarms (|r| > K·σ).
    pub alarms: usize,
    /// Share with |normalised| > 5.33.
    pub share_above_5_33: f64,
}

/// The 99.9th percentile of |normalised| in [`Moments::p999_abs`].
const P999: f64 = 99.9;

/// `f64`'s `Sum` starts from its neutral element; the running sums below start from the same,
/// so that they are bit for bit the `iter().sum()` of the values in the same order.
pub fn sum_start() -> f64 {
    std::iter::empty::<f64>().sum()
}

/// An `f64` ordered by `total_cmp` (as `pipeline::stats::percentile` sorts).
#[derive(Debug, Clone, Copy)]
struct Total(f64);

impl PartialEq for Total {
    fn eq(&self, other: &Self) -> bool {
        self.0.total_cmp(&other.0).is_eq()
    }
}
impl Eq for Total {}
impl PartialOrd for Total {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Total {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// [`Moments`] of a group of residuals met one at a time, in two passes over the same
/// sequence: [`MomentSums::add`] on all, [`MomentSums::start_second_pass`], then
/// [`MomentSums::add_again`] on all. Memory: the largest 0.1 % of |normalised| (the 99.9th
/// percentile, nearest rank), not the samples.
#[derive(Debug, Clone)]
pub struct MomentSums {
    n: usize,
    sum_z: f64,
    sum_z2: f64,
    sum_m: f64,
    sum_sigma: f64,
    alarms: usize,
    above: usize,
    mean: f64,
    mean_m: f64,
    sum_dz2: f64,
    sum_dm2: f64,
    /// The `keep` largest |normalised| (a min-heap).
    top: std::collections::BinaryHeap<std::cmp::Reverse<Total>>,
    keep: usize,
}

impl Default for MomentSums {
    fn default() -> Self {
        MomentSums {
            n: 0,
            sum_z: sum_start(),
            sum_z2: sum_start(),
            sum_m: sum_start(),
            sum_sigma: sum_start(),
            alarms: 0,
            above: 0,
            mean: 0.0,
            mean_m: 0.0,
            sum_dz2: sum_start(),
            sum_dm2: sum_start(),
            top: std::collections::BinaryHeap::new(),
            keep: 0,
        }
    }
}

impl MomentSums {
    /// First pass: one residual.
    pub fn add(&mut self, r: &Residual) {
        let z = r.normalised();
        self.n += 1;
        self.sum_z += z;
        self.sum_z2 += z * z;
        self.sum_m += r.residual_m;
        self.sum_sigma += r.sigma_m;
        self.alarms += usize::from(r.alarm);
        self.above += usize::from(z.abs() > SHARE_THRESHOLD);
    }

    /// Between the passes: the means and the percentile's rank.
    pub fn start_second_pass(&mut self) {
        if self.n == 0 {
            return;
        }
        let nf = self.n as f64;
        self.mean = self.sum_z / nf;
        self.mean_m = self.sum_m / nf;
        // Nearest rank r of n ascending values: the (n - r + 1)-th largest.
        let rank = ((P999 / 100.0) * nf).ceil() as usize;
        self.keep = self.n - rank.clamp(1, self.n) + 1;
    }

    /// Second pass: the same residual again.
    pub fn add_again(&mut self, r: &Residual) {
        let z = r.normalised();
        self.sum_dz2 += (z - self.mean).powi(2);
        self.sum_dm2 += (r.residual_m - self.mean_m).powi(2);
        self.top.push(std::cmp::Reverse(Total(z.abs())));
        if self.top.len() > self.keep {
            self.top.pop();
        }
    }

    /// Samples of the first pass.
    pub fn count(&self) -> usize {
        self.n
    }

    /// The moments, after both passes.
    pub fn moments(&self) -> Moments {
        let n = self.n;
        if n == 0 {
            return Moments::default();
        }
        let nf = n as f64;
        Moments {
            count: n,
            mean: self.mean,
            std: (self.sum_dz2 / nf).sqrt(),
            rms: (self.sum_z2 / nf).sqrt(),
            p999_abs: self.top.peek().map_or(0.0, |t| t.0 .0),
            mean_m: self.mean_m,
            std_m: (self.sum_dm2 / nf).sqrt(),
            mean_sigma_m: self.sum_sigma / nf,
            alarms: self.alarms,
            share_above_5_33: self.above as f64 / nf,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use obs::{Constellation, Epoch, Sat, TimeSystem};

    fn residual(residual_m: f64, sigma_m: f64, alarm: bool) -> Residual {
        Residual {
            time: Epoch::from_week_ns_native(2300, 0, TimeSystem::Gpst),
            sat: Sat::new(Constellation::Gps, 1),
            elevation_rad: 0.5,
            azimuth_rad: 0.0,
            k: 1,
            residual_m,
            residual_nobias_m: residual_m,
            sigma_m,
            sigma_smoothed_m: sigma_m,
            sigma_sis_m: 0.0,
            sigma_tropo_m: 0.0,
            sigma_iono_m: 0.0,
            sigma_clock_m: 0.0,
            clock_lines: 3,
            slow_share: 0.0,
            correlation_samples: 1.0,
            alarm,
        }
    }

    fn two_passes(rs: &[Residual]) -> Moments {
        let mut m = MomentSums::default();
        rs.iter().for_each(|r| m.add(r));
        m.start_second_pass();
        rs.iter().for_each(|r| m.add_again(r));
        m.moments()
    }

    #[test]
    fn moments_of_a_constructed_sample() {
        // r = 2, -2, 4, 12 m with σ = 2 m: z = 1, -1, 2, 6.
        let rs = [
            residual(2.0, 2.0, false),
            residual(-2.0, 2.0, false),
            residual(4.0, 2.0, false),
            residual(12.0, 2.0, true),
        ];
        let m = two_passes(&rs);
        assert_eq!(m.count, 4);
        assert!((m.mean - 2.0).abs() < 1e-12);
        // Σ(z - 2)² = 1 + 9 + 0 + 16 = 26, divisor n.
        assert!((m.std - (26.0_f64 / 4.0).sqrt()).abs() < 1e-12);
        // Σz² = 1 + 1 + 4 + 36 = 42.
        assert!((m.rms - (42.0_f64 / 4.0).sqrt()).abs() < 1e-12);
        // Nearest rank ⌈0.999·4⌉ = 4: the largest |z|.
        assert_eq!(m.p999_abs, 6.0);
        assert!((m.mean_m - 4.0).abs() < 1e-12);
        assert!((m.std_m - 2.0 * (26.0_f64 / 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(m.mean_sigma_m, 2.0);
        assert_eq!(m.alarms, 1);
        assert_eq!(m.share_above_5_33, 0.25);
    }

    #[test]
    fn percentile_is_the_nearest_rank_of_many() {
        // |z| = 1, 2, ..., 1500: rank ⌈0.999·1500⌉ = ⌈1498.5⌉ = 1499. (At n = 2000 the rank
        // computed in floating point, ⌈(99.9/100)·2000⌉, is 1999, not 1998: 99.9/100 rounds
        // above 0.999; left as it is, the same rank as `pipeline::stats::percentile`.)
        let rs: Vec<Residual> = (1..=1500)
            .map(|i| {
                residual(
                    f64::from(i) * if i % 2 == 0 { 1.0 } else { -1.0 },
                    1.0,
                    false,
                )
            })
            .collect();
        assert_eq!(two_passes(&rs).p999_abs, 1499.0);
        assert_eq!(two_passes(&[]), Moments::default());
    }
}
