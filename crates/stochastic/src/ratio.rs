//! Empirical over predicted σ per elevation bin and filter age: the check of the paper's
//! claim (issue 5, ALGORITHM.md §4 "What real data teach").

use crate::Error;

/// Filter-age class of a smoothed sample: k = epochs since the filter's reset (k = 1 at it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AgeClass {
    /// k = 1.
    K1,
    /// k = 2-4.
    K2To4,
    /// k = 5-10.
    K5To10,
    /// k > 10.
    Over10,
}

impl AgeClass {
    /// All classes, youngest first.
    pub const ALL: [AgeClass; 4] = [
        AgeClass::K1,
        AgeClass::K2To4,
        AgeClass::K5To10,
        AgeClass::Over10,
    ];

    /// The class of filter age `k` (`None` for k = 0).
    pub fn of(k: u32) -> Option<AgeClass> {
        match k {
            0 => None,
            1 => Some(AgeClass::K1),
            2..=4 => Some(AgeClass::K2To4),
            5..=10 => Some(AgeClass::K5To10),
            _ => Some(AgeClass::Over10),
        }
    }

    /// Column label: `"1"`, `"2-4"`, `"5-10"`, `">10"`.
    pub fn label(&self) -> &'static str {
        match self {
            AgeClass::K1 => "1",
            AgeClass::K2To4 => "2-4",
            AgeClass::K5To10 => "5-10",
            AgeClass::Over10 => ">10",
        }
    }

    fn index(&self) -> usize {
        *self as usize
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Cell {
    n: u64,
    sum_e: f64,
    sum_e2: f64,
    sum_p2: f64,
}

/// One (elevation bin, age class) cell of a [`RatioTable`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RatioCell {
    /// Bin index.
    pub bin: usize,
    /// Lower bin edge (deg).
    pub elevation_min_deg: f64,
    /// Upper bin edge (deg).
    pub elevation_max_deg: f64,
    /// Filter-age class.
    pub class: AgeClass,
    /// Samples.
    pub n: u64,
    /// Mean of the empirical errors (m).
    pub mean_error_m: f64,
    /// Empirical σ: std of the errors about their mean (m).
    pub empirical_sigma_m: f64,
    /// RMS of the predicted σ (m).
    pub rms_predicted_sigma_m: f64,
    /// `empirical_sigma_m / rms_predicted_sigma_m` (`None` if the prediction is 0).
    pub ratio: Option<f64>,
}

/// Accumulates, per elevation bin and filter-age class, the empirical σ of an error and the
/// RMS of its predicted σ. Sums only: memory is bins × 4.
#[derive(Debug, Clone, PartialEq)]
pub struct RatioTable {
    bin_deg: f64,
    min_elevation_deg: f64,
    cells: Vec<[Cell; 4]>,
}

impl RatioTable {
    /// Bins of `bin_deg` from `min_elevation_deg` up to 90°.
    pub fn new(bin_deg: f64, min_elevation_deg: f64) -> Result<Self, Error> {
        if !(bin_deg.is_finite() && bin_deg > 0.0) {
            return Err(Error::InvalidConfig {
                name: "bin_deg",
                value: bin_deg,
            });
        }
        if !(min_elevation_deg.is_finite() && (-90.0..90.0).contains(&min_elevation_deg)) {
            return Err(Error::InvalidConfig {
                name: "min_elevation_deg",
                value: min_elevation_deg,
            });
        }
        let n = ((90.0 - min_elevation_deg) / bin_deg - 1e-9)
            .ceil()
            .max(1.0) as usize;
        Ok(RatioTable {
            bin_deg,
            min_elevation_deg,
            cells: vec![[Cell::default(); 4]; n],
        })
    }

    /// Number of elevation bins.
    pub fn bin_count(&self) -> usize {
        self.cells.len()
    }

    /// Edges of bin `i` (deg).
    pub fn bin_edges_deg(&self, i: usize) -> (f64, f64) {
        let lo = self.min_elevation_deg + self.bin_deg * i as f64;
        (lo, (lo + self.bin_deg).min(90.0))
    }

    /// Add one sample: elevation, filter age k, the empirical error (m) and the σ predicted
    /// for it (m). Returns false (and adds nothing) below the mask, for k = 0, or for a
    /// non-finite or negative input.
    pub fn add(
        &mut self,
        elevation_rad: f64,
        k: u32,
        error_m: f64,
        predicted_sigma_m: f64,
    ) -> bool {
        let e = elevation_rad.to_degrees();
        let (Some(class), true) = (
            AgeClass::of(k),
            e >= self.min_elevation_deg
                && error_m.is_finite()
                && predicted_sigma_m.is_finite()
                && predicted_sigma_m >= 0.0,
        ) else {
            return false;
        };
        let Some(i) = self.bin_of(elevation_rad) else {
            return false;
        };
        let c = &mut self.cells[i][class.index()];
        c.n += 1;
        c.sum_e += error_m;
        c.sum_e2 += error_m * error_m;
        c.sum_p2 += predicted_sigma_m * predicted_sigma_m;
        true
    }

    /// The bin of an elevation (`None` below the mask or for a non-finite elevation); above
    /// the last edge, the last bin.
    pub fn bin_of(&self, elevation_rad: f64) -> Option<usize> {
        let e = elevation_rad.to_degrees();
        if !(e.is_finite() && e >= self.min_elevation_deg) {
            return None;
        }
        Some(
            (((e - self.min_elevation_deg) / self.bin_deg).floor() as usize)
                .min(self.cells.len() - 1),
        )
    }

    /// Pool another table with the same bins into this one.
    pub fn merge(&mut self, other: &RatioTable) -> Result<(), Error> {
        if other.bin_deg != self.bin_deg || other.min_elevation_deg != self.min_elevation_deg {
            return Err(Error::InvalidConfig {
                name: "merge: bins differ",
                value: other.bin_deg,
            });
        }
        for (a, b) in self.cells.iter_mut().zip(&other.cells) {
            for (x, y) in a.iter_mut().zip(b) {
                x.n += y.n;
                x.sum_e += y.sum_e;
                x.sum_e2 += y.sum_e2;
                x.sum_p2 += y.sum_p2;
            }
        }
        Ok(())
    }

    /// Samples in bin `i` over all classes.
    pub fn bin_samples(&self, i: usize) -> u64 {
        self.cells.get(i).map_or(0, |c| c.iter().map(|c| c.n).sum())
    }

    /// The cell of bin `i`, class `class`, if it has samples.
    pub fn cell(&self, i: usize, class: AgeClass) -> Option<RatioCell> {
        let c = self.cells.get(i)?[class.index()];
        if c.n == 0 {
            return None;
        }
        let n = c.n as f64;
        let mean = c.sum_e / n;
        let empirical = (c.sum_e2 / n - mean * mean).max(0.0).sqrt();
        let predicted = (c.sum_p2 / n).sqrt();
        let (lo, hi) = self.bin_edges_deg(i);
        Some(RatioCell {
            bin: i,
            elevation_min_deg: lo,
            elevation_max_deg: hi,
            class,
            n: c.n,
            mean_error_m: mean,
            empirical_sigma_m: empirical,
            rms_predicted_sigma_m: predicted,
            ratio: (predicted > 0.0).then(|| empirical / predicted),
        })
    }

    /// Every cell with samples, by bin then class.
    pub fn cells(&self) -> Vec<RatioCell> {
        (0..self.cells.len())
            .flat_map(|i| {
                AgeClass::ALL
                    .into_iter()
                    .filter_map(move |k| self.cell(i, k))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes() {
        let got: Vec<_> = [0, 1, 2, 4, 5, 10, 11, 60].map(AgeClass::of).to_vec();
        use AgeClass::*;
        assert_eq!(
            got,
            vec![
                None,
                Some(K1),
                Some(K2To4),
                Some(K2To4),
                Some(K5To10),
                Some(K5To10),
                Some(Over10),
                Some(Over10)
            ]
        );
    }

    #[test]
    fn ratio_of_known_samples() {
        let mut t = RatioTable::new(5.0, 5.0).expect("valid bins");
        let e = 12f64.to_radians();
        // Errors ±0.2 around a 0.1 mean: σ = 0.2; predicted 0.1 and 0.3: RMS sqrt(0.05).
        assert!(t.add(e, 1, 0.3, 0.1));
        assert!(t.add(e, 1, -0.1, 0.3));
        assert!(!t.add(2f64.to_radians(), 1, 0.0, 0.1));
        assert!(!t.add(e, 0, 0.0, 0.1));
        assert!(!t.add(e, 3, f64::NAN, 0.1));
        let c = t.cell(1, AgeClass::K1).expect("filled cell");
        assert_eq!(
            (c.n, c.elevation_min_deg, c.elevation_max_deg),
            (2, 10.0, 15.0)
        );
        assert!((c.mean_error_m - 0.1).abs() < 1e-15);
        assert!((c.empirical_sigma_m - 0.2).abs() < 1e-12);
        let want = 0.2 / 0.05f64.sqrt();
        assert!((c.ratio.expect("nonzero prediction") - want).abs() < 1e-12);
        assert_eq!(t.cells().len(), 1);
        let mut u = t.clone();
        u.merge(&t).expect("same bins");
        assert_eq!(u.bin_samples(1), 4);
        assert_eq!(
            u.cell(1, AgeClass::K1).map(|c| c.ratio),
            t.cell(1, AgeClass::K1).map(|c| c.ratio)
        );
    }
}
