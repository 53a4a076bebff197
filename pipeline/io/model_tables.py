"""The ``[model.<configuration>]`` short-period tables of an aircraft file (docs/aircraft.md), and the
grid rules every Mach x altitude table of the file follows."""
from __future__ import annotations

import numpy as np
from pydantic import model_validator

from ..model.aircraft import NZQ_NAMES, PARAM_NAMES, ModelTable
from .toml import Section

Coeffs = tuple[float, ...]


def check_grid(table, names) -> None:
    """The grid rules of every Mach x altitude table: axes strictly increasing (>= 2 points), every
    table ``names`` of shape (len(mach), len(alt_ft)) with finite entries."""
    for name in ("mach", "alt_ft"):
        ax = np.array(getattr(table, name))
        if len(ax) < 2 or np.any(np.diff(ax) <= 0) or not np.all(np.isfinite(ax)):
            raise ValueError(f"{name} must be strictly increasing with >= 2 points")
    check_shapes(table, names, (len(table.mach), len(table.alt_ft)))


def check_shapes(tables, names, shape: tuple[int, int], prefix: str = "") -> None:
    """Every table ``names`` of ``tables`` (None: absent) of ``shape`` with finite entries; errors name
    ``prefix + name``."""
    for n in names:
        rows = getattr(tables, n)
        if rows is None:
            continue
        if len(rows) != shape[0] or any(len(r) != shape[1] for r in rows):
            got = (len(rows), len(rows[0]) if rows else 0)
            raise ValueError(f"{prefix}{n} has shape {got}, expected (len(mach), len(alt_ft)) = {shape}")
        if not np.all(np.isfinite(np.array(rows))):
            raise ValueError(f"{prefix}{n} has non-finite entries")


class GeneralNzTable(Section):
    """The short period with a general second-order Nz numerator, on its parent table's grid (rows: Mach,
    columns: altitude): ``P_nzcg = K_nz (s^2 + nz_sum s + nz_prod) / (s^2 + a s + b)``, whose zeros may be complex.

    Written by ``margins aircraft from-jsbsim`` (the form fitted to the linearisation beside eqs. 2-4): where an
    airframe's Nz zeros are complex the paper's parameters are a compromise that moves all seven, and a prior
    and bounds built from them would exclude the airframe; Method IV's general form takes these instead."""

    K_q: tuple[Coeffs, ...]
    """Pitch-rate gain, (deg/s)/deg."""
    z_th2: tuple[Coeffs, ...]
    """Pitch-rate numerator zero, 1/s."""
    a: tuple[Coeffs, ...]
    """2 zeta w_n, 1/s."""
    b: tuple[Coeffs, ...]
    """w_n², 1/s² (negative: unstable)."""
    K_nz: tuple[Coeffs, ...]
    """Normal-acceleration gain at the CG (the Nz numerator's leading coefficient), g/deg."""
    nz_sum: tuple[Coeffs, ...]
    """The Nz numerator's s coefficient (minus the sum of its roots), 1/s."""
    nz_prod: tuple[Coeffs, ...]
    """The Nz numerator's constant coefficient (the product of its roots), 1/s²."""


class ShortPeriodTable(Section):
    """The short-period look-up table of one configuration (rows: Mach, columns: altitude)."""

    mach: Coeffs
    """Mach breakpoints, strictly increasing (at least 2)."""
    alt_ft: Coeffs
    """Altitude breakpoints, ft, strictly increasing (at least 2)."""
    K_q: tuple[Coeffs, ...]
    """Pitch-rate gain, (deg/s)/deg."""
    z_th2: tuple[Coeffs, ...]
    """Pitch-rate numerator zero, 1/s."""
    a: tuple[Coeffs, ...]
    """2 zeta w_n, 1/s."""
    b: tuple[Coeffs, ...]
    """w_n², 1/s² (negative: unstable)."""
    K_nz: tuple[Coeffs, ...]
    """Normal-acceleration gain at the CG, g/deg."""
    z_h2: tuple[Coeffs, ...]
    """First Nz numerator zero, 1/s."""
    z_h3: tuple[Coeffs, ...]
    """Second Nz numerator zero, 1/s."""
    general: GeneralNzTable | None = None
    """The general Nz form's tables on the same grid (optional; Method IV's prior where it fits that form)."""

    @model_validator(mode="after")
    def _shapes(self):
        check_grid(self, PARAM_NAMES)
        if self.general is not None:  # on the parent's grid
            check_shapes(self.general, NZQ_NAMES, (len(self.mach), len(self.alt_ft)), "general.")
        return self

    def table(self) -> ModelTable:
        general = None if self.general is None else {
            n: np.array(getattr(self.general, n), dtype=float) for n in NZQ_NAMES}
        return ModelTable(np.array(self.mach), np.array(self.alt_ft),
                          {n: np.array(getattr(self, n), dtype=float) for n in PARAM_NAMES}, general)


class ModelTables(Section):
    """The short-period tables per undercarriage configuration."""

    gear_up: ShortPeriodTable
    """Short-period table with the undercarriage up."""
    gear_down: ShortPeriodTable
    """Short-period table with the undercarriage down."""


__all__ = ["Coeffs", "GeneralNzTable", "ModelTables", "ShortPeriodTable", "check_grid", "check_shapes"]
