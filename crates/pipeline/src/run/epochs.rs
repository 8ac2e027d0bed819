//! Observation epochs streamed from one file or a session of files, decoded on a second thread.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use obs::{Constellation, ObsEpoch, ObsHeader};

/// Epochs decoded ahead of the engine (bounded: memory stays flat in file length; large enough
/// that decoding runs on while the navigation files are read).
const EPOCHS_IN_FLIGHT: usize = 512;

/// The epochs of an observation file: decoded on a thread of its own while the caller computes
/// (emptied epoch buffers are handed back for reuse), or in the caller's thread (a batch job,
/// whose parallelism is the other jobs).
pub struct EpochStream {
    header: ObsHeader,
    source: Source,
}

enum Source {
    Thread {
        epochs: std::sync::mpsc::Receiver<anyhow::Result<ObsEpoch>>,
        recycle: std::sync::mpsc::SyncSender<ObsEpoch>,
        skipped: std::sync::Arc<std::sync::atomic::AtomicUsize>,
        handle: Option<std::thread::JoinHandle<()>>,
    },
    Inline {
        reader: Box<obs::ObsReader<obs::TextReader>>,
        spare: Option<ObsEpoch>,
        shown: String,
        done: bool,
    },
}

impl EpochStream {
    /// Opens `path` and starts decoding on a thread of its own.
    pub fn open(path: &Path) -> anyhow::Result<EpochStream> {
        EpochStream::open_ahead(path, EPOCHS_IN_FLIGHT)
    }

    /// [`EpochStream::open`] with up to `in_flight` decoded epochs waiting (a batch's first
    /// jobs decode far ahead while the navigation files are read).
    pub fn open_ahead(path: &Path, in_flight: usize) -> anyhow::Result<EpochStream> {
        EpochStream::open_files(&[path.to_path_buf()], in_flight)
    }

    /// The files of one session (`--continuous`) as one stream, in the order given: each file
    /// must have the first one's marker, antenna offset and observation codes (else the stream
    /// ends with an error naming the file), and its epochs must follow the previous file's.
    pub fn open_session(paths: &[PathBuf]) -> anyhow::Result<EpochStream> {
        EpochStream::open_files(paths, EPOCHS_IN_FLIGHT)
    }

    fn open_files(paths: &[PathBuf], in_flight: usize) -> anyhow::Result<EpochStream> {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let Some(path) = paths.first() else {
            bail!("--obs: no observation file");
        };
        crate::output::protect(paths.iter().map(PathBuf::as_path));
        let mut reader = obs::open(path).with_context(|| format!("reading {}", path.display()))?;
        let header = reader.header().clone();
        let first_header = header.clone();
        let rest: Vec<PathBuf> = paths[1..].to_vec();
        let first_shown = path.display().to_string();
        let (tx, epochs) = std::sync::mpsc::sync_channel(in_flight.max(1));
        let (recycle, spare) = std::sync::mpsc::sync_channel::<ObsEpoch>(in_flight.max(1) + 2);
        let skipped = std::sync::Arc::new(AtomicUsize::new(0));
        let counter = skipped.clone();
        let handle = std::thread::spawn(move || {
            let mut shown = first_shown.clone();
            let mut earlier_skips = 0;
            let mut last: Option<obs::Epoch> = None;
            let mut next_files = rest.into_iter();
            loop {
                let mut epoch = spare.try_recv().unwrap_or_default();
                match reader.next_epoch(&mut epoch) {
                    Ok(true) => {
                        last = Some(epoch.epoch());
                        if tx.send(Ok(epoch)).is_err() {
                            return;
                        }
                    }
                    Ok(false) => {
                        earlier_skips += reader.skipped().len();
                        counter.store(earlier_skips, Ordering::Relaxed);
                        let Some(next) = next_files.next() else {
                            return;
                        };
                        let opened = obs::open(&next)
                            .with_context(|| format!("reading {}", next.display()))
                            .and_then(|r| {
                                session_mismatch(&first_header, r.header(), &first_shown, &next)
                                    .map_or(Ok(r), Err)
                            })
                            .and_then(|r| match (last, r.header().time_of_first_obs) {
                                (Some(a), Some(b)) if b <= a => Err(anyhow::anyhow!(
                                    "--continuous: {} starts at {}, not after the end of \
                                         {shown} ({}): give the files in time order",
                                    next.display(),
                                    b.iso8601(),
                                    a.iso8601()
                                )),
                                _ => Ok(r),
                            });
                        match opened {
                            Ok(r) => {
                                reader = r;
                                shown = next.display().to_string();
                            }
                            Err(e) => {
                                let _ = tx.send(Err(e));
                                return;
                            }
                        }
                    }
                    Err(e) => {
                        counter.store(earlier_skips + reader.skipped().len(), Ordering::Relaxed);
                        let _ = tx.send(Err(
                            anyhow::Error::new(e).context(format!("reading {shown}"))
                        ));
                        return;
                    }
                }
            }
        });
        Ok(EpochStream {
            header,
            source: Source::Thread {
                epochs,
                recycle,
                skipped,
                handle: Some(handle),
            },
        })
    }

    /// Opens `path` to be decoded in the caller's thread, epoch by epoch.
    pub fn open_inline(path: &Path) -> anyhow::Result<EpochStream> {
        crate::output::protect([path]);
        let reader = obs::open(path).with_context(|| format!("reading {}", path.display()))?;
        Ok(EpochStream {
            header: reader.header().clone(),
            source: Source::Inline {
                reader: Box::new(reader),
                spare: None,
                shown: path.display().to_string(),
                done: false,
            },
        })
    }

    /// The observation header.
    pub fn header(&self) -> &ObsHeader {
        &self.header
    }

    /// The next epoch, `None` at the end of the file.
    pub fn next(&mut self) -> Option<anyhow::Result<ObsEpoch>> {
        match &mut self.source {
            Source::Thread { epochs, .. } => epochs.recv().ok(),
            Source::Inline {
                reader,
                spare,
                shown,
                done,
            } => {
                if *done {
                    return None;
                }
                let mut epoch = spare.take().unwrap_or_default();
                match reader.next_epoch(&mut epoch) {
                    Ok(true) => Some(Ok(epoch)),
                    Ok(false) => {
                        *done = true;
                        None
                    }
                    Err(e) => {
                        *done = true;
                        Some(Err(
                            anyhow::Error::new(e).context(format!("reading {shown}"))
                        ))
                    }
                }
            }
        }
    }

    /// Gives a processed epoch's buffers back to the reader.
    pub fn give_back(&mut self, epoch: ObsEpoch) {
        match &mut self.source {
            Source::Thread { recycle, .. } => {
                let _ = recycle.try_send(epoch);
            }
            Source::Inline { spare, .. } => *spare = Some(epoch),
        }
    }

    /// Records the reader reported and skipped (final once `next` has returned `None`).
    pub fn skipped(&mut self) -> usize {
        match &mut self.source {
            Source::Thread {
                skipped, handle, ..
            } => {
                if let Some(h) = handle.take() {
                    let _ = h.join();
                }
                skipped.load(std::sync::atomic::Ordering::Relaxed)
            }
            Source::Inline { reader, .. } => reader.skipped().len(),
        }
    }
}

/// Why `next` cannot continue the session of `first` (`--continuous`): another marker, antenna
/// offset or observation codes would change what the filters and the truth mean.
fn session_mismatch(
    first: &ObsHeader,
    next: &ObsHeader,
    first_shown: &str,
    next_path: &Path,
) -> Option<anyhow::Error> {
    let what = if !first
        .marker_name
        .trim()
        .eq_ignore_ascii_case(next.marker_name.trim())
    {
        format!(
            "marker {:?}, not {:?}",
            next.marker_name.trim(),
            first.marker_name.trim()
        )
    } else if first.antenna_delta_hen_m != next.antenna_delta_hen_m {
        format!(
            "antenna offset {:?}, not {:?}",
            next.antenna_delta_hen_m, first.antenna_delta_hen_m
        )
    } else if let Some(sys) = Constellation::ALL
        .iter()
        .find(|&&sys| first.codes(sys) != next.codes(sys))
    {
        format!("other {sys} observation codes")
    } else {
        return None;
    };
    Some(anyhow::anyhow!(
        "--continuous: {} has {what} than {first_shown}: one session needs one station, \
         antenna offset and set of codes",
        next_path.display()
    ))
}

/// The observation epochs of a stream in time order, the first ones held back until the
/// interval is learnt from them ([`obs::interval`]; at most [`obs::interval::LEARN_SPACINGS`]
/// epochs, so memory stays flat).
///
/// An observation epoch that is not after the previous one is dropped and counted (issue 17):
/// one epoch is held until the next arrives, so that an epoch that jumped ahead (a later
/// minute typed in) is the one dropped rather than every epoch after it. Event records (flags
/// 2-5) pass as they come.
pub struct Epochs {
    stream: EpochStream,
    held: Option<ObsEpoch>,
    previous: Option<obs::Epoch>,
    failure: Option<anyhow::Error>,
    ahead: std::collections::VecDeque<anyhow::Result<ObsEpoch>>,
    /// The first dropped epochs and the epoch each was found next to.
    dropped: Vec<(obs::Epoch, obs::Epoch)>,
    dropped_count: usize,
    observation_epochs: u64,
    interval: obs::interval::NominalInterval,
}

/// Dropped epochs named in the note (the rest are counted).
const DROPPED_SHOWN: usize = 3;

impl Epochs {
    /// Reads the first epochs of `stream` and learns the interval from them.
    pub fn new(stream: EpochStream) -> Epochs {
        let header_s = stream.header().interval_s;
        let mut e = Epochs {
            stream,
            held: None,
            previous: None,
            failure: None,
            ahead: Default::default(),
            dropped: Vec::new(),
            dropped_count: 0,
            observation_epochs: 0,
            interval: obs::interval::nominal_interval(header_s, None),
        };
        let mut learner = obs::interval::IntervalLearner::new();
        while !learner.is_settled() {
            let Some(next) = e.ordered() else { break };
            if let Ok(epoch) = &next {
                if epoch.flag().is_observation() {
                    learner.push(epoch.epoch());
                }
            }
            let failed = next.is_err();
            e.ahead.push_back(next);
            if failed {
                break;
            }
        }
        e.interval = obs::interval::nominal_interval(header_s, learner.interval_ns());
        e
    }

    /// The observation header.
    pub fn header(&self) -> &ObsHeader {
        self.stream.header()
    }

    /// The interval of the run and, when the header disagrees, the warning.
    pub fn interval(&self) -> &obs::interval::NominalInterval {
        &self.interval
    }

    /// The next epoch in time order, `None` at the end of the file.
    pub fn next(&mut self) -> Option<anyhow::Result<ObsEpoch>> {
        let next = match self.ahead.pop_front() {
            Some(n) => Some(n),
            None => self.ordered(),
        };
        if let Some(Ok(e)) = &next {
            if e.flag().is_observation() {
                self.observation_epochs += 1;
            }
        }
        next
    }

    /// Gives a processed epoch's buffers back to the reader.
    pub fn give_back(&mut self, epoch: ObsEpoch) {
        self.stream.give_back(epoch);
    }

    /// Observation epochs handed out so far.
    pub fn observation_epochs(&self) -> u64 {
        self.observation_epochs
    }

    /// Records the reader reported and skipped (final once `next` has returned `None`).
    pub fn skipped(&mut self) -> usize {
        self.stream.skipped()
    }

    /// What to tell about epochs dropped for their time order (`None` when none was).
    pub fn disorder_note(&self) -> Option<String> {
        if self.dropped_count == 0 {
            return None;
        }
        let shown: Vec<String> = self
            .dropped
            .iter()
            .map(|(t, next_to)| format!("{} (next to {})", t.iso8601(), next_to.iso8601()))
            .collect();
        let more = self.dropped_count - self.dropped.len();
        Some(format!(
            "{} epoch(s) out of time order dropped: {}{}",
            self.dropped_count,
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        ))
    }

    fn drop_epoch(&mut self, epoch: ObsEpoch, next_to: obs::Epoch) {
        self.dropped_count += 1;
        if self.dropped.len() < DROPPED_SHOWN {
            self.dropped.push((epoch.epoch(), next_to));
        }
        self.stream.give_back(epoch);
    }

    /// The stream's next epoch, observation epochs in strictly increasing time.
    fn ordered(&mut self) -> Option<anyhow::Result<ObsEpoch>> {
        if let Some(e) = self.failure.take() {
            return Some(Err(e));
        }
        loop {
            let epoch = match self.stream.next() {
                None => return self.release_held().map(Ok),
                Some(Err(e)) => {
                    // What came before the failure first.
                    return match self.release_held() {
                        Some(h) => {
                            self.failure = Some(e);
                            Some(Ok(h))
                        }
                        None => Some(Err(e)),
                    };
                }
                Some(Ok(epoch)) => epoch,
            };
            if !epoch.flag().is_observation() {
                return Some(Ok(epoch));
            }
            let t = epoch.epoch();
            let after_previous = self.previous.map_or(true, |p| t.ns_since(p) > 0);
            match self.held.take() {
                None if after_previous => self.held = Some(epoch),
                None => {
                    let p = self.previous.unwrap_or(t);
                    self.drop_epoch(epoch, p);
                }
                Some(h) if t.ns_since(h.epoch()) > 0 => {
                    self.previous = Some(h.epoch());
                    self.held = Some(epoch);
                    return Some(Ok(h));
                }
                // Not after the held epoch but after the one before: the held epoch is the
                // one out of place (it jumped ahead).
                Some(h) if after_previous => {
                    self.drop_epoch(h, t);
                    self.held = Some(epoch);
                }
                Some(h) => {
                    let after = h.epoch();
                    self.held = Some(h);
                    self.drop_epoch(epoch, after);
                }
            }
        }
    }

    fn release_held(&mut self) -> Option<ObsEpoch> {
        let h = self.held.take()?;
        self.previous = Some(h.epoch());
        Some(h)
    }
}
