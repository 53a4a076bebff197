"""``docs/results.md``: the results file, and the campaign's ``noise.json``, documented from the models themselves
(so they cannot drift).

``python -m pipeline.results.doc > docs/results.md`` regenerates it; a test checks it is current.
"""
from __future__ import annotations

import typing

from pydantic import BaseModel

from . import schema as rm
from .noise import NOISE_JSON, NoisePoint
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


_NOISE_INTRO = f"""## `noise.json`, the campaign's noise model

`margins campaign` writes `OUT/{NOISE_JSON}` beside `campaign.csv`: for every test point of the flights with
current results, the noise spectrum Method IV measured on its flight data (the `fit.noise` of its flight `IV`
estimate above, a [NoiseSpectrum](#noisespectrum): two-sided densities, [conventions.md](conventions.md#method-ivs-noise-model))
with the point's flight condition, for a test planner. A JSON list of `NoisePoint` objects, one a line, keys
in the order below; flights in ascending number, each flight's test points in time order; a failed segment,
and a flight that failed in the run, are left out. Numbers as `results.json` stores them (rounded to 10
decimals: a density of 1e-8 keeps 3 significant digits); the same campaign gives a byte-identical file.
`pipeline.results.noise.read_noise_json(out)` reads it back.
"""


def _table(m: type[BaseModel], level: str = "##") -> list[str]:
    """A model's section: its docstring, then one row per field."""
    out = [f"{level} {m.__name__}\n", " ".join((m.__doc__ or "").split()) + "\n",
           "| field | type | meaning |", "|---|---|---|"]
    for name, f in m.model_fields.items():
        desc = " ".join((f.description or "").split()).replace("|", "\\|")
        out.append(f"| `{name}` | {_type(f.annotation)} | {desc} |")
    return out + [""]


def markdown() -> str:
    out = [_INTRO]
    for m in _models(FlightResults):
        out += _table(m)
    out += [_NOISE_INTRO] + _table(NoisePoint, "###")
    return "\n".join(out).rstrip() + "\n"


__all__ = ["markdown"]

if __name__ == "__main__":
    print(markdown(), end="")
    _ = rm  # the model module documents the conventions above
