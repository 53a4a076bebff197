"""The unit table of ``margins import``: every unit a source channel may be declared in, and its conversion.

Each unit belongs to a *quantity*, and each contract column takes the quantities of :data:`CHANNEL_QUANTITIES`
(``q_dps`` an angular rate, ``mach`` a Mach number or a true airspeed, ...).  A value in a unit becomes the
contract's by one factor (:attr:`Unit.factor`), except two: ``percent`` of stick travel, which takes the stick's
declared full scale (``full_scale``, in the aircraft's stick units: 100 % is that deflection), and a true airspeed
(``kt``, ``m/s``, ``ft/s``) for ``mach``, which is divided by the ISA speed of sound at the log's pressure altitude
(:func:`mach_from_speed`; a standard day: an airspeed is no substitute for the Mach number the air-data computer
gives, and the summary says so).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.atmosphere import isa

G0 = 9.80665  #: standard gravity, m/s² per g
FT = 0.3048  #: m per ft


@dataclass(frozen=True)
class Unit:
    """One unit of the table: its quantity and the factor to the quantity's contract unit."""

    name: str
    quantity: str  #: e.g. ``"angular rate"``; see :data:`BASE`
    factor: float  #: contract value = source value × factor (``percent``: × full scale / 100 on top)


#: each quantity's contract unit (a true airspeed's is m/s, made a Mach number on the grid)
BASE: dict[str, str] = {"angle": "deg", "angular rate": "deg/s", "acceleration": "g", "length": "ft",
                        "speed": "m/s", "Mach number": "1", "stick": "stick units", "time": "s", "flag": "bool"}

_TABLE: tuple[tuple[tuple[str, ...], str, float], ...] = (
    (("deg",), "angle", 1.0),
    (("rad",), "angle", 180.0 / math.pi),
    (("deg/s",), "angular rate", 1.0),
    (("rad/s",), "angular rate", 180.0 / math.pi),
    (("g",), "acceleration", 1.0),
    (("m/s²", "m/s^2", "m/s2"), "acceleration", 1.0 / G0),
    (("ft/s²", "ft/s^2", "ft/s2"), "acceleration", FT / G0),
    (("ft",), "length", 1.0),
    (("m",), "length", 1.0 / FT),
    (("kt",), "speed", 1852.0 / 3600.0),
    (("m/s",), "speed", 1.0),
    (("ft/s",), "speed", FT),
    (("1", "mach"), "Mach number", 1.0),
    (("stick",), "stick", 1.0),
    (("percent", "%"), "stick", 0.01),
    (("s",), "time", 1.0),
    (("ms",), "time", 1e-3),
    (("us", "µs"), "time", 1e-6),
    (("bool",), "flag", 1.0),
)

#: every unit by each of its spellings
UNITS: dict[str, Unit] = {n: Unit(names[0], q, f) for names, q, f in _TABLE for n in names}

#: the quantities each contract column may be declared in (``time_s``: the ``[time]`` table's)
CHANNEL_QUANTITIES: dict[str, tuple[str, ...]] = {
    "time_s": ("time",), "stick_pitch": ("stick",), "p1_deg": ("angle",), "p2_deg": ("angle",),
    "q_dps": ("angular rate",), "nz_g": ("acceleration",), "mach": ("Mach number", "speed"),
    "alt_ft": ("length",), "gear_down": ("flag",)}


def units_of(channel: str) -> list[str]:
    """The unit names ``channel`` may be declared in (one spelling each), in the table's order."""
    qs = CHANNEL_QUANTITIES[channel]
    return [names[0] for names, q, _ in _TABLE if q in qs]


def unit_problem(channel: str, unit: str, full_scale: float | None) -> str | None:
    """Why ``unit`` (with ``full_scale``) cannot be ``channel``'s, in words; None when it can."""
    u = UNITS.get(unit)
    allowed = ", ".join(units_of(channel))
    if u is None:
        return f"unknown unit {unit!r} (units of {channel}: {allowed})"
    if u.quantity not in CHANNEL_QUANTITIES[channel]:
        return f"{unit!r} is a unit of {u.quantity}, {channel} is not one (its units: {allowed})"
    if u.name == "percent" and full_scale is None:
        return "'percent' of stick travel needs 'full_scale': the stick deflection of 100 %, in stick units"
    if u.name != "percent" and full_scale is not None:
        return f"'full_scale' goes with unit 'percent' only (this channel's unit is {unit!r})"
    return None


def factor(unit: str, full_scale: float | None = None) -> float:
    """The factor from ``unit`` to its quantity's contract unit (``percent``: × ``full_scale`` too)."""
    u = UNITS[unit]
    return u.factor * (full_scale if u.name == "percent" else 1.0)


def describe(unit: str, full_scale: float | None = None) -> str:
    """The conversion in words, e.g. ``rad/s -> deg/s (x 57.29578)``."""
    u = UNITS[unit]
    base = BASE[u.quantity]
    if u.quantity == "speed":
        return f"{unit} -> Mach (true airspeed over the ISA speed of sound at the logged altitude)"
    if u.name == "percent":
        return f"percent of stick travel -> stick units (x {full_scale:g} / 100)"
    if u.factor == 1.0:
        return f"{unit} (as recorded)"
    return f"{unit} -> {base} (x {u.factor:.7g})"


def is_speed(unit: str) -> bool:
    """Whether ``unit`` is a true airspeed's (its Mach number is made on the grid, with the altitude)."""
    return UNITS[unit].quantity == "speed"


def mach_from_speed(v_mps: np.ndarray, alt_ft: np.ndarray) -> np.ndarray:
    """Mach number of the true airspeed ``v_mps`` at the pressure altitude ``alt_ft`` (ISA); NaN where either is."""
    a = np.full(len(v_mps), np.nan)
    ok = np.isfinite(alt_ft)
    a[ok] = [isa(h)[1] for h in alt_ft[ok].tolist()]
    return v_mps / a


__all__ = ["G0", "FT", "Unit", "BASE", "UNITS", "CHANNEL_QUANTITIES", "units_of", "unit_problem", "factor",
           "describe", "is_speed", "mach_from_speed"]
