"""Verdicts: is a test point cleared against the requirement?

A margins row is ``cleared`` when its margins are usable (nothing worse than a
qualifier in its status), ``gm_db ≥ gm_db_min``, ``gm_lower_db ≤ gm_lower_db_max``
(when the loop has a lower gain margin), ``pm_deg ≥ pm_deg_min`` and its Nichols
curve stays outside the exclusion zone (``[methods.zone]``); otherwise it is
``not cleared``, and ``verdict_reason`` says why in words, e.g. ``lower GM -3.40
dB, needs <= -6.00 dB``.  A test point's verdict is that of its headline method
on flight data (Method III).

The ``[requirement]`` settings table, :class:`RequirementConfig`, is defined in :mod:`pipeline.estimate.config`
(importable without numpy or scipy, for :mod:`pipeline.settings`) and re-exported here.
"""
from __future__ import annotations

from typing import Literal

from .config import RequirementConfig

#: the method whose flight-data verdict is the test point's
HEADLINE_METHOD = "III"

Verdict = Literal["cleared", "not cleared"]


def verdict(*, usable: bool, status: str, gm_db, gm_lower_db, pm_deg, zone_passed: bool | None,
            zone_metric=None, requirement: RequirementConfig) -> tuple[Verdict, str]:
    """``(verdict, reason in words)`` of one set of margins against the requirement."""
    r = requirement
    if not usable:
        return "not cleared", f"no usable margin: {status}"
    why = []
    if gm_db is None or gm_db < r.gm_db_min:
        why.append("no upper GM" if gm_db is None else f"upper GM {gm_db:.2f} dB, needs >= {r.gm_db_min:.2f} dB")
    if gm_lower_db is not None and gm_lower_db > r.gm_lower_db_max:
        why.append(f"lower GM {gm_lower_db:.2f} dB, needs <= {r.gm_lower_db_max:.2f} dB")
    if pm_deg is None or pm_deg < r.pm_deg_min:
        why.append("no PM" if pm_deg is None else f"PM {pm_deg:.2f} deg, needs >= {r.pm_deg_min:.2f} deg")
    if zone_passed is False:
        m = "" if zone_metric is None else f" (closest approach {zone_metric:.3f} < 1)"
        why.append(f"the Nichols curve enters the exclusion zone{m}")
    if why:
        return "not cleared", "; ".join(why)
    return "cleared", (f"upper GM {gm_db:.2f} dB >= {r.gm_db_min:.2f}, "
                       + (f"lower GM {gm_lower_db:.2f} dB <= {r.gm_lower_db_max:.2f}, " if gm_lower_db is not None
                          else "no lower GM, ")
                       + f"PM {pm_deg:.2f} deg >= {r.pm_deg_min:.2f}, outside the exclusion zone")


__all__ = ["RequirementConfig", "verdict", "HEADLINE_METHOD", "Verdict"]
