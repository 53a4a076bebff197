"""The campaign files (pipeline/sim/campaign.py) against the data contract, and their determinism."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline.sim import SimConfig, write_campaign

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "configs" / "campaign" / "default.toml"
AC_DIR = ROOT / "configs" / "aircraft"
COLUMNS = ["time_s", "stick_pitch", "p1_deg", "p2_deg", "q_dps", "nz_g", "mach", "alt_ft", "gear_down"]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    a = tmp_path_factory.mktemp("a")
    b = tmp_path_factory.mktemp("b")
    pa_ = write_campaign(a, seed=5, campaign_path=CAMPAIGN, aircraft_dir=AC_DIR)
    pb_ = write_campaign(b, seed=5, campaign_path=CAMPAIGN, aircraft_dir=AC_DIR)
    return pa_, pb_


@pytest.mark.slow  # simulates the campaign again
def test_campaign_is_deterministic(campaign, tmp_path):
    pa_, pb_ = campaign
    assert [p.name for p in pa_] == [p.name for p in pb_]
    for x, y in zip(pa_, pb_):
        assert x.read_bytes() == y.read_bytes(), x.name
    other = write_campaign(tmp_path, seed=6, campaign_path=CAMPAIGN, aircraft_dir=AC_DIR, flights=[10])
    assert other[0].read_bytes() != pa_[-2].read_bytes()
    assert not list(tmp_path.glob("*.tmp"))


def test_parquet_contract(campaign_dir, points):
    pa_ = sorted(campaign_dir.glob("flight_*"))  # the session's campaign (seed 0)
    names = sorted(p.name for p in pa_)
    assert names == sorted(f"flight_{f:03d}.{e}" for f in (6, 7, 8, 10) for e in ("parquet", "truth.json"))
    segs = []
    for p in pa_:
        if p.suffix != ".parquet":
            continue
        f = pq.ParquetFile(p)
        meta = f.schema_arrow.metadata
        flight = int(p.stem.split("_")[1])
        assert meta[b"flight"] == str(flight).encode()
        assert meta[b"aircraft"] == b"lca-like"
        assert float(meta[b"sample_rate_hz"]) == 80.0
        t = f.read()
        assert t.column_names == COLUMNS
        df = t.to_pandas()
        for c in COLUMNS[:-1]:
            assert str(df[c].dtype) == "float64", c
        assert str(df["gear_down"].dtype) == "bool"
        np.testing.assert_array_equal(df["time_s"].to_numpy(), np.arange(len(df)) / 80.0)
        assert df.notna().all().all()
        assert abs(df["nz_g"].mean() - 1.0) < 0.05
        truth = json.loads(p.with_name(p.stem + ".truth.json").read_text())
        assert truth["flight"] == flight and truth["aircraft"] == "lca-like" and truth["sample_rate_hz"] == 80.0
        assert truth["sim_config"]["substeps"] == SimConfig().substeps
        time = df["time_s"].to_numpy()
        stick = df["stick_pitch"].to_numpy()
        for s in truth["segments"]:
            ref = points[s["name"]]
            assert s["gear_down"] == ref["gear_down"] and s["duration_s"] == ref["duration_s"]
            assert s["window_end_s"] - s["window_start_s"] == pytest.approx(ref["duration_s"], abs=1e-6)
            assert s["window_start_s"] <= s["start_s"] < s["end_s"] <= s["window_end_s"]
            blk = (time >= s["window_start_s"]) & (time <= s["window_end_s"])
            assert abs(df["mach"][blk].mean() - ref["mach"]) < 0.002
            assert abs(df["alt_ft"][blk].mean() - ref["alt_ft"]) < 20.0
            assert (df["gear_down"][blk] == ref["gear_down"]).all()
            before = (time > s["start_s"] - 8.0) & (time < s["start_s"])
            after = (time > s["end_s"]) & (time < s["end_s"] + 12.0)
            assert np.abs(stick[before]).max() < 0.03 and np.abs(stick[after]).max() < 0.03
            inside = (time >= s["start_s"]) & (time <= s["end_s"])
            assert np.abs(stick[inside]).max() > 0.5
            assert 0.85 <= s["pulse_s"] <= 1.15
            for key in ("true_margins", "linear_margins"):
                assert set(s[key]) == {"gm_db", "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz"}
            t3 = _t3(s["name"])
            if t3 is not None:  # the design table reproduces the paper's Table 3 "linear" GM
                assert abs(s["linear_margins"]["gm_db"] + t3) < 0.05
            assert s["true_params"] != s["design_params"]
            for o in s["other_inputs"]:
                assert o["kind"] in ("doublet", "pulse", "corrections") and o["end_s"] > o["start_s"]
            segs.append(s)
    assert sorted(s["name"] for s in segs) == sorted(points)
    assert len(segs) == 12


def _t3(name):
    import csv
    path = ROOT / "tests" / "data" / "paper_tables.csv"
    if not path.is_file():
        return None
    for r in csv.DictReader(open(path)):
        if r["segment"] == name:
            return float(r["t3_gm_linear_db"])
    return None
