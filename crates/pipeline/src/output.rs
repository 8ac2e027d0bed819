//! Writing output files so that an interrupted run never leaves a half-written file under the
//! final name: write to a temporary sibling, flush, then rename. An output never replaces an
//! input of the run, a device node, a FIFO or a socket (issue 17): [`protect`] records the
//! inputs as they are named, [`check_writable`] refuses such an output before anything is
//! written.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{bail, Context};

/// The inputs of this run (as given, and canonical when they exist).
static INPUTS: Mutex<Vec<(PathBuf, Option<PathBuf>)>> = Mutex::new(Vec::new());

/// Records `paths` as inputs of this run: no output may replace them.
pub fn protect<'a>(paths: impl IntoIterator<Item = &'a Path>) {
    if let Ok(mut inputs) = INPUTS.lock() {
        for p in paths {
            inputs.push((p.to_path_buf(), std::fs::canonicalize(p).ok()));
        }
    }
}

/// Refuses an output `path` that names an input of the run (also through a link or another
/// spelling of the path) or an existing file that is not a regular one (`/dev/null`, a FIFO):
/// renaming over it would replace it.
pub fn check_writable(path: &Path) -> anyhow::Result<()> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    if meta.is_dir() {
        bail!("writing {}: is a directory", path.display());
    }
    if !meta.is_file() {
        bail!(
            "writing {}: not a regular file (a device, FIFO or socket is never replaced; without \
             --out the rows go to stdout)",
            path.display()
        );
    }
    let canonical = std::fs::canonicalize(path).ok();
    let inputs = INPUTS.lock().map(|i| i.clone()).unwrap_or_default();
    for (given, input) in &inputs {
        let same = match (&canonical, input) {
            (Some(a), Some(b)) => a == b || same_file(&meta, b),
            _ => false,
        };
        if same {
            bail!(
                "writing {}: it is the input {}, which an output never replaces",
                path.display(),
                given.display()
            );
        }
    }
    Ok(())
}

/// Whether `meta` and `other` are the same file (device and inode; hard links too).
#[cfg(unix)]
fn same_file(meta: &std::fs::Metadata, other: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    std::fs::metadata(other).is_ok_and(|m| m.dev() == meta.dev() && m.ino() == meta.ino())
}

#[cfg(not(unix))]
fn same_file(_meta: &std::fs::Metadata, _other: &Path) -> bool {
    false
}

/// The temporary sibling of `path` used while writing.
pub fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

/// Writes `bytes` to `path` atomically (same-folder rename).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    check_writable(path)?;
    let tmp = temporary(path);
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("writing {}", path.display()))
}

/// A file written piece by piece (an output too large to build in memory) under its temporary
/// sibling and renamed to its name by [`AtomicFile::commit`]; dropped uncommitted (an error
/// on the way), the sibling is removed and `path` is untouched.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<std::io::BufWriter<std::fs::File>>,
}

impl AtomicFile {
    /// Starts writing `path` (its temporary sibling).
    pub fn create(path: &Path) -> anyhow::Result<AtomicFile> {
        if path.is_dir() {
            anyhow::bail!("writing {}: is a directory", path.display());
        }
        // Never an input of the run, a device node, a FIFO or a socket (issue 17).
        check_writable(path)?;
        let tmp = temporary(path);
        let f =
            std::fs::File::create(&tmp).with_context(|| format!("writing {}", path.display()))?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            writer: Some(std::io::BufWriter::with_capacity(1 << 16, f)),
        })
    }

    /// Flushes, syncs and renames the file to its name.
    pub fn commit(mut self) -> anyhow::Result<()> {
        let result = (|| -> std::io::Result<()> {
            if let Some(w) = self.writer.take() {
                let f = w.into_inner().map_err(|e| e.into_error())?;
                f.sync_all()?;
            }
            std::fs::rename(&self.tmp, &self.path)
        })();
        result.with_context(|| format!("writing {}", self.path.display()))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.writer {
            Some(w) => w.write(buf),
            None => Err(std::io::Error::other("file already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.writer {
            Some(w) => w.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() || self.tmp.exists() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Where the rows go: a temporary sibling of the output file (renamed when complete) or stdout.
pub enum Sink {
    /// A file, written under its temporary sibling.
    File {
        /// The temporary sibling written.
        tmp: PathBuf,
        /// The final name.
        path: PathBuf,
        /// The writer of `tmp`.
        w: std::io::BufWriter<std::fs::File>,
    },
    /// Standard output.
    Stdout(std::io::BufWriter<std::io::Stdout>),
}

impl Sink {
    /// Opens `out` (stdout when `None`), refused when it would replace an input.
    pub fn open(out: Option<&Path>) -> anyhow::Result<Sink> {
        match out {
            None => Ok(Sink::Stdout(std::io::BufWriter::new(std::io::stdout()))),
            Some(path) => {
                check_writable(path)?;
                let tmp = temporary(path);
                let f = std::fs::File::create(&tmp)
                    .with_context(|| format!("writing {}", path.display()))?;
                Ok(Sink::File {
                    tmp,
                    path: path.to_path_buf(),
                    w: std::io::BufWriter::new(f),
                })
            }
        }
    }
    /// Writes `text`.
    pub fn write(&mut self, text: &str) -> anyhow::Result<()> {
        match self {
            Sink::File { path, w, .. } => w
                .write_all(text.as_bytes())
                .with_context(|| format!("writing {}", path.display())),
            Sink::Stdout(w) => w.write_all(text.as_bytes()).context("writing to stdout"),
        }
    }
    /// Flushes, syncs and renames a file to its name.
    pub fn finish(self) -> anyhow::Result<()> {
        match self {
            Sink::File { tmp, path, w } => {
                let f = w
                    .into_inner()
                    .map_err(|e| e.into_error())
                    .with_context(|| format!("writing {}", path.display()))?;
                f.sync_all()
                    .with_context(|| format!("writing {}", path.display()))?;
                std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))
            }
            Sink::Stdout(mut w) => w.flush().context("writing to stdout"),
        }
    }
    /// Whether the rows go to a file.
    pub fn is_file(&self) -> bool {
        matches!(self, Sink::File { .. })
    }

    /// Finishes a file with `prefix` before what was written (copied, never held in memory).
    pub fn finish_with_prefix(self, prefix: &str) -> anyhow::Result<()> {
        match self {
            Sink::File { tmp, path, w } => {
                let ctx = || format!("writing {}", path.display());
                let f = w
                    .into_inner()
                    .map_err(|e| e.into_error())
                    .with_context(ctx)?;
                drop(f);
                let body = temporary(&path.with_extension("body"));
                std::fs::rename(&tmp, &body).with_context(ctx)?;
                let result = (|| -> std::io::Result<()> {
                    let mut out = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
                    out.write_all(prefix.as_bytes())?;
                    std::io::copy(&mut std::fs::File::open(&body)?, &mut out)?;
                    let f = out.into_inner().map_err(|e| e.into_error())?;
                    f.sync_all()?;
                    std::fs::rename(&tmp, &path)
                })();
                let _ = std::fs::remove_file(&body);
                if result.is_err() {
                    let _ = std::fs::remove_file(&tmp);
                }
                result.with_context(ctx)
            }
            Sink::Stdout(mut w) => w.flush().context("writing to stdout"),
        }
    }

    /// Drops a partly written file (the final name is never created).
    pub fn abandon(&self) {
        if let Sink::File { tmp, .. } = self {
            let _ = std::fs::remove_file(tmp);
        }
    }
}
