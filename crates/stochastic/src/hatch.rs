//! The Hatch weight of ALGORITHM.md §1: its one definition, for the filter (`smooth`) and for
//! the calibration's recursions on code-minus-carrier ([`crate::converged_smoothed_cmc`],
//! [`crate::for_each_restarted_smoothing`]).

/// The Hatch weight w_k = max(1/k, dt/T), clamped to 1 (k ≥ 1; `k = 0` is treated as 1).
#[inline]
pub fn hatch_weight(k: u32, dt_s: f64, smoothing_s: f64) -> f64 {
    let inv_k = 1.0 / f64::from(k.max(1));
    inv_k.max(dt_s / smoothing_s).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weight_follows_one_over_k_then_dt_over_t() {
        assert_eq!(hatch_weight(0, 1.0, 100.0), 1.0);
        assert_eq!(hatch_weight(1, 1.0, 100.0), 1.0);
        assert_eq!(hatch_weight(4, 1.0, 100.0), 0.25);
        assert_eq!(hatch_weight(100, 1.0, 100.0), 0.01);
        assert_eq!(hatch_weight(500, 1.0, 100.0), 0.01);
        assert_eq!(hatch_weight(3, 300.0, 100.0), 1.0);
    }
}
