"""Fusion: one estimate, with its interval, from several manoeuvres flown at the same flight condition.

The inputs are the estimates of one method on one source (:class:`~pipeline.estimate.config.FusionConfig`
``method`` / ``source``, Method IV on the flight data by default), each with its confidence interval
(``gm_db_lo`` … ``pm_deg_hi`` at level ``ci_level``), from one flight or across flights
(:func:`estimates_from_rows` reads them from ``campaign.csv``-style rows).

**Same condition** (:func:`group`): the usable manoeuvres are sorted by (gear, Mach, altitude,
flight, segment); the first one not yet placed opens a group, which takes every unplaced manoeuvre
with the same gear whose Mach is within ``mach_tol`` and altitude within ``alt_tol_ft`` of that
first one (bounds inclusive).  Repeat until all are placed.  The first is the group's lowest Mach,
so a group spans at most ``mach_tol`` in Mach and ``2 × alt_tol_ft`` in altitude; the result does
not depend on the order of the input.

**Fusion** of each margin (:func:`inverse_variance`): each member's interval gives its standard
deviation σᵢ = (hiᵢ − loᵢ) / (2 z), z the normal quantile of its level (1.96 at 95 %); the fused
value is the inverse-variance weighted mean, its σ = 1 / √Σ σᵢ⁻².  With two members or more the
spread is checked against the intervals: χ² = Σ (xᵢ − x̄)² / σᵢ² on n − 1 degrees of freedom, and
when the Birge ratio √(χ²/(n−1)) exceeds 1 the fused σ is multiplied by it, and the note says so.
The fused interval is x̄ ± z σ at the members' level (the highest, should they differ).  The
widening makes the interval conservative: for consistent members it covers the truth about 96 %
of the time at the 95 % level (n = 2 … 8), rather than 95 %.

**The design table counted once.**  A Method IV estimate is a posterior: the table's prior is in
every member.  When each member gives the prior's own sd of the margin (``*_prior_sd``) and its
centre (the row's ``linear_*`` margin), :func:`inverse_variance` fuses the members' likelihoods and
adds the prior once; otherwise (Method III, an older CSV) the plain mean above.

A margin missing in some members is fused from the others; a member with the margin but no
interval (or no level) is skipped for that margin; the note says how many of each.  A margin no
member gives an interval for is not fused (``None``): no number is made up.

**As rows** (:func:`pipeline.fusion.table.fused_rows`): ``flight`` and ``segment`` join the members' with ``+``
(``6+8``, ``F6_seg1+F8_seg3``), ``method`` is the method with ``-fused`` (``IV-fused``).
``status`` keeps the fixed vocabulary of :mod:`pipeline.estimate.status`: only usable members are
fused, so it is ``ok``, or the qualifiers (``on bound``, ``extrapolated``) and notes (``structure``,
``unmodelled``, after ``ok; ``) of the members, with
the members named as the details.  The note (widening, skipped members) is not a status word and
goes in ``verdict_reason``; with a requirement, ``verdict`` is the fused point's (:func:`fused_verdict`)
and its reason comes first in ``verdict_reason``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from statistics import NormalDist
from typing import Iterable, Sequence

from ..estimate.status import Status, join_entries
from ..results.table import CSV_COLUMNS
from ..estimate.config import FusionConfig
# the estimates read from rows (re-exported: this module's interface)
from .rows import (MARGINS, ManoeuvreEstimate, csv_number, estimates_from_rows, qualifier_words,  # noqa: F401
                   usable_status)

#: the interval columns of an estimate and their level
CI_COLUMNS = ["gm_db_lo", "gm_db_hi", "gm_lower_db_lo", "gm_lower_db_hi", "pm_deg_lo", "pm_deg_hi", "ci_level"]
#: the columns of a fused row: campaign.csv's, then the interval columns margins.csv does not (yet) have
FUSED_COLUMNS = ["flight"] + CSV_COLUMNS + [c for c in CI_COLUMNS if c not in CSV_COLUMNS]
#: the fused numbers a fused row prints: each margin and its interval's ends
VALUES = tuple(m + s for m in MARGINS for s in ("", "_lo", "_hi"))
_SLACK = 1e-9  # relative slack of a tolerance comparison (decimal round-off of the CSV's numbers)


@dataclass(frozen=True)
class FusedPoint:
    """The fused estimate of one flight condition, with its interval."""

    segments: tuple[str, ...]  #: the members' segments (``F6_seg1``, …), by flight then segment
    flights: tuple[int, ...]  #: the members' flights, ascending, each once
    mach: float  #: mean Mach of the members, –
    alt_ft: float  #: mean altitude of the members, ft
    gear_down: bool  #: undercarriage down (equal for all members)
    n: int  #: number of manoeuvres fused
    gm_db: float | None  #: fused upper gain margin, dB
    gm_db_lo: float | None  #: lower end of its interval, dB
    gm_db_hi: float | None  #: upper end of its interval, dB
    gm_lower_db: float | None  #: fused lower gain margin, dB
    gm_lower_db_lo: float | None  #: lower end of its interval, dB
    gm_lower_db_hi: float | None  #: upper end of its interval, dB
    pm_deg: float | None  #: fused phase margin, deg
    pm_deg_lo: float | None  #: lower end of its interval, deg
    pm_deg_hi: float | None  #: upper end of its interval, deg
    level: float | None  #: confidence level of the fused intervals, – (None: no member has an interval)
    note: str = ""  #: what the fusion did beyond the plain mean, in words (clauses joined by ``"; "``)
    status: str = "ok"  #: ``ok`` or the members' qualifiers (fixed vocabulary, members as details)
    method: str = "IV"  #: the method whose estimates were fused
    source: str = "flight"  #: ``flight`` or ``replay``
    issues: tuple = ()  #: the status as ``(Status, details)`` entries (:func:`fused_issues`)


# --------------------------------------------------------------------------- grouping

def _natural(s: str) -> tuple:
    """Sort key of a name with numbers in it (``F6_seg2`` before ``F6_seg10``)."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", s))


def _key(e: ManoeuvreEstimate) -> tuple:
    return (e.gear_down, e.mach, e.alt_ft, e.flight, _natural(e.segment))


def _within(a: float, b: float, tol: float) -> bool:
    return abs(a - b) <= tol + _SLACK * max(1.0, abs(a), abs(b))


def group(estimates: Iterable[ManoeuvreEstimate], *, config: FusionConfig) -> list[tuple[ManoeuvreEstimate, ...]]:
    """The groups of manoeuvres at the same flight condition (each placed estimate in exactly one).

    Sorted by (gear, Mach, altitude, flight, segment), the first estimate not yet placed opens a
    group; the group takes every unplaced estimate with the same gear and within ``config.mach_tol``
    of its Mach and ``config.alt_tol_ft`` of its altitude (inclusive).  Deterministic: the same
    estimates in any order give the same groups.  An estimate whose Mach or altitude is not finite
    has no condition and is in no group.

    Parameters
    ----------
    estimates : iterable of ManoeuvreEstimate
    config : FusionConfig

    Returns
    -------
    list of tuple of ManoeuvreEstimate
        Groups in the order of their first member, members in sorted order.
    """
    rest = sorted((e for e in estimates if math.isfinite(e.mach) and math.isfinite(e.alt_ft)), key=_key)
    groups = []
    while rest:
        first = rest[0]
        members = [first] + [e for e in rest[1:] if e.gear_down == first.gear_down
                             and _within(e.mach, first.mach, config.mach_tol)
                             and _within(e.alt_ft, first.alt_ft, config.alt_tol_ft)]
        placed = {id(e) for e in members}
        groups.append(tuple(members))
        rest = [e for e in rest if id(e) not in placed]
    return groups


# --------------------------------------------------------------------------- fusion

def z_of(level: float) -> float:
    """The two-sided normal quantile of a confidence level (1.960 for 0.95)."""
    return NormalDist().inv_cdf(0.5 + level / 2.0)


def sigma_of(lo: float | None, hi: float | None, level: float | None) -> float | None:
    """The standard deviation an interval ``[lo, hi]`` at ``level`` stands for; None without one."""
    if lo is None or hi is None or level is None or not 0.0 < level < 1.0 or not hi > lo:
        return None
    return (hi - lo) / (2.0 * z_of(level))


def inverse_variance(values: Sequence[float], sigmas: Sequence[float],
                     priors: Sequence[tuple[float, float]] | None = None) -> tuple[float, float, float]:
    """The inverse-variance weighted mean of ``values``, its standard deviation and the Birge ratio.

    Parameters
    ----------
    values : sequence of float
        The estimates xᵢ (at least one).
    sigmas : sequence of float
        Their standard deviations σᵢ > 0.
    priors : sequence of (float, float), optional
        Each estimate's prior alone in this margin, ``(μ₀ᵢ, s₀ᵢ)``: the design table's margin and its
        sd under the estimator's prior.  The estimates are then posteriors that each hold the same
        prior, and it is counted once: each contributes its likelihood, precision ``1/σᵢ² − 1/s₀ᵢ²`` and
        ``xᵢ/σᵢ² − μ₀ᵢ/s₀ᵢ²`` (nothing when that precision is not positive), and the prior (precision the
        mean of ``1/s₀ᵢ²``, centre their precision-weighted mean) is added once.  One estimate is unchanged.

    Returns
    -------
    mean : float
        Σ xᵢ/σᵢ² / Σ 1/σᵢ² (with ``priors``: the likelihoods' and the prior's, as above).
    sigma : float
        1/√(the fused precision), multiplied by the Birge ratio when that exceeds 1.
    birge : float
        √(χ²/(n−1)) with χ² = Σ (xᵢ − mean)²/σᵢ²; 1.0 for a single value.
    """
    w = [1.0 / s ** 2 for s in sigmas]
    if priors is None or len(values) == 1:
        prec, wx = sum(w), sum(wi * x for wi, x in zip(w, values))
    else:
        p0 = [1.0 / s0 ** 2 for _, s0 in priors]
        data = [(wi - pi, wi * x - pi * m0) for wi, x, pi, (m0, _) in zip(w, values, p0, priors) if wi > pi]
        p_mean = sum(p0) / len(p0)
        centre = sum(pi * m0 for pi, (m0, _) in zip(p0, priors)) / sum(p0)
        prec, wx = sum(d[0] for d in data) + p_mean, sum(d[1] for d in data) + p_mean * centre
    mean = wx / prec
    birge = 1.0
    if len(values) > 1:
        birge = math.sqrt(sum(wi * (x - mean) ** 2 for wi, x in zip(w, values)) / (len(values) - 1))
    return mean, max(1.0, birge) / math.sqrt(prec), birge


def _times(x: float) -> str:
    s = f"{x:.2f}".rstrip("0").rstrip(".")
    return f"×{s}"


def _fuse_margin(members: Sequence[ManoeuvreEstimate], name: str,
                 level: float | None) -> tuple[float | None, float | None, float | None, list[str]]:
    """``(value, lo, hi, note clauses)`` of one margin fused over ``members``."""
    have = [e for e in members if csv_number(getattr(e, name)) is not None]
    with_iv = [(e, s) for e in have
               if (s := sigma_of(csv_number(getattr(e, name + "_lo")), csv_number(getattr(e, name + "_hi")), e.level)) is not None]
    pairs = [(getattr(e, name), s) for e, s in with_iv]
    # the members' shared prior, counted once when every member says what it is
    priors = [(csv_number(getattr(e, "linear_" + name)), csv_number(getattr(e, name + "_prior_sd"))) for e, _ in with_iv]
    counted_once = all(m0 is not None and s0 is not None and s0 > 0 for m0, s0 in priors)
    if not have:
        return None, None, None, []
    if not pairs or level is None:
        return None, None, None, [f"{name}: not fused, no manoeuvre gives an interval"]
    notes = []
    n_missing, n_bare = len(members) - len(have), len(have) - len(pairs)
    if n_missing or n_bare:
        why = ([f"{n_missing} without the margin"] if n_missing else []) + (
            [f"{n_bare} without an interval, skipped"] if n_bare else [])
        notes.append(f"{name}: fused from {len(pairs)} of {len(members)} manoeuvres ({', '.join(why)})")
    mean, sigma, birge = inverse_variance([x for x, _ in pairs], [s for _, s in pairs],
                                          priors if counted_once else None)
    if birge > 1.0:
        notes.append(f"{name}: the manoeuvres disagree more than their intervals allow: "
                     f"interval widened by {_times(birge)}")
    half = z_of(level) * sigma
    return mean, mean - half, mean + half, notes


def _level(members: Sequence[ManoeuvreEstimate]) -> tuple[float | None, list[str]]:
    """The level of the fused intervals (the members' highest) and a clause when the members' differ."""
    levels = sorted({e.level for e in members if e.level is not None and 0.0 < e.level < 1.0})
    if not levels:
        return None, []
    if len(levels) == 1:
        return levels[0], []
    pct = ", ".join(f"{100 * x:g} %" for x in levels)
    return levels[-1], [f"intervals at {pct} combined, given at {100 * levels[-1]:g} %"]


def fused_issues(members: Sequence[ManoeuvreEstimate]) -> tuple[tuple[Status, str], ...]:
    """Each qualifier or note of the members, with the members that carry it as its details, by severity."""
    out = []
    for code in (s for s in Status if s.qualifier):
        segs = [e.segment for e in members if code.value in e.qualifiers]
        if segs:
            out.append((code, ", ".join(segs)))
    return tuple(out)


def _status(members: Sequence[ManoeuvreEstimate]) -> str:
    """``ok``, or each qualifier of the members with the members that carry it as its details (notes after ``ok; ``)."""
    iss = fused_issues(members)
    return join_entries([f"{c.value}: {d}" for c, d in iss], [c for c, _ in iss])


def fuse_group(members: Sequence[ManoeuvreEstimate], *, config: FusionConfig) -> FusedPoint:
    """The fused estimate of one group of manoeuvres at the same condition (see the module's notes).

    Parameters
    ----------
    members : sequence of ManoeuvreEstimate
        One group of :func:`group` (at least one estimate).
    config : FusionConfig
        Names the method and source of the result.

    Returns
    -------
    FusedPoint
    """
    members = sorted(members, key=lambda e: (e.flight, _natural(e.segment)))
    level, notes = _level(members)
    fields: dict[str, float | None] = {}
    for name in MARGINS:
        value, lo, hi, clauses = _fuse_margin(members, name, level)
        fields.update({name: value, name + "_lo": lo, name + "_hi": hi})
        notes += clauses
    n = len(members)
    return FusedPoint(segments=tuple(e.segment for e in members), flights=tuple(sorted({e.flight for e in members})),
                      mach=sum(e.mach for e in members) / n, alt_ft=sum(e.alt_ft for e in members) / n,
                      gear_down=members[0].gear_down, n=n, level=level, note="; ".join(notes),
                      status=_status(members), method=config.method, source=config.source,
                      issues=fused_issues(members), **fields)


def fuse(estimates: Iterable[ManoeuvreEstimate], *, config: FusionConfig) -> list[FusedPoint]:
    """The fused estimates of every flight condition flown by at least ``config.min_manoeuvres`` usable manoeuvres.

    Parameters
    ----------
    estimates : iterable of ManoeuvreEstimate
        Estimates of one method on one source (:func:`estimates_from_rows`); the unusable ones are
        left out before grouping.
    config : FusionConfig

    Returns
    -------
    list of FusedPoint
        In the order of :func:`group` (gear, then Mach, then altitude); empty when fusion is disabled.
    """
    if not config.enabled:
        return []
    usable = [e for e in estimates if e.usable]
    return [fuse_group(g, config=config) for g in group(usable, config=config) if len(g) >= config.min_manoeuvres]


__all__ = ["MARGINS", "CI_COLUMNS", "FUSED_COLUMNS", "ManoeuvreEstimate", "FusedPoint", "usable_status",
           "qualifier_words", "estimates_from_rows", "group", "z_of", "sigma_of", "inverse_variance", "fuse_group",
           "fuse", "VALUES", "csv_number"]
