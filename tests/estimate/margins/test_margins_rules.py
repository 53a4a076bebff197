"""The margin rules of pipeline.estimate.margins.classical: classification by gain, several gain crossovers,
crossovers at the ends of the band, nominal closed-loop stability."""
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate.margins.classical import (NO_UPPER_CROSSOVER, ExclusionZone, frd_margins, loop_margins,
                                       model_margins)
from pipeline.estimate.status import Issue, Status
from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.aircraft import TransferFunction
from pipeline.model.loop import BrokenLoop, broken_loop, real_polyval

# scipy's tf2ss warns about the all-zero numerator of a switched-off (0) Nz path: harmless here
pytestmark = pytest.mark.filterwarnings("ignore:Badly conditioned filter coefficients")

ROOT = Path(__file__).resolve().parents[3]
AC = load_aircraft("lca-like", ROOT / "configs" / "aircraft")


def _s_domain(num, den):
    """beta(f) of a rational function of s = j 2 pi f."""
    return lambda f: np.polyval(num, 2j * np.pi * np.asarray(f)) / np.polyval(den, 2j * np.pi * np.asarray(f))


def _codes(m):
    return [i.code for i in m.issues]


# ------------------------------------------------------------------ 1. gain margins without a gain crossover


@pytest.mark.parametrize("num,den,gm_db", [
    ([1], [1, 2, 3, 4], 20 * math.log10(2.0)),  # python-control's tsys: |beta| = 1/2 at w = sqrt(3)
    ([0.8], [1, 3, 3, 1], 20 * math.log10(10.0)),  # 0.8 / (s + 1)^3: |beta| = 0.8 / 8
    (0.01 * np.polymul([-1, 10], [1]), np.polymul([1, 2], [1, 1]), 20 * math.log10(300.0)),  # 0.01 (10 - s) / ...
])
def test_gain_margin_without_gain_crossover(num, den, gm_db):
    m = model_margins(_s_domain(num, den), f_min_hz=1e-3, f_max_hz=100.0, zone=None)
    assert m.gm_db == pytest.approx(gm_db, abs=1e-9)
    assert math.isnan(m.pm_deg) and math.isnan(m.gm_lower_db)
    assert _codes(m) == [Status.NO_GAIN_CROSSOVER]


def test_no_phase_crossover_inside_the_unit_circle():
    """A lower crossover alone (type 3 system): gm_db NaN with ``no phase crossover``, gm_lower_db kept."""
    num, den = np.polymul([1, 0.1], [1, 0.1]), [1, 1, 0, 0, 0]
    m = model_margins(_s_domain(num, den), f_min_hz=1e-4, f_max_hz=100.0, zone=None)
    assert math.isnan(m.gm_db)
    assert m.gm_lower_db == pytest.approx(20 * math.log10(0.0625), abs=0.01)
    assert Issue(Status.NO_PHASE_CROSSOVER, NO_UPPER_CROSSOVER) in m.issues


# ------------------------------------------------------------------ 2. several gain crossovers

#: python-control's tsys with three gain crossovers: PM 97.59, -157.78, 134.74 deg at 0.085, 0.937, 1.092 rad/s
TSYS4_NUM = 8.75 * np.array([4, 0.4, 1])
TSYS4_DEN = np.polymul(np.polymul([100, 1], [1, 0.22, 1]), [1 / 100, 0.008, 1])


def test_phase_margin_is_the_smallest_in_magnitude():
    m = model_margins(_s_domain(TSYS4_NUM, TSYS4_DEN), f_min_hz=1e-4, f_max_hz=10.0, zone=None)
    assert sum(c.kind == "gain" for c in m.crossings) == 3
    pms = sorted(180 - (180 - (180 + c.phase_deg)) % 360 for c in m.crossings if c.kind == "gain")
    assert pms == pytest.approx([-157.7844, 97.5941, 134.7359], abs=1.5e-2)  # python-control's table and atol
    assert m.pm_deg == pytest.approx(97.5941, abs=1e-3)
    assert 2 * math.pi * m.wgc_hz == pytest.approx(0.0850, abs=1e-3)


def test_measured_curve_uses_the_same_rules():
    f = np.geomspace(1e-3, 5.0, 3000)
    m = frd_margins(f, _s_domain(TSYS4_NUM, TSYS4_DEN)(f), zone=None)
    assert m.pm_deg == pytest.approx(97.5941, abs=0.05)
    assert m.gm_db == pytest.approx(20 * math.log10(2.2716), abs=0.01)
    assert m.status == "ok"  # 3 gain crossovers is not noisy (more than 3 is)
    m = frd_margins(f, _s_domain([1], [1, 2, 3, 4])(f), zone=None)
    assert m.gm_db == pytest.approx(20 * math.log10(2.0), abs=1e-3)
    assert _codes(m) == [Status.NO_GAIN_CROSSOVER]


# ------------------------------------------------------------------ 3. crossovers at the ends


def test_unstable_real_pole_has_its_lower_margin_at_zero_frequency():
    """beta = K / (s - a), K > a: the closed loop s - a + K k is stable for k > a / K."""
    K, a = 5.0, 2.0
    beta = _s_domain([K], [1, -a])
    m = model_margins(beta, f_min_hz=0.005, f_max_hz=100.0, zone=None, ends=((0.0, -K / a),))
    assert m.wpc_lower_hz == 0.0
    assert m.gm_lower_db == pytest.approx(20 * math.log10(a / K), abs=1e-12)
    # without the exact end the grid never sees it: the phase only tends to -180 deg as f -> 0
    assert math.isnan(model_margins(beta, f_min_hz=0.005, f_max_hz=100.0, zone=None).gm_lower_db)


def _proportional(kq: float, kn: float, sp=None) -> BrokenLoop:
    """The design aircraft's exact sampled-data plant with static (proportional) q and Nz feedback."""
    base = broken_loop(AC, sp or AC.model_at(0.5, 10000.0, False), False, mach=0.5, alt_ft=10000.0)
    return BrokenLoop(base.plant, TransferFunction((kq,), (1.0,), "z"), TransferFunction((kn,), (1.0,), "z"), base.dt)


def test_broken_loop_ends_are_exact_and_bound_the_margins():
    loop = _proportional(0.2, 0.0)
    nyq = 0.5 / loop.dt
    m = loop_margins(loop, zone=None)
    b0, bn = loop.real_response(1.0), loop.real_response(-1.0)
    assert b0 < -1 and -1 < bn < 0  # both on the negative real axis
    ends = [c for c in m.crossings if c.f_hz in (0.0, nyq)]
    assert [(c.f_hz, c.gain_db) for c in ends] == [(0.0, 20 * math.log10(-b0)), (nyq, 20 * math.log10(-bn))]
    assert all(c.phase_deg % 360 == 180.0 for c in ends)
    assert m.wpc_lower_hz == 0.0 and m.gm_lower_db == -20 * math.log10(-b0)
    # truth from the closed-loop poles of the discrete loop
    r = lambda db: loop.spectral_radius(10 ** (db / 20))  # noqa: E731
    assert r(m.gm_lower_db + 1e-3) < 1.0 < r(m.gm_lower_db - 1e-3)
    assert r(m.gm_db - 1e-3) < 1.0 < r(m.gm_db + 1e-3)


def test_design_loop_ends_are_a_pole_and_a_zero():
    """The design controllers: an Nz integrator (pole at z = 1) and Tustin (z + 1)^2 filters (zero at Nyquist):
    no crossover at either end, whatever rounding would make of them."""
    loop = broken_loop(AC, AC.model_at(0.538, 9500.0, False), False, mach=0.538, alt_ft=9500.0)
    assert loop.real_response(1.0) is None and loop.real_response(-1.0) == 0.0
    m = loop_margins(loop)
    assert [c.kind for c in m.crossings] == ["phase", "gain", "phase"]


def test_real_polyval_rounding_rule():
    assert real_polyval([1.0, 2.0, 1.0], -1.0) == 0.0
    assert real_polyval([1.0, -1.6506418139033938, 0.6506418139033938], 1.0) == 0.0  # (z - 1)(z - 0.65...)
    assert real_polyval([1.0, 1.0 - 1e-9], -1.0) == pytest.approx(-1e-9, rel=1e-6)


# ------------------------------------------------------------------ 4. nominal closed-loop stability


def test_loop_margins_say_the_closed_loop_is_stable():
    m = loop_margins(broken_loop(AC, AC.model_at(0.538, 9500.0, False), False, mach=0.538, alt_ft=9500.0))
    assert m.closed_loop_stable is True and m.status == "ok"


def test_margins_of_an_unstable_closed_loop_are_not_margins():
    stable = _proportional(0.2, 0.0)
    m0 = loop_margins(stable, zone=None)
    k = 10 ** ((m0.gm_db + 1.0) / 20)  # 1 dB beyond the upper margin
    loop = _proportional(0.2 * k, 0.0)
    zone = ExclusionZone(gain_db=0.5, phase_deg=1.0)  # small: the curve stays outside it
    m = loop_margins(loop, zone=zone, subject="the fitted model's")
    assert m.closed_loop_stable is False
    assert m.zone.min_metric > 1.0 and m.zone.passed is False
    # the numbers stay, for diagnosis: the former upper crossover is now 1 dB above the critical point
    assert m.gm_lower_db == pytest.approx(-1.0, abs=1e-6) and m.wpc_lower_hz == pytest.approx(m0.wpc_hz)
    radius = loop.spectral_radius()
    assert radius > 1.0
    assert Issue(Status.CLOSED_LOOP_UNSTABLE,
                 f"the fitted model's closed loop has a pole at |z| = {radius:.4f}") in m.issues
    assert m.status.startswith("closed loop unstable: the fitted model's closed loop has a pole at |z| = 1.")


def test_a_response_alone_cannot_tell_stability():
    f = np.geomspace(0.01, 5, 400)
    assert frd_margins(f, _s_domain([2.0], [1, 3, 2, 0])(f), zone=None).closed_loop_stable is None
    assert model_margins(_s_domain([2.0], [1, 3, 2, 0]), f_max_hz=10.0, zone=None).closed_loop_stable is None


def test_clean_curve_with_four_genuine_crossings_is_not_noisy_but_chatter_is():
    from pipeline.estimate.margins.classical import frd_margins
    from pipeline.estimate.status import Status

    f = np.geomspace(0.1, 5.0, 200)
    gain_db = 8.0 * np.sin(2.2 * np.pi * np.log10(f / 0.1) / np.log10(50.0) * 2)  # four clean crossings
    beta = 10 ** (gain_db / 20) * np.exp(1j * np.radians(-90.0 - 40.0 * np.log10(f / 0.1)))
    m = frd_margins(f, beta)
    assert sum(c.kind == "gain" for c in m.crossings) == 4
    assert Status.NOISY not in [i.code for i in m.issues]
    # the same curve with noise chattering about 0 dB at one crossing: noisy, though only 6 crossings
    i = int(np.argmin(np.abs(gain_db[20:60]))) + 20
    g2 = gain_db.copy()
    g2[i - 1:i + 2] = np.sign(gain_db[i - 2]) * np.array([-0.3, 0.3, -0.3])
    m2 = frd_margins(f, 10 ** (g2 / 20) * np.exp(1j * np.angle(beta)))
    assert sum(c.kind == "gain" for c in m2.crossings) <= 6
    assert Status.NOISY in [x.code for x in m2.issues] and "within 1 dB / 5 deg of the crossing level" in m2.status
    # and a curve crossing far too often is noisy whatever its excursions
    g3 = 8.0 * np.sin(2 * np.pi * 6 * np.log10(f / 0.1) / np.log10(50.0))
    assert "noisy: 11 gain and 0 phase crossings" in frd_margins(f, 10 ** (g3 / 20) * np.exp(1j * np.angle(beta))).status
