"""A flight log exported as a flight-test team's file would come, with its ``MAP.toml``: the round trip's far end.

``margins simulate --format csv|mat|mat73|h5|mf4`` writes each flight so (:func:`export_flight`): other channel
names (a path per format: a CSV column, a MATLAB structure's field, an HDF5 dataset, an MDF channel), other units
(P1 in rad, q in rad/s, Nz as the body-axis acceleration in m/s², positive down: its sign reversed, P2 counted the
other way round, altitude in m, the stick in percent of its travel, in MDF the airspeed in kt instead of the Mach
number), a time base of its own (another unit, the data unit's clock: log time 0 at ``origin_s``), each declared
in the map beside it, so that ``margins import`` gives the log back.  :class:`Style` adds what real data have: a
jittered time base (the stamps off their frames, the samples on them) and channels at other rates (band-limited
from the log: :func:`scipy.signal.resample_poly`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.signal import resample_poly

from ..io.atomic import atomic_write
from ..io.channels import CHANNELS
from ..model.atmosphere import isa
from .units import factor
from .writers import Clock, Column, write_csv, write_h5, write_mat, write_mat73, write_mf4

FORMATS = ("csv", "mat", "mat73", "h5", "mf4")  #: the formats written
SUFFIX = {"csv": ".csv", "mat": ".mat", "mat73": ".mat", "h5": ".h5", "mf4": ".mf4"}
TIME_UNIT = {"csv": "ms", "mat": "s", "mat73": "us", "h5": "s", "mf4": "s"}  #: each format's time unit
STICK_FULL_SCALE = 1.5  #: stick units of 100 % of the stick's travel

#: contract column: (group, leaf name, unit, sign); the sign as the file counts against the contract
SPEC: dict[str, tuple[str, str, str, int]] = {
    "stick_pitch": ("fcs", "stick_pct", "percent", 1),
    "p1_deg": ("fcs", "p1_rad", "rad", 1),
    "p2_deg": ("fcs", "p2_deg", "deg", -1),
    "q_dps": ("imu", "q_rads", "rad/s", 1),
    "nz_g": ("imu", "az_mps2", "m/s²", -1),
    "mach": ("adc", "mach", "1", 1),
    "alt_ft": ("adc", "hp_m", "m", 1),
    "gear_down": ("lg", "down", "bool", 1),
}


@dataclass(frozen=True)
class Style:
    """What the exported file does differently from the log, beyond names and units."""

    origin_s: float = 1000.0  #: the data unit's time at the log's first sample, s
    jitter_s: float = 0.0  #: each stamp off its frame by up to this, uniformly (the sample on its frame), s
    rates: dict[str, float] = field(default_factory=dict)  #: contract column -> its own rate, Hz
    seed: int = 0  #: of the jitter


def path_of(fmt: str, ch: str) -> str:
    """The source path of contract column ``ch`` in format ``fmt``."""
    group, leaf, _, _ = SPEC[ch]
    if fmt == "mf4" and ch == "mach":
        leaf = "tas_kt"
    return {"csv": f"{group}_{leaf}".upper(), "mat": f"ft.{group}.{leaf}", "mat73": f"ft.{group}.{leaf}",
            "h5": f"/{group}/{leaf}", "mf4": f"{group.upper()}.{leaf.upper()}"}[fmt]


def time_path(fmt: str) -> str:
    """The time base's source path (MDF: a channel of the log-rate group, whose master is the time base)."""
    return {"csv": "TIME_MS", "mat": "ft.t", "mat73": "ft.t_us", "h5": "/time", "mf4": path_of("mf4", "p1_deg")}[fmt]


def unit_of(fmt: str, ch: str) -> str:
    return "kt" if fmt == "mf4" and ch == "mach" else SPEC[ch][2]


def at_rate(x: np.ndarray, fs: float, rate: float, *, flag: bool) -> np.ndarray:
    """``x`` (at ``fs``) at ``rate``, samples at ``k / rate``: band-limited (a flag: its last sample)."""
    n = int(np.floor((len(x) - 1) * rate / fs + 1e-9)) + 1
    if rate == fs:
        return x
    if flag:
        return x[np.floor(np.arange(n) * fs / rate + 1e-9).astype(np.int64)]
    r = Fraction(rate / fs).limit_denominator(1000)
    return resample_poly(x, r.numerator, r.denominator, padtype="line")[:n]


def _clock(fmt: str, ch: str | None, n: int, rate: float, style: Style, rng) -> Clock:
    tu = factor(TIME_UNIT[fmt])
    t = style.origin_s + np.arange(n) / rate
    if style.jitter_s:
        t = t + rng.uniform(-style.jitter_s, style.jitter_s, n)
    path = time_path(fmt) if ch is None else (path_of(fmt, ch) + "_t")
    return Clock(path, t / tu, rate)


def _source_values(fmt: str, ch: str, y: np.ndarray, alt_ft: np.ndarray) -> np.ndarray:
    """The contract values ``y`` in the file's unit and sign (an airspeed from the Mach number by the ISA)."""
    if ch == "gear_down":
        return y.astype(bool)
    unit, sign = unit_of(fmt, ch), SPEC[ch][3]
    if unit == "kt":
        y = y * np.array([isa(h)[1] for h in alt_ft.tolist()])  # m/s
    return sign * y / factor(unit, STICK_FULL_SCALE if unit == "percent" else None)


def columns(df: pd.DataFrame, fmt: str, fs: float, style: Style) -> tuple[Clock, list[Column]]:
    """The base clock and every channel of ``df`` as the file of ``fmt`` holds it."""
    rng = np.random.default_rng(style.seed)
    base = _clock(fmt, None, len(df), fs, style, rng)
    cols = []
    for ch in CHANNELS[1:]:
        rate = style.rates.get(ch, fs)
        flag = ch == "gear_down"
        y = at_rate(df[ch].to_numpy(), fs, rate, flag=flag)
        alt = at_rate(df["alt_ft"].to_numpy(), fs, rate, flag=False)
        clock = base if rate == fs else _clock(fmt, ch, len(y), rate, style, rng)
        cols.append(Column(path_of(fmt, ch), unit_of(fmt, ch), _source_values(fmt, ch, y, alt), clock))
    return base, cols


def map_text(fmt: str, cols: list[Column], base: Clock, *, flight: int, aircraft: str, fs: float,
             data_name: str) -> str:
    """The ``MAP.toml`` of the exported file (the map ``margins import`` reads it by)."""
    q = json.dumps
    lines = [f"# flight {flight} as a {fmt} file: margins import {data_name} --map {data_name.rsplit('.', 1)[0]}"
             ".map.toml --out DIR (docs/import.md)", "", "[metadata]", f"flight = {flight}",
             f"aircraft = {q(aircraft)}", f"sample_rate_hz = {fs!r}", "", "[time]",
             f"from = {q(time_path(fmt))}", f"unit = {q(TIME_UNIT[fmt])}"]
    for ch, c in zip(CHANNELS[1:], cols):
        lines += ["", f"[channels.{ch}]", f"from = {q(c.path)}", f"unit = {q(c.unit)}"]
        if c.unit == "percent":
            lines.append(f"full_scale = {STICK_FULL_SCALE!r}")
        if SPEC[ch][3] < 0:
            lines.append("sign = -1")
        if c.clock is not base and fmt not in ("csv", "mf4"):  # CSV: empty cells; MDF: its groups
            lines.append(f"time = {q(c.clock.path)}")
    return "\n".join(lines) + "\n"


def file_bytes(fmt: str, cols: list[Column], base: Clock) -> bytes:
    """The exported file's bytes."""
    if fmt == "csv":
        return write_csv(cols, time_path(fmt))
    if fmt == "mat":
        return write_mat(cols, time_path(fmt), base)
    if fmt == "mat73":
        return write_mat73(cols, time_path(fmt), base)
    if fmt == "h5":
        return write_h5(cols, time_path(fmt), base, {c.path: c.unit for c in cols} | {time_path(fmt): "s"})
    return write_mf4(cols)


def export_flight(df: pd.DataFrame, out_dir, fmt: str, *, flight: int, aircraft: str, fs: float,
                  style: Style | None = None) -> tuple[Path, Path]:
    """Write the log ``df`` as ``out_dir/flight_<NNN>.<suffix>`` in ``fmt`` and its ``flight_<NNN>.map.toml``.

    Parameters
    ----------
    df : DataFrame
        A contract flight log's columns (``time_s = k / fs``).
    out_dir : path-like
        Where both files are written (each atomically).
    fmt : str
        One of :data:`FORMATS`.
    flight, aircraft, fs
        The log's flight number, aircraft name and rate (Hz), in the map's ``[metadata]``.
    style : Style, optional
        Jitter and other rates (default: none).

    Returns
    -------
    (Path, Path)
        The file and its map.
    """
    style = style or Style()
    base, cols = columns(df, fmt, fs, style)
    out = Path(out_dir)
    data = out / f"flight_{flight:03d}{SUFFIX[fmt]}"
    mp = out / f"flight_{flight:03d}.map.toml"
    atomic_write(data, file_bytes(fmt, cols, base))
    atomic_write(mp, map_text(fmt, cols, base, flight=flight, aircraft=aircraft, fs=fs,
                              data_name=data.name).encode("utf-8"))
    return data, mp


__all__ = ["FORMATS", "SUFFIX", "TIME_UNIT", "STICK_FULL_SCALE", "SPEC", "Style", "path_of", "time_path",
           "unit_of", "at_rate", "columns", "map_text", "file_bytes", "export_flight"]
