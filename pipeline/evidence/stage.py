"""A flight run inside a directory of its own, with relative paths only.

The pack is built, and ``margins verify`` re-runs it, the same way: the inputs laid out as the
pack holds them (:mod:`pipeline.evidence.layout`):

    inputs/flight_<NNN>.parquet         the flight log
    inputs/aircraft/<name>.toml         the aircraft file the log names
    inputs/settings.toml                the settings file
    inputs/overrides/flight_<NNN>.toml  the segment override file (when there is one)
    inputs/flight_<NNN>.import.json     margins import's summary (when it lies beside the log; not read)

and the flight run from that directory (the current directory for the time of the run) into
``<out>/flight_<NNN>/``, so that the settings' ``[run] overrides_dir`` the results record is
relative to the pack and the same on every machine.  The settings' ``overrides_dir`` is always
``inputs/overrides`` there, whatever the settings file says: the override file used is the
packed one.  The results name each input file by its name alone (the settings file by the name
of the file it is a copy of), and the input hash holds no path (:mod:`pipeline.trace`): the
pack's run has the input hash, the document identifier and the report of a ``margins run`` of
the same inputs, so the pack is the one that report names, and its report that report, byte for
byte (the environment's ``SOURCE_DATE_EPOCH`` is left alone, as it is for ``margins run``).
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path

from ..errors import UsageError
from .layout import AIRCRAFT_DIR, INPUTS, OVERRIDES_DIR, SETTINGS


@contextlib.contextmanager
def inside(root: Path):
    """The current directory is ``root`` for the ``with`` block.

    ``SOURCE_DATE_EPOCH`` is left as the caller has it: the PDF is reproducible without it
    (:func:`pipeline.report.pdf.fixed_clock`), and setting it would date the pack's report (its
    ``dcterms`` dates) where the report of ``margins run`` of the same inputs has none.
    """
    here = os.getcwd()
    os.chdir(root)
    try:
        yield
    finally:
        os.chdir(here)


def aircraft_name(log: Path) -> str | None:
    """The aircraft the log's schema metadata names (None when it cannot be read)."""
    try:
        import pyarrow.parquet as pq

        md = pq.read_schema(log).metadata or {}
        return md.get(b"aircraft", b"").decode("utf-8").strip() or None
    except Exception:  # noqa: BLE001 - the run itself reports an unreadable log
        return None


def aircraft_file(log: Path, aircraft_dir: Path | None) -> Path:
    """The aircraft file the log names, looked up as the run would; the run's own error when there is none."""
    from ..io.aircraft_file import aircraft_path
    from ..resources import default_aircraft_dir

    name = aircraft_name(log)
    p = None
    if name is not None:
        with contextlib.suppress(ValueError):
            p = aircraft_path(name, aircraft_dir or default_aircraft_dir(), name_only=True)
    if p is None or not p.is_file():
        from ..io.flightlog import read_flight

        read_flight(log, aircraft_dir=aircraft_dir)  # raises the run's own message (log, aircraft named)
        raise UsageError(f"{log}: cannot tell its aircraft file (aircraft {name!r} in {aircraft_dir})", file=log)
    return p


def staged_settings():
    """The settings of ``inputs/settings.toml`` (of the current directory), ``overrides_dir`` = ``inputs/overrides``."""
    from ..settings import load_settings

    s = load_settings(Path(SETTINGS))
    return s.model_copy(update={"run": s.run.model_copy(update={"overrides_dir": Path(OVERRIDES_DIR)})})


def run_inside(root: Path, flight: int, out: str, *, report: bool, debug: bool = False,
               settings_name: str | None = None):
    """Run ``flight`` from the inputs laid out in ``root`` into ``root/<out>/flight_<NNN>/``; the outcome.

    ``settings_name``: the name of the settings file that ``inputs/settings.toml`` is a copy of, which the
    results record (as a run outside the pack does), so that the pack's report is the one ``margins run``
    renders from the same inputs; None: ``settings.toml``.
    """
    from ..results.schema import FileRef
    from ..run import run_flight
    from ..settings import sha256_file

    with inside(root):
        settings = staged_settings()
        ref = FileRef(path=settings_name or Path(SETTINGS).name, sha256=sha256_file(Path(SETTINGS)))
        return run_flight(flight, data_dir=Path(INPUTS), out_dir=Path(out), aircraft_dir=Path(AIRCRAFT_DIR),
                          settings=settings, settings_file=ref, report=report, debug=debug)


__all__ = ["inside", "aircraft_file", "aircraft_name", "staged_settings", "run_inside"]
