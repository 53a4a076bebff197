"""``MAP.toml``: how a source file's channels become the flight-log contract's columns (docs/import.md).

Read by the product's one TOML validator (:func:`pipeline.io.toml.validate_model`): strict types, unknown keys
refused with the file and key named (and a "did you mean"), then the rules no single key can check (a unit that
fits its channel, ``full_scale`` with ``percent``, ``value`` for ``gear_down`` only) with the same kind of message.
A map that cannot be used is an :class:`ImportMapError`, a configuration error (exit 2).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import Field

from ..errors import ConfigError
from ..io.channels import CHANNELS
from ..io.plausibility import GAP_FACTOR
from ..io.toml import Section, read_toml, validate_model
from .units import unit_problem


class ImportMapError(ConfigError):
    """A ``MAP.toml`` that cannot be used; the message names the file and the key."""


class TimeTable(Section):
    """``[time]``: the source's time base."""

    from_: str = Field(alias="from", min_length=1)
    """The time base's source path (a CSV column, a MATLAB variable, an HDF5 dataset, an MDF channel)."""
    unit: Literal["s", "ms", "us", "µs"]
    """The time base's unit (also of every channel's own ``time``, and of an MDF file's masters)."""
    jitter: float = Field(0.25, gt=0.0, le=0.5)
    """Jitter absorbed, in frames of a channel's own rate: every stamp within this of its channel's uniform frame
    is taken as on it (and the sample as taken on the frame); a stamp further off is an error."""
    gap: float = Field(GAP_FACTOR, ge=1.0)
    """A hole in a channel longer than this many frames (of the log's rate, or of the channel's own when it is
    slower) is a gap: the log's samples inside it are NaN; a shorter one in a faster channel is bridged."""


class ChannelTable(Section):
    """``[channels.<contract column>]``: one contract column, from one source channel."""

    from_: str | None = Field(None, alias="from", min_length=1)
    """The source path of the channel."""
    unit: str | None = None
    """Its unit in the source (the unit table of docs/import.md)."""
    time: str | None = Field(None, min_length=1)
    """Its own time base's source path, when it is not ``[time] from`` (a channel at another rate); in
    ``[time] unit``.  An MDF channel always has its own (its channel group's master)."""
    sign: Literal[1, -1] = 1
    """-1: the source counts the other way round (after the unit conversion)."""
    scale: float = 1.0
    """A factor after the unit conversion (and the sign)."""
    offset: float = 0.0
    """Added last, in the contract's unit."""
    full_scale: float | None = Field(None, gt=0.0)
    """With unit ``percent``: the stick deflection of 100 %, in the aircraft's stick units."""
    value: bool | None = None
    """``gear_down`` only, instead of ``from``: the undercarriage's position throughout the flight."""
    check: bool = True
    """The door's check that the values fit the channel's physical range (docs/import.md); false: not checked."""


class ChannelsTable(Section):
    """``[channels]``: every contract column but ``time_s``."""

    stick_pitch: ChannelTable
    p1_deg: ChannelTable
    p2_deg: ChannelTable
    q_dps: ChannelTable
    nz_g: ChannelTable
    mach: ChannelTable
    alt_ft: ChannelTable
    gear_down: ChannelTable


class MetadataTable(Section):
    """``[metadata]``: the log's schema metadata (the command line's ``--flight`` and ``--aircraft`` win)."""

    flight: int | None = Field(None, ge=0, le=999)
    aircraft: str | None = Field(None, min_length=1)
    sample_rate_hz: float | None = Field(None, gt=0.0)
    """The log's rate (default: the aircraft's FCS rate, which the contract requires within 1 %)."""


class CsvTable(Section):
    """``[csv]``: how a CSV source is laid out."""

    delimiter: str = Field(",", min_length=1, max_length=1)
    skip_rows: int = Field(0, ge=0)
    """Lines before the line of column names."""
    units_row: bool = False
    """A line of units follows the column names: each declared unit is checked against it when it is one of the
    unit table's."""


class ImportMap(Section):
    """A whole ``MAP.toml``."""

    time: TimeTable
    channels: ChannelsTable
    metadata: MetadataTable = MetadataTable()
    csv: CsvTable = CsvTable()

    def channel(self, name: str) -> ChannelTable:
        """The table of the contract column ``name``."""
        return getattr(self.channels, name)


def _rule(ch: str, c: ChannelTable) -> tuple[str, str] | None:
    """``(key, what is wrong)`` of the rules across one channel's keys; None when it keeps them."""
    if c.value is not None:
        if ch != "gear_down":
            return "value", "a constant 'value' stands for gear_down only; map this channel with 'from'"
        extra = [k for k in ("from", "unit", "time") if getattr(c, "from_" if k == "from" else k) is not None]
        return ("value", f"'value' stands instead of {', '.join(repr(k) for k in extra)}") if extra else None
    if c.from_ is None:
        return "from", "missing key 'from' (the source path of the channel)" + (
            " or 'value'" if ch == "gear_down" else "")
    if c.unit is None:
        return "unit", "missing key 'unit' (the channel's unit in the source)"
    why = unit_problem(ch, c.unit, c.full_scale)
    if why:
        return "unit", why
    if c.scale == 0.0 or not math.isfinite(c.scale):
        return "scale", f"'scale' must be a finite number other than 0, got {c.scale!r}"
    if ch == "gear_down" and (c.sign, c.scale, c.offset) != (1, 1.0, 0.0):
        return "sign", "gear_down is a flag: no 'sign', 'scale' or 'offset'"
    return None


def check_map(m: ImportMap, path: Path) -> ImportMap:
    """``m`` when every channel keeps the rules across its keys (:func:`_rule`); else an :class:`ImportMapError`."""
    for ch in CHANNELS[1:]:
        bad = _rule(ch, m.channel(ch))
        if bad:
            key = f"channels.{ch}.{bad[0]}"
            raise ImportMapError(f"{path}: [channels.{ch}] {bad[1]}", file=path, key=key)
    return m


def load_map(path) -> ImportMap:
    """Read and check ``MAP.toml``.

    Parameters
    ----------
    path : str or path-like
        The map file.

    Returns
    -------
    ImportMap
        The validated map.

    Raises
    ------
    ImportMapError
        A missing, unreadable or invalid map: the file and the key named.
    """
    p = Path(path)
    raw = read_toml(p, ImportMapError, "import map (MAP.toml)")
    return check_map(validate_model(raw, ImportMap, path=p, error=ImportMapError), p)


__all__ = ["ImportMapError", "ImportMap", "TimeTable", "ChannelTable", "ChannelsTable", "MetadataTable", "CsvTable",
           "check_map", "load_map"]
