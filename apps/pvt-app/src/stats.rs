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
    let misleading_h = h.iter().zip(pls_m).filter(|(h, pl)| **h > pl.0).count();
    let misleading_v = v.iter().zip(pls_m).filter(|(v, pl)| **v > pl.1).count();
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
}
