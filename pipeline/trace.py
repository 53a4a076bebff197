"""What traces a result to its inputs: the settings hash and the input hash of a flight's run.

* **settings hash**: SHA-256 of the settings *used* (their canonical JSON, the file's
  comments and layout aside), so two runs with the same effective settings share it.  The
  one setting that is a place, not a value, ``[run] overrides_dir``, is left out: where the
  override file lies is no input (``margins evidence`` runs from a copy in ``inputs/overrides``,
  a relative and an absolute path name the same directory); the override file itself is, by
  its content, in the input hash.  Nor is ``[plan]``, the test planner's table: no flight's results
  are computed from it.
* **input hash**: SHA-256 over everything a flight's results are derived from, by content:
  the flight log, the aircraft TOML, the settings used, the segment override file (or its
  absence) and the software version.  No path and no working directory enters it, so
  ``margins run`` and ``margins evidence`` on the same inputs compute the same hash, wherever
  the files lie.  It names the flight's evidence pack (``flight_<NNN>_<first 12 hex digits>.zip``)
  and the report (its document identifier, ``SM-F<NNN>-<first 12 hex digits>``).

Both are computed from a :class:`~pipeline.results.schema.FlightResults` alone (its
provenance holds the files' SHA-256), so a reader of ``results.json`` can re-derive them.
"""
from __future__ import annotations

import hashlib

#: Hex digits of the input hash in names (evidence pack file names, the report's document identifier).
SHORT = 12
#: The settings that say where a file lies, not how to compute: never hashed (pydantic's ``exclude``).
PLACES = {"run": {"overrides_dir"}}
#: What the settings hash leaves out: the places, and ``[plan]`` (``margins plan``'s own, from which no flight's
#: results are computed)
UNHASHED = {**PLACES, "plan": True}


def settings_hash(settings) -> str:
    """SHA-256 (hex) of the canonical JSON of the settings used (a :class:`pipeline.settings.Settings`),
    without ``[run] overrides_dir`` (a location: see the module's docstring) and ``[plan]`` (:data:`UNHASHED`)."""
    return hashlib.sha256(settings.model_dump_json(exclude=UNHASHED).encode("utf-8")).hexdigest()


def recorded(settings):
    """``settings`` as the results record them: without ``[run] overrides_dir`` (None), a place on the machine
    that ran (the override file used is in the provenance, by name and SHA-256), so that ``results.json``, and
    the PDF that carries it, are the same from every directory, and from the evidence pack's run."""
    return settings.model_copy(update={"run": settings.run.model_copy(update={"overrides_dir": None})})


def input_hash(results) -> str:
    """SHA-256 (hex) over log, aircraft file, settings, overrides and software version of ``results``.

    The lines hashed, in order: ``log <sha256>``, ``aircraft <sha256>``, ``settings <settings hash>``,
    ``overrides <sha256 | none>``, ``version <software version>``, each ending in a newline.
    """
    p = results.provenance
    lines = [f"log {p.input.sha256}", f"aircraft {p.aircraft_file.sha256}",
             f"settings {settings_hash(results.settings)}",
             f"overrides {p.overrides_file.sha256 if p.overrides_file else 'none'}", f"version {p.version}"]
    return hashlib.sha256("".join(x + "\n" for x in lines).encode("utf-8")).hexdigest()


__all__ = ["settings_hash", "input_hash", "recorded", "SHORT", "PLACES", "UNHASHED"]
