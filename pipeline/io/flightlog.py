"""Flight-log ingest: read one ``flight_<NNN>.parquet``, check it against the contract (and write one).

The contract is DESIGN.md §5.  :func:`read_flight` returns a :class:`Flight` or raises
:class:`FlightLogError`, whose message always names the file, and where it applies the
channel and the log time, e.g.::

    data/flight_008.parquet: channel 'time_s': time goes backwards at t=123.450 s (next sample t=123.437 s)

Two kinds of defect are told apart:

* **fatal** (raise :class:`FlightLogError`): unreadable or empty file, missing or invalid
  schema metadata (a ``flight`` other than the file name's ``flight_<NNN>``, an ``aircraft``
  that is not a plain name), unknown aircraft, missing channel, wrong dtype, time not strictly
  increasing, sample rate not the metadata's or not the aircraft's FCS rate (1 %);
* **local** (recorded in :attr:`Flight.bad_spans` plus a line in :attr:`Flight.warnings`):
  runs of NaN / null / infinite samples in a contract channel, values beyond physical limits
  (:mod:`pipeline.io.plausibility`), and gaps in time
  (``dt > 1.5`` nominal frame).  A local defect outside every analysis window is only a
  warning; one inside a window fails that segment only: the segment finder and the
  caller ask :meth:`Flight.span_is_clean` (or :meth:`Flight.require_clean`).

The data are kept as recorded (NaN stay NaN); nothing is interpolated here.
"""
from __future__ import annotations

import hashlib
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import AircraftConfigError, FlightLogError
from ..model.sigproc import mask_runs
from .aircraft_file import aircraft_path, load_aircraft
from .plausibility import GAP_FACTOR, PlausibilityConfig, gap_spans, limit_spans, nonfinite_spans  # noqa: F401

from .channels import BOOL_CHANNELS, CHANNELS, FLOAT_CHANNELS  # noqa: F401  (the contract's columns)

#: Schema-metadata keys every log must carry.
METADATA_KEYS: tuple[str, ...] = ("flight", "aircraft", "sample_rate_hz")

#: Relative tolerance on the sample rate (log vs metadata, metadata vs aircraft FCS rate).
RATE_TOL = 0.01


@dataclass
class Flight:
    """One ingested flight log.

    ``bad_spans`` holds ``(t0_s, t1_s, channel, reason)`` for every NaN / null / infinite run
    and every stretch of values beyond the physical limits (``t0_s``, ``t1_s``: first and last
    bad sample), and every time gap (``t0_s``, ``t1_s``: the samples either side, channel
    ``time_s``).
    """

    path: Path
    flight: int
    aircraft: str
    sample_rate_hz: float
    data: pd.DataFrame
    sha256: str
    warnings: list[str] = field(default_factory=list)
    bad_spans: list[tuple[float, float, str, str]] = field(default_factory=list)
    metadata: dict[str, str] = field(default_factory=dict)  #: all schema metadata (UTF-8), pandas' own excluded
    aircraft_def: object = field(default=None, repr=False)  #: the loaded :class:`pipeline.aircraft.Aircraft`
    #: each float channel's dtype as stored (``"float32"``, ``"int16"``...) before its conversion to float64: the
    #: resolution the frozen-sensor check allows for (:func:`pipeline.io.plausibility.check_window`)
    stored_dtypes: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """``flight_<NNN>``."""
        return f"flight_{self.flight:03d}"

    @property
    def t_start(self) -> float:
        return float(self.data["time_s"].iloc[0])

    @property
    def t_end(self) -> float:
        return float(self.data["time_s"].iloc[-1])

    def span_is_clean(self, t0: float, t1: float) -> str | None:
        """``None`` if no bad span overlaps ``[t0, t1]``; else the reasons (file, channel, time)."""
        hits = [s for s in self.bad_spans if s[0] <= t1 and s[1] >= t0]
        if not hits:
            return None
        return "; ".join(f"{self.path}: channel '{ch}': {why} from t={a:.3f} s to t={b:.3f} s"
                         for a, b, ch, why in hits)

    def require_clean(self, t0: float, t1: float) -> None:
        """Raise :class:`FlightLogError` if a bad span overlaps ``[t0, t1]``."""
        why = self.span_is_clean(t0, t1)
        if why is not None:
            raise FlightLogError(why)

    def window(self, t0: float, t1: float) -> pd.DataFrame:
        """Rows with ``t0 <= time_s <= t1`` (a copy)."""
        t = self.data["time_s"]
        return self.data.loc[(t >= t0) & (t <= t1)].copy()


# --------------------------------------------------------------------------- helpers


def schema_metadata(schema: pa.Schema, path: Path) -> dict[str, str]:
    """The log's schema metadata as text (pandas' own key left out); a :class:`FlightLogError` naming ``path``
    when an entry is not UTF-8 or a key the contract needs (:data:`METADATA_KEYS`) is missing."""
    raw = schema.metadata or {}
    md = {}
    for k, v in raw.items():
        try:
            key = k.decode("utf-8")
            if key == "pandas":
                continue
            md[key] = v.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise FlightLogError(f"{path}: schema metadata key {k!r} is not UTF-8") from exc
    missing = [k for k in METADATA_KEYS if k not in md]
    if missing:
        raise FlightLogError(
            f"{path}: schema metadata lacks key(s) {', '.join(repr(k) for k in missing)} "
            f"(found: {', '.join(sorted(md)) or 'none'}; the contract needs flight, aircraft, sample_rate_hz)")
    return md


def parse_metadata(md: dict[str, str], path: Path) -> tuple[int, str, float]:
    """``(flight, aircraft name, sample rate Hz)`` of :func:`schema_metadata`'s ``md``, checked (a flight
    number that agrees with the file name ``flight_<NNN>.parquet``, a name, a positive rate); else a
    :class:`FlightLogError`."""
    s = md["flight"].strip()
    try:
        flight = int(s)
    except ValueError:
        raise FlightLogError(f"{path}: schema metadata 'flight' must be an integer, got {md['flight']!r}") from None
    if flight < 0:
        raise FlightLogError(f"{path}: schema metadata 'flight' must be >= 0, got {flight}")
    named = re.fullmatch(r"flight_(\d+)", path.name.removesuffix(".parquet"))
    if named and int(named[1]) != flight:
        raise FlightLogError(
            f"{path}: schema metadata 'flight' = {flight} disagrees with the file name, which says flight "
            f"{int(named[1])}; rename the file flight_{flight:03d}.parquet or correct the metadata",
            file=path, key="flight")
    aircraft = md["aircraft"].strip()
    if not aircraft:
        raise FlightLogError(f"{path}: schema metadata 'aircraft' is empty")
    try:
        fs = float(md["sample_rate_hz"])
    except ValueError:
        raise FlightLogError(
            f"{path}: schema metadata 'sample_rate_hz' must be a number, got {md['sample_rate_hz']!r}") from None
    if not math.isfinite(fs) or fs <= 0:
        raise FlightLogError(f"{path}: schema metadata 'sample_rate_hz' must be positive, got {md['sample_rate_hz']!r}")
    return flight, aircraft, fs


def _apply_channel_map(df: pd.DataFrame, cmap: dict[str, str], path: Path) -> pd.DataFrame:
    rename = {}
    for raw, target in cmap.items():
        if raw not in df.columns or raw == target:
            continue
        if target in df.columns and target not in cmap:
            raise FlightLogError(
                f"{path}: channel '{raw}' maps onto '{target}', but the log also has a column '{target}'")
        rename[raw] = target
    targets = list(rename.values())
    dup = sorted({t for t in targets if targets.count(t) > 1})
    if dup:
        srcs = [r for r, t in rename.items() if t in dup]
        raise FlightLogError(f"{path}: channels {', '.join(repr(s) for s in srcs)} all map onto '{dup[0]}'")
    return df.rename(columns=rename)


# --------------------------------------------------------------------------- reading


def _read_blob(path: Path) -> tuple[bytes, str]:
    """The file's bytes and their SHA-256."""
    try:
        blob = path.read_bytes()
    except OSError as exc:
        raise FlightLogError(f"{path}: cannot read file: {exc.strerror or exc}") from exc
    if blob:
        return blob, hashlib.sha256(blob).hexdigest()
    raise FlightLogError(f"{path}: file is empty")


def _parquet(blob: bytes, path: Path, columns: list[str] | None = None, *, schema: bool = False):
    """The file's schema (``schema``), or only ``columns`` of it: a long log is read without its other channels."""
    try:
        return pq.read_schema(io.BytesIO(blob)) if schema else pq.read_table(io.BytesIO(blob), columns=columns)
    except Exception as exc:  # pyarrow raises several types for a bad file
        raise FlightLogError(f"{path}: not a readable Parquet file: {exc}") from exc


def _frame(table: pa.Table, cmap: dict[str, str], path: Path, found: list[str]) -> pd.DataFrame:
    """The table as a DataFrame with the contract channel names; every contract channel present."""
    if table.num_rows == 0:
        raise FlightLogError(f"{path}: log has no samples")
    try:
        # self_destruct: each column's Arrow buffers are released as it is converted (a lower peak)
        df = table.to_pandas(self_destruct=True, split_blocks=True)
    except Exception as exc:
        raise FlightLogError(f"{path}: cannot convert to a table: {exc}") from exc
    df = df.reset_index(drop=True).rename(columns=str)
    df = _apply_channel_map(df, cmap, path)
    missing = [c for c in CHANNELS if c not in df.columns]
    if missing:
        raise FlightLogError(
            f"{path}: missing channel(s) {', '.join(repr(c) for c in missing)} "
            f"(found: {', '.join(found)}; channel map: {cmap or 'none'})")
    return df


def _check_float_dtypes(df: pd.DataFrame, path: Path, warnings: list[str]) -> dict[str, str]:
    """Floats must be real numbers; integers / float32 are converted in place (and said so).  Returns each
    channel's stored dtype."""
    stored = {}
    for c in FLOAT_CHANNELS:
        s = df[c]
        dt = s.dtype
        if pd.api.types.is_bool_dtype(dt) or not pd.api.types.is_numeric_dtype(dt):
            raise FlightLogError(f"{path}: channel '{c}': dtype {dt} is not float64 (the contract needs float64)")
        stored[c] = str(dt)
        if dt != np.float64:
            df[c] = s.astype(np.float64)
            warnings.append(f"{path}: channel '{c}': stored as {dt}, converted to float64")
    if len(df) < 2:
        raise FlightLogError(f"{path}: channel 'time_s': only {len(df)} sample(s)")
    return stored


def _check_time(t: np.ndarray, path: Path) -> np.ndarray:
    """Time stamps finite and strictly increasing; returns the sample intervals."""
    fin = np.isfinite(t)
    if not fin.all():
        i = int(np.flatnonzero(~fin)[0])
        where = f"after t={float(t[i - 1]):.3f} s" if i > 0 and np.isfinite(t[i - 1]) else "at the start of the log"
        raise FlightLogError(f"{path}: channel 'time_s': non-finite time stamp (sample {i}, {where})")
    dts = np.diff(t)
    back = np.flatnonzero(dts <= 0)
    if back.size:
        i = int(back[0])
        what = "repeats" if dts[i] == 0 else "goes backwards"
        raise FlightLogError(
            f"{path}: channel 'time_s': time {what} at t={float(t[i]):.3f} s (next sample t={t[i + 1]:.3f} s, "
            f"sample {i + 1}); it must be strictly increasing")
    return dts


def _check_gear(df: pd.DataFrame, t: np.ndarray, path: Path, warnings: list[str],
                bad: list[tuple[float, float, str, str]]) -> None:
    """gear_down to bool in place: 0/1 integers accepted with a warning; nulls are a bad span."""
    g = df["gear_down"]
    gnull = g.isna().to_numpy()
    if gnull.any():
        for i0, i1 in mask_runs(gnull):
            n = i1 - i0 + 1
            bad.append((float(t[i0]), float(t[i1]), "gear_down", f"{n} null samples"))
        g = g.ffill().bfill()
    if not pd.api.types.is_bool_dtype(g.dtype):
        orig = df["gear_down"].dtype
        try:
            if pd.api.types.is_float_dtype(orig) and not gnull.any():
                raise TypeError  # a float column is not a flag
            vals = np.asarray(g, dtype=float)
            ok = bool(len(vals)) and set(np.unique(vals).tolist()) <= {0.0, 1.0}
        except (TypeError, ValueError):
            ok = False
        if not ok or pd.api.types.is_string_dtype(orig) and not gnull.any():
            raise FlightLogError(f"{path}: channel 'gear_down': dtype {orig} is not bool (the contract needs bool)")
        if not gnull.any():
            warnings.append(f"{path}: channel 'gear_down': stored as {orig}, converted to bool")
        g = pd.Series(vals != 0.0, index=df.index)
    df["gear_down"] = g.astype(bool)


def _check_sample_rate(t: np.ndarray, dts: np.ndarray, fs: float, ac, path: Path) -> None:
    """Median sample interval vs the metadata's rate vs the aircraft's FCS rate (1 %)."""
    med = float(np.median(dts))
    fs_log = 1.0 / med
    if abs(fs_log / fs - 1.0) > RATE_TOL:
        raise FlightLogError(
            f"{path}: channel 'time_s': median sample interval {med * 1e3:.3f} ms ({fs_log:.3f} Hz) over "
            f"t={t[0]:.3f} s to t={t[-1]:.3f} s does not match schema metadata sample_rate_hz={fs:g} (1 % tolerance)")
    if abs(fs / ac.sample_rate_hz - 1.0) > RATE_TOL:
        raise FlightLogError(
            f"{path}: channel 'time_s': sample_rate_hz={fs:g} (schema metadata, from t={t[0]:.3f} s) is not the "
            f"FCS rate {ac.sample_rate_hz:g} Hz of aircraft '{ac.name}' ({ac.path}) within 1 %")


def named_aircraft(name: str, aircraft_dir, path: Path):
    """The aircraft the log ``path`` names, ``name`` (a plain name, looked up in ``aircraft_dir`` only), loaded;
    a :class:`FlightLogError` for a name that is not a plain one, the aircraft file's own error naming the log too."""
    try:
        p = aircraft_path(name, aircraft_dir, name_only=True)
    except ValueError as exc:
        raise FlightLogError(f"{path}: schema metadata 'aircraft' = {name!r}: {exc}", file=path,
                             key="aircraft") from None
    try:
        return load_aircraft(p)
    except AircraftConfigError as exc:  # a configuration fault (exit 2 for `run`), naming the log too
        raise AircraftConfigError(f"{exc} (aircraft '{name}', named by the schema metadata of {path})",
                                  file=exc.file, key=exc.key) from None


def read_flight(path, *, aircraft_dir=None, channel_map: dict[str, str] | None = None,
                plausibility: PlausibilityConfig | None = None, extra_columns: bool = True) -> Flight:
    """Read and check a flight log (DESIGN.md §5).

    Parameters
    ----------
    path
        ``flight_<NNN>.parquet``.
    aircraft_dir
        Where the aircraft named in the metadata is looked up (default: the packaged aircraft).
    channel_map
        ``{raw name: contract name}``; replaces the aircraft's ``[channels]`` map when given.
    plausibility
        The physical limits of the values (default: :class:`PlausibilityConfig`'s).
    extra_columns
        Keep the log's columns outside the contract in ``data`` (the default: they are kept and
        ignored); False reads only the contract's channels (and the raw names mapped onto them),
        which is what a run does: less memory on a long log with many other channels.

    Returns
    -------
    Flight
        The data as recorded (contract dtypes); local defects in ``bad_spans`` and ``warnings``.

    Raises
    ------
    FlightLogError
        For a fatal contract violation (see the module docstring).
    """
    path = Path(path)
    blob, sha = _read_blob(path)
    schema = _parquet(blob, path, schema=True)
    md = schema_metadata(schema, path)
    flight, aircraft_name, fs = parse_metadata(md, path)
    ac = named_aircraft(aircraft_name, aircraft_dir, path)
    cmap = dict(ac.channel_map if channel_map is None else channel_map)
    cols = [n for n in schema.names if extra_columns or n in CHANNELS or n in cmap]  # the contract's, and mapped
    df = _frame(_parquet(blob, path, cols), cmap, path, found=schema.names)
    del blob
    pa.default_memory_pool().release_unused()  # the Arrow buffers just freed, back to the system
    return checked_flight(df, path=path, meta=(flight, aircraft_name, fs, md), aircraft=ac, sha256=sha,
                          plausibility=plausibility)


def checked_flight(df: pd.DataFrame, *, path: Path, meta: tuple, aircraft, sha256: str,
                   plausibility: PlausibilityConfig | None, stored_dtypes: dict[str, str] | None = None) -> Flight:
    """The :class:`Flight` of the contract-named samples ``df`` after every check of :func:`read_flight`
    (``meta``: flight, aircraft name, sample rate, schema metadata); also for a live stream's buffer
    (``stored_dtypes``: the stream's dtypes, its buffer being float64 already)."""
    flight, aircraft_name, fs, md = meta
    ac, sha = aircraft, sha256
    warnings: list[str] = []
    bad: list[tuple[float, float, str, str]] = []
    stored = {**_check_float_dtypes(df, path, warnings), **(stored_dtypes or {})}
    t = df["time_s"].to_numpy()
    dts = _check_time(t, path)
    _check_gear(df, t, path, warnings, bad)
    _check_sample_rate(t, dts, fs, ac, path)
    bad += gap_spans(t, dts, fs)
    bad += nonfinite_spans(df, t, FLOAT_CHANNELS[1:])
    bad += limit_spans(df, t, plausibility or PlausibilityConfig())
    bad.sort(key=lambda s: (s[0], s[2]))
    for a, b, ch, why in bad:
        warnings.append(f"{path}: channel '{ch}': {why} from t={a:.3f} s to t={b:.3f} s")
    return Flight(path=path, flight=flight, aircraft=aircraft_name, sample_rate_hz=fs, data=df, sha256=sha,
                  warnings=warnings, bad_spans=bad, metadata=md, aircraft_def=ac, stored_dtypes=stored)


# --------------------------------------------------------------------------- writing (its own module)

from .flightlog_write import write_flight  # noqa: E402  (re-exported: the inverse of read_flight)
