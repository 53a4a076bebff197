"""The pipeline on a second aircraft: another FCS rate, a delay longer than one frame,
another sensor offset and continuous (s-domain) controllers."""
import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.loop import broken_loop
from pipeline.estimate.margins.classical import loop_margins
from pipeline.run import run_flight
from pipeline.sim import write_campaign

ROOT = Path(__file__).resolve().parents[1]


def _s_controller(kq, knz, ki, f_hz=4.0, zeta=0.5):
    wf = 2 * math.pi * f_hz
    F = [1.0, 2 * zeta * wf, wf * wf]
    q = ([kq * wf * wf], F)
    nz = (list(np.polymul([knz, knz * ki], [wf * wf])), list(np.polymul([1.0, 0.0], F)))
    return q, nz


def _section(name, tf):
    num, den = tf
    return (f'[{name}]\ndomain = "s"\nnum = [{", ".join(repr(float(c)) for c in num)}]\n'
            f'den = [{", ".join(repr(float(c)) for c in den)}]\n')


@pytest.fixture(scope="module")
def other(tmp_path_factory):
    d = tmp_path_factory.mktemp("other")
    adir = d / "aircraft"
    adir.mkdir()
    src = (ROOT / "configs" / "aircraft" / "lca-like.toml").read_text()
    src = src.replace("sample_rate_hz = 80.0", "sample_rate_hz = 100.0")
    src = src.replace("delay_s = 0.008", "delay_s = 0.015")  # 1.5 frames at 100 Hz
    src = src.replace("nz_offset_m = 3.485", "nz_offset_m = 2.6")
    # drop the z-domain controllers, put continuous ones in their place
    src = re.sub(r"\[controller\.[^\]]+\]\n(#.*\n)?domain = \"z\"\nnum = .*\nden = .*\n", "", src)
    parts = []
    for cfg, g in (("gear_up", (0.18, 0.6, 0.6)), ("gear_down", (0.22, 1.2, 1.1))):
        q, nz = _s_controller(*g)
        parts += [_section(f"controller.{cfg}.q", q), _section(f"controller.{cfg}.nz", nz)]
    src = src.replace("[stick_filter]", "\n".join(parts) + "\n[stick_filter]")
    (adir / "other.toml").write_text(src)
    camp = d / "campaign.toml"
    camp.write_text('aircraft = "other"\n\n'
                    '[[segment]]\nname = "F21_seg1"\nflight = 21\nduration_s = 19.9\ngear_down = false\n'
                    'mach = 0.55\nalt_ft = 12000.0\n\n'
                    '[[segment]]\nname = "F21_seg2"\nflight = 21\nduration_s = 21.9\ngear_down = true\n'
                    'mach = 0.40\nalt_ft = 8000.0\n')
    data = d / "data"
    write_campaign(data, seed=5, campaign_path=camp, aircraft_dir=adir)
    out = d / "reports"
    o = run_flight(21, data_dir=data, out_dir=out, aircraft_dir=adir, report=False)
    return adir, data, out, o


def test_other_aircraft_loads_with_its_own_rates(other):
    adir, *_ = other
    ac = load_aircraft("other", adir)
    assert ac.sample_rate_hz == 100.0 and ac.delay_s == 0.015 and ac.controller(False, 0.55, 12000.0).q.domain == "s"
    loop = broken_loop(ac, ac.model_at(0.55, 12000.0, False), False, mach=0.55, alt_ft=12000.0)
    assert loop.plant.N == 1 and loop.plant.frac_s == pytest.approx(0.005)
    m = loop_margins(loop)
    assert loop.spectral_radius(10 ** ((m.gm_db - 0.2) / 20)) < 1 < loop.spectral_radius(10 ** ((m.gm_db + 0.2) / 20))


def test_other_aircraft_labelling_and_method_iii(other):
    adir, data, out, o = other
    truth = json.loads((data / "flight_021.truth.json").read_text())["segments"]
    segs = [s.segment for s in o.segments]
    assert [s.name for s in segs] == ["F21_seg1", "F21_seg2"]
    for s, t in zip(segs, truth):
        assert abs(s.start_s - t["start_s"]) <= 0.2 and abs(s.end_s - t["end_s"]) <= 0.2
    rows = [r for r in csv.DictReader(open(out / "flight_021" / "margins.csv")) if r["method"] == "III"]
    assert len(rows) == 4
    tt = {t["name"]: t for t in truth}
    for r in rows:
        ref = tt[r["segment"]]["true_margins" if r["source"] == "flight" else "linear_margins"]
        assert r["status"].startswith(("ok", "on bound", "extrapolated")), r  # usable (DESIGN.md §5)
        assert abs(float(r["gm_db"]) - ref["gm_db"]) <= 1.5
        assert abs(float(r["pm_deg"]) - ref["pm_deg"]) <= 4.0
