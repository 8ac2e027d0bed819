//! Rows of a command's CSV (any [`Columns`]) gathered column by column and handed to Python as
//! numpy arrays (numbers, flags) or lists (text), each with its kind, for pandas.

use numpy::IntoPyArray;
use pipeline::rows::{Cell, Columns};
use pyo3::prelude::*;
use pyo3::types::PyList;

/// The columns of a table, in the order of its file.
#[derive(Default)]
pub struct Table {
    names: Vec<&'static str>,
    cells: Vec<Vec<Cell>>,
}

impl Table {
    /// Adds one row; the first fixes the columns (every row of a file has the same).
    pub fn push(&mut self, row: &dyn Columns) -> anyhow::Result<()> {
        let cells = row.cells();
        if self.names.is_empty() && self.cells.is_empty() {
            self.names = cells.iter().map(|(n, _)| *n).collect();
            self.cells = vec![Vec::new(); cells.len()];
        }
        if cells.len() != self.names.len() {
            anyhow::bail!(
                "a row of {} columns in a table of {}",
                cells.len(),
                self.names.len()
            );
        }
        for (column, (_, cell)) in self.cells.iter_mut().zip(cells) {
            column.push(cell);
        }
        Ok(())
    }

    /// Names only, for a table without rows (`names` as the file's header has them).
    pub fn with_names(names: Vec<&'static str>) -> Table {
        let cells = vec![Vec::new(); names.len()];
        Table { names, cells }
    }

    /// The columns as a list of `(name, kind, values, mask)`: kind `float` (float64 array,
    /// NaN where the file has an empty field; a number as written, its decimals), `int` and
    /// `bool` (int64/bool array and a bool mask of the empty fields), `str` (a list of str or
    /// None; satellite lists `;`-joined as in the file).
    pub fn into_py<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for (name, cells) in self.names.into_iter().zip(self.cells) {
            let kind = kind_of(&cells);
            let mask: Vec<bool> = cells.iter().map(|c| matches!(c, Cell::Empty)).collect();
            let mask = mask.into_pyarray(py).into_any();
            let (values, mask): (Bound<'py, PyAny>, Bound<'py, PyAny>) = match kind {
                "float" => {
                    let v: Vec<f64> = cells.iter().map(number).collect();
                    (v.into_pyarray(py).into_any(), py.None().into_bound(py))
                }
                "int" => {
                    let v: Vec<i64> = cells
                        .iter()
                        .map(|c| if let Cell::Int(n) = c { *n } else { 0 })
                        .collect();
                    (v.into_pyarray(py).into_any(), mask)
                }
                "bool" => {
                    let v: Vec<bool> = cells
                        .iter()
                        .map(|c| matches!(c, Cell::Flag(true)))
                        .collect();
                    (v.into_pyarray(py).into_any(), mask)
                }
                _ => {
                    let v: Vec<Option<String>> = cells
                        .iter()
                        .map(|c| match c {
                            Cell::Empty => None,
                            c => Some(c.text()),
                        })
                        .collect();
                    (v.into_pyobject(py)?.into_any(), py.None().into_bound(py))
                }
            };
            out.append((name, kind, values, mask))?;
        }
        Ok(out)
    }
}

/// The kind of a column: `float` when any cell is a real number, else `int`, `bool`, or `str`.
fn kind_of(cells: &[Cell]) -> &'static str {
    let any = |f: fn(&Cell) -> bool| cells.iter().any(f);
    let only = |f: fn(&Cell) -> bool| cells.iter().all(|c| matches!(c, Cell::Empty) || f(c));
    let numeric = |c: &Cell| matches!(c, Cell::Int(_) | Cell::Fixed(..) | Cell::Real(..));
    if any(|c| matches!(c, Cell::Fixed(..) | Cell::Real(..))) && only(numeric) {
        "float"
    } else if any(|c| matches!(c, Cell::Int(_))) && only(|c| matches!(c, Cell::Int(_))) {
        "int"
    } else if any(|c| matches!(c, Cell::Flag(_))) && only(|c| matches!(c, Cell::Flag(_))) {
        "bool"
    } else {
        "str"
    }
}

/// A numeric cell's value as the file's JSON has it ([`Cell::json`]: a fixed-decimal number as
/// written, a real at full precision), NaN for an empty field.
fn number(cell: &Cell) -> f64 {
    cell.json().as_f64().unwrap_or(f64::NAN)
}
