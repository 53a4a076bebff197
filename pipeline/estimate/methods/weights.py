"""Method IV's noise weights: each bin's 2x2 noise covariance of (q, Nz), measured from a fit's residuals.

The residuals of a fit, smoothed over the neighbouring bins with the bin itself left out, give each
bin's noise: each channel's power and their cross-spectrum (turbulence enters at the elevon and moves
both channels at once).  Whitening the residuals by it makes the fit's cost the (Whittle) likelihood
of Gaussian noise of that spectrum (:mod:`pipeline.estimate.methods.method_iv`).
"""
from __future__ import annotations

import numpy as np

from ..margins.intervals import running_mean, smoothed_power


def noise_sd(e: np.ndarray, half_width: int) -> np.ndarray:
    """A channel's noise standard deviation per bin from its neighbours' residuals (floored: never a zero weight).

    Leave-one-out: a bin's own residual is left out of its noise estimate, or a bin whose
    residual happens to be large would weigh itself down and the fit's scatter would be
    underestimated (the intervals too narrow)."""
    p = smoothed_power(e, half_width, leave_out=True)
    floor = max(float(np.max(p)) * 1e-10, 1e-300) if p.size else 1e-300
    return np.sqrt(np.maximum(p, floor))


def whitener(eq: np.ndarray, en: np.ndarray, half_width: int, rho: float):
    """Per bin, the Cholesky factor ``(l11, l21, l22)`` of the 2x2 noise covariance of (q, Nz).

    The diagonal is each channel's leave-one-out smoothed residual power (:func:`noise_sd`); the
    off-diagonal the smoothed cross-spectrum ``<e_q conj(e_nz)>`` times ``rho`` (shrunk towards
    independence: a smoothed estimate of a correlation is biased away from zero).  Whitened
    residuals are ``w1 = e_q / l11``, ``w2 = (e_nz - l21 w1) / l22``.
    """
    sq, sn = noise_sd(eq, half_width), noise_sd(en, half_width)
    if rho <= 0:
        return sq, np.zeros(len(eq), complex), sn
    c = eq * np.conj(en)
    cross = rho * running_mean(c, half_width, leave_out=True)
    l21 = np.conj(cross) / sq
    l22 = np.sqrt(np.maximum(sn ** 2 - np.abs(l21) ** 2, 1e-3 * sn ** 2))
    return sq, l21, l22


__all__ = ["noise_sd", "whitener"]
