"""Plausibility of the flight data: values no sensor can give, and windows no aircraft can fly.

Two kinds of check, both *local* (they fail the segments they touch, the others go on):

* **whole-log checks**, made by :func:`pipeline.io.flightlog.read_flight` and recorded as bad
  spans ``(t0_s, t1_s, channel, reason)`` of the ``Flight`` plus a warning line: time gaps
  (:func:`gap_spans`), runs of NaN / infinite samples (:func:`nonfinite_spans`) and values
  beyond physical limits (:func:`limit_spans`), e.g. ``"12 samples beyond ±60 deg (up to 1.2e+182)"``;
* **window checks** over one segment's analysis window (:func:`check_window`): a sensor frozen
  while the stick moves, pitch rate logged in rad/s instead of deg/s, an Nz trim far from 1 g.
  They return reasons in words (file, channel, time range) for the caller to fail the segment
  with a ``bad data: …`` status.

The thresholds are the settings table :class:`PlausibilityConfig` (``[data]``), defined in
:mod:`pipeline.io.plausibility_config` (importable without numpy or pandas, for
:mod:`pipeline.settings`) and re-exported here.  This module imports nothing of the package but
that table and the array helpers.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..model.sigproc import mask_runs
from .plausibility_config import PlausibilityConfig

if TYPE_CHECKING:
    import pandas as pd

#: channel -> unit, for the messages
UNITS = {"stick_pitch": "stick units", "p1_deg": "deg", "p2_deg": "deg", "q_dps": "deg/s", "nz_g": "g",
         "mach": "", "alt_ft": "ft"}

Span = tuple[float, float, str, str]

#: A time step longer than this many nominal frames is a gap.
GAP_FACTOR = 1.5


# --------------------------------------------------------------------------- whole-log checks


def nonfinite_spans(df: pd.DataFrame, t: np.ndarray, channels) -> list[Span]:
    """Bad spans of the NaN / infinite runs of ``channels`` (one span per run, its first and last sample)."""
    out = []
    for c in channels:
        v = df[c].to_numpy()
        for i0, i1 in mask_runs(~np.isfinite(v)):
            seg = v[i0:i1 + 1]
            kind = "NaN" if np.isnan(seg).all() else ("infinite" if np.isinf(seg).all() else "NaN/infinite")
            out.append((float(t[i0]), float(t[i1]), c, f"{i1 - i0 + 1} {kind} samples"))
    return out


def gap_spans(t: np.ndarray, dts: np.ndarray, fs: float) -> list[Span]:
    """Bad spans (channel ``time_s``, the samples either side) of the steps ``dts`` of ``t`` longer than
    ``GAP_FACTOR`` nominal frames at ``fs``."""
    nominal = 1.0 / fs
    out = []
    for i in np.flatnonzero(dts > GAP_FACTOR * nominal).tolist():
        missing_n = int(round(dts[i] / nominal)) - 1
        out.append((float(t[i]), float(t[i + 1]), "time_s", f"gap of {dts[i]:.3f} s (~{missing_n} missing samples)"))
    return out


def _merged_runs(mask: np.ndarray, t: np.ndarray, merge_s: float) -> list[tuple[int, int]]:
    """The True runs of ``mask``, runs less than ``merge_s`` apart merged."""
    out: list[list[int]] = []
    for i0, i1 in mask_runs(mask):
        if out and t[i0] - t[out[-1][1]] < merge_s:
            out[-1][1] = i1
        else:
            out.append([i0, i1])
    return [(a, b) for a, b in out]


def _limit_reason(vals: np.ndarray, lo: float, hi: float, unit: str) -> str:
    """``"12 samples beyond ±60 deg (up to 1.2e+182)"`` or ``"… outside [0, 3] (from … to …)"``."""
    u = f" {unit}" if unit else ""
    n = f"{len(vals)} sample{'s' if len(vals) != 1 else ''}"
    if lo == -hi:
        return f"{n} beyond ±{hi:g}{u} (up to {vals[np.argmax(np.abs(vals))]:.3g})"
    return f"{n} outside [{lo:g}, {hi:g}]{u} (from {vals.min():.3g} to {vals.max():.3g})"


def limit_spans(df: pd.DataFrame, t: np.ndarray, config: PlausibilityConfig) -> list[Span]:
    """Bad spans of the finite values beyond the physical limits of :meth:`PlausibilityConfig.limits`.

    Parameters
    ----------
    df : DataFrame
        The log, contract channel names.
    t : numpy.ndarray
        Its ``time_s``.
    config : PlausibilityConfig
        The limits.

    Returns
    -------
    list of tuple
        ``(t0_s, t1_s, channel, reason)``, ``t0_s`` / ``t1_s`` the first and last sample beyond
        the limit; samples beyond it less than ``merge_s`` apart are one span.
    """
    out = []
    for c, (lo, hi) in config.limits().items():
        v = df[c].to_numpy(dtype=float)
        beyond = np.isfinite(v) & ((v < lo) | (v > hi))
        for i0, i1 in _merged_runs(beyond, t, config.merge_s):
            vals = v[i0:i1 + 1][beyond[i0:i1 + 1]]
            out.append((float(t[i0]), float(t[i1]), c, _limit_reason(vals, lo, hi, UNITS[c])))
    return out


# --------------------------------------------------------------------------- window checks


def _where(path) -> str:
    return f"{path}: " if path is not None else ""


def _off_trim(stick, frac: float) -> np.ndarray | None:
    """Where the stick is off its window median (its trim) by more than ``frac`` of its largest
    excursion (``None`` if it never is: the stick does not move)."""
    st = np.asarray(stick, dtype=float)
    ok = np.isfinite(st)
    if ok.sum() < 2:
        return None
    dev = np.abs(st - np.median(st[ok]))
    big = float(np.max(dev[ok]))
    off = ok & (dev > frac * big) if big > 0 else np.zeros_like(ok)
    return off if off.any() else None


#: a held run entered by a step of at most this many quanta of the channel's stored dtype is the signal settling
#: into its own resolution, not a stale word (:func:`_frozen`)
SETTLE_QUANTA = 2.0


def quantum(value: float, dtype: str | None) -> float:
    """The resolution of a value stored as ``dtype`` (its spacing for a float type, 1 for an integer type;
    float64's when unknown)."""
    dt = np.dtype(dtype or "float64")
    if dt.kind in "iu":
        return 1.0
    return float(np.abs(np.spacing(dt.type(value)))) if dt.kind == "f" else float(np.spacing(abs(value)))


def _frozen(t, chans: dict[str, np.ndarray], stick, config: PlausibilityConfig, path,
            dtypes: dict[str, str] | None = None) -> list[tuple[str, str]]:
    """``(channel, reason)`` for each channel holding one value while the pilot's input is in progress.

    The input lasts from the first to the last sample with the stick off trim; P1, the stick
    through a filter, counts only the held samples with the stick off trim (a deadband may hold
    it at trim, also between two pulses).

    A stored resolution is allowed for (``dtypes``: each channel's stored dtype): a slowly settling
    signal logged as float32 or float16 repeats its value exactly once its change per sample is
    below one quantum (P1 on a held stick plateau, in float32 for about a second).  Such a run is
    entered by a step of a quantum or two; a stale data word holds the value the signal had while it
    moved, so its run is entered by the signal's own step, many quanta.  A run entered by at most
    :data:`SETTLE_QUANTA` quanta is the former and is not frozen (in float64 a quantum is 1e-16 of
    the value: a run is then frozen as before).
    """
    off = _off_trim(stick, config.frozen_stick_frac)
    if off is None:
        return []
    idx = np.flatnonzero(off)
    during = np.zeros_like(off)
    during[idx[0]:idx[-1] + 1] = True
    fs = 1.0 / float(np.median(np.diff(t)))
    n_min = max(config.frozen_min_samples, int(math.ceil(config.frozen_min_s * fs - 1e-9)))
    out = []
    for name, v in chans.items():
        v = np.asarray(v, dtype=float)
        counts = off if name == "p1_deg" else during
        same = np.isfinite(v[1:]) & (np.diff(v) == 0.0)
        dtype = (dtypes or {}).get(name)
        for i0, i1 in mask_runs(same):
            j0, j1 = i0, i1 + 1  # samples j0..j1 hold one value
            if int(counts[j0:j1 + 1].sum()) < n_min:
                continue
            if j0 > 0 and abs(v[j0] - v[j0 - 1]) <= SETTLE_QUANTA * quantum(v[j0], dtype):
                continue  # settled into the stored resolution, not held
            out.append((name, f"{_where(path)}channel '{name}': frozen at {v[j0]:.6g} {UNITS[name]} for "
                        f"{t[j1] - t[j0]:.3f} s ({j1 - j0 + 1} samples) from t={t[j0]:.3f} s to t={t[j1]:.3f} s, "
                        f"during the pilot's input (t={t[idx[0]]:.3f} s to t={t[idx[-1]]:.3f} s): "
                        "a failed sensor or a stale data word"))
    return out


def _rms(v) -> float:
    """rms about the mean of the finite samples (NaN if fewer than two, or if it overflows)."""
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 2:
        return math.nan
    with np.errstate(over="ignore", invalid="ignore"):
        r = float(np.sqrt(np.mean((v - v.mean()) ** 2)))
    return r if math.isfinite(r) else math.nan


def _q_units(t, p2, q, config: PlausibilityConfig, path, q_model_ratio: float | None) -> list[str]:
    """A reason if q's response is far too small for P2's activity (q in rad/s, or dead): below the absolute floor
    ``q_p2_min_ratio``, or below ``q_model_min_frac`` of the design model's ratio ``q_model_ratio``."""
    rp2, rq = _rms(p2), _rms(q)
    if not (math.isfinite(rp2) and rp2 > 0.0 and math.isfinite(rq)):
        return []
    ratio = rq / rp2
    floors = [(config.q_p2_min_ratio, f"{config.q_p2_min_ratio:g}")]
    if q_model_ratio is not None and math.isfinite(q_model_ratio) and q_model_ratio > 0.0:
        floors.append((config.q_model_min_frac * q_model_ratio,
                       f"{config.q_model_min_frac * q_model_ratio:.3g} ({config.q_model_min_frac:g} of the design "
                       f"model's {q_model_ratio:.3g} (deg/s)/deg for this P2)"))
    floor, words = max(floors)
    if ratio >= floor:
        return []
    return [f"{_where(path)}channel 'q_dps': rms {rq:.4g} deg/s against rms {rp2:.4g} deg of P2 from t={t[0]:.3f} s "
            f"to t={t[-1]:.3f} s, a ratio of {ratio:.3g} (deg/s)/deg, below {words}: pitch rate "
            f"logged in rad/s instead of deg/s ({57.29578 * ratio:.3g} if it were), or a dead sensor"]


#: (channel, the model's correlation field, what it was predicted from, the channels a reversal may be in)
_SIGNS = (("q_dps", "q_corr", "P2", "q_dps or p2_deg"), ("nz_g", "nz_corr", "P2", "nz_g or p2_deg"),
          ("p1_deg", "p1_corr", "the stick through the aircraft's stick filter", "p1_deg or stick_pitch"))


def _signs(t, model, config: PlausibilityConfig, path, frozen: set) -> list[str]:
    """A reason per channel whose response is opposite in sign to the design model's (a sensor or a channel
    logged with its sign reversed: a reversed q used to clear a test point)."""
    if model is None:
        return []
    out = []
    for ch, key, source, which in _SIGNS:
        c = getattr(model, key)
        if ch in frozen or not math.isfinite(c) or c >= config.sign_min_corr:
            continue
        out.append(f"{_where(path)}channel '{ch}': from t={t[0]:.3f} s to t={t[-1]:.3f} s its response is opposite "
                   f"in sign to the design model's from {source} (correlation {c:.2f}, below "
                   f"{config.sign_min_corr:g}): {which} logged with a reversed sign")
    return out


def _nz_trim(t, nz, config: PlausibilityConfig, path) -> list[str]:
    """A reason if the window's mean Nz is outside the 1 g trim range of a level test point."""
    v = np.asarray(nz, dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return []
    m = float(v.mean())
    lo, hi = config.nz_trim_min_g, config.nz_trim_max_g
    if lo <= m <= hi:
        return []
    return [f"{_where(path)}channel 'nz_g': mean {m:.3g} g from t={t[0]:.3f} s to t={t[-1]:.3f} s, outside "
            f"[{lo:g}, {hi:g}] g: a level test point is flown at 1 g (Nz logged without its 1 g trim, in m/s², "
            "or the wrong channel?)"]


def check_window(*, t, p1, p2, q, nz, stick, config: PlausibilityConfig, path: str | Path | None,
                 model=None, dtypes: dict[str, str] | None = None) -> list[str]:
    """Why one analysis window cannot be analysed: frozen sensor, q in rad/s, Nz trim far from 1 g.

    Parameters
    ----------
    t : array_like
        Log time of the window, s (increasing).
    p1, p2, q, nz, stick : array_like
        The window's ``p1_deg``, ``p2_deg``, ``q_dps``, ``nz_g`` and ``stick_pitch``.
    config : PlausibilityConfig
        The thresholds.
    path : str or path-like or None
        The log, named at the start of each reason (``"<path>: channel 'q_dps': …"``, as
        :meth:`pipeline.io.flightlog.Flight.span_is_clean` does); ``None``: no file named.
    model : pipeline.estimate.clearance.qualifiers.ModelResponse, optional
        The window against the aircraft's design model (:func:`pipeline.estimate.clearance.qualifiers.model_response`):
        q below ``q_model_min_frac`` of the model's q/P2 ratio is refused, and a channel whose correlation
        with the model's prediction is below ``sign_min_corr`` (q and Nz from P2, P1 from the stick) is
        logged with a reversed sign.  None: only the absolute floor ``q_p2_min_ratio`` applies, no sign check.
    dtypes : dict, optional
        Each channel's stored dtype (:attr:`pipeline.io.flightlog.Flight.stored_dtypes`): the frozen check allows
        for its resolution (float64 when not given).

    Returns
    -------
    list of str
        One reason per problem (channel and time range named); empty when the window is fine.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return []
    chans = {"p1_deg": p1, "p2_deg": p2, "q_dps": q, "nz_g": nz}
    frozen = _frozen(t, chans, stick, config, path, dtypes)
    out = [why for _, why in frozen]
    held = {name for name, _ in frozen}  # a frozen channel is said once, not again as wrong units or sign
    if "q_dps" not in held:
        out += _q_units(t, p2, q, config, path, None if model is None else model.q_ratio)
    out += _signs(t, model, config, path, frozen=held)
    out += _nz_trim(t, nz, config, path)
    return out


__all__ = ["quantum", "SETTLE_QUANTA", "GAP_FACTOR", "PlausibilityConfig", "UNITS", "check_window", "gap_spans", "limit_spans", "nonfinite_spans"]
