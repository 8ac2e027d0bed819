//! A run's summary as data: the compact record kept of each epoch ([`Compact`]), and
//! [`RunSummary`] (availability, statuses, lines of sight used per constellation, protection
//! levels, exclusions, accuracy against a truth), with the one-screen text `solve` and `live`
//! print.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use obs::Constellation;

use crate::run::{Row, RunMeta};
use crate::stats::{accuracy, Accuracy};

/// What the summary and the plots keep of an epoch (the rows themselves are written out as
/// they come: memory stays flat in the file's length).
#[derive(Debug, Clone, Copy)]
pub struct Compact {
    /// Seconds since the first epoch.
    pub t_s: f64,
    /// Status word.
    pub status: &'static str,
    /// (HPL, VPL, lines used, excluded) of a solution.
    pub solution: Option<(f64, f64, usize, bool)>,
    /// ENU error against the truth (m).
    pub error_enu_m: Option<[f64; 3]>,
    /// Lines of sight the solution used, per constellation ([`Constellation::index`]; saturates
    /// at 255).
    pub used_by_system: [u8; 7],
}

impl Compact {
    /// The compact record of a row, `t0` the run's first epoch.
    pub fn of(row: &Row, t0: obs::Epoch) -> Compact {
        let mut used_by_system = [0u8; 7];
        if let Some(sol) = &row.result.solution {
            for line in sol.used.iter().filter_map(|&i| row.result.lines.get(i)) {
                let n = &mut used_by_system[line.sat.system.index()];
                *n = n.saturating_add(1);
            }
        }
        Compact {
            t_s: row.result.time.seconds_since(t0),
            status: row.result.status.word(),
            solution: row
                .result
                .solution
                .as_ref()
                .map(|s| (s.hpl_m, s.vpl_m, s.used.len(), s.excluded.is_some())),
            error_enu_m: row.error_enu_m,
            used_by_system,
        }
    }
}

/// Protection levels and lines of sight over the solved epochs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Solved {
    /// Mean lines of sight used.
    pub sats_mean: f64,
    /// Mean and largest HPL (m).
    pub hpl_mean_m: f64,
    /// Largest HPL (m).
    pub hpl_max_m: f64,
    /// Mean VPL (m).
    pub vpl_mean_m: f64,
    /// Largest VPL (m).
    pub vpl_max_m: f64,
    /// Epochs with a satellite excluded.
    pub exclusions: usize,
    /// Mean lines of sight used per constellation that has any.
    pub used_by_system: Vec<(Constellation, f64)>,
}

/// The summary of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// Epochs.
    pub epochs: usize,
    /// Epochs with a solution.
    pub solved: usize,
    /// Epochs per status word.
    pub statuses: BTreeMap<&'static str, usize>,
    /// Over the solved epochs (none solved: `None`).
    pub over_solved: Option<Solved>,
    /// Against the truth (`None` without a truth; `Some(None)` with no solved epoch).
    pub accuracy: Option<Option<Accuracy>>,
    /// Records the reader skipped.
    pub skipped: usize,
}

impl RunSummary {
    /// The summary of the compact records of a run.
    pub fn of(rows: &[Compact], meta: &RunMeta) -> RunSummary {
        let solved: Vec<(f64, f64, usize, bool)> = rows.iter().filter_map(|r| r.solution).collect();
        let mut statuses: BTreeMap<&'static str, usize> = BTreeMap::new();
        for r in rows {
            *statuses.entry(r.status).or_default() += 1;
        }
        let over_solved = (!solved.is_empty()).then(|| {
            let k = solved.len() as f64;
            Solved {
                sats_mean: solved.iter().map(|x| x.2 as f64).sum::<f64>() / k,
                hpl_mean_m: solved.iter().map(|x| x.0).sum::<f64>() / k,
                hpl_max_m: solved.iter().map(|x| x.0).fold(0.0, f64::max),
                vpl_mean_m: solved.iter().map(|x| x.1).sum::<f64>() / k,
                vpl_max_m: solved.iter().map(|x| x.1).fold(0.0, f64::max),
                exclusions: solved.iter().filter(|x| x.3).count(),
                used_by_system: used_by_system_means(rows),
            }
        });
        let accuracy = meta.truth_ecef_m.is_some().then(|| {
            let (errors, pls) = errors_and_pls(rows);
            accuracy(&errors, &pls)
        });
        RunSummary {
            epochs: rows.len(),
            solved: solved.len(),
            statuses,
            over_solved,
            accuracy,
            skipped: meta.skipped,
        }
    }

    /// Solved epochs in % of all (0 without epochs).
    pub fn solved_pct(&self) -> f64 {
        100.0 * self.solved as f64 / self.epochs.max(1) as f64
    }

    /// The one-screen text printed at the end of a run.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "epochs {}, solved {} ({:.1} %)",
            self.epochs,
            self.solved,
            self.solved_pct()
        );
        let statuses: Vec<String> = self
            .statuses
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        let _ = writeln!(s, "status: {}", statuses.join(", "));
        match &self.over_solved {
            Some(o) => {
                let _ = writeln!(
                    s,
                    "lines of sight used {:.1} per epoch; HPL mean {:.2} m (max {:.2}); VPL mean {:.2} m (max {:.2}); exclusions {}",
                    o.sats_mean, o.hpl_mean_m, o.hpl_max_m, o.vpl_mean_m, o.vpl_max_m, o.exclusions
                );
                if o.used_by_system.len() > 1 {
                    let _ = writeln!(
                        s,
                        "lines of sight used per epoch by constellation: {}",
                        used_by_system_text(&o.used_by_system, ", ")
                    );
                }
            }
            None => {
                let _ = writeln!(s, "no solved epoch: lines of sight used, HPL, VPL n/a");
            }
        }
        match &self.accuracy {
            Some(Some(a)) => {
                let _ = writeln!(
                    s,
                    "against truth: H rms {:.3} m, V rms {:.3} m, H95 {:.3} m, V95 {:.3} m; misleading H {}, V {}",
                    a.h_rms_m, a.v_rms_m, a.h95_m, a.v95_m, a.misleading_h, a.misleading_v
                );
            }
            Some(None) => {
                let _ = writeln!(
                    s,
                    "against truth: H rms n/a, V rms n/a, H95 n/a, V95 n/a (no solved epoch)"
                );
            }
            None => {}
        }
        if self.skipped > 0 {
            let _ = writeln!(s, "records skipped by the reader: {}", self.skipped);
        }
        s
    }
}

/// Mean lines of sight used per solved epoch, per constellation that has any.
pub fn used_by_system_means(rows: &[Compact]) -> Vec<(Constellation, f64)> {
    let solved: Vec<&Compact> = rows.iter().filter(|r| r.solution.is_some()).collect();
    if solved.is_empty() {
        return Vec::new();
    }
    Constellation::ALL
        .into_iter()
        .filter_map(|sys| {
            let total: u64 = solved
                .iter()
                .map(|r| u64::from(r.used_by_system[sys.index()]))
                .sum();
            (total > 0).then(|| (sys, total as f64 / solved.len() as f64))
        })
        .collect()
}

/// [`used_by_system_means`] as text: `G 8.7, R 6.0` (`sep` between constellations).
pub fn used_by_system_text(means: &[(Constellation, f64)], sep: &str) -> String {
    means
        .iter()
        .map(|(sys, n)| format!("{} {n:.1}", sys.letter()))
        .collect::<Vec<_>>()
        .join(sep)
}

/// ENU errors and (HPL, VPL) of the solved epochs that have a truth.
pub fn errors_and_pls(rows: &[Compact]) -> (Vec<[f64; 3]>, Vec<(f64, f64)>) {
    rows.iter()
        .filter_map(|r| Some((r.error_enu_m?, r.solution.map(|s| (s.0, s.1))?)))
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn compact(status: &'static str, solution: Option<(f64, f64, usize, bool)>) -> Compact {
        let mut used_by_system = [0u8; 7];
        if let Some(s) = solution {
            used_by_system[Constellation::Gps.index()] = 4;
            used_by_system[Constellation::Galileo.index()] = (s.2 - 4) as u8;
        }
        Compact {
            t_s: 0.0,
            status,
            solution,
            error_enu_m: solution.map(|_| [3.0, 4.0, -1.0]),
            used_by_system,
        }
    }

    #[test]
    fn summary_of_two_solved_epochs_and_one_failure() {
        let rows = [
            compact("ok", Some((10.0, 20.0, 8, false))),
            compact("ok", Some((6.0, 12.0, 6, true))),
            compact("too-few-satellites", None),
        ];
        let meta = RunMeta {
            header: obs::ObsHeader::new_v3(),
            truth_ecef_m: Some([0.0; 3]),
            signals: Vec::new(),
            skipped: 0,
            notes: Vec::new(),
            interval_s: None,
        };
        let s = RunSummary::of(&rows, &meta);
        assert_eq!((s.epochs, s.solved), (3, 2));
        let o = s.over_solved.as_ref().expect("solved epochs");
        assert_eq!((o.sats_mean, o.hpl_mean_m, o.vpl_max_m), (7.0, 8.0, 20.0));
        assert_eq!(o.exclusions, 1);
        assert_eq!(
            o.used_by_system,
            vec![(Constellation::Gps, 4.0), (Constellation::Galileo, 3.0)]
        );
        let a = s.accuracy.clone().flatten().expect("a truth");
        // Horizontal error 5 m: above the HPL 10 m? no; above 6 m? no: none misleading.
        assert_eq!((a.h95_m, a.misleading_h, a.misleading_v), (5.0, 0, 0));
        let text = s.text();
        assert!(
            text.starts_with("epochs 3, solved 2 (66.7 %)\nstatus: ok 2, too-few-satellites 1\n")
        );
        assert!(text.contains("by constellation: G 4.0, E 3.0"));
    }
}
