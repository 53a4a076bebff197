"""A test point's card (pipeline/plan/card.py): the Nz response the amplitude is capped by, the pulse-width rule,
a manoeuvre given in the points file used as given."""
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.aircraft_file import load_aircraft
from pipeline.plan.bound import HalfWidths, planned_window, point_model
from pipeline.plan.card import NzResponse, plan_card, pulse_grid, score
from pipeline.plan.noise import default_noise
from pipeline.plan.points import TestPoint
from pipeline.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
#: coarse widths: the rule is the same, the test faster
COARSE = Settings().model_copy(update={"plan": Settings().plan.model_copy(update={"pulse_step_s": 0.25})})


@pytest.fixture(scope="module")
def aircraft():
    return load_aircraft("lca-like", ROOT / "configs" / "aircraft")


def _card(aircraft, point, settings=COARSE, dnz=1.5):
    nz = default_noise(aircraft, mach=point.mach, alt_ft=point.alt_ft, gear_down=point.gear_down)
    return plan_card(aircraft, point, nz, settings, dnz_max_g=dnz, dnz_source="a test")


@pytest.mark.parametrize("cond", [(0.58, 14000.0, False), (0.373, 6000.0, True)])
def test_the_nz_response_is_the_simulators(aircraft, cond):
    """The design model's linear Nz at the sensor, by the closed loop from P1 on an FFT grid, is the simulator's
    noise-free response to the same stick (the exact sampled-data loop both)."""
    from pipeline.sim.closed_loop import simulate_closed_loop

    mach, alt, gear = cond
    pm = point_model(aircraft, mach=mach, alt_ft=alt, gear_down=gear)
    stick, p1 = planned_window(aircraft, 1.3, 0.7)
    sim = simulate_closed_loop(aircraft, aircraft.model_at(mach, alt, gear), gear_down=gear, stick=stick, mach=mach,
                               alt_ft=alt, turbulence=False, noise=False)
    got = NzResponse(pm, len(stick))(p1)
    assert np.allclose(sim["p1_deg"], p1, atol=1e-12)
    assert np.max(np.abs(got - sim["nz_true_g"])) < 1e-6 * np.max(np.abs(sim["nz_true_g"]))


def test_the_score_is_the_worst_margins_half_width_over_its_room():
    s = Settings()  # requirement 6 dB, -6 dB, 45 deg
    h = HalfWidths(1, 0.5, 0.4, 2.0)
    assert score(h, (10.0, -8.0, 65.0), s) == pytest.approx(max(0.5 / 4.0, 0.4 / 2.0, 2.0 / 20.0))
    assert score(h, (6.1, -8.0, 65.0), s) == pytest.approx(0.5 / 0.6)  # room floored at 10 % of the requirement
    assert score(HalfWidths(1, 0.5, math.nan, 2.0), (10.0, math.nan, 65.0), s) == pytest.approx(0.125)
    assert math.isnan(score(HalfWidths(1, math.nan, math.nan, math.nan), (math.nan,) * 3, s))


def test_the_widths_tried_are_the_detectors():
    g = pulse_grid(Settings())
    assert len(g) == 31 and g[0] == 0.5 and g[-1] == 2.0 and np.allclose(np.diff(g), 0.05)
    assert list(pulse_grid(COARSE)) == [0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]


def test_recommended_the_best_width_at_the_largest_amplitude_within_the_limit(aircraft):
    c = _card(aircraft, TestPoint(2, 0.58, 14000.0, False))
    assert [t.pulse_s for t in c.trials] == list(pulse_grid(COARSE))
    best = min(c.trials, key=lambda t: (t.score, t.pulse_s))
    assert c.pulse_width_s == best.pulse_s and c.amplitude == best.amplitude
    assert all(t.peak_dnz_g == pytest.approx(1.5, rel=1e-9) for t in c.trials)
    assert c.pulse_rule.startswith("recommended") and "Nz limit ±1.5 g of a test" in c.amplitude_rule
    assert [h.n for h in c.half] == [1, 2, 3] and c.half == best.half
    assert c.gm_db == pytest.approx(9.56, abs=0.01) and c.pm_deg == pytest.approx(64.27, abs=0.01)
    assert c.noise_label == "default" and not c.notes
    twice = _card(aircraft, TestPoint(2, 0.58, 14000.0, False), dnz=3.0)  # the response is linear: twice the stick
    for a, b in zip(c.trials, twice.trials):
        assert b.amplitude == pytest.approx(2 * a.amplitude) and b.half[0].pm_deg_half < a.half[0].pm_deg_half


def test_a_manoeuvre_given_in_the_points_file_is_flown_as_given(aircraft):
    c = _card(aircraft, TestPoint(3, 0.373, 6000.0, True, 1.0, 2.0))
    assert (c.pulse_width_s, c.amplitude) == (1.0, 2.0) and not c.trials
    assert c.pulse_rule == c.amplitude_rule == "given in the points file"
    assert c.peak_dnz_g > 1.5 and any("exceeds the limit 1.5 g" in n for n in c.notes)
    only_a = _card(aircraft, TestPoint(3, 0.373, 6000.0, True, None, 0.5))
    assert only_a.amplitude == 0.5 and len(only_a.trials) == 7 and only_a.pulse_rule.startswith("recommended")
    only_t = _card(aircraft, TestPoint(3, 0.373, 6000.0, True, 2.5, None))
    assert only_t.pulse_width_s == 2.5 and only_t.peak_dnz_g == pytest.approx(1.5)
    assert any("outside 0.5-2 s" in n for n in only_t.notes)


def test_a_point_outside_the_table_and_the_envelope_says_so(aircraft):
    c = _card(aircraft, TestPoint(2, 0.9, 45000.0, False, 1.0, None))
    assert any("outside the design table" in n for n in c.notes)
    assert any("outside the declared flight envelope" in n for n in c.notes)


def test_the_half_widths_are_method_ivs_intervals(aircraft):
    """The card's half-widths are those of the interval Method IV reports: its Student-t quantile (on
    interval_dof = 4 smooth_bins degrees of freedom, its noise weights being estimated) times the bound's sd;
    with normal ends (no reweighting: iterations = 0) the normal quantile, 1.96 sd."""
    from pipeline.estimate.margins.intervals import t_of, z_of
    from pipeline.estimate.methods.method_iv import interval_dof
    from pipeline.plan.bound import data_information, half_widths

    pt = TestPoint(2, 0.373, 6000.0, True, 1.2, 0.9)
    c = _card(aircraft, pt)
    assert interval_dof(COARSE.methods) == 4 * COARSE.methods.iv.smooth_bins
    pm = point_model(aircraft, mach=pt.mach, alt_ft=pt.alt_ft, gear_down=pt.gear_down)
    F = data_information(pm, default_noise(aircraft, mach=pt.mach, alt_ft=pt.alt_ft, gear_down=pt.gear_down), 1.2,
                         0.9)
    z = half_widths(pm, F)
    q = t_of(0.95, interval_dof(COARSE.methods)) / z_of(0.95)
    assert 1.07 < q < 1.09
    for a, b in zip(c.half, z):
        for k in ("gm_db_half", "gm_lower_db_half", "pm_deg_half"):
            assert getattr(a, k) == pytest.approx(q * getattr(b, k), rel=1e-6)
    iv = COARSE.methods.iv.model_copy(update={"iterations": 0})
    normal = COARSE.model_copy(update={"methods": COARSE.methods.model_copy(update={"iv": iv})})
    assert interval_dof(normal.methods) is None
    assert _card(aircraft, pt, normal).half[0].pm_deg_half == pytest.approx(z[0].pm_deg_half, rel=1e-6)
