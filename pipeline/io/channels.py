"""The flight-log contract's columns (DESIGN.md §5, docs/flight-log.md), in order."""
from __future__ import annotations

#: float64 channels, in order
FLOAT_CHANNELS: tuple[str, ...] = ("time_s", "stick_pitch", "p1_deg", "p2_deg", "q_dps", "nz_g",
                                   "mach", "alt_ft")
#: bool channels
BOOL_CHANNELS: tuple[str, ...] = ("gear_down",)
#: every contract channel, in order
CHANNELS: tuple[str, ...] = FLOAT_CHANNELS + BOOL_CHANNELS

__all__ = ["FLOAT_CHANNELS", "BOOL_CHANNELS", "CHANNELS"]
