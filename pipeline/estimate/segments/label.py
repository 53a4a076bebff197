"""Label the piloted 3-2-1-1 segments of a flight (DESIGN.md §1, §4).

:func:`find_segments` finds every hand-flown 3-2-1-1 in the pitch stick of a whole-flight
log and returns them as :class:`Segment` objects, named ``F<flight>_seg<n>`` in time order.

Detection is from the stick (``stick_pitch``), P1 as a cross-check.  Steps 1-5 (trim and
noise, bursts, pulses, the 3-2-1-1 test, edges) are :mod:`pipeline.estimate.segments.detect`; this
module adds, for each 3-2-1-1 found:

6. *cross-check*: P1 must follow the stick over the segment (correlation); a segment where
   it does not is kept but flagged, and its ``problem`` set.

and its analysis window (``pre_s`` before, ``post_s`` after, truncated at neighbouring stick
activity and at the ends of the log) and flight conditions over that window.

Then the optional manual override file ``<overrides_dir>/flight_<NNN>.toml`` is applied (the
format is documented in ``configs/segments/README.md`` and read by
:mod:`pipeline.io.overrides`): ``[[add]]``, ``[[drop]]``, ``[[retime]]``.  ``drop`` and
``retime`` name segments by their *detected* names; after the overrides, all segments are
renumbered in time order, so the final names are those of the list returned (and of every
report).

The ``[segments]`` settings table, :class:`SegmentConfig`, is defined in :mod:`pipeline.estimate.config`
(importable without numpy or scipy, for :mod:`pipeline.settings`) and re-exported here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import SegmentOverrideError
from ...io.flightlog import Flight
from ...io.overrides import load_overrides, override_path
from ..config import SegmentConfig
from ...model.sigproc import mask_runs
from .detect import PATTERN, Candidate, detect_3211, prepare_stick

__all__ = ["PATTERN", "Segment", "SegmentConfig", "SegmentOverrideError", "find_segments", "largest_input", "load_overrides",
           "override_path"]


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
    #: the window cut short of ``pre_s`` / ``post_s`` by the start or end of the log, in words (None: not cut);
    #: the estimates then carry the note ``window cut`` (never cleared, batch and live alike)
    cut: str | None = None

    @property
    def duration_s(self) -> float:
        """Length of the analysis window."""
        return self.win_end_s - self.win_start_s

    @property
    def ok(self) -> bool:
        return self.problem is None


# --------------------------------------------------------------------------- window, conditions, P1


def _window(start, end, others: list[tuple[float, float]], t0: float, t1: float, cfg: SegmentConfig,
            flags: list[str], cut: list[str]):
    """Analysis window ``(ws, we)``: ``pre_s`` / ``post_s`` around the input, stopped short of the
    neighbouring activity ``others`` and at the ends ``t0``, ``t1`` of the log (each truncation flagged; a cut
    by the log's ends also said in ``cut``: the log has less than the window needs, which a neighbouring
    input's margin does not make)."""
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
        flags.append("window start truncated at the start of the log")
        cut.append(f"the log starts {start - t0:.2f} s before the input (the window needs [segments] pre_s = "
                   f"{cfg.pre_s:.2f} s)")
        ws = t0
    if we > t1:
        flags.append("window end truncated at the end of the log")
        cut.append(f"the log ends {t1 - end:.2f} s after the input (the window needs [segments] post_s = "
                   f"{cfg.post_s:.2f} s of settling)")
        we = t1
    return max(ws, t0), min(we, t1)


def _clean(flight: Flight, w, channel: str) -> np.ndarray:
    """``channel`` over the window rows ``w``, NaN over its bad spans (NaN runs, values beyond the limits)."""
    v, t = w[channel].to_numpy(dtype=float), w["time_s"].to_numpy()
    for a, b, ch, _ in flight.bad_spans:
        if ch == channel:
            v = np.where((t >= a) & (t <= b), np.nan, v)
    return v


def _mean(flight: Flight, w, channel: str) -> float:
    """Mean of ``channel`` over the window rows ``w``, its bad spans left out."""
    v = _clean(flight, w, channel)
    return float(np.nanmean(v)) if np.isfinite(v).any() else math.nan


def _conditions(flight: Flight, ws: float, we: float, flags: list[str]):
    """``(mach, alt_ft, gear_down)`` over the window: means, and the gear's majority (a change flagged)."""
    w = flight.window(ws, we)
    mach, alt = _mean(flight, w, "mach"), _mean(flight, w, "alt_ft")
    g = w["gear_down"].to_numpy(dtype=bool) if len(w) else np.array([False])
    gear = bool(g.mean() > 0.5)
    if g.any() and not g.all():
        flags.append(f"gear changes within the window ({100 * g.mean():.0f} % of it down)")
    return mach, alt, gear


def _p1_check(flight: Flight, start: float, end: float, cfg: SegmentConfig) -> str | None:
    """Step 6: why P1 does not follow the stick over the input, or None if it does (or cannot be told)."""
    w = flight.window(start, end + 0.3)
    if len(w) < 8:
        return None
    a, b = _clean(flight, w, "stick_pitch"), _clean(flight, w, "p1_deg")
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


def _stick_trim(flight: Flight, start: float) -> float:
    """Median stick over the 2 s before ``start`` (NaN if none of it is finite)."""
    i0 = int(np.searchsorted(flight.data["time_s"].to_numpy(), start))
    seg = flight.data["stick_pitch"].to_numpy(dtype=float)[max(0, i0 - int(2 * flight.sample_rate_hz)):max(i0, 1)]
    return float(np.nanmedian(seg)) if np.isfinite(seg).any() else math.nan


def _gap_interrupted(flight: Flight, activity: list[tuple[float, float]], t: np.ndarray, x: np.ndarray,
                     cfg: SegmentConfig, largest: float) -> list[Candidate]:
    """The stick inputs a time gap interrupts, as candidates that will fail with their gap.

    The detection bridges a gap by interpolation; a gap of a second or more inside a 3-2-1-1 then
    spoils its pulses, and the input used to vanish (only a gap warning, exit 0).  A burst of activity
    that overlaps a gap of the log, as large as a 3-2-1-1 must be (``min_amp_frac`` of the flight's
    largest input) and as long as one may be (7 ``T`` for ``T`` in ``min_pulse_s``..``max_pulse_s``
    widened by ``timing_tol``) is kept as a segment whose window holds the gap: it fails, ``bad data``
    naming the gap, and the test point shows."""
    gaps = [(a, b) for a, b, ch, _ in flight.bad_spans if ch == "time_s"]
    n = sum(PATTERN)
    lo, hi = n * cfg.min_pulse_s * (1 - cfg.timing_tol), n * cfg.max_pulse_s * (1 + cfg.timing_tol)
    out = []
    for a, b in activity:
        if not any(g0 < b and g1 > a for g0, g1 in gaps) or not lo <= b - a <= hi:
            continue
        i0, i1 = np.searchsorted(t, [a, b])
        xs = x[i0:i1 + 1]
        amp = float(np.max(np.abs(xs))) if xs.size else 0.0
        if amp < cfg.min_amp_frac * largest:
            continue
        # pulses of both signs outside the gap, each as long as a 3-2-1-1's shortest: the input of a 3-2-1-1
        # (a gap may hide two of its four pulses), not a correction or a trim change
        ts = t[i0:i1 + 1]
        seen = ~np.any([(ts > g0) & (ts < g1) for g0, g1 in gaps], axis=0) & (np.abs(xs) >= 0.5 * amp)
        signs = {int(np.sign(xs[r0])) for r0, r1 in mask_runs(seen)
                 if ts[r1] - ts[r0] >= cfg.min_pulse_s * (1 - cfg.timing_tol)}
        if signs != {-1, 1}:
            continue
        first = xs[np.flatnonzero(np.abs(xs) >= 0.5 * amp)[0]] if amp > 0 else 1.0
        out.append(Candidate(a, b, (b - a) / n, amp, 1 if first >= 0 else -1, (), _stick_trim(flight, a),
                             int(i0), int(i1), a, b))
    return out


# --------------------------------------------------------------------------- overrides


def _detected_items(cands: list[Candidate], fno: int) -> list[dict]:
    """The detected 3-2-1-1s as mutable items, in time order, with their detection names.

    An item is a dict: start, end, T, amp, sign, pulses, trim, origin, win, flags, residual,
    detected_name.
    """
    items = []
    for n, c in enumerate(sorted(cands, key=lambda c: c.start), start=1):
        items.append(dict(start=c.start, end=c.end, T=c.T, amp=c.amp, sign=c.sign, pulses=c.pulses,
                          trim=c.trim, origin="detected", win=(None, None), flags=[], residual=c.residual,
                          detected_name=f"F{fno}_seg{n}"))
    return items


def _check_names(ov: dict[str, list[dict]], by_name: dict[str, dict], p: Path, fno: int) -> None:
    """Raise if a ``drop`` or ``retime`` names a segment that was not detected."""
    for sect in ("drop", "retime"):
        for n, o in enumerate(ov[sect]):
            if o["name"] not in by_name:
                raise SegmentOverrideError(
                    f"{p}: '{sect}[{n}].name' = {o['name']!r} is not a detected segment of flight {fno} "
                    f"(detected: {', '.join(by_name) or 'none'})")


def _apply_overrides(items: list[dict], ov: dict[str, list[dict]], p: Path, t: np.ndarray, x: np.ndarray,
                     fno: int) -> list[dict]:
    """The items after the overrides ``ov`` read from ``p``: retimes, then drops, then adds.

    Parameters
    ----------
    items : list of dict
        The detected items (:func:`_detected_items`); retimed ones are updated in place.
    ov : dict
        The validated override file (:func:`pipeline.io.overrides.load_overrides`).
    p : pathlib.Path
        The override file, named in flags and messages.
    t, x : numpy.ndarray
        Log time and stick deviation from trim, for the stick statistics of manual segments.
    fno : int
        Flight number.

    Returns
    -------
    list of dict
        The items, not sorted: an added segment replaces every item it overlaps.

    Raises
    ------
    SegmentOverrideError
        If a name is not a detected segment, or an added segment is outside the log.
    """
    t0, t1 = float(t[0]), float(t[-1])
    by_name = {it["detected_name"]: it for it in items}
    _check_names(ov, by_name, p, fno)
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
    return items


# --------------------------------------------------------------------------- main entry


def _segment(flight: Flight, it: dict, name: str, others: list[tuple[float, float]], t: np.ndarray,
             cfg: SegmentConfig) -> Segment:
    """The :class:`Segment` of item ``it``: window, conditions, P1 check, bad spans.

    ``others`` are the spans of neighbouring stick activity (other segments included) that
    the analysis window must not run into.
    """
    t0, t1 = float(t[0]), float(t[-1])
    flags = list(it["flags"])
    cut: list[str] = []
    ws, we = _window(it["start"], it["end"], others, t0, t1, cfg, flags, cut)
    if it["win"][0] is not None:  # the override's window is the user's choice, not a cut
        ws = float(it["win"][0])
        cut = [c for c in cut if not c.startswith("the log starts")]
    if it["win"][1] is not None:
        we = float(it["win"][1])
        cut = [c for c in cut if not c.startswith("the log ends")]
    mach, alt, gear = _conditions(flight, ws, we, flags)
    problem = flight.span_is_clean(ws, we)
    p1 = _p1_check(flight, it["start"], it["end"], cfg)
    if p1:
        flags.append(p1)
        problem = problem or f"{flight.path}: t={it['start']:.3f}..{it['end']:.3f} s: {p1}"
    trim = it["trim"]
    if not math.isfinite(trim):
        trim = _stick_trim(flight, it["start"])
    return Segment(
        name=name, start_s=float(it["start"]), end_s=float(it["end"]),
        win_start_s=float(ws), win_end_s=float(we), pulse_s=float(it["T"]), amplitude=float(it["amp"]),
        mach=mach, alt_ft=alt, gear_down=gear, origin=it["origin"], sign=int(it["sign"]),
        pulses=tuple(it["pulses"]), stick_trim=trim, flags=tuple(flags), problem=problem,
        detected_name=it["detected_name"], residual=float(it.get("residual", math.nan)),
        cut="; ".join(cut) or None)


def largest_input(flight: Flight, *, config: SegmentConfig = SegmentConfig()) -> float:
    """The flight's largest stick input off trim (99.9th percentile, stick units): the detection's thresholds
    are fractions of it (``activity_frac``, ``min_amp_frac``)."""
    return prepare_stick(flight, config)[-1]


def find_segments(flight: Flight, *, config: SegmentConfig = SegmentConfig(),
                  overrides_dir, largest_input: float = 0.0) -> list[Segment]:
    """Every piloted 3-2-1-1 of ``flight``, overrides applied, named ``F<flight>_seg<n>`` in time order.

    Each segment's ``problem`` is set when a bad span of the log (NaN run, gap, values beyond the
    physical limits) overlaps its analysis window, or P1 does not follow the stick: that segment
    fails, the others go on.

    Parameters
    ----------
    flight : pipeline.io.flightlog.Flight
        The whole-flight log.
    config : SegmentConfig
        Detection and window settings.
    overrides_dir : str or pathlib.Path or None
        Directory of the override files ``flight_<NNN>.toml`` (the settings' ``[run] overrides_dir``);
        ``None`` ignores override files.  Required: no directory is assumed (none relative to the cwd).
    largest_input : float
        A floor on the flight's largest stick input (:func:`~pipeline.estimate.segments.detect.detect_3211`).

    Returns
    -------
    list of Segment
        In time order, named after the overrides.

    Raises
    ------
    SegmentOverrideError
        If the override file exists but is invalid (file and key named).
    """
    cfg = config
    t, x, cands, activity, _, largest = detect_3211(flight, cfg, largest_input=largest_input)
    fno = flight.flight
    gapped = _gap_interrupted(flight, activity, t, x, cfg, largest)
    activity = [sp for sp in activity if sp not in {(c.start, c.end) for c in gapped}]
    items = _detected_items(cands + gapped, fno)
    for it in items:
        if any(it["start"] == c.start for c in gapped):
            it["flags"].append("an input interrupted by a time gap: not tested as a 3-2-1-1")
    if overrides_dir is not None:
        p = override_path(fno, overrides_dir)
        if p.is_file():
            items = _apply_overrides(items, load_overrides(p, fno), p, t, x, fno)

    items.sort(key=lambda it: it["start"])
    # neighbouring activity for each segment: non-segment bursts and the other segments
    seg_spans = [(it["start"], it["end"]) for it in items]
    out = []
    for n, it in enumerate(items, start=1):
        others = [(a, b) for a, b in activity if not (a < it["end"] and b > it["start"])]
        others += [sp for j, sp in enumerate(seg_spans) if j != n - 1]
        out.append(_segment(flight, it, f"F{fno}_seg{n}", others, t, cfg))
    return out
