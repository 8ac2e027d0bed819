//! `validate` and `calibrate --check`: the restarted-filter check of a calibration table on
//! code-minus-carrier arcs (`smooth::RestartedCheck`, docs/calibration.md), its epoch window,
//! its verdict and its report as text and JSON.

mod args;
mod report;

use std::collections::BTreeSet;

use anyhow::{bail, Context};
use smooth::{ArcCheck, CheckConfig, RestartedCheck, UNDER_BOUND_RATIO};
use stochastic::CalibrationTable;

pub use args::{validate, ValidateArgs, Validation, MAX_SIGMA_PHASE_M};
pub use report::{report_json, report_text};

/// A judged cell under-bounds: the exit status is 1 (not 2: the input was fine).
#[derive(Debug)]
pub struct UnderBound {
    /// Judged cells with ratio > 1.15.
    pub cells: usize,
}

impl std::fmt::Display for UnderBound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} judged cell(s) under-bound (empirical / propagated σ > {UNDER_BOUND_RATIO}): the \
             table promises a smaller error than the data have",
            self.cells
        )
    }
}

impl std::error::Error for UnderBound {}

/// An epoch window in GPST nanoseconds: [from, to).
#[derive(Debug, Clone, Copy, Default)]
pub struct Window {
    from_ns: Option<i64>,
    to_ns: Option<i64>,
}

impl Window {
    /// From the `--from` / `--to` options.
    pub fn parse(from: Option<&str>, to: Option<&str>) -> anyhow::Result<Window> {
        let one = |name: &str, v: Option<&str>| -> anyhow::Result<Option<i64>> {
            v.map(|s| {
                obs::Epoch::parse_iso8601(s, obs::TimeSystem::Gpst)
                    .map(|e| e.gpst_ns())
                    .with_context(|| {
                        format!(
                            "{name} {s:?}: expected an ISO 8601 time such as 2024-01-01T12:07:30"
                        )
                    })
            })
            .transpose()
        };
        let w = Window {
            from_ns: one("--from", from)?,
            to_ns: one("--to", to)?,
        };
        if let (Some(a), Some(b)) = (w.from_ns, w.to_ns) {
            if b <= a {
                bail!("--to must be later than --from");
            }
        }
        Ok(w)
    }

    /// Whether an epoch is inside.
    pub fn contains(&self, t: obs::Epoch) -> bool {
        let ns = t.gpst_ns();
        self.from_ns.is_none_or(|a| ns >= a) && self.to_ns.is_none_or(|b| ns < b)
    }
}

/// The check of `table` on `arcs`, and the model keys of the arcs the table has no model for
/// (those arcs are not checked).
pub fn check_arcs<'a>(
    table: &CalibrationTable,
    arcs: impl IntoIterator<Item = &'a pvt::cmc::CmcArc>,
    config: CheckConfig,
) -> anyhow::Result<(RestartedCheck, BTreeSet<String>)> {
    let mut check = RestartedCheck::new(config).context("check settings")?;
    let mut no_model = BTreeSet::new();
    for arc in arcs {
        let r = check
            .add_arc(table, &arc.key, &arc.samples)
            .with_context(|| format!("{} arc", arc.sat))?;
        if r == ArcCheck::NoModel {
            no_model.insert(arc.key.to_string());
        }
    }
    Ok((check, no_model))
}

/// [`check_arcs`], with a warning on stderr for the arcs the table has no model for.
pub fn check_arcs_noting<'a>(
    table: &CalibrationTable,
    arcs: impl IntoIterator<Item = &'a pvt::cmc::CmcArc>,
    config: CheckConfig,
) -> anyhow::Result<RestartedCheck> {
    let (check, no_model) = check_arcs(table, arcs, config)?;
    for key in no_model {
        eprintln!("pvt-app: warning: the table has no model for {key}: its arcs are not checked");
    }
    Ok(check)
}

/// Ok, or [`UnderBound`] when a judged cell or a judged age class (bins pooled) under-bounds.
pub fn verdict_result(check: &RestartedCheck) -> anyhow::Result<()> {
    let (_, _, under) = check.verdict_counts();
    let (_, _, under_pooled) = check.age_class_verdict_counts();
    if under + under_pooled > 0 {
        return Err(UnderBound {
            cells: under + under_pooled,
        }
        .into());
    }
    Ok(())
}
