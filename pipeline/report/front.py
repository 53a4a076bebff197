"""Page 1 of the flight report: the title block and the verdict, read from the typed results.

* :func:`title_block`: the document identifier ``SM-F<NNN>-<input hash[:12]>``, its revision
  ``<software version>+<commit>``, the input hash (:func:`pipeline.trace.input_hash`), the software
  version and commit, the name of the flight's evidence pack, the roles of the approval block.
* :func:`verdict_summary`, :func:`verdict_rows`: the flight's verdict and every test point cleared /
  not cleared against the requirement, with the reasons in words (:func:`verdict_reasons`).
* :data:`HEADERS`: the margins.csv columns in words with their units, the column headers of the
  report and the campaign overview.

Plain values for the templates, no formatting beyond the reasons' sentences (whose numbers are
printed by :func:`pipeline.results.fmt.number`, as margins.csv prints them).
"""
from __future__ import annotations

from ..estimate.config import RequirementConfig
from ..estimate.clearance.verdict import HEADLINE_METHOD
from ..results.schema import FlightResults, SegmentResult
from ..trace import SHORT

#: the margins.csv columns in words, with their units: the report's and the overview's column headers
#: (the CSV name is kept in the header's ``title`` attribute, shown on hover)
HEADERS = {
    "gm_db": "upper gain margin (dB)", "wpc_hz": "phase crossover (Hz)",
    "gm_lower_db": "lower gain margin (dB)", "wpc_lower_hz": "lower phase crossover (Hz)",
    "pm_deg": "phase margin (deg)", "wgc_hz": "gain crossover (Hz)",
    "n_crossings": "crossings (gain / phase)", "zone_pass": "exclusion zone",
}
#: the approval block: the roles that sign the report, in order
APPROVALS = ("prepared", "checked", "approved")


def document_id(results: FlightResults, ihash: str) -> str:
    """The report's document identifier: ``SM-F<NNN>-<first 12 hex digits of the input hash>``.

    The same inputs (log, aircraft, settings, overrides, software version) give the same identifier, and
    it names the same run as the evidence pack ``flight_<NNN>_<hash[:12]>.zip``.
    """
    return f"SM-F{results.flight:03d}-{ihash[:SHORT]}"


def revision(results: FlightResults) -> str:
    """The document's revision: ``<software version>+<commit>`` of the software that made the results.

    The document identifier already changes with every input and with the software version (both are in
    the input hash); what else changes the document is the build of the software, so the revision is its
    commit (``unknown`` when not recorded).  Derived, never counted: the same results always give the
    same revision, and two renders of them the same document.
    """
    p = results.provenance
    return f"{p.version}+{p.commit or 'unknown'}"


def title_block(results: FlightResults) -> dict:
    """What the title block shows: document identifier, revision, input hash, software version and commit."""
    from ..trace import input_hash, settings_hash

    ih = input_hash(results)
    p = results.provenance
    return {"document_id": document_id(results, ih), "revision": revision(results), "input_hash": ih,
            "input_hash_short": ih[:SHORT], "settings_hash": settings_hash(results.settings),
            "software": f"{p.software} {p.version}", "commit": p.commit or "unknown",
            "pack": f"flight_{results.flight:03d}_{ih[:SHORT]}.zip", "approvals": list(APPROVALS)}


# --------------------------------------------------------------------------- the verdict in words

def verdict_reasons(seg: SegmentResult, req: RequirementConfig | None = None) -> list[str]:
    """Why a test point is not cleared, one clause per requirement it misses, e.g.
    ``lower gain margin -3.40 dB, the requirement is ≤ -6.00 dB``; empty for a cleared test point.

    These are the results' own words (:func:`pipeline.estimate.clearance.verdict.verdict`, the test point's
    ``verdict_reason``): the same in margins.csv, the campaign overview and the console.  ``req`` is
    accepted for the callers' convenience and not used: the verdict was made against the settings
    the results carry.
    """
    if seg.verdict == "cleared":
        return []
    return [w for w in (seg.verdict_reason or "not cleared").split("; ") if w]


def verdict_notes(seg: SegmentResult, e) -> list[str]:
    """What a *cleared* test point must be read with: its headline estimate's qualifiers and notes
    (``extrapolated: …``, ``unmodelled: …``), so that a cleared row never shows plain green over a note that
    the results carry; empty for a row not cleared (its reasons say it) and for a clean estimate."""
    if seg.verdict != "cleared" or e is None:
        return []
    return [f"{i.code.value}: {i.detail}" if i.detail else i.code.value for i in e.issues if i.code.qualifier]


def verdict_rows(results: FlightResults) -> list[dict]:
    """The page-1 summary table: every test point, its headline margins with their intervals, Method III's
    beside them, the disk and delay margins, its verdict and why in words."""
    req = results.settings.requirement
    out = []
    for seg in results.segments:
        g, e = seg.segment, seg.estimate("flight", HEADLINE_METHOD)
        m = e.margins if e is not None else None
        iii = seg.estimate("flight", "III")
        ci, rob = (m.interval, m.robust) if m else (None, None)
        out.append({"name": g.name, "mach": g.mach, "alt_ft": g.alt_ft, "gear_down": g.gear_down,
                    "gm_db": m.gm_db if m else None, "gm_lower_db": m.gm_lower_db if m else None,
                    "pm_deg": m.pm_deg if m else None, "zone": m.zone if m else None, "ci": ci,
                    "disk_gm_db": rob.disk_gm_db if rob else None, "disk_pm_deg": rob.disk_pm_deg if rob else None,
                    "delay_margin_ms": rob.delay_margin_ms if rob else None,
                    "iii": iii.margins if iii is not None and HEADLINE_METHOD != "III" else None,
                    "iii_verdict": iii.verdict if iii is not None else None,
                    "cleared": seg.verdict == "cleared", "verdict": seg.verdict,
                    "reasons": verdict_reasons(seg, req), "notes": verdict_notes(seg, e),
                    "next": seg.next.advice if seg.next is not None else None})
    return out


def verdict_summary(results: FlightResults) -> dict:
    """The flight's stored verdict (``results.verdict``, :func:`pipeline.estimate.clearance.verdict.flight_verdict`) as
    page 1 shows it: the word in capitals, the counts and the headline sentence."""
    v = results.verdict
    return {"word": v.verdict.upper(), "cleared": v.verdict == "cleared", "n": sum(v.counts.values()),
            "n_cleared": v.counts.get("cleared", 0), "not_cleared": [k for k, w in v.members.items() if w != "cleared"],
            "headline": v.headline}


__all__ = ["HEADERS", "APPROVALS", "document_id", "revision", "title_block", "verdict_reasons", "verdict_notes",
           "verdict_rows",
           "verdict_summary"]
