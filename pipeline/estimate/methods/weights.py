"""Method IV's noise weights: each bin's 2x2 noise covariance of (q, Nz), measured from a fit's residuals.

The residuals of a fit, smoothed over the neighbouring bins with the bin itself left out, give each
bin's noise: each channel's power and their cross-spectrum (turbulence enters at the elevon and moves
both channels at once).  Whitening the residuals by it makes the fit's cost the (Whittle) likelihood
of Gaussian noise of that spectrum (:mod:`pipeline.estimate.methods.method_iv`).

The same covariance over the analysis window's length is the noise's power spectral density
(:func:`noise_psd`), what Method IV stores of its final fit (:func:`measured_noise`): the noise model
of a test planner.  The spectra are ``X(f) = dt sum x[n] exp(-j 2 pi f n dt)``
(:mod:`pipeline.estimate.spectra.transform`), so a white noise of variance ``sigma^2`` has
``E|X|^2 = n dt^2 sigma^2`` at every bin, and ``E|X|^2 / T`` (``T = n dt``) is ``sigma^2 dt``: the two-sided
density, whose integral over ``-fs/2 … fs/2`` is ``sigma^2`` (the one-sided density is twice it).
"""
from __future__ import annotations

import numpy as np

from ..config import EstimatorConfig
from ..margins.intervals import running_mean, smoothed_power
from .results import NoiseDensity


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


def noise_psd(eq: np.ndarray, en: np.ndarray, half_width: int, rho: float,
              window_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The per-bin 2x2 noise covariance of (q, Nz) that :func:`whitener` factors, as a power spectral density.

    Parameters
    ----------
    eq, en
        The residual spectra of q and Nz at the band's bins ((deg/s) s and g s).
    half_width, rho
        The smoothing and the cross-spectrum's shrinkage of :func:`whitener`.
    window_s
        The analysis window's length ``T = n dt``, s.

    Returns
    -------
    s_qq, s_nn, s_qn : ndarray
        ``C / T`` of the covariance ``C = L L^H`` of the whitener's Cholesky factor ``L``: q's and Nz's
        two-sided densities ((deg/s)^2/Hz, g^2/Hz, real) and their cross-density ``E[e_q conj(e_nz)] / T``
        ((deg/s) g/Hz, complex; ``rho`` times the smoothed estimate, as in the weights).
    """
    l11, l21, l22 = whitener(eq, en, half_width, rho)
    return l11 ** 2 / window_s, (np.abs(l21) ** 2 + l22 ** 2) / window_s, l11 * np.conj(l21) / window_s


def measured_noise(sp, predicted: tuple[np.ndarray, np.ndarray], c: EstimatorConfig) -> NoiseDensity | None:
    """The noise density of a fit's residuals ``(sp.Q, sp.NZ) - predicted`` (:func:`noise_psd` with the fit's
    ``smooth_bins`` and ``channel_correlation``); None when the spectra do not know their window's length."""
    if sp.window_s is None or not len(sp.f_hz):
        return None
    pq, pn = predicted
    s_qq, s_nn, s_qn = noise_psd(sp.Q - pq, sp.NZ - pn, c.smooth_bins, c.channel_correlation, sp.window_s)
    return NoiseDensity(np.asarray(sp.f_hz, float), s_qq, s_nn, s_qn)


__all__ = ["noise_sd", "whitener", "noise_psd", "measured_noise"]
