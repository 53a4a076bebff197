"""Verdicts: is a test point cleared against the requirement?

A margins row is ``cleared`` when its margins are usable (nothing worse than a
qualifier in its status), ``gm_db ≥ gm_db_min``, ``gm_lower_db ≤ gm_lower_db_max``
(when the loop has a lower gain margin), ``pm_deg ≥ pm_deg_min`` and its Nichols
curve stays outside the exclusion zone (``[methods.zone]``); otherwise it is
``not cleared``, and ``verdict_reason`` says why in words, e.g. ``lower gain margin
-3.40 dB, the requirement is ≤ -6.00 dB``.  A margin whose confidence interval (Methods III and IV) straddles its
requirement makes the row ``inconclusive`` (unless another margin misses outright: then
``not cleared``), e.g. ``phase margin 46.10° (95 % interval 43.20 to 49.00°) straddles
the requirement ≥ 45.00°``.  A test point's verdict is that of its headline method on
flight data (Method IV, the product's estimator; Method III beside it).

A qualifier never hides inside ``cleared`` (DESIGN §5, issue 23).  A fit with a parameter pinned on a
bound (``on bound``), or whose model the data reject (the notes ``unmodelled``, ``structure``), has margins
whose interval holds the noise only, not the model's error; one whose data put the airframe far from its
design table (``off table``, Method IV's prior-data conflict) is not the airframe the clearance was
designed for: such a row is at best ``inconclusive``, the
reason naming the qualifier (``on bound: K_q: a fit pinned on a bound is never a clearance``).  A crossover
outside the identified band (``extrapolated``) is named in the reason of a ``cleared`` row (``read with:
extrapolated: …``): it is the fitted model's own curve, and the lower phase crossover of an unstable
airframe lies just below the band at most test points.

The ``[requirement]`` settings table, :class:`RequirementConfig`, is defined in :mod:`pipeline.estimate.config`
(importable without numpy or scipy, for :mod:`pipeline.settings`) and re-exported here.
"""
from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

from ...text import names, plural
from ..config import RequirementConfig
from ..status import Status

#: the method whose flight-data verdict is the test point's
HEADLINE_METHOD = "IV"

Verdict = Literal["cleared", "not cleared", "inconclusive"]

#: the qualifiers that bar a clearance (their row is at best ``inconclusive``), and why, in words
BARRING = {Status.ON_BOUND: "a fit pinned on a bound is never a clearance",
           Status.UNMODELLED: "the data reject the model, whose error the interval does not hold",
           Status.STRUCTURE: "the data reject the model's structure, whose error the interval does not hold",
           Status.OFF_TABLE: "the airframe is not its design table there, and a clearance then needs a "
                             "reviewer's reading of the identified model",
           Status.WINDOW_CUT: "a window shorter than the analysis needs is never a clearance (the record's "
                              "transient and its lowest frequencies are not what the estimate assumes)"}
#: the qualifiers named in a ``cleared`` reason
NAMED = (Status.EXTRAPOLATED,)


def qualifier_clauses(issues: Iterable) -> tuple[list[str], list[str]]:
    """``(barring, named)``: the clauses of the qualifiers among ``issues`` that bar a clearance, and those a
    ``cleared`` reason names.  ``issues``: :class:`~pipeline.estimate.status.Issue` objects or ``(Status,
    details)`` pairs (a fused point's)."""
    barring, named = [], []
    for i in issues:
        code, detail = (i.code, i.detail) if hasattr(i, "code") else (Status(i[0]), i[1])
        text = f"{code.value}: {detail}" if detail else code.value
        if code in BARRING:
            barring.append(f"{text}: {BARRING[code]}")
        elif code in NAMED:
            named.append(text)
    return barring, named


#: (margin, words, unit, requirement field, True when the requirement is a minimum)
_RULES = (("gm_db", "upper gain margin", " dB", "gm_db_min", True),
          ("gm_lower_db", "lower gain margin", " dB", "gm_lower_db_max", False),
          ("pm_deg", "phase margin", "°", "pm_deg_min", True))


def margin_met(key: str, value, interval=None, *, requirement: RequirementConfig) -> str | None:
    """One margin (``gm_db``, ``gm_lower_db`` or ``pm_deg``) against its own requirement, by itself:
    ``"straddles"`` when its interval ``(lo, hi)`` holds the requirement (as :func:`verdict` reads it), else
    ``"met"`` or ``"missed"`` by its value; None without a value.  The test point's verdict weighs more (the
    other margins, the exclusion zone, the qualifiers): this is what the overview colours one margin by."""
    if value is None or not math.isfinite(value):
        return None
    req_key, is_min = next((q, m) for k, _, _, q, m in _RULES if k == key)
    req = getattr(requirement, req_key)
    lo, hi = interval if interval else (None, None)
    if lo is not None and hi is not None and lo < req < hi:
        return "straddles"
    return "met" if (value >= req if is_min else value <= req) else "missed"


def _straddles(values: dict, interval: dict | None, r: RequirementConfig) -> list[str]:
    """Clauses of the margins whose confidence interval straddles the requirement (both ends finite)."""
    if not interval:
        return []
    out = []
    pct = f"{100 * interval.get('level', 0.95):g} %"
    for key, words, unit, req_key, is_min in _RULES:
        lo, hi = interval.get(key, (None, None))
        v, req = values[key], getattr(r, req_key)
        if margin_met(key, v, (lo, hi), requirement=r) == "straddles":  # the one straddle test
            sign = "≥" if is_min else "≤"
            out.append(f"{words} {v:.2f}{unit} ({pct} interval {lo:.2f} to {hi:.2f}{unit}) straddles the "
                       f"requirement {sign} {req:.2f}{unit}")
    return out


def _reasons(gm_db, gm_lower_db, pm_deg, zone_passed, zone_metric, zone_f_hz, r: RequirementConfig) -> list[str]:
    why = []
    if gm_db is None:
        why.append(f"no upper gain margin (no phase crossover), the requirement is ≥ {r.gm_db_min:.2f} dB")
    elif gm_db < r.gm_db_min:
        why.append(f"upper gain margin {gm_db:.2f} dB, the requirement is ≥ {r.gm_db_min:.2f} dB")
    if gm_lower_db is not None and gm_lower_db > r.gm_lower_db_max:
        why.append(f"lower gain margin {gm_lower_db:.2f} dB, the requirement is ≤ {r.gm_lower_db_max:.2f} dB")
    if pm_deg is None:
        why.append(f"no phase margin (no gain crossover), the requirement is ≥ {r.pm_deg_min:.2f}°")
    elif pm_deg < r.pm_deg_min:
        why.append(f"phase margin {pm_deg:.2f}°, the requirement is ≥ {r.pm_deg_min:.2f}°")
    if zone_passed is False:
        at = "" if zone_metric is None else (f" (closest approach {zone_metric:.3f} < 1"
                                             + ("" if zone_f_hz is None else f", at {zone_f_hz:.3f} Hz") + ")")
        why.append(f"the Nichols curve enters the exclusion zone{at}, the requirement is that it stays outside")
    return why


def verdict(*, usable: bool, status: str, gm_db, gm_lower_db, pm_deg, zone_passed: bool | None,
            zone_metric=None, zone_f_hz=None, interval: dict | None = None, issues: Iterable = (),
            model_gm_lower_db=None, requirement: RequirementConfig) -> tuple[Verdict, str]:
    """``(verdict, reason in words)`` of one set of margins against the requirement.

    The one wording of every verdict, used alike by margins.csv, the overview, page 1 of the flight
    report and the console: one clause per requirement missed, e.g. ``lower gain margin -3.40 dB,
    the requirement is ≤ -6.00 dB``, clauses joined by ``; `` (numbers with the CSV's decimals).
    ``issues`` are the estimate's status entries (:func:`qualifier_clauses`): a barring qualifier makes a
    row that would clear ``inconclusive``; a missed requirement is ``not cleared`` whatever the qualifiers.
    ``model_gm_lower_db`` is the design model's lower gain margin at the condition (None: it has none, or no
    model): an estimate without a lower gain margin where the model has one (an unstable airframe) is ``not
    cleared`` (a pitch-rate sensor mounted backwards gave exactly that, and cleared).
    """
    r = requirement
    bad = [k for k in ("gm_db_min", "gm_lower_db_max", "pm_deg_min") if not math.isfinite(getattr(r, k))]
    if bad:  # the settings refuse it at load; a requirement built around them must not clear everything either
        raise ValueError(f"the requirement's {', '.join(bad)} is not a finite number: no verdict against it")
    if not usable:
        return "not cleared", f"no usable margin: {status}"
    vals = {"gm_db": gm_db, "gm_lower_db": gm_lower_db, "pm_deg": pm_deg}
    unsure = _straddles(vals, interval, r)
    # a margin whose interval straddles its requirement is no miss: which side it is on is not known;
    # it is judged by its interval below, and left out of the misses here (a passing stand-in)
    passing = {"gm_db": r.gm_db_min, "gm_lower_db": None, "pm_deg": r.pm_deg_min}
    judged = {k: (passing[k] if any(c.startswith(w + " ") for c in unsure) else vals[k])
              for k, w, *_ in _RULES}
    why = _reasons(judged["gm_db"], judged["gm_lower_db"], judged["pm_deg"], zone_passed, zone_metric, zone_f_hz, r)
    if gm_lower_db is None and model_gm_lower_db is not None:
        why.append(f"no lower gain margin, though the design model has one ({model_gm_lower_db:.2f} dB): the estimate "
                   "does not hold the airframe's instability")
    if why:
        return "not cleared", "; ".join(why)
    barring, named = qualifier_clauses(issues)
    if unsure or barring:
        return "inconclusive", "; ".join(unsure + barring)
    lower = (f"lower gain margin {gm_lower_db:.2f} dB ≤ {r.gm_lower_db_max:.2f} dB" if gm_lower_db is not None
             else "no lower gain margin")
    # zone_passed None: no curve was checked here (a fused point: its members' rows say); never claim it
    zone = "outside the exclusion zone" if zone_passed else "the exclusion zone not checked here"
    read = f"; read with: {'; '.join(named)}" if named else ""
    return "cleared", (f"upper gain margin {gm_db:.2f} dB ≥ {r.gm_db_min:.2f} dB, {lower}, "
                       f"phase margin {pm_deg:.2f}° ≥ {r.pm_deg_min:.2f}°, {zone}{read}")


def fused_verdict(*, status: str, gm_db, gm_lower_db, pm_deg, interval: dict, issues: Iterable = (),
                  requirement: RequirementConfig) -> tuple[Verdict, str]:
    """``(verdict, reason)`` of a fused point (several manoeuvres at one flight condition,
    :mod:`pipeline.fusion.fuse`): :func:`verdict` of its fused margins and interval, its members' qualifiers
    as its issues.  No fused Nichols curve exists, so the exclusion zone is not checked here (the members' rows
    say), and the reason says so."""
    return verdict(usable=True, status=status, gm_db=gm_db, gm_lower_db=gm_lower_db, pm_deg=pm_deg,
                   zone_passed=None, interval=interval, issues=issues, requirement=requirement)


# --------------------------------------------------------------------------- the levels above an estimate
#: a campaign's flight that failed: it has no results, so none of its test points is known to be cleared
FAILED = "failed"


def level_verdict(members: Iterable[str]) -> Verdict:
    """The one rule of every level above a test point (a flight over its test points, a campaign over its
    flights): ``cleared`` when it has members and every one is ``cleared``; ``not cleared`` when it has none,
    or one is ``not cleared`` or :data:`FAILED`; else (some ``inconclusive``) ``inconclusive``."""
    words = list(members)
    if not words or any(w in ("not cleared", FAILED) for w in words):
        return "not cleared"
    return "cleared" if all(w == "cleared" for w in words) else "inconclusive"


def point_verdict(estimates: Iterable[tuple[str, str, str, str]]) -> tuple[Verdict, str]:
    """``(verdict, reason)`` of a test point: those of its headline method (:data:`HEADLINE_METHOD`) on flight
    data; ``not cleared`` without such an estimate.  ``estimates``: its estimates' ``(source, method, verdict,
    reason)``, each verdict made by :func:`verdict` (a results record's or a margins.csv row's)."""
    head = next((e for e in estimates if e[0] == "flight" and e[1] == HEADLINE_METHOD), None)
    if head is None:
        return "not cleared", f"no Method {HEADLINE_METHOD} estimate on flight data"
    return head[2], head[3]


@dataclass(frozen=True)
class Aggregate:
    """The verdict of a flight or of a campaign, stored (``results.json``'s ``verdict``, ``campaign.json``)."""

    verdict: Verdict
    """``cleared``, ``not cleared`` or ``inconclusive`` (:func:`level_verdict` of the members)."""
    reason: str
    """The verdict in a sentence, without its word, e.g. ``1 of 5 test points not cleared (F8_seg3)``."""
    counts: dict[str, int]
    """Test points per verdict word (a campaign: over the flights that have results)."""
    members: dict[str, str]
    """Each member's verdict: a flight's test points by name, a campaign's flights by number (``failed``: no
    results), in order."""

    @property
    def headline(self) -> str:
        """``NOT CLEARED: 1 of 5 test points not cleared (F8_seg3)``: the word in capitals, then the reason."""
        return f"{self.verdict.upper()}: {self.reason}"


def flight_verdict(points: Iterable[tuple[str, str]]) -> Aggregate:
    """The flight's verdict from its test points' ``(name, verdict)``, in time order (:func:`level_verdict`)."""
    members = dict(points)
    counts = dict(Counter(members.values()))
    word, n = level_verdict(members.values()), len(members)
    bad = [k for k, v in members.items() if v != "cleared"]
    if n == 0:
        why = "no test point in this flight"
    elif not bad:
        why = "the test point cleared" if n == 1 else f"all {n} test points cleared"
    else:
        failed = counts.get("not cleared", 0)
        parts = ([f"{failed} of {n} test points not cleared"] if failed else []) + (
            [f"{len(bad) - failed} of {n} inconclusive"] if len(bad) > failed else [])
        why = f"{', '.join(parts)} ({names(bad)})"
    return Aggregate(verdict=word, reason=why, counts=counts, members=members)


def campaign_verdict(flights: Mapping[int, Aggregate | None]) -> Aggregate:
    """The campaign's verdict from its flights' stored verdicts (None: the flight failed), by
    :func:`level_verdict` over the flights: a flight failed, or one with a test point not cleared or with no
    test point at all, makes it ``not cleared``.  The sentence counts the test points."""
    order = sorted(flights)
    members = {str(k): FAILED if flights[k] is None else flights[k].verdict for k in order}
    counts = Counter()
    for a in flights.values():
        counts.update(a.counts if a is not None else {})
    word, n, n_fl = level_verdict(members.values()), sum(counts.values()), len(order)
    failed = [k for k in order if flights[k] is None]
    empty = [k for k in order if flights[k] is not None and not flights[k].counts]
    said = f"{plural(len(failed), 'flight')} failed" if failed else ""
    if n == 0:
        why = "; ".join([f"no test point in {plural(n_fl, 'flight')}"] + ([said] if said else []))
    elif word == "cleared":
        why = f"{'the test point' if n == 1 else f'all {n} test points'} of {plural(n_fl, 'flight')} cleared"
    else:
        other = {k: v for k, v in counts.items() if k not in ("cleared", "not cleared") and v}
        bad = counts.get("not cleared", 0)
        parts = [f"{bad} of {plural(n, 'test point')} not cleared"] if bad else []
        parts += [f"{v} of {plural(n, 'test point')} {k}" for k, v in sorted(other.items())]
        if empty:
            parts.append(f"{'flight' if len(empty) == 1 else 'flights'} {names([str(k) for k in empty])} "
                         f"{'has' if len(empty) == 1 else 'have'} no test point")
        if not bad and not other and not empty:
            parts.append("the test point cleared" if n == 1 else f"all {n} test points of the other flights cleared")
        if said:  # first: what failed is not known to be cleared, whatever the others say
            parts.insert(0, f"{said} ({'its' if len(failed) == 1 else 'their'} test points unknown)")
        why = "; ".join(parts)
    return Aggregate(verdict=word, reason=why, counts=dict(counts), members=members)


__all__ = ["RequirementConfig", "verdict", "margin_met", "qualifier_clauses", "BARRING", "NAMED", "HEADLINE_METHOD",
           "Verdict", "fused_verdict", "FAILED", "level_verdict", "point_verdict", "Aggregate", "flight_verdict",
           "campaign_verdict"]
