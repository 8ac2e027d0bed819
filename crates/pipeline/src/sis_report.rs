//! `solve --estimate-sis`: the σ_SIS estimate of `pvt::sis_vce` as text and JSON.

use std::fmt::Write as _;

use pvt::engine::SisSigma;
use pvt::sis_vce::{EstimateStatus, GroupEstimate, SisEstimate};
use serde_json::{json, Value};

/// A finite number as JSON, `null` otherwise.
fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn status_word(g: &GroupEstimate) -> &'static str {
    match g.status {
        EstimateStatus::Estimated => "estimated",
        EstimateStatus::TooFewSatellites => "too-few-satellites",
    }
}

/// One table row per group: satellites, lines, estimate with its 95 % interval, the table's σ.
pub fn text(title: &str, e: &SisEstimate) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{title}: {} epochs ({} after an exclusion); 95 % intervals from the \
         delete-one-satellite jackknife",
        e.epochs, e.epochs_with_exclusion
    );
    let _ = writeln!(
        s,
        "  group   sats   lines  mean r_i  sigma_sis_m  95 % interval   table_m  verdict"
    );
    for g in &e.groups {
        let name = g.group.name();
        match g.status {
            EstimateStatus::Estimated => {
                let (lo, hi) = g.sigma_interval_m();
                let verdict = if g.table_sigma_m < lo {
                    "table below the interval"
                } else if g.table_sigma_m > hi {
                    "table above the interval"
                } else {
                    "table inside the interval"
                };
                let _ = writeln!(
                    s,
                    "  {name:<7} {:>4} {:>7}  {:>8.3}  {:>11.3}  [{lo:.3}, {hi:.3}]  {:>7.3}  {verdict}",
                    g.satellites, g.lines, g.mean_redundancy, g.sigma_m(), g.table_sigma_m
                );
            }
            EstimateStatus::TooFewSatellites => {
                let _ = writeln!(
                    s,
                    "  {name:<7} {:>4} {:>7}  {:>8.3}  {:>11}  {:>14}  {:>7.3}  fewer than {} satellites: table kept",
                    g.satellites,
                    g.lines,
                    g.mean_redundancy,
                    "n/a",
                    "n/a",
                    g.table_sigma_m,
                    pvt::sis_vce::MIN_SATELLITES
                );
            }
        }
    }
    s
}

/// The estimate as JSON; `applied` is the σ table the run was weighted with afterwards (apply).
pub fn json_value(e: &SisEstimate, applied: Option<&SisSigma>) -> Value {
    let groups: Vec<Value> = e
        .groups
        .iter()
        .map(|g| {
            let estimated = g.status == EstimateStatus::Estimated;
            let (lo, hi) = g.sigma_interval_m();
            let (vlo, vhi) = g.variance_interval_m2();
            let or_null = |x: f64| if estimated { num(x) } else { Value::Null };
            json!({
                "group": g.group.name(),
                "satellites": g.satellites,
                "lines": g.lines,
                "mean_redundancy": num(g.mean_redundancy),
                "status": status_word(g),
                "variance_m2": or_null(g.variance_m2),
                "variance_se_m2": or_null(g.variance_se_m2),
                "dof": if estimated { json!(g.dof()) } else { Value::Null },
                "variance_lo_m2": or_null(vlo),
                "variance_hi_m2": or_null(vhi),
                "sigma_m": or_null(g.sigma_m()),
                "sigma_lo_m": or_null(lo),
                "sigma_hi_m": or_null(hi),
                "table_sigma_m": num(g.table_sigma_m),
                "applied_sigma_m": applied.map_or(Value::Null, |a| num(g.group.table_sigma_m(a))),
            })
        })
        .collect();
    json!({
        "epochs": e.epochs,
        "epochs_with_exclusion": e.epochs_with_exclusion,
        "min_satellites": pvt::sis_vce::MIN_SATELLITES,
        "interval": "95 %: theta nu / chi2_nu quantiles, nu = min(2 theta^2 / SE^2, satellites - 1), SE the delete-one-satellite jackknife",
        "groups": groups,
    })
}

/// `--sis-sigma` items that set every estimated group to its applied value.
pub fn sis_sigma_items(e: &SisEstimate, applied: &SisSigma) -> Vec<String> {
    e.groups
        .iter()
        .filter(|g| g.status == EstimateStatus::Estimated)
        .map(|g| format!("{}={}", g.group.name(), g.group.table_sigma_m(applied)))
        .collect()
}
