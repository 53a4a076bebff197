"""Aircraft definition files ``<aircraft_dir>/<name>.toml``: their schema and :func:`load_aircraft`.

The contract is DESIGN.md §5 (``docs/aircraft.md`` in the project's words).
The file is validated by the one validator of the product
(:func:`pipeline.io.toml.validate_model`): a missing key, a misspelt key (with a
"did you mean" hint), a wrong type or an inconsistent table is an
:class:`~pipeline.errors.AircraftConfigError` naming the file and the key.
Unknown keys anywhere (``[aircraft]`` included: ``title`` and ``notes``) are errors.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..errors import AircraftConfigError
from ..model.aircraft import (SCHEDULE_PATHS, Aircraft, Bounds, Controller, Envelope, GainSchedule,
                              TransferFunction)
from .model_tables import Coeffs, ModelTables, check_grid
from .toml import Section, read_toml, validate_model


def _finite(v: tuple[float, ...]) -> tuple[float, ...]:
    if not v:
        raise ValueError("must be a non-empty list of numbers")
    if not all(math.isfinite(c) for c in v):
        raise ValueError(f"must hold finite numbers, got {list(v)}")
    return v


class TransferFunctionTable(Section):
    """A transfer function: coefficients in descending powers of s (or z at the FCS rate)."""

    num: Coeffs
    """Numerator coefficients."""
    den: Coeffs
    """Denominator coefficients (leading one non-zero)."""
    domain: Literal["s", "z"] | None = None
    """``"s"`` (continuous) or ``"z"`` (discrete at the FCS rate)."""

    _coeffs = field_validator("num", "den")(_finite)

    @model_validator(mode="after")
    def _proper(self):
        if self.den[0] == 0:
            raise ValueError("den: leading coefficient is zero")
        if len(self.num) > len(self.den):
            raise ValueError("improper (num longer than den)")
        return self

    def tf(self, default_domain: str | None) -> TransferFunction:
        return TransferFunction(self.num, self.den, self.domain or default_domain)


class FeedbackPaths(Section):
    """The controller of one undercarriage configuration (negative feedback, DESIGN.md §2)."""

    q: TransferFunctionTable
    """Pitch-rate path, deg of P2 per deg/s; ``domain`` required."""
    nz: TransferFunctionTable
    """Normal-acceleration path, deg of P2 per g; ``domain`` required."""

    @model_validator(mode="after")
    def _domains(self):
        for n in ("q", "nz"):
            if getattr(self, n).domain is None:
                raise ValueError(f"{n}.domain must be \"s\" or \"z\"")
        return self


class ControllerTables(Section):
    """The controller per undercarriage configuration."""

    gear_up: FeedbackPaths
    """Controller with the undercarriage up."""
    gear_down: FeedbackPaths
    """Controller with the undercarriage down."""


class GainScheduleTable(Section):
    """The gain schedule of one configuration: factors on the feedback paths over Mach x altitude."""

    mach: Coeffs
    """Mach breakpoints, strictly increasing (at least 2)."""
    alt_ft: Coeffs
    """Altitude breakpoints, ft, strictly increasing (at least 2)."""
    q: tuple[Coeffs, ...] | None = None
    """Factor on the pitch-rate path C_q (rows: Mach, columns: altitude), > 0; absent: 1 everywhere."""
    nz: tuple[Coeffs, ...] | None = None
    """Factor on the normal-acceleration path C_nz, > 0; absent: 1 everywhere."""

    @model_validator(mode="after")
    def _shapes(self):
        if self.q is None and self.nz is None:
            raise ValueError("a schedule needs at least one of the gain tables q, nz")
        check_grid(self, SCHEDULE_PATHS)
        for n in SCHEDULE_PATHS:
            rows = getattr(self, n)
            if rows is not None and not np.all(np.array(rows) > 0):
                raise ValueError(f"{n} must hold factors > 0 (a factor <= 0 cuts or reverses the feedback)")
        return self

    def schedule(self) -> GainSchedule:
        ones = np.ones((len(self.mach), len(self.alt_ft)))
        vals = {n: ones.copy() if getattr(self, n) is None else np.array(getattr(self, n), dtype=float)
                for n in SCHEDULE_PATHS}
        return GainSchedule(np.array(self.mach), np.array(self.alt_ft), vals)


class GainSchedules(Section):
    """The gain schedule per undercarriage configuration (a configuration without one flies a fixed law)."""

    gear_up: GainScheduleTable | None = None
    """Schedule with the undercarriage up."""
    gear_down: GainScheduleTable | None = None
    """Schedule with the undercarriage down."""


Range = tuple[float, float]


class EnvelopeTable(Section):
    """The declared flight envelope of one configuration: a Mach x altitude box, optionally cut by q-bar."""

    mach: Range
    """[min, max] Mach."""
    alt_ft: Range
    """[min, max] pressure altitude, ft."""
    qbar_kpa: Range | None = None
    """[min, max] dynamic pressure (ISA, 0.5 rho V²), kPa; absent: no limit."""

    @model_validator(mode="after")
    def _ranges(self):
        for n in ("mach", "alt_ft", "qbar_kpa"):
            r = getattr(self, n)
            if r is not None and not (all(math.isfinite(v) for v in r) and r[0] < r[1]):
                raise ValueError(f"{n} must be [min, max] with min < max, got {list(r)}")
        return self

    def envelope(self) -> Envelope:
        return Envelope(self.mach, self.alt_ft, self.qbar_kpa)


class Envelopes(Section):
    """The declared flight envelope per undercarriage configuration."""

    gear_up: EnvelopeTable | None = None
    """Envelope with the undercarriage up."""
    gear_down: EnvelopeTable | None = None
    """Envelope with the undercarriage down."""


class FcsTable(Section):
    """The flight-control computer."""

    sample_rate_hz: float = Field(gt=0, le=10000.0)
    """FCS rate, Hz (at most 10 kHz)."""
    delay_s: float = Field(ge=0, lt=1.0)
    """Computation delay between P2 and the actuator, s (0.008 on the paper's aircraft; under 1 s: a delay of
    seconds is no flight-control computer's, and the exact loop would need one state per frame of it)."""


class SensorTable(Section):
    """The sensors."""

    nz_offset_m: float
    """Accelerometer distance ahead of the CG (x_s of eq. 4), m."""


class BoundsTable(Section):
    """Method III's bound rules (DESIGN.md §3); the paper's by default."""

    lower_factor: float = Bounds.lower_factor
    """Lower bound = lower_factor · x0 (sign-aware) for K_q, z_th2, a, K_nz, z_h2, z_h3."""
    upper_factor: float = Bounds.upper_factor
    """Upper bound = upper_factor · x0 (sign-aware)."""
    b_scale: float = Bounds.b_scale
    """b bounds are b_scale · b0 + b_lower_offset … b_scale · b0 + b_upper_offset."""
    b_lower_offset: float = Bounds.b_lower_offset
    """Paper: b0/3 − 3."""
    b_upper_offset: float = Bounds.b_upper_offset
    """Paper: b0/3 + 17."""

    @model_validator(mode="after")
    def _a_box(self):
        # an inverted or empty box used to make every Method III/IV fit an internal error, counted nowhere
        if not 0.0 < self.lower_factor < self.upper_factor:
            raise ValueError(f"lower_factor ({self.lower_factor:g}) must be > 0 and below upper_factor "
                             f"({self.upper_factor:g}): the bounds are lower_factor·x0 … upper_factor·x0")
        if not self.b_scale > 0.0:
            raise ValueError(f"b_scale ({self.b_scale:g}) must be > 0")
        if not self.b_lower_offset < self.b_upper_offset:
            raise ValueError(f"b_lower_offset ({self.b_lower_offset:g}) must be below b_upper_offset "
                             f"({self.b_upper_offset:g})")
        return self


class LimitsTable(Section):
    """The ``[limits]`` table (optional): limits of the aircraft a planned test input must respect."""

    dnz_max_g: float | None = Field(None, gt=0.0, le=10.0)
    """Largest normal load-factor increment from trim, g, that a planned 3-2-1-1 may reach (``margins plan`` caps
    the recommended amplitude by it); absent: the settings' ``[plan] dnz_max_g``."""


class AircraftInfo(Section):
    """The ``[aircraft]`` table: what the file describes, in words."""

    title: str = ""
    """A title for reports, e.g. "LCA-like tailless delta (synthetic)"."""
    notes: str = ""
    """Free text: provenance of the tables, revision, remarks."""


class JSBSimTable(Section):
    """Where an aircraft file built by ``margins aircraft from-jsbsim`` came from, and how well the paper's
    short-period form holds the model (optional; informative: nothing reads it to compute margins)."""

    model: str
    """The JSBSim model (a name in the jsbsim package's aircraft, or a model directory)."""
    cg_shift_in: float = 0.0
    """The CG shift (inches aft) the tables were linearised at."""
    fit_residual_gear_up: list[list[float]] | None = None
    """rms relative error of the fitted eqs. 2-4 over 0.5-40 rad/s per grid point (rows: mach, columns: alt_ft)."""
    fit_residual_gear_down: list[list[float]] | None = None
    """The same, undercarriage down."""
    complex_nz_zeros_gear_up: list[list[bool]] | None = None
    """Per grid point: the model's Nz/elevon zeros are complex (the paper's form cannot hold them)."""
    complex_nz_zeros_gear_down: list[list[bool]] | None = None
    """The same, undercarriage down."""
    general_fit_residual_gear_up: list[list[float]] | None = None
    """rms relative error of the general Nz form (``[model.gear_up.general]``) fitted over the same band."""
    general_fit_residual_gear_down: list[list[float]] | None = None
    """The same, undercarriage down."""


class AircraftFile(Section):
    """An aircraft TOML file (DESIGN.md §5); unknown keys anywhere are errors, with a hint."""

    aircraft: AircraftInfo = AircraftInfo()
    """What the file describes."""
    fcs: FcsTable
    """Flight-control computer."""
    sensor: SensorTable
    """Sensors."""
    actuator: TransferFunctionTable
    """Elevon actuator, deg/deg, continuous (from rig tests)."""
    controller: ControllerTables
    """Feedback paths per configuration."""
    stick_filter: TransferFunctionTable
    """Stick -> P1, deg per stick unit (for simulation and replay)."""
    model: ModelTables
    """Short-period look-up tables per configuration."""
    bounds: BoundsTable = BoundsTable()
    """Method III's bound rules."""
    channels: dict[str, str] = {}
    """Raw log channel name -> contract name."""
    schedule: GainSchedules = GainSchedules()
    """Gain schedule of the control law per configuration (optional)."""
    envelope: Envelopes = Envelopes()
    """Declared flight envelope per configuration (optional)."""
    jsbsim: JSBSimTable | None = None
    """Provenance of an aircraft built from a JSBSim model (optional, informative)."""
    limits: LimitsTable = LimitsTable()
    """Limits a planned test input must respect (optional)."""

    @model_validator(mode="after")
    def _actuator(self):
        if (self.actuator.domain or "s") != "s":
            raise ValueError("actuator must be continuous (domain \"s\")")
        return self


#: An aircraft name: a file name in the aircraft directory, without ``.toml`` (no path, no separator).
AIRCRAFT_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def aircraft_path(name_or_path: str | Path, aircraft_dir: str | Path | None = None, *,
                  name_only: bool = False) -> Path:
    """``<aircraft_dir>/<name>.toml`` for a name (default directory: the packaged aircraft), or the path itself.

    ``name_only``: ``name_or_path`` is a name (a log's metadata), never a path of its own: it must
    match :data:`AIRCRAFT_NAME` and not be only dots, so that the file is always in ``aircraft_dir``.

    Raises
    ------
    ValueError
        With ``name_only``, for a name that is not a plain name (``../x``, an absolute path, a
        ``/`` or ``\\``, a character outside ``[A-Za-z0-9_.-]``); the message says why.
    """
    p = Path(name_or_path)
    if name_only:
        name = str(name_or_path)
        if not AIRCRAFT_NAME.fullmatch(name) or not name.strip("."):
            bad = sorted({c for c in name if not AIRCRAFT_NAME.fullmatch(c)})
            why = (f"it holds {', '.join(repr(c) for c in bad)}" if bad else "it is only dots")
            raise ValueError(f"not an aircraft name ({why}); the name of the aircraft file <aircraft-dir>/<name>.toml "
                             "is letters, digits, '_', '.' and '-' only, without a directory and without '.toml'")
    elif p.suffix == ".toml":
        return p
    if aircraft_dir is None:
        from ..resources import default_aircraft_dir

        aircraft_dir = default_aircraft_dir()
    return Path(aircraft_dir) / f"{name_or_path}.toml"


def _envelopes_in_tables(f: AircraftFile, path: Path) -> None:
    """A declared envelope must lie inside its configuration's short-period table (no clamped corner)."""
    for cfg in ("gear_up", "gear_down"):
        env, t = getattr(f.envelope, cfg), getattr(f.model, cfg)
        for n in ("mach", "alt_ft"):
            if env is None:
                continue
            (lo, hi), ax = getattr(env, n), getattr(t, n)
            if lo < ax[0] or hi > ax[-1]:
                key = f"envelope.{cfg}.{n}"
                raise AircraftConfigError(f"{path}: '{key}': {[lo, hi]} leaves the model table "
                                          f"(model.{cfg}.{n} spans {ax[0]:g} .. {ax[-1]:g})", file=path, key=key)


def load_aircraft(name_or_path: str | Path, aircraft_dir: str | Path | None = None) -> Aircraft:
    """Read and validate an aircraft TOML.

    Parameters
    ----------
    name_or_path
        A name (``"lca-like"``, looked up as ``<aircraft_dir>/<name>.toml``) or a path.
    aircraft_dir
        Directory of aircraft definitions (default: the packaged aircraft).

    Raises
    ------
    AircraftConfigError
        With the file and the offending key in the message.
    """
    p = aircraft_path(name_or_path, aircraft_dir)
    raw = read_toml(p, AircraftConfigError, "aircraft definition")
    f: AircraftFile = validate_model(raw, AircraftFile, path=p, error=AircraftConfigError)
    _envelopes_in_tables(f, p)
    controllers = {c: Controller(q=getattr(f.controller, c).q.tf(None), nz=getattr(f.controller, c).nz.tf(None))
                   for c in ("gear_up", "gear_down")}
    return Aircraft(
        name=p.stem, path=p, sample_rate_hz=f.fcs.sample_rate_hz, delay_s=f.fcs.delay_s,
        nz_offset_m=f.sensor.nz_offset_m, actuator=f.actuator.tf("s"), controllers=controllers,
        stick_filter=f.stick_filter.tf("s"), models={c: getattr(f.model, c).table() for c in ("gear_up", "gear_down")},
        bounds=Bounds(**f.bounds.model_dump()), channel_map=dict(f.channels), raw=raw,
        schedules={c: t.schedule() for c in ("gear_up", "gear_down") if (t := getattr(f.schedule, c)) is not None},
        envelopes={c: t.envelope() for c in ("gear_up", "gear_down") if (t := getattr(f.envelope, c)) is not None},
        dnz_max_g=f.limits.dnz_max_g)


__all__ = ["AIRCRAFT_NAME", "AircraftFile", "load_aircraft", "aircraft_path"]
