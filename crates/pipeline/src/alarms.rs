//! The integrity columns `live` adds after `solve`'s ([`Alarms`], [`LiveRow`]),
//! docs/output.md and docs/realtime.md.

use obs::Sat;

use crate::rows::{Cell, Columns, OutputRow};
use crate::run::Row;

/// A line of sight check of `live` at a known position (`monitor`'s range-domain test).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LosCheck {
    /// Lines of sight tested.
    pub monitored: usize,
    /// Those whose residual is beyond K·σ.
    pub alarms: Vec<Sat>,
    /// The largest |residual / σ| (finite ones).
    pub max_abs_normalised: Option<f64>,
}

/// The alarms of one epoch: the residual test of the position solution (fault detected: a
/// satellite excluded, or a fault not excluded), the protection levels against the alert
/// limits, and, at a known position, the range-domain test of every line of sight.
#[derive(Debug, Default, PartialEq)]
pub struct Alarms {
    /// A fault detected (excluded or not).
    pub fault_detected: Option<bool>,
    /// The residual test statistic.
    pub test_statistic: Option<f64>,
    /// Its threshold.
    pub test_threshold: Option<f64>,
    /// HPL above HAL.
    pub hpl_exceeds_hal: Option<bool>,
    /// VPL above VAL.
    pub vpl_exceeds_val: Option<bool>,
    /// The range-domain test, at a known position.
    pub los: Option<LosCheck>,
}

impl Alarms {
    /// The alarms of `row` against the alert limits HAL, VAL (m), with the range-domain test.
    pub fn of(row: &Row, (hal_m, val_m): (f64, f64), los: Option<LosCheck>) -> Alarms {
        let r = &row.result;
        let not_excluded = matches!(
            r.status,
            pvt::engine::EpochStatus::Failed(pvt::SolveError::FaultNotExcluded { .. })
        );
        let mut a = Alarms {
            los,
            ..Alarms::default()
        };
        match &r.solution {
            Some(sol) => {
                a.fault_detected = Some(sol.excluded.is_some() || not_excluded);
                a.test_statistic = Some(sol.test.statistic).filter(|v| v.is_finite());
                a.test_threshold = sol.test.threshold.filter(|v| v.is_finite());
                a.hpl_exceeds_hal = Some(sol.hpl_m > hal_m);
                a.vpl_exceeds_val = Some(sol.vpl_m > val_m);
            }
            None => a.fault_detected = not_excluded.then_some(true),
        }
        a
    }
}

impl Alarms {
    /// The column names.
    pub fn columns() -> Vec<&'static str> {
        Alarms::default()
            .cells()
            .into_iter()
            .map(|(name, _)| name)
            .collect()
    }
}

impl Columns for Alarms {
    fn cells(&self) -> Vec<(&'static str, Cell)> {
        let flag = |v: Option<bool>| v.map_or(Cell::Empty, Cell::Flag);
        let real = |v: Option<f64>| v.map_or(Cell::Empty, |v| Cell::Real(v, 3));
        let los = self.los.as_ref();
        vec![
            ("fault_detected", flag(self.fault_detected)),
            ("test_statistic", real(self.test_statistic)),
            ("test_threshold", real(self.test_threshold)),
            ("hpl_exceeds_hal", flag(self.hpl_exceeds_hal)),
            ("vpl_exceeds_val", flag(self.vpl_exceeds_val)),
            (
                "los_monitored",
                los.map_or(Cell::Empty, |l| Cell::Int(l.monitored as i64)),
            ),
            (
                "los_alarms",
                Cell::List(
                    los.map(|l| l.alarms.iter().map(Sat::to_string).collect())
                        .unwrap_or_default(),
                ),
            ),
            (
                "max_abs_normalised",
                real(los.and_then(|l| l.max_abs_normalised)),
            ),
        ]
    }
}

/// A row of `live`: `solve`'s columns, then the alarms.
pub struct LiveRow<'a> {
    /// The epoch.
    pub row: &'a OutputRow,
    /// Its alarms.
    pub alarms: &'a Alarms,
}

impl Columns for LiveRow<'_> {
    fn cells(&self) -> Vec<(&'static str, Cell)> {
        let mut c = self.row.cells();
        c.extend(self.alarms.cells());
        c
    }
}
