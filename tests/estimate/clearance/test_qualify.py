"""What the data could support: extrapolated margins, flight conditions outside the tables, segments too
short to identify anything."""
import csv
import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pipeline.estimate.margins.classical import Margins
from pipeline.estimate.clearance.qualifiers import extrapolation, table_edge, too_short
from pipeline.estimate.segments.label import Segment, SegmentConfig
from pipeline.estimate.spectra.transform import SpectrumConfig
from pipeline.estimate.status import Status
from pipeline.io.aircraft_file import load_aircraft
from pipeline.run import run_flight
from pipeline.settings import Settings, load_settings

ROOT = Path(__file__).resolve().parents[3]
ADIR = ROOT / "configs" / "aircraft"


def _seg(**kw):
    d = dict(name="F1_seg1", start_s=10.0, end_s=17.0, win_start_s=7.0, win_end_s=26.0, pulse_s=1.0,
             amplitude=1.0, mach=0.5, alt_ft=10000.0, gear_down=False)
    d.update(kw)
    return Segment(**d)


def test_extrapolation_flags_each_margin_outside_the_band():
    m = Margins(gm_db=9.0, wpc_hz=3.0, gm_lower_db=-8.0, wpc_lower_hz=0.07, pm_deg=50.0, wgc_hz=0.8)
    flags, issues = extrapolation(m, (0.1, 2.5))
    assert flags == {"gm_flag": "extrapolated: gm_db at 3.000 Hz outside 0.10–2.50 Hz",
                     "gm_lower_flag": "extrapolated: gm_lower_db at 0.070 Hz outside 0.10–2.50 Hz"}
    assert [i.code for i in issues] == [Status.EXTRAPOLATED] * 2
    assert extrapolation(m, (0.05, 4.0)) == ({}, [])
    nan = Margins(gm_db=float("nan"), wpc_hz=float("nan"), gm_lower_db=-8.0, wpc_lower_hz=0.2, pm_deg=50.0,
                  wgc_hz=0.8)
    assert extrapolation(nan, (0.1, 2.5)) == ({}, [])


def test_table_edge_and_too_short():
    ac = load_aircraft("lca-like", ADIR)
    assert table_edge(ac, _seg()) is None
    why = table_edge(ac, _seg(mach=1.2, alt_ft=45000.0))
    assert "Mach 1.200 outside 0.2–1" in why and "altitude 45000 ft outside 0–40000 ft" in why
    cfg, sc = SegmentConfig(), SpectrumConfig()
    assert too_short(_seg(), segments=cfg, spectrum=sc) is None
    assert "lasts 0.70 s, shorter than" in too_short(_seg(end_s=10.7), segments=cfg, spectrum=sc)
    assert "window lasts 8.00 s, shorter than one period (10.00 s)" in too_short(
        _seg(win_start_s=9.0, win_end_s=17.0), segments=cfg, spectrum=sc)


def test_extrapolated_margins_of_the_default_campaign_are_usable_and_flagged(run8):
    o = run8
    rows = {(r["segment"], r["source"], r["method"]): r
            for r in csv.DictReader(open(o.out_dir / "margins.csv"))}
    r = rows["F8_seg2", "flight", "III"]
    # the lower phase crossover of F8_seg2 lies below the lowest bin the fit used (0.1 Hz)
    assert r["gm_lower_flag"].startswith("extrapolated: gm_lower_db at 0.0") and "outside 0.10" in r["gm_lower_flag"]
    assert "extrapolated: gm_lower_db" in r["status"] and r["pm_flag"] == ""
    e = o.results.segments[1].estimate("flight", "III")
    assert e.usable and e.margins.gm_lower_flag == r["gm_lower_flag"]
    for key, row in rows.items():  # only a fitted model extrapolates; the measured curves never do
        if key[2] not in ("III", "IV"):
            assert row["gm_flag"] == row["gm_lower_flag"] == row["pm_flag"] == ""


@pytest.mark.parametrize("policy", ["flag", "refuse"])
def test_flight_condition_outside_the_table_is_flagged_or_refused(campaign_dir, tmp_path, policy):
    data = tmp_path / "data"
    data.mkdir()
    t = pq.read_table(campaign_dir / "flight_010.parquet")
    df = t.to_pandas()
    df["mach"] = df["mach"] + 0.75  # Mach ~1.14: beyond the table's 1.0
    from pipeline.io.flightlog import write_flight

    md = {k.decode(): v.decode() for k, v in t.schema.metadata.items()}
    write_flight(df, data / "flight_010.parquet", flight=10, aircraft=md["aircraft"],
                 sample_rate_hz=float(md["sample_rate_hz"]))
    cfg = tmp_path / "s.toml"
    cfg.write_text(f'[run]\ntable_edge = "{policy}"\n')
    o = run_flight(10, data_dir=data, out_dir=tmp_path / "o", aircraft_dir=ADIR, settings=load_settings(cfg),
                   report=False)
    rows = list(csv.DictReader(open(tmp_path / "o" / "flight_010" / "margins.csv")))
    iii = [r for r in rows if r["method"] == "III"]
    if policy == "flag":
        assert all("extrapolated: design table of lca-like (gear_down) at Mach 1." in r["status"] for r in iii)
        assert all(r["gm_db"] != "NaN" for r in iii)
        assert any("clamped to the table edge" in f for f in o.results.segments[0].segment.flags)
    else:
        assert o.n_failed == 1
        assert all(r["status"].startswith("bad data: design table of lca-like") and r["gm_db"] == "NaN"
                   for r in rows)


def test_a_segment_too_short_fails_and_the_report_still_renders(campaign_dir, tmp_path):
    truth = json.loads((campaign_dir / "flight_010.truth.json").read_text())["segments"][0]
    data, ov = tmp_path / "data", tmp_path / "ov"
    data.mkdir()
    ov.mkdir()
    shutil.copy(campaign_dir / "flight_010.parquet", data)
    a = truth["start_s"]
    (ov / "flight_010.toml").write_text(f'[[add]]\nstart_s = {a}\nend_s = {a + 0.7}\nreason = "a stub"\n')
    cfg = tmp_path / "s.toml"
    cfg.write_text('[run]\noverrides_dir = "ov"\n[report]\npdf = false\n')
    o = run_flight(10, data_dir=data, out_dir=tmp_path / "o", aircraft_dir=ADIR, settings=load_settings(cfg))
    rows = list(csv.DictReader(open(tmp_path / "o" / "flight_010" / "margins.csv")))
    assert o.n_failed == 1 and rows and all(r["status"].startswith("too short: the 3-2-1-1 lasts 0.70 s")
                                            and r["gm_db"] == "NaN" for r in rows)
    html = (tmp_path / "o" / "flight_010" / "report.html").read_text()
    assert "too short: the 3-2-1-1 lasts 0.70 s" in html
    assert Settings().run.table_edge == "flag"


def test_the_sign_band_is_above_the_short_period():
    """The q and Nz sign check reads the bins above twice the design airframe's short-period frequency, where an
    airframe unstable where its table is stable (b of the other sign) still has its control power's sign."""
    import math

    from pipeline.estimate.clearance.qualifiers import sign_band_min_hz
    from pipeline.model.aircraft import ShortPeriod

    sp = ShortPeriod(K_q=5.0, z_th2=1.0, a=2.0, b=-3.0, K_nz=0.1, z_h2=-20.0, z_h3=1.0)
    assert sign_band_min_hz(sp) == pytest.approx(2 * math.sqrt(3.0 + 1.0) / (2 * math.pi))
    assert sign_band_min_hz(ShortPeriod(5.0, 1.0, 2.0, 3.0, 0.1, -20.0, 1.0)) == sign_band_min_hz(sp)
