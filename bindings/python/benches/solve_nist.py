"""Python `pvt_engine.solve` against the CLI `pvt-app solve --out FILE` on the NIST day
(issue 23's acceptance: within 1.2 x the CLI's time), interleaved runs, medians.

    python bindings/python/benches/solve_nist.py [RUNS]

PVT_DATA_DIR (default ../shared/data) and PVT_APP (default target/release/pvt-app) as the tests.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pvt_engine

ROOT = Path(__file__).resolve().parents[3]
DATA = Path(os.environ.get("PVT_DATA_DIR", ROOT / ".." / "shared" / "data"))
APP = Path(os.environ.get("PVT_APP", ROOT / "target" / "release" / "pvt-app"))
OBS = DATA / "rinex" / "NIST00USA_R_20230010000_01D_30S_MO.crx.gz"
NAV = DATA / "rinex" / "BRDC00IGS_R_20230010000_01D_MN.rnx.gz"


def main(runs: int) -> None:
    cli, python = [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "nist.csv"
        for _ in range(runs):
            started = time.perf_counter()
            subprocess.run(
                [APP, "solve", "--obs", OBS, "--nav", NAV, "--out", out],
                check=True,
                capture_output=True,
            )
            cli.append(time.perf_counter() - started)
            started = time.perf_counter()
            pvt_engine.solve(OBS, NAV)
            python.append(time.perf_counter() - started)
    c, p = statistics.median(cli), statistics.median(python)
    print(f"CLI    median {c:.3f} s (min {min(cli):.3f}, max {max(cli):.3f}, {runs} runs)")
    print(f"Python median {p:.3f} s (min {min(python):.3f}, max {max(python):.3f})")
    print(f"Python / CLI = {p / c:.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
