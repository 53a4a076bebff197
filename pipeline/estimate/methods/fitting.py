"""The fits' residuals and their finite-difference Jacobian, evaluated for many parameter vectors at once.

``scipy.optimize.least_squares`` with its default ``jac='2-point'`` calls the residual function
once per parameter for every Jacobian: seven calls of the exact plant per iteration of Methods
III and IV.  :class:`StackedResiduals` gives it the same forward differences (the same steps,
turned round at a bound exactly as scipy's ``approx_derivative`` does) from one call of a
residual function that takes a stack of vectors, so the plant's response
(:class:`~pipeline.model.modal.ModalPlant`) is computed for the eight vectors in one set of array
operations.  Hand-written because scipy has no public hook for a vectorised finite difference;
the result is the Jacobian scipy would compute, up to rounding.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: scipy's relative step of a forward difference: the square root of the machine epsilon
REL_STEP = float(np.finfo(float).eps) ** 0.5


def forward_steps(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per-parameter steps of a bounded forward difference, as scipy's ``approx_derivative``
    (``method='2-point'``) takes them: ``sqrt(eps) * sign(x) * max(1, |x|)``, reversed where the
    step would leave the bounds and fits the other way, else the distance to the farther bound."""
    sign = np.where(x >= 0, 1.0, -1.0)
    h = REL_STEP * sign * np.maximum(1.0, np.abs(x))
    if np.all(np.isneginf(lo) & np.isposinf(hi)):
        return h
    lower, upper = x - lo, hi - x
    out = h.copy()
    stepped = x + h
    violated = (stepped < lo) | (stepped > hi)
    fitting = np.abs(h) <= np.maximum(lower, upper)
    out[violated & fitting] *= -1
    forward = (upper >= lower) & ~fitting
    out[forward] = upper[forward]
    backward = (upper < lower) & ~fitting
    out[backward] = -lower[backward]
    return out


class StackedResiduals:
    """``fun`` and ``jac`` for ``least_squares`` from a residual function of a stack of vectors.

    Parameters
    ----------
    stacked : callable
        ``stacked(X)`` with ``X`` of shape ``(k, n)`` returns the residuals ``(k, m)``.
    lo, hi : ndarray
        The fit's bounds (the steps stay inside them).
    """

    def __init__(self, stacked: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray):
        self.stacked = stacked
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    def fun(self, x: np.ndarray) -> np.ndarray:
        """The residual vector at ``x`` (kept for the Jacobian at the same point)."""
        x = np.asarray(x, dtype=float)
        r = self.stacked(x[None, :])[0]
        self._last = (x.copy(), r)
        return r

    __call__ = fun

    def jac(self, x: np.ndarray) -> np.ndarray:
        """The forward-difference Jacobian ``(m, n)`` at ``x``: one stacked call for every column."""
        x = np.asarray(x, dtype=float)
        if self._last is not None and np.array_equal(self._last[0], x):
            f0 = self._last[1]
        else:
            f0 = self.fun(x)
        h = forward_steps(x, self.lo, self.hi)
        X = x[None, :] + np.diag(h)
        dx = np.diag(X) - x  # the steps as the floating point took them
        return ((self.stacked(X) - f0[None, :]) / dx[:, None]).T


__all__ = ["StackedResiduals", "forward_steps", "REL_STEP"]
