"""Archives of station-days on a Dask cluster (docs/python.md, "An archive").

``solve(paths, nav=..., out=...)`` runs :func:`pvt_engine.solve` once per observation file
(one station-day) as one Dask task, with the navigation files matched to that file's days by
their names, and writes ``out/<name>.parquet`` (the CLI's CSV columns), ``out/summary.csv``
(the cells of ``pvt-app solve --out-dir``'s ``summary.csv``) and ``out/summary.parquet`` (the
same rows typed, plus ``path``, ``nav``, ``seconds``, ``submissions``); it returns the summary
as a DataFrame. A file that cannot be solved is a row with ``result == "failed"`` and its
``error``. Outputs are written under a temporary name and renamed when complete; tasks lost
with a worker are run again by the scheduler, tasks cancelled by ``client.restart()`` are
submitted again, and a task whose outputs could not be written is retried (``retries``).

``client=None`` starts a ``LocalCluster``; a ``distributed.Client`` of any cluster runs the same
code, given that the paths are the same on the client and every worker (the client lists the
folders and reads the observation headers, the workers read the files and write ``out``).
"""

from __future__ import annotations

import bz2
import datetime as _dt
import glob as _glob
import gzip
import io
import os
import re
import time
import uuid
import zipfile
from pathlib import Path

import pandas as pd

__all__ = ["solve", "find_observation_files", "find_navigation_files", "observation_days",
           "navigation_period", "match_navigation", "SUMMARY_COLUMNS"]

#: The columns of ``summary.csv``, in the CLI's order (``pipeline::solve::SUMMARY_COLUMNS``
#: less ``seconds``, which the CLI writes to ``timings.csv``; a test checks them against the
#: CLI's file).
SUMMARY_COLUMNS = [
    "input", "station", "day", "epochs", "solved", "solved_pct", "sats_mean", "sats_by_system",
    "h_rms_m", "v_rms_m", "h95_m", "v95_m", "misleading_h", "misleading_v", "hpl_mean_m",
    "hpl_max_m", "vpl_mean_m", "vpl_max_m", "exclusions", "skipped_records", "output",
    "result", "error", "notes",
]
#: Numeric columns of the summary (typed in summary.parquet; ``n/a`` and empty cells as null).
_INTEGERS = ("epochs", "solved", "misleading_h", "misleading_v", "exclusions", "skipped_records")
_FLOATS = ("solved_pct", "sats_mean", "h_rms_m", "v_rms_m", "h95_m", "v95_m", "hpl_mean_m",
           "hpl_max_m", "vpl_mean_m", "vpl_max_m")
# Inputs named like the batch's own files get this suffix, as in the CLI (pipeline::batch).
_RESERVED = ("summary", "timings", "batch_summary.svg")
_RESERVED_SUFFIX = "_input"
_DAY = _dt.timedelta(days=1)


# ---------------------------------------------------------------------------------------------
# Reading just enough of a file: its kind, its first and last epochs.

def _open_text(path: str | os.PathLike) -> io.TextIOBase | None:
    """The decompressed text of ``path`` (gzip, bzip2, zip or plain, by content), ``None`` for a
    compression Python cannot read (Unix compress ``.Z``)."""
    raw = open(path, "rb")
    magic = raw.read(4)
    raw.seek(0)
    if magic[:2] == b"\x1f\x8b":
        stream = gzip.GzipFile(fileobj=raw)
    elif magic[:3] == b"BZh":
        stream = bz2.BZ2File(raw)
    elif magic == b"PK\x03\x04":
        z = zipfile.ZipFile(raw)
        names = [n for n in z.namelist() if not n.endswith("/")]
        if not names:
            raw.close()
            return None
        stream = z.open(names[0])
    elif magic[:2] == b"\x1f\x9d":
        raw.close()
        return None
    else:
        stream = raw
    return io.TextIOWrapper(stream, encoding="latin-1", newline=None)


_LONG_NAME = re.compile(
    r"^(?P<site>[A-Z0-9]{9})_(?P<src>[A-Z])_(?P<y>\d{4})(?P<doy>\d{3})(?P<h>\d{2})(?P<m>\d{2})_"
    r"(?P<n>\d{2})(?P<u>[MHDYU])_(?:\d{2}[A-Z]_)?(?P<type>[A-Z]{2})\.(?:rnx|crx)",
    re.IGNORECASE)
_SHORT_NAME = re.compile(
    r"^(?P<site>[A-Za-z0-9]{4})(?P<doy>\d{3})(?P<f>[0a-xA-X])\.(?P<yy>\d{2})(?P<t>[a-zA-Z])"
    r"(?:\.|$)")
_NAV_LETTERS = set("nglphqfbNGLPHQFB")
_OBS_LETTERS = set("odOD")


def _kind_from_name(name: str) -> str | None:
    m = _LONG_NAME.match(name)
    if m:
        t = m["type"].upper()
        return "observation" if t.endswith("O") else "navigation" if t.endswith("N") else None
    m = _SHORT_NAME.match(name)
    if m:
        t = m["t"]
        return "observation" if t in _OBS_LETTERS else "navigation" if t in _NAV_LETTERS else None
    return None


def _kind(path: Path) -> str | None:
    """``observation``/``navigation`` from the first line, as the CLI sniffs a folder
    (``pipeline::run::files``); by name when the content cannot be read here."""
    try:
        text = _open_text(path)
    except OSError:
        return None
    if text is None:
        return _kind_from_name(path.name)
    try:
        with text:
            line = text.readline(200)
    except (OSError, EOFError, zipfile.BadZipFile, ValueError):
        return None
    label = line[60:].rstrip()
    if label.startswith("CRINEX VERS"):
        return "observation"
    if not label.startswith("RINEX VERSION / TYPE") or len(line) <= 20:
        return None
    return {"O": "observation", "N": "navigation", "G": "navigation", "H": "navigation",
            "L": "navigation"}.get(line[20])


def _expand(paths, kind: str) -> list[Path]:
    """Files, folders (their files of ``kind``) and globs, as the CLI's ``--obs``/``--nav``:
    a named file is kept as it is (a bad one is its row's error)."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[Path] = []
    for p in paths:
        p = Path(p)
        text = str(p)
        if p.is_dir():
            found = sorted(f for f in p.iterdir() if f.is_file() and _kind(f) == kind)
            if not found:
                raise ValueError(f"{p}: no {kind} file in the directory")
            out.extend(found)
        elif not p.exists() and any(c in text for c in "*?["):
            found = sorted(Path(f) for f in _glob.glob(text)
                           if Path(f).is_file() and _kind(Path(f)) == kind)
            if not found:
                raise ValueError(f"{text}: no {kind} file matches")
            out.extend(found)
        else:
            out.append(p)
    return out


def find_observation_files(paths) -> list[Path]:
    """The observation files of ``paths`` (files, folders, globs), sorted per folder/glob."""
    return _expand(paths, "observation")


def find_navigation_files(paths) -> list[Path]:
    """The navigation files of ``paths`` (files, folders, globs), sorted per folder/glob."""
    return _expand(paths, "navigation")


def _epoch(fields: list[str]) -> _dt.datetime:
    y, mo, d, h, mi = (int(float(f)) for f in fields[:5])
    if y < 100:  # RINEX 2 epoch lines: two-digit years (80-99: 1900s)
        y += 1900 if y >= 80 else 2000
    s = float(fields[5])
    return _dt.datetime(y, mo, d, h, mi) + _dt.timedelta(seconds=s)


def _header(path: Path) -> dict:
    """``first``/``last`` (datetimes or None) of an observation file's header; the first epoch
    line when the header has no TIME OF FIRST OBS."""
    text = _open_text(path)
    if text is None:
        m = _LONG_NAME.match(path.name) or _SHORT_NAME.match(path.name)
        if not m:
            raise ValueError(f"{path}: compressed in a way Python cannot read (Unix compress) "
                             "and its name tells no day")
        return {"first": _name_period(path.name)[0], "last": None}
    h = {"first": None, "last": None}
    with text:
        for line in text:
            label = line[60:].strip()
            if label == "TIME OF FIRST OBS":
                h["first"] = _epoch(line[:43].split())
            elif label == "TIME OF LAST OBS":
                h["last"] = _epoch(line[:43].split())
            elif label == "END OF HEADER":
                break
        else:
            raise ValueError(f"{path}: no END OF HEADER")
        if h["first"] is None:
            for line in text:
                s = line.rstrip("\n")
                if not s.strip():
                    continue
                # RINEX 3/4 and CRINEX 3: "> 2024 01 01 ..."; RINEX 2: " 21  1  1 ...";
                # CRINEX 1: "&21  1  1 ...".
                try:
                    h["first"] = _epoch(s.lstrip(">& ").split())
                except (ValueError, IndexError):
                    raise ValueError(f"{path}: no TIME OF FIRST OBS in the header and the first "
                                     f"epoch line is unreadable: {s[:40]!r}") from None
                break
    if h["first"] is None:
        raise ValueError(f"{path}: no TIME OF FIRST OBS in the header and no epoch")
    return h


def observation_days(path) -> tuple[_dt.date, _dt.date]:
    """First and last day of an observation file: header ``TIME OF FIRST OBS`` (else the first
    epoch line) and ``TIME OF LAST OBS`` (else the first day). Raises ``ValueError`` naming the
    file when neither tells."""
    h = _header(Path(path))
    first, last = h["first"], h["last"]
    return first.date(), (last.date() if last is not None and last >= first else first.date())


def _name_period(name: str) -> tuple[_dt.datetime, _dt.datetime] | None:
    """[start, end) that a RINEX 3/4 long name or a RINEX 2 name tells, ``None`` otherwise."""
    m = _LONG_NAME.match(name)
    if m:
        start = _dt.datetime(int(m["y"]), 1, 1) + _dt.timedelta(
            days=int(m["doy"]) - 1, hours=int(m["h"]), minutes=int(m["m"]))
        n, u = int(m["n"]), m["u"].upper()
        span = {"M": _dt.timedelta(minutes=n), "H": _dt.timedelta(hours=n),
                "D": _dt.timedelta(days=n), "Y": _dt.timedelta(days=365 * n)}.get(u, _DAY)
        return start, start + max(span, _dt.timedelta(minutes=1))
    m = _SHORT_NAME.match(name)
    if m:
        yy = int(m["yy"])
        y = yy + (1900 if yy >= 80 else 2000)
        day = _dt.datetime(y, 1, 1) + _dt.timedelta(days=int(m["doy"]) - 1)
        f = m["f"].lower()
        if f == "0":
            return day, day + _DAY
        start = day + _dt.timedelta(hours=ord(f) - ord("a"))
        return start, start + _dt.timedelta(hours=1)
    return None


def navigation_period(path) -> tuple[_dt.datetime, _dt.datetime] | None:
    """[start, end) of a navigation file from its name (see the module's doc), ``None`` when
    the name tells no day."""
    return _name_period(Path(path).name)


def match_navigation(index, first_day: _dt.date, last_day: _dt.date) -> list[str]:
    """The navigation files of ``index`` (``(path, period or None)`` pairs) for the days
    ``first_day`` to ``last_day``: those whose period overlaps them, and those of no day."""
    lo = _dt.datetime.combine(first_day, _dt.time())
    hi = _dt.datetime.combine(last_day, _dt.time()) + _DAY
    return [p for p, period in index if period is None or (period[0] < hi and period[1] > lo)]


# ---------------------------------------------------------------------------------------------
# One task: one station-day.

def output_stem(path) -> str:
    """The CLI's output stem (``pipeline::batch::output_stem``): the file name without
    ``.gz``/``.Z`` and ``.crx``/``.rnx``."""
    name = Path(path).name or "input"
    for suffix in (".gz", ".Z", ".crx", ".rnx", ".CRX", ".RNX"):
        if name.endswith(suffix) and len(name) > len(suffix):
            name = name[: -len(suffix)]
    if name.lower() in _RESERVED:
        name += _RESERVED_SUFFIX
    return name


def _write_atomically(dest: Path, write, tag: str) -> None:
    """``write(tmp)`` then rename ``tmp`` to ``dest``; the temporary file is removed when
    ``write`` fails. ``tag`` (the run's id) names the temporary file so that one left by a
    killed worker can be found."""
    tmp = dest.with_name(f".{dest.name}.{tag}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        write(tmp)
        os.replace(tmp, dest)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def _failed_row(name: str, path: str, error: str) -> dict:
    """A failed file's row; the station from its name, as in the CLI's summary."""
    return {"input": name, "station": name[:4].upper(), "result": "failed", "error": error,
            "path": path}


def _plan(path: Path, index) -> tuple[list[str], str]:
    """The navigation files for the day(s) of ``path`` and ``""``; or ``[]`` and the error."""
    try:
        h = _header(path)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        return [], (str(e) if str(path) in str(e) else f"{path}: {e}")
    first = h["first"].date()
    last = h["last"].date() if h["last"] is not None and h["last"] >= h["first"] else first
    navs = match_navigation(index, first, last)
    if not navs:
        days = first.strftime("%Y-%j") + ("" if last == first else " to " + last.strftime("%Y-%j"))
        return [], f"{path}: no navigation file for {days} among the {len(index)} given"
    return navs, ""


def _solve_one(path: str, name: str, navs: list[str], out: str, options: dict, tag: str) -> dict:
    """Solves one observation file and writes its Parquet file; returns its summary row. An
    error of the engine is the row's error; one writing the output is raised (Dask retries)."""
    import pvt_engine  # on the worker

    t0 = time.perf_counter()
    if options.get("truth_csv") is not None:
        # As a job of the CLI's batch: a station-day the truth CSV has no row for is solved
        # all the same, its accuracy n/a, with the note "no truth: ...".
        options = {"truth_optional": True, **options}
    try:
        df, summary = pvt_engine.solve(path, navs, **options)
    except Exception as e:  # the engine's verdict on this file: it would fail again
        return {**_failed_row(name, path, str(e)), "nav": ";".join(navs),
                "seconds": time.perf_counter() - t0}
    # The file's summary.csv cells as the CLI writes them (pipeline::solve::summary_table).
    row = {k: summary["row"].get(k, "") for k in SUMMARY_COLUMNS}
    dest = Path(out) / f"{name}.parquet"
    _write_atomically(dest, lambda tmp: df.to_parquet(tmp, index=False), tag)
    row.update(input=name, output=dest.name, result="ok", error="", path=path,
               nav=";".join(navs), seconds=time.perf_counter() - t0)
    return row


# ---------------------------------------------------------------------------------------------
# The summary.

def _csv_text(rows: list[dict]) -> str:
    def quote(c: str) -> str:
        if any(ch in c for ch in ',"\n'):
            return '"' + c.replace('"', '""').replace("\n", " ") + '"'
        return c

    lines = [",".join(SUMMARY_COLUMNS)]
    for r in rows:
        lines.append(",".join(quote(str(r.get(c) or "")) for c in SUMMARY_COLUMNS))
    return "\n".join(lines) + "\n"


def _frame(rows: list[dict]) -> pd.DataFrame:
    columns = SUMMARY_COLUMNS + ["path", "nav", "seconds", "submissions"]
    df = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
    for c in _INTEGERS:
        df[c] = pd.to_numeric(df[c], errors="coerce").astype("Int64")
    for c in _FLOATS + ("seconds",):
        df[c] = pd.to_numeric(df[c], errors="coerce").astype("float64")
    df["submissions"] = df["submissions"].astype("int64")
    for c in ("input", "station", "day", "sats_by_system", "output", "result", "error", "notes",
              "path", "nav"):
        df[c] = [("" if v is None or v != v else str(v)) for v in df[c]]
    return df


def _check_options(options: dict) -> None:
    """Raises the engine's ``PvtError`` (the CLI's line) for an option it refuses, before any
    task: the engine parses the options before it opens a file, so a run on files that do not
    exist fails on them only when the options are good."""
    import tempfile

    import pvt_engine

    with tempfile.TemporaryDirectory(prefix="pvt-archive-") as d:
        probe = os.path.join(d, "none")
        try:
            pvt_engine.solve(probe + ".rnx", probe + ".nav", **options)
        except pvt_engine.PvtError as e:
            if probe not in str(e):
                raise


# ---------------------------------------------------------------------------------------------

def solve(paths, nav, *, out, client=None, n_workers: int | None = None, retries: int = 2,
          **options) -> pd.DataFrame:
    """Solves every observation file of ``paths`` (files, folders, globs) on a Dask cluster,
    one task per file, with the navigation files of ``nav`` (files, folders, globs) matched to
    each file's day(s); writes ``out/<name>.parquet`` per file and ``out/summary.parquet`` and
    ``out/summary.csv``; returns the summary (one row per file, in the order of ``paths``).

    ``client``: a ``distributed.Client`` (any cluster); ``None`` starts a ``LocalCluster`` of
    ``n_workers`` processes (default: one per core) with one thread each, closed at the end.
    ``retries``: runs again of a task whose outputs could not be written, and resubmissions of
    tasks cancelled by ``client.restart()``. ``options``: the keyword options of
    :func:`pvt_engine.solve` (the CLI's ``solve`` options), the same for every file.

    Raises ``ValueError`` when ``paths`` or ``nav`` name nothing, two inputs would write the
    same output, or the engine refuses an option (``pvt_engine.PvtError``, the CLI's line);
    every other failure is a row of the summary.
    """
    from concurrent.futures import CancelledError  # the base of FutureCancelledError
    from concurrent.futures import ThreadPoolExecutor

    from distributed import Client, LocalCluster, as_completed

    _check_options(options)

    files = find_observation_files(paths)
    navs = find_navigation_files(nav)
    if not files:
        raise ValueError("paths: no observation file")
    if not navs:
        raise ValueError("nav: no navigation file")
    names = [output_stem(f) for f in files]
    seen: dict[str, Path] = {}
    for f, n in zip(files, names):
        if n.lower() in seen:
            raise ValueError(f"{seen[n.lower()]} and {f} would both write {n}.*: "
                             "give them to separate runs")
        seen[n.lower()] = f
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out {out}: not a directory")
    out.mkdir(parents=True, exist_ok=True)
    protected = {os.path.realpath(p) for p in [*files, *navs]}
    for n in [f"{n}.parquet" for n in names] + ["summary.csv", "summary.parquet"]:
        if os.path.realpath(out / n) in protected:
            raise ValueError(f"{out / n} is an input: choose another out")

    index = [(str(p), navigation_period(p)) for p in navs]
    # The headers, read a few at a time (on a network file system each is a round trip).
    with ThreadPoolExecutor(max_workers=8) as pool:
        plans = list(pool.map(lambda f: _plan(f, index), files))
    tag = uuid.uuid4().hex[:12]
    own = client is None
    cluster = None
    if own:
        cluster = LocalCluster(n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=":0")
        client = Client(cluster)
    try:
        rows: dict[int, dict] = {}
        submissions = {i: 1 for i in range(len(files))}

        def submit(i: int):
            # pure=False: a resubmission is a new task, not the cancelled one's key.
            return client.submit(_solve_one, str(files[i]), names[i], plans[i][0], str(out),
                                 options, tag, retries=retries, pure=False)

        for i, (_, error) in enumerate(plans):
            if error:
                rows[i] = {**_failed_row(names[i], str(files[i]), error), "submissions": 0}
        futures = {submit(i): i for i in range(len(files)) if i not in rows}
        pending = as_completed(list(futures))
        for f in pending:
            i = futures.pop(f)
            try:
                rows[i] = {**f.result(), "submissions": submissions[i]}
                continue
            except CancelledError as e:  # client.restart(), even between done and result()
                cancelled, error = True, f"the task was cancelled {submissions[i]} times ({e})"
            except Exception as e:  # retries exhausted, a worker died too often (KilledWorker)
                cancelled, error = False, f"{type(e).__name__}: {e}"
            if cancelled and submissions[i] <= retries:
                submissions[i] += 1
                g = submit(i)
                futures[g] = i
                pending.add(g)
            else:
                rows[i] = {**_failed_row(names[i], str(files[i]), error),
                           "submissions": submissions[i]}
    finally:
        if own:
            client.close()
            cluster.close()
        for left in out.glob(f".*.{tag}.*.tmp"):  # of tasks whose worker was killed
            try:
                left.unlink()
            except OSError:
                pass
    ordered = [rows[i] for i in range(len(files))]
    summary = _frame(ordered)
    _write_atomically(out / "summary.parquet", lambda t: summary.to_parquet(t, index=False), tag)
    _write_atomically(out / "summary.csv",
                      lambda t: t.write_text(_csv_text(ordered), encoding="utf-8"), tag)
    return summary
