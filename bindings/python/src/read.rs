//! `read_obs`: an observation file (RINEX 2/3/4, CRINEX, gzip) decoded epoch by epoch by the
//! engine's reader, each chunk of epochs filled into column buffers (one row per present
//! observation: time, satellite, code, value, LLI, SSI) and handed to pandas.

use std::collections::HashMap;
use std::path::PathBuf;

use anyhow::Context;
use numpy::IntoPyArray;
use obs::time::Calendar;
use obs::{Epoch, TimeSystem};
use pipeline::run::EpochStream;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::py_error;

/// The nanoseconds from the Unix epoch (1970-01-01T00:00:00) to the origin of the engine's
/// counts (1980-01-06) on the same clock, from the engine's own calendar.
fn unix_ns_at_count_origin() -> anyhow::Result<i64> {
    let unix = Calendar {
        year: 1970,
        month: 1,
        day: 1,
        hour: 0,
        minute: 0,
        nanos_of_minute: 0,
    };
    Ok(-Epoch::from_calendar(unix, TimeSystem::Gpst)?.ns())
}

/// The datetime64[ns] value of an epoch read on its own clock (the clock reading as written,
/// as a naive timestamp: GPST files give GPST, UTC files UTC).
pub fn datetime64_ns(epoch: Epoch, origin_ns: i64) -> i64 {
    epoch.ns() + origin_ns
}

/// An observation file opened for reading chunk by chunk.
#[pyclass(module = "pvt_engine._native")]
pub struct ObsReader {
    /// The stream, `None` once it has ended (a mutex only to make the class `Sync`: Python
    /// holds a unique borrow while reading).
    stream: std::sync::Mutex<Option<EpochStream>>,
    origin_ns: i64,
    time_system: String,
    marker: String,
    epochs: u64,
}

/// The column buffers of one chunk.
#[derive(Default)]
struct Chunk {
    time_ns: Vec<i64>,
    sat: Vec<u32>,
    code: Vec<u32>,
    value: Vec<f64>,
    lli: Vec<i8>,
    lli_blank: Vec<bool>,
    ssi: Vec<i8>,
    ssi_blank: Vec<bool>,
}

/// Categories: each distinct text once, numbered in order of appearance.
#[derive(Default)]
struct Categories {
    names: Vec<String>,
    index: HashMap<String, u32>,
}

impl Categories {
    fn of(&mut self, text: String) -> u32 {
        if let Some(i) = self.index.get(&text) {
            return *i;
        }
        let i = self.names.len() as u32;
        self.names.push(text.clone());
        self.index.insert(text, i);
        i
    }
}

impl ObsReader {
    /// Decodes up to `max_epochs` epochs (all with `None`) into column buffers.
    fn fill(
        &mut self,
        max_epochs: Option<usize>,
    ) -> anyhow::Result<Option<(Chunk, Categories, Categories)>> {
        let slot = self
            .stream
            .get_mut()
            .map_err(|_| anyhow::anyhow!("an earlier read failed"))?;
        let Some(stream) = slot.as_mut() else {
            return Ok(None);
        };
        let mut chunk = Chunk::default();
        let (mut sats, mut codes) = (Categories::default(), Categories::default());
        let mut read = 0usize;
        while max_epochs.is_none_or(|m| read < m) {
            let Some(epoch) = stream.next() else {
                *slot = None;
                break;
            };
            let epoch = epoch?;
            read += 1;
            self.epochs += 1;
            let t = datetime64_ns(epoch.epoch(), self.origin_ns);
            for s in epoch.iter() {
                let header_codes = stream.header().codes(s.sat.system);
                let sat = sats.of(s.sat.to_string());
                for (code, o) in header_codes.iter().zip(s.obs) {
                    let Some(value) = o.value else { continue };
                    chunk.time_ns.push(t);
                    chunk.sat.push(sat);
                    chunk.code.push(codes.of(code.to_string()));
                    chunk.value.push(value);
                    chunk.lli.push(o.lli.map_or(0, |v| v as i8));
                    chunk.lli_blank.push(o.lli.is_none());
                    chunk.ssi.push(o.ssi.map_or(0, |v| v as i8));
                    chunk.ssi_blank.push(o.ssi.is_none());
                }
            }
            stream.give_back(epoch);
        }
        if read == 0 {
            return Ok(None);
        }
        Ok(Some((chunk, sats, codes)))
    }
}

#[pymethods]
impl ObsReader {
    /// Opens an observation file (RINEX 2/3/4, CRINEX, gzip); decoding runs on a thread of
    /// its own, ahead of the reads.
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<ObsReader> {
        py.detach(|| -> anyhow::Result<ObsReader> {
            let stream = EpochStream::open(&path)?;
            let header = stream.header();
            Ok(ObsReader {
                origin_ns: unix_ns_at_count_origin().context("the Unix epoch")?,
                time_system: header.time_system.rinex_code().to_string(),
                marker: header.marker_name.trim().to_string(),
                stream: std::sync::Mutex::new(Some(stream)),
                epochs: 0,
            })
        })
        .map_err(py_error)
    }

    /// The time system of the file's epochs (`GPS`, `GAL`, `UTC`...), as RINEX writes it.
    #[getter]
    fn time_system(&self) -> &str {
        &self.time_system
    }

    /// The marker name of the header.
    #[getter]
    fn marker_name(&self) -> &str {
        &self.marker
    }

    /// Epochs read so far.
    #[getter]
    fn epochs_read(&self) -> u64 {
        self.epochs
    }

    /// The next `max_epochs` epochs (all that are left with None) as a dict of columns:
    /// `time_ns` (int64 ns since 1970 on the file's clock), `satellite` and `code` (uint32
    /// codes into `satellites` and `codes`), `value` (float64), `lli`/`snr` (int8) with their
    /// blank masks `lli_blank`/`snr_blank`; None at the end of the file.
    #[pyo3(signature = (max_epochs=None))]
    fn read<'py>(
        &mut self,
        py: Python<'py>,
        max_epochs: Option<usize>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let filled = py.detach(|| self.fill(max_epochs)).map_err(py_error)?;
        let Some((c, sats, codes)) = filled else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("time_ns", c.time_ns.into_pyarray(py))?;
        d.set_item("satellite", c.sat.into_pyarray(py))?;
        d.set_item("code", c.code.into_pyarray(py))?;
        d.set_item("value", c.value.into_pyarray(py))?;
        d.set_item("lli", c.lli.into_pyarray(py))?;
        d.set_item("lli_blank", c.lli_blank.into_pyarray(py))?;
        d.set_item("snr", c.ssi.into_pyarray(py))?;
        d.set_item("snr_blank", c.ssi_blank.into_pyarray(py))?;
        d.set_item("satellites", sats.names)?;
        d.set_item("codes", codes.names)?;
        Ok(Some(d))
    }
}
