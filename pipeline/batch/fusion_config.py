"""The settings table of fusion (:mod:`pipeline.batch.fusion`), in a light module.

:class:`FusionConfig` says which estimates are fused (method, source) and when two
manoeuvres count as the same flight condition (Mach and altitude tolerances, equal
gear).  It is meant for a ``[fusion]`` settings table; like the tables of
:mod:`pipeline.estimate.config` it imports pydantic and the settings base only, so
that the settings (and a campaign that only plans) can be read without numpy.
"""
from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..io.toml import Section


class FusionConfig(Section):
    """How manoeuvres flown at the same flight condition are fused into one estimate with its interval.

    Two manoeuvres are at the same condition when their gear states are equal and their Mach
    and altitude lie within ``mach_tol`` and ``alt_tol_ft`` of the first manoeuvre of the group
    (the rule is in :func:`pipeline.batch.fusion.group`).
    """

    enabled: bool = True
    """False: no fused estimates are made."""
    method: str = Field("IV", min_length=1)
    """The method whose estimates are fused (the ``method`` column, e.g. ``"IV"``); needs intervals."""
    source: Literal["flight", "replay"] = "flight"
    """Fuse the estimates from the logged data (``"flight"``) or from the replay (``"replay"``)."""
    mach_tol: float = Field(0.02, ge=0.0)
    """|ΔMach| to a group's first manoeuvre within which a manoeuvre is at the same condition, –."""
    alt_tol_ft: float = Field(1000.0, ge=0.0)
    """|Δaltitude| to a group's first manoeuvre within which a manoeuvre is at the same condition, ft."""
    min_manoeuvres: int = Field(2, ge=1)
    """Fewest usable manoeuvres a group needs to give a fused estimate."""


__all__ = ["FusionConfig"]
