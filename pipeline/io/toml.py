"""TOML configuration files: the typed-table base and the one validator.

Every configuration file of the product (run settings, aircraft definitions)
is read by :func:`load_toml_model` into a pydantic model whose tables derive
from :class:`Section`.  Why pydantic (v2) rather than a hand-written checker
over dataclasses: it gives, in one place, strict types (no ``true`` where a
number is expected, no ``"1.5"`` for 1.5), ranges (``gt``/``ge``), unknown keys
refused (``extra="forbid"``), defaults documented by the attribute docstrings
(which also become the descriptions of the JSON Schema) and immutability.  What
pydantic does not give is a message an engineer can act on, so the errors are
reworded here: the file, the dotted key, what is wrong, and for an unknown key a
"did you mean" hint and the known keys.

Values are validated in pydantic's JSON mode with ``strict=True``: TOML arrays
become tuples, integers are accepted where a float is expected, and nothing else
is coerced.
"""
from __future__ import annotations

import difflib
import json
import tomllib
import typing
from pathlib import Path

from pydantic import BaseModel, ConfigDict, ValidationError

from ..errors import ConfigError


class Section(BaseModel):
    """Base of every configuration table: typed, strict, frozen, unknown keys refused, and no ``nan`` or ``inf``
    (TOML has both; a NaN requirement used to clear every test point, a NaN limit to fail later as an internal
    error: each is refused at load, the file and key named)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, use_attribute_docstrings=True,
                              validate_default=True, allow_inf_nan=False)


def read_toml(path: Path, error: type[ConfigError], what: str) -> dict:
    """The TOML file ``path`` as a dict; ``error`` (naming the file) if it is missing or invalid."""
    p = Path(path)
    if not p.is_file():
        raise error(f"{p}: {what} not found", file=p)
    try:
        # utf-8-sig: a byte-order mark (as some Windows editors write one) is not part of the TOML
        return tomllib.loads(p.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{p}: cannot read {what}: {exc}", file=p) from exc
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p}: not valid TOML: {exc}", file=p) from exc
    except RecursionError:  # tables or arrays nested thousands deep: no configuration of this tool is
        raise error(f"{p}: not valid TOML here: nested too deeply", file=p) from None
    except ValueError as exc:  # e.g. an integer of thousands of digits (Python's int limit)
        raise error(f"{p}: not valid TOML here: {exc}", file=p) from None


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The model class of the table at ``loc`` (for the known keys of an unknown-key error)."""
    cur: object = model
    for part in loc:
        if not (isinstance(cur, type) and issubclass(cur, BaseModel)):
            return None
        if isinstance(part, int):
            continue
        f = cur.model_fields.get(part)
        if f is None:
            return None
        cur = f.annotation
        # Optional[...] / dict[str, X] / tuple[X, ...]: look through to the model inside
        for _ in range(3):
            args = [a for a in typing.get_args(cur) if a is not type(None)]
            if isinstance(cur, type) and issubclass(cur, BaseModel) or not args:
                break
            cur = args[-1]
    return cur if isinstance(cur, type) and issubclass(cur, BaseModel) else None


def _dotted(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _clean_loc(loc: tuple) -> tuple:
    # pydantic adds the union member or validator to the location (e.g. 'float', 'function-after[...]')
    return tuple(p for p in loc if isinstance(p, int) or not any(c in p for c in "[]()-") and p not in
                 ("float", "int", "str", "bool", "none", "tuple", "list", "dict", "literal"))


def describe_errors(exc: ValidationError, model: type[BaseModel], path: Path, *, limit: int = 5) -> tuple[str, str]:
    """``(message, first key)`` of a validation error, one line per problem, naming file and key."""
    lines, first = [], ""
    for e in exc.errors()[:limit]:
        loc = _clean_loc(tuple(e["loc"]))
        key = _dotted(loc)
        first = first or key
        if e["type"] == "extra_forbidden":
            parent = _model_at(model, loc[:-1])
            known = sorted(f.alias or n for n, f in parent.model_fields.items()) if parent else []  # TOML's spelling
            hint = difflib.get_close_matches(str(loc[-1]), known, n=1)
            what = "table" if isinstance(e.get("input"), dict) else "key"
            msg = f"{path}: unknown {what} [{key}]" if what == "table" else f"{path}: unknown key '{key}'"
            if hint:
                msg += f" (did you mean '{_dotted(loc[:-1] + (hint[0],))}'?)"
            if known:
                msg += f"; known keys{' in [' + _dotted(loc[:-1]) + ']' if loc[:-1] else ''}: {', '.join(known)}"
        elif e["type"] == "missing":
            msg = f"{path}: missing key '{key}'"
        else:
            got = e.get("input")
            shown = "" if isinstance(got, dict) else f", got {got!r}"
            msg = f"{path}: '{key}': {e['msg'][0].lower() + e['msg'][1:]}{shown}"
        lines.append(msg)
    more = len(exc.errors()) - limit
    if more > 0:
        lines.append(f"{path}: ... and {more} more problem(s)")
    return "\n".join(lines), first


def validate_model(raw: dict, model: type[BaseModel], *, path: Path, error: type[ConfigError], context=None):
    """``model`` validated from the TOML dict ``raw``; ``error`` naming ``path`` and the key on failure."""
    try:
        text = json.dumps(raw, default=str)
    except (TypeError, ValueError) as exc:  # a TOML value JSON cannot hold (never a valid setting)
        raise error(f"{path}: unsupported value: {exc}", file=path) from None
    try:
        return model.model_validate_json(text, context=context)
    except ValidationError as exc:
        msg, key = describe_errors(exc, model, Path(path))
        raise error(msg, file=path, key=key) from None


def load_toml_model(path: Path, model: type[BaseModel], *, error: type[ConfigError], what: str, context=None):
    """Read the TOML file ``path`` and validate it as ``model`` (the one validator of the product)."""
    return validate_model(read_toml(path, error, what), model, path=Path(path), error=error, context=context)


__all__ = ["Section", "read_toml", "validate_model", "load_toml_model", "describe_errors"]
