"""The closed-form plant (pipeline.model.modal) against the state-space path it replaces in the fits."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.aircraft import ShortPeriod, TransferFunction
from pipeline.model.loop import LoopFactory, broken_loop
from pipeline.model.modal import ModalPlant

ROOT = Path(__file__).resolve().parents[2]
AIRCRAFT = [ROOT / "configs" / "aircraft" / "lca-like.toml", ROOT / "benchmarks" / "aircraft" / "alt-60hz.toml"]


@pytest.mark.parametrize("path", AIRCRAFT, ids=["lca-like (whole-frame + fractional delay)", "alt-60hz"])
def test_closed_form_equals_the_state_space_path_over_the_bounds(path):
    ac = load_aircraft(path)
    mp = ModalPlant(ac)
    assert mp.closed_form
    rng = np.random.default_rng(3)
    f = np.linspace(0.02, 0.499 * ac.sample_rate_hz, 257)
    for gear, mach, alt in ((False, 0.5, 12000), (True, 0.35, 4000), (False, 0.8, 30000)):
        x0 = ac.model_at(mach, alt, gear)
        lo, hi = ac.bounds.around(x0)
        X = lo + (hi - lo) * rng.random((40, 7))
        Hq, Hn = mp(X, f)
        for i, x in enumerate(X):
            q, n = mp._state_space(x, f)
            assert np.max(np.abs(Hq[i] - q) / np.abs(q)) < 1e-8
            assert np.max(np.abs(Hn[i] - n) / np.abs(n)) < 1e-8
        q1, n1 = mp(X[0], f)  # one vector: 1-D arrays, the same numbers as in the stack
        assert q1.shape == f.shape and np.array_equal(q1, Hq[0]) and np.array_equal(n1, Hn[0])


def test_repeated_poles_take_the_state_space_path():
    ac = load_aircraft(AIRCRAFT[0])
    mp = ModalPlant(ac)
    f = np.linspace(0.1, 30, 50)
    # a critically damped airframe (a^2 = 4b): a double pole, where partial fractions fail
    x = ac.model_at(0.5, 12000, False).as_vector()
    x[3] = x[2] ** 2 / 4.0
    q, n = mp(x, f)
    q0, n0 = mp._state_space(x, f)
    assert np.allclose(q, q0, rtol=1e-10) and np.allclose(n, n0, rtol=1e-10)
    # an actuator with a double pole: the closed form is not used at all
    wn = 60.0
    act = TransferFunction((wn * wn,), (1.0, 2 * wn, wn * wn), "s")
    mp2 = ModalPlant(dataclasses.replace(ac, actuator=act))
    assert not mp2.closed_form
    x = ac.model_at(0.5, 12000, False).as_vector()
    assert np.allclose(mp2(x, f)[0], mp2._state_space(x, f)[0], rtol=1e-12)


def test_a_vector_without_an_alpha_q_realisation_is_refused_as_by_the_state_space_path():
    ac = load_aircraft(AIRCRAFT[0])
    sp = ac.model_at(0.5, 12000, False)
    # M_a = Z_a M_q - b = 0
    Mq = -(sp.z_h2 + sp.z_h3)
    bad = dataclasses.replace(sp, b=(-sp.a - Mq) * Mq)
    with pytest.raises(ValueError, match="no physical"):
        ModalPlant(ac)(bad.as_vector(), np.array([1.0]))
    with pytest.raises(ValueError, match="no physical"):
        broken_loop(ac, bad, False, mach=0.5, alt_ft=12000)


def test_the_loop_at_one_frequency_equals_the_loop_on_a_grid():
    """BrokenLoop's scalar path (the root finders') and its vector path, and a factory's loops and broken_loop."""
    ac = load_aircraft(AIRCRAFT[1])
    for gear in (False, True):
        sp = ac.model_at(0.5, 12000, gear)
        loop = broken_loop(ac, sp, gear, mach=0.5, alt_ft=12000)
        f = np.geomspace(0.01, 0.499 * ac.sample_rate_hz, 40)
        grid = loop.freqresp(f)
        one = np.array([loop.freqresp(np.array([x]))[0] for x in f])
        assert np.max(np.abs(one - grid) / np.abs(grid)) < 1e-10
        fac = LoopFactory(ac, gear, mach=0.5, alt_ft=12000)
        again = fac(sp)
        assert np.array_equal(again.freqresp(f), grid) and np.array_equal(fac(sp.as_vector()).freqresp(f), grid)
        assert again.spectral_radius() == loop.spectral_radius()


def test_the_general_nz_numerator_form_equals_the_state_space_path_and_the_paper_form():
    """``nz_form = "coefficients"`` (an NzQuadratic: complex Nz zeros allowed): the closed form equals the
    state-space path for complex pairs, and for a real pair it is the paper's form of the same zeros."""
    from pipeline.model.aircraft import NzQuadratic

    ac = load_aircraft(ROOT / "configs" / "aircraft" / "f16.toml")
    general, paper = ModalPlant(ac, nz_form="coefficients"), ModalPlant(ac)
    f = np.linspace(0.02, 0.499 * ac.sample_rate_hz, 257)
    sp = ac.model_at(0.55, 10000.0, False)
    q = NzQuadratic.of(sp)
    rng = np.random.default_rng(4)
    xs = [dataclasses.replace(q, nz_sum=s * q.nz_sum, nz_prod=p * q.nz_prod)
          for s, p in zip(0.8 + 0.4 * rng.random(10), 0.7 + 0.7 * rng.random(10))]
    assert 2 <= sum(x.complex_zeros for x in xs) <= 8  # complex pairs and real ones among them
    for x in xs:
        hq, hn = general(x.as_vector(), f)
        rq, rn = general._state_space(x.as_vector(), f)
        assert np.max(np.abs(hn - rn) / np.abs(rn)) < 1e-8 and np.max(np.abs(hq - rq) / np.abs(rq)) < 1e-8
    real = dataclasses.replace(sp, z_h2=0.8 * sp.z_h2)
    hq, hn = general(NzQuadratic.of(real).as_vector(), f)
    pq, pn = paper(real.as_vector(), f)
    assert np.max(np.abs(hn - pn) / np.abs(pn)) < 1e-10 and np.max(np.abs(hq - pq) / np.abs(pq)) < 1e-10
    # the loops agree as well
    lg = LoopFactory(ac, False, mach=0.55, alt_ft=10000.0, nz_form="coefficients")(NzQuadratic.of(real).as_vector())
    lp = LoopFactory(ac, False, mach=0.55, alt_ft=10000.0)(real)
    assert np.allclose(lg.freqresp(f[:50]), lp.freqresp(f[:50]), rtol=1e-10)
