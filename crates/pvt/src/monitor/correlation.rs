//! Arcs of a satellite's samples and the integrated correlation time of a series.

use obs::Epoch;

use super::moments::sum_start;

/// The auto-correlation sum of the integrated correlation time stops at the first lag whose
/// correlation falls below this.
pub const ACF_CUTOFF: f64 = 0.05;
/// Largest lag of the auto-correlation sum (samples).
pub const ACF_MAX_LAG: usize = 300;

/// Splits a satellite's samples, met in time order, into arcs where two samples are more than
/// `gap_s` apart: [`ArcSplitter::starts_arc`] says whether a sample opens a new one.
#[derive(Debug, Clone, Copy)]
pub struct ArcSplitter {
    gap_s: f64,
    last: Option<Epoch>,
}

impl ArcSplitter {
    /// A splitter at gap `gap_s` (s).
    pub fn new(gap_s: f64) -> ArcSplitter {
        ArcSplitter { gap_s, last: None }
    }

    /// Whether the sample at `t` opens a new arc.
    pub fn starts_arc(&mut self, t: Epoch) -> bool {
        let new = match self.last {
            Some(p) => t.seconds_since(p) > self.gap_s,
            None => true,
        };
        self.last = Some(t);
        new
    }
}

/// Integrated correlation time (samples) 1 + 2 Σ ρ_k of the normalised residual with each
/// arc's mean removed (the slow, per-pass part), pooled over arcs given one at a time
/// ([`Correlation::add_arc`]); the sum stops at the first lag below [`ACF_CUTOFF`]. Each lag's
/// sum runs over the arcs in the order given, as one loop over all of them would.
#[derive(Debug, Clone)]
pub struct Correlation {
    c0: f64,
    n0: usize,
    /// Per lag 1..=ACF_MAX_LAG (index 0 unused): Σ `a[i]·a[i-lag]` and its count.
    lag_sums: Vec<(f64, usize)>,
}

impl Default for Correlation {
    fn default() -> Self {
        Correlation {
            c0: sum_start(),
            n0: 0,
            lag_sums: vec![(0.0, 0); ACF_MAX_LAG + 1],
        }
    }
}

impl Correlation {
    /// One arc's series (arcs of fewer than two samples add nothing).
    pub fn add_arc(&mut self, arc: &[f64]) {
        if arc.len() < 2 {
            return;
        }
        let m = arc.iter().sum::<f64>() / arc.len() as f64;
        let centred: Vec<f64> = arc.iter().map(|v| v - m).collect();
        for v in &centred {
            self.c0 += v * v;
        }
        self.n0 += centred.len();
        for (lag, (s, n)) in self.lag_sums.iter_mut().enumerate().skip(1) {
            for i in lag..centred.len() {
                *s += centred[i] * centred[i - lag];
                *n += 1;
            }
        }
    }

    /// The integrated correlation time (samples) and the last lag summed; (1, 0) without data.
    pub fn finish(&self) -> (f64, usize) {
        if self.n0 == 0 || self.c0 <= 0.0 {
            return (1.0, 0);
        }
        let var0 = self.c0 / self.n0 as f64;
        let mut tau = 1.0;
        let mut last = 0;
        for (lag, &(s, n)) in self.lag_sums.iter().enumerate().skip(1) {
            if n < 10 {
                break;
            }
            let rho = s / n as f64 / var0;
            if rho < ACF_CUTOFF {
                break;
            }
            tau += 2.0 * rho;
            last = lag;
        }
        (tau, last)
    }
}

/// [`Correlation`] of arcs given at once.
pub fn integrated_correlation(arcs: &[Vec<f64>]) -> (f64, usize) {
    let mut c = Correlation::default();
    for a in arcs {
        c.add_arc(a);
    }
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use obs::TimeSystem;

    #[test]
    fn correlation_time_of_white_and_ar1() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let normal = rand_distr::StandardNormal;
        let white: Vec<Vec<f64>> = (0..20)
            .map(|_| (0..500).map(|_| rng.sample::<f64, _>(normal)).collect())
            .collect();
        let (tau, _) = integrated_correlation(&white);
        assert!((tau - 1.0).abs() < 0.1, "white: {tau}");
        // AR(1), a = 0.9: 1 + 2 Σ a^k = (1 + a)/(1 - a) = 19 (the cut at ρ < 0.05 loses
        // Σ_{k>28} 2·0.9^k ≈ 0.9).
        let a: f64 = 0.9;
        let ar: Vec<Vec<f64>> = (0..40)
            .map(|_| {
                let mut x = 0.0;
                (0..2000)
                    .map(|_| {
                        x = a * x + (1.0 - a * a).sqrt() * rng.sample::<f64, _>(normal);
                        x
                    })
                    .collect()
            })
            .collect();
        let (tau, _) = integrated_correlation(&ar);
        assert!((15.5..19.5).contains(&tau), "AR(1): {tau}");
    }

    #[test]
    fn arcs_split_at_gaps_longer_than_the_limit() {
        let t = |s: i64| Epoch::from_week_ns_native(2300, s * 1_000_000_000, TimeSystem::Gpst);
        let mut split = ArcSplitter::new(1.5);
        let opened: Vec<bool> = [0, 1, 2, 4, 5, 7]
            .iter()
            .map(|s| split.starts_arc(t(*s)))
            .collect();
        assert_eq!(opened, [true, false, false, true, false, true]);
    }

    #[test]
    fn no_data_or_constant_arcs_give_one_sample() {
        assert_eq!(integrated_correlation(&[]), (1.0, 0));
        assert_eq!(integrated_correlation(&[vec![2.0; 50]]), (1.0, 0));
        assert_eq!(integrated_correlation(&[vec![1.0]]), (1.0, 0));
    }
}
