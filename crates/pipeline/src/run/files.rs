//! Input paths expanded (folders, globs) and sniffed by kind; the progress bar of a run.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::ObsHeader;

/// What [`expand_inputs`] looks for in a directory or a glob.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// RINEX/CRINEX observation files.
    Observation,
    /// RINEX navigation files.
    Navigation,
}

/// Expands files, directories and globs (`*`, `?`, `[...]`; quoted so that the shell leaves
/// them) into a sorted list of files. A named file is kept as it is (a bad one is that job's
/// error); a directory or a glob contributes the files whose first line says they are of
/// `kind`, so a folder holding observation, navigation and SP3 files can be given to both
/// `--obs` and `--nav`.
pub fn expand_inputs(paths: &[PathBuf], kind: FileKind) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        let text = p.to_string_lossy();
        let is_glob = !p.exists() && text.contains(['*', '?', '[']);
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && sniff(f) == Some(kind))
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{}: no {} file in the directory", p.display(), kind.noun());
            }
            out.extend(found);
        } else if is_glob {
            let mut found: Vec<PathBuf> = glob::glob(&text)
                .with_context(|| format!("{text}: not a valid pattern"))?
                .filter_map(Result::ok)
                .filter(|f| f.is_file() && sniff(f) == Some(kind))
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{text}: no {} file matches", kind.noun());
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    crate::output::protect(out.iter().map(PathBuf::as_path));
    Ok(out)
}

impl FileKind {
    fn noun(self) -> &'static str {
        match self {
            FileKind::Observation => "observation",
            FileKind::Navigation => "navigation",
        }
    }
}

/// The kind of a RINEX file from its first line (after any supported compression, detected by
/// content), `None` for anything else.
fn sniff(path: &Path) -> Option<FileKind> {
    use std::io::BufRead as _;
    use std::io::Read as _;
    let reader = obs::open_decompressed(path).ok()?;
    let mut first = Vec::new();
    reader.take(200).read_until(b'\n', &mut first).ok()?;
    let line = String::from_utf8_lossy(&first);
    let label = line.get(60..).unwrap_or("").trim_end();
    if label.starts_with("CRINEX VERS") {
        return Some(FileKind::Observation);
    }
    if !label.starts_with("RINEX VERSION / TYPE") {
        return None;
    }
    match line.as_bytes().get(20) {
        Some(b'O') => Some(FileKind::Observation),
        Some(b'N' | b'G' | b'H' | b'L') => Some(FileKind::Navigation),
        _ => None,
    }
}

/// The ENU error of `pos` against `truth` (m), in the frame of the truth.
pub fn enu_error(truth_ecef_m: [f64; 3], pos_ecef_m: [f64; 3]) -> [f64; 3] {
    let g = pvt::geodesy::ecef_to_geodetic(truth_ecef_m);
    let d = [
        pos_ecef_m[0] - truth_ecef_m[0],
        pos_ecef_m[1] - truth_ecef_m[1],
        pos_ecef_m[2] - truth_ecef_m[2],
    ];
    pvt::geodesy::ecef_to_enu(g, d)
}

pub(crate) fn progress_bar(enabled: bool, header: &ObsHeader) -> Option<indicatif::ProgressBar> {
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let expected = match (
        header.time_of_first_obs,
        header.time_of_last_obs,
        header.interval_s,
    ) {
        (Some(a), Some(b), Some(dt)) if dt > 0.0 => (b.seconds_since(a) / dt).round() as u64 + 1,
        _ => 0,
    };
    let bar = indicatif::ProgressBar::new(expected);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {pos}/{len} epochs [{elapsed_precise}] {wide_bar}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(bar)
}
