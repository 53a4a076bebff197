"""pipeline.estimate.margins.lti.stability_margins against python-control's own margin tests, and against closed-loop poles.

The table below is copied from python-control 0.10.2, ``control/tests/margin_test.py``
(installed with the venv at ``.venv/lib/python3.11/site-packages/control/tests/margin_test.py``):
the fixtures ``tsys`` and ``tsys_zmoresystems`` and the parametrisations of
``test_zmore_margin``, ``test_zmore_stability_margins``, ``test_stability_margins_discrete``,
``test_phase_crossover_frequencies``, ``test_frd``, ``test_frd_indexing`` and ``test_mag_phase_omega``,
each with its own tolerance.  ``test_table_is_that_of_the_installed_python_control`` checks the copy
against the installed module where it can be read.  Not copied: the stability margin ``sm`` /
``wms`` columns (not computed here), the (mag, phase, omega) input form and the disk margins.

Mapping (our Margins -> python-control's numbers):

* python-control's single ``gm`` is ``10**(gm_db/20)`` or ``10**(gm_lower_db/20)``, whichever is
  nearer 0 dB (it keeps the smallest |log GM|), ``wpc`` the matching ``2*pi*wpc_hz`` / ``2*pi*wpc_lower_hz``;
* rad/s = 2*pi*Hz; python-control's ``inf`` margin is NaN here and the issues name the missing
  crossover (``no phase crossover`` for gm, ``no gain crossover`` for pm);
* its per-crossing lists: GM_i = 10**(-gain_db/20) at each phase crossover, PM_i = 180 + phase
  wrapped at each gain crossover.

Cases that differ by design (python-control reports a margin of an unstable closed loop as is, here it
gets ``closed loop unstable``) are ``DESIGN_DIFFERENCES``, each with its closed-loop-pole evidence.
"""
import math

import control as ct
import numpy as np
import pytest
from numpy import inf, nan
from numpy.testing import assert_allclose

from pipeline.estimate.margins.lti import stability_margins
from pipeline.estimate.margins.classical import ExclusionZone
from pipeline.estimate.status import Status

s = ct.tf("s")
TWO_PI = 2 * math.pi

# ------------------------------------------------------------------ the copied table (python-control 0.10.2)

#: fixture ``tsys``: name -> (system, (gm, pm, sm, wpc, wgc, wms), returnall lists)
TSYS = {
    "tf_no_crossings": (ct.tf([1, 2], [1, 2, 3]), (inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    "tf_no_gain_crossover": (ct.tf([1], [1, 2, 3, 4]), (2., inf, 0.4170, 1.7321, nan, 1.6620),
                             ([2.], [], [1.2500, 0.4170], [1.7321], [], [0.1690, 1.6620])),
    "ss_unstable": (ct.ss([[1., 4.], [3., 2.]], [[1.], [-4.]], [[1., 0.]], [[0.]]),
                    (inf, 147.0743, inf, nan, 2.5483, nan), ([], [147.0743], [], [], [2.5483], [])),
    "tf_three_gain_crossovers": ((8.75 * (4 * s**2 + 0.4 * s + 1)) / ((100 * s + 1) * (s**2 + 0.22 * s + 1))
                                 / (s**2 / 10.**2 + 2 * 0.04 * s / 10. + 1),
                                 (2.2716, 97.5941, 0.5591, 10.0053, 0.0850, 9.9918),
                                 ([2.2716], [97.5941, -157.7844, 134.7359], [1.0381, 0.5591],
                                  [10.0053], [0.0850, 0.9373, 1.0919], [0.4064, 9.9918])),
    "first_order": (1 / (1 + s), (inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    "lead": (3 * (10 + s) / (2 + s), (inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    "nonminimum_phase": (0.01 * (10 - s) / (2 + s) / (1 + s), (300.0, inf, 0.9917, 5.6569, nan, 2.3171),
                         ([300.0], [], [0.9917], [5.6569], [], 2.3171)),
}

#: fixture ``tsys_zmoresystems`` (Bavafi-Toosi, "A note on the gain and phase margin concepts", 2015)
_E21 = 0.002 * (s + 0.02) * (s + 0.05) * (s + 5) * (s + 10) / (
    (s - 0.0005) * (s + 0.0001) * (s + 0.01) * (s + 0.2) * (s + 1) * (s + 100)**2)
ZMORE_SYSTEMS = {
    "typem1": s / (s + 1), "type0": 1 / (s + 1)**3, "type1": (s + 0.1) / s / (s + 1),
    "type2": (s + 0.1) / s**2 / (s + 1), "type3": (s + 0.1) * (s + 0.1) / s**3 / (s + 1), "example21": _E21,
}

#: ``test_zmore_margin``: (sysname, K, atol, margin() = (gm, pm, wpc, wgc))
ZMORE = [
    ("typem1", 2.0, 1.5e-3, (inf, -120.0007, nan, 0.5774)),
    ("type0", 0.8, 1.5e-3, (10.0014, inf, 1.7322, nan)),
    ("type0", 2.0, 1e-2, (4.000, 67.6058, 1.7322, 0.7663)),
    ("type1", 1.0, 1e-4, (inf, 144.9032, nan, 0.3162)),
    ("type2", 1.0, 1e-4, (inf, 44.4594, nan, 0.7907)),
    ("type3", 1.0, 1.5e-3, (0.0626, 37.1748, 0.1119, 0.7951)),
    ("example21", 1.0, 1e-2, (0.0100, -14.5640, 0, 0.0022)),
    ("example21", 1000.0, 1e-2, (0.1793, 22.5215, 0.0243, 0.0630)),
    ("example21", 5000.0, 1.5e-3, (4.5596, 21.2101, 0.4385, 0.1868)),
]

#: ``test_zmore_stability_margins``: example21, K = 1, rtol = atol = 1e-3, (GM list, PM list, wpc list, wgc list)
ZMORE_ALL = ([0.01, 179.2931, 2.2798e+4, 1.5946e+07, 7.2477e+08], [-14.5640],
             [0, 0.0243, 0.4385, 6.8640, 84.9323], [0.0022])

#: ``test_stability_margins_discrete``: (num, den, dt, (gm, pm, sm, wpc, wgc, wms), rtol); TF(num, den).sample(dt)
DISCRETE = [
    ([2], [1, 3, 2, 0], 1e-2, (2.955761, 32.398492, 0.429535, 1.403725, 0.749367, 0.923898), 1e-5),
    ([2], [1, 3, 3, 1], .1, (3.4927, 65.4212, 0.5763, 1.6283, 0.76625, 1.2019), 1e-4),
    ([1.1 * 4 * np.pi**2], [1, 2 * 0.2 * 2 * np.pi, 4 * np.pi**2], .05,
     (2.3842, 18.161, 0.26953, 11.712, 8.7478, 9.1504), 1e-4),
    ([5e4], [1., 101., 10101., 10100., 10000.], 1e-3,
     (18.8766, 26.3564, 0.406841, 9.76358, 2.32933, 2.55986), 1e-5),
]

#: ``test_phase_crossover_frequencies``: TF args, real-axis crossings (rad/s) and the real value there (atol 1.5e-3)
REAL_AXIS = [
    (([1], [1, 2, 3, 4]), [1.7325, 0.], [-0.5, 0.25]),
    (([1], [1, 1]), [0.], [1.]),
    (([2], [1, 3, 3, 1]), [1.732, 0.], [-0.25, 2.]),
    ((np.array([3, 11, 3]) * 1e-4, [1., -2.7145, 2.4562, -0.7408], .1), [1.6235, 0.], [-0.28598, 1.88889]),
    (([200.0], [1.0, 21.0, 20.0, 0.0]), [4.47213595, 0], [-0.47619048, inf]),
]

#: ``test_frd``: a measured open loop (f in rad/s despite the name, gain dB, phase deg), times C G; pm 44.55 (atol .01)
FRD_W = np.array([0.005, 0.010, 0.020, 0.030, 0.040, 0.050, 0.060, 0.070, 0.080, 0.090, 0.100, 0.200, 0.300,
                  0.400, 0.500, 0.750, 1.000, 1.250, 1.500, 1.750, 2.000, 2.250, 2.500, 2.750, 3.000, 3.250,
                  3.500, 3.750, 4.000, 4.250, 4.500, 4.750, 5.000, 6.000, 7.000, 8.000, 9.000, 10.000])
FRD_GAIN_DB = np.array([0.0] * 11 + [0.1, 0.2, 0.3, 0.5, 0.5, -0.4, -2.3, -4.8, -7.3, -9.6, -11.7, -13.6, -15.3,
                                    -16.9, -18.3, -19.6, -20.8, -22.0, -23.1, -24.1, -25.0, -25.9, -29.1,
                                    -31.9, -34.2, -36.2, -38.1])
FRD_PHASE_DEG = np.array([0, -1, -2, -3, -4, -5, -6, -7, -8, -9, -10, -19, -29, -40, -51, -81, -114, -144, -168,
                          -187, -202, -214, -224, -233, -240, -247, -253, -259, -264, -269, -273, -277, -280,
                          -292, -301, -307, -313, -317])

#: Different by design: the nominal closed loop feedback(sys, 1) is unstable.  The numbers still agree with
#: python-control; the issues say ``closed loop unstable``.  Evidence: the unstable closed-loop poles.
DESIGN_DIFFERENCES = {
    # A - B C = [[0, 4], [7, 2]]: eigenvalues 1 +- sqrt(29) = 6.385, -4.385
    "ss_unstable": [1 + math.sqrt(29), 1 - math.sqrt(29)],
    # den + num of example21 (K = 1): a pair at 2.793e-4 +- 2.186e-3j in the right half plane
    "example21 K=1": [2.793e-4 + 2.186e-3j, 2.793e-4 - 2.186e-3j],
}


# ------------------------------------------------------------------ the mapping


def _wrap180(x):
    return 180.0 - (180.0 - x) % 360.0


def ct_view(m):
    """(gm, pm, wpc, wgc) as python-control's margin() reports them (inf: none)."""
    cands = [(g, w) for g, w in ((m.gm_db, m.wpc_hz), (m.gm_lower_db, m.wpc_lower_hz)) if math.isfinite(g)]
    if cands:
        g, w = min(cands, key=lambda c: abs(c[0]))
        gm, wpc = 10 ** (g / 20), TWO_PI * w
    else:
        gm, wpc = inf, nan
    pm, wgc = (inf, nan) if math.isnan(m.pm_deg) else (m.pm_deg, TWO_PI * m.wgc_hz)
    return gm, pm, wpc, wgc


def ct_view_all(m):
    """(GM list, PM list, wpc list, wgc list) of every crossing, python-control's returnall order."""
    ph = [c for c in m.crossings if c.kind == "phase"]
    gc = [c for c in m.crossings if c.kind == "gain"]
    return ([10 ** (-c.gain_db / 20) for c in ph], [_wrap180(180 + c.phase_deg) for c in gc],
            [TWO_PI * c.f_hz for c in ph], [TWO_PI * c.f_hz for c in gc])


def assert_matches(m, ref, atol, rtol=0.0, unstable=False):
    gm, pm, wpc, wgc = ref
    assert_allclose(ct_view(m), (gm, pm, wpc, wgc), atol=atol, rtol=rtol)
    codes = {i.code for i in m.issues}
    if gm == inf:  # no phase crossover of either kind
        assert Status.NO_PHASE_CROSSOVER in codes and math.isnan(m.gm_db) and math.isnan(m.gm_lower_db)
    elif gm > 1:  # python-control's margin is our upper one
        assert Status.NO_PHASE_CROSSOVER not in codes
    assert (Status.NO_GAIN_CROSSOVER in codes) == (pm == inf)
    assert (Status.CLOSED_LOOP_UNSTABLE in codes) == unstable
    assert m.closed_loop_stable is (not unstable)


# ------------------------------------------------------------------ python-control's table


@pytest.mark.parametrize("name", TSYS)
def test_tsys(name):
    sys, (gm, pm, _sm, wpc, wgc, _wms), (GM, PM, _SM, WPC, WGC, _WMS) = TSYS[name]
    m = stability_margins(sys)
    assert_matches(m, (gm, pm, wpc, wgc), atol=1.5e-3, unstable=name in DESIGN_DIFFERENCES)  # margin()'s atol
    out = ct_view_all(m)
    for a, d in zip(out, (GM, PM, WPC, WGC)):
        assert_allclose(a, d, atol=1.5e-2)  # test_stability_margins's atol


@pytest.mark.slow  # ~0.5 s each: the FRD spline refinement
@pytest.mark.parametrize("name", TSYS)
def test_tsys_as_frd(name):
    """test_stability_margins_omega: the same systems as FRDs on logspace(-2, 2, 2000), atol 1.5e-3."""
    sys, (gm, pm, _sm, wpc, wgc, _wms), _ = TSYS[name]
    m = stability_margins(ct.frd(sys, np.logspace(-2, 2, 2000)))
    assert_allclose(ct_view(m), (gm, pm, wpc, wgc), atol=1.5e-3)
    assert m.closed_loop_stable is None  # a response alone cannot tell
    assert not any(i.code is Status.CLOSED_LOOP_UNSTABLE for i in m.issues)


@pytest.mark.parametrize("sysname,K,atol,result", ZMORE, ids=[f"{n}-K{k:g}" for n, k, _, _ in ZMORE])
def test_zmore(sysname, K, atol, result):
    m = stability_margins(ZMORE_SYSTEMS[sysname] * K)
    assert_matches(m, result, atol=atol, unstable=f"{sysname} K={K:g}" in DESIGN_DIFFERENCES)


def test_zmore_returnall_example21():
    GM, PM, WPC, WGC = ct_view_all(stability_margins(ZMORE_SYSTEMS["example21"]))
    for a, d in zip((GM, PM, WPC, WGC), ZMORE_ALL):
        assert_allclose(a, d, rtol=1e-3, atol=1e-3)


@pytest.mark.parametrize("num,den,dt,ref,rtol", DISCRETE, ids=[f"dt{c[2]:g}-n{len(c[1])}" for c in DISCRETE])
def test_discrete(num, den, dt, ref, rtol):
    gm, pm, _sm, wpc, wgc, _wms = ref
    m = stability_margins(ct.tf(num, den).sample(dt))
    assert_matches(m, (gm, pm, wpc, wgc), atol=0.0, rtol=rtol)


@pytest.mark.parametrize("args,omega,gains", REAL_AXIS, ids=range(len(REAL_AXIS)))
def test_phase_crossovers_are_the_negative_real_axis_crossings(args, omega, gains):
    """python-control's real-axis crossings: the negative finite ones are exactly our phase crossovers."""
    m = stability_margins(ct.tf(*args))
    ph = [c for c in m.crossings if c.kind == "phase"]
    want = sorted((w, g) for w, g in zip(omega, gains) if g < 0 and math.isfinite(g))
    assert len(ph) == len(want)
    for c, (w, g) in zip(ph, want):
        assert TWO_PI * c.f_hz == pytest.approx(w, abs=1.5e-3)
        assert -10 ** (c.gain_db / 20) == pytest.approx(g, abs=1.5e-3)


def test_frd():
    resp = 10 ** (FRD_GAIN_DB / 20) * np.exp(1j * np.radians(FRD_PHASE_DEG))
    fresp = ct.frd(resp, FRD_W * 2 * np.pi, smooth=True)
    m = stability_margins(fresp * (1 + 1.9 * s) * (1 / s**2))
    assert m.pm_deg == pytest.approx(44.55, abs=0.01)
    assert m.closed_loop_stable is None


def test_frd_indexing():
    """Crossings between the first two and the last two points of an FRD (python-control gh-407)."""
    w = np.linspace(.99, 2.01, 11)
    m = stability_margins(ct.frd(0.6 * np.exp(1j * np.pi / 180 * -180 * (2 * w - 1)), w))
    GM, _, WPC, _ = ct_view_all(m)
    assert_allclose(GM, [1 / 0.6, 1 / 0.6], atol=0.01)
    assert_allclose(WPC, [1., 2.], atol=0.01)
    m = stability_margins(ct.frd((-(2 * w - 3)**4 + 2) * np.exp(-1j * np.pi / 2), w))
    _, PM, _, WGC = ct_view_all(m)
    assert_allclose(PM, [90., 90.], atol=0.01)
    assert_allclose(WGC, [1., 2.], atol=0.01)


def test_mag_phase_omega_system_agrees_with_python_control():
    sys = ct.tf(15, [1, 6, 11, 6])
    gm, pm, _sm, wpc, wgc, _ = ct.stability_margins(sys)
    assert_allclose(ct_view(stability_margins(sys)), (gm, pm, wpc, wgc), atol=1.5e-3)


@pytest.mark.parametrize("name", DESIGN_DIFFERENCES)
def test_design_differences_have_unstable_closed_loops(name):
    """The evidence: the closed-loop poles, computed independently of pipeline.estimate.margins.lti."""
    if name == "ss_unstable":
        sys = TSYS[name][0]
        poles = np.linalg.eigvals(sys.A - sys.B @ sys.C)
    else:
        sys = ZMORE_SYSTEMS["example21"]
        poles = np.roots(np.polyadd(sys.den[0][0], sys.num[0][0]))
    assert max(poles.real) > 0
    for p in DESIGN_DIFFERENCES[name]:
        assert np.min(np.abs(poles - p)) < 1e-3 * max(1.0, abs(p)) + 1e-6
    m = stability_margins(sys, zone=ExclusionZone())
    assert m.closed_loop_stable is False and not m.zone.passed
    assert any(i.code is Status.CLOSED_LOOP_UNSTABLE for i in m.issues)


def test_example21_gain_margin_is_not_a_margin():
    """K = 1: +45 dB of 'upper margin' at 0.0243 rad/s, but the closed loop is unstable and raising the gain
    by 45 dB (K = 178) actually stabilises it (python-control's K = 1000 case is stable)."""
    m = stability_margins(ZMORE_SYSTEMS["example21"])
    # the table's 179.2931 at rtol 1e-3; python-control 0.10.2 itself now computes 179.4061, as here
    assert 10 ** (m.gm_db / 20) == pytest.approx(ZMORE_ALL[0][1], rel=1e-3)
    assert 10 ** (m.gm_db / 20) == pytest.approx(ct.stability_margins(ZMORE_SYSTEMS["example21"],
                                                                      returnall=True)[0][1], rel=1e-9)
    assert m.gm_lower_db == pytest.approx(-40.0, abs=1e-9) and m.wpc_lower_hz == 0.0
    assert m.status.startswith("closed loop unstable")
    assert stability_margins(ZMORE_SYSTEMS["example21"] * 1000).closed_loop_stable is True


def test_table_is_that_of_the_installed_python_control():
    """The copy above is the installed python-control's table (where its test module can be read)."""
    mt = pytest.importorskip("control.tests.margin_test")

    def marks(fn):
        return {m.args[0]: m.args[1] for m in getattr(fn, "pytestmark", []) if m.name == "parametrize"}

    zm = marks(mt.test_zmore_margin)["tsys_zmore"]
    np.testing.assert_equal([(d["sysname"], d["K"], d["atol"], d["result"]) for d in zm], ZMORE)
    res = marks(mt.test_zmore_stability_margins)["tsys_zmore"][0]["result"]
    np.testing.assert_equal([res[0], res[1], res[3], res[4]], ZMORE_ALL)
    disc = next(iter(marks(mt.test_stability_margins_discrete).values()))
    for theirs, ours in zip(disc, DISCRETE, strict=True):
        np.testing.assert_equal([theirs[0], theirs[1], theirs[2], tuple(theirs[3]), theirs[4]], list(ours))
    np.testing.assert_equal(next(iter(marks(mt.test_phase_crossover_frequencies).values())), REAL_AXIS)
    try:  # fixture params and bodies: pytest internals, read only where this pytest exposes them
        params = mt.tsys._fixture_function_marker.params
        zsys = mt.tsys_zmoresystems._get_wrapped_function()()
    except AttributeError:
        pytest.skip("this pytest does not expose fixture parameters")
    w = np.array([0.013, 0.31, 1.7, 9.0])
    for (fn, args, ref, refall), (sys, oref, orefall) in zip(params, TSYS.values(), strict=True):
        theirs = fn(*args) if fn else args
        assert_allclose(theirs(1j * w), sys(1j * w), rtol=1e-12)
        np.testing.assert_equal((ref, refall), (oref, orefall))
    for name, sys in ZMORE_SYSTEMS.items():
        assert_allclose(zsys[name](1j * w), sys(1j * w), rtol=1e-12)


# ------------------------------------------------------------------ unstable airframes: truth from closed-loop poles

DT = 1 / 80  # the FCS frame of the project's aircraft
_z = ct.tf([1, 0], [1], DT)
#: short period with one unstable real pole (-1 + sqrt(5)), a 10 Hz actuator and 20 ms of delay (Pade, order 4)
_PLANT = (ct.tf([(2 * math.pi * 10) ** 2], [1, 2 * 0.7 * 2 * math.pi * 10, (2 * math.pi * 10) ** 2])
          * ct.tf(*ct.pade(0.02, 4)) * 10 * (s + 1) / (s**2 + 2 * s - 4))
_PLANT_D = _PLANT.sample(DT, method="zoh")
AIRFRAMES = {
    # proportional: beta(0) = -1.5, the lower margin sits exactly at f = 0
    "continuous P": 0.6 * _PLANT,
    # proportional + integral: beta(0) infinite, the lower crossover at a finite frequency
    "continuous PI": (0.6 + 1.0 / s) * _PLANT,
    "discrete P": 0.6 * _PLANT_D,
    "discrete PI": (0.6 + 1.0 * DT * _z / (_z - 1)) * _PLANT_D,
    # an unstable pole at z = 1.2: the lower margin at z = 1 (f = 0), the upper one at z = -1 (Nyquist)
    "discrete ends": 1 / (_z - 1.2),
}


def _instability(sys, k: float) -> float:
    """> 0 when feedback(k sys, 1) has a pole outside the stability region (max Re s, or max |z| - 1)."""
    p = ct.feedback(k * sys, 1).poles()
    return float(max(p.real)) if ct.isctime(sys, strict=True) else float(max(abs(p)) - 1.0)


@pytest.mark.parametrize("name", AIRFRAMES)
def test_unstable_airframe_margins_are_where_closed_loop_poles_cross(name):
    sys = AIRFRAMES[name]
    m = stability_margins(sys)
    assert m.closed_loop_stable is True and m.status == "ok"
    assert _instability(sys, 1.0) < 0
    assert m.gm_lower_db < 0 < m.gm_db
    eps = 1e-3  # dB
    k = lambda db: 10 ** (db / 20)  # noqa: E731
    assert _instability(sys, k(m.gm_db - eps)) < 0 < _instability(sys, k(m.gm_db + eps))
    assert _instability(sys, k(m.gm_lower_db + eps)) < 0 < _instability(sys, k(m.gm_lower_db - eps))


def test_crossovers_at_the_ends_are_exact():
    m = stability_margins(AIRFRAMES["continuous P"])
    assert m.wpc_lower_hz == 0.0 and m.gm_lower_db == pytest.approx(-20 * math.log10(1.5), abs=1e-12)
    m = stability_margins(AIRFRAMES["discrete ends"])
    assert m.wpc_lower_hz == 0.0 and m.gm_lower_db == pytest.approx(20 * math.log10(0.2), abs=1e-12)
    assert m.wpc_hz == 0.5 / DT and m.gm_db == pytest.approx(20 * math.log10(2.2), abs=1e-12)
    ends = [c for c in m.crossings if c.f_hz in (0.0, 0.5 / DT)]
    assert [c.phase_deg % 360 for c in ends] == [180.0, 180.0]


@pytest.mark.slow
def test_exact_delay_through_an_frd_costs_exactly_its_phase():
    """An FRD carries a pure delay exactly: the gain crossover stays, the phase margin drops by 360 f tau."""
    w = np.logspace(-2, 2.5, 3000)
    sys = AIRFRAMES["continuous PI"]
    m0 = stability_margins(ct.frd(sys, w))
    tau = 0.01
    m1 = stability_margins(ct.frd(sys(1j * w) * np.exp(-1j * w * tau), w))
    assert m1.wgc_hz == pytest.approx(m0.wgc_hz, rel=1e-6)
    assert m1.pm_deg == pytest.approx(m0.pm_deg - 360 * m0.wgc_hz * tau, abs=1e-3)
    assert m0.closed_loop_stable is None and m1.closed_loop_stable is None


def test_state_space_and_transfer_function_agree():
    sys = AIRFRAMES["continuous PI"]
    a, b = stability_margins(sys), stability_margins(ct.ss(sys))
    for x, y in ((a.gm_db, b.gm_db), (a.gm_lower_db, b.gm_lower_db), (a.pm_deg, b.pm_deg)):
        assert y == pytest.approx(x, abs=1e-6)
    assert b.closed_loop_stable is True


def test_rejects_what_it_cannot_read():
    with pytest.raises(TypeError):
        stability_margins(np.array([1.0, 2.0]))
    with pytest.raises(ValueError):
        stability_margins(ct.tf([[[1]], [[1]]], [[[1, 1]], [[1, 2]]]))
