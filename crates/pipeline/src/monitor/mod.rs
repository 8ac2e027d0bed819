//! `monitor`: range-domain integrity monitoring at a known station, run over files. The
//! statistics are `pvt::monitor`'s; this module streams the epochs, builds the settings from the
//! options and the calibration table, spills the residuals and gathers the summary as data.

mod options;
mod spilled;
mod summary;

use std::collections::BTreeMap;

use anyhow::bail;
use obs::Constellation;
use pvt::monitor::{epoch_residuals, Residual, Settings, Skips};
use stochastic::{Combination, ModelParams};

use pvt::engine::Weighting;

use crate::run::{
    expand_inputs, load_table, parse_systems, run_streaming, FileKind, Navigation, Row, RunArgs,
    RunMeta,
};

pub use options::{monitor, MonitorArgs, MonitorData, Monitored};
pub use spilled::Spilled;
pub use summary::{summarise, BinSummary, Summary, SystemSummary, AGE_CLASSES, ELEVATION_BIN_DEG};

/// The error model per constellation at 0..=90° (1° steps) from the calibration table, as
/// the engine chooses it.
fn error_models(
    args: &RunArgs,
    signals: &[(Constellation, String)],
) -> anyhow::Result<BTreeMap<Constellation, Vec<ModelParams>>> {
    let table = load_table(args.calibration.as_deref())?;
    let combination: Combination = args
        .combination
        .parse()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))?;
    let mut out = BTreeMap::new();
    for (sys, label) in signals {
        let model = table
            .model_or_fallback(sys.letter(), label, combination)
            .or_else(|| table.model_or_fallback(sys.letter(), label, Combination::DivergenceFree));
        if let Some(m) = model {
            let em = m.error_model();
            let v = (0..=90).map(|d| em.params_at_deg(f64::from(d))).collect();
            out.insert(*sys, v);
        }
    }
    Ok(out)
}

/// What a monitor run leaves for the summary, the tables and the plots.
pub struct MonitorRun {
    /// The run's metadata.
    pub meta: RunMeta,
    /// The residual settings and the station position, from the first epoch (`None`
    /// without an epoch).
    pub settings: Option<(Settings, [f64; 3])>,
    /// Every residual, on disk.
    pub spilled: Spilled,
    /// The lines of sight without a residual, by reason.
    pub skips: Skips,
    /// Epochs of the run.
    pub epochs: usize,
}

/// Runs the monitor of run options `run` at alarm threshold `k_alarm` over the observation
/// file: every residual is given to `on_residual` as it is computed (residuals.csv) and
/// spilled for the summary ([`summarise`]); memory stays flat in file length.
pub fn monitor_run(
    run: &RunArgs,
    k_alarm: f64,
    on_residual: &mut dyn FnMut(&Residual) -> anyhow::Result<()>,
) -> anyhow::Result<MonitorRun> {
    let mut settings: Option<(Settings, [f64; 3])> = None;
    let mut spilled = Spilled::default();
    let mut skips = Skips::default();
    let mut epochs = 0usize;
    let mut of_epoch: Vec<Residual> = Vec::new();
    let meta = run_streaming(run, Weighting::Propagated, true, &mut |meta, row| {
        epochs += 1;
        if settings.is_none() {
            settings = Some(monitor_settings(run, k_alarm, meta)?);
        }
        let Some((s, truth)) = &settings else {
            return Ok(());
        };
        of_epoch.clear();
        epoch_residuals(&row.result, *truth, s, &mut skips, &mut of_epoch);
        for r in &of_epoch {
            on_residual(r)?;
            spilled.push(r)?;
        }
        Ok(())
    })?;
    Ok(MonitorRun {
        meta,
        settings,
        spilled,
        skips,
        epochs,
    })
}

/// The residual settings, from the first epoch's run metadata, and the station position.
fn monitor_settings(
    run: &RunArgs,
    k_alarm: f64,
    meta: &RunMeta,
) -> anyhow::Result<(Settings, [f64; 3])> {
    let Some(truth) = meta.truth_ecef_m else {
        bail!("monitor needs the station position: give --truth X,Y,Z or --truth-csv FILE");
    };
    let combination: Combination = run
        .combination
        .parse()
        .map_err(|e| anyhow::anyhow!("--combination: {e}"))?;
    let klobuchar = match combination {
        Combination::IonoFree => None,
        _ => Navigation::load(
            &expand_inputs(&run.nav, FileKind::Navigation)?,
            &parse_systems(&run.systems)?,
        )?
        .klobuchar_at(meta.header.time_of_first_obs),
    };
    Ok((settings(run, k_alarm, meta, klobuchar)?, truth))
}

/// The residual settings of run options `run`, alarm threshold `k_alarm` and the signals of
/// `meta`.
fn settings(
    run: &RunArgs,
    k_alarm: f64,
    meta: &RunMeta,
    klobuchar: Option<([f64; 4], [f64; 4])>,
) -> anyhow::Result<Settings> {
    Ok(Settings {
        k_alarm,
        mask_rad: run.elevation_mask_deg.to_radians(),
        tropo_zenith_sigma_m: run.tropo_zenith_sigma_m,
        iono_residual_share: run.iono_residual_share,
        klobuchar,
        models: error_models(run, &meta.signals)?,
    })
}

/// The range-domain statistic of `monitor` epoch by epoch, for another command (`live`): the
/// same residuals, σ and alarms ([`epoch_residuals`]) as `monitor` computes, at the known
/// position.
pub struct LosMonitor {
    settings: Settings,
    truth_ecef_m: [f64; 3],
    skips: Skips,
    residuals: Vec<Residual>,
}

impl LosMonitor {
    /// The monitor of a run with options `run`, alarm threshold `k_alarm` (|r| > K·σ), the
    /// signals and truth of `meta`, and the Klobuchar coefficients when the combination
    /// carries ionosphere. `None` without a known position.
    pub fn new(
        run: &RunArgs,
        k_alarm: f64,
        meta: &RunMeta,
        klobuchar: Option<([f64; 4], [f64; 4])>,
    ) -> anyhow::Result<Option<LosMonitor>> {
        let Some(truth_ecef_m) = meta.truth_ecef_m else {
            return Ok(None);
        };
        Ok(Some(LosMonitor {
            settings: settings(run, k_alarm, meta, klobuchar)?,
            truth_ecef_m,
            skips: Skips::default(),
            residuals: Vec::new(),
        }))
    }

    /// The residuals of the lines of sight of one epoch (those monitored).
    pub fn epoch(&mut self, row: &Row) -> &[Residual] {
        self.residuals.clear();
        epoch_residuals(
            &row.result,
            self.truth_ecef_m,
            &self.settings,
            &mut self.skips,
            &mut self.residuals,
        );
        &self.residuals
    }
}

/// The run's interval, learnt from the epochs ([`obs::interval`]); a file of one epoch has no
/// spacing, and any value does.
pub fn nominal_interval_s(meta: &RunMeta) -> f64 {
    meta.interval_s.unwrap_or(1.0)
}
