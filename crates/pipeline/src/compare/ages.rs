//! The restarted-filter check per filter age of a run's own data (`compare`).

use serde::Serialize;

use crate::run::RunArgs;

/// One model's ratio of one filter-age class, elevation bins pooled (`smooth::PooledRatio`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AgeRatio {
    /// (start, epoch) samples.
    pub samples: u64,
    /// Arcs contributing (the independent units).
    pub arcs: u64,
    /// Empirical / predicted σ.
    pub ratio: Option<f64>,
    /// Its standard error (arcs as units).
    pub ratio_se: Option<f64>,
    /// Enough arcs and a small enough standard error to judge.
    pub judged: bool,
    /// `ok`, `over-bound` or `under-bound`.
    pub verdict: Option<&'static str>,
}

impl AgeRatio {
    /// The figures of a pooled ratio.
    pub fn of(p: &smooth::PooledRatio) -> AgeRatio {
        AgeRatio {
            samples: p.samples,
            arcs: p.arcs,
            ratio: p.ratio,
            ratio_se: p.ratio_se,
            judged: p.judged,
            verdict: p.verdict.map(|v| v.as_str()),
        }
    }
}

/// The restarted-filter check of one model and filter-age class, for both σ models.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgeRow {
    /// `G C1C+C2W iono-free`: the data's model key.
    pub model: String,
    /// `1`, `2-4`, `5-10`, `>10`.
    pub age_class: String,
    /// Against the propagated σ.
    pub propagated: AgeRatio,
    /// Against the elevation-only σ the `elevation` mode weights with.
    pub elevation: Option<AgeRatio>,
}

/// The restarted-filter check (smooth::RestartedCheck, docs/calibration.md) of this run's table
/// on the run's own observation file, elevation bins pooled per filter age: the propagated σ
/// and the elevation-only σ the `elevation` mode uses (the table's direct calibration when it
/// was made at the run's interval and T, else the model's converged σ, as the engine); with
/// the notes of the check (a model the table lacks), one line each.
pub fn restarted_by_age(
    args: &RunArgs,
    interval_s: f64,
) -> anyhow::Result<(Vec<AgeRow>, Vec<String>)> {
    use crate::run::{expand_inputs, FileKind, Navigation};
    use crate::validate::{check_arcs, Window};
    let systems = crate::run::run_systems(args)?;
    let combination: stochastic::Combination = args
        .combination
        .parse()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))?;
    let table = crate::run::load_table(args.calibration.as_deref())?;
    let store = Navigation::load(&expand_inputs(&args.nav, FileKind::Navigation)?, &systems)?.store;
    let precise = crate::run::load_precise(args.sp3.as_deref(), &args.clk)?;
    let orbits: &dyn pvt::OrbitSource = match &precise {
        Some(p) => p,
        None => &store,
    };
    let window = Window::parse(None, None)?;
    let mut arcs = Vec::new();
    for path in expand_inputs(&args.obs, FileKind::Observation)? {
        let file = crate::calibrate::read_arcs(&path, orbits, &systems, combination, window)?;
        arcs.extend(file.arcs);
    }
    let mut config = smooth::CheckConfig::new(interval_s, args.smoothing_s);
    config.form = crate::run::parse_form(&args.propagator)?;
    config.sigma_phase_m = args.sigma_phase_m;
    config.direct_converged =
        !pvt::engine::direct_calibration_applies(&table, interval_s, args.smoothing_s);
    let (check, no_model) = check_arcs(&table, &arcs, config)?;
    let notes = no_model
        .iter()
        .map(|key| format!("warning: the table has no model for {key}: its arcs are not checked"))
        .collect();
    let mut rows = Vec::new();
    for m in check.models() {
        for c in m.age_classes() {
            rows.push(AgeRow {
                model: m.key().to_string(),
                age_class: c.class.label().to_string(),
                propagated: AgeRatio::of(&c.propagated),
                elevation: c.direct.as_ref().map(AgeRatio::of),
            });
        }
    }
    Ok((rows, notes))
}
