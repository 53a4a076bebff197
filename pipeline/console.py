"""The verdict on the console: the last lines of ``margins run`` and ``margins campaign``.

Each command ends with one line per test point that is not cleared, its reason in the words of
margins.csv's ``verdict_reason``, and a last line with the verdict, the counts and where to read more::

      F8_seg3  NOT CLEARED — lower gain margin -3.40 dB, the requirement is ≤ -6.00 dB
    flight 8: NOT CLEARED: 3 of 5 test points cleared, 1 not cleared, 1 inconclusive -> reports/flight_008/report.html
    campaign: NOT CLEARED: 10 of 12 test points cleared, 2 not cleared; 1 flight failed -> reports/index.html

Only words here (``margins run`` itself: :func:`pipeline.run.run_command`).  Nothing is decided here: each
line says a stored verdict (a test point's ``verdict``, a flight's ``results.verdict``, a campaign's
``campaign.json``, all made by :mod:`pipeline.estimate.clearance.verdict`) and its stored counts.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from .text import plural

#: at most this many not-cleared test points are listed on the console; the rest are counted
MAX_POINTS = 20
#: the verdict words of a test point, in the order the counts are said
ORDER = ("cleared", "not cleared", "inconclusive")


def counts_phrase(counts: Mapping[str, int]) -> str:
    """``3 of 5 test points cleared, 1 not cleared, 1 inconclusive`` from the number of test points of each
    verdict (``no test point`` when there is none)."""
    n = sum(counts.values())
    if n == 0:
        return "no test point"
    words = sorted(counts, key=lambda k: (ORDER.index(k) if k in ORDER else len(ORDER), k))
    head = f"{counts.get('cleared', 0)} of {plural(n, 'test point')} cleared"
    return ", ".join([head] + [f"{counts[k]} {k}" for k in words if k != "cleared" and counts[k]])


def point_line(name: str, verdict: str, reason: str | None) -> str:
    """``  F8_seg3  NOT CLEARED — <reason>``: a test point that is not cleared, as ``margins watch`` says it."""
    return f"  {name}  {verdict.upper()} — {reason or verdict}"


def point_lines(points: list[tuple], *, where: Path | str) -> list[str]:
    """:func:`point_line` of each ``(name, verdict, reason[, advice])`` (at most :data:`MAX_POINTS`, then a
    count); an inconclusive point's advice on what to fly next (``SegmentResult.next``) on a line of its own."""
    lines = []
    for p in points[:MAX_POINTS]:
        lines.append(point_line(*p[:3]))
        if len(p) > 3 and p[3]:
            lines.append(f"    next: {p[3]}")
    if len(points) > MAX_POINTS:
        lines.append(f"  … and {len(points) - MAX_POINTS} more test points not cleared (see {where})")
    return lines


def flight_verdict_lines(results, *, where: Path | str) -> list[str]:
    """The not-cleared test points of one flight and its verdict line, pointing at ``where`` (its report, or
    its margins.csv without one)."""
    v = results.verdict
    bad = [(s.segment.name, s.verdict, s.verdict_reason, s.next.advice if getattr(s, "next", None) else None)
           for s in results.segments if s.verdict != "cleared"]
    return point_lines(bad, where=where) + [
        f"flight {results.flight}: {v.verdict.upper()}: {counts_phrase(v.counts)} -> {where}"]


def campaign_verdict_lines(overview, *, where: Path | str) -> list[str]:
    """The not-cleared test points of a campaign (``overview``: its
    :class:`~pipeline.results.overview.CampaignOverview`) and its verdict line, pointing at ``where``."""
    bad = [(f"flight {p.flight} {p.segment}", p.verdict, p.verdict_reason) for p in overview.not_cleared]
    failed = f"; {plural(len(overview.failures), 'flight')} failed" if overview.failures else ""
    return point_lines(bad, where=where) + [
        f"campaign: {overview.verdict}: {counts_phrase(overview.counts)}{failed} -> {where}"]


__all__ = ["counts_phrase", "point_line", "point_lines", "flight_verdict_lines", "campaign_verdict_lines"]
