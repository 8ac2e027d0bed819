"""`pvt_engine.solve` against the CLI: every column of `pvt-app solve`'s CSV equal to the last
written digit, the summary, and the CLI's own messages for bad options."""

from __future__ import annotations

import csv
import math
import threading
import time

import pandas as pd
import pytest

import pvt_engine

NIST = "rinex/NIST00USA_R_20230010000_01D_30S_MO.crx.gz"
BRDC = "rinex/BRDC00IGS_R_20230010000_01D_MN.rnx.gz"
TLSE = "rinex/TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz"
TRUTH = "truth/station_coordinates_at_obs_epoch.csv"


def written(value: object, field: str) -> str:
    """`value` of the DataFrame written as the CLI wrote `field` (its decimals)."""
    if value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, pd.Timestamp):
        return value.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3]
    if isinstance(value, float):
        decimals = len(field.split(".")[1]) if "." in field else 0
        return f"{value:.{decimals}f}"
    return str(value)


def assert_same_as_cli(frame: pd.DataFrame, header: list[str], records: list[list[str]]):
    assert list(frame.columns) == header
    assert len(frame) == len(records) > 0
    numeric = 0
    for name in header:
        column = frame[name].tolist()
        j = header.index(name)
        for i, record in enumerate(records):
            field = record[j]
            assert written(column[i], field) == field, (name, i, column[i], field)
            if field and isinstance(column[i], float):
                # The value is the written number itself (no digit beyond the CSV's).
                assert column[i] == float(field), (name, i)
                numeric += 1
    assert numeric > 0


def test_nist_equals_the_cli_csv(data, cli):
    obs, nav = data / NIST, data / BRDC
    header, records = cli.csv("solve", "--obs", obs, "--nav", nav)
    frame, summary = pvt_engine.solve(obs, nav)
    assert frame["time_gpst"].dtype == "datetime64[ns]"
    assert str(frame["n_sats"].dtype) == "Int64"
    assert_same_as_cli(frame, header, records)
    assert summary["epochs"] == len(records) == 2880
    assert summary["solved"] == sum(r[header.index("status")] == "ok" for r in records)
    cli_text = cli.run("solve", "--obs", obs, "--nav", nav).stderr
    assert summary["text"] in cli_text
    for note in summary["notes"]:
        assert f"pvt-app: {note}" in cli_text
    hpl = frame["hpl_m"].dropna()
    assert summary["over_solved"]["hpl_max_m"] == pytest.approx(hpl.max(), abs=5e-4)


def test_options_and_truth_columns_equal_the_cli(data, cli):
    obs, nav = data / TLSE, data / BRDC
    args = ["--systems", "G", "--smoothing-s", "30", "--elevation-mask-deg", "15",
            "--weighting", "equal", "--truth-csv", data / TRUTH, "--combination", "single"]
    header, records = cli.csv("solve", "--obs", obs, "--nav", nav, *args)
    frame, summary = pvt_engine.solve(
        obs, [nav], systems=["G"], smoothing_s=30.0, elevation_mask_deg=15,
        weighting="equal", truth_csv=data / TRUTH, combination="single",
    )
    assert "err_e_m" in header
    assert_same_as_cli(frame, header, records)
    assert summary["accuracy"] is not None


@pytest.mark.parametrize(
    "options, cli_args",
    [
        ({"smoothing_s": "abc"}, ["--smoothing-s", "abc"]),
        ({"smoothing_s": 0}, ["--smoothing-s", "0"]),
        ({"combination": "triple"}, ["--combination", "triple"]),
        ({"systems": "G,X"}, ["--systems", "G,X"]),
        ({"no_such_option": 1}, ["--no-such-option", "1"]),
        ({"signals": ["G=C1C+C9X"]}, ["--signals", "G=C1C+C9X"]),
    ],
)
def test_a_bad_option_raises_the_cli_message(data, cli, options, cli_args):
    obs, nav = data / TLSE, data / BRDC
    expected = cli.error("solve", "--obs", obs, "--nav", nav, *cli_args)
    with pytest.raises(pvt_engine.PvtError) as raised:
        pvt_engine.solve(obs, nav, **options)
    assert str(raised.value) == expected
    assert isinstance(raised.value, ValueError)


def test_a_damaged_file_names_the_file_and_line(data, cli):
    obs, nav = data / "bad" / "badtime.10o", data / BRDC
    expected = cli.error("solve", "--obs", obs, "--nav", nav)
    with pytest.raises(pvt_engine.PvtError) as raised:
        pvt_engine.solve(obs, nav)
    assert str(raised.value) == expected
    assert "badtime.10o: line 3:" in expected


def test_the_gil_is_released_while_the_engine_runs(data):
    ticks = 0
    done = threading.Event()

    def count():
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    started = time.perf_counter()
    pvt_engine.solve(data / NIST, data / BRDC)
    seconds = time.perf_counter() - started
    done.set()
    counter.join()
    # A thread that had to wait for the GIL through the run would tick a few times at most.
    assert ticks > 0.3 * seconds / 0.001 * 0.2, (ticks, seconds)


def test_options_argv():
    assert pvt_engine.options_argv(obs=["a"], k_h=6.5, beidou_geo=True, sp3=None,
                                   continuous=False, systems=["G", "E"]) == [
        "--obs=a", "--k-h=6.5", "--beidou-geo", "--systems=G", "--systems=E"]


def test_the_summary_row_is_the_cli_batch_summary_row(data, cli, tmp_path):
    obs, nav = data / NIST, data / BRDC
    cli.run("solve", "--obs", obs, "--nav", nav, "--out-dir", tmp_path / "out",
            "--truth-csv", data / TRUTH)
    with open(tmp_path / "out" / "summary.csv", newline="") as f:
        (expected,) = list(csv.DictReader(f))
    _, summary = pvt_engine.solve(obs, nav, truth_csv=data / TRUTH)
    row = summary["row"]
    assert expected.pop("output") == "NIST00USA_R_20230010000_01D_30S_MO.csv"
    assert row.pop("output") == ""
    assert row.pop("seconds")
    assert row == expected
    assert row["h_rms_m"] not in ("", "n/a")


KMS = "rinex/KMS300DNK_R_20221591000_01H_30S_MO.crx"
KMS_NAV = "rinex/KMS300DNK_R_20221591000_01H_MN.rnx.gz"


def test_truth_optional_takes_a_station_day_without_truth_as_a_batch_job(data, cli, tmp_path):
    obs, nav, truth = data / KMS, data / KMS_NAV, data / TRUTH
    expected = cli.error("solve", "--obs", obs, "--nav", nav, "--truth-csv", truth)
    with pytest.raises(pvt_engine.PvtError) as raised:
        pvt_engine.solve(obs, nav, truth_csv=truth)
    assert str(raised.value) == expected
    cli.run("solve", "--obs", obs, "--nav", nav, "--truth-csv", truth,
            "--out-dir", tmp_path / "out")
    with open(tmp_path / "out" / "summary.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    frame, summary = pvt_engine.solve(obs, nav, truth_csv=truth, truth_optional=True)
    assert summary["notes"][0] == 'no truth: no row for marker "KMS3" on 2022-06-08'
    assert summary["accuracy"] is None and "err_e_m" not in frame.columns
    ours = summary["row"]
    ours.pop("output"), ours.pop("seconds"), row.pop("output")
    assert ours == row
    assert "no truth" in row["notes"]
