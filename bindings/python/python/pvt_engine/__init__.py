"""pvt_engine: carrier-smoothed GNSS positioning with propagated error bounds, from Python.

The functions run the same code as the CLI ``pvt-app`` (the Rust crate ``pipeline``) and take
its options as keyword arguments: ``smoothing_s=60`` is ``--smoothing-s 60``, ``beidou_geo=True``
is ``--beidou-geo``, a list repeats the option (``systems=["G", "E"]``). The names, defaults,
validation and error messages are the CLI's own (the same clap declarations parse them); a bad
value raises :class:`PvtError` with the line the CLI prints. The GIL is released while the
engine runs, so threads (or Dask workers) run several files at once.

Tables are pandas DataFrames with the columns of the CLI's CSV (docs/output.md), times as
datetime64[ns], units in the names.
"""

from __future__ import annotations

import json
import os
from typing import Any, Iterator, Sequence, Union

import numpy as np
import pandas as pd

from . import _native
from ._native import ObsReader, PvtError

__all__ = [
    "PvtError",
    "ObsReader",
    "read_obs",
    "iter_obs",
    "solve",
    "options_argv",
]

PathLike = Union[str, "os.PathLike[str]"]


def _text(value: Any) -> str:
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def options_argv(**options: Any) -> list[str]:
    """The CLI arguments of keyword options: ``name=value`` becomes ``--name=value`` (``_`` as
    ``-``), ``True`` a bare flag, ``None`` and ``False`` nothing, a list or tuple one
    ``--name=item`` per item (a comma-separated option takes either form)."""
    argv: list[str] = []
    for name, value in options.items():
        flag = "--" + name.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            argv.append(flag)
            continue
        items = value if isinstance(value, (list, tuple)) else [value]
        argv.extend(f"{flag}={_text(v)}" for v in items)
    return argv


def _frame(columns: list) -> pd.DataFrame:
    """A DataFrame of the native columns ``(name, kind, values, mask)``."""
    data: dict[str, Any] = {}
    for name, kind, values, mask in columns:
        if kind == "float":
            col: Any = values
        elif kind == "int":
            col = pd.arrays.IntegerArray(values, mask)
        elif kind == "bool":
            col = pd.arrays.BooleanArray(values, mask)
        else:
            col = pd.Series(values, dtype=object)
            if name.startswith("time") and col.notna().any():
                col = pd.to_datetime(col, format="ISO8601").astype("datetime64[ns]")
        data[name] = col
    return pd.DataFrame(data)


def _paths(value: Union[PathLike, Sequence[PathLike]]) -> list:
    if isinstance(value, (str, os.PathLike)):
        return [value]
    return list(value)


def solve(
    obs: Union[PathLike, Sequence[PathLike]],
    nav: Union[PathLike, Sequence[PathLike]],
    **options: Any,
) -> tuple[pd.DataFrame, dict]:
    """Positions, DOPs, formal σ and protection levels per epoch of one observation file
    (``pvt-app solve --obs OBS --nav NAV ...``).

    ``nav`` is a path or a list of paths (files, directories or globs, several days merge);
    ``obs`` a path, or a list with ``continuous=True``. ``options`` are the CLI's (``sp3``,
    ``systems``, ``smoothing_s``, ``elevation_mask_deg``, ``weighting``, ``truth``, ...).

    Returns the rows of the CSV as a DataFrame (``time_gpst`` datetime64[ns] on the GPS clock,
    ``week``, ``tow_s``, ``status``, ``x_m``..., the numbers as the CSV writes them) and the
    run's summary as a dict (``epochs``, ``solved``, ``statuses``, ``over_solved``,
    ``accuracy``, ``skipped``, ``notes``, ``signals``, ``text``: the summary the CLI prints).

    Raises :class:`PvtError` on a bad option value, file or signal.
    """
    argv = options_argv(obs=_paths(obs), nav=_paths(nav), **options)
    columns, summary = _native.solve(argv)
    return _frame(columns), json.loads(summary)


def _obs_frame(chunk: dict, reader: ObsReader) -> pd.DataFrame:
    frame = pd.DataFrame(
        {
            "time": chunk["time_ns"].view("datetime64[ns]"),
            "satellite": pd.Categorical.from_codes(
                chunk["satellite"].astype(np.int64), categories=chunk["satellites"]
            ),
            "code": pd.Categorical.from_codes(
                chunk["code"].astype(np.int64), categories=chunk["codes"]
            ),
            "value": chunk["value"],
            "lli": pd.arrays.IntegerArray(chunk["lli"], chunk["lli_blank"]),
            "snr": pd.arrays.IntegerArray(chunk["snr"], chunk["snr_blank"]),
        }
    )
    frame.attrs["time_system"] = reader.time_system
    frame.attrs["marker_name"] = reader.marker_name
    return frame


def iter_obs(path: PathLike, chunk_epochs: int = 2880) -> Iterator[pd.DataFrame]:
    """The observations of a file as DataFrames of ``chunk_epochs`` epochs each (the last may
    be shorter), decoded as they are asked for: memory stays that of one chunk. Columns as
    :func:`read_obs`."""
    if chunk_epochs < 1:
        raise PvtError(f"chunk_epochs: {chunk_epochs}: give at least 1 epoch a chunk")
    reader = ObsReader(os.fspath(path))
    while (chunk := reader.read(chunk_epochs)) is not None:
        yield _obs_frame(chunk, reader)


def read_obs(path: PathLike) -> pd.DataFrame:
    """The observations of a file (RINEX 2/3/4, CRINEX, gzip) as one DataFrame, one row per
    observation present in the file: ``time`` (datetime64[ns], the epoch as written, on the
    clock in ``frame.attrs["time_system"]``), ``satellite`` (``G05``), ``code`` (RINEX 3
    observation code, ``C1C``), ``value`` (m, cycles, Hz or dB-Hz as the code says), ``lli``
    and ``snr`` (the loss-of-lock and signal-strength indicators, Int8, <NA> when blank).

    The file is decoded epoch by epoch into column buffers (no Python object per value); for
    files that do not fit in memory use :func:`iter_obs`.
    """
    reader = ObsReader(os.fspath(path))
    chunk = reader.read(None)
    if chunk is None:
        empty = {
            "time_ns": np.zeros(0, np.int64),
            "satellite": np.zeros(0, np.uint32),
            "code": np.zeros(0, np.uint32),
            "value": np.zeros(0),
            "lli": np.zeros(0, np.int8),
            "lli_blank": np.zeros(0, bool),
            "snr": np.zeros(0, np.int8),
            "snr_blank": np.zeros(0, bool),
            "satellites": [],
            "codes": [],
        }
        return _obs_frame(empty, reader)
    return _obs_frame(chunk, reader)
