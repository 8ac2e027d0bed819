//! Accuracy and integrity statistics of a run against truth.

/// Summary of horizontal and vertical errors and protection levels over solved epochs.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Accuracy {
    /// Epochs with a solution and a truth.
    pub n: usize,
    /// Horizontal RMS error (m).
    pub h_rms_m: f64,
    /// Vertical RMS error (m).
    pub v_rms_m: f64,
    /// 95th percentile of the horizontal error (m, nearest rank).
    pub h95_m: f64,
    /// 95th percentile of the absolute vertical error (m, nearest rank).
    pub v95_m: f64,
    /// Epochs with horizontal error above HPL.
    pub misleading_h: usize,
    /// Epochs with vertical error above VPL.
    pub misleading_v: usize,
}

/// Whether an epoch's error (m) is misleading: larger than its protection level (m).
pub fn misleading(error_m: f64, pl_m: f64) -> bool {
    error_m > pl_m
}

/// The regions of a Stanford diagram (gLAB's Stanford-ESA), by protection level, error and
/// alert limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    /// Error within the protection level, which is below the alert limit.
    Nominal,
    /// Misleading information: error above the protection level, below the alert limit.
    Misleading,
    /// Hazardously misleading: protection level below the alert limit, error at or above it.
    Hazardous,
    /// Unavailable: protection level at or above the alert limit.
    Unavailable,
}

impl Region {
    /// The four regions in the order of the tables.
    pub const ALL: [Region; 4] = [
        Region::Nominal,
        Region::Misleading,
        Region::Hazardous,
        Region::Unavailable,
    ];

    /// The region of an epoch with protection level `pl_m`, error `error_m`, alert limit `al_m`.
    pub fn of(pl_m: f64, error_m: f64, al_m: f64) -> Region {
        if pl_m >= al_m {
            Region::Unavailable
        } else if error_m >= al_m {
            Region::Hazardous
        } else if misleading(error_m, pl_m) {
            Region::Misleading
        } else {
            Region::Nominal
        }
    }

    /// Its short name ("nominal", "MI", "HMI", "unavailable").
    pub fn name(self) -> &'static str {
        match self {
            Region::Nominal => "nominal",
            Region::Misleading => "MI",
            Region::Hazardous => "HMI",
            Region::Unavailable => "unavailable",
        }
    }
}

/// Epoch counts by Stanford region (a Stanford-ESA diagram's table), from the exact values of
/// each epoch; counts of several runs pool with [`RegionCounts::merge`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RegionCounts {
    /// Nominal, MI, HMI, unavailable (the order of [`Region::ALL`]).
    pub counts: [u64; 4],
}

impl RegionCounts {
    /// Counts one epoch (protection level, absolute error, alert limit; m) in its region; an
    /// epoch with a non-finite value is left out (returns whether it was counted).
    pub fn add(&mut self, pl_m: f64, error_m: f64, al_m: f64) -> bool {
        if !(pl_m.is_finite() && error_m.is_finite()) {
            return false;
        }
        let region = Region::of(pl_m, error_m, al_m);
        if let Some(i) = Region::ALL.iter().position(|r| *r == region) {
            self.counts[i] += 1;
        }
        true
    }

    /// Adds another table's epochs (same alert limit).
    pub fn merge(&mut self, other: &RegionCounts) {
        for (a, b) in self.counts.iter_mut().zip(other.counts) {
            *a += b;
        }
    }

    /// Epochs counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The count of `region`.
    pub fn of(&self, region: Region) -> u64 {
        self.counts[Region::ALL.iter().position(|r| *r == region).unwrap_or(0)]
    }

    /// The share of `region` in the epochs (%); `None` without any epoch.
    pub fn share_pct(&self, region: Region) -> Option<f64> {
        let n = self.total();
        (n > 0).then(|| 100.0 * self.of(region) as f64 / n as f64)
    }
}

/// Nearest-rank percentile (`p` in 0..=100) of unsorted values; 0 for an empty slice.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// Root mean square; 0 for an empty slice.
pub fn rms(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt()
}

/// Statistics from per-epoch ENU errors and protection levels (HPL, VPL); `None` without any
/// epoch (an empty statistic is "n/a", never 0).
pub fn accuracy(errors_enu_m: &[[f64; 3]], pls_m: &[(f64, f64)]) -> Option<Accuracy> {
    if errors_enu_m.is_empty() {
        return None;
    }
    let h: Vec<f64> = errors_enu_m.iter().map(|e| e[0].hypot(e[1])).collect();
    let v: Vec<f64> = errors_enu_m.iter().map(|e| e[2].abs()).collect();
    let misleading_h = h
        .iter()
        .zip(pls_m)
        .filter(|(h, pl)| misleading(**h, pl.0))
        .count();
    let misleading_v = v
        .iter()
        .zip(pls_m)
        .filter(|(v, pl)| misleading(**v, pl.1))
        .count();
    Some(Accuracy {
        n: h.len(),
        h_rms_m: rms(&h),
        v_rms_m: rms(&v),
        h95_m: percentile(&h, 95.0),
        v95_m: percentile(&v, 95.0),
        misleading_h,
        misleading_v,
    })
}

/// The density of the unit normal N(0, 1) at `x`.
pub fn unit_normal_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// A histogram of values in bins of width `bin` over [-half_range, half_range), as a density:
/// every value met counts in the total, those outside the range in no bin.
#[derive(Debug, Clone)]
pub struct DensityHistogram {
    half_range: f64,
    bin: f64,
    counts: Vec<usize>,
    total: usize,
}

impl DensityHistogram {
    /// No value yet, bins of width `bin` over [-half_range, half_range).
    pub fn new(half_range: f64, bin: f64) -> DensityHistogram {
        let bins = (2.0 * half_range / bin).round() as usize;
        DensityHistogram {
            half_range,
            bin,
            counts: vec![0; bins],
            total: 0,
        }
    }

    /// Counts value `x`.
    pub fn add(&mut self, x: f64) {
        self.total += 1;
        let i = ((x + self.half_range) / self.bin).floor();
        if i >= 0.0 && (i as usize) < self.counts.len() {
            self.counts[i as usize] += 1;
        }
    }

    /// Values met (in range or not).
    pub fn total(&self) -> usize {
        self.total
    }

    /// (bin centre, count / (total · bin)) of the bins with a value: a density whose integral
    /// over the range is the share of the values inside it.
    pub fn density(&self) -> Vec<(f64, f64)> {
        let total = self.total as f64 * self.bin;
        self.counts
            .iter()
            .enumerate()
            .filter(|(_, c)| **c > 0)
            .map(|(i, c)| {
                let centre = -self.half_range + (i as f64 + 0.5) * self.bin;
                (centre, *c as f64 / total)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentile() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 95.0), 95.0);
        assert_eq!(percentile(&v, 100.0), 100.0);
        assert_eq!(percentile(&[3.0], 95.0), 3.0);
        assert_eq!(percentile(&[], 95.0), 0.0);
    }

    #[test]
    fn stanford_regions() {
        let al = 40.0;
        assert_eq!(Region::of(10.0, 1.0, al), Region::Nominal);
        assert_eq!(Region::of(10.0, 10.0, al), Region::Nominal);
        assert_eq!(Region::of(10.0, 12.0, al), Region::Misleading);
        assert_eq!(Region::of(10.0, 40.0, al), Region::Hazardous);
        assert_eq!(Region::of(40.0, 1.0, al), Region::Unavailable);
        assert_eq!(Region::of(45.0, 50.0, al), Region::Unavailable);
    }

    #[test]
    fn region_counts_pool_and_share() {
        let al = 40.0;
        let mut a = RegionCounts::default();
        // One epoch a region, and one left out (no protection level).
        for (pl, e) in [(10.0, 1.0), (10.0, 11.0), (10.0, 45.0), (50.0, 1.0)] {
            assert!(a.add(pl, e, al));
        }
        assert!(!a.add(f64::NAN, 1.0, al));
        assert!(!a.add(10.0, f64::INFINITY, al));
        let mut b = RegionCounts::default();
        assert_eq!(b.share_pct(Region::Nominal), None);
        assert!(b.add(5.0, 0.0, al));
        b.merge(&a);
        assert_eq!(b.counts, [2, 1, 1, 1]);
        assert_eq!((b.total(), b.of(Region::Hazardous)), (5, 1));
        assert_eq!(b.share_pct(Region::Nominal), Some(40.0));
        assert_eq!(b.share_pct(Region::Unavailable), Some(20.0));
    }

    #[test]
    fn misleading_counts() {
        let a = accuracy(
            &[[3.0, 4.0, 1.0], [0.0, 0.0, -7.0]],
            &[(4.0, 2.0), (10.0, 6.0)],
        )
        .expect("two epochs");
        assert_eq!(accuracy(&[], &[]), None);
        assert_eq!((a.misleading_h, a.misleading_v), (1, 1));
        assert!((a.h_rms_m - (12.5f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn unit_normal_pdf_is_the_gaussian() {
        // 1/√(2π) at 0, e^(-1/2)/√(2π) at ±1, integral 1 (trapezium over ±10).
        assert!((unit_normal_pdf(0.0) - 0.398_942_280_401_432_7).abs() < 1e-15);
        assert!((unit_normal_pdf(1.0) - 0.241_970_724_519_143_37).abs() < 1e-15);
        assert_eq!(unit_normal_pdf(-1.3), unit_normal_pdf(1.3));
        let h = 1e-3;
        let area: f64 = (-10_000..10_000)
            .map(|i| {
                0.5 * h * (unit_normal_pdf(i as f64 * h) + unit_normal_pdf((i + 1) as f64 * h))
            })
            .sum();
        assert!((area - 1.0).abs() < 1e-9, "{area}");
    }

    #[test]
    fn density_histogram_counts_bins_and_normalises_by_every_value() {
        let mut h = DensityHistogram::new(1.0, 0.5);
        // Bins [-1, -0.5), [-0.5, 0), [0, 0.5), [0.5, 1); 1.0 and -1.2 fall outside.
        for x in [-0.75, -0.1, -0.2, 0.0, 0.49, 0.5, 1.0, -1.2] {
            h.add(x);
        }
        assert_eq!(h.total(), 8);
        let d = h.density();
        let expect = [(-0.75, 1.0), (-0.25, 2.0), (0.25, 2.0), (0.75, 1.0)];
        assert_eq!(d.len(), 4);
        for ((c, v), (ec, en)) in d.iter().zip(expect) {
            assert!((c - ec).abs() < 1e-12, "{c}");
            assert!((v - en / (8.0 * 0.5)).abs() < 1e-12, "{v}");
        }
        // The integral over the range is the share inside it: 6 of 8.
        let area: f64 = d.iter().map(|p| p.1 * 0.5).sum();
        assert!((area - 0.75).abs() < 1e-12, "{area}");
        // An empty bin is not drawn.
        let mut h = DensityHistogram::new(1.0, 0.5);
        h.add(0.1);
        assert_eq!(h.density(), vec![(0.25, 2.0)]);
    }
}
