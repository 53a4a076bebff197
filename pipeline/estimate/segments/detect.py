"""Find the piloted 3-2-1-1s in the pitch stick of a whole-flight log (DESIGN.md §1, §4).

:func:`detect_3211` is the detection from the stick (``stick_pitch``) alone.  It returns
candidates (times, pulse unit, amplitude, pulses) and the spans of all other stick activity;
:func:`pipeline.estimate.segments.label.find_segments` turns them into named segments (windows,
flight conditions, the P1 cross-check, manual overrides), with the settings of
:class:`pipeline.estimate.config.SegmentConfig`.  The detection sees the stick on the
log's nominal time grid: a time gap is bridged by interpolation (for the detection only, so
that the 3-2-1-1 is still labelled and the gap's bad span fails it).  Its steps:

1. *trim and noise*: the trim is a long running median; the noise level is the robust spread
   of the first difference.
2. *bursts*: samples off trim by more than the activity threshold, merged across quiet
   stretches shorter than ``merge_quiet_s``.  A burst not part of a segment is neighbouring
   activity that analysis windows must not run into.
3. *pulses*: within a burst, the runs of one sign beyond half the burst's amplitude, their
   boundaries refined to the crossing of the mid level between adjacent plateaus (trim and
   plateau for the first and last pulse), so that finite stick rates do not bias durations.
4. *3-2-1-1 test*: four consecutive pulses of alternating sign, no pause between them,
   durations ``3:2:1:1`` of a unit ``T`` within ``timing_tol``, ``T`` within
   ``[min_pulse_s, max_pulse_s]`` (widened by ``timing_tol``), amplitudes within
   ``amp_ratio_max`` of one another.  Doublets (1:1), single pulses and corrections fail.
5. *edges*: ``start_s`` is the departure from trim before the first pulse (the last sample
   within ``edge_frac`` of the amplitude of trim), ``end_s`` the return to trim after the last.
6. *size*: a 3-2-1-1 under ``min_amp_frac`` of the flight's largest stick input is corrections.

Step 7 (the P1 cross-check), overrides: :mod:`pipeline.estimate.segments.label`; array helpers: :mod:`pipeline.model.sigproc`.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pandas as pd

from ...io.plausibility import GAP_FACTOR
from ...model.sigproc import bridge_gaps, crossing, edge_back, edge_fwd, fill, mask_runs, movavg

if TYPE_CHECKING:
    from ...io.flightlog import Flight
    from ..config import SegmentConfig

log = logging.getLogger(__name__)

#: Nominal pulse durations of a 3-2-1-1, in units of T.
PATTERN: tuple[int, ...] = (3, 2, 1, 1)


@dataclass
class _Pulse:
    i0: int  # first sample beyond threshold
    i1: int  # last sample beyond threshold
    sign: int
    amp: float  # plateau amplitude (|x|, median of the core)
    t0: float = 0.0  # refined start (mid-level crossing)
    t1: float = 0.0  # refined end


@dataclass
class _Burst:
    i0: int
    i1: int
    t0: float  # first departure from trim (edge)
    t1: float  # return to trim


@dataclass
class Candidate:
    """A 3-2-1-1 found in the stick (log time, s; stick units off trim)."""

    start: float  # first departure from trim
    end: float  # return to trim after the last pulse
    T: float  # pulse unit
    amp: float  # mean pulse amplitude
    sign: int  # sign of the first pulse
    pulses: tuple  # (t0, t1) of each of the four pulses
    trim: float  # stick trim before the input
    i0: int  # first sample of the first pulse beyond threshold (an index of Detection.t)
    i1: int  # last sample of the last pulse beyond threshold
    act0: float  # the activity this candidate came from (its burst), for neighbour bookkeeping
    act1: float
    residual: float = math.nan  # rms misfit of the plateaus-and-ramps model, over the amplitude


class Detection(NamedTuple):
    """What :func:`detect_3211` found in one flight."""

    t: np.ndarray  #: log time, s (the log's samples, plus those a time gap lacks on the nominal grid)
    x: np.ndarray  #: smoothed stick minus its trim (the deviation the detection works on)
    candidates: list[Candidate]  #: the 3-2-1-1s, in burst order
    activity: list[tuple[float, float]]  #: (start, end) of the stick activity not in a 3-2-1-1
    threshold: float  #: activity threshold, stick units
    largest: float  #: the flight's largest stick input the thresholds are relative to, stick units


# --------------------------------------------------------------------------- detection steps


def _stick(flight: Flight) -> tuple[np.ndarray, np.ndarray]:
    """``(t, stick)`` the detection works on: the log's, bad stick samples (NaN, beyond the limit)
    interpolated, and the samples a time gap lacks inserted on the nominal grid, interpolated."""
    t = flight.data["time_s"].to_numpy(dtype=float)
    v = flight.data["stick_pitch"].to_numpy(dtype=float)
    spans = [(a, b) for a, b, ch, _ in flight.bad_spans if ch == "stick_pitch"]
    if spans:
        v = np.where(np.any([(t >= a) & (t <= b) for a, b in spans], axis=0), np.nan, v)
    return bridge_gaps(t, fill(v), fs=flight.sample_rate_hz, gap_factor=GAP_FACTOR)


def prepare_stick(flight: Flight, cfg: SegmentConfig, largest_input: float = 0.0):
    """Step 1, trim and noise: ``(t, s, trim, x, xr, sigma, thr, big)``: time (gaps bridged), smoothed stick, trim, smoothed
    and raw deviation from trim, noise level, activity threshold, largest input (99.9 % of |x|, at least ``largest_input``)."""
    t, raw = _stick(flight)
    fs = flight.sample_rate_hz
    s = movavg(raw, max(1, int(round(cfg.smooth_s * fs))))
    n_trim = max(3, int(round(cfg.trim_window_s * fs)) | 1)
    trim = pd.Series(s).rolling(n_trim, center=True, min_periods=1).median().to_numpy()
    x = s - trim
    dr = np.diff(raw)
    sigma = float(np.median(np.abs(dr - np.median(dr))) / 0.6745 / math.sqrt(2.0)) if len(dr) else 0.0
    big = max(float(np.percentile(np.abs(x), 99.9)) if len(x) else 0.0, largest_input)
    thr = max(cfg.noise_k * sigma, cfg.activity_frac * big, cfg.min_activity, 1e-9)
    return t, s, trim, x, raw - trim, sigma, thr, big


def _bursts(t, x, thr, cfg: SegmentConfig, fs: float) -> list[_Burst]:
    """Step 2: the spans of ``|x| > thr``, merged across quiet stretches under ``merge_quiet_s``."""
    active = np.abs(x) > thr
    runs = mask_runs(active)
    merged: list[list[int]] = []
    gap_n = int(round(cfg.merge_quiet_s * fs))
    for i0, i1 in runs:
        if merged and i0 - merged[-1][1] <= gap_n:
            merged[-1][1] = i1
        else:
            merged.append([i0, i1])
    return [_Burst(i0, i1, float(t[i0]), float(t[i1])) for i0, i1 in merged]


def _pulses(t, x, b: _Burst, cfg: SegmentConfig, fs: float) -> list[_Pulse]:
    """Step 3: the runs of one sign beyond ``pulse_frac`` of the burst's amplitude, spikes dropped."""
    xb = x[b.i0:b.i1 + 1]
    amp = float(np.percentile(np.abs(xb), 90))
    if amp <= 0:
        return []
    lvl = cfg.pulse_frac * amp
    sgn = np.where(xb > lvl, 1, np.where(xb < -lvl, -1, 0))
    runs = sorted([i0 + b.i0, i1 + b.i0, s] for s in (1, -1) for i0, i1 in mask_runs(sgn == s))
    # merge same-sign runs separated by a short dip; drop spikes
    merged: list[list[int]] = []
    gap_n = max(1, int(round(0.2 * fs)))
    for r in runs:
        if merged and merged[-1][2] == r[2] and r[0] - merged[-1][1] <= gap_n:
            merged[-1][1] = r[1]
        else:
            merged.append(r)
    min_n = max(1, int(round(cfg.min_run_s * fs)))
    pulses = []
    for i0, i1, s in merged:
        if i1 - i0 + 1 < min_n:
            continue
        core = np.abs(x[i0:i1 + 1])
        pulses.append(_Pulse(i0, i1, int(s), float(np.median(core[core >= np.percentile(core, 25)]))))
    # a spike dropped above may leave same-sign neighbours: merge them again
    out: list[_Pulse] = []
    for p in pulses:
        if out and out[-1].sign == p.sign and p.i0 - out[-1].i1 <= gap_n:
            q = out[-1]
            core = np.abs(x[q.i0:p.i1 + 1])
            out[-1] = _Pulse(q.i0, p.i1, p.sign, float(np.median(core[core >= np.percentile(core, 25)])))
        else:
            out.append(p)
    return out


def _refine(t, x, ps: list[_Pulse]) -> None:
    """Pulse boundaries at mid-level crossings (trim..plateau or plateau..plateau)."""
    for k, p in enumerate(ps):
        prev = ps[k - 1] if k > 0 else None
        nxt = ps[k + 1] if k + 1 < len(ps) else None
        # start
        if prev is not None and prev.sign != p.sign and p.i0 - prev.i1 < 4 * (p.i1 - p.i0 + 1):
            lvl = (prev.sign * prev.amp + p.sign * p.amp) / 2
            p.t0 = crossing(t, x, prev.i1, p.i0, lvl, rising=p.sign > 0)
        else:
            lvl = p.sign * p.amp / 2
            lo = max(0, p.i0 - (p.i1 - p.i0) - 1)
            # last crossing of the half level before i0
            seg = p.sign * (x[lo:p.i0 + 1]) - p.amp / 2
            hit = np.flatnonzero((seg[:-1] < 0) & (seg[1:] >= 0))
            if hit.size:
                j = lo + int(hit[-1])
                a, b = x[j] - lvl, x[j + 1] - lvl
                p.t0 = float(t[j] + (a / (a - b) if a != b else 0.0) * (t[j + 1] - t[j]))
            else:
                p.t0 = float(t[p.i0])
        # end
        if nxt is not None and nxt.sign != p.sign and nxt.i0 - p.i1 < 4 * (p.i1 - p.i0 + 1):
            lvl = (nxt.sign * nxt.amp + p.sign * p.amp) / 2
            p.t1 = crossing(t, x, p.i1, nxt.i0, lvl, rising=p.sign < 0)
        else:
            lvl = p.sign * p.amp / 2
            hi = min(len(x) - 1, p.i1 + (p.i1 - p.i0) + 1)
            p.t1 = crossing(t, x, p.i1, hi, lvl, rising=p.sign < 0)
            if p.t1 == float(t[p.i1]):
                p.t1 = float(t[min(p.i1 + 1, len(t) - 1)])


def _score_3211(ps: list[_Pulse], k: int, cfg: SegmentConfig, x, t) -> tuple[float, float] | None:
    """(score, T) if pulses k..k+3 form a 3-2-1-1, else None (reason logged)."""
    q = ps[k:k + 4]
    if len(q) < 4:
        return None
    if any(q[i].sign == q[i + 1].sign for i in range(3)):
        return None
    T = (q[-1].t1 - q[0].t0) / sum(PATTERN)
    tol = cfg.timing_tol
    if not (cfg.min_pulse_s * (1 - tol) <= T <= cfg.max_pulse_s * (1 + tol)):
        return None
    errs = [abs((p.t1 - p.t0) / (r * T) - 1.0) for p, r in zip(q, PATTERN)]
    if max(errs) > tol:
        return None
    # no pause at trim between pulses (the boundaries are adjacent crossings)
    for a, b in zip(q[:-1], q[1:]):
        quiet = t[b.i0] - t[a.i1]
        if quiet > cfg.max_pause_frac * T + 0.3:
            return None
    amps = np.array([p.amp for p in q])
    if amps.max() / max(amps.min(), 1e-12) > cfg.amp_ratio_max:
        return None
    return float(np.max(errs) + 0.1 * np.log(amps.max() / amps.min())), float(T)


def _shape(t, xr, q: list[_Pulse], T: float, fs: float) -> tuple[float, float]:
    """(residual, ramp) of the rate-limited square-wave model through pulses ``q``.

    ``residual``: rms of stick minus model over the input, over the mean amplitude.
    ``ramp``: longest level-change time (swing / stick rate at the crossing), in units of T.
    A piloted input is plateaus joined by quick ramps; smooth corrections are neither.
    """
    levels = [0.0] + [p.sign * p.amp for p in q] + [0.0]
    bnd = [q[0].t0] + [p.t1 for p in q]
    w = max(2, int(round(0.1 * fs)))
    bt, bv, ramps = [], [], []
    for k, b in enumerate(bnd):
        i = int(np.clip(np.searchsorted(t, b), 1, len(t) - 1))
        lo, hi = max(0, i - w), min(len(xr) - 1, i + w)
        slope = float(np.max(np.abs(np.diff(xr[lo:hi + 1])))) * fs if hi > lo else 0.0
        swing = abs(levels[k + 1] - levels[k])
        r = swing / slope if slope > 0 else math.inf
        ramps.append(r)
        lim = min([bnd[k] - bnd[k - 1] if k > 0 else math.inf, bnd[k + 1] - bnd[k] if k + 1 < len(bnd) else math.inf])
        r = min(r, lim)
        bt += [b - r / 2, b + r / 2]
        bv += [levels[k], levels[k + 1]]
    m = (t >= bnd[0] - 0.5) & (t <= bnd[-1] + 0.5)
    model = np.interp(t[m], np.array(bt), np.array(bv))
    amp = float(np.mean([p.amp for p in q]))
    res = float(np.sqrt(np.mean((xr[m] - model) ** 2))) / amp if amp > 0 else math.inf
    return res, max(ramps) / T


# --------------------------------------------------------------------------- one burst, and the entry


def _burst_pulses(t, x, b: _Burst, cfg: SegmentConfig, fs: float) -> list[_Pulse]:
    """The pulses of burst ``b``, their boundaries refined (step 3)."""
    ps = _pulses(t, x, b, cfg, fs)
    for p in ps:
        p.t0, p.t1 = float(t[p.i0]), float(t[p.i1])
    _refine(t, x, ps)
    return ps


def _find_3211s(t, x, xr, ps: list[_Pulse], cfg: SegmentConfig, fs: float, path) -> list[tuple[int, float, float]]:
    """The 3-2-1-1s among the refined pulses ``ps`` of one burst (step 4), scanned left to right.

    ``t``, ``x``, ``xr``: time, smoothed and raw stick deviation from trim; ``path`` names the
    log in the debug messages.  Returns ``(k, T, residual)`` per 3-2-1-1 (index of its first
    pulse in ``ps``, pulse unit, shape residual), non-overlapping, in order.
    """
    found = []
    k = 0
    while k + 4 <= len(ps):
        best = None
        sc = _score_3211(ps, k, cfg, x, t)
        if sc is not None:
            res = _shape(t, xr, ps[k:k + 4], sc[1], fs)[0]
            if res <= cfg.max_residual:
                best = ((sc[0] + res, sc[1], res), k)
            else:
                log.debug("%s: t=%.2f s: 3-2-1-1 timing but not plateaus (residual %.2f): corrections?",
                          path, ps[k].t0, res)
        if best is None:
            k += 1
            continue
        # prefer a better-scoring overlapping alternative starting one later
        alt = _score_3211(ps, k + 1, cfg, x, t) if k + 5 <= len(ps) else None
        if alt is not None:
            ares = _shape(t, xr, ps[k + 1:k + 5], alt[1], fs)[0]
            if ares <= cfg.max_residual and alt[0] + ares < best[0][0]:
                k += 1
                continue
        found.append((k, best[0][1], best[0][2]))
        k += 4
    return found


def _edges(t, x, xr, ps: list[_Pulse], k: int, used_until: int, lvl: float, cfg: SegmentConfig,
           edge_n: int) -> tuple[float, float]:
    """Start and end (departure from / return to trim, at level ``lvl``) of the 3-2-1-1 ``ps[k:k+4]``.

    Step 5: searched at most ``edge_n`` samples back, not before ``used_until`` (the end of the
    burst's previous 3-2-1-1), and at most ``edge_n`` samples forward, not past the next pulse.
    """
    q = ps[k:k + 4]
    lo = max(used_until, q[0].i0 - edge_n, 0)
    start = edge_back(t, xr, q[0].i0, q[0].sign, lvl, lo)
    hi = min(len(x) - 1, q[-1].i1 + edge_n)
    if k + 4 < len(ps):
        hi = min(hi, ps[k + 4].i0)
    end = edge_fwd(t, xr, q[-1].i1, q[-1].sign, lvl, hi)
    # the edge level is crossed a little after the stick leaves trim: extrapolate the ramp
    # (edge level -> mid level) back to trim, at most a quarter of that ramp time
    f = cfg.edge_frac / max(0.5 - cfg.edge_frac, 1e-6)
    if q[0].t0 > start:
        start -= min(f, 0.25) * (q[0].t0 - start)
    if end > q[-1].t1:
        end += min(f, 0.25) * (end - q[-1].t1)
    return start, end


def _burst_candidates(t, s, x, xr, b: _Burst, ps: list[_Pulse], found, cfg: SegmentConfig, fs: float,
                      edge_n: int) -> tuple[list[Candidate], list[tuple[float, float]]]:
    """``(candidates, activity)`` of one burst: a :class:`Candidate` per 3-2-1-1 of ``found``,
    and the spans of the burst's pulses before, between and after them (neighbouring activity)."""
    cands: list[Candidate] = []
    activity: list[tuple[float, float]] = []
    used_until = b.i0
    for k, T, res in found:
        q = ps[k:k + 4]
        amp = float(np.mean([p.amp for p in q]))
        start, end = _edges(t, x, xr, ps, k, used_until, cfg.edge_frac * amp, cfg, edge_n)
        i0 = int(np.searchsorted(t, start))
        pre = slice(max(0, i0 - int(2 * fs)), max(i0, 1))
        stick_trim = float(np.median(s[pre]))
        cands.append(Candidate(start, end, T, amp, q[0].sign, tuple((p.t0, p.t1) for p in q), stick_trim,
                               q[0].i0, q[-1].i1, b.t0, b.t1, res))
        # activity in the same burst before / after the 3-2-1-1 is neighbouring activity
        if q[0].i0 > used_until and k > 0:
            activity.append((float(t[ps[0].i0]) if used_until == b.i0 else float(t[used_until]),
                             float(t[ps[k - 1].i1])))
        used_until = q[-1].i1 + 1
    last_k = found[-1][0] + 4
    if last_k < len(ps):
        activity.append((float(t[ps[last_k].i0]), b.t1))
    return cands, activity


def detect_3211(flight: Flight, cfg: SegmentConfig, *, largest_input: float = 0.0) -> Detection:
    """Every 3-2-1-1 in the pitch stick of ``flight`` (steps 1-5 of the module docstring).

    Parameters
    ----------
    flight : pipeline.io.flightlog.Flight
        The whole-flight log.
    cfg : SegmentConfig
        Detection settings.
    largest_input : float
        Floor on the flight's largest stick input (a live view's buffer may have lost it), stick units.

    Returns
    -------
    Detection
        The candidates in time order and the other stick activity.
    """
    t, s, trim, x, xr, sigma, thr, big = prepare_stick(flight, cfg, largest_input)
    fs, edge_n = flight.sample_rate_hz, max(1, int(round(3.0 * flight.sample_rate_hz)))
    cands: list[Candidate] = []
    activity: list[tuple[float, float]] = []  # spans of stick activity not in a segment
    for b in _bursts(t, x, thr, cfg, fs):
        ps = _burst_pulses(t, x, b, cfg, fs)
        found = _find_3211s(t, x, xr, ps, cfg, fs, flight.path)
        if not found:
            activity.append((b.t0, b.t1))
            if len(ps) >= 3:
                log.debug("%s: stick activity t=%.2f..%.2f s (%d pulses) is not a 3-2-1-1",
                          flight.path, b.t0, b.t1, len(ps))
            continue
        burst_cands, burst_activity = _burst_candidates(t, s, x, xr, b, ps, found, cfg, fs, edge_n)
        small = [c for c in burst_cands if c.amp < cfg.min_amp_frac * big]  # step 6: the pilot's corrections
        for c in small:
            log.debug("%s: t=%.2f s: a 3-2-1-1 shape of amplitude %.3f < min_amp_frac x %.3f (the flight's "
                      "largest input): corrections", flight.path, c.start, c.amp, big)
        cands += [c for c in burst_cands if c not in small]
        activity += burst_activity + [(c.start, c.end) for c in small]
    return Detection(t, x, cands, activity, thr, big)
