"""`pvt_engine.calibrate`, `validate` and `monitor` against the CLI's files on NIST 2023-001:
the same table (byte for byte), the same check cells, the same residuals (every column to the
last written digit) and summary."""

from __future__ import annotations

import csv
import json

import pytest

import pvt_engine
from test_solve import BRDC, NIST, TRUTH, written

TLSE = "rinex/TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz"


@pytest.fixture(scope="module")
def calibrated(data, cli, tmp_path_factory):
    """The CLI's table and check of NIST, and the Python ones."""
    out = tmp_path_factory.mktemp("calibrate")
    table, check = out / "table.json", out / "check.json"
    cli.run("calibrate", "--obs", data / NIST, "--nav", data / BRDC, "--out", table,
            "--check", "--check-out", check, "--max-tau-s", 1000)
    ours = pvt_engine.calibrate(data / NIST, data / BRDC, check=True, max_tau_s=1000)
    return table, check, ours


def test_calibrate_writes_the_cli_table(calibrated):
    table_path, check_path, (table, table_json, report) = calibrated
    assert table_json == table_path.read_text()
    assert table == json.loads(table_path.read_text())
    assert table["models"], table.keys()
    cli_check = json.loads(check_path.read_text())
    assert cli_check.pop("table") == str(table_path)
    assert report["check"].pop("table") is None
    assert report["check"] == cli_check
    assert report["under_bound"] is None
    assert report["epochs"] == 2880 and report["samples"] > 10000
    assert report["interval_s"] == 30


def test_validate_equals_the_cli_report(data, cli, calibrated, tmp_path):
    table_path = calibrated[0]
    out = tmp_path / "validate.json"
    done = cli.run("validate", "--calibration", table_path, "--obs", data / NIST,
                   "--nav", data / BRDC, "--out", out, "--smoothing-s", 60)
    cells, report = pvt_engine.validate(data / NIST, data / BRDC, table_path, smoothing_s=60)
    expected = json.loads(out.read_text())
    assert report.pop("text") in done.stdout + done.stderr
    assert report.pop("log") in done.stderr
    assert report.pop("under_bound") is None
    assert report == expected
    assert len(cells) == len(expected["cells"]) > 10
    assert {"ratio"} <= set(cells.columns)


def test_validate_refuses_a_bad_value_as_the_cli(data, cli, calibrated):
    args = ["--calibration", calibrated[0], "--obs", data / NIST, "--nav", data / BRDC]
    expected = cli.error("validate", *args, "--bin-deg", "0")
    with pytest.raises(pvt_engine.PvtError) as raised:
        pvt_engine.validate(data / NIST, data / BRDC, calibrated[0], bin_deg=0)
    assert str(raised.value) == expected


def test_monitor_equals_the_cli_residuals_and_summary(data, cli, tmp_path):
    out = tmp_path / "monitor"
    cli.run("monitor", "--obs", data / NIST, "--nav", data / BRDC, "--truth-csv", data / TRUTH,
            "--k-alarm", 5, "--out", out)
    frame, summary = pvt_engine.monitor(data / NIST, data / BRDC, truth_csv=data / TRUTH,
                                        k_alarm=5)
    with open(out / "residuals.csv", newline="") as f:
        records = list(csv.reader(f))
    header, records = records[0], records[1:]
    assert list(frame.columns) == header
    assert len(frame) == len(records) > 10000
    assert frame["time_gpst"].dtype == "datetime64[ns]"
    for j, name in enumerate(header):
        column = frame[name].tolist()
        if name == "time_gpst":
            # residuals.csv writes the epoch without its milliseconds when they are zero.
            assert [str(t).replace(" ", "T") for t in column] == [r[j] for r in records]
            continue
        if name == "alarm":
            assert [str(int(v)) for v in column] == [r[j] for r in records]
            continue
        assert [written(v, r[j]) for v, r in zip(column, records)] == [r[j] for r in records], name
    expected = json.loads((out / "summary.json").read_text())
    assert summary["summary"] == expected["summary"]
    for key in ("epochs", "residuals", "interval_s", "truth_arp_ecef_m", "skipped_lines",
                "k_alarm"):
        assert summary[key] == expected[key], key


def test_monitor_needs_the_station_as_the_cli(data, cli):
    expected = cli.error("monitor", "--obs", data / TLSE, "--nav", data / BRDC)
    with pytest.raises(pvt_engine.PvtError) as raised:
        pvt_engine.monitor(data / TLSE, data / BRDC)
    assert str(raised.value) == expected
