"""The gain schedule (pipeline/model/aircraft.py): interpolation, the unscheduled law, and the packaged design
against its requirement over the declared envelope and against the paper's Table 3."""
import csv
import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate.margins.classical import loop_margins
from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.aircraft import Controller, GainSchedule, ModelTable, PARAM_NAMES, TransferFunction
from pipeline.model.loop import broken_loop
from pipeline.sim import simulate_closed_loop

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
AC = load_aircraft("lca-like", ADIR)
REQ = dict(gm_db=6.0, gm_lower_db=-6.0, pm_deg=45.0)


def _unscheduled(tmp_path) -> Path:
    """The packaged file without its [schedule.*] and [envelope.*] tables."""
    out, keep = [], True
    for line in (ADIR / "lca-like.toml").read_text().splitlines():
        if line.startswith("["):
            keep = not line.startswith(("[schedule.", "[envelope."))
        if keep:
            out.append(line)
    p = tmp_path / "fixed.toml"
    p.write_text("\n".join(out) + "\n")
    return p


def _points():
    camp = tomllib.loads((ROOT / "configs" / "campaign" / "default.toml").read_text())
    return [(s["name"], s["mach"], s["alt_ft"], s["gear_down"]) for s in camp["segment"]]


# ------------------------------------------------------------------ interpolation


def test_schedule_interpolates_exactly_like_the_model_tables():
    rng = np.random.default_rng(1)
    mach, alt = np.array([0.2, 0.35, 0.5, 0.9]), np.array([0.0, 7000.0, 20000.0])
    vals = {n: rng.uniform(0.5, 2.0, (4, 3)) for n in PARAM_NAMES}
    table = ModelTable(mach, alt, vals)
    sched = GainSchedule(mach, alt, {"q": vals["K_q"], "nz": vals["z_h3"]})
    # inside, on nodes, on edges and outside (clamped) alike
    pts = [(m, h) for m in (0.1, 0.2, 0.31, 0.5, 0.77, 0.9, 1.4) for h in (-500.0, 0.0, 3000.0, 20000.0, 41000.0)]
    for m, h in pts:
        sp = table.at(m, h)
        assert sched.at(m, h) == (sp.K_q, sp.z_h3)
    # bilinear: the centre of a cell is the mean of its four nodes; nodes are the entries
    assert sched.at(0.275, 3500.0)[0] == pytest.approx(vals["K_q"][:2, :2].mean(), rel=1e-12)
    assert sched.at(0.5, 7000.0) == (vals["K_q"][2, 1], vals["z_h3"][2, 1])
    # clamped, never extrapolated
    assert sched.at(5.0, 1e6) == sched.at(0.9, 20000.0)


def test_the_packaged_schedule_reproduces_its_nodes():
    for cfg, s in AC.schedules.items():
        for i, m in enumerate(s.mach):
            for j, h in enumerate(s.alt_ft):
                assert s.at(m, h) == pytest.approx((s.values["q"][i, j], s.values["nz"][i, j]), rel=1e-12)


# ------------------------------------------------------------------ the controller at a condition


def test_unscheduled_aircraft_gives_the_fixed_controller(tmp_path):
    ac = load_aircraft(_unscheduled(tmp_path))
    assert ac.schedules == {} and ac.envelopes == {}
    for gd in (False, True):
        fixed = ac.controllers[ac.config(gd)]
        for m, h in ((0.3, 0.0), (0.55, 12000.0), (2.0, 90000.0)):
            assert ac.controller(gd, m, h) is fixed
        # and the same file's fixed law is the packaged one's [controller] tables
        assert fixed == AC.controllers[AC.config(gd)]


def test_scheduled_controller_scales_the_paths():
    for name, m, h, gd in _points()[:3] + _points()[-2:]:
        fq, fn = AC.schedules[AC.config(gd)].at(m, h)
        base, ctl = AC.controllers[AC.config(gd)], AC.controller(gd, m, h)
        assert ctl.q.den == base.q.den and ctl.nz.den == base.nz.den
        np.testing.assert_allclose(ctl.q.num, fq * np.array(base.q.num), rtol=1e-15)
        np.testing.assert_allclose(ctl.nz.num, fn * np.array(base.nz.num), rtol=1e-15)
    # an s-domain law: scaling commutes with the Tustin map
    c = Controller(TransferFunction((2.0, 3.0), (1.0, 4.0, 5.0), "s"), TransferFunction((1.0,), (1.0, 0.0), "s"))
    a, b = c.scaled(1.7, 0.4).q.discrete(0.0125), c.q.discrete(0.0125)
    np.testing.assert_allclose(a.num, 1.7 * np.array(b.num), rtol=1e-13)
    assert c.scaled(1.0, 1.0) == c


def test_the_simulator_flies_the_scheduled_law_at_the_condition(tmp_path):
    """The scheduled aircraft at a point flies exactly as a fixed-law aircraft whose law is the one scheduled there."""
    name, m, h, gd = _points()[1]  # F6_seg2, where the schedule's Nz factor is largest
    fixed = load_aircraft(_unscheduled(tmp_path))
    fixed = dataclasses.replace(fixed, controllers={**fixed.controllers, AC.config(gd): AC.controller(gd, m, h)})
    sp = AC.model_at(m, h, gd)
    stick = np.zeros(800)
    stick[40:120] = 1.0
    kw = dict(gear_down=gd, stick=stick, mach=m, alt_ft=h, turbulence=False, noise=False)
    a, b = simulate_closed_loop(AC, sp, **kw), simulate_closed_loop(fixed, sp, **kw)
    np.testing.assert_array_equal(a["q_dps"], b["q_dps"])
    unsched = simulate_closed_loop(load_aircraft(_unscheduled(tmp_path)), sp, **kw)
    assert np.max(np.abs(unsched["q_dps"] - a["q_dps"])) > 1e-3  # the schedule does change the flight


# ------------------------------------------------------------------ the packaged design


def _envelope_check(n_mach: int, n_alt: int):
    from benchmarks.design import envelope_check  # the check of `make bench`'s design benchmark (46 x 41)

    return envelope_check(AC, n_mach, n_alt, REQ)


def test_packaged_design_meets_the_requirement_over_its_envelope():
    n, bad = _envelope_check(8, 8)
    assert n > 60 and not bad, bad


@pytest.mark.slow  # the 46 x 41 grid (~3800 points, ~25 s) is `python -m benchmarks design`
def test_packaged_design_meets_the_requirement_on_a_finer_envelope_grid():
    n, bad = _envelope_check(17, 15)
    assert n > 400 and not bad, bad


def test_declared_envelope_holds_the_test_points_with_room_around_them():
    for name, m, h, gd in _points():
        env = AC.envelope(gd)
        for dm in (-0.03, 0.0, 0.03):
            for dh in (-1500.0, 0.0, 1500.0):
                assert env.contains(m + dm, max(h + dh, 0.0)), (name, dm, dh)


def test_default_points_match_table3_with_lower_margin_to_spare():
    rows = {r["segment"]: r for r in csv.DictReader(open(ROOT / "tests" / "data" / "paper_tables.csv"))}
    for name, m, h, gd in _points():
        lm = loop_margins(broken_loop(AC, AC.model_at(m, h, gd), gd, mach=m, alt_ft=h))
        assert lm.gm_db == pytest.approx(-float(rows[name]["t3_gm_linear_db"]), abs=1.0), name
        assert lm.pm_deg == pytest.approx(float(rows[name]["t3_pm_linear_deg"]), abs=3.0), name
        assert lm.gm_lower_db <= -6.0 and lm.closed_loop_stable is True, (name, lm.gm_lower_db)
        assert not math.isnan(lm.wpc_hz)
