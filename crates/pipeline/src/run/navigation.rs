//! Navigation files merged into one ephemeris store, and the read-ahead reader of large inputs.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::Constellation;

use pvt::EphemerisStore;

use super::*;

/// Merged navigation files: one ephemeris store over all of them (several days, several
/// stations' files), and what each file said of the ionosphere.
pub struct Navigation {
    /// Every ephemeris of the files, by satellite (exact repeats once).
    pub store: EphemerisStore,
    /// Per file: its ephemerides' reference-time span and its GPS Klobuchar coefficients.
    files: Vec<NavSpan>,
    /// The T_GD and ISC terms of the GPS/QZSS CNAV records of the files (RINEX 4).
    pub inter_signal: Vec<obs::nav::InterSignalCorrections>,
}

/// What a navigation file covers.
struct NavSpan {
    first: obs::Epoch,
    last: obs::Epoch,
    klobuchar: Option<([f64; 4], [f64; 4])>,
}

impl Navigation {
    /// Reads and merges navigation files, decoding the ephemerides of `systems` only (the
    /// others are never used by the run; a merged daily file is mostly SBAS and GLONASS).
    pub fn load(paths: &[PathBuf], systems: &[Constellation]) -> anyhow::Result<Navigation> {
        let mut store = EphemerisStore::new();
        let mut files = Vec::new();
        let mut empty = Vec::new();
        let mut inter_signal = Vec::new();
        let options = obs::nav::ReadOptions::systems(systems);
        for p in paths {
            let reader = read_ahead(p).with_context(|| format!("reading {}", p.display()))?;
            let nav = obs::nav::read_with(reader, &options)
                .with_context(|| format!("reading {}", p.display()))?;
            if !nav.skipped.is_empty() {
                let texts: Vec<String> = nav.skipped.iter().map(|e| e.to_string()).collect();
                eprintln!(
                    "pvt-app: {}: {} navigation record(s) skipped: {}",
                    p.display(),
                    nav.skipped.len(),
                    first_of_each_kind(&texts)
                );
            }
            let times = nav
                .ephemerides
                .iter()
                .map(|e| e.reference_time().to_system(obs::TimeSystem::Gpst));
            let (Some(first), Some(last)) = (times.clone().min(), times.max()) else {
                // A file of other constellations (a GLONASS-only RINEX 2 `g` file in a folder
                // of navigation files) is passed over; nothing usable at all is an error.
                empty.push(p.display().to_string());
                continue;
            };
            store.extend(nav.ephemerides.iter());
            inter_signal.extend_from_slice(&nav.inter_signal);
            files.push(NavSpan {
                first,
                last,
                klobuchar: nav.header_klobuchar(Constellation::Gps),
            });
        }
        let wanted: Vec<String> = systems.iter().map(|s| s.to_string()).collect();
        if files.is_empty() {
            bail!(
                "reading {}: no ephemeris of {} in the navigation files",
                empty.join(", "),
                wanted.join(", ")
            );
        }
        for name in &empty {
            eprintln!(
                "pvt-app: {name}: no ephemeris of {}, passed over",
                wanted.join(", ")
            );
        }
        let implausible: Vec<String> = store
            .implausible()
            .iter()
            .map(|(e, why)| format!("{} {}: {why}", e.sat(), e.reference_time().iso8601()))
            .collect();
        if !implausible.is_empty() {
            eprintln!(
                "pvt-app: {} implausible ephemeris record(s) skipped: {}",
                implausible.len(),
                first_of_each_kind(&implausible)
            );
        }
        Ok(Navigation {
            store,
            files,
            inter_signal,
        })
    }

    /// The GPS Klobuchar coefficients for observations starting at `t`: those of the file whose
    /// ephemerides cover `t` (the matching day of a merged set), else of the nearest file, else
    /// of the first file that has them.
    pub fn klobuchar_at(&self, t: Option<obs::Epoch>) -> Option<([f64; 4], [f64; 4])> {
        let with: Vec<&NavSpan> = self
            .files
            .iter()
            .filter(|f| f.klobuchar.is_some())
            .collect();
        let Some(t) = t.map(|t| t.to_system(obs::TimeSystem::Gpst)) else {
            return with.first().and_then(|f| f.klobuchar);
        };
        let distance_s = |f: &NavSpan| {
            if t < f.first {
                f.first.seconds_since(t)
            } else if t > f.last {
                t.seconds_since(f.last)
            } else {
                0.0
            }
        };
        with.iter()
            .min_by(|a, b| distance_s(a).total_cmp(&distance_s(b)))
            .and_then(|f| f.klobuchar)
    }
}

/// `path` decompressed on a thread of its own, a few blocks ahead of the reader: inflating a
/// daily navigation file (9 MB of text) is 40 % of reading it, and runs beside the parsing.
pub fn read_ahead(path: &Path) -> std::io::Result<std::io::BufReader<ReadAhead>> {
    use std::io::Read as _;
    const BLOCK: usize = 256 * 1024;
    let mut source = obs::open_decompressed(path)?;
    let (tx, rx) = std::sync::mpsc::sync_channel::<std::io::Result<Vec<u8>>>(4);
    std::thread::spawn(move || loop {
        let mut block = vec![0; BLOCK];
        let mut filled = 0;
        // Full blocks, so that the parser is woken once per block.
        while filled < BLOCK {
            match source.read(&mut block[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    // A damaged stream: what was decoded before the damage is read first
                    // (issue 16; an empty block would say end of file).
                    block.truncate(filled);
                    if filled > 0 {
                        let _ = tx.send(Ok(block));
                    }
                    let _ = tx.send(Err(e));
                    return;
                }
            }
        }
        block.truncate(filled);
        let end = filled == 0;
        if tx.send(Ok(block)).is_err() || end {
            return;
        }
    });
    Ok(std::io::BufReader::with_capacity(
        BLOCK,
        ReadAhead {
            blocks: rx,
            current: Vec::new(),
            at: 0,
        },
    ))
}

/// The reading end of [`read_ahead`].
pub struct ReadAhead {
    blocks: std::sync::mpsc::Receiver<std::io::Result<Vec<u8>>>,
    current: Vec<u8>,
    at: usize,
}

impl std::io::Read for ReadAhead {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.at == self.current.len() {
            match self.blocks.recv() {
                Ok(Ok(block)) => {
                    self.current = block;
                    self.at = 0;
                }
                Ok(Err(e)) => return Err(e),
                // The thread ended after the empty block: end of file.
                Err(_) => return Ok(0),
            }
        }
        let n = buf.len().min(self.current.len() - self.at);
        buf[..n].copy_from_slice(&self.current[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}
