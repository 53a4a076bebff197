"""Per-flight fusion: a flight's manoeuvres at the same flight condition, fused into ``FlightResults.fused``.

The same fusion as the campaign's (:mod:`pipeline.fusion.fuse`, the ``[fusion]`` settings: method,
source, tolerances, ``min_manoeuvres``), over one flight's rows: a test point flown twice in one
flight gets one fused estimate with its interval in ``results.json`` (``fused``), the members named;
``campaign.csv`` fuses across the campaign's flights as before.
"""
from __future__ import annotations

from ..results import schema as rm
from ..results.table import extras, row
from .fuse import MARGINS, FusedPoint, estimates_from_rows, fuse
from .table import fused_verdict

#: how a fused interval is obtained, in words (``MarginInterval.method``)
METHOD = "inverse-variance fusion of the members' intervals, widened by the Birge ratio when they disagree"


def flight_fused(segments: list[rm.SegmentResult], *, flight: int, settings) -> list[rm.FusedEstimate]:
    """The fused estimates of one flight's segments (empty when fusion is off or no condition repeats)."""
    cfg = settings.fusion
    if not cfg.enabled:
        return []
    rows = [{**row(s, e), **extras(e, s.linear), "flight": flight,
             "gear_down": "true" if s.segment.gear_down else "false"}
            for s in segments for e in s.estimates]
    return [_estimate(p, settings.requirement) for p in fuse(estimates_from_rows(rows, config=cfg), config=cfg)]


def _estimate(p: FusedPoint, requirement) -> rm.FusedEstimate:
    iv = None
    if p.level is not None:
        iv = rm.MarginInterval(level=p.level, method=METHOD + (f" ({p.note})" if p.note else ""),
                               **{k + s: getattr(p, k + s) for k in MARGINS for s in ("_lo", "_hi")})
    margins = rm.MarginSet(gm_db=p.gm_db, wpc_hz=None, gm_lower_db=p.gm_lower_db, wpc_lower_hz=None,
                           pm_deg=p.pm_deg, wgc_hz=None, interval=iv)
    verdict, why = fused_verdict(p, requirement)
    est = rm.Estimate(source=p.source, method=f"{p.method}-fused", status=p.status, usable=True, margins=margins,
                      issues=[rm.IssueRecord(code=c, detail=d) for c, d in p.issues], verdict=verdict,
                      verdict_reason=why + (f" — {p.note}" if p.note else ""))
    return rm.FusedEstimate(segments=list(p.segments), estimate=est)


__all__ = ["flight_fused", "METHOD"]
