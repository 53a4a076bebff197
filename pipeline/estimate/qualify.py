"""Qualifying an estimate by what the data could support (beyond the method's own status).

* **Extrapolated margins.** A margin of Method III's fitted model whose crossover
  lies outside the band where the frequency response was identified is an
  extrapolation of the model: the band is that of the bins the fit used (from the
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

import numpy as np

from ..model.aircraft import Aircraft
from .margins import Margins
from .methods import Spectra
from .segments import PATTERN, Segment, SegmentConfig
from .spectra import SpectrumConfig
from .status import Issue, Status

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


__all__ = ["identified_band", "extrapolation", "table_edge", "too_short"]
