"""Fused points as rows of ``campaign.csv``, with their verdicts (:mod:`pipeline.fusion.fuse`; the verdict's rule:
:func:`pipeline.estimate.clearance.verdict.fused_verdict`)."""
from __future__ import annotations

from typing import Iterable

from .fuse import VALUES, FUSED_COLUMNS, MARGINS, FusedPoint


def fused_verdict(p: FusedPoint, requirement) -> tuple[str, str]:
    """``(verdict, why)`` of a fused point against ``requirement``
    (:func:`pipeline.estimate.clearance.verdict.fused_verdict` of its margins, interval and members' qualifiers)."""
    from ..estimate.clearance.verdict import fused_verdict as rule

    iv = {k: (getattr(p, k + "_lo"), getattr(p, k + "_hi")) for k in MARGINS}
    iv["level"] = p.level or 0.95
    return rule(status=p.status, gm_db=p.gm_db, gm_lower_db=p.gm_lower_db, pm_deg=p.pm_deg, interval=iv,
                issues=p.issues, requirement=requirement)


def fused_rows(points: Iterable[FusedPoint], *, requirement=None) -> list[dict[str, str]]:
    """Rows for ``campaign.csv``, one per fused point, as the CSV prints them (strings).

    Every key of :data:`FUSED_COLUMNS` is present.  ``flight`` / ``segment`` are the members'
    joined by ``+``; ``method`` is ``<method>-fused``; numbers are printed by
    :func:`pipeline.results.fmt.number`, as ``margins.csv`` prints them (``NaN`` when missing);
    ``status`` is ``ok`` or the members' qualifiers; the note is in ``verdict_reason``; the other
    columns are empty.

    Parameters
    ----------
    points : iterable of FusedPoint
    requirement : RequirementConfig, optional
        When given, each row's ``verdict`` / ``verdict_reason`` are the fused point's against it
        (:func:`fused_verdict`), the note after the reason (`` — `` between); else the verdict is empty.
    """
    from ..results import fmt  # numpy: imported when rows are printed

    out = []
    for p in points:
        if requirement is not None:
            why_v = fused_verdict(p, requirement)
        r = dict.fromkeys(FUSED_COLUMNS, "")
        r.update(flight="+".join(str(f) for f in p.flights), segment="+".join(p.segments), source=p.source,
                 method=f"{p.method}-fused", mach=fmt.number(p.mach, "mach"), alt_ft=fmt.number(p.alt_ft, "alt_ft"),
                 gear_down=fmt.number(p.gear_down), status=p.status, verdict_reason=p.note,
                 ci_level=fmt.number(p.level, "ci_level"))
        if requirement is not None:
            r.update(verdict=why_v[0], verdict_reason=" — ".join(w for w in (why_v[1], p.note) if w))
        r.update({k: fmt.number(getattr(p, k), k) for k in VALUES})
        out.append(r)
    return out


__all__ = ["fused_rows", "fused_verdict"]
