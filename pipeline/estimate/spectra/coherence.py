"""Coherence and random errors of the frequency responses of one analysis window.

The spectra of :mod:`pipeline.estimate.spectra.transform` are the finite Fourier transforms
of ONE record (one analysis window).  The raw coherence of one record,
``|X* Y|^2 / (|X|^2 |Y|^2)``, is identically 1, so the auto- and cross-spectra
are averaged over ``n_avg`` adjacent frequency bins first: the frequency-averaging
(Daniell) estimator (Bendat & Piersol, *Random Data*, 4th ed., ch. 11, spectral
estimates by frequency averaging), whose equivalent number of averages is ``n_d = n_avg``
when the bins are (nearly) uncorrelated (a record much longer than the
correlation time of the signals, no taper).

Conventions
-----------
* The smoothing window is centred: the bin ``k`` averages the bins
  ``k - (n_avg - 1) // 2 ... k + n_avg // 2`` (for an odd ``n_avg``, ``(n_avg - 1) / 2``
  bins on each side; for an even one, one more bin above than below).  At the
  ends of the band the window is clipped to the bins that exist (it *shrinks*),
  so the ``n_avg // 2`` bins nearest each edge average fewer bins:
  :func:`window_counts` gives the number actually averaged, and the random
  errors use it as ``n_d`` bin by bin.
* The cross-spectrum is ``Gxy = <X* Y>`` and the auto-spectra ``Gxx = <|X|^2>``,
  ``Gyy = <|Y|^2>`` (``<.>`` the window mean).  The one-sided scale ``2 / T`` of
  Bendat & Piersol is left out: it cancels in every ratio used here (coherence,
  ``H1 = Gxy / Gxx``).
* The coherence is ``gamma^2 = |Gxy|^2 / (Gxx Gyy)`` (Bendat & Piersol §9.2.3),
  in [0, 1]; NaN where an auto-spectrum is zero (no signal: undefined).
* The normalized random errors of a frequency-response estimate are those of
  Bendat & Piersol §9.2.3, Table 9.6::

      eps[|H|]  ~ sqrt(1 - gamma^2) / (|gamma| sqrt(2 n_d))
      sigma[phi] ~ the same number, in radians

  valid for small errors (``eps`` below ~0.2).  The estimated (smoothed)
  coherence is biased upwards, by about ``(1 - gamma^2)^2 / n_d`` (Bendat &
  Piersol §9.2.3, after Carter, Knapp & Nuttall 1973), so errors computed from
  it are slightly optimistic at low coherence.
* Frequency smoothing trades resolution for averages: where the response
  changes appreciably over ``n_avg`` bins (a resonance narrower than the
  window, a steep phase), the smoothed coherence drops below 1 even without
  noise (resolution bias), and the predicted random errors grow with it.

No plotting here.
"""
from __future__ import annotations

import operator
from dataclasses import dataclass

import numpy as np


def _check_n_avg(n_avg) -> int:
    n = operator.index(n_avg)
    if n < 1:
        raise ValueError(f"n_avg must be a positive integer (got {n_avg!r})")
    return n


def window_counts(n_bins: int, *, n_avg: int = 5) -> np.ndarray:
    """Number of bins each smoothing window actually averages (the ``n_d`` of each bin).

    Parameters
    ----------
    n_bins : int
        Number of frequency bins.
    n_avg : int
        Nominal window length, bins (see the module's conventions).

    Returns
    -------
    ndarray of int, shape (n_bins,)
        ``n_avg`` away from the edges; fewer (down to ``(n_avg - 1) // 2 + 1``
        or ``n_avg // 2 + 1``) within ``n_avg // 2`` bins of them, where the window
        is clipped.
    """
    n = _check_n_avg(n_avg)
    k = np.arange(int(n_bins))
    lo = np.maximum(k - (n - 1) // 2, 0)
    hi = np.minimum(k + n // 2, int(n_bins) - 1)
    return hi - lo + 1


def _smooth(a: np.ndarray, n_avg: int) -> np.ndarray:
    """Centred running mean of ``a`` over ``n_avg`` bins along the last axis, clipped at the ends."""
    a = np.asarray(a)
    m = a.shape[-1]
    k = np.arange(m)
    lo = np.maximum(k - (n_avg - 1) // 2, 0)
    hi = np.minimum(k + n_avg // 2, m - 1)
    c = np.concatenate([np.zeros(a.shape[:-1] + (1,), dtype=a.dtype), np.cumsum(a, axis=-1)], axis=-1)
    return (c[..., hi + 1] - c[..., lo]) / (hi - lo + 1)


def smoothed_spectra(X, Y, *, n_avg: int = 5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequency-smoothed auto- and cross-spectra ``(Gxx, Gyy, Gxy)`` of one record.

    Parameters
    ----------
    X, Y : array_like of complex
        Finite Fourier transforms of the input and of the output on the same
        frequency bins (last axis; leading axes, if any, are independent records).
    n_avg : int
        Number of adjacent bins averaged (centred window, clipped at the ends).

    Returns
    -------
    Gxx, Gyy : ndarray of float
        ``<|X|^2>``, ``<|Y|^2>``.
    Gxy : ndarray of complex
        ``<X* Y>``; ``Gxy / Gxx`` is the H1 frequency-response estimate.

    Notes
    -----
    Bendat & Piersol, *Random Data*, 4th ed., ch. 11 (frequency averaging): averaging ``n_avg``
    adjacent raw estimates gives ``n_d = n_avg`` equivalent averages.  The scale
    ``2 / T`` of the one-sided spectral densities is omitted (it cancels in ratios).
    """
    n = _check_n_avg(n_avg)
    X, Y = np.asarray(X), np.asarray(Y)
    if X.shape != Y.shape:
        raise ValueError(f"X and Y must have the same shape (got {X.shape} and {Y.shape})")
    if X.ndim == 0:
        raise ValueError("X and Y must have at least one (frequency) axis")
    Gxx = _smooth(np.abs(X) ** 2, n)
    Gyy = _smooth(np.abs(Y) ** 2, n)
    Gxy = _smooth(np.conj(X) * Y, n)
    return Gxx, Gyy, Gxy


def coherence(X, Y, *, n_avg: int = 5) -> np.ndarray:
    """Squared coherence between input spectrum ``X`` and output spectrum ``Y``.

    Parameters
    ----------
    X, Y : array_like of complex
        Finite Fourier transforms of one record of the input and of the output
        on the same frequency bins (last axis).
    n_avg : int
        Number of adjacent bins over which the auto- and cross-spectra are
        averaged: a centred running window, which shrinks at the ends of the
        band (the bin ``k`` averages bins ``k - (n_avg-1)//2 ... k + n_avg//2``
        that exist).  ``n_avg = 1`` gives the raw single-record coherence, 1.

    Returns
    -------
    ndarray of float
        ``gamma^2 = |Gxy|^2 / (Gxx Gyy)``, in [0, 1] (no unit); NaN where
        ``Gxx`` or ``Gyy`` is zero.

    Notes
    -----
    Bendat & Piersol, *Random Data*, 4th ed., §9.2.3 (ordinary coherence) with
    frequency-smoothed spectra (:func:`smoothed_spectra`).  The estimate is
    biased upwards by about ``(1 - gamma^2)^2 / n_avg`` (§9.2.3).
    """
    Gxx, Gyy, Gxy = smoothed_spectra(X, Y, n_avg=n_avg)
    with np.errstate(divide="ignore", invalid="ignore"):
        g2 = np.abs(Gxy) ** 2 / (Gxx * Gyy)
    return np.clip(g2, 0.0, 1.0)


def random_error(gamma2, *, n_d) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalized random errors of a frequency-response estimate from its coherence.

    Parameters
    ----------
    gamma2 : array_like of float
        Squared coherence (values are clipped to [0, 1]; NaN stays NaN).
    n_d : int or array_like of int
        Equivalent number of averages (broadcast against ``gamma2``), >= 1; for
        frequency smoothing, the number of bins averaged.

    Returns
    -------
    eps_mag : ndarray
        Normalized random error of the gain, ``sqrt(1 - gamma^2) / (|gamma| sqrt(2 n_d))``
        (no unit): the standard deviation of ``|H_hat|`` relative to ``|H|``.
        0 at ``gamma^2 = 1``, inf at 0.
    gain_db : ndarray
        The gain error in dB, ``20 log10(1 + eps_mag)``: the dB distance of a
        one-sigma excursion ``|H|(1 + eps)``.  To first order it is
        ``(20 / ln 10) eps ~ 8.69 eps`` dB either way; for larger ``eps`` the
        downward excursion ``-20 log10(1 - eps)`` is larger, so this value is the
        smaller (symmetric, small-error) figure.
    phase_deg : ndarray
        Standard deviation of the phase, degrees: ``eps_mag`` read as radians.

    Notes
    -----
    Bendat & Piersol, *Random Data*, 4th ed., §9.2.3, Table 9.6:
    ``eps[|H_hat|] ~ sigma[phi_hat] ~ sqrt(1 - gamma^2) / (|gamma| sqrt(2 n_d))``,
    valid for small errors (``eps`` below ~0.2).
    """
    g2 = np.clip(np.asarray(gamma2, dtype=float), 0.0, 1.0)
    nd = np.asarray(n_d, dtype=float)
    if np.any(nd < 1):
        raise ValueError(f"n_d must be >= 1 (got {n_d!r})")
    with np.errstate(divide="ignore", invalid="ignore"):
        eps = np.sqrt(1.0 - g2) / (np.sqrt(g2) * np.sqrt(2.0 * nd))
    return eps, 20.0 * np.log10(1.0 + eps), np.degrees(eps)


@dataclass(frozen=True)
class ResponseQuality:
    """Coherence and random errors of one frequency response of one analysis window."""

    f_hz: np.ndarray  #: frequencies, Hz
    coherence: np.ndarray  #: smoothed squared coherence gamma^2, no unit, in [0, 1]
    gain_error_db: np.ndarray  #: one-sigma random error of the gain, dB (20 log10(1 + eps))
    phase_error_deg: np.ndarray  #: one-sigma random error of the phase, deg
    n_avg: int  #: nominal number of bins averaged (fewer near the band edges), bins


def response_quality(f_hz, X, Y, *, n_avg: int = 5) -> ResponseQuality:
    """Coherence and random errors of the response ``Y / X`` on the bins ``f_hz``.

    Parameters
    ----------
    f_hz : array_like of float, shape (n,)
        Frequencies of the bins, Hz.
    X, Y : array_like of complex, shape (n,)
        Spectra of the input and of the output of the response.
    n_avg : int
        Number of adjacent bins averaged (see :func:`coherence`).

    Returns
    -------
    ResponseQuality
        The errors use, bin by bin, the number of bins actually averaged as
        ``n_d`` (:func:`window_counts`: ``n_avg`` except near the band edges).

    Notes
    -----
    Bendat & Piersol, *Random Data*, 4th ed., §9.2.3 and Table 9.6.
    """
    n = _check_n_avg(n_avg)
    f = np.asarray(f_hz, dtype=float)
    X, Y = np.asarray(X), np.asarray(Y)
    if f.ndim != 1 or X.shape != f.shape or Y.shape != f.shape:
        raise ValueError(f"f_hz, X and Y must be 1-D of the same length (got {f.shape}, {X.shape}, {Y.shape})")
    g2 = coherence(X, Y, n_avg=n)
    _, gain_db, phase_deg = random_error(g2, n_d=window_counts(len(f), n_avg=n))
    return ResponseQuality(f, g2, gain_db, phase_deg, n)


#: The responses of Methods I and II: name -> (input attribute, output attribute) of a Spectra.
METHOD_RESPONSES: dict[str, tuple[str, str]] = {
    "G": ("P1", "P2"),  # Method I, closed loop: P1 -> P2
    "H_q": ("P2", "Q"),  # Method II: P2 -> q
    "H_nz": ("P2", "NZ"),  # Method II: P2 -> Nz
}


def method_responses_quality(sp, *, n_avg: int = 5) -> dict[str, ResponseQuality]:
    """Quality of the responses that Methods I and II divide out of one window's spectra.

    Parameters
    ----------
    sp : Spectra
        :class:`pipeline.estimate.methods.paper.Spectra`, or any object with the
        attributes ``f_hz``, ``P1``, ``P2``, ``Q`` and ``NZ``.
    n_avg : int
        Number of adjacent bins averaged (see :func:`coherence`).

    Returns
    -------
    dict of str to ResponseQuality
        ``"G"`` (P1 -> P2, Method I), ``"H_q"`` (P2 -> q) and ``"H_nz"``
        (P2 -> Nz, Method II).

    Notes
    -----
    Bendat & Piersol, *Random Data*, 4th ed., §9.2.3 and Table 9.6.
    """
    return {name: response_quality(sp.f_hz, getattr(sp, x), getattr(sp, y), n_avg=n_avg)
            for name, (x, y) in METHOD_RESPONSES.items()}
