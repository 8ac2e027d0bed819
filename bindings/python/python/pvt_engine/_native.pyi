"""Type stubs of the compiled module ``pvt_engine._native`` (use the functions of
``pvt_engine``: they build the argument lists and the DataFrames)."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
import numpy.typing as npt

class PvtError(ValueError):
    """A bad option value, file or signal: the one line the CLI prints (without its
    ``pvt-app: `` prefix), naming the option or the file and line."""

# One column of a table: (name, kind, values, mask). kind "float": float64 array, NaN where
# the CSV field is empty, mask None; "int"/"bool": int64/bool array and the bool mask of empty
# fields; "str": a list of str or None, mask None.
Column = tuple[str, str, Any, Optional[npt.NDArray[np.bool_]]]

def solve(argv: list[str], truth_optional: bool = False) -> tuple[list[Column], str]:
    """``pvt-app solve`` over ``argv`` (the CLI's options after ``solve``): the columns of its
    CSV and the run's summary as JSON text; ``truth_optional``: a --truth-csv without a row for
    the station-day as a batch job takes it (solved without, noted). Raises PvtError."""

def calibrate(argv: list[str]) -> tuple[str, str]:
    """``pvt-app calibrate`` over ``argv``: the table as the CLI writes it (JSON text) and the
    run's report as JSON. Raises PvtError."""

def validate(argv: list[str]) -> str:
    """``pvt-app validate`` over ``argv``: the check as ``validate --out`` writes it, with
    ``text``, ``log`` and ``under_bound``, as JSON. Raises PvtError."""

def monitor(argv: list[str]) -> tuple[list[Column], str]:
    """``pvt-app monitor`` over ``argv``: the columns of residuals.csv and the summary as JSON.
    Raises PvtError."""

class ObsReader:
    """An observation file (RINEX 2/3/4, CRINEX, gzip) opened for reading chunk by chunk."""

    def __init__(self, path: str) -> None: ...
    @property
    def time_system(self) -> str:
        """The time system of the file's epochs (``GPS``, ``GAL``, ``UTC``...)."""
    @property
    def marker_name(self) -> str:
        """The marker name of the header."""
    @property
    def epochs_read(self) -> int:
        """Epochs read so far."""
    def read(self, max_epochs: Optional[int] = None) -> Optional[dict[str, Any]]:
        """The next ``max_epochs`` epochs (all that are left with None) as columns: time_ns
        (int64), satellite and code (uint32 codes into the lists satellites and codes), value
        (float64), lli and snr (int8) with lli_blank and snr_blank (bool); None at the end."""
