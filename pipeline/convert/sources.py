"""The format readers of ``margins import``: one class per kind of source file, each giving a channel by its path.

* CSV (``.csv``): pyarrow's CSV reader; a path is a column name; an empty cell is no sample.
* MATLAB v4/v5/v7 (``.mat``): :func:`scipy.io.loadmat`; a path is a variable, ``struct.field`` into structures.
* MATLAB v7.3 (``.mat`` that is an HDF5 file): h5py; a path is a variable, ``struct.field`` into structures.
* HDF5 (``.h5``, ``.hdf5``): h5py; a path is a dataset's, ``/group/dataset``.
* ASAM MDF 4 (``.mf4``, ``.mdf``): asammdf; a path is a channel name, its time its channel group's master.

h5py and asammdf are optional (``pip install 'stability-margins[import]'``); without them such a file is a
usage error naming the extra.  Every reader gives a :class:`Series`: the values as read (a channel that is not a
numeric or boolean vector is a :class:`~pipeline.errors.FlightLogError` naming the file and the path), its own
time when the format has one (MDF), and the unit the file states when it states one.
"""
from __future__ import annotations

import contextlib
import difflib
import importlib
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FlightLogError, UsageError

EXTRA = "import"  #: the optional dependencies' extra: ``pip install 'stability-margins[import]'``

#: the formats by file suffix
SUFFIXES = {".csv": "csv", ".mat": "mat", ".h5": "h5", ".hdf5": "h5", ".mf4": "mf4", ".mdf": "mf4"}

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


@dataclass
class Series:
    """One source channel: its values, its own time (None: the map's time base) and the unit the file states."""

    values: np.ndarray
    time: np.ndarray | None = None
    unit: str | None = None


def need(module: str, what: str, path: Path):
    """The optional module ``module`` imported; a :class:`~pipeline.errors.UsageError` naming the extra if absent."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise UsageError(f"{path}: reading {what} needs the '{module}' package: pip install "
                         f"'stability-margins[{EXTRA}]' (or pip install {module})", file=path) from None


def _vector(raw, path: Path, name: str) -> np.ndarray:
    """``raw`` as a 1-D numeric or boolean array (a MATLAB row or column vector squeezed)."""
    a = np.asarray(raw)
    if a.ndim > 1 and sum(n > 1 for n in a.shape) <= 1:
        a = a.reshape(-1)
    if a.ndim != 1 or not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
        raise FlightLogError(f"{path}: '{name}' is not a vector of numbers (shape {a.shape}, type {a.dtype})",
                             file=path, channel=name)
    return a


class Source:
    """A source file open for reading; :meth:`get` one channel by its path, :meth:`names` every path."""

    format = ""

    def __init__(self, path: Path):
        self.path = path

    def names(self) -> list[str]:
        """Every channel path of the file (for messages)."""
        raise NotImplementedError

    def series(self, name: str) -> Series | None:
        """The channel ``name`` (None: no such path)."""
        raise NotImplementedError

    def get(self, name: str, *, mapped: str) -> Series:
        """The channel ``name``; a :class:`~pipeline.errors.FlightLogError` naming file and path when it is missing
        (``mapped``: where the map names it, e.g. ``[channels.q_dps] from``), with the file's paths."""
        s = self.series(name)
        if s is None:
            have = self.names()
            hint = difflib.get_close_matches(name, have, n=1)
            shown = ", ".join(have[:30]) + (f", ... ({len(have)} in all)" if len(have) > 30 else "")
            raise FlightLogError(
                f"{self.path}: missing channel '{name}' ({mapped}){f'; did you mean {hint[0]!r}?' if hint else ''} "
                f"(the {self.format} file has: {shown or 'nothing'})", file=self.path, channel=name)
        return s

    def close(self) -> None:
        """Release the file."""


class CsvSource(Source):
    """A CSV file: a path is a column; an empty cell is no sample (a channel at another rate leaves cells empty)."""

    format = "CSV"

    def __init__(self, path: Path, *, delimiter: str = ",", skip_rows: int = 0, units_row: bool = False):
        super().__init__(path)
        import pyarrow.csv as pcsv

        try:
            self.table = pcsv.read_csv(path, read_options=pcsv.ReadOptions(
                skip_rows=skip_rows, skip_rows_after_names=1 if units_row else 0),
                parse_options=pcsv.ParseOptions(delimiter=delimiter))
        except Exception as exc:  # pyarrow's several error types for a bad file
            raise FlightLogError(f"{path}: not a readable CSV file: {exc}", file=path) from None
        self.units = self._units(path, delimiter, skip_rows) if units_row else {}

    def _units(self, path: Path, delimiter: str, skip_rows: int) -> dict[str, str]:
        import csv

        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = csv.reader(fh, delimiter=delimiter)
            for _ in range(skip_rows):
                next(rows, None)
            head, units = next(rows, []), next(rows, [])
        return {h: u.strip() for h, u in zip(head, units) if u.strip()}

    def names(self) -> list[str]:
        return list(self.table.column_names)

    def series(self, name: str) -> Series | None:
        if name not in self.table.column_names:
            return None
        col = self.table.column(name)
        import pyarrow as pa

        if pa.types.is_boolean(col.type):
            col = col.cast(pa.float64())  # with nulls: NaN, no sample
        if not (pa.types.is_integer(col.type) or pa.types.is_floating(col.type) or pa.types.is_null(col.type)):
            raise FlightLogError(f"{self.path}: column '{name}' is not numeric (type {col.type})",
                                 file=self.path, channel=name)
        return Series(col.cast(pa.float64()).to_numpy(zero_copy_only=False), unit=self.units.get(name))


class MatSource(Source):
    """A MATLAB v4, v5 or v7 file (:func:`scipy.io.loadmat`); ``struct.field`` reaches into structures."""

    format = "MATLAB"

    def __init__(self, path: Path):
        super().__init__(path)
        import scipy.io

        try:
            self.data = {k: v for k, v in scipy.io.loadmat(path, simplify_cells=True).items()
                         if not k.startswith("__")}
        except Exception as exc:  # scipy's several error types for a bad file
            raise FlightLogError(f"{path}: not a readable MATLAB file: {exc}", file=path) from None

    def names(self) -> list[str]:
        out = []

        def walk(d: dict, prefix: str):
            for k, v in d.items():
                walk(v, f"{prefix}{k}.") if isinstance(v, dict) else out.append(f"{prefix}{k}")
        walk(self.data, "")
        return out

    def series(self, name: str) -> Series | None:
        cur = self.data
        for part in name.split("."):
            if not isinstance(cur, dict) or part not in cur:
                return None
            cur = cur[part]
        if isinstance(cur, dict):
            return None
        return Series(_vector(cur, self.path, name))


class HdfSource(Source):
    """An HDF5 file (h5py): a path is a dataset's; a MATLAB v7.3 file's (``mat73``) is ``struct.field``."""

    def __init__(self, path: Path, *, mat73: bool = False):
        super().__init__(path)
        h5py = need("h5py", "MATLAB v7.3 files" if mat73 else "HDF5 files", path)
        self.mat73 = mat73
        self.format = "MATLAB v7.3" if mat73 else "HDF5"
        try:
            self.file = h5py.File(path, "r")
        except OSError as exc:
            raise FlightLogError(f"{path}: not a readable {self.format} file: {exc}", file=path) from None
        self._dataset = h5py.Dataset

    def _key(self, name: str) -> str:
        return name.replace(".", "/") if self.mat73 else name

    def names(self) -> list[str]:
        out = []

        def visit(name, obj):
            if isinstance(obj, self._dataset) and not name.startswith("#"):
                out.append(name.replace("/", ".") if self.mat73 else "/" + name)
        self.file.visititems(visit)
        return out

    def series(self, name: str) -> Series | None:
        obj = self.file.get(self._key(name))
        if not isinstance(obj, self._dataset):
            return None
        v = _vector(obj[()], self.path, name)
        cls = obj.attrs.get("MATLAB_class")
        if cls is not None and (cls.decode() if isinstance(cls, bytes) else str(cls)) == "logical":
            v = v.astype(bool)
        unit = obj.attrs.get("units", obj.attrs.get("unit"))
        unit = unit.decode() if isinstance(unit, bytes) else (None if unit is None else str(unit))
        return Series(v, unit=unit)

    def close(self) -> None:
        self.file.close()


class MdfSource(Source):
    """An ASAM MDF file (asammdf): a path is a channel name; its time is its channel group's master."""

    format = "MDF"

    def __init__(self, path: Path):
        super().__init__(path)
        asammdf = need("asammdf", "ASAM MDF files", path)
        try:
            with _quiet("asammdf"):
                self.mdf = asammdf.MDF(path)
        except Exception as exc:  # asammdf's several error types for a bad file
            raise FlightLogError(f"{path}: not a readable MDF file: {exc}", file=path) from None

    def names(self) -> list[str]:
        return list(self.mdf.channels_db)

    def series(self, name: str) -> Series | None:
        where = self.mdf.channels_db.get(name)
        if not where:
            return None
        if len(where) > 1:
            raise FlightLogError(f"{self.path}: MDF channel '{name}' occurs in {len(where)} channel groups "
                                 f"({', '.join(str(g) for g, _ in where)}): name a channel that occurs once",
                                 file=self.path, channel=name)
        with _quiet("asammdf"):
            sig = self.mdf.get(group=where[0][0], index=where[0][1])
        return Series(_vector(sig.samples, self.path, name), time=np.asarray(sig.timestamps, dtype=float),
                      unit=str(sig.unit) if sig.unit else None)

    def close(self) -> None:
        self.mdf.close()


@contextlib.contextmanager
def _quiet(logger: str):
    """The library's own log lines (asammdf logs an error before raising one) held back: the raise says it."""
    lg = logging.getLogger(logger)
    level = lg.level
    lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        lg.setLevel(level)


def is_hdf5(path: Path) -> bool:
    """Whether ``path`` is an HDF5 file (a MATLAB v7.3 file is one, behind a 512-byte header)."""
    with open(path, "rb") as fh:
        head = fh.read(1024 + 8)
    return any(head[o:o + 8] == HDF5_SIGNATURE for o in (0, 512, 1024))


def format_of(path: Path) -> str:
    """``csv``, ``mat``, ``mat73``, ``h5`` or ``mf4`` (by the suffix, and for ``.mat`` the content); a
    :class:`~pipeline.errors.UsageError` for another suffix."""
    fmt = SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        raise UsageError(f"{path}: cannot tell the format from the suffix '{path.suffix}' (known: "
                         f"{', '.join(SUFFIXES)})", file=path)
    return "mat73" if fmt == "mat" and is_hdf5(path) else fmt


def open_source(path: Path, csv=None) -> Source:
    """The reader of ``path`` (``csv``: the map's ``[csv]`` table, for a CSV file)."""
    fmt = format_of(path)
    if fmt == "csv":
        kw = {} if csv is None else dict(delimiter=csv.delimiter, skip_rows=csv.skip_rows, units_row=csv.units_row)
        return CsvSource(path, **kw)
    if fmt == "mat":
        return MatSource(path)
    if fmt in ("mat73", "h5"):
        return HdfSource(path, mat73=fmt == "mat73")
    return MdfSource(path)


__all__ = ["EXTRA", "SUFFIXES", "Series", "Source", "CsvSource", "MatSource", "HdfSource", "MdfSource", "need",
           "is_hdf5", "format_of", "open_source"]
