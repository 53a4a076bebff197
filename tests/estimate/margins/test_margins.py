"""Margins against analytic truth and against closed-loop stability of the exact loop."""
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.loop import broken_loop
from pipeline.estimate.margins.classical import ExclusionZone, frd_margins, loop_margins, model_margins

ROOT = Path(__file__).resolve().parents[3]


def beta_type1(K):
    return lambda f: K / ((s := 2j * np.pi * np.asarray(f)) * (s + 1) * (s + 2))


def test_analytic_third_order():
    K = 2.0
    m = model_margins(beta_type1(K), f_min_hz=1e-3, f_max_hz=10.0, zone=None)
    # phase crossover at w = sqrt(2) where |beta| = K / 6
    assert m.wpc_hz == pytest.approx(math.sqrt(2) / (2 * math.pi), rel=1e-9)
    assert m.gm_db == pytest.approx(20 * math.log10(6 / K), abs=1e-9)
    # gain crossover: w^2 (w^2 + 1)(w^2 + 4) = K^2
    r = np.roots([1, 5, 4, -K * K])  # x = w^2
    w = math.sqrt(max(x.real for x in r if abs(x.imag) < 1e-12 and x.real > 0))
    assert m.wgc_hz == pytest.approx(w / (2 * math.pi), rel=1e-9)
    assert m.pm_deg == pytest.approx(90 - math.degrees(math.atan(w) + math.atan(w / 2)), abs=1e-8)
    assert math.isnan(m.gm_lower_db)


def test_frd_matches_model_on_clean_data_and_flags_noise():
    f = np.geomspace(0.01, 5, 400)
    b = beta_type1(2.0)(f)
    m = frd_margins(f, b, zone=None)
    assert m.gm_db == pytest.approx(20 * math.log10(3), abs=0.01)
    assert m.status == "ok"
    rng = np.random.default_rng(0)
    noisy = b * (1 + 0.5 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
    mn = frd_margins(f, noisy, zone=None)
    assert mn.status.startswith("noisy")


def test_matches_python_control_on_stable_loop():
    import control as ct
    G = ct.tf([2.0], [1, 3, 2, 0])
    gm, pm, wpc, wgc = ct.margin(G)
    m = model_margins(lambda f: G(2j * np.pi * np.asarray(f)), f_min_hz=1e-3, f_max_hz=10.0, zone=None)
    assert m.gm_db == pytest.approx(20 * math.log10(gm), abs=1e-3)
    assert m.pm_deg == pytest.approx(pm, abs=1e-3)


def test_exclusion_zone():
    z = ExclusionZone(shape="rectangle")
    assert z.metric(0.0, -180.0) == 0.0
    assert z.metric(6.0, -180.0) == pytest.approx(1.0)
    assert z.metric(0.0, -135.0) == pytest.approx(1.0)
    assert z.metric(0.0, 180.0) == 0.0  # -180 and +180 are the same point
    d = ExclusionZone()  # diamond
    assert d.metric(3.0, -180.0 + 22.5) == pytest.approx(1.0)
    assert d.metric(6.0, -180.0) == pytest.approx(1.0) and d.metric(0.0, -225.0) == pytest.approx(1.0)


@pytest.mark.parametrize("name,mach,alt,gd", [("F8_seg4", 0.538, 9500.0, False), ("F8_seg5", 0.409, 11000.0, True)])
def test_linear_model_clears_the_default_zone(name, mach, alt, gd):
    ac = load_aircraft("lca-like", ROOT / "configs" / "aircraft")
    loop = broken_loop(ac, ac.model_at(mach, alt, gd), gd, mach=mach, alt_ft=alt)
    m = loop_margins(loop)
    assert m.zone.passed and m.zone.min_metric > 1.0
    # the same loop with its gain raised to leave only 3 dB of upper margin enters it
    k = 10 ** ((m.gm_db - 3.0) / 20)
    worse = model_margins(lambda f: k * loop.freqresp(f), f_max_hz=0.999 * 0.5 / ac.dt)
    assert worse.gm_db == pytest.approx(3.0, abs=1e-6)
    assert not worse.zone.passed


def _points():
    camp = tomllib.loads((ROOT / "configs" / "campaign" / "default.toml").read_text())
    return [(s["name"], s["mach"], s["alt_ft"], s["gear_down"]) for s in camp["segment"]]


@pytest.mark.parametrize("name,mach,alt,gd", _points())
def test_gain_flip_changes_closed_loop_stability(name, mach, alt, gd):
    """Scaling the loop gain across each predicted margin flips the stability of the
    discrete closed loop (pole magnitudes): an independent check of gm_db and gm_lower_db."""
    ac = load_aircraft("lca-like", ROOT / "configs" / "aircraft")
    loop = broken_loop(ac, ac.model_at(mach, alt, gd), gd, mach=mach, alt_ft=alt)
    m = loop_margins(loop)
    assert loop.spectral_radius(1.0) < 1.0 and m.closed_loop_stable is True
    up = lambda db: loop.spectral_radius(10 ** (db / 20))  # noqa: E731
    assert up(m.gm_db - 0.2) < 1.0 < up(m.gm_db + 0.2)
    assert up(m.gm_lower_db + 0.2) < 1.0 < up(m.gm_lower_db - 0.2)
    assert m.gm_lower_db < 0 < m.gm_db


def test_table3_linear_match():
    """The design table reproduces the paper's Table 3 linear-model margins."""
    import csv
    ac = load_aircraft("lca-like", ROOT / "configs" / "aircraft")
    rows = {r["segment"]: r for r in csv.DictReader(open(ROOT / "tests" / "data" / "paper_tables.csv"))}
    for name, mach, alt, gd in _points():
        m = loop_margins(broken_loop(ac, ac.model_at(mach, alt, gd), gd, mach=mach, alt_ft=alt))
        assert m.gm_db == pytest.approx(-float(rows[name]["t3_gm_linear_db"]), abs=1.5), name
        assert m.pm_deg == pytest.approx(float(rows[name]["t3_pm_linear_deg"]), abs=3.0), name
        assert 2.0 < m.wpc_hz < 4.0, name  # the ~3 Hz phase crossover of the paper
