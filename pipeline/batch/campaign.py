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

import hashlib
import json
import logging
import re
from pathlib import Path

import pyarrow.parquet as pq

from .. import __version__
from ..errors import EXIT_FAILED, EXIT_OK, UsageError
from ..io.atomic import atomic_write
from ..io.overrides import override_path
from ..resources import configs_dir, default_aircraft_dir, templates_dir
from ..run import FlightRecord, flight_log_path, process_flight
from ..settings import Settings
from .records import append_run, campaign_lock, write_campaign_table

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


def _executor(executor: str, workers: int, scheduler: str | None):
    """A ``map(fn, kwargs_list)`` over flights: serial, process pool or dask."""
    if executor == "dask":
        try:
            from dask.distributed import Client
        except ImportError:
            raise UsageError("--executor dask needs dask[distributed] (pip install '.[dask]')") from None

        def run(kws):
            client = Client(scheduler) if scheduler else Client(n_workers=max(1, workers), processes=True)
            try:
                futs = [client.submit(process_flight, pure=False, **kw) for kw in kws]
                yield from client.gather(futs)
            finally:
                client.close()
        return run
    if workers > 1:
        def run(kws):
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(max_workers=workers) as ex:
                futs = [ex.submit(process_flight, **kw) for kw in kws]
                for f in as_completed(futs):
                    yield f.result()
        return run
    return lambda kws: (process_flight(**kw) for kw in kws)


def _plan(flights, *, data, out, aircraft_dir, settings, settings_file, report, force, quiet):
    """The stamps of every flight, and the flights to run (changed, or all with ``force``)."""
    software = software_hash()
    todo, stamps = [], {}
    for n in flights:
        stamps[n] = flight_stamp(n, data=data, aircraft_dir=aircraft_dir, settings=settings,
                                 settings_file=settings_file, report=report, software=software)
        if not force and _up_to_date(out, n, stamps[n]):
            if not quiet:
                print(f"flight {n:3d}: up to date", flush=True)
            continue
        todo.append(n)
    return todo, stamps


def run_campaign(data: Path, out: Path, *, aircraft_dir: Path | None, settings: Settings, settings_file: Path | None,
                 workers: int = 1, executor: str = "local", scheduler: str | None = None, report: bool = True,
                 debug: bool = False, quiet: bool = False, force: bool = False) -> int:
    """Run every flight of ``data`` that changed (all with ``force``); one log row per flight; the exit code."""
    flights = flights_in(data)
    if not flights:
        raise UsageError(f"{data}: no flight_<NNN>.parquet in this directory", file=data)
    with campaign_lock(out):
        todo, stamps = _plan(flights, data=data, out=out, aircraft_dir=aircraft_dir, settings=settings,
                             settings_file=settings_file, report=report, force=force, quiet=quiet)
        kws = [dict(flight_no=n, data_dir=Path(data), out_dir=Path(out), aircraft_dir=aircraft_dir,
                    settings=settings, settings_file=settings_file, report=report, debug=debug) for n in todo]
        records: list[FlightRecord] = []
        for rec in _executor(executor, workers, scheduler)(kws):
            records.append(rec)
            if not quiet:
                print(rec.message, flush=True)
            elif rec.status == "failed":
                log.error("%s", rec.message)
            if rec.exit_code == EXIT_OK:  # the stamp of a flight as soon as it is complete
                atomic_write(_stamp_file(out, rec.flight), (json.dumps({"stamp": stamps[rec.flight]}) + "\n").encode())
            append_run(out, rec, stamp=stamps[rec.flight])
        if records or not (Path(out) / "campaign.csv").is_file():
            write_campaign_table(out, flights)
    return EXIT_FAILED if any(r.exit_code != EXIT_OK for r in records) else EXIT_OK


__all__ = ["run_campaign", "flights_in", "flight_stamp", "software_hash"]
