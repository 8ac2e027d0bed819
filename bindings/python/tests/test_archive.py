"""pvt_engine.archive against the CLI (`pvt-app solve --out-dir`) on the shared data.

Needs the shared data and the release CLI (conftest.py: PVT_DATA_DIR, PVT_APP): each claim is
checked against an independent run of the CLI on the same files, never against figures
recorded from our own output.
"""

from __future__ import annotations

import os
import shutil
import threading
from pathlib import Path

import pandas as pd
import pytest

distributed = pytest.importorskip("distributed", reason="pip install pvt_engine[archive]")
import pvt_engine  # noqa: E402
from pvt_engine import archive  # noqa: E402

@pytest.fixture(scope="session")
def rinex(data) -> Path:
    return data.resolve() / "rinex"


@pytest.fixture(scope="session")
def truth_csv(data) -> Path:
    return data.resolve() / "truth" / "station_coordinates_at_obs_epoch.csv"


@pytest.fixture(scope="session")
def batch(cli):
    """Runs a CLI batch: exit 0, or 2 when some jobs failed (their errors in summary.csv)."""

    def run(*args):
        p = cli.run(*args, check=False)
        assert p.returncode in (0, 2), p.stderr
        return p

    return run


def read_csv_text(path: Path) -> pd.DataFrame:
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def as_cell(value, like: str) -> str:
    """``value`` (from Parquet) written as the CLI wrote ``like``: same decimals."""
    if value is None or value is pd.NA or value is pd.NaT or (
            isinstance(value, float) and value != value):
        return ""
    if isinstance(value, pd.Timestamp):
        return value.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3]
    if isinstance(value, float):
        decimals = len(like) - like.index(".") - 1 if "." in like else 0
        return f"{value:.{decimals}f}"
    return str(value)


def assert_same_as_csv(parquet: Path, csv: Path) -> int:
    """Every cell of the Parquet file equals the CLI's CSV cell to its last written digit;
    returns the number of cells compared."""
    got = pd.read_parquet(parquet)
    want = read_csv_text(csv)
    assert list(got.columns) == list(want.columns), parquet.name
    assert len(got) == len(want), parquet.name
    for c in want.columns:
        bad = [(i, g, w) for i, (g, w) in enumerate(zip(got[c].tolist(), want[c].tolist()))
               if as_cell(g, w) != w]
        assert not bad, f"{parquet.name} column {c}: {len(bad)} cells differ, first {bad[:3]}"
    return got.size


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        with distributed.Client(cluster) as c:
            yield c


@pytest.fixture(scope="module")
def cli_all(tmp_path_factory, batch, rinex) -> Path:
    """`pvt-app solve --obs rinex --nav rinex --out-dir D`: the acceptance's reference."""
    d = tmp_path_factory.mktemp("cli-all")
    batch("solve", "--obs", rinex, "--nav", rinex, "--out-dir", d)
    return d


@pytest.fixture(scope="module")
def cli_truth(tmp_path_factory, batch, rinex, truth_csv) -> Path:
    """The same with `--truth-csv` (accuracy columns; station-days without truth noted)."""
    d = tmp_path_factory.mktemp("cli-truth")
    batch("solve", "--obs", rinex, "--nav", rinex, "--out-dir", d, "--truth-csv", truth_csv)
    return d


# The observation days and their navigation files, as shared/data/README.md pairs them.
EXPECTED_NAV = {
    "07590920.05o": ["07590920.05n"],
    "KMS300DNK_R_20221591000_01H_30S_MO": ["KMS300DNK_R_20221591000_01H_MN.rnx.gz"],
    "NIST00USA_R_20230010000_01D_30S_MO": ["BRDC00IGS_R_20230010000_01D_MN.rnx.gz"],
    "TLSE00FRA_R_20230010100_10S_01S_MO": ["BRDC00IGS_R_20230010000_01D_MN.rnx.gz"],
    "tlse001b.23o": ["BRDC00IGS_R_20230010000_01D_MN.rnx.gz"],
    "TLSE00FRA_R_20240011200_15M_01S_MO": ["BRDC00IGS_R_20240010000_01D_MN.rnx.gz"],
    "zimm0010.21o": ["cbw10010.21n.gz"],
    "TLSE00FRA_R_20241900000_15M_01S_MO": [],  # "no nav for that day"
    "TLSG00FRA_R_20241900000_15M_01S_MO": [],
}


@pytest.mark.parametrize("truth", [False, True], ids=["no-truth", "truth-csv"])
def test_every_file_of_the_folder_equals_the_cli(client, cli_all, cli_truth, truth, tmp_path,
                                                 batch, rinex, truth_csv):
    out = tmp_path / "archive"
    options = {"truth_csv": str(truth_csv)} if truth else {}
    ref_dir = cli_truth if truth else cli_all
    s = archive.solve(rinex, nav=rinex, out=out, client=client, **options)
    want = read_csv_text(ref_dir / "summary.csv")
    # One row per observation file, in the CLI's order, with the CLI's columns.
    assert s["input"].tolist() == want["input"].tolist()
    assert set(s["input"]) == set(EXPECTED_NAV)
    got = read_csv_text(out / "summary.csv")
    assert list(got.columns) == [c for c in want.columns]
    assert got["input"].tolist() == want["input"].tolist()

    # Navigation matched to each day (the data README's pairs).
    for name, nav in zip(s["input"], s["nav"]):
        assert sorted(Path(p).name for p in nav.split(";") if p) == EXPECTED_NAV[name], name

    # Per file: every cell of the Parquet file equals the CLI's CSV (all nav files merged).
    cells = 0
    for name, result, output in zip(want["input"], want["result"], want["output"]):
        if result == "ok":
            cells += assert_same_as_csv(out / f"{name}.parquet", ref_dir / output)
        else:
            assert not (out / f"{name}.parquet").exists()
    assert cells > 100_000

    # The summary: every statistic and result equal; `output` names the Parquet file.
    for c in want.columns:
        if c in ("output", "notes", "error"):
            continue
        assert got[c].tolist() == want[c].tolist(), c
    assert [Path(o).stem for o in got["output"]] == [Path(o).stem for o in want["output"]]
    # The typed summary holds the same numbers.
    for c in ("epochs", "solved", "hpl_mean_m", "vpl_max_m", "h95_m", "misleading_v"):
        for g, w in zip(s[c].tolist(), want[c].tolist()):
            typed = None if pd.isna(g) else (float(g) if "." in w else int(g))
            assert as_cell(typed, w) == ("" if w == "n/a" else w), c
    assert (pd.read_parquet(out / "summary.parquet")["input"] == s["input"]).all()

    # Notes and errors depend on the navigation files a run was given: the same as a CLI batch
    # given exactly the matched ones (one per navigation set), where a batch names them "the N
    # navigation file(s)" and the engine, as a single CLI run, names them (", "-separated).
    failed = s[s["nav"] == ""]
    assert (failed["result"] == "failed").all()
    for e in failed["error"]:
        assert "no navigation file for 2024-190" in e
    for nav, group in s[s["nav"] != ""].groupby("nav"):
        d = tmp_path / f"cli-{len(list(tmp_path.iterdir()))}"
        batch("solve", "--obs", *group["path"], "--nav", *nav.split(";"), "--out-dir", d,
            *(["--truth-csv", truth_csv] if truth else []))
        ref = read_csv_text(d / "summary.csv").set_index("input")
        navs = nav.split(";")
        as_batch = lambda text: text.replace(", ".join(navs), f"the {len(navs)} navigation file(s)")
        for _, row in group.iterrows():
            assert as_batch(row["notes"]) == ref.loc[row["input"], "notes"], row["input"]
            assert as_batch(row["error"]) == ref.loc[row["input"], "error"], row["input"]
            assert row["result"] == ref.loc[row["input"], "result"]


def cut_line(src: Path, dest: Path, label: str) -> None:
    """A copy of ``src`` without its first header line labelled ``label``."""
    lines = src.read_text(encoding="latin-1").splitlines(keepends=True)
    i = next(i for i, line in enumerate(lines) if line[60:].strip() == label)
    dest.write_text("".join(lines[:i] + lines[i + 1:]), encoding="latin-1")


def test_a_damaged_file_is_a_failed_row_with_the_clis_error(client, tmp_path, batch, rinex):
    obs = tmp_path / "obs"
    obs.mkdir()
    shutil.copy(rinex / "tlse001b.23o", obs / "tlse001b.23o")
    cut_line(rinex / "tlse001b.23o", obs / "tlsx001b.23o", "# / TYPES OF OBSERV")
    nav = rinex / "BRDC00IGS_R_20230010000_01D_MN.rnx.gz"
    s = archive.solve(obs, nav=nav, out=tmp_path / "out", client=client).set_index("input")
    assert s.loc["tlse001b.23o", "result"] == "ok"
    assert s.loc["tlsx001b.23o", "result"] == "failed"
    assert s.loc["tlsx001b.23o", "error"]
    assert not (tmp_path / "out" / "tlsx001b.23o.parquet").exists()
    ref_dir = tmp_path / "cli"
    batch("solve", "--obs", obs, "--nav", nav, "--out-dir", ref_dir)
    ref = read_csv_text(ref_dir / "summary.csv").set_index("input")
    assert ref.loc["tlsx001b.23o", "result"] == "failed"
    assert s.loc["tlsx001b.23o", "error"] == ref.loc["tlsx001b.23o", "error"]


class KillOnce(distributed.WorkerPlugin):
    """Kills its worker's process (exit without cleanup) as the first task any worker runs
    starts executing, so that task is lost with it (a marker file makes it once per run)."""

    def __init__(self, marker: str):
        self.marker = marker

    def transition(self, key, start, finish, **kwargs):
        if finish != "executing":
            return
        try:
            os.close(os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return
        os._exit(1)


def test_a_worker_killed_during_the_run_still_gives_the_complete_result(client, cli_all,
                                                                        tmp_path, rinex):
    marker = tmp_path / "killed"
    before = set(client.run(os.getpid).values())
    client.register_plugin(KillOnce(str(marker)), name="kill-once")
    try:
        files = [rinex / "NIST00USA_R_20230010000_01D_30S_MO.crx.gz",
                 rinex / "07590920.05o", rinex / "tlse001b.23o"]
        s = archive.solve(files, nav=rinex, out=tmp_path / "out", client=client)
    finally:
        client.unregister_worker_plugin("kill-once")
    client.wait_for_workers(2, timeout=60)
    after = set(client.run(os.getpid).values())
    assert marker.exists() and before != after, "no worker was killed"
    assert (s["result"] == "ok").all(), s[["input", "error"]]
    for name in s["input"]:
        assert_same_as_csv(tmp_path / "out" / f"{name}.parquet", cli_all / f"{name}.csv")
    # No temporary file left by the killed task.
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(
        [f"{n}.parquet" for n in s["input"]] + ["summary.csv", "summary.parquet"])


class KillAlways(distributed.WorkerPlugin):
    """Kills its worker's process as any task starts (a file that crashes the engine)."""

    def transition(self, key, start, finish, **kwargs):
        if finish == "executing":
            os._exit(1)


def test_a_task_that_kills_its_worker_each_time_is_a_failed_row(tmp_path, rinex):
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1,
                                      dashboard_address=":0") as cluster:
            with distributed.Client(cluster) as c:
                c.register_plugin(KillAlways(), name="kill-always")
                s = archive.solve([rinex / "tlse001b.23o"], nav=rinex, out=tmp_path / "out",
                                  client=c)
    assert s["result"].tolist() == ["failed"]
    assert s["error"][0].startswith("KilledWorker: "), s["error"][0]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["summary.csv",
                                                                    "summary.parquet"]


def test_a_client_restart_during_the_run_still_gives_the_complete_result(cli_all, tmp_path,
                                                                         rinex):
    # Six station-days (the NIST day under six names) on a cluster of their own, two workers:
    # a restart after the first output cancels the tasks still running or waiting.
    obs = tmp_path / "obs"
    obs.mkdir()
    nist = rinex / "NIST00USA_R_20230010000_01D_30S_MO.crx.gz"
    for k in range(6):
        (obs / f"NIS{k}00USA_R_20230010000_01D_30S_MO.crx.gz").symlink_to(nist)
    out = tmp_path / "out"
    done: dict = {}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        with distributed.Client(cluster) as client:
            run = threading.Thread(target=lambda: done.setdefault(
                "s", archive.solve(obs, nav=rinex, out=out, client=client)))
            run.start()
            while run.is_alive() and not list(out.glob("*.parquet")):
                threading.Event().wait(0.02)
            client.restart()
            run.join(timeout=300)
    s = done["s"]
    assert (s["submissions"] > 1).any(), "the restart came after the run"
    assert (s["result"] == "ok").all(), s[["input", "error"]]
    for name in s["input"]:
        assert_same_as_csv(out / f"{name}.parquet",
                           cli_all / "NIST00USA_R_20230010000_01D_30S_MO.csv")
    assert len(list(out.iterdir())) == 6 + 2


def test_without_a_client_a_local_cluster_runs_the_files(cli_all, tmp_path, rinex):
    s = archive.solve([rinex / "tlse001b.23o"], nav=rinex, out=tmp_path / "out", n_workers=1)
    assert s["result"].tolist() == ["ok"]
    assert_same_as_csv(tmp_path / "out" / "tlse001b.23o.parquet", cli_all / "tlse001b.23o.csv")


def test_a_bad_option_is_refused_before_any_task_with_the_clis_line(cli, tmp_path, rinex):
    with pytest.raises(pvt_engine.PvtError) as e:
        archive.solve(rinex, nav=rinex, out=tmp_path / "out", smoothing_s="abc")
    assert str(e.value) == cli.error("solve", "--obs", rinex / "tlse001b.23o", "--nav", rinex,
                                     "--smoothing-s", "abc")
    assert not (tmp_path / "out").exists()


def test_an_interrupted_write_leaves_no_file(tmp_path):
    dest = tmp_path / "x.parquet"

    def half(tmp: Path):
        tmp.write_bytes(b"PAR1 half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        archive._write_atomically(dest, half, "tag")
    assert list(tmp_path.iterdir()) == []
    dest.write_bytes(b"old")
    with pytest.raises(OSError):
        archive._write_atomically(dest, half, "tag")
    assert [p.name for p in tmp_path.iterdir()] == ["x.parquet"]
    assert dest.read_bytes() == b"old"


def test_navigation_names_and_observation_days(tmp_path, rinex):
    import datetime as dt

    d = dt.datetime
    assert archive.navigation_period("BRDC00IGS_R_20240010000_01D_MN.rnx.gz") == (
        d(2024, 1, 1), d(2024, 1, 2))
    assert archive.navigation_period("KMS300DNK_R_20221591000_01H_MN.rnx.gz") == (
        d(2022, 6, 8, 10), d(2022, 6, 8, 11))
    assert archive.navigation_period("brdc3050.12n") == (d(2012, 10, 31), d(2012, 11, 1))
    assert archive.navigation_period("abcd001b.99g") == (d(1999, 1, 1, 1), d(1999, 1, 1, 2))
    assert archive.navigation_period("merged.nav") is None
    # Header TIME OF FIRST OBS (Crinex 3 + gzip, rinex 2), and the first epoch line when the
    # header has none.
    assert archive.observation_days(rinex / "TLSE00FRA_R_20241900000_15M_01S_MO.crx.gz") == (
        dt.date(2024, 7, 8), dt.date(2024, 7, 8))
    assert archive.observation_days(rinex / "zimm0010.21o")[0] == dt.date(2021, 1, 1)
    cut_line(rinex / "07590920.05o", tmp_path / "x.05o", "TIME OF FIRST OBS")
    assert archive.observation_days(tmp_path / "x.05o") == (dt.date(2005, 4, 2),
                                                             dt.date(2005, 4, 2))
    index = [("a", (d(2024, 1, 1), d(2024, 1, 2))), ("b", (d(2024, 1, 2), d(2024, 1, 3))),
             ("c", None)]
    assert archive.match_navigation(index, dt.date(2024, 1, 1), dt.date(2024, 1, 1)) == ["a", "c"]
    assert archive.match_navigation(index, dt.date(2024, 1, 1), dt.date(2024, 1, 2)) == [
        "a", "b", "c"]
