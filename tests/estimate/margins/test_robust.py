"""Disk and delay margins against python-control and against the closed-loop poles of the exact loop."""
import dataclasses
import math
import warnings

import control as ct
import numpy as np
import pytest
from scipy.optimize import brentq

from pipeline.estimate.margins.classical import Crossing, loop_margins, model_margins, with_closed_loop
from pipeline.estimate.margins.robust import (delay_margin, disk_gain_phase, disk_margins, model_robust_margins,
                                      robust_margins)
from pipeline.estimate.status import Status
from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.loop import broken_loop

s = ct.tf("s")

#: (gear_down, mach, alt_ft) of three segments of configs/campaign/default.toml
POINTS = [(False, 0.546, 12000.0),  # F6_seg1
          (False, 0.637, 37000.0),  # F8_seg2
          (True, 0.447, 4000.0)]  # F7_seg4

CONTINUOUS = [
    25 / (s**3 + 10 * s**2 + 10 * s + 10),  # python-control's own disk-margin test (DM 0.46)
    2 / (s * (s + 1) * (s + 2)),  # type 1: worst case inside, |S - 1/2| -> 1/2 at f = 0
    4 * (s + 1) / ((s - 1) * (s + 2)),  # unstable open loop, stable closed loop (a lower gain margin)
    3 * (s + 10) / (s + 2),  # alpha > 2 with the worst case at f = 0: disk gain margin infinite
    2 * (s + 2) / ((s + 1) * (s**2 + 0.4 * s + 16)),  # lightly damped: a sharp peak, two gain crossovers
]


def _stable(G) -> bool:
    p = ct.feedback(G, 1).poles()
    return bool(np.all(np.abs(p) < 1)) if ct.isdtime(G, strict=True) else bool(np.all(p.real < 0))


def _value(G, x: complex) -> complex | None:
    """G at a real end of the axis (s = 0, z = +-1, s -> inf); None at a pole."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        v = complex(G(x))
    return v if np.isfinite(v) else None


def _pc_disk(G, omega):
    dm, dgm, dpm = ct.disk_margins(G, omega, skew=0.0)
    return float(dm), float(dgm), float(dpm)


def _check_against_pc(mine, pc):
    dm, dgm, dpm = pc
    assert mine.alpha == pytest.approx(dm, rel=1e-3)
    assert mine.alpha <= dm * (1 + 1e-9)  # the refined peak is at least as high as any grid point
    if math.isinf(dgm):
        assert math.isinf(mine.gm_db) and mine.gm_lower_db == -math.inf
    else:
        assert mine.gm_db == pytest.approx(dgm, rel=2e-3)
        assert mine.gm_lower_db == -mine.gm_db
    assert mine.pm_deg == pytest.approx(dpm, rel=2e-3)
    assert mine.status == "ok"


def test_disk_gain_phase_formulas():
    for a in (0.1, 0.5, 1.0, 1.9):
        gm, gml, pm = disk_gain_phase(a)
        gmin, gmax = (2 - a) / (2 + a), (2 + a) / (2 - a)
        assert gm == pytest.approx(20 * math.log10(gmax)) and gml == pytest.approx(20 * math.log10(gmin))
        # python-control's form of the phase margin: cos DPM = (1 + gmin gmax) / (gmin + gmax)
        assert pm == pytest.approx(math.degrees(math.acos((1 + gmin * gmax) / (gmin + gmax))))
    assert disk_gain_phase(2.0) == (math.inf, -math.inf, pytest.approx(90.0))
    gm, gml, pm = disk_gain_phase(4.0)
    assert (gm, gml) == (math.inf, -math.inf) and pm == pytest.approx(math.degrees(2 * math.atan(2.0)))


@pytest.mark.parametrize("G", CONTINUOUS)
def test_disk_matches_python_control_continuous(G):
    assert _stable(G)
    beta = lambda f: G(2j * np.pi * np.asarray(f))  # noqa: E731
    ends = ((0.0, _value(G, 0j)), (math.inf, _value(G, 1e12j)))
    mine = disk_margins(beta, f_min_hz=1e-4, f_max_hz=1e3, ends=ends, closed_loop_stable=True)
    omega = np.concatenate([[0.0], np.geomspace(1e-3, 1e3, 6001)])
    _check_against_pc(mine, _pc_disk(G, omega))


@pytest.mark.parametrize("G, dt", [(ct.c2d(2 / (s * (s + 1) * (s + 2)), 0.1), 0.1),
                                   (ct.c2d(4 * (s + 1) / ((s - 1) * (s + 2)), 0.05), 0.05),
                                   (ct.c2d(25 / (s**3 + 10 * s**2 + 10 * s + 10), 0.02)
                                    * ct.tf([1], [1, 0], 0.02), 0.02)])  # one frame of delay
def test_disk_matches_python_control_discrete(G, dt):
    assert _stable(G)
    nyq = 0.5 / dt
    beta = lambda f: G(np.exp(2j * np.pi * np.asarray(f) * dt))  # noqa: E731
    ends = ((0.0, _value(G, 1.0)), (nyq, _value(G, -1.0)))
    mine = disk_margins(beta, f_max_hz=0.999 * nyq, ends=ends, closed_loop_stable=True)
    omega = np.geomspace(1e-3, np.pi / dt, 6001)
    _check_against_pc(mine, _pc_disk(G, omega))


def test_unstable_closed_loop_has_no_disk_or_delay_margin():
    beta = lambda f: 20 / ((x := 2j * np.pi * np.asarray(f)) * (x + 1) * (x + 2))  # noqa: E731
    d = disk_margins(beta, f_max_hz=100.0, closed_loop_stable=False, detail="pole at s = 0.1")
    assert all(math.isnan(v) for v in (d.alpha, d.gm_db, d.gm_lower_db, d.pm_deg, d.f_hz))
    assert d.status == "closed loop unstable: pole at s = 0.1"
    dm = delay_margin([Crossing("gain", 1.0, 0.0, -200.0)], closed_loop_stable=False)
    assert math.isnan(dm.dm_ms) and dm.issues[0].code is Status.CLOSED_LOOP_UNSTABLE


def test_delay_margin_takes_every_crossover():
    cs = [Crossing("phase", 0.1, 10.0, -180.0),
          Crossing("gain", 0.5, 0.0, -120.0),  # PM 60 deg: 60 / (360 * 0.5) s = 333.3 ms
          Crossing("gain", 2.0, 0.0, -150.0),  # PM 30 deg at a higher frequency: 41.67 ms, the minimum
          Crossing("gain", 4.0, 0.0, -190.0 - 360.0)]  # PM -10 deg: a delay must lag 350 deg, 243 ms
    dm = delay_margin(cs, closed_loop_stable=True)
    assert dm.dm_ms == pytest.approx(1e3 * 30 / 720) and dm.f_hz == 2.0 and dm.lag_deg == pytest.approx(30.0)
    assert dm.status == "ok"
    dm = delay_margin(cs[3:], closed_loop_stable=None)
    assert dm.dm_ms == pytest.approx(1e3 * 350 / 1440) and dm.lag_deg == pytest.approx(350.0)
    assert delay_margin([Crossing("gain", 1.0, 0.0, -180.0)], closed_loop_stable=True).dm_ms == 0.0
    none = delay_margin(cs[:1], closed_loop_stable=True)
    assert none.dm_ms == math.inf and none.issues[0].code is Status.NO_GAIN_CROSSOVER


def test_delay_margin_of_a_continuous_loop_reaches_minus_one():
    G = CONTINUOUS[-1]  # two gain crossovers about the resonance
    beta = lambda f: G(2j * np.pi * np.asarray(f))  # noqa: E731
    m = with_closed_loop(model_margins(beta, f_min_hz=1e-3, f_max_hz=100.0, zone=None), _stable(G))
    assert sum(c.kind == "gain" for c in m.crossings) >= 2
    r = model_robust_margins(beta, m, f_max_hz=100.0, ends=((0.0, _value(G, 0j)),))
    f, tau = r.delay.f_hz, 1e-3 * r.delay.dm_ms
    assert abs(1 + complex(beta(np.array([f]))[0]) * np.exp(-2j * np.pi * f * tau)) < 1e-9
    # no smaller delay brings beta to -1 at any crossover
    for c in m.crossings:
        if c.kind == "gain":
            assert ((180 + c.phase_deg) % 360) / (360 * c.f_hz) >= tau * (1 - 1e-12)


@pytest.fixture(scope="module")
def aircraft():
    return load_aircraft("lca-like")


def _loop(ac, gd, mach, alt):
    return broken_loop(ac, ac.model_at(mach, alt, gd), gd, mach=mach, alt_ft=alt)


@pytest.mark.parametrize("gd, mach, alt", POINTS)
def test_disk_touches_the_critical_point(aircraft, gd, mach, alt):
    loop = _loop(aircraft, gd, mach, alt)
    m = loop_margins(loop, zone=None)
    d = robust_margins(loop, m).disk
    assert m.closed_loop_stable and d.status == "ok" and 0 < d.alpha < 2
    # never optimistic relative to the classical margins
    assert d.gm_db <= m.gm_db and d.gm_lower_db >= m.gm_lower_db and d.pm_deg <= m.pm_deg
    # the factor F = -1 / beta(f*) that makes 1 + F beta(f*) = 0 lies on the disk boundary ...
    b = complex(loop.freqresp(np.array([d.f_hz]))[0])
    F = -1 / b
    delta = (2 / d.alpha) * (F - 1) / (F + 1)
    assert abs(delta) == pytest.approx(1.0, abs=1e-9)
    # ... and the closed loop with that complex factor has a pole at z* = exp(j 2 pi f* T), on the circle:
    # closed_loop_matrix is affine in the loop gain, so A(F) = A(0) + F (A(1) - A(0))
    A0, A1 = loop.closed_loop_matrix(0.0), loop.closed_loop_matrix(1.0)

    def poles(f):
        return np.linalg.eigvals(A0 + f * (A1 - A0))

    lam = poles(F)
    assert np.min(np.abs(lam - np.exp(2j * np.pi * d.f_hz * loop.dt))) < 1e-8
    assert np.max(np.abs(lam)) == pytest.approx(1.0, abs=1e-8)
    # every factor strictly inside the disk keeps it stable; just outside, in the worst direction, it is not
    for th in np.linspace(0, 2 * np.pi, 12, endpoint=False):
        e = 0.98 * np.exp(1j * th) * d.alpha / 2
        assert np.max(np.abs(poles((1 + e) / (1 - e)))) < 1.0
    e = 1.02 * delta * d.alpha / 2
    assert np.max(np.abs(poles((1 + e) / (1 - e)))) > 1.0
    # the pure-gain ends of the disk
    for g_db in (d.gm_db, d.gm_lower_db):
        assert loop.spectral_radius(10 ** (0.99 * g_db / 20)) < 1.0


@pytest.mark.parametrize("gd, mach, alt", POINTS)
def test_delay_margin_is_the_stability_boundary(aircraft, gd, mach, alt):
    loop = _loop(aircraft, gd, mach, alt)
    dm = robust_margins(loop, loop_margins(loop, zone=None)).delay
    assert dm.status == "ok" and 0 < dm.dm_ms < math.inf
    sp = aircraft.model_at(mach, alt, gd)

    def rho(tau_s):
        ac2 = dataclasses.replace(aircraft, delay_s=aircraft.delay_s + tau_s)
        return broken_loop(ac2, sp, gd, mach=mach, alt_ft=alt).spectral_radius()

    tau = 1e-3 * dm.dm_ms
    assert rho(0.97 * tau) < 1.0 < rho(1.03 * tau)
    # the exact boundary of the sampled-data loop: e^{-j w tau} is exact to within the hold's aliasing
    exact = brentq(lambda t: rho(t) - 1.0, 0.97 * tau, 1.03 * tau, xtol=1e-7)
    assert tau == pytest.approx(exact, rel=1e-3)
