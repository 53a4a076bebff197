"""``docs/results.md``: the results file documented from the model itself (so it cannot drift).

``python -m pipeline.results.doc > docs/results.md`` regenerates it; a test checks it is current.
"""
from __future__ import annotations

import typing

from pydantic import BaseModel

from . import schema as rm
from .schema import SCHEMA_VERSION, FlightResults

_INTRO = f"""# `results.json` (schema version {SCHEMA_VERSION})

`margins run` writes `OUT/flight_<NNN>/results.json` beside `margins.csv`: everything the CSV and the
report show, as one JSON object, `FlightResults` below. It validates against the JSON Schema shipped in
the package (`pipeline/results/results.schema.json`, generated from the model; `python -m
pipeline.results.io` prints it), and `pipeline.results.io.read_results(path)` reads it back into the typed
model (`pipeline.results.schema`), refusing a file of another `schema_version` with a message.

Conventions: a missing number (no crossing, a method that could not run) is `null`; floats are rounded to
10 decimals; a frequency response is gain (dB) and phase (deg, unwrapped from the lowest frequency) on its
own grid (Hz); signs as in [conventions.md](conventions.md) (`gm_db` positive upper margin, `gm_lower_db`
negative lower margin, `pm_deg = 180 + angle(beta)` at the gain crossover). The same inputs and settings
give a byte-identical file. The schema version changes whenever a field is removed, renamed or changes
meaning; fields are only ever added otherwise.

Generated from `pipeline/results/` by `python -m pipeline.results.doc`; do not edit by hand.
"""


def _type(a) -> str:
    origin = typing.get_origin(a)
    args = typing.get_args(a)
    if origin is typing.Annotated:
        base = _type(args[0])
        return "number or null" if base in ("number or null", "number") else base
    if isinstance(a, type) and issubclass(a, BaseModel):
        return f"[{a.__name__}](#{a.__name__.lower()})"
    if origin in (list, tuple):
        inner = ", ".join(_type(x) for x in args if x is not Ellipsis)
        return f"list of {inner}" if origin is list else f"({inner})"
    if origin is dict:
        return f"object of {_type(args[1])}"
    if origin is typing.Literal:
        return " \\| ".join(f"`{x!r}`".replace("'", '"') for x in args)
    if origin in (typing.Union,) or str(origin) == "<class 'types.UnionType'>":
        parts = [_type(x) for x in args if x is not type(None)]
        return " or ".join(parts) + (" or null" if type(None) in args else "")
    names = {float: "number", int: "integer", str: "string", bool: "boolean"}
    if a in names:
        return names[a]
    return getattr(a, "__name__", str(a))


def _models(root: type[BaseModel]) -> list[type[BaseModel]]:
    seen: list[type[BaseModel]] = []

    def walk(a):
        if isinstance(a, type) and issubclass(a, BaseModel):
            if a in seen:
                return
            seen.append(a)
            for f in a.model_fields.values():
                walk(f.annotation)
        for x in typing.get_args(a):
            walk(x)
    walk(root)
    return seen


def markdown() -> str:
    out = [_INTRO]
    for m in _models(FlightResults):
        out.append(f"## {m.__name__}\n")
        doc = " ".join((m.__doc__ or "").split())
        out.append(doc + "\n")
        out.append("| field | type | meaning |")
        out.append("|---|---|---|")
        for name, f in m.model_fields.items():
            desc = " ".join((f.description or "").split()).replace("|", "\\|")
            out.append(f"| `{name}` | {_type(f.annotation)} | {desc} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


__all__ = ["markdown"]

if __name__ == "__main__":
    print(markdown(), end="")
    _ = rm  # the model module documents the conventions above
