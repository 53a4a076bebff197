"""What a campaign keeps beside the flights' outputs: the lock, the run log, the campaign table.

* ``OUT/.campaign.lock``: one campaign at a time on an output directory.  The lock
  holds the PID and host of its owner; a second campaign is refused with a clear
  message while the owner lives, and a stale lock (its process gone, on this host)
  is taken over with a warning.
* ``OUT/runs.jsonl`` and each flight's stamp: :mod:`pipeline.stamp` (``margins run``
  writes them too).
* ``OUT/campaign.csv`` and ``OUT/campaign.parquet``: every margins row of every
  flight, with the flight number first, the fused rows, the campaign's verdict
  row; ``OUT/campaign.json``: the campaign's verdict; ``OUT/noise.json``: Method IV's
  flight-data noise spectrum of every test point (:mod:`pipeline.results.noise`); written
  atomically whenever a flight was processed or the files are missing.
"""
from __future__ import annotations

import contextlib
import csv
import datetime as dt
import io
import json
import logging
import os
import socket
from pathlib import Path

from ..version import __version__
from ..errors import MarginsError
from ..io.atomic import atomic_write
from ..estimate.clearance.verdict import Aggregate
from ..results.campaign import CAMPAIGN_JSON, CAMPAIGN_METHOD, campaign_json
from ..results.table import CSV_COLUMNS

log = logging.getLogger(__name__)


class CampaignLockedError(MarginsError):
    """Another campaign is running on the same output directory."""

    kind = "campaign locked"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


@contextlib.contextmanager
def campaign_lock(out: Path):
    """Hold ``OUT/.campaign.lock`` for the duration; refuse a live owner's, take over a stale one."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lock = out / ".campaign.lock"
    me = {"pid": os.getpid(), "host": socket.gethostname(),
          "started": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")}
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                owner = json.loads(lock.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                owner = {}
            pid, host = owner.get("pid"), owner.get("host")
            if isinstance(pid, int) and (host != me["host"] or _alive(pid)):
                raise CampaignLockedError(f"{lock}: another campaign (pid {pid} on {host}, started "
                                          f"{owner.get('started', '?')}) is running on this output directory; "
                                          "wait for it, or remove the lock if that process is gone", file=lock)
            log.warning("%s: taking over a stale lock (pid %s on %s is gone)", lock, pid, host)
            lock.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(me) + "\n")
        break
    try:
        yield lock
    finally:
        lock.unlink(missing_ok=True)


def write_campaign_table(out: Path, flights: list[int], *, fusion=None, requirement=None,
                         verdict: Aggregate | None = None) -> list[Path]:
    """``campaign.csv`` and ``campaign.parquet``: every flight's ``margins.csv`` rows, with the flight number,
    then the fused rows (:mod:`pipeline.fusion.fuse`, when ``fusion`` is given and enabled): one per flight
    condition flown by enough usable manoeuvres, ``method`` ``<method>-fused``, ``flight`` the members'
    flights joined by ``+`` (in the parquet file, where ``flight`` is an integer column, it is empty); then,
    with ``verdict`` (the campaign's, :func:`pipeline.results.campaign.campaign_of`), the campaign's own row
    (``method`` ``campaign``, ``flight`` every flight joined by ``+``, its ``verdict`` and ``verdict_reason``)
    and ``campaign.json`` (:mod:`pipeline.results.campaign`); and ``noise.json``, the test points' noise
    spectra of ``flights`` (:mod:`pipeline.results.noise`)."""
    import pandas as pd

    from ..fusion.fuse import estimates_from_rows, fuse
    from ..fusion.table import fused_rows
    from ..results.noise import NOISE_JSON, noise_json, noise_points

    out = Path(out)
    rows = []
    for n in flights:
        p = out / f"flight_{n:03d}" / "margins.csv"
        if p.is_file():
            rows += [{"flight": n, **r} for r in csv.DictReader(io.StringIO(p.read_text(encoding="utf-8")))]
    if fusion is not None and fusion.enabled:
        rows += fused_rows(fuse(estimates_from_rows(rows, config=fusion), config=fusion), requirement=requirement)
    if verdict is not None:
        rows.append({"flight": "+".join(verdict.members), "method": CAMPAIGN_METHOD, "verdict": verdict.verdict,
                     "verdict_reason": verdict.reason})
    cols = ["flight"] + CSV_COLUMNS
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    w.writerows(rows)
    paths = [atomic_write(out / "campaign.csv", buf.getvalue().encode("utf-8"))]
    df = pd.read_csv(io.StringIO(buf.getvalue()), keep_default_na=False, na_values=["NaN"], dtype=str)
    flight = [None if "+" in f or not f else int(f) for f in df["flight"]]
    df["flight"] = pd.array(flight, dtype="Int64")
    for c in df.columns:
        if c == "flight":
            continue
        if c not in ("segment", "source", "method", "status", "on_bound", "gm_flag", "gm_lower_flag", "pm_flag",
                     "verdict", "verdict_reason", "zone_pass", "gear_down", "settings_hash", "input_hash"):
            df[c] = pd.to_numeric(df[c])
    for c in ("gear_down", "zone_pass"):
        df[c] = df[c].map({"true": True, "false": False, "": None})
    paths.append(atomic_write(out / "campaign.parquet", lambda p: df.to_parquet(p, index=False)))
    if verdict is not None:
        paths.append(atomic_write(out / CAMPAIGN_JSON, campaign_json(verdict, software=f"stability-margins {__version__}")))
    paths.append(atomic_write(out / NOISE_JSON, noise_json(noise_points(out, flights))))
    return paths


__all__ = ["campaign_lock", "write_campaign_table", "CampaignLockedError"]
