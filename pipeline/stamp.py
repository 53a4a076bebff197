"""What a flight's outputs were made from, and the record of each run: the stamp and ``runs.jsonl``.

* **stamp** (:func:`flight_stamp`): a hash of everything a flight's results depend on: its log, its
  aircraft file, the settings file (and the settings actually used), its segment override file, the
  software (every file of the installed package, templates and packaged configs included,
  :func:`software_hash`).  ``OUT/flight_<NNN>/stamp.json`` holds it after a complete run.
* ``OUT/runs.jsonl``: one JSON record per flight per run (time, run id, flight, status, stage, kind,
  seconds, stamp, message, software version and commit), appended, never rewritten.

``margins run`` (:mod:`pipeline.run`) and ``margins campaign`` (:mod:`pipeline.batch.campaign`) both
write them, so a campaign after a run knows the flight is up to date.  Below both, importing nothing
heavy: a campaign plans and skips flights without the numerical stages.
"""
from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

from .version import __version__, git_commit
from .errors import EXIT_OK
from .io.atomic import atomic_write
from .io.overrides import override_path
from .record import FlightRecord, flight_log_path
from .resources import configs_dir, default_aircraft_dir, package_dir, templates_dir
from .trace import settings_hash

if TYPE_CHECKING:  # for the annotations only
    from .settings import Settings


def append_run(out: Path, rec, *, stamp: str | None, run_id: str | None = None) -> None:
    """One record of ``runs.jsonl`` for a flight's run (``rec``: a :class:`pipeline.run.FlightRecord`).

    One ``write`` of one line in append mode: records of concurrent writers do not interleave.
    """
    row = {"time": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"), "run": run_id, "flight": rec.flight,
           "status": rec.status, "stage": rec.stage, "kind": rec.kind, "duration_s": round(rec.elapsed_s, 3),
           "stamp": stamp, "message": rec.message, "version": __version__, "commit": git_commit()}
    with open(Path(out) / "runs.jsonl", "ab") as fh:
        fh.write((json.dumps(row, sort_keys=True) + "\n").encode("utf-8"))


def last_runs(out: Path) -> dict[int, dict]:
    """The latest ``runs.jsonl`` record of each flight (lines that do not parse are skipped)."""
    last: dict[int, dict] = {}
    try:
        lines = (Path(out) / "runs.jsonl").read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return last
    for line in lines:
        try:
            row = json.loads(line)
            last[int(row["flight"])] = row
        except (ValueError, KeyError, TypeError):  # a line cut by a kill, or foreign
            continue
    return last


def tree_files(root: Path) -> list[Path]:
    """Every file under ``root`` but Python's caches, sorted."""
    return sorted(p for p in Path(root).rglob("*") if p.is_file() and "__pycache__" not in p.parts
                  and p.suffix not in (".pyc", ".pyo"))


def software_hash() -> str:
    """Hash of the software: every file of the installed package, its templates and packaged configs."""
    h = hashlib.sha256(__version__.encode())
    pkg = package_dir()
    for root in dict.fromkeys([pkg, templates_dir().resolve(), configs_dir().resolve()]):
        for p in tree_files(root):
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def aircraft_file_of(log_path: Path, aircraft_dir: Path | None) -> Path | None:
    """The aircraft file a log names (its ``aircraft`` metadata) in ``aircraft_dir`` (the packaged ones: None)."""
    import pyarrow.parquet as pq

    try:
        md = pq.read_schema(log_path).metadata or {}
        name = md.get(b"aircraft", b"").decode("utf-8").strip()
    except Exception:  # noqa: BLE001 - an unreadable log is found and reported by the run itself
        return None
    return Path(aircraft_dir or default_aircraft_dir()) / f"{name}.toml" if name else None


def flight_stamp(flight: int, *, data: Path, aircraft_dir: Path | None, settings: Settings,
                 settings_file: Path | None, report: bool, software: str) -> str:
    """Hash of everything the results of ``flight`` depend on: the software, each input file by its name and
    content (not where it lies: the results do not depend on it, :mod:`pipeline.trace`), whether an override
    file exists, the settings without their places (:func:`pipeline.trace.settings_hash`) and ``report``.
    Moving the data, configuration or override files elsewhere leaves the stamp as it was."""
    h = hashlib.sha256(software.encode())
    log_path = flight_log_path(data, flight)
    for what, p in (("log", log_path), ("aircraft", aircraft_file_of(log_path, aircraft_dir)),
                    ("settings", settings_file),
                    ("overrides", None if settings.run.overrides_dir is None
                     else override_path(flight, settings.run.overrides_dir))):
        h.update(what.encode())
        if p is not None and Path(p).is_file():
            h.update(Path(p).name.encode())
            h.update(Path(p).read_bytes())
    h.update(settings_hash(settings).encode())
    h.update(f"report={report}".encode())
    return h.hexdigest()


def stamp_file(out: Path, flight: int) -> Path:
    """``OUT/flight_<NNN>/stamp.json``: the stamp of the flight's last complete run."""
    return Path(out) / f"flight_{flight:03d}" / "stamp.json"


def current_stamp(flight: int, *, data: Path, aircraft_dir: Path | None, settings: Settings,
                  settings_file: Path | None, report: bool) -> str:
    """:func:`flight_stamp` with this software's hash: what ``margins run`` and the campaign both record."""
    return flight_stamp(flight, data=data, aircraft_dir=aircraft_dir, settings=settings, settings_file=settings_file,
                        report=report, software=software_hash())


def record_flight(out: Path, rec: FlightRecord, *, stamp: str, run_id: str | None = None) -> None:
    """What a flight's run leaves for the next campaign: ``stamp.json`` beside its results when it is complete
    (``margins run`` and the campaign alike), and its record in ``OUT/runs.jsonl`` whatever its status (a failed
    flight's stamp is there: it is not run again until its inputs or the software change)."""
    if rec.exit_code == EXIT_OK:
        atomic_write(stamp_file(out, rec.flight), (json.dumps({"stamp": stamp}) + "\n").encode())
    append_run(out, rec, stamp=stamp, run_id=run_id)


def new_run_id() -> str:
    """The id of one run in ``runs.jsonl``: UTC time and PID."""
    return f"{dt.datetime.now(dt.timezone.utc):%Y%m%dT%H%M%SZ}-{os.getpid()}"


def up_to_date(out: Path, flight: int, stamp: str) -> bool:
    """The flight's recorded stamp is ``stamp``: its outputs are up to date."""
    try:
        return json.loads(stamp_file(out, flight).read_text(encoding="utf-8")).get("stamp") == stamp
    except (OSError, ValueError, AttributeError):  # missing, empty, truncated: recompute
        return False


__all__ = ["tree_files", "software_hash", "aircraft_file_of", "flight_stamp", "stamp_file", "current_stamp",
           "record_flight", "new_run_id", "up_to_date", "append_run", "last_runs"]
