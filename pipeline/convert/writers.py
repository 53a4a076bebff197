"""The format writers: a flight's channels as a CSV, MATLAB (v5, v7.3), HDF5 or ASAM MDF 4 file, as bytes.

The inverse of :mod:`.sources`, for ``margins simulate --format`` (:mod:`.export`), so that every reader is
tested on files of its format.  Each writer takes :class:`Column` s on :class:`Clock` s (a channel at another
rate has a clock of its own) and returns the file's bytes, which the caller writes atomically.  MATLAB v7.3 and
HDF5 need h5py, MDF asammdf (the ``import`` extra).
"""
from __future__ import annotations

import datetime as dt
import io
from dataclasses import dataclass

import numpy as np

from .sources import need

#: the first 116 bytes of a MATLAB 7.3 file's 512-byte header (text), then subsystem offset, version, endianness
MAT73_HEADER = "MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Thu Jan  1 00:00:00 1970 HDF5 schema 1.00 ."


@dataclass
class Clock:
    """A time base: its stamps (in the file's time unit), its path (hierarchical formats) and its rate."""

    path: str
    stamps: np.ndarray
    rate_hz: float


@dataclass
class Column:
    """One channel: its path in the file, its unit, its values (float, or bool for a flag) and its clock."""

    path: str
    unit: str
    values: np.ndarray
    clock: Clock


def write_csv(columns: list[Column], time_path: str) -> bytes:
    """One time column ``time_path`` over every clock's stamps (rows in time order, a stamp two clocks share
    one row) and a column per channel, empty where it has no sample; flags as 0 / 1."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    clocks = list({id(c.clock): c.clock for c in columns}.values())
    rows, where = np.unique(np.concatenate([c.stamps for c in clocks]), return_inverse=True)
    at, start = {}, 0
    for c in clocks:
        at[id(c)] = where[start:start + len(c.stamps)]
        start += len(c.stamps)
    arrays, names = [pa.array(rows)], [time_path]
    for col in columns:
        v = np.zeros(len(rows), dtype=np.int64 if col.values.dtype == bool else np.float64)
        mask = np.ones(len(rows), dtype=bool)
        v[at[id(col.clock)]] = col.values
        mask[at[id(col.clock)]] = False
        arrays.append(pa.array(v, mask=mask))
        names.append(col.path)
    buf = io.BytesIO()
    pcsv.write_csv(pa.Table.from_arrays(arrays, names=names), buf)
    return buf.getvalue()


def _nested(items: dict[str, np.ndarray]) -> dict:
    """``{"a.b.c": v}`` as nested dicts (MATLAB structures)."""
    out: dict = {}
    for path, v in items.items():
        cur = out
        *parents, leaf = path.split(".")
        for p in parents:
            cur = cur.setdefault(p, {})
        cur[leaf] = v
    return out


def _items(columns: list[Column], time_path: str, base: Clock) -> dict[str, np.ndarray]:
    items = {time_path: base.stamps}
    for c in columns:
        items[c.path] = c.values
        if c.clock is not base:
            items[c.clock.path] = c.clock.stamps
    return items


def write_mat(columns: list[Column], time_path: str, base: Clock) -> bytes:
    """A MATLAB v5 file (:func:`scipy.io.savemat`): dotted paths as structures, column vectors, compressed."""
    import scipy.io

    buf = io.BytesIO()
    scipy.io.savemat(buf, _nested(_items(columns, time_path, base)), oned_as="column", do_compression=True)
    return buf.getvalue()


def _hdf(items: dict[str, np.ndarray], *, mat73: bool) -> bytes:
    h5py = need("h5py", "MATLAB v7.3 files" if mat73 else "HDF5 files", "the writer")
    buf = io.BytesIO()
    with h5py.File(buf, "w", userblock_size=512 if mat73 else 0, track_order=True) as f:
        for path, v in items.items():
            parts = path.split(".") if mat73 else path.strip("/").split("/")
            g = f
            for p in parts[:-1]:
                g = g.require_group(p)
                if mat73:
                    g.attrs["MATLAB_class"] = np.bytes_("struct")
            flag = v.dtype == bool
            data = v.astype(np.uint8) if flag else v
            d = g.create_dataset(parts[-1], data=data.reshape(1, -1) if mat73 else data, track_times=False)
            if mat73:
                d.attrs["MATLAB_class"] = np.bytes_("logical" if flag else "double")
                if flag:
                    d.attrs["MATLAB_int_decode"] = np.int32(1)
    blob = bytearray(buf.getvalue())
    if mat73:
        blob[:128] = MAT73_HEADER.ljust(116).encode("ascii") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    return bytes(blob)


def write_mat73(columns: list[Column], time_path: str, base: Clock) -> bytes:
    """A MATLAB v7.3 file (HDF5 behind MATLAB's 512-byte header, h5py): structures as groups."""
    return _hdf(_items(columns, time_path, base), mat73=True)


def write_h5(columns: list[Column], time_path: str, base: Clock, units: dict[str, str]) -> bytes:
    """An HDF5 file (h5py): ``/group/dataset`` paths; each dataset's unit in its ``units`` attribute."""
    blob = _hdf(_items(columns, time_path, base), mat73=False)
    h5py = need("h5py", "HDF5 files", "the writer")
    buf = io.BytesIO(blob)
    with h5py.File(buf, "r+") as f:
        for path, unit in units.items():
            f[path].attrs["units"] = unit
    return buf.getvalue()


def write_mf4(columns: list[Column]) -> bytes:
    """An ASAM MDF 4.10 file (asammdf): a channel group per clock, its master the clock's stamps (s), each
    channel's unit stated, a fixed start time."""
    asammdf = need("asammdf", "ASAM MDF files", "the writer")
    mdf = asammdf.MDF(version="4.10")
    mdf.header.start_time = dt.datetime(2000, 1, 1, tzinfo=dt.timezone.utc)
    clocks = list({id(c.clock): c.clock for c in columns}.values())
    for clock in clocks:
        sigs = [asammdf.Signal(c.values.astype(np.uint8) if c.values.dtype == bool else c.values, clock.stamps,
                               name=c.path, unit=c.unit) for c in columns if c.clock is clock]
        mdf.append(sigs, comment=f"{clock.rate_hz:g} Hz")
    buf = io.BytesIO()
    mdf.save(buf, overwrite=True)
    mdf.close()
    return buf.getvalue()


__all__ = ["MAT73_HEADER", "Clock", "Column", "write_csv", "write_mat", "write_mat73", "write_h5", "write_mf4"]
