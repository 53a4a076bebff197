"""The time base of ``margins import``: every channel onto the contract's one uniform grid, gaps kept as gaps.

The log's grid is ``time_s = k / fs`` (``fs``: the log's ``sample_rate_hz``).  Its time 0 is the first stamp of
the map's time base, moved onto the frame of the first channel (in contract order) that was recorded at ``fs``,
so that such a channel is taken sample for sample (:func:`make_grid`).  Then each channel, on its own time
(:func:`place`), its empty samples (NaN) counted as no sample:

1. **on the grid**: a channel at ``fs`` whose every stamp lies within ``jitter`` frames of a grid point is taken
   as recorded, each sample on its grid point (the jitter is the stamps', the samples were taken on the frame);
2. otherwise its own uniform frame is fitted to its stamps (least squares over the frame counts), every stamp
   within ``jitter`` of its own frames (a stamp further off is an error: an irregular time base), and each run of
   it between gaps is resampled onto the grid: a channel **faster** than ``fs`` (by more than 1 %) is first
   low-passed, zero phase (a linear-phase Kaiser-window FIR, cut-off 0.9 of the log's Nyquist frequency, 80 dB
   stop band from the Nyquist frequency on, so nothing above it aliases), then interpolated by a cubic spline at
   the grid's points; a channel at ``fs`` off its frame, drifting, or **slower**, is interpolated by the cubic
   spline through its samples (a flag, ``gear_down``, holds its last sample).  Nothing is extrapolated beyond
   the jitter: a grid point within ``jitter`` frames (of the finer of the two rates) of a run's end is in it.

A hole in a channel (a stamp missing) longer than ``gap`` frames (of ``fs``, or of the channel's own rate when it
is slower) is a **gap**: the grid's points inside it are NaN, and the contract's gap rules apply in the run; a
shorter hole (a faster channel's missing sample) is bridged by linear interpolation on its own frame first.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import firwin, kaiserord, oaconvolve

from ..errors import FlightLogError

RATE_TOL = 0.01  #: a channel faster than the log's rate by more than this (relative) is low-passed first
LOWPASS = 0.9  #: the anti-alias filter's cut-off, as a fraction of the log's Nyquist frequency
STOPBAND_DB = 80.0  #: its attenuation from the log's Nyquist frequency on


@dataclass(frozen=True)
class Grid:
    """The log's grid: ``n`` samples at ``fs``, log time 0 at the source's ``origin_s`` (s)."""

    origin_s: float
    fs: float
    n: int

    def times(self) -> np.ndarray:
        """The log's ``time_s``: ``k / fs``."""
        return np.arange(self.n, dtype=np.float64) / self.fs


@dataclass
class Placed:
    """One channel on the grid, and how it got there."""

    values: np.ndarray  #: on the grid; NaN: no sample (a gap, or outside the channel's time)
    rate_hz: float  #: the channel's own rate
    method: str  #: ``on grid``, ``low-pass + cubic``, ``cubic``, ``hold``
    jitter_frames: float  #: the largest stamp's distance from its frame, in the channel's own frames
    gaps: list[tuple[float, float]] = field(default_factory=list)  #: log times of the samples either side
    bridged: int = 0  #: holes shorter than a gap, bridged


def check_time(t: np.ndarray, where: str) -> None:
    """Stamps ``t`` (s) finite and strictly increasing; else a :class:`~pipeline.errors.FlightLogError`
    ``where: ...`` naming the stamp's time and number."""
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        after = f"after t={t[i - 1]:.4f} s" if i > 0 and np.isfinite(t[i - 1]) else "at the start"
        raise FlightLogError(f"{where}: non-finite time stamp (sample {i}, {after}); a time base must be finite",
                             t0_s=float(t[i - 1]) if i > 0 else None)
    if len(t) < 2:
        raise FlightLogError(f"{where}: {len(t)} time stamp(s): a time base needs at least two")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = int(back[0])
        what = "repeats" if t[i + 1] == t[i] else "goes backwards"
        raise FlightLogError(f"{where}: time {what} at t={t[i]:.4f} s (next stamp t={t[i + 1]:.4f} s, sample "
                             f"{i + 1}); a time base must be strictly increasing", t0_s=float(t[i]))


def lattice_phase(t: np.ndarray, fs: float, jitter: float) -> float | None:
    """The time (s) of a point of the lattice ``k / fs`` that the stamps ``t`` keep within ``jitter`` frames,
    missing stamps allowed; None when they are not at ``fs`` or jitter more."""
    if len(t) < 2 or np.median(np.diff(np.rint((t - t[0]) * fs))) != 1:
        return None
    ref = float(t[0])
    for _ in range(2):  # the second pass from the median phase: the first stamp's own jitter left out
        u = (t - ref) * fs
        d = u - np.rint(u)
        ref += float(np.median(d)) / fs
    u = (t - ref) * fs
    return ref if float(np.max(np.abs(u - np.rint(u)))) <= jitter else None


def make_grid(t_base: np.ndarray, channel_times: list[np.ndarray], fs: float, jitter: float) -> Grid:
    """The grid over the time base ``t_base`` (s), on the frame of the first of ``channel_times`` at ``fs``."""
    t0, t1 = float(t_base[0]), float(t_base[-1])
    origin = t0
    for tc in channel_times:
        ph = lattice_phase(tc, fs, jitter)
        if ph is not None:
            origin = ph + math.ceil((t0 - ph) * fs - jitter) / fs
            break
    return Grid(origin, fs, int(math.floor((t1 - origin) * fs + jitter)) + 1)


def own_frame(t: np.ndarray, jitter: float, where: str) -> tuple[np.ndarray, float, float, float]:
    """``(k, a, b, jitter)``: each stamp's frame number ``k`` of the channel's uniform frame ``a + b k`` (s),
    fitted by least squares, and the largest stamp's distance from it in frames; an error beyond ``jitter``.

    The frame numbers are first counted step by step (each step rounded to whole frames of the median step),
    then, twice, taken from the fitted frame itself (``k = round((t - a) / b)``), so that neither a jittered
    step nor a long record's drift miscounts them."""
    dt = np.diff(t)
    b = float(np.median(dt))
    k = np.concatenate([[0.0], np.cumsum(np.rint(dt / b))])
    for _ in range(3):
        kc = k - k.mean()
        b = float(np.dot(kc, t - t.mean()) / np.dot(kc, kc))
        a = float(t.mean() - b * k.mean())
        k_next = np.rint((t - a) / b)
        if np.array_equal(k_next, k) or (np.diff(k_next) < 1).any():
            break
        k = k_next
    r = (t - (a + b * k)) / b
    i = int(np.argmax(np.abs(r)))
    steps = np.diff(k)
    if (steps < 1).any() or abs(r[i]) > jitter:
        if (steps < 1).any():
            i = int(np.flatnonzero(steps < 1)[0]) + 1
        raise FlightLogError(
            f"{where}: irregular time base: the stamp at t={t[i]:.4f} s (sample {i}) is {abs(r[i]):.2f} of a frame "
            f"off the channel's uniform {b * 1e3:.4g} ms frame; the map's [time] jitter = {jitter:g} frame is "
            "what is absorbed", t0_s=float(t[i]))
    return k.astype(np.int64), a, b, float(np.max(np.abs(r)))


def lowpass(x: np.ndarray, rate: float, fs: float) -> np.ndarray:
    """``x`` at ``rate`` low-passed for the grid at ``fs``: zero phase, cut-off :data:`LOWPASS` of ``fs / 2``,
    :data:`STOPBAND_DB` from ``fs / 2`` on (a Kaiser-window FIR, the ends odd-reflected)."""
    width = (1.0 - LOWPASS) * fs / 2.0
    n, beta = kaiserord(STOPBAND_DB, width / (rate / 2.0))
    n += 1 - n % 2  # odd: a whole-sample delay, removed
    h = firwin(n, LOWPASS * fs / 2.0, window=("kaiser", beta), fs=rate)
    half = n // 2
    padded = np.pad(x, half, mode="reflect", reflect_type="odd") if len(x) > 1 else np.pad(x, half, mode="edge")
    return oaconvolve(padded, h, mode="valid")


def _runs(k: np.ndarray, x: np.ndarray, b: float, T: float, gap: float) -> tuple[list, list, int]:
    """The channel on its own frame split into gap-free runs ``(k0, values)``, holes up to ``gap`` frames bridged
    (linearly); ``(runs, gap holes as (k before, k after), bridged)``."""
    steps = np.diff(k)
    holes = np.flatnonzero(steps > 1)
    is_gap = steps[holes] * b > gap * max(b, T)
    gaps = [(int(k[i]), int(k[i + 1])) for i in holes[is_gap]]
    bounds = [0] + [i + 1 for i in holes[is_gap]] + [len(k)]
    runs = []
    for s, e in zip(bounds[:-1], bounds[1:]):
        kk, xx = k[s:e], x[s:e]
        full = np.arange(kk[0], kk[-1] + 1)
        runs.append((int(kk[0]), np.interp(full, kk, xx) if len(full) != len(kk) else xx))
    return runs, gaps, int(np.count_nonzero(~is_gap))


def _on_grid(j: np.ndarray, x: np.ndarray, grid: Grid, gap: float, flag: bool) -> tuple[np.ndarray, list, int]:
    y = np.full(grid.n, np.nan)
    steps = np.diff(j)
    holes = np.flatnonzero(steps > 1)
    bridge = holes[steps[holes] <= gap]
    for i in bridge:  # a hole no longer than a gap: bridged (a flag holds)
        fill = np.arange(j[i] + 1, j[i + 1])
        keep = (fill >= 0) & (fill < grid.n)
        y[fill[keep]] = x[i] if flag else np.interp(fill[keep], j[i:i + 2], x[i:i + 2])
    keep = (j >= 0) & (j < grid.n)
    y[j[keep]] = x[keep]
    gaps = [(float(j[i]) / grid.fs, float(j[i + 1]) / grid.fs) for i in holes if steps[i] > gap]
    return y, gaps, len(bridge)


def place(t: np.ndarray, x: np.ndarray, grid: Grid, *, jitter: float, gap: float, flag: bool = False,
          where: str) -> Placed:
    """The channel ``x`` stamped ``t`` (source s) on ``grid`` (the module's method); NaN samples are none.

    Parameters
    ----------
    t, x : ndarray
        Stamps (checked strictly increasing) and values (float; ``flag``: 0 / 1).
    grid : Grid
        The log's grid.
    jitter, gap : float
        The map's ``[time] jitter`` and ``gap``, frames.
    flag : bool
        A flag: held, never interpolated.
    where : str
        ``file: 'path'`` for messages.

    Returns
    -------
    Placed
        The values on the grid and how they were placed.
    """
    ok = np.isfinite(x)
    t, x = t[ok], x[ok]
    if len(t) < 2:
        raise FlightLogError(f"{where}: {len(t)} sample(s) with a value: a channel needs at least two")
    u = (t - grid.origin_s) * grid.fs
    j = np.rint(u).astype(np.int64)
    dj = np.diff(j)
    off = float(np.max(np.abs(u - j)))
    if np.median(dj) == 1 and (dj >= 1).all() and off <= jitter:
        y, gaps, bridged = _on_grid(j, x, grid, gap, flag)
        return Placed(y, grid.fs, "on grid", off, gaps, bridged)
    k, a, b, off = own_frame(t, jitter, where)
    rate = 1.0 / b
    runs, holes, bridged = _runs(k, x, b, 1.0 / grid.fs, gap)
    y = np.full(grid.n, np.nan)
    faster = rate > grid.fs * (1.0 + RATE_TOL)
    reach = jitter * min(1.0, b * grid.fs)  # grid frames: a run's ends reach this far (the stamps' jitter)
    for k0, xr in runs:
        v = (a + b * (k0 + np.arange(len(xr))) - grid.origin_s) * grid.fs
        lo, hi = max(math.ceil(v[0] - reach), 0), min(math.floor(v[-1] + reach), grid.n - 1)
        if lo > hi:
            continue
        at = np.arange(lo, hi + 1, dtype=np.float64)
        if flag:
            y[lo:hi + 1] = xr[np.clip(np.searchsorted(v, at + reach, side="right") - 1, 0, None)]
            continue
        xr = lowpass(xr, rate, grid.fs) if faster else xr
        y[lo:hi + 1] = CubicSpline(v, xr)(at) if len(xr) >= 4 else np.interp(at, v, xr)  # interp: ends held
    gaps = [((a + b * k0) - grid.origin_s, (a + b * k1) - grid.origin_s) for k0, k1 in holes]
    method = "hold" if flag else ("low-pass + cubic" if faster else "cubic")
    return Placed(y, rate, method, off, gaps, bridged)


__all__ = ["RATE_TOL", "LOWPASS", "STOPBAND_DB", "Grid", "Placed", "check_time", "lattice_phase", "make_grid",
           "own_frame", "lowpass", "place"]
