#!/usr/bin/env python3
"""RTKLIB 2.4.3 (Debian package `rtklib`, `rnx2rtkp`) single-point solutions of the shared files
with the constellations of issue 18, and their H95/V95 against the truth.

    python3 scripts/rtklib_reference.py [DATA_DIR] [OUT_DIR]

DATA_DIR defaults to $PVT_DATA_DIR or ../shared/data; OUT_DIR to docs/reference/rtklib. CRINEX
inputs are decompressed with the PyPI package `hatanaka` into a temporary folder (never into
DATA_DIR). Options: the shared data's rtklib_GE_IF.conf (iono-free, 15 deg mask, Saastamoinen,
broadcast orbits) with pos1-navsys per case. The positions are RTKLIB's at the antenna reference
point (no antenna offset applied), so the truth is the marker plus the header's
ANTENNA: DELTA H/E/N. Prints a Markdown table; writes each .pos, gzipped, to OUT_DIR.
"""
import csv
import gzip
import math
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = sys.argv[1] if len(sys.argv) > 1 else os.environ.get(
    "PVT_DATA_DIR", os.path.join(HERE, "..", "..", "shared", "data"))
OUT = sys.argv[2] if len(sys.argv) > 2 else os.path.join(HERE, "..", "docs", "reference", "rtklib")

# RTKLIB navsys bits: 1 GPS, 4 GLONASS, 8 Galileo, 16 QZSS, 32 BeiDou.
NAVSYS = {"G": 1, "R": 4, "E": 8, "J": 16, "C": 32}

CASES = [
    # (name, station, date, obs files, nav files, systems)
    ("NIST_2023001_GE", "NIST", "2023-01-01", ["rinex/NIST00USA_R_20230010000_01D_30S_MO.crx.gz"],
     ["rinex/BRDC00IGS_R_20230010000_01D_MN.rnx.gz"], "GE"),
    ("NIST_2023001_GREC", "NIST", "2023-01-01", ["rinex/NIST00USA_R_20230010000_01D_30S_MO.crx.gz"],
     ["rinex/BRDC00IGS_R_20230010000_01D_MN.rnx.gz"], "GREC"),
    ("TLSE_2024001_GE", "TLSE", "2024-01-01", ["rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"],
     ["rinex/BRDC00IGS_R_20240010000_01D_MN.rnx.gz"], "GE"),
    ("TLSE_2024001_GREC", "TLSE", "2024-01-01", ["rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"],
     ["rinex/BRDC00IGS_R_20240010000_01D_MN.rnx.gz"], "GREC"),
    ("CUT0_2015194_GE", "CUT0", "2015-07-13", ["stations/CUT0194M.15O"],
     ["stations/BRDC194M.15P"], "GE"),
    ("CUT0_2015194_GRECJ", "CUT0", "2015-07-13", ["stations/CUT0194M.15O"],
     ["stations/BRDC194M.15P"], "GRECJ"),
    ("BRUX_2012350_G", "BRUX", "2012-12-15", ["stations/brux350a00.12o", "stations/brux350a15.12o"],
     ["stations/brdc350a.12p"], "G"),
    ("BRUX_2012350_GR", "BRUX", "2012-12-15", ["stations/brux350a00.12o", "stations/brux350a15.12o"],
     ["stations/brdc350a.12p"], "GR"),
]


def plain(path, tmp):
    """A plain RINEX copy of `path` in `tmp` (gzip and CRINEX undone), or `path` itself."""
    name = os.path.basename(path)
    if not (name.endswith(".gz") or ".crx" in name):
        return path
    data = open(path, "rb").read()
    if name.endswith(".gz"):
        data = gzip.decompress(data)
    if ".crx" in name:
        import hatanaka
        data = hatanaka.crx2rnx(data)
        if isinstance(data, str):
            data = data.encode()
    out = os.path.join(tmp, name.replace(".gz", "").replace(".crx", ".rnx"))
    open(out, "wb").write(data)
    return out


def truth_arp(station, date, obs_path):
    for row in csv.DictReader(open(os.path.join(DATA, "truth", "station_coordinates_at_obs_epoch.csv"))):
        if row["station"] == station and row["obs_date"] == date:
            x = [float(row["X_m"]), float(row["Y_m"]), float(row["Z_m"])]
            break
    else:
        raise SystemExit(f"no truth for {station} {date}")
    h = e = n = 0.0
    for line in open(obs_path, errors="replace"):
        if "ANTENNA: DELTA H/E/N" in line:
            h, e, n = (float(v) for v in line[:42].split())
        if "END OF HEADER" in line:
            break
    lat, lon, _ = geodetic(x)
    up = [math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)]
    east = [-math.sin(lon), math.cos(lon), 0.0]
    north = [-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat)]
    return [x[i] + h * up[i] + e * east[i] + n * north[i] for i in range(3)]


def geodetic(x):
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    lon = math.atan2(x[1], x[0])
    p = math.hypot(x[0], x[1])
    lat = math.atan2(x[2], p * (1 - e2))
    for _ in range(10):
        n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
        h = p / math.cos(lat) - n
        lat = math.atan2(x[2], p * (1 - e2 * n / (n + h)))
    return lat, lon, h


def percentile95(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))]


def main():
    os.makedirs(OUT, exist_ok=True)
    conf_src = os.path.join(DATA, "reference", "rtklib_GE_IF.conf")
    print("| case | epochs | H rms m | V rms m | H95 m | V95 m |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, station, date, obs, nav, systems in CASES:
            conf = os.path.join(tmp, name + ".conf")
            navsys = sum(NAVSYS[s] for s in systems)
            with open(conf, "w") as f:
                for line in open(conf_src):
                    if line.startswith("pos1-navsys"):
                        line = f"pos1-navsys        ={navsys}\n"
                    if line.startswith("out-solformat"):
                        continue
                    f.write(line)
                f.write("out-solformat      =xyz\n")
            obs_files = [plain(os.path.join(DATA, p), tmp) for p in obs]
            if len(obs_files) > 1:
                # rnx2rtkp takes a second observation file as the base station's: join the
                # session's files into one (the first header, then every file's records).
                joined = os.path.join(tmp, name + ".obs")
                with open(joined, "w") as out:
                    for k, path in enumerate(obs_files):
                        past_header = False
                        for line in open(path, errors="replace"):
                            if k == 0 or past_header:
                                out.write(line)
                            past_header |= "END OF HEADER" in line
                obs_files = [joined]
            nav_files = [plain(os.path.join(DATA, p), tmp) for p in nav]
            pos = os.path.join(tmp, f"rtklib243_{name}.pos")
            subprocess.run(["rnx2rtkp", "-k", conf, "-o", pos, *obs_files, *nav_files],
                           check=True, stderr=subprocess.DEVNULL)
            with open(pos, "rb") as src, gzip.open(os.path.join(OUT, os.path.basename(pos) + ".gz"), "wb") as dst:
                shutil.copyfileobj(src, dst)
            t = truth_arp(station, date, obs_files[0])
            lat, lon, _ = geodetic(t)
            hs, vs = [], []
            for line in open(pos):
                if line.startswith("%") or not line.strip():
                    continue
                f = line.split()
                d = [float(f[2 + i]) - t[i] for i in range(3)]
                e = -math.sin(lon) * d[0] + math.cos(lon) * d[1]
                n = (-math.sin(lat) * math.cos(lon) * d[0] - math.sin(lat) * math.sin(lon) * d[1]
                     + math.cos(lat) * d[2])
                u = (math.cos(lat) * math.cos(lon) * d[0] + math.cos(lat) * math.sin(lon) * d[1]
                     + math.sin(lat) * d[2])
                hs.append(math.hypot(e, n))
                vs.append(abs(u))
            rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v))
            print(f"| {name} | {len(hs)} | {rms(hs):.2f} | {rms(vs):.2f} | "
                  f"{percentile95(hs):.2f} | {percentile95(vs):.2f} |")


if __name__ == "__main__":
    main()
