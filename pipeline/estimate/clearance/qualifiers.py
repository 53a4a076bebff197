"""Qualifying an estimate by what the data could support (beyond the method's own status).

* **Extrapolated margins.** A margin of a fitted model (Methods III and IV) whose
  crossover lies outside the band where the frequency response was identified is an
  extrapolation of the model: the band is that of the bins Method III fits (from the
  lowest to the highest bin above either cut-off), e.g. a lower phase crossover at
  0.066 Hz when the lowest bin is 0.1 Hz, or an upper one at 3.0 Hz when the P2
  spectrum fell below the cut-offs above 2.6 Hz.  Each such margin gets a flag
  (``gm_flag``, ``gm_lower_flag``, ``pm_flag`` of ``margins.csv``) and the estimate
  an ``extrapolated`` qualifier: usable, with the qualification in words.
* **Flight condition outside the aircraft's tables.** The design table is clamped
  at its edge; the linear model and Method III's bounds are then extrapolated:
  flagged (``extrapolated`` qualifier) or refused (the segment fails), by setting.
* **Too short.** A 3-2-1-1 shorter than the shortest one the labelling accepts, or
  an analysis window shorter than the period of the band's lowest frequency,
  cannot identify the loop: the segment fails with ``too short``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...model.aircraft import Aircraft
from ..margins.classical import Margins
from ..methods.paper import Spectra
from ..segments.label import PATTERN, Segment, SegmentConfig
from ..spectra.transform import SpectrumConfig
from ..status import Issue, Status

#: margin name -> (the Margins attribute of its crossover frequency, the flag column)
_MARGINS = (("gm_db", "wpc_hz", "gm_flag"), ("gm_lower_db", "wpc_lower_hz", "gm_lower_flag"),
            ("pm_deg", "wgc_hz", "pm_flag"))


def identified_band(sp: Spectra) -> tuple[float, float] | None:
    """(lowest, highest) frequency of the bins a fit used (either cut-off), Hz; None when none."""
    used = np.asarray(sp.q_bins, dtype=bool) | np.asarray(sp.nz_bins, dtype=bool)
    if not used.any():
        return None
    f = np.asarray(sp.f_hz, dtype=float)[used]
    return float(f.min()), float(f.max())


def extrapolation(m: Margins, band: tuple[float, float] | None) -> tuple[dict[str, str], list[Issue]]:
    """Flags and ``extrapolated`` issues of the margins whose crossover lies outside ``band``."""
    flags, issues = {}, []
    if band is None:
        return flags, issues
    lo, hi = band
    for name, freq, flag in _MARGINS:
        f = getattr(m, freq)
        value = getattr(m, name)
        if value is None or not math.isfinite(value) or f is None or not math.isfinite(f):
            continue
        if not lo <= f <= hi:
            text = f"{name} at {f:.3f} Hz outside {lo:.2f}–{hi:.2f} Hz"
            flags[flag] = f"{Status.EXTRAPOLATED.value}: {text}"
            issues.append(Issue(Status.EXTRAPOLATED, text))
    return flags, issues


def table_edge(aircraft: Aircraft, seg: Segment) -> str | None:
    """Why the segment's flight condition lies outside the aircraft's design table (None: inside)."""
    t = aircraft.models[aircraft.config(seg.gear_down)]
    out = []
    if not t.mach[0] <= seg.mach <= t.mach[-1]:
        out.append(f"Mach {seg.mach:.3f} outside {t.mach[0]:g}–{t.mach[-1]:g}")
    if not t.alt_ft[0] <= seg.alt_ft <= t.alt_ft[-1]:
        out.append(f"altitude {seg.alt_ft:.0f} ft outside {t.alt_ft[0]:g}–{t.alt_ft[-1]:g} ft")
    if not out:
        return None
    return (f"design table of {aircraft.name} ({aircraft.config(seg.gear_down)}) at " + " and ".join(out)
            + ": clamped to the table edge")


def too_short(seg: Segment, *, segments: SegmentConfig, spectrum: SpectrumConfig) -> str | None:
    """Why the segment is too short to identify anything (None: long enough)."""
    shortest = sum(PATTERN) * segments.min_pulse_s * (1.0 - segments.timing_tol)
    if seg.end_s - seg.start_s < shortest:
        return (f"the 3-2-1-1 lasts {seg.end_s - seg.start_s:.2f} s, shorter than the shortest the labelling "
                f"accepts ({sum(PATTERN)} × min_pulse_s × (1 − timing_tol) = {shortest:.2f} s)")
    period = 1.0 / spectrum.band_hz[0]
    if seg.win_end_s - seg.win_start_s < period:
        return (f"the analysis window lasts {seg.win_end_s - seg.win_start_s:.2f} s, shorter than one period "
                f"({period:.2f} s) of the band's lowest frequency {spectrum.band_hz[0]:g} Hz")
    return None


def _spectrum(t, v, f_max_hz: float):
    """``(f, V)``: the FFT of the de-meaned ``v`` over the bins in (0, ``f_max_hz``]; None when it cannot be had."""
    t, v = np.asarray(t, dtype=float), np.asarray(v, dtype=float)
    if t.size < 8 or not np.all(np.isfinite(v)):
        return None
    f = np.fft.rfftfreq(v.size, float(np.median(np.diff(t))))
    band = (f > 0.0) & (f <= f_max_hz)
    return (f[band], np.fft.rfft(v - v.mean())[band]) if band.any() else None


def _corr(y: np.ndarray, m: np.ndarray) -> float:
    """The correlation of two spectra (a measured channel's and the model's prediction of it): -1 to 1."""
    d = float(np.sqrt(np.sum(np.abs(y) ** 2) * np.sum(np.abs(m) ** 2)))
    return float(np.real(np.sum(y * np.conj(m))) / d) if d > 0.0 else math.nan


@dataclass(frozen=True)
class ModelResponse:
    """The window's signals against the design model at the segment's condition: the data checks' physical
    references (:func:`pipeline.io.plausibility.check_window`), the aircraft's own rather than one aircraft's."""

    q_ratio: float  #: the q/P2 rms ratio the model gives for the window's P2, (deg/s)/deg
    q_corr: float  #: correlation of the measured q with the model's q from the measured P2 (-1 to 1)
    nz_corr: float  #: correlation of the measured Nz with the model's Nz from the measured P2 (-1 to 1)
    p1_corr: float  #: correlation of the measured P1 with the stick filter's P1 from the measured stick (-1 to 1)


def sign_band_min_hz(sp) -> float:
    """The lowest frequency of the q and Nz sign check for the design airframe ``sp``: twice its short-period
    frequency ``sqrt(|b| + (a/2)^2)``.  Well above the short period the response to P2 has the sign of the
    control power (``K_q``, the Nz numerator's), the plant class; below it, the sign of the static stability
    (``b``), which flight test is there to measure: an airframe unstable where its table is stable (the JSBSim
    F-15 flown 42 in aft of its table's CG) reads a negative correlation of q over the whole band, -0.29, and was
    refused as "reversed"."""
    return 2.0 * math.sqrt(abs(sp.b) + (0.5 * sp.a) ** 2) / (2.0 * math.pi)


def model_response(w: dict, loop, stick_filter, *, dt: float, f_max_hz: float = 5.0,
                   f_min_hz: float = 0.0) -> ModelResponse:
    """:class:`ModelResponse` of the analysis window ``w`` (:func:`pipeline.analyse.window`'s arrays) against the
    design model ``loop`` (a :class:`pipeline.model.loop.BrokenLoop`) and the aircraft's ``stick_filter``
    (frame time ``dt``), over the FFT bins up to ``f_max_hz`` (the q and Nz correlations from ``f_min_hz``:
    :func:`sign_band_min_hz`).  The q ratio is ``sqrt(sum |H_q|^2 |P2|^2 / sum
    |P2|^2)``; a correlation is ``Re sum Y conj(M) / sqrt(sum |Y|^2 sum |M|^2)`` for the measured spectrum
    ``Y`` and the model's ``M``: about +1 for a healthy channel, about -1 for one logged with its sign reversed."""
    nan = ModelResponse(math.nan, math.nan, math.nan, math.nan)
    got = _spectrum(w["time_s"], w["p2"], f_max_hz)
    if got is None:
        return nan
    f, P2 = got
    p = np.abs(P2) ** 2
    h_q, h_nz = loop.plant_freqresp(f)
    q_ratio = float(np.sqrt(np.sum(np.abs(h_q) ** 2 * p) / p.sum())) if p.sum() > 0.0 else math.nan
    corr = {}
    hi = f >= f_min_hz  # the sign check's band (sign_band_min_hz); the whole band when it leaves too few bins
    hi = hi if hi.sum() >= 4 else np.ones_like(hi)
    for key, h in (("q", h_q), ("nz", h_nz)):
        y = _spectrum(w["time_s"], w[key], f_max_hz)
        corr[key] = _corr(y[1][hi], (h * P2)[hi]) if y is not None else math.nan
    s, p1 = _spectrum(w["time_s"], w["stick"], f_max_hz), _spectrum(w["time_s"], w["p1"], f_max_hz)
    p1_corr = _corr(p1[1], stick_filter.freqresp(f, dt) * s[1]) if s is not None and p1 is not None else math.nan
    return ModelResponse(q_ratio, corr["q"], corr["nz"], p1_corr)


__all__ = ["identified_band", "extrapolation", "table_edge", "too_short", "ModelResponse", "model_response",
           "sign_band_min_hz"]
