//! `pvt_engine._native`, the compiled half of the Python package `pvt_engine`: the engine's
//! commands as functions over the same `pipeline` code and the same clap option declarations as
//! the CLI `pvt-app`. The Python half (`python/pvt_engine/__init__.py`) turns keyword options
//! into an argument list and the returned columns into pandas DataFrames.
//!
//! Every function releases the GIL while the engine runs and turns an error into
//! `pvt_engine.PvtError` carrying the CLI's one-line message (file and line included where the
//! reader gives them). No panic crosses into Python: the code paths return errors, and PyO3
//! turns a panic that would still happen into a Python exception.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod columns;
mod commands;
mod read;

create_exception!(
    pvt_engine,
    PvtError,
    PyValueError,
    "A bad option value, file or signal: the message is the one line the CLI prints (without \
     its `pvt-app: ` prefix), naming the option or the file and line."
);

/// The Python exception of an engine error: its context chain joined by ": ", as the CLI
/// prints it.
pub(crate) fn py_error(e: anyhow::Error) -> PyErr {
    PvtError::new_err(format!("{e:#}"))
}

/// The compiled module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("PvtError", m.py().get_type::<PvtError>())?;
    m.add_function(wrap_pyfunction!(commands::solve, m)?)?;
    m.add_function(wrap_pyfunction!(commands::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(commands::validate, m)?)?;
    m.add_function(wrap_pyfunction!(commands::monitor, m)?)?;
    m.add_class::<read::ObsReader>()?;
    Ok(())
}
