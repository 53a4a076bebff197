"""Manual segment override files: where they are, how they are read and validated.

One optional file per flight, ``<overrides_dir>/flight_<NNN>.toml`` (:func:`override_path`),
with arrays of tables ``[[add]]``, ``[[drop]]`` and ``[[retime]]`` and the optional keys
``flight`` (must match the log) and ``comment``.  The format, for the test engineer, is
documented in ``configs/segments/README.md``; :func:`load_overrides` checks it (unknown or
missing keys, types, finite times, ``end_s`` after ``start_s``, the window around the
input) and names the file and the key in every :class:`~pipeline.errors.SegmentOverrideError`.

The overrides are applied, and their segment names checked against the detection, by
:func:`pipeline.estimate.segments.label.find_segments`.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..errors import SegmentOverrideError
from .toml import read_toml

#: Keys allowed in each table of the file.
_ADD_KEYS = {"start_s", "end_s", "win_start_s", "win_end_s", "reason", "name"}
_DROP_KEYS = {"name", "reason"}
_RETIME_KEYS = {"name", "start_s", "end_s", "win_start_s", "win_end_s", "reason"}

#: (table, allowed keys, required keys), in the order they are checked.
_SECTIONS = (("add", _ADD_KEYS, ("start_s", "end_s")), ("drop", _DROP_KEYS, ("name",)),
             ("retime", _RETIME_KEYS, ("name", "start_s", "end_s")))


def override_path(flight: int, overrides_dir) -> Path:
    """The override file of a flight.

    ``overrides_dir`` has no default: the directory is the one the user named (``--overrides-dir`` or the
    settings' ``[run] overrides_dir``), never one relative to the current directory.

    Parameters
    ----------
    flight : int
        Flight number.
    overrides_dir : str or pathlib.Path
        Directory of the override files.

    Returns
    -------
    pathlib.Path
        ``<overrides_dir>/flight_<NNN>.toml`` (it need not exist).
    """
    return Path(overrides_dir) / f"flight_{int(flight):03d}.toml"


def _read(path: Path) -> dict:
    """The TOML of ``path``; :class:`SegmentOverrideError` if unreadable or invalid (the one rule of every
    TOML this tool reads: :func:`pipeline.io.toml.read_toml`)."""
    return read_toml(path, SegmentOverrideError, "segment override file")


def _check_top_level(raw: dict, path: Path, flight: int | None) -> None:
    """Top-level keys known; ``flight``, if given, an integer and the log's flight."""
    unknown = set(raw) - {"add", "drop", "retime", "flight", "comment"}
    if unknown:
        raise SegmentOverrideError(
            f"{path}: unknown key(s) {', '.join(sorted(unknown))} (expected [[add]], [[drop]], [[retime]], "
            f"optional flight, comment)")
    if "flight" in raw:
        fl = raw["flight"]
        if isinstance(fl, bool) or not isinstance(fl, int):
            raise SegmentOverrideError(f"{path}: 'flight' must be an integer, got {fl!r}")
        if flight is not None and fl != flight:
            raise SegmentOverrideError(f"{path}: 'flight' = {fl} but the log is flight {flight}")


def _check_item(it: dict, where: str, keys: set[str], need: tuple[str, ...], path: Path) -> None:
    """One table ``where`` (e.g. ``add[0]``): keys, types, times in order."""
    bad = set(it) - keys
    if bad:
        raise SegmentOverrideError(
            f"{path}: unknown key(s) in '{where}': {', '.join(sorted(bad))} (expected {', '.join(sorted(keys))})")
    for k in need:
        if k not in it:
            raise SegmentOverrideError(f"{path}: missing key '{where}.{k}'")
    for k, v in it.items():
        if k.endswith("_s"):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise SegmentOverrideError(f"{path}: '{where}.{k}' must be a finite number (s), got {v!r}")
        elif not isinstance(v, str):
            raise SegmentOverrideError(f"{path}: '{where}.{k}' must be a string, got {v!r}")
    if "start_s" in it and it["end_s"] <= it["start_s"]:
        raise SegmentOverrideError(f"{path}: '{where}': end_s ({it['end_s']}) must be after start_s ({it['start_s']})")
    if "win_start_s" in it and it["win_start_s"] > it["start_s"]:
        raise SegmentOverrideError(f"{path}: '{where}.win_start_s' must be <= start_s")
    if "win_end_s" in it and it["win_end_s"] < it["end_s"]:
        raise SegmentOverrideError(f"{path}: '{where}.win_end_s' must be >= end_s")


def load_overrides(path: Path, flight: int | None = None) -> dict[str, list[dict]]:
    """Read and validate an override file.

    Parameters
    ----------
    path : str or pathlib.Path
        The override file.
    flight : int, optional
        The log's flight number; if given, a ``flight`` key in the file must equal it.

    Returns
    -------
    dict
        ``{"add": [...], "drop": [...], "retime": [...]}``: each a list of the tables (dicts)
        of that kind, in file order (empty when absent).

    Raises
    ------
    SegmentOverrideError
        If the file cannot be read, is not TOML or breaks the format; the message names the
        file and the key (e.g. ``'add[0].end_s'``).
    """
    path = Path(path)
    raw = _read(path)
    _check_top_level(raw, path, flight)
    out: dict[str, list[dict]] = {}
    for sect, keys, need in _SECTIONS:
        items = raw.get(sect, [])
        if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
            raise SegmentOverrideError(f"{path}: '{sect}' must be an array of tables ([[{sect}]])")
        checked = []
        for n, it in enumerate(items):
            _check_item(it, f"{sect}[{n}]", keys, need, path)
            checked.append(dict(it))
        out[sect] = checked
    return out
