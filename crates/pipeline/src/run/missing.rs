//! The report of satellites without a usable state (no ephemeris, gaps), grouped for one line each.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use obs::Constellation;

use pvt::engine::EpochResult;

/// What a run's epochs said of satellites without a usable ephemeris (per satellite: the epochs
/// missing and why), of unhealthy satellites, and which broadcast message served the lines of
/// sight used, per constellation.
#[derive(Default)]
pub struct MissingReport {
    missing: BTreeMap<obs::Sat, MissingSat>,
    unhealthy: BTreeMap<obs::Sat, (obs::Epoch, obs::Epoch, usize)>,
    served: BTreeMap<(Constellation, obs::nav::NavMessage), usize>,
    /// Some satellite was outside the SP3 file.
    precise: bool,
    /// Some satellite had no clock in the clock files.
    precise_clock: bool,
    /// Some satellite had no antenna offset in the ANTEX files.
    antenna: bool,
}

struct MissingSat {
    first: obs::Epoch,
    last: obs::Epoch,
    epochs: usize,
    reason: pvt::MissingReason,
}

impl MissingReport {
    /// Takes one epoch's result.
    pub fn add(&mut self, result: &EpochResult) {
        let t = result.time;
        for (sat, reason) in result.no_ephemeris.iter().zip(&result.missing_reasons) {
            match reason {
                pvt::MissingReason::OutsidePrecise => self.precise = true,
                pvt::MissingReason::NoPreciseClock { .. } => self.precise_clock = true,
                pvt::MissingReason::NoAntennaOffset { .. } => self.antenna = true,
                _ => {}
            }
            let m = self.missing.entry(*sat).or_insert(MissingSat {
                first: t,
                last: t,
                epochs: 0,
                reason: *reason,
            });
            m.last = t;
            m.epochs += 1;
        }
        for sat in &result.unhealthy {
            let u = self.unhealthy.entry(*sat).or_insert((t, t, 0));
            u.1 = t;
            u.2 += 1;
        }
        if let Some(solution) = &result.solution {
            for line in result.lines.iter().take(solution.used.len()) {
                if let Some(m) = line.message {
                    *self.served.entry((line.sat.system, m)).or_default() += 1;
                }
            }
        }
    }

    /// Whether any satellite lacked an ephemeris.
    pub fn has_missing(&self) -> bool {
        !self.missing.is_empty()
    }

    /// Whether any satellite was skipped as unhealthy.
    pub fn has_unhealthy(&self) -> bool {
        !self.unhealthy.is_empty()
    }

    /// Whether the unhealthy satellites are all there was (nothing lacked an ephemeris).
    pub fn all_unhealthy(&self) -> bool {
        self.has_unhealthy() && self.served.is_empty()
    }

    /// The files to blame: the SP3 file when the precise orbits did not cover, the clock files
    /// when they had no clock, else the navigation files.
    pub fn source_name(&self, navs: &str, sp3: Option<&Path>, clk: &[PathBuf]) -> String {
        let mut names = Vec::new();
        if let (true, Some(p)) = (self.precise, sp3) {
            names.push(p.display().to_string());
        }
        if self.precise_clock {
            names.extend(clk.iter().map(|c| c.display().to_string()));
        }
        if self.antenna {
            names.push("the ANTEX files".to_string());
        }
        if names.is_empty() {
            navs.to_string()
        } else {
            names.join(", ")
        }
    }

    /// `G05 G07: none in the navigation files (2880 epochs each, 00:00:00 to 23:59:30); E11:
    /// none within its fit interval, the nearest 4.2 h away (24 epochs, ...)`, grouped by reason.
    pub fn text(&self) -> String {
        let mut groups: Vec<(String, Vec<(obs::Sat, &MissingSat)>)> = Vec::new();
        for (sat, m) in &self.missing {
            let key = m.reason.to_string();
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1.push((*sat, m)),
                None => groups.push((key, vec![(*sat, m)])),
            }
        }
        groups
            .iter()
            .map(|(reason, sats)| {
                let names: Vec<String> = sats.iter().map(|(s, _)| s.to_string()).collect();
                let epochs: Vec<usize> = sats.iter().map(|(_, m)| m.epochs).collect();
                let from = sats.iter().map(|(_, m)| m.first).min();
                let to = sats.iter().map(|(_, m)| m.last).max();
                let count = if epochs.iter().all(|e| *e == epochs[0]) {
                    format!("{} epoch(s) each", epochs[0])
                } else {
                    format!(
                        "{}-{} epochs",
                        epochs.iter().min().unwrap_or(&0),
                        epochs.iter().max().unwrap_or(&0)
                    )
                };
                let span = match (from, to) {
                    (Some(a), Some(b)) => format!(", {} to {}", a.iso8601(), b.iso8601()),
                    _ => String::new(),
                };
                format!("{}: {reason} ({count}{span})", names.join(" "))
            })
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// The unhealthy satellites with their epoch counts.
    pub fn unhealthy_text(&self) -> String {
        self.unhealthy
            .iter()
            .map(|(s, (a, b, n))| format!("{s} ({n} epochs, {} to {})", a.iso8601(), b.iso8601()))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Which message served the lines of sight used, for constellations with more than one
    /// broadcast message (Galileo I/NAV and F/NAV): `E lines of sight used: F/NAV 41230, I/NAV
    /// 1204`.
    pub fn served_text(&self) -> Option<String> {
        let galileo: Vec<String> = self
            .served
            .iter()
            .filter(|((sys, _), _)| *sys == Constellation::Galileo)
            .map(|((_, m), n)| format!("{} {n}", message_name(*m)))
            .collect();
        (!galileo.is_empty()).then(|| {
            format!(
                "E lines of sight used by broadcast message: {}",
                galileo.join(", ")
            )
        })
    }
}

/// `I/NAV`, `F/NAV`, `LNAV`, ...
pub fn message_name(m: obs::nav::NavMessage) -> &'static str {
    match m {
        obs::nav::NavMessage::GalInav => "I/NAV",
        obs::nav::NavMessage::GalFnav => "F/NAV",
        other => other.rinex4_code(),
    }
}

/// The first message of each kind (messages alike but for their numbers count as one kind),
/// joined, with how many of each: a report of hundreds of skips in one line that still names
/// every distinct problem.
pub fn first_of_each_kind(messages: &[String]) -> String {
    let kind = |m: &str| -> String {
        // Past the "line N: " / "G05 2021-..: " prefix, letters only.
        let body = m.rsplit(": ").next().unwrap_or(m);
        body.chars()
            .filter(|c| c.is_alphabetic() || *c == ' ')
            .collect()
    };
    let mut kinds: Vec<(String, &String, usize)> = Vec::new();
    for m in messages {
        let k = kind(m);
        match kinds.iter_mut().find(|e| e.0 == k) {
            Some(e) => e.2 += 1,
            None => kinds.push((k, m, 1)),
        }
    }
    kinds
        .iter()
        .map(|(_, first, n)| {
            if *n > 1 {
                format!("{first} (and {} more like it)", n - 1)
            } else {
                first.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}
