//! The code-minus-carrier arcs of one observation file.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context};
use pvt::cmc::{CmcArc, CmcArcs, CmcConfig, CmcStats};
use pvt::OrbitSource;
use stochastic::Combination;

use crate::validate::Window;

/// The arcs of one observation file.
pub struct FileArcs {
    /// The arcs, in the order they ended.
    pub arcs: Vec<CmcArc>,
    /// The epoch interval, learnt from the epochs (s).
    pub interval_s: f64,
    /// The file's lines of the report (epochs, signals, arc starts, what was left out).
    pub summary: String,
    /// Observation epochs read.
    pub epochs: u64,
    /// Code-minus-carrier samples.
    pub samples: u64,
    /// The observation header.
    pub header: obs::ObsHeader,
}

/// The code-minus-carrier arcs of one observation file (epochs inside `window` only).
pub fn read_arcs(
    path: &Path,
    orbits: &dyn OrbitSource,
    systems: &[obs::Constellation],
    combination: Combination,
    window: Window,
) -> anyhow::Result<FileArcs> {
    let name = path.display();
    // The epochs in time order, the interval learnt from the first ones (obs::interval).
    let mut epochs = crate::run::Epochs::new(crate::run::EpochStream::open_inline(path)?);
    let header = epochs.header().clone();
    if let Some(note) = crate::run::skipped_codes_note(path, &header) {
        eprintln!("pvt-app: {note}");
    }
    // Pooled files may differ in constellations (a GPS-only station next to a multi-GNSS one):
    // a system without the signals in this file is left out of it, not an error.
    let (present, absent): (Vec<obs::Constellation>, Vec<obs::Constellation>) = systems
        .iter()
        .partition(|&&sys| pvt::engine::plan_signals(&header, sys, combination, None).is_some());
    if present.is_empty() {
        bail!(
            "{name}: no usable {combination} signals for {} in the observation header",
            systems
                .iter()
                .map(|s| s.letter().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let mut config = CmcConfig::new(present, combination);
    config.interval_s = epochs.interval().interval_s;
    let mut builder =
        CmcArcs::new(&header, orbits, None, config).with_context(|| format!("{name}"))?;
    let plans: Vec<String> = builder
        .plans()
        .map(|p| format!("{} {}", p.system.letter(), p.label))
        .collect();
    while let Some(epoch) = epochs.next() {
        let epoch = epoch?;
        if window.contains(epoch.epoch()) {
            builder.push(&epoch);
        }
        epochs.give_back(epoch);
    }
    let skipped = epochs.skipped();
    if epochs.observation_epochs() == 0 {
        bail!("reading {name}: no observation epoch could be read ({skipped} record(s) skipped by the reader)");
    }
    let out = builder.finish();
    if out.station_ecef_m.is_none() {
        bail!(
            "{name}: no station position for the elevations: the header has no APPROX \
             POSITION XYZ and no epoch gave a raw-code solution (check --nav covers the day)"
        );
    }
    let interval_s = epochs.interval().interval_s.with_context(|| {
        format!("{name}: no INTERVAL in the header and a single epoch to measure it from")
    })?;
    if out.stats.samples == 0 {
        bail!(
            "{name}: no code-minus-carrier sample ({} epochs; {} records without the codes, \
             {} without a usable orbit): check --nav and --systems",
            out.stats.epochs,
            out.stats.missing_code,
            out.stats.no_orbit
        );
    }
    let mut summary = file_summary(
        path,
        &plans,
        interval_s,
        &out.stats,
        out.arcs.len(),
        skipped,
    );
    for note in epochs
        .interval()
        .warning
        .iter()
        .chain(&epochs.disorder_note())
    {
        let _ = writeln!(summary, "  warning: {note}");
    }
    for sys in absent {
        let _ = writeln!(
            summary,
            "  {}: no {combination} signals in this file, left out",
            sys.letter()
        );
    }
    Ok(FileArcs {
        arcs: out.arcs,
        interval_s,
        summary,
        epochs: out.stats.epochs,
        samples: out.stats.samples,
        header,
    })
}

fn file_summary(
    path: &Path,
    plans: &[String],
    interval_s: f64,
    s: &CmcStats,
    n_arcs: usize,
    skipped: usize,
) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "pvt-app: {}: {} epochs at {interval_s} s, signals {}; {} code-minus-carrier samples in \
         {n_arcs} arcs",
        path.display(),
        s.epochs,
        plans.join(", "),
        s.samples
    );
    let _ = writeln!(
        t,
        "  arc starts: {} first sight, {} loss of lock, {} gaps, {} geometry-free slips, {} \
         Melbourne-Wübbena slips, {} code-carrier jumps; {} missing phase",
        s.starts,
        s.loss_of_lock,
        s.gaps,
        s.geometry_free_slips,
        s.melbourne_wubbena_slips,
        s.code_carrier_jumps,
        s.missing_phase
    );
    if s.missing_code + s.no_orbit + s.epochs_without_position > 0 || skipped > 0 {
        let _ = writeln!(
            t,
            "  left out: {} records without the codes, {} without a usable orbit, {} epochs \
             before a position; {skipped} records skipped by the reader",
            s.missing_code, s.no_orbit, s.epochs_without_position
        );
    }
    t
}
