//! One calibration pooled over observation files, as data: the arcs of every file, the table,
//! its report and the `--check`; nothing is written (the CLI writes the table, the check and
//! the plots).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use pvt::cmc::CmcArc;
use pvt::{EphemerisStore, OrbitSource, PreciseOrbits};
use stochastic::{ArcUse, CalibrationAccumulator, Combination, ModelKey};

use super::{glonass_pooling_report, read_arcs, table_report, CalibrateArgs, Outcome};
use crate::run::{expand_inputs, FileKind, Navigation};
use crate::validate::Window;

/// The orbits giving the elevations: the broadcast ephemerides, or the precise orbits when
/// given.
pub struct Orbits {
    store: EphemerisStore,
    precise: Option<PreciseOrbits>,
}

impl Orbits {
    /// The navigation files (merged, `systems` only) and the optional SP3 and clock files.
    pub fn load(
        nav: &[PathBuf],
        sp3: Option<&Path>,
        clk: &[PathBuf],
        systems: &[obs::Constellation],
    ) -> anyhow::Result<Orbits> {
        let store = Navigation::load(&expand_inputs(nav, FileKind::Navigation)?, systems)?.store;
        let precise = crate::run::load_precise(sp3, clk)?;
        Ok(Orbits { store, precise })
    }

    /// The source of the satellite states: the precise orbits when given.
    pub fn source(&self) -> &(dyn OrbitSource + Sync) {
        match &self.precise {
            Some(p) => p,
            None => &self.store,
        }
    }
}

/// The arcs of several files, which must share one epoch interval.
pub struct PooledArcs {
    /// Every file's arcs, file after file.
    pub arcs: Vec<CmcArc>,
    /// The common epoch interval (s).
    pub interval_s: f64,
    /// Observation epochs read.
    pub epochs: u64,
    /// Code-minus-carrier samples.
    pub samples: u64,
    /// The first file's observation header.
    pub header: obs::ObsHeader,
}

/// The arcs of `paths` inside `window`; `on_file` gets each file's report lines as it is read.
/// A file at another interval than the first is refused, the message ending with `remedy`.
pub fn pool_arcs(
    paths: &[PathBuf],
    orbits: &dyn OrbitSource,
    systems: &[obs::Constellation],
    combination: Combination,
    window: Window,
    remedy: &str,
    mut on_file: impl FnMut(&str),
) -> anyhow::Result<PooledArcs> {
    let mut arcs = Vec::new();
    let mut interval_s: Option<f64> = None;
    let (mut epochs, mut samples) = (0, 0);
    let mut header = None;
    for path in paths {
        let file = read_arcs(path, orbits, systems, combination, window)?;
        let dt = file.interval_s;
        match interval_s {
            None => interval_s = Some(dt),
            Some(first) if (first - dt).abs() > 1e-6 * first => bail!(
                "{}: epoch interval {dt} s differs from the first file's {first} s{remedy}",
                path.display()
            ),
            Some(_) => {}
        }
        on_file(&file.summary);
        epochs += file.epochs;
        samples += file.samples;
        header.get_or_insert(file.header);
        arcs.extend(file.arcs);
    }
    let (Some(interval_s), Some(header)) = (interval_s, header) else {
        bail!("no observation file given");
    };
    Ok(PooledArcs {
        arcs,
        interval_s,
        epochs,
        samples,
        header,
    })
}

/// `calibrate`'s refusal of a second interval.
const CALIBRATE_REMEDY: &str = "; a table holds one sampling (the white/Gauss-Markov split \
     depends on it): calibrate each interval separately";

/// `calibrate` as a library call: the options checked, the inputs opened, one table pooled
/// over every observation file (and the check with `--check`), nothing written.
pub fn calibrate(args: &CalibrateArgs) -> anyhow::Result<Outcome> {
    args.check_ranges()?;
    let m = &args.model;
    let (systems, combination) = (m.systems()?, m.combination()?);
    let obs_files = expand_inputs(&m.obs, FileKind::Observation)?;
    let orbits = Orbits::load(&m.nav, m.sp3.as_deref(), &m.clk, &systems)?;
    calibrate_files(args, &obs_files, orbits.source(), &systems, combination)
}

/// One calibration pooled over `paths` (the options already checked).
pub fn calibrate_files(
    args: &CalibrateArgs,
    paths: &[PathBuf],
    orbits: &dyn OrbitSource,
    systems: &[obs::Constellation],
    combination: Combination,
) -> anyhow::Result<Outcome> {
    let mut log = String::new();
    let window = args.window.window()?;
    let pooled = pool_arcs(
        paths,
        orbits,
        systems,
        combination,
        window,
        CALIBRATE_REMEDY,
        |s| log.push_str(s),
    )?;
    let config = args.model.config(pooled.interval_s);
    let mut acc = CalibrationAccumulator::new(config).context("calibration settings")?;
    let mut used = Vec::with_capacity(pooled.arcs.len());
    let mut per_key: BTreeMap<ModelKey, (u64, u64)> = BTreeMap::new();
    for arc in &pooled.arcs {
        let u = acc
            .add_arc_with_direct(&arc.key, &arc.samples)
            .with_context(|| format!("{} arc", arc.sat))?;
        let counts = per_key.entry(arc.key.clone()).or_default();
        match u {
            ArcUse::Used { .. } => {
                counts.0 += 1;
                used.push(arc);
            }
            _ => counts.1 += 1,
        }
    }
    let calibration = acc.finish().context("calibration")?;
    log.push_str(&table_report(&calibration, &per_key, &config));
    log.push_str(&glonass_pooling_report(&pooled.arcs, &config));
    let check = if args.check.check {
        let c = args.check.config(&config);
        let c = crate::validate::check_arcs_noting(&calibration.table, used.iter().copied(), c)?;
        log.push_str(&crate::validate::report_text(&c));
        Some(c)
    } else {
        None
    };
    Ok(Outcome {
        log,
        calibration,
        check,
        epochs: pooled.epochs,
        samples: pooled.samples,
        interval_s: pooled.interval_s,
        header: pooled.header,
    })
}
