"""Run settings from a TOML file (``configs/methods.toml`` by default).

The file mirrors :class:`pipeline.run.RunConfig`: a ``[run]`` table (replay
options), ``[methods]`` (cut-offs, cost, evaluation budget) with its
``[methods.spectrum]`` (band, transform, de-biasing) and ``[methods.zone]``
(the Nichols requirement), and ``[segments]`` (labelling thresholds and
windows).  Every key is optional: a missing key keeps the default (the
paper's settings); an unknown key or a value of the wrong type is an error
naming the file and the key.  The Method III bound rules belong to the
aircraft (its ``[bounds]`` table), since they come from its wind-tunnel data.
"""
from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

from .model.aircraft import read_toml
from .estimate.margins import ExclusionZone
from .estimate.methods import MethodConfig
from .run import RunConfig
from .estimate.segments import SegmentConfig
from .estimate.spectra import SpectrumConfig
from .errors import SettingsError as RunConfigError

#: The default settings file, used when it exists and no other is given.
DEFAULT_PATH = Path("configs/methods.toml")




def _coerce(value, typ, where: str, path: Path):
    origin = typing.get_origin(typ)
    if typ is bool:
        if not isinstance(value, bool):
            raise RunConfigError(f"{path}: '{where}' must be true or false, got {value!r}")
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise RunConfigError(f"{path}: '{where}' must be an integer, got {value!r}")
        return value
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RunConfigError(f"{path}: '{where}' must be a number, got {value!r}")
        return float(value)
    if typ is str:
        if not isinstance(value, str):
            raise RunConfigError(f"{path}: '{where}' must be a string, got {value!r}")
        return value
    if typ is Path:
        return Path(_coerce(value, str, where, path))
    if origin is tuple:
        args = typing.get_args(typ)
        if not isinstance(value, list) or len(value) != len(args):
            raise RunConfigError(f"{path}: '{where}' must be a list of {len(args)} values, got {value!r}")
        return tuple(_coerce(v, a, f"{where}[{i}]", path) for i, (v, a) in enumerate(zip(value, args)))
    if typing.get_origin(typ) is typing.Union or str(origin) == "types.UnionType":
        args = [a for a in typing.get_args(typ) if a is not type(None)]
        return _coerce(value, args[0], where, path)
    raise RunConfigError(f"{path}: '{where}' cannot be set from a file")


def _build(cls, table: dict, where: str, path: Path, nested: dict[str, type] | None = None):
    if not isinstance(table, dict):
        raise RunConfigError(f"{path}: '{where}' must be a table")
    nested = nested or {}
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    bad = sorted(set(table) - names)
    if bad:
        raise RunConfigError(f"{path}: unknown key(s) in [{where}]: {', '.join(bad)} "
                             f"(known: {', '.join(sorted(names))})")
    kw = {}
    for k, v in table.items():
        if k in nested:
            kw[k] = _build(nested[k], v, f"{where}.{k}", path)
        else:
            kw[k] = _coerce(v, hints[k], f"{where}.{k}", path)
    try:
        return cls(**kw)
    except (TypeError, ValueError) as exc:
        raise RunConfigError(f"{path}: [{where}]: {exc}") from exc


def load_run_config(path: str | Path | None = None) -> RunConfig:
    """Settings from ``path`` (or from :data:`DEFAULT_PATH` if it exists; else the defaults).

    Raises
    ------
    RunConfigError
        For a missing explicit file, invalid TOML, an unknown key or a wrong type.
    """
    if path is None:
        if not DEFAULT_PATH.is_file():
            return RunConfig()
        path = DEFAULT_PATH
    p = Path(path)
    raw = read_toml(p, RunConfigError, "settings file")
    bad = sorted(set(raw) - {"run", "methods", "segments"})
    if bad:
        raise RunConfigError(f"{p}: unknown table(s) {', '.join(bad)} (known: run, methods, segments)")
    methods = _build(MethodConfig, raw.get("methods", {}), "methods", p,
                     nested={"spectrum": SpectrumConfig, "zone": ExclusionZone})
    if methods.zone.shape not in ("diamond", "ellipse", "rectangle"):
        raise RunConfigError(f"{p}: 'methods.zone.shape' must be diamond, ellipse or rectangle, "
                             f"got {methods.zone.shape!r}")
    if methods.spectrum.method not in ("fft", "czt"):
        raise RunConfigError(f"{p}: 'methods.spectrum.method' must be fft or czt, got {methods.spectrum.method!r}")
    lo, hi = methods.spectrum.band_hz
    if not 0 < lo < hi:
        raise RunConfigError(f"{p}: 'methods.spectrum.band_hz' must be [low, high] with 0 < low < high")
    segments = _build(SegmentConfig, raw.get("segments", {}), "segments", p)
    run = raw.get("run", {})
    if not isinstance(run, dict):
        raise RunConfigError(f"{p}: 'run' must be a table")
    known_run = {"replay", "replay_noise", "replay_turbulence", "replay_seed", "overrides_dir"}
    bad = sorted(set(run) - known_run)
    if bad:
        raise RunConfigError(f"{p}: unknown key(s) in [run]: {', '.join(bad)} (known: {', '.join(sorted(known_run))})")
    cfg = _build(RunConfig, run, "run", p)
    return dataclasses.replace(cfg, methods=methods, segments=segments)
