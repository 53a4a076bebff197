"""Label the piloted 3-2-1-1 segments of a flight (DESIGN.md §1, §4).

:func:`find_segments` finds every hand-flown 3-2-1-1 in the pitch stick of a whole-flight
log and returns them as :class:`Segment` objects, named ``F<flight>_seg<n>`` in time order.

Detection, from the stick (``stick_pitch``), P1 as a cross-check:

1. *trim and noise*: the stick's trim is a long running median; the noise level is the
   robust spread of the first difference.
2. *bursts*: samples off trim by more than the activity threshold, merged across quiet
   stretches shorter than ``SegmentConfig.merge_quiet_s``.  A burst is "stick activity";
   every burst that is not part of a segment is neighbouring activity that analysis
   windows must not run into.
3. *pulses*: within a burst, the runs of one sign beyond half the burst's amplitude.  Pulse
   boundaries are refined to the crossing of the mid level between adjacent plateaus
   (between trim and the plateau for the first and last pulse), so that finite stick
   rates do not bias the durations.
4. *3-2-1-1 test*: four consecutive pulses of alternating sign, no pause between them,
   durations ``3:2:1:1`` of a unit ``T`` within ``timing_tol``, ``T`` within
   ``[min_pulse_s, max_pulse_s]`` (widened by ``timing_tol``), amplitudes within
   ``amp_ratio_max`` of one another.  Doublets (1:1), single pulses and corrections fail.
5. *edges*: ``start_s`` is the first departure from trim before the first pulse (the last
   sample within ``edge_frac`` of the amplitude of trim), ``end_s`` the return to trim after
   the last pulse.
6. *cross-check*: P1 must follow the stick over the segment (correlation); a segment where
   it does not is kept but flagged, and its ``problem`` set.

Then the optional manual override file ``<overrides_dir>/flight_<NNN>.toml`` is applied (the
format is documented in ``configs/segments/README.md``): ``[[add]]``, ``[[drop]]``,
``[[retime]]``.  ``drop`` and ``retime`` name segments by their *detected* names; after the
overrides, all segments are renumbered in time order, so the final names are those of the
list returned (and of every report).
"""
from __future__ import annotations

import logging
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..io.flightlog import Flight
from ..errors import SegmentOverrideError

log = logging.getLogger(__name__)

#: Nominal pulse durations of a 3-2-1-1, in units of T.
PATTERN: tuple[int, ...] = (3, 2, 1, 1)




@dataclass(frozen=True)
class SegmentConfig:
    """Detection settings of :func:`find_segments`.  Times in s, fractions of amplitude."""

    pre_s: float = 3.0  #: trim before the input included in the analysis window
    post_s: float = 9.0  #: settling after the input included in the analysis window
    min_pulse_s: float = 0.5  #: smallest nominal pulse unit T (the 1 of 3-2-1-1)
    max_pulse_s: float = 2.0  #: largest nominal pulse unit T
    timing_tol: float = 0.4  #: accepted relative error of each pulse duration vs r_i*T (pilot timing errors ~25 %)
    amp_ratio_max: float = 3.0  #: largest ratio between pulse amplitudes of one 3-2-1-1
    max_pause_frac: float = 0.5  #: longest pause near trim between two pulses, in units of T
    noise_k: float = 6.0  #: activity threshold: at least noise_k x the stick noise level
    activity_frac: float = 0.08  #: ... and at least this fraction of the flight's largest stick input
    min_activity: float = 0.0  #: ... and at least this (stick units); 0: no absolute floor
    pulse_frac: float = 0.3  #: a pulse is a run beyond this fraction of the burst amplitude
    edge_frac: float = 0.1  #: departure / return to trim: within this fraction of the amplitude of trim
    merge_quiet_s: float = 1.0  #: activity separated by less quiet than this is one burst
    min_run_s: float = 0.12  #: runs shorter than this are spikes, not pulses
    smooth_s: float = 0.05  #: moving-average length applied to the stick before detection
    trim_window_s: float = 30.0  #: running-median length used for the stick trim
    p1_min_corr: float = 0.8  #: P1 cross-check: smallest |correlation| of P1 with the stick over the segment
    neighbour_margin_s: float = 0.0  #: windows stop this long before neighbouring stick activity
    max_residual: float = 0.15  #: largest rms misfit of the plateaus-and-ramps model, over the amplitude


@dataclass(frozen=True)
class Segment:
    """A labelled 3-2-1-1 and its analysis window (log time, s)."""

    name: str  #: "F8_seg4" (final name, after overrides)
    start_s: float  #: first departure from trim
    end_s: float  #: return to trim after the last pulse
    win_start_s: float  #: analysis window start (start_s - pre_s, truncated)
    win_end_s: float  #: analysis window end (end_s + post_s, truncated)
    pulse_s: float  #: estimated pulse unit T
    amplitude: float  #: mean pulse amplitude, stick units (off trim)
    mach: float  #: mean over the window
    alt_ft: float  #: mean over the window
    gear_down: bool  #: majority over the window (see flags if it changes)
    origin: str = "detected"  #: "detected" | "override"
    sign: int = 1  #: sign of the first pulse (+1 / -1)
    pulses: tuple[tuple[float, float], ...] = ()  #: (start, end) of each of the four pulses (mid-level crossings)
    stick_trim: float = 0.0  #: stick trim before the input
    flags: tuple[str, ...] = ()  #: remarks (gear change, truncated window, P1 mismatch, replaced segment...)
    problem: str | None = None  #: a reason the segment cannot be analysed (bad span in the window, ...), else None
    detected_name: str | None = None  #: the detection name before overrides / renumbering
    residual: float = math.nan  #: rms misfit of the plateaus-and-ramps model over the amplitude (detected only)

    @property
    def duration_s(self) -> float:
        """Length of the analysis window."""
        return self.win_end_s - self.win_start_s

    @property
    def ok(self) -> bool:
        return self.problem is None


# --------------------------------------------------------------------------- signal helpers


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    if not mask.any():
        return []
    m = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist()))


def _fill(v: np.ndarray) -> np.ndarray:
    """Linear interpolation over non-finite samples (edges held)."""
    v = np.asarray(v, dtype=float)
    ok = np.isfinite(v)
    if ok.all() or not ok.any():
        return np.where(ok, v, 0.0) if not ok.any() else v
    idx = np.arange(len(v))
    return np.interp(idx, idx[ok], v[ok])


def _movavg(v: np.ndarray, n: int) -> np.ndarray:
    if n <= 1:
        return v
    k = np.ones(n) / n
    pad = n // 2
    vp = np.pad(v, (pad, n - 1 - pad), mode="edge")
    return np.convolve(vp, k, mode="valid")


def _crossing(t: np.ndarray, x: np.ndarray, i0: int, i1: int, level: float, rising: bool) -> float:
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


# --------------------------------------------------------------------------- detection


def _prepare(flight: Flight, cfg: SegmentConfig):
    d = flight.data
    t = d["time_s"].to_numpy(dtype=float)
    fs = flight.sample_rate_hz
    raw = _fill(d["stick_pitch"].to_numpy(dtype=float))
    s = _movavg(raw, max(1, int(round(cfg.smooth_s * fs))))
    n_trim = max(3, int(round(cfg.trim_window_s * fs)) | 1)
    trim = pd.Series(s).rolling(n_trim, center=True, min_periods=1).median().to_numpy()
    x = s - trim
    dr = np.diff(raw)
    sigma = float(np.median(np.abs(dr - np.median(dr))) / 0.6745 / math.sqrt(2.0)) if len(dr) else 0.0
    big = float(np.percentile(np.abs(x), 99.9)) if len(x) else 0.0
    thr = max(cfg.noise_k * sigma, cfg.activity_frac * big, cfg.min_activity, 1e-9)
    return t, s, trim, x, raw - trim, sigma, thr


def _bursts(t, x, thr, cfg: SegmentConfig, fs: float) -> list[_Burst]:
    active = np.abs(x) > thr
    runs = _runs(active)
    merged: list[list[int]] = []
    gap_n = int(round(cfg.merge_quiet_s * fs))
    for i0, i1 in runs:
        if merged and i0 - merged[-1][1] <= gap_n:
            merged[-1][1] = i1
        else:
            merged.append([i0, i1])
    out = []
    for i0, i1 in merged:
        out.append(_Burst(i0, i1, float(t[i0]), float(t[i1])))
    return out


def _pulses(t, x, b: _Burst, cfg: SegmentConfig, fs: float) -> list[_Pulse]:
    xb = x[b.i0:b.i1 + 1]
    amp = float(np.percentile(np.abs(xb), 90))
    if amp <= 0:
        return []
    lvl = cfg.pulse_frac * amp
    sgn = np.where(xb > lvl, 1, np.where(xb < -lvl, -1, 0))
    runs = []
    for s in (1, -1):
        for i0, i1 in _runs(sgn == s):
            runs.append([i0 + b.i0, i1 + b.i0, s])
    runs.sort()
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
            p.t0 = _crossing(t, x, prev.i1, p.i0, lvl, rising=p.sign > 0)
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
            p.t1 = _crossing(t, x, p.i1, nxt.i0, lvl, rising=p.sign < 0)
        else:
            lvl = p.sign * p.amp / 2
            hi = min(len(x) - 1, p.i1 + (p.i1 - p.i0) + 1)
            p.t1 = _crossing(t, x, p.i1, hi, lvl, rising=p.sign < 0)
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
    errs = []
    for p, r in zip(q, PATTERN):
        e = (p.t1 - p.t0) / (r * T) - 1.0
        if abs(e) > tol:
            return None
        errs.append(abs(e))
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


def _edge_back(t, x, i: int, sign: int, level: float, lo: int) -> float:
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


def _edge_fwd(t, x, i: int, sign: int, level: float, hi: int) -> float:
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


@dataclass
class _Cand:
    start: float
    end: float
    T: float
    amp: float
    sign: int
    pulses: tuple
    trim: float
    i0: int
    i1: int
    act0: float  # the activity this candidate came from (its burst), for neighbour bookkeeping
    act1: float
    residual: float = math.nan


def _detect(flight: Flight, cfg: SegmentConfig):
    t, s, trim, x, xr, sigma, thr = _prepare(flight, cfg)
    fs = flight.sample_rate_hz
    bursts = _bursts(t, x, thr, cfg, fs)
    cands: list[_Cand] = []
    activity: list[tuple[float, float]] = []  # spans of stick activity not in a segment
    edge_n = max(1, int(round(3.0 * fs)))
    for b in bursts:
        ps = _pulses(t, x, b, cfg, fs)
        for p in ps:
            p.t0, p.t1 = float(t[p.i0]), float(t[p.i1])
        _refine(t, x, ps)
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
                              flight.path, ps[k].t0, res)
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
        if not found:
            activity.append((b.t0, b.t1))
            if len(ps) >= 3:
                log.debug("%s: stick activity t=%.2f..%.2f s (%d pulses) is not a 3-2-1-1",
                          flight.path, b.t0, b.t1, len(ps))
            continue
        used_until = b.i0
        for k, T, res in found:
            q = ps[k:k + 4]
            amp = float(np.mean([p.amp for p in q]))
            lvl = cfg.edge_frac * amp
            lo = max(used_until, q[0].i0 - edge_n, 0)
            start = _edge_back(t, xr, q[0].i0, q[0].sign, lvl, lo)
            hi = min(len(x) - 1, q[-1].i1 + edge_n)
            if k + 4 < len(ps):
                hi = min(hi, ps[k + 4].i0)
            end = _edge_fwd(t, xr, q[-1].i1, q[-1].sign, lvl, hi)
            # the edge level is crossed a little after the stick leaves trim: extrapolate the ramp
            # (edge level -> mid level) back to trim, at most a quarter of that ramp time
            f = cfg.edge_frac / max(0.5 - cfg.edge_frac, 1e-6)
            if q[0].t0 > start:
                start -= min(f, 0.25) * (q[0].t0 - start)
            if end > q[-1].t1:
                end += min(f, 0.25) * (end - q[-1].t1)
            i0 = int(np.searchsorted(t, start))
            pre = slice(max(0, i0 - int(2 * fs)), max(i0, 1))
            stick_trim = float(np.median(s[pre]))
            cands.append(_Cand(start, end, T, amp, q[0].sign, tuple((p.t0, p.t1) for p in q), stick_trim,
                               q[0].i0, q[-1].i1, b.t0, b.t1, res))
            # activity in the same burst before / after the 3-2-1-1 is neighbouring activity
            if q[0].i0 > used_until and k > 0:
                activity.append((float(t[ps[0].i0]) if used_until == b.i0 else float(t[used_until]),
                                 float(t[ps[k - 1].i1])))
            used_until = q[-1].i1 + 1
        last_k = found[-1][0] + 4
        if last_k < len(ps):
            activity.append((float(t[ps[last_k].i0]), b.t1))
    return t, x, cands, activity, thr


def _window(start, end, others: list[tuple[float, float]], t0: float, t1: float, cfg: SegmentConfig,
            flags: list[str]):
    ws, we = start - cfg.pre_s, end + cfg.post_s
    m = cfg.neighbour_margin_s
    for a, b in others:
        if b < start and b + m > ws:
            ws = b + m
        if a > end and a - m < we:
            we = a - m
    if ws > start - cfg.pre_s + 1e-6:
        flags.append(f"window start truncated to t={ws:.2f} s by neighbouring stick activity")
    if we < end + cfg.post_s - 1e-6:
        flags.append(f"window end truncated to t={we:.2f} s by neighbouring stick activity")
    if ws < t0:
        ws = t0
        flags.append("window start truncated at the start of the log")
    if we > t1:
        we = t1
        flags.append("window end truncated at the end of the log")
    return max(ws, t0), min(we, t1)


def _conditions(flight: Flight, ws: float, we: float, flags: list[str]):
    w = flight.window(ws, we)
    mach = float(np.nanmean(w["mach"].to_numpy(dtype=float))) if len(w) else math.nan
    alt = float(np.nanmean(w["alt_ft"].to_numpy(dtype=float))) if len(w) else math.nan
    g = w["gear_down"].to_numpy(dtype=bool) if len(w) else np.array([False])
    gear = bool(g.mean() > 0.5)
    if g.any() and not g.all():
        flags.append(f"gear changes within the window ({100 * g.mean():.0f} % of it down)")
    return mach, alt, gear


def _p1_check(flight: Flight, start: float, end: float, cfg: SegmentConfig) -> str | None:
    w = flight.window(start, end + 0.3)
    if len(w) < 8:
        return None
    a = w["stick_pitch"].to_numpy(dtype=float)
    b = w["p1_deg"].to_numpy(dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 8 or np.std(a[ok]) == 0:
        return None
    if np.std(b[ok]) == 0:
        return "P1 does not follow the stick (P1 constant)"
    c = float(np.corrcoef(a[ok], b[ok])[0, 1])
    if abs(c) < cfg.p1_min_corr:
        return f"P1 does not follow the stick (correlation {c:.2f})"
    return None


def _stick_stats(t, x, start, end) -> tuple[float, float, int]:
    """Amplitude, T and sign of a (manually given) 3-2-1-1 from the stick deviation."""
    m = (t >= start) & (t <= end)
    xs = x[m]
    if not xs.size:
        return math.nan, (end - start) / 7, 1
    a = np.abs(xs)
    big = a >= 0.5 * a.max() if a.max() > 0 else np.ones_like(a, dtype=bool)
    amp = float(np.median(a[big]))
    first = xs[np.flatnonzero(big)[0]] if big.any() else 1.0
    return amp, (end - start) / sum(PATTERN), 1 if first >= 0 else -1


# --------------------------------------------------------------------------- overrides


_ADD_KEYS = {"start_s", "end_s", "win_start_s", "win_end_s", "reason", "name"}
_DROP_KEYS = {"name", "reason"}
_RETIME_KEYS = {"name", "start_s", "end_s", "win_start_s", "win_end_s", "reason"}


def override_path(flight: int, overrides_dir="configs/segments") -> Path:
    """``<overrides_dir>/flight_<NNN>.toml``."""
    return Path(overrides_dir) / f"flight_{int(flight):03d}.toml"


def load_overrides(path: Path, flight: int | None = None) -> dict[str, list[dict]]:
    """Read and validate an override file; ``{"add": [...], "drop": [...], "retime": [...]}``."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SegmentOverrideError(f"{path}: cannot read segment override file: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise SegmentOverrideError(f"{path}: not valid TOML: {exc}") from exc
    unknown = set(raw) - {"add", "drop", "retime", "flight", "comment"}
    if unknown:
        raise SegmentOverrideError(
            f"{path}: unknown key(s) {', '.join(sorted(unknown))} (expected [[add]], [[drop]], [[retime]], "
            f"optional flight, comment)")
    if "flight" in raw:
        fl = raw["flight"]
        if isinstance(fl, bool) or not isinstance(fl, int):
            raise SegmentOverrideError(f"{path}: 'flight' must be an integer, got {fl!r}")
        if flight is not None and fl != flight:
            raise SegmentOverrideError(f"{path}: 'flight' = {fl} but the log is flight {flight}")
    out: dict[str, list[dict]] = {}
    for sect, keys, need in (("add", _ADD_KEYS, ("start_s", "end_s")), ("drop", _DROP_KEYS, ("name",)),
                             ("retime", _RETIME_KEYS, ("name", "start_s", "end_s"))):
        items = raw.get(sect, [])
        if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
            raise SegmentOverrideError(f"{path}: '{sect}' must be an array of tables ([[{sect}]])")
        checked = []
        for n, it in enumerate(items):
            where = f"{sect}[{n}]"
            bad = set(it) - keys
            if bad:
                raise SegmentOverrideError(
                    f"{path}: unknown key(s) in '{where}': {', '.join(sorted(bad))} (expected {', '.join(sorted(keys))})")
            for k in need:
                if k not in it:
                    raise SegmentOverrideError(f"{path}: missing key '{where}.{k}'")
            for k, v in it.items():
                if k.endswith("_s"):
                    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                        raise SegmentOverrideError(f"{path}: '{where}.{k}' must be a finite number (s), got {v!r}")
                elif not isinstance(v, str):
                    raise SegmentOverrideError(f"{path}: '{where}.{k}' must be a string, got {v!r}")
            if "start_s" in it and it["end_s"] <= it["start_s"]:
                raise SegmentOverrideError(f"{path}: '{where}': end_s ({it['end_s']}) must be after start_s ({it['start_s']})")
            if "win_start_s" in it and it["win_start_s"] > it["start_s"]:
                raise SegmentOverrideError(f"{path}: '{where}.win_start_s' must be <= start_s")
            if "win_end_s" in it and it["win_end_s"] < it["end_s"]:
                raise SegmentOverrideError(f"{path}: '{where}.win_end_s' must be >= end_s")
            checked.append(dict(it))
        out[sect] = checked
    return out


# --------------------------------------------------------------------------- main entry


def find_segments(flight: Flight, *, config: SegmentConfig = SegmentConfig(),
                  overrides_dir="configs/segments") -> list[Segment]:
    """Every piloted 3-2-1-1 of ``flight``, overrides applied, named ``F<flight>_seg<n>`` in time order.

    ``overrides_dir=None`` ignores override files.  Each segment's ``problem`` is set when a
    bad span of the log (NaN run, gap) overlaps its analysis window, or P1 does not follow the
    stick: that segment fails, the others go on.

    Raises
    ------
    SegmentOverrideError
        If the override file exists but is invalid (file and key named).
    """
    cfg = config
    t, x, cands, activity, _ = _detect(flight, cfg)
    t0, t1 = float(t[0]), float(t[-1])
    fno = flight.flight

    # detected list, with detection names
    items = []  # dicts: start, end, T, amp, sign, pulses, trim, origin, win, flags, detected_name
    for n, c in enumerate(sorted(cands, key=lambda c: c.start), start=1):
        items.append(dict(start=c.start, end=c.end, T=c.T, amp=c.amp, sign=c.sign, pulses=c.pulses,
                          trim=c.trim, origin="detected", win=(None, None), flags=[], residual=c.residual,
                          detected_name=f"F{fno}_seg{n}"))

    if overrides_dir is not None:
        p = override_path(fno, overrides_dir)
        if p.is_file():
            ov = load_overrides(p, fno)
            by_name = {it["detected_name"]: it for it in items}
            for sect in ("drop", "retime"):
                for n, o in enumerate(ov[sect]):
                    if o["name"] not in by_name:
                        raise SegmentOverrideError(
                            f"{p}: '{sect}[{n}].name' = {o['name']!r} is not a detected segment of flight {fno} "
                            f"(detected: {', '.join(by_name) or 'none'})")
            dropped = {o["name"] for o in ov["drop"]}
            for o in ov["retime"]:
                it = by_name[o["name"]]
                amp, T, sign = _stick_stats(t, x, o["start_s"], o["end_s"])
                it.update(start=float(o["start_s"]), end=float(o["end_s"]), T=T, amp=amp, sign=sign, pulses=(),
                          residual=math.nan,
                          origin="override", win=(o.get("win_start_s"), o.get("win_end_s")))
                it["flags"].append(f"retimed by {p}" + (f": {o['reason']}" if "reason" in o else ""))
            items = [it for it in items if it["detected_name"] not in dropped]
            for n, o in enumerate(ov["add"]):
                a, b = float(o["start_s"]), float(o["end_s"])
                if b < t0 or a > t1:
                    raise SegmentOverrideError(f"{p}: 'add[{n}]' ({a}..{b} s) is outside the log ({t0:.3f}..{t1:.3f} s)")
                replaced = [it for it in items if it["start"] < b and it["end"] > a]
                items = [it for it in items if it not in replaced]
                amp, T, sign = _stick_stats(t, x, a, b)
                fl = [f"added by {p}" + (f": {o['reason']}" if "reason" in o else "")]
                fl += [f"replaces detected {it['detected_name']}" for it in replaced]
                items.append(dict(start=a, end=b, T=T, amp=amp, sign=sign, pulses=(), trim=math.nan,
                                  origin="override", win=(o.get("win_start_s"), o.get("win_end_s")), flags=fl,
                                  detected_name=None))

    items.sort(key=lambda it: it["start"])
    # neighbouring activity for each segment: non-segment bursts and the other segments
    seg_spans = [(it["start"], it["end"]) for it in items]
    out = []
    for n, it in enumerate(items, start=1):
        flags = list(it["flags"])
        others = [(a, b) for a, b in activity if not (a < it["end"] and b > it["start"])]
        others += [sp for j, sp in enumerate(seg_spans) if j != n - 1]
        ws, we = _window(it["start"], it["end"], others, t0, t1, cfg, flags)
        if it["win"][0] is not None:
            ws = float(it["win"][0])
        if it["win"][1] is not None:
            we = float(it["win"][1])
        mach, alt, gear = _conditions(flight, ws, we, flags)
        problem = flight.span_is_clean(ws, we)
        p1 = _p1_check(flight, it["start"], it["end"], cfg)
        if p1:
            flags.append(p1)
            problem = problem or f"{flight.path}: t={it['start']:.3f}..{it['end']:.3f} s: {p1}"
        trim = it["trim"]
        if not math.isfinite(trim):
            i0 = int(np.searchsorted(t, it["start"]))
            seg = flight.data["stick_pitch"].to_numpy(dtype=float)[max(0, i0 - int(2 * flight.sample_rate_hz)):max(i0, 1)]
            trim = float(np.nanmedian(seg)) if np.isfinite(seg).any() else math.nan
        out.append(Segment(
            name=f"F{fno}_seg{n}", start_s=float(it["start"]), end_s=float(it["end"]),
            win_start_s=float(ws), win_end_s=float(we), pulse_s=float(it["T"]), amplitude=float(it["amp"]),
            mach=mach, alt_ft=alt, gear_down=gear, origin=it["origin"], sign=int(it["sign"]),
            pulses=tuple(it["pulses"]), stick_trim=trim, flags=tuple(flags), problem=problem,
            detected_name=it["detected_name"], residual=float(it.get("residual", math.nan))))
    return out


def segment_data(flight: Flight, seg: Segment) -> pd.DataFrame:
    """The log rows of the segment's analysis window."""
    return flight.window(seg.win_start_s, seg.win_end_s)

