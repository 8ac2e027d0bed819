//! Precise satellite clocks from RINEX clock files: linear interpolation between neighbouring
//! records, only across short gaps.

use std::collections::BTreeMap;

use obs::clk::ClockFile;
use obs::{Epoch, Sat};

use crate::orbit::store::MissingReason;

/// Missing records interpolation bridges: two neighbouring records of a satellite at most
/// `(MAX_BRIDGED_SAMPLES + 1)` samplings apart are interpolated; a wider gap leaves the
/// satellite without a clock inside it.
pub const MAX_BRIDGED_SAMPLES: i64 = 2;

#[derive(Debug, Clone, Default)]
struct Series {
    t_ns: Vec<i64>,
    bias_s: Vec<f64>,
    /// Largest record spacing interpolated across (ns).
    max_span_ns: i64,
}

/// Satellite clocks of one or more clock files (several days merge), ready for interpolation.
#[derive(Debug, Clone, Default)]
pub struct PreciseClocks {
    series: BTreeMap<Sat, Series>,
}

impl PreciseClocks {
    /// From read clock files. A file's sampling is its most frequent record spacing (else its
    /// `INTERVAL`); a satellite in several files bridges gaps of the coarsest one's sampling. A
    /// record at a time already given by an earlier file is left out.
    pub fn new(files: &[ClockFile]) -> PreciseClocks {
        let mut merged: BTreeMap<Sat, (BTreeMap<i64, f64>, i64)> = BTreeMap::new();
        for file in files {
            let sampling_ns = file
                .sampling_ns()
                .or_else(|| file.interval_s.map(|s| (s * 1e9).round() as i64))
                .unwrap_or(0);
            for sat in file.satellites() {
                let entry = merged.entry(sat).or_default();
                entry.1 = entry.1.max(sampling_ns);
                for s in file.series(sat).unwrap_or(&[]) {
                    entry.0.entry(s.time.gpst_ns()).or_insert(s.bias_s);
                }
            }
        }
        let series = merged
            .into_iter()
            .map(|(sat, (points, sampling_ns))| {
                let (t_ns, bias_s) = points.into_iter().unzip();
                let max_span_ns = sampling_ns.saturating_mul(MAX_BRIDGED_SAMPLES + 1);
                (
                    sat,
                    Series {
                        t_ns,
                        bias_s,
                        max_span_ns,
                    },
                )
            })
            .collect();
        PreciseClocks { series }
    }

    /// Satellites with at least one record.
    pub fn satellites(&self) -> impl Iterator<Item = Sat> + '_ {
        self.series.keys().copied()
    }

    /// Clock bias (s) and drift (s/s) of `sat` at `t`: the record at `t`, or the line through
    /// the two records around `t` when they are at most `MAX_BRIDGED_SAMPLES + 1` samplings
    /// apart. Relativistic periodic term not included (IGS convention, as SP3).
    pub fn clock(&self, sat: Sat, t: Epoch) -> Result<(f64, f64), MissingReason> {
        let none = MissingReason::NoPreciseClock { gap_s: None };
        let s = self.series.get(&sat).ok_or(none)?;
        let tn = t.gpst_ns();
        let n = s.t_ns.len();
        if n == 0 || tn < s.t_ns[0] || tn > s.t_ns[n - 1] {
            return Err(none);
        }
        // k: last record ≤ t.
        let k = s.t_ns.partition_point(|&x| x <= tn).saturating_sub(1);
        let drift_between = |a: usize, b: usize| {
            (s.bias_s[b] - s.bias_s[a]) / ((s.t_ns[b] - s.t_ns[a]) as f64 * 1e-9)
        };
        let bridged = |a: usize| s.t_ns[a + 1] - s.t_ns[a] <= s.max_span_ns;
        if s.t_ns[k] == tn {
            // On a record: the drift from a bridged neighbour, else none.
            let drift = if k + 1 < n && bridged(k) {
                drift_between(k, k + 1)
            } else if k > 0 && bridged(k - 1) {
                drift_between(k - 1, k)
            } else {
                0.0
            };
            return Ok((s.bias_s[k], drift));
        }
        if !bridged(k) {
            return Err(MissingReason::NoPreciseClock {
                gap_s: Some((s.t_ns[k + 1] - s.t_ns[k]) as f64 / 1e9),
            });
        }
        let drift = drift_between(k, k + 1);
        Ok((s.bias_s[k] + drift * (tn - s.t_ns[k]) as f64 * 1e-9, drift))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(body: &str) -> ClockFile {
        let text = format!(
            "     3.00           C                   M                   RINEX VERSION / TYPE
                                                            END OF HEADER
{body}"
        );
        obs::clk::read(text.as_bytes()).expect("valid")
    }

    fn at(hms: &str) -> Epoch {
        Epoch::parse_iso8601(&format!("2023-01-01T{hms}"), obs::TimeSystem::Gpst).expect("time")
    }

    /// 30 s records at 0, 30, 60, then 120 (one missing: bridged), then 240 (three missing: a
    /// gap), 270.
    #[test]
    fn interpolates_only_across_short_gaps() {
        let rec = |s: u32, v: &str| {
            format!(
                "AS G01  2023  1  1  0 {:2} {:2}.000000  1    {v}\n",
                s / 60,
                s % 60
            )
        };
        let body = [
            rec(0, "0.100000000000E-03"),
            rec(30, "0.100000300000E-03"),
            rec(60, "0.100000600000E-03"),
            rec(120, "0.100001200000E-03"),
            rec(240, "0.100002400000E-03"),
            rec(270, "0.100002700000E-03"),
        ]
        .concat();
        let clocks = PreciseClocks::new(&[file(&body)]);
        let g01 = Sat::parse("G01").expect("id");
        let close = |a: f64, b: f64| (a - b).abs() < 1e-18;
        // On a record; 10 s after 0 (1e-11 s/s drift, by hand: 1e-4 + 1e-10); inside the bridged
        // 60-120 s gap.
        let (c, d) = clocks.clock(g01, at("00:00:00")).expect("record");
        assert!(close(c, 1e-4) && (d - 1e-11).abs() < 1e-20, "{c} {d}");
        let (c, _) = clocks.clock(g01, at("00:00:10")).expect("interpolated");
        assert!(close(c, 1.000001e-4), "{c}");
        let (c, _) = clocks.clock(g01, at("00:01:30")).expect("bridged");
        assert!(close(c, 1.000009e-4), "{c}");
        // Inside the 120 s gap (3 records missing): no clock, and why.
        assert_eq!(
            clocks.clock(g01, at("00:03:00")),
            Err(MissingReason::NoPreciseClock { gap_s: Some(120.0) })
        );
        // The records around the gap still serve.
        assert!(clocks.clock(g01, at("00:02:00")).is_ok());
        assert!(clocks.clock(g01, at("00:04:00")).is_ok());
        // Outside the records, or another satellite.
        let none = Err(MissingReason::NoPreciseClock { gap_s: None });
        assert_eq!(clocks.clock(g01, at("00:04:31")), none);
        assert_eq!(
            clocks.clock(Sat::parse("G02").expect("id"), at("00:00:10")),
            none
        );
    }
}
