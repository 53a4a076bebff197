"""The paper's parameters fitted to a linearised airframe: exact where the paper's form holds, a residual where not."""
import numpy as np
import pytest

from pipeline.jsbsim.fit import fit_short_period, truncation_general
from pipeline.jsbsim.model import Longitudinal
from pipeline.model.aircraft import ShortPeriod
from pipeline.model.loop import airframe_ss


def _embedded(sp: ShortPeriod) -> Longitudinal:
    """A 4-state (V, alpha, theta, q) model whose short period is exactly ``sp`` (speed and theta decoupled)."""
    ss, _ = airframe_ss(sp, 0.0)
    A = np.zeros((4, 4))
    A[0, 0], A[2, 3] = -0.02, 1.0
    A[np.ix_([1, 3], [1, 3])] = ss.A
    B = np.zeros((4, 1))
    B[[1, 3], 0] = ss.B[:, 0]
    C = np.zeros((2, 4))
    C[:, [1, 3]] = ss.C
    return Longitudinal(A, B, C, ss.D.copy(), 0.5, 10000.0, False, 2.0, 0.0, 550.0)


def test_a_model_of_the_papers_form_is_recovered_exactly():
    sp = ShortPeriod(K_q=8.0, z_th2=0.6, a=0.9, b=-1.3, K_nz=0.05, z_h2=-1.5, z_h3=12.0)
    f = fit_short_period(_embedded(sp))
    assert f.residual < 1e-8 and not f.complex_nz_zeros
    assert np.allclose(f.sp.as_vector(), sp.as_vector(), rtol=1e-6)


def test_complex_nz_zeros_are_said_and_leave_a_residual():
    lon = _embedded(ShortPeriod(K_q=8.0, z_th2=0.6, a=0.9, b=-1.3, K_nz=0.05, z_h2=-1.5, z_h3=12.0))
    # Nz numerator with complex zeros: K (s^2 + 14 s + 150) has roots -7 +- 10.1j
    C = lon.C.copy()
    i = [1, 3]
    # choose Cn so that Dn s^2 + n1 s + n0 has the wanted coefficients (solve the 2x2 for Cn)
    A, B = lon.A[np.ix_(i, i)], lon.B[i, 0]
    a, b = -np.trace(A), np.linalg.det(A)
    Dn = 0.05
    Za, Zq, Ma, Mq = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
    Zd, Md = B
    M = np.array([[Zd, Md], [-Mq * Zd + Zq * Md, Ma * Zd - Za * Md]])
    cn = np.linalg.solve(M, np.array([Dn * 14 - Dn * a, Dn * 150 - Dn * b]))
    C[1, i] = cn
    f = fit_short_period(Longitudinal(lon.A, lon.B, C, lon.D, 0.5, 10000.0, False, 2.0, 0.0, 550.0))
    assert f.complex_nz_zeros and abs(f.nz_zeros[0].imag) == pytest.approx(10.1, abs=0.1)
    assert f.residual > 0.01  # the paper's real zeros cannot hold it: the residual says by how much
    assert f.sp.z_h2 <= f.sp.z_h3
    # the general Nz form holds it exactly, beside: the (alpha, q) block's own coefficients
    assert f.general_residual < 1e-8 and f.general.complex_zeros
    assert f.general.nz_sum == pytest.approx(14.0, rel=1e-6) and f.general.nz_prod == pytest.approx(150.0, rel=1e-6)
    assert np.allclose(f.general.as_vector(), truncation_general(_with_nz(lon, C)), rtol=1e-6)
    assert f.general.K_nz == pytest.approx(0.05, rel=1e-9)  # the elevon's feedthrough to Nz


def _with_nz(lon: Longitudinal, C) -> Longitudinal:
    return Longitudinal(lon.A, lon.B, C, lon.D, 0.5, 10000.0, False, 2.0, 0.0, 550.0)
