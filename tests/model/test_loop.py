"""The exact sampled-data loop against independent truth."""
import math

import control as ct
import numpy as np
import pytest

from pipeline.model.aircraft import ShortPeriod, TransferFunction
from pipeline.model.loop import StateSpace, airframe_ss, discretize_delayed, physical_derivatives, split_delay


def test_airframe_realisation_matches_eqs_2_to_4():
    sp = ShortPeriod(20.0, 1.3, 2.2, -3.5, -0.08, -11.0, 12.0)
    ss, _ = airframe_ss(sp, 3.485)
    f = np.array([0.1, 0.7, 2.0, 5.0])
    s = 2j * np.pi * f
    den = s**2 + sp.a * s + sp.b
    pq = sp.K_q * (s + sp.z_th2) / den
    pnz = sp.K_nz * (s + sp.z_h2) * (s + sp.z_h3) / den + 3.485 / 9.80665 * math.pi / 180 * s * pq
    H = np.array([ss.C @ np.linalg.solve(si * np.eye(2) - ss.A, ss.B) + ss.D for si in s])[:, :, 0]
    np.testing.assert_allclose(H[:, 0], pq, rtol=1e-10)
    np.testing.assert_allclose(H[:, 1], pnz, rtol=1e-10)


@pytest.mark.parametrize("delay", [0.0, 0.004, 0.008, 0.0125, 0.02])
def test_delayed_zoh_matches_python_control_with_pade_free_check(delay):
    """Compare with an independent construction: c2d(ZOH) at a sub-rate that makes the
    delay a whole number of sub-steps, then decimate by simulating an impulse."""
    T, n_sub = 0.0125, 50  # 0.25 ms sub-step: every delay above is a whole number of them
    G = ct.tf([30.0], [1.0, 8.0, 30.0])
    A, B, C, D = (np.asarray(m) for m in ct.ssdata(ct.ss(G)))
    d = discretize_delayed(StateSpace(A, B, C, D), T, delay)
    # impulse on P2 at k=0 held for one frame -> exact continuous response sampled at kT
    h = T / n_sub
    Gd = ct.c2d(ct.ss(G), h, "zoh")
    Ad, Bd, Cd, _ = (np.asarray(m) for m in ct.ssdata(Gd))
    m_delay = int(round(delay / h))
    u = np.zeros(40 * n_sub)
    u[m_delay:m_delay + n_sub] = 1.0
    x = np.zeros((A.shape[0], 1))
    y = []
    for k in range(len(u)):
        if k % n_sub == 0:
            y.append((Cd @ x).item())
        x = Ad @ x + Bd * u[k]
    y = np.array(y)
    # same from the DelayedZOH frame recursion
    N = d.N
    xs = np.zeros((A.shape[0], 1))
    ud = np.zeros(60)
    ud[0] = 1.0
    y2 = []
    for k in range(40):
        y2.append((d.C @ xs).item())
        u0 = ud[k - N] if k - N >= 0 else 0.0
        u1 = ud[k - N - 1] if k - N - 1 >= 0 else 0.0
        xs = d.Phi @ xs + d.Gamma0 * u0 + d.Gamma1 * u1
    np.testing.assert_allclose(y2, y, atol=1e-9)
    # and the frequency response is the z-transform of that impulse response (long enough)
    f = np.array([0.5, 3.0])
    z = np.exp(2j * np.pi * f * T)
    ud[0] = 1.0
    xs = np.zeros((A.shape[0], 1))
    imp = []
    for k in range(4000):
        imp.append((d.C @ xs).item())
        u0 = 1.0 if k - N == 0 else 0.0
        u1 = 1.0 if k - N - 1 == 0 else 0.0
        xs = d.Phi @ xs + d.Gamma0 * u0 + d.Gamma1 * u1
    imp = np.array(imp)
    Hz = np.array([np.sum(imp * zi ** (-np.arange(len(imp)))) for zi in z])
    np.testing.assert_allclose(d.freqresp(f)[0, 0], Hz, rtol=1e-8)


def test_tustin_matches_scipy():
    from scipy.signal import cont2discrete
    t = TransferFunction((2.0, 3.0), (1.0, 4.0, 5.0), "s")
    d = t.discrete(0.0125)
    n, dd, _ = cont2discrete((t.num, t.den), 0.0125, method="bilinear")
    np.testing.assert_allclose(d.num, np.squeeze(n), rtol=1e-12)
    np.testing.assert_allclose(d.den, dd, rtol=1e-12)
    # a static gain stays a static gain (no spurious pole at z = 1)
    assert TransferFunction((0.3,), (1.0,), "s").discrete(0.0125).den == (1.0,)


@pytest.mark.parametrize("A", [np.array([[-1.0, 1.0], [0.0, -1.0]]),  # Jordan block: defective
                               np.array([[-1.0, 0.3], [-2.0, -0.5]])])
def test_freqresp_modal_and_defective_paths_agree_with_direct_solve(A):
    ss = StateSpace(A, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)))
    d = discretize_delayed(ss, 0.0125, 0.008)
    f = np.array([0.05, 0.5, 3.0, 20.0])
    z = np.exp(2j * np.pi * f * d.dt)
    ref = [(d.C @ np.linalg.solve(zi * np.eye(2) - d.Phi, d.Gamma0 + d.Gamma1 / zi))[0, 0] * zi ** -d.N for zi in z]
    np.testing.assert_allclose(d.freqresp(f)[0, 0], ref, rtol=1e-9)


def test_airframe_uses_the_physical_derivatives():
    sp = ShortPeriod(20.0, 1.3, 2.2, -3.5, -0.08, -11.0, 12.0)
    d = physical_derivatives(sp)
    ss, gust = airframe_ss(sp, 0.0)
    assert d["M_d"] == sp.K_q and d["M_q"] == -(sp.z_h2 + sp.z_h3)
    np.testing.assert_array_equal(ss.A, [[d["Z_a"], 1.0], [d["M_a"], d["M_q"]]])
    np.testing.assert_array_equal(ss.B[:, 0], [d["Z_d"], d["M_d"]])
    np.testing.assert_array_equal(gust, [d["Z_a"], d["M_a"]])
    # alpha/d and q/d of the realisation: q/d = K_q (s + z_th2) / (s^2 + a s + b)
    assert -(d["Z_a"] + d["M_q"]) == pytest.approx(sp.a) and d["Z_a"] * d["M_q"] - d["M_a"] == pytest.approx(sp.b)
    assert (d["M_a"] * d["Z_d"] - d["Z_a"] * d["M_d"]) / d["M_d"] == pytest.approx(sp.z_th2)
    with pytest.raises(ValueError, match="no physical"):
        physical_derivatives(ShortPeriod(0.0, 1.3, 2.2, -3.5, -0.08, -11.0, 12.0))


@pytest.mark.parametrize("delay,n,frac", [(0.0, 0, 0.0), (0.008, 0, 0.008), (0.0125, 1, 0.0), (0.02, 1, 0.0075),
                                          (0.0375, 3, 0.0), (3 * 0.0125 * (1 - 1e-14), 3, 0.0)])
def test_split_delay(delay, n, frac):
    N, tf = split_delay(delay, 0.0125)
    assert isinstance(N, int) and N == n
    assert tf == pytest.approx(frac, abs=1e-15) and 0.0 <= tf < 0.0125
    if frac == 0.0:
        assert tf == 0.0
