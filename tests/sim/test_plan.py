"""Generated campaigns (pipeline/sim/plan.py, ``margins simulate --n-flights``)."""
from __future__ import annotations

import tomllib
from collections import Counter
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.sim import campaign_toml, envelope_regions, load_campaign, plan_campaign
from pipeline.sim.plan import parse_count_range

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "configs" / "campaign" / "default.toml"
AC_DIR = ROOT / "configs" / "aircraft"


@pytest.fixture(scope="module")
def regions():
    return envelope_regions(load_campaign(CAMPAIGN)["segment"])


def _short_base(tmp_path: Path) -> Path:
    """The default campaign with 9-10 s windows only: short flights for the CLI tests."""
    camp = load_campaign(CAMPAIGN)
    segs = [dict(s, duration_s=9.0 + (i % 2)) for i, s in enumerate(camp["segment"])]
    p = tmp_path / "short.toml"
    p.write_text(campaign_toml(dict(camp, segment=segs)))
    return p


def test_regions_are_those_of_the_default_points(regions):
    up, down = regions[False], regions[True]
    assert up.mach == (0.521, 0.637) and up.alt_ft == (8000.0, 37000.0)
    assert down.mach == (0.373, 0.447) and down.alt_ft == (2000.0, 11000.0)
    for s in load_campaign(CAMPAIGN)["segment"]:  # every base point is inside (or on the edge of) its region
        assert regions[s["gear_down"]].contains(s["mach"], s["alt_ft"]), s["name"]
    assert not up.contains(0.40, 5000.0) and not down.contains(0.60, 30000.0)
    assert not up.contains(0.521, 8000.0)  # a bounding-box corner outside the hull


def test_flights_segments_points_and_durations(regions):
    camp = plan_campaign(40, seed=3)
    segs = camp["segment"]
    per_flight = Counter(s["flight"] for s in segs)
    assert sorted(per_flight) == list(range(1, 41))
    assert all(3 <= n <= 8 for n in per_flight.values())
    assert len(set(per_flight.values())) > 3  # the count is drawn, not fixed
    for s in segs:
        assert regions[s["gear_down"]].contains(s["mach"], s["alt_ft"]), s
        assert 8.9 <= s["duration_s"] <= 23.9
        assert set(s) == {"name", "flight", "duration_s", "gear_down", "mach", "alt_ft"}
    for f in per_flight:
        names = [s["name"] for s in segs if s["flight"] == f]
        assert names == [f"F{f}_seg{k}" for k in range(1, per_flight[f] + 1)]
    gear = Counter(s["gear_down"] for s in segs)
    assert 0.15 < gear[True] / len(segs) < 0.5  # the default's share is 1/3
    assert camp["simulator"] == load_campaign(CAMPAIGN)["simulator"] and camp["aircraft"] == "lca-like"


def test_deterministic_and_independent_of_n():
    a, b = plan_campaign(12, seed=7), plan_campaign(12, seed=7)
    assert campaign_toml(a) == campaign_toml(b)
    assert plan_campaign(12, seed=8)["segment"] != a["segment"]
    first4 = [s for s in a["segment"] if s["flight"] <= 4]
    assert plan_campaign(4, seed=7)["segment"] == first4


def test_segments_per_flight_and_range_parsing():
    long = plan_campaign(1, seed=0, segments_per_flight=(79, 79))["segment"]
    assert len(long) == 79 and long[-1]["name"] == "F1_seg79"
    assert parse_count_range("79") == (79, 79) and parse_count_range("2:5") == (2, 5)
    for bad in ("0", "5:2", "a", "1:2:3", ""):
        with pytest.raises(ValueError):
            parse_count_range(bad)


def test_campaign_toml_round_trips(tmp_path):
    camp = plan_campaign(5, seed=2)
    back = tomllib.loads(campaign_toml(camp, header="a header\nof two lines"))
    assert back == camp


def test_cli_write_campaign(tmp_path, capsys):
    f = tmp_path / "plan.toml"
    assert main(["simulate", "--n-flights", "6", "--seed", "4", "--write-campaign", str(f)]) == 0
    assert tomllib.loads(f.read_text()) == plan_campaign(6, seed=4)
    assert f.read_text().startswith("# A generated campaign: margins simulate --n-flights 6 --seed 4")
    assert not list(tmp_path.glob("flight_*"))
    assert main(["simulate", "--write-campaign", str(f)]) == 2  # needs --n-flights
    assert main(["simulate", "--n-flights", "0", "--write-campaign", str(f)]) == 2
    assert main(["simulate", "--n-flights", "2", "--segments-per-flight", "4:3", "--write-campaign", str(f)]) == 2


def test_cli_writes_n_logs(tmp_path):
    base = _short_base(tmp_path)
    assert main(["simulate", "-q", "--n-flights", "2", "--segments-per-flight", "1", "--seed", "1", "--campaign",
                 str(base), "--aircraft-dir", str(AC_DIR), "--out", str(tmp_path / "out")]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "flight_001.parquet", "flight_001.truth.json", "flight_002.parquet", "flight_002.truth.json"]


@pytest.mark.slow  # about 6 s: simulates six short flights, twice
def test_cli_writes_n_logs_deterministically(tmp_path):
    import json

    base = _short_base(tmp_path)
    args = ["simulate", "-q", "--n-flights", "3", "--segments-per-flight", "3", "--seed", "5", "--campaign", str(base),
            "--aircraft-dir", str(AC_DIR)]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == sorted(f"flight_{f:03d}.{e}" for f in (1, 2, 3) for e in ("parquet", "truth.json"))
    plan = tmp_path / "plan.toml"  # the written plan, simulated again: the same bytes
    assert main(args + ["--write-campaign", str(plan)]) == 0
    assert main(["simulate", "-q", "--campaign", str(plan), "--seed", "5", "--aircraft-dir", str(AC_DIR),
                 "--out", str(tmp_path / "b")]) == 0
    for n in names:
        assert (tmp_path / "a" / n).read_bytes() == (tmp_path / "b" / n).read_bytes(), n
    truth = json.loads((tmp_path / "a" / "flight_002.truth.json").read_text())
    assert [s["name"] for s in truth["segments"]] == ["F2_seg1", "F2_seg2", "F2_seg3"]
