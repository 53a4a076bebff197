"""Segment spectra (DESIGN.md §3): de-biasing, FFT or chirp-z over a band, dB levels.

Conventions, used by Methods I-IV, the quality grading and the reports alike:

* A segment signal is de-biased by subtracting its trim: the mean over the
  ``trim_s`` seconds before the 3-2-1-1 starts (the aircraft is in trim there),
  or the segment mean when no trim span is given.
* The spectrum is the finite Fourier transform ``X(f) = dt * sum x[n] exp(-j 2 pi f n dt)``
  (unit x s), at the FFT bins inside the band (``method="fft"``), or on a
  uniform grid of ``n_freq`` points across the band by the chirp-z transform
  (``method="czt"``, scipy's ``zoom_fft``).  Ratios of two such spectra are the
  discrete-time frequency responses that Methods I and II need.
* Levels in dB are ``20 log10(|X| / max |X|)`` with the maximum over the band:
  the spectrum relative to its own peak.  The paper's cut-offs (-35 dB on P2 for
  the q bins, -20 dB for the Nz bins) are applied in this sense, which makes
  them independent of the pilot's amplitude and of the signal's unit.

The ``[methods.spectrum]`` settings table, :class:`SpectrumConfig`, is defined in :mod:`pipeline.estimate.config`
(importable without numpy or scipy, for :mod:`pipeline.settings`) and re-exported here.
"""
from __future__ import annotations

import numpy as np

from ..config import SpectrumConfig


def debias(x: np.ndarray, *, fs: float, trim_end_s: float | None, trim_s: float) -> np.ndarray:
    """Remove the trim value of ``x``.

    ``trim_end_s`` is the time (from the segment's first sample) at which the
    input starts; the mean over the ``trim_s`` seconds before it is the trim.
    """
    x = np.asarray(x, dtype=float)
    if trim_end_s is None or trim_s <= 0:
        return x - x.mean()
    n1 = int(round(trim_end_s * fs))
    n0 = max(0, n1 - int(round(trim_s * fs)))
    if n1 - n0 < 2:
        return x - x.mean()
    return x - x[n0:n1].mean()


def frequencies(n: int, *, fs: float, config: SpectrumConfig = SpectrumConfig()) -> np.ndarray:
    """Frequencies (Hz) at which :func:`spectrum` evaluates a segment of ``n`` samples."""
    lo, hi = config.band_hz
    if config.method == "fft":
        f = np.fft.rfftfreq(n, d=1.0 / fs)
        return f[(f >= lo) & (f <= hi)]
    if config.method == "czt":
        return np.linspace(lo, hi, config.n_freq)
    raise ValueError(f"unknown spectrum method {config.method!r} (expected 'fft' or 'czt')")


def spectrum(x: np.ndarray, *, fs: float, config: SpectrumConfig = SpectrumConfig()) -> tuple[np.ndarray, np.ndarray]:
    """Finite Fourier transform of a (de-biased) segment over the band.

    Returns
    -------
    f_hz : ndarray
        Frequencies, Hz.
    X : ndarray of complex
        ``dt * sum x[n] exp(-j 2 pi f n dt)``, in (unit of x) * s.
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    f = frequencies(n, fs=fs, config=config)
    if config.method == "fft":
        F = np.fft.rfft(x)
        fr = np.fft.rfftfreq(n, d=1.0 / fs)
        sel = (fr >= config.band_hz[0]) & (fr <= config.band_hz[1])
        return f, F[sel] / fs
    from scipy.signal import czt

    # z = exp(j 2 pi f / fs): start at band low edge, step df
    df = f[1] - f[0] if len(f) > 1 else 1.0
    a = np.exp(2j * np.pi * f[0] / fs)
    w = np.exp(-2j * np.pi * df / fs)
    return f, czt(x, m=len(f), w=w, a=a) / fs


def db_rel_peak(X: np.ndarray) -> np.ndarray:
    """``20 log10(|X| / max|X|)``: level relative to the band's peak, dB."""
    m = np.abs(np.asarray(X))
    peak = m.max() if m.size else 1.0
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(m / peak)


def cutoff_masks(p2_db: np.ndarray, *, q_cutoff_db: float, nz_cutoff_db: float) -> tuple[np.ndarray, np.ndarray]:
    """The bins Method III fits: ``(q_bins, nz_bins)``, P2's level (dB re its band peak) above each cut-off.

    The one definition of "a bin above the cut-off": Method III fits these bins and the
    input-quality grading reports them (DESIGN.md §3).
    """
    lvl = np.asarray(p2_db, dtype=float)
    with np.errstate(invalid="ignore"):
        return lvl > q_cutoff_db, lvl > nz_cutoff_db
