"""The campaign's verdict, stored: ``OUT/campaign.json``, and the flights' stored verdicts it is made of.

``campaign.json`` holds the campaign's :class:`~pipeline.estimate.clearance.verdict.Aggregate` (the one rule,
:func:`pipeline.estimate.clearance.verdict.campaign_verdict`, over the flights' verdicts as their ``results.json``
store them), its headline, and the software that made it::

    {"verdict": "not cleared", "reason": "1 of 12 test points not cleared", "headline": "NOT CLEARED: …",
     "counts": {"cleared": 11, "not cleared": 1}, "flights": {"6": "cleared", "7": "not cleared", …},
     "software": "stability-margins 0.1.0"}

``flights`` (the aggregate's members) lists every flight of the campaign in ascending number, ``failed`` for
a flight without current results.  Keys in this order, UTF-8, one trailing newline: the same campaign gives
the same bytes.
The overview, the console and ``campaign.csv``'s campaign row read this verdict; none makes its own.
"""
from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from ..errors import ResultsFileError
from ..estimate.clearance.verdict import Aggregate, campaign_verdict

#: the file name of the campaign's verdict, in the campaign's output directory
CAMPAIGN_JSON = "campaign.json"
#: the ``method`` of campaign.csv's last row, the campaign's verdict (``flight``: its flights joined by ``+``)
CAMPAIGN_METHOD = "campaign"


def stored_flight_verdict(out: Path, flight: int) -> Aggregate | None:
    """The verdict ``OUT/flight_<NNN>/results.json`` stores (its ``verdict``); None when the file is missing,
    unreadable or holds none (then the flight counts as failed: it has no current results).  Read as plain
    JSON: one field of up to a campaign's worth of files."""
    path = Path(out) / f"flight_{flight:03d}" / "results.json"
    try:
        v = json.loads(path.read_text(encoding="utf-8"))["verdict"]
        return Aggregate(verdict=v["verdict"], reason=v["reason"], counts=dict(v["counts"]),
                         members=dict(v["members"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def campaign_of(out: Path, flights: Iterable[int], *, failed: Iterable[int] = ()) -> Aggregate:
    """The campaign's verdict over ``flights`` of ``OUT``: each its stored verdict, ``failed`` ones none."""
    failed = set(failed)
    return campaign_verdict({n: None if n in failed else stored_flight_verdict(out, n) for n in flights})


def campaign_json(verdict: Aggregate, *, software: str) -> bytes:
    """The bytes of ``campaign.json`` (the module's notes)."""
    d = {"verdict": verdict.verdict, "reason": verdict.reason, "headline": verdict.headline,
         "counts": dict(sorted(verdict.counts.items())), "flights": verdict.members, "software": software}
    return (json.dumps(d, ensure_ascii=False, indent=1) + "\n").encode("utf-8")


def read_campaign_json(out: Path) -> Aggregate:
    """The campaign's stored verdict, ``OUT/campaign.json``."""
    path = Path(out) / CAMPAIGN_JSON
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        return Aggregate(verdict=d["verdict"], reason=d["reason"], counts=dict(d["counts"]), members=dict(d["flights"]))
    except OSError as exc:
        raise ResultsFileError(f"{path}: the campaign's verdict cannot be read ({exc.strerror or exc}): run "
                               "'margins campaign' on this directory", file=path) from None
    except (ValueError, KeyError, TypeError) as exc:
        raise ResultsFileError(f"{path}: not a campaign verdict file ({type(exc).__name__}: {exc})", file=path) from None


__all__ = ["CAMPAIGN_JSON", "CAMPAIGN_METHOD", "stored_flight_verdict", "campaign_of", "campaign_json", "read_campaign_json"]
