"""A whole campaign: every ``flight_<NNN>.parquet`` in a directory, incrementally.

A flight is re-run only when something its results depend on changed since
its last complete run: its *stamp* (:mod:`pipeline.stamp`), stored beside its
results and written as soon as the flight finishes.
A flight that fails for any reason is recorded (stage, reason) and the others go
on; the exit code is then 1.  The batch layer calls
:func:`pipeline.run.process_flight`, which returns a typed record, never the CLI.
"""
from __future__ import annotations

import hashlib
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import EXIT_FAILED, EXIT_OK, UsageError
from ..io.atomic import atomic_write
from ..io.outdir import recover
from ..record import FlightRecord, flight_log_path
from ..results.campaign import CAMPAIGN_JSON, campaign_of
from ..stamp import flight_stamp, last_runs, new_run_id, record_flight, software_hash, up_to_date
from ..settings import Settings
from . import executors
from .progress import Progress
from .records import campaign_lock, write_campaign_table

log = logging.getLogger(__name__)

_NAME = re.compile(r"flight_(\d{3})\.parquet$")


def flights_in(data: Path) -> list[int]:
    """Flight numbers of the ``flight_<NNN>.parquet`` files of ``data``."""
    return sorted(int(m.group(1)) for p in Path(data).glob("flight_*.parquet") if (m := _NAME.search(p.name)))


@dataclass
class Plan:
    """What a campaign run will do: every flight's stamp, what changed, the flights to run."""

    flights: list[int]
    stamps: dict[int, str]
    change: dict[int, str]  #: "added" | "changed" | "retried" | "forced" | "unchanged"
    todo: list[int] = field(default_factory=list)
    #: flights not run because they failed (or partly) last time from the same stamp: their last runs.jsonl record
    failed_before: dict[int, dict] = field(default_factory=dict)


#: faults of the machine, not of the flight's inputs: tried again by every campaign (a worker killed, a full
#: disk, no Pango for the PDF); any other failure is tried again only when its stamp changes, or with --retry-failed
TRANSIENT_KINDS = ("worker lost", "output error", "report error")


def _change(out: Path, n: int, stamp: str, last: dict | None, *, force: bool, retry_failed: bool) -> str:
    if force:
        return "forced"
    if up_to_date(out, n, stamp):
        return "unchanged"
    if last is None and not (Path(out) / f"flight_{n:03d}").exists():
        return "added"
    if last is not None and last.get("stamp") == stamp and last.get("status") != "ok":
        # nothing changed since it failed (or partly): the same inputs and software fail the same way
        return "retried" if retry_failed or last.get("kind") in TRANSIENT_KINDS else "failed before"
    return "changed"


def plan(flights, *, data, out, aircraft_dir, settings, settings_file, report, force, retry_failed=False) -> Plan:
    """The stamps of every flight and the flights to run: changed, failed before from other inputs (or from the
    same with ``retry_failed``, or by a fault of the machine), or all with ``force``."""
    software = software_hash()
    last = last_runs(out)
    p = Plan(list(flights), {}, {})
    for n in flights:
        p.stamps[n] = flight_stamp(n, data=data, aircraft_dir=aircraft_dir, settings=settings,
                                   settings_file=settings_file, report=report, software=software)
        change = _change(out, n, p.stamps[n], last.get(n), force=force, retry_failed=retry_failed)
        if change == "failed before":
            p.failed_before[n] = last[n]
            change = "unchanged"
        p.change[n] = change
        if change != "unchanged":
            p.todo.append(n)
    return p


def _states(out: Path, p: Plan, records: dict[int, FlightRecord], data: Path) -> list:
    """Every flight's :class:`~pipeline.results.overview.FlightState` in this run (``records``: those run now and
    those not run again because nothing changed since they failed, :func:`_known`)."""
    from ..results.overview import FlightState

    last = last_runs(out)
    states = []
    for n in p.flights:
        r = records.get(n)
        link = f"flight_{n:03d}/report.html" if (out / f"flight_{n:03d}" / "report.html").is_file() else None
        if r is None:  # up to date: its last complete run stands
            lr = last.get(n, {})  # (a failure since, from inputs changed back, is not this run's row)
            msg = (lr.get("message") if lr.get("status") == "ok" else None) or f"flight {n:3d}: up to date"
            states.append(FlightState(n, flight_log_path(data, n).name, "unchanged", "ok", None, None, msg, link))
        else:
            states.append(FlightState(n, flight_log_path(data, n).name, p.change[n], r.status, r.stage, r.kind,
                                      r.message, None if r.status == "failed" else link))
    return states


def _known(p: Plan, records: dict[int, FlightRecord]) -> dict[int, FlightRecord]:
    """The records of this run, and those of the flights not run again since they failed (from runs.jsonl)."""
    prior = {n: FlightRecord(n, r.get("status") or "failed", EXIT_FAILED, r.get("message") or f"flight {n:3d}: failed",
                             stage=r.get("stage"), kind=r.get("kind")) for n, r in p.failed_before.items()}
    return {**prior, **records}


def _build_overview(out: Path, p: Plan, known: dict[int, FlightRecord], *, settings: Settings, data: Path):
    """The :class:`~pipeline.results.overview.CampaignOverview` of this run; None (the error logged) if it failed."""
    from ..errors import MarginsError
    from ..results.overview import build_overview

    try:
        return build_overview(out, _states(out, p, known, data), requirement=settings.requirement,
                              fusion=settings.fusion)
    except MarginsError as exc:
        log.error("%s: campaign overview: %s", out, exc)
    except Exception as exc:  # a bug in the overview: the flights' outputs stand; said, exit code 1
        log.error("%s: campaign overview: internal error: %s: %s", out, type(exc).__name__, exc)
    return None


def write_campaign_overview(out: Path, overview) -> bool:
    """``OUT/index.html`` and ``OUT/index.pdf``; False (the error logged) if they could not be written."""
    from ..errors import MarginsError
    from ..report.overview import write_overview

    try:
        write_overview(out, overview)
    except MarginsError as exc:
        log.error("%s: campaign overview: %s", out, exc)
        return False
    except Exception as exc:  # a bug in the overview: the flights' outputs stand; said, exit code 1
        log.error("%s: campaign overview: internal error: %s: %s", out, type(exc).__name__, exc)
        return False
    return True


def _overview_stamp(p: Plan, records: dict[int, FlightRecord], report: bool) -> str:
    h = hashlib.sha256(f"report={report}".encode())
    for n in p.flights:
        r = records.get(n)
        h.update(f"{n}:{p.stamps[n]}:{r.status if r else 'ok'}:{r.message if r and r.status != 'ok' else ''};".encode())
    return h.hexdigest()


def _publish_overview(out: Path, p: Plan, records: dict[int, FlightRecord], *, settings: Settings,
                      report: bool, data: Path):
    """``campaign.csv`` / ``.parquet`` and the overview, when anything changed (``records``: the flights run now).

    Returns ``(ok, overview)``: False if the overview failed; the overview (None if it could not be built) is
    built in any case, for the console's verdict.
    """
    from ..results.noise import NOISE_JSON  # (numpy: not at the command line's start)

    out = Path(out)
    known = _known(p, records)
    stamp_file = out / ".overview.stamp"
    stamp = _overview_stamp(p, known, report)
    wanted = [out / "campaign.csv", out / CAMPAIGN_JSON, out / NOISE_JSON] + ([out / "index.html"] if report else [])
    try:
        unchanged = not records and all(w.is_file() for w in wanted) and stamp_file.read_text().strip() == stamp
    except OSError:
        unchanged = False
    if not unchanged:  # else nothing is rewritten
        # a flight that failed has no current results: its previous ones stay in its directory, not in the table
        failed = [n for n in p.flights if n in known and known[n].status == "failed"]
        write_campaign_table(out, [n for n in p.flights if n not in failed], fusion=settings.fusion,
                             requirement=settings.requirement, verdict=campaign_of(out, p.flights, failed=failed))
    overview = _build_overview(out, p, known, settings=settings, data=data)
    ok = overview is not None or not report
    if report and not unchanged and overview is not None:
        ok = write_campaign_overview(out, overview)
    if not unchanged:
        atomic_write(stamp_file, (stamp + "\n").encode())
    return ok, overview


def _say_skipped(p: Plan, *, quiet: bool) -> None:
    """``up to date``, or the failure of a flight not run again, for each flight that is not run."""
    for n in p.flights:
        if n in p.failed_before:
            msg = (f"{p.failed_before[n].get('message') or f'flight {n:3d}: failed'} (not run again: nothing "
                   "changed since; --retry-failed runs it)")
            if quiet:
                log.error("%s", msg)
            else:
                print(msg, flush=True)
        elif p.change[n] == "unchanged" and not quiet:
            print(f"flight {n:3d}: up to date", flush=True)


def run_campaign(data: Path, out: Path, *, aircraft_dir: Path | None, settings: Settings, settings_file: Path | None,
                 workers: int = 1, executor: str = "local", scheduler: str | None = None, report: bool = True,
                 debug: bool = False, quiet: bool = False, force: bool = False, retry_failed: bool = False) -> int:
    """Run every flight of ``data`` that changed (all with ``force``; also those that failed from the same inputs
    with ``retry_failed``); one log row per flight, the campaign's verdict; the exit code."""
    flights = flights_in(data)
    if not flights:
        raise UsageError(f"{data}: no flight_<NNN>.parquet in this directory", file=data)
    run = executors.executor(executor, workers, scheduler)
    given = Path(out)
    data, out = Path(data).absolute(), Path(out).absolute()  # absolute: remote (Dask) workers
    with campaign_lock(out):
        for what in recover(out):
            log.warning("%s: %s", out, what)
        p = plan(flights, data=data, out=out, aircraft_dir=aircraft_dir, settings=settings,
                 settings_file=settings_file, report=report, force=force, retry_failed=retry_failed)
        _say_skipped(p, quiet=quiet)
        run_id = new_run_id()
        kws = [dict(flight_no=n, data_dir=data, out_dir=out, aircraft_dir=aircraft_dir, settings=settings,
                    settings_file=settings_file, report=report, debug=debug) for n in p.todo]
        records: dict[int, FlightRecord] = {}
        progress = Progress(p.todo, workers=workers, quiet=quiet)
        try:
            for rec in run(kws):
                records[rec.flight] = rec
                record_flight(out, rec, stamp=p.stamps[rec.flight], run_id=run_id)  # as soon as it is done
                progress.done(rec)
        finally:
            progress.close()
        ok, overview = _publish_overview(out, p, records, settings=settings, report=report, data=data)
    if overview is not None and not quiet:
        from ..console import campaign_verdict_lines

        for line in campaign_verdict_lines(overview, where=given / ("index.html" if report else "campaign.csv")):
            print(line, flush=True)
    failed = p.failed_before or any(r.exit_code != EXIT_OK for r in records.values())
    return EXIT_FAILED if failed or not ok else EXIT_OK


__all__ = ["run_campaign", "plan", "Plan", "flights_in", "TRANSIENT_KINDS"]
