"""``results.json``: write, read back (refusing other schema versions), and its JSON Schema.

The schema shipped in the package (``pipeline/results/results.schema.json``) is
generated from the model by :func:`results_schema`; a test keeps the two equal.
Regenerate it with ``python -m pipeline.results.io --write-schema``.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from pydantic import ValidationError

from ..errors import ResultsFileError
from ..io.atomic import atomic_write
from ..resources import results_schema_path
from .schema import SCHEMA_VERSION, FlightResults


def results_json(results: FlightResults) -> bytes:
    """The bytes of ``results.json`` (fields in model order: the same results give the same bytes)."""
    return results.model_dump_json().encode("utf-8") + b"\n"


def write_results(results: FlightResults, path: Path) -> Path:
    """Write ``results.json`` atomically."""
    return atomic_write(Path(path), results_json(results))


def read_results(path: Path) -> FlightResults:
    """Read a ``results.json`` back into the model.

    Raises
    ------
    ResultsFileError
        If the file is not a results file or is of another schema version.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
        raw = json.loads(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsFileError(f"{p}: not a readable results file: {exc}", file=p) from exc
    v = raw.get("schema_version") if isinstance(raw, dict) else None
    if v != SCHEMA_VERSION:
        what = "has no schema_version" if v is None else f"has results schema version {v!r}"
        raise ResultsFileError(f"{p}: {what}; this software ({__package__.split('.')[0]}) reads version "
                               f"{SCHEMA_VERSION} only: re-run 'margins run' on the flight to regenerate it", file=p)
    try:
        return FlightResults.model_validate_json(text)  # JSON mode: the settings are strict
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(x) for x in first["loc"])
        raise ResultsFileError(f"{p}: not a valid version-{SCHEMA_VERSION} results file: '{loc}': {first['msg']} "
                               f"({exc.error_count()} problem(s))", file=p, key=loc) from None


def results_schema() -> dict:
    """The JSON Schema of ``results.json``, generated from the model."""
    s = FlightResults.model_json_schema()
    s["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    s["$id"] = f"stability-margins/results/v{SCHEMA_VERSION}"
    return s


def schema_text() -> str:
    return json.dumps(results_schema(), indent=1, sort_keys=True) + "\n"


def shipped_schema() -> dict:
    """The schema shipped with the package."""
    return json.loads(results_schema_path().read_text(encoding="utf-8"))


if __name__ == "__main__":
    if "--write-schema" in sys.argv:
        results_schema_path().write_text(schema_text(), encoding="utf-8")
        print(results_schema_path())
    else:
        print(schema_text(), end="")
