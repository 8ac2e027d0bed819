"""Shared fixtures of the pvt_engine tests: the data folder (PVT_DATA_DIR, default
../shared/data from the project root) and the CLI binary (PVT_APP, default
target/release/pvt-app: `cargo build --release -p pvt-app`) whose outputs are the reference."""

from __future__ import annotations

import csv
import io
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def data() -> Path:
    path = Path(os.environ.get("PVT_DATA_DIR", ROOT / ".." / "shared" / "data"))
    if not (path / "rinex").is_dir():
        pytest.fail(f"the shared GNSS data folder {path} is missing (set PVT_DATA_DIR)")
    return path


@pytest.fixture(scope="session")
def pvt_app() -> Path:
    path = Path(os.environ.get("PVT_APP", ROOT / "target" / "release" / "pvt-app"))
    if not path.is_file():
        pytest.fail(f"{path} is missing: cargo build --release -p pvt-app (or set PVT_APP)")
    return path


class Cli:
    """Runs the CLI binary."""

    def __init__(self, binary: Path):
        self.binary = binary

    def run(self, *args: object, check: bool = True) -> subprocess.CompletedProcess:
        done = subprocess.run(
            [str(self.binary), *map(str, args)], capture_output=True, text=True
        )
        if check and done.returncode != 0:
            raise AssertionError(f"pvt-app {args}: exit {done.returncode}: {done.stderr}")
        return done

    def csv(self, *args: object) -> tuple[list[str], list[list[str]]]:
        """The header and records of a CSV the CLI writes to stdout."""
        records = list(csv.reader(io.StringIO(self.run(*args).stdout)))
        return records[0], records[1:]

    def error(self, *args: object) -> str:
        """The one line the CLI prints on a refused run, without `pvt-app: `."""
        done = self.run(*args, check=False)
        assert done.returncode == 2, (done.returncode, done.stderr)
        lines = [l for l in done.stderr.splitlines() if l.startswith("pvt-app: ")]
        assert len(lines) == 1, done.stderr
        return lines[0].removeprefix("pvt-app: ")


@pytest.fixture(scope="session")
def cli(pvt_app: Path) -> Cli:
    return Cli(pvt_app)
