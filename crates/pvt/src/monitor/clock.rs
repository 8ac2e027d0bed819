//! The receiver clock of one constellation, estimated robustly from lines of sight.

/// Fewest other lines of sight of a constellation from which a clock is estimated: with three
/// the median survives one outlier.
pub const MIN_CLOCK_LINES: usize = 3;
/// A line whose pre-clock residual is further than this many σ from the clock estimate is left
/// out of that estimate (below the alarm K, so that a growing fault leaves the other lines'
/// clocks before it alarms).
pub const CLOCK_REJECT_K: f64 = 4.0;
/// Iterations of the reject-and-reweight loop (it stops earlier once the set is stable).
const CLOCK_MAX_ITERATIONS: usize = 10;

/// A robust clock estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockEstimate {
    /// The clock (m).
    pub clock_m: f64,
    /// Its variance (m²): 1/Σw over the lines kept.
    pub variance_m2: f64,
    /// Lines kept.
    pub used: usize,
}

/// The clock from (pre-clock residual, σ) pairs: start at the median, then repeat a weighted
/// mean (w = 1/σ²) over the lines within [`CLOCK_REJECT_K`]·σ of the current estimate until
/// the set is stable. `None` with fewer than [`MIN_CLOCK_LINES`] lines or fewer than two kept.
pub fn robust_clock(lines: &[(f64, f64)]) -> Option<ClockEstimate> {
    if lines.len() < MIN_CLOCK_LINES
        || lines
            .iter()
            .any(|(y, s)| !(y.is_finite() && s.is_finite() && *s > 0.0))
    {
        return None;
    }
    let mut ys: Vec<f64> = lines.iter().map(|l| l.0).collect();
    ys.sort_by(f64::total_cmp);
    let n = ys.len();
    let mut clock = if n % 2 == 1 {
        ys[n / 2]
    } else {
        0.5 * (ys[n / 2 - 1] + ys[n / 2])
    };
    let mut variance = 0.0;
    let mut kept: Vec<bool> = Vec::new();
    for _ in 0..CLOCK_MAX_ITERATIONS {
        let now: Vec<bool> = lines
            .iter()
            .map(|(y, s)| (y - clock).abs() <= CLOCK_REJECT_K * (s * s + variance).sqrt())
            .collect();
        let (mut sw, mut swy) = (0.0, 0.0);
        for ((y, s), k) in lines.iter().zip(&now) {
            if *k {
                sw += 1.0 / (s * s);
                swy += y / (s * s);
            }
        }
        if now.iter().filter(|k| **k).count() < 2 || sw <= 0.0 {
            return None;
        }
        clock = swy / sw;
        variance = 1.0 / sw;
        if now == kept {
            break;
        }
        kept = now;
    }
    Some(ClockEstimate {
        clock_m: clock,
        variance_m2: variance,
        used: kept.iter().filter(|k| **k).count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f64 = 1e-12;

    #[test]
    fn clock_is_weighted_mean_without_outlier() {
        // Four consistent lines and one 50σ outlier: the outlier leaves, the rest average.
        let lines = [
            (10.0, 1.0),
            (10.5, 1.0),
            (9.5, 1.0),
            (10.0, 0.5),
            (60.0, 1.0),
        ];
        let c = robust_clock(&lines).expect("enough lines");
        let w = [1.0, 1.0, 1.0, 4.0];
        let y = [10.0, 10.5, 9.5, 10.0];
        let expect = w.iter().zip(&y).map(|(w, y)| w * y).sum::<f64>() / 7.0;
        assert!((c.clock_m - expect).abs() < TOL);
        assert!((c.variance_m2 - 1.0 / 7.0).abs() < TOL);
        assert_eq!(c.used, 4);
    }

    #[test]
    fn clock_needs_three_lines() {
        assert!(robust_clock(&[(1.0, 1.0), (1.0, 1.0)]).is_none());
        assert!(robust_clock(&[(1.0, 1.0), (1.0, 1.0), (1.0, f64::NAN)]).is_none());
        assert!(robust_clock(&[(1.0, 1.0), (1.1, 1.0), (0.9, 1.0)]).is_some());
    }

    #[test]
    fn consistent_lines_give_their_weighted_mean_and_its_variance() {
        // No outlier: the inverse-variance mean 1/Σw·Σ w y and variance 1/Σw.
        let lines = [(1.0, 1.0), (2.0, 2.0), (3.0, 1.0), (2.5, 0.5)];
        let c = robust_clock(&lines).expect("enough lines");
        let w = [1.0, 0.25, 1.0, 4.0];
        let sw: f64 = w.iter().sum();
        let expect = (1.0 + 0.5 + 3.0 + 10.0) / sw;
        assert!((c.clock_m - expect).abs() < TOL, "{c:?}");
        assert!((c.variance_m2 - 1.0 / sw).abs() < TOL);
        assert_eq!(c.used, 4);
    }
}
