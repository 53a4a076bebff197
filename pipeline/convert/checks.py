"""The checks at the door of ``margins import``: a declared unit that the values do not fit is an error.

Each contract column has a physical range (:data:`RANGES`, the ``[data]`` limits' defaults of
:class:`~pipeline.io.plausibility_config.PlausibilityConfig`, and what any flight with piloted inputs shows):
more than 1 % of the samples beyond its bounds (a spike or a corrupted block stays below that and is left to
the run's own checks), a pitch loop's channel that hardly moves (q in rad/s declared deg/s), or a normal
acceleration whose median is not near 1 g (m/s² declared g, or its sign reversed) mean the declared unit (or
sign) is not the channel's.  The error names the source file, the path, the time, and the unit (or sign) the
values would fit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FlightLogError
from ..io.plausibility_config import PlausibilityConfig
from .units import BASE, UNITS, factor, is_speed, units_of

BEYOND_FRAC = 0.01  #: more than this fraction of the samples beyond the bounds: not the declared unit


@dataclass(frozen=True)
class Range:
    """A contract column's physical range, in its contract unit."""

    bounds: tuple[float, float] | None = None  #: no value outside (but spikes)
    moves: float | None = None  #: its largest excursion from its median is at least this
    median: tuple[float, float] | None = None  #: its median lies inside


def _ranges() -> dict[str, Range]:
    d = PlausibilityConfig()
    return {"p1_deg": Range((-d.p1_max_deg, d.p1_max_deg), moves=0.1),
            "p2_deg": Range((-d.p2_max_deg, d.p2_max_deg), moves=0.1),
            "q_dps": Range((-d.q_max_dps, d.q_max_dps), moves=1.0),
            "nz_g": Range((-d.nz_max_g, d.nz_max_g), median=(0.3, 3.0)),
            "mach": Range((d.mach_min, d.mach_max)),
            "alt_ft": Range((d.alt_min_ft, d.alt_max_ft))}


#: the physical range of each checked column (``stick_pitch`` and ``gear_down`` have none)
RANGES: dict[str, Range] = _ranges()


def misfit(y: np.ndarray, r: Range) -> tuple[str, int] | None:
    """``(what is wrong, sample index)`` when the values ``y`` (NaN: none) do not fit ``r``; None when they do."""
    ok = np.flatnonzero(np.isfinite(y))
    if ok.size == 0:
        return None
    v = y[ok]
    if r.bounds is not None:
        out = (v < r.bounds[0]) | (v > r.bounds[1])
        if out.mean() > BEYOND_FRAC:
            i = int(np.flatnonzero(out)[0])
            return (f"{100 * out.mean():.1f} % of its samples lie outside {r.bounds[0]:g} .. {r.bounds[1]:g}, "
                    f"the first {v[i]:.5g}", int(ok[i]))
    med = float(np.median(v))
    if r.moves is not None:
        i = int(np.argmax(np.abs(v - med)))
        if abs(v[i] - med) < r.moves:
            return (f"its largest excursion from its median is {abs(v[i] - med):.3g}, where any flight with "
                    f"piloted inputs moves it by {r.moves:g} at least", int(ok[i]))
    if r.median is not None and not r.median[0] <= med <= r.median[1]:
        i = int(np.argmin(np.abs(v - med)))
        return f"its median is {med:.4g}, outside {r.median[0]:g} .. {r.median[1]:g}", int(ok[i])
    return None


def _hint(y: np.ndarray, channel: str, unit: str, full_scale, r: Range) -> str:
    """The unit (or sign) the values would fit, in words ('' when none does)."""
    if is_speed(unit) or UNITS[unit].name == "percent":
        return ""
    f0 = factor(unit, full_scale)
    for alt in units_of(channel):
        if alt != UNITS[unit].name and not is_speed(alt) and misfit(y * factor(alt) / f0, r) is None:
            return f": is it in {alt}?"
    if misfit(-y, r) is None:
        return ": is its sign reversed (sign = -1)?"
    return ""


def check_range(y: np.ndarray, channel: str, *, unit: str, full_scale, where: str, origin_s: float,
                fs: float) -> None:
    """A :class:`~pipeline.errors.FlightLogError` when ``channel``'s values ``y`` (on the grid at ``fs``, contract
    unit) do not fit its physical range (:data:`RANGES`): ``where`` (the file and path) and the time named."""
    r = RANGES.get(channel)
    bad = None if r is None else misfit(y, r)
    if bad is None:
        return
    what, i = bad
    t = i / fs
    cu = BASE[UNITS[unit].quantity] if not is_speed(unit) else "Mach"
    raise FlightLogError(
        f"{where}: declared {unit}, but as {channel} ({cu}) {what} (at t={t:.3f} s of the log, source time "
        f"{t + origin_s:.4f} s): not a {channel} in {unit}{_hint(y, channel, unit, full_scale, r)} (the map's "
        f"[channels.{channel}] unit and sign; check = false skips this check)", channel=channel, t0_s=t)


__all__ = ["BEYOND_FRAC", "Range", "RANGES", "misfit", "check_range"]
