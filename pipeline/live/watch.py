"""``margins watch``: margins on the test-point console as the telemetry arrives.

Each record batch of the stream (:mod:`pipeline.live.stream`) is checked against the contract,
appended to ``OUT/flight_<NNN>.parquet`` and to a ring buffer of the last ``keep_s`` seconds.
Every ``detect_every_s`` of stream time the buffer is searched for 3-2-1-1s
(:func:`pipeline.estimate.segments.label.find_segments`, as a batch run does); a segment found is kept
pending, and the batch that ends its analysis window (its settling time has passed) searches again
and analyses it at once
(:func:`pipeline.analyse.analyse_segment`: Methods I-IV, flight data and replay) and one line is
printed: the segment, its flight condition, the headline method's margins with their status, the
verdict in capitals and why.  At the end of the stream the same per-flight function as
``margins run`` runs on the recorded log, so ``OUT/flight_<NNN>/`` holds what ``margins run``
would write.  A batch that breaks the contract is reported with its time range and skipped; a
segment whose settling the end of the stream cuts is analysed by the batch rule on the window that is
left (its estimates carry ``window cut``: never cleared, as the batch run on the recorded log says);
one whose window is no longer in the buffer gets no verdict, and says so; damaged framing ends the
watch with an error, the verdicts so far kept.
"""
from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..analyse import Timer, segment_outcome
from ..errors import MarginsError
from ..estimate.segments.label import find_segments, largest_input
from ..estimate.clearance.verdict import HEADLINE_METHOD
from ..io.flightlog import CHANNELS, FLOAT_CHANNELS, checked_flight, named_aircraft, parse_metadata, schema_metadata
from ..results import fmt
from ..settings import Settings
from .stream import StreamError, read_batches


log = logging.getLogger(__name__)


@dataclass
class LiveVerdict:
    """One test point as the console printed it."""

    segment: str
    start_s: float  #: the 3-2-1-1's start, log time, s
    line: str  #: the console line
    verdict: str | None  #: None: no verdict (the stream ended before its settling)
    window_end_s: float  #: log time at which the analysis window ended, s
    latency_s: float | None = None  #: wall time from the arrival of that instant to the printed line, s


@dataclass
class WatchResult:
    """What a watch did: its verdicts, the batches refused, and the recorded log."""

    flight: int | None = None
    log_path: Path | None = None
    verdicts: list[LiveVerdict] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)  #: one message per batch that broke the contract
    error: str | None = None  #: why the watch ended early (damaged framing), None when the stream ended
    outcome: object = None  #: the final :class:`pipeline.run.FlightOutcome` (None when it did not run)


def console_line(seg_name: str, mach: float, alt_ft: float, gear_down: bool, result) -> str:
    """``F8_seg2  M 0.637  37000 ft  gear up  IV: GM 15.95 dB, GM- -13.42 dB, PM 63.58° (ok)  CLEARED — why``."""
    e = result.estimate("flight", HEADLINE_METHOD)
    if e is None:
        nums = f"{HEADLINE_METHOD}: no estimate"
    else:
        m = e.margins
        nums = (f"{HEADLINE_METHOD}: GM {fmt.number(m.gm_db, 'gm_db')} dB, GM- {fmt.number(m.gm_lower_db, 'gm_db')} dB, "
                f"PM {fmt.number(m.pm_deg, 'pm_deg')}° ({e.status})")
    gear = "gear down" if gear_down else "gear up"
    return (f"{seg_name}  M {fmt.number(mach, 'mach')}  {fmt.number(alt_ft, 'alt_ft')} ft  {gear}  {nums}  "
            f"{result.verdict.upper()} — {result.verdict_reason}")


def _contract_problem(names: list[str], t: np.ndarray, last_t: float | None, fs: float) -> str | None:
    """Why a batch with the columns ``names`` and the times ``t`` (s) breaks the contract (None: it does not)."""
    missing = [c for c in CHANNELS if c not in names]
    if missing:
        return f"channel(s) {', '.join(missing)} missing"
    if not np.all(np.isfinite(t)):
        return "time_s not finite"
    if np.any(np.diff(t) <= 0) or (last_t is not None and t[0] <= last_t):
        return "time_s not increasing"
    if last_t is not None and t[0] - last_t > 1.5 / fs:
        return None  # a gap: recorded as such by the log's own checks (a segment it touches fails)
    return None


class Watcher:
    """Feed it the stream's batches; it prints a line per test point as soon as its settling has passed."""

    def __init__(self, *, out: Path, settings: Settings, aircraft_dir: Path | None = None, keep_s: float = 150.0,
                 detect_every_s: float = 2.0, say=print, name: str = "stream", page: bool = True):
        # detect_every_s only has to find each 3-2-1-1 before its window ends (post_s, 9 s of settling, after
        # the input): the verdict waits for the batch that ends the window, not for the next search.  Each
        # search costs ~40 ms over the 150 s buffer: 2 s keeps a watch replaying a recording at full speed
        # four times cheaper than 0.5 s did, with the same verdicts at the same stream instants.
        self.out, self.settings, self.aircraft_dir = Path(out), settings, aircraft_dir
        self.keep_s, self.detect_every_s, self.say, self.name = keep_s, detect_every_s, say, name
        self.result = WatchResult()
        self.page = page  #: keep OUT/live.html (pipeline.live.page) up to date
        self._rows: list[dict] = []
        self._latest: dict | None = None
        self._buf: dict[str, np.ndarray] = {}  # the ring buffer: the last keep_s seconds, per channel
        self._writer = None
        self._last_t = self._last_detect = None
        self._largest = 0.0  # the largest stick input of the flight so far (the detection's thresholds)
        self._done: dict[float, str] = {}  # start_s -> name of the segments given a verdict
        self._pending: dict[float, tuple[str, float]] = {}  # detected, window not over: start -> (name, win end)
        self._final_seen: set[float] | None = None  # the inputs the end-of-stream detection still finds
        self._buffer_start = -np.inf  # the buffer's first time at that detection, s
        self._unwritten: list[pa.Table] = []  # batches received, not yet in the log file (one row group per flush)
        self.row_group_s = 30.0  #: seconds of data per row group of the recorded log

    def start(self, schema: pa.Schema) -> None:
        """The stream's schema: flight, aircraft and rate from its metadata; the log file opened."""
        src = Path(self.name)
        self.md = schema_metadata(schema, src)
        self.flight, self.aircraft_name, self.fs = parse_metadata(self.md, src)
        self.aircraft = named_aircraft(self.aircraft_name, self.aircraft_dir, src)
        self.result.flight = self.flight
        self.out.mkdir(parents=True, exist_ok=True)
        self.result.log_path = self.out / f"flight_{self.flight:03d}.parquet"
        self._schema = pa.schema([schema.field(c) for c in CHANNELS], metadata=schema.metadata)
        self._writer = pq.ParquetWriter(self.result.log_path, self._schema)
        self._page()

    def feed(self, batch: pa.RecordBatch, *, arrived: float | None = None) -> None:
        """One batch: checked, recorded, buffered; segments whose settling has passed are analysed.

        The batch's columns are read as Arrow arrays and numpy arrays, not through a DataFrame: a stream sends
        four batches a second, and two pandas conversions per batch cost more than the rest of the watch
        between two searches."""
        names, n = batch.schema.names, batch.num_rows
        col = {c: batch.column(names.index(c)) for c in CHANNELS if c in names}
        t = col["time_s"].to_numpy(zero_copy_only=False).astype(float) if "time_s" in col and n else np.array([np.nan])
        why = _contract_problem(names, t, self._last_t, self.fs) if n else None
        if why:
            msg = (f"{self.name}: batch from t={np.nanmin(t):.3f} s to t={np.nanmax(t):.3f} s breaks the contract "
                   f"({why}): skipped") if np.isfinite(t).any() else f"{self.name}: batch breaks the contract ({why}): skipped"
            self.result.refused.append(msg)
            self.say(msg)
            return
        if not n:
            return
        self._unwritten.append(pa.Table.from_arrays([col[c] for c in CHANNELS], schema=self._schema))
        if float(t[-1]) - float(self._unwritten[0]["time_s"][0].as_py()) >= self.row_group_s:
            self._flush()
        self._last_t = float(t[-1])
        keep = t > self._last_t - self.keep_s  # the ring buffer: bounded memory over a long flight
        new = {c: col[c].to_numpy(zero_copy_only=False) for c in CHANNELS}
        if self._buf:
            old = self._buf["time_s"] > self._last_t - self.keep_s
            self._buf = {c: np.concatenate([self._buf[c][old], new[c][keep]]) for c in CHANNELS}
        else:
            self._buf = {c: new[c][keep] for c in CHANNELS}
        # periodically, and at once when a segment already seen reaches the end of its window
        due = any(end <= self._last_t for _, end in self._pending.values())
        if due or self._last_detect is None or self._last_t - self._last_detect >= self.detect_every_s:
            self._last_detect = self._last_t
            self._detect(arrived)

    def _flush(self) -> None:
        if self._unwritten and self._writer is not None:
            self._writer.write_table(pa.concat_tables(self._unwritten))
            self._unwritten = []

    def _flight(self):
        data = pd.DataFrame({c: (self._buf[c].astype(np.float64) if c in FLOAT_CHANNELS else self._buf[c])
                             for c in CHANNELS})
        # the stream's own dtypes: the buffer is float64, but a float32 stream has float32's resolution
        stored = ({c: str(self._schema.field(c).type.to_pandas_dtype().__name__) for c in FLOAT_CHANNELS}
                  if getattr(self, "_schema", None) is not None else None)
        return checked_flight(data, path=Path(self.name), meta=(self.flight, self.aircraft_name, self.fs, self.md),
                              aircraft=self.aircraft, sha256="", plausibility=self.settings.data,
                              stored_dtypes=stored)

    def _detect(self, arrived: float | None, *, final: bool = False) -> None:
        """Label the buffer's segments and say the verdict of each whose window has passed; ``final`` (the
        stream is over): also those whose window the end of the stream cut, by the batch rule (their
        estimates carry ``window cut``: never cleared, as the batch run on the recorded log says)."""
        fl = self._flight()
        # the thresholds are fractions of the flight's largest input: the largest so far, not the buffer's
        segs = find_segments(fl, config=self.settings.segments, overrides_dir=None, largest_input=self._largest)
        self._largest = max(self._largest, largest_input(fl, config=self.settings.segments))
        t_buf0 = float(fl.data["time_s"].iloc[0])
        if final:
            self._buffer_start, self._final_seen = t_buf0, set()
        for seg in segs:
            # the same input as one seen before: its start within 2 s (the detector refines it as data arrive)
            key = next((k for k in (*self._done, *self._pending) if abs(k - seg.start_s) < 2.0), seg.start_s)
            if final:
                self._final_seen.add(key)
            if key in self._done or seg.win_start_s < t_buf0:
                continue  # reported already, or its window no longer all in the buffer
            name = f"F{self.flight}_seg{len(self._done) + 1}"
            if seg.win_end_s > self._last_t - 1.0 / self.fs and not (final and seg.cut):
                self._pending[key] = (name, seg.win_end_s)
                continue
            self._pending.pop(key, None)
            key = seg.start_s
            seg = dataclasses.replace(seg, name=name)
            out = segment_outcome(fl, self.aircraft, seg, settings=self.settings, timer=Timer())
            line = console_line(name, seg.mach, seg.alt_ft, seg.gear_down, out.result)
            lat = None if arrived is None else time.monotonic() - arrived
            self._done[key] = name
            self.result.verdicts.append(LiveVerdict(name, seg.start_s, line, out.result.verdict, seg.win_end_s, lat))
            self.say(line)  # the console first: the page (a chart to draw) after
            if out.result.next is not None:  # inconclusive: what to fly next, from this manoeuvre's noise
                self.say(f"  next: {out.result.next.advice}")
            self._page_row(name, seg, out.result)

    def finish(self, *, ended: bool) -> None:
        """The stream is over (``ended``: by its end-of-stream marker): the pending segments said, the log closed."""
        if self._buf:
            self._last_detect = None
            self._detect(None, final=True)
        seen, t0 = self._final_seen, self._buffer_start
        for key, (name, win_end) in sorted(self._pending.items()):
            if key in self._done:
                continue
            if seen is not None and key not in seen and key >= t0:
                # detected early (the flight's largest input not yet flown), and not a segment of the whole
                # stream: the batch run on the recorded log does not have it either
                log.debug("%s: t=%.3f s: an early detection the whole stream does not support: dropped", self.name, key)
                continue
            line = (f"{name}: no verdict — the stream ended at t={self._last_t:.3f} s, before the end of its analysis "
                    f"window at t={win_end:.3f} s (its settling time had not passed)")
            self.result.verdicts.append(LiveVerdict(name, key, line, None, win_end))
            self.say(line)
            self._rows.append({"segment": name, "mach": "", "alt_ft": "", "gear": "", "gm_db": "", "gm_lower_db": "",
                               "pm_deg": "", "status": "", "verdict": None, "reason": line.split(" — ", 1)[-1],
                               "next": ""})
        if self._writer is not None:
            self._flush()
            self._writer.close()
            self._writer = None
        self._page(ended=True)

    def _page_row(self, name: str, seg, result) -> None:
        if not self.page:
            return
        from .page import nichols_uri

        e = result.estimate("flight", HEADLINE_METHOD)
        m = e.margins if e is not None else None
        num = (lambda k: fmt.number(getattr(m, k), k) if m is not None else "NaN")  # noqa: E731
        self._rows.append({"segment": name, "mach": fmt.number(seg.mach, "mach"), "alt_ft": fmt.number(seg.alt_ft, "alt_ft"),
                           "gear": "down" if seg.gear_down else "up", "gm_db": num("gm_db"),
                           "gm_lower_db": num("gm_lower_db"), "pm_deg": num("pm_deg"),
                           "status": e.status if e is not None else "", "verdict": result.verdict,
                           "reason": result.verdict_reason,
                           "next": result.next.advice if result.next is not None else ""})
        self._latest = {"segment": name, "uri": nichols_uri(result, self.settings.methods.zone)}
        self._page()

    def _page(self, *, ended: bool = False) -> None:
        if self.page and self.result.flight is not None:
            from .page import write_live_page

            write_live_page(self.out, flight=self.flight, aircraft=self.aircraft_name, rows=self._rows,
                            latest=self._latest, ended=ended)


def watch(fh, *, name: str, out: Path, settings: Settings, aircraft_dir: Path | None = None,
          settings_file: Path | None = None, report: bool = True, say=print, page: bool = True) -> WatchResult:
    """Watch one stream to its end; then :func:`pipeline.run.run_flight` on the recorded log."""
    from ..run import run_flight

    schema, batches = read_batches(fh, name=name)
    w = Watcher(out=out, settings=settings, aircraft_dir=aircraft_dir, say=say, name=name, page=page)
    w.start(schema)
    try:
        for b in batches:
            w.feed(b, arrived=time.monotonic())
    except StreamError as exc:
        w.result.error = str(exc)
        w.finish(ended=False)
        return w.result
    w.finish(ended=True)
    if w.result.log_path is not None and w._last_t is not None:
        try:
            w.result.outcome = run_flight(w.flight, data_dir=out, out_dir=out, aircraft_dir=aircraft_dir,
                                          settings=settings, settings_file=settings_file, report=report)
        except MarginsError as exc:
            w.result.error = f"the batch run on {w.result.log_path} failed: {exc}"
    return w.result


__all__ = ["LiveVerdict", "WatchResult", "Watcher", "watch", "console_line"]
