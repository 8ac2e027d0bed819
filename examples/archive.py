# %% [markdown]
# # An archive of station-days on Dask
#
# Run it as a script (`python examples/archive.py`, from the project root) or cell by cell
# (`# %%` cells: VS Code, Spyder, `jupytext --to notebook`). It needs
# `pip install ./bindings/python 'dask[distributed]' pyarrow` and the shared data (`PVT_DATA_DIR`, default
# `../shared/data`); outputs go to a temporary folder (or `ARCHIVE_OUT`).
#
# Each cell that starts work is under `if __name__ == "__main__":`: Dask starts its worker
# processes with `spawn`, which imports this file again in each of them, and the guard keeps
# them from running the cells (in a notebook `__name__` is `"__main__"` too, so the cells run).

# %%
import os
import tempfile
from pathlib import Path

import pandas as pd

import pvt_engine
from pvt_engine import archive

ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd()
DATA = Path(os.environ.get("PVT_DATA_DIR", ROOT.parent / "shared" / "data"))
RINEX = DATA / "rinex"
TRUTH = DATA / "truth" / "station_coordinates_at_obs_epoch.csv"
OUT = Path(os.environ.get("ARCHIVE_OUT") or tempfile.mkdtemp(prefix="pvt-archive-"))

# %% [markdown]
# ## One station-day in memory
# `pvt_engine.solve` takes the CLI's `solve` options as keywords (`--truth-csv` is
# `truth_csv=`) and returns the epochs as a DataFrame (the CSV's columns) and the run's summary.

# %%
if __name__ == "__main__":
    epochs, summary = pvt_engine.solve(
        str(RINEX / "NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        str(RINEX / "BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        truth_csv=str(TRUTH),
    )
    print(epochs[["time_gpst", "status", "hpl_m", "vpl_m"]].describe(include="all"))
    print(summary["text"])  # the summary as the CLI prints it
    print(summary["accuracy"])  # against the truth: h_rms_m, h95_m, misleading_h...

# %% [markdown]
# ## Every observation file of a folder, one Dask task each
# Navigation files are matched to each file's day (here the folder holds the navigation files
# of several days). `client=None` starts a LocalCluster; `n_workers=2` on this 2-core machine.
# One Parquet file per station-day and `summary.csv`/`summary.parquet` land in `OUT`.

# %%
if __name__ == "__main__":
    table = archive.solve(RINEX, nav=RINEX, out=OUT, n_workers=2, truth_csv=str(TRUTH))
    print(table[["input", "day", "epochs", "h95_m", "v95_m", "hpl_mean_m", "result"]].to_string())
    print(sorted(p.name for p in OUT.iterdir()))

# %% [markdown]
# ## Failures are rows
# A file that cannot be solved (damaged, no navigation file for its day) has
# `result == "failed"` and its error; the other files are solved all the same.

# %%
if __name__ == "__main__":
    for row in table[table["result"] == "failed"].itertuples():
        print(f"{row.input}: {row.error[:160]}")

# %% [markdown]
# ## Reading the results back
# Each station-day is one Parquet file with the CSV's columns (times as datetime64): all of
# them together in one DataFrame, the station and day from the summary.

# %%
if __name__ == "__main__":
    ok = table[table["result"] == "ok"]
    epochs = pd.concat(
        [pd.read_parquet(OUT / o).assign(station=s, day=d)
         for o, s, d in zip(ok["output"], ok["station"], ok["day"])],
        ignore_index=True,
    )
    print(epochs.groupby(["station", "day"])[["hpl_m", "vpl_m"]].quantile(0.95))

# %% [markdown]
# ## On a cluster of many machines
# Start a scheduler and workers (`dask scheduler`, `dask worker tcp://scheduler:8786` on each
# machine, with pvt_engine installed) and give `archive.solve` a client; the code is the same.
# The observation, navigation and `out` paths must be the same on every machine (a shared file
# system).
#
# ```python
# from distributed import Client
# client = Client("tcp://scheduler:8786")
# table = archive.solve("/archive/2023/*/*.crx.gz", nav="/archive/nav", out="/archive/pvt",
#                       client=client)
# ```
