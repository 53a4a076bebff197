"""Flight-test telemetry as an Arrow IPC stream: writing one, and reading one as it arrives.

The stream carries the flight-log contract (docs/flight-log.md): the channels as columns
(``time_s``, ``stick_pitch``, ``p1_deg``, ``p2_deg``, ``q_dps``, ``nz_g``, ``mach``, ``alt_ft``
float64, ``gear_down`` bool) and the schema metadata ``flight``, ``aircraft``,
``sample_rate_hz``, in record batches of a fraction of a second, ended by the Arrow
end-of-stream marker.  A source is ``-`` (standard input) or a file that a recorder appends to,
followed like ``tail -f`` until the end-of-stream marker.
"""
from __future__ import annotations

import io
import os
import sys
import time
from pathlib import Path
from typing import BinaryIO, Iterator

import pyarrow as pa

from ..errors import MarginsError, UsageError
from ..io.flightlog import BOOL_CHANNELS, FLOAT_CHANNELS


class StreamError(MarginsError):
    """The stream's framing is damaged, or it is not an Arrow IPC stream of the contract."""

    kind = "telemetry stream"


def contract_schema(*, flight: int, aircraft: str, sample_rate_hz: float) -> pa.Schema:
    """The stream's schema: the contract channels and the three metadata keys (as the log file has them)."""
    fields = [pa.field(c, pa.float64()) for c in FLOAT_CHANNELS] + [pa.field(c, pa.bool_()) for c in BOOL_CHANNELS]
    md = {"flight": str(int(flight)), "aircraft": str(aircraft), "sample_rate_hz": repr(float(sample_rate_hz))}
    return pa.schema(fields, metadata={k.encode(): v.encode() for k, v in md.items()})


def write_stream(df, sink: BinaryIO, *, flight: int, aircraft: str, sample_rate_hz: float, batch_s: float = 0.25,
                 speed: float | None = 1.0, clock=time.monotonic, sleep=time.sleep) -> int:
    """Write the samples ``df`` (contract columns) to ``sink`` as an Arrow IPC stream; the batches written.

    Parameters
    ----------
    batch_s : float
        Seconds of data per record batch.
    speed : float or None
        Play the data this many times faster than real time (1: real time); None or 0: as fast as
        the sink takes it.  Each batch is released once its last sample's time has come.
    """
    schema = contract_schema(flight=flight, aircraft=aircraft, sample_rate_hz=sample_rate_hz)
    n = max(1, int(round(batch_s * sample_rate_hz)))
    t = df["time_s"].to_numpy()
    t0, c0 = float(t[0]) if len(t) else 0.0, clock()
    k = 0
    with pa.ipc.new_stream(sink, schema) as w:
        for i in range(0, len(df), n):
            part = df.iloc[i:i + n]
            if speed:
                due = c0 + (float(part["time_s"].iloc[-1]) - t0) / speed
                if due > clock():
                    sleep(due - clock())
            w.write_batch(pa.RecordBatch.from_arrays([pa.array(part[f.name].to_numpy(), type=f.type)
                                                      for f in schema], schema=schema))
            sink.flush()
            k += 1
    sink.flush()
    return k


class FollowFile(io.RawIOBase):
    """A file read as a recorder appends to it: a read waits (polling) until the bytes it asks for exist.

    ``idle_timeout_s``: give up (end of data) after this long without a new byte (None: wait forever;
    the stream's end-of-stream marker ends the reading).
    """

    def __init__(self, path: str | Path, *, poll_s: float = 0.02, idle_timeout_s: float | None = None):
        super().__init__()
        self.path = Path(path)
        self._fh = open(self.path, "rb")
        st = os.fstat(self._fh.fileno())
        self._id = (st.st_dev, st.st_ino)
        self.poll_s, self.idle_timeout_s = poll_s, idle_timeout_s

    def readable(self) -> bool:
        return True

    def _check(self) -> None:
        """A file the recorder only appends to: one that shrank, or another file now at the path, ends the
        reading with a :class:`StreamError` (waiting for bytes that will never come was silent and endless)."""
        pos = self._fh.tell()
        try:
            st = os.stat(self.path)
        except OSError:
            raise StreamError(f"{self.path}: the followed file was removed after {pos} bytes", file=self.path) \
                from None
        if (st.st_dev, st.st_ino) != self._id:
            raise StreamError(f"{self.path}: the followed file was replaced by another after {pos} bytes "
                              "(a recorder that rewrites its file cannot be followed)", file=self.path)
        if st.st_size < pos:
            raise StreamError(f"{self.path}: the followed file shrank from {pos} to {st.st_size} bytes "
                              "(truncated, or rewritten in place)", file=self.path)

    def readinto(self, b) -> int:
        waited = 0.0
        while True:
            got = self._fh.readinto(b)
            if got:
                return got
            self._check()
            if self.idle_timeout_s is not None and waited >= self.idle_timeout_s:
                return 0
            time.sleep(self.poll_s)
            waited += self.poll_s

    def close(self) -> None:
        self._fh.close()
        super().close()


def open_source(source: str, *, idle_timeout_s: float | None = None) -> BinaryIO:
    """``-``: standard input (binary); else the file ``source`` followed as it grows."""
    if source == "-":
        return sys.stdin.buffer
    p = Path(source)
    if not p.exists():
        raise StreamError(f"{source}: no such telemetry stream", file=p)
    if p.is_dir():
        raise UsageError(f"{source}: is a directory, not a telemetry stream (give the file the recorder writes, "
                         "or '-' for standard input)", file=p)
    try:
        return io.BufferedReader(FollowFile(p, idle_timeout_s=idle_timeout_s))
    except OSError as exc:
        raise StreamError(f"{source}: cannot read the telemetry stream: {exc.strerror or exc}", file=p) from None


def read_batches(fh: BinaryIO, *, name: str) -> tuple[pa.Schema, Iterator[pa.RecordBatch]]:
    """The stream's schema and an iterator over its record batches (until the end-of-stream marker).

    Raises
    ------
    StreamError
        When the stream does not start as an Arrow IPC stream; the iterator raises it when the
        framing is damaged later (the batches before it were delivered).
    """
    try:
        reader = pa.ipc.open_stream(fh)
    except (pa.ArrowInvalid, OSError) as exc:
        raise StreamError(f"{name}: not an Arrow IPC stream ({exc})") from None

    def batches() -> Iterator[pa.RecordBatch]:
        while True:
            try:
                b = reader.read_next_batch()
            except StopIteration:
                return
            except StreamError:
                raise  # the followed file shrank or was replaced: said as such
            except (pa.ArrowInvalid, OSError) as exc:
                raise StreamError(f"{name}: the stream's framing is damaged after the batches received ({exc})") \
                    from None
            yield b

    return reader.schema, batches()


__all__ = ["StreamError", "contract_schema", "write_stream", "FollowFile", "open_source", "read_batches"]
