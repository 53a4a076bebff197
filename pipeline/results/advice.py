"""The record of what to fly next at an inconclusive test point (``SegmentResult.next`` in ``results.json``).

Computed by :func:`pipeline.plan.advice.next_manoeuvre` (docs/plan.md, During the flight) and only rendered by
the report, the console of ``margins watch`` and the live page.
"""
from __future__ import annotations

from .types import Floats, Num, Record


class NextManoeuvre(Record):
    """What to fly next at a test point whose verdict is ``inconclusive``, and what it is expected to give.

    The half-widths are 95 % (the ``[methods] confidence`` level) interval half-widths of Method IV after fusing
    this test point's manoeuvre with 0, 1, 2 and 3 more of the advised one: the interval Method IV gave now,
    scaled by the Cramér–Rao bound's ratio of the fused to the present information (docs/plan.md)."""

    advice: str
    """The advice in words, e.g. ``repeat the 3-2-1-1 at T = 1.10 s, 1.3× the amplitude (0.83 stick units):
    expected PM interval ±1.10° after fusion (now ±1.60°; the estimate is 1.90° from the requirement)``; where a
    qualifier of the fit, not the intervals, keeps the point from clearing, it says so."""
    pulse_width_s: Num
    """Pulse unit T of the advised 3-2-1-1, s (the planner's recommendation with this manoeuvre's noise)."""
    amplitude: Num
    """Its stick amplitude, stick units off trim (the largest within the load-factor limit)."""
    amplitude_ratio: Num
    """Its amplitude over this manoeuvre's (``segment.amplitude``)."""
    peak_dnz_g: Num
    """Its predicted peak normal load-factor increment, g."""
    dnz_max_g: Num
    """The load-factor increment limit it was held to, g (the aircraft file's ``[limits]`` or ``[plan]``)."""
    more: int
    """Further manoeuvres advised: the fewest (1-3) whose fused interval of the deciding margin is expected to
    be narrower than its distance from the requirement; 3 when none is."""
    decided: bool
    """Whether ``more`` manoeuvres are expected to decide the deciding margin (False: too close to the
    requirement for three, or a qualifier of the fit bars the clearance)."""
    margin: str
    """The deciding margin (``gm_db``, ``gm_lower_db`` or ``pm_deg``): the one whose interval straddles its
    requirement and needs the most manoeuvres; without a straddling one, the least precisely known."""
    barred_by: str = ""
    """The qualifiers of this manoeuvre's fit that bar its clearance (``on bound``, ``unmodelled``, ``off table``,
    …; empty: none): a clearance then needs fits free of them, whatever the intervals."""
    gm_db_half: Floats
    """Upper gain margin's expected half-width after 0, 1, 2, 3 more manoeuvres fused, dB (None: no such margin)."""
    gm_lower_db_half: Floats
    """Lower gain margin's expected half-width after 0, 1, 2, 3 more, dB."""
    pm_deg_half: Floats
    """Phase margin's expected half-width after 0, 1, 2, 3 more, deg."""
    model: str
    """The model the bound was taken at, in words (Method IV's identified model, or the design table)."""
    noise: str
    """The noise model, in words (this manoeuvre's measured residual spectra)."""


__all__ = ["NextManoeuvre"]
