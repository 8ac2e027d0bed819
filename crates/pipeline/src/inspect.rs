//! `inspect`'s counts of an observation file, as data: epochs, spacing and gaps, per
//! constellation satellites, records, values, missing shares, arc gaps and loss-of-lock flags
//! per code; and their JSON object and text summary.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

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
        "interval_s": interval_s(header, s),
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

/// The share of the satellite records without a value of code `index`.
pub fn code_missing_share(st: &SystemStats, index: usize) -> f64 {
    let present = st.per_code.get(index).copied().unwrap_or(0);
    if st.satellite_epochs == 0 {
        0.0
    } else {
        1.0 - present as f64 / st.satellite_epochs as f64
    }
}

/// Records reported and skipped that the text lists (the rest: `--json`).
const LISTED_SKIPPED: u64 = 20;
/// Width at which the text's line of codes wraps.
const CODE_LINE_WIDTH: usize = 100;

/// The summary as text (`inspect`).
pub fn text(
    path: &std::path::Path,
    header: &ObsHeader,
    s: &Summary,
    reader: &obs::ObsReader<obs::TextReader>,
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{}", path.display());
    let _ = writeln!(
        out,
        "  RINEX {:.2} observations, marker {:?}, receiver {:?}, antenna {:?}",
        header.version, header.marker_name, header.receiver.kind, header.antenna.kind
    );
    let span = match (s.first, s.last) {
        (Some(a), Some(b)) => format!(
            "{} to {} {} ({:.0} s)",
            a.iso8601(),
            b.iso8601(),
            header.time_system,
            b.seconds_since(a)
        ),
        _ => "no observation epochs".to_string(),
    };
    let _ = writeln!(out, "  {span}");
    if let Some(text) = crate::run::skipped_codes_text(header) {
        let _ = writeln!(out, "  {text}");
    }
    let interval = interval_s(header, s).map_or("unknown".to_string(), |i| format!("{i} s"));
    let _ = writeln!(
        out,
        "  {} epochs at {interval}, {} gaps between epochs, {} events, {} cycle-slip records",
        s.epochs, s.epoch_gaps, s.events, s.cycle_slip_records
    );
    if let Some(w) = obs::interval::nominal_interval(header.interval_s, s.spacing_ns).warning {
        let _ = writeln!(out, "  warning: {w}");
    }
    let _ = writeln!(
        out,
        "  {} satellite records, {} observation values",
        s.satellite_epochs, s.observations
    );
    for (letter, st) in &s.systems {
        let Some(sys) = Constellation::from_letter(*letter) else {
            continue;
        };
        let _ = writeln!(
            out,
            "  {letter}: {} satellites, {} records, {} values, {:.1}% missing, {} arc gaps, {} loss-of-lock flags",
            st.sats.len(),
            st.satellite_epochs,
            st.observations,
            100.0 * missing_share(st),
            st.gaps,
            st.loss_of_lock.values().sum::<u64>()
        );
        let mut line = String::from("     ");
        for (i, c) in header.codes(sys).iter().enumerate() {
            let share = 100.0 * code_missing_share(st, i);
            let lol = st.loss_of_lock.get(&i).copied().unwrap_or(0);
            let item = if lol > 0 {
                format!(" {c} {share:.0}% missing, {lol} LLI;")
            } else {
                format!(" {c} {share:.0}% missing;")
            };
            if line.len() + item.len() > CODE_LINE_WIDTH {
                let _ = writeln!(out, "{line}");
                line = String::from("     ");
            }
            line.push_str(&item);
        }
        if !line.trim().is_empty() {
            let _ = writeln!(out, "{line}");
        }
    }
    let n_skipped = reader.skipped_count();
    if n_skipped == 0 {
        let _ = writeln!(out, "  no record skipped");
    } else {
        let _ = writeln!(out, "  {n_skipped} records reported and skipped:");
        for k in reader.skipped().iter().take(LISTED_SKIPPED as usize) {
            let _ = writeln!(out, "    line {}: {}", k.line, k.reason);
        }
        if n_skipped > LISTED_SKIPPED {
            let _ = writeln!(
                out,
                "    ... and {} more (see --json)",
                n_skipped - LISTED_SKIPPED
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_shares_count_slots_and_records() {
        let mut st = SystemStats {
            satellite_epochs: 8,
            slots: 24,
            observations: 18,
            per_code: vec![8, 6, 4],
            ..SystemStats::default()
        };
        assert!((missing_share(&st) - 0.25).abs() < 1e-12);
        assert_eq!(code_missing_share(&st, 0), 0.0);
        assert!((code_missing_share(&st, 1) - 0.25).abs() < 1e-12);
        assert!((code_missing_share(&st, 2) - 0.5).abs() < 1e-12);
        // A code never seen: missing in every record.
        assert_eq!(code_missing_share(&st, 3), 1.0);
        st.satellite_epochs = 0;
        st.slots = 0;
        assert_eq!((missing_share(&st), code_missing_share(&st, 1)), (0.0, 0.0));
    }
}
