"""Small helpers on 1-D sampled signals: runs of a mask, gap filling, smoothing, level crossings.

Used by the 3-2-1-1 detection (:mod:`pipeline.estimate.segments.detect`) and the flight-log checks
(:mod:`pipeline.io.flightlog`).  This module imports nothing of the package (the lowest
floor), so that any module can use it.  Times ``t`` are increasing sample times; a level
crossing is interpolated linearly between the two samples either side of it.
"""
from __future__ import annotations

import numpy as np


def mask_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive index ranges of the True runs of a boolean mask.

    Parameters
    ----------
    mask : numpy.ndarray
        1-D boolean array.

    Returns
    -------
    list of tuple of int
        ``(i0, i1)`` for each run of True, first and last index included, in order;
        empty if ``mask`` has no True.
    """
    if not mask.any():
        return []
    m = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist()))


def fill(v: np.ndarray) -> np.ndarray:
    """Linear interpolation over non-finite samples (edges held)."""
    v = np.asarray(v, dtype=float)
    ok = np.isfinite(v)
    if ok.all() or not ok.any():
        return np.where(ok, v, 0.0) if not ok.any() else v
    idx = np.arange(len(v))
    return np.interp(idx, idx[ok], v[ok])


def bridge_gaps(t: np.ndarray, v: np.ndarray, *, fs: float, gap_factor: float) -> tuple[np.ndarray, np.ndarray]:
    """``(t, v)`` with the samples a time gap (a step over ``gap_factor / fs``) lacks inserted on the
    nominal grid, their values interpolated linearly."""
    dts = np.diff(t)
    steps = [(i, int(round(dts[i] * fs))) for i in np.flatnonzero(dts > gap_factor / fs)]
    if not steps:
        return t, v
    tg = np.sort(np.concatenate([t] + [t[i] + np.arange(1, n) * dts[i] / n for i, n in steps]))
    return tg, np.interp(tg, t, v)


def movavg(v: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples, the ends padded with the end values."""
    if n <= 1:
        return v
    k = np.ones(n) / n
    pad = n // 2
    vp = np.pad(v, (pad, n - 1 - pad), mode="edge")
    return np.convolve(vp, k, mode="valid")


def crossing(t: np.ndarray, x: np.ndarray, i0: int, i1: int, level: float, rising: bool) -> float:
    """Time where ``x`` crosses ``level`` between samples i0..i1 (searching forward), interpolated.

    ``rising``: from below to above.  Falls back to ``t[i0]`` if there is no crossing.
    """
    seg = x[i0:i1 + 1] - level
    if rising:
        hit = np.flatnonzero((seg[:-1] < 0) & (seg[1:] >= 0))
    else:
        hit = np.flatnonzero((seg[:-1] > 0) & (seg[1:] <= 0))
    if not hit.size:
        return float(t[i0])
    j = i0 + int(hit[0])
    a, b = x[j] - level, x[j + 1] - level
    f = a / (a - b) if a != b else 0.0
    return float(t[j] + f * (t[j + 1] - t[j]))


def edge_back(t, x, i: int, sign: int, level: float, lo: int) -> float:
    """Departure from trim: the last time before sample ``i`` where ``sign*x`` rises through ``level``.

    Interpolated between samples; ``t[lo]`` if ``x`` never is back within ``level`` of trim.
    """
    seg = sign * x[lo:i + 1]
    below = np.flatnonzero(seg <= level)
    if not below.size:
        return float(t[lo])
    j = lo + int(below[-1])
    if j + 1 <= i:
        a, b = sign * x[j] - level, sign * x[j + 1] - level
        f = a / (a - b) if a != b else 0.0
        return float(t[j] + f * (t[j + 1] - t[j]))
    return float(t[j])


def edge_fwd(t, x, i: int, sign: int, level: float, hi: int) -> float:
    """Return to trim: the first time after sample ``i`` where ``sign*x`` falls through ``level``."""
    seg = sign * x[i:hi + 1]
    below = np.flatnonzero(seg <= level)
    if not below.size:
        return float(t[hi])
    j = i + int(below[0])
    if j - 1 >= i:
        a, b = sign * x[j - 1] - level, sign * x[j] - level
        f = a / (a - b) if a != b else 1.0
        return float(t[j - 1] + f * (t[j] - t[j - 1]))
    return float(t[j])
