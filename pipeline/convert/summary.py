"""The import's summary: one record per channel (rate, unit conversion, method, gaps, range), printed and kept.

``flight_<NNN>.import.json`` beside the log holds it with the SHA-256 of the source file, of the map and of the
log written, so that the log can be traced to the file it was made from (the evidence pack records this file's
own SHA-256).  Its keys are in a fixed order and its floats rounded, so the same import gives the same bytes.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from .timebase import Placed
from .units import BASE, UNITS, describe, is_speed

SCHEMA = "margins-import/1"  #: the summary's ``schema``


@dataclass
class ChannelRecord:
    """How one contract column was made."""

    channel: str
    source: str | None  #: the source path (None: a constant ``value``)
    unit: str | None
    time: str | None  #: its time base's source path
    sign: int
    scale: float
    offset: float
    full_scale: float | None
    placed: Placed | None
    values: np.ndarray

    def unit_out(self) -> str:
        """The contract unit of the column."""
        if self.unit is None:
            return "bool"
        return "Mach" if is_speed(self.unit) else BASE[UNITS[self.unit].quantity]

    def as_dict(self) -> dict:
        """The JSON record."""
        y = self.values.astype(float)
        fin = y[np.isfinite(y)]
        p = self.placed
        return {"from": self.source, "unit": self.unit, "conversion": describe(self.unit, self.full_scale)
                if self.unit else "constant", "full_scale": self.full_scale, "sign": self.sign,
                "scale": self.scale, "offset": self.offset, "time": self.time,
                "rate_hz": None if p is None else _r(p.rate_hz), "method": "constant" if p is None else p.method,
                "jitter_frames": None if p is None else _r(p.jitter_frames, 4),
                "gaps": [] if p is None else [[_r(a, 6), _r(b, 6)] for a, b in p.gaps],
                "bridged": 0 if p is None else p.bridged, "nan_samples": int(np.count_nonzero(~np.isfinite(y))),
                "range": [_r(float(fin.min())), _r(float(fin.max()))] if fin.size else None,
                "unit_out": self.unit_out()}

    def line(self) -> str:
        """One line of the printed summary."""
        d = self.as_dict()
        if self.placed is None:
            return f"  {self.channel:<12} = {bool(self.values[0])} throughout (constant)"
        conv = d["conversion"] + (", sign -1" if self.sign < 0 else "") + (
            f", x {self.scale:g}" if self.scale != 1.0 else "") + (f", {self.offset:+g}" if self.offset else "")
        rng = "no samples" if d["range"] is None else f"{d['range'][0]:.6g} .. {d['range'][1]:.6g} {d['unit_out']}"
        gaps = len(d["gaps"])
        return (f"  {self.channel:<12} <- '{self.source}' [{conv}]: {d['rate_hz']:g} Hz, {d['method']}, jitter "
                f"{d['jitter_frames']:.2f} frame, {gaps} gap{'s' if gaps != 1 else ''}, {d['nan_samples']} NaN, "
                f"range {rng}")


def _r(x: float, digits: int = 10) -> float:
    return float(f"{x:.{digits}g}")


def summary(*, fmt: str, source: dict, map_file: dict, log: dict, meta: dict, time: dict, tolerances: dict,
            channels: list[ChannelRecord], warnings: list[str], software: str) -> dict:
    """The whole summary (what ``flight_<NNN>.import.json`` holds), keys in a fixed order."""
    return {"schema": SCHEMA, "software": software, "format": fmt, "source": source, "map": map_file, "log": log,
            **meta, "time": time, "tolerances": tolerances,
            "channels": {c.channel: c.as_dict() for c in channels}, "warnings": list(warnings)}


def json_bytes(record: dict) -> bytes:
    """The summary as UTF-8 JSON (indented, keys in their order, a newline at the end)."""
    return (json.dumps(record, indent=1, ensure_ascii=False) + "\n").encode("utf-8")


def text(record: dict, channels: list[ChannelRecord]) -> list[str]:
    """The printed summary: the time base, then a line per channel."""
    t = record["time"]
    head = (f"{record['source']['file']} ({record['format']}) -> flight {record['flight']}, aircraft "
            f"{record['aircraft']}: {t['samples']} samples at {record['sample_rate_hz']:g} Hz, "
            f"{t['duration_s']:.3f} s; log time 0 = source time {t['origin_s']:.6f} s ('{t['from']}', {t['unit']})")
    return [head] + [c.line() for c in channels]


__all__ = ["SCHEMA", "ChannelRecord", "summary", "json_bytes", "text"]
