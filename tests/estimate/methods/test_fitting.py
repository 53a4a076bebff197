"""The stacked finite-difference Jacobian (pipeline.estimate.methods.fitting) is scipy's 2-point one, bounds included."""
import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.optimize._numdiff import approx_derivative

from pipeline.estimate.methods.fitting import StackedResiduals
from pipeline.estimate.timing import collect, timed


def _stacked(X):  # a smooth nonlinear residual of 3 parameters, 5 residuals
    t = np.linspace(0.0, 1.0, 5)
    return np.exp(-X[:, :1] * t) * X[:, 1:2] + np.sin(X[:, 2:3] * t) - 0.3


@pytest.mark.parametrize("x", [[0.5, 1.0, 2.0], [-2.0, 0.0, 1e-9], [0.999999999, -3.0, 2.0]])
def test_jacobian_is_scipys_two_point_one_at_and_near_bounds(x):
    lo, hi = np.array([-2.0, -3.0, -1.0]), np.array([1.0, 3.0, 2.0])
    r = StackedResiduals(_stacked, lo, hi)
    x = np.array(x)
    ref = approx_derivative(lambda v: _stacked(v[None])[0], x, method="2-point", bounds=(lo, hi))
    assert np.allclose(r.jac(x), ref, rtol=1e-12, atol=1e-14)


def test_a_fit_with_it_is_the_fit_scipy_makes():
    lo, hi = np.array([-2.0, -3.0, -1.0]), np.array([1.0, 3.0, 2.0])
    r = StackedResiduals(_stacked, lo, hi)
    x0 = np.array([0.1, 0.2, 0.3])
    a = least_squares(r.fun, x0, jac=r.jac, bounds=(lo, hi), method="trf")
    b = least_squares(lambda v: _stacked(v[None])[0], x0, bounds=(lo, hi), method="trf")
    assert np.allclose(a.x, b.x, rtol=1e-9, atol=1e-12) and a.nfev == b.nfev


def test_timed_parts_are_exclusive(monkeypatch):
    # a clock the test advances: the exclusive times are exact, whatever the machine's load (no sleeps)
    from pipeline.estimate import timing

    now = [100.0]
    monkeypatch.setattr(timing.time, "perf_counter", lambda: now[0])
    with collect() as t:
        with timed("outer"):
            now[0] += 0.02
            with timed("inner"):
                now[0] += 0.03
            now[0] += 0.005
    assert set(t) == {"outer", "inner"}
    assert t["outer"] == pytest.approx(0.025) and t["inner"] == pytest.approx(0.03)
    with timed("nothing collects this"):
        pass
