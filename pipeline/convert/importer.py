"""``margins import``: one source file (CSV, MATLAB, HDF5, MDF) and its map into a contract flight log.

:func:`import_flight` reads the map (:mod:`.mapfile`), opens the source (:mod:`.sources`), reads every mapped
channel and its time base (each checked: finite, strictly increasing), converts its unit (:mod:`.units`), puts it
on the log's grid (:mod:`.timebase`), applies sign, scale and offset, checks that the values fit the channel
(:mod:`.checks`), checks the whole log against the contract (:func:`pipeline.io.flightlog.checked_flight`), and
only then writes ``DIR/flight_<NNN>.parquet`` and ``DIR/flight_<NNN>.import.json`` together
(:func:`pipeline.io.atomic.atomic_write_many`): a failure anywhere writes nothing.
"""
from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from ..errors import FlightLogError, UsageError
from ..io.aircraft_file import aircraft_path, load_aircraft
from ..io.atomic import atomic_write_many
from ..io.channels import CHANNELS
from ..io.flightlog import RATE_TOL, checked_flight
from ..io.flightlog_write import flight_table
from ..resources import default_aircraft_dir
from ..version import __version__
from .checks import check_range
from .mapfile import ImportMap, ImportMapError, load_map
from .sources import Source, open_source
from .summary import ChannelRecord, json_bytes, summary, text
from .timebase import LOWPASS, STOPBAND_DB, Grid, check_time, make_grid, place
from .units import UNITS, factor, is_speed, mach_from_speed

LOOP = ("stick_pitch", "p1_deg", "p2_deg", "q_dps", "nz_g")  #: channels whose band the methods use


@dataclass
class Imported:
    """What an import wrote: the log, its summary (the record and its printed lines) and the warnings."""

    log: Path
    summary_path: Path
    record: dict
    lines: list[str]
    warnings: list[str] = field(default_factory=list)


@dataclass
class _Raw:
    """One mapped channel as read: its values in the base unit, its stamps (s)."""

    channel: str
    path: str | None
    time_name: str
    t: np.ndarray | None
    x: np.ndarray | None


def sha256_of(path: Path) -> tuple[str, int]:
    """SHA-256 and size of the file ``path`` (streamed)."""
    h, n = hashlib.sha256(), 0
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
            n += len(block)
    return h.hexdigest(), n


def _stamps(source: Source, name: str, tu: float, mapped: str, cache: dict, own=None) -> np.ndarray:
    """The stamps (s) of the time base ``name`` (or ``own``, a channel's own time), checked once each."""
    if name not in cache:
        raw = own if own is not None else source.get(name, mapped=mapped)
        t = np.asarray(raw.time if raw.time is not None else raw.values, dtype=np.float64) * tu
        check_time(t, f"{source.path}: time base '{name}'")
        cache[name] = t
    return cache[name]


def _values(source: Source, ch: str, path: str, unit: str, full_scale, s) -> np.ndarray:
    """The channel's values as floats in its quantity's base unit (a flag: 0 / 1, NaN: none)."""
    stated = s.unit.strip() if s.unit else None
    if stated in UNITS and UNITS[stated].name != UNITS[unit].name:
        raise FlightLogError(f"{source.path}: '{path}' is declared {unit} ([channels.{ch}] unit), but the file "
                             f"states its unit is {stated}", file=source.path, channel=path)
    x = s.values.astype(np.float64)
    if ch == "gear_down":
        bad = np.flatnonzero(np.isfinite(x) & (x != 0.0) & (x != 1.0))
        if bad.size:
            raise FlightLogError(f"{source.path}: '{path}' (gear_down) holds {x[bad[0]]:g} (sample {bad[0]}): a "
                                 "flag is 0 or 1, true or false", file=source.path, channel=path)
        return x
    return x * factor(unit, full_scale)


def read_channels(source: Source, m: ImportMap) -> tuple[np.ndarray, list[_Raw]]:
    """The time base's stamps (s) and every mapped channel as read (:class:`_Raw`), each against its time."""
    tu = factor(m.time.unit)
    cache: dict[str, np.ndarray] = {}
    base = _stamps(source, m.time.from_, tu, "[time] from", cache)
    out = []
    for ch in CHANNELS[1:]:
        c = m.channel(ch)
        if c.value is not None:
            out.append(_Raw(ch, None, m.time.from_, None, None))
            continue
        s = source.get(c.from_, mapped=f"[channels.{ch}] from")
        if c.time is not None:
            tname, t = c.time, _stamps(source, c.time, tu, f"[channels.{ch}] time", cache)
        elif s.time is not None:  # an MDF channel: its group's master
            tname, t = f"master of '{c.from_}'", _stamps(source, f"master of '{c.from_}'", tu, "", cache, own=s)
        else:
            tname, t = m.time.from_, base
        x = _values(source, ch, c.from_, c.unit, c.full_scale, s)
        if len(x) != len(t):
            raise FlightLogError(f"{source.path}: '{c.from_}' ({ch}) has {len(x)} samples, its time base "
                                 f"'{tname}' {len(t)}", file=source.path, channel=c.from_)
        out.append(_Raw(ch, c.from_, tname, t, x))
    return base, out


def _finish(recs: dict[str, ChannelRecord], m: ImportMap, grid: Grid, where: str) -> None:
    """Sign, scale and offset in place (a Mach number from an airspeed first, at the logged altitude), then the
    range checks."""
    order = [ch for ch in recs if ch != "mach"] + ["mach"]  # the altitude before an airspeed's Mach number
    for ch in order:
        r, c = recs[ch], m.channel(ch)
        if ch == "gear_down":
            continue
        if is_speed(c.unit):
            r.values = mach_from_speed(r.values, recs["alt_ft"].values)
        r.values = c.sign * c.scale * r.values + c.offset
    for ch in order:
        c = m.channel(ch)
        if ch != "gear_down" and c.check:
            check_range(recs[ch].values, ch, unit=c.unit, full_scale=c.full_scale,
                        where=f"{where}: '{c.from_}'", origin_s=grid.origin_s, fs=grid.fs)


def convert(source: Source, m: ImportMap, fs: float) -> tuple[Grid, list[ChannelRecord], list[str]]:
    """Every contract column on the log's grid at ``fs``: ``(grid, records in contract order, warnings)``."""
    base, raws = read_channels(source, m)
    grid = make_grid(base, [r.t[np.isfinite(r.x)] for r in raws if r.t is not None], fs, m.time.jitter)
    recs: dict[str, ChannelRecord] = {}
    warnings = []
    for r in raws:
        c = m.channel(r.channel)
        if r.x is None:
            p, y = None, np.full(grid.n, 1.0 if c.value else 0.0)
        else:
            p = place(r.t, r.x, grid, jitter=m.time.jitter, gap=m.time.gap, flag=r.channel == "gear_down",
                      where=f"{source.path}: '{r.path}'")
            y = p.values
            if r.channel in LOOP and p.rate_hz < fs * (1.0 - RATE_TOL):
                warnings.append(f"{source.path}: '{r.path}' ({r.channel}) is recorded at {p.rate_hz:.4g} Hz, below "
                                f"the log's {fs:g} Hz: nothing above {p.rate_hz / 2:.4g} Hz is in the data")
        recs[r.channel] = ChannelRecord(r.channel, r.path, c.unit, r.time_name if r.x is not None else None,
                                        c.sign, c.scale, c.offset, c.full_scale, p, y)
    _finish(recs, m, grid, str(source.path))
    return grid, [recs[ch] for ch in CHANNELS[1:]], warnings


def frame(grid: Grid, recs: list[ChannelRecord]) -> pd.DataFrame:
    """The log's columns: ``time_s``, the floats, ``gear_down`` (None where it has no sample)."""
    data = {"time_s": grid.times()}
    for r in recs:
        if r.channel == "gear_down":
            some = np.isfinite(r.values)
            data[r.channel] = r.values != 0.0 if some.all() else np.array(
                [bool(v) if ok else None for v, ok in zip(r.values.tolist(), some.tolist())], dtype=object)
        else:
            data[r.channel] = r.values
    return pd.DataFrame(data)


def resolve(m: ImportMap, map_path: Path, flight: int | None, aircraft: str | None, aircraft_dir):
    """``(flight, aircraft name, aircraft, sample rate)``: the command line's, else the map's ``[metadata]``."""
    flight = m.metadata.flight if flight is None else flight
    name = m.metadata.aircraft if aircraft is None else aircraft
    if flight is None or name is None:
        what = "flight number: --flight N" if flight is None else "aircraft: --aircraft NAME"
        raise UsageError(f"{map_path}: no {what} on the command line, nor in the map's [metadata]", file=map_path)
    try:
        ac = load_aircraft(aircraft_path(name, aircraft_dir or default_aircraft_dir(), name_only=True))
    except ValueError as exc:
        raise UsageError(f"aircraft {name!r}: {exc}") from None
    fs = m.metadata.sample_rate_hz or ac.sample_rate_hz
    if abs(fs / ac.sample_rate_hz - 1.0) > RATE_TOL:
        raise ImportMapError(f"{map_path}: [metadata] sample_rate_hz = {fs:g} is not the FCS rate "
                             f"{ac.sample_rate_hz:g} Hz of aircraft '{name}' ({ac.path}) within 1 %: a log is at the "
                             "FCS rate (leave it out: the FCS rate is taken)", file=map_path,
                             key="metadata.sample_rate_hz")
    return int(flight), name, ac, float(fs)


def _contract_check(df: pd.DataFrame, log: Path, meta: tuple, ac, src: Path) -> list[str]:
    """The log's own contract checks (a fatal defect: an error naming the source); its warnings."""
    try:
        f = checked_flight(df.copy(), path=log, meta=meta, aircraft=ac, sha256="", plausibility=None)
    except FlightLogError as exc:
        raise FlightLogError(f"{src}: the log made of it would break the contract: {exc}", file=src) from None
    return f.warnings


def _outputs(df: pd.DataFrame, src: Path, mp: Path, m: ImportMap, grid: Grid, recs: list[ChannelRecord],
             warnings: list[str], *, fmt: str, meta: tuple, log: Path) -> tuple[bytes, dict]:
    """The log's bytes (its schema metadata naming the source and its SHA-256) and the summary record."""
    n, name, fs = meta
    sha, size = sha256_of(src)
    table = flight_table(df, flight=n, aircraft=name, sample_rate_hz=fs, contract_types=True,
                         extra_metadata={"import_source": src.name, "import_source_sha256": sha})
    buf = io.BytesIO()
    pq.write_table(table, buf)
    blob = buf.getvalue()
    record = summary(
        fmt=fmt, source={"file": src.name, "sha256": sha, "size": size},
        map_file={"file": mp.name, "sha256": sha256_of(mp)[0]},
        log={"file": log.name, "sha256": hashlib.sha256(blob).hexdigest()},
        meta={"flight": n, "aircraft": name, "sample_rate_hz": fs},
        time={"from": m.time.from_, "unit": m.time.unit, "origin_s": grid.origin_s, "samples": grid.n,
              "duration_s": (grid.n - 1) / fs},
        tolerances={"jitter_frames": m.time.jitter, "gap_frames": m.time.gap, "lowpass_nyquist_frac": LOWPASS,
                    "stopband_db": STOPBAND_DB},
        channels=recs, warnings=[w.replace(str(log), log.name).replace(str(src), src.name) for w in warnings],
        software=__version__)  # the files by their names: no path of this machine in the summary
    return blob, record


def import_flight(src, map_path, out_dir, *, flight: int | None = None, aircraft: str | None = None,
                  aircraft_dir=None) -> Imported:
    """Import ``src`` by ``map_path`` into ``out_dir/flight_<NNN>.parquet`` and ``.import.json`` (both or none).

    Parameters
    ----------
    src : path-like
        The source file: ``.csv``, ``.mat`` (v4 to v7.3), ``.h5`` / ``.hdf5``, ``.mf4`` / ``.mdf``.
    map_path : path-like
        Its ``MAP.toml`` (docs/import.md).
    out_dir : path-like
        Where the log and its summary are written.
    flight, aircraft : optional
        The log's flight number and aircraft name (override the map's ``[metadata]``).
    aircraft_dir : path-like, optional
        Where the aircraft is looked up (default: the packaged aircraft).

    Returns
    -------
    Imported
        The paths written, the summary and its printed lines, the warnings.

    Raises
    ------
    UsageError, ConfigError
        A missing source, a bad map, an unknown aircraft, a missing optional package (exit 2).
    FlightLogError
        A source that does not hold what the map says: a missing channel, a time base not strictly increasing, a
        unit the values do not fit (exit 1); the message names the file, the path and the time.
    """
    src, mp, out = Path(src), Path(map_path), Path(out_dir)
    if not src.is_file():
        raise UsageError(f"{src}: no such source file", file=src)
    m = load_map(mp)
    n, name, ac, fs = resolve(m, mp, flight, aircraft, aircraft_dir)
    source = open_source(src, m.csv)
    try:
        grid, recs, warnings = convert(source, m, fs)
        fmt = source.format
    finally:
        source.close()
    log, side = out / f"flight_{n:03d}.parquet", out / f"flight_{n:03d}.import.json"
    df = frame(grid, recs)
    warnings += _contract_check(df, log, (n, name, fs, {}), ac, src)
    blob, record = _outputs(df, src, mp, m, grid, recs, warnings, fmt=fmt, meta=(n, name, fs), log=log)
    atomic_write_many({log: blob, side: json_bytes(record)})
    return Imported(log, side, record, text(record, recs), warnings)


__all__ = ["LOOP", "Imported", "sha256_of", "read_channels", "convert", "frame", "resolve", "import_flight"]
