"""The run settings: one typed object, read from one TOML file by one validator.

The file (``configs/methods.toml`` is the packaged default, with the paper's
values) has one table per part of the run; every key is optional (a missing key
keeps its default), an unknown key is an error with a "did you mean" hint, and a
wrong type or an out-of-range value is an error naming the file and the key::

    [run]               replay options, segment overrides directory, table edge
    [data]              plausibility of the logged signals (limits, frozen sensors, units, Nz trim)
    [segments]          3-2-1-1 labelling thresholds and analysis windows
    [quality]           input-quality grading (Appendix A)
    [methods]           Methods I-IV: cut-offs, cost, evaluation budget
    [methods.spectrum]  band, transform, de-biasing (used by the quality grading too)
    [methods.zone]      the Nichols requirement
    [requirement]       the margins that clear a test point (verdicts)
    [report]            report output
    [fusion]            manoeuvres at one flight condition fused
    [plan]              margins plan: the manoeuvre recommended per test point

Every stage reads its part of the one :class:`Settings`; in particular the
input-quality grading and Method III use the same spectrum settings and the
same cut-offs (``[methods]``), so the bins the report counts are the bins the
fit uses.  The Method III bound rules belong to the aircraft (its ``[bounds]``
table), since they come from its wind-tunnel data.

A relative ``overrides_dir`` is taken relative to the settings file's directory.
Nothing is read from the current directory: without ``--config`` the packaged
defaults are used, and without ``overrides_dir`` (or ``--overrides-dir``) no
override file is read.
"""
from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Literal

from pydantic import Field

from .errors import SettingsError
from .estimate.config import FusionConfig, MethodConfig, QualityConfig, RequirementConfig, SegmentConfig
from .io.plausibility_config import PlausibilityConfig
from .io.toml import Section, load_toml_model
from .resources import default_settings_path


class RunSettings(Section):
    """The ``[run]`` table: replay and segment overrides."""

    replay: bool = True
    """Re-inject each segment's recorded stick into the design model (the paper's ELS replay)."""
    replay_noise: bool = True
    """Sensor noise in the replay (the ELS had instrumented sensors)."""
    replay_turbulence: bool = False
    """Turbulence in the replay (the ELS flies in still air)."""
    replay_seed: int = Field(0, ge=0)
    """Base seed of the replay noise (each segment derives its own from it)."""
    overrides_dir: Path | None = None
    """Directory of manual segment overrides ``flight_<NNN>.toml``; relative to the settings file; unset: none."""
    table_edge: Literal["flag", "refuse"] = "flag"
    """A flight condition outside the aircraft's design table (clamped at its edge): "flag" qualifies Method III as extrapolated, "refuse" fails the segment."""


class ReportSettings(Section):
    """The ``[report]`` table."""

    pdf: bool = True
    """Also write ``report.pdf`` (the same HTML through WeasyPrint); false: HTML only."""
    figure_dpi: int = Field(110, ge=50, le=600)
    """Resolution of the report's figures, dots per inch."""


class PlanSettings(Section):
    """The ``[plan]`` table: how ``margins plan`` chooses a test point's 3-2-1-1 (docs/plan.md).

    No flight's results are computed from it: it is left out of the settings hash (:mod:`pipeline.trace`),
    so that changing it reruns no flight and leaves ``margins.csv`` as it was."""

    dnz_max_g: float = Field(1.5, gt=0.0, le=10.0)
    """Largest normal load-factor increment from trim, g, that a recommended 3-2-1-1 may reach (its predicted
    peak by the design model, linear): the recommended amplitude is the largest within it.  Used where the
    aircraft file has no ``[limits] dnz_max_g``.  1.5 g keeps an identification input in the linear range (the
    aerodynamics are not linear over a ±2 g manoeuvre: docs/conventions.md); the default campaign's inputs of 1
    stick unit and T ≈ 1 s reach 1.1-2.5 g."""
    pulse_step_s: float = Field(0.05, gt=0.0, le=0.5)
    """Step of the pulse widths T tried for the recommendation, s, from ``[segments] min_pulse_s`` to
    ``max_pulse_s`` (the widths the detector finds)."""
    noise_mach_tol: float = Field(0.05, ge=0.0)
    """With ``--noise-from``: a flown test point's measured noise counts for a planned one within this |ΔMach|
    (and ``noise_alt_tol_ft``, the same gear)."""
    noise_alt_tol_ft: float = Field(5000.0, ge=0.0)
    """With ``--noise-from``: ... and within this |Δaltitude|, ft."""


class Settings(Section):
    """Every setting of a run (typed defaults: the paper's)."""

    run: RunSettings = RunSettings()
    """Replay and overrides (``[run]``)."""
    data: PlausibilityConfig = PlausibilityConfig()
    """Plausibility of the logged signals (``[data]``)."""
    segments: SegmentConfig = SegmentConfig()
    """3-2-1-1 labelling (``[segments]``)."""
    quality: QualityConfig = QualityConfig()
    """Input-quality grading (``[quality]``)."""
    methods: MethodConfig = MethodConfig()
    """Methods I-IV, their spectra, intervals and the Nichols requirement (``[methods]``)."""
    requirement: RequirementConfig = RequirementConfig()
    """The margins that clear a test point (``[requirement]``)."""
    report: ReportSettings = ReportSettings()
    """Report output (``[report]``)."""
    fusion: FusionConfig = FusionConfig()
    """Manoeuvres at the same flight condition fused into one estimate in a campaign (``[fusion]``)."""
    plan: PlanSettings = PlanSettings()
    """How ``margins plan`` chooses a test point's manoeuvre (``[plan]``; not in the settings hash)."""


def load_settings(path: str | Path | None = None) -> Settings:
    """The settings of ``path``, or of the packaged defaults when ``path`` is None.

    Raises
    ------
    SettingsError
        For a missing file, invalid TOML, an unknown key, a wrong type or an
        out-of-range value (file and key named).
    """
    p = Path(path) if path is not None else default_settings_path()
    s = load_toml_model(p, Settings, error=SettingsError, what="settings file")
    od = s.run.overrides_dir
    if od is not None and not od.is_absolute():
        s = s.model_copy(update={"run": s.run.model_copy(update={"overrides_dir": p.parent / od})})
    return s


def with_overrides_dir(settings: Settings, overrides_dir: Path | None) -> Settings:
    """``settings`` with ``[run] overrides_dir`` replaced (the ``--overrides-dir`` option)."""
    if overrides_dir is None:
        return settings
    return settings.model_copy(update={"run": settings.run.model_copy(update={"overrides_dir": Path(overrides_dir)})})


def settings_source(path: str | Path | None) -> Path:
    """The file the settings of ``path`` come from (the packaged default when None)."""
    return Path(path) if path is not None else default_settings_path()


def sha256_file(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


__all__ = ["Settings", "RunSettings", "ReportSettings", "PlanSettings", "load_settings", "with_overrides_dir", "settings_source",
           "sha256_file"]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _table_lines(model, name: str) -> list[str]:
    from pydantic import BaseModel

    lines = [f"[{name}]"]
    nested = []
    for key, f in type(model).model_fields.items():
        v = getattr(model, key)
        if isinstance(v, BaseModel):
            nested.append((v, f"{name}.{key}"))
            continue
        doc = " ".join((f.description or "").split())
        lines.append(f"# {doc}")
        lines.append(f"{key} = {_toml_value(v)}" if v is not None else f"# {key} = ...  (unset)")
    out = lines + [""]
    for v, n in nested:
        out += _table_lines(v, n)
    return out


def default_toml() -> str:
    """The default settings as a commented TOML file (``configs/methods.toml`` is exactly this)."""
    head = ["# Run settings: one table per part of the run.  Every key is optional (a missing key keeps the",
            "# default: the paper's settings); an unknown key or a wrong type is an error naming file and key.",
            "# Used by `margins run` / `margins campaign` (the packaged copy of this file when no --config is given).",
            "# Method III's bound rules are the aircraft's ([bounds] in configs/aircraft/<name>.toml).",
            "# Generated from pipeline/settings.py (python -m pipeline.settings > configs/methods.toml).", ""]
    s = Settings()
    body = []
    for key in type(s).model_fields:
        body += _table_lines(getattr(s, key), key)
    return "\n".join(head + body).rstrip() + "\n"


if __name__ == "__main__":
    print(default_toml(), end="")
