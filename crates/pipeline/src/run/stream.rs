//! One positioning pass: inputs loaded once, the engine built, epochs streamed to rows.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::{Constellation, ObsHeader};

use pvt::engine::{Engine, EngineConfig, Weighting};
use pvt::{OrbitSource, PreciseOrbits};
use stochastic::CalibrationTable;

use crate::truth;

use super::*;

/// What a run knows besides its rows.
#[derive(Debug, Clone)]
pub struct RunMeta {
    /// The observation header.
    pub header: ObsHeader,
    /// Antenna reference point truth (ECEF, m) if given.
    pub truth_ecef_m: Option<[f64; 3]>,
    /// Signal choice per constellation.
    pub signals: Vec<(Constellation, String)>,
    /// Records the reader skipped (final after the run).
    pub skipped: usize,
    /// Warnings of the run (constellations left out, the header's interval, epochs dropped).
    pub notes: Vec<String>,
    /// The epoch interval of the run (s), learnt from the epochs ([`obs::interval`]).
    pub interval_s: Option<f64>,
}

/// What every job of a run shares: navigation, calibration table, precise orbits.
pub struct Inputs {
    /// The merged navigation files.
    pub nav: Navigation,
    /// The calibration table.
    pub table: CalibrationTable,
    /// Precise orbits, when `--sp3` is given.
    pub precise: Option<PreciseOrbits>,
    /// The rows of `--truth-csv`, when given.
    pub truth_rows: Option<Vec<truth::StationRow>>,
    /// The code biases of `--bias`, when given; else those of the navigation files' CNAV
    /// inter-signal corrections, when they have any (`broadcast_isc`).
    pub biases: Option<pvt::CodeBiases>,
    /// Whether `biases` are the CNAV inter-signal corrections (GPS only).
    pub broadcast_isc: bool,
}

impl Inputs {
    /// Reads the navigation files, the calibration table and the SP3 file of `args`; `nav` are
    /// the navigation paths (directories and globs already expanded).
    pub fn load(args: &RunArgs, nav: &[PathBuf]) -> anyhow::Result<Inputs> {
        let mut nav = Navigation::load(nav, &run_systems(args)?)?;
        nav.store.set_rule(
            args.ephemeris
                .parse::<pvt::EphemerisRule>()
                .map_err(|e| anyhow::anyhow!("--ephemeris: {e}"))?,
        );
        let table = load_table(args.calibration.as_deref())?;
        let precise = match (
            load_precise(args.sp3.as_deref(), &args.clk)?,
            load_antennas(&args.antex)?,
        ) {
            (Some(p), Some(a)) => Some(p.with_antennas(a)),
            (p, _) => p,
        };
        let truth_rows = match &args.truth_csv {
            Some(p) => Some(truth::read_station_csv(p)?),
            None => None,
        };
        let mut biases = load_biases(&args.bias)?.map(|b| {
            if args.bias_outside_validity {
                b.outside_validity()
            } else {
                b
            }
        });
        // Without --bias: the broadcast inter-signal corrections of GPS CNAV records.
        let mut broadcast_isc = false;
        if biases.is_none() {
            biases = pvt::CodeBiases::from_broadcast_isc(&nav.inter_signal);
            broadcast_isc = biases.is_some();
            if broadcast_isc {
                let mut sats: Vec<String> = nav
                    .inter_signal
                    .iter()
                    .filter(|r| r.sat.system == Constellation::Gps)
                    .map(|r| r.sat.to_string())
                    .collect();
                sats.sort();
                sats.dedup();
                eprintln!(
                    "pvt-app: GPS C1C and L2C codes referred to P(Y) by the CNAV inter-signal \
                     corrections of {} satellite(s) in the navigation files (--bias replaces them)",
                    sats.len()
                );
            }
        }
        Ok(Inputs {
            nav,
            table,
            precise,
            truth_rows,
            biases,
            broadcast_isc,
        })
    }

    /// The orbit source: precise orbits when given, else the broadcast ephemerides.
    pub fn orbits(&self) -> &dyn OrbitSource {
        match &self.precise {
            Some(p) => p,
            None => &self.nav.store,
        }
    }
}

/// How a run shows its progress on a terminal.
#[derive(Clone, Copy)]
pub enum Progress<'a> {
    /// Not at all.
    Off,
    /// A bar of its own, epochs of the file.
    Own,
    /// One epoch at a time on a bar shared by the jobs of a batch.
    Shared(&'a indicatif::ProgressBar),
}

/// Runs one positioning pass over the observation file, handing each epoch's row to `on_row`
/// as it is computed (memory stays flat in file length). The file is decoded on a second
/// thread while the navigation files are read and the epochs computed.
pub fn run_streaming(
    args: &RunArgs,
    weighting: Weighting,
    progress: bool,
    on_row: &mut dyn FnMut(&RunMeta, Row) -> anyhow::Result<()>,
) -> anyhow::Result<RunMeta> {
    let obs_path = args.obs_path()?;
    // Decoding starts before the navigation files are read.
    let stream = if args.continuous {
        EpochStream::open_session(&expand_inputs(&args.obs, FileKind::Observation)?)?
    } else {
        EpochStream::open(obs_path)?
    };
    let nav = expand_inputs(&args.nav, FileKind::Navigation)?;
    let inputs = Inputs::load(args, &nav)?;
    let progress = if progress {
        Progress::Own
    } else {
        Progress::Off
    };
    run_stream(args, obs_path, stream, &inputs, weighting, progress, on_row)
}

/// [`run_streaming`] over an opened stream with inputs already loaded (one job of a batch).
pub fn run_stream(
    args: &RunArgs,
    obs_path: &Path,
    stream: EpochStream,
    inputs: &Inputs,
    weighting: Weighting,
    progress: Progress<'_>,
    on_row: &mut dyn FnMut(&RunMeta, Row) -> anyhow::Result<()>,
) -> anyhow::Result<RunMeta> {
    let header = stream.header().clone();
    let truth_ecef_m = resolve_truth(args, &header, inputs.truth_rows.as_deref())?;
    let klobuchar = inputs.nav.klobuchar_at(header.time_of_first_obs);
    let mut config = engine_config(args, weighting, klobuchar)?;
    let mut stream = Epochs::new(stream);
    let mut notes = Vec::new();
    if let Some(w) = &stream.interval().warning {
        notes.push(format!("{}: {w}", obs_path.display()));
    }
    config.interval_s = stream.interval().interval_s;
    let config_interval = config.interval_s;
    let (engine, signals) = build_engine(
        args,
        obs_path,
        &header,
        config,
        inputs.orbits(),
        &inputs.table,
        inputs.biases.as_ref(),
        &mut notes,
    )?;
    let mut engine = engine;
    let mut meta = RunMeta {
        header,
        truth_ecef_m,
        signals,
        skipped: 0,
        notes,
        interval_s: config_interval,
    };
    let own_bar = match progress {
        Progress::Own => progress_bar(true, &meta.header),
        _ => None,
    };
    let bar = match progress {
        Progress::Shared(b) => Some(b),
        _ => own_bar.as_ref(),
    };
    // Lines used without a code bias although --bias was given, per satellite.
    let mut unbiased: BTreeMap<obs::Sat, usize> = BTreeMap::new();
    let mut lli_overruled: BTreeMap<obs::Sat, usize> = BTreeMap::new();
    while let Some(epoch) = stream.next() {
        let epoch = epoch?;
        let result = engine.process(&epoch);
        stream.give_back(epoch);
        let Some(result) = result else { continue };
        if inputs.biases.is_some() {
            // CNAV corrections concern GPS lines only.
            let concerned = |l: &&pvt::engine::LosReport| {
                !inputs.broadcast_isc || l.sat.system == Constellation::Gps
            };
            for l in result
                .lines
                .iter()
                .filter(|l| l.sigma_used_m.is_some())
                .filter(concerned)
            {
                if l.code_bias_m.is_none() {
                    *unbiased.entry(l.sat).or_default() += 1;
                }
            }
        }
        for line in result.lines.iter().filter(|l| l.lli_overruled) {
            *lli_overruled.entry(line.sat).or_default() += 1;
        }
        let error_enu_m = match (truth_ecef_m, &result.solution) {
            (Some(t), Some(s)) => Some(enu_error(t, s.pos_ecef_m)),
            _ => None,
        };
        on_row(
            &meta,
            Row {
                result,
                error_enu_m,
            },
        )?;
        if let Some(b) = bar {
            b.inc(1);
        }
    }
    if let Some(b) = own_bar {
        b.finish_and_clear();
    }
    if !unbiased.is_empty() {
        let sats: Vec<String> = unbiased.keys().map(|s| s.to_string()).collect();
        let files: Vec<String> = if inputs.broadcast_isc {
            vec!["CNAV inter-signal corrections".to_string()]
        } else {
            args.bias.iter().map(|p| p.display().to_string()).collect()
        };
        meta.notes.push(format!(
            "{}: no code bias valid for {} ({} lines used uncorrected{})",
            files.join(", "),
            sats.join(" "),
            unbiased.values().sum::<usize>(),
            if args.bias_outside_validity || inputs.broadcast_isc {
                ""
            } else {
                "; --bias-outside-validity applies a file of another day"
            }
        ));
    }
    if let Some(note) = lli_note(&lli_overruled) {
        meta.notes.push(format!("{}: {note}", obs_path.display()));
    }
    meta.skipped = stream.skipped();
    if stream.observation_epochs() == 0 {
        bail!(
            "reading {}: no observation epoch could be read ({} record(s) skipped by the reader)",
            obs_path.display(),
            meta.skipped
        );
    }
    if let Some(note) = stream.disorder_note() {
        meta.notes.push(format!("{}: {note}", obs_path.display()));
    }
    // Satellites whose values the constellation's signals do not have took another pair.
    let usage = engine.plan_use();
    for (sys, label) in &meta.signals {
        let others: Vec<String> = usage
            .iter()
            .filter(|(s, l, _)| s == sys && l != label)
            .map(|(_, l, n)| format!("{l} for {n} satellite(s)"))
            .collect();
        if !others.is_empty() {
            meta.notes.push(format!(
                "{}: {sys}: {} where {label} has no values",
                obs_path.display(),
                others.join(", ")
            ));
        }
    }
    Ok(meta)
}

/// The satellites whose loss-of-lock flag repeated on consecutive epochs without a jump in the
/// slip tests (the filters continued), with their epoch counts.
fn lli_note(overruled: &BTreeMap<obs::Sat, usize>) -> Option<String> {
    let total: usize = overruled.values().sum();
    (total > 0).then(|| {
        let sats: Vec<String> = overruled.iter().map(|(s, n)| format!("{s} {n}")).collect();
        format!(
            "loss-of-lock flag repeated on consecutive epochs with no jump in the geometry-free \
             and Melbourne-Wübbena tests: filters continued at {total} line-epochs ({}); \
             --lli every-flag restarts at each",
            sats.join(", ")
        )
    })
}

/// The engine of a run on `header`: constellations without signals left out (with a note, as
/// long as another remains), `--signals` checked against the header, the table's interval
/// note; returns it with the signals chosen per constellation. `solve` and `live` build theirs
/// here.
#[allow(clippy::too_many_arguments)]
pub fn build_engine<'a>(
    args: &RunArgs,
    obs_path: &Path,
    header: &ObsHeader,
    mut config: EngineConfig,
    orbits: &'a dyn OrbitSource,
    table: &CalibrationTable,
    biases: Option<&'a pvt::CodeBiases>,
    notes: &mut Vec<String>,
) -> anyhow::Result<(Engine<'a>, Vec<(Constellation, String)>)> {
    // A constellation the file has no signals for (a GPS-only station in a batch with the
    // default G,E) is left out with a note, as long as another one remains; signals named
    // with --signals that are not in the file stay an error.
    let (present, absent): (Vec<Constellation>, Vec<Constellation>) =
        config.systems.iter().partition(|&&sys| {
            let wanted = config.signal_override.get(&sys).map(String::as_str);
            wanted.is_some()
                || pvt::engine::plan_signals(&header, sys, config.combination, None).is_some()
        });
    notes.extend(skipped_codes_note(obs_path, header));
    if !present.is_empty() && !absent.is_empty() {
        for sys in &absent {
            notes.push(format!(
                "{}: no {} signals for {sys} in the file, left out",
                obs_path.display(),
                config.combination
            ));
        }
        config.systems = present;
    }
    for (sys, spec) in &config.signal_override {
        let absent: Vec<&str> = spec
            .split('+')
            .map(str::trim)
            .filter(|c| {
                obs::ObsCode::parse(c)
                    .and_then(|c| header.code_index(*sys, c))
                    .is_none()
            })
            .collect();
        if !absent.is_empty() {
            let codes: Vec<String> = header
                .codes(*sys)
                .iter()
                .filter(|c| c.kind() == obs::ObsKind::Pseudorange)
                .map(|c| c.to_string())
                .collect();
            bail!(
                "--signals {sys}={spec}: {} has no {} for {sys}; its {sys} pseudoranges: {}",
                obs_path.display(),
                absent.join(", "),
                if codes.is_empty() {
                    "none".to_string()
                } else {
                    codes.join(" ")
                }
            );
        }
    }
    let table_name = args
        .calibration
        .as_ref()
        .map_or("the built-in table".to_string(), |p| {
            p.display().to_string()
        });
    if let Some(p) = &args.calibration {
        if let Some(note) = table_interval_note(table, config.interval_s) {
            notes.push(format!("{}: {note}", p.display()));
        }
    }
    let mut engine = Engine::new(header, orbits, table, config)
        .with_context(|| format!("{} with {table_name}", obs_path.display()))?;
    if let Some(b) = biases {
        engine = engine.with_code_biases(b);
    }
    let signals: Vec<(Constellation, String)> = engine
        .plans()
        .map(|p| (p.system, p.label.clone()))
        .collect();
    Ok((engine, signals))
}
