"""Number formatting in one place: margins.csv, results.json and the report agree.

Margins are printed with a fixed number of decimals (:data:`DECIMALS`); the
report's tables use :func:`number` with the same decimals, so every number in
the CSV appears verbatim in the HTML and PDF text.
"""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

#: decimals per quantity (by column-name suffix)
DECIMALS = {"_db": 2, "_deg": 2, "_hz": 3, "_s": 3, "mach": 3, "alt_ft": 0, "metric": 3}


def decimals_for(name: str) -> int:
    for suffix, d in DECIMALS.items():
        if name.endswith(suffix):
            return d
    return 4


def number(x, name: str = "") -> str:
    """A number as the CSV and the report print it; 'NaN' for a missing value."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "NaN"
    if isinstance(x, (bool, np.bool_)):
        return "true" if x else "false"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    d = decimals_for(name)
    s = f"{float(x):.{d}f}"
    return "0" + s[2:] if s.startswith("-0") and float(s) == 0 else s


def csv_value(x, name: str = ""):
    return x if isinstance(x, str) else number(x, name)


def complex_array(f_hz, z) -> dict:
    """A complex response as {f_hz, gain_db, phase_deg} lists (phase unwrapped)."""
    z = np.asarray(z, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = 20 * np.log10(np.abs(z))
    ph = np.degrees(np.angle(z))
    ok = np.isfinite(ph)
    if ok.any():
        ph[ok] = np.degrees(np.unwrap(np.radians(ph[ok])))
    return {"f_hz": np.asarray(f_hz, dtype=float), "gain_db": g, "phase_deg": ph}


def jsonable(x):
    """Plain JSON types from dataclasses, numpy arrays, paths; non-finite -> None."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: jsonable(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        if x.dtype.kind == "f":  # vectorised: the bulk of results.json is float arrays
            r = np.round(x.astype(float), 10)
            out = r.tolist()
            if not np.all(np.isfinite(r)):
                out = np.where(np.isfinite(r), r, None).tolist() if r.ndim else None
            return out
        if x.dtype.kind in "iub":
            return x.tolist()
        return [jsonable(v) for v in x.tolist()]
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return round(v, 10) if math.isfinite(v) else None
    if isinstance(x, complex):
        return [jsonable(x.real), jsonable(x.imag)]
    if isinstance(x, Path):
        return str(x)
    return x


def json_bytes(obj) -> bytes:
    # fixed key order and rounding: same inputs give byte-identical files
    return (json.dumps(jsonable(obj), sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n").encode("utf-8")
