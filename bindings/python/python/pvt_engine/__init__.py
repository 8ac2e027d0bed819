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
    "calibrate",
    "validate",
    "monitor",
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
    *,
    truth_optional: bool = False,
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
    ``accuracy``, ``skipped``, ``notes``, ``signals``, ``sis``, ``text``: the summary the CLI
    prints, ``row``: the file's row of ``solve --out-dir``'s summary.csv, cell by cell).

    ``truth_optional=True`` treats ``truth_csv`` as a job of ``solve --out-dir`` does: a
    station-day without a row is solved without the truth, the note ``no truth: ...`` first in
    ``notes`` (by default it is refused, as ``pvt-app solve`` refuses it).

    Raises :class:`PvtError` on a bad option value, file or signal.
    """
    argv = options_argv(obs=_paths(obs), nav=_paths(nav), **options)
    columns, summary = _native.solve(argv, truth_optional)
    return _frame(columns), json.loads(summary)


def calibrate(
    obs: Union[PathLike, Sequence[PathLike]],
    nav: Union[PathLike, Sequence[PathLike]],
    **options: Any,
) -> tuple[dict, str, dict]:
    """The elevation-dependent error model from raw code-minus-carrier, pooled over the
    observation files (``pvt-app calibrate --obs OBS --nav NAV --out TABLE ...``).

    ``options`` are the CLI's (``bin_deg``, ``elevation_mask_deg``, ``noise_floor_m``,
    ``smoothing_s``, ``systems``, ``combination``, ``min_arc_s``, ``max_lag_s``,
    ``max_tau_s``, ``sp3``, ``clk``, ``check``, ``check_epochs``, ``check_min_arcs``,
    ``from_``/``to`` as ``**{"from": ...}``...); nothing is written.

    Returns the calibration table as a dict, the same table as the JSON text the CLI writes
    (``--out``; ``validate`` and ``solve(calibration=...)`` read it from a file), and the run's
    report as a dict: ``log`` (the text the CLI prints), ``check`` (with ``check=True``: the
    cells as ``--check-out`` writes them, else None), ``under_bound`` (the CLI's message when a
    judged cell under-bounds, its exit 1; else None), ``epochs``, ``samples``, ``interval_s``,
    ``marker``.
    """
    argv = options_argv(obs=_paths(obs), nav=_paths(nav), **options)
    table, report = _native.calibrate(argv)
    return json.loads(table), table, json.loads(report)


def validate(
    obs: Union[PathLike, Sequence[PathLike]],
    nav: Union[PathLike, Sequence[PathLike]],
    calibration: PathLike,
    **options: Any,
) -> tuple[pd.DataFrame, dict]:
    """A calibration table checked on other data with filters restarted at every epoch
    (``pvt-app validate --calibration TABLE --obs OBS --nav NAV ...``).

    Returns the cells (one row per model, elevation bin and filter age: empirical σ over
    propagated σ, its standard error, arcs, verdict) as a DataFrame and the whole report as a
    dict, as ``validate --out`` writes it, plus ``text`` (the report the CLI prints), ``log``
    (its per-file lines) and ``under_bound`` (the CLI's message when a judged cell
    under-bounds, its exit 1; else None). An under-bounding model is a result, not an error.
    """
    argv = options_argv(calibration=calibration, obs=_paths(obs), nav=_paths(nav), **options)
    report = json.loads(_native.validate(argv))
    return pd.DataFrame(report.get("cells", [])), report


def monitor(
    obs: PathLike,
    nav: Union[PathLike, Sequence[PathLike]],
    **options: Any,
) -> tuple[pd.DataFrame, dict]:
    """Range-domain integrity monitoring at a known station (``pvt-app monitor``): every line
    of sight at every epoch, its residual at the known position, σ, r/σ and alarm.

    Needs ``truth="X,Y,Z"`` or ``truth_csv=...``; other options as :func:`solve` and
    ``k_alarm``. Returns the rows of the CLI's residuals.csv as a DataFrame (``time_gpst``
    datetime64[ns], ``sat``, ``elevation_deg``, ``azimuth_deg``, ``k``, ``residual_m``,
    ``sigma_m``, ``normalised``, ``alarm`` bool, the σ parts, ``clock_lines``) and a dict:
    ``summary`` (as in the CLI's summary.json), ``skipped_lines``, ``epochs``, ``residuals``,
    ``interval_s``, ``truth_arp_ecef_m``, ``k_alarm``, ``notes``.
    """
    argv = options_argv(obs=_paths(obs), nav=_paths(nav), **options)
    columns, summary = _native.monitor(argv)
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
