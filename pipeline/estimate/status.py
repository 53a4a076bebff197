"""The fixed status vocabulary of a margin estimate.

A status is a set of :class:`Issue` s, each a fixed word (:class:`Status`) plus
details in words.  Its text, the ``status`` column of ``margins.csv``, lists the
issues most severe first, joined by ``"; "``; ``ok`` alone when none applies::

    internal error: …          a bug (the traceback with --debug)
    bad data: …                the log cannot support this segment (NaN run, gap, P1 mismatch)
    too short: …               too little data to identify anything (bins, samples)
    closed loop unstable       the nominal closed loop is unstable: not a margin
    no gain crossover          |β| never crosses 0 dB
    no phase crossover: …      no phase crossover where one is needed
    noisy: …                   a measured curve with too many crossings
    on bound: <params>         Method III/IV parameters on their bounds      (qualifier)
    extrapolated: <margin> at <f> Hz outside <band>                           (qualifier)
    structure: …               Method IV fitted the general Nz numerator       (note)
    unmodelled: …              the fit's residual is not white noise           (note)
    off table: …               Method IV's data put a parameter far from the design table (note)
    window cut: …              the log's start or end cut the analysis window short (note)
    ok

A *note* says something about a usable estimate that is not wrong with it but
must be read with it: when only notes apply the text is ``ok; <notes>`` (it
still starts with ``ok``, so DESIGN.md's rule of usable statuses holds unchanged).

A margin is *usable* when nothing worse than a qualifier applies, i.e. its
status starts with ``ok``, ``on bound`` or ``extrapolated`` (DESIGN.md §5).
The words are produced here and only here; nothing parses them back: code that
needs to know reads :attr:`Issue.code`.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Iterable


class Status(str, enum.Enum):
    """Status words, most severe first (the order of the members is the severity)."""

    INTERNAL_ERROR = "internal error"
    BAD_DATA = "bad data"
    TOO_SHORT = "too short"
    CLOSED_LOOP_UNSTABLE = "closed loop unstable"
    NO_GAIN_CROSSOVER = "no gain crossover"
    NO_PHASE_CROSSOVER = "no phase crossover"
    NOISY = "noisy"
    ON_BOUND = "on bound"
    EXTRAPOLATED = "extrapolated"
    STRUCTURE = "structure"
    UNMODELLED = "unmodelled"
    OFF_TABLE = "off table"
    WINDOW_CUT = "window cut"
    OK = "ok"

    @property
    def severity(self) -> int:
        """0 for the most severe; larger is milder."""
        return _ORDER[self]

    @property
    def qualifier(self) -> bool:
        """True for the words that qualify a usable margin (on bound, extrapolated, and the notes)."""
        return self in (Status.ON_BOUND, Status.EXTRAPOLATED, Status.STRUCTURE, Status.UNMODELLED, Status.OFF_TABLE,
                        Status.WINDOW_CUT)

    @property
    def note(self) -> bool:
        """True for the words that follow ``ok`` (``ok; unmodelled: …``): usable, read with the note."""
        return self in (Status.STRUCTURE, Status.UNMODELLED, Status.OFF_TABLE, Status.WINDOW_CUT)


_ORDER = {s: i for i, s in enumerate(Status)}


@dataclass(frozen=True)
class Issue:
    """One entry of a status: a fixed word and its details in words."""

    code: Status  #: the fixed word
    detail: str = ""  #: details, e.g. the parameters on bound or the reason of bad data

    @property
    def text(self) -> str:
        return f"{self.code.value}: {self.detail}" if self.detail else self.code.value


def ordered(issues: Iterable[Issue]) -> tuple[Issue, ...]:
    """The issues most severe first (stable among equals), ``OK`` entries dropped, duplicates once."""
    seen, out = set(), []
    for i in sorted(issues, key=lambda i: i.code.severity):
        if i.code is Status.OK or i in seen:
            continue
        seen.add(i)
        out.append(i)
    return tuple(out)


def status_text(issues: Iterable[Issue]) -> str:
    """The status column: issues most severe first joined by ``"; "``, or ``"ok"``; notes alone follow ``ok; ``."""
    return join_entries([i.text for i in ordered(issues)], [i.code for i in ordered(issues)])


def join_entries(texts: list[str], codes: list[Status]) -> str:
    """Entry texts (most severe first) as one status: ``ok`` when none, ``ok; …`` when all are notes."""
    if not texts:
        return Status.OK.value
    if all(c.note for c in codes):
        texts = [Status.OK.value, *texts]
    return "; ".join(texts)


def usable(issues: Iterable[Issue]) -> bool:
    """True when nothing worse than a qualifier applies."""
    return all(i.code.qualifier for i in ordered(issues))


def headline(issues: Iterable[Issue]) -> Status:
    """The most severe word (``OK`` when none)."""
    iss = ordered(issues)
    return iss[0].code if iss else Status.OK


__all__ = ["Status", "Issue", "ordered", "status_text", "join_entries", "usable", "headline"]
