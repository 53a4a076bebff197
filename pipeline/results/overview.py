"""The campaign overview: what ``OUT/index.html`` / ``OUT/index.pdf`` show, as typed values.

:func:`build_overview` reads ``OUT/campaign.csv`` (every margins row of every
flight, :func:`pipeline.batch.records.write_campaign_table`) and the states of
the flights in this run (:class:`FlightState`, built by the campaign runner) and
assembles a :class:`CampaignOverview`: the campaign verdict, what is new in this
run, the failures in words, and one :class:`PointRow` per test point.  Nothing
here formats, plots or templates (:mod:`pipeline.report.overview` does); numbers
stay numbers (``None`` where the CSV says ``NaN`` or nothing), so the page prints
them through :func:`pipeline.results.fmt.number` with the digits of margins.csv.

Rules
-----
* A test point is a (flight, segment); its verdict is that of the headline
  method (:data:`~pipeline.estimate.clearance.verdict.HEADLINE_METHOD`) on flight data (the
  row ``source="flight"``, ``method="IV"``); without such a row it is ``not
  cleared`` ("no Method IV estimate on flight data"), as in the flight's results.
* The campaign's verdict is the one stored in ``OUT/campaign.json``
  (:mod:`pipeline.results.campaign`; its rule, over the flights' stored verdicts:
  :func:`pipeline.estimate.clearance.verdict.campaign_verdict`); nothing here decides one.
* The dynamic pressure of a test point is ``q = ½ ρ (M a)²`` in the ISA
  (:func:`pipeline.model.atmosphere.isa`) at its Mach and altitude, in kPa: a
  derived number, not a column of margins.csv.
* The normalised margin of a test point (:func:`normalised_margin`) is the
  smallest of ``gm_db / gm_db_min``, ``gm_lower_db / gm_lower_db_max`` and
  ``pm_deg / pm_deg_min`` of its flight-data headline-method row (≥ 1: meets the
  requirement in that margin); the envelope figure is coloured by it.
* The link of a test point is ``flight_<NNN>/report.html#seg-<segment>``
  (:func:`segment_anchor`), relative to ``OUT``, when the flight has a report.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from urllib.parse import quote

from ..estimate.clearance.verdict import HEADLINE_METHOD, Aggregate, RequirementConfig, point_verdict
from ..estimate.config import FusionConfig
from .campaign import CAMPAIGN_METHOD, read_campaign_json

#: the change words of a flight in this run, in the order "what's new" lists them
CHANGES = ("added", "changed", "retried", "forced", "unchanged")
#: the start of a failed flight's log row (pipeline.run.process_flight), left out of its reason
_LOG_PREFIX = re.compile(r"flight\s+\d+:\s*(FAILED at [^:]*:\s*)?")


@dataclass(frozen=True)
class FlightState:
    """One flight of the campaign in this run (built by the campaign runner)."""

    flight: int  #: flight number
    log: str  #: the log's file name, e.g. "flight_011.parquet"
    #: "added" (no previous outputs), "changed" (recomputed: an input or the software changed), "retried"
    #: (nothing changed, it failed last time), "forced" (--force), "unchanged" (up to date, not run this time)
    change: str
    status: str  #: "ok", "partial" (some segment failed) or "failed"
    stage: str | None  #: the stage that failed, if any
    kind: str | None  #: the kind of fault (e.g. "flight log", "aircraft file", "internal error")
    message: str  #: the per-flight log row, or the failure in words
    report: str | None  #: relative link to the flight's report, e.g. "flight_008/report.html", None if none


@dataclass(frozen=True)
class RowMargins:
    """Margins of one margins.csv row (``None``: missing), and its status words."""

    gm_db: float | None
    gm_lower_db: float | None
    pm_deg: float | None
    status: str = ""
    disk_gm_db: float | None = None  #: disk-based gain margin, dB (model-based rows only)
    disk_pm_deg: float | None = None  #: disk-based phase margin, deg
    delay_margin_ms: float | None = None  #: delay margin, ms
    ci: dict | None = None  #: ``{"gm_db": (lo, hi), ...}`` and ``"level"`` (None: no interval)


@dataclass(frozen=True)
class PointRow:
    """One test point of the campaign: a segment of a flight."""

    flight: int
    segment: str
    mach: float | None
    alt_ft: float | None
    q_kpa: float | None  #: dynamic pressure in the ISA, kPa (derived, see the module's notes)
    gear_down: bool | None
    flight_head: RowMargins | None  #: headline method on flight data (None: no such row)
    replay_head: RowMargins | None  #: headline method on the replay (None: no replay)
    linear: RowMargins  #: the linear model at the same flight condition
    verdict: str  #: "cleared", "not cleared" or "inconclusive"
    verdict_reason: str
    normalised: float | None  #: :func:`normalised_margin` (None: no margin)
    link: str | None  #: ``flight_<NNN>/report.html#seg-<segment>``, None without a report
    flight_failed: bool = False  #: the flight failed in this run: the row is from its last written output
    #: Method IV's identified model on flight data, ``{parameter: (ratio to the table, lo, hi, the table's relative
    #: scatter)}`` (the ratio's interval), read from the flight's results.json; empty when it has none
    identified: dict = field(default_factory=dict)
    off_table: bool = False  #: the identified model's prior-data conflict released the table's prior


@dataclass(frozen=True)
class Failure:
    """A flight that failed in this run, in words."""

    flight: int
    log: str
    stage: str | None
    kind: str | None
    reason: str
    report: str | None


@dataclass(frozen=True)
class FlightSummary:
    """A flight of this run with its test points counted."""

    state: FlightState
    n_points: int
    n_cleared: int
    verdict: str = ""  #: the flight's stored verdict ("failed": no current results), as campaign.json holds it


@dataclass(frozen=True)
class WhatsNew:
    """What changed in this run (flight numbers, ascending)."""

    added: list[int] = field(default_factory=list)
    changed: list[int] = field(default_factory=list)
    retried: list[int] = field(default_factory=list)
    forced: list[int] = field(default_factory=list)
    unchanged: list[int] = field(default_factory=list)
    failed: list[int] = field(default_factory=list)
    partial: list[int] = field(default_factory=list)

    @property
    def run(self) -> list[int]:
        """The flights processed in this run."""
        return sorted(self.added + self.changed + self.retried + self.forced)


@dataclass(frozen=True)
class CampaignOverview:
    """Everything the campaign overview shows."""

    campaign: Aggregate  #: the campaign's stored verdict (``campaign.json``)
    new: WhatsNew
    flights: list[FlightSummary]  #: every flight of the run, by number
    failures: list[Failure]  #: the flights that failed
    not_cleared: list[PointRow]  #: the test points not cleared (any verdict but "cleared")
    points: list[PointRow]  #: every test point, by flight then time order
    requirement: RequirementConfig
    headline_method: str = HEADLINE_METHOD
    fused: list[dict] = field(default_factory=list)  #: the fused rows of campaign.csv (strings, CSV order)
    fusion: FusionConfig = FusionConfig()  #: how they were fused (the run's ``[fusion]``)

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def verdict(self) -> str:
        """CLEARED, NOT CLEARED or INCONCLUSIVE: the stored verdict's word in capitals."""
        return self.campaign.verdict.upper()

    @property
    def headline(self) -> str:
        """The verdict in a sentence, e.g. "NOT CLEARED: 2 flights failed (…); 3 of 40 test points not cleared"."""
        return self.campaign.headline

    @property
    def counts(self) -> dict[str, int]:
        """Test points per verdict word (the stored verdict's)."""
        return self.campaign.counts


# --------------------------------------------------------------------------- small helpers

def segment_anchor(segment: str) -> str:
    """The id of a segment's section in the flight report: ``seg-<segment>``."""
    return "seg-" + segment


def report_link(report: str, segment: str) -> str:
    """``<report>#seg-<segment>`` (the segment URL-quoted)."""
    return f"{report}#{quote(segment_anchor(segment), safe='-_.~')}"


def dynamic_pressure_kpa(mach: float | None, alt_ft: float | None) -> float | None:
    """``½ ρ V²`` (kPa) at ``mach`` and ``alt_ft`` in the ISA; None when either is missing."""
    if mach is None or alt_ft is None:
        return None
    from ..model.aircraft import dynamic_pressure_kpa as qbar_kpa  # the product's one ISA (loads scipy: imported
    #                                                                 only when the page is drawn)
    return qbar_kpa(mach, alt_ft)


def normalised_margin(m: RowMargins | None, r: RequirementConfig) -> float | None:
    """Smallest of gm_db / gm_db_min, gm_lower_db / gm_lower_db_max, pm_deg / pm_deg_min (≥ 1: met).

    A margin missing, or a requirement of 0 (or of the wrong sign), is left out; None when nothing is left.
    """
    if m is None:
        return None
    terms = []
    if m.gm_db is not None and r.gm_db_min > 0:
        terms.append(m.gm_db / r.gm_db_min)
    if m.gm_lower_db is not None and r.gm_lower_db_max < 0:
        terms.append(m.gm_lower_db / r.gm_lower_db_max)
    if m.pm_deg is not None and r.pm_deg_min > 0:
        terms.append(m.pm_deg / r.pm_deg_min)
    return min(terms) if terms else None


def _num(s: str) -> float | None:
    """A CSV number (``NaN`` or empty: None)."""
    s = (s or "").strip()
    if not s or s.lower() == "nan":
        return None
    x = float(s)
    return None if math.isnan(x) else x


def _bool(s: str) -> bool | None:
    return {"true": True, "false": False}.get((s or "").strip().lower())


def _margins(r: dict, prefix: str = "", status: str = "") -> RowMargins:
    ci = None
    if not prefix and _num(r.get("ci_level", "")) is not None:
        ci = {k: (_num(r.get(k + "_lo", "")), _num(r.get(k + "_hi", ""))) for k in ("gm_db", "gm_lower_db", "pm_deg")}
        ci["level"] = _num(r["ci_level"])
    return RowMargins(_num(r.get(prefix + "gm_db", "")), _num(r.get(prefix + "gm_lower_db", "")),
                   _num(r.get(prefix + "pm_deg", "")), status, _num(r.get(prefix + "disk_gm_db", "")),
                   _num(r.get(prefix + "disk_pm_deg", "")), _num(r.get(prefix + "delay_margin_ms", "")), ci)


def is_fused(r: dict) -> bool:
    """A fused row of campaign.csv (:mod:`pipeline.fusion.fuse`): ``method`` ends in ``-fused``."""
    return str(r.get("method", "")).endswith("-fused")


def is_campaign(r: dict) -> bool:
    """The campaign's own row of campaign.csv: ``method`` ``campaign``, its verdict and reason."""
    return r.get("method") == CAMPAIGN_METHOD


# --------------------------------------------------------------------------- reading campaign.csv

def read_rows(path: Path) -> list[dict]:
    """The rows of ``campaign.csv`` as strings (none when the file is missing)."""
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        return []
    df = pd.read_csv(path, keep_default_na=False, dtype=str)
    return df.to_dict("records")


def _point(flight: int, rows: list[dict], *, link: str | None, failed: bool, r: RequirementConfig) -> PointRow:
    """The test point of one (flight, segment) from its rows (in CSV order)."""
    head = next((x for x in rows if x["source"] == "flight" and x["method"] == HEADLINE_METHOD), None)
    rep = next((x for x in rows if x["source"] == "replay" and x["method"] == HEADLINE_METHOD), None)
    first = rows[0]
    mach, alt = _num(first["mach"]), _num(first["alt_ft"])
    fl = None if head is None else _margins(head, status=head["status"])
    verdict, why = point_verdict((x["source"], x["method"], x["verdict"], x["verdict_reason"]) for x in rows)
    return PointRow(
        flight=flight, segment=first["segment"], mach=mach, alt_ft=alt, q_kpa=dynamic_pressure_kpa(mach, alt),
        gear_down=_bool(first["gear_down"]), flight_head=fl,
        replay_head=None if rep is None else _margins(rep, status=rep["status"]),
        linear=_margins(head or first, "linear_"), verdict=verdict, verdict_reason=why,
        normalised=normalised_margin(fl, r), link=None if link is None else report_link(link, first["segment"]),
        flight_failed=failed)


def _report_of(out: Path, flight: int, state: FlightState | None) -> str | None:
    """The flight's report link: the state's, else ``flight_<NNN>/report.html`` if the file exists."""
    if state is not None:
        return state.report
    rel = f"flight_{flight:03d}/report.html"
    return rel if (Path(out) / rel).is_file() else None


def identified_models(out: Path, flight: int) -> dict[str, tuple[dict, bool]]:
    """Per segment, Method IV's identified model on flight data from ``OUT/flight_<NNN>/results.json``:
    ``{segment: ({parameter: (ratio, lo, hi, relative scatter)}, off_table)}``; empty when the file is missing or unreadable
    (the overview shows what campaign.csv holds either way).  Read as plain JSON, without the typed model:
    only these fields are needed, of up to a campaign's worth of files."""
    import json

    path = Path(out) / f"flight_{flight:03d}" / "results.json"
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    got = {}
    for seg in raw.get("segments") or []:
        for e in seg.get("estimates") or []:
            fit = e.get("fit") or {}
            if e.get("source") == "flight" and e.get("method") == HEADLINE_METHOD and fit.get("identified"):
                name = (seg.get("segment") or {}).get("name")
                ratios = {i["name"]: (i.get("ratio"), i.get("ratio_lo"), i.get("ratio_hi"),
                                      abs(i["table_sd"] / i["table"]) if i.get("table_sd") is not None and i.get("table")
                                      else None) for i in fit["identified"]}
                got[name] = (ratios, bool((fit.get("conflict") or {}).get("released")))
    return got


def point_rows(out: Path, rows: list[dict], states: dict[int, FlightState], r: RequirementConfig) -> list[PointRow]:
    """One :class:`PointRow` per (flight, segment) of ``rows``, by flight, segments in CSV (time) order."""
    groups: dict[tuple[int, str], list[dict]] = {}
    for x in rows:
        if not is_fused(x) and not is_campaign(x):  # a fused row spans manoeuvres: shown in its own table
            groups.setdefault((int(x["flight"]), x["segment"]), []).append(x)
    out_rows = []
    models: dict[int, dict] = {}
    for (n, seg), g in sorted(groups.items(), key=lambda kv: kv[0][0]):  # stable: segments keep their order
        st = states.get(n)
        p = _point(n, g, link=_report_of(out, n, st), failed=st is not None and st.status == "failed", r=r)
        if n not in models:
            models[n] = identified_models(out, n)
        ident, off = models[n].get(seg, ({}, False))
        out_rows.append(replace(p, identified=ident, off_table=off))
    return out_rows


# --------------------------------------------------------------------------- the verdict and what's new

def whats_new(states: list[FlightState]) -> WhatsNew:
    """The flights of this run by change, and those that failed or partly failed."""
    by = {c: sorted(s.flight for s in states if s.change == c) for c in CHANGES}
    return WhatsNew(added=by["added"], changed=by["changed"], retried=by["retried"], forced=by["forced"],
                    unchanged=by["unchanged"],
                    failed=sorted(s.flight for s in states if s.status == "failed"),
                    partial=sorted(s.flight for s in states if s.status == "partial"))


def failure_reason(s: FlightState) -> str:
    """The failure in words: the state's message without the log row's ``flight  N: FAILED at <stage>:`` prefix
    (the page shows the flight and the stage beside it)."""
    m = _LOG_PREFIX.match(s.message)
    return s.message[m.end():] if m and m.end() < len(s.message) else s.message


def failures(states: list[FlightState]) -> list[Failure]:
    """The failed flights in words: flight, log, stage, kind and the reason."""
    return [Failure(flight=s.flight, log=s.log, stage=s.stage, kind=s.kind, reason=failure_reason(s), report=s.report)
            for s in sorted(states, key=lambda s: s.flight) if s.status == "failed"]


def build_overview(out: Path, states: list[FlightState], *, requirement: RequirementConfig,
                   fusion: FusionConfig = FusionConfig()) -> CampaignOverview:
    """The campaign overview of ``OUT`` after a run: ``OUT/campaign.csv`` and the flights' ``states``.

    ``requirement`` is the run's ``Settings().requirement`` (its values are shown on the page and drawn on
    the figures; the verdicts themselves are those stored: the test points' of campaign.csv, the flights' and
    the campaign's of ``OUT/campaign.json``, :mod:`pipeline.results.campaign`).
    """
    out = Path(out)
    by_flight = {s.flight: s for s in states}
    rows = read_rows(out / "campaign.csv")
    points = point_rows(out, rows, by_flight, requirement)
    stored = read_campaign_json(out)
    summaries = [FlightSummary(state=by_flight[n], n_points=sum(p.flight == n for p in points),
                               n_cleared=sum(p.flight == n and p.verdict == "cleared" for p in points),
                               verdict=stored.members.get(str(n), ""))
                 for n in sorted(by_flight)]
    return CampaignOverview(campaign=stored, new=whats_new(states), flights=summaries, failures=failures(states),
                            not_cleared=[p for p in points if p.verdict != "cleared"], points=points,
                            requirement=requirement, fused=[r for r in rows if is_fused(r)], fusion=fusion)


__all__ = ["FlightState", "RowMargins", "PointRow", "Failure", "FlightSummary", "WhatsNew", "CampaignOverview",
           "build_overview", "identified_models", "is_fused", "is_campaign", "whats_new", "failures", "failure_reason", "point_rows", "read_rows",
           "normalised_margin", "dynamic_pressure_kpa", "segment_anchor", "report_link", "CHANGES"]
