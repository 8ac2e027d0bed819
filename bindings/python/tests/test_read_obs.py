"""`pvt_engine.read_obs` against georinex, a reader independent of ours: the same observations
(rows), values, LLI and SSI."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

import pvt_engine

FILES = [
    "rinex/TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz",
    "rinex/KMS300DNK_R_20221591000_01H_30S_MO.crx",
]


def georinex_long(path) -> pd.DataFrame:
    """georinex's dataset as one row per present value, with its indicators."""
    import georinex as gr  # pip install georinex (as .ci/run does)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = gr.load(path, useindicators=True)
    frames = []
    codes = [v for v in ds.data_vars if not v.endswith(("lli", "ssi"))]
    for code in codes:
        f = ds[code].to_dataframe(name="value").reset_index()
        for suffix, col in (("lli", "lli"), ("ssi", "snr")):
            name = code + suffix
            f[col] = ds[name].to_dataframe(name="x")["x"].to_numpy() if name in ds else np.nan
        f = f[f["value"].notna()]
        f["code"] = code
        frames.append(f.rename(columns={"sv": "satellite"}))
    out = pd.concat(frames)
    return out[["time", "satellite", "code", "value", "lli", "snr"]]


@pytest.mark.parametrize("name", FILES)
def test_same_observations_as_georinex(data, name):
    ours = pvt_engine.read_obs(data / name)
    theirs = georinex_long(data / name)
    assert len(ours) == len(theirs) > 1000
    assert ours["time"].dtype == "datetime64[ns]"
    key = ["time", "satellite", "code"]
    a = ours.astype({"satellite": str, "code": str}).sort_values(key).reset_index(drop=True)
    b = theirs.astype({"satellite": str, "code": str})
    b["time"] = b["time"].astype("datetime64[ns]")
    b = b.sort_values(key).reset_index(drop=True)
    pd.testing.assert_frame_equal(a[key], b[key])
    np.testing.assert_array_equal(a["value"].to_numpy(), b["value"].to_numpy())
    for col in ("lli", "snr"):
        mine = a[col].astype("float64").to_numpy(na_value=np.nan).copy()
        theirs = b[col].to_numpy(dtype=float)
        if col == "lli":
            # georinex loses the LLI of some fields (e.g. KMS3 S36 L5I at 10:07, written
            # `153070451.99314`: LLI 1, SSI 4, which it reads as blank, 4): compared where it
            # has one.
            read = np.isfinite(theirs)
            assert read.any()
            mine, theirs = mine[read], theirs[read]
        np.testing.assert_array_equal(mine, theirs, err_msg=col)
    assert a["snr"].notna().any()


def test_chunks_make_the_whole(data):
    path = data / FILES[1]
    whole = pvt_engine.read_obs(path)
    chunks = list(pvt_engine.iter_obs(path, chunk_epochs=7))
    assert len(chunks) == -(-whole["time"].nunique() // 7)
    joined = pd.concat([c.astype({"satellite": str, "code": str}) for c in chunks])
    pd.testing.assert_frame_equal(
        joined.reset_index(drop=True), whole.astype({"satellite": str, "code": str})
    )
    assert whole.attrs["time_system"] == "GPS"


def test_a_damaged_file_raises_with_its_line(data):
    with pytest.raises(pvt_engine.PvtError, match=r"badtime\.10o: line 3: header record"):
        pvt_engine.read_obs(data / "bad" / "badtime.10o")


def count_rinex3(text: str) -> tuple[int, int]:
    """Epochs and present values of a RINEX 3 observation text, counted field by field (16
    characters a field: 14 for the value, then LLI and SSI), independently of any reader."""
    lines = text.splitlines()
    body = next(i for i, l in enumerate(lines) if l[60:73] == "END OF HEADER") + 1
    epochs = values = 0
    i = body
    while i < len(lines):
        record = lines[i]
        assert record.startswith(">"), (i, record)
        flag, n = int(record[31]), int(record[32:35])
        i += 1
        if flag > 1:
            i += n  # event records: header lines, no observations
            continue
        epochs += 1
        for line in lines[i : i + n]:
            fields = line[3:]
            values += sum(
                1 for k in range(0, len(fields), 16) if fields[k : k + 14].strip()
            )
        i += n
    return epochs, values


def test_nist_day_count_as_an_independent_count(data):
    import hatanaka  # pip install hatanaka (as .ci/run does)
    path = data / "rinex/NIST00USA_R_20230010000_01D_30S_MO.crx.gz"
    text = hatanaka.decompress(path.read_bytes()).decode()
    epochs, values = count_rinex3(text)
    frame = pvt_engine.read_obs(path)
    assert (frame["time"].nunique(), len(frame)) == (epochs, values)
    assert epochs == 2880
