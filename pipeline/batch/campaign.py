"""A whole campaign: every ``flight_<NNN>.parquet`` in a directory, incrementally.

A flight is re-run only when something its results depend on changed since
its last complete run: its log, its aircraft file, the settings file (and the
settings actually used), its segment override file, the software (every file of
the installed package, templates and packaged configs included).  That is its
*stamp*, stored beside its results and written as soon as the flight finishes.
A flight that fails for any reason is recorded (stage, reason) and the others go
on; the exit code is then 1.  The batch layer calls
:func:`pipeline.run.process_flight`, which returns a typed record, never the CLI.
"""
from __future__ import annotations

import datetime as dt
import hashlib
import json
import logging
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..errors import EXIT_FAILED, EXIT_OK, UsageError
from ..io.atomic import atomic_write
from ..io.outdir import recover
from ..io.overrides import override_path
from ..resources import configs_dir, default_aircraft_dir, templates_dir
from ..record import FlightRecord, flight_log_path
from ..settings import Settings
from . import executors
from .progress import Progress
from .records import append_run, campaign_lock, last_runs, write_campaign_table

log = logging.getLogger(__name__)

_NAME = re.compile(r"flight_(\d{3})\.parquet$")


def flights_in(data: Path) -> list[int]:
    """Flight numbers of the ``flight_<NNN>.parquet`` files of ``data``."""
    return sorted(int(m.group(1)) for p in Path(data).glob("flight_*.parquet") if (m := _NAME.search(p.name)))


def _tree_files(root: Path) -> list[Path]:
    return sorted(p for p in Path(root).rglob("*") if p.is_file() and "__pycache__" not in p.parts
                  and p.suffix not in (".pyc", ".pyo"))


def software_hash() -> str:
    """Hash of the software: every file of the installed package, its templates and packaged configs."""
    import pipeline

    h = hashlib.sha256(__version__.encode())
    pkg = Path(pipeline.__file__).resolve().parent
    for root in dict.fromkeys([pkg, templates_dir().resolve(), configs_dir().resolve()]):
        for p in _tree_files(root):
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def _aircraft_file(log_path: Path, aircraft_dir: Path | None) -> Path | None:
    import pyarrow.parquet as pq

    try:
        md = pq.read_schema(log_path).metadata or {}
        name = md.get(b"aircraft", b"").decode("utf-8").strip()
    except Exception:  # noqa: BLE001 - an unreadable log is found and reported by the run itself
        return None
    return Path(aircraft_dir or default_aircraft_dir()) / f"{name}.toml" if name else None


def flight_stamp(flight: int, *, data: Path, aircraft_dir: Path | None, settings: Settings,
                 settings_file: Path | None, report: bool, software: str) -> str:
    """Hash of everything the results of ``flight`` depend on."""
    h = hashlib.sha256(software.encode())
    log_path = flight_log_path(data, flight)
    for what, p in (("log", log_path), ("aircraft", _aircraft_file(log_path, aircraft_dir)),
                    ("settings", settings_file),
                    ("overrides", None if settings.run.overrides_dir is None
                     else override_path(flight, settings.run.overrides_dir))):
        h.update(what.encode())
        if p is not None and Path(p).is_file():
            h.update(str(Path(p).resolve()).encode())
            h.update(Path(p).read_bytes())
    h.update(settings.model_dump_json().encode())  # the settings used (--overrides-dir included)
    h.update(f"report={report}".encode())
    return h.hexdigest()


def _stamp_file(out: Path, flight: int) -> Path:
    return Path(out) / f"flight_{flight:03d}" / "stamp.json"


def _up_to_date(out: Path, flight: int, stamp: str) -> bool:
    try:
        return json.loads(_stamp_file(out, flight).read_text(encoding="utf-8")).get("stamp") == stamp
    except (OSError, ValueError, AttributeError):  # missing, empty, truncated: recompute
        return False


@dataclass
class Plan:
    """What a campaign run will do: every flight's stamp, what changed, the flights to run."""

    flights: list[int]
    stamps: dict[int, str]
    change: dict[int, str]  #: "added" | "changed" | "retried" | "forced" | "unchanged"
    todo: list[int] = field(default_factory=list)


def _change(out: Path, n: int, stamp: str, last: dict | None, force: bool) -> str:
    if _up_to_date(out, n, stamp) and not force:
        return "unchanged"
    if force:
        return "forced"
    if last is None and not (Path(out) / f"flight_{n:03d}").exists():
        return "added"
    if last is not None and last.get("stamp") == stamp and last.get("status") != "ok":
        return "retried"  # nothing changed; it failed (or partly) last time and is tried again
    return "changed"


def plan(flights, *, data, out, aircraft_dir, settings, settings_file, report, force) -> Plan:
    """The stamps of every flight and the flights to run (changed, failed before, or all with ``force``)."""
    software = software_hash()
    last = last_runs(out)
    p = Plan(list(flights), {}, {})
    for n in flights:
        p.stamps[n] = flight_stamp(n, data=data, aircraft_dir=aircraft_dir, settings=settings,
                                   settings_file=settings_file, report=report, software=software)
        p.change[n] = _change(out, n, p.stamps[n], last.get(n), force)
        if p.change[n] != "unchanged":
            p.todo.append(n)
    return p


def _states(out: Path, p: Plan, records: dict[int, FlightRecord], data: Path) -> list:
    """Every flight's :class:`~pipeline.batch.overview.FlightState` in this run."""
    from .overview import FlightState

    last = last_runs(out)
    states = []
    for n in p.flights:
        r = records.get(n)
        link = f"flight_{n:03d}/report.html" if (out / f"flight_{n:03d}" / "report.html").is_file() else None
        if r is None:  # up to date: its last complete run stands
            msg = last.get(n, {}).get("message") or f"flight {n:3d}: up to date"
            states.append(FlightState(n, flight_log_path(data, n).name, "unchanged", "ok", None, None, msg, link))
        else:
            states.append(FlightState(n, flight_log_path(data, n).name, p.change[n], r.status, r.stage, r.kind,
                                      r.message, None if r.status == "failed" else link))
    return states


def write_campaign_overview(out: Path, p: Plan, records: dict[int, FlightRecord], *, settings: Settings,
                            data: Path) -> bool:
    """``OUT/index.html`` and ``OUT/index.pdf``; False (the error logged) if they could not be written."""
    from ..errors import MarginsError
    from ..report.overview import write_overview
    from .overview import build_overview

    try:
        write_overview(out, build_overview(out, _states(out, p, records, data), requirement=settings.requirement,
                                           fusion=settings.fusion))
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
                      report: bool, data: Path) -> bool:
    """``campaign.csv`` / ``.parquet`` and the overview, when anything changed; False if the overview failed."""
    out = Path(out)
    stamp_file = out / ".overview.stamp"
    stamp = _overview_stamp(p, records, report)
    wanted = [out / "campaign.csv"] + ([out / "index.html"] if report else [])
    try:
        if not records and all(w.is_file() for w in wanted) and stamp_file.read_text().strip() == stamp:
            return True  # nothing changed: nothing rewritten
    except OSError:
        pass
    # a flight that failed now has no current results: its previous ones stay in its directory, not in the table
    write_campaign_table(out, [n for n in p.flights if n not in records or records[n].status != "failed"],
                         fusion=settings.fusion, requirement=settings.requirement)
    ok = True
    if report:
        ok = write_campaign_overview(out, p, records, settings=settings, data=data)
    atomic_write(stamp_file, (stamp + "\n").encode())
    return ok


def run_campaign(data: Path, out: Path, *, aircraft_dir: Path | None, settings: Settings, settings_file: Path | None,
                 workers: int = 1, executor: str = "local", scheduler: str | None = None, report: bool = True,
                 debug: bool = False, quiet: bool = False, force: bool = False) -> int:
    """Run every flight of ``data`` that changed (all with ``force``); one log row per flight; the exit code."""
    flights = flights_in(data)
    if not flights:
        raise UsageError(f"{data}: no flight_<NNN>.parquet in this directory", file=data)
    run = executors.executor(executor, workers, scheduler)
    data, out = Path(data).absolute(), Path(out).absolute()  # absolute: remote (Dask) workers
    with campaign_lock(out):
        for what in recover(out):
            log.warning("%s: %s", out, what)
        p = plan(flights, data=data, out=out, aircraft_dir=aircraft_dir, settings=settings,
                 settings_file=settings_file, report=report, force=force)
        if not quiet:
            for n in p.flights:
                if p.change[n] == "unchanged":
                    print(f"flight {n:3d}: up to date", flush=True)
        run_id = f"{dt.datetime.now(dt.timezone.utc):%Y%m%dT%H%M%SZ}-{os.getpid()}"
        kws = [dict(flight_no=n, data_dir=data, out_dir=out, aircraft_dir=aircraft_dir, settings=settings,
                    settings_file=settings_file, report=report, debug=debug) for n in p.todo]
        records: dict[int, FlightRecord] = {}
        progress = Progress(p.todo, workers=workers, quiet=quiet)
        try:
            for rec in run(kws):
                records[rec.flight] = rec
                if rec.exit_code == EXIT_OK:  # the stamp of a flight as soon as it is complete
                    atomic_write(_stamp_file(out, rec.flight),
                                 (json.dumps({"stamp": p.stamps[rec.flight]}) + "\n").encode())
                append_run(out, rec, stamp=p.stamps[rec.flight], run_id=run_id)
                progress.done(rec)
        finally:
            progress.close()
        ok = _publish_overview(out, p, records, settings=settings, report=report, data=data)
    failed = any(r.exit_code != EXIT_OK for r in records.values())
    return EXIT_FAILED if failed or not ok else EXIT_OK


__all__ = ["run_campaign", "plan", "Plan", "flights_in", "flight_stamp", "software_hash"]
