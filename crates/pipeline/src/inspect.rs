//! `inspect`'s counts of an observation file, as data: epochs, spacing and gaps, per
//! constellation satellites, records, values, missing shares, arc gaps and loss-of-lock flags
//! per code; and their JSON object.

use std::collections::{BTreeMap, BTreeSet};

use anyhow::Context;
use obs::{Constellation, Epoch, ObsCode, ObsEpoch, ObsHeader, ObsKind};

/// Counts for one system.
#[derive(Default)]
pub struct SystemStats {
    /// Satellites seen (PRN).
    pub sats: BTreeSet<u8>,
    /// Satellite records.
    pub satellite_epochs: u64,
    /// Non-missing values.
    pub observations: u64,
    /// Value slots (satellite records × codes of the system).
    pub slots: u64,
    /// Loss-of-lock flags (LLI bit 0) per phase code index.
    pub loss_of_lock: BTreeMap<usize, u64>,
    /// Arcs interrupted: a satellite missing from some epochs, then back.
    pub gaps: u64,
    /// Per code index: non-missing values.
    pub per_code: Vec<u64>,
}

/// What `inspect` reports.
pub struct Summary {
    /// Observation epochs.
    pub epochs: u64,
    /// First observation epoch.
    pub first: Option<Epoch>,
    /// Last observation epoch.
    pub last: Option<Epoch>,
    /// Most frequent spacing of consecutive observation epochs (ns).
    pub spacing_ns: Option<i64>,
    /// Consecutive observation epochs further apart than 1.5 spacings.
    pub epoch_gaps: u64,
    /// Satellite records.
    pub satellite_epochs: u64,
    /// Non-missing values.
    pub observations: u64,
    /// Event records.
    pub events: u64,
    /// Cycle-slip records.
    pub cycle_slip_records: u64,
    /// Per constellation (RINEX letter).
    pub systems: BTreeMap<char, SystemStats>,
}

/// Reads the whole file, one epoch at a time (memory does not grow with the file).
pub fn summarize(
    reader: &mut obs::ObsReader<obs::TextReader>,
    path: &std::path::Path,
) -> anyhow::Result<Summary> {
    let header = reader.header().clone();
    let mut s = Summary {
        epochs: 0,
        first: None,
        last: None,
        spacing_ns: None,
        epoch_gaps: 0,
        satellite_epochs: 0,
        observations: 0,
        events: 0,
        cycle_slip_records: 0,
        systems: BTreeMap::new(),
    };
    let mut spacings: BTreeMap<i64, u64> = BTreeMap::new();
    // Last observation-epoch index at which each satellite was seen.
    let mut last_seen: BTreeMap<(Constellation, u8), u64> = BTreeMap::new();
    let mut e = ObsEpoch::default();
    while reader
        .next_epoch(&mut e)
        .with_context(|| format!("reading {}", path.display()))?
    {
        if e.flag().is_event() {
            s.events += 1;
            continue;
        }
        if !e.flag().is_observation() {
            s.cycle_slip_records += 1;
            continue;
        }
        let index = s.epochs;
        s.epochs += 1;
        if let Some(prev) = s.last {
            let step = e.epoch().ns_since(prev);
            if spacings.len() < 10_000 {
                *spacings.entry(step).or_default() += 1;
            }
        }
        s.first.get_or_insert(e.epoch());
        s.last = Some(e.epoch());
        for so in e.iter() {
            let sys = so.sat.system;
            let codes = header.codes(sys);
            let st = s.systems.entry(sys.letter()).or_default();
            if st.per_code.len() < codes.len() {
                st.per_code.resize(codes.len(), 0);
            }
            st.sats.insert(so.sat.prn);
            st.satellite_epochs += 1;
            st.slots += codes.len() as u64;
            for (i, o) in so.obs.iter().enumerate() {
                if o.value.is_some() {
                    st.observations += 1;
                    if let Some(c) = st.per_code.get_mut(i) {
                        *c += 1;
                    }
                }
                let phase = codes.get(i).is_some_and(|c| c.kind() == ObsKind::Phase);
                if phase && o.loss_of_lock() {
                    *st.loss_of_lock.entry(i).or_default() += 1;
                }
            }
            let key = (sys, so.sat.prn);
            if let Some(&prev) = last_seen.get(&key) {
                if index > prev + 1 {
                    st.gaps += 1;
                }
            }
            last_seen.insert(key, index);
            s.satellite_epochs += 1;
        }
        s.observations += e.all_obs().iter().filter(|o| o.value.is_some()).count() as u64;
    }
    // The most frequent positive spacing; ties go to the shortest.
    s.spacing_ns = spacings
        .iter()
        .filter(|(&k, _)| k > 0)
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .map(|(&k, _)| k);
    if let Some(sp) = s.spacing_ns {
        s.epoch_gaps = spacings
            .iter()
            .filter(|(&k, _)| 2 * k > 3 * sp)
            .map(|(_, &n)| n)
            .sum();
    }
    Ok(s)
}

/// The interval as every command takes it ([`obs::interval::nominal_interval`]): the epochs'
/// most frequent spacing, else the header's INTERVAL.
pub fn interval_s(header: &ObsHeader, s: &Summary) -> Option<f64> {
    obs::interval::nominal_interval(header.interval_s, s.spacing_ns).interval_s
}

/// The summary as one JSON object (`inspect --json`).
pub fn json(
    path: &std::path::Path,
    header: &ObsHeader,
    s: &Summary,
    reader: &obs::ObsReader<obs::TextReader>,
) -> serde_json::Value {
    let systems: serde_json::Map<String, serde_json::Value> = s
        .systems
        .iter()
        .map(|(letter, st)| {
            (
                letter.to_string(),
                serde_json::json!({
                    "satellites": st.sats.len(),
                    "satellite_epochs": st.satellite_epochs,
                    "observations": st.observations,
                    "missing_share": (missing_share(st) * 1e6).round() / 1e6,
                    "gaps": st.gaps,
                    "loss_of_lock": st.loss_of_lock.values().sum::<u64>(),
                    "codes": codes_of(header, *letter),
                    "per_code": per_code(header, *letter, st),
                }),
            )
        })
        .collect();
    let skipped: Vec<serde_json::Value> = reader
        .skipped()
        .iter()
        .map(|k| serde_json::json!({"line": k.line, "reason": k.reason}))
        .collect();
    serde_json::json!({
        "file": path.display().to_string(),
        "version": header.version,
        "marker": header.marker_name,
        "receiver": header.receiver.kind,
        "antenna": header.antenna.kind,
        "time_system": header.time_system.rinex_code(),
        "epochs": s.epochs,
        "first_epoch": s.first.map(Epoch::iso8601),
        "last_epoch": s.last.map(Epoch::iso8601),
        "interval_s": interval_s(header, &s),
        "epoch_gaps": s.epoch_gaps,
        "satellite_epochs": s.satellite_epochs,
        "observations": s.observations,
        "systems": systems,
        "events": s.events,
        "cycle_slip_records": s.cycle_slip_records,
        "skipped_count": reader.skipped_count(),
        "skipped": skipped,
        "skipped_codes": header
            .skipped_codes
            .iter()
            .map(|c| serde_json::json!({
                "system": c.system.letter().to_string(),
                "code": c.code,
                "line": c.line,
            }))
            .collect::<Vec<_>>(),
    })
}

/// The codes of a constellation in the header.
fn codes_of(header: &ObsHeader, letter: char) -> Vec<String> {
    Constellation::from_letter(letter)
        .map(|sys| header.codes(sys).iter().map(ObsCode::to_string).collect())
        .unwrap_or_default()
}

/// Per code: non-missing values and loss-of-lock flags.
fn per_code(header: &ObsHeader, letter: char, st: &SystemStats) -> serde_json::Value {
    let Some(sys) = Constellation::from_letter(letter) else {
        return serde_json::Value::Null;
    };
    let map: serde_json::Map<String, serde_json::Value> = header
        .codes(sys)
        .iter()
        .enumerate()
        .map(|(i, c)| {
            (
                c.to_string(),
                serde_json::json!({
                    "observations": st.per_code.get(i).copied().unwrap_or(0),
                    "loss_of_lock": st.loss_of_lock.get(&i).copied().unwrap_or(0),
                }),
            )
        })
        .collect();
    serde_json::Value::Object(map)
}

/// The share of the value slots without a value.
pub fn missing_share(st: &SystemStats) -> f64 {
    if st.slots == 0 {
        0.0
    } else {
        1.0 - st.observations as f64 / st.slots as f64
    }
}
