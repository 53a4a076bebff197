"""The estimates fusion reads: one manoeuvre's margins, intervals and prior, from ``campaign.csv``-style rows.

:mod:`pipeline.fusion.fuse` groups and fuses them; this module only reads them (and says which
are usable, in the fixed status vocabulary of :mod:`pipeline.estimate.status`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping

from ..estimate.status import Status
from ..estimate.config import FusionConfig

#: the margins fused, each with ``_lo`` / ``_hi`` interval columns
MARGINS = ("gm_db", "gm_lower_db", "pm_deg")
#: the numeric columns read per margin: the value, its interval, its sd under the prior alone, the table's value
_READ = tuple(m + s for m in MARGINS for s in ("", "_lo", "_hi", "_prior_sd")) + tuple("linear_" + m for m in MARGINS)
_BOOL = {"true": True, "false": False}


@dataclass(frozen=True)
class ManoeuvreEstimate:
    """One manoeuvre's estimate (one row of ``campaign.csv``): its flight condition, margins and intervals."""

    flight: int  #: flight number
    segment: str  #: segment name, ``F<flight>_seg<n>``
    mach: float  #: mean Mach over the analysis window, –
    alt_ft: float  #: mean pressure altitude over the analysis window, ft
    gear_down: bool  #: undercarriage down (the configuration)
    usable: bool = True  #: nothing worse than a qualifier applies (its status); unusable ones are not fused
    gm_db: float | None = None  #: upper gain margin, dB (positive)
    gm_db_lo: float | None = None  #: lower end of the interval of ``gm_db``, dB
    gm_db_hi: float | None = None  #: upper end of the interval of ``gm_db``, dB
    gm_lower_db: float | None = None  #: lower gain margin, dB (negative)
    gm_lower_db_lo: float | None = None  #: lower end of the interval of ``gm_lower_db``, dB
    gm_lower_db_hi: float | None = None  #: upper end of the interval of ``gm_lower_db``, dB
    pm_deg: float | None = None  #: phase margin, deg
    pm_deg_lo: float | None = None  #: lower end of the interval of ``pm_deg``, deg
    pm_deg_hi: float | None = None  #: upper end of the interval of ``pm_deg``, deg
    level: float | None = None  #: confidence level of the intervals (e.g. 0.95), –
    qualifiers: tuple[str, ...] = ()  #: qualifier words of its status (``on bound``, ``extrapolated``)
    linear_gm_db: float | None = None  #: the design table's upper gain margin (the prior's centre), dB
    linear_gm_lower_db: float | None = None  #: the design table's lower gain margin, dB
    linear_pm_deg: float | None = None  #: the design table's phase margin, deg
    gm_db_prior_sd: float | None = None  #: sd of ``gm_db`` under the estimator's prior alone, dB (None: no prior)
    gm_lower_db_prior_sd: float | None = None  #: sd of ``gm_lower_db`` under the prior alone, dB
    pm_deg_prior_sd: float | None = None  #: sd of ``pm_deg`` under the prior alone, deg


def csv_number(s) -> float | None:
    """A CSV number (``NaN`` or empty: None)."""
    if s is None or isinstance(s, float):
        return None if s is None or math.isnan(s) else s
    s = str(s).strip()
    if not s or s.lower() == "nan":
        return None
    x = float(s)
    return None if math.isnan(x) else x


def _words(status: str) -> list[str]:
    """The words of a status text's entries, in order (each entry's text before ``:``)."""
    return [e.split(":", 1)[0].strip() for e in (status or "").split(";")]


def usable_status(status: str) -> bool:
    """True when the status text starts with ``ok`` or a qualifier (``on bound``, ``extrapolated``).

    Entries are listed most severe first (:func:`pipeline.estimate.status.status_text`), so the
    first word decides: nothing worse than a qualifier applies.  An unknown word is not usable.
    """
    try:
        first = Status(_words(status)[0])
    except ValueError:
        return False
    return first is Status.OK or first.qualifier


def qualifier_words(status: str) -> tuple[str, ...]:
    """The qualifier words (``on bound``, ``extrapolated``) in a status text, each once, by severity."""
    words = set(_words(status))
    return tuple(s.value for s in Status if s.qualifier and s.value in words)


def estimates_from_rows(rows: Iterable[Mapping[str, str]], *, config: FusionConfig,
                        usable: Callable[[str], bool] = usable_status) -> list[ManoeuvreEstimate]:
    """The estimates to fuse from ``campaign.csv``-style rows (strings; ``NaN`` or empty: missing).

    Parameters
    ----------
    rows : iterable of mapping
        Rows with the columns of ``campaign.csv`` (``flight`` first, then ``margins.csv``'s) and,
        when present, the interval columns :data:`CI_COLUMNS`.
    config : FusionConfig
        Only rows of ``config.method`` on ``config.source`` are taken.
    usable : callable, optional
        ``usable(status) -> bool``: whether a row's margins may be used (default :func:`usable_status`).

    Returns
    -------
    list of ManoeuvreEstimate
        In the order of ``rows``.  Rows without a flight condition (Mach, altitude or gear
        missing) cannot be placed and are left out.
    """
    out = []
    for r in rows:
        if r.get("method") != config.method or r.get("source") != config.source:
            continue
        mach, alt, gear = csv_number(r.get("mach")), csv_number(r.get("alt_ft")), _BOOL.get(r.get("gear_down"))
        if mach is None or alt is None or gear is None:
            continue
        status = r.get("status") or ""
        out.append(ManoeuvreEstimate(
            flight=int(r["flight"]), segment=str(r["segment"]), mach=mach, alt_ft=alt, gear_down=gear,
            usable=bool(usable(status)), level=csv_number(r.get("ci_level")), qualifiers=qualifier_words(status),
            **{k: csv_number(r.get(k)) for k in _READ}))
    return out


__all__ = ["MARGINS", "ManoeuvreEstimate", "usable_status", "qualifier_words", "estimates_from_rows", "csv_number"]
