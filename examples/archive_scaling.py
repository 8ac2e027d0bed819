"""Scaling of pvt_engine.archive.solve: 16 station-days on 1 Dask worker vs 2.

    python examples/archive_scaling.py [--days 16] [--repeat 3]

The 16 station-days are the two full days of the shared data (NIST 2023-001, multi-GNSS, and
ZIMM 2021-001, GPS; 2880 epochs at 30 s each), 8 times each under distinct names (symbolic
links in a temporary folder). Each LocalCluster is started before the clock starts (its
start-up is printed apart); the best of `--repeat` runs of `archive.solve` is kept, with the
CPU time the workers used in it (user + system, all their threads) and the load average of the
machine, which on a shared machine tells how many of its cores the run could have had. The same
batch through the CLI (`pvt-app solve --out-dir --jobs 1/2`, PVT_APP) is printed for reference.
"""

import argparse
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from distributed import Client, LocalCluster

from pvt_engine import archive

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("PVT_DATA_DIR", ROOT.parent / "shared" / "data"))
RINEX = DATA / "rinex"
APP = Path(os.environ.get("PVT_APP", ROOT / "target" / "release" / "pvt-app"))
DAYS = [("NIST00USA_R_20230010000_01D_30S_MO.crx.gz",
         "NIS{k}00USA_R_20230010000_01D_30S_MO.crx.gz"),
        ("zimm0010.21o", "zim{k}0010.21o")]


def worker_cpu_s(client) -> float:
    """User + system CPU seconds of all the worker processes so far."""
    return sum(sum(t[:2]) for t in client.run(lambda: tuple(os.times())).values())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--days", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="pvt-archive-scaling-"))
    obs = tmp / "obs"
    obs.mkdir()
    for i in range(args.days):
        src, name = DAYS[i % 2]
        (obs / name.format(k=i // 2)).symlink_to(RINEX / src)
    nav = [RINEX / "BRDC00IGS_R_20230010000_01D_MN.rnx.gz", RINEX / "cbw10010.21n.gz"]
    best = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1,
                          dashboard_address=":0") as cluster, Client(cluster) as client:
            start = time.perf_counter() - t0
            times, cpus = [], []
            for r in range(args.repeat):
                out = tmp / f"out-{workers}-{r}"
                cpu0 = worker_cpu_s(client)
                t = time.perf_counter()
                s = archive.solve(obs, nav=nav, out=out, client=client)
                times.append(time.perf_counter() - t)
                cpus.append(worker_cpu_s(client) - cpu0)
                assert (s["result"] == "ok").all(), s[s["result"] != "ok"][["input", "error"]]
                assert len(s) == args.days
        k = min(range(len(times)), key=times.__getitem__)
        best[workers] = times[k]
        print(f"{workers} worker(s): cluster start {start:.2f} s; archive.solve of {args.days} "
              f"station-days {', '.join(f'{t:.2f}' for t in times)} s (best {times[k]:.2f} s, "
              f"workers' CPU {cpus[k]:.2f} s = {cpus[k] / times[k]:.2f} cores); "
              f"load average {os.getloadavg()[0]:.1f}")
    print(f"ratio 1 worker / 2 workers: {best[1] / best[2]:.2f}")
    if APP.is_file():
        for jobs in (1, 2):
            ts = []
            for r in range(args.repeat):
                d = tmp / f"cli-{jobs}-{r}"
                t = time.perf_counter()
                subprocess.run([str(APP), "solve", "--obs", str(obs), "--nav", *map(str, nav),
                                "--out-dir", str(d), "--jobs", str(jobs)],
                               check=True, capture_output=True)
                ts.append(time.perf_counter() - t)
            best[f"cli{jobs}"] = min(ts)
            runs = ", ".join(f"{t:.2f}" for t in ts)
            print(f"CLI --jobs {jobs}: {runs} s (best {min(ts):.2f} s)")
        print(f"CLI ratio --jobs 1 / --jobs 2: {best['cli1'] / best['cli2']:.2f}")
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
