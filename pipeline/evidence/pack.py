"""Build a flight's evidence pack: ``OUT/flight_<NNN>_<short input hash>.zip``.

The flight is run afresh inside a staging directory from copies of its inputs
(:mod:`pipeline.evidence.stage`), then everything that makes the evidence is gathered into
one deterministic zip (:mod:`pipeline.evidence.zipio`) with its manifest, optionally signed
(:mod:`pipeline.evidence.signing`).  Its files and their names are :mod:`pipeline.evidence.layout`'s
(``docs/evidence.md`` describes them).
"""
from __future__ import annotations

import logging
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import MarginsError, ReportError, UsageError
from ..io.outdir import check_output_dir
from . import environment, layout, readme, signing, stage
from .zipio import Entry, manifest, sha256_file, write_zip

log = logging.getLogger(__name__)


@dataclass
class Inputs:
    """The files a flight's run reads (as the user named them)."""

    flight: int
    log: Path
    aircraft: Path
    settings: Path
    overrides: Path | None
    imported: Path | None = None  #: ``flight_<NNN>.import.json`` beside the log (``margins import``'s summary)


@dataclass
class Pack:
    """A written pack: its path, SHA-256, the flight's outcome (for its warnings and failed segments)."""

    path: Path
    sha256: str
    input_hash: str
    outcome: object
    signed_by: str | None = None


def find_inputs(flight: int, *, data_dir: Path, aircraft_dir: Path | None, config: Path | None,
                overrides_dir: Path | None) -> Inputs:
    """The files the run of ``flight`` would read (a usage / configuration error for a missing one)."""
    from ..io.overrides import override_path
    from ..record import flight_log_path
    from ..settings import load_settings, settings_source, with_overrides_dir

    logp = flight_log_path(data_dir, flight)
    if not logp.is_file():
        raise UsageError(f"{logp}: no such flight log", file=logp)
    src = settings_source(config)
    settings = with_overrides_dir(load_settings(src), overrides_dir)  # a bad settings file: exit 2 here
    od = settings.run.overrides_dir
    ov = override_path(flight, od) if od is not None else None
    imp = logp.with_name(f"flight_{flight:03d}.import.json")
    return Inputs(flight, logp, stage.aircraft_file(logp, aircraft_dir), src, ov if ov and ov.is_file() else None,
                  imp if imp.is_file() else None)


def _copy_inputs(inp: Inputs, root: Path) -> None:
    (root / layout.AIRCRAFT_DIR).mkdir(parents=True)
    (root / layout.OVERRIDES_DIR).mkdir(parents=True)
    shutil.copyfile(inp.log, root / layout.log_name(inp.flight))
    shutil.copyfile(inp.aircraft, root / layout.AIRCRAFT_DIR / inp.aircraft.name)
    shutil.copyfile(inp.settings, root / layout.SETTINGS)
    if inp.overrides is not None:
        shutil.copyfile(inp.overrides, root / layout.overrides_name(inp.flight))
    if inp.imported is not None:
        shutil.copyfile(inp.imported, root / layout.import_name(inp.flight))
        _check_import(root / layout.import_name(inp.flight), root / layout.log_name(inp.flight), inp.imported)


def _check_import(summary: Path, log_copy: Path, shown: Path) -> None:
    """A warning when the import summary is not of this log (the log changed after ``margins import``)."""
    import json

    try:
        want = json.loads(summary.read_text(encoding="utf-8"))["log"]["sha256"]
    except (ValueError, KeyError, TypeError):
        want = None
    if want != sha256_file(log_copy):
        log.warning("%s: not the summary of this flight log (its log SHA-256 is not the log's): packed as it is",
                    shown)


def _tree_entries(root: Path, prefix: str) -> dict[str, Entry]:
    return {f"{prefix}/{p.relative_to(root).as_posix()}": Entry(path=p)
            for p in sorted(root.rglob("*")) if p.is_file()}


def _entries(inp: Inputs, outcome, *, no_inputs: bool, root: Path) -> dict[str, Entry]:
    """Every file of the pack but the manifest and its signature."""
    from ..resources import results_schema_path

    e = _tree_entries(outcome.out_dir, layout.RESULTS)
    e[layout.SCHEMA] = Entry(path=results_schema_path())
    e.update(_tree_entries(root / layout.INPUTS, layout.INPUTS))
    logn = layout.log_name(inp.flight)
    if no_inputs:
        sha, size = e.pop(logn).digest()
        e[layout.log_ref_name(inp.flight)] = Entry(data=environment.json_bytes(
            {"file": Path(logn).name, "sha256": sha, "size": size,
             "note": "--no-inputs: the flight log is not in the pack; 'margins verify --data DIR' re-runs "
                     "from DIR/" + Path(logn).name + " once its SHA-256 and size match these"}))
    e[layout.SOFTWARE] = Entry(data=environment.json_bytes(environment.software_info()))
    e[layout.LOCK] = Entry(data=environment.lock_text().encode("utf-8"))
    e[layout.PLATFORM] = Entry(data=environment.json_bytes({**environment.platform_info(),
                                                            "description": _platform_text()}))
    e.update({f"{layout.SOURCE}/{k}": Entry(path=p) for k, p in environment.source_files().items()})
    return e


def _platform_text() -> str:
    import platform

    return platform.platform()


def _check_run(outcome, settings_pdf: bool) -> None:
    for w in outcome.warnings:
        log.warning("%s", w)
    if settings_pdf and not (outcome.out_dir / "report.pdf").is_file():
        raise ReportError(f"flight {outcome.flight}: no report.pdf was written, so no pack")


def build_pack(flight: int, *, data_dir: Path, out_dir: Path, aircraft_dir: Path | None = None,
               config: Path | None = None, overrides_dir: Path | None = None, no_inputs: bool = False,
               sign_key: Path | None = None, report: bool = True, debug: bool = False) -> Pack:
    """Run ``flight`` in a staging directory and write its evidence pack into ``out_dir``.

    ``report=False`` leaves the report out (a lighter pack, for tests; the command always has it).

    Raises
    ------
    MarginsError
        What the run raises (a usage or configuration error, a flight-log error); a
        :class:`~pipeline.errors.ReportError` when the report could not be completed (no pack).
    """
    from ..trace import SHORT, input_hash

    key = signing.load_private_key(sign_key) if sign_key is not None else None  # a bad key: before any work
    inp = find_inputs(flight, data_dir=data_dir, aircraft_dir=aircraft_dir, config=config, overrides_dir=overrides_dir)
    check_output_dir(out_dir)
    with tempfile.TemporaryDirectory(prefix=f"evidence-{flight:03d}-") as tmp:
        root = Path(tmp)
        _copy_inputs(inp, root)
        try:
            outcome = stage.run_inside(root, flight, "run", report=report, debug=debug,
                                       settings_name=inp.settings.name)
        except MarginsError as exc:  # its message names the staged copy: say what it is a copy of
            exc.args = (f"{exc} [the pack's run reads copies of {inp.log}, {inp.aircraft}, {inp.settings}"
                        f"{', ' + str(inp.overrides) if inp.overrides else ''} under inputs/]",)
            raise
        outcome.out_dir = root / outcome.out_dir
        _check_run(outcome, report and outcome.results.settings.report.pdf)
        ih = input_hash(outcome.results)
        name = f"flight_{flight:03d}_{ih[:SHORT]}.zip"
        entries = _entries(inp, outcome, no_inputs=no_inputs, root=root)
        entries[layout.README] = Entry(data=readme.text(flight, sorted(entries), signed=key is not None,
                                                        no_inputs=no_inputs, pack_name=name).encode("utf-8"))
        head = {"flight": flight, "input_hash": ih, "signed_by": signing.fingerprint(key.public_key()) if key else None,
                "software": environment.software_info()}
        man = environment.json_bytes(manifest(entries, head))
        entries[layout.MANIFEST] = Entry(data=man)
        if key is not None:
            entries[layout.SIGNATURE] = Entry(data=signing.sign(key, man))
        path = write_zip(Path(out_dir) / name, entries)
    return Pack(path, sha256_file(path), ih, outcome, head["signed_by"])


__all__ = ["build_pack", "find_inputs", "Pack", "Inputs"]
